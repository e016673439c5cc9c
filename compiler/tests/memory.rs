//! Compiling and dropping many kernels must not leak: each kernel owns one JIT module
//! and frees its code pages on drop. A leak of one 4 KiB page per kernel would grow RSS
//! by about 35 MiB between the two measurements.

mod common;

use common::*;
use servolaw_compiler::ir::{BinaryOp, UnaryOp};
use servolaw_compiler::Kernel;

/// Resident set size in bytes, from `/proc/self/statm` (second field, in pages).
fn rss_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = text.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

fn small_program() -> servolaw_compiler::ir::Program {
    let mut b = B::new(2, 1, 1);
    let (x, y) = (b.input(0), b.input(1));
    let s = b.state(0);
    let m = b.bin(BinaryOp::Mul, x, y);
    let t = b.un(UnaryOp::Sin, m);
    let a = b.bin(BinaryOp::Add, t, s);
    b.set_state(0, a);
    b.out(0, a);
    b.finish()
}

#[test]
fn memory_stays_flat_over_10000_kernels() {
    let Some(_) = rss_bytes() else {
        eprintln!("no /proc/self/statm; skipping");
        return;
    };
    let p = small_program();
    let mut after_1000 = 0;
    for i in 1..=10_000 {
        let k = Kernel::compile(&p).expect("compiles");
        let mut s = [0.0];
        let mut out = [0.0];
        k.eval(&[1.0, 2.0], &mut s, &mut out).unwrap();
        assert_eq!(out[0], 2.0f64.sin());
        drop(k);
        if i == 1_000 {
            after_1000 = rss_bytes().unwrap_or(0);
        }
    }
    let after_10000 = rss_bytes().unwrap_or(0);
    let growth = after_10000.saturating_sub(after_1000);
    assert!(
        growth < 4 << 20,
        "RSS grew by {} KiB from 1 000 to 10 000 kernels ({after_1000} → {after_10000} bytes)",
        growth >> 10
    );
}

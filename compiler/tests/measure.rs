//! Measurement helper, not a test of behaviour: compile time and evaluation time of a
//! law-shaped kernel on both backends. Ignored by default; run with
//! `cargo test -p servolaw-compiler --test measure -- --ignored --nocapture`.
//! Nothing here asserts on time.

mod common;

use common::*;
use rand::Rng;
use servolaw_compiler::counts::count;
use servolaw_compiler::ir::{BinaryOp, Program, Value};
use servolaw_compiler::{optimize, Interpreter, Kernel};
use std::time::Instant;

/// `τ = Jᵀ(Λ(Kp(xd−x) + Kv(ẋd−ẋ) + ẍd) + S(fd + Kpf(fd−f))) + g` with diagonal gains
/// and a block-diagonal S (two 3×3 blocks), fully unrolled as lowering would.
fn op_space_like() -> Program {
    const N: u32 = 6;
    let mut b = B::new(6 * 9 + 36 + 36 + 18 + 6, 0, N);
    let mut next = 0;
    let mut vec6 = |b: &mut B| -> Vec<Value> {
        let v = (0..N).map(|i| b.input(next + i)).collect();
        next += N;
        v
    };
    let (xd, x, xdd, xdot_d, xdot, kp, kv, fd, f) = (
        vec6(&mut b),
        vec6(&mut b),
        vec6(&mut b),
        vec6(&mut b),
        vec6(&mut b),
        vec6(&mut b),
        vec6(&mut b),
        vec6(&mut b),
        vec6(&mut b),
    );
    let mat = |b: &mut B, base: u32, n: u32| -> Vec<Value> {
        (0..n).map(|i| b.input(base + i)).collect()
    };
    let lam = mat(&mut b, 54, 36);
    let jac = mat(&mut b, 90, 36);
    let s = mat(&mut b, 126, 18);
    let mut v = Vec::new();
    let mut fterm = Vec::new();
    for i in 0..6 {
        let e = b.bin(BinaryOp::Sub, xd[i], x[i]);
        let ed = b.bin(BinaryOp::Sub, xdot_d[i], xdot[i]);
        let p = b.bin(BinaryOp::Mul, kp[i], e);
        let d = b.bin(BinaryOp::Mul, kv[i], ed);
        let pd = b.bin(BinaryOp::Add, p, d);
        v.push(b.bin(BinaryOp::Add, pd, xdd[i]));
        let ef = b.bin(BinaryOp::Sub, fd[i], f[i]);
        let kf = b.bin(BinaryOp::Mul, kp[i], ef);
        fterm.push(b.bin(BinaryOp::Add, fd[i], kf));
    }
    let mut w = Vec::new();
    for r in 0..6 {
        let mut acc = b.bin(BinaryOp::Mul, lam[r * 6], v[0]);
        for c in 1..6 {
            let m = b.bin(BinaryOp::Mul, lam[r * 6 + c], v[c]);
            acc = b.bin(BinaryOp::Add, acc, m);
        }
        let blk = r / 3 * 3;
        for c in 0..3 {
            let m = b.bin(BinaryOp::Mul, s[blk * 3 + (r % 3) * 3 + c], fterm[blk + c]);
            acc = b.bin(BinaryOp::Add, acc, m);
        }
        w.push(acc);
    }
    for j in 0..6 {
        let mut acc = b.bin(BinaryOp::Mul, jac[j], w[0]);
        for r in 1..6 {
            let m = b.bin(BinaryOp::Mul, jac[r * 6 + j], w[r]);
            acc = b.bin(BinaryOp::Add, acc, m);
        }
        let g = b.input(144 + j as u32);
        let t = b.bin(BinaryOp::Add, acc, g);
        b.out(j as u32, t);
    }
    optimize(b.finish())
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Median seconds per call of `f` over batches cycling through `inputs`.
fn per_call(inputs: &[Vec<f64>], f: &mut dyn FnMut(&[f64])) -> f64 {
    let mut batches = Vec::new();
    for _ in 0..50 {
        let t = Instant::now();
        for _ in 0..20 {
            for x in inputs {
                f(x);
            }
        }
        batches.push(t.elapsed().as_secs_f64() / (20.0 * inputs.len() as f64));
    }
    median(batches)
}

#[test]
#[ignore]
fn measure_compile_and_eval() {
    let p = op_space_like();
    let c = count(&p).total;
    println!(
        "program: {} insts, {} mul, {} add",
        p.insts.len(),
        c.mul,
        c.add
    );

    let compile: Vec<f64> = (0..30)
        .map(|_| {
            let t = Instant::now();
            let k = Kernel::compile(&p).unwrap();
            let dt = t.elapsed().as_secs_f64();
            drop(k);
            dt
        })
        .collect();
    println!(
        "compile (IR → callable): median {:.3} ms",
        median(compile) * 1e3
    );

    let k = Kernel::compile(&p).unwrap();
    let mut it = Interpreter::new(&p).unwrap();
    // Ordinary values: subnormals and NaNs would time the FPU's slow paths instead.
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let inputs: Vec<Vec<f64>> = (0..64)
        .map(|_| {
            (0..p.layout.input_len)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect()
        })
        .collect();
    let mut out = vec![0.0; p.layout.output_len as usize];
    let jit = per_call(&inputs, &mut |x| k.eval(x, &mut [], &mut out).unwrap());
    let interp = per_call(&inputs, &mut |x| it.eval(x, &mut [], &mut out).unwrap());
    println!(
        "eval: JIT {:.1} ns, interpreter {:.1} ns ({:.1}x)",
        jit * 1e9,
        interp * 1e9,
        interp / jit
    );
}

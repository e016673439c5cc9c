//! JIT kernels against the same laws hand-written with nalgebra fixed-size types, and
//! against the reference interpreter, in one run (the machines are noisy: compare the
//! medians of one run, not absolute times across runs).
//!
//! `cargo bench -p servolaw-compiler --bench kernels` — laws: the reformulated
//! operational-space law at 6 and 7 joints, computed torque at 7, PID at 6. After the
//! criterion output it prints a table of the medians of this run and the ratios
//! JIT / nalgebra and interpreter / JIT.

mod common;

use common::*;
use criterion::{BenchmarkId, Criterion};
use servolaw_compiler::ir::Program;
use servolaw_compiler::{Interpreter, Kernel};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// The benchmark groups, in the order they run.
const GROUPS: [&str; 4] = [
    "operational_space_6",
    "operational_space_7",
    "computed_torque_7",
    "pid_6",
];

/// Times the JIT kernel, the nalgebra version and the interpreter on the same inputs.
fn run_group<R>(
    c: &mut Criterion,
    name: &str,
    p: &Program,
    sets: &[Vec<f64>],
    mut hand: impl FnMut(usize) -> R,
) {
    let kernel = Kernel::compile(p).expect("kernel");
    let mut interp = Interpreter::new(p).expect("interpreter");
    let mut state = p.layout.state_init.clone();
    let mut out = vec![0.0; p.layout.output_len as usize];
    // The input sets back to back in one buffer, as the hand-written laws hold theirs
    // (one `Vec` of structs): a `Vec` per set would cost the kernels alone a pointer
    // chase per call.
    let len = p.layout.input_len as usize;
    let flat = sets.concat();
    let set = |i: usize| &flat[i * len..(i + 1) * len];
    let mut g = c.benchmark_group(name);
    let mut i = 0;
    g.bench_function(BenchmarkId::new("jit", ""), |b| {
        b.iter(|| {
            i = (i + 1) % SETS;
            kernel.eval(black_box(set(i)), &mut state, &mut out).ok();
            black_box(&out);
        })
    });
    g.bench_function(BenchmarkId::new("nalgebra", ""), |b| {
        b.iter(|| {
            i = (i + 1) % SETS;
            black_box(hand(i));
        })
    });
    g.bench_function(BenchmarkId::new("interp", ""), |b| {
        b.iter(|| {
            i = (i + 1) % SETS;
            interp.eval(black_box(set(i)), &mut state, &mut out).ok();
            black_box(&out);
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    let p = program("operational_space", 6);
    let sets = inputs(&p.layout, 6);
    run_group(c, GROUPS[0], &p, &sets, opspace_hand::<6>(&p, &sets));
    let p = program("operational_space", 7);
    let sets = inputs(&p.layout, 7);
    run_group(c, GROUPS[1], &p, &sets, opspace_hand::<7>(&p, &sets));
    let p = program("computed_torque", 7);
    let sets = inputs(&p.layout, 70);
    run_group(
        c,
        GROUPS[2],
        &p,
        &sets,
        computed_torque_hand::<7>(&p, &sets),
    );
    let p = program("pid", 6);
    let sets = inputs(&p.layout, 60);
    run_group(c, GROUPS[3], &p, &sets, pid_hand::<6>(&p, &sets));
}

/// Where criterion keeps its estimates (its own rule: `$CRITERION_HOME`, else
/// `$CARGO_TARGET_DIR/criterion`, else the workspace's `target/criterion`).
fn criterion_home() -> PathBuf {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(home);
    }
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => PathBuf::from(dir).join("criterion"),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/criterion"),
    }
}

/// The median (ns) criterion measured for `group/function` during this run, if any.
fn median_ns(home: &Path, group: &str, function: &str, since: SystemTime) -> Option<f64> {
    let file = home.join(group).join(function).join("new/estimates.json");
    let fresh = std::fs::metadata(&file).ok()?.modified().ok()? >= since;
    let text = std::fs::read_to_string(&file).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    let median = json["median"]["point_estimate"].as_f64()?;
    fresh.then_some(median)
}

/// The medians of this run and their ratios, one law per line.
fn print_ratios(since: SystemTime) {
    let home = criterion_home();
    let fmt = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.1}"));
    let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) if b > 0.0 => format!("{:.2}×", a / b),
        _ => "-".to_string(),
    };
    println!("\nmedians of this run (ns)");
    println!(
        "{:<22} {:>9} {:>9} {:>9} {:>12} {:>12}",
        "law", "jit", "nalgebra", "interp", "jit/nalgebra", "interp/jit"
    );
    for group in GROUPS {
        let [jit, hand, interp] =
            ["jit", "nalgebra", "interp"].map(|f| median_ns(&home, group, f, since));
        if jit.is_none() && hand.is_none() && interp.is_none() {
            continue;
        }
        println!(
            "{group:<22} {:>9} {:>9} {:>9} {:>12} {:>12}",
            fmt(jit),
            fmt(hand),
            fmt(interp),
            ratio(jit, hand),
            ratio(interp, jit)
        );
    }
}

fn main() {
    let start = SystemTime::now();
    let mut c = Criterion::default()
        .output_directory(&criterion_home())
        .configure_from_args();
    benches(&mut c);
    c.final_summary();
    print_ratios(start);
}

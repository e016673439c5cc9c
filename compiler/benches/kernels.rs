//! JIT kernels against the same laws hand-written with nalgebra fixed-size types, and
//! against the reference interpreter, in one run (the machines are noisy: compare the
//! medians of one run, not absolute times across runs).
//!
//! `cargo bench -p servolaw-compiler --bench kernels` — laws: the reformulated
//! operational-space law at 6 and 7 joints, computed torque at 7, PID at 6, a copy of
//! 6 words. After the
//! criterion output it prints a table of the medians of this run and the ratios
//! JIT / nalgebra and interpreter / JIT, then a second JIT / nalgebra comparison timed
//! in alternating batches: criterion measures the JIT and the nalgebra law seconds
//! apart, and on a loaded machine the load can change in between; alternating
//! 1000-call batches of the two, 1500 times, lets both see the same load (the ratio is
//! the median of the per-round ratios). That table has a second ratio, against the
//! hand-written law called through `&mut dyn FnMut`, as a runtime that swaps laws calls
//! any law: inlined into the timing loop, the hand-written law pays no call at all,
//! which a kernel cannot avoid. The last group, `copy_6`, is a law without arithmetic
//! (`torque_passthrough`): it shows that fixed cost of a call on its own.

mod common;

use common::*;
use criterion::{BenchmarkId, Criterion};
use servolaw_compiler::ir::Program;
use servolaw_compiler::{Interpreter, Kernel};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

/// The benchmark groups, in the order they run.
const GROUPS: [&str; 5] = [
    "operational_space_6",
    "operational_space_7",
    "computed_torque_7",
    "pid_6",
    "copy_6",
];

/// Times the JIT kernel, the nalgebra version and the interpreter on the same inputs;
/// in `cargo bench` runs of this group also the alternating comparison.
fn run_group<R>(
    c: &mut Criterion,
    name: &'static str,
    p: &Program,
    sets: &[Vec<f64>],
    mut hand: impl FnMut(usize) -> R,
    ab: &mut Vec<Alternating>,
) {
    let kernel = Kernel::compile(p).expect("kernel");
    let mut interp = Interpreter::new(p).expect("interpreter");
    let mut state = p.layout.state_init.clone();
    let mut out = vec![0.0; p.layout.output_len as usize];
    // The input sets back to back in one buffer, as the hand-written laws hold theirs
    // (one `Vec` of structs): a `Vec` per set would cost the kernels alone a pointer
    // chase per call. Each call finds its set as the hand-written laws find theirs,
    // by one bounds-checked index (black-boxed) into a table, here of slices, so the
    // kernel pays no slice arithmetic the hand-written law does not. (A black-boxed
    // slice can go through the stack as one 16-byte store read back as two 8-byte
    // loads, which the core cannot forward; that stall would be charged to the kernel
    // alone.)
    let flat = sets.concat();
    let len = p.layout.input_len as usize;
    let views: Vec<&[f64]> = flat.chunks_exact(len.max(1)).collect();
    let set = {
        let views = views.as_slice();
        move |i: usize| views[black_box(i)]
    };
    let mut g = c.benchmark_group(name);
    g.bench_function(BenchmarkId::new("jit", ""), |b| {
        b.iter_custom(|iters| {
            timed(iters, |i| {
                kernel.eval(set(i), &mut state, &mut out).ok();
                black_box(&out);
            })
        })
    });
    g.bench_function(BenchmarkId::new("nalgebra", ""), |b| {
        b.iter_custom(|iters| timed(iters, |i| drop(black_box(hand(i)))))
    });
    g.bench_function(BenchmarkId::new("interp", ""), |b| {
        b.iter_custom(|iters| {
            timed(iters, |i| {
                interp.eval(set(i), &mut state, &mut out).ok();
                black_box(&out);
            })
        })
    });
    g.finish();
    if selected(name) {
        let mut jit = |i: usize| {
            kernel.eval(set(i), &mut state, &mut out).ok();
            black_box(&out);
        };
        let mut inline = |i: usize| {
            black_box(hand(i));
        };
        ab.push(alternate(name, &mut jit, &mut inline));
        // The same law behind a call the compiler cannot see through, as a runtime
        // that swaps laws calls any of them: what remains is the code, not the call.
        let mut called = |i: usize| {
            black_box(hand(i));
        };
        let called: &mut dyn FnMut(usize) = black_box(&mut called);
        let mut called = |i: usize| called(i);
        let last = ab.len() - 1;
        ab[last].called = Some(alternate(name, &mut jit, &mut called).ratio);
    }
}

/// A kernel and its hand-written law timed in alternating batches.
struct Alternating {
    group: &'static str,
    /// Medians over the rounds of the mean time per call (ns).
    jit_ns: f64,
    hand_ns: f64,
    /// Median of the per-round ratios jit / hand.
    ratio: f64,
    /// The same with the hand-written law called through `&mut dyn FnMut`.
    called: Option<f64>,
}

const ROUNDS: usize = 1500;
const BATCH: usize = 1000;

fn alternate(
    group: &'static str,
    jit: &mut impl FnMut(usize),
    hand: &mut impl FnMut(usize),
) -> Alternating {
    let (mut j, mut h, mut r) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..ROUNDS {
        let (a, b) = (batch(jit), batch(hand));
        j.push(a);
        h.push(b);
        r.push(a / b);
    }
    Alternating {
        group,
        jit_ns: median(&mut j),
        hand_ns: median(&mut h),
        ratio: median(&mut r),
        called: None,
    }
}

/// The mean time (ns) of `BATCH` calls of `f` on successive input sets.
fn batch(f: &mut impl FnMut(usize)) -> f64 {
    timed(BATCH as u64, f).as_secs_f64() * 1e9 / BATCH as f64
}

/// The time of `iters` calls of `f` on successive input sets, for every contestant
/// alike. The set index is a local of this loop, so it stays in a register across
/// the call into generated code. Kept in the closure's environment (as with
/// `b.iter(|| { i = (i + 1) % SETS; … })`), it must go through memory around every
/// call LLVM cannot see into: a store and a reload each iteration, a loop-carried
/// store-forwarding chain (~5 cycles) that only the kernels paid, the hand-written
/// laws being inlined whole.
#[inline(always)]
fn timed(iters: u64, mut f: impl FnMut(usize)) -> Duration {
    let mut i = 0;
    let t = Instant::now();
    for _ in 0..iters {
        i = (i + 1) % SETS;
        f(i);
    }
    t.elapsed()
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Whether this is a `cargo bench` run (not `cargo test`) whose filters, if any,
/// match `group` (a filter is taken as a substring; criterion's are regexes).
fn selected(group: &str) -> bool {
    /// Criterion options followed by a value, which is not a filter.
    const WITH_VALUE: [&str; 13] = [
        "--warm-up-time",
        "--measurement-time",
        "--sample-size",
        "--save-baseline",
        "--baseline",
        "--baseline-lenient",
        "--load-baseline",
        "--noise-threshold",
        "--confidence-level",
        "--significance-level",
        "--nresamples",
        "--profile-time",
        "--color",
    ];
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut filters = Vec::new();
    let mut skip = false;
    for a in &args {
        if std::mem::take(&mut skip) {
            continue;
        }
        if a.starts_with('-') {
            skip = WITH_VALUE.contains(&a.as_str());
        } else {
            filters.push(a.as_str());
        }
    }
    args.iter().any(|a| a == "--bench")
        && (filters.is_empty() || filters.iter().any(|f| group.contains(f)))
}

fn benches(c: &mut Criterion) -> Vec<Alternating> {
    let mut ab = Vec::new();
    let p = program("operational_space", 6);
    let sets = inputs(&p.layout, 6);
    let hand = opspace_hand::<6>(&p, &sets);
    run_group(c, GROUPS[0], &p, &sets, hand, &mut ab);
    let p = program("operational_space", 7);
    let sets = inputs(&p.layout, 7);
    let hand = opspace_hand::<7>(&p, &sets);
    run_group(c, GROUPS[1], &p, &sets, hand, &mut ab);
    let p = program("computed_torque", 7);
    let sets = inputs(&p.layout, 70);
    let hand = computed_torque_hand::<7>(&p, &sets);
    run_group(c, GROUPS[2], &p, &sets, hand, &mut ab);
    let p = program("pid", 6);
    let sets = inputs(&p.layout, 60);
    let hand = pid_hand::<6>(&p, &sets);
    run_group(c, GROUPS[3], &p, &sets, hand, &mut ab);
    // No arithmetic: what a call into generated code costs beside an inlined copy.
    let p = program("torque_passthrough", 6);
    let sets = inputs(&p.layout, 66);
    let hand = copy_hand::<6>(&p, &sets);
    run_group(c, GROUPS[4], &p, &sets, hand, &mut ab);
    ab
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

/// The medians of this run and their ratios, one law per line, then the alternating
/// comparison.
fn print_ratios(since: SystemTime, ab: &[Alternating]) {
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
    if ab.is_empty() {
        return;
    }
    println!("\nalternating batches, same load for both (medians over {ROUNDS} rounds, ns)");
    println!(
        "{:<22} {:>9} {:>9} {:>12} {:>20}",
        "law", "jit", "nalgebra", "jit/nalgebra", "jit/nalgebra called"
    );
    for a in ab {
        let called = a.called.map_or("-".to_string(), |r| format!("{r:.2}×"));
        println!(
            "{:<22} {:>9.1} {:>9.1} {:>11.2}× {:>20}",
            a.group, a.jit_ns, a.hand_ns, a.ratio, called
        );
    }
}

fn main() {
    let start = SystemTime::now();
    let mut c = Criterion::default()
        .output_directory(&criterion_home())
        .configure_from_args();
    let ab = benches(&mut c);
    c.final_summary();
    print_ratios(start, &ab);
}

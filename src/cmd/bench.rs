//! `servolaw bench FILE [--dof N] [--format text|json]`: compile time from text to a
//! callable kernel, and evaluation time per call of the JIT kernel and of the
//! interpreter over varied inputs, measured in the same run so their ratio means
//! something on a noisy machine.
//!
//! Both JIT tiers are measured. `compile_us` is text → callable kernel at the quick
//! tier, what a swap waits for; `compile_optimised_us` is the same at the optimised
//! tier, which the runtime compiles afterwards off the cycle thread. `jit_ns` is the
//! optimised kernel (the one that runs once the upgrade lands), `jit_quick_ns` the
//! quick one. The two tiers' compiles alternate, so load drifts hit both alike.

use super::common::{read_law, sources, SizeArgs};
use serde_json::json;
use servolaw_compiler::pipeline::{compile, Compiled, Options, Sources};
use servolaw_compiler::{Backend, Executable, Tier};
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    pub file: std::path::PathBuf,
    #[command(flatten)]
    pub sizes: SizeArgs,
    /// How many compiles to time.
    #[arg(long, default_value_t = 30)]
    pub compiles: usize,
    #[arg(long, value_enum, default_value = "text")]
    pub format: super::ports::Format,
}

/// Median, minimum and maximum of a sample.
#[derive(serde::Serialize)]
struct Stats {
    median: f64,
    min: f64,
    max: f64,
}

fn stats(mut v: Vec<f64>) -> Stats {
    v.sort_by(f64::total_cmp);
    Stats {
        median: v.get(v.len() / 2).copied().unwrap_or(f64::NAN),
        min: v.first().copied().unwrap_or(f64::NAN),
        max: v.last().copied().unwrap_or(f64::NAN),
    }
}

pub fn run(args: Args) -> ExitCode {
    let text = match read_law(&args.file) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let src = sources(&args.file.display().to_string(), &text);
    let options = args.sizes.options();
    let mut times = [Vec::new(), Vec::new()];
    let mut last = [None, None];
    for _ in 0..args.compiles.max(1) {
        for (k, tier) in Tier::ALL.into_iter().enumerate() {
            let t0 = Instant::now();
            let built = match compile_to_kernel(&src, &options, tier) {
                Ok(b) => b,
                Err(code) => return code,
            };
            times[k].push(t0.elapsed().as_secs_f64() * 1e6);
            last[k] = Some(built);
        }
    }
    let [Some((_, mut quick)), Some((compiled, mut jit))] = last else {
        return ExitCode::from(2);
    };
    let mut interp = match Executable::new(&compiled.program, Backend::Interp) {
        Ok(k) => k,
        Err(e) => {
            eprintln!("internal error: {e}");
            return ExitCode::from(3);
        }
    };
    let jit_ns = time_eval(&mut jit);
    let jit_quick_ns = time_eval(&mut quick);
    let interp_ns = time_eval(&mut interp);
    let [quick_us, optimised_us] = times;
    let (compile, compile_opt) = (stats(quick_us), stats(optimised_us));
    let ratio = interp_ns.median / jit_ns.median;
    if args.format == super::ports::Format::Json {
        super::common::print_json(&json!({
            "law": compiled.law.name,
            "compile_us": compile,
            "compile_optimised_us": compile_opt,
            "jit_ns": jit_ns,
            "jit_quick_ns": jit_quick_ns,
            "interp_ns": interp_ns,
            "interp_over_jit": ratio,
        }));
    } else {
        println!("law {}", compiled.law.name);
        let line = |what: &str, s: &Stats| {
            println!(
                "{what}: median {:.0} µs (min {:.0}, max {:.0})",
                s.median, s.min, s.max
            )
        };
        line(
            "compile (text → kernel), quick tier, a swap waits for it",
            &compile,
        );
        line(
            "compile (text → kernel), optimised tier, off the cycle ",
            &compile_opt,
        );
        println!(
            "jit eval, optimised: median {:.1} ns per call",
            jit_ns.median
        );
        println!(
            "jit eval, quick:     median {:.1} ns per call ({:.2}× the optimised)",
            jit_quick_ns.median,
            jit_quick_ns.median / jit_ns.median
        );
        println!(
            "interp eval:         median {:.1} ns per call ({ratio:.1}× the optimised JIT)",
            interp_ns.median
        );
    }
    ExitCode::SUCCESS
}

/// Law text → callable JIT kernel at `tier` (what the compile times measure).
/// Diagnostics are printed; the error is the exit code.
fn compile_to_kernel(
    src: &Sources,
    options: &Options,
    tier: Tier,
) -> Result<(Compiled, Executable), ExitCode> {
    let compiled = compile(src, options).map_err(|diags| {
        super::common::print_diagnostics(src, &diags);
        ExitCode::from(1)
    })?;
    let kernel = Executable::with_tier(&compiled.program, Backend::Jit, tier).map_err(|e| {
        eprintln!("internal error: {e}");
        ExitCode::from(3)
    })?;
    Ok((compiled, kernel))
}

/// Per-call time in ns: the median, min and max over 31 batches of calls that cycle
/// through 64 pre-generated input vectors (so branch predictors see varied data).
fn time_eval(exe: &mut Executable) -> Stats {
    let layout = exe.layout().clone();
    let n_in = layout.input_len as usize;
    let mut seed = 0x9E37_79B9_7F4A_7C15_u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let inputs: Vec<Vec<f64>> = (0..64)
        .map(|_| (0..n_in).map(|_| next()).collect())
        .collect();
    let mut state = layout.state_init.clone();
    let mut out = vec![0.0; layout.output_len as usize];
    let calls = 2_000;
    let mut per_call = Vec::with_capacity(31);
    for batch in 0..32 {
        let t0 = Instant::now();
        for i in 0..calls {
            let _ = exe.eval(&inputs[i % 64], &mut state, &mut out);
        }
        std::hint::black_box(&out);
        if batch > 0 {
            per_call.push(t0.elapsed().as_secs_f64() * 1e9 / calls as f64);
        }
        state.copy_from_slice(&layout.state_init);
    }
    stats(per_call)
}

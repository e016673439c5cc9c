//! `servolaw bench FILE [--dof N] [--format text|json]`: compile time from text to a
//! callable kernel, and evaluation time per call of the JIT kernel and of the
//! interpreter over varied inputs, measured in the same run so their ratio means
//! something on a noisy machine.

use super::common::{read_law, sources, SizeArgs};
use serde_json::json;
use servolaw_compiler::pipeline::compile;
use servolaw_compiler::{Backend, Executable};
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
    let mut compile_us = Vec::with_capacity(args.compiles);
    let mut last = None;
    for _ in 0..args.compiles.max(1) {
        let t0 = Instant::now();
        let compiled = match compile(&src, &options) {
            Ok(c) => c,
            Err(diags) => {
                super::common::print_diagnostics(&src, &diags);
                return ExitCode::from(1);
            }
        };
        let kernel = match Executable::new(&compiled.program, Backend::Jit) {
            Ok(k) => k,
            Err(e) => {
                eprintln!("internal error: {e}");
                return ExitCode::from(3);
            }
        };
        compile_us.push(t0.elapsed().as_secs_f64() * 1e6);
        last = Some((compiled, kernel));
    }
    let Some((compiled, mut jit)) = last else {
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
    let interp_ns = time_eval(&mut interp);
    let ratio = interp_ns.median / jit_ns.median;
    let compile = stats(compile_us);
    if args.format == super::ports::Format::Json {
        super::common::print_json(&json!({
            "law": compiled.law.name,
            "compile_us": compile,
            "jit_ns": jit_ns,
            "interp_ns": interp_ns,
            "interp_over_jit": ratio,
        }));
    } else {
        println!("law {}", compiled.law.name);
        println!(
            "compile (text → kernel): median {:.0} µs (min {:.0}, max {:.0})",
            compile.median, compile.min, compile.max
        );
        println!("jit eval:    median {:.1} ns per call", jit_ns.median);
        println!(
            "interp eval: median {:.1} ns per call ({ratio:.1}× the JIT)",
            interp_ns.median
        );
    }
    ExitCode::SUCCESS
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

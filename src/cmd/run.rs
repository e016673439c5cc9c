//! `servolaw run FILE [--dof N] --inputs IN.json [--cycles K] [--backend interp|jit] [--trace]`:
//! runs a law for K cycles on given inputs and prints outputs and state per cycle.
//!
//! IN.json is `{"ports": {NAME: value}, "per_cycle": [{NAME: value}, ...]}`, values as
//! [`servolaw_compiler::values`] describes; `per_cycle[i]` overrides ports in cycle i.

use super::common::{compile_file, print_json, SizeArgs};
use serde_json::{json, Map, Value as Json};
use servolaw_compiler::ir::{Layout, Program};
use servolaw_compiler::values::{words_from_json, words_to_json};
use servolaw_compiler::{Backend, Executable, Interpreter};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    pub file: std::path::PathBuf,
    #[command(flatten)]
    pub sizes: SizeArgs,
    /// The input values, as JSON.
    #[arg(long)]
    pub inputs: std::path::PathBuf,
    #[arg(long, default_value_t = 1)]
    pub cycles: usize,
    #[arg(long, value_enum, default_value = "jit")]
    pub backend: BackendArg,
    /// Also print every named term's value per cycle.
    #[arg(long)]
    pub trace: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum BackendArg {
    Interp,
    Jit,
}

pub fn run(args: Args) -> ExitCode {
    let (_, compiled) = match compile_file(&args.file, &args.sizes) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let inputs = match read_inputs(&args.inputs) {
        Ok(v) => v,
        Err(code) => return code,
    };
    match execute(&compiled.program, &inputs, &args) {
        Ok(out) => {
            print_json(&out);
            ExitCode::SUCCESS
        }
        Err(msg) => {
            eprintln!("error: {}: {msg}", args.inputs.display());
            ExitCode::from(1)
        }
    }
}

fn read_inputs(path: &std::path::Path) -> Result<Json, ExitCode> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        eprintln!("error: cannot read {}: {e}", path.display());
        ExitCode::from(2)
    })?;
    serde_json::from_str(&text).map_err(|e| {
        eprintln!("error: {} is not valid JSON: {e}", path.display());
        ExitCode::from(1)
    })
}

fn execute(p: &Program, inputs: &Json, args: &Args) -> Result<Json, String> {
    let backend = match args.backend {
        BackendArg::Interp => Backend::Interp,
        BackendArg::Jit => Backend::Jit,
    };
    let mut exe = Executable::new(p, backend).map_err(|e| format!("internal error: {e}"))?;
    let layout = exe.layout().clone();
    let ports = inputs
        .get("ports")
        .and_then(Json::as_object)
        .cloned()
        .unwrap_or_default();
    let per_cycle = inputs
        .get("per_cycle")
        .and_then(Json::as_array)
        .cloned()
        .unwrap_or_default();
    check_names(&layout, &ports)?;
    let mut input = vec![0.0; layout.input_len as usize];
    let mut state = layout.state_init.clone();
    let mut output = vec![0.0; layout.output_len as usize];
    let mut cycles = Vec::with_capacity(args.cycles);
    let mut tracer = match args.trace {
        true => Some(Interpreter::new(p).map_err(|e| format!("internal error: {e}"))?),
        false => None,
    };
    for k in 0..args.cycles {
        let overrides = per_cycle.get(k).and_then(Json::as_object);
        if let Some(o) = overrides {
            check_names(&layout, o)?;
        }
        for slot in &layout.inputs {
            let v = overrides
                .and_then(|o| o.get(&slot.name))
                .or_else(|| ports.get(&slot.name))
                .ok_or_else(|| format!("no value for port `{}` ({})", slot.name, slot.shape))?;
            let words = words_from_json(&slot.shape, v)
                .map_err(|e| format!("port `{}`: {e}", slot.name))?;
            let at = slot.offset as usize;
            input[at..at + words.len()].copy_from_slice(&words);
        }
        let traced = tracer.as_mut().map(|t| trace(t, p, &input, &state));
        exe.eval(&input, &mut state, &mut output)
            .map_err(|e| format!("internal error: {e}"))?;
        let mut cycle = json!({
            "outputs": slots_json(&layout.outputs, &output),
            "state": slots_json(&layout.state, &state),
        });
        if let Some(t) = traced {
            cycle["trace"] = t;
        }
        cycles.push(cycle);
    }
    Ok(
        json!({ "law": p.name, "backend": format!("{:?}", backend).to_lowercase(), "cycles": cycles }),
    )
}

fn check_names(layout: &Layout, given: &Map<String, Json>) -> Result<(), String> {
    for name in given.keys() {
        if layout.input(name).is_none() {
            let known: Vec<&str> = layout.inputs.iter().map(|s| s.name.as_str()).collect();
            return Err(format!(
                "`{name}` is not an input port of this law (its inputs: {})",
                known.join(", ")
            ));
        }
    }
    Ok(())
}

fn slots_json(slots: &[servolaw_compiler::ir::Slot], buf: &[f64]) -> Json {
    let mut m = Map::new();
    for s in slots {
        let at = s.offset as usize;
        m.insert(
            s.name.clone(),
            words_to_json(&s.shape, &buf[at..at + s.len as usize]),
        );
    }
    Json::Object(m)
}

/// Runs the reference interpreter on a copy of the cycle's state (the JIT keeps no
/// intermediate values) and reads every named term's value.
fn trace(interp: &mut Interpreter, p: &Program, input: &[f64], state_before: &[f64]) -> Json {
    let mut state = state_before.to_vec();
    let mut out = vec![0.0; p.layout.output_len as usize];
    if interp.eval(input, &mut state, &mut out).is_err() {
        return Json::Null;
    }
    let mut m = Map::new();
    for n in &p.named {
        let words: Vec<f64> = n.values.iter().map(|v| interp.value(*v)).collect();
        m.insert(n.name.clone(), words_to_json(&n.shape, &words));
    }
    Json::Object(m)
}

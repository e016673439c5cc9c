//! `servolaw ops FILE [--dof N] [--size K=V]... [--target NAME] [--format text|json]`:
//! the operation counts of a law, per source term, against its budget and the servo
//! period on target profiles.

use super::common::{compile_file, print_json, SizeArgs};
use servolaw_compiler::report;
use servolaw_compiler::target::Target;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    pub file: std::path::PathBuf,
    #[command(flatten)]
    pub sizes: SizeArgs,
    /// Only this target profile (default: all built-in profiles).
    #[arg(long)]
    pub target: Option<String>,
    #[arg(long, value_enum, default_value = "text")]
    pub format: super::ports::Format,
}

pub fn run(args: Args) -> ExitCode {
    let targets: Vec<&Target> = match &args.target {
        None => Target::all().to_vec(),
        Some(name) => match Target::by_name(name) {
            Some(t) => vec![t],
            None => {
                eprintln!(
                    "error: unknown target `{name}` (known: {})",
                    Target::names()
                );
                return ExitCode::from(2);
            }
        },
    };
    let (_, compiled) = match compile_file(&args.file, &args.sizes) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match args.format {
        super::ports::Format::Json => print_json(&report::json(&compiled, &targets)),
        super::ports::Format::Text => super::common::emit(&report::text(&compiled, &targets)),
    }
    ExitCode::SUCCESS
}

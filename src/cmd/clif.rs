//! `servolaw clif FILE [--dof N] [--size K=V]... [--asm]`: the Cranelift IR of a law's
//! kernel, and with `--asm` the machine code listing.

use super::common::{compile_file, SizeArgs};
use servolaw_compiler::jit;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    pub file: std::path::PathBuf,
    #[command(flatten)]
    pub sizes: SizeArgs,
    /// Also print the register-allocated machine code.
    #[arg(long)]
    pub asm: bool,
}

pub fn run(args: Args) -> ExitCode {
    let (_, compiled) = match compile_file(&args.file, &args.sizes) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let p = &compiled.program;
    let text = if args.asm {
        jit::clif(p).and_then(|c| jit::disasm(p).map(|a| format!("{c}\n{a}")))
    } else {
        jit::clif(p)
    };
    match text {
        Ok(t) => {
            super::common::emit(&t);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("internal error: {e}");
            ExitCode::from(3)
        }
    }
}

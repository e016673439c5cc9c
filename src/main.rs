//! `servolaw`: check, count, compile, run and simulate servo-level control laws.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cmd;

/// Control laws for the manipulator servo level (NIST TN 1255).
#[derive(Parser)]
#[command(name = "servolaw", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check laws for syntax, shape, space and port errors.
    Check(cmd::check::Args),
    /// Evaluate a robot model's kinematics and dynamics at a joint state.
    Model(cmd::model::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cli.command {
        Command::Check(args) => cmd::check::run(args),
        Command::Model(args) => cmd::model::run(args),
    }
}

//! `servolaw check FILE... [--dof N] [--size NAME=VALUE]... [--format human|json]`

use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Law files to check.
    #[arg(required = true)]
    pub files: Vec<std::path::PathBuf>,
}

pub fn run(_args: Args) -> ExitCode {
    ExitCode::from(2)
}

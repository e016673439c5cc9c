//! `servolaw model ROBOT [--ee FRAME] --q V,... [--qd ...] [--qdd ...] [--tau ...] [--format text|json]`

use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// A built-in robot (`panda`, `puma560`) or a URDF / DH JSON file.
    pub robot: String,
}

pub fn run(_args: Args) -> ExitCode {
    ExitCode::from(2)
}

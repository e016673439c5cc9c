//! `servolaw check FILE... [--dof N] [--size NAME=VALUE]... [--format human|json]`
//!
//! Checks each file with the standard library in scope. Exit code 0 when every file is
//! free of errors (warnings allowed), 1 when any has an error, 2 when a file cannot be
//! read or is not UTF-8 text (usage errors are 2 through clap).

use super::common::SizeArgs;
use servolaw_lang::span::SourceMap;
use servolaw_lang::{check, render};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Law files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub sizes: SizeArgs,
    /// Output format of the diagnostics.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    pub format: Format,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Human,
    Json,
}

/// Reads a file as UTF-8 text, or gives a message naming it.
fn read(path: &Path) -> Result<String, String> {
    let bytes =
        std::fs::read(path).map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
    String::from_utf8(bytes).map_err(|_| format!("`{}` is not UTF-8 text", path.display()))
}

pub fn run(args: Args) -> ExitCode {
    let options = args.sizes.options();
    let mut any_error = false;
    let mut json = Vec::new();
    let color = std::io::stderr().is_terminal();
    for path in &args.files {
        let text = match read(path) {
            Ok(t) => t,
            Err(msg) => {
                eprintln!("servolaw check: {msg}");
                return ExitCode::from(2);
            }
        };
        let mut map = SourceMap::new();
        let law = map.add(path.display().to_string(), text.as_str());
        let library: Vec<_> = servolaw_stdlib::SOURCES
            .iter()
            .filter(|(_, src)| *src != text)
            .map(|(name, src)| map.add(*name, *src))
            .collect();
        let checked = check(&map, law, &library, &options);
        any_error |= checked.has_errors();
        match args.format {
            Format::Human => {
                eprint!("{}", render::human(&map, &checked.diagnostics, color));
                let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
                let warnings = checked.diagnostics.len() - errors;
                println!("{}: {}", path.display(), summary(errors, warnings));
            }
            Format::Json => {
                if let serde_json::Value::Array(items) = render::json(&map, &checked.diagnostics) {
                    json.extend(items);
                }
            }
        }
    }
    if args.format == Format::Json {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{}", serde_json::Value::Array(json));
    }
    ExitCode::from(if any_error { 1 } else { 0 })
}

/// "ok", "ok (1 warning)", "2 errors, 1 warning".
fn summary(errors: usize, warnings: usize) -> String {
    let plural = |n: usize, w: &str| format!("{n} {w}{}", if n == 1 { "" } else { "s" });
    match (errors, warnings) {
        (0, 0) => "ok".into(),
        (0, w) => format!("ok ({})", plural(w, "warning")),
        (e, 0) => plural(e, "error"),
        (e, w) => format!("{}, {}", plural(e, "error"), plural(w, "warning")),
    }
}

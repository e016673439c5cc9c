//! `servolaw ports FILE [--dof N] [--size K=V]... [--format json|text]`: a law's ports
//! with their classes and shapes, for tools that bind them.

use super::common::{compile_file, print_json, SizeArgs};
use serde_json::json;
use servolaw_lang::types::Shape;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    pub file: std::path::PathBuf,
    #[command(flatten)]
    pub sizes: SizeArgs,
    #[arg(long, value_enum, default_value = "json")]
    pub format: Format,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Text,
    Json,
}

pub fn run(args: Args) -> ExitCode {
    let (_, compiled) = match compile_file(&args.file, &args.sizes) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let law = &compiled.law;
    if args.format == Format::Text {
        for p in &law.ports {
            println!("{:<10} {:<14} {}", p.class.keyword(), p.name, p.ty);
        }
        return ExitCode::SUCCESS;
    }
    let ports: Vec<_> = law
        .ports
        .iter()
        .map(|p| {
            json!({
                "name": p.name,
                "class": p.class.keyword(),
                "shape": shape_json(&p.ty.shape),
                "space": { "rows": p.ty.rows, "cols": p.ty.cols },
                "doc": p.doc,
            })
        })
        .collect();
    print_json(&json!({ "law": law.name, "ports": ports }));
    ExitCode::SUCCESS
}

/// `{"kind", "rows", "cols", "blocks"}` as `servolaw ports` documents it.
pub fn shape_json(s: &Shape) -> serde_json::Value {
    let kind = match s {
        Shape::Scalar => "scalar",
        Shape::Vec { .. } => "vec",
        Shape::Mat { .. } => "mat",
        Shape::Diag { .. } => "diag",
        Shape::BlockDiag { .. } => "blockdiag",
    };
    let blocks = match s {
        Shape::BlockDiag { blocks } => json!(blocks),
        _ => json!(null),
    };
    json!({ "kind": kind, "rows": s.rows(), "cols": s.cols(), "blocks": blocks })
}

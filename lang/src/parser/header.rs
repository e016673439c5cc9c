//! Header items of a law: `space`, `rate` and `budget`.

use super::lex::{ident, kw, number, sym, word};
use super::{cut, In, PError, PResult};
use crate::ast::{BudgetDecl, BudgetKind, OpLimit, RateDecl, SpaceDecl, SpaceSpec};

/// `space_decl = "space" ("joint" | "motor" | "world" ("(" ident "," ident ")")? | "end_effector" ("(" ident ")")?) ";"`
pub fn space_decl(i: In) -> PResult<SpaceDecl> {
    let (i, start) = kw("space")(i)?;
    let (i, (name, at)) = cut(word)(i)?;
    let (i, spec) = match name.as_str() {
        "joint" => (i, SpaceSpec::Joint),
        "motor" => (i, SpaceSpec::Motor),
        "world" => {
            let (i, frame) = opt_frames(i, 2)?;
            (i, SpaceSpec::World { task_frame: frame })
        }
        "end_effector" => {
            let (i, frame) = opt_frames(i, 1)?;
            (i, SpaceSpec::EndEffector { task_frame: frame })
        }
        _ => {
            return Err(nom::Err::Failure(PError::expected(
                at,
                "a coordinate space (`joint`, `motor`, `world` or `end_effector`)",
            )))
        }
    };
    let (i, end) = cut(sym(";"))(i)?;
    let span = i.extra.span(start, end + 1);
    Ok((i, SpaceDecl { spec, span }))
}

/// `frames = "(" ident ("," ident)* ")"` with exactly `count` names: the task frames.
fn opt_frames(i: In, count: usize) -> PResult<bool> {
    let Ok((mut i, _)) = sym("(")(i) else {
        return Ok((i, false));
    };
    for k in 0..count {
        if k > 0 {
            (i, _) = cut(sym(","))(i)?;
        }
        (i, _) = cut(ident)(i)?;
    }
    let (i, _) = cut(sym(")"))(i)?;
    Ok((i, true))
}

/// `rate_decl = "rate" number ("Hz" | "kHz" | "s" | "ms" | "us") ";"`
pub fn rate_decl(i: In) -> PResult<RateDecl> {
    let (i, start) = kw("rate")(i)?;
    let (i, (value, _)) = cut(number)(i)?;
    let (i, (unit, at)) = cut(word)(i)?;
    let hz = match unit.as_str() {
        "Hz" => value,
        "kHz" => value * 1e3,
        "s" | "ms" | "us" => 1.0 / (value * time_scale(&unit)),
        _ => {
            return Err(nom::Err::Failure(PError::at(
                at,
                "E0004",
                format!("unknown rate unit `{unit}` (use Hz, kHz, s, ms or us)"),
            )))
        }
    };
    let (i, end) = cut(sym(";"))(i)?;
    let span = i.extra.span(start, end + 1);
    Ok((i, RateDecl { hz, span }))
}

/// Seconds per unit of a time unit (`s`, `ms`, `us`, `ns`).
fn time_scale(unit: &str) -> f64 {
    match unit {
        "ms" => 1e-3,
        "us" => 1e-6,
        "ns" => 1e-9,
        _ => 1.0,
    }
}

/// `budget_decl = "budget" (number ident ("," number ident)* | number TIME_UNIT "on" ident) ";"`
pub fn budget_decl(i: In) -> PResult<BudgetDecl> {
    let (i, start) = kw("budget")(i)?;
    let (j, (value, vspan)) = cut(number)(i)?;
    let (j, (unit, uat)) = cut(word)(j)?;
    let is_time = matches!(unit.as_str(), "s" | "ms" | "us" | "ns");
    let (i, kind) = if is_time {
        let (j, _) = cut(kw("on"))(j)?;
        let (j, target) = cut(ident)(j)?;
        let seconds = value * time_scale(&unit);
        (j, BudgetKind::Time { seconds, target })
    } else {
        let mut limits = vec![op_limit(i, value, vspan.start as usize, unit, uat)?];
        let mut j = j;
        while let Ok((k, _)) = sym(",")(j) {
            let (k, (v, vs)) = cut(number)(k)?;
            let (k, (u, ua)) = cut(word)(k)?;
            limits.push(op_limit(k, v, vs.start as usize, u, ua)?);
            j = k;
        }
        (j, BudgetKind::Ops(limits))
    };
    let (i, end) = cut(sym(";"))(i)?;
    let span = i.extra.span(start, end + 1);
    Ok((i, BudgetDecl { kind, span }))
}

/// One `COUNT UNIT` clause of an operation budget; the count must be a whole number.
fn op_limit(
    i: In,
    value: f64,
    start: usize,
    unit: String,
    at: usize,
) -> Result<OpLimit, nom::Err<PError>> {
    if value.fract() != 0.0 || !(0.0..=1e15).contains(&value) {
        return Err(nom::Err::Failure(PError::at(
            start,
            "E0003",
            "an operation count must be a whole number",
        )));
    }
    let end = at + unit.len();
    let span = i.extra.span(at, end);
    Ok(OpLimit {
        count: value as u64,
        unit: crate::ast::Ident { name: unit, span },
        span: i.extra.span(start, end),
    })
}

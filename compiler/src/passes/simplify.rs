//! Algebraic simplification that never changes a result.
//!
//! Only identities that hold bit for bit for every operand, including ±0, ±∞ and NaN
//! (any NaN standing for any NaN), are applied:
//! `x*1`, `1*x`, `x/1`, `x-(+0)`, `x+(-0)`, `(-0)+x` and `--x` become `x`;
//! `abs(-x)` becomes `abs(x)`; a select with a constant condition or equal arms becomes
//! that arm, and one on `not c` swaps its arms; `not not b`, `b and true`, `b or false`, `b and b`, `b or b` become `b`, and
//! `b and false`/`b or true` become the constant.
//!
//! Deliberately *not* applied: `x+0` (−0 + 0 = +0), `x*0` (NaN·0 and ∞·0 are NaN),
//! `x-x`, `x/x`, `0-x` (0 − 0 = +0 but −0 is wanted), and any reassociation.

use super::{Builder, Known, Rewrite};
use crate::ir::{BinaryOp, Inst, UnaryOp, Value};

/// A cheaper equivalent of `inst`, if one of the identities above applies.
pub fn simplify(inst: &Inst, b: &Builder) -> Option<Rewrite> {
    match *inst {
        Inst::Unary { op, arg } => simplify_unary(op, arg, b),
        Inst::Binary { op, lhs, rhs } => simplify_binary(op, lhs, rhs, b),
        Inst::Select {
            cond,
            then,
            otherwise,
        } => {
            if then == otherwise {
                return Some(Rewrite::Reuse(then));
            }
            if let Some(Inst::Unary {
                op: UnaryOp::Not,
                arg,
            }) = b.def(cond)
            {
                // `if not c then a else b` is `if c then b else a`, one op cheaper.
                return Some(Rewrite::Emit(Inst::Select {
                    cond: *arg,
                    then: otherwise,
                    otherwise: then,
                }));
            }
            match b.known(cond)? {
                Known::Bool(true) => Some(Rewrite::Reuse(then)),
                Known::Bool(false) => Some(Rewrite::Reuse(otherwise)),
                Known::F64(_) => None,
            }
        }
        _ => None,
    }
}

fn simplify_unary(op: UnaryOp, arg: Value, b: &Builder) -> Option<Rewrite> {
    let inner = match b.def(arg)? {
        Inst::Unary { op, arg } => Some((*op, *arg)),
        _ => None,
    };
    match (op, inner?) {
        (UnaryOp::Neg, (UnaryOp::Neg, x)) | (UnaryOp::Not, (UnaryOp::Not, x)) => {
            Some(Rewrite::Reuse(x))
        }
        (UnaryOp::Abs, (UnaryOp::Neg, x)) => Some(Rewrite::Emit(Inst::Unary {
            op: UnaryOp::Abs,
            arg: x,
        })),
        _ => None,
    }
}

fn simplify_binary(op: BinaryOp, lhs: Value, rhs: Value, b: &Builder) -> Option<Rewrite> {
    let reuse = |v| Some(Rewrite::Reuse(v));
    match op {
        BinaryOp::Mul if b.is_const(rhs, 1.0) => reuse(lhs),
        BinaryOp::Mul if b.is_const(lhs, 1.0) => reuse(rhs),
        BinaryOp::Div if b.is_const(rhs, 1.0) => reuse(lhs),
        BinaryOp::Sub if b.is_const(rhs, 0.0) => reuse(lhs),
        BinaryOp::Add if b.is_const(rhs, -0.0) => reuse(lhs),
        BinaryOp::Add if b.is_const(lhs, -0.0) => reuse(rhs),
        BinaryOp::And | BinaryOp::Or if lhs == rhs => reuse(lhs),
        BinaryOp::And | BinaryOp::Or => {
            let is_and = op == BinaryOp::And;
            // `b and true` / `b or false` is `b`; `b and false` / `b or true` is constant.
            for (k, other) in [(lhs, rhs), (rhs, lhs)] {
                if let Some(Known::Bool(c)) = b.known(k) {
                    return if c == is_and { reuse(other) } else { reuse(k) };
                }
            }
            None
        }
        _ => None,
    }
}

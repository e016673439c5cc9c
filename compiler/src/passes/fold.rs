//! Constant folding, IEEE-exact.
//!
//! An instruction whose operands are all constants is replaced by its result computed
//! with [`crate::interp::math`], the very functions the interpreter runs and the JIT
//! calls, so folding never changes a bit. Loads and stores are never folded.

use super::{Builder, Known};
use crate::interp::math;
use crate::ir::{BinaryOp, Inst, UnaryOp};

/// The constant `inst` evaluates to, if all its operands are known.
pub fn fold(inst: &Inst, b: &Builder) -> Option<Inst> {
    match *inst {
        Inst::Unary { op, arg } => match (op, b.known(arg)?) {
            (UnaryOp::Not, Known::Bool(x)) => Some(Inst::BoolConst(!x)),
            (UnaryOp::Not, Known::F64(_)) | (_, Known::Bool(_)) => None,
            (op, Known::F64(x)) => Some(Inst::Const(math::unary(op, x))),
        },
        Inst::Binary { op, lhs, rhs } => match (b.known(lhs)?, b.known(rhs)?) {
            (Known::Bool(x), Known::Bool(y)) => match op {
                BinaryOp::And => Some(Inst::BoolConst(x && y)),
                BinaryOp::Or => Some(Inst::BoolConst(x || y)),
                _ => None,
            },
            (Known::F64(x), Known::F64(y)) if !matches!(op, BinaryOp::And | BinaryOp::Or) => {
                Some(Inst::Const(math::binary(op, x, y)))
            }
            _ => None,
        },
        Inst::Cmp { op, lhs, rhs } => match (b.known(lhs)?, b.known(rhs)?) {
            (Known::F64(x), Known::F64(y)) => Some(Inst::BoolConst(math::compare(op, x, y))),
            _ => None,
        },
        Inst::Select {
            cond,
            then,
            otherwise,
        } => match (b.known(cond)?, b.known(then)?, b.known(otherwise)?) {
            (Known::Bool(c), Known::F64(t), Known::F64(e)) => {
                Some(Inst::Const(if c { t } else { e }))
            }
            _ => None,
        },
        Inst::Const(_) | Inst::BoolConst(_) | Inst::Load { .. } | Inst::Store { .. } => None,
    }
}

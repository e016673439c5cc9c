//! The IR verifier: checks that a [`Program`] obeys the contract in [`crate::ir`].
//!
//! Passes and backends assume well-formed programs; the verifier states precisely what
//! "well-formed" means and is debug-asserted after every pass. A failure is a compiler
//! bug, never a user error, so the message is for developers.

use crate::ir::{BinaryOp, Buffer, Inst, IrType, Program, UnaryOp, Value};

/// Checks SSA order, operand types, buffer offsets, side-table lengths and that no state
/// word is loaded after it has been stored in the same cycle.
pub fn verify(p: &Program) -> Result<(), String> {
    let n = p.insts.len();
    if p.spans.len() != n || p.term_of.len() != n {
        return Err(format!(
            "side tables out of step: {n} insts, {} spans, {} term_of",
            p.spans.len(),
            p.term_of.len()
        ));
    }
    if let Some((i, t)) = p
        .term_of
        .iter()
        .enumerate()
        .find(|(_, t)| **t as usize >= p.terms.len())
    {
        return Err(format!("inst {i}: term {t} out of range"));
    }
    if p.layout.state_init.len() != p.layout.state_len as usize {
        return Err("state_init length differs from state_len".into());
    }
    let mut stored_state = vec![false; p.layout.state_len as usize];
    for (i, inst) in p.insts.iter().enumerate() {
        verify_inst(p, i, inst, &mut stored_state)
            .map_err(|e| format!("inst {i} {inst:?}: {e}"))?;
    }
    for named in &p.named {
        if let Some(v) = named
            .values
            .iter()
            .find(|v| v.0 as usize >= n || p.insts[v.0 as usize].ty().is_none())
        {
            return Err(format!(
                "named `{}` refers to {v:?}, not a value",
                named.name
            ));
        }
    }
    Ok(())
}

/// The type of `v` as seen from instruction `at`, or an error if it is not defined yet.
fn arg_ty(p: &Program, at: usize, v: Value) -> Result<IrType, String> {
    let i = v.0 as usize;
    if i >= at {
        return Err(format!("uses {v:?} before it is defined"));
    }
    p.insts[i]
        .ty()
        .ok_or_else(|| format!("uses {v:?}, which is a store"))
}

/// Checks that operand `v` of instruction `at` is an earlier value of type `want`.
///
/// Every operand of every kernel goes through here, so the test is inline and the
/// message is built out of line, only for a failure.
#[inline]
fn expect(p: &Program, at: usize, v: Value, want: IrType) -> Result<(), String> {
    let i = v.0 as usize;
    if i < at && p.insts.get(i).and_then(Inst::ty) == Some(want) {
        Ok(())
    } else {
        Err(expect_failure(p, at, v, want))
    }
}

/// The message of a failed [`expect`].
#[cold]
#[inline(never)]
fn expect_failure(p: &Program, at: usize, v: Value, want: IrType) -> String {
    match arg_ty(p, at, v) {
        Ok(got) => format!("{v:?} is {got:?}, expected {want:?}"),
        Err(e) => e,
    }
}

fn check_offset(p: &Program, buf: Buffer, offset: u32) -> Result<(), String> {
    let len = match buf {
        Buffer::Input => p.layout.input_len,
        Buffer::State => p.layout.state_len,
        Buffer::Output => p.layout.output_len,
    };
    if offset < len {
        Ok(())
    } else {
        Err(format!(
            "offset {offset} outside {buf:?} buffer of {len} words"
        ))
    }
}

fn verify_inst(p: &Program, i: usize, inst: &Inst, stored: &mut [bool]) -> Result<(), String> {
    use IrType::{Bool, F64};
    match *inst {
        Inst::Const(_) | Inst::BoolConst(_) => Ok(()),
        Inst::Load { buf, offset } => {
            if buf == Buffer::Output {
                return Err("loads from the write-only output buffer".into());
            }
            check_offset(p, buf, offset)?;
            if buf == Buffer::State && stored.get(offset as usize).copied().unwrap_or(false) {
                return Err(format!("loads state word {offset} after storing it"));
            }
            Ok(())
        }
        Inst::Unary { op, arg } => expect(p, i, arg, if op == UnaryOp::Not { Bool } else { F64 }),
        Inst::Binary { op, lhs, rhs } => {
            let t = if matches!(op, BinaryOp::And | BinaryOp::Or) {
                Bool
            } else {
                F64
            };
            expect(p, i, lhs, t)?;
            expect(p, i, rhs, t)
        }
        Inst::Cmp { lhs, rhs, .. } => {
            expect(p, i, lhs, F64)?;
            expect(p, i, rhs, F64)
        }
        Inst::Select {
            cond,
            then,
            otherwise,
        } => {
            expect(p, i, cond, Bool)?;
            expect(p, i, then, F64)?;
            expect(p, i, otherwise, F64)
        }
        Inst::Store { buf, offset, value } => {
            if buf == Buffer::Input {
                return Err("stores to the read-only input buffer".into());
            }
            check_offset(p, buf, offset)?;
            expect(p, i, value, F64)?;
            if buf == Buffer::State {
                if let Some(s) = stored.get_mut(offset as usize) {
                    *s = true;
                }
            }
            Ok(())
        }
    }
}

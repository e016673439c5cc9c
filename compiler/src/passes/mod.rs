//! Optimisation passes over the scalar IR, all of which preserve results bit for bit.
//!
//! One forward sweep ([`rewrite`]) rebuilds the instruction list: each instruction has
//! its operands renamed, is then constant-folded ([`fold`]), algebraically simplified
//! ([`simplify`]) and hash-consed ([`cse`]). A backward sweep ([`dce`]) then drops
//! everything no store depends on. [`optimize`] runs both once (which is a fixed point) and keeps
//! the side tables (`spans`, `term_of`, `named`) in step by renumbering values.
//! [`schedule`] then puts the optimised program in demand order for the backends.

pub mod cse;
pub mod dce;
pub mod fold;
pub mod schedule;
pub mod simplify;

use crate::ir::{Inst, Program, Value};
use servolaw_lang::span::Span;

/// A value whose result is known at compile time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Known {
    F64(f64),
    Bool(bool),
}

/// What one rewrite step decided for an instruction.
#[derive(Clone, Copy, Debug)]
pub enum Rewrite {
    /// Use this already-emitted value instead.
    Reuse(Value),
    /// Emit this instruction instead.
    Emit(Inst),
}

/// The instruction list being rebuilt by [`rewrite`], with what is known about it.
pub struct Builder {
    pub insts: Vec<Inst>,
    pub spans: Vec<Span>,
    pub term_of: Vec<u32>,
    cse: cse::Table,
}

impl Builder {
    /// The compile-time value of `v`, if it is a constant.
    pub fn known(&self, v: Value) -> Option<Known> {
        match self.insts.get(v.0 as usize)? {
            Inst::Const(c) => Some(Known::F64(*c)),
            Inst::BoolConst(b) => Some(Known::Bool(*b)),
            _ => None,
        }
    }

    /// Whether `v` is the `f64` constant with exactly the bits of `c`.
    pub fn is_const(&self, v: Value, c: f64) -> bool {
        matches!(self.known(v), Some(Known::F64(x)) if x.to_bits() == c.to_bits())
    }

    /// The instruction that defines `v`.
    pub fn def(&self, v: Value) -> Option<&Inst> {
        self.insts.get(v.0 as usize)
    }

    fn push(&mut self, inst: Inst, span: Span, term: u32) -> Value {
        let v = Value(self.insts.len() as u32);
        self.insts.push(inst);
        self.spans.push(span);
        self.term_of.push(term);
        v
    }
}

/// Renames every operand of `inst` through `map` (old value → new value).
fn rename(inst: Inst, map: &[Value]) -> Inst {
    let m = |v: Value| map.get(v.0 as usize).copied().unwrap_or(v);
    match inst {
        Inst::Unary { op, arg } => Inst::Unary { op, arg: m(arg) },
        Inst::Binary { op, lhs, rhs } => Inst::Binary {
            op,
            lhs: m(lhs),
            rhs: m(rhs),
        },
        Inst::Cmp { op, lhs, rhs } => Inst::Cmp {
            op,
            lhs: m(lhs),
            rhs: m(rhs),
        },
        Inst::Select {
            cond,
            then,
            otherwise,
        } => Inst::Select {
            cond: m(cond),
            then: m(then),
            otherwise: m(otherwise),
        },
        Inst::Store { buf, offset, value } => Inst::Store {
            buf,
            offset,
            value: m(value),
        },
        Inst::Const(_) | Inst::BoolConst(_) | Inst::Load { .. } => inst,
    }
}

/// Applies `map` to the `named` side table; entries with a dropped word (`None`) are
/// removed, since a value no store needs has no run-time value to trace.
fn rename_named(p: &mut Program, map: &[Option<Value>]) {
    p.named.retain_mut(|n| {
        let renamed: Option<Vec<Value>> = n
            .values
            .iter()
            .map(|v| map.get(v.0 as usize).copied().flatten())
            .collect();
        match renamed {
            Some(values) => {
                n.values = values;
                true
            }
            None => false,
        }
    });
}

/// Folds and simplifies `inst` until neither applies, so that what is emitted is already
/// in normal form and one sweep reaches the fixed point. Returns the outcome and whether
/// it differs from `inst`.
fn settle(mut inst: Inst, b: &Builder) -> (Rewrite, bool) {
    // Every step replaces the instruction by a constant, by an earlier value, or by one
    // that looks one definition further up (`abs(-x)`, `select(not c, …)`), whose
    // operand was itself settled when it was emitted; so the chain is short. The bound
    // only guards against a future identity that undoes another.
    for step in 0..8 {
        if let Some(k) = fold::fold(&inst, b) {
            inst = k;
            continue;
        }
        return match simplify::simplify(&inst, b) {
            Some(Rewrite::Emit(k)) => {
                inst = k;
                continue;
            }
            Some(reuse) => (reuse, true),
            None => (Rewrite::Emit(inst), step > 0),
        };
    }
    (Rewrite::Emit(inst), true)
}

/// The forward sweep: fold, simplify and hash-cons every instruction. Returns the new
/// program and whether anything changed.
pub fn rewrite(mut p: Program) -> (Program, bool) {
    let n = p.insts.len();
    let mut b = Builder {
        insts: Vec::with_capacity(n),
        spans: Vec::with_capacity(n),
        term_of: Vec::with_capacity(n),
        cse: cse::Table::with_capacity(n),
    };
    let mut map: Vec<Value> = Vec::with_capacity(n);
    let mut changed = false;
    for i in 0..n {
        let inst = rename(p.insts[i], &map);
        let (step, rewritten) = settle(inst, &b);
        changed |= rewritten;
        let v = match step {
            Rewrite::Reuse(v) => v,
            Rewrite::Emit(inst) => {
                let next = Value(b.insts.len() as u32);
                match b.cse.intern(&inst, next) {
                    Some(v) => {
                        changed = true;
                        v
                    }
                    None => {
                        let span = p.spans.get(i).copied().unwrap_or_default();
                        let term = p.term_of.get(i).copied().unwrap_or(0);
                        b.push(inst, span, term)
                    }
                }
            }
        };
        map.push(v);
    }
    let opt_map: Vec<Option<Value>> = map.iter().map(|v| Some(*v)).collect();
    rename_named(&mut p, &opt_map);
    p.insts = b.insts;
    p.spans = b.spans;
    p.term_of = b.term_of;
    (p, changed)
}

/// Checks the contract after a pass in debug builds.
fn debug_verify(p: &Program, pass: &str) {
    if cfg!(debug_assertions) {
        if let Err(e) = crate::verify::verify(p) {
            panic!("IR invalid after {pass} on `{}`: {e}", p.name);
        }
    }
}

/// Runs all passes to a fixed point. The result computes the same bits as `p` for
/// every input (any NaN standing for any NaN) and has the same stores in the same
/// order.
///
/// One rewrite sweep and one DCE reach the fixed point: [`rewrite`] settles every
/// instruction before it is interned, so nothing it emits can be folded, simplified or
/// merged again, and DCE renumbers the survivors in order, which keeps distinct keys
/// distinct and definitions unchanged. Debug builds check this with a second round.
pub fn optimize(p: Program) -> Program {
    let (q, _) = rewrite(p);
    debug_verify(&q, "rewrite");
    let (q, _) = dce::dce(q);
    debug_verify(&q, "dce");
    if cfg!(debug_assertions) {
        let (again, changed_rw) = rewrite(q.clone());
        let (_, changed_dce) = dce::dce(again);
        assert!(
            !changed_rw && !changed_dce,
            "optimising `{}` did not reach a fixed point in one round",
            q.name
        );
    }
    q
}

//! Common-subexpression elimination by hash-consing.
//!
//! Every pure instruction is interned under a key of its opcode and (already renamed)
//! operands; a second instruction with the same key reuses the first one's value.
//! Constants are keyed by their bits, so `-0.0` and `0.0` stay distinct and NaNs with
//! different payloads are not merged. Commutative operations are keyed with sorted
//! operands. Loads are pure within a cycle because every state load precedes any store
//! to that word; stores are never merged.

use crate::ir::{BinaryOp, Buffer, CmpOp, Inst, UnaryOp, Value};
use rustc_hash::FxHashMap;
use std::collections::hash_map::Entry;

/// The identity of a pure instruction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Key {
    Const(u64),
    Bool(bool),
    Load(Buffer, u32),
    Unary(UnaryOp, Value),
    Binary(BinaryOp, Value, Value),
    Cmp(CmpOp, Value, Value),
    Select(Value, Value, Value),
}

/// Whether swapping the operands of `op` gives the same result (any NaN for any NaN).
fn commutative(op: BinaryOp) -> bool {
    matches!(
        op,
        BinaryOp::Add
            | BinaryOp::Mul
            | BinaryOp::Min
            | BinaryOp::Max
            | BinaryOp::And
            | BinaryOp::Or
    )
}

fn key(inst: &Inst) -> Option<Key> {
    Some(match *inst {
        Inst::Const(c) => Key::Const(c.to_bits()),
        Inst::BoolConst(b) => Key::Bool(b),
        Inst::Load { buf, offset } => Key::Load(buf, offset),
        Inst::Unary { op, arg } => Key::Unary(op, arg),
        Inst::Binary { op, lhs, rhs } if commutative(op) => {
            Key::Binary(op, lhs.min(rhs), lhs.max(rhs))
        }
        Inst::Binary { op, lhs, rhs } => Key::Binary(op, lhs, rhs),
        Inst::Cmp {
            op: op @ (CmpOp::Eq | CmpOp::Ne),
            lhs,
            rhs,
        } => Key::Cmp(op, lhs.min(rhs), lhs.max(rhs)),
        Inst::Cmp { op, lhs, rhs } => Key::Cmp(op, lhs, rhs),
        Inst::Select {
            cond,
            then,
            otherwise,
        } => Key::Select(cond, then, otherwise),
        Inst::Store { .. } => return None,
    })
}

/// The interned instructions of the program being rebuilt.
///
/// Keys are a few small integers, hashed with FxHash: SipHash's resistance to chosen
/// collisions buys nothing here (the keys come from our own lowering) and cost a third
/// of the optimiser's time.
#[derive(Debug, Default)]
pub struct Table {
    seen: FxHashMap<Key, Value>,
}

impl Table {
    /// A table sized for about `n` distinct instructions, so it never rehashes while
    /// one program is rebuilt.
    pub fn with_capacity(n: usize) -> Table {
        Table {
            seen: FxHashMap::with_capacity_and_hasher(n, Default::default()),
        }
    }

    /// Forgets every instruction, keeping the memory for the next program.
    pub fn clear(&mut self) {
        self.seen.clear();
    }

    /// The value of an earlier instruction equal to `inst`, if any; otherwise records
    /// that `inst` will be the value `next` and returns `None`. One hash and one probe
    /// per instruction.
    pub fn intern(&mut self, inst: &Inst, next: Value) -> Option<Value> {
        match self.seen.entry(key(inst)?) {
            Entry::Occupied(e) => Some(*e.get()),
            Entry::Vacant(e) => {
                e.insert(next);
                None
            }
        }
    }
}

//! Demand-order scheduling for the backends: every instruction moves to just before
//! the first store that needs it, and a read-only input is loaded again where it is
//! used instead of being kept in a register from its first use.
//!
//! Lowering emits a term's loads first and its arithmetic after, and loads a call's
//! state where the call is; so a state word loaded at the top stays live until the end
//! of the cycle, and so does every input read twice. A register allocator then spends
//! most of its time splitting and spilling those long live ranges, and the kernel
//! reloads them from the stack.
//!
//! This pass walks the stores in order and, for each, emits the not yet emitted
//! instructions its value depends on, depth first, operands left to right, then the
//! store. An operand that is an input load emitted more than [`REMAT_DISTANCE`]
//! instructions earlier is loaded again instead (the input buffer is read-only, so
//! every copy reads the same bits). Values are computed in the same way from the same
//! operands, only later, so results are bit for bit the same; the stores keep their
//! order. The one ordering constraint beyond SSA is the IR's "every load of a state
//! word before any store to it": before a store to state word `w`, every load of `w`
//! is emitted.
//!
//! The result is no longer hash-consed (the input loads are repeated), so this runs
//! after [`super::optimize`], never before it.

use crate::ir::{Buffer, Inst, Program, Value};
use servolaw_lang::span::Span;

/// How many instructions back an input load may be and still be reused; beyond this
/// the input is loaded again.
pub const REMAT_DISTANCE: usize = 0;

/// Reorders `p` in demand order (see the module docs). Instructions no store needs
/// (there are none after DCE) keep their place relative to the stores.
pub fn schedule(mut p: Program) -> Program {
    let n = p.insts.len();
    let mut state_loads: Vec<Vec<u32>> = vec![Vec::new(); p.layout.state_len as usize];
    let mut used = vec![false; n];
    for (i, inst) in p.insts.iter().enumerate() {
        if let Inst::Load {
            buf: Buffer::State,
            offset,
        } = *inst
        {
            if let Some(l) = state_loads.get_mut(offset as usize) {
                l.push(i as u32);
            }
        }
        for a in inst.args() {
            if let Some(u) = used.get_mut(a.0 as usize) {
                *u = true;
            }
        }
    }
    let mut s = Scheduler {
        old: &p,
        latest: vec![None; n],
        first: vec![None; n],
        insts: Vec::with_capacity(n),
        spans: Vec::with_capacity(n),
        term_of: Vec::with_capacity(n),
        stack: Vec::new(),
    };
    for (i, (inst, used)) in p.insts.iter().zip(&used).enumerate() {
        match *inst {
            Inst::Store {
                buf: Buffer::State,
                offset,
                ..
            } => {
                for &l in state_loads.get(offset as usize).into_iter().flatten() {
                    s.place(l);
                }
                s.place(i as u32);
            }
            Inst::Store { .. } => s.place(i as u32),
            _ if !used => s.place(i as u32),
            _ => {}
        }
    }
    let (insts, spans, term_of, first) = (s.insts, s.spans, s.term_of, s.first);
    p.insts = insts;
    p.spans = spans;
    p.term_of = term_of;
    super::rename_named(&mut p, &first);
    p
}

/// The program being rebuilt in demand order.
struct Scheduler<'a> {
    old: &'a Program,
    /// Per old instruction: its most recent copy in the new program.
    latest: Vec<Option<Value>>,
    /// Per old instruction: its first copy (what `named` refers to).
    first: Vec<Option<Value>>,
    insts: Vec<Inst>,
    spans: Vec<Span>,
    term_of: Vec<u32>,
    /// Work stack of (old instruction, operands already visited, length of the new
    /// program when it was pushed); kept to reuse its memory across stores.
    stack: Vec<(u32, u8, usize)>,
}

impl Scheduler<'_> {
    /// Emits `root` after everything it depends on that is not emitted yet, operands
    /// left to right (an explicit stack: cones can be thousands of instructions deep).
    fn place(&mut self, root: u32) {
        if self.latest[root as usize].is_some() {
            return;
        }
        self.stack.push((root, 0, self.insts.len()));
        while let Some(top) = self.stack.last_mut() {
            let (i, next, start) = *top;
            if let Some(a) = self.old.insts[i as usize].args().nth(next as usize) {
                top.1 += 1;
                if self.latest[a.0 as usize].is_none() {
                    let len = self.insts.len();
                    self.stack.push((a.0, 0, len));
                }
                continue;
            }
            self.stack.pop();
            if self.latest[i as usize].is_none() {
                self.emit(i, start);
            }
        }
    }

    /// Emits old instruction `i`, whose operands are all emitted, reloading inputs
    /// that were loaded before `start` (where the emission of `i`'s own cone began).
    fn emit(&mut self, i: u32, start: usize) {
        let inst = self.old.insts[i as usize];
        let mut renames = [Value(0); 3];
        for (k, a) in inst.args().enumerate() {
            renames[k] = self.operand(a, start);
        }
        let mut k = 0;
        let renamed = rename_args(inst, || {
            k += 1;
            renames[k - 1]
        });
        let v = self.push(renamed, i);
        self.latest[i as usize] = Some(v);
        self.first[i as usize].get_or_insert(v);
    }

    /// The value to use for old operand `a` here: its latest copy, or a fresh load of
    /// an input loaded more than [`REMAT_DISTANCE`] instructions before `start`.
    fn operand(&mut self, a: Value, start: usize) -> Value {
        let v = self.latest[a.0 as usize].unwrap_or(a);
        let far = (v.0 as usize) + REMAT_DISTANCE < start;
        let inst = self.old.insts[a.0 as usize];
        if far
            && matches!(
                inst,
                Inst::Load {
                    buf: Buffer::Input,
                    ..
                }
            )
        {
            let copy = self.push(inst, a.0);
            self.latest[a.0 as usize] = Some(copy);
            return copy;
        }
        v
    }

    fn push(&mut self, inst: Inst, old: u32) -> Value {
        let v = Value(self.insts.len() as u32);
        self.insts.push(inst);
        self.spans.push(
            self.old
                .spans
                .get(old as usize)
                .copied()
                .unwrap_or_default(),
        );
        self.term_of
            .push(self.old.term_of.get(old as usize).copied().unwrap_or(0));
        v
    }
}

/// `inst` with its operands, in [`Inst::args`] order, replaced by what `next` yields.
fn rename_args(inst: Inst, mut next: impl FnMut() -> Value) -> Inst {
    match inst {
        Inst::Unary { op, .. } => Inst::Unary { op, arg: next() },
        Inst::Binary { op, .. } => {
            let lhs = next();
            Inst::Binary {
                op,
                lhs,
                rhs: next(),
            }
        }
        Inst::Cmp { op, .. } => {
            let lhs = next();
            Inst::Cmp {
                op,
                lhs,
                rhs: next(),
            }
        }
        Inst::Select { .. } => {
            let cond = next();
            let then = next();
            Inst::Select {
                cond,
                then,
                otherwise: next(),
            }
        }
        Inst::Store { buf, offset, .. } => Inst::Store {
            buf,
            offset,
            value: next(),
        },
        Inst::Const(_) | Inst::BoolConst(_) | Inst::Load { .. } => inst,
    }
}

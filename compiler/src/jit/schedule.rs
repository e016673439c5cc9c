//! Where in the instruction walk each pack of a [`Plan`] is emitted, and which packs
//! cannot be emitted at all.
//!
//! The translator walks the IR in order. A pair of input words is loaded at its first
//! use and a pair of state words at its first load; any other pack is emitted once
//! both of its lanes' positions are reached *and* every pack it reads from has been
//! emitted — possibly later than its lanes, when it gathers a lane of a pack further
//! down (a matrix row's products paired along the row, gathered by row pairs).
//!
//! A pack is undone (its lanes become scalars again) when a scalar instruction or a
//! store would read one of its lanes before that position, or when packs read each
//! other in a cycle; undoing one can expose another, so this repeats.

use super::slp::{Lane, Operand, PackId, Plan, StoreRole};
use crate::ir::{Buffer, Inst, Program, Value};

/// Rounds of undoing before every pack is given up.
const ROUNDS: usize = 16;

/// Fills in `plan`'s store roles and emission positions, undoing what cannot be
/// emitted in order.
pub(super) fn schedule(p: &Program, plan: &mut Plan) {
    for _ in 0..ROUNDS {
        plan.assign_stores(p);
        let undo = match positions(p, plan) {
            Ok((at, order)) => {
                let late = late_readers(p, plan, &at);
                if late.is_empty() {
                    plan.set_positions(at, &order);
                    return;
                }
                late
            }
            Err(cycle) => vec![cycle],
        };
        for id in undo {
            plan.undo(id);
        }
    }
    plan.undo_all();
    plan.assign_stores(p);
    plan.set_positions(vec![None; plan.pack_count()], &[]);
}

/// Whether pack `id` is a pair of input words, loaded at first use with no
/// prerequisites.
fn lazy(p: &Program, plan: &Plan, id: PackId) -> bool {
    plan.lanes(id).is_some_and(|[a, _]| {
        matches!(
            p.insts[a.0 as usize],
            Inst::Load {
                buf: Buffer::Input,
                ..
            }
        )
    })
}

/// The packs pack `id` reads lanes of (lazy input pairs excluded): at most two per
/// operand.
fn reads(p: &Program, plan: &Plan, id: PackId) -> Vec<PackId> {
    let Some([a, _]) = plan.lanes(id) else {
        return Vec::new();
    };
    // A lane read through a splat or gather; input words are reloaded, not read.
    let source = |v: Value| {
        plan.lane(v)
            .filter(|l| !is_input(p, v) && !lazy(p, plan, l.pack))
            .map(|l| l.pack)
    };
    let mut out = Vec::with_capacity(4);
    for k in 0..p.insts[a.0 as usize].args().count() {
        match plan.operand(p, id, k) {
            Some(Operand::Pack(q)) if !lazy(p, plan, q) => out.push(q),
            Some(Operand::Splat(x)) => out.extend(source(x)),
            Some(Operand::Gather(x, y)) => out.extend(source(x).into_iter().chain(source(y))),
            _ => {}
        }
    }
    out
}

/// Whether `v` is an input word (a scalar user reloads it rather than extracting it).
fn is_input(p: &Program, v: Value) -> bool {
    matches!(
        p.insts.get(v.0 as usize),
        Some(Inst::Load {
            buf: Buffer::Input,
            ..
        })
    )
}

/// Emission positions and order: the position of every pack (`None` for lazy input
/// pairs and undone packs) and all packs with each after those it reads; or a pack
/// that takes part in a cycle.
type Positions = (Vec<Option<usize>>, Vec<PackId>);

fn positions(p: &Program, plan: &Plan) -> Result<Positions, PackId> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Open,
        Done,
    }
    let n = plan.pack_count();
    let mut at: Vec<Option<usize>> = vec![None; n];
    let mut order: Vec<PackId> = Vec::with_capacity(n);
    let mut mark = vec![Mark::New; n];
    for root in 0..n as PackId {
        if mark[root as usize] != Mark::New || plan.lanes(root).is_none() {
            continue;
        }
        // Depth-first without recursion: a pack is placed after everything it reads.
        // Each entry: a pack, what it reads, and how many of those are still to visit.
        let mut stack: Vec<(PackId, Vec<PackId>, usize)> = Vec::new();
        let r = reads(p, plan, root);
        let k = r.len();
        stack.push((root, r, k));
        mark[root as usize] = Mark::Open;
        while let Some((id, read, pending)) = stack.last_mut() {
            let id = *id;
            if *pending > 0 {
                *pending -= 1;
                let q = read[*pending];
                match mark[q as usize] {
                    Mark::New => {
                        mark[q as usize] = Mark::Open;
                        let r = reads(p, plan, q);
                        let k = r.len();
                        stack.push((q, r, k));
                    }
                    Mark::Open => return Err(id),
                    Mark::Done => {}
                }
                continue;
            }
            let (_, read, _) = stack.pop().expect("the stack is not empty");
            mark[id as usize] = Mark::Done;
            order.push(id);
            at[id as usize] = own_position(p, plan, id).map(|own| {
                read.iter()
                    .filter_map(|&q| at[q as usize])
                    .fold(own, usize::max)
            });
        }
    }
    Ok((at, order))
}

/// Where pack `id` could be emitted on its own account: a state pair at its first
/// load (a word may be stored after its load), anything else at its later lane.
fn own_position(p: &Program, plan: &Plan, id: PackId) -> Option<usize> {
    if lazy(p, plan, id) {
        return None;
    }
    let [a, b] = plan.lanes(id)?;
    let (a, b) = (a.0 as usize, b.0 as usize);
    Some(match p.insts[a] {
        Inst::Load { .. } => a.min(b),
        _ => a.max(b),
    })
}

/// Packs a scalar instruction or a store reads before the pack is emitted.
fn late_readers(p: &Program, plan: &Plan, at: &[Option<usize>]) -> Vec<PackId> {
    let mut late = Vec::new();
    for (i, inst) in p.insts.iter().enumerate() {
        if plan.lane(Value(i as u32)).is_some() {
            continue;
        }
        let reader = match plan.store_role(i) {
            StoreRole::Deferred => continue,
            StoreRole::Pair { pack, .. } => {
                if at[pack as usize].is_some_and(|e| e >= i) {
                    late.push(pack);
                }
                continue;
            }
            StoreRole::Scalar => i,
        };
        for x in inst.args() {
            let Some(Lane { pack, .. }) = plan.lane(x) else {
                continue;
            };
            if is_input(p, x) {
                continue;
            }
            if at[pack as usize].is_none_or(|e| e >= reader) {
                late.push(pack);
            }
        }
    }
    late
}

//! Dead-code elimination: the roots are the stores, everything else must feed one.

use crate::ir::{Inst, Program, Value};

/// Removes every instruction no store depends on and renumbers the rest. Returns the
/// new program and whether anything was removed.
pub fn dce(mut p: Program) -> (Program, bool) {
    let n = p.insts.len();
    let mut live = vec![false; n];
    for i in (0..n).rev() {
        if matches!(p.insts[i], Inst::Store { .. }) {
            live[i] = true;
        }
        if live[i] {
            for a in p.insts[i].args() {
                if let Some(l) = live.get_mut(a.0 as usize) {
                    *l = true;
                }
            }
        }
    }
    if live.iter().all(|l| *l) {
        return (p, false);
    }
    let mut map: Vec<Option<Value>> = vec![None; n];
    let mut next = 0u32;
    for (i, l) in live.iter().enumerate() {
        if *l {
            map[i] = Some(Value(next));
            next += 1;
        }
    }
    let renames = dense(&map);
    let old = std::mem::take(&mut p.insts);
    p.insts = old
        .into_iter()
        .zip(&live)
        .filter(|(_, l)| **l)
        .map(|(inst, _)| super::rename(inst, &renames))
        .collect();
    p.spans = filter(&p.spans, &live);
    p.term_of = filter(&p.term_of, &live);
    super::rename_named(&mut p, &map);
    (p, true)
}

/// `map` with dead entries pointing at themselves (never read for live instructions).
fn dense(map: &[Option<Value>]) -> Vec<Value> {
    map.iter()
        .enumerate()
        .map(|(i, v)| v.unwrap_or(Value(i as u32)))
        .collect()
}

fn filter<T: Copy>(xs: &[T], live: &[bool]) -> Vec<T> {
    xs.iter()
        .zip(live)
        .filter(|(_, l)| **l)
        .map(|(x, _)| *x)
        .collect()
}

//! The cost of each branch of an `if`, found in the optimised program.
//!
//! Conditionals are selects: both arms are computed every cycle, so the cycle's cost
//! (the worst case) is the program total, which already includes both. The report
//! still says what each arm costs on its own: the operations that exist only to feed
//! that arm's operand of the `if`'s selects (shared subexpressions belong to neither).

use crate::counts::{OpCounts, OpKind};
use crate::ir::{Inst, Program};
use serde::Serialize;
use servolaw_lang::span::{SourceMap, Span};

/// What one `if … then … else …` costs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BranchCost {
    pub text: String,
    pub line: usize,
    pub col: usize,
    /// Operations used only by the `then` arm.
    pub then: OpCounts,
    /// Operations used only by the `else` arm.
    pub otherwise: OpCounts,
    /// Selects (and their conditions' own operations are counted where they stand).
    pub selects: u64,
    /// Both arms and the selects: what the `if` adds to every cycle.
    pub worst_case: OpCounts,
}

/// The branch costs of the `if`s whose spans are `conditionals` (from lowering); an
/// `if` whose selects were folded away is left out.
pub fn branches(p: &Program, conditionals: &[Span], map: &SourceMap) -> Vec<BranchCost> {
    let mut uses = vec![0u32; p.insts.len()];
    for inst in &p.insts {
        for a in inst.args() {
            uses[a.0 as usize] += 1;
        }
    }
    let mut out = Vec::new();
    let mut seen = Vec::new();
    for span in conditionals {
        if seen.contains(span) {
            continue;
        }
        seen.push(*span);
        let selects: Vec<usize> = (0..p.insts.len())
            .filter(|&i| matches!(p.insts[i], Inst::Select { .. }) && p.spans[i] == *span)
            .collect();
        if selects.is_empty() {
            continue;
        }
        let arm = |pick: fn(&Inst) -> Option<u32>| exclusive_cost(p, &uses, &selects, pick);
        let then = arm(|i| match i {
            Inst::Select { then, .. } => Some(then.0),
            _ => None,
        });
        let otherwise = arm(|i| match i {
            Inst::Select { otherwise, .. } => Some(otherwise.0),
            _ => None,
        });
        let mut worst_case = then;
        worst_case += otherwise;
        worst_case.select += selects.len() as u64;
        let (line, col) = map.line_col(span.file, span.start);
        let text: Vec<&str> = map.snippet(*span).split_whitespace().collect();
        out.push(BranchCost {
            text: text.join(" "),
            line,
            col,
            then,
            otherwise,
            selects: selects.len() as u64,
            worst_case,
        });
    }
    out
}

/// Counts the instructions all of whose uses lead only into the picked operand of the
/// given selects. One backward pass suffices because arguments precede their users.
fn exclusive_cost(
    p: &Program,
    uses: &[u32],
    selects: &[usize],
    pick: fn(&Inst) -> Option<u32>,
) -> OpCounts {
    let mut exclusive_uses = vec![0u32; p.insts.len()];
    for &s in selects {
        if let Some(v) = pick(&p.insts[s]) {
            exclusive_uses[v as usize] += 1;
        }
    }
    let mut counts = OpCounts::default();
    for i in (0..p.insts.len()).rev() {
        if uses[i] == 0 || exclusive_uses[i] != uses[i] {
            continue;
        }
        if let Some(kind) = OpKind::of(&p.insts[i]) {
            counts.bump(kind);
        }
        for a in p.insts[i].args() {
            exclusive_uses[a.0 as usize] += 1;
        }
    }
    counts
}

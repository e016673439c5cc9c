//! The op-count report as people and tools read it: rows like the note's table on its
//! page 30 (one per source term, merged by label), totals, the budget, estimated time on
//! each target profile against the servo period, and interface words.

use crate::counts::{OpCounts, TermCounts};
use crate::pipeline::Compiled;
use crate::target::{estimate, Target};
use serde::Serialize;
use std::fmt::Write;

/// One row of the report: a term label and its counts, at the first place it occurs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    pub label: String,
    pub text: String,
    pub line: usize,
    pub col: usize,
    #[serde(flatten)]
    pub counts: OpCounts,
}

/// The time a law takes on one target, against its servo period.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TargetTime {
    pub name: String,
    pub cycles: f64,
    pub seconds: f64,
    pub period_s: f64,
    pub ok: bool,
}

/// Rows with any operations, terms with the same label merged (a `///` label shared by
/// several `let`s makes one row, as the note groups "matrix mult. by S and S′").
pub fn rows(terms: &[TermCounts]) -> Vec<Row> {
    let mut rows: Vec<Row> = Vec::new();
    for t in terms.iter().filter(|t| t.counts.ops() > 0) {
        if let Some(r) = rows.iter_mut().find(|r| r.label == t.label) {
            r.counts += t.counts;
        } else {
            rows.push(Row {
                label: t.label.clone(),
                text: t.text.clone(),
                line: t.line,
                col: t.col,
                counts: t.counts,
            });
        }
    }
    rows
}

/// Estimated time per cycle on each of `targets`.
pub fn target_times(c: &Compiled, targets: &[&Target]) -> Vec<TargetTime> {
    let period = 1.0 / c.law.rate_hz;
    targets
        .iter()
        .map(|t| {
            let (cycles, seconds) = estimate(&c.report.total, t);
            TargetTime {
                name: t.name.to_string(),
                cycles,
                seconds,
                period_s: period,
                ok: seconds <= period,
            }
        })
        .collect()
}

/// The JSON report of `servolaw ops`.
pub fn json(c: &Compiled, targets: &[&Target]) -> serde_json::Value {
    let sizes: serde_json::Map<String, serde_json::Value> = c
        .law
        .sizes
        .iter()
        .map(|(k, v)| (k.clone(), (*v).into()))
        .collect();
    serde_json::json!({
        "law": c.law.name,
        "sizes": sizes,
        "rate_hz": c.law.rate_hz,
        "total": c.report.total,
        "terms": rows(&c.report.terms),
        "budget": c.budget,
        "conditionals": c.branches,
        "targets": target_times(c, targets),
        "interface_words": c.interface,
    })
}

/// The text report of `servolaw ops`.
pub fn text(c: &Compiled, targets: &[&Target]) -> String {
    let mut s = String::new();
    let sizes: Vec<String> = c
        .law
        .sizes
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect();
    let _ = writeln!(
        s,
        "law {} ({}; {} Hz)\n",
        c.law.name,
        if sizes.is_empty() {
            "no sizes".into()
        } else {
            sizes.join(", ")
        },
        c.law.rate_hz
    );
    let cols = ["mul", "add", "div", "sqrt", "trans", "cmp", "sel"];
    let _ = write!(s, "{:<46} {:>8}", "term", "line:col");
    for h in cols {
        let _ = write!(s, " {h:>5}");
    }
    s.push('\n');
    let put = |s: &mut String, label: &str, at: &str, k: &OpCounts| {
        let _ = write!(s, "{:<46} {:>8}", clip(label, 46), at);
        for v in [
            k.mul,
            k.add,
            k.div,
            k.sqrt,
            k.transcendental,
            k.cmp,
            k.select,
        ] {
            let _ = write!(s, " {v:>5}");
        }
        s.push('\n');
    };
    for r in rows(&c.report.terms) {
        put(
            &mut s,
            &r.label,
            &format!("{}:{}", r.line, r.col),
            &r.counts,
        );
    }
    put(&mut s, "TOTAL", "", &c.report.total);
    for b in &c.branches {
        let _ = writeln!(
            s,
            "\nif at {}:{} `{}`: then {}; else {}; {} selects — both arms run every cycle (worst case: {})",
            b.line,
            b.col,
            clip(&b.text, 40),
            crate::budget::describe(&b.then),
            crate::budget::describe(&b.otherwise),
            b.selects,
            crate::budget::describe(&b.worst_case)
        );
    }
    if let Some(b) = &c.budget {
        let _ = writeln!(s, "\nbudget {}: uses {} (ok)", b.declared, b.used);
    }
    s.push('\n');
    for t in target_times(c, targets) {
        let _ = writeln!(
            s,
            "{:<8} {:>9.0} cycles  {:>10}  of a {} period  {}",
            t.name,
            t.cycles,
            crate::budget::duration(t.seconds),
            crate::budget::duration(t.period_s),
            if t.ok { "fits" } else { "DOES NOT FIT" }
        );
    }
    let w = &c.interface;
    let _ = writeln!(
        s,
        "\ninterface words per cycle: Planning → Execution {}, World Modeling → Execution {} ({} feedback every cycle), Execution → plant {}",
        w.planning_to_execution, w.world_model_to_execution, w.world_model_every_cycle, w.execution_to_plant
    );
    s
}

fn clip(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(n - 1).collect();
        t.push('…');
        t
    }
}

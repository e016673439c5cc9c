//! Spaces: on a 6-joint arm joint and task vectors have the same shape, so every value
//! also carries the space it lives in (see [`crate::types::Ty`]). Values in different
//! spaces may not be added, compared, selected between or assigned to each other.

use super::Cx;
use crate::checked::TExpr;
use crate::diagnostic::Diagnostic;
use crate::span::Span;
use crate::types::{Space, Ty};

/// The unified (rows, cols) spaces of two values, or the first pair that disagrees.
pub fn unify(a: &Ty, b: &Ty) -> Result<(Space, Space), (Space, Space)> {
    let rows = a.rows.unify(b.rows).ok_or((a.rows, b.rows))?;
    let cols = a.cols.unify(b.cols).ok_or((a.cols, b.cols))?;
    Ok((rows, cols))
}

/// Whether a square matrix whose spaces are both `Any` (a gain, `eye`, a constant)
/// scales in place: its product keeps the space of what it multiplies.
pub fn in_place(t: &Ty) -> bool {
    t.rows == Space::Any && t.cols == Space::Any && t.shape.rows() == t.shape.cols()
}

/// A hint for the usual mistake: mixing joint and task space without the Jacobian.
fn hint(a: Space, b: Space) -> Option<&'static str> {
    match (a, b) {
        (Space::Joint, Space::Task) | (Space::Task, Space::Joint) => Some(
            "map task-space values to joint space with `J'` (and joint to task with `J`) first",
        ),
        (Space::Motor, _) | (_, Space::Motor) => {
            Some("motor-space values only mix with motor-space values")
        }
        _ => None,
    }
}

impl Cx<'_> {
    /// The span of the operator `op` written between two operands.
    pub fn op_span(&self, lhs: Span, rhs: Span, op: &str) -> Span {
        let text = self
            .map
            .files()
            .get(lhs.file.0 as usize)
            .map_or("", |f| f.text.as_str());
        let between = text.get(lhs.end as usize..rhs.start as usize).unwrap_or("");
        let mut k = 0;
        while k < between.len() {
            let rest = &between[k..];
            if rest.starts_with('#') || rest.starts_with("//") {
                k += rest.find('\n').unwrap_or(rest.len());
            } else if rest.starts_with(op) {
                let at = lhs.end as usize + k;
                return Span::new(lhs.file, at, at + op.len());
            } else {
                k += rest.chars().next().map_or(1, char::len_utf8);
            }
        }
        lhs.to(rhs)
    }

    /// Reports E0060: `what` (e.g. "add") across two spaces, at `at`, with each operand labelled.
    pub fn space_clash(
        &mut self,
        what: impl std::fmt::Display,
        at: Span,
        a: &TExpr,
        b: &TExpr,
        spaces: (Space, Space),
    ) {
        let (sa, sb) = spaces;
        let mut d = Diagnostic::error(
            "E0060",
            format!("cannot {what} values in different spaces: {sa} and {sb}"),
            at,
        )
        .with_label(format!("{sa} space vs {sb} space"))
        .with_secondary(a.span, format!("this is `{}`", a.ty))
        .with_secondary(b.span, format!("this is `{}`", b.ty));
        if let Some(h) = hint(sa, sb) {
            d = d.with_help(h);
        }
        self.error(d);
    }

    /// Reports E0061: matrix `m` applied to `x` whose space is not `m`'s input space.
    pub fn product_clash(&mut self, at: Span, m: &TExpr, x: &TExpr) {
        let mut d = Diagnostic::error(
            "E0061",
            format!(
                "this matrix maps {} space, but the value it is applied to is in {} space",
                m.ty.cols, x.ty.rows
            ),
            at,
        )
        .with_label("spaces do not chain")
        .with_secondary(m.span, format!("this is `{}`", m.ty))
        .with_secondary(x.span, format!("this is `{}`", x.ty));
        if let Some(h) = hint(m.ty.cols, x.ty.rows) {
            d = d.with_help(h);
        }
        self.error(d);
    }
}

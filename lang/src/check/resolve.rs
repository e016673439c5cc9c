//! Resolution of what is written: types (sizes bound, spaces from `@`), size variables,
//! and "did you mean" suggestions for unknown names.

use super::{Cx, Scope, Sizes};
use crate::ast::{ShapeExpr, SizeExpr, SpaceAnnot, SpaceName, TypeExpr};
use crate::diagnostic::Diagnostic;
use crate::span::Span;
use crate::types::{Shape, Space, Ty, MAX_SIZE};

/// The space an `@` annotation names.
pub fn space_of(name: SpaceName) -> Space {
    match name {
        SpaceName::Joint => Space::Joint,
        SpaceName::Task => Space::Task,
        SpaceName::Motor => Space::Motor,
        SpaceName::Any => Space::Any,
    }
}

/// Adds "did you mean `x`?" to `d` when one of `candidates` is close to `name`.
pub fn suggest<'c>(
    d: Diagnostic,
    name: &str,
    candidates: impl Iterator<Item = &'c str>,
) -> Diagnostic {
    let best = candidates
        .filter(|c| *c != name)
        .map(|c| (strsim::levenshtein(name, c), c))
        .filter(|(dist, c)| *dist <= (name.len().max(c.len()) / 3).max(1))
        .min();
    match best {
        Some((_, c)) => d.with_help(format!("did you mean `{c}`?")),
        None => d,
    }
}

/// E0029 for a size `v` above [`MAX_SIZE`] at `span`; for a size variable (`var`), a
/// note says where its value came from.
pub(super) fn size_too_large(span: Span, v: usize, var: Option<&str>) -> Diagnostic {
    let d = Diagnostic::error(
        "E0029",
        format!("a size must be at most {MAX_SIZE}, and this one is {v}"),
        span,
    )
    .with_label("size too large");
    match var {
        Some(name) => d.with_note(format!(
            "`{name}` = {v}, as bound for this check (`--dof` or `--size`, or the robot's joint count)"
        )),
        None => d,
    }
}

impl Cx<'_> {
    /// The value of size variable `name` in a body bound by `sizes`, or `None` if unbound.
    pub fn size_var(&mut self, sizes: &Sizes, name: &str) -> Option<usize> {
        match sizes {
            Sizes::Law => {
                let v = match self.options.sizes.get(name) {
                    Some(&v) => v,
                    None if name == "n" => 6,
                    None => return None,
                };
                self.used_sizes.insert(name.to_string(), v);
                Some(v)
            }
            Sizes::Fn(bound) => bound.get(name).copied(),
        }
    }

    /// A size as written, bound; reports unknown size variables.
    pub fn size(&mut self, sc: &Scope, s: &SizeExpr) -> Option<usize> {
        match s {
            SizeExpr::Lit(v, _) => usize::try_from(*v).ok(),
            SizeExpr::Var(id) => {
                let v = self.size_var(&sc.sizes, &id.name);
                if v.is_none() {
                    let d = Diagnostic::error(
                        "E0027",
                        format!("unknown size variable `{}`", id.name),
                        id.span,
                    )
                    .with_label("not bound");
                    let d = match &sc.sizes {
                        Sizes::Law => d.with_help(format!(
                            "bind it with `--size {}=VALUE` (only `n` has a default, 6)",
                            id.name
                        )),
                        Sizes::Fn(_) => {
                            d.with_help("a function's sizes are bound by its parameters' types")
                        }
                    };
                    self.error(d);
                }
                v
            }
        }
    }

    /// A size that must be at least 1 and at most [`MAX_SIZE`].
    fn positive_size(&mut self, sc: &Scope, s: &SizeExpr) -> Option<usize> {
        let v = self.size(sc, s)?;
        if v == 0 {
            self.error(
                Diagnostic::error("E0029", "a size must be at least 1", s.span())
                    .with_label("zero size"),
            );
            return None;
        }
        if v > MAX_SIZE {
            let var = match s {
                SizeExpr::Var(id) => Some(id.name.as_str()),
                SizeExpr::Lit(..) => None,
            };
            self.error(size_too_large(s.span(), v, var));
            return None;
        }
        Some(v)
    }

    /// The shape a type expression names, with its sizes bound.
    pub fn shape(&mut self, sc: &Scope, s: &ShapeExpr, span: crate::span::Span) -> Option<Shape> {
        Some(match s {
            ShapeExpr::Scalar => Shape::Scalar,
            ShapeExpr::Vec(k) => Shape::Vec {
                len: self.positive_size(sc, k)?,
            },
            ShapeExpr::Diag(k) => Shape::Diag {
                len: self.positive_size(sc, k)?,
            },
            ShapeExpr::Mat(r, c) => {
                let rows = self.positive_size(sc, r);
                let cols = self.positive_size(sc, c);
                Shape::Mat {
                    rows: rows?,
                    cols: cols?,
                }
            }
            ShapeExpr::BlockDiag(ks) => {
                if ks.is_empty() {
                    self.error(
                        Diagnostic::error("E0029", "`blockdiag` needs at least one block", span)
                            .with_label("no blocks"),
                    );
                    return None;
                }
                let blocks: Vec<Option<usize>> =
                    ks.iter().map(|k| self.positive_size(sc, k)).collect();
                let blocks = blocks.into_iter().collect::<Option<Vec<_>>>()?;
                let total: usize = blocks.iter().sum();
                if total > MAX_SIZE {
                    self.error(
                        Diagnostic::error(
                            "E0029",
                            format!("a `blockdiag` must be at most {MAX_SIZE} wide, and this one is {total}"),
                            span,
                        )
                        .with_label("blocks too large together"),
                    );
                    return None;
                }
                Shape::BlockDiag { blocks }
            }
        })
    }

    /// A type as written → [`Ty`]; the spaces are `Any` where no `@` is given.
    pub fn resolve_type(&mut self, sc: &Scope, t: &TypeExpr) -> Option<Ty> {
        let shape = self.shape(sc, &t.shape, t.span)?;
        let vectorish = matches!(shape, Shape::Scalar | Shape::Vec { .. });
        let (rows, cols) = match &t.space {
            None => (Space::Any, Space::Any),
            Some(SpaceAnnot::One(s, _)) if vectorish => (space_of(*s), Space::Any),
            Some(SpaceAnnot::One(s, _)) => (space_of(*s), space_of(*s)),
            Some(SpaceAnnot::Map { from, to, .. }) if !vectorish => {
                (space_of(*to), space_of(*from))
            }
            Some(SpaceAnnot::Map { span, .. }) => {
                self.error(
                    Diagnostic::error(
                        "E0028",
                        format!("a {shape} lives in one space; `from -> to` is for matrices"),
                        *span,
                    )
                    .with_label("a mapping annotation on a vector")
                    .with_help("write `@ SPACE`"),
                );
                return None;
            }
        };
        Some(Ty::real(shape, rows, cols))
    }
}

//! Types as written: shapes with sizes, and optional spaces after `@`.

use super::lex::{ident, integer, kw, pos as lex_pos, sym, word};
use super::{cut, In, PError, PResult};
use crate::ast::{ShapeExpr, SizeExpr, SpaceAnnot, SpaceName, TypeExpr};

/// `type = shape ("@" space ("->" space)?)?`
pub fn type_expr(i: In) -> PResult<TypeExpr> {
    let (i, start) = lex_pos(i)?;
    let (i, shape) = shape(i)?;
    let mut end = i.location_offset();
    let (i, space) = match sym("@")(i) {
        Ok((j, at)) => {
            let (j, (from, _)) = cut(space_name)(j)?;
            let (j, annot) = match sym("->")(j) {
                Ok((k, _)) => {
                    let (k, (to, _)) = cut(space_name)(k)?;
                    let span = k.extra.span(at, k.location_offset());
                    (k, SpaceAnnot::Map { from, to, span })
                }
                Err(_) => {
                    let span = j.extra.span(at, j.location_offset());
                    (j, SpaceAnnot::One(from, span))
                }
            };
            end = j.location_offset();
            (j, Some(annot))
        }
        Err(_) => (i, None),
    };
    let span = i.extra.span(start, end);
    Ok((i, TypeExpr { shape, space, span }))
}

/// `space = "joint" | "task" | "motor" | "any"`
fn space_name(i: In) -> PResult<(SpaceName, usize)> {
    let (j, (w, at)) = word(i)?;
    let name = match w.as_str() {
        "joint" => SpaceName::Joint,
        "task" => SpaceName::Task,
        "motor" => SpaceName::Motor,
        "any" => SpaceName::Any,
        _ => {
            return Err(nom::Err::Failure(PError::expected(
                at,
                "a space (`joint`, `task`, `motor` or `any`)",
            )))
        }
    };
    Ok((j, (name, at)))
}

/// `shape = "scalar" | "vec" "[" size "]" | "mat" "[" size "," size "]" | "diag" "[" size "]" | "blockdiag" "[" size ("," size)* "]"`
pub fn shape(i: In) -> PResult<ShapeExpr> {
    if let Ok((i, _)) = kw("scalar")(i) {
        return Ok((i, ShapeExpr::Scalar));
    }
    if let Ok((i, _)) = kw("vec")(i) {
        let (i, sizes) = cut(sizes)(i)?;
        return one_size(i, sizes, ShapeExpr::Vec);
    }
    if let Ok((i, _)) = kw("diag")(i) {
        let (i, sizes) = cut(sizes)(i)?;
        return one_size(i, sizes, ShapeExpr::Diag);
    }
    if let Ok((j, at)) = kw("mat")(i) {
        let (j, mut sizes) = cut(sizes)(j)?;
        if sizes.len() != 2 {
            return Err(nom::Err::Failure(PError::at(
                at,
                "E0029",
                "`mat` takes two sizes: `mat[rows, cols]`",
            )));
        }
        let c = sizes.pop();
        let r = sizes.pop();
        if let (Some(r), Some(c)) = (r, c) {
            return Ok((j, ShapeExpr::Mat(r, c)));
        }
    }
    if let Ok((i, _)) = kw("blockdiag")(i) {
        let (i, sizes) = cut(sizes)(i)?;
        return Ok((i, ShapeExpr::BlockDiag(sizes)));
    }
    let (_, at) = lex_pos(i)?;
    Err(nom::Err::Error(PError::expected(
        at,
        "a type (`scalar`, `vec[…]`, `mat[…]`, `diag[…]` or `blockdiag[…]`)",
    )))
}

/// Checks that a shape got exactly one size.
fn one_size(i: In, mut sizes: Vec<SizeExpr>, f: fn(SizeExpr) -> ShapeExpr) -> PResult<ShapeExpr> {
    match (sizes.pop(), sizes.is_empty()) {
        (Some(s), true) => Ok((i, f(s))),
        (s, _) => {
            let at = s.map_or(i.location_offset(), |s| s.span().start as usize);
            Err(nom::Err::Failure(PError::at(
                at,
                "E0029",
                "this shape takes exactly one size",
            )))
        }
    }
}

/// `sizes = "[" size ("," size)* "]"`
fn sizes(i: In) -> PResult<Vec<SizeExpr>> {
    let (mut i, _) = sym("[")(i)?;
    let mut out = Vec::new();
    loop {
        let (j, s) = cut(size)(i)?;
        out.push(s);
        match sym(",")(j) {
            Ok((k, _)) => i = k,
            Err(_) => {
                let (k, _) = cut(sym("]"))(j)?;
                return Ok((k, out));
            }
        }
    }
}

/// `size = integer | ident`
pub fn size(i: In) -> PResult<SizeExpr> {
    match integer(i) {
        Ok((j, (v, span))) => return Ok((j, SizeExpr::Lit(v, span))),
        Err(nom::Err::Failure(e)) => return Err(nom::Err::Failure(e)),
        Err(_) => {}
    }
    match ident(i) {
        Ok((j, id)) => Ok((j, SizeExpr::Var(id))),
        Err(_) => {
            let (_, at) = lex_pos(i)?;
            Err(nom::Err::Error(PError::expected(
                at,
                "a size (a number or a size name)",
            )))
        }
    }
}

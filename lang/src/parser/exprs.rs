//! Expressions, by precedence from loosest to tightest: `if`, `or`, `and`, `not`,
//! comparisons, `+ -`, `* / .* ./`, unary `-`, postfix `'` and `[…]`, atoms.

use super::lex::{ident, kw, number, pos, sp, sym, word};
use super::types::size;
use super::{cut, In, PError, PResult, MAX_DEPTH};
use crate::ast::{BinOp, Expr, ExprKind, IndexArg, UnOp};

/// `expr = "if" expr "then" expr "else" expr | or_expr`, counting the nesting depth.
pub fn expr(i: In) -> PResult<Expr> {
    let ctx = i.extra;
    let depth = ctx.nesting.get() + 1;
    if depth > MAX_DEPTH {
        let (_, at) = pos(i)?;
        return Err(nom::Err::Failure(PError::at(
            at,
            "E0002",
            format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
        )));
    }
    ctx.nesting.set(depth);
    let result = if_expr(i);
    ctx.nesting.set(depth - 1);
    result
}

/// `if_expr = "if" expr "then" expr "else" expr | or_expr`
fn if_expr(i: In) -> PResult<Expr> {
    // Every rule below begins by skipping white space; doing it once here makes that a
    // no-op for the keywords and symbols tried on the way down to the first atom.
    let (i, _) = sp(i)?;
    if !starts_like(i, "if") {
        return or_expr(i);
    }
    let Ok((i, start)) = kw("if")(i) else {
        return or_expr(i);
    };
    let (i, c) = cut(expr)(i)?;
    let (i, _) = cut(kw("then"))(i)?;
    let (i, a) = cut(expr)(i)?;
    let (i, _) = cut(kw("else"))(i)?;
    let (i, b) = cut(expr)(i)?;
    let span = i.extra.span(start, b.span.end as usize);
    let e = i
        .extra
        .mk(ExprKind::If(Box::new(c), Box::new(a), Box::new(b)), span)?;
    Ok((i, e))
}

/// Builds a left-associated chain `next (op next)*` for the operators `ops`.
///
/// The white space before the operator is skipped once for all of them (`sym` and `kw`
/// skip it again, at no cost then); when none matches, the chain ends where `next`
/// did, before that white space.
fn chain<'a>(
    i: In<'a>,
    next: fn(In<'a>) -> PResult<'a, Expr>,
    ops: &[(&'static str, BinOp, bool)],
) -> PResult<'a, Expr> {
    let (mut i, mut lhs) = next(i)?;
    'outer: loop {
        let (t, _) = sp(i)?;
        for &(s, op, is_kw) in ops {
            if !starts_like(t, s) {
                continue;
            }
            let r = if is_kw { kw(s)(t) } else { sym(s)(t) };
            if let Ok((j, _)) = r {
                let (j, rhs) = cut(next)(j)?;
                let span = lhs.span.to(rhs.span);
                lhs = j
                    .extra
                    .mk(ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)), span)?;
                i = j;
                continue 'outer;
            }
        }
        return Ok((i, lhs));
    }
}

/// `or_expr = and_expr ("or" and_expr)*`
fn or_expr(i: In) -> PResult<Expr> {
    chain(i, and_expr, &[("or", BinOp::Or, true)])
}

/// `and_expr = not_expr ("and" not_expr)*`
fn and_expr(i: In) -> PResult<Expr> {
    chain(i, not_expr, &[("and", BinOp::And, true)])
}

/// `not_expr = "not" not_expr | cmp_expr`
fn not_expr(i: In) -> PResult<Expr> {
    let (i, _) = sp(i)?;
    if !starts_like(i, "not") {
        return cmp_expr(i);
    }
    let Ok((j, start)) = kw("not")(i) else {
        return cmp_expr(i);
    };
    let (j, a) = cut(nested(not_expr))(j)?;
    let span = j.extra.span(start, a.span.end as usize);
    let e = j.extra.mk(ExprKind::Unary(UnOp::Not, Box::new(a)), span)?;
    Ok((j, e))
}

/// Whether the text at `t` (white space already skipped) begins with the first byte
/// of `token`: a cheap test before trying a symbol or keyword, which after an operand
/// is mostly not there.
fn starts_like(t: In, token: &str) -> bool {
    t.fragment().as_bytes().first() == token.as_bytes().first()
}

/// Runs `p` one nesting level deeper (for the prefix operators, which recurse).
fn nested<'a>(p: fn(In<'a>) -> PResult<'a, Expr>) -> impl FnMut(In<'a>) -> PResult<'a, Expr> {
    move |i: In<'a>| {
        let ctx = i.extra;
        let depth = ctx.nesting.get() + 1;
        if depth > MAX_DEPTH {
            let (_, at) = pos(i)?;
            return Err(nom::Err::Failure(PError::at(
                at,
                "E0002",
                format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
            )));
        }
        ctx.nesting.set(depth);
        let r = p(i);
        ctx.nesting.set(depth - 1);
        r
    }
}

const CMP_OPS: [(&str, BinOp, bool); 6] = [
    ("<=", BinOp::Le, false),
    (">=", BinOp::Ge, false),
    ("==", BinOp::Eq, false),
    ("!=", BinOp::Ne, false),
    ("<", BinOp::Lt, false),
    (">", BinOp::Gt, false),
];

/// `cmp_expr = add_expr (CMP add_expr)?` — comparisons do not chain.
fn cmp_expr(i: In) -> PResult<Expr> {
    let (i, lhs) = add_expr(i)?;
    // White space skipped once for the six operators, as in `chain`.
    let (t, _) = sp(i)?;
    for (s, op, _) in CMP_OPS.into_iter().filter(|(s, _, _)| starts_like(t, s)) {
        if let Ok((j, _)) = sym(s)(t) {
            let (j, rhs) = cut(add_expr)(j)?;
            let (u, _) = sp(j)?;
            if let Some(at) = CMP_OPS
                .iter()
                .find_map(|(s, _, _)| sym(s)(u).ok().map(|r| r.1))
            {
                return Err(nom::Err::Failure(PError::at(
                    at,
                    "E0001",
                    "comparisons do not chain: combine them with `and`",
                )));
            }
            let span = lhs.span.to(rhs.span);
            let e = j
                .extra
                .mk(ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)), span)?;
            return Ok((j, e));
        }
    }
    Ok((i, lhs))
}

/// `add_expr = mul_expr (("+" | "-") mul_expr)*`
fn add_expr(i: In) -> PResult<Expr> {
    chain(
        i,
        mul_expr,
        &[("+", BinOp::Add, false), ("-", BinOp::Sub, false)],
    )
}

/// `mul_expr = unary ((".*" | "./" | "*" | "/") unary)*`
fn mul_expr(i: In) -> PResult<Expr> {
    chain(
        i,
        unary,
        &[
            (".*", BinOp::ElemMul, false),
            ("./", BinOp::ElemDiv, false),
            ("*", BinOp::Mul, false),
            ("/", BinOp::Div, false),
        ],
    )
}

/// `unary = "-" unary | postfix`
fn unary(i: In) -> PResult<Expr> {
    // Skipped once for `-` and everything `atom` tries (see `if_expr`).
    let (i, _) = sp(i)?;
    if !starts_like(i, "-") {
        return postfix(i);
    }
    let Ok((j, start)) = sym("-")(i) else {
        return postfix(i);
    };
    let (j, a) = cut(nested(unary))(j)?;
    let span = j.extra.span(start, a.span.end as usize);
    let e = j.extra.mk(ExprKind::Unary(UnOp::Neg, Box::new(a)), span)?;
    Ok((j, e))
}

/// `postfix = atom ("'" | "[" index ("," index)* "]")*`
fn postfix(i: In) -> PResult<Expr> {
    let (mut i, mut e) = atom(i)?;
    loop {
        // Skipped once for both postfix operators, as in `chain`.
        let (t, _) = sp(i)?;
        if !starts_like(t, "'") && !starts_like(t, "[") {
            return Ok((i, e));
        }
        if let Ok((j, at)) = sym("'")(t) {
            let span = e.span.to(j.extra.span(at, at + 1));
            e = j.extra.mk(ExprKind::Transpose(Box::new(e)), span)?;
            i = j;
        } else if let Ok((j, _)) = sym("[")(t) {
            let (j, args) = cut(index_args)(j)?;
            let (j, end) = cut(sym("]"))(j)?;
            let span = e.span.to(j.extra.span(end, end + 1));
            e = j.extra.mk(ExprKind::Index(Box::new(e), args), span)?;
            i = j;
        } else {
            return Ok((i, e));
        }
    }
}

/// `index_args = index ("," index)*`
fn index_args(i: In) -> PResult<Vec<IndexArg>> {
    let (mut i, first) = index_arg(i)?;
    let mut args = vec![first];
    while let Ok((j, _)) = sym(",")(i) {
        let (j, a) = cut(index_arg)(j)?;
        args.push(a);
        i = j;
    }
    Ok((i, args))
}

/// `index = size? ":" size? | size`
fn index_arg(i: In) -> PResult<IndexArg> {
    let (_, start) = pos(i)?;
    let (i, lo) = match size(i) {
        Ok((j, s)) => (j, Some(s)),
        Err(nom::Err::Error(_)) => (i, None),
        Err(e) => return Err(e),
    };
    let Ok((i, colon)) = sym(":")(i) else {
        return match lo {
            Some(s) => Ok((i, IndexArg::Single(s))),
            None => Err(nom::Err::Error(PError::expected(start, "an index"))),
        };
    };
    let (i, hi) = match size(i) {
        Ok((j, s)) => (j, Some(s)),
        Err(nom::Err::Error(_)) => (i, None),
        Err(e) => return Err(e),
    };
    let end = hi.as_ref().map_or(colon + 1, |s| s.span().end as usize);
    Ok((i, IndexArg::Range(lo, hi, i.extra.span(start, end))))
}

/// `atom = number | "true" | "false" | call | ident | "(" expr ")" | "[" matrix "]"`
fn atom(i: In) -> PResult<Expr> {
    // Each alternative is tried only if it can begin with the next byte.
    let (i, start) = pos(i)?;
    let numeric = i
        .fragment()
        .as_bytes()
        .first()
        .is_some_and(|b| b.is_ascii_digit() || *b == b'.');
    if numeric {
        if let Ok((j, (v, span))) = number(i) {
            return Ok((j, j.extra.mk(ExprKind::Number(v), span)?));
        }
    }
    for (w, b) in [("true", true), ("false", false)] {
        if !starts_like(i, w) {
            continue;
        }
        if let Ok((j, at)) = kw(w)(i) {
            let span = j.extra.span(at, at + w.len());
            return Ok((j, j.extra.mk(ExprKind::Bool(b), span)?));
        }
    }
    if starts_like(i, "(") {
        let (j, _) = sym("(")(i)?;
        let (j, e) = cut(expr)(j)?;
        let (j, _) = cut(sym(")"))(j)?;
        return Ok((j, e));
    }
    if starts_like(i, "[") {
        let (j, _) = sym("[")(i)?;
        return cut(|j| matrix(j, start))(j);
    }
    // `diag` is a type keyword and also the builtin `diag(v)`.
    let name = match ident(i) {
        Ok(r) => Some(r),
        Err(_) => match word(i) {
            Ok((j, (w, at))) if w == "diag" && sym("(")(j).is_ok() => {
                let span = j.extra.span(at, at + 4);
                Some((j, crate::ast::Ident { name: w, span }))
            }
            _ => None,
        },
    };
    let Some((j, name)) = name else {
        if let Err(nom::Err::Failure(e)) = number(i) {
            // A malformed number literal reports its own failure.
            return Err(nom::Err::Failure(e));
        }
        return Err(nom::Err::Error(PError::expected(start, "an expression")));
    };
    if let Ok((k, _)) = sym("(")(j) {
        return call(k, name);
    }
    let span = name.span;
    Ok((j, j.extra.mk(ExprKind::Name(name), span)?))
}

/// `call = ident "(" (expr ("," expr)*)? ")"` (after the `(`).
fn call(i: In, name: crate::ast::Ident) -> PResult<Expr> {
    let mut args = Vec::new();
    let (i, end) = match sym(")")(i) {
        Ok(r) => r,
        Err(_) => {
            let mut i = i;
            loop {
                let (j, a) = cut(expr)(i)?;
                args.push(a);
                if let Ok((k, _)) = sym(",")(j) {
                    i = k;
                    continue;
                }
                break cut(sym(")"))(j)?;
            }
        }
    };
    let span = name.span.to(i.extra.span(end, end + 1));
    Ok((i, i.extra.mk(ExprKind::Call(name, args), span)?))
}

/// `matrix = expr ("," expr)* (";" expr ("," expr)*)* "]"` (after the `[`).
fn matrix(i: In, start: usize) -> PResult<Expr> {
    let mut rows = vec![Vec::new()];
    let mut i = i;
    loop {
        let (j, e) = expr(i)?;
        if let Some(row) = rows.last_mut() {
            row.push(e);
        }
        if let Ok((k, _)) = sym(",")(j) {
            i = k;
        } else if let Ok((k, _)) = sym(";")(j) {
            rows.push(Vec::new());
            i = k;
        } else {
            let (k, end) = sym("]")(j)?;
            let span = k.extra.span(start, end + 1);
            return Ok((k, k.extra.mk(ExprKind::Matrix(rows), span)?));
        }
    }
}

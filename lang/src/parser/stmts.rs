//! Laws, functions and the statements of their bodies.

use super::exprs::expr;
use super::header::{budget_decl, rate_decl, space_decl};
use super::lex::{docs, ident, kw, pos, sym, word};
use super::ports::{port_class, port_decl};
use super::types::type_expr;
use super::{block, cut, expecting, In, PError, PResult};
use crate::ast::{FnDef, FnItem, Law, LawItem, Param, Stmt};

/// `law = "law" ident "{" law_item* "}"` (after the `law` keyword).
pub fn law(i: In, doc: String, start: usize) -> PResult<Law> {
    let (i, name) = ident(i)?;
    let (i, (items, end)) = block(i, law_item)?;
    let span = i.extra.span(start, end);
    Ok((
        i,
        Law {
            doc,
            name,
            items,
            span,
        },
    ))
}

/// `law_item = doc* (space_decl | rate_decl | budget_decl | port_decl | stmt)`
fn law_item(i: In) -> PResult<LawItem> {
    let (i, doc) = docs(i)?;
    let head = word(i).ok().map(|(_, (w, _))| w);
    match head.as_deref() {
        Some("space") => space_decl(i).map(|(i, d)| (i, LawItem::Space(d))),
        Some("rate") => rate_decl(i).map(|(i, d)| (i, LawItem::Rate(d))),
        Some("budget") => budget_decl(i).map(|(i, d)| (i, LawItem::Budget(d))),
        Some(w) if port_class(w).is_some() => port_decl(i, doc).map(|(i, d)| (i, LawItem::Port(d))),
        _ => stmt(i, doc).map(|(i, s)| (i, LawItem::Stmt(s))),
    }
}

/// `stmt = let_stmt | return_stmt | assign_stmt`
pub fn stmt(i: In, doc: String) -> PResult<Stmt> {
    if let Ok((j, start)) = kw("let")(i) {
        return cut(move |j| let_stmt(j, doc.clone(), start))(j);
    }
    if let Ok((j, start)) = kw("return")(i) {
        let (j, value) = cut(expr)(j)?;
        let (j, end) = cut(sym(";"))(j)?;
        let span = j.extra.span(start, end + 1);
        return Ok((j, Stmt::Return { value, span }));
    }
    assign_stmt(i, doc)
}

/// `let_stmt = "let" ident (":" type)? "=" expr ";"` (after `let`).
fn let_stmt(i: In, doc: String, start: usize) -> PResult<Stmt> {
    let (i, name) = ident(i)?;
    let (i, ty) = match sym(":")(i) {
        Ok((j, _)) => {
            let (j, t) = type_expr(j)?;
            (j, Some(t))
        }
        Err(_) => (i, None),
    };
    let (i, _) = sym("=")(i)?;
    let (i, value) = expr(i)?;
    let (i, end) = sym(";")(i)?;
    let span = i.extra.span(start, end + 1);
    Ok((
        i,
        Stmt::Let {
            doc,
            name,
            ty,
            value,
            span,
        },
    ))
}

/// `assign_stmt = ident "=" expr ";"`
fn assign_stmt(i: In, doc: String) -> PResult<Stmt> {
    let (_, start) = pos(i)?;
    let (i, target) = expecting("a declaration or a statement", ident)(i)?;
    let (i, _) = cut(sym("="))(i)?;
    let (i, value) = cut(expr)(i)?;
    let (i, end) = cut(sym(";"))(i)?;
    let span = i.extra.span(start, end + 1);
    Ok((
        i,
        Stmt::Assign {
            doc,
            target,
            value,
            span,
        },
    ))
}

/// `fn_def = "fn" ident "(" (param ("," param)*)? ")" "->" type "{" fn_item* "}"` (after `fn`).
pub fn fn_def(i: In, doc: String, start: usize) -> PResult<FnDef> {
    let (i, name) = ident(i)?;
    let (mut i, _) = sym("(")(i)?;
    let mut params = Vec::new();
    if let Ok((j, _)) = sym(")")(i) {
        i = j;
    } else {
        loop {
            let (j, p) = param(i)?;
            params.push(p);
            if let Ok((k, _)) = sym(",")(j) {
                i = k;
                continue;
            }
            let (k, _) = sym(")")(j)?;
            i = k;
            break;
        }
    }
    let (i, _) = sym("->")(i)?;
    let (i, ret) = type_expr(i)?;
    let (i, (body, end)) = block(i, fn_item)?;
    let span = i.extra.span(start, end);
    Ok((
        i,
        FnDef {
            doc,
            name,
            params,
            ret,
            body,
            span,
        },
    ))
}

/// `param = ident ":" type`
fn param(i: In) -> PResult<Param> {
    let (i, name) = ident(i)?;
    let (i, _) = sym(":")(i)?;
    let (i, ty) = type_expr(i)?;
    Ok((i, Param { name, ty }))
}

/// `fn_item = doc* (port_decl | stmt)` — the checker allows only `state` ports here.
fn fn_item(i: In) -> PResult<FnItem> {
    let (i, doc) = docs(i)?;
    let head = word(i).ok().map(|(_, (w, _))| w);
    match head.as_deref() {
        Some(w) if port_class(w).is_some() => port_decl(i, doc).map(|(i, d)| (i, FnItem::State(d))),
        Some(w @ ("space" | "rate" | "budget")) => {
            let (_, at) = pos(i)?;
            Err(nom::Err::Failure(PError::at(
                at,
                "E0046",
                format!("`{w}` is a law header item and cannot appear in a function"),
            )))
        }
        _ => stmt(i, doc).map(|(i, s)| (i, FnItem::Stmt(s))),
    }
}

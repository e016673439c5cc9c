//! Port declarations: `CLASS name, name : TYPE [= init];`.

use super::exprs::expr;
use super::lex::{ident, sym, word};
use super::types::type_expr;
use super::{cut, In, PResult};
use crate::ast::{PortClass, PortDecl};

/// The port class a keyword names, if it names one.
pub fn port_class(word: &str) -> Option<PortClass> {
    Some(match word {
        "in" => PortClass::In,
        "gain" => PortClass::Gain,
        "feedback" => PortClass::Feedback,
        "model" => PortClass::Model,
        "param" => PortClass::Param,
        "state" => PortClass::State,
        "out" => PortClass::Out,
        _ => return None,
    })
}

/// `port_decl = CLASS ident ("," ident)* ":" type ("=" expr)? ";"`
pub fn port_decl(i: In, doc: String) -> PResult<PortDecl> {
    let (i, (w, start)) = word(i)?;
    let Some(class) = port_class(&w) else {
        return Err(nom::Err::Error(super::PError::expected(
            start,
            "a port class",
        )));
    };
    let class_span = i.extra.span(start, start + w.len());
    let (mut i, first) = cut(ident)(i)?;
    let mut names = vec![first];
    while let Ok((j, _)) = sym(",")(i) {
        let (j, name) = cut(ident)(j)?;
        names.push(name);
        i = j;
    }
    let (i, _) = cut(sym(":"))(i)?;
    let (i, ty) = cut(type_expr)(i)?;
    let (i, init) = match sym("=")(i) {
        Ok((j, _)) => {
            let (j, e) = cut(expr)(j)?;
            (j, Some(e))
        }
        Err(_) => (i, None),
    };
    let (i, end) = cut(sym(";"))(i)?;
    let span = i.extra.span(start, end + 1);
    Ok((
        i,
        PortDecl {
            doc,
            class,
            class_span,
            names,
            ty,
            init,
            span,
        },
    ))
}

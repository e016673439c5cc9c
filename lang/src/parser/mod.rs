//! The parser: law text → [`ast::File`], built from nom combinators over a
//! [`nom_locate::LocatedSpan`] so every node knows its byte offsets.
//!
//! One small function per grammar rule; the `///` line above each shows the syntax it
//! accepts. Errors inside a law or function body are reported and the parser skips to
//! the next `;` or `}` and goes on, so one run reports several syntax errors. Nesting is
//! limited to [`MAX_DEPTH`] levels so that deeply nested input gives a diagnostic, not a
//! stack overflow.

mod exprs;
mod header;
mod lex;
mod ports;
mod stmts;
mod types;

use crate::ast;
use crate::diagnostic::Diagnostic;
use crate::span::{FileId, SourceMap, Span};
use lex::{docs, kw, sp, sym};
use nom::Slice;
use nom_locate::LocatedSpan;
use std::borrow::Cow;
use std::cell::{Cell, RefCell};

pub use lex::{is_name, KEYWORDS};

/// The deepest nesting of expressions (parentheses, brackets, operators) accepted.
pub const MAX_DEPTH: u32 = 256;

/// Parser input: the rest of the text, with the shared parse context.
pub(crate) type In<'a> = LocatedSpan<&'a str, &'a Ctx>;
pub(crate) type PResult<'a, T> = nom::IResult<In<'a>, T, PError>;

/// State shared by all parser functions of one file.
pub(crate) struct Ctx {
    file: FileId,
    next_id: Cell<u32>,
    /// Tree depth of every expression built so far, indexed by its id.
    depths: RefCell<Vec<u32>>,
    /// Current recursion depth of [`exprs::expr`].
    nesting: Cell<u32>,
    diagnostics: RefCell<Vec<Diagnostic>>,
}

impl Ctx {
    fn span(&self, start: usize, end: usize) -> Span {
        Span::new(self.file, start, end)
    }

    /// Builds an expression with the next id, refusing trees deeper than [`MAX_DEPTH`].
    fn mk(&self, kind: ast::ExprKind, span: Span) -> Result<ast::Expr, nom::Err<PError>> {
        let depths = &mut *self.depths.borrow_mut();
        let child = |e: &ast::Expr| depths.get(e.id.0 as usize).copied().unwrap_or(0);
        let depth = 1 + match &kind {
            ast::ExprKind::Number(_) | ast::ExprKind::Bool(_) | ast::ExprKind::Name(_) => 0,
            ast::ExprKind::Unary(_, a) | ast::ExprKind::Transpose(a) => child(a),
            ast::ExprKind::Index(a, _) => child(a),
            ast::ExprKind::Binary(_, a, b) => child(a).max(child(b)),
            ast::ExprKind::If(a, b, c) => child(a).max(child(b)).max(child(c)),
            ast::ExprKind::Call(_, args) => args.iter().map(child).max().unwrap_or(0),
            ast::ExprKind::Matrix(rows) => rows.iter().flatten().map(child).max().unwrap_or(0),
        };
        if depth > MAX_DEPTH {
            return Err(nom::Err::Failure(PError::at(
                span.start as usize,
                "E0002",
                format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
            )));
        }
        let id = self.next_id.get();
        self.next_id.set(id + 1);
        depths.push(depth);
        Ok(ast::Expr {
            id: ast::ExprId(id),
            kind,
            span,
        })
    }
}

/// A parse failure: where, and what was expected there (or a complete message).
#[derive(Clone, Debug)]
pub(crate) struct PError {
    offset: usize,
    code: &'static str,
    message: Cow<'static, str>,
    /// `message` names what was expected; the diagnostic adds what was found.
    expected: bool,
    /// `message` is a token to be shown in backticks. Trying a symbol or keyword that is
    /// not there is the parser's commonest path, so that error is built without
    /// formatting (or allocating) anything; [`PError::message`] quotes it when reported.
    token: bool,
}

impl PError {
    fn expected(offset: usize, what: impl Into<Cow<'static, str>>) -> PError {
        PError {
            offset,
            code: "E0001",
            message: what.into(),
            expected: true,
            token: false,
        }
    }

    /// "expected `tok`", without formatting until it is reported.
    fn expected_token(offset: usize, tok: &'static str) -> PError {
        PError {
            token: true,
            ..PError::expected(offset, tok)
        }
    }

    fn at(offset: usize, code: &'static str, message: impl Into<Cow<'static, str>>) -> PError {
        PError {
            offset,
            code,
            message: message.into(),
            expected: false,
            token: false,
        }
    }

    /// The message as shown: a token in backticks, anything else as it is.
    fn message(&self) -> Cow<'_, str> {
        if self.token {
            Cow::Owned(format!("`{}`", self.message))
        } else {
            Cow::Borrowed(&self.message)
        }
    }
}

impl<'a> nom::error::ParseError<In<'a>> for PError {
    fn from_error_kind(input: In<'a>, _kind: nom::error::ErrorKind) -> PError {
        PError::expected(input.location_offset(), "something else")
    }

    fn append(_input: In<'a>, _kind: nom::error::ErrorKind, other: PError) -> PError {
        other
    }

    fn or(self, other: PError) -> PError {
        if other.offset > self.offset {
            other
        } else {
            self
        }
    }
}

/// Replaces a failure at the very start of `p`'s input by "expected `what`".
fn expecting<'a, T>(
    what: &'static str,
    mut p: impl FnMut(In<'a>) -> PResult<'a, T>,
) -> impl FnMut(In<'a>) -> PResult<'a, T> {
    move |i: In<'a>| {
        let (j, _) = sp(i)?;
        let start = j.location_offset();
        match p(i) {
            Err(nom::Err::Error(e)) if e.offset <= start => {
                Err(nom::Err::Error(PError::expected(start, what)))
            }
            other => other,
        }
    }
}

/// Turns a recoverable error into a failure (the rule is committed).
fn cut<'a, T>(p: impl FnMut(In<'a>) -> PResult<'a, T>) -> impl FnMut(In<'a>) -> PResult<'a, T> {
    nom::combinator::cut(p)
}

/// Parses file `file` of `map`. Never panics; syntax errors come back as diagnostics and
/// the tree holds whatever could be parsed.
pub fn parse_file(map: &SourceMap, file: FileId) -> (ast::File, Vec<Diagnostic>) {
    let text = map
        .files()
        .get(file.0 as usize)
        .map_or("", |f| f.text.as_str());
    let ctx = Ctx {
        file,
        next_id: Cell::new(0),
        depths: RefCell::new(Vec::new()),
        nesting: Cell::new(0),
        diagnostics: RefCell::new(Vec::new()),
    };
    let items = file_items(LocatedSpan::new_extra(text, &ctx));
    let diagnostics = ctx.diagnostics.into_inner();
    (ast::File { items }, diagnostics)
}

/// `file = (doc* (law | fn))* EOF`
fn file_items(mut i: In) -> Vec<ast::Item> {
    let mut items = Vec::new();
    loop {
        let Ok((j, _)) = sp(i) else { return items };
        if j.fragment().is_empty() {
            return items;
        }
        match item(i) {
            Ok((rest, it)) => {
                items.push(it);
                i = rest;
            }
            Err(nom::Err::Error(e) | nom::Err::Failure(e)) => {
                report(i, &e);
                i = skip_to_item(i, e.offset.max(j.location_offset()) + 1);
            }
            Err(nom::Err::Incomplete(_)) => return items,
        }
    }
}

/// `item = doc* (law | fn)`
fn item(i: In) -> PResult<ast::Item> {
    let (i, doc) = docs(i)?;
    let (_, start) = lex::pos(i)?;
    if let Ok((i, _)) = kw("law")(i) {
        let (i, law) = cut(move |i| stmts::law(i, doc.clone(), start))(i)?;
        return Ok((i, ast::Item::Law(law)));
    }
    if let Ok((i, _)) = kw("fn")(i) {
        let (i, f) = cut(move |i| stmts::fn_def(i, doc.clone(), start))(i)?;
        return Ok((i, ast::Item::Fn(f)));
    }
    Err(nom::Err::Error(PError::expected(start, "`law` or `fn`")))
}

/// `block(item) = "{" item* "}"`, reporting and skipping bad items.
fn block<'a, T>(
    i: In<'a>,
    mut item: impl FnMut(In<'a>) -> PResult<'a, T>,
) -> PResult<'a, (Vec<T>, usize)> {
    let (mut i, _) = cut(sym("{"))(i)?;
    let mut items = Vec::new();
    loop {
        let (j, at) = lex::pos(i)?;
        if j.fragment().starts_with('}') {
            let (rest, _) = sym("}")(j)?;
            return Ok((rest, (items, at + 1)));
        }
        if j.fragment().is_empty() {
            return Err(nom::Err::Failure(PError::expected(at, "`}`")));
        }
        match item(i) {
            Ok((rest, it)) => {
                items.push(it);
                i = rest;
            }
            Err(nom::Err::Error(e) | nom::Err::Failure(e)) => {
                report(i, &e);
                i = skip_to_semi(j, e.offset.max(at));
            }
            Err(e @ nom::Err::Incomplete(_)) => return Err(e),
        }
    }
}

/// Records a parse error as a diagnostic ("expected X, found Y").
fn report(i: In, e: &PError) {
    let frag = *i.fragment();
    let base = i.location_offset();
    let mut rel = e.offset.saturating_sub(base).min(frag.len());
    while !frag.is_char_boundary(rel) {
        rel -= 1;
    }
    let found = found_token(&frag[rel..]);
    let at = base + rel;
    let span = i.extra.span(at, at + found.len());
    let d = if e.expected {
        let shown = if found.is_empty() {
            "end of file".to_string()
        } else {
            format!("`{found}`")
        };
        Diagnostic::error(
            e.code,
            format!("expected {}, found {shown}", e.message()),
            span,
        )
        .with_label(format!("expected {}", e.message()))
    } else {
        Diagnostic::error(e.code, e.message().into_owned(), span).with_label("here")
    };
    i.extra.diagnostics.borrow_mut().push(d);
}

/// The token at the start of `s`: a word, or one character ("" at the end of the file).
fn found_token(s: &str) -> &str {
    let word = s.chars().next().is_some_and(lex::is_ident_char);
    let n = s
        .char_indices()
        .find(|&(k, c)| k > 0 && !(word && lex::is_ident_char(c)))
        .map_or(s.len(), |(k, _)| k);
    &s[..n]
}

/// Skips from offset `from` to just after the next `;` (or to the next `}`), outside comments.
fn skip_to_semi(i: In, from: usize) -> In {
    let base = i.location_offset();
    let frag = *i.fragment();
    let mut k = from.saturating_sub(base).min(frag.len());
    while !frag.is_char_boundary(k) {
        k += 1;
    }
    let bytes = frag.as_bytes();
    let mut j = k;
    while j < bytes.len() {
        match bytes[j] {
            b';' => return i.slice(j + 1..),
            b'}' => return i.slice(j..),
            b'#' => j += frag[j..].find('\n').unwrap_or(frag.len() - j),
            b'/' if bytes.get(j + 1) == Some(&b'/') => {
                j += frag[j..].find('\n').unwrap_or(frag.len() - j)
            }
            _ => j += 1,
        }
    }
    i.slice(frag.len()..)
}

/// Skips to the next line that starts with `law` or `fn`, at or after offset `from`.
fn skip_to_item(i: In, from: usize) -> In {
    let base = i.location_offset();
    let frag = *i.fragment();
    let mut k = from.saturating_sub(base).min(frag.len());
    while !frag.is_char_boundary(k) {
        k += 1;
    }
    let mut at = k;
    for line in frag[k..].split_inclusive('\n') {
        let t = line.trim_start();
        let word: String = t.chars().take_while(|c| lex::is_ident_char(*c)).collect();
        if at > k && (word == "law" || word == "fn") {
            return i.slice(at..);
        }
        at += line.len();
    }
    i.slice(frag.len()..)
}

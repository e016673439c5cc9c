//! Lexing helpers: whitespace and comments, keywords, names, numbers and symbols.
//!
//! There is no separate token stream: every helper here skips leading whitespace and
//! comments itself, so the grammar functions read like the grammar. Doc comments
//! (`///`) are skipped like any comment except where [`docs`] collects them.

use super::{In, PError, PResult};
use nom::bytes::complete::{tag, take_while};
use nom::character::complete::{char, digit1};
use nom::combinator::{opt, recognize};
use nom::sequence::{pair, tuple};
use nom::Slice;

/// Words that cannot be used as names.
pub const KEYWORDS: &[&str] = &[
    "law",
    "fn",
    "let",
    "return",
    "in",
    "gain",
    "feedback",
    "model",
    "param",
    "state",
    "out",
    "space",
    "rate",
    "budget",
    "on",
    "if",
    "then",
    "else",
    "and",
    "or",
    "not",
    "true",
    "false",
    "scalar",
    "vec",
    "mat",
    "diag",
    "blockdiag",
];

/// Whether `s` is a whole name as `ident` accepts it: `[A-Za-z_][A-Za-z0-9_]*`, not a
/// keyword. For names given outside the text, such as `--size NAME=VALUE`.
pub fn is_name(s: &str) -> bool {
    s.chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && s.chars().all(is_ident_char)
        && !KEYWORDS.contains(&s)
}

/// Whether `c` may continue a name.
pub fn is_ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Skips whitespace and comments (`#`, `//` and `///` alike) and returns the rest.
///
/// Every token helper starts here, several times per token as the precedence levels
/// try their operators, and mostly at a token already or after one space; so the scan
/// is a plain `str::find` and the input is sliced only when something was skipped
/// (each slice of a located span counts the newlines it passes).
pub fn sp(mut i: In) -> PResult<()> {
    loop {
        let frag = *i.fragment();
        let skip = frag
            .find(|c: char| !c.is_whitespace())
            .unwrap_or(frag.len());
        let rest = &frag[skip..];
        let comment = if rest.starts_with('#') || rest.starts_with("//") {
            rest.find('\n').unwrap_or(rest.len())
        } else {
            0
        };
        if skip + comment == 0 {
            return Ok((i, ()));
        }
        i = i.slice(skip + comment..);
        if comment == 0 {
            return Ok((i, ()));
        }
    }
}

/// Collects the `///` lines before an item (skipping other whitespace and comments) and
/// returns them joined by newlines, without the slashes and one leading space.
pub fn docs(mut i: In) -> PResult<String> {
    let mut doc = Vec::new();
    loop {
        let (rest, _) = take_while::<_, _, PError>(char::is_whitespace)(i)?;
        i = rest;
        let frag = *i.fragment();
        if frag.starts_with('#') || frag.starts_with("//") {
            let len = frag.find('\n').unwrap_or(frag.len());
            let line = &frag[..len];
            if let Some(text) = line.strip_prefix("///").filter(|t| !t.starts_with('/')) {
                let text = text.strip_prefix(' ').unwrap_or(text);
                doc.push(text.trim_end().to_string());
            } else {
                doc.clear();
            }
            i = i.slice(len..);
        } else {
            return Ok((i, doc.join("\n")));
        }
    }
}

/// The byte offset where the next token starts (after whitespace and comments).
pub fn pos(i: In) -> PResult<usize> {
    let (i, _) = sp(i)?;
    let at = i.location_offset();
    Ok((i, at))
}

/// A symbol such as `;` or `->`, after whitespace. `.*`-style symbols are matched whole.
pub fn sym<'a>(s: &'static str) -> impl FnMut(In<'a>) -> PResult<'a, usize> {
    move |i: In<'a>| {
        let (i, _) = sp(i)?;
        let start = i.location_offset();
        match tag::<_, _, PError>(s)(i) {
            Ok((rest, _)) => Ok((rest, start)),
            Err(_) => Err(nom::Err::Error(PError::expected_token(start, s))),
        }
    }
}

/// A keyword: the word `w` not followed by a name character. Returns its span start.
pub fn kw<'a>(w: &'static str) -> impl FnMut(In<'a>) -> PResult<'a, usize> {
    move |i: In<'a>| {
        let (i, _) = sp(i)?;
        let start = i.location_offset();
        let frag = *i.fragment();
        let follows = frag.get(w.len()..).and_then(|r| r.chars().next());
        if frag.starts_with(w) && !follows.is_some_and(is_ident_char) {
            Ok((i.slice(w.len()..), start))
        } else {
            Err(nom::Err::Error(PError::expected_token(start, w)))
        }
    }
}

/// A raw word (a name or keyword) with its start offset.
///
/// Name characters are ASCII, so the word's end is found byte by byte (a non-ASCII
/// character's first byte ends it, as the character would).
pub fn word(i: In) -> PResult<(String, usize)> {
    let (i, _) = sp(i)?;
    let start = i.location_offset();
    let frag = *i.fragment();
    if !frag
        .bytes()
        .next()
        .is_some_and(|b| b.is_ascii_alphabetic() || b == b'_')
    {
        return Err(nom::Err::Error(PError::expected(start, "a name")));
    }
    let len = frag
        .bytes()
        .position(|b| !is_ident_char(char::from(b)))
        .unwrap_or(frag.len());
    Ok((i.slice(len..), (frag[..len].to_string(), start)))
}

/// `ident = [A-Za-z_][A-Za-z0-9_]*` that is not a keyword.
pub fn ident(i: In) -> PResult<crate::ast::Ident> {
    let (rest, (name, start)) = word(i)?;
    if KEYWORDS.contains(&name.as_str()) {
        return Err(nom::Err::Error(PError::expected(start, "a name")));
    }
    let span = i.extra.span(start, rest.location_offset());
    Ok((rest, crate::ast::Ident { name, span }))
}

/// `number = digits ("." digits?)? exponent? | "." digits exponent?`, with its span.
pub fn number(i: In) -> PResult<(f64, crate::span::Span)> {
    let (i, _) = sp(i)?;
    let start = i.location_offset();
    let int_part = pair(digit1, opt(pair(char('.'), opt(digit1))));
    let frac_only = pair(char('.'), digit1);
    let exponent = tuple((
        nom::character::complete::one_of("eE"),
        opt(nom::character::complete::one_of("+-")),
        digit1,
    ));
    let body = nom::branch::alt((recognize(int_part), recognize(frac_only)));
    let (rest, text) = recognize(pair(body, opt(exponent)))(i)
        .map_err(|_: nom::Err<PError>| nom::Err::Error(PError::expected(start, "a number")))?;
    let value: f64 = text.fragment().parse().unwrap_or(f64::INFINITY);
    let span = i.extra.span(start, rest.location_offset());
    if rest.fragment().chars().next().is_some_and(is_ident_char) {
        return Err(nom::Err::Failure(PError::at(
            rest.location_offset(),
            "E0003",
            "invalid number literal: a name character directly after a number",
        )));
    }
    if !value.is_finite() {
        return Err(nom::Err::Failure(PError::at(
            start,
            "E0003",
            "number literal is too large",
        )));
    }
    Ok((rest, (value, span)))
}

/// An unsigned integer (a size or index) with its span.
pub fn integer(i: In) -> PResult<(u64, crate::span::Span)> {
    let (i, _) = sp(i)?;
    let start = i.location_offset();
    let (rest, text) =
        digit1::<_, PError>(i).map_err(|_| nom::Err::Error(PError::expected(start, "a size")))?;
    let span = i.extra.span(start, rest.location_offset());
    if rest.fragment().starts_with('.') || rest.fragment().chars().next().is_some_and(is_ident_char)
    {
        return Err(nom::Err::Failure(PError::at(
            start,
            "E0003",
            "a size must be a whole number",
        )));
    }
    match text.fragment().parse::<u64>() {
        Ok(v) if v <= 1_000_000 => Ok((rest, (v, span))),
        _ => Err(nom::Err::Failure(PError::at(
            start,
            "E0003",
            "size is too large (at most 1000000)",
        ))),
    }
}

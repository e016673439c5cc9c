//! Rendering diagnostics: rustc-like text with source snippets (via codespan-reporting),
//! or JSON objects for editors and tools.

use crate::diagnostic::{Diagnostic, Severity};
use crate::span::SourceMap;
use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::SimpleFiles;
use codespan_reporting::term;
use serde_json::{json, Value};

/// The files of `map` in codespan's form, ids equal to [`crate::span::FileId`] numbers.
fn files(map: &SourceMap) -> SimpleFiles<&str, &str> {
    let mut files = SimpleFiles::new();
    for f in map.files() {
        files.add(f.name.as_str(), f.text.as_str());
    }
    files
}

/// Clamps a span to its file so a stray span can never make rendering fail.
fn range(map: &SourceMap, span: crate::span::Span) -> std::ops::Range<usize> {
    let len = map
        .files()
        .get(span.file.0 as usize)
        .map_or(0, |f| f.text.len());
    let start = (span.start as usize).min(len);
    let end = (span.end as usize).clamp(start, len);
    start..end
}

fn to_codespan(map: &SourceMap, d: &Diagnostic) -> cs::Diagnostic<usize> {
    let base = match d.severity {
        Severity::Error => cs::Diagnostic::error(),
        Severity::Warning => cs::Diagnostic::warning(),
    };
    let mut labels =
        vec![
            cs::Label::primary(d.primary.span.file.0 as usize, range(map, d.primary.span))
                .with_message(d.primary.message.clone()),
        ];
    for l in &d.secondary {
        labels.push(
            cs::Label::secondary(l.span.file.0 as usize, range(map, l.span))
                .with_message(l.message.clone()),
        );
    }
    let mut notes: Vec<String> = d.notes.iter().map(|n| format!("note: {n}")).collect();
    if let Some(h) = &d.help {
        notes.push(format!("help: {h}"));
    }
    base.with_code(d.code)
        .with_message(d.message.clone())
        .with_labels(labels)
        .with_notes(notes)
}

/// All diagnostics as rustc-like text; `color` adds ANSI colours.
pub fn human(map: &SourceMap, diags: &[Diagnostic], color: bool) -> String {
    let files = files(map);
    let config = term::Config::default();
    let mut out = String::new();
    for d in diags {
        let cd = to_codespan(map, d);
        let text = if color {
            let mut buf = term::termcolor::Buffer::ansi();
            let styles = term::Styles::default();
            let mut w = term::StylesWriter::new(&mut buf, &styles);
            match term::emit_to_write_style(&mut w, &config, &files, &cd) {
                Ok(()) => String::from_utf8_lossy(buf.as_slice()).into_owned(),
                Err(e) => format!(
                    "{}[{}]: {} (could not render: {e})\n",
                    severity(d),
                    d.code,
                    d.message
                ),
            }
        } else {
            term::emit_into_string(&config, &files, &cd).unwrap_or_else(|e| {
                format!(
                    "{}[{}]: {} (could not render: {e})\n",
                    severity(d),
                    d.code,
                    d.message
                )
            })
        };
        out.push_str(&text);
    }
    out
}

fn severity(d: &Diagnostic) -> &'static str {
    match d.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}

/// One JSON object per diagnostic: code, severity, message, file, 1-based line/col of the
/// primary span's start and end, labels (primary first), notes and help.
pub fn json(map: &SourceMap, diags: &[Diagnostic]) -> Value {
    let label = |l: &crate::diagnostic::Label, primary: bool| {
        let (line, col) = map_line_col(map, l.span, false);
        let (end_line, end_col) = map_line_col(map, l.span, true);
        json!({
            "primary": primary, "message": l.message, "file": file_name(map, l.span),
            "line": line, "col": col, "end_line": end_line, "end_col": end_col,
            "start": l.span.start, "end": l.span.end,
        })
    };
    let items: Vec<Value> = diags
        .iter()
        .map(|d| {
            let p = d.primary.span;
            let (line, col) = map_line_col(map, p, false);
            let (end_line, end_col) = map_line_col(map, p, true);
            let mut labels = vec![label(&d.primary, true)];
            labels.extend(d.secondary.iter().map(|l| label(l, false)));
            json!({
                "code": d.code, "severity": severity(d), "message": d.message,
                "file": file_name(map, p), "line": line, "col": col,
                "end_line": end_line, "end_col": end_col,
                "labels": labels, "notes": d.notes, "help": d.help,
            })
        })
        .collect();
    Value::Array(items)
}

fn file_name(map: &SourceMap, span: crate::span::Span) -> String {
    map.files()
        .get(span.file.0 as usize)
        .map_or_else(String::new, |f| f.name.clone())
}

fn map_line_col(map: &SourceMap, span: crate::span::Span, end: bool) -> (usize, usize) {
    if map.files().get(span.file.0 as usize).is_none() {
        return (0, 0);
    }
    map.line_col(span.file, if end { span.end } else { span.start })
}

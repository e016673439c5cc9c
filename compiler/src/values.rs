//! Port values as JSON, for `servolaw run` and for commands that carry port values.
//!
//! A value is written the way the user thinks of it: a number (a scalar, or a constant
//! broadcast to every stored word), a list (a vector, or a diagonal's diagonal), a list
//! of rows (a dense matrix), or a list of blocks, each a list of rows (block-diagonal).
//! NaN and infinities are the strings `"NaN"`, `"inf"` and `"-inf"`.

use serde_json::Value as Json;
use servolaw_lang::types::Shape;

/// Converts a JSON value to the stored words of `shape`, or says what was expected.
pub fn words_from_json(shape: &Shape, v: &Json) -> Result<Vec<f64>, String> {
    if let Some(x) = number(v) {
        return Ok(vec![x; shape.words()]);
    }
    let expected = || format!("expected {} ({})", shape, form(shape));
    match shape {
        Shape::Scalar => Err(expected()),
        Shape::Vec { len } | Shape::Diag { len } => flat(v, *len).ok_or_else(expected),
        Shape::Mat { rows, cols } => columns_of(v, *rows, *cols).ok_or_else(expected),
        Shape::BlockDiag { blocks } => {
            let list = v.as_array().filter(|l| l.len() == blocks.len());
            let list = list.ok_or_else(expected)?;
            let mut out = Vec::with_capacity(shape.words());
            for (b, block) in blocks.iter().zip(list) {
                out.extend(columns_of(block, *b, *b).ok_or_else(expected)?);
            }
            Ok(out)
        }
    }
}

/// The JSON form of the stored words of `shape` (inverse of [`words_from_json`]).
pub fn words_to_json(shape: &Shape, words: &[f64]) -> Json {
    let num = |x: f64| -> Json {
        if x.is_nan() {
            Json::from("NaN")
        } else if x.is_infinite() {
            Json::from(if x > 0.0 { "inf" } else { "-inf" })
        } else {
            Json::from(x)
        }
    };
    let list = |w: &[f64]| Json::Array(w.iter().map(|x| num(*x)).collect());
    // Stored words are column-major (word `c * rows + r` is entry (r, c)); JSON lists rows.
    let rows = |w: &[f64], rows: usize| {
        let cols = w.len() / rows.max(1);
        let row = |r: usize| Json::Array((0..cols).map(|c| num(w[c * rows + r])).collect());
        Json::Array((0..rows).map(row).collect())
    };
    match shape {
        Shape::Scalar => words.first().map(|x| num(*x)).unwrap_or(Json::Null),
        Shape::Vec { .. } | Shape::Diag { .. } => list(words),
        Shape::Mat { rows: r, cols } => rows(&words[..(r * cols).min(words.len())], *r),
        Shape::BlockDiag { blocks } => {
            let mut out = Vec::new();
            let mut at = 0;
            for b in blocks {
                let end = (at + b * b).min(words.len());
                out.push(rows(&words[at..end], *b));
                at = end;
            }
            Json::Array(out)
        }
    }
}

fn form(shape: &Shape) -> &'static str {
    match shape {
        Shape::Scalar => "a number",
        Shape::Vec { .. } => "a list of numbers",
        Shape::Diag { .. } => "a list of the diagonal's numbers",
        Shape::Mat { .. } => "a list of rows",
        Shape::BlockDiag { .. } => "a list of blocks, each a list of rows",
    }
}

fn number(v: &Json) -> Option<f64> {
    match v {
        Json::Number(n) => n.as_f64(),
        Json::String(s) => match s.as_str() {
            "NaN" | "nan" => Some(f64::NAN),
            "inf" | "+inf" | "Infinity" => Some(f64::INFINITY),
            "-inf" | "-Infinity" => Some(f64::NEG_INFINITY),
            _ => None,
        },
        _ => None,
    }
}

fn flat(v: &Json, len: usize) -> Option<Vec<f64>> {
    let list = v.as_array().filter(|l| l.len() == len)?;
    list.iter().map(number).collect()
}

/// A list of `rows` rows of `cols` numbers, as stored words: column-major.
fn columns_of(v: &Json, rows: usize, cols: usize) -> Option<Vec<f64>> {
    let list = v.as_array().filter(|l| l.len() == rows)?;
    let entries = list
        .iter()
        .map(|row| flat(row, cols))
        .collect::<Option<Vec<_>>>()?;
    Some(
        (0..cols)
            .flat_map(|c| entries.iter().map(move |row| row[c]))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn blockdiag_round_trips_and_wrong_sizes_are_refused() {
        let shape = Shape::BlockDiag { blocks: vec![1, 2] };
        let v = json!([[[1.0]], [[2.0, 3.0], [4.0, "NaN"]]]);
        let w = words_from_json(&shape, &v).unwrap();
        // Each block column-major: [[2, 3], [4, NaN]] is stored 2, 4, 3, NaN.
        assert_eq!(&w[..4], &[1.0, 2.0, 4.0, 3.0]);
        assert!(w[4].is_nan());
        assert_eq!(words_to_json(&shape, &w), v);
        let bad = words_from_json(&Shape::Vec { len: 3 }, &json!([1, 2]));
        assert_eq!(bad.unwrap_err(), "expected vec[3] (a list of numbers)");
        assert_eq!(
            words_from_json(&Shape::Diag { len: 2 }, &json!(2.5)).unwrap(),
            vec![2.5, 2.5]
        );
    }

    #[test]
    fn a_dense_matrix_is_listed_by_rows_and_stored_by_columns() {
        let shape = Shape::Mat { rows: 2, cols: 3 };
        let v = json!([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        let w = words_from_json(&shape, &v).unwrap();
        assert_eq!(w, vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
        assert_eq!(words_to_json(&shape, &w), v);
        assert!(words_from_json(&shape, &json!([[1.0, 2.0], [3.0, 4.0]])).is_err());
    }
}

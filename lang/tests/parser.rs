//! Parser behaviour: spans, expression ids, precedence, recovery.

use servolaw_lang::ast::{BinOp, ExprKind, Item, LawItem, Stmt};
use servolaw_lang::parse;
use servolaw_lang::span::SourceMap;

fn parse_text(text: &str) -> (servolaw_lang::ast::File, Vec<&'static str>) {
    let mut map = SourceMap::new();
    let id = map.add("t.law", text);
    let (f, d) = parse(&map, id);
    (f, d.iter().map(|d| d.code).collect())
}

fn only_assign(text: &str) -> servolaw_lang::ast::Expr {
    let (f, d) = parse_text(text);
    assert!(d.is_empty(), "{d:?}");
    let Some(Item::Law(law)) = f.items.first() else {
        panic!("no law")
    };
    law.items
        .iter()
        .find_map(|i| match i {
            LawItem::Stmt(Stmt::Assign { value, .. }) => Some(value.clone()),
            _ => None,
        })
        .expect("an assignment")
}

#[test]
fn precedence_binds_product_tighter_than_sum() {
    let e = only_assign("law a { x = a + b * c' ; }");
    let ExprKind::Binary(BinOp::Add, _, rhs) = &e.kind else {
        panic!("{e:?}")
    };
    let ExprKind::Binary(BinOp::Mul, _, t) = &rhs.kind else {
        panic!("{rhs:?}")
    };
    assert!(matches!(t.kind, ExprKind::Transpose(_)));
}

#[test]
fn spans_are_byte_offsets_of_the_text() {
    let text = "law a { x = foo + 12; }";
    let e = only_assign(text);
    let start = text.find("foo").unwrap() as u32;
    let end = (text.find("12").unwrap() + 2) as u32;
    assert_eq!((e.span.start, e.span.end), (start, end));
}

#[test]
fn expression_ids_are_sequential_and_unique() {
    let e = only_assign("law a { x = a + b * (c - d); }");
    let mut ids = Vec::new();
    fn walk(e: &servolaw_lang::ast::Expr, ids: &mut Vec<u32>) {
        ids.push(e.id.0);
        match &e.kind {
            ExprKind::Binary(_, a, b) => {
                walk(a, ids);
                walk(b, ids);
            }
            ExprKind::Unary(_, a) | ExprKind::Transpose(a) => walk(a, ids),
            _ => {}
        }
    }
    walk(&e, &mut ids);
    ids.sort();
    assert_eq!(ids, (0..7).collect::<Vec<u32>>());
}

#[test]
fn several_syntax_errors_are_reported_in_one_run() {
    let (f, d) = parse_text("law a {\n let x = ;\n let y = (1;\n z = 2;\n w = * 3;\n}\n");
    assert_eq!(d, vec!["E0001", "E0001", "E0001"]);
    let Some(Item::Law(law)) = f.items.first() else {
        panic!()
    };
    // The one good statement survives recovery.
    assert_eq!(law.items.len(), 1);
}

#[test]
fn doc_comments_attach_to_the_next_item() {
    let (f, d) = parse_text("/// the law\nlaw a {\n # plain\n /// the row\n let x = 1;\n}\n");
    assert!(d.is_empty());
    let Some(Item::Law(law)) = f.items.first() else {
        panic!()
    };
    assert_eq!(law.doc, "the law");
    let Some(LawItem::Stmt(Stmt::Let { doc, .. })) = law.items.first() else {
        panic!()
    };
    assert_eq!(doc, "the row");
}

#[test]
fn rate_units_convert_to_hertz() {
    for (text, hz) in [
        ("1 kHz", 1000.0),
        ("200 Hz", 200.0),
        ("5 ms", 200.0),
        ("250 us", 4000.0),
    ] {
        let (f, d) = parse_text(&format!("law a {{ rate {text}; }}"));
        assert!(d.is_empty());
        let Some(Item::Law(law)) = f.items.first() else {
            panic!()
        };
        let Some(LawItem::Rate(r)) = law.items.first() else {
            panic!()
        };
        assert!((r.hz - hz).abs() < 1e-9, "{text}: {}", r.hz);
    }
}

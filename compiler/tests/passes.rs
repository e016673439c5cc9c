//! The optimiser on hand-built programs: what it must fold, what it must not, and that
//! the side tables follow the instructions.

mod common;

use common::*;
use servolaw_compiler::counts::count;
use servolaw_compiler::ir::*;
use servolaw_compiler::{optimize, Interpreter};

fn run(p: &Program, inputs: &[f64]) -> Vec<f64> {
    let mut it = Interpreter::new(p).unwrap();
    let mut s = p.layout.state_init.clone();
    let mut out = vec![0.0; p.layout.output_len as usize];
    it.eval(inputs, &mut s, &mut out).unwrap();
    out
}

fn arith(p: &Program) -> usize {
    p.insts
        .iter()
        .filter(|i| matches!(i, Inst::Unary { .. } | Inst::Binary { .. }))
        .count()
}

/// `y0 = x0 op k` and `y1 = k op x0`.
fn with_const(op: BinaryOp, k: f64) -> Program {
    let mut b = B::new(1, 0, 2);
    let x = b.input(0);
    let c = b.c(k);
    let r = b.bin(op, x, c);
    let l = b.bin(op, c, x);
    b.out(0, r);
    b.out(1, l);
    b.finish()
}

#[test]
fn exact_identities_are_removed() {
    // Every listed identity holds bit for bit, so nothing arithmetic is left.
    for (op, k, both_sides) in [
        (BinaryOp::Mul, 1.0, true),
        (BinaryOp::Add, -0.0, true),
        (BinaryOp::Div, 1.0, false),
        (BinaryOp::Sub, 0.0, false),
    ] {
        let q = optimize(with_const(op, k));
        assert_eq!(
            arith(&q),
            if both_sides { 0 } else { 1 },
            "{op:?} {k}: {:?}",
            q.insts
        );
    }
    let mut b = B::new(1, 0, 1);
    let x = b.input(0);
    let n = b.un(UnaryOp::Neg, x);
    let nn = b.un(UnaryOp::Neg, n);
    b.out(0, nn);
    assert_eq!(arith(&optimize(b.finish())), 0);
}

#[test]
fn inexact_identities_are_kept() {
    // x + 0: −0 + 0 = +0, so it must stay.
    let p = with_const(BinaryOp::Add, 0.0);
    let q = optimize(p.clone());
    assert_eq!(
        arith(&q),
        1,
        "one add, shared by commutativity: {:?}",
        q.insts
    );
    assert_eq!(run(&q, &[-0.0])[0].to_bits(), 0.0f64.to_bits());
    // x * 0: NaN·0 and ∞·0 are NaN.
    let q = optimize(with_const(BinaryOp::Mul, 0.0));
    assert_eq!(arith(&q), 1);
    assert!(run(&q, &[f64::INFINITY])[0].is_nan());
    // x - (-0): −0 − −0 = +0.
    let q = optimize(with_const(BinaryOp::Sub, -0.0));
    assert_eq!(arith(&q), 2);
    assert_eq!(run(&q, &[-0.0])[0].to_bits(), 0.0f64.to_bits());
}

#[test]
fn constants_fold_with_ieee_rounding() {
    let mut b = B::new(1, 0, 3);
    let x = b.input(0);
    let (a, c) = (b.c(0.1), b.c(0.2));
    let s = b.bin(BinaryOp::Add, a, c);
    let y = b.bin(BinaryOp::Mul, s, x);
    b.out(0, y);
    let (z, z2) = (b.c(0.0), b.c(0.0));
    let nan = b.bin(BinaryOp::Div, z, z2);
    b.out(1, nan);
    let sq = b.un(UnaryOp::Sqrt, c);
    let lt = b.cmp(CmpOp::Lt, sq, a);
    let pick = b.select(lt, a, c);
    b.out(2, pick);
    let q = optimize(b.finish());
    // Only the multiply by x survives; 0.1 + 0.2 folds to the rounded sum.
    assert_eq!(count(&q).total.mul, 1);
    assert_eq!(arith(&q), 1);
    let consts: Vec<u64> = q
        .insts
        .iter()
        .filter_map(|i| match i {
            Inst::Const(c) => Some(c.to_bits()),
            _ => None,
        })
        .collect();
    assert!(
        consts.contains(&0.30000000000000004f64.to_bits()),
        "{consts:x?}"
    );
    let out = run(&q, &[2.0]);
    assert_eq!(out[0], 0.30000000000000004 * 2.0);
    assert!(out[1].is_nan());
    assert_eq!(out[2], 0.2, "sqrt(0.2) ≈ 0.447 is not < 0.1");
}

#[test]
fn cse_merges_equal_work_but_not_signed_zeros() {
    let mut b = B::new(2, 0, 4);
    let (x, y) = (b.input(0), b.input(1));
    let s1 = b.bin(BinaryOp::Add, x, y);
    let s2 = b.bin(BinaryOp::Add, y, x);
    let x2 = b.input(0);
    let s3 = b.bin(BinaryOp::Add, x2, y);
    let (pz, nz) = (b.c(0.0), b.c(-0.0));
    let m1 = b.bin(BinaryOp::Mul, s1, pz);
    let m2 = b.bin(BinaryOp::Mul, s2, nz);
    b.out(0, s1);
    b.out(1, s3);
    b.out(2, m1);
    b.out(3, m2);
    let p = b.finish();
    let q = optimize(p.clone());
    let c = count(&q).total;
    assert_eq!((c.add, c.mul), (1, 2), "{:?}", q.insts);
    let loads = q
        .insts
        .iter()
        .filter(|i| matches!(i, Inst::Load { .. }))
        .count();
    assert_eq!(loads, 2);
    let out = run(&q, &[1.0, 2.0]);
    assert_eq!(out[2].to_bits(), 0.0f64.to_bits());
    assert_eq!(out[3].to_bits(), (-0.0f64).to_bits());
    assert_eq!(out, run(&p, &[1.0, 2.0]));
}

#[test]
fn dead_code_goes_and_side_tables_follow() {
    let mut b = B::new(2, 0, 1);
    let (x, y) = (b.input(0), b.input(1));
    b.term("dead", 3, 5);
    let d = b.bin(BinaryOp::Div, x, y);
    let _unused = b.un(UnaryOp::Sin, d);
    let t = b.term("live", 7, 9);
    let m = b.bin(BinaryOp::Mul, x, y);
    b.out(0, m);
    b.name("m", vec![m]);
    b.name("d", vec![d]);
    let q = optimize(b.finish());
    assert_eq!(q.insts.len(), 4, "{:?}", q.insts);
    let report = count(&q);
    assert_eq!(report.total.div + report.total.transcendental, 0);
    let live = &report.terms[t as usize];
    assert_eq!(
        (live.label.as_str(), live.line, live.col, live.counts.mul),
        ("live", 7, 9, 1)
    );
    // The multiply keeps its own span and term after renumbering.
    let mi = q
        .insts
        .iter()
        .position(|i| {
            matches!(
                i,
                Inst::Binary {
                    op: BinaryOp::Mul,
                    ..
                }
            )
        })
        .unwrap();
    assert_eq!(q.term_of[mi], t);
    assert_eq!(q.spans[mi], q.terms[t as usize].span);
    // `m` is traced at its new number; `d` was dead, so it is dropped.
    assert_eq!(q.named.len(), 1);
    assert_eq!(q.named[0].values, vec![Value(mi as u32)]);
    let mut it = Interpreter::new(&q).unwrap();
    it.eval(&[3.0, 4.0], &mut [], &mut [0.0]).unwrap();
    assert_eq!(it.value(q.named[0].values[0]), 12.0);
}

#[test]
fn selects_and_booleans_simplify() {
    let mut b = B::new(2, 0, 3);
    let (x, y) = (b.input(0), b.input(1));
    let t = b.bc(true);
    let s = b.select(t, x, y);
    b.out(0, s);
    let c = b.cmp(CmpOp::Lt, x, y);
    let nc = b.un(UnaryOp::Not, c);
    let nnc = b.un(UnaryOp::Not, nc);
    let f = b.bc(false);
    let or = b.bin(BinaryOp::Or, nnc, f);
    let s2 = b.select(or, x, y);
    b.out(1, s2);
    let same_arms = b.select(c, y, y);
    b.out(2, same_arms);
    let q = optimize(b.finish());
    let c = count(&q).total;
    assert_eq!((c.cmp, c.select, c.other), (1, 1, 0), "{:?}", q.insts);
    assert_eq!(run(&q, &[1.0, 2.0]), vec![1.0, 1.0, 2.0]);
    assert_eq!(run(&q, &[3.0, 2.0]), vec![3.0, 2.0, 2.0]);
}

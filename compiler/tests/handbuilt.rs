//! Hand-built programs with hand-derived results, run on both backends.

mod common;

use common::*;
use servolaw_compiler::ir::*;
use servolaw_compiler::{verify, Backend, BufferError, Executable, Interpreter, Kernel};
use std::sync::Arc;

/// Runs one cycle of `p` on both backends and checks they agree; returns the outputs
/// and the new state.
fn both(p: &Program, inputs: &[f64], state: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut results = Vec::new();
    for backend in [Backend::Interp, Backend::Jit] {
        let mut e = Executable::new(p, backend).expect("builds");
        assert_eq!(e.backend(), backend);
        let mut s = state.to_vec();
        let mut out = vec![f64::from_bits(0xdead); p.layout.output_len as usize];
        e.eval(inputs, &mut s, &mut out).expect("lengths match");
        results.push((out, s));
    }
    let (i, j) = (&results[0], &results[1]);
    assert!(
        same_all(&i.0, &j.0) && same_all(&i.1, &j.1),
        "backends differ: {i:?} vs {j:?}"
    );
    results.swap_remove(0)
}

/// The PI law of one joint with a digital integrator in state:
/// `e = zd - z; s' = s + dt*e; u = Kp*e + Ki*s'`.
fn pi_law() -> Program {
    let mut b = B::new(4, 1, 1);
    let (zd, z, kp, ki) = (b.input(0), b.input(1), b.input(2), b.input(3));
    let s = b.state(0);
    let e = b.bin(BinaryOp::Sub, zd, z);
    let dt = b.c(0.001);
    let de = b.bin(BinaryOp::Mul, dt, e);
    let s1 = b.bin(BinaryOp::Add, s, de);
    b.set_state(0, s1);
    let p = b.bin(BinaryOp::Mul, kp, e);
    let i = b.bin(BinaryOp::Mul, ki, s1);
    let u = b.bin(BinaryOp::Add, p, i);
    b.out(0, u);
    b.name("e", vec![e]);
    b.finish()
}

#[test]
fn integrator_accumulates_across_cycles() {
    let p = pi_law();
    // e = 2; s: 0.5 → 0.502 → 0.504; u = 10*2 + 100*s.
    let (out, s) = both(&p, &[3.0, 1.0, 10.0, 100.0], &[0.5]);
    assert_eq!(s, vec![0.5 + 0.001 * 2.0]);
    assert_eq!(out, vec![10.0 * 2.0 + 100.0 * (0.5 + 0.001 * 2.0)]);
    let (_, s2) = both(&p, &[3.0, 1.0, 10.0, 100.0], &s);
    assert_eq!(s2, vec![(0.5 + 0.001 * 2.0) + 0.001 * 2.0]);
    assert!((s2[0] - 0.504).abs() < 1e-15);
}

#[test]
fn interpreter_traces_values() {
    let p = pi_law();
    let mut it = Interpreter::new(&p).unwrap();
    let (mut s, mut out) = (vec![0.0], vec![0.0]);
    it.eval(&[5.0, 1.5, 1.0, 1.0], &mut s, &mut out).unwrap();
    let e = p.named.iter().find(|n| n.name == "e").unwrap().values[0];
    assert_eq!(it.value(e), 3.5);
    assert!(it.value(Value(9999)).is_nan());
}

/// `y0 = op(x0, x1)` for a binary op.
fn binary_program(op: BinaryOp) -> Program {
    let mut b = B::new(2, 0, 1);
    let (x, y) = (b.input(0), b.input(1));
    let r = b.bin(op, x, y);
    b.out(0, r);
    b.finish()
}

#[test]
fn min_max_are_ieee_minimum_maximum() {
    let nan = f64::NAN;
    // (a, b, minimum, maximum), from IEEE 754-2019 §9.6.
    let cases = [
        (1.0, 2.0, 1.0, 2.0),
        (-0.0, 0.0, -0.0, 0.0),
        (0.0, -0.0, -0.0, 0.0),
        (nan, 1.0, nan, nan),
        (1.0, nan, nan, nan),
        (f64::NEG_INFINITY, 5.0, f64::NEG_INFINITY, 5.0),
        (5e-324, 0.0, 0.0, 5e-324),
    ];
    let (pmin, pmax) = (binary_program(BinaryOp::Min), binary_program(BinaryOp::Max));
    for (a, b, lo, hi) in cases {
        let (out, _) = both(&pmin, &[a, b], &[]);
        assert!(same(out[0], lo), "min({a}, {b}) = {}", out[0]);
        let (out, _) = both(&pmax, &[a, b], &[]);
        assert!(same(out[0], hi), "max({a}, {b}) = {}", out[0]);
    }
}

#[test]
fn comparisons_are_ordered_and_ne_is_true_on_nan() {
    let nan = f64::NAN;
    // (op, a, b, expected)
    let cases = [
        (CmpOp::Lt, 1.0, 2.0, true),
        (CmpOp::Lt, nan, 2.0, false),
        (CmpOp::Ge, nan, nan, false),
        (CmpOp::Le, 2.0, 2.0, true),
        (CmpOp::Gt, f64::INFINITY, 1e308, true),
        (CmpOp::Eq, -0.0, 0.0, true),
        (CmpOp::Eq, nan, nan, false),
        (CmpOp::Ne, nan, nan, true),
        (CmpOp::Ne, 1.0, 1.0, false),
    ];
    for (op, a, b, want) in cases {
        let mut bld = B::new(2, 0, 1);
        let (x, y) = (bld.input(0), bld.input(1));
        let c = bld.cmp(op, x, y);
        let (t, f) = (bld.c(10.0), bld.c(20.0));
        let r = bld.select(c, t, f);
        bld.out(0, r);
        let (out, _) = both(&bld.finish(), &[a, b], &[]);
        assert_eq!(out[0], if want { 10.0 } else { 20.0 }, "{op:?}({a}, {b})");
    }
}

#[test]
fn boolean_logic_matches_truth_tables() {
    for (a, b) in [(1.0, 2.0), (3.0, 2.0)] {
        let mut bld = B::new(2, 0, 3);
        let (x, y) = (bld.input(0), bld.input(1));
        let lt = bld.cmp(CmpOp::Lt, x, y); // a < b
        let t = bld.bc(true);
        let not = bld.un(UnaryOp::Not, lt);
        let and = bld.bin(BinaryOp::And, lt, t);
        let or = bld.bin(BinaryOp::Or, not, lt);
        let (one, zero) = (bld.c(1.0), bld.c(0.0));
        for (i, c) in [not, and, or].into_iter().enumerate() {
            let r = bld.select(c, one, zero);
            bld.out(i as u32, r);
        }
        let (out, _) = both(&bld.finish(), &[a, b], &[]);
        let l = a < b;
        let f = |x: bool| if x { 1.0 } else { 0.0 };
        assert_eq!(out, vec![f(!l), f(l), 1.0], "a={a} b={b}");
    }
}

#[test]
fn transcendentals_use_rust_f64_methods() {
    type Reference = fn(f64) -> f64;
    let ops: [(UnaryOp, Reference); 10] = [
        (UnaryOp::Sin, f64::sin),
        (UnaryOp::Cos, f64::cos),
        (UnaryOp::Tan, f64::tan),
        (UnaryOp::Atan, f64::atan),
        (UnaryOp::Exp, f64::exp),
        (UnaryOp::Ln, f64::ln),
        (UnaryOp::Tanh, f64::tanh),
        (UnaryOp::Sqrt, f64::sqrt),
        (UnaryOp::Abs, f64::abs),
        (UnaryOp::Neg, |x| -x),
    ];
    for (op, f) in ops {
        let mut b = B::new(1, 0, 1);
        let x = b.input(0);
        let r = b.un(op, x);
        b.out(0, r);
        let p = b.finish();
        for x in [0.7, -2.5, 1e-300, 40.0, -0.0] {
            let (out, _) = both(&p, &[x], &[]);
            assert!(same(out[0], f(x)), "{op:?}({x})");
        }
    }
    for x in [(1.0, -2.0), (0.3, 4.5), (-0.0, -1.0)] {
        let (out, _) = both(&binary_program(BinaryOp::Atan2), &[x.0, x.1], &[]);
        assert!(same(out[0], x.0.atan2(x.1)));
        let (out, _) = both(&binary_program(BinaryOp::Pow), &[x.0.abs(), x.1], &[]);
        assert!(same(out[0], x.0.abs().powf(x.1)));
    }
}

#[test]
fn later_store_to_the_same_output_wins() {
    let mut b = B::new(1, 0, 1);
    let x = b.input(0);
    let two = b.c(2.0);
    let y = b.bin(BinaryOp::Mul, x, two);
    b.out(0, x);
    b.out(0, y);
    let (out, _) = both(&b.finish(), &[4.0], &[]);
    assert_eq!(out, vec![8.0]);
}

#[test]
fn wrong_buffer_lengths_are_errors_not_panics() {
    let p = pi_law();
    let k = Kernel::compile(&p).unwrap();
    let mut it = Interpreter::new(&p).unwrap();
    let (mut s, mut out) = (vec![0.0], vec![0.0]);
    let want = BufferError {
        buffer: Buffer::Input,
        expected: 4,
        got: 3,
    };
    assert_eq!(k.eval(&[1.0; 3], &mut s, &mut out), Err(want));
    assert_eq!(it.eval(&[1.0; 3], &mut s, &mut out), Err(want));
    let err = k.eval(&[1.0; 4], &mut [], &mut out).unwrap_err();
    assert_eq!((err.buffer, err.expected, err.got), (Buffer::State, 1, 0));
    let err = it.eval(&[1.0; 4], &mut s, &mut [0.0; 2]).unwrap_err();
    assert_eq!((err.buffer, err.expected, err.got), (Buffer::Output, 1, 2));
    assert!(err.to_string().contains("outputs"));
}

#[test]
fn kernels_are_send_and_sync_and_run_on_many_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Kernel>();
    let k = Arc::new(Kernel::compile(&pi_law()).unwrap());
    let handles: Vec<_> = (0..4)
        .map(|t| {
            let k = Arc::clone(&k);
            std::thread::spawn(move || {
                let (mut s, mut out) = (vec![0.0], vec![0.0]);
                k.eval(&[t as f64, 0.0, 1.0, 0.0], &mut s, &mut out)
                    .unwrap();
                out[0]
            })
        })
        .collect();
    let outs: Vec<f64> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    assert_eq!(outs, vec![0.0, 1.0, 2.0, 3.0]);
}

#[test]
fn disassembly_is_machine_code() {
    let text = servolaw_compiler::jit::disasm(&pi_law()).unwrap();
    assert!(text.contains("ret"), "{text}");
}

#[test]
fn verifier_rejects_broken_programs() {
    let good = pi_law();
    assert_eq!(verify(&good), Ok(()));
    let mut bad = good.clone();
    bad.insts[0] = Inst::Unary {
        op: UnaryOp::Neg,
        arg: Value(5),
    };
    assert!(verify(&bad).unwrap_err().contains("before it is defined"));
    let mut bad = good.clone();
    bad.spans.pop();
    assert!(verify(&bad).unwrap_err().contains("side tables"));
    let mut bad = good.clone();
    bad.insts[0] = Inst::Load {
        buf: Buffer::Input,
        offset: 4,
    };
    assert!(verify(&bad).unwrap_err().contains("outside"));

    let mut b = B::new(1, 1, 1);
    let x = b.input(0);
    b.set_state(0, x);
    b.state(0);
    assert!(verify(&b.finish()).unwrap_err().contains("after storing"));

    let mut b = B::new(1, 0, 1);
    let x = b.input(0);
    let c = b.cmp(CmpOp::Lt, x, x);
    b.out(0, c);
    let bad = b.finish();
    assert!(verify(&bad).unwrap_err().contains("expected F64"));
    // Neither backend accepts it; both say so instead of panicking.
    assert!(Kernel::compile(&bad).is_err());
    assert!(Interpreter::new(&bad).is_err());
    assert!(servolaw_compiler::jit::clif(&bad).is_err());
}

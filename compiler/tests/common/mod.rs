//! Shared test helpers: a small IR program builder, a seeded random program generator
//! covering every instruction, and NaN-aware bit comparison.
#![allow(dead_code)]

use rand::Rng;
use servolaw_compiler::ir::*;
use servolaw_lang::ast::PortClass;
use servolaw_lang::span::{FileId, Span};
use servolaw_lang::types::Shape;

/// Builds a program instruction by instruction; every instruction goes to the current
/// term.
pub struct B {
    pub p: Program,
    term: u32,
}

fn slot(name: &str, class: PortClass, len: u32) -> Vec<Slot> {
    if len == 0 {
        return Vec::new();
    }
    vec![Slot {
        name: name.into(),
        class,
        shape: Shape::Vec { len: len as usize },
        offset: 0,
        len,
    }]
}

impl B {
    pub fn new(inputs: u32, state: u32, outputs: u32) -> B {
        let layout = Layout {
            inputs: slot("x", PortClass::In, inputs),
            state: slot("s", PortClass::State, state),
            outputs: slot("y", PortClass::Out, outputs),
            input_len: inputs,
            state_len: state,
            output_len: outputs,
            state_init: vec![0.0; state as usize],
        };
        let mut b = B {
            p: Program {
                name: "test".into(),
                rate_hz: 1000.0,
                insts: Vec::new(),
                spans: Vec::new(),
                term_of: Vec::new(),
                terms: Vec::new(),
                layout,
                named: Vec::new(),
            },
            term: 0,
        };
        b.term("t0", 1, 1);
        b
    }

    /// Starts a new term; following instructions are attributed to it.
    pub fn term(&mut self, label: &str, line: usize, col: usize) -> u32 {
        let i = self.p.terms.len() as u32;
        self.p.terms.push(Term {
            label: label.into(),
            text: label.into(),
            line,
            col,
            span: Span::new(FileId(0), i as usize * 10, i as usize * 10 + 5),
        });
        self.term = i;
        i
    }

    pub fn push(&mut self, inst: Inst) -> Value {
        let v = Value(self.p.insts.len() as u32);
        self.p.insts.push(inst);
        let t = self.term as usize;
        self.p.spans.push(Span::new(FileId(0), t * 10, t * 10 + 5));
        self.p.term_of.push(self.term);
        v
    }

    pub fn c(&mut self, x: f64) -> Value {
        self.push(Inst::Const(x))
    }
    pub fn bc(&mut self, x: bool) -> Value {
        self.push(Inst::BoolConst(x))
    }
    pub fn input(&mut self, offset: u32) -> Value {
        self.push(Inst::Load {
            buf: Buffer::Input,
            offset,
        })
    }
    pub fn state(&mut self, offset: u32) -> Value {
        self.push(Inst::Load {
            buf: Buffer::State,
            offset,
        })
    }
    pub fn un(&mut self, op: UnaryOp, arg: Value) -> Value {
        self.push(Inst::Unary { op, arg })
    }
    pub fn bin(&mut self, op: BinaryOp, lhs: Value, rhs: Value) -> Value {
        self.push(Inst::Binary { op, lhs, rhs })
    }
    pub fn cmp(&mut self, op: CmpOp, lhs: Value, rhs: Value) -> Value {
        self.push(Inst::Cmp { op, lhs, rhs })
    }
    pub fn select(&mut self, cond: Value, then: Value, otherwise: Value) -> Value {
        self.push(Inst::Select {
            cond,
            then,
            otherwise,
        })
    }
    pub fn out(&mut self, offset: u32, value: Value) {
        self.push(Inst::Store {
            buf: Buffer::Output,
            offset,
            value,
        });
    }
    pub fn set_state(&mut self, offset: u32, value: Value) {
        self.push(Inst::Store {
            buf: Buffer::State,
            offset,
            value,
        });
    }
    pub fn name(&mut self, name: &str, values: Vec<Value>) {
        self.p.named.push(Named {
            name: name.into(),
            shape: Shape::Vec { len: values.len() },
            values,
        });
    }
    pub fn finish(self) -> Program {
        self.p
    }
}

/// Values that break naive code: NaNs, infinities, signed zeros, subnormals, extremes.
pub const SPECIAL: [f64; 16] = [
    f64::NAN,
    -f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    1e308,
    -1e-310,
    std::f64::consts::PI,
];

/// A random `f64`: half the time a special value, else a moderate random number.
pub fn random_f64(rng: &mut impl Rng) -> f64 {
    if rng.random_bool(0.5) {
        SPECIAL[rng.random_range(0..SPECIAL.len())]
    } else {
        rng.random_range(-10.0..10.0)
    }
}

pub fn random_vec(rng: &mut impl Rng, n: u32) -> Vec<f64> {
    (0..n).map(|_| random_f64(rng)).collect()
}

/// Equal bits, or both NaN (any NaN stands for any NaN).
pub fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

pub fn same_all(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(*x, *y))
}

/// Outputs then state after each cycle of `p` from `state0`, one after the other in
/// one list: on `kernel` if given, else on the interpreter. Compare two traces with
/// [`same_all`].
pub fn trace(
    p: &Program,
    kernel: Option<&servolaw_compiler::Kernel>,
    inputs: &[Vec<f64>],
    state0: &[f64],
) -> Vec<f64> {
    let mut interp = servolaw_compiler::Interpreter::new(p).expect("programs verify");
    let mut state = state0.to_vec();
    let mut out = vec![0.0; p.layout.output_len as usize];
    let mut trace = Vec::new();
    for x in inputs {
        match kernel {
            Some(k) => k.eval(x, &mut state, &mut out),
            None => interp.eval(x, &mut state, &mut out),
        }
        .expect("lengths match");
        trace.extend_from_slice(&out);
        trace.extend_from_slice(&state);
    }
    trace
}

const UNARY: [UnaryOp; 10] = [
    UnaryOp::Neg,
    UnaryOp::Abs,
    UnaryOp::Sqrt,
    UnaryOp::Sin,
    UnaryOp::Cos,
    UnaryOp::Tan,
    UnaryOp::Atan,
    UnaryOp::Exp,
    UnaryOp::Ln,
    UnaryOp::Tanh,
];
const BINARY: [BinaryOp; 8] = [
    BinaryOp::Add,
    BinaryOp::Sub,
    BinaryOp::Mul,
    BinaryOp::Div,
    BinaryOp::Min,
    BinaryOp::Max,
    BinaryOp::Atan2,
    BinaryOp::Pow,
];
const CMP: [CmpOp; 6] = [
    CmpOp::Lt,
    CmpOp::Le,
    CmpOp::Gt,
    CmpOp::Ge,
    CmpOp::Eq,
    CmpOp::Ne,
];

fn pick<T: Copy>(rng: &mut impl Rng, xs: &[T]) -> T {
    xs[rng.random_range(0..xs.len())]
}

/// A random well-formed program of about `size` instructions that uses every kind of
/// instruction, state loads and stores (never loading a word after storing it), and
/// repeated stores to one output.
pub fn random_program(rng: &mut impl Rng, size: usize) -> Program {
    let (ni, ns, no) = (
        rng.random_range(1..6),
        rng.random_range(0..4),
        rng.random_range(1..4),
    );
    let mut b = B::new(ni, ns, no);
    let mut f: Vec<Value> = vec![b.input(0)];
    let mut bools: Vec<Value> = Vec::new();
    let mut stored = vec![false; ns as usize];
    for _ in 0..size {
        if rng.random_bool(0.1) {
            b.term("t", 1 + rng.random_range(0..20), 1);
        }
        let v = match rng.random_range(0..13) {
            0 => b.c(if rng.random_bool(0.5) {
                pick(rng, &SPECIAL)
            } else {
                rng.random_range(-3.0..3.0)
            }),
            1 | 2 => b.input(rng.random_range(0..ni)),
            3 if ns > 0 => {
                let w = rng.random_range(0..ns);
                if stored[w as usize] {
                    continue;
                }
                b.state(w)
            }
            4 => {
                let a = pick(rng, &f);
                b.un(pick(rng, &UNARY), a)
            }
            5..=7 => {
                let (x, y) = (pick(rng, &f), pick(rng, &f));
                b.bin(pick(rng, &BINARY), x, y)
            }
            8 => {
                let (x, y) = (pick(rng, &f), pick(rng, &f));
                let c = b.cmp(pick(rng, &CMP), x, y);
                bools.push(c);
                continue;
            }
            9 => {
                let c = match rng.random_range(0..4) {
                    0 => b.bc(rng.random_bool(0.5)),
                    1 if !bools.is_empty() => {
                        let x = pick(rng, &bools);
                        b.un(UnaryOp::Not, x)
                    }
                    _ if !bools.is_empty() => {
                        let (x, y) = (pick(rng, &bools), pick(rng, &bools));
                        let op = if rng.random_bool(0.5) {
                            BinaryOp::And
                        } else {
                            BinaryOp::Or
                        };
                        b.bin(op, x, y)
                    }
                    _ => b.bc(true),
                };
                bools.push(c);
                continue;
            }
            10 if !bools.is_empty() => {
                let (c, x, y) = (pick(rng, &bools), pick(rng, &f), pick(rng, &f));
                b.select(c, x, y)
            }
            11 => {
                let x = pick(rng, &f);
                b.out(rng.random_range(0..no), x);
                continue;
            }
            12 if ns > 0 => {
                let (w, x) = (rng.random_range(0..ns), pick(rng, &f));
                b.set_state(w, x);
                stored[w as usize] = true;
                continue;
            }
            _ => {
                // Identities the simplifier looks for, so it is exercised too.
                let x = pick(rng, &f);
                let k = b.c(pick(rng, &[1.0, 0.0, -0.0, -1.0]));
                let op = pick(
                    rng,
                    &[BinaryOp::Mul, BinaryOp::Div, BinaryOp::Add, BinaryOp::Sub],
                );
                if rng.random_bool(0.5) {
                    b.bin(op, x, k)
                } else {
                    b.bin(op, k, x)
                }
            }
        };
        f.push(v);
    }
    for o in 0..no {
        let x = pick(rng, &f);
        b.out(o, x);
    }
    let last = f.len();
    let named: Vec<Value> = f[last.saturating_sub(2)..].to_vec();
    b.name("tail", named);
    b.finish()
}

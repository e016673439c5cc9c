//! The reference interpreter: the semantics every backend must reproduce bit for bit.
//!
//! An [`Interpreter`] decodes a [`Program`] once into a flat tape of operations over a
//! scratch array with one `f64` slot per SSA value (booleans are stored as `1.0` and
//! `0.0`). Constants are written into the scratch array when the tape is built, so a
//! cycle only runs loads, arithmetic and stores, and allocates nothing.
//!
//! The scalar operations themselves live in [`math`] so that constant folding and the
//! JIT's transcendental calls use exactly the same Rust code as the interpreter.

use crate::error::{BufferError, InternalError};
use crate::ir::{BinaryOp, Buffer, CmpOp, Inst, Layout, Program, UnaryOp, Value};

/// Scalar operations shared by the interpreter, constant folding and the JIT.
pub mod math {
    use crate::ir::{BinaryOp, CmpOp, UnaryOp};

    /// IEEE 754-2019 `minimum`: NaN if either operand is NaN, and −0 < +0 (Cranelift's
    /// `fmin`).
    pub fn minimum(a: f64, b: f64) -> f64 {
        if a.is_nan() || b.is_nan() {
            f64::NAN
        } else if a < b {
            a
        } else if b < a {
            b
        } else {
            // Equal: identical bits, or ±0 where the result is −0 if either is.
            f64::from_bits(a.to_bits() | b.to_bits())
        }
    }

    /// IEEE 754-2019 `maximum`: NaN if either operand is NaN, and −0 < +0 (Cranelift's
    /// `fmax`).
    pub fn maximum(a: f64, b: f64) -> f64 {
        if a.is_nan() || b.is_nan() {
            f64::NAN
        } else if a > b {
            a
        } else if b > a {
            b
        } else {
            // Equal: identical bits, or ±0 where the result is +0 if either is.
            f64::from_bits(a.to_bits() & b.to_bits())
        }
    }

    /// `sin`, with the C ABI so the JIT can call it.
    pub extern "C" fn sin(x: f64) -> f64 {
        x.sin()
    }
    /// `cos`, with the C ABI so the JIT can call it.
    pub extern "C" fn cos(x: f64) -> f64 {
        x.cos()
    }
    /// `tan`, with the C ABI so the JIT can call it.
    pub extern "C" fn tan(x: f64) -> f64 {
        x.tan()
    }
    /// `atan`, with the C ABI so the JIT can call it.
    pub extern "C" fn atan(x: f64) -> f64 {
        x.atan()
    }
    /// `exp`, with the C ABI so the JIT can call it.
    pub extern "C" fn exp(x: f64) -> f64 {
        x.exp()
    }
    /// Natural logarithm, with the C ABI so the JIT can call it.
    pub extern "C" fn ln(x: f64) -> f64 {
        x.ln()
    }
    /// `tanh`, with the C ABI so the JIT can call it.
    pub extern "C" fn tanh(x: f64) -> f64 {
        x.tanh()
    }
    /// `atan2(y, x)`, with the C ABI so the JIT can call it.
    pub extern "C" fn atan2(y: f64, x: f64) -> f64 {
        y.atan2(x)
    }
    /// `x` to the power `y`, with the C ABI so the JIT can call it.
    pub extern "C" fn pow(x: f64, y: f64) -> f64 {
        x.powf(y)
    }

    /// The library function a transcendental unary op calls (`None` for the others).
    pub fn unary_call(op: UnaryOp) -> Option<(&'static str, extern "C" fn(f64) -> f64)> {
        Some(match op {
            UnaryOp::Sin => ("servolaw_sin", sin),
            UnaryOp::Cos => ("servolaw_cos", cos),
            UnaryOp::Tan => ("servolaw_tan", tan),
            UnaryOp::Atan => ("servolaw_atan", atan),
            UnaryOp::Exp => ("servolaw_exp", exp),
            UnaryOp::Ln => ("servolaw_ln", ln),
            UnaryOp::Tanh => ("servolaw_tanh", tanh),
            UnaryOp::Neg | UnaryOp::Abs | UnaryOp::Sqrt | UnaryOp::Not => return None,
        })
    }

    /// The library function a transcendental binary op calls (`None` for the others).
    pub fn binary_call(op: BinaryOp) -> Option<(&'static str, extern "C" fn(f64, f64) -> f64)> {
        match op {
            BinaryOp::Atan2 => Some(("servolaw_atan2", atan2)),
            BinaryOp::Pow => Some(("servolaw_pow", pow)),
            _ => None,
        }
    }

    /// A unary op on `f64` (`Not` treats nonzero as true and gives `1.0`/`0.0`).
    pub fn unary(op: UnaryOp, x: f64) -> f64 {
        match op {
            UnaryOp::Neg => -x,
            UnaryOp::Abs => x.abs(),
            UnaryOp::Sqrt => x.sqrt(),
            UnaryOp::Not => bool_f64(x == 0.0),
            _ => match unary_call(op) {
                Some((_, f)) => f(x),
                None => f64::NAN,
            },
        }
    }

    /// A binary op on `f64` (`And`/`Or` treat nonzero as true and give `1.0`/`0.0`).
    pub fn binary(op: BinaryOp, a: f64, b: f64) -> f64 {
        match op {
            BinaryOp::Add => a + b,
            BinaryOp::Sub => a - b,
            BinaryOp::Mul => a * b,
            BinaryOp::Div => a / b,
            BinaryOp::Min => minimum(a, b),
            BinaryOp::Max => maximum(a, b),
            BinaryOp::Atan2 => atan2(a, b),
            BinaryOp::Pow => pow(a, b),
            BinaryOp::And => bool_f64(a != 0.0 && b != 0.0),
            BinaryOp::Or => bool_f64(a != 0.0 || b != 0.0),
        }
    }

    /// An ordered comparison: false whenever an operand is NaN, except `Ne`.
    pub fn compare(op: CmpOp, a: f64, b: f64) -> bool {
        match op {
            CmpOp::Lt => a < b,
            CmpOp::Le => a <= b,
            CmpOp::Gt => a > b,
            CmpOp::Ge => a >= b,
            CmpOp::Eq => a == b,
            CmpOp::Ne => a != b,
        }
    }

    /// The interpreter's encoding of a boolean.
    pub fn bool_f64(b: bool) -> f64 {
        if b {
            1.0
        } else {
            0.0
        }
    }
}

/// One decoded instruction. Operands and destinations index the scratch array.
#[derive(Clone, Copy, Debug)]
enum Op {
    LoadIn {
        dst: u32,
        off: u32,
    },
    LoadState {
        dst: u32,
        off: u32,
    },
    Add {
        dst: u32,
        a: u32,
        b: u32,
    },
    Sub {
        dst: u32,
        a: u32,
        b: u32,
    },
    Mul {
        dst: u32,
        a: u32,
        b: u32,
    },
    Div {
        dst: u32,
        a: u32,
        b: u32,
    },
    Neg {
        dst: u32,
        a: u32,
    },
    Unary {
        op: UnaryOp,
        dst: u32,
        a: u32,
    },
    Binary {
        op: BinaryOp,
        dst: u32,
        a: u32,
        b: u32,
    },
    Cmp {
        op: CmpOp,
        dst: u32,
        a: u32,
        b: u32,
    },
    Select {
        dst: u32,
        c: u32,
        t: u32,
        e: u32,
    },
    StoreState {
        off: u32,
        a: u32,
    },
    StoreOut {
        off: u32,
        a: u32,
    },
}

/// The reference interpreter for one program, with its scratch space allocated once.
#[derive(Clone, Debug)]
pub struct Interpreter {
    tape: Vec<Op>,
    scratch: Vec<f64>,
    layout: Layout,
}

impl Interpreter {
    /// Decodes `p` into a tape. Fails only if `p` does not verify (a compiler bug).
    pub fn new(p: &Program) -> Result<Interpreter, InternalError> {
        crate::verify::verify(p)
            .map_err(|e| InternalError::new(format!("interpreting `{}`: {e}", p.name)))?;
        let mut scratch = vec![0.0; p.insts.len()];
        let mut tape = Vec::with_capacity(p.insts.len());
        for (i, inst) in p.insts.iter().enumerate() {
            let dst = i as u32;
            let op = match *inst {
                Inst::Const(c) => {
                    scratch[i] = c;
                    continue;
                }
                Inst::BoolConst(b) => {
                    scratch[i] = math::bool_f64(b);
                    continue;
                }
                other => decode(dst, other),
            };
            tape.extend(op);
        }
        Ok(Interpreter {
            tape,
            scratch,
            layout: p.layout.clone(),
        })
    }

    /// The layout whose buffer lengths [`Interpreter::eval`] expects.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Runs one cycle: reads `inputs` and `state`, writes `state` and `outputs`.
    pub fn eval(
        &mut self,
        inputs: &[f64],
        state: &mut [f64],
        outputs: &mut [f64],
    ) -> Result<(), BufferError> {
        BufferError::check(&self.layout, inputs.len(), state.len(), outputs.len())?;
        let s = &mut self.scratch;
        for op in &self.tape {
            match *op {
                Op::LoadIn { dst, off } => s[dst as usize] = inputs[off as usize],
                Op::LoadState { dst, off } => s[dst as usize] = state[off as usize],
                Op::Add { dst, a, b } => s[dst as usize] = s[a as usize] + s[b as usize],
                Op::Sub { dst, a, b } => s[dst as usize] = s[a as usize] - s[b as usize],
                Op::Mul { dst, a, b } => s[dst as usize] = s[a as usize] * s[b as usize],
                Op::Div { dst, a, b } => s[dst as usize] = s[a as usize] / s[b as usize],
                Op::Neg { dst, a } => s[dst as usize] = -s[a as usize],
                Op::Unary { op, dst, a } => s[dst as usize] = math::unary(op, s[a as usize]),
                Op::Binary { op, dst, a, b } => {
                    s[dst as usize] = math::binary(op, s[a as usize], s[b as usize])
                }
                Op::Cmp { op, dst, a, b } => {
                    s[dst as usize] =
                        math::bool_f64(math::compare(op, s[a as usize], s[b as usize]))
                }
                Op::Select { dst, c, t, e } => {
                    s[dst as usize] = if s[c as usize] != 0.0 {
                        s[t as usize]
                    } else {
                        s[e as usize]
                    }
                }
                Op::StoreState { off, a } => state[off as usize] = s[a as usize],
                Op::StoreOut { off, a } => outputs[off as usize] = s[a as usize],
            }
        }
        Ok(())
    }

    /// The value `v` had in the last [`Interpreter::eval`] (booleans as `1.0`/`0.0`;
    /// NaN for a value that does not exist or is a store), for tracing.
    pub fn value(&self, v: Value) -> f64 {
        self.scratch.get(v.0 as usize).copied().unwrap_or(f64::NAN)
    }
}

/// Decodes the instruction defining (or, for stores, at) index `dst`; constants have
/// no tape entry because they are preloaded into the scratch array.
fn decode(dst: u32, inst: Inst) -> Option<Op> {
    Some(match inst {
        Inst::Load {
            buf: Buffer::State,
            offset,
        } => Op::LoadState { dst, off: offset },
        Inst::Load { offset, .. } => Op::LoadIn { dst, off: offset },
        Inst::Unary {
            op: UnaryOp::Neg,
            arg,
        } => Op::Neg { dst, a: arg.0 },
        Inst::Unary { op, arg } => Op::Unary { op, dst, a: arg.0 },
        Inst::Binary { op, lhs, rhs } => {
            let (a, b) = (lhs.0, rhs.0);
            match op {
                BinaryOp::Add => Op::Add { dst, a, b },
                BinaryOp::Sub => Op::Sub { dst, a, b },
                BinaryOp::Mul => Op::Mul { dst, a, b },
                BinaryOp::Div => Op::Div { dst, a, b },
                _ => Op::Binary { op, dst, a, b },
            }
        }
        Inst::Cmp { op, lhs, rhs } => Op::Cmp {
            op,
            dst,
            a: lhs.0,
            b: rhs.0,
        },
        Inst::Select {
            cond,
            then,
            otherwise,
        } => Op::Select {
            dst,
            c: cond.0,
            t: then.0,
            e: otherwise.0,
        },
        Inst::Store {
            buf: Buffer::State,
            offset,
            value,
        } => Op::StoreState {
            off: offset,
            a: value.0,
        },
        Inst::Store { offset, value, .. } => Op::StoreOut {
            off: offset,
            a: value.0,
        },
        Inst::Const(_) | Inst::BoolConst(_) => return None,
    })
}

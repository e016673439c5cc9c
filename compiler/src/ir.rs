//! The scalar IR: straight-line SSA code over `f64` and booleans.
//!
//! A [`Program`] is what both backends execute and what the op counter counts. It is a
//! list of instructions; instruction `i` defines the value [`Value`]`(i)`, and an
//! instruction only uses values defined before it, so the list is already in a valid
//! execution order and there are no blocks, phis or loops. Conditionals are
//! [`Inst::Select`]s: both arms are always computed.
//!
//! # Memory
//!
//! A kernel sees three flat `f64` buffers, described by [`Layout`]:
//! - **inputs** (read-only): every `in`, `gain`, `feedback` and `model` port;
//! - **state** (read-write): `state` ports, `prev` delays, latches and the state of
//!   stdlib calls, one slot group per call site;
//! - **outputs** (write-only): every `out` port.
//!
//! A port's words are stored in the order of [`servolaw_lang::types::Shape::words`]:
//! vectors in order, dense matrices column-major (word `c * rows + r` holds entry
//! (r, c), as nalgebra and LAPACK store them), a `diag` as its diagonal, a `blockdiag`
//! block after block, each block column-major.
//!
//! # Semantics
//!
//! Arithmetic is IEEE 754 binary64 with round-to-nearest, one rounding per
//! instruction (there is no fused multiply-add). `Min`/`Max` follow IEEE 754-2019
//! `minimum`/`maximum` (Cranelift's `fmin`/`fmax`): a NaN operand gives NaN and
//! −0 < +0. Comparisons are ordered: any comparison with a NaN is false except `Ne`.
//! Transcendental operations call the platform's libm through Rust's `f64` methods, in
//! the interpreter and in the JIT alike, so both backends give the same bits.
//!
//! Within a cycle every [`Inst::Load`] of a state word comes before any
//! [`Inst::Store`] to that word; lowering forwards updated values through SSA instead
//! of reloading them. Stores to outputs and state happen in instruction order.
//!
//! # Side tables
//!
//! [`Program::spans`] gives, for each instruction, the source span of the term it is
//! attributed to, and [`Program::term_of`] the index into [`Program::terms`] (a `let`
//! or a top-level term of an output). Passes keep these tables in step with the
//! instruction list so counts and errors still point at the source after folding.

use serde::Serialize;
use servolaw_lang::ast::PortClass;
use servolaw_lang::span::Span;
use servolaw_lang::types::Shape;

/// An SSA value: the result of instruction number `.0`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Value(pub u32);

/// The type of a value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum IrType {
    F64,
    Bool,
}

/// Which kernel buffer a load or store addresses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Buffer {
    Input,
    State,
    Output,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum UnaryOp {
    Neg,
    Abs,
    Sqrt,
    Sin,
    Cos,
    Tan,
    Atan,
    Exp,
    Ln,
    Tanh,
    /// Boolean negation (operand and result `Bool`).
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum BinaryOp {
    Add,
    Sub,
    Mul,
    Div,
    Min,
    Max,
    Atan2,
    Pow,
    /// Boolean and/or (operands and result `Bool`).
    And,
    Or,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Inst {
    /// An `f64` constant (compared by bits: `-0.0` and `0.0` are different constants).
    Const(f64),
    BoolConst(bool),
    /// Reads word `offset` of the input or state buffer.
    Load {
        buf: Buffer,
        offset: u32,
    },
    Unary {
        op: UnaryOp,
        arg: Value,
    },
    Binary {
        op: BinaryOp,
        lhs: Value,
        rhs: Value,
    },
    /// Compares two `F64`s, giving a `Bool`.
    Cmp {
        op: CmpOp,
        lhs: Value,
        rhs: Value,
    },
    /// `if cond { then } else { otherwise }` on `F64` operands (cond is `Bool`).
    Select {
        cond: Value,
        then: Value,
        otherwise: Value,
    },
    /// Writes an `F64` to word `offset` of the state or output buffer. Defines no
    /// usable value.
    Store {
        buf: Buffer,
        offset: u32,
        value: Value,
    },
}

impl Inst {
    /// The type of the value this instruction defines (`None` for stores).
    pub fn ty(&self) -> Option<IrType> {
        match self {
            Inst::BoolConst(_) | Inst::Cmp { .. } => Some(IrType::Bool),
            Inst::Unary {
                op: UnaryOp::Not, ..
            }
            | Inst::Binary {
                op: BinaryOp::And | BinaryOp::Or,
                ..
            } => Some(IrType::Bool),
            Inst::Store { .. } => None,
            _ => Some(IrType::F64),
        }
    }

    /// The values this instruction reads.
    pub fn args(&self) -> impl Iterator<Item = Value> {
        let (a, b, c) = match *self {
            Inst::Unary { arg, .. } => (Some(arg), None, None),
            Inst::Binary { lhs, rhs, .. } | Inst::Cmp { lhs, rhs, .. } => {
                (Some(lhs), Some(rhs), None)
            }
            Inst::Select {
                cond,
                then,
                otherwise,
            } => (Some(cond), Some(then), Some(otherwise)),
            Inst::Store { value, .. } => (Some(value), None, None),
            Inst::Const(_) | Inst::BoolConst(_) | Inst::Load { .. } => (None, None, None),
        };
        a.into_iter().chain(b).chain(c)
    }
}

/// A source term that operations are attributed to: a `let`, or one top-level
/// additive term of an output or state assignment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Term {
    /// The row label: the `let`'s `///` doc line if it has one, else the source text.
    pub label: String,
    pub text: String,
    pub line: usize,
    pub col: usize,
    pub span: Span,
}

/// One port or state group in a buffer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Slot {
    pub name: String,
    /// The port class; internal state (prev, latch, call state) uses `State`.
    pub class: PortClass,
    pub shape: Shape,
    pub offset: u32,
    pub len: u32,
}

/// Where everything lives in the three kernel buffers, and the state's initial value.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Layout {
    pub inputs: Vec<Slot>,
    pub state: Vec<Slot>,
    pub outputs: Vec<Slot>,
    pub input_len: u32,
    pub state_len: u32,
    pub output_len: u32,
    /// The state buffer at the first cycle (length `state_len`).
    pub state_init: Vec<f64>,
}

impl Layout {
    pub fn input(&self, name: &str) -> Option<&Slot> {
        self.inputs.iter().find(|s| s.name == name)
    }

    pub fn output(&self, name: &str) -> Option<&Slot> {
        self.outputs.iter().find(|s| s.name == name)
    }

    pub fn state_slot(&self, name: &str) -> Option<&Slot> {
        self.state.iter().find(|s| s.name == name)
    }
}

/// A named source value (a `let`, port or state) and the IR values of its words, for
/// `--trace`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Named {
    pub name: String,
    pub shape: Shape,
    pub values: Vec<Value>,
}

/// A lowered, optimised law: what the interpreter runs and the JIT compiles.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Program {
    pub name: String,
    pub rate_hz: f64,
    pub insts: Vec<Inst>,
    /// Side table: the source span each instruction is attributed to.
    pub spans: Vec<Span>,
    /// Side table: index into `terms` for each instruction.
    pub term_of: Vec<u32>,
    pub terms: Vec<Term>,
    pub layout: Layout,
    pub named: Vec<Named>,
}

impl Program {
    pub fn ty(&self, v: Value) -> IrType {
        self.insts[v.0 as usize].ty().unwrap_or(IrType::F64)
    }
}

/// A readable listing: the layout, then one instruction per line, with a comment line
/// wherever the attributed source term changes. Snapshots of it pin down what lowering
/// and the passes produce.
impl std::fmt::Display for Program {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "program {} ({} Hz)", self.name, self.rate_hz)?;
        let slots = |f: &mut std::fmt::Formatter<'_>, what: &str, s: &[Slot]| {
            let list: Vec<String> = s
                .iter()
                .map(|s| format!("{}@{}:{}", s.name, s.offset, s.shape))
                .collect();
            writeln!(f, "  {what}: {}", list.join(" "))
        };
        slots(f, "inputs", &self.layout.inputs)?;
        slots(f, "state", &self.layout.state)?;
        slots(f, "outputs", &self.layout.outputs)?;
        let mut term = u32::MAX;
        for (i, inst) in self.insts.iter().enumerate() {
            let t = self.term_of.get(i).copied().unwrap_or(0);
            if t != term {
                term = t;
                if let Some(t) = self.terms.get(t as usize) {
                    writeln!(f, "  ; {} ({}:{})", t.label, t.line, t.col)?;
                }
            }
            writeln!(f, "  {}", InstDisplay(i, inst))?;
        }
        Ok(())
    }
}

struct InstDisplay<'a>(usize, &'a Inst);

impl std::fmt::Display for InstDisplay<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let buf = |b: &Buffer| match b {
            Buffer::Input => "input",
            Buffer::State => "state",
            Buffer::Output => "output",
        };
        let lower = |s: String| s.to_lowercase();
        let i = self.0;
        match self.1 {
            Inst::Const(x) => write!(f, "v{i} = const {x:?}"),
            Inst::BoolConst(b) => write!(f, "v{i} = const {b}"),
            Inst::Load { buf: b, offset } => write!(f, "v{i} = load {}[{offset}]", buf(b)),
            Inst::Unary { op, arg } => write!(f, "v{i} = {} v{}", lower(format!("{op:?}")), arg.0),
            Inst::Binary { op, lhs, rhs } => {
                write!(
                    f,
                    "v{i} = {} v{}, v{}",
                    lower(format!("{op:?}")),
                    lhs.0,
                    rhs.0
                )
            }
            Inst::Cmp { op, lhs, rhs } => {
                write!(
                    f,
                    "v{i} = cmp.{} v{}, v{}",
                    lower(format!("{op:?}")),
                    lhs.0,
                    rhs.0
                )
            }
            Inst::Select {
                cond,
                then,
                otherwise,
            } => write!(
                f,
                "v{i} = select v{}, v{}, v{}",
                cond.0, then.0, otherwise.0
            ),
            Inst::Store {
                buf: b,
                offset,
                value,
            } => write!(f, "store {}[{offset}], v{}", buf(b), value.0),
        }
    }
}

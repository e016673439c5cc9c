//! Resolved types: a shape with concrete sizes, an element kind, and the spaces a value
//! lives in. The checker computes one [`Ty`] for every expression of a checked law.

use serde::Serialize;

/// The largest size a shape may have in either direction (a `blockdiag` counts its
/// blocks together), wherever the size comes from: the law's text, `--dof`/`--size`,
/// or a robot's joint count. Far above any manipulator's joint count; what it bounds
/// is the memory of checking and lowering, where a matrix's structure is kept entry by
/// entry.
pub const MAX_SIZE: usize = 256;

/// A static shape with all sizes bound.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Shape {
    Scalar,
    Vec {
        len: usize,
    },
    /// A dense `rows × cols` matrix, stored column-major: word `c * rows + r` holds
    /// entry (r, c), as in nalgebra and LAPACK.
    Mat {
        rows: usize,
        cols: usize,
    },
    /// A diagonal matrix, stored as its diagonal.
    Diag {
        len: usize,
    },
    /// Square blocks along the diagonal, stored block after block, each column-major.
    BlockDiag {
        blocks: Vec<usize>,
    },
}

impl Shape {
    /// Number of rows (1 for a scalar).
    pub fn rows(&self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Vec { len } | Shape::Diag { len } => *len,
            Shape::Mat { rows, .. } => *rows,
            Shape::BlockDiag { blocks } => blocks.iter().sum(),
        }
    }

    /// Number of columns (1 for a scalar or a vector).
    pub fn cols(&self) -> usize {
        match self {
            Shape::Scalar | Shape::Vec { .. } => 1,
            Shape::Mat { cols, .. } => *cols,
            Shape::Diag { len } => *len,
            Shape::BlockDiag { blocks } => blocks.iter().sum(),
        }
    }

    /// How many `f64` words the value occupies in a kernel buffer.
    pub fn words(&self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Vec { len } | Shape::Diag { len } => *len,
            Shape::Mat { rows, cols } => rows * cols,
            Shape::BlockDiag { blocks } => blocks.iter().map(|b| b * b).sum(),
        }
    }

    pub fn is_matrix_like(&self) -> bool {
        matches!(
            self,
            Shape::Mat { .. } | Shape::Diag { .. } | Shape::BlockDiag { .. }
        )
    }
}

impl std::fmt::Display for Shape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Shape::Scalar => write!(f, "scalar"),
            Shape::Vec { len } => write!(f, "vec[{len}]"),
            Shape::Mat { rows, cols } => write!(f, "mat[{rows}, {cols}]"),
            Shape::Diag { len } => write!(f, "diag[{len}]"),
            Shape::BlockDiag { blocks } => {
                let b: Vec<String> = blocks.iter().map(|b| b.to_string()).collect();
                write!(f, "blockdiag[{}]", b.join(", "))
            }
        }
    }
}

/// The space a vector (or one side of a matrix) lives in. `Any` is unknown or
/// space-polymorphic (a constant, a gain) and agrees with every space.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Space {
    Any,
    Joint,
    Task,
    Motor,
}

impl Space {
    /// The meet of two spaces, or `None` when they disagree.
    pub fn unify(self, other: Space) -> Option<Space> {
        match (self, other) {
            (Space::Any, s) | (s, Space::Any) => Some(s),
            (a, b) if a == b => Some(a),
            _ => None,
        }
    }
}

impl std::fmt::Display for Space {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Space::Any => "any",
            Space::Joint => "joint",
            Space::Task => "task",
            Space::Motor => "motor",
        })
    }
}

/// Whether a value holds reals or truth values (comparisons, `latch`, `any`, `all`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Elem {
    Real,
    Bool,
}

/// The type of a value. A vector lives in `rows` (and `cols` is `Any`); a matrix maps
/// `cols` space to `rows` space. A diagonal or block-diagonal matrix whose spaces are
/// both `Any` scales in place: its product with a vector keeps the vector's space.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize)]
pub struct Ty {
    pub elem: Elem,
    pub shape: Shape,
    pub rows: Space,
    pub cols: Space,
}

impl Ty {
    pub fn real(shape: Shape, rows: Space, cols: Space) -> Ty {
        Ty {
            elem: Elem::Real,
            shape,
            rows,
            cols,
        }
    }

    pub fn scalar() -> Ty {
        Ty::real(Shape::Scalar, Space::Any, Space::Any)
    }

    pub fn boolean(shape: Shape, rows: Space) -> Ty {
        Ty {
            elem: Elem::Bool,
            shape,
            rows,
            cols: Space::Any,
        }
    }
}

impl std::fmt::Display for Ty {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.elem == Elem::Bool {
            write!(f, "bool ")?;
        }
        write!(f, "{}", self.shape)?;
        match (&self.shape, self.rows, self.cols) {
            (_, Space::Any, Space::Any) => Ok(()),
            (Shape::Scalar | Shape::Vec { .. }, r, _) => write!(f, " @ {r}"),
            (_, r, c) if r == c => write!(f, " @ {r}"),
            (_, r, c) => write!(f, " @ {c} -> {r}"),
        }
    }
}

//! The generator's model of the checker's types: shapes, spaces and the rules that give
//! an expression its type (docs/language.md, "Expressions").
//!
//! The generator computes the type every generated expression will have, so it only
//! combines values the checker accepts. These rules restate the checker's on purpose:
//! a law that fails to check means either this model or the checker is wrong, and the
//! test prints the law so a person can tell which.

/// A space a vector (or one side of a matrix) lives in; `Any` agrees with everything.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sp {
    Any,
    Joint,
    Task,
}

impl Sp {
    /// The meet of two spaces, `None` when they disagree.
    pub fn unify(self, o: Sp) -> Option<Sp> {
        match (self, o) {
            (Sp::Any, s) | (s, Sp::Any) => Some(s),
            (a, b) if a == b => Some(a),
            _ => None,
        }
    }

    /// The keyword of the space in a type annotation.
    pub fn word(self) -> &'static str {
        match self {
            Sp::Any => "any",
            Sp::Joint => "joint",
            Sp::Task => "task",
        }
    }
}

/// A static shape with concrete sizes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Sh {
    Scalar,
    Vec(usize),
    Mat(usize, usize),
    Diag(usize),
    Block(Vec<usize>),
}

impl Sh {
    pub fn rows(&self) -> usize {
        match self {
            Sh::Scalar => 1,
            Sh::Vec(k) | Sh::Diag(k) => *k,
            Sh::Mat(r, _) => *r,
            Sh::Block(b) => b.iter().sum(),
        }
    }

    pub fn cols(&self) -> usize {
        match self {
            Sh::Scalar | Sh::Vec(_) => 1,
            Sh::Mat(_, c) => *c,
            Sh::Diag(k) => *k,
            Sh::Block(b) => b.iter().sum(),
        }
    }

    pub fn matrix_like(&self) -> bool {
        matches!(self, Sh::Mat(..) | Sh::Diag(_) | Sh::Block(_))
    }

    /// Scalars, vectors and dense matrices: what element-wise builtins accept.
    pub fn dense(&self) -> bool {
        matches!(self, Sh::Scalar | Sh::Vec(_) | Sh::Mat(..))
    }

    /// The shape as written in a declaration, with `n` for the joint count.
    pub fn text(&self, n: usize) -> String {
        let s = |k: usize| {
            if k == n {
                "n".to_string()
            } else {
                k.to_string()
            }
        };
        match self {
            Sh::Scalar => "scalar".into(),
            Sh::Vec(k) => format!("vec[{}]", s(*k)),
            Sh::Mat(r, c) => format!("mat[{}, {}]", s(*r), s(*c)),
            Sh::Diag(k) => format!("diag[{}]", s(*k)),
            Sh::Block(b) => {
                let b: Vec<String> = b.iter().map(|k| s(*k)).collect();
                format!("blockdiag[{}]", b.join(", "))
            }
        }
    }
}

/// The type of a value: truth values or reals, a shape, and the spaces of its rows and
/// columns (a vector's `c` is always `Any`; a scalar's spaces are both `Any`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ty {
    pub boolean: bool,
    pub sh: Sh,
    pub r: Sp,
    pub c: Sp,
}

impl Ty {
    pub fn real(sh: Sh, r: Sp, c: Sp) -> Ty {
        Ty {
            boolean: false,
            sh,
            r,
            c,
        }
    }

    pub fn scalar() -> Ty {
        Ty::real(Sh::Scalar, Sp::Any, Sp::Any)
    }

    pub fn vec(k: usize, s: Sp) -> Ty {
        Ty::real(Sh::Vec(k), s, Sp::Any)
    }

    pub fn boolean(sh: Sh, r: Sp) -> Ty {
        Ty {
            boolean: true,
            sh,
            r,
            c: Sp::Any,
        }
    }

    /// A square matrix with both spaces `Any` scales in place (a gain, `eye`).
    pub fn in_place(&self) -> bool {
        self.r == Sp::Any && self.c == Sp::Any && self.sh.rows() == self.sh.cols()
    }

    /// The type as written after `:` in a port declaration (reals only).
    pub fn text(&self, n: usize) -> String {
        let sh = self.sh.text(n);
        match (&self.sh, self.r, self.c) {
            (Sh::Scalar, ..) | (_, Sp::Any, Sp::Any) => sh,
            (Sh::Vec(_), r, _) => format!("{sh} @ {}", r.word()),
            (_, r, c) if r == c => format!("{sh} @ {}", r.word()),
            (_, r, c) => format!("{sh} @ {} -> {}", c.word(), r.word()),
        }
    }
}

/// Whether a value of type `a` can stand where the generator wanted `w`: the same
/// element kind and shape, each space equal or `Any`, and no in-place matrix where the
/// wanted one maps between two different spaces (it would keep its operand's space).
pub fn fits(a: &Ty, w: &Ty) -> bool {
    let sp = |a: Sp, w: Sp| a == w || a == Sp::Any;
    a.boolean == w.boolean
        && a.sh == w.sh
        && sp(a.r, w.r)
        && sp(a.c, w.c)
        && !(a.sh.matrix_like() && a.in_place() && w.r != w.c)
}

/// `+ - .* ./`, comparisons, `and`/`or`, min/max…: equal shapes or a scalar broadcast,
/// spaces unified. `dense_mix` lets `+`/`-` mix matrix structures of one size.
pub fn elementwise(l: &Ty, r: &Ty, dense_mix: bool) -> Option<Ty> {
    if l.sh == Sh::Scalar {
        return Some(Ty {
            boolean: l.boolean,
            ..r.clone()
        });
    }
    if r.sh == Sh::Scalar {
        return Some(l.clone());
    }
    let sh = if l.sh == r.sh {
        l.sh.clone()
    } else if dense_mix
        && l.sh.matrix_like()
        && r.sh.matrix_like()
        && l.sh.rows() == r.sh.rows()
        && l.sh.cols() == r.sh.cols()
    {
        Sh::Mat(l.sh.rows(), l.sh.cols())
    } else {
        return None;
    };
    Some(Ty {
        boolean: l.boolean,
        sh,
        r: l.r.unify(r.r)?,
        c: l.c.unify(r.c)?,
    })
}

/// `*`: scalar × anything, matrix × vector, matrix × matrix (with structure).
pub fn product(l: &Ty, r: &Ty) -> Option<Ty> {
    if l.sh == Sh::Scalar {
        return Some(r.clone());
    }
    if r.sh == Sh::Scalar {
        return Some(l.clone());
    }
    if !l.sh.matrix_like() || l.sh.cols() != r.sh.rows() {
        return None;
    }
    let inner = l.c.unify(r.r)?;
    let rows = if l.in_place() { inner } else { l.r };
    if let Sh::Vec(_) = r.sh {
        return Some(Ty::vec(l.sh.rows(), rows));
    }
    let cols = if r.in_place() { inner } else { r.c };
    let sh = match (&l.sh, &r.sh) {
        (Sh::Diag(_), Sh::Diag(_)) => l.sh.clone(),
        (Sh::Diag(_), Sh::Block(_)) => r.sh.clone(),
        (Sh::Block(_), Sh::Diag(_)) => l.sh.clone(),
        (Sh::Block(x), Sh::Block(y)) if x == y => l.sh.clone(),
        _ => Sh::Mat(l.sh.rows(), r.sh.cols()),
    };
    Some(Ty::real(sh, rows, cols))
}

/// `x'`: rows and columns swapped with their spaces; a vector becomes a row.
pub fn transpose(t: &Ty) -> Ty {
    let sh = match &t.sh {
        Sh::Vec(k) => Sh::Mat(1, *k),
        Sh::Mat(r, c) => Sh::Mat(*c, *r),
        s => s.clone(),
    };
    let (r, c) = match t.sh {
        Sh::Scalar => (Sp::Any, Sp::Any),
        Sh::Vec(_) => (Sp::Any, t.r),
        _ => (t.c, t.r),
    };
    Ty {
        sh,
        r,
        c,
        ..t.clone()
    }
}

/// `inv(A)`: the same structure with the spaces swapped.
pub fn inverse(t: &Ty) -> Ty {
    Ty {
        r: t.c,
        c: t.r,
        ..t.clone()
    }
}

/// The type of a vertical stack of scalars and vectors: the spaces unified, or `Any`
/// when they disagree.
pub fn vstack(parts: &[Ty]) -> Ty {
    let len = parts.iter().map(|t| t.sh.rows()).sum();
    let space = parts
        .iter()
        .try_fold(Sp::Any, |s, t| s.unify(t.r))
        .unwrap_or(Sp::Any);
    Ty::vec(len, space)
}

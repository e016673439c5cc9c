//! Arrays of scalar values with their structure, the lowering's working currency.
//!
//! Every checked expression lowers to an [`Arr`]: a row-major grid of [`E`] entries.
//! An entry is a structural zero, a structural one (from `eye`) or an SSA value. Keeping
//! structure explicit is what makes a `diag` gain times a vector cost k multiplies and a
//! block-diagonal selection matrix touch only its blocks: products skip structural
//! zeros and ones instead of multiplying by them. A numeric `0.0` from the user's text
//! is *not* structural (NaN·0 ≠ 0), only zeros the types guarantee are.

use crate::ir::Value;

/// One entry of an array.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum E {
    /// A zero guaranteed by structure (off the diagonal of a `diag`, `zeros(k)`).
    Zero,
    /// A one guaranteed by structure (the diagonal of `eye(k)`).
    One,
    V(Value),
}

/// A `rows × cols` grid of entries, row-major. Scalars are 1 × 1, vectors k × 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Arr {
    pub rows: usize,
    pub cols: usize,
    pub elems: Vec<E>,
}

impl Arr {
    pub fn new(rows: usize, cols: usize, elems: Vec<E>) -> Arr {
        debug_assert_eq!(rows * cols, elems.len());
        Arr { rows, cols, elems }
    }

    pub fn scalar(e: E) -> Arr {
        Arr::new(1, 1, vec![e])
    }

    pub fn filled(rows: usize, cols: usize, e: E) -> Arr {
        Arr::new(rows, cols, vec![e; rows * cols])
    }

    pub fn get(&self, r: usize, c: usize) -> E {
        self.elems[r * self.cols + c]
    }

    pub fn is_scalar(&self) -> bool {
        self.rows == 1 && self.cols == 1
    }

    pub fn transpose(&self) -> Arr {
        let mut elems = Vec::with_capacity(self.elems.len());
        for c in 0..self.cols {
            for r in 0..self.rows {
                elems.push(self.get(r, c));
            }
        }
        Arr::new(self.cols, self.rows, elems)
    }

    /// Rows `r0..r1`, columns `c0..c1`.
    pub fn slice(&self, (r0, r1): (usize, usize), (c0, c1): (usize, usize)) -> Arr {
        let mut elems = Vec::with_capacity((r1 - r0) * (c1 - c0));
        for r in r0..r1 {
            for c in c0..c1 {
                elems.push(self.get(r, c));
            }
        }
        Arr::new(r1 - r0, c1 - c0, elems)
    }

    /// This array's entry at `(r, c)` when broadcast to a larger shape (a scalar
    /// stands for every position).
    pub fn at_broadcast(&self, r: usize, c: usize) -> E {
        if self.is_scalar() {
            self.elems[0]
        } else {
            self.get(r, c)
        }
    }
}

//! Structure-aware linear algebra on [`Arr`]s: products, reductions, small inverses.

use super::arr::{Arr, E};
use super::Lowerer;
use crate::ir::{Inst, UnaryOp};

impl Lowerer<'_> {
    /// `a * b` for matrices (and matrix × vector): each entry sums, left to right, the
    /// products whose factors are not structural zeros, so a diagonal or block-diagonal
    /// factor costs only its stored entries.
    pub(super) fn matmul(&mut self, a: &Arr, b: &Arr) -> Arr {
        let mut elems = Vec::with_capacity(a.rows * b.cols);
        for i in 0..a.rows {
            for j in 0..b.cols {
                let mut acc = E::Zero;
                for k in 0..a.cols {
                    let p = self.mul_e(a.get(i, k), b.get(k, j));
                    acc = self.add_e(acc, p);
                }
                elems.push(acc);
            }
        }
        Arr::new(a.rows, b.cols, elems)
    }

    pub(super) fn dot(&mut self, a: &Arr, b: &Arr) -> Arr {
        let mut acc = E::Zero;
        for (x, y) in a.elems.iter().zip(&b.elems) {
            let p = self.mul_e(*x, *y);
            acc = self.add_e(acc, p);
        }
        Arr::scalar(acc)
    }

    pub(super) fn norm(&mut self, a: &Arr) -> Arr {
        let sq = self.dot(a, a);
        let s = self.materialise(sq.elems[0]);
        Arr::scalar(E::V(self.emit(Inst::Unary {
            op: UnaryOp::Sqrt,
            arg: s,
        })))
    }

    pub(super) fn cross(&mut self, a: &Arr, b: &Arr) -> Arr {
        let (x, y) = (&a.elems, &b.elems);
        let mut out = Vec::with_capacity(3);
        for (i, j) in [(1, 2), (2, 0), (0, 1)] {
            let p = self.mul_e(x[i], y[j]);
            let q = self.mul_e(x[j], y[i]);
            out.push(self.sub_e(p, q));
        }
        Arr::new(3, 1, out)
    }

    /// `solve(A, B)` by unrolled Gaussian elimination without pivoting, then back
    /// substitution. Structural zeros are skipped, so a diagonal `A` costs one division
    /// per entry of `B`.
    ///
    /// When `A` is symmetric as lowered (entry `(i, j)` is the very value of `(j, i)`,
    /// as for `J * J' + λ² I` after hash-consing), so is every remaining submatrix, and
    /// only its upper triangle is updated: a multiplier `A[i, k]` is read as `A[k, i]`
    /// from row `k` before that row is scaled by its pivot. That is the elimination of a
    /// symmetric matrix done once per pair instead of twice; the results are those of
    /// the full elimination up to rounding.
    pub(super) fn solve(&mut self, a: &Arr, b: &Arr) -> Arr {
        let n = a.rows;
        let symmetric = (0..n).all(|i| (0..i).all(|j| a.get(i, j) == a.get(j, i)));
        let mut m = a.clone();
        let mut x = b.clone();
        for k in 0..n {
            let raw: Vec<E> = m.elems[k * n..(k + 1) * n].to_vec();
            self.scale_row(&mut m, &mut x, k);
            for (i, &upper) in raw.iter().enumerate().skip(k + 1) {
                let f = if symmetric { upper } else { m.get(i, k) };
                let from = if symmetric { i } else { k + 1 };
                self.eliminate(&mut m, &mut x, (i, k), f, from);
            }
        }
        for k in (1..n).rev() {
            for i in 0..k {
                let f = m.get(i, k);
                self.eliminate(&mut m, &mut x, (i, k), f, n);
            }
        }
        x
    }

    /// Divides row `k` right of the diagonal, and row `k` of `x`, by the pivot `m[k, k]`.
    fn scale_row(&mut self, m: &mut Arr, x: &mut Arr, k: usize) {
        let n = m.cols;
        let pivot = m.get(k, k);
        for j in k + 1..n {
            let v = self.div_e(m.get(k, j), pivot);
            m.elems[k * n + j] = v;
        }
        for j in 0..x.cols {
            let v = self.div_e(x.get(k, j), pivot);
            x.elems[k * x.cols + j] = v;
        }
        m.elems[k * n + k] = E::One;
    }

    /// Row `i` −= `f` × row `k`: the columns `from..` of `m` and every column of `x`
    /// (nothing when `f` is a structural zero).
    fn eliminate(&mut self, m: &mut Arr, x: &mut Arr, (i, k): (usize, usize), f: E, from: usize) {
        if f == E::Zero {
            return;
        }
        let n = m.cols;
        for j in from..n {
            let p = self.mul_e(f, m.get(k, j));
            let v = self.sub_e(m.get(i, j), p);
            m.elems[i * n + j] = v;
        }
        for j in 0..x.cols {
            let p = self.mul_e(f, x.get(k, j));
            let v = self.sub_e(x.get(i, j), p);
            x.elems[i * x.cols + j] = v;
        }
        m.elems[i * n + k] = E::Zero;
    }

    /// `inv(A)` by unrolled Gauss–Jordan elimination of `[A | I]` without pivoting; the
    /// structural zeros of `I` are skipped until the elimination fills them in.
    pub(super) fn inverse(&mut self, a: &Arr) -> Arr {
        let n = a.rows;
        let mut m = a.clone();
        let mut x = Arr::filled(n, n, E::Zero);
        for i in 0..n {
            x.elems[i * n + i] = E::One;
        }
        for k in 0..n {
            self.scale_row(&mut m, &mut x, k);
            for i in (0..n).filter(|&i| i != k) {
                let f = m.get(i, k);
                self.eliminate(&mut m, &mut x, (i, k), f, k + 1);
            }
        }
        x
    }
}

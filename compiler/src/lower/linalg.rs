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

    /// `solve(A, B)` by unrolled Gauss–Jordan elimination without pivoting. Structural
    /// zeros are skipped, so a diagonal `A` costs one division per entry of `B`.
    pub(super) fn solve(&mut self, a: &Arr, b: &Arr) -> Arr {
        let n = a.rows;
        let mut m = a.clone();
        let mut x = b.clone();
        for k in 0..n {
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
            for i in (0..n).filter(|&i| i != k) {
                let f = m.get(i, k);
                if f == E::Zero {
                    continue;
                }
                for j in k + 1..n {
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
        }
        x
    }

    pub(super) fn inverse(&mut self, a: &Arr) -> Arr {
        let n = a.rows;
        let mut eye = Arr::filled(n, n, E::Zero);
        for i in 0..n {
            eye.elems[i * n + i] = E::One;
        }
        self.solve(a, &eye)
    }
}

//! Hessian approximations for the QP: damped BFGS and the convexified exact Hessian.
//!
//! **Damped BFGS** (Powell 1978; Nocedal & Wright 2006, Procedure 18.2). With
//! `s = x+ - x` and `y = ∇L(x+, y+) - ∇L(x, y+)`, the update uses
//! `r = theta y + (1 - theta) B s` where `theta = 1` if `sᵀy >= 0.2 sᵀBs` and
//! `theta = 0.8 sᵀBs / (sᵀBs - sᵀy)` otherwise, so `sᵀr >= 0.2 sᵀBs > 0` and
//! `B+ = B - B s sᵀ B / sᵀBs + r rᵀ / sᵀr` stays positive definite. The initial
//! matrix is the identity, rescaled once by `yᵀy / sᵀy` (Shanno–Phua) before the
//! first update, clamped to `[1e-4, 1e4]`.
//!
//! **Exact Hessian.** The QP must be convex for Clarabel, so `∇²L + delta I` is
//! used with the smallest `delta` in the sequence `0, delta_0, 8 delta_0, ...`
//! (starting from a third of the last successful shift, as IPOPT's inertia
//! correction does) for which a sparse Cholesky factorization (faer, symbolic
//! analysis done once) succeeds with pivots above `1e-10 max|diag|`. The pattern
//! stays sparse; the shift only touches the diagonal.
//!
//! ## References
//! - M. J. D. Powell, "A fast algorithm for nonlinearly constrained optimization
//!   calculations", Numerical Analysis Dundee 1977, LNM 630, 1978.
//! - J. Nocedal, S. J. Wright, *Numerical Optimization*, 2nd ed., Springer 2006, ch. 18.
//! - A. Wächter, L. T. Biegler, "On the implementation of an interior-point filter
//!   line-search algorithm", Math. Program. 106, 2006 (Sec. 3.1, inertia correction).

use faer::Side;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};

/// Dense damped-BFGS matrix (column-major `n x n`).
#[derive(Debug, Clone)]
pub(crate) struct Bfgs {
    pub n: usize,
    pub b: Vec<f64>,
    bs: Vec<f64>,
    r: Vec<f64>,
    pub updates: usize,
}

impl Bfgs {
    pub fn new(n: usize) -> Self {
        let mut b = Self {
            n,
            b: vec![0.0; n * n],
            bs: vec![0.0; n],
            r: vec![0.0; n],
            updates: 0,
        };
        b.reset(1.0);
        b
    }

    pub fn reset(&mut self, scale: f64) {
        self.b.fill(0.0);
        for i in 0..self.n {
            self.b[i * self.n + i] = scale;
        }
        self.updates = 0;
    }

    /// Damped update with step `s` and gradient-of-Lagrangian change `y`.
    /// Returns `false` (no update) if the step is negligible.
    pub fn update(&mut self, s: &[f64], y: &[f64]) -> bool {
        let n = self.n;
        let ss: f64 = s.iter().map(|v| v * v).sum();
        if ss < 1e-30 {
            return false;
        }
        let sy: f64 = s.iter().zip(y).map(|(a, b)| a * b).sum();
        if self.updates == 0 && sy > 0.0 {
            let yy: f64 = y.iter().map(|v| v * v).sum();
            let scale = (yy / sy).clamp(1e-4, 1e4);
            self.reset(scale);
        }
        // bs = B s
        for i in 0..n {
            self.bs[i] = 0.0;
        }
        for j in 0..n {
            let sj = s[j];
            if sj != 0.0 {
                let col = &self.b[j * n..(j + 1) * n];
                for i in 0..n {
                    self.bs[i] += col[i] * sj;
                }
            }
        }
        let sbs: f64 = s.iter().zip(&self.bs).map(|(a, b)| a * b).sum();
        if !(sbs > 0.0) || !sbs.is_finite() || !sy.is_finite() {
            return false;
        }
        let theta = if sy >= 0.2 * sbs {
            1.0
        } else {
            0.8 * sbs / (sbs - sy)
        };
        for i in 0..n {
            self.r[i] = theta * y[i] + (1.0 - theta) * self.bs[i];
        }
        let sr: f64 = s.iter().zip(&self.r).map(|(a, b)| a * b).sum();
        if !(sr > 0.0) {
            return false;
        }
        for j in 0..n {
            let (bsj, rj) = (self.bs[j], self.r[j]);
            let col = &mut self.b[j * n..(j + 1) * n];
            for i in 0..n {
                col[i] += -self.bs[i] * bsj / sbs + self.r[i] * rj / sr;
            }
        }
        self.updates += 1;
        true
    }

    /// `out = B v`.
    pub fn mul(&self, v: &[f64], out: &mut [f64]) {
        let n = self.n;
        out.fill(0.0);
        for j in 0..n {
            let vj = v[j];
            if vj != 0.0 {
                let col = &self.b[j * n..(j + 1) * n];
                for i in 0..n {
                    out[i] += col[i] * vj;
                }
            }
        }
    }
}

/// Convexification of a sparse exact Hessian by a diagonal shift.
pub(crate) struct Convexifier {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    map: Vec<usize>,  // triplet k -> slot
    diag: Vec<usize>, // var -> diagonal slot
    vals: Vec<f64>,
    symbolic: Option<SymbolicLlt<usize>>,
    pub last_shift: f64,
}

impl Convexifier {
    /// Upper-triangle CSC of the lower-triangle triplets `(rows, cols)` plus the diagonal.
    pub fn new(n: usize, rows: &[usize], cols: &[usize]) -> Self {
        let mut e: Vec<(usize, usize, usize)> = rows
            .iter()
            .zip(cols)
            .enumerate()
            .map(|(k, (&r, &c))| (r, c, k)) // transpose: (col = r, row = c)
            .collect();
        for j in 0..n {
            e.push((j, j, usize::MAX));
        }
        e.sort_unstable_by_key(|&(c, r, _)| (c, r));
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(e.len());
        let mut map = vec![0usize; rows.len()];
        let mut diag = vec![0usize; n];
        let mut last = None;
        for &(c, r, k) in &e {
            if last != Some((c, r)) {
                row_idx.push(r);
                col_ptr[c + 1] += 1;
                last = Some((c, r));
            }
            let slot = row_idx.len() - 1;
            if k == usize::MAX {
                diag[c] = slot;
            } else {
                map[k] = slot;
            }
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let nnz = row_idx.len();
        let symbolic = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = SymbolicLlt::try_new(symbolic, Side::Upper).ok();
        Self {
            n,
            col_ptr,
            row_idx,
            map,
            diag,
            vals: vec![0.0; nnz],
            symbolic,
            last_shift: 0.0,
        }
    }

    fn factor_ok(&mut self, values: &[f64], shift: f64, min_pivot: f64) -> bool {
        self.vals.fill(0.0);
        for (k, &slot) in self.map.iter().enumerate() {
            self.vals[slot] += values[k];
        }
        for &slot in &self.diag {
            self.vals[slot] += shift - min_pivot;
        }
        let Some(sym) = self.symbolic.as_ref() else {
            return false;
        };
        let s = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        let mat = SparseColMatRef::new(s, &self.vals);
        Llt::try_new_with_symbolic(sym.clone(), mat, Side::Upper).is_ok()
    }

    /// Smallest tried shift `delta` with `H + delta I` positive definite.
    pub fn shift(&mut self, values: &[f64]) -> f64 {
        if values.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        let mut maxdiag = 0.0f64;
        for (k, &slot) in self.map.iter().enumerate() {
            if self.diag.binary_search(&slot).is_ok() {
                maxdiag = maxdiag.max(values[k].abs());
            }
        }
        let min_pivot = 1e-10 * maxdiag.max(1.0);
        // Factor H + delta I - min_pivot I: success implies lambda_min(H + delta I) > min_pivot,
        // so nearly singular curvature is shifted too.
        if self.factor_ok(values, 0.0, min_pivot) {
            self.last_shift = 0.0;
            return 0.0;
        }
        let mut delta = if self.last_shift > 0.0 {
            (self.last_shift / 3.0).max(1e-8)
        } else {
            1e-4 * maxdiag.max(1.0)
        };
        for _ in 0..60 {
            if self.factor_ok(values, delta, min_pivot) {
                self.last_shift = delta;
                return delta;
            }
            delta *= 8.0;
        }
        f64::NAN
    }
}

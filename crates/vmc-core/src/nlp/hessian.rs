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
//! **Exact Hessian.** The QP must be convex for Clarabel. A shift `delta I` of an
//! indefinite `∇²L` would make every step a damped one (linear convergence),
//! because `∇²L` is typically indefinite even at a strict minimizer: only its
//! reduction to the null space of the active constraint gradients is positive
//! definite. So the first remedy is the augmented-Lagrangian term
//! `½ rho ||c_A + J_A d||^2` over the constraints the last QP found active: the
//! equalities, the inequalities and the *bounds* whose multipliers exceed
//! `1e-6 max(1, ||(mu, z)||_inf)` (interior-point multipliers of inactive
//! constraints are small but not zero), i.e. `P = ∇²L + rho J_AᵀJ_A`, `q = ∇f + rho J_Aᵀc_A`: it vanishes
//! wherever those linearized constraints hold, so it leaves the QP solution (the
//! Newton step) unchanged, and by Finsler's lemma it makes `P` positive definite
//! for `rho` large enough when the reduced Hessian is. The bounds matter: on
//! the minimum-time robot (controls at their bounds on bang-bang arcs) the
//! Hessian reduced to the null space of the equalities and active inequalities
//! alone has eigenvalues near `-4`, while with the active bounds added it is
//! positive definite; without them no `rho` worked and the fallback shift
//! `delta ~ 1e3` made every step a tiny gradient step (no convergence in 200
//! iterations). The constraints the step leaves inactive are dropped from the
//! term and the QP is solved again (at most three times). `rho` is tried in
//! `rho_last, 10 rho_last, ...` (five values, starting at 1). If that fails, the
//! classical shift `∇²L + delta I` is used with the smallest working `delta`
//! to within a factor 1.3: bracketed on the grid `delta_last 8^k` (searching
//! down or up from the last successful shift), then bisected geometrically
//! three times. IPOPT's inertia correction instead starts from a third of the
//! last shift and multiplies by 8, which suits a method whose factorization
//! is its main cost; here a Cholesky of `P` is cheap next to the QP, while a
//! shift larger than needed shortens the step (robot Case 3's polynomial VMC
//! spent six iterations bringing an overshot shift of 393 down by thirds).
//! "Positive definite" is tested by a
//! sparse Cholesky factorization (faer, symbolic analysis done once) of
//! `P - 1e-10 max(1, max|diag|) I`. The pattern stays sparse: that of
//! `∇²L ∪ diag ∪ J_EᵀJ_E ∪ J_IᵀJ_I`.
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

/// Convexification of a sparse exact Hessian (see the module docs).
///
/// Owns the upper-triangle CSC pattern of `H ∪ diag ∪ J_Eᵀ J_E ∪ J_Iᵀ J_I`, which is
/// the QP's `P` block in exact mode.
pub(crate) struct Convexifier {
    n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    map: Vec<usize>,  // Hessian triplet k -> slot
    diag: Vec<usize>, // var -> diagonal slot
    /// (triplet a, triplet b, slot, factor) of `Σ_r J_ra J_rb`: the equality
    /// rows' pairs first, then each inequality row's in row order
    pairs: Vec<(usize, usize, usize, f64)>,
    /// `pairs[ineq_start[r]..ineq_start[r + 1]]` belong to inequality row `r`
    ineq_start: Vec<usize>,
    pub vals: Vec<f64>,
    symbolic: Option<SymbolicLlt<usize>>,
    pub last_shift: f64,
    pub last_rho: f64,
}

fn rows_of(rows: &[usize], m: usize) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); m];
    for (k, &r) in rows.iter().enumerate() {
        out[r].push(k);
    }
    out
}

impl Convexifier {
    /// `h` lower-triangle Hessian triplets, `je`/`ji` Jacobian triplets `(rows, cols)`.
    pub fn new(
        n: usize,
        h: (&[usize], &[usize]),
        je: (&[usize], &[usize], usize),
        ji: (&[usize], &[usize], usize),
    ) -> Self {
        // entries (col, row, tag) of the upper triangle; tag: 0 = Hessian k, 1 = diag, 2 = pair p
        let mut e: Vec<(usize, usize, u8, usize)> = Vec::new();
        for (k, (&r, &c)) in h.0.iter().zip(h.1).enumerate() {
            e.push((r, c, 0, k)); // transposed: column r, row c (c <= r)
        }
        for j in 0..n {
            e.push((j, j, 1, j));
        }
        let mut pairs = Vec::new();
        let mut ineq_start = Vec::with_capacity(ji.2 + 1);
        for (is_ineq, (rows, cols, m)) in [(false, je), (true, ji)] {
            // rows_of lists each row's triplets, so pairs come out in row order
            for ks in &rows_of(rows, m) {
                if is_ineq {
                    ineq_start.push(pairs.len());
                }
                for (ia, &a) in ks.iter().enumerate() {
                    for &b in &ks[ia..] {
                        let (ca, cb) = (cols[a], cols[b]);
                        let (lo, hi) = (ca.min(cb), ca.max(cb));
                        let factor = if a != b && ca == cb { 2.0 } else { 1.0 };
                        e.push((hi, lo, 2, pairs.len()));
                        pairs.push((a, b, 0usize, factor));
                    }
                }
            }
        }
        ineq_start.push(pairs.len());
        e.sort_unstable_by_key(|&(c, r, _, _)| (c, r));
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(e.len());
        let mut map = vec![0usize; h.0.len()];
        let mut diag = vec![0usize; n];
        let mut last = None;
        for &(c, r, tag, k) in &e {
            if last != Some((c, r)) {
                row_idx.push(r);
                col_ptr[c + 1] += 1;
                last = Some((c, r));
            }
            let slot = row_idx.len() - 1;
            match tag {
                0 => map[k] = slot,
                1 => diag[k] = slot,
                _ => pairs[k].2 = slot,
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
            pairs,
            ineq_start,
            vals: vec![0.0; nnz],
            symbolic,
            last_shift: 0.0,
            last_rho: 0.0,
        }
    }

    /// `vals = H + rho J_Aᵀ J_A + shift I` (A: equalities, the marked inequalities
    /// and the marked bounds, whose gradients are unit vectors).
    #[allow(clippy::too_many_arguments)]
    fn assemble(
        &mut self,
        h: &[f64],
        je: &[f64],
        ji: &[f64],
        active: &[bool],
        bounds: &[i8],
        rho: f64,
        shift: f64,
    ) {
        self.vals.fill(0.0);
        for (k, &slot) in self.map.iter().enumerate() {
            self.vals[slot] += h[k];
        }
        for &slot in &self.diag {
            self.vals[slot] += shift;
        }
        if rho > 0.0 {
            for &(a, b, slot, factor) in &self.pairs[..self.ineq_start[0]] {
                self.vals[slot] += rho * factor * je[a] * je[b];
            }
            for (r, _) in active.iter().enumerate().filter(|(_, a)| **a) {
                let range = self.ineq_start[r]..self.ineq_start[r + 1];
                for &(a, b, slot, factor) in &self.pairs[range] {
                    self.vals[slot] += rho * factor * ji[a] * ji[b];
                }
            }
            for (j, &side) in bounds.iter().enumerate() {
                if side != 0 {
                    self.vals[self.diag[j]] += rho;
                }
            }
        }
    }

    /// Adds `v` to the diagonal of the current matrix.
    pub fn add_diagonal(&mut self, v: f64) {
        for &slot in &self.diag {
            self.vals[slot] += v;
        }
    }

    fn factor_ok(&self) -> bool {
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

    /// Finds `(rho, delta)` with `H + rho J_AᵀJ_A + delta I` positive definite and
    /// leaves that matrix in `vals`. The active set `A` is the equalities, the
    /// inequalities marked in `active` and the bounds `j` with `bounds[j] != 0`
    /// (`-1` lower, `+1` upper). `allow_rho = false` forces the pure shift.
    /// Returns `None` if the Hessian has non-finite entries or no shift works.
    pub fn convexify(
        &mut self,
        h: &[f64],
        je: &[f64],
        ji: &[f64],
        active: &[bool],
        bounds: &[i8],
        allow_rho: bool,
    ) -> Option<(f64, f64)> {
        if h.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut maxdiag = 0.0f64;
        for (k, &slot) in self.map.iter().enumerate() {
            if self.diag.binary_search(&slot).is_ok() {
                maxdiag = maxdiag.max(h[k].abs());
            }
        }
        // success of the Cholesky of (M - min_pivot I) implies lambda_min(M) > min_pivot
        let min_pivot = 1e-10 * maxdiag.max(1.0);
        self.assemble(h, je, ji, active, bounds, 0.0, -min_pivot);
        if self.factor_ok() {
            self.assemble(h, je, ji, active, bounds, 0.0, 0.0);
            self.last_shift = 0.0;
            return Some((0.0, 0.0));
        }
        let has_rows = allow_rho
            && (!je.is_empty() || active.iter().any(|&a| a) || bounds.iter().any(|&b| b != 0));
        if has_rows {
            let mut rho = if self.last_rho > 0.0 {
                self.last_rho
            } else {
                1.0
            };
            for _ in 0..5 {
                self.assemble(h, je, ji, active, bounds, rho, -min_pivot);
                if self.factor_ok() {
                    self.assemble(h, je, ji, active, bounds, rho, 0.0);
                    self.last_rho = rho;
                    return Some((rho, 0.0));
                }
                rho *= 10.0;
            }
        }
        // The smallest shift that works, to within a factor 1.3: bracket it on
        // the grid `start 8^k` (searching down from a start that works, up from
        // one that fails), then bisect the bracket geometrically. A Cholesky of
        // `P` costs little next to the QP, and a shift larger than needed
        // shortens every step it is used in.
        let floor = 1e-8;
        let start = if self.last_shift > 0.0 {
            self.last_shift.max(floor)
        } else {
            1e-4 * maxdiag.max(1.0)
        };
        let ok = |delta: f64, this: &mut Self| {
            this.assemble(h, je, ji, active, bounds, 0.0, delta - min_pivot);
            this.factor_ok()
        };
        let (mut lo, mut hi) = if ok(start, self) {
            let mut hi = start;
            loop {
                let lo = hi / 8.0;
                if lo < floor {
                    break (0.0, hi);
                }
                if !ok(lo, self) {
                    break (lo, hi);
                }
                hi = lo;
            }
        } else {
            let mut lo = start;
            let mut found = None;
            for _ in 0..60 {
                let hi = lo * 8.0;
                if ok(hi, self) {
                    found = Some((lo, hi));
                    break;
                }
                lo = hi;
            }
            found?
        };
        if lo > 0.0 {
            for _ in 0..3 {
                let mid = (lo * hi).sqrt();
                if ok(mid, self) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
        }
        self.assemble(h, je, ji, active, bounds, 0.0, hi);
        self.last_shift = hi;
        Some((0.0, hi))
    }
}

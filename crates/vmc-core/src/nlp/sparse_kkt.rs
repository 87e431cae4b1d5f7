//! The QP of an exact, sparse Hessian by active-set iterations on a sparse
//! KKT system with inertia correction, for the SQP past the dense sizes.
//!
//! For a working set `W` of inequalities and bounds held as equalities, the
//! equality-constrained QP's step and multipliers solve
//!
//! ```text
//! [ H + delta_w I   J_Eᵀ       J_Wᵀ     ] [ d   ]   [ -g   ]
//! [ J_E             -delta_c I          ] [ lam ] = [ -c_E ]
//! [ J_W                        -delta_c I ] [ mu  ]   [ -c_W ]
//! ```
//!
//! The exact Lagrangian Hessian `H` is indefinite even at a strict minimizer;
//! only its reduction to the null space of the active gradients must be
//! positive definite, and that holds exactly when the KKT matrix has the
//! inertia `(n, m, 0)` (`n` variables, `m` rows). The factorization
//! `K = L D Lᵀ` shows the inertia in the signs of `D` (Sylvester's law), so
//! `delta_w` is the smallest of `0, delta_0, ...` for which it is right, as in
//! IPOPT's inertia correction (Wächter & Biegler 2006, Sec. 3.1): the first
//! trial at a third of the last successful shift, then up by 8 (by 100 from
//! nothing). A small `delta_c` keeps the pivots of dependent rows away from
//! zero; two steps of iterative refinement on the system without it recover
//! the accuracy it costs. Where the convexification `rho J_AᵀJ_A` of the
//! dense path fills the Hessian (the LGL defect rows carry rows of the dense
//! differentiation matrix), this matrix keeps the pattern of `H`, `J_E` and
//! `J_I`.
//!
//! The pattern is fixed for the whole solve, so its fill-reducing ordering
//! and symbolic analysis (faer's supernodal `LDLᵀ`) are done once: every
//! inequality row is in it, those outside `W` as `-mu_i = 0`, and a bound in
//! `W` fixes its variable (its row and column replaced by the identity's),
//! which keeps a fixed-variable's column out of the factor without changing
//! the pattern. The bound's multiplier is then the stationarity residual of
//! its row.
//!
//! The working set changes by primal–dual active-set steps (Hintermüller,
//! Ito & Kunisch 2003) as in the dense module `active_set`: members with
//! negative multipliers leave, violated constraints join; the result is kept
//! only if every linearized inequality and bound holds and every multiplier
//! is nonnegative.
//!
//! ## References
//! - A. Wächter, L. T. Biegler, "On the implementation of an interior-point
//!   filter line-search algorithm for large-scale nonlinear programming",
//!   Math. Program. 106 (2006) 25–57, Sec. 3.1.
//! - M. Hintermüller, K. Ito, K. Kunisch, "The primal-dual active set strategy
//!   as a semismooth Newton method", SIAM J. Optim. 13 (2003) 865–888.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use super::kernels::inf_norm;

/// Problems with more variables than this and a sparse Hessian take this
/// path in the exact-Hessian modes (see [`applies`]).
pub(crate) const SPARSE_KKT_MIN: usize = 400;

/// The Hessian counts as sparse with at most this fraction of the triangle.
const SPARSE_HESSIAN_FILL: f64 = 0.05;

/// Working-set changes tried before the QP goes to the fallback.
const MAX_ITER: usize = 6;

/// `delta_c` on the rows' diagonal.
const DELTA_C: f64 = 1e-9;

/// First shift when none worked before, IPOPT's `first_hessian_perturbation`.
const DELTA_W_0: f64 = 1e-4;
/// The first trial's shift, relative to `1 + max |H_ij|` (see
/// `SparseQp::factor_corrected`).
const DELTA_W_PIVOT: f64 = 1e-10;
/// Smallest shift tried.
const DELTA_W_MIN: f64 = 1e-20;
/// Largest shift tried.
const DELTA_W_MAX: f64 = 1e20;

/// Linearized constraints outside the working set hold to this (relative to
/// `1 + ||c||_inf`), as in the dense module.
const PRIMAL_TOL: f64 = 1e-9;

/// Whether a problem with `n` variables and a Hessian pattern of `nnz_h`
/// lower-triangle entries takes the sparse KKT path.
pub(crate) fn applies(n: usize, nnz_h: usize) -> bool {
    n > SPARSE_KKT_MIN && (nnz_h as f64) <= SPARSE_HESSIAN_FILL * (n * (n + 1) / 2) as f64
}

/// Inertia `(positive, negative, zero)` of a factorization's `D`.
pub(crate) type Inertia = (usize, usize, usize);

/// A KKT matrix of fixed pattern and its factorization.
pub(crate) struct SparseKkt {
    n: usize,
    m_eq: usize,
    m_ineq: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    vals: Vec<f64>,
    /// Hessian triplet (lower, `r >= c`) -> slot, and its row and column.
    h_slot: Vec<usize>,
    h_rows: Vec<usize>,
    h_cols: Vec<usize>,
    je_slot: Vec<usize>,
    je_rows: Vec<usize>,
    je_cols: Vec<usize>,
    ji_slot: Vec<usize>,
    ji_rows: Vec<usize>,
    ji_cols: Vec<usize>,
    /// Row of `K` -> its diagonal slot.
    diag: Vec<usize>,
    symbolic: Option<SymbolicCholesky<usize>>,
    l: Vec<f64>,
    stack: MemBuffer,
    /// Whether `l` holds the factorization of `vals`.
    factored: bool,
    /// The shift of the last factorization whose inertia was right.
    pub delta_w_last: f64,
    /// Factorizations done (for the statistics).
    pub factorizations: usize,
    /// Inertia of the last successful factorization.
    pub factor_inertia: Option<Inertia>,
}

impl SparseKkt {
    /// The pattern of `H` (lower triplets `h`), `J_E` and `J_I` (triplets
    /// `(rows, cols)`), with every diagonal entry.
    pub fn new(
        n: usize,
        h: (&[usize], &[usize]),
        je: (&[usize], &[usize], usize),
        ji: (&[usize], &[usize], usize),
    ) -> Self {
        let (m_eq, m_ineq) = (je.2, ji.2);
        let dim = n + m_eq + m_ineq;
        // entries (column, row, tag, k) of the upper triangle; tag 0 = H,
        // 1 = J_E, 2 = J_I, 3 = diagonal
        let mut e: Vec<(usize, usize, u8, usize)> =
            Vec::with_capacity(h.0.len() + je.0.len() + ji.0.len() + dim);
        for (k, (&r, &c)) in h.0.iter().zip(h.1).enumerate() {
            e.push((r.max(c), r.min(c), 0, k));
        }
        for (k, (&r, &c)) in je.0.iter().zip(je.1).enumerate() {
            e.push((n + r, c, 1, k));
        }
        for (k, (&r, &c)) in ji.0.iter().zip(ji.1).enumerate() {
            e.push((n + m_eq + r, c, 2, k));
        }
        for j in 0..dim {
            e.push((j, j, 3, j));
        }
        e.sort_unstable_by_key(|&(c, r, _, _)| (c, r));
        let mut col_ptr = vec![0usize; dim + 1];
        let mut row_idx = Vec::with_capacity(e.len());
        let mut h_slot = vec![0; h.0.len()];
        let mut je_slot = vec![0; je.0.len()];
        let mut ji_slot = vec![0; ji.0.len()];
        let mut diag = vec![0; dim];
        let mut last = None;
        for &(c, r, tag, k) in &e {
            if last != Some((c, r)) {
                row_idx.push(r);
                col_ptr[c + 1] += 1;
                last = Some((c, r));
            }
            let slot = row_idx.len() - 1;
            match tag {
                0 => h_slot[k] = slot,
                1 => je_slot[k] = slot,
                2 => ji_slot[k] = slot,
                _ => diag[k] = slot,
            }
        }
        for c in 0..dim {
            col_ptr[c + 1] += col_ptr[c];
        }
        let pattern = SymbolicSparseColMatRef::new_checked(dim, dim, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_cholesky(
            pattern,
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                // the inertia is read from the supernodes' diagonals
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            },
        )
        .ok();
        let (l, stack) = match &symbolic {
            Some(sym) => (
                vec![0.0; sym.len_val()],
                MemBuffer::new(StackReq::any_of(&[
                    sym.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
                    sym.solve_in_place_scratch::<f64>(1, Par::Seq),
                ])),
            ),
            None => (Vec::new(), MemBuffer::new(StackReq::EMPTY)),
        };
        Self {
            n,
            m_eq,
            m_ineq,
            vals: vec![0.0; row_idx.len()],
            col_ptr,
            row_idx,
            h_slot,
            h_rows: h.0.to_vec(),
            h_cols: h.1.to_vec(),
            je_slot,
            je_rows: je.0.to_vec(),
            je_cols: je.1.to_vec(),
            ji_slot,
            ji_rows: ji.0.to_vec(),
            ji_cols: ji.1.to_vec(),
            diag,
            symbolic,
            l,
            stack,
            factored: false,
            delta_w_last: 0.0,
            factorizations: 0,
            factor_inertia: None,
        }
    }

    /// Order of the KKT matrix.
    pub fn dim(&self) -> usize {
        self.n + self.m_eq + self.m_ineq
    }

    /// Fills the matrix: `H + delta_w I` on the free variables, the identity
    /// on the `fixed` ones, the equality rows and the inequality rows in
    /// `active` with `-delta_c` on their diagonal, the others as `-mu_i`.
    #[allow(clippy::too_many_arguments)]
    pub fn assemble(
        &mut self,
        h: &[f64],
        je: &[f64],
        ji: &[f64],
        active: &[bool],
        fixed: &[bool],
        delta_w: f64,
        delta_c: f64,
    ) {
        let (n, m_eq) = (self.n, self.m_eq);
        self.factored = false;
        self.vals.fill(0.0);
        for k in 0..h.len() {
            let (r, c) = (self.h_rows[k], self.h_cols[k]);
            if !fixed[r] && !fixed[c] {
                self.vals[self.h_slot[k]] += h[k];
            }
        }
        for j in 0..n {
            self.vals[self.diag[j]] += if fixed[j] { 1.0 } else { delta_w };
        }
        for k in 0..je.len() {
            if !fixed[self.je_cols[k]] {
                self.vals[self.je_slot[k]] += je[k];
            }
        }
        for i in 0..m_eq {
            self.vals[self.diag[n + i]] = -delta_c;
        }
        for k in 0..ji.len() {
            if active[self.ji_rows[k]] && !fixed[self.ji_cols[k]] {
                self.vals[self.ji_slot[k]] += ji[k];
            }
        }
        for (i, &a) in active.iter().enumerate() {
            self.vals[self.diag[n + m_eq + i]] = if a { -delta_c } else { -1.0 };
        }
    }

    /// Factors the assembled matrix and returns the inertia of `D`, or `None`
    /// if the factorization failed (a zero pivot, non-finite values).
    pub fn factor(&mut self) -> Option<Inertia> {
        self.factored = false;
        self.factor_inertia = None;
        let dim = self.dim();
        let sym = self.symbolic.as_ref()?;
        let s = SymbolicSparseColMatRef::new_checked(dim, dim, &self.col_ptr, None, &self.row_idx);
        let mat = SparseColMatRef::new(s, &self.vals);
        self.factorizations += 1;
        sym.factorize_numeric_ldlt(
            &mut self.l,
            mat,
            Side::Upper,
            Default::default(),
            Par::Seq,
            MemStack::new(&mut self.stack),
            Default::default(),
        )
        .ok()?;
        let SymbolicCholeskyRaw::Supernodal(sup) = sym.raw() else {
            return None;
        };
        let f = SupernodalLdltRef::new(sup, &self.l);
        let mut inertia = (0, 0, 0);
        for s in 0..sup.n_supernodes() {
            let m = f.supernode(s).val();
            for j in 0..m.ncols() {
                let d = m[(j, j)];
                if !d.is_finite() {
                    return None;
                }
                if d > 0.0 {
                    inertia.0 += 1;
                } else if d < 0.0 {
                    inertia.1 += 1;
                } else {
                    inertia.2 += 1;
                }
            }
        }
        self.factored = true;
        self.factor_inertia = Some(inertia);
        Some(inertia)
    }

    /// Solves with the factorization in place (`rhs` of length [`Self::dim`]).
    ///
    /// # Panics
    /// If no factorization succeeded since the last assembly.
    #[track_caller]
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve without a factorization");
        let sym = self.symbolic.as_ref().expect("analysed pattern");
        let f = LdltRef::new(sym, &self.l);
        let n = rhs.len();
        f.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            MemStack::new(&mut self.stack),
        );
    }

    /// `out = (K + shift_rows) v` for the assembled `K`, with `row_shift`
    /// added to the diagonal of the active rows (to undo `-delta_c`).
    fn mul(&self, v: &[f64], out: &mut [f64], row_shift: f64, active: &[bool]) {
        out.fill(0.0);
        for c in 0..self.dim() {
            for p in self.col_ptr[c]..self.col_ptr[c + 1] {
                let r = self.row_idx[p];
                let a = self.vals[p];
                out[r] += a * v[c];
                if r != c {
                    out[c] += a * v[r];
                }
            }
        }
        let (n, m_eq) = (self.n, self.m_eq);
        for i in 0..m_eq {
            out[n + i] += row_shift * v[n + i];
        }
        for (i, &a) in active.iter().enumerate() {
            if a {
                out[n + m_eq + i] += row_shift * v[n + m_eq + i];
            }
        }
    }
}

/// The working-set QP solver on a [`SparseKkt`].
pub(crate) struct SparseQp {
    pub kkt: SparseKkt,
    n: usize,
    m_eq: usize,
    m_ineq: usize,
    active: Vec<bool>,
    /// Bound of each variable in the working set: `-1` lower, `+1` upper.
    side: Vec<i8>,
    fixed: Vec<bool>,
    /// The working set of the factorization in `kkt`, and its shift.
    factored_active: Vec<bool>,
    factored_fixed: Vec<bool>,
    factored_delta: f64,
    /// Whether the matrix values are those of the factorization in `kkt`.
    reuse: bool,
    rhs: Vec<f64>,
    sol: Vec<f64>,
    res: Vec<f64>,
    cor: Vec<f64>,
    stat: Vec<f64>,
    /// The QP's step and multipliers (scaled problem, the sign conventions
    /// of [`super::SqpResult`]).
    pub d: Vec<f64>,
    pub lambda: Vec<f64>,
    pub mu: Vec<f64>,
    pub z_lower: Vec<f64>,
    pub z_upper: Vec<f64>,
    /// The Hessian shift of the returned step.
    pub delta_w: f64,
    /// Working sets tried by the last solve.
    pub iterations: usize,
}

/// The QP's data for [`SparseQp::solve`] (the scaled problem at `x`).
pub(crate) struct SparseQpData<'a> {
    pub x: &'a [f64],
    pub lb: &'a [f64],
    pub ub: &'a [f64],
    pub g: &'a [f64],
    pub c_eq: &'a [f64],
    pub c_ineq: &'a [f64],
    pub jac_eq: &'a [f64],
    pub jac_ineq: &'a [f64],
    /// Lower-triangle values of the exact Hessian in its pattern.
    pub hessian: &'a [f64],
}

impl SparseQp {
    /// See [`SparseKkt::new`].
    pub fn new(
        n: usize,
        h: (&[usize], &[usize]),
        je: (&[usize], &[usize], usize),
        ji: (&[usize], &[usize], usize),
    ) -> Self {
        let kkt = SparseKkt::new(n, h, je, ji);
        let (m_eq, m_ineq) = (je.2, ji.2);
        let dim = kkt.dim();
        Self {
            kkt,
            n,
            m_eq,
            m_ineq,
            active: vec![false; m_ineq],
            side: vec![0; n],
            fixed: vec![false; n],
            factored_active: vec![false; m_ineq],
            factored_fixed: vec![false; n],
            factored_delta: f64::NAN,
            reuse: false,
            rhs: vec![0.0; dim],
            sol: vec![0.0; dim],
            res: vec![0.0; dim],
            cor: vec![0.0; dim],
            stat: vec![0.0; n],
            d: vec![0.0; n],
            lambda: vec![0.0; m_eq],
            mu: vec![0.0; m_ineq],
            z_lower: vec![0.0; n],
            z_upper: vec![0.0; n],
            delta_w: 0.0,
            iterations: 0,
        }
    }

    /// Factors the working set's KKT matrix with the smallest shift of the
    /// inertia correction (module docs) that gives the inertia `(n, m, 0)`.
    /// Returns the shift, or `None` if none up to [`DELTA_W_MAX`] does.
    fn factor_corrected(&mut self, inp: &SparseQpData<'_>) -> Option<f64> {
        let want = (self.n, self.m_eq + self.m_ineq, 0);
        let try_shift = |this: &mut Self, delta: f64| {
            this.kkt.assemble(
                inp.hessian,
                inp.jac_eq,
                inp.jac_ineq,
                &this.active,
                &this.fixed,
                delta,
                DELTA_C,
            );
            this.kkt.factor() == Some(want)
        };
        // an unpivoted LDLᵀ meets exact zero pivots where `H` has a zero
        // diagonal (controls entering the dynamics linearly): the first
        // trial has a shift at the rounding level of the Hessian instead,
        // which counts as none
        let tiny = DELTA_W_PIVOT * (1.0 + inf_norm(inp.hessian));
        if try_shift(self, tiny) {
            return Some(0.0);
        }
        let last = self.kkt.delta_w_last;
        let (mut delta, grow) = if last == 0.0 {
            (DELTA_W_0, 100.0)
        } else {
            ((last / 3.0).max(DELTA_W_MIN), 8.0)
        };
        while delta <= DELTA_W_MAX {
            if try_shift(self, delta) {
                self.kkt.delta_w_last = delta;
                return Some(delta);
            }
            delta *= grow;
        }
        None
    }

    /// `res = rhs - K0 sol` with `K0` the assembled matrix without
    /// `delta_c`; returns its norm.
    fn residual(&mut self) -> f64 {
        self.kkt
            .mul(&self.sol, &mut self.res, DELTA_C, &self.active);
        for (r, b) in self.res.iter_mut().zip(&self.rhs) {
            *r = b - *r;
        }
        inf_norm(&self.res)
    }

    /// Solves the working set's equality-constrained QP into `d` and the
    /// multipliers; `false` if its KKT matrix could not be factored.
    fn solve_working_set(&mut self, inp: &SparseQpData<'_>) -> bool {
        let (n, m_eq) = (self.n, self.m_eq);
        // a second-order correction's QP has its step's matrix: the
        // factorization of the same working set is reused
        let same = self.reuse
            && self.kkt.factored
            && self.active == self.factored_active
            && self.fixed == self.factored_fixed;
        let delta = if same {
            self.factored_delta
        } else {
            let Some(delta) = self.factor_corrected(inp) else {
                return false;
            };
            self.factored_active.clone_from(&self.active);
            self.factored_fixed.clone_from(&self.fixed);
            self.factored_delta = delta;
            delta
        };
        self.delta_w = delta;
        // right-hand side with the fixed variables' values moved over
        for j in 0..n {
            self.rhs[j] = -inp.g[j];
            self.sol[j] = 0.0;
            if self.fixed[j] {
                let b = if self.side[j] < 0 {
                    inp.lb[j]
                } else {
                    inp.ub[j]
                };
                self.sol[j] = b - inp.x[j];
            }
        }
        for i in 0..m_eq {
            self.rhs[n + i] = -inp.c_eq[i];
        }
        for i in 0..self.m_ineq {
            self.rhs[n + m_eq + i] = if self.active[i] { -inp.c_ineq[i] } else { 0.0 };
        }
        for k in 0..inp.hessian.len() {
            let (r, c) = (self.kkt.h_rows[k], self.kkt.h_cols[k]);
            let v = inp.hessian[k];
            if self.fixed[c] && !self.fixed[r] {
                self.rhs[r] -= v * self.sol[c];
            }
            if r != c && self.fixed[r] && !self.fixed[c] {
                self.rhs[c] -= v * self.sol[r];
            }
        }
        for k in 0..inp.jac_eq.len() {
            let c = self.kkt.je_cols[k];
            if self.fixed[c] {
                self.rhs[n + self.kkt.je_rows[k]] -= inp.jac_eq[k] * self.sol[c];
            }
        }
        for k in 0..inp.jac_ineq.len() {
            let (r, c) = (self.kkt.ji_rows[k], self.kkt.ji_cols[k]);
            if self.fixed[c] && self.active[r] {
                self.rhs[n + m_eq + r] -= inp.jac_ineq[k] * self.sol[c];
            }
        }
        for j in 0..n {
            if self.fixed[j] {
                self.rhs[j] = self.sol[j];
            }
        }
        // solve, then refine on the system without `delta_c`
        self.sol.copy_from_slice(&self.rhs);
        self.kkt.solve_in_place(&mut self.sol);
        // (a step that does not reduce the residual is undone: with
        // dependent rows the system without `delta_c` is singular)
        let scale = 1.0 + inf_norm(&self.rhs);
        let mut res_norm = self.residual();
        for _ in 0..3 {
            if !(res_norm > 1e-14 * scale) {
                break;
            }
            self.cor.copy_from_slice(&self.res);
            self.kkt.solve_in_place(&mut self.cor);
            for (s, c) in self.sol.iter_mut().zip(&self.cor) {
                *s += c;
            }
            let r = self.residual();
            if !(r < res_norm) {
                for (s, c) in self.sol.iter_mut().zip(&self.cor) {
                    *s -= c;
                }
                break;
            }
            res_norm = r;
        }
        if self.sol.iter().any(|v| !v.is_finite()) {
            return false;
        }
        self.d.copy_from_slice(&self.sol[..n]);
        self.lambda.copy_from_slice(&self.sol[n..n + m_eq]);
        for i in 0..self.m_ineq {
            self.mu[i] = if self.active[i] {
                self.sol[n + m_eq + i]
            } else {
                0.0
            };
        }
        // stationarity residual (H + delta_w I) d + g + J_Eᵀlam + J_Iᵀmu:
        // the fixed variables' bound multipliers
        for j in 0..n {
            self.stat[j] = inp.g[j] + delta * self.d[j];
        }
        for k in 0..inp.hessian.len() {
            let (r, c) = (self.kkt.h_rows[k], self.kkt.h_cols[k]);
            let v = inp.hessian[k];
            self.stat[r] += v * self.d[c];
            if r != c {
                self.stat[c] += v * self.d[r];
            }
        }
        for k in 0..inp.jac_eq.len() {
            self.stat[self.kkt.je_cols[k]] += inp.jac_eq[k] * self.lambda[self.kkt.je_rows[k]];
        }
        for k in 0..inp.jac_ineq.len() {
            self.stat[self.kkt.ji_cols[k]] += inp.jac_ineq[k] * self.mu[self.kkt.ji_rows[k]];
        }
        for j in 0..n {
            self.z_lower[j] = 0.0;
            self.z_upper[j] = 0.0;
            if self.fixed[j] {
                if self.side[j] < 0 {
                    self.z_lower[j] = self.stat[j];
                } else {
                    self.z_upper[j] = -self.stat[j];
                }
            }
        }
        true
    }

    /// Solves the QP from the working set `start` (inequality `i` as `i`, the
    /// lower / upper bound of `j` as `m_ineq + 2 j` / `m_ineq + 2 j + 1`);
    /// `true` if the iterations reached its solution (then in `d` and the
    /// multipliers). `same_matrix`: the Hessian and Jacobians are those of
    /// the last call (a second-order correction), whose factorization is
    /// then reused for the same working set.
    pub fn solve(&mut self, inp: &SparseQpData<'_>, start: &[usize], same_matrix: bool) -> bool {
        self.reuse = same_matrix;
        let (n, m) = (self.n, self.m_ineq);
        self.active.fill(false);
        self.side.fill(0);
        for &a in start {
            if a < m {
                self.active[a] = true;
            } else {
                let j = (a - m) / 2;
                let lower = (a - m).is_multiple_of(2);
                let b = if lower { inp.lb[j] } else { inp.ub[j] };
                if b.is_finite() {
                    self.side[j] = if lower { -1 } else { 1 };
                }
            }
        }
        let cmax = inf_norm(inp.c_eq).max(inf_norm(inp.c_ineq));
        let primal_tol = PRIMAL_TOL * (1.0 + cmax);
        let mut jd = vec![0.0; m];
        self.iterations = 0;
        for _ in 0..MAX_ITER {
            for j in 0..n {
                self.fixed[j] = self.side[j] != 0;
            }
            self.iterations += 1;
            if !self.solve_working_set(inp) {
                return false;
            }
            let ymax = inf_norm(&self.lambda)
                .max(inf_norm(&self.mu))
                .max(inf_norm(&self.z_lower))
                .max(inf_norm(&self.z_upper));
            if !(ymax <= 1e5 * (1.0 + inf_norm(inp.g))) {
                return false;
            }
            let dual_tol = 1e-8 * ymax.max(1.0);
            jd.fill(0.0);
            for k in 0..inp.jac_ineq.len() {
                jd[self.kkt.ji_rows[k]] += inp.jac_ineq[k] * self.d[self.kkt.ji_cols[k]];
            }
            let mut changed = false;
            for i in 0..m {
                if self.active[i] {
                    if self.mu[i] < -dual_tol {
                        self.active[i] = false;
                        changed = true;
                    }
                } else if inp.c_ineq[i] + jd[i] > primal_tol {
                    self.active[i] = true;
                    changed = true;
                }
            }
            for j in 0..n {
                let xd = inp.x[j] + self.d[j];
                match self.side[j] {
                    -1 if self.z_lower[j] < -dual_tol => {
                        self.side[j] = 0;
                        changed = true;
                    }
                    1 if self.z_upper[j] < -dual_tol => {
                        self.side[j] = 0;
                        changed = true;
                    }
                    0 if xd < inp.lb[j] - primal_tol => {
                        self.side[j] = -1;
                        changed = true;
                    }
                    0 if xd > inp.ub[j] + primal_tol => {
                        self.side[j] = 1;
                        changed = true;
                    }
                    _ => {}
                }
            }
            if !changed {
                for v in self
                    .mu
                    .iter_mut()
                    .chain(&mut self.z_lower)
                    .chain(&mut self.z_upper)
                {
                    *v = v.max(0.0);
                }
                return true;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded generator (SplitMix64) for the random QPs.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// A random sparse symmetric `H` (lower triplets) and sparse rows.
    #[allow(clippy::type_complexity)]
    fn random_problem(
        rng: &mut Rng,
        n: usize,
        m_eq: usize,
        m_ineq: usize,
    ) -> (
        (Vec<usize>, Vec<usize>, Vec<f64>),
        (Vec<usize>, Vec<usize>, Vec<f64>),
        (Vec<usize>, Vec<usize>, Vec<f64>),
    ) {
        let mut h = (vec![], vec![], vec![]);
        for j in 0..n {
            h.0.push(j);
            h.1.push(j);
            h.2.push(rng.next() * 2.0);
            for i in j + 1..n {
                if rng.next() > 0.7 {
                    h.0.push(i);
                    h.1.push(j);
                    h.2.push(rng.next());
                }
            }
        }
        let rows = |rng: &mut Rng, m: usize| {
            let mut t = (vec![], vec![], vec![]);
            for r in 0..m {
                for c in 0..n {
                    if rng.next() > 0.5 || c == (r * 7) % n {
                        t.0.push(r);
                        t.1.push(c);
                        t.2.push(rng.next());
                    }
                }
            }
            t
        };
        let je = rows(rng, m_eq);
        let ji = rows(rng, m_ineq);
        (h, je, ji)
    }

    /// Dense copy of the assembled upper-triangle `K`.
    fn dense_kkt(k: &SparseKkt) -> Vec<Vec<f64>> {
        let dim = k.dim();
        let mut a = vec![vec![0.0; dim]; dim];
        for c in 0..dim {
            for p in k.col_ptr[c]..k.col_ptr[c + 1] {
                let r = k.row_idx[p];
                a[r][c] = k.vals[p];
                a[c][r] = k.vals[p];
            }
        }
        a
    }

    /// Eigenvalues of a small symmetric matrix by cyclic Jacobi rotations.
    fn eigenvalues(mut a: Vec<Vec<f64>>) -> Vec<f64> {
        let n = a.len();
        for _ in 0..100 {
            let mut off = 0.0;
            for p in 0..n {
                for q in p + 1..n {
                    off += a[p][q] * a[p][q];
                }
            }
            if off < 1e-26 {
                break;
            }
            for p in 0..n {
                for q in p + 1..n {
                    if a[p][q].abs() < 1e-300 {
                        continue;
                    }
                    let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                    let t = if theta == 0.0 { 1.0 } else { t };
                    let (c, s) = (1.0 / (t * t + 1.0).sqrt(), t / (t * t + 1.0).sqrt());
                    for k in 0..n {
                        let (akp, akq) = (a[k][p], a[k][q]);
                        a[k][p] = c * akp - s * akq;
                        a[k][q] = s * akp + c * akq;
                    }
                    for k in 0..n {
                        let (apk, aqk) = (a[p][k], a[q][k]);
                        a[p][k] = c * apk - s * aqk;
                        a[q][k] = s * apk + c * aqk;
                    }
                }
            }
        }
        (0..n).map(|i| a[i][i]).collect()
    }

    #[test]
    fn inertia_matches_the_eigenvalues_of_a_dense_copy() {
        let mut rng = Rng(7);
        for draw in 0..20 {
            let (n, m_eq, m_ineq) = (6 + draw % 5, 1 + draw % 3, 3);
            let (h, je, ji) = random_problem(&mut rng, n, m_eq, m_ineq);
            let mut k = SparseKkt::new(
                n,
                (&h.0, &h.1),
                (&je.0, &je.1, m_eq),
                (&ji.0, &ji.1, m_ineq),
            );
            let active: Vec<bool> = (0..m_ineq).map(|i| (i + draw).is_multiple_of(2)).collect();
            let fixed: Vec<bool> = (0..n).map(|j| j == draw % n).collect();
            let shift = [0.0, 0.5, 3.0][draw % 3];
            k.assemble(&h.2, &je.2, &ji.2, &active, &fixed, shift, 1e-3);
            let inertia = k.factor().expect("factorization");
            let ev = eigenvalues(dense_kkt(&k));
            let pos = ev.iter().filter(|&&v| v > 1e-9).count();
            let neg = ev.iter().filter(|&&v| v < -1e-9).count();
            assert_eq!((inertia.0, inertia.1), (pos, neg), "draw {draw}: {ev:?}");
        }
    }

    #[test]
    fn kkt_solve_matches_a_dense_solve() {
        let mut rng = Rng(11);
        let (n, m_eq, m_ineq) = (9, 3, 4);
        let (h, je, ji) = random_problem(&mut rng, n, m_eq, m_ineq);
        let mut k = SparseKkt::new(
            n,
            (&h.0, &h.1),
            (&je.0, &je.1, m_eq),
            (&ji.0, &ji.1, m_ineq),
        );
        let active = vec![true, false, true, false];
        let fixed = vec![false; n];
        k.assemble(&h.2, &je.2, &ji.2, &active, &fixed, 0.3, 1e-4);
        k.factor().expect("factorization");
        let b: Vec<f64> = (0..k.dim()).map(|_| rng.next()).collect();
        let mut x = b.clone();
        k.solve_in_place(&mut x);
        let a = dense_kkt(&k);
        for (r, row) in a.iter().enumerate() {
            let ax: f64 = row.iter().zip(&x).map(|(p, q)| p * q).sum();
            assert!((ax - b[r]).abs() < 1e-9 * (1.0 + b[r].abs()), "row {r}");
        }
    }

    /// The QP's KKT conditions at the returned step: stationarity,
    /// feasibility, complementarity and the multipliers' signs.
    #[test]
    fn qp_solution_satisfies_its_kkt_conditions() {
        let mut rng = Rng(3);
        let mut solved = 0;
        for draw in 0..30 {
            let (n, m_eq, m_ineq) = (10, 3, 5);
            let (h, je, ji) = random_problem(&mut rng, n, m_eq, m_ineq);
            let mut qp = SparseQp::new(
                n,
                (&h.0, &h.1),
                (&je.0, &je.1, m_eq),
                (&ji.0, &ji.1, m_ineq),
            );
            let x = vec![0.0; n];
            let lb: Vec<f64> = (0..n)
                .map(|j| {
                    if j.is_multiple_of(3) {
                        -0.5
                    } else {
                        f64::NEG_INFINITY
                    }
                })
                .collect();
            let ub: Vec<f64> = (0..n)
                .map(|j| if j % 4 == 1 { 0.5 } else { f64::INFINITY })
                .collect();
            let g: Vec<f64> = (0..n).map(|_| 2.0 * rng.next()).collect();
            let ce: Vec<f64> = (0..m_eq).map(|_| 0.3 * rng.next()).collect();
            let ci: Vec<f64> = (0..m_ineq).map(|_| 0.5 * rng.next() - 0.2).collect();
            let inp = SparseQpData {
                x: &x,
                lb: &lb,
                ub: &ub,
                g: &g,
                c_eq: &ce,
                c_ineq: &ci,
                jac_eq: &je.2,
                jac_ineq: &ji.2,
                hessian: &h.2,
            };
            if !qp.solve(&inp, &[], false) {
                continue;
            }
            solved += 1;
            let tol = 1e-8;
            // stationarity of the shifted QP
            let mut s: Vec<f64> = (0..n).map(|j| g[j] + qp.delta_w * qp.d[j]).collect();
            for k in 0..h.2.len() {
                let (r, c) = (h.0[k], h.1[k]);
                s[r] += h.2[k] * qp.d[c];
                if r != c {
                    s[c] += h.2[k] * qp.d[r];
                }
            }
            for k in 0..je.2.len() {
                s[je.1[k]] += je.2[k] * qp.lambda[je.0[k]];
            }
            for k in 0..ji.2.len() {
                s[ji.1[k]] += ji.2[k] * qp.mu[ji.0[k]];
            }
            for j in 0..n {
                s[j] += qp.z_upper[j] - qp.z_lower[j];
                assert!(s[j].abs() < tol, "draw {draw}: stationarity {}", s[j]);
                assert!(qp.z_lower[j] >= 0.0 && qp.z_upper[j] >= 0.0);
                assert!(x[j] + qp.d[j] >= lb[j] - tol && x[j] + qp.d[j] <= ub[j] + tol);
                assert!(qp.z_lower[j] * (x[j] + qp.d[j] - lb[j]).min(1e10) < tol);
                assert!(qp.z_upper[j] * (ub[j] - x[j] - qp.d[j]).min(1e10) < tol);
            }
            let mut ae = ce.clone();
            for k in 0..je.2.len() {
                ae[je.0[k]] += je.2[k] * qp.d[je.1[k]];
            }
            assert!(ae.iter().all(|v| v.abs() < tol), "draw {draw}: {ae:?}");
            let mut ai = ci.clone();
            for k in 0..ji.2.len() {
                ai[ji.0[k]] += ji.2[k] * qp.d[ji.1[k]];
            }
            for i in 0..m_ineq {
                assert!(ai[i] < tol && qp.mu[i] >= 0.0 && (qp.mu[i] * ai[i]).abs() < tol);
            }
        }
        assert!(solved >= 20, "{solved} of 30 random QPs solved");
    }

    /// Robot Case 3's baseline at 100 nodes (501 variables, past
    /// [`SPARSE_KKT_MIN`]) from the 25-node multistart's route: solved, on
    /// the 100-node optimum, its Newton steps on the sparse KKT system. A
    /// few seconds in release, minutes in debug, hence ignored by default
    /// (`cargo test --release -p vmc-core --lib -- --ignored sparse_kkt`);
    /// `examples/robot_nodes.rs` measures 50–400 nodes.
    #[test]
    #[ignore]
    fn robot_baseline_at_100_nodes_converges_on_the_sparse_path() {
        use crate::scenarios::{RobotCase, robot};
        use crate::transcribe::{Baseline, Guess, SolveOptions, solve};
        let p = robot(RobotCase::Three).unwrap();
        let route = Guess::Waypoints(vec![
            vec![2.302943725152286, 5.697056274847714],
            vec![5.151471862576143, 7.848528137423857],
            vec![7.4, 8.6],
        ]);
        let s = solve(
            &Baseline::default(),
            &p,
            100,
            &route,
            &SolveOptions::default(),
        )
        .unwrap();
        assert_eq!(s.status, crate::nlp::Status::Solved, "{:?}", s.status);
        assert!((s.tf - 122.164519).abs() < 1e-5, "t_f {}", s.tf);
        assert!(
            s.stats.iterations <= 10,
            "{} SQP iterations",
            s.stats.iterations
        );
        assert!(s.stats.exact_hessian_iterations >= 2);
    }
}

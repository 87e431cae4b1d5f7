//! The QP from a predicted active set, by primal–dual active-set iterations.
//!
//! Near a solution the SQP's QPs change little from one iteration to the
//! next: the last QP's active set is this QP's, or a few constraints away from
//! it. For a working set `W` of inequalities and bounds held as equalities,
//! the equality-constrained QP
//!
//! ```text
//! min ½ dᵀPd + gᵀd   s.t.   J_E d = -c_E,   J_i d = -c_i (i ∈ W),   d_j = bound_j - x_j (j ∈ W)
//! ```
//!
//! is one linear solve. `P` is positive definite, so the QP is convex and its
//! solution is this one if every other linearized inequality and bound holds
//! at `d` (to `1e-9 (1 + max(||c_E||_inf, max_i c_I,i))`, relative to the
//! violations only) and the multipliers of `W` are
//! nonnegative (to `1e-8 ||y||_inf`). Otherwise `W` loses its negative
//! multipliers and gains the violated constraints, most violated first
//! (distance to the constraint's boundary) and at most `n` rows in all: the
//! primal–dual active-set step of Hintermüller, Ito and Kunisch. A full `W`
//! that nothing leaves exchanges its smallest multiplier for the most violated
//! constraint. Violated constraints that join together can make the working
//! set nearly dependent, with multipliers beyond `1e5 (1 + ||g||_inf)`; the
//! iterations then start again from the prediction, adding one violated
//! constraint at a time. After eight working sets without the solution the QP is
//! solved from nothing by the dual method of [`super::dual_active_set`],
//! whose active set the iterations then confirm; what neither solves (or the
//! dual method proves infeasible) goes to Clarabel.
//!
//! Each equality-constrained QP is solved in the range space, dense: with
//! `P = LLᵀ` (one Cholesky per QP, shared by its iterations), `V = L⁻¹A_Wᵀ`
//! and `u = L⁻¹g`, the multipliers solve `(VᵀV) y = -(r + Vᵀu)` and
//! `d = -L⁻ᵀ(u + V y)`, followed by one step of iterative refinement on the
//! residual of the whole KKT system. A working set with (numerically)
//! dependent gradients makes `VᵀV` singular: its dependent inequalities and
//! bounds leave the working set, and its dependent equalities (the three
//! end-position rows of a vehicle on a fixed line of sight have rank one)
//! leave every working set of that Jacobian, the step then checked against
//! them; what stays degenerate is the dual method's. The factorizations are kept with the values they were
//! computed from and reused when a QP brings the same ones (the second-order
//! correction's QP has its step's Hessian, Jacobians and, mostly, active
//! set). Dense suits the trajectory NLPs (tens to a few hundred
//! variables): one equality-constrained QP of polynomial VMC on robot Case 3
//! is a few small dense factorizations here, against a Clarabel setup plus one sparse
//! factorization of the whole QP's KKT matrix, and an interior-point solve
//! needs one factorization per iteration (5–25 per QP).
//!
//! ## Reference
//! M. Hintermüller, K. Ito, K. Kunisch, "The primal-dual active set strategy as
//! a semismooth Newton method", SIAM J. Optim. 13 (2003) 865–888.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltRegularization, cholesky_in_place};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, MatMut, MatRef, Par, Spec};

use super::dual_active_set::{DualActiveSet, DualOutcome};
use super::hessian::DENSE_LIMIT;
pub(crate) use super::kernels::DENSE_MAX;
use super::kernels::{Jacobians, Row, inf_norm, row_tol};
use super::qp::{HessianRef, QpData};

/// Working-set changes tried before the QP goes to Clarabel.
const MAX_ITER: usize = 8;

/// A pivot of the Cholesky of `VᵀV` below this fraction of its diagonal entry
/// marks dependent working-set gradients.
const RANK_TOL: f64 = 1e-12;

/// Linearized constraints outside the working set hold to this (relative to
/// each row's own value, [`row_tol`]). The solution is exact, so there is no
/// interior-point tolerance to allow for, and a looser test lets through
/// steps whose linearized violation spoils the merit function's descent.
const PRIMAL_TOL: f64 = 1e-9;

/// A working set's KKT solution whose residual is below this (relative to
/// `1 + max(||g||, ||r||)`) is not refined: one refinement step would change
/// it by about as much, far below every tolerance that reads it.
const REFINED_TOL: f64 = 1e-13;

/// What the factorizations in an [`ActiveSetQp`] were computed from: the
/// Hessian values (for `L`), and the working set and Jacobian values (for `V`
/// and the factor of `VᵀV`), so that a QP with the same matrices (a
/// second-order correction's, or the last working set tried again) reuses
/// them.
#[derive(Default)]
struct Factored {
    p: Vec<f64>,
    p_ok: bool,
    set: Vec<usize>,
    jac_eq: Vec<f64>,
    jac_ineq: Vec<f64>,
    rows_ok: bool,
}

/// Workspace of the active-set iterations; see the module docs.
pub(crate) struct ActiveSetQp {
    n: usize,
    m_eq: usize,
    m_ineq: usize,
    jac: Jacobians,
    /// Exact-Hessian upper-triangle CSC pattern `(col_ptr, row_idx)`.
    h_csc: Option<(Vec<usize>, Vec<usize>)>,
    /// Cholesky factor `L` of `P` (lower triangle, column-major `n x n`).
    l: Vec<f64>,
    /// `A_Wᵀ`, then `V = L⁻¹A_Wᵀ` (column-major `n x |rows|`).
    v: Vec<f64>,
    /// `VᵀV` and its Cholesky factor (column-major `|rows| x |rows|`).
    m: Vec<f64>,
    mdiag: Vec<f64>,
    rows: Vec<Row>,
    /// Right-hand sides `r` of the rows, multipliers `y`.
    r: Vec<f64>,
    y: Vec<f64>,
    dy: Vec<f64>,
    u: Vec<f64>,
    dd: Vec<f64>,
    res_d: Vec<f64>,
    res_p: Vec<f64>,
    /// Working set in the SQP's encoding: inequality `i` as `i`, the lower /
    /// upper bound of `j` as `m_ineq + 2 j` / `m_ineq + 2 j + 1` (sorted).
    set: Vec<usize>,
    next: Vec<usize>,
    /// Violated constraints `(violation, index)` of an iteration, and `J_I d`.
    cand: Vec<(f64, usize)>,
    jd: Vec<f64>,
    stack: MemBuffer,
    cache: Factored,
    /// Equalities that depend on the ones before them (for the equality
    /// Jacobian `dropped_for`): they are left out of every working set's
    /// rows, and the step must satisfy them all the same.
    eq_dropped: Vec<bool>,
    n_eq_dropped: usize,
    dropped_for: Vec<f64>,
    /// The dual method, for QPs the iterations do not solve, and its active set.
    dual: DualActiveSet,
    dual_set: Vec<usize>,
    // outputs
    pub d: Vec<f64>,
    pub lambda: Vec<f64>,
    pub mu: Vec<f64>,
    pub z_lower: Vec<f64>,
    pub z_upper: Vec<f64>,
    /// Equality-constrained QPs solved by the last call.
    pub solves: usize,
    /// Runs of the dual method in the last call (0 or 1).
    pub dual_solves: usize,
    /// What the last call found.
    pub outcome: QpOutcome,
    /// Whether the QPs are for the dense factorizations (see [`DENSE_MAX`]).
    dense: bool,
}

/// How [`ActiveSetQp::iterate`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Iterated {
    Solved,
    /// A working set whose multipliers exceed `1e5 (1 + ||g||_inf)`: its
    /// rows are nearly dependent.
    HugeMultipliers,
    /// Dependent equalities, a full working set with nothing to exchange,
    /// or [`MAX_ITER`] working sets without the solution.
    Failed,
}

/// What [`ActiveSetQp::solve`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpOutcome {
    Solved,
    /// The dual method proved the QP infeasible.
    Infeasible,
    /// Neither method reached the solution (too large, not positive
    /// definite, degenerate, or a step limit): the QP is Clarabel's.
    NotSolved,
}

impl ActiveSetQp {
    pub(crate) fn new(
        n: usize,
        m_eq: usize,
        m_ineq: usize,
        jac_eq: (&[usize], &[usize]),
        jac_ineq: (&[usize], &[usize]),
        hessian_csc: Option<(&[usize], &[usize])>,
    ) -> Self {
        let full = hessian_csc.is_none_or(|(col_ptr, _)| col_ptr[n] == n * (n + 1) / 2);
        let dense = n <= DENSE_MAX || full && n <= DENSE_LIMIT;
        let nn = if dense { n * n } else { 0 };
        let scratch = faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
            if dense { n } else { 1 },
            Par::Seq,
            Spec::default(),
        );
        Self {
            n,
            m_eq,
            m_ineq,
            jac: Jacobians::new(n, jac_eq, jac_ineq, m_eq, m_ineq),
            h_csc: hessian_csc.map(|(c, r)| (c.to_vec(), r.to_vec())),
            l: vec![0.0; nn],
            v: vec![0.0; nn],
            m: vec![0.0; nn],
            mdiag: Vec::with_capacity(n),
            rows: Vec::with_capacity(n),
            r: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            dy: Vec::with_capacity(n),
            u: vec![0.0; n],
            dd: vec![0.0; n],
            res_d: vec![0.0; n],
            res_p: Vec::with_capacity(n),
            set: Vec::with_capacity(m_ineq + 2 * n),
            next: Vec::with_capacity(m_ineq + 2 * n),
            cand: Vec::with_capacity(m_ineq + n),
            jd: vec![0.0; m_ineq],
            stack: MemBuffer::new(scratch),
            cache: Factored::default(),
            eq_dropped: vec![false; m_eq],
            n_eq_dropped: 0,
            dropped_for: Vec::new(),
            dual: DualActiveSet::new(if dense { n } else { 0 }, m_eq, m_ineq),
            dual_set: Vec::with_capacity(m_ineq + n),
            d: vec![0.0; n],
            lambda: vec![0.0; m_eq],
            mu: vec![0.0; m_ineq],
            z_lower: vec![0.0; n],
            z_upper: vec![0.0; n],
            solves: 0,
            dual_solves: 0,
            outcome: QpOutcome::NotSolved,
            dense,
        }
    }

    /// Solves the QP from the working set `start` (SQP encoding, see `set`),
    /// and from nothing by the dual method if the iterations do not reach
    /// the solution. Returns `true` with the solution and its multipliers in
    /// the outputs, or `false` ([`ActiveSetQp::outcome`] says why) for too
    /// large a problem, a non-positive-definite `P`, a QP the dual method
    /// proves infeasible, or one neither method solves.
    /// Whether this workspace solves its QPs (it leaves them all to
    /// Clarabel otherwise; see [`DENSE_MAX`]).
    pub(crate) fn is_dense(&self) -> bool {
        self.dense
    }

    pub(crate) fn solve(&mut self, inp: &QpData<'_>, start: &[usize]) -> bool {
        self.outcome = QpOutcome::NotSolved;
        self.solves = 0;
        self.dual_solves = 0;
        let Some(primal_tol) = self.prepare(inp) else {
            return false;
        };
        self.jac.load(inp);
        if self.dropped_for != inp.jac_eq {
            // the dependent equalities are found again (by `factor_rows`)
            self.eq_dropped.fill(false);
            self.n_eq_dropped = 0;
            self.dropped_for.clear();
            self.dropped_for.extend_from_slice(inp.jac_eq);
            self.cache.rows_ok = false;
        }
        let mut ended = self.iterate(inp, start, primal_tol, usize::MAX);
        if ended == Iterated::HugeMultipliers && !start.is_empty() {
            // The violated constraints that joined at once made the working
            // set nearly dependent: from the prediction again, one at a time
            // (most violated first), before the dual method's restart from
            // nothing, which costs more (`benches/RESULTS.md`, "Figures
            // behind design choices").
            ended = self.iterate(inp, start, primal_tol, 1);
        }
        if ended == Iterated::Solved {
            self.outcome = QpOutcome::Solved;
            return true;
        }
        // far from the prediction: the dual method from nothing, whose active
        // set the iterations then confirm (and refine)
        self.dual_solves = 1;
        match self.dual.solve(&self.l, &self.jac, inp, primal_tol) {
            DualOutcome::Solved => {
                let mut set = std::mem::take(&mut self.dual_set);
                set.clear();
                set.extend(self.dual.active());
                set.sort_unstable();
                let ok = self.iterate(inp, &set, primal_tol, usize::MAX) == Iterated::Solved;
                self.dual_set = set;
                if ok {
                    self.outcome = QpOutcome::Solved;
                }
                ok
            }
            DualOutcome::Infeasible => {
                self.outcome = QpOutcome::Infeasible;
                false
            }
            DualOutcome::Failed => false,
        }
    }

    /// `L` and `u = L⁻¹g` (shared by every working set), and the tolerance
    /// of the linearized constraints (that of a row at `c = 0`, [`row_tol`]);
    /// `None` if the QP is not for the dense factorizations.
    fn prepare(&mut self, inp: &QpData<'_>) -> Option<f64> {
        if !self.dense || !self.factor_hessian(&inp.hessian) {
            return None;
        }
        let n = self.n;
        self.u.copy_from_slice(inp.g);
        solve_lower_triangular_in_place(
            MatRef::from_column_major_slice(&self.l, n, n),
            MatMut::from_column_major_slice_mut(&mut self.u, n, 1),
            Par::Seq,
        );
        Some(PRIMAL_TOL)
    }

    /// The primal–dual active-set iterations from the working set `start`
    /// (`L` and `u = L⁻¹g` in place), adding at most `max_add` violated
    /// constraints per iteration.
    fn iterate(
        &mut self,
        inp: &QpData<'_>,
        start: &[usize],
        primal_tol: f64,
        max_add: usize,
    ) -> Iterated {
        let n = self.n;
        self.set.clear();
        self.set.extend_from_slice(start);
        let g_scale = 1.0 + inf_norm(inp.g);
        for _ in 0..MAX_ITER {
            if !self.solve_working_set(inp) {
                return Iterated::Failed;
            }
            self.solves += 1;
            if !self.dropped_equalities_hold(inp, primal_tol) {
                // dependent equalities that disagree: no step satisfies them
                return Iterated::Failed;
            }
            self.unpack_multipliers();
            let ymax = inf_norm(&self.lambda)
                .max(inf_norm(&self.mu))
                .max(inf_norm(&self.z_lower))
                .max(inf_norm(&self.z_upper));
            if !(ymax <= 1e5 * g_scale) {
                return Iterated::HugeMultipliers;
            }
            let dual_tol = 1e-8 * ymax.max(1.0);
            // the next working set: members with nonnegative multipliers,
            // plus the constraints the step violates
            self.next.clear();
            let mut optimal = true;
            for &a in &self.set {
                if self.member_multiplier(a) < -dual_tol {
                    optimal = false;
                } else {
                    self.next.push(a);
                }
            }
            // violations, in units of distance (row norms), most violated first
            self.cand.clear();
            self.jac.ineq_times(inp, &self.d, &mut self.jd);
            for i in 0..self.m_ineq {
                let s = inp.c_ineq[i] + self.jd[i];
                if s > row_tol(primal_tol, inp.c_ineq[i]) && self.set.binary_search(&i).is_err() {
                    let norm2: f64 = self
                        .jac
                        .row(inp, Row::Ineq(i))
                        .1
                        .iter()
                        .map(|a| a * a)
                        .sum();
                    self.cand.push((s / norm2.sqrt().max(1e-300), i));
                }
            }
            for j in 0..n {
                let xd = inp.x[j] + self.d[j];
                let lo = self.m_ineq + 2 * j;
                let (tl, tu) = (
                    row_tol(primal_tol, inp.x[j] - inp.lb[j]),
                    row_tol(primal_tol, inp.x[j] - inp.ub[j]),
                );
                if xd < inp.lb[j] - tl && self.set.binary_search(&lo).is_err() {
                    self.cand.push((inp.lb[j] - xd, lo));
                } else if xd > inp.ub[j] + tu && self.set.binary_search(&(lo + 1)).is_err() {
                    self.cand.push((xd - inp.ub[j], lo + 1));
                }
            }
            optimal &= self.cand.is_empty();
            // as many as the working set has room for (independent rows: at most n)
            self.cand.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
            let room = n
                .saturating_sub(self.m_eq - self.n_eq_dropped + self.next.len())
                .min(max_add);
            self.next
                .extend(self.cand.iter().take(room).map(|&(_, a)| a));
            if optimal {
                for v in self
                    .mu
                    .iter_mut()
                    .chain(self.z_lower.iter_mut())
                    .chain(self.z_upper.iter_mut())
                {
                    *v = v.max(0.0);
                }
                return Iterated::Solved;
            }
            if self.next.len() == self.set.len() && room == 0 {
                // A full working set that nothing leaves, with constraints
                // outside it violated: exchange the member with the smallest
                // multiplier for the most violated constraint.
                let Some(k) = (0..self.next.len()).min_by(|&a, &b| {
                    self.member_multiplier(self.next[a])
                        .total_cmp(&self.member_multiplier(self.next[b]))
                }) else {
                    return Iterated::Failed;
                };
                self.next[k] = self.cand[0].1;
            }
            self.next.sort_unstable();
            std::mem::swap(&mut self.set, &mut self.next);
        }
        Iterated::Failed
    }

    /// The multiplier of working-set member `a` (SQP encoding).
    fn member_multiplier(&self, a: usize) -> f64 {
        if a < self.m_ineq {
            self.mu[a]
        } else if (a - self.m_ineq).is_multiple_of(2) {
            self.z_lower[(a - self.m_ineq) / 2]
        } else {
            self.z_upper[(a - self.m_ineq) / 2]
        }
    }

    /// `L` with `P = LLᵀ`; `false` if `P` is not numerically positive definite.
    fn factor_hessian(&mut self, h: &HessianRef<'_>) -> bool {
        let src = match h {
            HessianRef::Dense(b) => *b,
            HessianRef::Csc(vals) => *vals,
        };
        // a second-order correction's QP has the step's Hessian
        if self.cache.p_ok && self.cache.p == src {
            return true;
        }
        self.cache.p.clear();
        self.cache.p.extend_from_slice(src);
        self.cache.rows_ok = false;
        self.cache.p_ok = self.factor_hessian_values(h);
        self.cache.p_ok
    }

    fn factor_hessian_values(&mut self, h: &HessianRef<'_>) -> bool {
        let n = self.n;
        self.l.fill(0.0);
        match h {
            HessianRef::Dense(b) => {
                for j in 0..n {
                    for i in j..n {
                        // upper triangle of b: (j, i) with j <= i
                        self.l[j * n + i] = b[i * n + j];
                    }
                }
            }
            HessianRef::Csc(vals) => {
                let Some((col_ptr, row_idx)) = self.h_csc.as_ref() else {
                    return false;
                };
                for c in 0..n {
                    for k in col_ptr[c]..col_ptr[c + 1] {
                        // upper entry (row_idx[k], c) stored as lower (c, row_idx[k])
                        self.l[row_idx[k] * n + c] = vals[k];
                    }
                }
            }
        }
        if self.l.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let stack = MemStack::new(&mut self.stack);
        cholesky_in_place(
            MatMut::from_column_major_slice_mut(&mut self.l, n, n),
            LltRegularization::default(),
            Par::Seq,
            stack,
            Spec::default(),
        )
        .is_ok()
    }

    /// The rows of the working set and their right-hand sides.
    fn collect_rows(&mut self, inp: &QpData<'_>) -> bool {
        self.rows.clear();
        self.r.clear();
        for i in 0..self.m_eq {
            if !self.eq_dropped[i] {
                self.rows.push(Row::Eq(i));
                self.r.push(-inp.c_eq[i]);
            }
        }
        for &a in &self.set {
            if a < self.m_ineq {
                self.rows.push(Row::Ineq(a));
                self.r.push(-inp.c_ineq[a]);
            } else {
                let j = (a - self.m_ineq) / 2;
                let (row, bound) = if (a - self.m_ineq).is_multiple_of(2) {
                    (Row::Lower(j), inp.lb[j])
                } else {
                    (Row::Upper(j), inp.ub[j])
                };
                if !bound.is_finite() {
                    return false;
                }
                self.rows.push(row);
                self.r.push(bound - inp.x[j]);
            }
        }
        self.rows.len() <= self.n
    }

    /// Every dropped equality holds at `d` to `tol`.
    fn dropped_equalities_hold(&self, inp: &QpData<'_>, tol: f64) -> bool {
        self.n_eq_dropped == 0
            || (0..self.m_eq).all(|i| {
                !self.eq_dropped[i]
                    || (inp.c_eq[i] + self.row_dot(inp, Row::Eq(i), &self.d)).abs()
                        <= row_tol(tol, inp.c_eq[i])
            })
    }

    /// `A_row v`.
    fn row_dot(&self, inp: &QpData<'_>, row: Row, v: &[f64]) -> f64 {
        self.jac.dot(inp, row, v)
    }

    /// The equality-constrained QP of the current working set, with one step of
    /// iterative refinement; `false` if the rows are dependent or the refined
    /// residual stays large.
    fn solve_working_set(&mut self, inp: &QpData<'_>) -> bool {
        // at most twice: a second pass after dependent rows were dropped
        for _ in 0..2 {
            if !self.collect_rows(inp) {
                return false;
            }
            let c = &self.cache;
            if c.rows_ok
                && c.set == self.set
                && c.jac_eq == inp.jac_eq
                && c.jac_ineq == inp.jac_ineq
            {
                return self.solve_factored(inp);
            }
            match self.factor_rows(inp) {
                Some(true) => {
                    let c = &mut self.cache;
                    c.set.clone_from(&self.set);
                    c.jac_eq.clear();
                    c.jac_eq.extend_from_slice(inp.jac_eq);
                    c.jac_ineq.clear();
                    c.jac_ineq.extend_from_slice(inp.jac_ineq);
                    c.rows_ok = true;
                    return self.solve_factored(inp);
                }
                Some(false) => continue,
                None => return false,
            }
        }
        false
    }

    /// `V = L⁻¹A_Wᵀ` and the Cholesky factor of `VᵀV`. Rows that depend on
    /// the rows before them are dropped (an inequality or bound from the
    /// working set, an equality from every working set of this Jacobian:
    /// the equalities come first, so it depends on equalities alone), and
    /// `Some(false)` asks for another pass; `None` if nothing was dropped
    /// and the factorization still failed.
    fn factor_rows(&mut self, inp: &QpData<'_>) -> Option<bool> {
        let (n, mw) = (self.n, self.rows.len());
        if mw == 0 {
            return Some(true);
        }
        self.v[..n * mw].fill(0.0);
        for (c, &row) in self.rows.iter().enumerate() {
            let col = &mut self.v[c * n..(c + 1) * n];
            for (j, a) in self.jac.entries(inp, row) {
                col[j] += a;
            }
        }
        solve_lower_triangular_in_place(
            MatRef::from_column_major_slice(&self.l, n, n),
            MatMut::from_column_major_slice_mut(&mut self.v[..n * mw], n, mw),
            Par::Seq,
        );
        self.gram(mw);
        self.mdiag.clear();
        self.mdiag.extend((0..mw).map(|i| self.m[i * mw + i]));
        let stack = MemStack::new(&mut self.stack);
        let m = MatMut::from_column_major_slice_mut(&mut self.m[..mw * mw], mw, mw);
        let ok = cholesky_in_place(
            m,
            LltRegularization::default(),
            Par::Seq,
            stack,
            Spec::default(),
        )
        .is_ok()
            && (0..mw).all(|i| {
                let p = self.m[i * mw + i];
                p * p > RANK_TOL * self.mdiag[i]
            });
        if ok {
            return Some(true);
        }
        // find the dependent rows by a Cholesky that skips them
        self.gram(mw);
        let m = &mut self.m[..mw * mw];
        let mut dropped = false;
        for k in 0..mw {
            // left-looking, by contiguous columns: rows k.. of column k lose
            // L[k, j] times column j (a dropped row's column is zero)
            let (done, rest) = m.split_at_mut(k * mw);
            let col = &mut rest[k..mw];
            for j in 0..k {
                let cj = &done[j * mw + k..(j + 1) * mw];
                let lkj = cj[0];
                if lkj != 0.0 {
                    for (a, b) in col.iter_mut().zip(cj) {
                        *a -= b * lkj;
                    }
                }
            }
            let pivot = col[0];
            if !(pivot > RANK_TOL * self.mdiag[k]) {
                let a = match self.rows[k] {
                    Row::Ineq(i) => i,
                    Row::Lower(j) => self.m_ineq + 2 * j,
                    Row::Upper(j) => self.m_ineq + 2 * j + 1,
                    Row::Eq(i) => {
                        // e.g. the three end-position rows of a vehicle on a
                        // fixed line of sight: rank one
                        self.eq_dropped[i] = true;
                        self.n_eq_dropped += 1;
                        dropped = true;
                        for i in k..mw {
                            m[k * mw + i] = 0.0;
                        }
                        continue;
                    }
                };
                self.set.retain(|&b| b != a);
                dropped = true;
                // the row leaves: L[i, k] = 0 below
                for i in k..mw {
                    m[k * mw + i] = 0.0;
                }
                continue;
            }
            let lkk = pivot.sqrt();
            let col = &mut m[k * mw + k..(k + 1) * mw];
            col[0] = lkk;
            for v in &mut col[1..] {
                *v /= lkk;
            }
        }
        if dropped { Some(false) } else { None }
    }

    /// The lower triangle of `m = VᵀV` for the first `mw` columns of `V`
    /// (all that the Cholesky factorizations read: half the products).
    fn gram(&mut self, mw: usize) {
        use faer::linalg::matmul::triangular::{BlockStructure, matmul};
        let n = self.n;
        let v = MatRef::from_column_major_slice(&self.v[..n * mw], n, mw);
        let m = MatMut::from_column_major_slice_mut(&mut self.m[..mw * mw], mw, mw);
        matmul(
            m,
            BlockStructure::TriangularLower,
            Accum::Replace,
            v.transpose(),
            BlockStructure::Rectangular,
            v,
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
    }

    /// The equality-constrained QP with `V` and the factor of `VᵀV` in place.
    fn solve_factored(&mut self, inp: &QpData<'_>) -> bool {
        let (n, mw) = (self.n, self.rows.len());
        // solve with (g, r), then refine with the KKT residual
        self.y.clear();
        self.y.resize(mw, 0.0);
        self.d.copy_from_slice(&self.u);
        range_space_solve(
            &self.l,
            &self.v,
            &self.m,
            n,
            mw,
            &self.r,
            &mut self.d,
            &mut self.y,
        );
        self.kkt_residual(inp);
        let scale = 1.0 + inf_norm(inp.g).max(inf_norm(&self.r));
        if inf_norm(&self.res_d).max(inf_norm(&self.res_p)) <= REFINED_TOL * scale {
            // accurate already: the refinement step would not change the answer
            return true;
        }
        self.dd.copy_from_slice(&self.res_d);
        solve_lower_triangular_in_place(
            MatRef::from_column_major_slice(&self.l, n, n),
            MatMut::from_column_major_slice_mut(&mut self.dd, n, 1),
            Par::Seq,
        );
        self.dy.clear();
        self.dy.resize(mw, 0.0);
        range_space_solve(
            &self.l,
            &self.v,
            &self.m,
            n,
            mw,
            &self.res_p,
            &mut self.dd,
            &mut self.dy,
        );
        for (a, b) in self.d.iter_mut().zip(&self.dd) {
            *a += b;
        }
        for (a, b) in self.y.iter_mut().zip(&self.dy) {
            *a += b;
        }
        self.kkt_residual(inp);
        inf_norm(&self.res_d).max(inf_norm(&self.res_p)) <= 1e-9 * scale
    }

    /// `res_d = P d + g + A_Wᵀ y` and `res_p = r - A_W d` (the right-hand sides
    /// of the refinement step), with `P` as given, not as factored.
    fn kkt_residual(&mut self, inp: &QpData<'_>) {
        let n = self.n;
        let mut t = std::mem::take(&mut self.res_d);
        t.copy_from_slice(inp.g);
        match &inp.hessian {
            HessianRef::Dense(b) => {
                for j in 0..n {
                    let dj = self.d[j];
                    let col = &b[j * n..(j + 1) * n];
                    for i in 0..n {
                        t[i] += col[i] * dj;
                    }
                }
            }
            HessianRef::Csc(vals) => {
                let (col_ptr, row_idx) = self.h_csc.as_ref().expect("checked in factor_hessian");
                for c in 0..n {
                    for k in col_ptr[c]..col_ptr[c + 1] {
                        let r = row_idx[k];
                        t[r] += vals[k] * self.d[c];
                        if r != c {
                            t[c] += vals[k] * self.d[r];
                        }
                    }
                }
            }
        }
        for (c, &row) in self.rows.iter().enumerate() {
            for (j, a) in self.jac.entries(inp, row) {
                t[j] += self.y[c] * a;
            }
        }
        self.res_d = t;
        self.res_p.clear();
        for c in 0..self.rows.len() {
            let v = self.r[c] - self.row_dot(inp, self.rows[c], &self.d);
            self.res_p.push(v);
        }
    }

    /// Multipliers in the SQP's convention from `y` (`z_L = -y` on a lower
    /// bound's row `d_j = lb_j - x_j`).
    fn unpack_multipliers(&mut self) {
        // a dropped equality's multiplier is zero (its row's share is
        // carried by the rows it depends on)
        self.lambda.fill(0.0);
        self.mu.fill(0.0);
        self.z_lower.fill(0.0);
        self.z_upper.fill(0.0);
        for (c, &row) in self.rows.iter().enumerate() {
            let y = self.y[c];
            match row {
                Row::Eq(i) => self.lambda[i] = y,
                Row::Ineq(i) => self.mu[i] = y,
                Row::Lower(j) => self.z_lower[j] = -y,
                Row::Upper(j) => self.z_upper[j] = y,
            }
        }
    }
}

/// With `w = L⁻¹g'` on entry, solves `P d + A_Wᵀ y = -g'`, `A_W d = r'` in the
/// range space (`V = L⁻¹A_Wᵀ`, `lm` the Cholesky factor of `VᵀV`) and leaves
/// `d` in `w`.
#[allow(clippy::too_many_arguments)]
fn range_space_solve(
    l: &[f64],
    v: &[f64],
    lm: &[f64],
    n: usize,
    mw: usize,
    r: &[f64],
    w: &mut [f64],
    y: &mut [f64],
) {
    // y = -(VᵀV)⁻¹ (r' + Vᵀw)
    for c in 0..mw {
        let col = &v[c * n..(c + 1) * n];
        let vw: f64 = col.iter().zip(w.iter()).map(|(a, b)| a * b).sum();
        y[c] = -(r[c] + vw);
    }
    if mw > 0 {
        let lm = MatRef::from_column_major_slice(&lm[..mw * mw], mw, mw);
        let mut ym = MatMut::from_column_major_slice_mut(&mut y[..mw], mw, 1);
        solve_lower_triangular_in_place(lm, ym.as_mut(), Par::Seq);
        solve_upper_triangular_in_place(lm.transpose(), ym, Par::Seq);
    }
    // d = -L⁻ᵀ (w + V y)
    for c in 0..mw {
        let yc = y[c];
        let col = &v[c * n..(c + 1) * n];
        for (a, b) in w.iter_mut().zip(col) {
            *a += yc * b;
        }
    }
    for a in w.iter_mut() {
        *a = -*a;
    }
    solve_upper_triangular_in_place(
        MatRef::from_column_major_slice(l, n, n).transpose(),
        MatMut::from_column_major_slice_mut(w, n, 1),
        Par::Seq,
    );
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::nlp::qp::{QpInputs, QpStatus, QpWorkspace};

    /// A random strictly convex QP with `n` variables, one equality, `m`
    /// dense inequalities (the first two rows identical) and finite bounds on
    /// every other variable, around `x = 0`.
    #[derive(Clone)]
    pub(in crate::nlp) struct RandomQp {
        pub n: usize,
        pub m: usize,
        pub p: Vec<f64>,
        pub g: Vec<f64>,
        x: Vec<f64>,
        lb: Vec<f64>,
        ub: Vec<f64>,
        ce: Vec<f64>,
        pub ci: Vec<f64>,
        je: Vec<f64>,
        pub ji: Vec<f64>,
        pat_e: (Vec<usize>, Vec<usize>),
        pat_i: (Vec<usize>, Vec<usize>),
    }

    impl RandomQp {
        pub fn new(n: usize, m: usize, v: &[f64]) -> Self {
            let mut it = v.iter().copied().cycle();
            let mut next = move || it.next().unwrap();
            // P = R Rᵀ + 0.1 I
            let r: Vec<f64> = (0..n * n).map(|_| next()).collect();
            let mut p = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    p[j * n + i] = (0..n).map(|k| r[k * n + i] * r[k * n + j]).sum::<f64>()
                        + if i == j { 0.1 } else { 0.0 };
                }
            }
            let g = (0..n).map(|_| 3.0 * next()).collect();
            let je: Vec<f64> = (0..n).map(|_| next()).collect();
            let mut ji: Vec<f64> = (0..m * n).map(|_| next()).collect();
            for j in 0..n {
                ji[n + j] = ji[j];
            }
            let mut ci: Vec<f64> = (0..m).map(|_| -0.5 + 0.4 * next()).collect();
            ci[1] = ci[0];
            let (lb, ub) = (0..n)
                .map(|j| {
                    if j % 2 == 0 {
                        (-0.3 - 0.1 * next().abs(), 0.2 + 0.1 * next().abs())
                    } else {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    }
                })
                .unzip();
            Self {
                n,
                m,
                p,
                g,
                x: vec![0.0; n],
                lb,
                ub,
                ce: vec![0.1 * next()],
                ci,
                je,
                ji,
                pat_e: (vec![0; n], (0..n).collect()),
                pat_i: (
                    (0..m * n).map(|k| k / n).collect(),
                    (0..m * n).map(|k| k % n).collect(),
                ),
            }
        }

        /// The same QP with the inequality Jacobian's triplets column by
        /// column (not in row order, as a generic NLP may give them).
        fn column_major(&self) -> Self {
            let (n, m) = (self.n, self.m);
            Self {
                ji: (0..m * n).map(|k| self.ji[(k % m) * n + k / m]).collect(),
                pat_i: (
                    (0..m * n).map(|k| k % m).collect(),
                    (0..m * n).map(|k| k / m).collect(),
                ),
                ..self.clone()
            }
        }

        /// The upper triangle of `P` as CSC values over the full pattern.
        fn csc(&self) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
            let n = self.n;
            let (mut cp, mut ri, mut v) = (vec![0], Vec::new(), Vec::new());
            for c in 0..n {
                for r in 0..=c {
                    ri.push(r);
                    v.push(self.p[c * n + r]);
                }
                cp.push(ri.len());
            }
            (cp, ri, v)
        }

        pub fn inputs<'a>(&'a self, h: HessianRef<'a>) -> QpData<'a> {
            QpData {
                x: &self.x,
                lb: &self.lb,
                ub: &self.ub,
                g: &self.g,
                c_eq: &self.ce,
                c_ineq: &self.ci,
                jac_eq: &self.je,
                jac_ineq: &self.ji,
                hessian: h,
            }
        }

        /// The solution by Clarabel (all rows, tight tolerance).
        pub fn clarabel(&self) -> Option<QpWorkspace> {
            self.clarabel_status().ok()
        }

        /// Clarabel's workspace with the solution, or its status.
        pub fn clarabel_status(&self) -> Result<QpWorkspace, QpStatus> {
            let mut q = QpWorkspace::new(
                self.n,
                1,
                self.m,
                (&self.pat_e.0, &self.pat_e.1),
                (&self.pat_i.0, &self.pat_i.1),
                None,
            );
            let all: Vec<usize> = (0..self.m).collect();
            let inp = QpInputs {
                data: self.inputs(HessianRef::Dense(&self.p)),
                working_set: &all,
                elastic: None,
                tol: 1e-10,
                time_limit: 10.0,
            };
            match q.solve(&inp) {
                QpStatus::Solved => Ok(q),
                status => Err(status),
            }
        }

        pub fn solver(&self, csc: Option<(&[usize], &[usize])>) -> ActiveSetQp {
            ActiveSetQp::new(
                self.n,
                1,
                self.m,
                (&self.pat_e.0, &self.pat_e.1),
                (&self.pat_i.0, &self.pat_i.1),
                csc,
            )
        }
    }

    /// `min ½|d - (2, 2, 2)|²` subject to `d₁ + d₂ = 1` written three times
    /// (once doubled, once negated: rank one, as a vehicle's end position on
    /// a fixed line of sight) and `d₃ ≤ 1`: the solution `(½, ½, 1)`, by hand,
    /// with multipliers that make the Lagrangian stationary. With the doubled
    /// row asking for 2.5 the equalities disagree and there is no solution.
    #[test]
    fn drops_dependent_equalities_that_agree() {
        let n = 3;
        let pat = |m: usize| -> (Vec<usize>, Vec<usize>) {
            (
                (0..m * n).map(|k| k / n).collect(),
                (0..m * n).map(|k| k % n).collect(),
            )
        };
        let (pe, pi) = (pat(3), pat(1));
        let p = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let g = [-2.0; 3];
        let je = [1.0, 1.0, 0.0, 2.0, 2.0, 0.0, -1.0, -1.0, 0.0];
        let ji = [0.0, 0.0, 1.0];
        let (x, lb, ub) = ([0.0; 3], [f64::NEG_INFINITY; 3], [f64::INFINITY; 3]);
        let solve = |ce: &[f64]| {
            let inp = QpData {
                x: &x,
                lb: &lb,
                ub: &ub,
                g: &g,
                c_eq: ce,
                c_ineq: &[-1.0],
                jac_eq: &je,
                jac_ineq: &ji,
                hessian: HessianRef::Dense(&p),
            };
            let mut a = ActiveSetQp::new(n, 3, 1, (&pe.0, &pe.1), (&pi.0, &pi.1), None);
            let ok = a.solve(&inp, &[]);
            (ok, a)
        };
        let (ok, a) = solve(&[-1.0, -2.0, 1.0]);
        assert!(ok, "{:?}", a.outcome);
        for (dj, want) in a.d.iter().zip([0.5, 0.5, 1.0]) {
            assert!((dj - want).abs() < 1e-12, "{:?}", a.d);
        }
        // P d + g + J_Eᵀλ + J_Iᵀμ = 0
        for j in 0..n {
            let r = a.d[j]
                + g[j]
                + (0..3).map(|i| je[i * n + j] * a.lambda[i]).sum::<f64>()
                + ji[j] * a.mu[0];
            assert!(r.abs() < 1e-12, "stationarity [{j}]: {r}");
        }
        assert!((a.mu[0] - 1.0).abs() < 1e-12);
        let (ok, a) = solve(&[-1.0, -2.5, 1.0]);
        assert!(!ok, "inconsistent equalities solved: {:?}", a.d);
    }

    /// The active set of Clarabel's solution in the SQP encoding, without the
    /// duplicate row 1 (its multiplier is split with row 0's).
    fn active_set_of(q: &QpWorkspace, m: usize) -> Vec<usize> {
        let ymax =
            q.mu.iter()
                .chain(&q.z_lower)
                .chain(&q.z_upper)
                .fold(1.0f64, |a, b| a.max(*b));
        let thr = 1e-6 * ymax;
        let mut act: Vec<usize> = (0..m).filter(|&i| i != 1 && q.mu[i] > thr).collect();
        if q.mu[1] > thr && !act.contains(&0) {
            act.push(0);
        }
        for j in 0..q.d.len() {
            if q.z_lower[j] > thr {
                act.push(m + 2 * j);
            } else if q.z_upper[j] > thr {
                act.push(m + 2 * j + 1);
            }
        }
        act.sort_unstable();
        act
    }

    pub(in crate::nlp) fn assert_matches(a: &ActiveSetQp, q: &QpWorkspace, tag: &str) {
        for j in 0..a.d.len() {
            assert!(
                (a.d[j] - q.d[j]).abs() <= 1e-6,
                "{tag}: d[{j}] {} vs {}",
                a.d[j],
                q.d[j]
            );
            assert!(
                (a.z_lower[j] - q.z_lower[j]).abs() <= 1e-5,
                "{tag}: z_lower[{j}]"
            );
            assert!(
                (a.z_upper[j] - q.z_upper[j]).abs() <= 1e-5,
                "{tag}: z_upper[{j}]"
            );
        }
        assert!((a.lambda[0] - q.lambda[0]).abs() <= 1e-5, "{tag}: lambda");
        // rows 0 and 1 are one constraint: only their sum is determined
        assert!(
            (a.mu[0] + a.mu[1] - q.mu[0] - q.mu[1]).abs() <= 1e-5,
            "{tag}: mu[0] + mu[1]"
        );
        for i in 2..a.mu.len() {
            assert!(
                (a.mu[i] - q.mu[i]).abs() <= 1e-5,
                "{tag}: mu[{i}] {} vs {}",
                a.mu[i],
                q.mu[i]
            );
        }
    }

    /// Beyond [`DENSE_MAX`] variables a dense Hessian (BFGS's, or the
    /// convexifier's whole triangle) keeps the dense methods, which reach
    /// Clarabel's solution from the empty set; a sparse pattern leaves the
    /// QP to Clarabel.
    #[test]
    fn dense_hessians_beyond_dense_max_agree_with_clarabel() {
        let (n, m) = (DENSE_MAX + 30, 12);
        let mut state = 11u64;
        let v: Vec<f64> = (0..20_011)
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect();
        let qp = RandomQp::new(n, m, &v);
        let reference = qp.clarabel().expect("a feasible draw");
        let mut bfgs = qp.solver(None);
        assert!(bfgs.is_dense());
        assert!(bfgs.solve(&qp.inputs(HessianRef::Dense(&qp.p)), &[]));
        assert_matches(&bfgs, &reference, "dense Hessian");
        let (cp, ri, vals) = qp.csc();
        let mut triangle = qp.solver(Some((&cp, &ri)));
        assert!(triangle.is_dense());
        assert!(triangle.solve(&qp.inputs(HessianRef::Csc(&vals)), &[]));
        assert_matches(&triangle, &reference, "whole triangle");
        let diagonal: (Vec<usize>, Vec<usize>) = ((0..=n).collect(), (0..n).collect());
        let mut sparse = qp.solver(Some((&diagonal.0, &diagonal.1)));
        assert!(!sparse.is_dense());
        let diag_vals: Vec<f64> = (0..n).map(|j| qp.p[j * n + j]).collect();
        assert!(!sparse.solve(&qp.inputs(HessianRef::Csc(&diag_vals)), &[]));
        assert_eq!(sparse.outcome, QpOutcome::NotSolved);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig {
            cases: 200,
            rng_seed: proptest::test_runner::RngSeed::Fixed(5),
            ..Default::default()
        })]

        /// From Clarabel's own active set one equality-constrained QP gives
        /// Clarabel's solution and multipliers, with the dense and with the
        /// sparse Hessian; from the empty set, and from a working set with
        /// the duplicated row twice (dependent rows), the iterations with
        /// the dual method after them reach the same solution.
        #[test]
        fn matches_clarabel_on_random_convex_qps(v in proptest::collection::vec(-1.0..1.0f64, 97)) {
            let qp = RandomQp::new(6, 9, &v);
            // independent rows in every working set but the duplicate's
            proptest::prop_assume!(qp.je.iter().map(|a| a * a).sum::<f64>() > 0.25);
            let Some(reference) = qp.clarabel() else {
                return Ok(()); // infeasible draw
            };
            let act = active_set_of(&reference, qp.m);
            let (cp, ri, vals) = qp.csc();
            let mut dense = qp.solver(None);
            let mut sparse = qp.solver(Some((&cp, &ri)));
            if act.len() < qp.n {
                proptest::prop_assert!(dense.solve(&qp.inputs(HessianRef::Dense(&qp.p)), &act));
                proptest::prop_assert_eq!(dense.solves, 1);
                assert_matches(&dense, &reference, "dense, Clarabel's active set");
                proptest::prop_assert!(sparse.solve(&qp.inputs(HessianRef::Csc(&vals)), &act));
                assert_matches(&sparse, &reference, "sparse, Clarabel's active set");
            }
            // (the dual method takes over where the iterations give up)
            proptest::prop_assert!(dense.solve(&qp.inputs(HessianRef::Dense(&qp.p)), &[]));
            assert_matches(&dense, &reference, "from the empty set");
            // triplets in any order: the same answer (the same sums, in the same order)
            let shuffled = qp.column_major();
            let mut by_columns = shuffled.solver(None);
            proptest::prop_assert!(by_columns.solve(&shuffled.inputs(HessianRef::Dense(&qp.p)), &[]));
            proptest::prop_assert_eq!(&by_columns.d, &dense.d);
            proptest::prop_assert_eq!(&by_columns.mu, &dense.mu);
            // rows 0 and 1 are the same: one of them leaves the working set
            proptest::prop_assert!(dense.solve(&qp.inputs(HessianRef::Dense(&qp.p)), &[0, 1]));
            assert_matches(&dense, &reference, "from the duplicated row");
            // a workspace that has factored other data answers as a fresh one:
            // new constants (a second-order correction), then a new Hessian
            let mut other = RandomQp { ci: qp.ci.iter().map(|c| c - 0.05).collect(), ..qp.clone() };
            for round in 0..2 {
                let mut fresh = other.solver(None);
                let a = dense.solve(&other.inputs(HessianRef::Dense(&other.p)), &act);
                let b = fresh.solve(&other.inputs(HessianRef::Dense(&other.p)), &act);
                proptest::prop_assert_eq!(a, b, "round {}", round);
                proptest::prop_assert_eq!(&dense.d, &fresh.d, "round {}", round);
                proptest::prop_assert_eq!(&dense.mu, &fresh.mu, "round {}", round);
                for v in other.p.iter_mut() {
                    *v *= 1.5;
                }
            }
        }
    }

    /// `len` numbers in `[-1, 1)` from a xorshift generator.
    pub(in crate::nlp) fn random_numbers(state: &mut u64, len: usize) -> Vec<f64> {
        (0..len)
            .map(|_| {
                *state ^= *state << 13;
                *state ^= *state >> 7;
                *state ^= *state << 17;
                (*state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
            .collect()
    }

    /// `J_I v` over every row agrees with the row dots: dense enough for the
    /// dense product (with the triplets in row order and by columns), and
    /// sparse (one nonzero in five).
    #[test]
    fn products_with_every_row_match_the_row_dots() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let v = random_numbers(&mut state, 97);
        let x = random_numbers(&mut state, 6);
        let qp = RandomQp::new(6, 9, &v);
        let mut sparse = qp.clone();
        let keep: Vec<usize> = (0..qp.ji.len()).filter(|k| k % 5 == 0).collect();
        sparse.ji = keep.iter().map(|&k| qp.ji[k]).collect();
        sparse.pat_i = (
            keep.iter().map(|&k| qp.pat_i.0[k]).collect(),
            keep.iter().map(|&k| qp.pat_i.1[k]).collect(),
        );
        for (q, dense) in [
            (qp.clone(), true),
            (qp.column_major(), true),
            (sparse, false),
        ] {
            let inp = q.inputs(HessianRef::Dense(&q.p));
            let mut jac = Jacobians::new(
                q.n,
                (&q.pat_e.0, &q.pat_e.1),
                (&q.pat_i.0, &q.pat_i.1),
                1,
                q.m,
            );
            assert_eq!(jac.ineq_is_dense(), dense);
            jac.load(&inp);
            let mut out = vec![f64::NAN; q.m];
            jac.ineq_times(&inp, &x, &mut out);
            for (i, o) in out.iter().enumerate() {
                let want = jac.dot(&inp, Row::Ineq(i), &x);
                assert!((o - want).abs() <= 1e-14, "row {i}: {o} vs {want}");
            }
        }
    }

    /// The primal–dual iterations alone (no dual method) from `start`.
    fn iterations_alone(a: &mut ActiveSetQp, inp: &QpData<'_>, start: &[usize]) -> bool {
        a.solves = 0;
        a.jac.load(inp);
        a.prepare(inp)
            .is_some_and(|tol| a.iterate(inp, start, tol, usize::MAX) == Iterated::Solved)
    }

    /// `min ½|d - (2, 2, 0)|²` subject to `d₃ = 0`, `d₁ + d₂ ≤ 1`, the
    /// nearly parallel `d₁ + (1 + δ) d₂ ≤ 1 + δ` (`δ = 2.5e-6`) and `d₁ ≥ -5`,
    /// from the working set `{d₁ ≥ -5}`: its solution is `(0.5, 0.5, 0)` with
    /// the first line active alone (multiplier 1.5). Both lines are violated
    /// at the unconstrained minimizer; together they meet at `(0, 1, 0)` with
    /// multipliers of `±1/δ`, beyond the iterations' bound. Growing the
    /// working set one constraint at a time reaches the solution without
    /// the dual method.
    #[test]
    fn nearly_dependent_violations_join_one_at_a_time() {
        let delta = 2.5e-6;
        let qp = RandomQp {
            n: 3,
            m: 3,
            p: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            g: vec![-2.0, -2.0, 0.0],
            x: vec![0.0; 3],
            lb: vec![f64::NEG_INFINITY; 3],
            ub: vec![f64::INFINITY; 3],
            ce: vec![0.0],
            ci: vec![-1.0, -1.0 - delta, -5.0],
            je: vec![0.0, 0.0, 1.0],
            ji: vec![1.0, 1.0, 0.0, 1.0, 1.0 + delta, 0.0, -1.0, 0.0, 0.0],
            pat_e: (vec![0; 3], vec![0, 1, 2]),
            pat_i: (
                (0..9).map(|k| k / 3).collect(),
                (0..9).map(|k| k % 3).collect(),
            ),
        };
        let inp = qp.inputs(HessianRef::Dense(&qp.p));
        let mut a = qp.solver(None);
        assert!(
            !iterations_alone(&mut a, &inp, &[2]),
            "all violations at once stop at the nearly dependent pair"
        );
        assert!(a.solve(&inp, &[2]));
        assert_eq!(a.dual_solves, 0, "solved without the dual method");
        for (j, want) in [0.5, 0.5, 0.0].into_iter().enumerate() {
            assert!((a.d[j] - want).abs() <= 1e-12, "d[{j}] = {}", a.d[j]);
        }
        assert!((a.mu[0] - 1.5).abs() <= 1e-12, "mu[0] = {}", a.mu[0]);
        assert_eq!((a.mu[1], a.mu[2]), (0.0, 0.0));
        assert!(a.lambda[0].abs() <= 1e-12);
    }

    /// The iterations alone find the active set from the empty one, and
    /// from a dependent working set, on most random QPs (9 inequalities, 3
    /// bounded variables of 6): they are meant to find it from nearby sets,
    /// and leave the others to the dual method.
    #[test]
    fn reaches_the_solution_from_the_empty_set() {
        let (mut solved, mut feasible, mut solves, mut duplicate) = (0, 0, 0, 0);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..200 {
            let v = random_numbers(&mut state, 97);
            let qp = RandomQp::new(6, 9, &v);
            let Some(reference) = qp.clarabel() else {
                continue;
            };
            feasible += 1;
            let mut a = qp.solver(None);
            let inp = qp.inputs(HessianRef::Dense(&qp.p));
            if iterations_alone(&mut a, &inp, &[]) {
                assert_matches(&a, &reference, "from the empty set");
                solved += 1;
                solves += a.solves;
            }
            if iterations_alone(&mut a, &inp, &[0, 1]) {
                assert_matches(&a, &reference, "from the duplicated row");
                duplicate += 1;
            }
        }
        eprintln!(
            "of {feasible} QPs: {solved} from the empty set ({solves} solves), {duplicate} from the duplicated row"
        );
        assert!(feasible >= 100, "{feasible} feasible draws");
        assert!(solved * 2 >= feasible, "{solved} of {feasible} reached");
        assert!(
            duplicate * 2 >= feasible,
            "{duplicate} of {feasible} reached"
        );
    }
}

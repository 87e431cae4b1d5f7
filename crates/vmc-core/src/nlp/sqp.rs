//! The SQP algorithm (line search on the ℓ1 exact-penalty merit function).
//!
//! See the [module documentation](super) for the algorithm and its choices.

use std::io::Write;
use std::time::Instant;

use super::active_set::{ActiveSetQp, QpOutcome};
use super::hessian::{Bfgs, Convexifier, dense_pattern};
use super::kernels::{
    RowRuns, all_finite, clip, inf_norm, jac_mul, jac_tmul_add, scale_rows, scale_vec, sum4,
    violation_inf, violation_l1,
};
use super::observer::{IterationObserver, IterationRecord, Subproblem};
use super::problem::{Dims, EvalError, NlpProblem, Pattern};
use super::qp::{HessianRef, QpData, QpInputs, QpStatus, QpWorkspace};
use super::result::{EvalCounts, KktResiduals, SqpResult, Status, Timings};
use super::settings::{HessianMode, SqpSettings};
use super::sparse_kkt::{self, SparseQp, SparseQpData};

/// The QP's data at the iterate with the constraint constants `ce`, `ci`
/// (a macro, not a function, so that it borrows only the fields it names
/// while the QP workspace is borrowed mutably).
macro_rules! qp_data {
    ($ws:expr, $ce:expr, $ci:expr) => {{
        let (hessian, g) = qp_objective(
            $ws.exact_now,
            &$ws.convex,
            &$ws.bfgs,
            &$ws.bfgs_packed,
            &$ws.g_aug,
            &$ws.g,
        );
        QpData {
            x: &$ws.x,
            lb: &$ws.lbq,
            ub: &$ws.ubq,
            g,
            c_eq: $ce,
            c_ineq: $ci,
            jac_eq: &$ws.je,
            jac_ineq: &$ws.ji,
            hessian,
        }
    }};
}

/// Multipliers and point of a previous solve, for [`SqpSolver::solve_warm`].
#[derive(Debug, Clone, Copy)]
pub struct WarmStart<'a> {
    /// Starting point.
    pub x: &'a [f64],
    /// Equality multipliers (unscaled, [`SqpResult`] convention).
    pub lambda_eq: &'a [f64],
    /// Inequality multipliers `>= 0`.
    pub mu_ineq: &'a [f64],
}

impl<'a> From<&'a SqpResult> for WarmStart<'a> {
    fn from(r: &'a SqpResult) -> Self {
        Self {
            x: &r.x,
            lambda_eq: &r.lambda_eq,
            mu_ineq: &r.mu_ineq,
        }
    }
}

/// A reusable SQP solver that owns its workspace.
///
/// Solving problems of the same structure (dimensions and sparsity patterns)
/// again reuses all buffers, the QP structure and, with
/// [`SqpSettings::warm_start_hessian`], the BFGS matrix of the previous solve.
pub struct SqpSolver {
    settings: SqpSettings,
    sink: Option<Box<dyn Write + Send>>,
    observer: Option<Box<dyn IterationObserver>>,
    ws: Option<Workspace>,
}

impl std::fmt::Debug for SqpSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SqpSolver")
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

struct Workspace {
    dims: Dims,
    pat_eq: Pattern,
    pat_ineq: Pattern,
    runs_eq: RowRuns,
    runs_ineq: RowRuns,
    pat_h: Option<Pattern>,
    mode: HessianMode,
    lb: Vec<f64>,
    ub: Vec<f64>,
    /// The QP's bounds on `x + d`: `lb`, `ub` tightened by the step bound.
    lbq: Vec<f64>,
    ubq: Vec<f64>,
    x: Vec<f64>,
    xt: Vec<f64>,
    d: Vec<f64>,
    g: Vec<f64>,
    gt: Vec<f64>,
    ce: Vec<f64>,
    ci: Vec<f64>,
    cet: Vec<f64>,
    cit: Vec<f64>,
    je: Vec<f64>,
    ji: Vec<f64>,
    jet: Vec<f64>,
    jit: Vec<f64>,
    se: Vec<f64>,
    si: Vec<f64>,
    sf: f64,
    lam: Vec<f64>,
    mu: Vec<f64>,
    zl: Vec<f64>,
    zu: Vec<f64>,
    jd_e: Vec<f64>,
    jd_i: Vec<f64>,
    soc_e: Vec<f64>,
    soc_i: Vec<f64>,
    /// `J d` of the direction a second-order correction starts from.
    jds_e: Vec<f64>,
    jds_i: Vec<f64>,
    d_soc: Vec<f64>,
    gl_old: Vec<f64>,
    gl_new: Vec<f64>,
    /// `∇f + J_Eᵀλ + J_Iᵀμ` at `x` as [`Workspace::kkt`] computed it (the
    /// BFGS update's gradient at the old point, and at the new one the next
    /// KKT test's).
    gl_plain: Vec<f64>,
    svec: Vec<f64>,
    row_norm1: Vec<f64>,
    working: Vec<usize>,
    all_ineq: Vec<usize>,
    bfgs: Bfgs,
    /// Hybrid mode: the BFGS matrix in the convexifier's (dense) pattern,
    /// for the QPs whose structure that pattern fixed.
    bfgs_packed: Vec<f64>,
    hvals: Vec<f64>,
    convex: Option<Convexifier>,
    /// Whether this iteration's QP has the exact Hessian.
    exact_now: bool,
    active: Vec<bool>,
    /// Bounds in the augmented-Lagrangian term: `-1` lower, `+1` upper, `0` none.
    bound_side: Vec<i8>,
    g_aug: Vec<f64>,
    qp: QpWorkspace,
    /// The QP from the predicted active set, dense (see `active_set::DENSE_MAX`).
    asqp: ActiveSetQp,
    /// The same, where the dense methods do not apply: the equality-constrained QP of
    /// the predicted active set on Clarabel.
    eqp: QpWorkspace,
    /// Large problems with a sparse exact Hessian: the exact-Hessian QP from
    /// the last QP's active set by active-set iterations on the sparse,
    /// inertia-corrected KKT system (module `sparse_kkt`), tried before the
    /// convexification and the dense methods.
    sparse: Option<SparseQp>,
    /// Its bounds (the active ones finite) and inequalities.
    eqp_lb: Vec<f64>,
    eqp_ub: Vec<f64>,
    eqp_set: Vec<usize>,
    /// Active set of the last QP: inequality `i` as `i`, the lower / upper
    /// bound of `j` as `m_ineq + 2 j` / `m_ineq + 2 j + 1`.
    act: Vec<usize>,
    f_scaled: f64,
    iterations_done: usize,
}

/// Counters and timers of one solve.
#[derive(Default)]
struct Stats {
    evals: EvalCounts,
    t_eval: f64,
    t_qp: f64,
    qp_solves: usize,
    qp_iters: usize,
    predicted: usize,
    eqp_solves: usize,
    dual_solves: usize,
    exact_iterations: usize,
}

impl Stats {
    /// Runs one user callback, adding its time to `t_eval` and one to its counter.
    fn timed<R>(
        &mut self,
        counter: fn(&mut EvalCounts) -> &mut usize,
        call: impl FnOnce() -> Result<R, EvalError>,
    ) -> Result<R, String> {
        let t = Instant::now();
        let r = call();
        self.t_eval += t.elapsed().as_secs_f64();
        *counter(&mut self.evals) += 1;
        r.map_err(abort_msg)
    }
    fn f(&mut self, p: &mut dyn NlpProblem, x: &[f64]) -> Result<f64, String> {
        self.timed(|e| &mut e.objective, || p.objective(x))
    }
    fn g(&mut self, p: &mut dyn NlpProblem, x: &[f64], g: &mut [f64]) -> Result<(), String> {
        self.timed(|e| &mut e.gradient, || p.gradient(x, g))
    }
    fn c(
        &mut self,
        p: &mut dyn NlpProblem,
        x: &[f64],
        ce: &mut [f64],
        ci: &mut [f64],
    ) -> Result<(), String> {
        self.timed(|e| &mut e.constraints, || p.constraints(x, ce, ci))
    }
    fn j(
        &mut self,
        p: &mut dyn NlpProblem,
        x: &[f64],
        je: &mut [f64],
        ji: &mut [f64],
    ) -> Result<(), String> {
        self.timed(|e| &mut e.jacobian, || p.jacobian_values(x, je, ji))
    }
}

fn abort_msg(e: EvalError) -> String {
    e.to_string()
}

impl Workspace {
    /// The linearized constraint changes `J_E d` and `J_I d` into `jd_e`,
    /// `jd_i`, for the accepted direction `d` or (`from_qp`) the QP's step.
    fn jacobian_times_step(&mut self, from_qp: bool) {
        let d = if from_qp { &self.qp.d } else { &self.d };
        jac_mul(
            &self.runs_eq,
            self.pat_eq.cols(),
            &self.je,
            d,
            &mut self.jd_e,
        );
        jac_mul(
            &self.runs_ineq,
            self.pat_ineq.cols(),
            &self.ji,
            d,
            &mut self.jd_i,
        );
    }

    fn new(
        dims: Dims,
        pat_eq: Pattern,
        pat_ineq: Pattern,
        pat_h: Option<Pattern>,
        mode: HessianMode,
        sparse_kkt: bool,
    ) -> Self {
        let Dims { n, m_eq, m_ineq } = dims;
        let (ne, ni) = (pat_eq.len(), pat_ineq.len());
        let sparse = match &pat_h {
            Some(h) if sparse_kkt => Some(SparseQp::new(
                n,
                (h.rows(), h.cols()),
                (pat_eq.rows(), pat_eq.cols(), m_eq),
                (pat_ineq.rows(), pat_ineq.cols(), m_ineq),
            )),
            _ => None,
        };
        let convex = match (mode, &pat_h) {
            (HessianMode::Exact | HessianMode::Hybrid, Some(h)) => Some(Convexifier::new(
                n,
                (h.rows(), h.cols()),
                (pat_eq.rows(), pat_eq.cols(), m_eq),
                (pat_ineq.rows(), pat_ineq.cols(), m_ineq),
            )),
            _ => None,
        };
        let je = (pat_eq.rows(), pat_eq.cols());
        let ji = (pat_ineq.rows(), pat_ineq.cols());
        let h_csc = convex
            .as_ref()
            .map(|c| (c.col_ptr.as_slice(), c.row_idx.as_slice()));
        let qp = QpWorkspace::new(n, m_eq, m_ineq, je, ji, h_csc);
        let asqp = ActiveSetQp::new(n, m_eq, m_ineq, je, ji, h_csc);
        let mut eqp = QpWorkspace::new(n, m_eq, m_ineq, je, ji, h_csc);
        eqp.equality_only = true;
        let nh = pat_h.as_ref().map_or(0, |p| p.len());
        Self {
            dims,
            mode,
            lb: vec![0.0; n],
            ub: vec![0.0; n],
            lbq: vec![0.0; n],
            ubq: vec![0.0; n],
            x: vec![0.0; n],
            xt: vec![0.0; n],
            d: vec![0.0; n],
            g: vec![0.0; n],
            gt: vec![0.0; n],
            ce: vec![0.0; m_eq],
            ci: vec![0.0; m_ineq],
            cet: vec![0.0; m_eq],
            cit: vec![0.0; m_ineq],
            je: vec![0.0; ne],
            ji: vec![0.0; ni],
            jet: vec![0.0; ne],
            jit: vec![0.0; ni],
            se: vec![1.0; m_eq],
            si: vec![1.0; m_ineq],
            sf: 1.0,
            lam: vec![0.0; m_eq],
            mu: vec![0.0; m_ineq],
            zl: vec![0.0; n],
            zu: vec![0.0; n],
            jd_e: vec![0.0; m_eq],
            jd_i: vec![0.0; m_ineq],
            soc_e: vec![0.0; m_eq],
            soc_i: vec![0.0; m_ineq],
            jds_e: vec![0.0; m_eq],
            jds_i: vec![0.0; m_ineq],
            d_soc: vec![0.0; n],
            gl_old: vec![0.0; n],
            gl_new: vec![0.0; n],
            gl_plain: vec![0.0; n],
            svec: vec![0.0; n],
            row_norm1: vec![0.0; m_ineq],
            working: Vec::with_capacity(m_ineq),
            all_ineq: (0..m_ineq).collect(),
            bfgs: Bfgs::new(if mode == HessianMode::Exact { 0 } else { n }),
            bfgs_packed: vec![
                0.0;
                if mode == HessianMode::Hybrid {
                    n * (n + 1) / 2
                } else {
                    0
                }
            ],
            hvals: vec![0.0; nh],
            convex,
            exact_now: mode == HessianMode::Exact,
            active: vec![false; m_ineq],
            bound_side: vec![0; n],
            g_aug: vec![0.0; n],
            qp,
            asqp,
            eqp,
            sparse,
            eqp_lb: vec![0.0; n],
            eqp_ub: vec![0.0; n],
            eqp_set: Vec::with_capacity(m_ineq),
            act: Vec::with_capacity(m_ineq + 2 * n),
            f_scaled: f64::NAN,
            iterations_done: 0,
            runs_eq: RowRuns::new(pat_eq.rows()),
            runs_ineq: RowRuns::new(pat_ineq.rows()),
            pat_eq,
            pat_ineq,
            pat_h,
        }
    }

    fn matches(
        &self,
        dims: Dims,
        pe: &Pattern,
        pi: &Pattern,
        ph: &Option<Pattern>,
        mode: HessianMode,
    ) -> bool {
        self.dims == dims
            && self.mode == mode
            && &self.pat_eq == pe
            && &self.pat_ineq == pi
            && (mode == HessianMode::Bfgs || &self.pat_h == ph)
    }

    /// `gl = g + J_Eᵀ lam + J_Iᵀ mu` with the given Jacobian values.
    /// The QP's bounds without the step bound.
    fn drop_step_bound(&mut self) {
        self.lbq.copy_from_slice(&self.lb);
        self.ubq.copy_from_slice(&self.ub);
    }

    fn grad_lagrangian(&self, g: &[f64], je: &[f64], ji: &[f64], out: &mut [f64]) {
        out.copy_from_slice(g);
        jac_tmul_add(&self.runs_eq, self.pat_eq.cols(), je, &self.lam, out);
        jac_tmul_add(&self.runs_ineq, self.pat_ineq.cols(), ji, &self.mu, out);
    }

    /// Scaled KKT residuals at (x, g, c, J) with the current multipliers.
    fn kkt(&mut self, scaling_max: f64) -> KktResiduals {
        let mut plain = std::mem::take(&mut self.gl_plain);
        self.grad_lagrangian(&self.g, &self.je, &self.ji, &mut plain);
        self.gl_plain = plain;
        self.kkt_from_plain(scaling_max)
    }

    /// [`Workspace::kkt`] with `gl_plain` already at `x` and the multipliers.
    fn kkt_from_plain(&mut self, scaling_max: f64) -> KktResiduals {
        let Dims { n, m_eq, m_ineq } = self.dims;
        let mut gl = std::mem::take(&mut self.gl_new);
        for j in 0..n {
            gl[j] = self.gl_plain[j] + (self.zu[j] - self.zl[j]);
        }
        let ysum: f64 = self.lam.iter().map(|v| v.abs()).sum::<f64>()
            + self.mu.iter().sum::<f64>()
            + self.zl.iter().sum::<f64>()
            + self.zu.iter().sum::<f64>();
        let s_d = (ysum / ((n + m_eq + m_ineq) as f64)).max(scaling_max) / scaling_max;
        let stationarity = inf_norm(&gl) / s_d;
        self.gl_new = gl;
        let feasibility = violation_inf(&self.ce, &self.ci);
        let mut compl = 0.0f64;
        for i in 0..m_ineq {
            compl = compl.max((self.mu[i] * self.ci[i]).abs());
        }
        for j in 0..n {
            if self.lb[j].is_finite() {
                compl = compl.max(self.zl[j] * (self.x[j] - self.lb[j]));
            }
            if self.ub[j].is_finite() {
                compl = compl.max(self.zu[j] * (self.ub[j] - self.x[j]));
            }
        }
        let mut fu = 0.0f64;
        for i in 0..m_eq {
            fu = fu.max((self.ce[i] / self.se[i]).abs());
        }
        for i in 0..m_ineq {
            fu = fu.max((self.ci[i] / self.si[i]).max(0.0));
        }
        KktResiduals {
            stationarity,
            feasibility,
            complementarity: compl,
            feasibility_unscaled: fu,
        }
    }
}

/// The SQP's steps on the workspace (see [`SqpSolver::iteration`]).
impl Workspace {
    /// Unit scaling, zero multipliers and the QP solvers' settings before a
    /// solve.
    fn reset_for_solve(&mut self, st: &SqpSettings) {
        self.sf = 1.0;
        self.se.fill(1.0);
        self.si.fill(1.0);
        self.lam.fill(0.0);
        self.mu.fill(0.0);
        self.zl.fill(0.0);
        self.zu.fill(0.0);
        self.qp.reuse = st.qp_reuse;
        self.qp.equilibrate = st.qp_equilibrate;
        self.qp.max_iter = st.qp_max_iter;
        self.eqp.reuse = st.qp_reuse;
        self.eqp.equilibrate = st.qp_equilibrate;
        self.eqp.max_iter = st.qp_max_iter;
        self.act.clear();
    }

    /// The problem's bounds, or the message naming an invalid interval.
    fn load_bounds(&mut self, problem: &mut dyn NlpProblem) -> Result<(), String> {
        self.lb.fill(f64::NEG_INFINITY);
        self.ub.fill(f64::INFINITY);
        problem.bounds(&mut self.lb, &mut self.ub);
        for j in 0..self.dims.n {
            let (l, u) = (self.lb[j], self.ub[j]);
            if l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
                return Err(format!(
                    "bounds: lb[{j}] = {l}, ub[{j}] = {u} is not a valid interval"
                ));
            }
        }
        Ok(())
    }

    /// Scaling as in IPOPT (module docs) from the derivatives at `x0`:
    /// the factors `sf`, `se`, `si`, and the gradient, constraints and
    /// Jacobians scaled by them.
    fn scale(&mut self, st: &SqpSettings) {
        self.se.fill(0.0);
        for k in 0..self.je.len() {
            let r = self.pat_eq.rows()[k];
            self.se[r] = self.se[r].max(self.je[k].abs());
        }
        self.si.fill(0.0);
        for k in 0..self.ji.len() {
            let r = self.pat_ineq.rows()[k];
            self.si[r] = self.si[r].max(self.ji[k].abs());
        }
        let gf = inf_norm(&self.g);
        let (threshold, target) = (st.scaling_max_gradient, st.scaling_target_gradient);
        let factor = |norm: f64| scale_factor(norm, threshold, target, st.scaling_min_factor);
        // the objective by IPOPT's rule: a smaller target would make its
        // stationarity test meaningless where its gradient at x0 is large
        // (a log barrier started at its bound: 1e6)
        self.sf = scale_factor(gf, threshold, threshold, st.scaling_min_factor);
        for v in self.se.iter_mut() {
            *v = factor(*v);
        }
        for v in self.si.iter_mut() {
            *v = factor(*v);
        }
        for v in self.g.iter_mut() {
            *v *= self.sf;
        }
        scale_vec(&mut self.ce, &self.se);
        scale_vec(&mut self.ci, &self.si);
        scale_rows(&self.runs_eq, &mut self.je, &self.se);
        scale_rows(&self.runs_ineq, &mut self.ji, &self.si);
    }

    /// The scaled multipliers of a warm start (zero without one, or if any
    /// is not finite).
    fn warm_multipliers(&mut self, warm: Option<(&[f64], &[f64])>) {
        let Dims { m_eq, m_ineq, .. } = self.dims;
        self.zl.fill(0.0);
        self.zu.fill(0.0);
        match warm {
            Some((l, m)) => {
                for i in 0..m_eq {
                    self.lam[i] = l[i] * self.sf / self.se[i];
                }
                for i in 0..m_ineq {
                    self.mu[i] = (m[i] * self.sf / self.si[i]).max(0.0);
                }
                if !all_finite(&self.lam) || !all_finite(&self.mu) {
                    self.lam.fill(0.0);
                    self.mu.fill(0.0);
                }
            }
            None => {
                self.lam.fill(0.0);
                self.mu.fill(0.0);
            }
        }
    }

    /// Hybrid mode: this iteration's Hessian, and for BFGS its matrix in
    /// the convexifier's dense pattern (the upper triangle by columns).
    fn choose_hybrid_hessian(&mut self, exact: bool) {
        let n = self.dims.n;
        self.exact_now = exact;
        if !exact {
            let mut k = 0;
            for j in 0..n {
                self.bfgs_packed[k..=k + j].copy_from_slice(&self.bfgs.b[j * n..=j * n + j]);
                k += j + 1;
            }
        }
    }

    /// The exact Lagrangian Hessian's values at `x` with the current
    /// multipliers, and the constraints and bounds the augmented term covers.
    fn exact_hessian_values(
        &mut self,
        problem: &mut dyn NlpProblem,
        stats: &mut Stats,
    ) -> Step<()> {
        let Dims { n, m_eq, m_ineq } = self.dims;
        // the callback takes multipliers of the unscaled constraints: lambda_i s_i
        for i in 0..m_eq {
            self.jd_e[i] = self.lam[i] * self.se[i];
        }
        for i in 0..m_ineq {
            self.jd_i[i] = self.mu[i] * self.si[i];
        }
        let t = Instant::now();
        let r = problem.hessian_values(&self.x, self.sf, &self.jd_e, &self.jd_i, &mut self.hvals);
        stats.t_eval += t.elapsed().as_secs_f64();
        stats.evals.hessian += 1;
        r.map_err(|e| Stop::abort(abort_msg(e)))?;
        // The augmented term covers the constraints the last QP found
        // active. Interior-point multipliers of inactive constraints are
        // small but never zero, hence the relative threshold. Active
        // bounds belong to it as much as inequalities: with controls at
        // their bounds (bang-bang arcs) the Hessian reduced to the null
        // space of the other active gradients alone is indefinite, and no
        // `rho` would convexify it.
        let thr = active_threshold(self);
        for i in 0..m_ineq {
            self.active[i] = self.mu[i] > thr;
        }
        for j in 0..n {
            self.bound_side[j] = if self.zl[j] > thr {
                -1
            } else if self.zu[j] > thr {
                1
            } else {
                0
            };
        }
        Ok(())
    }

    /// Working-set prediction (module docs): the inequalities that a step
    /// of `working_set_factor` times the last one's length can reach, and
    /// those with a multiplier.
    fn predict_working_set(&mut self, st: &SqpSettings, d_prev: f64) {
        let m_ineq = self.dims.m_ineq;
        self.working.clear();
        if st.working_set && m_ineq > 0 {
            self.row_norm1.fill(0.0);
            for (r, range) in &self.runs_ineq.0 {
                self.row_norm1[*r] += self.ji[range.clone()].iter().map(|v| v.abs()).sum::<f64>();
            }
            let reach = st.working_set_factor * d_prev;
            let thr = active_threshold(self);
            for i in 0..m_ineq {
                let keep = self.mu[i] > thr
                    || !reach.is_finite()
                    || self.ci[i] + reach * self.row_norm1[i] + 1e-6 >= 0.0;
                if keep {
                    self.working.push(i);
                }
            }
        } else {
            self.working.extend(0..m_ineq);
        }
    }

    /// The QP's bounds: the variable bounds within the step bound.
    fn bound_qp_step(&mut self, bound: f64) {
        for j in 0..self.dims.n {
            let r = bound * self.x[j].abs().max(1.0);
            self.lbq[j] = self.lb[j].max(self.x[j] - r);
            self.ubq[j] = self.ub[j].min(self.x[j] + r);
        }
    }

    /// The linearized inequality changes `J_I d` of the QP's step into `jd_i`.
    fn qp_step_inequalities(&mut self) {
        jac_mul(
            &self.runs_ineq,
            self.pat_ineq.cols(),
            &self.ji,
            &self.qp.d,
            &mut self.jd_i,
        );
    }

    /// Adds to the working set every omitted inequality whose linearization
    /// the QP step violates, for the QPs that follow in the same iteration
    /// (module docs); tells whether there was one.
    fn add_violated_omitted(&mut self) -> bool {
        self.qp_step_inequalities();
        let before = self.working.len();
        let mut added = false;
        let mut j = 0;
        for i in 0..self.dims.m_ineq {
            let in_ws = j < before && self.working[j] == i;
            if in_ws {
                j += 1;
                continue;
            }
            if self.ci[i] + self.jd_i[i] > -1e-9 {
                self.working.push(i);
                added = true;
            }
        }
        added
    }

    /// Drops from the augmented term the inequalities and bounds that the
    /// QP step leaves inactive, or whose multiplier in the un-augmented QP
    /// (see `unaugment_multipliers`) is negative; tells whether one was.
    fn release_augmented(&mut self, qp_tol: f64, rho_aug: f64) -> bool {
        self.qp_step_inequalities();
        // an interior-point solution keeps active constraints within
        // about its tolerance of the boundary
        let slack = (100.0 * qp_tol).max(1e-8);
        let mut changed = false;
        for i in 0..self.dims.m_ineq {
            let r = self.ci[i] + self.jd_i[i];
            if self.active[i] && (r < -slack || self.qp.mu[i] + rho_aug * r < 0.0) {
                self.active[i] = false;
                changed = true;
            }
        }
        for j in 0..self.dims.n {
            let xd = self.x[j] + self.qp.d[j];
            let off = match self.bound_side[j] {
                -1 => {
                    xd - self.lb[j] > slack
                        || self.qp.z_lower[j] - rho_aug * (xd - self.lb[j]) < 0.0
                }
                1 => {
                    self.ub[j] - xd > slack
                        || self.qp.z_upper[j] + rho_aug * (xd - self.ub[j]) < 0.0
                }
                _ => false,
            };
            if off {
                self.bound_side[j] = 0;
                changed = true;
            }
        }
        changed
    }

    /// The QP's step and multipliers as the iteration's, without the
    /// augmented term's part and the step bound's multipliers.
    fn take_qp_step(&mut self, rho_aug: f64, path: Subproblem) {
        self.d.copy_from_slice(&self.qp.d);
        self.lam.copy_from_slice(&self.qp.lambda);
        self.mu.copy_from_slice(&self.qp.mu);
        self.zl.copy_from_slice(&self.qp.z_lower);
        self.zu.copy_from_slice(&self.qp.z_upper);
        if rho_aug > 0.0 && path != Subproblem::Elastic {
            unaugment_multipliers(self, rho_aug);
        }
        // the step bound's multipliers are not those of the problem's bounds
        for j in 0..self.dims.n {
            if self.lbq[j] > self.lb[j] {
                self.zl[j] = 0.0;
            }
            if self.ubq[j] < self.ub[j] {
                self.zu[j] = 0.0;
            }
        }
    }

    /// The merit function's model of the step `d` (leaves `J d` in `jd_e`,
    /// `jd_i`).
    fn step_model(&mut self, mode: HessianMode, shift: f64) -> StepModel {
        let Dims { m_eq, m_ineq, .. } = self.dims;
        self.jacobian_times_step(false);
        let theta = violation_l1(&self.ce, &self.ci);
        let mut theta_lin = 0.0;
        for i in 0..m_eq {
            theta_lin += (self.ce[i] + self.jd_e[i]).abs();
        }
        for i in 0..m_ineq {
            theta_lin += (self.ci[i] + self.jd_i[i]).max(0.0);
        }
        let gd: f64 = self.g.iter().zip(&self.d).map(|(a, b)| a * b).sum();
        let theta_floor = violation_noise(self);
        let dbd = quad_form(self, mode, shift);
        let ymax = inf_norm(&self.lam).max(inf_norm(&self.mu));
        StepModel {
            theta,
            theta_lin,
            gd,
            dbd,
            theta_floor,
            ymax,
        }
    }

    /// Infeasibility detection in elastic mode at an infeasible point:
    /// `LocallyInfeasible` when the step vanishes, or when `nu` reached
    /// `penalty_max` and the normalized elastic multipliers certify
    /// stationarity of the ℓ1 violation.
    fn test_infeasibility(
        &mut self,
        it: &State,
        kkt: &KktResiduals,
        model: &StepModel,
        path: Subproblem,
        dnorm: f64,
    ) -> Step<()> {
        let st = &it.st;
        let xnorm = inf_norm(&self.x);
        if path == Subproblem::Elastic && kkt.feasibility > st.tol_feasibility {
            // certificate: stationarity of the l1 violation with the elastic
            // multipliers normalized to ||y||_inf = 1 (those of violated
            // constraints sit at the penalty, the largest value)
            let mut r = std::mem::take(&mut self.gl_old);
            r.fill(0.0);
            jac_tmul_add(
                &self.runs_eq,
                self.pat_eq.cols(),
                &self.je,
                &self.lam,
                &mut r,
            );
            jac_tmul_add(
                &self.runs_ineq,
                self.pat_ineq.cols(),
                &self.ji,
                &self.mu,
                &mut r,
            );
            for j in 0..self.dims.n {
                r[j] += self.zu[j] - self.zl[j];
            }
            let ysc = model
                .ymax
                .max(inf_norm(&self.zl))
                .max(inf_norm(&self.zu))
                .max(1e-300);
            let infeas_cert = inf_norm(&r) / ysc;
            self.gl_old = r;
            let small_step = dnorm <= 1e-9 * (1.0 + xnorm);
            if small_step || (it.nu >= st.penalty_max && infeas_cert <= st.tol) {
                return Err(Stop {
                    status: Status::LocallyInfeasible,
                    message: format!(
                        "stationary point of the constraint violation (max {:.3e})",
                        kkt.feasibility
                    ),
                    infeasibility_stationarity: infeas_cert,
                });
            }
        }
        Ok(())
    }

    /// The trial point `x + alpha d` (or along the correction `d_soc`),
    /// clipped into the bounds, with its scaled objective, ℓ1 violation
    /// (infinite if a value is not finite) and whether all values are finite.
    fn trial(
        &mut self,
        problem: &mut dyn NlpProblem,
        stats: &mut Stats,
        alpha: f64,
        use_soc: bool,
    ) -> Step<(f64, f64, bool)> {
        let dir: &[f64] = if use_soc { &self.d_soc } else { &self.d };
        for j in 0..self.dims.n {
            self.xt[j] = self.x[j] + alpha * dir[j];
        }
        clip(&mut self.xt, &self.lb, &self.ub);
        let fv = stats.f(problem, &self.xt).map_err(Stop::abort)? * self.sf;
        stats
            .c(problem, &self.xt, &mut self.cet, &mut self.cit)
            .map_err(Stop::abort)?;
        scale_vec(&mut self.cet, &self.se);
        scale_vec(&mut self.cit, &self.si);
        let finite = fv.is_finite() && all_finite(&self.cet) && all_finite(&self.cit);
        let thetat = if finite {
            violation_l1(&self.cet, &self.cit)
        } else {
            f64::INFINITY
        };
        Ok((fv, thetat, finite))
    }

    /// Moves to the accepted trial point: scales its derivatives, updates
    /// BFGS and the Lagrangian's gradient, swaps the point's buffers in.
    /// Returns the step's length `||x_new - x||_inf` (the step is left in
    /// `svec`, the old point in `xt`).
    fn accept_step(&mut self) -> f64 {
        let n = self.dims.n;
        for v in self.gt.iter_mut() {
            *v *= self.sf;
        }
        scale_rows(&self.runs_eq, &mut self.jet, &self.se);
        scale_rows(&self.runs_ineq, &mut self.jit, &self.si);
        for j in 0..n {
            self.svec[j] = self.xt[j] - self.x[j];
        }
        // the new point's gradient of the Lagrangian (with this
        // iteration's multipliers) serves the BFGS update and the next
        // KKT test; the old point's is the one this iteration's KKT test
        // computed
        let mut gn = std::mem::take(&mut self.gl_old);
        self.grad_lagrangian(&self.gt, &self.jet, &self.jit, &mut gn);
        if self.bfgs.n > 0 {
            let mut y = std::mem::take(&mut self.gl_new);
            for j in 0..n {
                y[j] = gn[j] - self.gl_plain[j];
            }
            self.bfgs.update(&self.svec, &y);
            self.gl_new = y;
        }
        std::mem::swap(&mut self.gl_plain, &mut gn);
        self.gl_old = gn;
        let step_norm = inf_norm(&self.svec);
        std::mem::swap(&mut self.x, &mut self.xt);
        std::mem::swap(&mut self.g, &mut self.gt);
        std::mem::swap(&mut self.ce, &mut self.cet);
        std::mem::swap(&mut self.ci, &mut self.cit);
        std::mem::swap(&mut self.je, &mut self.jet);
        std::mem::swap(&mut self.ji, &mut self.jit);
        step_norm
    }
}

/// A step `max_j |s_j| / max(1, |x_j|)` at or below this is at the rounding
/// level of `x`.
const STALL_STEP: f64 = 1e-13;
/// Consecutive such steps that end the solve (after one BFGS reset).
const STALL_ITERATIONS: usize = 3;

/// Second-order corrections per line search of an exact-Hessian step
/// (IPOPT's `max_soc`; BFGS steps have one): a correction that the merit
/// function rejects is corrected again from its trial point while each cuts
/// the violation to [`SOC_DECREASE`] of the one before. A Newton step along
/// a flat valley of the minimum-time robot's baseline (50 nodes) left a
/// violation of 5.7e-2 where the iterate's was 1e-3; one correction brought
/// it to 1e-2, not enough for the ℓ1 merit, and the hybrid mode handed the
/// iteration back to BFGS, which then crawled for over a hundred iterations
/// (123 in all; 9 with the repeated corrections, 108 → 10 at 100 nodes).
/// BFGS steps backtrack instead: their one correction is mostly accepted,
/// and the tables' weakly determined BVMC reference points settle
/// elsewhere with more.
const MAX_SOC: usize = 4;

/// IPOPT's `kappa_soc`.
const SOC_DECREASE: f64 = 0.99;

/// BFGS iterations in a row with a full step and the same active set after
/// which [`HessianMode::Hybrid`] tries the exact Hessian (doubled after each
/// rejected Newton step). One suffices: the rejection test makes the attempt
/// safe, and over the robot table (Cases 1–3, 10–25 nodes) waiting for two
/// took up to 35 iterations where one took at most 13.
const HYBRID_SETTLED: usize = 1;

/// An active set with `k` members has settled when at most
/// `k / SETTLED_PER_CHANGE` members differ from the iteration before's. On a
/// fine mesh a bang-bang arc's switching time moves across nodes while BFGS
/// converges, flipping a control bound or two at every iteration: robot
/// Case 3's baseline at 200 nodes has about 215 active bounds and
/// inequalities of which 1–10 change per iteration for twenty iterations, and
/// waited for an identical set until iteration 25 (27 in all, 12 once a
/// change in 50 is allowed). Sets below 50 members (the 25-node tables) must
/// repeat exactly, as before.
const SETTLED_PER_CHANGE: usize = 50;

/// The size of the symmetric difference of two sorted index lists.
pub(super) fn sorted_symmetric_difference(a: &[usize], b: &[usize]) -> usize {
    let (mut i, mut j, mut count) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => {
                count += 1;
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                count += 1;
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                i += 1;
                j += 1;
            }
        }
    }
    count + (a.len() - i) + (b.len() - j)
}

fn kkt_max(k: &KktResiduals) -> f64 {
    k.stationarity.max(k.feasibility).max(k.complementarity)
}

impl Default for SqpSolver {
    fn default() -> Self {
        Self::new(SqpSettings::default())
    }
}

impl SqpSolver {
    /// A solver with the given settings (validated at the start of each solve:
    /// invalid settings end as [`Status::InvalidProblem`]).
    pub fn new(settings: SqpSettings) -> Self {
        Self {
            settings,
            sink: None,
            observer: None,
            ws: None,
        }
    }

    /// Current settings.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Replaces the settings (the workspace is kept).
    pub fn set_settings(&mut self, settings: SqpSettings) {
        self.settings = settings;
    }

    /// Sends the iteration log (if [`SqpSettings::verbose`]) to `sink` instead of stderr.
    pub fn set_log_sink(&mut self, sink: Box<dyn Write + Send>) {
        self.sink = Some(sink);
    }

    /// Sends one [`IterationRecord`] per accepted step of the following
    /// solves to `observer` (beside the iteration log, which is unchanged).
    pub fn set_observer(&mut self, observer: Box<dyn IterationObserver>) {
        self.observer = Some(observer);
    }

    /// Removes the observer and returns it.
    pub fn take_observer(&mut self) -> Option<Box<dyn IterationObserver>> {
        self.observer.take()
    }

    /// Forgets the BFGS matrix kept from the previous solve.
    pub fn reset_hessian(&mut self) {
        if let Some(ws) = self.ws.as_mut() {
            ws.bfgs.reset(1.0);
        }
    }

    /// Solves `problem` from `x0` (clipped into the bounds).
    ///
    /// Never panics on user input: malformed problems return
    /// [`Status::InvalidProblem`] with the offending field in `message`.
    pub fn solve(&mut self, problem: &mut dyn NlpProblem, x0: &[f64]) -> SqpResult {
        self.run(problem, x0, None)
    }

    /// Solves from a previous solution (point and multipliers). With
    /// [`SqpSettings::warm_start_hessian`] the BFGS matrix of the previous solve
    /// on this solver is kept too.
    pub fn solve_warm(&mut self, problem: &mut dyn NlpProblem, warm: WarmStart<'_>) -> SqpResult {
        self.run(problem, warm.x, Some((warm.lambda_eq, warm.mu_ineq)))
    }

    fn log(&mut self, line: std::fmt::Arguments<'_>) {
        if !self.settings.verbose {
            return;
        }
        match self.sink.as_mut() {
            Some(s) => {
                let _ = writeln!(s, "{line}");
            }
            None => eprintln!("{line}"),
        }
    }

    fn run(
        &mut self,
        problem: &mut dyn NlpProblem,
        x0: &[f64],
        warm: Option<(&[f64], &[f64])>,
    ) -> SqpResult {
        let t0 = Instant::now();
        let invalid = |msg: String| SqpResult {
            status: Status::InvalidProblem,
            message: msg,
            x: x0.to_vec(),
            f: f64::NAN,
            infeasibility_stationarity: f64::NAN,
            ..SqpResult::default()
        };
        if let Err(e) = self.settings.validate() {
            return invalid(e.to_string());
        }
        let dims = problem.dims();
        let Dims { n, m_eq, m_ineq } = dims;
        if n == 0 {
            return invalid("dims.n: the problem has no variables".into());
        }
        if x0.len() != n {
            return invalid(format!("x0: length {} but dims.n = {n}", x0.len()));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return invalid(format!("x0[{i}] is not finite ({})", x0[i]));
        }
        if let Some((l, m)) = warm {
            if l.len() != m_eq {
                return invalid(format!(
                    "warm start lambda_eq: length {} but m_eq = {m_eq}",
                    l.len()
                ));
            }
            if m.len() != m_ineq {
                return invalid(format!(
                    "warm start mu_ineq: length {} but m_ineq = {m_ineq}",
                    m.len()
                ));
            }
        }
        let (pe, pi) = problem.jacobian_pattern();
        if let Err(e) = pe.validate(m_eq, n, false, "jacobian_pattern (equalities)") {
            return invalid(e);
        }
        if let Err(e) = pi.validate(m_ineq, n, false, "jacobian_pattern (inequalities)") {
            return invalid(e);
        }
        let ph = problem.hessian_pattern();
        let mode = match self.settings.hessian {
            HessianMode::Auto if ph.is_some() => problem.preferred_hessian(),
            m => m,
        };
        let mode = match mode {
            HessianMode::Auto => HessianMode::Bfgs,
            // the hybrid mode's QPs have one structure for both Hessians,
            // the convexifier's dense pattern: without it, BFGS alone
            HessianMode::Hybrid if !dense_pattern(n, pe.rows(), m_eq, pi.rows(), m_ineq) => {
                HessianMode::Bfgs
            }
            m => m,
        };
        if matches!(mode, HessianMode::Exact | HessianMode::Hybrid) {
            match &ph {
                None => {
                    return invalid(format!(
                        "hessian_pattern: HessianMode::{mode:?} needs a Hessian pattern and hessian_values"
                    ));
                }
                Some(h) => {
                    if let Err(e) = h.validate(n, n, true, "hessian_pattern") {
                        return invalid(e);
                    }
                }
            }
        }
        // a large problem with a sparse exact Hessian: its exact-Hessian QPs
        // first on the sparse KKT system
        let sparse_kkt = self.settings.active_set_prediction
            && matches!(mode, HessianMode::Exact | HessianMode::Hybrid)
            && ph.as_ref().is_some_and(|h| sparse_kkt::applies(n, h.len()));
        let reuse = self
            .ws
            .as_ref()
            .is_some_and(|w| w.matches(dims, &pe, &pi, &ph, mode));
        if !reuse {
            self.ws = Some(Workspace::new(dims, pe, pi, ph, mode, sparse_kkt));
        }
        let mut ws = self.ws.take().expect("workspace");
        let r = self.iterate(problem, &mut ws, x0, warm, t0, reuse);
        self.ws = Some(ws);
        r
    }

    fn iterate(
        &mut self,
        problem: &mut dyn NlpProblem,
        ws: &mut Workspace,
        x0: &[f64],
        warm: Option<(&[f64], &[f64])>,
        t0: Instant,
        reused_ws: bool,
    ) -> SqpResult {
        let mut it = State::new(&self.settings, ws, t0);
        ws.reset_for_solve(&it.st);
        if let Err(msg) = ws.load_bounds(problem) {
            return finish_invalid(ws, x0, msg);
        }
        ws.qp.invalidate();
        ws.eqp.invalidate();
        ws.x.copy_from_slice(x0);
        clip(&mut ws.x, &ws.lb, &ws.ub);
        let mut stop = self.start(problem, ws, &mut it, warm, reused_ws);
        if stop.is_ok() {
            self.log(format_args!(
                "iter    objective    inf_pr   inf_du    ||d||     alpha     merit       nu   qp  qp_it  ws   rho_aug    delta  n_act    bound"
            ));
            stop = loop {
                if let Err(s) = self.iteration(problem, ws, &mut it) {
                    break Err(s);
                }
            };
        }
        let stop = stop.expect_err("the iterations end with a status");
        ws.f_scaled = it.f;
        ws.iterations_done = it.iter;
        self.finish(
            ws,
            &mut it.stats,
            t0,
            stop.status,
            stop.message,
            stop.infeasibility_stationarity,
        )
    }

    /// Scaling: the first evaluation at `x0` (unscaled), the scale factors
    /// and the scaled functions, multipliers (from `warm`) and penalty.
    fn start(
        &mut self,
        problem: &mut dyn NlpProblem,
        ws: &mut Workspace,
        it: &mut State,
        warm: Option<(&[f64], &[f64])>,
        reused_ws: bool,
    ) -> Step<()> {
        let stats = &mut it.stats;
        it.f = stats.f(problem, &ws.x).map_err(Stop::abort)?;
        stats
            .c(problem, &ws.x, &mut ws.ce, &mut ws.ci)
            .map_err(Stop::abort)?;
        stats.g(problem, &ws.x, &mut ws.g).map_err(Stop::abort)?;
        stats
            .j(problem, &ws.x, &mut ws.je, &mut ws.ji)
            .map_err(Stop::abort)?;
        if !it.f.is_finite() || !all_finite(&ws.ce) || !all_finite(&ws.ci) {
            return Err(Stop::new(
                Status::NumericalError,
                "non-finite function values at x0".into(),
            ));
        }
        if !all_finite(&ws.g) || !all_finite(&ws.je) || !all_finite(&ws.ji) {
            return Err(Stop::new(
                Status::NumericalError,
                "non-finite derivatives at x0".into(),
            ));
        }
        ws.scale(&it.st);
        it.f *= ws.sf;
        ws.warm_multipliers(warm);
        if ws.bfgs.n > 0 && !(reused_ws && it.st.warm_start_hessian && warm.is_some()) {
            ws.bfgs.reset(1.0);
        }
        if let Some(c) = ws.convex.as_mut() {
            c.last_shift = 0.0;
            c.last_rho = 0.0;
        }
        it.nu = it
            .st
            .penalty_init
            .max(1.1 * inf_norm(&ws.lam).max(inf_norm(&ws.mu)));
        it.d_prev = if warm.is_some() { 0.0 } else { f64::INFINITY };
        Ok(())
    }

    /// One SQP iteration: `Ok` after an accepted step or when the iteration
    /// is to be done again (a redo), `Err` with the solve's status.
    fn iteration(
        &mut self,
        problem: &mut dyn NlpProblem,
        ws: &mut Workspace,
        it: &mut State,
    ) -> Step<()> {
        it.check_limits()?;
        let mut h = self.prepare_hessian(problem, ws, it)?;
        ws.predict_working_set(&it.st, it.d_prev);
        ws.bound_qp_step(it.bound);
        let path = self.solve_subproblem(ws, it, &mut h)?;
        ws.take_qp_step(h.rho_aug, path);
        let dnorm = inf_norm(&ws.d);
        let (kkt, err) = self.test_kkt(ws, it, path, dnorm)?;
        // tighten the QP as the KKT error decreases
        let new_tol = (0.01 * err).clamp(it.st.qp_tol_tight, it.st.qp_tol_loose);
        let model = ws.step_model(it.st.hessian, h.shift);
        if h.rho_aug > 0.0
            && model.gd + it.nu.max(1.1 * model.ymax) * (model.theta_lin - model.theta) >= 0.0
        {
            // the augmented exact-Hessian step is no descent direction for the
            // merit function: redo the iteration with the pure diagonal shift
            it.allow_rho = false;
            self.log(format_args!(
                "{:4} redo: the augmented step is no descent direction; pure shift",
                it.iter
            ));
            return Ok(());
        }
        it.nu = update_penalty(it.nu, &model, path == Subproblem::Elastic, &it.st);
        ws.test_infeasibility(it, &kkt, &model, path, dnorm)?;

        // ---- line search on phi = f + nu * theta
        let phi = it.f + it.nu * model.theta;
        let dphi = model.gd + it.nu * (model.theta_lin - model.theta);
        if dphi >= 0.0 && it.qp_tol > it.st.qp_tol_tight && path != Subproblem::Elastic {
            // An exact QP step is a descent direction of the merit function;
            // an inexact one need not be (the interior-point iterate stays
            // about its tolerance off the active bounds): solve it exactly.
            it.qp_tol = (1e-2 * it.qp_tol).max(it.st.qp_tol_tight);
            self.log(format_args!(
                "{:4} redo: the QP step is no descent direction; QP tolerance {:.1e}",
                it.iter, it.qp_tol
            ));
            return Ok(());
        }
        let dphi = if dphi < 0.0 {
            dphi
        } else {
            -0.5 * model.dbd.max(1e-16)
        };
        let ls = line_search(problem, ws, it, &h, path, &model, phi, dphi)?;
        if ls.newton_rejected {
            // not yet where Newton steps converge: this iteration again
            // with BFGS, and more evidence before the next attempt
            it.settled = 0;
            it.settle_required *= 2;
            self.log(format_args!(
                "{:4} redo: the exact-Hessian step is not a full step; BFGS",
                it.iter
            ));
            return Ok(());
        }
        it.qp_tol = new_tol;
        if !ls.accepted {
            return line_search_failed(ws, it, &kkt, err, path, phi);
        }
        it.bfgs_fresh_retry = false;
        it.allow_rho = true;
        let last_alpha = if ls.use_soc { -1.0 } else { ls.alpha };
        if it.st.step_bound && path != Subproblem::Elastic {
            let dw =
                ws.d.iter()
                    .zip(&ws.x)
                    .map(|(d, x)| d.abs() / x.abs().max(1.0))
                    .fold(0.0, f64::max);
            it.bound = next_step_bound(it.bound, dw, ls.alpha, ls.use_soc);
        }
        let step_norm = ws.accept_step();
        it.f = ls.ft;
        it.d_prev = step_norm;
        it.iter += 1;
        if ws.exact_now {
            it.stats.exact_iterations += 1;
        }
        if it.hybrid {
            it.update_settled(ws, last_alpha, path, h.shift);
        }
        let kkt_new = ws.kkt_from_plain(it.st.scaling_max_gradient);
        self.report(ws, it, &kkt_new, &h, path, dnorm, last_alpha, ls.phit);
        it.test_after_step(ws, &kkt_new, ls.phit)
    }

    /// The iteration's log line and observer record.
    #[allow(clippy::too_many_arguments)]
    fn report(
        &mut self,
        ws: &Workspace,
        it: &State,
        kkt_new: &KktResiduals,
        h: &QpHessian,
        path: Subproblem,
        dnorm: f64,
        last_alpha: f64,
        phit: f64,
    ) {
        let (iter, nu, rho_aug, shift, bound) = (it.iter, it.nu, h.rho_aug, h.shift, it.bound);
        let n_active = ws.active.iter().filter(|&&a| a).count();
        self.log(format_args!(
            "{iter:4} {:+.6e} {:.2e} {:.2e} {dnorm:.2e} {:>9} {:+.4e} {nu:.2e}  {:>3} {:>5} {:>3}  {rho_aug:.2e} {shift:.2e} {:>4} {bound:>8.2e}",
            it.f / ws.sf,
            kkt_new.feasibility_unscaled,
            kkt_new.stationarity,
            if last_alpha < 0.0 { "soc".to_string() } else { format!("{last_alpha:.2e}") },
            phit,
            path.tag(),
            ws.qp.iterations,
            ws.qp.working_set_len(),
            n_active,
        ));
        if let Some(obs) = self.observer.as_mut() {
            obs.iteration(&IterationRecord {
                iteration: iter,
                objective: it.f / ws.sf,
                infeasibility: kkt_new.feasibility_unscaled,
                stationarity: kkt_new.stationarity,
                step_norm: dnorm,
                step_length: if last_alpha < 0.0 { 1.0 } else { last_alpha },
                second_order_correction: last_alpha < 0.0,
                merit: phit,
                penalty: nu,
                subproblem: path,
                qp_iterations: ws.qp.iterations as usize,
                working_set: ws.qp.working_set_len(),
                rho_aug,
                hessian_shift: shift,
                n_active,
                step_bound: bound,
            });
        }
    }

    /// Hessian preparation: in hybrid mode the choice of this iteration's
    /// Hessian; for the exact Hessian its values, the sparse KKT system's
    /// step from the last QP's active set and, where that does not answer,
    /// the convexification.
    fn prepare_hessian(
        &mut self,
        problem: &mut dyn NlpProblem,
        ws: &mut Workspace,
        it: &mut State,
    ) -> Step<QpHessian> {
        let mut h = QpHessian::default();
        if it.hybrid {
            ws.choose_hybrid_hessian(it.settled >= it.settle_required);
            it.st.hessian = if ws.exact_now {
                HessianMode::Exact
            } else {
                HessianMode::Bfgs
            };
        }
        if it.st.hessian == HessianMode::Exact {
            ws.exact_hessian_values(problem, &mut it.stats)?;
            // the sparse KKT system from the last QP's active set first:
            // with the right inertia its step is the Newton step, and
            // nothing is convexified
            if ws.sparse.is_some() && it.iter > 0 && active_set(ws) {
                let t = Instant::now();
                h.sparse_step = solve_sparse(ws, false, false);
                let sp = ws.sparse.as_ref().expect("sparse QP");
                it.stats.eqp_solves += sp.iterations;
                it.stats.t_qp += t.elapsed().as_secs_f64();
                it.stats.qp_solves += 1;
                if h.sparse_step {
                    h.shift = sp.delta_w;
                }
            }
        }
        if it.st.hessian == HessianMode::Exact && !h.sparse_step {
            let conv = ws.convex.as_mut().expect("convexifier in exact mode");
            let mut res = conv.convexify(
                &ws.hvals,
                &ws.je,
                &ws.ji,
                &ws.active,
                &ws.bound_side,
                it.allow_rho,
            );
            if res.is_none() {
                // non-finite Hessian: fall back to a scaled identity
                ws.hvals.fill(0.0);
                res = conv.convexify(&ws.hvals, &ws.je, &ws.ji, &ws.active, &ws.bound_side, false);
            }
            let (r_aug, delta) = res.unwrap_or((0.0, 1.0));
            h.rho_aug = r_aug;
            h.shift = delta;
            augmented_gradient(ws, h.rho_aug, false);
        }
        Ok(h)
    }

    /// The QP subproblem: the prediction from the last QP's active set,
    /// else the QP with its fallbacks ([`Fallback`]) and, with an augmented
    /// Hessian, the passes that drop the augmented constraints the step
    /// leaves inactive. The step and multipliers are in `ws.qp`.
    fn solve_subproblem(
        &mut self,
        ws: &mut Workspace,
        it: &mut State,
        h: &mut QpHessian,
    ) -> Step<Subproblem> {
        let (predicted, mut proved_infeasible) = predict_active_set(ws, it, h.sparse_step);
        if predicted {
            // the predicted active set's solution is the QP's
            return Ok(Subproblem::ActiveSet);
        }
        let mut elastic: Option<f64> = None;
        let mut aug_passes = 0;
        loop {
            solve_with_fallbacks(ws, it, h, &mut elastic, &mut proved_infeasible)?;
            // the augmented term must vanish at the QP solution: drop inequalities
            // that the step leaves inactive and solve again
            if h.rho_aug > 0.0
                && elastic.is_none()
                && aug_passes < 3
                && ws.release_augmented(it.qp_tol, h.rho_aug)
            {
                aug_passes += 1;
                let conv = ws.convex.as_mut().expect("convexifier in exact mode");
                let (r_aug, delta) = conv
                    .convexify(
                        &ws.hvals,
                        &ws.je,
                        &ws.ji,
                        &ws.active,
                        &ws.bound_side,
                        it.allow_rho,
                    )
                    .unwrap_or((0.0, 1.0));
                h.rho_aug = r_aug;
                h.shift = delta;
                augmented_gradient(ws, h.rho_aug, false);
                continue;
            }
            break;
        }
        Ok(if elastic.is_some() {
            Subproblem::Elastic
        } else {
            Subproblem::Full
        })
    }

    /// Termination test at `x` with the QP multipliers: `Solved`, or
    /// `SolvedAcceptable` after `acceptable_iter` acceptable iterations.
    /// Returns the residuals and their maximum.
    fn test_kkt(
        &mut self,
        ws: &mut Workspace,
        it: &mut State,
        path: Subproblem,
        dnorm: f64,
    ) -> Step<(KktResiduals, f64)> {
        let kkt = ws.kkt(it.st.scaling_max_gradient);
        let err = kkt_max(&kkt);
        let elastic = path == Subproblem::Elastic;
        if kkt_converged(&kkt, &it.st) && !elastic {
            self.log(format_args!(
                "{:4} {:+.6e} {:.2e} {:.2e} {dnorm:.2e}         -             -          -  {:>3} {:>5}",
                it.iter,
                it.f / ws.sf,
                kkt.feasibility,
                kkt.stationarity,
                path.tag(),
                ws.qp.iterations,
            ));
            return Err(Stop::new(Status::Solved, String::new()));
        }
        let acceptable = err <= it.st.acceptable_tol && !elastic;
        if acceptable {
            it.acceptable_count += 1;
            if it.acceptable_count >= it.st.acceptable_iter {
                return Err(Stop::new(
                    Status::SolvedAcceptable,
                    format!(
                        "acceptable tolerance met for {} iterations",
                        it.acceptable_count
                    ),
                ));
            }
        } else {
            it.acceptable_count = 0;
        }
        Ok((kkt, err))
    }
}

/// Why the iterations stopped: the status, its message and (for
/// `LocallyInfeasible` from the elastic test) the certificate.
struct Stop {
    status: Status,
    message: String,
    infeasibility_stationarity: f64,
}

impl Stop {
    fn new(status: Status, message: String) -> Self {
        Self {
            status,
            message,
            infeasibility_stationarity: f64::NAN,
        }
    }

    /// A callback's abort.
    fn abort(message: String) -> Self {
        Self::new(Status::UserAbort, message)
    }
}

/// A step of the SQP: its value, or the end of the solve.
type Step<T> = Result<T, Stop>;

/// What the iterations carry from one to the next, beside the workspace.
struct State {
    /// The settings with the workspace's resolved Hessian mode (never
    /// `Auto`; in hybrid mode, each iteration's: BFGS or exact).
    st: SqpSettings,
    hybrid: bool,
    stats: Stats,
    t0: Instant,
    /// Scaled objective at `x`.
    f: f64,
    iter: usize,
    /// Merit penalty.
    nu: f64,
    /// Length of the last step (working-set prediction).
    d_prev: f64,
    qp_tol: f64,
    acceptable_count: usize,
    bfgs_fresh_retry: bool,
    /// Consecutive steps at the rounding level of x, and whether BFGS was
    /// reset for them.
    stalled: usize,
    stall_reset: bool,
    /// Step bound (module docs): `||d_j|| <= bound max(1, |x_j|)`.
    bound: f64,
    /// Whether the convexification may use the augmented-Lagrangian term.
    allow_rho: bool,
    /// Hybrid mode: BFGS iterations in a row with a full step and the
    /// previous one's active set (the last QP's is `settled_set`), and how
    /// many the exact Hessian waits for.
    settled: usize,
    settled_set: Vec<usize>,
    settle_required: usize,
}

impl State {
    fn new(settings: &SqpSettings, ws: &mut Workspace, t0: Instant) -> Self {
        let mut st = settings.clone();
        let hybrid = ws.mode == HessianMode::Hybrid;
        st.hessian = if hybrid { HessianMode::Bfgs } else { ws.mode };
        ws.exact_now = st.hessian == HessianMode::Exact;
        let qp_tol = st.qp_tol_loose;
        Self {
            st,
            hybrid,
            stats: Stats::default(),
            t0,
            f: f64::NAN,
            iter: 0,
            nu: 0.0,
            d_prev: f64::INFINITY,
            qp_tol,
            acceptable_count: 0,
            bfgs_fresh_retry: false,
            stalled: 0,
            stall_reset: false,
            bound: f64::INFINITY,
            allow_rho: true,
            settled: 0,
            settled_set: Vec::new(),
            settle_required: HYBRID_SETTLED,
        }
    }

    /// Time, iteration and interrupt limits.
    fn check_limits(&self) -> Step<()> {
        let elapsed = self.t0.elapsed().as_secs_f64();
        if elapsed >= self.st.max_time {
            return Err(Stop::new(
                Status::MaxTime,
                format!("wall time {elapsed:.3e} s reached max_time"),
            ));
        }
        if self.iter >= self.st.max_iter {
            return Err(Stop::new(
                Status::MaxIterations,
                format!("{} iterations", self.iter),
            ));
        }
        if self.st.interrupt.is_raised() {
            return Err(Stop::new(
                Status::Interrupted,
                format!("interrupted after {} iterations", self.iter),
            ));
        }
        Ok(())
    }

    /// The seconds left of `max_time`.
    fn remaining(&self) -> f64 {
        self.st.max_time - self.t0.elapsed().as_secs_f64()
    }

    /// Hybrid mode after an accepted step: counts the BFGS iterations with
    /// a full step and a settled active set; an exact Hessian that needed a
    /// shift starts the count again.
    fn update_settled(
        &mut self,
        ws: &mut Workspace,
        last_alpha: f64,
        path: Subproblem,
        shift: f64,
    ) {
        if ws.exact_now {
            // an exact Hessian that needs a shift is not near a strict minimizer
            if shift > 0.0 {
                self.settled = 0;
            }
        } else {
            active_set(ws);
            let full = last_alpha < 0.0 || last_alpha == 1.0;
            let predicted = path == Subproblem::ActiveSet;
            let moved = sorted_symmetric_difference(&ws.act, &self.settled_set);
            self.settled = if full && predicted && moved <= ws.act.len() / SETTLED_PER_CHANGE {
                self.settled + 1
            } else {
                0
            };
            self.settled_set.clone_from(&ws.act);
        }
    }

    /// Termination tests after an accepted step: `Solved` at the new point,
    /// `Diverging`, and steps at the rounding level of `x`.
    fn test_after_step(
        &mut self,
        ws: &mut Workspace,
        kkt_new: &KktResiduals,
        phit: f64,
    ) -> Step<()> {
        let st = &self.st;
        if kkt_converged(kkt_new, st) {
            return Err(Stop::new(Status::Solved, String::new()));
        }
        if self.f < -1e20 && kkt_new.feasibility <= st.tol_feasibility || inf_norm(&ws.x) > 1e20 {
            return Err(Stop::new(
                Status::Diverging,
                format!(
                    "objective {:.3e}, |x| {:.3e}",
                    self.f / ws.sf,
                    inf_norm(&ws.x)
                ),
            ));
        }
        // Steps at the rounding level of `x` leave the iterate where it is
        // and the next QP where it was: without this test the SQP would
        // repeat the same iteration until `max_iter`.
        let rel_step = ws
            .svec
            .iter()
            .zip(&ws.xt)
            .map(|(s, x)| s.abs() / x.abs().max(1.0))
            .fold(0.0, f64::max);
        self.stalled = if rel_step <= STALL_STEP {
            self.stalled + 1
        } else {
            0
        };
        if self.stalled >= STALL_ITERATIONS {
            if st.hessian == HessianMode::Bfgs && !self.stall_reset {
                ws.bfgs.reset(1.0);
                self.stall_reset = true;
                self.stalled = 0;
            } else if kkt_max(kkt_new) <= st.acceptable_tol {
                return Err(Stop::new(
                    Status::SolvedAcceptable,
                    "steps at the rounding level of x at an acceptable point".into(),
                ));
            } else {
                return Err(Stop::new(
                    Status::LineSearchFailed,
                    format!(
                        "no progress: {} steps at the rounding level of x (merit {phit:.6e})",
                        self.stalled
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// This iteration's QP Hessian beside the matrix the workspace holds: its
/// diagonal shift, augmented-Lagrangian weight, and whether the sparse KKT
/// system's step (from the last QP's active set) is the QP's.
#[derive(Clone, Copy, Default)]
struct QpHessian {
    shift: f64,
    rho_aug: f64,
    sparse_step: bool,
}

/// What follows a QP solve (see [`solve_with_fallbacks`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fallback {
    /// The step is the QP's.
    Accept,
    /// Solve again without the step bound: it, not the linearization, made
    /// the QP infeasible.
    DropStepBound,
    /// Solve the ℓ1-elastic QP.
    Elastic,
    /// Solve again with a fresh BFGS matrix.
    ResetBfgs,
    /// Solve again with a larger diagonal shift of the exact Hessian.
    ShiftHessian,
    /// Nothing is left: `NumericalError`.
    Fail,
}

/// The QP of the working set (or, in elastic mode, of all inequalities) and
/// its fallbacks, until one is accepted.
fn solve_with_fallbacks(
    ws: &mut Workspace,
    it: &mut State,
    h: &mut QpHessian,
    elastic: &mut Option<f64>,
    proved_infeasible: &mut bool,
) -> Step<()> {
    let m_ineq = ws.dims.m_ineq;
    let mut resets = 0;
    loop {
        let remaining = it.remaining();
        let wset: &[usize] = if elastic.is_some() {
            &ws.all_ineq
        } else {
            &ws.working
        };
        let inp = QpInputs {
            data: qp_data!(ws, &ws.ce, &ws.ci),
            working_set: wset,
            elastic: *elastic,
            tol: it.qp_tol,
            time_limit: remaining,
        };
        let qp_status = if *proved_infeasible && elastic.is_none() {
            *proved_infeasible = false;
            QpStatus::Infeasible
        } else {
            let t = Instant::now();
            let s = ws.qp.solve(&inp);
            it.stats.t_qp += t.elapsed().as_secs_f64();
            it.stats.qp_solves += 1;
            it.stats.qp_iters += ws.qp.iterations as usize;
            s
        };
        let bfgs = it.st.hessian == HessianMode::Bfgs && ws.bfgs.updates > 0;
        let exact = it.st.hessian == HessianMode::Exact;
        let action = match qp_status {
            // an "optimal" QP whose step misses its own constraints, or with
            // exploding multipliers, is an infeasible QP in disguise
            QpStatus::Solved if elastic.is_none() && qp_inconsistent(ws) => {
                if it.bound.is_finite() {
                    Fallback::DropStepBound
                } else {
                    Fallback::Elastic
                }
            }
            QpStatus::Solved if elastic.is_some() || ws.working.len() == m_ineq => Fallback::Accept,
            QpStatus::Solved => {
                // safeguard: omitted constraints violated by the linearization
                // join the working set of this iteration's later QPs (the
                // augmented term's passes, the second-order corrections); the
                // step stands, and the merit function's model counts them
                if ws.add_violated_omitted() {
                    ws.working.sort_unstable();
                }
                Fallback::Accept
            }
            QpStatus::Infeasible if elastic.is_none() => {
                // the step bound, not the linearization, may be at fault
                if it.bound.is_finite() {
                    Fallback::DropStepBound
                } else {
                    Fallback::Elastic
                }
            }
            // an infeasible elastic QP (it is always feasible) is numerical trouble
            QpStatus::Infeasible | QpStatus::Failed => {
                if resets == 0 && elastic.is_none() {
                    resets += 1;
                    Fallback::Elastic
                } else if resets <= 1 && bfgs {
                    resets += 2;
                    Fallback::ResetBfgs
                } else if resets <= 1 && exact {
                    resets += 2;
                    Fallback::ShiftHessian
                } else {
                    Fallback::Fail
                }
            }
        };
        match action {
            Fallback::Accept => return Ok(()),
            Fallback::DropStepBound => {
                it.bound = f64::INFINITY;
                ws.drop_step_bound();
            }
            Fallback::Elastic => *elastic = Some(it.nu),
            Fallback::ResetBfgs => {
                ws.bfgs.reset(1.0);
                *elastic = None;
            }
            Fallback::ShiftHessian => {
                let add = h.shift.max(1e-4) * 100.0;
                h.shift += add;
                if let Some(c) = ws.convex.as_mut() {
                    c.add_diagonal(add);
                }
                *elastic = None;
            }
            Fallback::Fail => {
                return Err(Stop::new(
                    Status::NumericalError,
                    "the QP subproblem could not be solved".into(),
                ));
            }
        }
    }
}

/// Active-set prediction: the QP from the last QP's active set (or, dense,
/// from nothing at the first iteration). Returns whether it answered, and
/// whether the dual method proved the QP infeasible (which spares
/// Clarabel's proof once: a QP without the step bound is another).
fn predict_active_set(ws: &mut Workspace, it: &mut State, sparse_step: bool) -> (bool, bool) {
    let st = &it.st;
    let stats = &mut it.stats;
    let mut predicted = false;
    let mut proved_infeasible = false;
    // (the dense iterations also start from nothing: the first QP's
    // active set is often a few constraints from the empty one)
    let has_set = st.active_set_prediction && active_set(ws);
    if sparse_step {
        predicted = true;
        stats.predicted += 1;
    } else if st.active_set_prediction && (ws.asqp.is_dense() || it.iter > 0 && has_set) {
        let remaining = st.max_time - it.t0.elapsed().as_secs_f64();
        let t = Instant::now();
        if ws.asqp.is_dense() {
            predicted = solve_active_set(ws, false);
            proved_infeasible = ws.asqp.outcome == QpOutcome::Infeasible;
            stats.eqp_solves += ws.asqp.solves;
            stats.dual_solves += ws.asqp.dual_solves;
        } else {
            predicted = solve_predicted(ws, it.qp_tol, remaining);
            stats.eqp_solves += 1;
            stats.qp_iters += ws.eqp.iterations as usize;
        }
        stats.t_qp += t.elapsed().as_secs_f64();
        stats.qp_solves += 1;
        if predicted {
            stats.predicted += 1;
        }
    }
    (predicted, proved_infeasible)
}

/// The merit function's model of the QP step `d`: the ℓ1 violation at `x`
/// and linearized at `x + d`, `∇fᵀd`, `dᵀBd`, the violation's rounding
/// level and the largest constraint multiplier.
#[derive(Debug, Clone, Copy)]
struct StepModel {
    theta: f64,
    theta_lin: f64,
    gd: f64,
    dbd: f64,
    theta_floor: f64,
    ymax: f64,
}

/// Penalty update (module docs): in elastic mode `nu` grows tenfold (to
/// `penalty_max`) while the step leaves more than 10 % of the violation;
/// otherwise it is raised to `max(required, 1.5 nu)` when below what the
/// step requires, and else comes down halfway (never below `penalty_init`).
fn update_penalty(nu: f64, m: &StepModel, elastic: bool, st: &SqpSettings) -> f64 {
    if elastic {
        // the linearization is inconsistent: raise the penalty (steering the
        // iterates towards feasibility) unless the step already removes most
        // of the violation
        if m.theta_lin > 0.1 * m.theta {
            return (10.0 * nu).min(st.penalty_max);
        }
        return nu;
    }
    let mut need = 1.1 * m.ymax;
    let dec = m.theta - m.theta_lin;
    if dec > 1e-12 * (1.0 + m.theta) {
        need = need.max((m.gd + 0.5 * m.dbd) / (0.9 * dec));
    }
    if need > nu {
        need.max(1.5 * nu)
    } else {
        // Powell's rule: down halfway toward what is required (module docs)
        need.max(0.5 * (nu + need)).max(st.penalty_init)
    }
}

/// The factor of a function whose gradient at `x0` has the max-norm `norm`:
/// one up to `threshold` ([`SqpSettings::scaling_max_gradient`]), above it
/// the factor that brings the norm to `target`, never below `min_factor`.
fn scale_factor(norm: f64, threshold: f64, target: f64, min_factor: f64) -> f64 {
    if norm > threshold {
        (target / norm).clamp(min_factor, 1.0)
    } else {
        1.0
    }
}

/// The step bound after an accepted step of length `alpha` along a
/// direction of relative length `dw` (`max_j |d_j| / max(1, |x_j|)`; `soc`:
/// the second-order correction's step was taken).
fn next_step_bound(bound: f64, dw: f64, alpha: f64, soc: bool) -> f64 {
    if !soc && alpha < 1.0 {
        // the model was trusted too far: bound the next step by the
        // accepted one (not for steps at the level of rounding, where the
        // line search's cuts are noise)
        let accepted = alpha * dw;
        if accepted >= 1e-6 {
            accepted
        } else {
            f64::INFINITY
        }
    } else if bound.is_finite() {
        // doubled while the steps reach a tenth of it, dropped after
        if dw >= 0.1 * bound {
            2.0 * bound
        } else {
            f64::INFINITY
        }
    } else {
        bound
    }
}

/// The scaled KKT conditions hold to `tol`, `tol_feasibility` and
/// `tol_complementarity`.
fn kkt_converged(k: &KktResiduals, st: &SqpSettings) -> bool {
    k.stationarity <= st.tol
        && k.feasibility <= st.tol_feasibility
        && k.complementarity <= st.tol_complementarity
}

/// The end of an iteration whose line search accepted no step: one retry
/// with a fresh BFGS matrix, then the status.
fn line_search_failed(
    ws: &mut Workspace,
    it: &mut State,
    kkt: &KktResiduals,
    err: f64,
    path: Subproblem,
    phi: f64,
) -> Step<()> {
    let st = &it.st;
    if st.hessian == HessianMode::Bfgs && ws.bfgs.updates > 0 && !it.bfgs_fresh_retry {
        ws.bfgs.reset(1.0);
        it.bfgs_fresh_retry = true;
        return Ok(());
    }
    if err <= st.acceptable_tol && kkt.feasibility <= st.acceptable_tol {
        return Err(Stop::new(
            Status::SolvedAcceptable,
            "line search stalled at an acceptable point".into(),
        ));
    }
    if path == Subproblem::Elastic && kkt.feasibility > st.tol_feasibility {
        return Err(Stop::new(
            Status::LocallyInfeasible,
            "no progress on the constraint violation".into(),
        ));
    }
    Err(Stop::new(
        Status::LineSearchFailed,
        format!("no acceptable step (merit {phi:.6e})"),
    ))
}

/// The line search's outcome.
struct LineSearch {
    accepted: bool,
    alpha: f64,
    /// The accepted trial point is the second-order correction's.
    use_soc: bool,
    /// Scaled objective and merit at the last trial point.
    ft: f64,
    phit: f64,
    /// Hybrid mode: the Newton step (and its correction) was rejected.
    newton_rejected: bool,
}

/// Armijo backtracking on `phi = f + nu theta` along `ws.d` from `x`
/// (merit `phi`, directional derivative `dphi < 0`), with second-order
/// corrections (module docs). On acceptance the trial point, its scaled
/// constraints and its unscaled derivatives are in `ws.xt`, `ws.cet`,
/// `ws.cit`, `ws.gt`, `ws.jet`, `ws.jit`.
#[allow(clippy::too_many_arguments)]
fn line_search(
    problem: &mut dyn NlpProblem,
    ws: &mut Workspace,
    it: &mut State,
    h: &QpHessian,
    path: Subproblem,
    m: &StepModel,
    phi: f64,
    dphi: f64,
) -> Step<LineSearch> {
    let Dims { m_eq, m_ineq, .. } = ws.dims;
    let (f, nu, theta) = (it.f, it.nu, m.theta);
    let mut ls = LineSearch {
        accepted: false,
        alpha: 1.0,
        use_soc: false,
        ft: f,
        phit: phi,
        newton_rejected: false,
    };
    let mut tried_soc = false;
    // corrections tried, and the violation at the last one's base point
    let mut socs = 0usize;
    let mut theta_soc = f64::INFINITY;
    while ls.alpha >= it.st.min_step {
        if it.hybrid && ws.exact_now && ls.alpha < 1.0 {
            // the Newton step (and its correction) rejected in full
            ls.newton_rejected = true;
            break;
        }
        let (fv, thetat, finite) = ws.trial(problem, &mut it.stats, ls.alpha, ls.use_soc)?;
        let st = &it.st;
        ls.phit = fv + nu * thetat;
        // A predicted decrease at the rounding level of phi cannot be
        // verified: accept such tiny steps (as IPOPT does) unless the
        // violation grows.
        let tiny = ls.alpha == 1.0
            && !ls.use_soc
            && -dphi <= 1e3 * f64::EPSILON * phi.abs().max(1.0)
            && thetat <= theta.max(st.tol_feasibility);
        // The Armijo comparison allows for the rounding error of phi
        // (IPOPT's `Compare_le`): near the solution the predicted
        // decrease of a full step is a few ulps of phi.
        let rounding = 10.0 * f64::EPSILON * phi.abs();
        // Both points feasible to the rounding error of the constraint
        // values: the violation term is noise (amplified by nu), so the
        // objective alone decides.
        let noise_only = theta <= m.theta_floor && thetat <= m.theta_floor && m.gd < 0.0;
        let armijo_ok = if noise_only {
            fv <= f + st.armijo * ls.alpha * m.gd + 10.0 * f64::EPSILON * f.abs()
        } else {
            ls.phit <= phi + st.armijo * ls.alpha * dphi + rounding
        };
        if finite && (tiny || armijo_ok) {
            // derivatives at the trial point; non-finite ones count as a failed trial
            let stats = &mut it.stats;
            stats.g(problem, &ws.xt, &mut ws.gt).map_err(Stop::abort)?;
            stats
                .j(problem, &ws.xt, &mut ws.jet, &mut ws.jit)
                .map_err(Stop::abort)?;
            if all_finite(&ws.gt) && all_finite(&ws.jet) && all_finite(&ws.jit) {
                ls.ft = fv;
                ls.accepted = true;
                break;
            }
        }
        // a Newton step's rejected correction that cut the violation
        // by 1 % is corrected again from its own trial point (IPOPT's
        // `max_soc` and `kappa_soc`)
        let again = ls.use_soc
            && ws.exact_now
            && socs < MAX_SOC
            && finite
            && thetat <= SOC_DECREASE * theta_soc;
        if ls.use_soc && !again {
            // second-order correction rejected: backtrack along d
            ls.use_soc = false;
            ls.alpha = st.backtrack;
            continue;
        }
        if again
            || ls.alpha == 1.0
                && finite
                && !tried_soc
                && st.second_order_correction
                && path != Subproblem::Elastic
                && (m_eq + m_ineq) > 0
        {
            tried_soc = true;
            socs += 1;
            theta_soc = thetat;
            if second_order_correction(ws, it, h, again) == QpStatus::Solved {
                ws.d_soc.copy_from_slice(&ws.qp.d);
                ls.use_soc = true;
                continue;
            }
            if again {
                ls.use_soc = false;
                ls.alpha = it.st.backtrack;
                continue;
            }
        }
        ls.alpha *= it.st.backtrack;
    }
    Ok(ls)
}

/// The second-order correction's QP (N&W eq. 18.44): the QP with the
/// constants `c(x + d) - J d` of the last trial (`again`: the last
/// correction's direction, else the QP step), first from the step's active
/// set, which is the correction's or close to it.
fn second_order_correction(
    ws: &mut Workspace,
    it: &mut State,
    h: &QpHessian,
    again: bool,
) -> QpStatus {
    let Dims { m_eq, m_ineq, .. } = ws.dims;
    let stats = &mut it.stats;
    if again {
        jac_mul(
            &ws.runs_eq,
            ws.pat_eq.cols(),
            &ws.je,
            &ws.d_soc,
            &mut ws.jds_e,
        );
        jac_mul(
            &ws.runs_ineq,
            ws.pat_ineq.cols(),
            &ws.ji,
            &ws.d_soc,
            &mut ws.jds_i,
        );
    } else {
        ws.jds_e.copy_from_slice(&ws.jd_e);
        ws.jds_i.copy_from_slice(&ws.jd_i);
    }
    for i in 0..m_eq {
        ws.soc_e[i] = ws.cet[i] - ws.jds_e[i];
    }
    for i in 0..m_ineq {
        ws.soc_i[i] = ws.cit[i] - ws.jds_i[i];
    }
    let remaining = it.st.max_time - it.t0.elapsed().as_secs_f64();
    if h.rho_aug > 0.0 {
        augmented_gradient(ws, h.rho_aug, true);
    }
    let t = Instant::now();
    let tried = it.st.active_set_prediction && ws.asqp.is_dense();
    let answered = if h.sparse_step {
        active_set(ws);
        let ok = solve_sparse(ws, true, true);
        stats.eqp_solves += ws.sparse.as_ref().map_or(0, |s| s.iterations);
        ok
    } else {
        tried && {
            active_set(ws);
            solve_active_set(ws, true)
        }
    };
    if tried && ws.sparse.is_none() {
        stats.eqp_solves += ws.asqp.solves;
        stats.dual_solves += ws.asqp.dual_solves;
    }
    let s = if answered {
        stats.predicted += 1;
        QpStatus::Solved
    } else if h.sparse_step {
        // no convexified Hessian for the other QP solvers
        QpStatus::Failed
    } else if tried && ws.asqp.outcome == QpOutcome::Infeasible {
        QpStatus::Infeasible
    } else {
        let inp = QpInputs {
            data: qp_data!(ws, &ws.soc_e, &ws.soc_i),
            working_set: &ws.working,
            elastic: None,
            tol: it.qp_tol,
            time_limit: remaining,
        };
        let s = ws.qp.solve(&inp);
        stats.qp_iters += ws.qp.iterations as usize;
        s
    };
    stats.t_qp += t.elapsed().as_secs_f64();
    stats.qp_solves += 1;
    s
}

impl SqpSolver {
    fn finish(
        &mut self,
        ws: &mut Workspace,
        stats: &mut Stats,
        t0: Instant,
        status: Status,
        message: String,
        infeas_cert: f64,
    ) -> SqpResult {
        let Dims { m_eq, m_ineq, .. } = ws.dims;
        let kkt = if ws.x.iter().all(|v| v.is_finite()) {
            ws.kkt(self.settings.scaling_max_gradient)
        } else {
            KktResiduals::default()
        };
        let sf = ws.sf;
        let lambda_eq = (0..m_eq).map(|i| ws.lam[i] * ws.se[i] / sf).collect();
        let mu_ineq = (0..m_ineq).map(|i| ws.mu[i] * ws.si[i] / sf).collect();
        let c_eq = (0..m_eq).map(|i| ws.ce[i] / ws.se[i]).collect();
        let c_ineq = (0..m_ineq).map(|i| ws.ci[i] / ws.si[i]).collect();
        let total = t0.elapsed().as_secs_f64();
        let f = ws.f_scaled / sf;
        SqpResult {
            status,
            message,
            x: ws.x.clone(),
            f,
            lambda_eq,
            mu_ineq,
            z_lower: ws.zl.iter().map(|v| v / sf).collect(),
            z_upper: ws.zu.iter().map(|v| v / sf).collect(),
            c_eq,
            c_ineq,
            kkt,
            infeasibility_stationarity: infeas_cert,
            iterations: ws.iterations_done,
            qp_solves: stats.qp_solves,
            qp_iterations: stats.qp_iters,
            qp_predicted: stats.predicted,
            eqp_solves: stats.eqp_solves,
            dual_solves: stats.dual_solves,
            exact_hessian_iterations: stats.exact_iterations,
            evals: stats.evals,
            timings: Timings {
                total,
                evaluation: stats.t_eval,
                qp: stats.t_qp,
                other: (total - stats.t_eval - stats.t_qp).max(0.0),
            },
            hessian: ws.mode,
        }
    }
}

fn finish_invalid(ws: &Workspace, x0: &[f64], msg: String) -> SqpResult {
    let _ = ws;
    SqpResult {
        status: Status::InvalidProblem,
        message: msg,
        x: x0.to_vec(),
        f: f64::NAN,
        infeasibility_stationarity: f64::NAN,
        ..SqpResult::default()
    }
}

/// `dᵀ B d` of the QP Hessian.
fn quad_form(ws: &mut Workspace, mode: HessianMode, shift: f64) -> f64 {
    match mode {
        // `Auto` is resolved before the iterations start, `Hybrid` in each
        HessianMode::Bfgs | HessianMode::Auto | HessianMode::Hybrid => {
            let mut bd = std::mem::take(&mut ws.gl_old);
            ws.bfgs.mul(&ws.d, &mut bd);
            let v = bd.iter().zip(&ws.d).map(|(a, b)| a * b).sum();
            ws.gl_old = bd;
            v
        }
        HessianMode::Exact => {
            let h = ws.pat_h.as_ref().expect("pattern in exact mode");
            let mut v = 0.0;
            for k in 0..ws.hvals.len() {
                let (i, j) = (h.rows()[k], h.cols()[k]);
                let t = ws.hvals[k] * ws.d[i] * ws.d[j];
                v += if i == j { t } else { 2.0 * t };
            }
            v + shift * ws.d.iter().map(|a| a * a).sum::<f64>()
        }
    }
}

/// `g_aug = g + rho (J_Eᵀ c_E + J_Iᵀ (c_I on active rows) + active bound terms)`,
/// with the SOC constants when `soc` is set (the QP's augmented-Lagrangian term).
/// An active lower bound is the constraint `lb_j - x_j - d_j <= 0`, an upper one
/// `x_j + d_j - ub_j <= 0`.
fn augmented_gradient(ws: &mut Workspace, rho: f64, soc: bool) {
    ws.g_aug.copy_from_slice(&ws.g);
    if rho == 0.0 {
        return;
    }
    let (ce, ci) = if soc {
        (&ws.soc_e, &ws.soc_i)
    } else {
        (&ws.ce, &ws.ci)
    };
    let (pe, pi) = (&ws.pat_eq, &ws.pat_ineq);
    for k in 0..ws.je.len() {
        ws.g_aug[pe.cols()[k]] += rho * ws.je[k] * ce[pe.rows()[k]];
    }
    for k in 0..ws.ji.len() {
        let r = pi.rows()[k];
        if ws.active[r] {
            ws.g_aug[pi.cols()[k]] += rho * ws.ji[k] * ci[r];
        }
    }
    for j in 0..ws.g_aug.len() {
        match ws.bound_side[j] {
            -1 => ws.g_aug[j] += rho * (ws.x[j] - ws.lb[j]),
            1 => ws.g_aug[j] += rho * (ws.x[j] - ws.ub[j]),
            _ => {}
        }
    }
}

/// The ℓ1 violation that rounding alone can produce at `x`: the constraint
/// values are sums of terms of size about `|J_ik x_k|` (for the linear part),
/// each carrying a relative error of a few ulps.
fn violation_noise(ws: &Workspace) -> f64 {
    let abs_sum = |vals: &[f64], cols: &[usize]| {
        sum4(vals.len().min(cols.len()), |k| {
            (vals[k] * ws.x[cols[k]]).abs()
        })
    };
    let mut s = abs_sum(&ws.je, ws.pat_eq.cols()) + abs_sum(&ws.ji, ws.pat_ineq.cols());
    s += ws.ce.iter().map(|v| v.abs()).sum::<f64>();
    s += ws.ci.iter().map(|v| v.abs()).sum::<f64>();
    10.0 * f64::EPSILON * s
}

/// Turns the QP's multipliers into those of the QP without the augmented term.
///
/// With `½ rho ||c_A + J_A d||²` in the objective, stationarity of the QP reads
/// `H d + g + J_Aᵀ (z_A + rho (c_A + J_A d)) + ... = 0`, so the Lagrange
/// multipliers of the original problem are `z + rho (c + J d)` on the augmented
/// rows (and `z_L - rho (x + d - lb)`, `z_U + rho (x + d - ub)` on bounds).
/// They equal `z` where the augmented constraints are active at the step; where
/// one is not, the raw `z` would leave a stationarity error of `rho |c + J d|`
/// that no step removes.
fn unaugment_multipliers(ws: &mut Workspace, rho: f64) {
    ws.jacobian_times_step(false);
    for i in 0..ws.lam.len() {
        ws.lam[i] += rho * (ws.ce[i] + ws.jd_e[i]);
    }
    for i in 0..ws.mu.len() {
        if ws.active[i] {
            ws.mu[i] = (ws.mu[i] + rho * (ws.ci[i] + ws.jd_i[i])).max(0.0);
        }
    }
    for j in 0..ws.x.len() {
        let xd = ws.x[j] + ws.d[j];
        match ws.bound_side[j] {
            -1 => ws.zl[j] = (ws.zl[j] - rho * (xd - ws.lb[j])).max(0.0),
            1 => ws.zu[j] = (ws.zu[j] + rho * (xd - ws.ub[j])).max(0.0),
            _ => {}
        }
    }
}

/// The QP's Hessian and gradient: the convexified exact Hessian with the
/// augmented gradient, or the BFGS matrix with the plain one.
fn qp_objective<'a>(
    exact: bool,
    convex: &'a Option<Convexifier>,
    bfgs: &'a Bfgs,
    bfgs_packed: &'a [f64],
    g_aug: &'a [f64],
    g: &'a [f64],
) -> (HessianRef<'a>, &'a [f64]) {
    match convex {
        Some(c) if exact => (HessianRef::Csc(&c.vals), g_aug),
        Some(_) => (HessianRef::Csc(bfgs_packed), g),
        None => (HessianRef::Dense(&bfgs.b), g),
    }
}

/// Fills `ws.act` with the active set of the last QP (multipliers above
/// [`active_threshold`]; the step bound's multipliers are already zero) and
/// tells whether it is nonempty.
fn active_set(ws: &mut Workspace) -> bool {
    let thr = active_threshold(ws);
    let m = ws.mu.len();
    ws.act.clear();
    ws.act.extend((0..m).filter(|&i| ws.mu[i] > thr));
    for j in 0..ws.x.len() {
        if ws.zl[j] > thr {
            ws.act.push(m + 2 * j);
        } else if ws.zu[j] > thr {
            ws.act.push(m + 2 * j + 1);
        }
    }
    !ws.act.is_empty()
}

/// Solves the QP as the equality-constrained QP of the predicted active set
/// `ws.act` and keeps the solution (in `ws.qp`'s outputs) only if it satisfies
/// the full QP's optimality conditions: every inequality and bound of the QP
/// holds at the step and the active ones' multipliers are nonnegative. The QP
/// is convex, so such a point *is* its solution. Returns `false` (leaving
/// `ws.qp` untouched) otherwise.
fn solve_predicted(ws: &mut Workspace, tol: f64, time_limit: f64) -> bool {
    let m = ws.mu.len();
    let n = ws.x.len();
    ws.eqp_set.clear();
    ws.eqp_lb.fill(f64::NEG_INFINITY);
    ws.eqp_ub.fill(f64::INFINITY);
    for &a in &ws.act {
        if a < m {
            ws.eqp_set.push(a);
        } else if (a - m).is_multiple_of(2) {
            ws.eqp_lb[(a - m) / 2] = ws.lb[(a - m) / 2];
        } else {
            ws.eqp_ub[(a - m) / 2] = ws.ub[(a - m) / 2];
        }
    }
    let inp = QpInputs {
        data: QpData {
            lb: &ws.eqp_lb,
            ub: &ws.eqp_ub,
            ..qp_data!(ws, &ws.ce, &ws.ci)
        },
        working_set: &ws.eqp_set,
        elastic: None,
        tol,
        time_limit,
    };
    if ws.eqp.solve(&inp) != QpStatus::Solved {
        return false;
    }
    let e = &ws.eqp;
    let ymax = inf_norm(&e.lambda)
        .max(inf_norm(&e.mu))
        .max(inf_norm(&e.z_lower))
        .max(inf_norm(&e.z_upper));
    if !(ymax <= 1e5 * (1.0 + inf_norm(&ws.g))) {
        return false;
    }
    let dual_tol = 1e-8 * ymax.max(1.0);
    if e.mu
        .iter()
        .chain(&e.z_lower)
        .chain(&e.z_upper)
        .any(|&v| v < -dual_tol)
    {
        return false;
    }
    let primal_tol = (10.0 * tol).max(1e-9) * (1.0 + inf_norm(&ws.ci).max(inf_norm(&ws.ce)));
    jac_mul(
        &ws.runs_ineq,
        ws.pat_ineq.cols(),
        &ws.ji,
        &e.d,
        &mut ws.jd_i,
    );
    if (0..m).any(|i| ws.ci[i] + ws.jd_i[i] > primal_tol) {
        return false;
    }
    if (0..n).any(|j| {
        let xd = ws.x[j] + e.d[j];
        xd < ws.lbq[j] - primal_tol || xd > ws.ubq[j] + primal_tol
    }) {
        return false;
    }
    let q = &mut ws.qp;
    q.d.copy_from_slice(&e.d);
    q.lambda.copy_from_slice(&e.lambda);
    for (dst, src) in [
        (&mut q.mu, &e.mu),
        (&mut q.z_lower, &e.z_lower),
        (&mut q.z_upper, &e.z_upper),
    ] {
        for (a, b) in dst.iter_mut().zip(src) {
            *a = b.max(0.0);
        }
    }
    q.slack_eq.fill(0.0);
    q.slack_ineq.fill(0.0);
    q.iterations = e.iterations;
    true
}

/// Solves the QP (with the second-order correction's constants if `soc`) by
/// active-set iterations from the last QP's active set `ws.act` (see
/// `active_set`) and, if they reach its solution, moves it into `ws.qp`'s
/// outputs. Returns `false` (leaving `ws.qp` untouched) otherwise.
fn solve_active_set(ws: &mut Workspace, soc: bool) -> bool {
    let inp = if soc {
        qp_data!(ws, &ws.soc_e, &ws.soc_i)
    } else {
        qp_data!(ws, &ws.ce, &ws.ci)
    };
    if !ws.asqp.solve(&inp, &ws.act) {
        return false;
    }
    let (a, q) = (&ws.asqp, &mut ws.qp);
    q.d.copy_from_slice(&a.d);
    q.lambda.copy_from_slice(&a.lambda);
    q.mu.copy_from_slice(&a.mu);
    q.z_lower.copy_from_slice(&a.z_lower);
    q.z_upper.copy_from_slice(&a.z_upper);
    q.slack_eq.fill(0.0);
    q.slack_ineq.fill(0.0);
    q.iterations = 0;
    true
}

/// Solves the QP (with the second-order correction's constants if `soc`) on
/// the sparse KKT system from the last QP's active set `ws.act` (`same_matrix`:
/// with the Hessian and Jacobians of the last call) and, if the
/// active-set iterations reach its solution, moves it into `ws.qp`'s
/// outputs. Returns `false` (leaving `ws.qp` untouched) otherwise.
fn solve_sparse(ws: &mut Workspace, soc: bool, same_matrix: bool) -> bool {
    let Some(sp) = ws.sparse.as_mut() else {
        return false;
    };
    let inp = SparseQpData {
        x: &ws.x,
        lb: &ws.lbq,
        ub: &ws.ubq,
        g: &ws.g,
        c_eq: if soc { &ws.soc_e } else { &ws.ce },
        c_ineq: if soc { &ws.soc_i } else { &ws.ci },
        jac_eq: &ws.je,
        jac_ineq: &ws.ji,
        hessian: &ws.hvals,
    };
    if !sp.solve(&inp, &ws.act, same_matrix) {
        return false;
    }
    let q = &mut ws.qp;
    q.d.copy_from_slice(&sp.d);
    q.lambda.copy_from_slice(&sp.lambda);
    q.mu.copy_from_slice(&sp.mu);
    q.z_lower.copy_from_slice(&sp.z_lower);
    q.z_upper.copy_from_slice(&sp.z_upper);
    q.slack_eq.fill(0.0);
    q.slack_ineq.fill(0.0);
    q.iterations = 0;
    true
}

/// Multipliers above this count as active in the augmented term: interior-point
/// multipliers of inactive constraints are of the order of the QP tolerance.
fn active_threshold(ws: &Workspace) -> f64 {
    let ymax = inf_norm(&ws.mu).max(inf_norm(&ws.zl)).max(inf_norm(&ws.zu));
    1e-6 * ymax.max(1.0)
}

/// `true` if the QP solution violates its linearized constraints (working set)
/// or has multipliers far beyond the (scaled) gradient size.
fn qp_inconsistent(ws: &mut Workspace) -> bool {
    let qp = &ws.qp;
    let scale = 1.0 + inf_norm(&ws.g);
    let ymax = inf_norm(&qp.lambda)
        .max(inf_norm(&qp.mu))
        .max(inf_norm(&qp.z_lower))
        .max(inf_norm(&qp.z_upper));
    if !(ymax <= 1e5 * scale) {
        return true;
    }
    ws.jacobian_times_step(true);
    let tol = 1e-6 * (1.0 + inf_norm(&ws.ce).max(inf_norm(&ws.ci)));
    let bad_eq = (0..ws.ce.len()).any(|i| (ws.ce[i] + ws.jd_e[i]).abs() > tol);
    let bad_in = ws.working.iter().any(|&i| ws.ci[i] + ws.jd_i[i] > tol);
    bad_eq || bad_in
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(theta: f64, theta_lin: f64, gd: f64, dbd: f64, ymax: f64) -> StepModel {
        StepModel {
            theta,
            theta_lin,
            gd,
            dbd,
            theta_floor: 0.0,
            ymax,
        }
    }

    fn st(penalty_init: f64, penalty_max: f64) -> SqpSettings {
        SqpSettings {
            penalty_init,
            penalty_max,
            ..SqpSettings::default()
        }
    }

    #[test]
    fn penalty_rises_to_the_multipliers_or_by_half() {
        let s = st(1e-3, 1e9);
        // required 1.1 * 2 = 2.2 (the model asks for (-0.5 + 0.5) / 0.9 = 0)
        assert_eq!(
            update_penalty(1.0, &model(1.0, 0.0, -0.5, 1.0, 2.0), false, &s),
            2.2
        );
        // required 2.2 but at least 1.5 * nu = 3
        assert_eq!(
            update_penalty(2.0, &model(1.0, 0.0, -0.5, 1.0, 2.0), false, &s),
            3.0
        );
        // the model's requirement (1 + 0.5 * 0.8) / (0.9 * 0.5) = 28 / 9
        let nu = update_penalty(1.0, &model(1.0, 0.5, 1.0, 0.8, 0.0), false, &s);
        assert!((nu - 28.0 / 9.0).abs() <= 4e-15, "{nu}");
    }

    #[test]
    fn penalty_comes_down_halfway_not_below_its_initial_value() {
        // required max(1.1 * 1, 0.9 / 0.9) = 1.1: halfway from 10 is 5.55
        let m = model(1.0, 0.0, 0.9, 0.0, 1.0);
        let nu = update_penalty(10.0, &m, false, &st(1e-3, 1e9));
        assert!((nu - 5.55).abs() <= 1e-15, "{nu}");
        assert_eq!(update_penalty(10.0, &m, false, &st(7.0, 1e9)), 7.0);
        // no decrease of the violation predicted: the multipliers alone
        let nu = update_penalty(1.0, &model(0.0, 0.0, 5.0, 0.0, 1.0), false, &st(1e-3, 1e9));
        assert!((nu - 1.5).abs() <= 1e-15, "{nu}");
    }

    #[test]
    fn elastic_penalty_grows_tenfold_while_the_step_leaves_violation() {
        let s = st(1e-3, 50.0);
        // the step leaves half of the violation
        assert_eq!(
            update_penalty(1.0, &model(1.0, 0.5, 0.0, 0.0, 0.0), true, &s),
            10.0
        );
        assert_eq!(
            update_penalty(10.0, &model(1.0, 0.5, 0.0, 0.0, 0.0), true, &s),
            50.0
        );
        // it removes 95 % of it: unchanged
        assert_eq!(
            update_penalty(1.0, &model(1.0, 0.05, 0.0, 0.0, 9.0), true, &s),
            1.0
        );
    }

    #[test]
    fn step_bound_follows_the_accepted_step() {
        let inf = f64::INFINITY;
        // a shortened step bounds the next one by its length
        assert_eq!(next_step_bound(inf, 2.0, 0.25, false), 0.5);
        assert_eq!(next_step_bound(3.0, 2.0, 0.25, false), 0.5);
        // ... unless that is at the rounding level
        assert_eq!(next_step_bound(inf, 1e-6, 0.5, false), inf);
        // a full step that reaches a tenth of the bound doubles it
        assert_eq!(next_step_bound(0.5, 0.05, 1.0, false), 1.0);
        // one that does not drops it
        assert_eq!(next_step_bound(0.5, 0.04, 1.0, false), inf);
        // a second-order correction's step counts as a full one
        assert_eq!(next_step_bound(0.5, 0.2, 0.5, true), 1.0);
        assert_eq!(next_step_bound(inf, 0.2, 0.5, true), inf);
        assert_eq!(next_step_bound(inf, 0.2, 1.0, false), inf);
    }

    #[test]
    fn termination_needs_all_three_residuals() {
        let s = SqpSettings {
            tol: 1e-6,
            tol_feasibility: 1e-7,
            tol_complementarity: 1e-8,
            ..SqpSettings::default()
        };
        let k = |stationarity, feasibility, complementarity| KktResiduals {
            stationarity,
            feasibility,
            complementarity,
            feasibility_unscaled: 1.0,
        };
        assert!(kkt_converged(&k(1e-6, 1e-7, 1e-8), &s));
        assert!(!kkt_converged(&k(2e-6, 0.0, 0.0), &s));
        assert!(!kkt_converged(&k(0.0, 2e-7, 0.0), &s));
        assert!(!kkt_converged(&k(0.0, 0.0, 2e-8), &s));
        assert!(!kkt_converged(&k(f64::NAN, 0.0, 0.0), &s));
        assert_eq!(kkt_max(&k(1.0, 3.0, 2.0)), 3.0);
    }

    /// A workspace of two variables and three inequalities with the dense
    /// Jacobian `ji` (row-major) at `ci`, the QP step `d` and the working set
    /// `working`.
    fn inequality_workspace(
        ji: [f64; 6],
        ci: [f64; 3],
        d: [f64; 2],
        working: &[usize],
    ) -> Workspace {
        let dims = Dims {
            n: 2,
            m_eq: 0,
            m_ineq: 3,
        };
        let mut ws = Workspace::new(
            dims,
            Pattern::empty(),
            Pattern::dense(3, 2),
            None,
            HessianMode::Bfgs,
            false,
        );
        ws.ji.copy_from_slice(&ji);
        ws.ci.copy_from_slice(&ci);
        ws.qp.d.copy_from_slice(&d);
        ws.working.extend_from_slice(working);
        ws
    }

    #[test]
    fn the_safeguard_adds_the_omitted_inequalities_the_step_violates() {
        // J d = (2, 1, 0.5), c + J d = (1, 0.5, -2.5)
        let mut ws = inequality_workspace(
            [1.0, 0.0, 0.5, 0.0, 0.0, -0.5],
            [-1.0, -0.5, -3.0],
            [2.0, -1.0],
            &[1],
        );
        ws.qp_step_inequalities();
        assert_eq!(ws.jd_i, [2.0, 1.0, 0.5]);
        // row 0 is omitted and violated: it joins; row 1 was there; row 2 holds
        assert!(ws.add_violated_omitted());
        assert_eq!(ws.working, [1, 0]);
        ws.working.sort_unstable();
        assert!(!ws.add_violated_omitted());
        assert_eq!(ws.working, [0, 1]);
    }

    #[test]
    fn the_augmented_term_releases_what_the_step_leaves_inactive() {
        // J d = (-1, 0, 1), c + J d = (0, -0.5, -2)
        let mut ws = inequality_workspace(
            [1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            [1.0, -0.5, -3.0],
            [-1.0, 1.0],
            &[0, 1, 2],
        );
        ws.active.copy_from_slice(&[true, true, false]);
        ws.qp.mu.copy_from_slice(&[1.0, 0.0, 0.0]);
        // row 1 is left inactive by the step; row 0 stays on its boundary
        assert!(ws.release_augmented(1e-8, 0.0));
        assert_eq!(ws.jd_i, [-1.0, 0.0, 1.0]);
        assert_eq!(ws.active, [true, false, false]);
        assert!(!ws.release_augmented(1e-8, 0.0));
        // on its boundary with a negative un-augmented multiplier it leaves too
        ws.qp.mu[0] = -0.5;
        assert!(ws.release_augmented(1e-8, 1.0));
        assert_eq!(ws.active, [false, false, false]);
    }

    #[test]
    fn subproblem_tags_are_the_logs() {
        assert_eq!(Subproblem::ActiveSet.tag(), "as");
        assert_eq!(Subproblem::Full.tag(), "ok");
        assert_eq!(Subproblem::Elastic.tag(), "el");
    }
}

//! The SQP algorithm (line search on the ℓ1 exact-penalty merit function).
//!
//! See the [module documentation](super) for the algorithm and its choices.

use std::io::Write;
use std::time::Instant;

use super::active_set::{ActiveSetQp, QpOutcome, sparse_dot, sum4};
use super::hessian::{Bfgs, Convexifier, dense_pattern};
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

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

pub(super) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, &b| a.max(b.abs()))
}

/// ℓ1 violation `Σ|c_E| + Σ max(0, c_I)`.
fn violation_l1(ce: &[f64], ci: &[f64]) -> f64 {
    ce.iter().map(|v| v.abs()).sum::<f64>() + ci.iter().map(|v| v.max(0.0)).sum::<f64>()
}

/// Max violation.
fn violation_inf(ce: &[f64], ci: &[f64]) -> f64 {
    ce.iter()
        .map(|v| v.abs())
        .chain(ci.iter().map(|v| v.max(0.0)))
        .fold(0.0, f64::max)
}

/// A triplet pattern as runs of consecutive entries in one row: `(row, range)`.
/// Trajectory NLPs list their entries row by row, so a run is a whole row and
/// the products below load each row's multiplier or result once (and skip a
/// row whose multiplier is zero: most inequalities' are).
struct RowRuns(Vec<(usize, std::ops::Range<usize>)>);

impl RowRuns {
    fn new(rows: &[usize]) -> Self {
        let mut runs: Vec<(usize, std::ops::Range<usize>)> = Vec::new();
        for (k, &r) in rows.iter().enumerate() {
            match runs.last_mut() {
                Some((last, range)) if *last == r => range.end = k + 1,
                _ => runs.push((r, k..k + 1)),
            }
        }
        Self(runs)
    }
}

/// `out = J v` for a triplet matrix.
fn jac_mul(runs: &RowRuns, cols: &[usize], vals: &[f64], v: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for (r, range) in &runs.0 {
        out[*r] += sparse_dot(&cols[range.clone()], &vals[range.clone()], v);
    }
}

/// `out += Jᵀ y` for a triplet matrix.
fn jac_tmul_add(runs: &RowRuns, cols: &[usize], vals: &[f64], y: &[f64], out: &mut [f64]) {
    for (r, range) in &runs.0 {
        let yr = y[*r];
        if yr != 0.0 {
            for (&j, &x) in cols[range.clone()].iter().zip(&vals[range.clone()]) {
                out[j] += x * yr;
            }
        }
    }
}

fn scale_rows(runs: &RowRuns, vals: &mut [f64], s: &[f64]) {
    for (r, range) in &runs.0 {
        let sr = s[*r];
        for x in &mut vals[range.clone()] {
            *x *= sr;
        }
    }
}

fn scale_vec(v: &mut [f64], s: &[f64]) {
    for (a, b) in v.iter_mut().zip(s) {
        *a *= b;
    }
}

fn clip(x: &mut [f64], lb: &[f64], ub: &[f64]) {
    for i in 0..x.len() {
        x[i] = x[i].max(lb[i]).min(ub[i]);
    }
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

    #[allow(clippy::too_many_lines)]
    fn iterate(
        &mut self,
        problem: &mut dyn NlpProblem,
        ws: &mut Workspace,
        x0: &[f64],
        warm: Option<(&[f64], &[f64])>,
        t0: Instant,
        reused_ws: bool,
    ) -> SqpResult {
        // the settings with the workspace's resolved Hessian mode (never `Auto`)
        let mut st = self.settings.clone();
        // (in hybrid mode, each iteration's: BFGS or exact)
        let hybrid = ws.mode == HessianMode::Hybrid;
        st.hessian = if hybrid { HessianMode::Bfgs } else { ws.mode };
        ws.exact_now = st.hessian == HessianMode::Exact;
        // hybrid mode: BFGS iterations in a row with a full step and the
        // previous one's active set (the last QP's is `settled_set`)
        let mut settled = 0usize;
        let mut settled_set: Vec<usize> = Vec::new();
        let mut settle_required = HYBRID_SETTLED;
        let Dims { n, m_eq, m_ineq } = ws.dims;
        let mut stats = Stats::default();
        ws.sf = 1.0;
        ws.se.fill(1.0);
        ws.si.fill(1.0);
        ws.lam.fill(0.0);
        ws.mu.fill(0.0);
        ws.zl.fill(0.0);
        ws.zu.fill(0.0);
        ws.qp.reuse = st.qp_reuse;
        ws.qp.equilibrate = st.qp_equilibrate;
        ws.qp.max_iter = st.qp_max_iter;
        ws.eqp.reuse = st.qp_reuse;
        ws.eqp.equilibrate = st.qp_equilibrate;
        ws.eqp.max_iter = st.qp_max_iter;
        ws.act.clear();

        // bounds
        {
            let (lb, ub) = (&mut ws.lb, &mut ws.ub);
            lb.fill(f64::NEG_INFINITY);
            ub.fill(f64::INFINITY);
            problem.bounds(lb, ub);
        }
        for j in 0..n {
            let (l, u) = (ws.lb[j], ws.ub[j]);
            if l.is_nan() || u.is_nan() || l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
                return finish_invalid(
                    ws,
                    x0,
                    format!("bounds: lb[{j}] = {l}, ub[{j}] = {u} is not a valid interval"),
                );
            }
        }
        ws.qp.invalidate();
        ws.eqp.invalidate();
        ws.x.copy_from_slice(x0);
        clip(&mut ws.x, &ws.lb, &ws.ub);

        let mut f = f64::NAN;
        let mut iter = 0usize;
        macro_rules! bail {
            ($status:expr, $msg:expr) => {{
                let msg: String = $msg;
                ws.f_scaled = f;
                ws.iterations_done = iter;
                return self.finish(ws, &mut stats, t0, $status, msg, f64::NAN);
            }};
        }
        macro_rules! tryeval {
            ($e:expr) => {
                if let Err(m) = $e {
                    bail!(Status::UserAbort, m);
                }
            };
        }

        // initial evaluation (unscaled) and scaling
        f = match stats.f(problem, &ws.x) {
            Ok(v) => v,
            Err(m) => bail!(Status::UserAbort, m),
        };
        tryeval!(stats.c(problem, &ws.x, &mut ws.ce, &mut ws.ci));
        tryeval!(stats.g(problem, &ws.x, &mut ws.g));
        tryeval!(stats.j(problem, &ws.x, &mut ws.je, &mut ws.ji));
        if !f.is_finite() || !all_finite(&ws.ce) || !all_finite(&ws.ci) {
            bail!(
                Status::NumericalError,
                "non-finite function values at x0".into()
            );
        }
        if !all_finite(&ws.g) || !all_finite(&ws.je) || !all_finite(&ws.ji) {
            bail!(
                Status::NumericalError,
                "non-finite derivatives at x0".into()
            );
        }
        let smax = st.scaling_max_gradient;
        let smin = st.scaling_min_factor;
        ws.sf = (smax / inf_norm(&ws.g).max(1e-300)).clamp(smin, 1.0);
        ws.se.fill(0.0);
        for k in 0..ws.je.len() {
            let r = ws.pat_eq.rows()[k];
            ws.se[r] = ws.se[r].max(ws.je[k].abs());
        }
        for v in ws.se.iter_mut() {
            *v = (smax / v.max(1e-300)).clamp(smin, 1.0);
        }
        ws.si.fill(0.0);
        for k in 0..ws.ji.len() {
            let r = ws.pat_ineq.rows()[k];
            ws.si[r] = ws.si[r].max(ws.ji[k].abs());
        }
        for v in ws.si.iter_mut() {
            *v = (smax / v.max(1e-300)).clamp(smin, 1.0);
        }
        f *= ws.sf;
        for v in ws.g.iter_mut() {
            *v *= ws.sf;
        }
        scale_vec(&mut ws.ce, &ws.se);
        scale_vec(&mut ws.ci, &ws.si);
        scale_rows(&ws.runs_eq, &mut ws.je, &ws.se);
        scale_rows(&ws.runs_ineq, &mut ws.ji, &ws.si);

        // multipliers (scaled)
        ws.zl.fill(0.0);
        ws.zu.fill(0.0);
        match warm {
            Some((l, m)) => {
                for i in 0..m_eq {
                    ws.lam[i] = l[i] * ws.sf / ws.se[i];
                }
                for i in 0..m_ineq {
                    ws.mu[i] = (m[i] * ws.sf / ws.si[i]).max(0.0);
                }
                if !all_finite(&ws.lam) || !all_finite(&ws.mu) {
                    ws.lam.fill(0.0);
                    ws.mu.fill(0.0);
                }
            }
            None => {
                ws.lam.fill(0.0);
                ws.mu.fill(0.0);
            }
        }
        if ws.bfgs.n > 0 && !(reused_ws && st.warm_start_hessian && warm.is_some()) {
            ws.bfgs.reset(1.0);
        }
        if let Some(c) = ws.convex.as_mut() {
            c.last_shift = 0.0;
            c.last_rho = 0.0;
        }
        let mut allow_rho = true;

        let mut nu = st
            .penalty_init
            .max(1.1 * inf_norm(&ws.lam).max(inf_norm(&ws.mu)));
        let mut d_prev = if warm.is_some() { 0.0 } else { f64::INFINITY };
        let mut qp_tol = st.qp_tol_loose;
        let mut acceptable_count = 0usize;
        let mut bfgs_fresh_retry = false;
        // consecutive steps at the rounding level of x, and whether BFGS was
        // reset for them
        let mut stalled = 0usize;
        let mut stall_reset = false;
        let mut last_alpha;
        // step bound (module docs): `||d_j|| <= bound max(1, |x_j|)`
        let mut bound = f64::INFINITY;

        self.log(format_args!(
            "iter    objective    inf_pr   inf_du    ||d||     alpha     merit       nu   qp  qp_it  ws   rho_aug    delta  n_act    bound"
        ));

        loop {
            // ---- time / iteration limits
            let elapsed = t0.elapsed().as_secs_f64();
            if elapsed >= st.max_time {
                bail!(
                    Status::MaxTime,
                    format!("wall time {elapsed:.3e} s reached max_time")
                );
            }
            if iter >= st.max_iter {
                bail!(Status::MaxIterations, format!("{iter} iterations"));
            }
            if st.interrupt.is_raised() {
                bail!(
                    Status::Interrupted,
                    format!("interrupted after {iter} iterations")
                );
            }

            // ---- Hessian for this QP
            let mut shift = 0.0;
            let mut rho_aug = 0.0;
            let mut sparse_step = false;
            if hybrid {
                ws.exact_now = settled >= settle_required;
                st.hessian = if ws.exact_now {
                    HessianMode::Exact
                } else {
                    HessianMode::Bfgs
                };
                if !ws.exact_now {
                    // the upper triangle by columns: the convexifier's dense pattern
                    let mut k = 0;
                    for j in 0..n {
                        ws.bfgs_packed[k..=k + j].copy_from_slice(&ws.bfgs.b[j * n..=j * n + j]);
                        k += j + 1;
                    }
                }
            }
            if st.hessian == HessianMode::Exact {
                // the callback takes multipliers of the unscaled constraints: lambda_i s_i
                for i in 0..m_eq {
                    ws.jd_e[i] = ws.lam[i] * ws.se[i];
                }
                for i in 0..m_ineq {
                    ws.jd_i[i] = ws.mu[i] * ws.si[i];
                }
                let t = Instant::now();
                let r = problem.hessian_values(&ws.x, ws.sf, &ws.jd_e, &ws.jd_i, &mut ws.hvals);
                stats.t_eval += t.elapsed().as_secs_f64();
                stats.evals.hessian += 1;
                tryeval!(r.map_err(abort_msg));
                // The augmented term covers the constraints the last QP found
                // active. Interior-point multipliers of inactive constraints are
                // small but never zero, hence the relative threshold. Active
                // bounds belong to it as much as inequalities: with controls at
                // their bounds (bang-bang arcs) the Hessian reduced to the null
                // space of the other active gradients alone is indefinite, and no
                // `rho` would convexify it.
                let thr = active_threshold(ws);
                for i in 0..m_ineq {
                    ws.active[i] = ws.mu[i] > thr;
                }
                for j in 0..n {
                    ws.bound_side[j] = if ws.zl[j] > thr {
                        -1
                    } else if ws.zu[j] > thr {
                        1
                    } else {
                        0
                    };
                }
                // the sparse KKT system from the last QP's active set first:
                // with the right inertia its step is the Newton step, and
                // nothing is convexified
                if ws.sparse.is_some() && iter > 0 && active_set(ws) {
                    let t = Instant::now();
                    sparse_step = solve_sparse(ws, false, false);
                    let sp = ws.sparse.as_ref().expect("sparse QP");
                    stats.eqp_solves += sp.iterations;
                    stats.t_qp += t.elapsed().as_secs_f64();
                    stats.qp_solves += 1;
                    if sparse_step {
                        shift = sp.delta_w;
                    }
                }
            }
            if st.hessian == HessianMode::Exact && !sparse_step {
                let conv = ws.convex.as_mut().expect("convexifier in exact mode");
                let mut res = conv.convexify(
                    &ws.hvals,
                    &ws.je,
                    &ws.ji,
                    &ws.active,
                    &ws.bound_side,
                    allow_rho,
                );
                if res.is_none() {
                    // non-finite Hessian: fall back to a scaled identity
                    ws.hvals.fill(0.0);
                    res = conv.convexify(
                        &ws.hvals,
                        &ws.je,
                        &ws.ji,
                        &ws.active,
                        &ws.bound_side,
                        false,
                    );
                }
                let (r_aug, delta) = res.unwrap_or((0.0, 1.0));
                rho_aug = r_aug;
                shift = delta;
                augmented_gradient(ws, rho_aug, false);
            }

            // ---- working set
            ws.working.clear();
            if st.working_set && m_ineq > 0 {
                ws.row_norm1.fill(0.0);
                for (r, range) in &ws.runs_ineq.0 {
                    ws.row_norm1[*r] += ws.ji[range.clone()].iter().map(|v| v.abs()).sum::<f64>();
                }
                let reach = st.working_set_factor * d_prev;
                let thr = active_threshold(ws);
                for i in 0..m_ineq {
                    let keep = ws.mu[i] > thr
                        || !reach.is_finite()
                        || ws.ci[i] + reach * ws.row_norm1[i] + 1e-6 >= 0.0;
                    if keep {
                        ws.working.push(i);
                    }
                }
            } else {
                ws.working.extend(0..m_ineq);
            }

            // ---- the QP's bounds: the variable bounds within the step bound
            for j in 0..n {
                let r = bound * ws.x[j].abs().max(1.0);
                ws.lbq[j] = ws.lb[j].max(ws.x[j] - r);
                ws.ubq[j] = ws.ub[j].min(ws.x[j] + r);
            }

            // ---- active-set prediction: the last QP's active set as equalities
            let mut predicted = false;
            // the dual method's proof that this QP is infeasible spares
            // Clarabel's (once: a QP without the step bound is another)
            let mut proved_infeasible = false;
            // (the dense iterations also start from nothing: the first QP's
            // active set is often a few constraints from the empty one)
            let has_set = st.active_set_prediction && active_set(ws);
            if sparse_step {
                predicted = true;
                stats.predicted += 1;
            } else if st.active_set_prediction && (ws.asqp.is_dense() || iter > 0 && has_set) {
                let remaining = st.max_time - t0.elapsed().as_secs_f64();
                let t = Instant::now();
                if ws.asqp.is_dense() {
                    predicted = solve_active_set(ws, false);
                    proved_infeasible = ws.asqp.outcome == QpOutcome::Infeasible;
                    stats.eqp_solves += ws.asqp.solves;
                    stats.dual_solves += ws.asqp.dual_solves;
                } else {
                    predicted = solve_predicted(ws, qp_tol, remaining);
                    stats.eqp_solves += 1;
                    stats.qp_iters += ws.eqp.iterations as usize;
                }
                stats.t_qp += t.elapsed().as_secs_f64();
                stats.qp_solves += 1;
                if predicted {
                    stats.predicted += 1;
                }
            }

            // ---- QP solve (with working-set repair, elastic fallback, Hessian reset)
            let mut elastic: Option<f64> = None;
            let mut qp_status;
            let mut aug_passes = 0;
            loop {
                if predicted {
                    // the predicted active set's solution is the QP's
                    break;
                }
                let mut repairs = 0;
                let mut resets = 0;
                loop {
                    let remaining = st.max_time - t0.elapsed().as_secs_f64();
                    let wset: &[usize] = if elastic.is_some() {
                        &ws.all_ineq
                    } else {
                        &ws.working
                    };
                    let inp = QpInputs {
                        data: qp_data!(ws, &ws.ce, &ws.ci),
                        working_set: wset,
                        elastic,
                        tol: qp_tol,
                        time_limit: remaining,
                    };
                    if proved_infeasible && elastic.is_none() {
                        proved_infeasible = false;
                        qp_status = QpStatus::Infeasible;
                    } else {
                        let t = Instant::now();
                        qp_status = ws.qp.solve(&inp);
                        stats.t_qp += t.elapsed().as_secs_f64();
                        stats.qp_solves += 1;
                        stats.qp_iters += ws.qp.iterations as usize;
                    }
                    match qp_status {
                        QpStatus::Solved => {
                            if elastic.is_none() && qp_inconsistent(ws) {
                                // an "optimal" QP whose step misses its own constraints, or
                                // with exploding multipliers, is an infeasible QP in disguise
                                if bound.is_finite() {
                                    bound = f64::INFINITY;
                                    ws.drop_step_bound();
                                } else {
                                    elastic = Some(nu);
                                }
                                continue;
                            }
                            if elastic.is_some() || ws.working.len() == m_ineq {
                                break;
                            }
                            // safeguard: omitted constraints violated by the linearization
                            jac_mul(
                                &ws.runs_ineq,
                                ws.pat_ineq.cols(),
                                &ws.ji,
                                &ws.qp.d,
                                &mut ws.jd_i,
                            );
                            let before = ws.working.len();
                            let mut added = false;
                            let mut j = 0;
                            for i in 0..m_ineq {
                                let in_ws = j < before && ws.working[j] == i;
                                if in_ws {
                                    j += 1;
                                    continue;
                                }
                                if ws.ci[i] + ws.jd_i[i] > -1e-9 {
                                    ws.working.push(i);
                                    added = true;
                                }
                            }
                            if !added || repairs >= 5 {
                                if added {
                                    // give up predicting: all constraints
                                    ws.working.clear();
                                    ws.working.extend(0..m_ineq);
                                    repairs += 1;
                                    continue;
                                }
                                break;
                            }
                            ws.working.sort_unstable();
                            repairs += 1;
                        }
                        QpStatus::Infeasible => {
                            if elastic.is_some() {
                                // elastic QP is always feasible: numerical trouble
                                qp_status = QpStatus::Failed;
                            } else if bound.is_finite() {
                                // the step bound, not the linearization, is at fault
                                bound = f64::INFINITY;
                                ws.drop_step_bound();
                                continue;
                            } else {
                                elastic = Some(nu);
                                continue;
                            }
                        }
                        QpStatus::Failed => {}
                    }
                    if qp_status == QpStatus::Failed {
                        if resets == 0 && elastic.is_none() {
                            elastic = Some(nu);
                            resets += 1;
                            continue;
                        }
                        if resets <= 1 && st.hessian == HessianMode::Bfgs && ws.bfgs.updates > 0 {
                            ws.bfgs.reset(1.0);
                            resets += 2;
                            elastic = None;
                            continue;
                        }
                        if resets <= 1 && st.hessian == HessianMode::Exact {
                            let add = shift.max(1e-4) * 100.0;
                            shift += add;
                            if let Some(c) = ws.convex.as_mut() {
                                c.add_diagonal(add);
                            }
                            resets += 2;
                            elastic = None;
                            continue;
                        }
                        bail!(
                            Status::NumericalError,
                            "the QP subproblem could not be solved".into()
                        );
                    }
                    break;
                }

                // the augmented term must vanish at the QP solution: drop inequalities
                // that the step leaves inactive and solve again
                if rho_aug > 0.0 && elastic.is_none() && aug_passes < 3 {
                    jac_mul(
                        &ws.runs_ineq,
                        ws.pat_ineq.cols(),
                        &ws.ji,
                        &ws.qp.d,
                        &mut ws.jd_i,
                    );
                    // an interior-point solution keeps active constraints within
                    // about its tolerance of the boundary
                    // about its tolerance of the boundary; a member whose multiplier
                    // in the un-augmented QP (see `unaugment_multipliers`) is
                    // negative wants to leave the active set
                    let slack = (100.0 * qp_tol).max(1e-8);
                    let mut changed = false;
                    for i in 0..m_ineq {
                        let r = ws.ci[i] + ws.jd_i[i];
                        if ws.active[i] && (r < -slack || ws.qp.mu[i] + rho_aug * r < 0.0) {
                            ws.active[i] = false;
                            changed = true;
                        }
                    }
                    for j in 0..n {
                        let xd = ws.x[j] + ws.qp.d[j];
                        let off = match ws.bound_side[j] {
                            -1 => {
                                xd - ws.lb[j] > slack
                                    || ws.qp.z_lower[j] - rho_aug * (xd - ws.lb[j]) < 0.0
                            }
                            1 => {
                                ws.ub[j] - xd > slack
                                    || ws.qp.z_upper[j] + rho_aug * (xd - ws.ub[j]) < 0.0
                            }
                            _ => false,
                        };
                        if off {
                            ws.bound_side[j] = 0;
                            changed = true;
                        }
                    }
                    if changed {
                        aug_passes += 1;
                        let conv = ws.convex.as_mut().expect("convexifier in exact mode");
                        let (r_aug, delta) = conv
                            .convexify(
                                &ws.hvals,
                                &ws.je,
                                &ws.ji,
                                &ws.active,
                                &ws.bound_side,
                                allow_rho,
                            )
                            .unwrap_or((0.0, 1.0));
                        rho_aug = r_aug;
                        shift = delta;
                        augmented_gradient(ws, rho_aug, false);
                        continue;
                    }
                }
                break;
            }

            // ---- multipliers from the QP
            ws.d.copy_from_slice(&ws.qp.d);
            ws.lam.copy_from_slice(&ws.qp.lambda);
            ws.mu.copy_from_slice(&ws.qp.mu);
            ws.zl.copy_from_slice(&ws.qp.z_lower);
            ws.zu.copy_from_slice(&ws.qp.z_upper);
            if rho_aug > 0.0 && elastic.is_none() {
                unaugment_multipliers(ws, rho_aug);
            }
            // the step bound's multipliers are not those of the problem's bounds
            for j in 0..n {
                if ws.lbq[j] > ws.lb[j] {
                    ws.zl[j] = 0.0;
                }
                if ws.ubq[j] < ws.ub[j] {
                    ws.zu[j] = 0.0;
                }
            }
            let dnorm = inf_norm(&ws.d);

            // ---- convergence test at x with the QP multipliers
            let kkt = ws.kkt(smax);
            let err = kkt_max(&kkt);
            let converged = kkt.stationarity <= st.tol
                && kkt.feasibility <= st.tol_feasibility
                && kkt.complementarity <= st.tol_complementarity;
            if converged && elastic.is_none() {
                self.log(format_args!(
                    "{iter:4} {:+.6e} {:.2e} {:.2e} {dnorm:.2e}         -             -          -  {:>3} {:>5}",
                    f / ws.sf,
                    kkt.feasibility,
                    kkt.stationarity,
                    qp_tag(elastic, predicted),
                    ws.qp.iterations,
                ));
                bail!(Status::Solved, String::new());
            }
            let acceptable = err <= st.acceptable_tol && elastic.is_none();
            if acceptable {
                acceptable_count += 1;
                if acceptable_count >= st.acceptable_iter {
                    bail!(
                        Status::SolvedAcceptable,
                        format!("acceptable tolerance met for {acceptable_count} iterations")
                    );
                }
            } else {
                acceptable_count = 0;
            }
            // tighten the QP as the KKT error decreases
            let new_tol = (0.01 * err).clamp(st.qp_tol_tight, st.qp_tol_loose);
            // ---- linearized violation and penalty update
            ws.jacobian_times_step(false);
            let theta = violation_l1(&ws.ce, &ws.ci);
            let mut theta_lin = 0.0;
            for i in 0..m_eq {
                theta_lin += (ws.ce[i] + ws.jd_e[i]).abs();
            }
            for i in 0..m_ineq {
                theta_lin += (ws.ci[i] + ws.jd_i[i]).max(0.0);
            }
            let gd: f64 = ws.g.iter().zip(&ws.d).map(|(a, b)| a * b).sum();
            let theta_floor = violation_noise(ws);
            let dbd = quad_form(ws, st.hessian, shift);
            let ymax = inf_norm(&ws.lam).max(inf_norm(&ws.mu));
            if rho_aug > 0.0 && gd + nu.max(1.1 * ymax) * (theta_lin - theta) >= 0.0 {
                // the augmented exact-Hessian step is no descent direction for the
                // merit function: redo the iteration with the pure diagonal shift
                allow_rho = false;
                self.log(format_args!(
                    "{iter:4} redo: the augmented step is no descent direction; pure shift"
                ));
                continue;
            }
            if elastic.is_some() {
                // the linearization is inconsistent: raise the penalty (steering the
                // iterates towards feasibility) unless the step already removes most
                // of the violation
                if theta_lin > 0.1 * theta {
                    nu = (10.0 * nu).min(st.penalty_max);
                }
            } else {
                let mut need = 1.1 * ymax;
                let dec = theta - theta_lin;
                if dec > 1e-12 * (1.0 + theta) {
                    need = need.max((gd + 0.5 * dbd) / (0.9 * dec));
                }
                if need > nu {
                    nu = need.max(1.5 * nu);
                } else {
                    // Powell's rule: down halfway toward what is required (module docs)
                    nu = need.max(0.5 * (nu + need)).max(st.penalty_init);
                }
            }

            // ---- infeasibility detection
            let xnorm = inf_norm(&ws.x);
            if elastic.is_some() && kkt.feasibility > st.tol_feasibility {
                // certificate: stationarity of the l1 violation with the elastic
                // multipliers normalized to ||y||_inf = 1 (those of violated
                // constraints sit at the penalty, the largest value)
                let mut r = std::mem::take(&mut ws.gl_old);
                r.fill(0.0);
                jac_tmul_add(&ws.runs_eq, ws.pat_eq.cols(), &ws.je, &ws.lam, &mut r);
                jac_tmul_add(&ws.runs_ineq, ws.pat_ineq.cols(), &ws.ji, &ws.mu, &mut r);
                for j in 0..n {
                    r[j] += ws.zu[j] - ws.zl[j];
                }
                let ysc = ymax.max(inf_norm(&ws.zl)).max(inf_norm(&ws.zu)).max(1e-300);
                let infeas_cert = inf_norm(&r) / ysc;
                ws.gl_old = r;
                let small_step = dnorm <= 1e-9 * (1.0 + xnorm);
                if small_step || (nu >= st.penalty_max && infeas_cert <= st.tol) {
                    ws.f_scaled = f;
                    ws.iterations_done = iter;
                    return self.finish(
                        ws,
                        &mut stats,
                        t0,
                        Status::LocallyInfeasible,
                        format!(
                            "stationary point of the constraint violation (max {:.3e})",
                            kkt.feasibility
                        ),
                        infeas_cert,
                    );
                }
            }

            // ---- line search on phi = f + nu * theta
            let phi = f + nu * theta;
            let dphi = gd + nu * (theta_lin - theta);
            if dphi >= 0.0 && qp_tol > st.qp_tol_tight && elastic.is_none() {
                // An exact QP step is a descent direction of the merit function;
                // an inexact one need not be (the interior-point iterate stays
                // about its tolerance off the active bounds): solve it exactly.
                qp_tol = (1e-2 * qp_tol).max(st.qp_tol_tight);
                self.log(format_args!(
                    "{iter:4} redo: the QP step is no descent direction; QP tolerance {qp_tol:.1e}"
                ));
                continue;
            }
            let dphi = if dphi < 0.0 {
                dphi
            } else {
                -0.5 * dbd.max(1e-16)
            };
            let mut alpha = 1.0;
            let mut accepted = false;
            let mut ft = f;
            let mut phit = phi;
            let mut tried_soc = false;
            let mut use_soc = false;
            let mut newton_rejected = false;
            // corrections tried, and the violation at the last one's base point
            let mut socs = 0usize;
            let mut theta_soc = f64::INFINITY;
            while alpha >= st.min_step {
                if hybrid && ws.exact_now && alpha < 1.0 {
                    // the Newton step (and its correction) rejected in full
                    newton_rejected = true;
                    break;
                }
                let dir: &[f64] = if use_soc { &ws.d_soc } else { &ws.d };
                for j in 0..n {
                    ws.xt[j] = ws.x[j] + alpha * dir[j];
                }
                clip(&mut ws.xt, &ws.lb, &ws.ub);
                let fv = match stats.f(problem, &ws.xt) {
                    Ok(v) => v * ws.sf,
                    Err(m) => bail!(Status::UserAbort, m),
                };
                tryeval!(stats.c(problem, &ws.xt, &mut ws.cet, &mut ws.cit));
                scale_vec(&mut ws.cet, &ws.se);
                scale_vec(&mut ws.cit, &ws.si);
                let finite = fv.is_finite() && all_finite(&ws.cet) && all_finite(&ws.cit);
                let thetat = if finite {
                    violation_l1(&ws.cet, &ws.cit)
                } else {
                    f64::INFINITY
                };
                phit = fv + nu * thetat;
                // A predicted decrease at the rounding level of phi cannot be
                // verified: accept such tiny steps (as IPOPT does) unless the
                // violation grows.
                let tiny = alpha == 1.0
                    && !use_soc
                    && -dphi <= 1e3 * f64::EPSILON * phi.abs().max(1.0)
                    && thetat <= theta.max(st.tol_feasibility);
                // The Armijo comparison allows for the rounding error of phi
                // (IPOPT's `Compare_le`): near the solution the predicted
                // decrease of a full step is a few ulps of phi.
                let rounding = 10.0 * f64::EPSILON * phi.abs();
                // Both points feasible to the rounding error of the constraint
                // values: the violation term is noise (amplified by nu), so the
                // objective alone decides.
                let noise_only = theta <= theta_floor && thetat <= theta_floor && gd < 0.0;
                let armijo_ok = if noise_only {
                    fv <= f + st.armijo * alpha * gd + 10.0 * f64::EPSILON * f.abs()
                } else {
                    phit <= phi + st.armijo * alpha * dphi + rounding
                };
                if finite && (tiny || armijo_ok) {
                    // derivatives at the trial point; non-finite ones count as a failed trial
                    tryeval!(stats.g(problem, &ws.xt, &mut ws.gt));
                    tryeval!(stats.j(problem, &ws.xt, &mut ws.jet, &mut ws.jit));
                    if all_finite(&ws.gt) && all_finite(&ws.jet) && all_finite(&ws.jit) {
                        ft = fv;
                        accepted = true;
                        break;
                    }
                }
                // a Newton step's rejected correction that cut the violation
                // by 1 % is corrected again from its own trial point (IPOPT's
                // `max_soc` and `kappa_soc`)
                let again = use_soc
                    && ws.exact_now
                    && socs < MAX_SOC
                    && finite
                    && thetat <= SOC_DECREASE * theta_soc;
                if use_soc && !again {
                    // second-order correction rejected: backtrack along d
                    use_soc = false;
                    alpha = st.backtrack;
                    continue;
                }
                if again
                    || alpha == 1.0
                        && finite
                        && !tried_soc
                        && st.second_order_correction
                        && elastic.is_none()
                        && (m_eq + m_ineq) > 0
                {
                    tried_soc = true;
                    socs += 1;
                    theta_soc = thetat;
                    // c_soc = c(x + d) - J d  (Nocedal & Wright, eq. 18.44),
                    // with d the last trial's direction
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
                    let remaining = st.max_time - t0.elapsed().as_secs_f64();
                    if rho_aug > 0.0 {
                        augmented_gradient(ws, rho_aug, true);
                    }
                    let t = Instant::now();
                    // the step's active set is the correction's, or close to it
                    let tried = st.active_set_prediction && ws.asqp.is_dense();
                    let answered = if sparse_step {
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
                    } else if sparse_step {
                        // no convexified Hessian for the other QP solvers
                        QpStatus::Failed
                    } else if tried && ws.asqp.outcome == QpOutcome::Infeasible {
                        QpStatus::Infeasible
                    } else {
                        let inp = QpInputs {
                            data: qp_data!(ws, &ws.soc_e, &ws.soc_i),
                            working_set: &ws.working,
                            elastic: None,
                            tol: qp_tol,
                            time_limit: remaining,
                        };
                        let s = ws.qp.solve(&inp);
                        stats.qp_iters += ws.qp.iterations as usize;
                        s
                    };
                    stats.t_qp += t.elapsed().as_secs_f64();
                    stats.qp_solves += 1;
                    if s == QpStatus::Solved {
                        ws.d_soc.copy_from_slice(&ws.qp.d);
                        use_soc = true;
                        continue;
                    }
                    if again {
                        use_soc = false;
                        alpha = st.backtrack;
                        continue;
                    }
                }
                alpha *= st.backtrack;
            }
            if newton_rejected {
                // not yet where Newton steps converge: this iteration again
                // with BFGS, and more evidence before the next attempt
                settled = 0;
                settle_required *= 2;
                self.log(format_args!(
                    "{iter:4} redo: the exact-Hessian step is not a full step; BFGS"
                ));
                continue;
            }
            qp_tol = new_tol;

            if !accepted {
                if st.hessian == HessianMode::Bfgs && ws.bfgs.updates > 0 && !bfgs_fresh_retry {
                    ws.bfgs.reset(1.0);
                    bfgs_fresh_retry = true;
                    continue;
                }
                if err <= st.acceptable_tol && kkt.feasibility <= st.acceptable_tol {
                    bail!(
                        Status::SolvedAcceptable,
                        "line search stalled at an acceptable point".into()
                    );
                }
                if elastic.is_some() && kkt.feasibility > st.tol_feasibility {
                    bail!(
                        Status::LocallyInfeasible,
                        "no progress on the constraint violation".into()
                    );
                }
                bail!(
                    Status::LineSearchFailed,
                    format!("no acceptable step (merit {phi:.6e})")
                );
            }
            bfgs_fresh_retry = false;
            allow_rho = true;
            last_alpha = if use_soc { -1.0 } else { alpha };
            if st.step_bound && elastic.is_none() {
                let dw =
                    ws.d.iter()
                        .zip(&ws.x)
                        .map(|(d, x)| d.abs() / x.abs().max(1.0))
                        .fold(0.0, f64::max);
                if !use_soc && alpha < 1.0 {
                    // the model was trusted too far: bound the next step by the
                    // accepted one (not for steps at the level of rounding,
                    // where the line search's cuts are noise)
                    let accepted = alpha * dw;
                    bound = if accepted >= 1e-6 {
                        accepted
                    } else {
                        f64::INFINITY
                    };
                } else if bound.is_finite() {
                    // doubled while the steps reach a tenth of it, dropped after
                    bound = if dw >= 0.1 * bound {
                        2.0 * bound
                    } else {
                        f64::INFINITY
                    };
                }
            }

            // ---- accept: scale the new derivatives
            for v in ws.gt.iter_mut() {
                *v *= ws.sf;
            }
            scale_rows(&ws.runs_eq, &mut ws.jet, &ws.se);
            scale_rows(&ws.runs_ineq, &mut ws.jit, &ws.si);
            for j in 0..n {
                ws.svec[j] = ws.xt[j] - ws.x[j];
            }
            // the new point's gradient of the Lagrangian (with this
            // iteration's multipliers) serves the BFGS update and the next
            // KKT test; the old point's is the one this iteration's KKT test
            // computed
            let mut gn = std::mem::take(&mut ws.gl_old);
            ws.grad_lagrangian(&ws.gt, &ws.jet, &ws.jit, &mut gn);
            if ws.bfgs.n > 0 {
                let mut y = std::mem::take(&mut ws.gl_new);
                for j in 0..n {
                    y[j] = gn[j] - ws.gl_plain[j];
                }
                ws.bfgs.update(&ws.svec, &y);
                ws.gl_new = y;
            }
            std::mem::swap(&mut ws.gl_plain, &mut gn);
            ws.gl_old = gn;
            let step_norm = inf_norm(&ws.svec);
            std::mem::swap(&mut ws.x, &mut ws.xt);
            std::mem::swap(&mut ws.g, &mut ws.gt);
            std::mem::swap(&mut ws.ce, &mut ws.cet);
            std::mem::swap(&mut ws.ci, &mut ws.cit);
            std::mem::swap(&mut ws.je, &mut ws.jet);
            std::mem::swap(&mut ws.ji, &mut ws.jit);
            f = ft;
            d_prev = step_norm;
            iter += 1;
            if ws.exact_now {
                stats.exact_iterations += 1;
            }
            if hybrid {
                if ws.exact_now {
                    // an exact Hessian that needs a shift is not near a strict minimizer
                    if shift > 0.0 {
                        settled = 0;
                    }
                } else {
                    active_set(ws);
                    let full = last_alpha < 0.0 || last_alpha == 1.0;
                    let moved = sorted_symmetric_difference(&ws.act, &settled_set);
                    settled = if full && predicted && moved <= ws.act.len() / SETTLED_PER_CHANGE {
                        settled + 1
                    } else {
                        0
                    };
                    settled_set.clone_from(&ws.act);
                }
            }

            let kkt_new = ws.kkt_from_plain(smax);
            self.log(format_args!(
                "{iter:4} {:+.6e} {:.2e} {:.2e} {dnorm:.2e} {:>9} {:+.4e} {nu:.2e}  {:>3} {:>5} {:>3}  {rho_aug:.2e} {shift:.2e} {:>4} {bound:>8.2e}",
                f / ws.sf,
                kkt_new.feasibility,
                kkt_new.stationarity,
                if last_alpha < 0.0 { "soc".to_string() } else { format!("{last_alpha:.2e}") },
                phit,
                qp_tag(elastic, predicted),
                ws.qp.iterations,
                ws.qp.working_set_len(),
                ws.active.iter().filter(|&&a| a).count(),
            ));
            if kkt_new.stationarity <= st.tol
                && kkt_new.feasibility <= st.tol_feasibility
                && kkt_new.complementarity <= st.tol_complementarity
            {
                bail!(Status::Solved, String::new());
            }
            if f < -1e20 && kkt_new.feasibility <= st.tol_feasibility || inf_norm(&ws.x) > 1e20 {
                bail!(
                    Status::Diverging,
                    format!("objective {:.3e}, |x| {:.3e}", f / ws.sf, inf_norm(&ws.x))
                );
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
            stalled = if rel_step <= STALL_STEP {
                stalled + 1
            } else {
                0
            };
            if stalled >= STALL_ITERATIONS {
                if st.hessian == HessianMode::Bfgs && !stall_reset {
                    ws.bfgs.reset(1.0);
                    stall_reset = true;
                    stalled = 0;
                } else if kkt_max(&kkt_new) <= st.acceptable_tol {
                    bail!(
                        Status::SolvedAcceptable,
                        "steps at the rounding level of x at an acceptable point".into()
                    );
                } else {
                    bail!(
                        Status::LineSearchFailed,
                        format!(
                            "no progress: {stalled} steps at the rounding level of x (merit {phit:.6e})"
                        )
                    );
                }
            }
        }
    }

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

fn qp_tag(elastic: Option<f64>, predicted: bool) -> &'static str {
    match (elastic.is_some(), predicted) {
        (true, _) => "el",
        (false, true) => "as",
        (false, false) => "ok",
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

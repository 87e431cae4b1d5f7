//! The QP subproblem of the SQP on Clarabel, with a structure kept across iterations.
//!
//! At an iterate `x` (all quantities of the scaled problem) the QP is
//!
//! ```text
//! min_d  ½ dᵀ B d + gᵀ d  [+ rho (1ᵀp + 1ᵀn + 1ᵀt)            elastic mode]
//! s.t.   c_E + J_E d = 0                [= p - n,  p, n >= 0]   (zero cone)
//!        c_W + J_W d <= 0               [<= t,     t >= 0]      (nonnegative cone)
//!        lb - x <= d <= ub - x          (finite bounds only)    (nonnegative cone)
//! ```
//!
//! where `W` is the working set of inequalities. In Clarabel's form
//! `min ½ xᵀPx + qᵀx, Ax + s = b, s ∈ K` the rows are `J_E d + s = -c_E`
//! (`s = 0`), `J_W d + s = -c_W`, `±d_j + s = ±(bound - x_j)` (`s >= 0`), and the
//! duals `z` satisfy `Bd + g + Aᵀz = 0`, so they are directly the multipliers of
//! the convention `L = f + lambdaᵀc_E + muᵀc_I - z_Lᵀ(x - lb) + z_Uᵀ(x - ub)`.
//!
//! The CSC structure of `P` and `A` (and a map from every Jacobian/Hessian
//! triplet to its nonzero slot) is rebuilt only when the working set or the
//! elastic flag changes; otherwise the values are refilled in place and, if
//! enabled, Clarabel's solver object is updated with `update_P/A/q/b` instead
//! of being rebuilt (this requires presolve off, which we always use: the QPs
//! have no rows with infinite right-hand sides to presolve away).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Clarabel tolerances at or below which the KKT solves are refined.
const REFINE_AT_OR_BELOW: f64 = 1e-8;

/// The Hessian block handed to the QP.
#[derive(Clone, Copy)]
pub(crate) enum HessianRef<'a> {
    /// Dense column-major `n x n` (only the upper triangle is read).
    Dense(&'a [f64]),
    /// Values of the fixed upper-triangle CSC pattern given at construction.
    Csc(&'a [f64]),
}

/// One QP's data (scaled problem): the iterate, the bounds on `x + d`, the
/// objective and the linearized constraints.
#[derive(Clone, Copy)]
pub(crate) struct QpData<'a> {
    pub x: &'a [f64],
    pub lb: &'a [f64],
    pub ub: &'a [f64],
    pub g: &'a [f64],
    pub c_eq: &'a [f64],
    pub c_ineq: &'a [f64],
    pub jac_eq: &'a [f64],
    pub jac_ineq: &'a [f64],
    pub hessian: HessianRef<'a>,
}

/// One QP for Clarabel.
pub(crate) struct QpInputs<'a> {
    pub data: QpData<'a>,
    /// Working set: indices of the inequalities in the QP (sorted).
    pub working_set: &'a [usize],
    /// Elastic mode with penalty `rho`.
    pub elastic: Option<f64>,
    /// Clarabel tolerance for this solve.
    pub tol: f64,
    /// Remaining wall time.
    pub time_limit: f64,
}

/// Outcome class of a QP solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpStatus {
    Solved,
    Infeasible,
    Failed,
}

#[derive(Clone, Copy)]
enum Src {
    Eq(usize),
    Ineq(usize),
    Const(f64),
}

/// Clarabel QP workspace; see the module docs.
pub(crate) struct QpWorkspace {
    n: usize,
    m_eq: usize,
    je_rows: Vec<usize>,
    je_cols: Vec<usize>,
    ji_rows: Vec<usize>,
    ji_cols: Vec<usize>,
    /// Exact-Hessian upper-triangle CSC pattern `(col_ptr, row_idx)` of the d-block.
    h_csc: Option<(Vec<usize>, Vec<usize>)>,
    // current structure
    key_ws: Vec<usize>,
    key_elastic: bool,
    key_valid: bool,
    n_var: usize,
    ws_row: Vec<usize>, // ineq index -> row in A (usize::MAX if excluded)
    bound_rows: Vec<(usize, bool)>, // (var, is_upper)
    a: CscMatrix<f64>,
    a_src: Vec<(usize, Src)>, // (nz slot, source)
    p: CscMatrix<f64>,
    p_dense_src: Vec<(usize, usize)>, // dense: nz slot k -> (i, j)
    q: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    entries: Vec<(usize, usize, Src)>,
    solver: Option<DefaultSolver<f64>>,
    solver_tol: f64,
    pub reuse: bool,
    pub equilibrate: bool,
    /// Every row in the zero cone: the equality-constrained QP of a predicted
    /// active set (the working set and the finite bounds are the active ones).
    /// Its multipliers are returned with their signs.
    pub equality_only: bool,
    pub max_iter: u32,
    // outputs
    pub d: Vec<f64>,
    pub lambda: Vec<f64>,
    pub mu: Vec<f64>,
    pub z_lower: Vec<f64>,
    pub z_upper: Vec<f64>,
    /// Elastic slacks of the equalities `p - n` and inequalities `t`.
    pub slack_eq: Vec<f64>,
    pub slack_ineq: Vec<f64>,
    pub iterations: u32,
    pub rebuilds: usize,
}

fn empty_csc(m: usize, n: usize) -> CscMatrix<f64> {
    CscMatrix::new(m, n, vec![0; n + 1], Vec::new(), Vec::new())
}

impl QpWorkspace {
    pub(crate) fn new(
        n: usize,
        m_eq: usize,
        m_ineq: usize,
        jac_eq: (&[usize], &[usize]),
        jac_ineq: (&[usize], &[usize]),
        hessian_csc: Option<(&[usize], &[usize])>,
    ) -> Self {
        let h_csc = hessian_csc.map(|(c, r)| (c.to_vec(), r.to_vec()));
        Self {
            n,
            m_eq,
            je_rows: jac_eq.0.to_vec(),
            je_cols: jac_eq.1.to_vec(),
            ji_rows: jac_ineq.0.to_vec(),
            ji_cols: jac_ineq.1.to_vec(),
            h_csc,
            key_ws: Vec::with_capacity(m_ineq),
            key_elastic: false,
            key_valid: false,
            n_var: n,
            ws_row: vec![usize::MAX; m_ineq],
            bound_rows: Vec::with_capacity(2 * n),
            a: empty_csc(0, n),
            a_src: Vec::new(),
            p: empty_csc(n, n),
            p_dense_src: Vec::new(),
            q: Vec::new(),
            b: Vec::new(),
            cones: Vec::new(),
            entries: Vec::new(),
            solver: None,
            solver_tol: f64::NAN,
            reuse: true,
            equilibrate: true,
            equality_only: false,
            max_iter: 100,
            d: vec![0.0; n],
            lambda: vec![0.0; m_eq],
            mu: vec![0.0; m_ineq],
            z_lower: vec![0.0; n],
            z_upper: vec![0.0; n],
            slack_eq: vec![0.0; m_eq],
            slack_ineq: vec![0.0; m_ineq],
            iterations: 0,
            rebuilds: 0,
        }
    }

    /// Forgets the structure (e.g. when bounds become finite/infinite differently).
    pub(crate) fn invalidate(&mut self) {
        self.key_valid = false;
        self.solver = None;
    }

    fn settings(&self, tol: f64, time_limit: f64) -> DefaultSettings<f64> {
        DefaultSettings {
            verbose: false,
            presolve_enable: false,
            equilibrate_enable: self.equilibrate,
            max_iter: self.max_iter,
            time_limit: time_limit.max(1e-3),
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            tol_infeas_abs: tol.min(1e-8),
            tol_infeas_rel: tol.min(1e-8),
            tol_ktratio: (tol * 100.0).min(1e-6),
            // Iterative refinement of the KKT solves buys accuracy below the
            // static regularization's level (1e-8); loose QPs far from the
            // solution do not need it, and it costs about a fifth of the
            // solve (instruction counts on the robot problems).
            // The equality-constrained QP is one KKT solve: refining it is
            // what makes it exact.
            iterative_refinement_enable: tol <= REFINE_AT_OR_BELOW || self.equality_only,
            ..DefaultSettings::default()
        }
    }

    /// `true` if the finite bounds of `inp` are those the structure was built for
    /// (the step bound makes infinite bounds finite and back).
    fn same_bound_rows(&self, inp: &QpInputs<'_>) -> bool {
        let mut rows = self.bound_rows.iter();
        for j in 0..self.n {
            for (finite, upper) in [
                (inp.data.ub[j].is_finite(), true),
                (inp.data.lb[j].is_finite(), false),
            ] {
                if finite && rows.next() != Some(&(j, upper)) {
                    return false;
                }
            }
        }
        rows.next().is_none()
    }

    fn build_structure(&mut self, inp: &QpInputs<'_>) {
        let n = self.n;
        let ws = inp.working_set;
        let elastic = inp.elastic.is_some();
        let n_w = ws.len();
        let n_slack = if elastic { 2 * self.m_eq + n_w } else { 0 };
        self.n_var = n + n_slack;
        self.ws_row.fill(usize::MAX);
        for (r, &i) in ws.iter().enumerate() {
            self.ws_row[i] = self.m_eq + r;
        }
        self.bound_rows.clear();
        for j in 0..n {
            if inp.data.ub[j].is_finite() {
                self.bound_rows.push((j, true));
            }
            if inp.data.lb[j].is_finite() {
                self.bound_rows.push((j, false));
            }
        }
        let row_bounds = self.m_eq + n_w;
        let row_slack = row_bounds + self.bound_rows.len();
        let m_rows = row_slack + n_slack;

        // A: entries (col, row, source)
        let e = &mut self.entries;
        e.clear();
        for (k, (&r, &c)) in self.je_rows.iter().zip(&self.je_cols).enumerate() {
            e.push((c, r, Src::Eq(k)));
        }
        for (k, (&r, &c)) in self.ji_rows.iter().zip(&self.ji_cols).enumerate() {
            let row = self.ws_row[r];
            if row != usize::MAX {
                e.push((c, row, Src::Ineq(k)));
            }
        }
        for (t, &(j, upper)) in self.bound_rows.iter().enumerate() {
            e.push((
                j,
                row_bounds + t,
                Src::Const(if upper { 1.0 } else { -1.0 }),
            ));
        }
        if elastic {
            let m_eq = self.m_eq;
            for i in 0..m_eq {
                e.push((n + i, i, Src::Const(-1.0)));
                e.push((n + m_eq + i, i, Src::Const(1.0)));
            }
            for r in 0..n_w {
                e.push((n + 2 * m_eq + r, self.m_eq + r, Src::Const(-1.0)));
            }
            for s in 0..n_slack {
                e.push((n + s, row_slack + s, Src::Const(-1.0)));
            }
        }
        e.sort_unstable_by_key(|&(c, r, _)| (c, r));
        let a = &mut self.a;
        a.m = m_rows;
        a.n = self.n_var;
        a.colptr.clear();
        a.colptr.resize(self.n_var + 1, 0);
        a.rowval.clear();
        a.nzval.clear();
        self.a_src.clear();
        let mut last: Option<(usize, usize)> = None;
        for &(c, r, src) in e.iter() {
            if last != Some((c, r)) {
                a.rowval.push(r);
                a.nzval.push(0.0);
                a.colptr[c + 1] += 1;
                last = Some((c, r));
            }
            self.a_src.push((a.rowval.len() - 1, src));
        }
        for c in 0..self.n_var {
            a.colptr[c + 1] += a.colptr[c];
        }

        // P: upper triangle of the d-block
        let p = &mut self.p;
        p.m = self.n_var;
        p.n = self.n_var;
        p.colptr.clear();
        p.colptr.resize(self.n_var + 1, 0);
        p.rowval.clear();
        p.nzval.clear();
        match &self.h_csc {
            None => {
                self.p_dense_src.clear();
                for j in 0..n {
                    for i in 0..=j {
                        p.rowval.push(i);
                        p.nzval.push(0.0);
                        self.p_dense_src.push((i, j));
                    }
                    p.colptr[j + 1] = p.rowval.len();
                }
            }
            Some((cp, ri)) => {
                p.rowval.extend_from_slice(ri);
                p.nzval.resize(ri.len(), 0.0);
                p.colptr[..=n].copy_from_slice(cp);
            }
        }
        for c in n..self.n_var {
            p.colptr[c + 1] = p.colptr[c];
        }

        self.q.clear();
        self.q.resize(self.n_var, 0.0);
        self.b.clear();
        self.b.resize(m_rows, 0.0);
        self.cones.clear();
        if self.equality_only {
            self.cones.push(SupportedConeT::ZeroConeT(m_rows));
        } else if self.m_eq > 0 {
            self.cones.push(SupportedConeT::ZeroConeT(self.m_eq));
        }
        if m_rows > self.m_eq && !self.equality_only {
            self.cones
                .push(SupportedConeT::NonnegativeConeT(m_rows - self.m_eq));
        }
        self.key_ws.clear();
        self.key_ws.extend_from_slice(ws);
        self.key_elastic = elastic;
        self.key_valid = true;
        self.solver = None;
        self.rebuilds += 1;
    }

    fn fill(&mut self, inp: &QpInputs<'_>) {
        let n = self.n;
        for v in self.a.nzval.iter_mut() {
            *v = 0.0;
        }
        for &(slot, src) in &self.a_src {
            self.a.nzval[slot] += match src {
                Src::Eq(k) => inp.data.jac_eq[k],
                Src::Ineq(k) => inp.data.jac_ineq[k],
                Src::Const(v) => v,
            };
        }
        match inp.data.hessian {
            HessianRef::Dense(bm) => {
                for (slot, &(i, j)) in self.p_dense_src.iter().enumerate() {
                    self.p.nzval[slot] = bm[j * n + i];
                }
            }
            HessianRef::Csc(values) => {
                self.p.nzval[..values.len()].copy_from_slice(values);
            }
        }
        self.q[..n].copy_from_slice(inp.data.g);
        if let Some(rho) = inp.elastic {
            for v in &mut self.q[n..] {
                *v = rho;
            }
        }
        for i in 0..self.m_eq {
            self.b[i] = -inp.data.c_eq[i];
        }
        for (r, &i) in inp.working_set.iter().enumerate() {
            self.b[self.m_eq + r] = -inp.data.c_ineq[i];
        }
        let row_bounds = self.m_eq + inp.working_set.len();
        for (t, &(j, upper)) in self.bound_rows.iter().enumerate() {
            self.b[row_bounds + t] = if upper {
                (inp.data.ub[j] - inp.data.x[j]).max(0.0)
            } else {
                (inp.data.x[j] - inp.data.lb[j]).max(0.0)
            };
        }
        // slack rows have b = 0 (already zero since build; never overwritten)
    }

    /// Assembles and solves the QP; outputs go to the public fields.
    pub(crate) fn solve(&mut self, inp: &QpInputs<'_>) -> QpStatus {
        let same = self.key_valid
            && self.key_elastic == inp.elastic.is_some()
            && self.key_ws == inp.working_set
            && self.same_bound_rows(inp);
        if !same {
            self.build_structure(inp);
        }
        self.fill(inp);
        let settings_needed = self.solver_tol != inp.tol;
        let mut reused = false;
        if self.reuse && same {
            let st = self.settings(inp.tol, inp.time_limit);
            if let Some(s) = self.solver.as_mut() {
                let ok = s.update_P(&self.p.nzval).is_ok()
                    && s.update_A(&self.a.nzval).is_ok()
                    && s.update_q(&self.q).is_ok()
                    && s.update_b(&self.b).is_ok();
                if ok {
                    reused = true;
                    if settings_needed || inp.time_limit.is_finite() {
                        reused = s.update_settings(st).is_ok();
                    }
                }
            }
        }
        if !reused {
            let st = self.settings(inp.tol, inp.time_limit);
            match DefaultSolver::new(&self.p, &self.q, &self.a, &self.b, &self.cones, st) {
                Ok(s) => self.solver = Some(s),
                Err(_) => {
                    self.solver = None;
                    return QpStatus::Failed;
                }
            }
            self.solver_tol = inp.tol;
        } else {
            self.solver_tol = inp.tol;
        }
        let solver = self.solver.as_mut().expect("solver just set");
        solver.solve();
        let sol = &solver.solution;
        self.iterations = sol.iterations;
        let status = match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return QpStatus::Infeasible;
            }
            // Accept a nearly converged iterate (the SQP checks descent itself),
            // but only with a small duality gap: an iterate that stalled far
            // from the optimum can have small residuals and a poor objective.
            SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::InsufficientProgress
            | SolverStatus::NumericalError
                if sol.r_prim.is_finite()
                    && sol.r_prim < 1e-5
                    && sol.r_dual < 1e-4
                    && (sol.obj_val - sol.obj_val_dual).abs()
                        <= 1e-6 * (1.0 + sol.obj_val.abs().min(sol.obj_val_dual.abs())) =>
            {
                QpStatus::Solved
            }
            _ => return QpStatus::Failed,
        };
        if !sol.x.iter().all(|v| v.is_finite()) || !sol.z.iter().all(|v| v.is_finite()) {
            return QpStatus::Failed;
        }
        let n = self.n;
        self.d.copy_from_slice(&sol.x[..n]);
        for i in 0..self.m_eq {
            self.lambda[i] = sol.z[i];
        }
        // an active set's multipliers keep their signs (the caller checks them)
        let floor = if self.equality_only {
            f64::NEG_INFINITY
        } else {
            0.0
        };
        self.mu.fill(0.0);
        for (r, &i) in inp.working_set.iter().enumerate() {
            self.mu[i] = sol.z[self.m_eq + r].max(floor);
        }
        self.z_lower.fill(0.0);
        self.z_upper.fill(0.0);
        let row_bounds = self.m_eq + inp.working_set.len();
        for (t, &(j, upper)) in self.bound_rows.iter().enumerate() {
            let z = sol.z[row_bounds + t].max(floor);
            if upper {
                self.z_upper[j] = z;
            } else {
                self.z_lower[j] = z;
            }
        }
        self.slack_eq.fill(0.0);
        self.slack_ineq.fill(0.0);
        if inp.elastic.is_some() {
            let m = self.m_eq;
            for i in 0..m {
                self.slack_eq[i] = sol.x[n + i] - sol.x[n + m + i];
            }
            for (r, &i) in inp.working_set.iter().enumerate() {
                self.slack_ineq[i] = sol.x[n + 2 * m + r].max(0.0);
            }
        }
        status
    }

    /// Number of inequality rows in the current working set.
    pub(crate) fn working_set_len(&self) -> usize {
        self.key_ws.len()
    }
}

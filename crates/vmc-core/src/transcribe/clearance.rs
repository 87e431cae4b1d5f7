//! Obstacle rows between the nodes.
//!
//! Every transcription keeps the obstacles out at its nodes only. Between
//! them the path is the Lagrange interpolant of the nodes
//! ([`Solution::interpolate`]), the path the dense check samples, and it may
//! cut into an obstacle there. A row
//!
//! ```text
//! g_j( Σ_k ℓ_k(s) p_k ) ≤ 0
//! ```
//!
//! at the normalized time `s` of a cut keeps obstacle `j` out at `s` too; for
//! a moving disc, `g_j` is taken at the disc's position at
//! `t = t_0 + s (t_f − t_0)`, which moves with a free final time.
//! The cardinal functions `ℓ_k(s)` of the interval owning `s` do not depend
//! on `t_f` (every method's nodes are fixed fractions of `[t_0, t_f]`), so
//! the row is a smooth function of the node positions `p_k`, whose
//! derivatives in the NLP variables each method gives
//! ([`TranscribedNlp::node_position_support`]). No variable is added: VMC and
//! BVMC keep their parameterization, and for the baseline it is the cheap
//! remedy where only obstacles are violated (mesh refinement,
//! [`super::refine_solution`], also cures the dynamics between the nodes).
//!
//! Before the first solve, [`predicted`] puts rows where the starting path
//! (a route's, by default) wraps an obstacle, since the optimum lies against
//! it there ([`super::SolveOptions::predict_clearance`]). After each solve,
//! [`super::solve_with`] adds a row at every local maximum of each
//! obstacle's and moving disc's penetration that the dense samples find, solves again from the
//! last iterate and its multipliers, and repeats up to
//! [`super::SolveOptions::clearance_rounds`] times while the solution is
//! [`crate::nlp::Status::ViolatedBetweenNodes`].
//!
//! The rows' curvature is `μ (Jᵀ ∇²g J + Σ_k ℓ_k ∇gᵀ ∇²p_k)` with
//! `J = Σ_k ℓ_k ∂p_k/∂z`; the second term, the positions' own curvature,
//! vanishes for the baseline (its positions are variables) and is the
//! inner NLP's to add for VMC and BVMC
//! ([`TranscribedNlp::hessian_with_positions`]).

use std::collections::HashMap;

use num_dual::{DualNum, HyperDual64};

use super::{TranscribeError, TranscribedNlp};

use crate::geometry::{ConstraintForm, MovingDisc, Obstacles};
use crate::model::Model;
use crate::nlp::{Dims, EvalError, HessianMode, NlpProblem, Pattern, SqpResult};
use crate::problem::Problem;
use crate::solution::{ClearanceSite, Dimensions, KeepOut, Solution};

/// What a row keeps the path out of.
pub(super) type Keep = KeepOut;

/// A row at normalized time `s` of `[t_0, t_f]`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ClearanceRow {
    pub keep: Keep,
    pub s: f64,
    /// The nodes of the interval owning `s` and their cardinal functions at `s`.
    nodes: Vec<usize>,
    weights: Vec<f64>,
}

impl ClearanceRow {
    /// A row on `keep` at normalized time `s` of `sol`'s interpolant.
    ///
    /// # Errors
    ///
    /// As [`cuts`].
    pub(super) fn at(sol: &Solution, keep: Keep, s: f64) -> Result<Self, TranscribeError> {
        let interp = sol.interpolator()?;
        let mut basis = vec![0.0; sol.nodes()];
        interp.basis_into(sol.t0 + (sol.tf - sol.t0) * s, &mut basis)?;
        let (nodes, weights) = basis
            .iter()
            .enumerate()
            .filter(|(_, w)| **w != 0.0)
            .map(|(k, w)| (k, *w))
            .unzip();
        Ok(Self {
            keep,
            s,
            nodes,
            weights,
        })
    }

    /// Where the row is and what it keeps out.
    pub(super) fn site(&self) -> ClearanceSite {
        ClearanceSite {
            keep: self.keep,
            s: self.s,
        }
    }
}

/// The rows `prev` held ([`crate::solution::SolveStats::clearance`]), for a
/// solve warm started from it of `problem` by `method` on `nodes` points
/// with `parameters` variables: the same NLP solved again, as in
/// replanning. Rows sit on the interpolant of the node positions, so they
/// carry over only where the nodes are the same (the same method and node
/// count on one interval); a solve in another parameterization (BVMC with
/// its reference point optimized after a fixed one) finds its own. Rows on
/// an obstacle `problem` does not have are dropped. Every row is a
/// constraint of the problem (its obstacle kept out at one time), so a
/// carried row never cuts off a valid path.
///
/// # Errors
///
/// As [`cuts`].
pub(super) fn carried<M: Model>(
    problem: &Problem<M>,
    prev: &Solution,
    method: &str,
    nodes: usize,
    parameters: usize,
) -> Result<Vec<ClearanceRow>, TranscribeError> {
    let same_nlp = prev.method == method
        && prev.nodes() == nodes
        && prev.intervals.is_empty()
        && prev.dimensions.parameters == parameters;
    if !same_nlp || prev.stats.clearance.is_empty() {
        return Ok(Vec::new());
    }
    let (n_obstacles, n_moving) = (problem.obstacles().len(), problem.moving_obstacles().len());
    prev.stats
        .clearance
        .iter()
        .filter(|c| match c.keep {
            Keep::Obstacle(j) => j < n_obstacles,
            Keep::Moving(j) => j < n_moving,
        })
        .filter(|c| c.s > 0.0 && c.s < 1.0)
        .map(|c| ClearanceRow::at(prev, c.keep, c.s))
        .collect()
}

/// How near an obstacle's keep-out, as a share of its depth, a starting path
/// must come in a node interval for [`predicted`] to put a row in it. A
/// route runs 2 % of the depth outside ([`crate::route::RouteOptions`]);
/// the optimum lies against the obstacles the route wraps.
const HUG: f64 = 0.1;

/// Rows before the first solve: at the middle (in normalized time) of every
/// node interval over which `start`, the path of the initial point, runs
/// within [`HUG`] of a static obstacle's keep-out depth (at both nodes and
/// between them). The optimum of a path that wraps an obstacle lies against it over
/// those intervals, and its interpolant cuts in between the nodes there
/// (robot Case 3 at 25 nodes: by 1–4 % of the depth for every method), so
/// without the rows every such solve is solved twice. Each row is a
/// constraint of the problem, so a predicted row never cuts off a valid
/// path; none on a multi-interval mesh or a problem that is not planar.
///
/// # Errors
///
/// As [`cuts`].
pub(super) fn predicted<M: Model>(
    problem: &Problem<M>,
    start: &Solution,
) -> Result<Vec<ClearanceRow>, TranscribeError> {
    let obstacles = problem.obstacles();
    let planar = start.positions.first().is_some_and(|p| p.len() == 2);
    let span = start.tf - start.t0;
    if obstacles.is_empty()
        || !planar
        || !start.intervals.is_empty()
        || span.is_nan()
        || span <= 0.0
    {
        return Ok(Vec::new());
    }
    let interp = start.interpolator()?;
    let xs: Vec<f64> = start.positions.iter().map(|p| p[0]).collect();
    let ys: Vec<f64> = start.positions.iter().map(|p| p[1]).collect();
    let node = |k: usize| [xs[k], ys[k]];
    let rho = obstacles.vehicle_radius();
    let mut rows = Vec::new();
    for k in 0..start.nodes().saturating_sub(1) {
        let s = 0.5 * (start.times[k] + start.times[k + 1] - 2.0 * start.t0) / span;
        let mut middle = [f64::NAN; 2];
        interp.eval_columns(&[&xs, &ys], start.t0 + s * span, &mut middle)?;
        for (j, o) in obstacles.as_slice().iter().enumerate() {
            let hugs = [node(k), middle, node(k + 1)]
                .iter()
                .all(|&p| obstacles.clearance(j, p) < HUG * o.depth(rho));
            if hugs {
                rows.push(ClearanceRow::at(start, Keep::Obstacle(j), s)?);
            }
        }
    }
    Ok(rows)
}

/// Penetrations below this share of the tolerated depth get no row: they
/// pass the check, and rows at every ripple of a contact would crowd the
/// active set with nearly dependent rows.
const MIN_SHARE: f64 = 0.25;

/// Rows at the local maxima of each obstacle's and moving disc's
/// penetration on `samples` uniform samples of `sol`'s interpolant, deeper
/// than [`MIN_SHARE`] of the tolerance `tolerance` (relative to its depth);
/// none within `1e-9` of a row in `existing` on the same one.
///
/// # Errors
///
/// [`TranscribeError::Solution`] for a solution whose interpolant cannot
/// be built (non-finite times).
pub(super) fn cuts<M: Model>(
    problem: &Problem<M>,
    sol: &Solution,
    tolerance: f64,
    samples: usize,
    existing: &[ClearanceRow],
) -> Result<Vec<ClearanceRow>, TranscribeError> {
    let obstacles = problem.obstacles();
    let none = obstacles.is_empty() && problem.moving_obstacles().is_empty();
    if none || sol.positions.first().is_none_or(|p| p.len() != 2) {
        return Ok(Vec::new());
    }
    let interp = sol.interpolator()?;
    let (t0, tf) = (sol.t0, sol.tf);
    let n = samples.max(3);
    let xs: Vec<f64> = sol.positions.iter().map(|p| p[0]).collect();
    let ys: Vec<f64> = sol.positions.iter().map(|p| p[1]).collect();
    let points: Vec<(f64, [f64; 2])> = (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1) as f64;
            let t = t0 + (tf - t0) * s;
            let mut p = [f64::NAN; 2];
            if interp.eval_columns(&[&xs, &ys], t, &mut p).is_err() {
                p = [f64::NAN; 2];
            }
            (s, p)
        })
        .collect();
    let rho = obstacles.vehicle_radius();
    let moving = problem.moving_obstacles();
    let mut rows = Vec::new();
    let keeps = (0..obstacles.len())
        .map(Keep::Obstacle)
        .chain((0..moving.len()).map(Keep::Moving));
    for keep in keeps {
        let (depth, pen): (f64, Vec<f64>) = match keep {
            Keep::Obstacle(j) => (
                obstacles.as_slice()[j].depth(rho),
                points
                    .iter()
                    .map(|(_, p)| -obstacles.clearance(j, *p))
                    .collect(),
            ),
            Keep::Moving(j) => (
                moving[j].radius() + rho,
                points
                    .iter()
                    .map(|(s, p)| -moving[j].clearance(*p, t0 + (tf - t0) * s, rho))
                    .collect(),
            ),
        };
        let floor = MIN_SHARE * tolerance * depth;
        for i in 1..n - 1 {
            let (s, _) = points[i];
            let peak = pen[i] > floor && pen[i] >= pen[i - 1] && pen[i] > pen[i + 1];
            let known = existing
                .iter()
                .chain(&rows)
                .any(|r| r.keep == keep && (r.s - s).abs() < 1e-9);
            if !peak || known {
                continue;
            }
            rows.push(ClearanceRow::at(sol, keep, s)?);
        }
    }
    Ok(rows)
}

/// The constraint of `keep` at the point `p` and time `t`, generic.
fn keep_constraint<T: DualNum<Primitive = f64> + Copy>(
    obstacles: &Obstacles,
    moving: &[MovingDisc],
    form: ConstraintForm,
    keep: Keep,
    p: [T; 2],
    t: T,
) -> T {
    let rho = obstacles.vehicle_radius();
    match keep {
        Keep::Obstacle(j) => obstacles.as_slice()[j].constraint(p, rho, form),
        Keep::Moving(j) => moving[j].constraint(p, t, rho, form),
    }
}

/// Value, gradient and Hessian in `(x, y, t)` of the constraint of `keep`
/// at `q = (x, y, t)`; the Hessian as a symmetric 3 × 3 matrix.
fn keep_curvature(
    obstacles: &Obstacles,
    moving: &[MovingDisc],
    form: ConstraintForm,
    keep: Keep,
    q: [f64; 3],
) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    let unit = |i: usize| std::array::from_fn::<f64, 3, _>(|k| f64::from(u8::from(k == i)));
    let at = |a: usize, b: usize| {
        let (ea, eb) = (unit(a), unit(b));
        let v = |k: usize| HyperDual64::new(q[k], ea[k], eb[k], 0.0);
        keep_constraint(obstacles, moving, form, keep, [v(0), v(1)], v(2))
    };
    // the six pairs of the symmetric Hessian; the diagonal ones give the gradient
    let pairs: [[HyperDual64; 3]; 3] = std::array::from_fn(|a| std::array::from_fn(|b| at(a, b)));
    let grad = std::array::from_fn(|a| pairs[a][a].eps1);
    let hess = std::array::from_fn(|a| std::array::from_fn(|b| pairs[a.max(b)][a.min(b)].eps1eps2));
    (pairs[0][0].re, grad, hess)
}

/// `inner` with [`ClearanceRow`]s appended to its inequalities.
pub(super) struct WithClearance<'a, N> {
    inner: &'a mut N,
    obstacles: Obstacles,
    moving: Vec<MovingDisc>,
    form: ConstraintForm,
    rows: Vec<ClearanceRow>,
    inner_dims: Dims,
    /// `t_0`, and the final time's variable with `∂t_f/∂x` where it is free.
    t0: f64,
    tf_variable: Option<(usize, f64)>,
    /// Per row, the variables it depends on, for each of its nodes where
    /// each support entry of that node lands in them, and where the final
    /// time lands (moving discs with a free final time).
    row_vars: Vec<Vec<usize>>,
    row_slots: Vec<Vec<Vec<usize>>>,
    row_tf: Vec<Option<usize>>,
    inner_pattern: (Pattern, Pattern),
    inner_hessian: Option<Pattern>,
    /// Per row, the Hessian entries of the pairs of `row_vars` (lower
    /// triangle, `a ≥ b` in `row_vars` order), indices after the inner ones.
    hess_slots: Vec<Vec<usize>>,
    hess_extra: Pattern,
    // scratch
    positions: Vec<[f64; 2]>,
    position_jacobian: Vec<Vec<[f64; 2]>>,
    /// `Σ_rows μ ℓ_k ∇g` on each node's position (the Hessian's share of
    /// the positions' own curvature).
    position_weights: Vec<[f64; 2]>,
    /// `∂(x, y, t)/∂z` of the current row on its variables.
    row_jacobian: Vec<[f64; 3]>,
}

impl<'a, N: TranscribedNlp> WithClearance<'a, N> {
    /// `inner` with `rows` written in `form`, `None` where the method gives
    /// no planar positions at its nodes.
    pub(super) fn new<M: Model>(
        inner: &'a mut N,
        problem: &Problem<M>,
        rows: Vec<ClearanceRow>,
        form: ConstraintForm,
    ) -> Option<Self> {
        let support = inner.node_position_support()?;
        let tf_variable = inner.final_time_variable();
        let inner_dims = inner.dims();
        let mut row_vars = Vec::with_capacity(rows.len());
        let mut row_slots = Vec::with_capacity(rows.len());
        let mut row_tf = Vec::with_capacity(rows.len());
        for r in &rows {
            let mut vars: Vec<usize> = r
                .nodes
                .iter()
                .flat_map(|&k| support[k].iter().copied())
                .collect();
            let tf = tf_variable.filter(|_| matches!(r.keep, Keep::Moving(_)));
            vars.extend(tf.map(|(i, _)| i));
            vars.sort_unstable();
            vars.dedup();
            let slot = |v: &usize| vars.binary_search(v).unwrap_or(0);
            row_slots.push(
                r.nodes
                    .iter()
                    .map(|&k| support[k].iter().map(slot).collect())
                    .collect(),
            );
            row_tf.push(tf.map(|(i, _)| slot(&i)));
            row_vars.push(vars);
        }
        let inner_hessian = inner.hessian_pattern();
        let (mut hess_slots, mut hr, mut hc): (Vec<Vec<usize>>, _, _) =
            (Vec::new(), Vec::new(), Vec::new());
        if let Some(h) = &inner_hessian {
            let mut index: HashMap<(usize, usize), usize> = HashMap::new();
            for (r, vars) in row_vars.iter().enumerate() {
                // rows on the same variables (every row of a single
                // interval) share their slots
                if let Some(same) = row_vars[..r].iter().position(|v| v == vars) {
                    let slots = hess_slots[same].clone();
                    hess_slots.push(slots);
                    continue;
                }
                let mut slots = Vec::with_capacity(vars.len() * (vars.len() + 1) / 2);
                for (a, &va) in vars.iter().enumerate() {
                    for &vb in &vars[..=a] {
                        let key = (va.max(vb), va.min(vb));
                        let next = h.len() + hr.len();
                        let slot = *index.entry(key).or_insert_with(|| {
                            hr.push(key.0);
                            hc.push(key.1);
                            next
                        });
                        slots.push(slot);
                    }
                }
                hess_slots.push(slots);
            }
        }
        let max_vars = row_vars.iter().map(Vec::len).max().unwrap_or(0);
        let position_jacobian = support.iter().map(|s| vec![[0.0; 2]; s.len()]).collect();
        Some(Self {
            inner_pattern: inner.jacobian_pattern(),
            positions: vec![[0.0; 2]; support.len()],
            position_weights: vec![[0.0; 2]; support.len()],
            position_jacobian,
            row_jacobian: vec![[0.0; 3]; max_vars],
            inner,
            obstacles: problem.obstacles().clone(),
            moving: problem.moving_obstacles().to_vec(),
            form,
            rows,
            inner_dims,
            t0: problem.t0(),
            tf_variable,
            row_vars,
            row_slots,
            row_tf,
            inner_hessian,
            hess_slots,
            hess_extra: Pattern::new(hr, hc),
        })
    }

    /// The point and time `(x, y, t)` of row `r` at the positions in
    /// `self.positions` and the final time `tf`.
    fn row_point(&self, r: usize, tf: f64) -> [f64; 3] {
        let row = &self.rows[r];
        let mut q = [0.0, 0.0, self.t0 + row.s * (tf - self.t0)];
        for (&k, &w) in row.nodes.iter().zip(&row.weights) {
            q[0] += w * self.positions[k][0];
            q[1] += w * self.positions[k][1];
        }
        q
    }

    /// `∂(x, y, t)/∂z` of row `r` on its variables, into `row_jacobian`.
    fn fill_row_jacobian(&mut self, r: usize) {
        let row = &self.rows[r];
        let n = self.row_vars[r].len();
        self.row_jacobian[..n].fill([0.0; 3]);
        for ((&k, &w), slots) in row.nodes.iter().zip(&row.weights).zip(&self.row_slots[r]) {
            for (d, &slot) in self.position_jacobian[k].iter().zip(slots) {
                self.row_jacobian[slot][0] += w * d[0];
                self.row_jacobian[slot][1] += w * d[1];
            }
        }
        if let (Some(slot), Some((_, dtf))) = (self.row_tf[r], self.tf_variable) {
            self.row_jacobian[slot][2] = row.s * dtf;
        }
    }

    /// The final time at `x`.
    fn tf(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.inner.final_time(x)
    }

    /// The node positions and their derivatives at `x`; returns the final time.
    fn refresh_derivatives(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.inner.node_positions(x, &mut self.positions)?;
        self.inner
            .node_position_jacobian(x, &mut self.position_jacobian)?;
        self.tf(x)
    }

    /// The inner NLP's multipliers and values of `result`, without the rows.
    pub(super) fn strip(&self, result: &SqpResult) -> SqpResult {
        let m = self.inner_dims.m_ineq;
        let mut r = result.clone();
        r.mu_ineq.truncate(m);
        r.c_ineq.truncate(m);
        r
    }

    /// The solution of the inner NLP at `result` (its rows dropped).
    ///
    /// # Errors
    ///
    /// As [`TranscribedNlp::solution`].
    pub(super) fn solution(
        &mut self,
        result: &SqpResult,
        samples: usize,
    ) -> Result<Solution, TranscribeError> {
        let stripped = self.strip(result);
        self.inner.solution(&stripped, samples)
    }

    /// The NLP's dimensions with the rows counted as inequalities.
    pub(super) fn dimensions(&self) -> Dimensions {
        let mut d = self.inner.dimensions();
        d.inequalities += self.rows.len();
        d
    }
}

impl<N: TranscribedNlp> NlpProblem for WithClearance<'_, N> {
    fn dims(&self) -> Dims {
        let d = self.inner_dims;
        Dims::new(d.n, d.m_eq, d.m_ineq + self.rows.len())
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        self.inner.bounds(lb, ub);
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.inner.objective(x)
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.inner.gradient(x, g)
    }

    fn constraints(
        &mut self,
        x: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let m = self.inner_dims.m_ineq;
        self.inner.constraints(x, c_eq, &mut c_ineq[..m])?;
        self.inner.node_positions(x, &mut self.positions)?;
        let tf = self.tf(x)?;
        for r in 0..self.rows.len() {
            let q = self.row_point(r, tf);
            c_ineq[m + r] = keep_constraint(
                &self.obstacles,
                &self.moving,
                self.form,
                self.rows[r].keep,
                [q[0], q[1]],
                q[2],
            );
        }
        Ok(())
    }

    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        let (eq, ineq) = &self.inner_pattern;
        let m = self.inner_dims.m_ineq;
        let mut rows = ineq.rows().to_vec();
        let mut cols = ineq.cols().to_vec();
        for (r, vars) in self.row_vars.iter().enumerate() {
            rows.extend(std::iter::repeat_n(m + r, vars.len()));
            cols.extend_from_slice(vars);
        }
        (eq.clone(), Pattern::new(rows, cols))
    }

    fn jacobian_values(
        &mut self,
        x: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let inner_len = self.inner_pattern.1.len();
        self.inner
            .jacobian_values(x, jac_eq, &mut jac_ineq[..inner_len])?;
        let tf = self.refresh_derivatives(x)?;
        let mut at = inner_len;
        for r in 0..self.rows.len() {
            let q = self.row_point(r, tf);
            let (_, g, _) = keep_curvature(
                &self.obstacles,
                &self.moving,
                self.form,
                self.rows[r].keep,
                q,
            );
            self.fill_row_jacobian(r);
            for d in &self.row_jacobian[..self.row_vars[r].len()] {
                jac_ineq[at] = g[0] * d[0] + g[1] * d[1] + g[2] * d[2];
                at += 1;
            }
        }
        Ok(())
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        let h = self.inner_hessian.as_ref()?;
        let mut rows = h.rows().to_vec();
        let mut cols = h.cols().to_vec();
        rows.extend_from_slice(self.hess_extra.rows());
        cols.extend_from_slice(self.hess_extra.cols());
        Some(Pattern::new(rows, cols))
    }

    fn preferred_hessian(&self) -> HessianMode {
        self.inner.preferred_hessian()
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let Some(h) = &self.inner_hessian else {
            return Err(EvalError::Unsupported("hessian_values"));
        };
        let (n_inner, m) = (h.len(), self.inner_dims.m_ineq);
        out[n_inner..].fill(0.0);
        self.position_weights.fill([0.0; 2]);
        let tf = self.refresh_derivatives(x)?;
        for r in 0..self.rows.len() {
            let mu = lambda_ineq[m + r];
            if mu == 0.0 {
                continue;
            }
            let q = self.row_point(r, tf);
            let (_, gq, hq) = keep_curvature(
                &self.obstacles,
                &self.moving,
                self.form,
                self.rows[r].keep,
                q,
            );
            // μ ∇g through the interpolation weights: the positions' own
            // curvature, which the inner NLP adds
            for (&k, &w) in self.rows[r].nodes.iter().zip(&self.rows[r].weights) {
                self.position_weights[k][0] += mu * w * gq[0];
                self.position_weights[k][1] += mu * w * gq[1];
            }
            self.fill_row_jacobian(r);
            let n = self.row_vars[r].len();
            let mut e = 0;
            for a in 0..n {
                let ja = self.row_jacobian[a];
                // (H J)_a, then its product with each J_b
                let ha: [f64; 3] = std::array::from_fn(|i| (0..3).map(|k| hq[i][k] * ja[k]).sum());
                for jb in &self.row_jacobian[..=a] {
                    out[self.hess_slots[r][e]] +=
                        mu * (ha[0] * jb[0] + ha[1] * jb[1] + ha[2] * jb[2]);
                    e += 1;
                }
            }
        }
        self.inner.hessian_with_positions(
            x,
            obj_factor,
            lambda_eq,
            &lambda_ineq[..m],
            &self.position_weights,
            &mut out[..n_inner],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::super::flat_nlp::checks::{check_derivatives, check_hessian, wiggle};
    use super::*;
    use crate::nlp::Status;
    use crate::scenarios::{RobotCase, robot};
    use crate::transcribe::{Baseline, Bvmc, Guess, SolveOptions, Transcription, Vmc, solve};

    /// The rows where robot Case 3's 25-node minimum of `method` cuts.
    fn case_3_cuts<T: Transcription<crate::model::Unicycle>>(
        method: &T,
    ) -> (Problem<crate::model::Unicycle>, Vec<ClearanceRow>) {
        let p = robot(RobotCase::Three).unwrap();
        let o = SolveOptions {
            clearance_rounds: 0,
            ..SolveOptions::default()
        };
        let sol = solve(method, &p, 25, &Guess::Route, &o).unwrap();
        assert_eq!(sol.status, Status::ViolatedBetweenNodes);
        let rows = cuts(&p, &sol, o.check_tolerance.obstacle, 1000, &[]).unwrap();
        (p, rows)
    }

    #[test]
    fn cuts_sit_at_the_deepest_points_and_are_not_repeated() {
        let (p, rows) = case_3_cuts(&Baseline::default());
        assert!(!rows.is_empty());
        for r in &rows {
            // strictly between two nodes, weights a partition of unity
            assert!(r.s > 0.0 && r.s < 1.0);
            let sum: f64 = r.weights.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12, "{sum}");
            assert!(
                r.weights.iter().all(|w| (w - 1.0).abs() > 1e-9),
                "not at a node"
            );
        }
        let o = SolveOptions {
            clearance_rounds: 0,
            ..SolveOptions::default()
        };
        let sol = solve(&Baseline::default(), &p, 25, &Guess::Route, &o).unwrap();
        let again = cuts(&p, &sol, o.check_tolerance.obstacle, 1000, &rows).unwrap();
        assert!(again.is_empty(), "{again:?}");
    }

    /// A warm start of `method` from its robot Case 3 minimum with rows.
    fn warm_start_carries_rows<T: Transcription<crate::model::Unicycle>>(method: &T) {
        let name = method.name();
        let p = robot(RobotCase::Three).unwrap();
        let cold = solve(method, &p, 25, &Guess::Route, &SolveOptions::default()).unwrap();
        assert!(cold.is_success(), "{name}: {:?}", cold.status);
        assert!(!cold.stats.clearance.is_empty(), "{name}: the minimum cuts");
        assert_eq!(cold.stats.clearance.len(), cold.stats.clearance_rows);
        // without rounds: a success only because the rows came along
        let none = SolveOptions {
            clearance_rounds: 0,
            ..SolveOptions::default()
        };
        let from = Guess::Solution(Box::new(cold.clone()));
        let again = solve(method, &p, 25, &from, &none).unwrap();
        assert!(
            again.is_success(),
            "{name}: {:?} {}",
            again.status,
            again.message
        );
        assert_eq!(again.stats.clearance, cold.stats.clearance, "{name}");
        let tf = cold.tf;
        assert!(
            (again.tf - tf).abs() < 1e-6 * tf,
            "{name}: {} vs {tf}",
            again.tf
        );
        assert!(
            again.stats.iterations <= 5,
            "{name}: {}",
            again.stats.iterations
        );
        // the rows survive JSON, the Python layer's warm start
        let json = serde_json::to_string(&cold).unwrap();
        let back: Solution = serde_json::from_str(&json).unwrap();
        assert_eq!(back.stats.clearance, cold.stats.clearance);
        // on other nodes, another method's or other parameters the rows do not fit
        let n = cold.dimensions.parameters;
        assert!(carried(&p, &cold, name, 30, n).unwrap().is_empty());
        assert!(carried(&p, &cold, "vmc", 25, n).unwrap().is_empty());
        assert!(carried(&p, &cold, name, 25, n + 2).unwrap().is_empty());
        let rows = carried(&p, &cold, name, 25, n).unwrap();
        assert_eq!(rows.len(), cold.stats.clearance.len());
    }

    #[test]
    fn a_warm_start_carries_the_rows_and_needs_no_round() {
        warm_start_carries_rows(&Baseline::default());
        warm_start_carries_rows(&Bvmc::default());
    }

    /// The middles of the node intervals of the LGL nodes on `[0, 1]`.
    fn interval_middles(nodes: usize) -> Vec<f64> {
        let s = crate::collocation::Lgl::new(nodes - 1)
            .unwrap()
            .times(0.0, 1.0)
            .unwrap();
        s.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect()
    }

    #[test]
    fn rows_are_predicted_where_the_route_wraps_an_obstacle() {
        let p = robot(RobotCase::Three).unwrap();
        let method = Baseline::default();
        let mut nlp = method.transcribe(&p, 25, &Guess::Route).unwrap();
        let x0 = nlp.initial_point().to_vec();
        let start = super::super::start_path(&mut nlp, &x0).unwrap();
        let rows = predicted(&p, &start).unwrap();
        // the route wraps C2 and C3 (obstacles 0, 1) over whole intervals
        // and passes C4 (2) briefly, and C5 (3) far off
        let mut wrapped: Vec<Keep> = rows.iter().map(|r| r.keep).collect();
        wrapped.dedup();
        assert_eq!(wrapped, [Keep::Obstacle(0), Keep::Obstacle(1)]);
        let middles = interval_middles(25);
        let obstacles = p.obstacles();
        let rho = obstacles.vehicle_radius();
        for r in &rows {
            let k = middles
                .iter()
                .position(|m| (m - r.s).abs() < 1e-12)
                .expect("at the middle of a node interval");
            let Keep::Obstacle(j) = r.keep else {
                panic!("static obstacles only")
            };
            let depth = obstacles.as_slice()[j].depth(rho);
            for q in [&start.positions[k], &start.positions[k + 1]] {
                let c = obstacles.clearance(j, [q[0], q[1]]);
                assert!((0.0..HUG * depth).contains(&c), "{j} at node {k}: {c}");
            }
        }
        // no obstacles (a planar boat), no rows
        let free = crate::scenarios::zermelo().unwrap();
        assert!(free.obstacles().is_empty());
        let mut nlp = method.transcribe(&free, 25, &Guess::Route).unwrap();
        let x0 = nlp.initial_point().to_vec();
        let start = super::super::start_path(&mut nlp, &x0).unwrap();
        assert!(predicted(&free, &start).unwrap().is_empty());
    }

    /// Robot Case 3 at 25 nodes with `method` by default: valid, and with
    /// `one_solve` one solve (every row it holds was predicted). Without the
    /// prediction it needs rows found after a solve, and the two valid paths
    /// cost the same to 0.1 %.
    fn predicted_rows_leave_one_solve<T: Transcription<crate::model::Unicycle>>(
        method: &T,
        one_solve: bool,
    ) {
        let name = method.name();
        let p = robot(RobotCase::Three).unwrap();
        let sol = solve(method, &p, 25, &Guess::Route, &SolveOptions::default()).unwrap();
        assert!(sol.is_success(), "{name}: {:?} {}", sol.status, sol.message);
        let middles = interval_middles(25);
        assert!(!sol.stats.clearance.is_empty(), "{name}");
        for c in sol.stats.clearance.iter().filter(|_| one_solve) {
            assert!(
                middles.iter().any(|m| (m - c.s).abs() < 1e-12),
                "{name}: a row found after the solve at {}",
                c.s
            );
        }
        let late = SolveOptions {
            predict_clearance: false,
            ..SolveOptions::default()
        };
        let off = solve(method, &p, 25, &Guess::Route, &late).unwrap();
        assert!(off.is_success(), "{name}: {:?}", off.status);
        assert!(
            off.stats
                .clearance
                .iter()
                .any(|c| middles.iter().all(|m| (m - c.s).abs() > 1e-9)),
            "{name}: {:?}",
            off.stats.clearance
        );
        let gap = (sol.cost - off.cost).abs() / off.cost;
        assert!(gap < 1e-3, "{name}: {} vs {}", sol.cost, off.cost);
    }

    #[test]
    fn predicted_rows_make_robot_case_3_one_solve() {
        predicted_rows_leave_one_solve(&Baseline::default(), true);
        // polynomial VMC cuts again beside three of its predicted rows: one round
        predicted_rows_leave_one_solve(&Vmc::default(), false);
        predicted_rows_leave_one_solve(&Bvmc::default(), true);
    }

    #[test]
    fn baseline_rows_have_exact_derivatives() {
        let method = Baseline::default();
        let (p, rows) = case_3_cuts(&method);
        let mut nlp = method.transcribe(&p, 25, &Guess::Route).unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 1e-3);
        let mut with =
            WithClearance::new(&mut nlp, &p, rows.clone(), ConstraintForm::default()).unwrap();
        assert_eq!(with.dims().m_ineq, with.inner_dims.m_ineq + rows.len());
        check_derivatives(&mut with, &x, 1e-6, "baseline with rows");
        check_hessian(&mut with, &x, 7, "baseline with rows");
    }

    #[test]
    fn vmc_and_bvmc_rows_have_exact_derivatives() {
        let vmc = Vmc::default();
        let (p, rows) = case_3_cuts(&vmc);
        let mut nlp = vmc.transcribe(&p, 25, &Guess::Route).unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 1e-4);
        let mut with = WithClearance::new(&mut nlp, &p, rows, ConstraintForm::default()).unwrap();
        check_derivatives(&mut with, &x, 1e-5, "vmc with rows");
        check_hessian(&mut with, &x, 7, "vmc with rows");

        let bvmc = Bvmc::default();
        let (p, rows) = case_3_cuts(&bvmc);
        let mut nlp = bvmc.transcribe(&p, 25, &Guess::Route).unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 1e-4);
        let mut with = WithClearance::new(&mut nlp, &p, rows, ConstraintForm::default()).unwrap();
        check_derivatives(&mut with, &x, 1e-5, "bvmc with rows");
        check_hessian(&mut with, &x, 7, "bvmc with rows");
    }
}

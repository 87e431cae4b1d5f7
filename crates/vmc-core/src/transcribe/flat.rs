//! What the VMC-family transcriptions share: the node functions of a path
//! given by its nodal `(r, ṙ, r̈)` and the [`Solution`] built from them.
//!
//! Polynomial VMC ([`super::Vmc`]) and B-spline augmented VMC ([`super::Bvmc`])
//! differ only in how the nodal position, velocity and acceleration of the
//! aggressor depend on the NLP variables (a polynomial prey or a B-spline prey
//! with optimized control points). Everything downstream of
//! `q_k = (r_a,k, ṙ_a,k, r̈_a,k, t_f)` is the same and lives here:
//!
//! - [`node_functions`]: node `k`'s share of the cost (Eqs. 3.7 / 5.17), its
//!   equality constraints (a heading with free speed, the model's flat
//!   equalities such as Eq. 7.34) and inequality constraints (the heading's
//!   sign, obstacles, state bounds, and the control bounds in the model's
//!   smooth form ([`Model::flat_control_bounds`], the unicycle's speed and
//!   turn rate) or on the flat map's controls, Eqs. 3.8 / 5.18);
//! - [`multipliers`]: the SQP's multipliers arranged by meaning;
//! - [`solution`]: the states and controls from the flat map at the nodes and
//!   the [`Solution`] with its dense check.

use num_dual::{Dual2SVec64, DualSVec64};

use super::{Dimensions, TranscribeError};
use crate::collocation::Lgl;
use crate::geometry::{ConstraintForm, moving_disc_constraints};
use crate::model::{Bound, MAX_CONTROLS, MAX_STATES, Model, Scalar};
use crate::nlp::SqpResult;
use crate::problem::{FinalTime, Problem};
use crate::solution::{MethodData, Multipliers, Solution, SolveStats};

/// The final time of a VMC-family NLP: given, or the NLP variable `index`
/// holding `(t_f − t_0) / scale`.
#[derive(Debug, Clone, Copy)]
pub(super) enum Tf {
    Fixed(f64),
    Free { index: usize, scale: f64 },
}

/// The dual numbers of one forward pass over a node's local functions.
#[derive(Debug, Clone)]
struct DualBuffers<T> {
    q: Vec<T>,
    eq: Vec<T>,
    ineq: Vec<T>,
}

impl<T> Default for DualBuffers<T> {
    fn default() -> Self {
        Self {
            q: Vec::new(),
            eq: Vec::new(),
            ineq: Vec::new(),
        }
    }
}

impl<T: Scalar> DualBuffers<T> {
    /// The node functions at `q` with input `i` seeded as `seed(i, q_i)`;
    /// returns the cost and the row counts (the rows are in `eq`, `ineq`).
    fn run<M: Model>(
        &mut self,
        problem: &Problem<M>,
        ctx: &NodeContext,
        q: &[f64],
        cap: usize,
        seed: impl Fn(usize, f64) -> T,
    ) -> (T, usize, usize) {
        let zero = T::from(0.0);
        self.eq.resize(cap.max(self.eq.len()), zero);
        self.ineq.resize(cap.max(self.ineq.len()), zero);
        self.q.clear();
        self.q
            .extend(q.iter().enumerate().map(|(i, &x)| seed(i, x)));
        let mut cost = zero;
        let (me, mi) = node_functions(
            problem,
            ctx,
            &self.q,
            &mut cost,
            &mut self.eq,
            &mut self.ineq,
        );
        (cost, me, mi)
    }
}

/// Derivatives of one node's local functions ([`node_functions`]) in its
/// `nq = 3 n_a + 1` local inputs (4, 7 or 10) by one pass of a vector dual
/// number, so that each value, square root and arc tangent is computed once
/// and not once per input.
#[derive(Debug, Clone, Default)]
pub(super) struct LocalJacobian {
    d4: DualBuffers<DualSVec64<4>>,
    d7: DualBuffers<DualSVec64<7>>,
    d10: DualBuffers<DualSVec64<10>>,
    /// The local derivatives of the last node (row-major, `nq` columns).
    cost: Vec<f64>,
    eq: Vec<f64>,
    ineq: Vec<f64>,
}

impl LocalJacobian {
    /// One node's share of the NLP's derivatives: its cost gradient added to
    /// `grad`, its equality and inequality rows written to `eq_rows` and
    /// `ineq_rows` (`grad.len()` columns each, as many rows as the node has):
    /// the local derivatives at `q` chained through `qz` (`∂q/∂z`, row-major).
    /// `cap` bounds the rows of a node.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn chain_node<M: Model>(
        &mut self,
        problem: &Problem<M>,
        ctx: &NodeContext,
        q: &[f64],
        qz: &[f64],
        cap: usize,
        grad: &mut [f64],
        eq_rows: &mut [f64],
        ineq_rows: &mut [f64],
    ) {
        let (nq, nz) = (q.len(), grad.len());
        let mut bufs = [
            std::mem::take(&mut self.cost),
            std::mem::take(&mut self.eq),
            std::mem::take(&mut self.ineq),
        ];
        for buf in &mut bufs {
            buf.resize(buf.len().max(cap * nq), 0.0);
        }
        let [cost, eq, ineq] = &mut bufs;
        let rows = self.eval(problem, ctx, q, cap, cost, eq, ineq);
        debug_assert_eq!(
            rows,
            (eq_rows.len() / nz.max(1), ineq_rows.len() / nz.max(1)),
            "rows of the local functions"
        );
        chain_rows(cost, qz, nq, nz, grad, true);
        chain_rows(eq, qz, nq, nz, eq_rows, false);
        chain_rows(ineq, qz, nq, nz, ineq_rows, false);
        [self.cost, self.eq, self.ineq] = bufs;
    }

    /// At `q`: the cost's gradient into `cost` (`nq`), the equality and
    /// inequality rows' Jacobians into `eq` and `ineq` (row-major, `nq`
    /// columns). `cap` bounds the rows of a node. Returns the row counts.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn eval<M: Model>(
        &mut self,
        problem: &Problem<M>,
        ctx: &NodeContext,
        q: &[f64],
        cap: usize,
        cost: &mut [f64],
        eq: &mut [f64],
        ineq: &mut [f64],
    ) -> (usize, usize) {
        match q.len() {
            4 => vector_pass(&mut self.d4, problem, ctx, q, cap, cost, eq, ineq),
            7 => vector_pass(&mut self.d7, problem, ctx, q, cap, cost, eq, ineq),
            10 => vector_pass(&mut self.d10, problem, ctx, q, cap, cost, eq, ineq),
            nq => unreachable!("{nq} local inputs: n_a is at most MAX_POSITIONS = 3"),
        }
    }
}

/// The multipliers that weigh a node's local functions in its share of the
/// Lagrangian, `ℓ = objective · cost + Σ_r eq_r · c_E,r + Σ_r ineq_r · c_I,r`
/// (each slice at least as long as the node's rows).
#[derive(Debug, Clone, Copy)]
pub(super) struct NodeWeights<'a> {
    pub objective: f64,
    pub eq: &'a [f64],
    pub ineq: &'a [f64],
}

/// Second derivatives of one node's share of the Lagrangian in its local
/// inputs by one pass of a second-order vector dual number (as for
/// [`LocalJacobian`]; one hyper-dual pass per pair of inputs would recompute
/// every value, square root and arc tangent 28 times for the planar robot).
#[derive(Debug, Clone, Default)]
pub(super) struct LocalHessian {
    h4: DualBuffers<Dual2SVec64<4>>,
    h7: DualBuffers<Dual2SVec64<7>>,
    h10: DualBuffers<Dual2SVec64<10>>,
    /// The local Hessian of the last node (row-major `nq x nq`) and its
    /// product with `∂q/∂z` (`nq x nz`).
    local: Vec<f64>,
    times_qz: Vec<f64>,
}

impl LocalHessian {
    /// One node's share of the NLP's Lagrangian Hessian: `(∂q/∂z)ᵀ ∇²_q ℓ
    /// (∂q/∂z)` added to the lower triangle of `hess` (row-major `nz x nz`,
    /// `nz = qz.len() / q.len()`), with `∂q/∂z` row-major in `qz`; `∇_q ℓ`
    /// into `grad`. `cap` bounds the rows of a node.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn chain_node<M: Model>(
        &mut self,
        problem: &Problem<M>,
        ctx: &NodeContext,
        q: &[f64],
        qz: &[f64],
        weights: NodeWeights<'_>,
        cap: usize,
        hess: &mut [f64],
        grad: &mut [f64],
    ) {
        let nq = q.len();
        let nz = qz.len() / nq.max(1);
        let mut local = std::mem::take(&mut self.local);
        let mut tq = std::mem::take(&mut self.times_qz);
        local.resize(nq * nq, 0.0);
        tq.resize(nq * nz, 0.0);
        self.eval(problem, ctx, q, weights, cap, &mut local, grad);
        add_chained(&local, qz, nq, nz, &mut tq, hess);
        (self.local, self.times_qz) = (local, tq);
    }

    /// At `q`: `∇²_q ℓ` into `hess` (row-major `nq x nq`) and `∇_q ℓ` into
    /// `grad`. `cap` bounds the rows of a node.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn eval<M: Model>(
        &mut self,
        problem: &Problem<M>,
        ctx: &NodeContext,
        q: &[f64],
        weights: NodeWeights<'_>,
        cap: usize,
        hess: &mut [f64],
        grad: &mut [f64],
    ) {
        match q.len() {
            4 => second_order_pass(&mut self.h4, problem, ctx, q, weights, cap, hess, grad),
            7 => second_order_pass(&mut self.h7, problem, ctx, q, weights, cap, hess, grad),
            10 => second_order_pass(&mut self.h10, problem, ctx, q, weights, cap, hess, grad),
            nq => unreachable!("{nq} local inputs: n_a is at most MAX_POSITIONS = 3"),
        }
    }
}

/// `(∂q/∂z)ᵀ H (∂q/∂z)` added to the lower triangle of `hess` (row-major
/// `nz x nz`) for a local Hessian `H` (row-major `nq x nq`) and `∂q/∂z`
/// row-major in `qz`; `tq` (`nq x nz`) is scratch. Zeros of `qz` are skipped.
pub(super) fn add_chained(
    local: &[f64],
    qz: &[f64],
    nq: usize,
    nz: usize,
    tq: &mut [f64],
    hess: &mut [f64],
) {
    chain_rows(local, qz, nq, nz, tq, false);
    for a in 0..nq {
        let ta = &tq[a * nz..(a + 1) * nz];
        for (i, &qai) in qz[a * nz..(a + 1) * nz].iter().enumerate() {
            if qai != 0.0 {
                let row = &mut hess[i * nz..=i * nz + i];
                for (h, &t) in row.iter_mut().zip(ta) {
                    *h += qai * t;
                }
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn second_order_pass<M: Model, const N: usize>(
    b: &mut DualBuffers<Dual2SVec64<N>>,
    problem: &Problem<M>,
    ctx: &NodeContext,
    q: &[f64],
    weights: NodeWeights<'_>,
    cap: usize,
    hess: &mut [f64],
    grad: &mut [f64],
) {
    let (cost, me, mi) = b.run(problem, ctx, q, cap, |i, x| {
        Dual2SVec64::<N>::from_re(x).derivative(i)
    });
    hess[..N * N].fill(0.0);
    grad[..N].fill(0.0);
    let mut add = |w: f64, x: &Dual2SVec64<N>| {
        if w == 0.0 {
            return;
        }
        if let Some(v) = &x.v1.0 {
            for (g, d) in grad.iter_mut().zip(v.iter()) {
                *g += w * d;
            }
        }
        if let Some(m) = &x.v2.0 {
            // symmetric: column-major storage reads as row-major
            for (h, d) in hess.iter_mut().zip(m.iter()) {
                *h += w * d;
            }
        }
    };
    add(weights.objective, &cost);
    for r in 0..me {
        add(weights.eq[r], &b.eq[r]);
    }
    for r in 0..mi {
        add(weights.ineq[r], &b.ineq[r]);
    }
}

#[allow(clippy::too_many_arguments)]
fn vector_pass<M: Model, const N: usize>(
    b: &mut DualBuffers<DualSVec64<N>>,
    problem: &Problem<M>,
    ctx: &NodeContext,
    q: &[f64],
    cap: usize,
    cost: &mut [f64],
    eq: &mut [f64],
    ineq: &mut [f64],
) -> (usize, usize) {
    let (c, me, mi) = b.run(problem, ctx, q, cap, |i, x| {
        DualSVec64::<N>::from_re(x).derivative(i)
    });
    let gradient = |x: &DualSVec64<N>, out: &mut [f64]| match &x.eps.0 {
        Some(v) => out.copy_from_slice(v.as_slice()),
        None => out.fill(0.0),
    };
    gradient(&c, &mut cost[..N]);
    for r in 0..me {
        gradient(&b.eq[r], &mut eq[r * N..(r + 1) * N]);
    }
    for r in 0..mi {
        gradient(&b.ineq[r], &mut ineq[r * N..(r + 1) * N]);
    }
    (me, mi)
}

/// `out = local · qz` (or `out += ...` with `accumulate`) for row-major
/// `local` (`rows x nq`: a node's derivatives in its local inputs), `qz`
/// (`nq x nz`: the local inputs' derivatives in the NLP's variables) and
/// `out` (`rows x nz`): the chain rule, one row of `qz` at a time and only
/// for the nonzero local derivatives (an obstacle row depends on the
/// position alone, two of the planar robot's seven inputs).
pub(super) fn chain_rows(
    local: &[f64],
    qz: &[f64],
    nq: usize,
    nz: usize,
    out: &mut [f64],
    accumulate: bool,
) {
    if nq == 0 || nz == 0 {
        return;
    }
    for (r, o) in out.chunks_exact_mut(nz).enumerate() {
        if !accumulate {
            o.fill(0.0);
        }
        for (l, &a) in local[r * nq..(r + 1) * nq].iter().enumerate() {
            if a != 0.0 {
                for (x, y) in o.iter_mut().zip(&qz[l * nz..(l + 1) * nz]) {
                    *x += a * y;
                }
            }
        }
    }
}

/// Bounds of the NLP variables: free except a free `t_f` within its bounds,
/// `t_f − t_0` kept strictly positive (the prey's and the PCPs' time
/// derivatives divide by it).
pub(super) fn variable_bounds<M: Model>(tf: Tf, p: &Problem<M>, lb: &mut [f64], ub: &mut [f64]) {
    lb.fill(f64::NEG_INFINITY);
    ub.fill(f64::INFINITY);
    if let (
        Tf::Free { index, scale },
        FinalTime::Free {
            guess,
            lower,
            upper,
        },
    ) = (tf, p.final_time())
    {
        let t0 = p.t0();
        let floor = 1e-6 * (guess - t0);
        lb[index] = (lower - t0).max(floor) / scale;
        ub[index] = (upper - t0) / scale;
    }
}

/// What is imposed at one node.
#[derive(Debug, Clone, Copy)]
pub(super) struct NodeContext {
    /// Normalized time `τ_k ∈ [0, 1]` of the node.
    pub tau: f64,
    /// LGL quadrature weight on `[−1, 1]`.
    pub weight: f64,
    /// The final node (the Mayer term is added there).
    pub last: bool,
    /// A heading with free speed at this end node.
    pub heading: Option<f64>,
    /// The position is fixed by the boundary conditions (the start, a fixed
    /// goal): obstacle rows and position bounds are not imposed.
    pub fixed: bool,
    /// The end's position and velocity conditions are rows here (a fleet's
    /// vehicles share a prey, so no parameterization builds them in).
    pub boundary: bool,
    /// A speed window at this end node.
    pub speed: Option<Bound>,
    /// How the obstacle rows are written.
    pub form: ConstraintForm,
}

/// The node functions at `q = (r, ṙ, r̈, t_f)`: writes the cost contribution,
/// the equalities and the inequalities (`≤ 0`) of the node and returns their
/// counts. `eq` and `ineq` must be long enough (a programmer error otherwise).
pub(super) fn node_functions<M: Model, T: Scalar>(
    p: &Problem<M>,
    node: &NodeContext,
    q: &[T],
    cost: &mut T,
    eq: &mut [T],
    ineq: &mut [T],
) -> (usize, usize) {
    let dims = p.dims();
    let na = dims.n_a;
    let (r, rd, rdd, tf) = (&q[..na], &q[na..2 * na], &q[2 * na..3 * na], q[3 * na]);
    let t0 = p.t0();
    let t = (tf - t0) * node.tau + t0;
    let mut x = [T::from(0.0); MAX_STATES];
    let mut u = [T::from(0.0); MAX_CONTROLS];
    let (x, u) = (&mut x[..dims.n_x], &mut u[..dims.n_u]);
    p.model().flat_map(r, rd, rdd, t, x, u);
    *cost = T::from(0.0);
    if !p.cost().lagrange.is_empty() {
        *cost = p.cost().lagrange_value(x, u, t) * (tf - t0) * (0.5 * node.weight);
    }
    if node.last {
        *cost += p.cost().mayer_value(x, tf, t0);
    }
    let (mut me, mut mi) = (0, 0);
    if let Some(theta) = node.heading {
        let (h, g) = p.model().heading_constraints(rd, theta);
        eq[me] = h;
        ineq[mi] = g;
        me += 1;
        mi += 1;
    }
    if dims.n_flat_eq > 0 {
        p.model()
            .flat_equalities(r, rd, rdd, t, &mut eq[me..me + dims.n_flat_eq]);
        me += dims.n_flat_eq;
    }
    if node.boundary {
        let end = if node.last { p.terminal() } else { p.initial() };
        if let Some(pos) = &end.position {
            for c in 0..na {
                let drift = end.drift.as_ref().map_or(T::from(0.0), |w| tf * w[c]);
                eq[me] = r[c] - pos[c] - drift;
                me += 1;
            }
        }
        if let Some(vel) = &end.velocity {
            for c in 0..na {
                eq[me] = rd[c] - vel[c];
                me += 1;
            }
        }
    }
    if let Some(b) = node.speed {
        // scaled by the window's size, so a row is of order one
        let v = (rd.iter().map(|&x| x * x).fold(T::from(0.0), |a, b| a + b)).sqrt();
        let unit = b.lower.abs().max(b.upper.abs()).max(1e-12);
        for (sign, end) in [(-1.0, b.lower), (1.0, b.upper)] {
            if end.is_finite() {
                ineq[mi] = (v - end) * (sign / unit);
                mi += 1;
            }
        }
    }
    let obs = p.obstacles();
    if !obs.is_empty() && !node.fixed {
        obs.constraints_generic([r[0], r[1]], node.form, &mut ineq[mi..mi + obs.len()]);
        mi += obs.len();
    }
    // Moving discs at the node time t_k = t_0 + (t_f − t_0) τ_k (t_f-dependent).
    let moving = p.moving_obstacles();
    if !moving.is_empty() && !node.fixed {
        moving_disc_constraints(
            moving,
            [r[0], r[1]],
            t,
            obs.vehicle_radius(),
            node.form,
            &mut ineq[mi..mi + moving.len()],
        );
        mi += moving.len();
    }
    for (i, b) in p.state_bounds().iter().enumerate() {
        if node.fixed && i < na {
            continue;
        }
        if b.lower.is_finite() {
            ineq[mi] = -x[i] + b.lower;
            mi += 1;
        }
        if b.upper.is_finite() {
            ineq[mi] = x[i] - b.upper;
            mi += 1;
        }
    }
    let controls = p.control_bounds();
    match p.model().flat_control_bound_rows(controls) {
        Some(rows) => {
            let written =
                p.model()
                    .flat_control_bounds(controls, r, rd, rdd, t, &mut ineq[mi..mi + rows]);
            debug_assert_eq!(written, rows, "flat_control_bounds wrote a different count");
            mi += rows;
        }
        None => {
            for (i, b) in controls.iter().enumerate() {
                if b.lower.is_finite() {
                    ineq[mi] = -u[i] + b.lower;
                    mi += 1;
                }
                if b.upper.is_finite() {
                    ineq[mi] = u[i] - b.upper;
                    mi += 1;
                }
            }
        }
    }
    (me, mi)
}

/// The multipliers by meaning: the obstacle rows per node (zero at end nodes
/// fixed by the boundary conditions, where the rows are not imposed) and the
/// heading equalities at the end nodes. The VMC family has no dynamics
/// constraints. `eq_off`, `ineq_off` are the first row of each node;
/// `node(k)` is what [`node_functions`] imposed there.
pub(super) fn multipliers(
    result: &SqpResult,
    nodes: usize,
    n_obs: usize,
    eq_off: &[usize],
    ineq_off: &[usize],
    node: impl Fn(usize) -> NodeContext,
) -> Multipliers {
    let path = if n_obs == 0 {
        Vec::new()
    } else {
        (0..nodes)
            .map(|k| {
                let ctx = node(k);
                let at = ineq_off[k] + usize::from(ctx.heading.is_some());
                match result.mu_ineq.get(at..at + n_obs) {
                    Some(mu) if !ctx.fixed => mu.to_vec(),
                    _ => vec![0.0; n_obs],
                }
            })
            .collect()
    };
    let boundary = [0, nodes - 1]
        .into_iter()
        .filter(|&k| node(k).heading.is_some())
        .filter_map(|k| result.lambda_eq.get(eq_off[k]).copied())
        .collect();
    Multipliers {
        dynamics: Vec::new(),
        path,
        boundary,
    }
}

/// The parts of a VMC-family [`Solution`] that differ by method.
pub(super) struct FlatParts {
    /// The method's name (`vmc`, `bvmc`).
    pub method: &'static str,
    /// The cost at the returned point.
    pub cost: f64,
    /// The final time.
    pub tf: f64,
    /// `q_k = (r, ṙ, r̈, t_f)` per node, `nq = 3 n_a + 1` values each.
    pub q: Vec<f64>,
    /// The multipliers by meaning ([`multipliers`]).
    pub multipliers: Multipliers,
    /// The NLP's dimensions.
    pub dimensions: Dimensions,
    /// The method's data (PCPs, prey, reference point, ...).
    pub extras: MethodData,
    /// Whether every NLP variable is finite (the dense check needs it).
    pub finite: bool,
}

/// The [`Solution`] of a VMC-family method from its nodal `(r, ṙ, r̈)`: states
/// and controls by the model's flat map, the dense check on `samples` samples
/// where they are given.
///
/// # Errors
///
/// [`TranscribeError::Collocation`] for a degenerate time interval,
/// [`TranscribeError::Solution`] if the check fails.
pub(super) fn solution<M: Model>(
    problem: &Problem<M>,
    result: &SqpResult,
    parts: FlatParts,
    samples: Option<usize>,
) -> Result<Solution, TranscribeError> {
    let dims = problem.dims();
    let na = dims.n_a;
    let nq = 3 * na + 1;
    let np = parts.q.len() / nq;
    let (t0, tf) = (problem.t0(), parts.tf);
    let mut times = Lgl::new(np - 1)?.times(t0, tf)?;
    if let Some(last) = times.last_mut() {
        *last = tf;
    }
    let mut states = Vec::with_capacity(np);
    let mut controls = Vec::with_capacity(np);
    let mut positions = Vec::with_capacity(np);
    let mut velocities = Vec::with_capacity(np);
    for (k, &t) in times.iter().enumerate() {
        let q = &parts.q[k * nq..(k + 1) * nq];
        let mut xk = vec![0.0; dims.n_x];
        let mut uk = vec![0.0; dims.n_u];
        problem.model().flat_map(
            &q[..na],
            &q[na..2 * na],
            &q[2 * na..3 * na],
            t,
            &mut xk,
            &mut uk,
        );
        states.push(xk);
        controls.push(uk);
        positions.push(q[..na].to_vec());
        velocities.push(q[na..2 * na].to_vec());
    }
    let model = problem.model();
    let mut sol = Solution {
        method: parts.method.into(),
        status: result.status,
        message: result.message.clone(),
        cost: parts.cost,
        t0,
        tf,
        times,
        state_names: model.state_names(),
        control_names: model.control_names(),
        states,
        controls,
        positions,
        velocities,
        multipliers: parts.multipliers,
        stats: SolveStats::from_sqp(result),
        dimensions: parts.dimensions,
        check: Default::default(),
        extras: parts.extras,
        intervals: Vec::new(),
        refinement: Vec::new(),
    };
    if let Some(samples) = samples
        && parts.finite
        && tf > t0
    {
        sol.run_check(problem, samples)?;
    }
    Ok(sol)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::{RobotCase, robot};
    use num_dual::{Dual64, HyperDual64};

    /// The local Jacobian by one `Dual64` pass per local input: the vector
    /// pass's independent reference.
    #[allow(clippy::too_many_arguments)]
    fn scalar_passes<M: Model>(
        b: &mut DualBuffers<Dual64>,
        problem: &Problem<M>,
        ctx: &NodeContext,
        q: &[f64],
        cap: usize,
        cost: &mut [f64],
        eq: &mut [f64],
        ineq: &mut [f64],
    ) -> (usize, usize) {
        let nq = q.len();
        let mut rows = (0, 0);
        for l in 0..nq {
            let seed = |i, x| Dual64::new(x, if i == l { 1.0 } else { 0.0 });
            let (c, me, mi) = b.run(problem, ctx, q, cap, seed);
            rows = (me, mi);
            cost[l] = c.eps;
            for r in 0..me {
                eq[r * nq + l] = b.eq[r].eps;
            }
            for r in 0..mi {
                ineq[r * nq + l] = b.ineq[r].eps;
            }
        }
        rows
    }

    /// The local Hessian by one `HyperDual64` pass per pair of local inputs:
    /// the second-order pass's independent reference.
    #[allow(clippy::too_many_arguments)]
    fn hyper_dual_passes<M: Model>(
        b: &mut DualBuffers<HyperDual64>,
        problem: &Problem<M>,
        ctx: &NodeContext,
        q: &[f64],
        weights: NodeWeights<'_>,
        cap: usize,
        hess: &mut [f64],
        grad: &mut [f64],
    ) {
        let nq = q.len();
        for a in 0..nq {
            for c in 0..=a {
                let unit = |b: bool| if b { 1.0 } else { 0.0 };
                let seed = |i, x| HyperDual64::new(x, unit(i == a), unit(i == c), 0.0);
                let (cost, me, mi) = b.run(problem, ctx, q, cap, seed);
                let mut hv = weights.objective * cost.eps1eps2;
                let mut gv = weights.objective * cost.eps1;
                for r in 0..me {
                    hv += weights.eq[r] * b.eq[r].eps1eps2;
                    gv += weights.eq[r] * b.eq[r].eps1;
                }
                for r in 0..mi {
                    hv += weights.ineq[r] * b.ineq[r].eps1eps2;
                    gv += weights.ineq[r] * b.ineq[r].eps1;
                }
                hess[a * nq + c] = hv;
                hess[c * nq + a] = hv;
                if a == c {
                    grad[a] = gv;
                }
            }
        }
    }

    /// The vector-dual pass, the per-input passes and central differences of
    /// the node functions agree, at an interior node and at a final node with
    /// a heading condition.
    #[test]
    fn local_jacobians_agree_with_scalar_passes_and_differences() {
        let p = robot(RobotCase::Three).unwrap();
        let interior = NodeContext {
            tau: 0.4,
            weight: 0.1,
            last: false,
            heading: None,
            fixed: false,
            boundary: false,
            speed: None,
            form: ConstraintForm::default(),
        };
        let last = NodeContext {
            tau: 1.0,
            last: true,
            heading: Some(0.3),
            fixed: true,
            boundary: true,
            ..interior
        };
        // r, ṙ, r̈ near the obstacles of Case 3, and t_f
        let q = [95.0, -60.0, 1.2, 0.5, 0.01, -0.02, 120.0];
        let (nq, cap) = (q.len(), 64);
        for ctx in [interior, last] {
            let mut lj = LocalJacobian::default();
            let (mut cost, mut eq, mut ineq) =
                (vec![0.0; nq], vec![0.0; cap * nq], vec![0.0; cap * nq]);
            let rows = lj.eval(&p, &ctx, &q, cap, &mut cost, &mut eq, &mut ineq);
            assert!(rows.1 > 0, "the node has inequality rows");
            let (mut cost1, mut eq1, mut ineq1) =
                (vec![0.0; nq], vec![0.0; cap * nq], vec![0.0; cap * nq]);
            let rows1 = scalar_passes(
                &mut DualBuffers::default(),
                &p,
                &ctx,
                &q,
                cap,
                &mut cost1,
                &mut eq1,
                &mut ineq1,
            );
            assert_eq!(rows, rows1);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
            assert!(cost.iter().zip(&cost1).all(|(a, b)| close(*a, *b)));
            assert!(
                eq[..rows.0 * nq]
                    .iter()
                    .zip(&eq1)
                    .all(|(a, b)| close(*a, *b))
            );
            assert!(
                ineq[..rows.1 * nq]
                    .iter()
                    .zip(&ineq1)
                    .all(|(a, b)| close(*a, *b))
            );
            // central differences of the f64 node functions
            let values = |q: &[f64]| {
                let (mut c, mut e, mut i) = (0.0, vec![0.0; cap], vec![0.0; cap]);
                node_functions(&p, &ctx, q, &mut c, &mut e, &mut i);
                (c, e, i)
            };
            for l in 0..nq {
                let h = 1e-6 * (1.0 + q[l].abs());
                let (mut up, mut down) = (q, q);
                up[l] += h;
                down[l] -= h;
                let ((cu, eu, iu), (cd, ed, id)) = (values(&up), values(&down));
                let fd = |a: f64, b: f64| (a - b) / (2.0 * h);
                let near = |ad: f64, fd: f64| (ad - fd).abs() <= 1e-5 * (1.0 + fd.abs());
                assert!(near(cost[l], fd(cu, cd)), "cost, input {l}");
                for r in 0..rows.0 {
                    assert!(
                        near(eq[r * nq + l], fd(eu[r], ed[r])),
                        "eq row {r}, input {l}"
                    );
                }
                for r in 0..rows.1 {
                    assert!(
                        near(ineq[r * nq + l], fd(iu[r], id[r])),
                        "ineq row {r}, input {l}"
                    );
                }
            }
        }
    }

    /// The one-pass local Hessian of a node's Lagrangian share agrees with
    /// the hyper-dual pass per pair of inputs, and its gradient with central
    /// differences of the Jacobian-weighted sum (`LocalJacobian`).
    #[test]
    fn local_hessians_agree_with_hyper_dual_passes_and_differences() {
        let p = robot(RobotCase::Three).unwrap();
        let ctx = NodeContext {
            tau: 0.4,
            weight: 0.1,
            last: false,
            heading: None,
            fixed: false,
            boundary: false,
            speed: None,
            form: ConstraintForm::default(),
        };
        let q = [95.0, -60.0, 1.2, 0.5, 0.01, -0.02, 120.0];
        let (nq, cap) = (q.len(), 64);
        let lam: Vec<f64> = (0..cap).map(|r| 0.3 + 0.1 * r as f64).collect();
        let weights = NodeWeights {
            objective: 0.7,
            eq: &lam,
            ineq: &lam,
        };
        let mut lh = LocalHessian::default();
        let (mut hess, mut grad) = (vec![0.0; nq * nq], vec![0.0; nq]);
        lh.eval(&p, &ctx, &q, weights, cap, &mut hess, &mut grad);
        let (mut hess1, mut grad1) = (vec![0.0; nq * nq], vec![0.0; nq]);
        hyper_dual_passes(
            &mut DualBuffers::default(),
            &p,
            &ctx,
            &q,
            weights,
            cap,
            &mut hess1,
            &mut grad1,
        );
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
        assert!(
            hess.iter().zip(&hess1).all(|(a, b)| close(*a, *b)),
            "{hess:?}\n{hess1:?}"
        );
        assert!(grad.iter().zip(&grad1).all(|(a, b)| close(*a, *b)));
        assert!(hess.iter().any(|&h| h.abs() > 1e-6), "a nonzero Hessian");
        // ∇ℓ from the local Jacobians, differenced
        let lagrangian_gradient = |q: &[f64]| {
            let mut lj = LocalJacobian::default();
            let (mut cost, mut eq, mut ineq) =
                (vec![0.0; nq], vec![0.0; cap * nq], vec![0.0; cap * nq]);
            let (me, mi) = lj.eval(&p, &ctx, q, cap, &mut cost, &mut eq, &mut ineq);
            (0..nq)
                .map(|l| {
                    weights.objective * cost[l]
                        + (0..me).map(|r| lam[r] * eq[r * nq + l]).sum::<f64>()
                        + (0..mi).map(|r| lam[r] * ineq[r * nq + l]).sum::<f64>()
                })
                .collect::<Vec<f64>>()
        };
        let g0 = lagrangian_gradient(&q);
        assert!(g0.iter().zip(&grad).all(|(a, b)| close(*a, *b)));
        for l in 0..nq {
            let h = 1e-5 * (1.0 + q[l].abs());
            let (mut up, mut down) = (q, q);
            up[l] += h;
            down[l] -= h;
            let (gu, gd) = (lagrangian_gradient(&up), lagrangian_gradient(&down));
            for a in 0..nq {
                let fd = (gu[a] - gd[a]) / (2.0 * h);
                assert!(
                    (hess[a * nq + l] - fd).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "({a}, {l}): {} against {fd}",
                    hess[a * nq + l]
                );
            }
        }
    }
}

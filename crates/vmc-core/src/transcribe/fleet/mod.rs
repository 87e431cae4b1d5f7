//! Solving a [`Fleet`]: every vehicle's NLP of one method, stacked with the
//! shared final time (and, in the VMC family, the shared prey) and the
//! separation rows ([`composite`]).
//!
//! - **Baseline**: each vehicle in full space on the LGL nodes; the fleet's
//!   reference solution.
//! - **VMC / BVMC**: vehicle `i` at `R_i + v_i,k (p_k − R_i)` with the prey
//!   `p` shared (its nodal values, or a B-spline's control points) and every
//!   PCP a variable; each vehicle's end conditions are rows ([`map`]).
//!
//! The starting point is each vehicle's straight line; for the VMC family the
//! prey at each node is the point nearest to every vehicle's line of sight
//! through it, and the PCPs project the lines onto the rays through that
//! prey ([`crate::mc::pcp_projection`]).

pub(super) mod composite;
mod map;

use serde::{Deserialize, Serialize};

pub use map::{FleetMap, PreyShape};

use composite::{Composite, FleetBlock};

use super::baseline::BaselineNlp;
use super::flat::Tf;
use super::flat_nlp::{FlatNlp, Parameterization};
use super::frame::{Frame, prey_spline};
use super::{Guess, ReferencePoint, SolveOptions, TranscribeError};
use crate::fleet::{Fleet, Separation};
use crate::mc;
use crate::model::{Model, Scalar};
use crate::nlp::{Dims, EvalError, NlpProblem, Pattern, SqpResult, SqpSolver, Status};
use crate::problem::Problem;
use crate::solution::Solution;

/// The method a [`Fleet`] is solved by.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum FleetMethod {
    /// Every vehicle in full space (the LGL baseline): the reference solution.
    Baseline,
    /// Polynomial VMC: the shared prey's value at every node is a variable.
    Vmc,
    /// BVMC: the shared prey is a clamped uniform B-spline.
    Bvmc {
        /// The spline's degree (at least 1).
        degree: usize,
        /// Control points per component (at least `degree + 1`).
        control_points: usize,
    },
}

impl FleetMethod {
    fn name(&self) -> &'static str {
        match self {
            FleetMethod::Baseline => "baseline",
            FleetMethod::Vmc => "vmc",
            FleetMethod::Bvmc { .. } => "bvmc",
        }
    }
}

/// A separation of a solved fleet, at the nodes and between them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeparationCheck {
    /// The separation asked for.
    pub separation: Separation,
    /// The smallest distance at the nodes.
    pub at_nodes: f64,
    /// The smallest distance on the dense check's samples.
    pub between_nodes: f64,
    /// The multiplier of each node's row `1 − ‖r_a − r_b‖²/d² ≤ 0`.
    pub multipliers: Vec<f64>,
}

/// A solved (or not) fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleetSolution {
    /// `baseline`, `vmc` or `bvmc`.
    pub method: String,
    /// How the solve ended: the SQP's status, or
    /// [`Status::ViolatedBetweenNodes`] when a vehicle's dense check or a
    /// separation fails between the nodes beyond the tolerance.
    pub status: Status,
    /// The solver's message, or the failed check.
    pub message: String,
    /// The fleet's cost: the sum of the vehicles'.
    pub cost: f64,
    /// The shared final time.
    pub tf: f64,
    /// Each vehicle's solution (with its own dense check, and the fleet's
    /// SQP statistics).
    pub vehicles: Vec<Solution>,
    /// Each separation's check.
    pub separations: Vec<SeparationCheck>,
}

impl FleetSolution {
    /// `true` when the SQP converged and every check passed.
    pub fn is_success(&self) -> bool {
        self.status.is_success()
    }
}

/// Solves `fleet` by `method` on `nodes` LGL points from the vehicles'
/// straight lines (module docs). A separation that the dense check finds
/// closer than `(1 − check_tolerance.obstacle) · distance` between the nodes,
/// or a vehicle whose own check fails, makes the status
/// [`Status::ViolatedBetweenNodes`].
///
/// # Errors
///
/// [`TranscribeError`] naming the field for input a method cannot use (too
/// few nodes, a vehicle without a start or goal position, an invalid spline).
pub fn solve_fleet<M: Model + Clone>(
    method: &FleetMethod,
    fleet: &Fleet<M>,
    nodes: usize,
    options: &SolveOptions,
) -> Result<FleetSolution, TranscribeError> {
    options.validate()?;
    let problems: Vec<&Problem<M>> = fleet.vehicles().iter().map(|v| &v.problem).collect();
    let (separations, name) = (fleet.separations(), method.name());
    match method {
        FleetMethod::Baseline => {
            let nlps = fleet
                .vehicles()
                .iter()
                .map(|v| {
                    BaselineNlp::new(
                        &v.problem,
                        nodes,
                        &Guess::StraightLine,
                        options.obstacle_form,
                    )
                })
                .collect::<Result<Vec<_>, _>>()?;
            solve_stacked(nlps, &problems, separations, name, options, false)
        }
        FleetMethod::Vmc | FleetMethod::Bvmc { .. } => {
            let nlps = vmc_blocks(method, fleet, nodes)?;
            solve_stacked(nlps, &problems, separations, name, options, false)
        }
    }
}

/// Every vehicle's VMC-family NLP on one shared prey, at the module docs'
/// starting point.
fn vmc_blocks<M: Model + Clone>(
    method: &FleetMethod,
    fleet: &Fleet<M>,
    nodes: usize,
) -> Result<Vec<FlatNlp<M, FleetMap>>, TranscribeError> {
    let vehicles = fleet.vehicles();
    let frames = vehicles
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let reference = ReferencePoint::Fixed(v.reference.clone());
            Frame::new(&v.problem, nodes, &reference, "a VMC fleet")
                .map_err(|e| prefix(e, &format!("vehicles[{i}].problem")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let (np, na) = (frames[0].np(), frames[0].na);
    let tf = fleet.final_time().guess();
    // each vehicle's straight line, and the prey nearest to the lines of sight
    let lines: Vec<Vec<Vec<f64>>> = frames.iter().map(|f| f.line(&f.goal_at(tf))).collect();
    let refs: Vec<&[f64]> = vehicles.iter().map(|v| v.reference.as_slice()).collect();
    let prey_points: Vec<Vec<f64>> = (0..np)
        .map(|k| {
            let points: Vec<&[f64]> = lines.iter().map(|l| l[k].as_slice()).collect();
            nearest_to_lines(&refs, &points)
        })
        .collect();
    let shape = match *method {
        FleetMethod::Bvmc {
            degree,
            control_points,
        } => PreyShape::Spline(prey_spline(degree, control_points)?),
        _ => PreyShape::Nodal,
    };
    let mut blocks = Vec::with_capacity(vehicles.len());
    let mut prey = Vec::new();
    for (i, frame) in frames.into_iter().enumerate() {
        let r = &vehicles[i].reference;
        let scale = frame.mean_distance(|k| prey_points[k].clone());
        let map = FleetMap::new(shape.clone(), &frame, scale)?;
        if i == 0 {
            prey = map.fit(&prey_points);
        }
        let mut nlp = FlatNlp::assemble(&vehicles[i].problem, frame, map, &Guess::StraightLine)?;
        // the PCPs that put the fitted prey's rays through the straight line
        let nodes_p: Vec<Vec<f64>> = {
            let (b, m) = nlp.map.values();
            (0..np)
                .map(|k| {
                    (0..na)
                        .map(|c| (0..m).map(|j| b[k * m + j] * prey[c * m + j]).sum())
                        .collect()
                })
                .collect()
        };
        let v: Vec<f64> = (0..np)
            .map(|k| mc::pcp_projection(r, &lines[i][k], &nodes_p[k]).unwrap_or(1.0))
            .collect();
        let x0 = nlp.point_of(&v, &prey, tf, r);
        nlp.set_initial_point(x0);
        blocks.push(nlp);
    }
    Ok(blocks)
}

/// The point nearest (in least squares) to the lines from each `refs[i]`
/// through `points[i]`; the mean of `points` where the lines are (nearly)
/// parallel.
fn nearest_to_lines(refs: &[&[f64]], points: &[&[f64]]) -> Vec<f64> {
    let na = points[0].len();
    let mean: Vec<f64> = (0..na)
        .map(|c| points.iter().map(|p| p[c]).sum::<f64>() / points.len() as f64)
        .collect();
    let mut a = nalgebra::DMatrix::<f64>::zeros(na, na);
    let mut b = nalgebra::DVector::<f64>::zeros(na);
    for (r, p) in refs.iter().zip(points) {
        let u: Vec<f64> = (0..na).map(|c| p[c] - r[c]).collect();
        let len = u.iter().map(|x| x * x).sum::<f64>().sqrt();
        if len == 0.0 {
            continue;
        }
        // (I − u uᵀ)(x − r) = 0
        for i in 0..na {
            for j in 0..na {
                let pij = f64::from(u8::from(i == j)) - u[i] * u[j] / (len * len);
                a[(i, j)] += pij;
                b[i] += pij * r[j];
            }
        }
    }
    // a light pull toward the points' mean keeps parallel lines finite
    let pull = 1e-10 * a.trace().max(1.0);
    for i in 0..na {
        a[(i, i)] += pull;
        b[i] += pull * mean[i];
    }
    match a.lu().solve(&b) {
        Some(x) if x.iter().all(|v| v.is_finite()) => x.iter().copied().collect(),
        _ => mean,
    }
}

fn prefix(e: TranscribeError, at: &str) -> TranscribeError {
    match e {
        TranscribeError::Unsupported { field, reason } => TranscribeError::Unsupported {
            field: format!("{at}.{field}"),
            reason,
        },
        other => other,
    }
}

/// Stacks `blocks` (from their initial points; block `i` transcribes
/// `problems[i]`) with the rows of `separations`, solves them together and
/// splits the result into the blocks' solutions, named `method`.
pub(in crate::transcribe) fn solve_stacked<M: Model, B: FleetBlock>(
    blocks: Vec<B>,
    problems: &[&Problem<M>],
    separations: &[Separation],
    method: &str,
    options: &SolveOptions,
    keep_best: bool,
) -> Result<FleetSolution, TranscribeError> {
    options.validate()?;
    let start = std::time::Instant::now();
    let nodes = blocks[0].dimensions().nodes;
    let na = problems[0].dims().n_a;
    let mut solver = SqpSolver::new(options.sqp.clone());
    let mut nlp = Composite::new(blocks, separations, nodes, na);
    let mut sol = run(
        &mut solver,
        &mut nlp,
        problems,
        separations,
        method,
        options,
        keep_best,
    )?;
    let wall = start.elapsed().as_secs_f64();
    for v in &mut sol.vehicles {
        v.stats.wall_time = wall;
    }
    Ok(sol)
}

/// An NLP that remembers the point of least objective among the feasible
/// points it was evaluated at (objective and constraints at the same `x`:
/// the start, every iterate and every line-search trial). A feasible start
/// is such a point, so a solve that ends without converging can hand back
/// the best of them rather than its last, maybe infeasible, iterate.
struct BestFeasible<'a, P: NlpProblem> {
    inner: &'a mut P,
    /// Largest violation (unscaled, `max(|c_E|, c_I⁺)`) of a feasible point:
    /// the start's, and at least `1e-6`.
    tol: f64,
    last: Option<(Vec<f64>, f64)>,
    best: Option<SqpResult>,
}

impl<'a, P: NlpProblem> BestFeasible<'a, P> {
    fn new(inner: &'a mut P, x0: &[f64]) -> Self {
        let d = inner.dims();
        let (mut ce, mut ci) = (vec![0.0; d.m_eq], vec![0.0; d.m_ineq]);
        let start = inner
            .objective(x0)
            .and_then(|f| inner.constraints(x0, &mut ce, &mut ci).map(|()| f));
        let tol = match start {
            Ok(_) => violation(&ce, &ci).max(1e-6),
            Err(_) => 1e-6,
        };
        let mut out = Self {
            inner,
            tol,
            last: None,
            best: None,
        };
        if let Ok(f) = start {
            out.offer(x0, f, &ce, &ci);
        }
        out
    }

    fn offer(&mut self, x: &[f64], f: f64, ce: &[f64], ci: &[f64]) {
        let v = violation(ce, ci);
        if f.is_finite() && v <= self.tol && self.best.as_ref().is_none_or(|b| f < b.f) {
            self.best = Some(SqpResult {
                x: x.to_vec(),
                f,
                c_eq: ce.to_vec(),
                c_ineq: ci.to_vec(),
                ..SqpResult::default()
            });
        }
    }

    /// `result`, unless it did not converge and the best feasible point
    /// seen is better (`result` infeasible, or of a larger objective): then
    /// that point, with `result`'s status and a message saying so.
    fn unless_better(self, result: SqpResult) -> SqpResult {
        let Some(best) = self.best else {
            return result;
        };
        let v = violation(&result.c_eq, &result.c_ineq);
        let infeasible = v.is_nan() || v > self.tol;
        if result.status.is_success() || !(infeasible || best.f < result.f) {
            return result;
        }
        let n = best.x.len();
        SqpResult {
            message: format!(
                "{} ({:?}); returned the best feasible point evaluated, objective {:.6e} (the last iterate's {:.6e}{})",
                result.message,
                result.status,
                best.f,
                result.f,
                if infeasible { ", infeasible" } else { "" }
            ),
            lambda_eq: vec![0.0; best.c_eq.len()],
            mu_ineq: vec![0.0; best.c_ineq.len()],
            z_lower: vec![0.0; n],
            z_upper: vec![0.0; n],
            // not computed at this point (its multipliers are not known)
            kkt: crate::nlp::KktResiduals {
                stationarity: f64::NAN,
                feasibility: f64::NAN,
                complementarity: f64::NAN,
                feasibility_unscaled: violation(&best.c_eq, &best.c_ineq),
            },
            x: best.x,
            f: best.f,
            c_eq: best.c_eq,
            c_ineq: best.c_ineq,
            ..result
        }
    }
}

/// `max(|c_E|_inf, max c_I⁺)`.
fn violation(ce: &[f64], ci: &[f64]) -> f64 {
    let e = ce.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    ci.iter().fold(e, |a, &v| a.max(v))
}

impl<P: NlpProblem> NlpProblem for BestFeasible<'_, P> {
    fn dims(&self) -> Dims {
        self.inner.dims()
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        self.inner.bounds(lb, ub);
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let f = self.inner.objective(x)?;
        match self.last.as_mut() {
            Some((lx, lf)) => {
                lx.clear();
                lx.extend_from_slice(x);
                *lf = f;
            }
            None => self.last = Some((x.to_vec(), f)),
        }
        Ok(f)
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
        self.inner.constraints(x, c_eq, c_ineq)?;
        if let Some((lx, f)) = self.last.take() {
            if lx == x {
                self.offer(x, f, c_eq, c_ineq);
            }
            self.last = Some((lx, f));
        }
        Ok(())
    }

    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        self.inner.jacobian_pattern()
    }

    fn jacobian_values(
        &mut self,
        x: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        self.inner.jacobian_values(x, jac_eq, jac_ineq)
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        self.inner.hessian_pattern()
    }

    fn preferred_hessian(&self) -> crate::nlp::HessianMode {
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
        self.inner
            .hessian_values(x, obj_factor, lambda_eq, lambda_ineq, out)
    }
}

/// Solves the stacked NLP and splits the result into the vehicles'
/// solutions, with the separations' checks.
fn run<M: Model, B: FleetBlock>(
    solver: &mut SqpSolver,
    nlp: &mut Composite<B>,
    problems: &[&Problem<M>],
    separations: &[Separation],
    method: &str,
    options: &SolveOptions,
    keep_best: bool,
) -> Result<FleetSolution, TranscribeError> {
    let x0 = nlp.initial_point().to_vec();
    let result = if keep_best {
        let mut watched = BestFeasible::new(nlp, &x0);
        let result = solver.solve(&mut watched, &x0);
        watched.unless_better(result)
    } else {
        solver.solve(nlp, &x0)
    };
    let mut vehicles = Vec::with_capacity(nlp.blocks.len());
    for (i, problem) in problems.iter().enumerate().take(nlp.blocks.len()) {
        let [e0, me, i0, mi] = nlp.rows(i);
        let local = nlp.local_point(i, &result.x);
        let map = nlp.blocks[i].map.clone();
        let pick = |v: &[f64]| -> Vec<f64> {
            map.iter()
                .map(|&(g, f)| v.get(g).map_or(0.0, |x| x / f))
                .collect()
        };
        let part = SqpResult {
            x: local,
            lambda_eq: result
                .lambda_eq
                .get(e0..e0 + me)
                .map_or(Vec::new(), <[f64]>::to_vec),
            mu_ineq: result
                .mu_ineq
                .get(i0..i0 + mi)
                .map_or(Vec::new(), <[f64]>::to_vec),
            c_eq: result
                .c_eq
                .get(e0..e0 + me)
                .map_or(Vec::new(), <[f64]>::to_vec),
            c_ineq: result
                .c_ineq
                .get(i0..i0 + mi)
                .map_or(Vec::new(), <[f64]>::to_vec),
            z_lower: pick(&result.z_lower),
            z_upper: pick(&result.z_upper),
            ..result.clone()
        };
        let mut sol = nlp.blocks[i].nlp.solution(&part, options.dense_samples)?;
        sol.method = method.into();
        sol.judge(problem, &options.check_tolerance);
        vehicles.push(sol);
    }
    let mut status = result.status;
    let mut message = result.message.clone();
    if let Some((i, v)) = vehicles
        .iter()
        .enumerate()
        .find(|(_, v)| v.status == Status::ViolatedBetweenNodes)
    {
        status = Status::ViolatedBetweenNodes;
        message = format!("vehicles[{i}]: {}", v.message);
    }
    let nodes = vehicles[0].nodes();
    let mut checks = Vec::new();
    for (j, s) in separations.iter().enumerate() {
        let [a, b] = s.vehicles;
        let distance = |p: &[f64], q: &[f64]| -> f64 {
            p.iter()
                .zip(q)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt()
        };
        let na = problems[a].dims().n_a;
        let at_nodes = (0..nodes)
            .map(|k| distance(&vehicles[a].states[k][..na], &vehicles[b].states[k][..na]))
            .fold(f64::INFINITY, f64::min);
        let (t0, tf) = (vehicles[a].t0, vehicles[a].tf);
        let n = options.dense_samples.max(2);
        let times: Vec<f64> = (0..n)
            .map(|i| t0 + (tf - t0) * i as f64 / (n - 1) as f64)
            .collect();
        let between = match (vehicles[a].sample(&times), vehicles[b].sample(&times)) {
            (Ok(sa), Ok(sb)) => sa
                .iter()
                .zip(&sb)
                .map(|(p, q)| distance(&p.state[..na], &q.state[..na]))
                .fold(f64::INFINITY, f64::min),
            _ => f64::NAN,
        };
        let row = nlp.separation_row(j);
        let multipliers = result
            .mu_ineq
            .get(row..row + nodes)
            .map_or(vec![0.0; nodes], <[f64]>::to_vec);
        let floor = (1.0 - options.check_tolerance.obstacle) * s.distance;
        if status.is_success() && (between.is_nan() || between < floor) {
            status = Status::ViolatedBetweenNodes;
            message = format!(
                "separations[{j}]: vehicles {a} and {b} come within {between:.6} of each other between the nodes (at least {} asked)",
                s.distance
            );
        }
        checks.push(SeparationCheck {
            separation: *s,
            at_nodes,
            between_nodes: between,
            multipliers,
        });
    }
    let cost = vehicles.iter().map(|v| v.cost).sum();
    let tf = vehicles[0].tf;
    Ok(FleetSolution {
        method: method.into(),
        status,
        message,
        cost,
        tf,
        vehicles,
        separations: checks,
    })
}

impl<M: Model> FleetBlock for BaselineNlp<M> {
    fn shared(&self) -> Vec<(usize, f64)> {
        let (_, tf, scale) = self.position_layout();
        tf.map(|i| vec![(i, scale[i])]).unwrap_or_default()
    }

    fn position_support(&self, k: usize) -> Vec<usize> {
        let (n_z, _, _) = self.position_layout();
        let na = self.problem().dims().n_a;
        (k * n_z..k * n_z + na).collect()
    }

    fn position<T: Scalar>(&self, z: &[T], k: usize, out: &mut [T]) {
        let (n_z, _, scale) = self.position_layout();
        for (c, o) in out.iter_mut().enumerate() {
            *o = z[k * n_z + c] * scale[k * n_z + c];
        }
    }
}

impl<M: Model> FleetBlock for FlatNlp<M, FleetMap> {
    fn shared(&self) -> Vec<(usize, f64)> {
        let np = self.map.free_pcps().0.len();
        let mut out: Vec<(usize, f64)> = (np..np + self.frame.na * self.map.values().1)
            .map(|i| (i, 1.0))
            .collect();
        if let Tf::Free { index, scale } = self.tf {
            out.push((index, scale));
        }
        out
    }

    fn position_support(&self, k: usize) -> Vec<usize> {
        let np = self.map.free_pcps().0.len();
        let (_, m) = self.map.values();
        let sup = self.map.support(k);
        std::iter::once(k)
            .filter(|_| np > 0)
            .chain((0..self.frame.na).flat_map(|c| sup.iter().map(move |&j| np + c * m + j)))
            .collect()
    }

    fn position<T: Scalar>(&self, z: &[T], k: usize, out: &mut [T]) {
        let np = self.map.free_pcps().0.len();
        let (b, m) = self.map.values();
        let r = &self.frame.ref_guess;
        // a block without PCPs is the prey itself
        let v = if np == 0 {
            T::from(1.0)
        } else {
            z[k] / self.map.pcp_scale() + 1.0
        };
        for (c, o) in out.iter_mut().enumerate() {
            let mut p = T::from(0.0);
            for j in 0..m {
                let bkj = b[k * m + j];
                if bkj != 0.0 {
                    p += z[np + c * m + j] * bkj;
                }
            }
            *o = v * (p - r[c]) + r[c];
        }
    }
}

#[cfg(test)]
mod tests;

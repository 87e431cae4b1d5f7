//! Sequential VMC (Ch. 4: Algorithm 4.1, Lemma 4.1, P5, P6, Algorithm 4.2).
//!
//! Polynomial VMC is optimal only in the subspace its prey and reference point
//! span (Sec. 4.1). Sequential VMC moves the subspace: after a VMC run it
//! linearizes the cost and the constraints in all the subspace's parameters
//! `X_s` — the free PCPs, the prey, the reference point and `t_f` — finds an
//! improving feasible direction by the Topkis–Veinott LP (P5, Lemma 4.1), a
//! step along it that keeps the constraints (P6), and solves VMC again in the
//! moved subspace from the moved PCPs and `t_f` (Algorithm 4.2). It stops when
//! a run passes the full-space check of Lemma 3.7 ([`certify()`]), when P5 finds
//! no improving direction, or after [`Sequential::max_iterations`] runs.
//!
//! ```text
//! (P5)  min z   s.t.  ∇J·d ≤ z,   g_i + ∇g_i·d ≤ z,   h + ∇h·d = 0,   z ≤ 0,   |d_j| ≤ Δ_j
//! (P6)  the largest ξ ∈ {1, ½, ¼, …}, ξ ≥ ξ_min, with g(X_s + ξ d) ≤ 0
//! ```
//!
//! The derivatives of P5 are exact: the VMC NLP is built once more with the
//! prey's parameters as extra variables, and its forward-mode (dual-number)
//! derivatives give `∇J` and `∇g` in all of `X_s`.
//!
//! # Choices beyond the dissertation
//!
//! - *The prey's parameters.* The prey moves by [`Sequential::prey_modes`]
//!   smooth displacements per component, `4τ(1 − τ) P_j(2τ − 1)` with Legendre
//!   `P_j` (zero at the ends, which Remark 3.1 fixes), not node by node. With
//!   every prey node free, `r_a = r_ref + v (r_p − r_ref)` becomes a product of
//!   two degree-`N` polynomials: the `N + 1`-point quadrature of the cost and
//!   the constraints at the nodes no longer see the whole trajectory, and the
//!   LP steers into that gap — on Breakwell (one position state, VMC already
//!   optimal) node-wise prey steps drove the cost to 3.48, below the true
//!   optimum 4. A few smooth modes keep the prey a low-degree polynomial, like
//!   the dissertation's straight line or BVMC's four control points.
//! - *Scaling.* The dissertation bounds `|d_j| ≤ 1` in raw units, which mixes
//!   PCPs (order one), positions and `t_f`. Here the variables are those of the
//!   VMC NLP — PCPs as the displacement `(v − 1)|r_p − r_ref|` they cause, prey
//!   coefficients and reference point in the length unit, `t_f` relative to its
//!   guess — and the box is `Δ = step · L` for lengths (`L` the extent of the
//!   current path; a PCP's box also scaled by its node's share `N w_k / 2` of the
//!   interval, since the crowded end nodes move velocities most) and `Δ = step ·
//!   t_f` for the final time. Every row of P5 is divided by the norm of its
//!   gradient on the box's scale, so that `z` is a distance in the same
//!   (relative) units for the cost and every constraint, and only rows that can
//!   bind inside the box enter the LP (the `ε`-active set).
//! - *A trust region.* The box shrinks (×¼) when no step along a direction
//!   helped and is rescaled after each accepted step by `4ξ` (it grows when P6
//!   kept the whole step), between `10⁻³` and [`Sequential::max_box`] times
//!   the `step` box.
//! - *Stopping.* Besides Algorithm 4.1's tests (a full-space optimum, a
//!   direction below [`Sequential::direction_tol`]) the method stops when a
//!   run gains less than [`Sequential::improvement_tol`] of the cost, rather
//!   than creeping to the iteration limit.
//! - *Monotonicity.* A run that ends worse than the previous one (or does not
//!   converge) is rejected and `ξ` halved, down to `ξ_min` (Sec. 9.2 reports
//!   such fluctuations); each rejection is recorded in
//!   [`SequentialIteration::rejected`].
//! - *Obstacle rows between the nodes.* The first run adds them where it
//!   cuts, as [`super::solve`] does ([`SolveOptions::clearance_rounds`]);
//!   every later run starts with the rows of the run it moves from and adds
//!   its own. P5 and P6 see the obstacles at the nodes only, so a moved run
//!   may still cut: it is judged by the dense check like any solve, and a
//!   run clear between the nodes is never replaced by a cheaper one that
//!   cuts ([`crate::nlp::Status::ViolatedBetweenNodes`] is then the result
//!   only when the first run already was). With `clearance_rounds = 0`
//!   (Tables 8.5–8.7) the runs are judged at the nodes only, as Algorithm
//!   4.1 does.
//! - *Warm starts.* Each run starts from the moved PCPs and `t_f`, next to its
//!   optimum, where Newton steps on the exact Hessian finish it quickly
//!   ([`Sequential::warm_hessian`]).
//!
//! # Example
//!
//! ```
//! use vmc_core::scenarios::{RobotCase, robot};
//! use vmc_core::solution::MethodData;
//! use vmc_core::transcribe::{Guess, ReferencePoint, Sequential, SolveOptions, Vmc};
//!
//! let problem = robot(RobotCase::One)?;
//! let method = Sequential {
//!     vmc: Vmc { reference: ReferencePoint::Fixed(vec![130.0, -120.0]), ..Vmc::default() },
//!     max_iterations: 3,
//!     ..Sequential::default()
//! };
//! let sol = method.solve(&problem, 10, &[Guess::StraightLine], &SolveOptions::default())?;
//! let MethodData::Sequential { history, .. } = &sol.extras else { unreachable!() };
//! assert!(history.iterations.windows(2).all(|w| w[1].cost <= w[0].cost));
//! assert!(sol.tf < history.iterations[0].tf);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::time::Instant;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::vmc::{SubspaceLayout, SubspacePoint, VmcNlp};
use super::{
    CertifySettings, Guess, Prey, ReferencePoint, SolveOptions, TranscribeError, TranscribedNlp,
    Transcription, Vmc, certify, clearance, solve_clear, solve_multistart,
};
use crate::collocation::Lgl;
use crate::geometry::ConstraintForm;
use crate::model::Model;
use crate::nlp::{HessianMode, LinprogStatus, NlpProblem, SqpSolver, Status, linprog};
use crate::problem::Problem;
use crate::solution::{
    MethodData, RejectedStep, SequentialHistory, SequentialIteration, SequentialStop, Solution,
};

/// Sequential VMC (Algorithm 4.1): the settings. The SQP's settings are in
/// [`SolveOptions`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Sequential {
    /// The polynomial VMC of the first run (its prey and reference point; an
    /// optimized reference point stays optimized in every run). Default
    /// [`Vmc::default`].
    pub vmc: Vmc,
    /// VMC runs after the first. Default `20`.
    pub max_iterations: usize,
    /// The smallest step length `ξ` of P6 (Sec. 4.2 suggests `0.02`). Default `0.02`.
    pub xi_min: f64,
    /// Stop when P5's optimum `−z` (a distance in the box's units, see the module
    /// docs) or the step `ξ max_j |d_j| / Δ_j` is at most this. Default `1e-6`.
    pub direction_tol: f64,
    /// Half-width of P5's box relative to the path's extent (PCPs, prey,
    /// reference point) and to `t_f`. Default `0.05`.
    pub step: f64,
    /// The largest box, as a multiple of `step`: after a run that took P6's
    /// whole step the box grows (×4, see the module docs) up to this.
    /// Default `1` (the box at most `step`): on robot Cases 1–3 a box of up
    /// to 8 `step` ends as many runs lower as higher (Case 1 unchanged: P6's
    /// feasibility limit, not the box, sets the steps there).
    pub max_box: f64,
    /// Stop when an accepted run improves the cost by at most this, relative
    /// to the cost ([`SequentialStop::SmallImprovement`]). Default `1e-5`.
    pub improvement_tol: f64,
    /// Smooth prey displacements per position component in `X_s` (the prey's
    /// coefficients; see "The prey's parameters" in the module docs; at most
    /// `N − 1` are used). Default `4`.
    pub prey_modes: usize,
    /// The Hessian of the runs after the first, which start next to their
    /// optimum: Newton steps on the exact Hessian finish them in
    /// 5–15 SQP iterations where BFGS, started from a scaled identity, needs
    /// 60–140 on the robot (a run not converged after 50 iterations continues
    /// with the other mode).
    /// The first run uses [`SolveOptions::sqp`]'s. Default [`HessianMode::Exact`].
    pub warm_hessian: HessianMode,
    /// Whether the reference point is part of `X_s`. Default `true`.
    pub move_reference: bool,
    /// The full-space check of Lemma 3.7 after every run, stopping at a
    /// full-space optimum (Algorithm 4.1, Step 2); `None` skips it. Default
    /// [`CertifySettings::default`].
    pub certify: Option<CertifySettings>,
}

impl Default for Sequential {
    fn default() -> Self {
        Self {
            vmc: Vmc::default(),
            max_iterations: 20,
            xi_min: 0.02,
            direction_tol: 1e-6,
            step: 0.05,
            max_box: 1.0,
            improvement_tol: 1e-5,
            prey_modes: 4,
            warm_hessian: HessianMode::Exact,
            move_reference: true,
            certify: Some(CertifySettings::default()),
        }
    }
}

fn invalid(field: &str, reason: String) -> TranscribeError {
    TranscribeError::Unsupported {
        field: field.into(),
        reason,
    }
}

/// The smallest box, relative to the full one, before sequential VMC gives up.
const MIN_RADIUS: f64 = 1e-3;
/// The box's shrink factor after every step along a direction failed.
const SHRINK: f64 = 0.25;
/// SQP iterations of a warm run before it switches Hessian mode.
const WARM_MAX_ITER: usize = 50;

/// The state one iteration of [`Sequential::advance`] works on.
struct Step<'a, M: Model> {
    problem: &'a Problem<M>,
    current: &'a Solution,
    options: &'a SolveOptions,
    solver: &'a mut SqpSolver,
    totals: &'a mut Totals,
    record: &'a mut SequentialIteration,
    radius: &'a mut f64,
}

/// How an iteration ended.
enum Outcome {
    /// A run no worse than the last, after the step `ξ`.
    Accepted {
        run: Box<Solution>,
        nlp_time: f64,
        xi: f64,
    },
    /// The method stops.
    Stop(SequentialStop),
}

/// SQP work summed over every run (rejected ones included).
struct Totals {
    iterations: usize,
    qp_solves: usize,
    qp_iterations: usize,
}

impl Totals {
    fn of(s: &Solution) -> Self {
        Self {
            iterations: s.stats.iterations,
            qp_solves: s.stats.qp_solves,
            qp_iterations: s.stats.qp_iterations,
        }
    }

    fn add(&mut self, s: &Solution) {
        self.iterations += s.stats.iterations;
        self.qp_solves += s.stats.qp_solves;
        self.qp_iterations += s.stats.qp_iterations;
    }
}

impl SequentialIteration {
    /// The record of the first run.
    fn first(s: &Solution, nlp_time: f64) -> Self {
        Self::run(0, s, nlp_time, 0.0)
    }

    /// The record of run `iteration`, reached by the step `xi`.
    fn run(iteration: usize, s: &Solution, nlp_time: f64, xi: f64) -> Self {
        Self {
            iteration,
            cost: s.cost,
            tf: s.tf,
            status: s.status,
            sqp_iterations: s.stats.iterations,
            xi,
            nlp_time,
            derivative_time: 0.0,
            lp_time: 0.0,
            line_search_time: 0.0,
            certify_time: 0.0,
            residual: None,
            lp_z: None,
            box_scale: 0.0,
            rejected: Vec::new(),
        }
    }
}

/// P5's solution in the NLP variables.
struct Direction {
    d: Vec<f64>,
    /// `max_j |d_j| / Δ_j`.
    size: f64,
    z: f64,
}

impl Sequential {
    /// The method's name in solutions.
    pub const NAME: &'static str = "sequential";

    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Unsupported`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), TranscribeError> {
        if !(self.xi_min > 0.0 && self.xi_min <= 1.0) {
            return Err(invalid(
                "sequential.xi_min",
                format!("must lie in (0, 1], got {}", self.xi_min),
            ));
        }
        for (field, v) in [
            ("sequential.direction_tol", self.direction_tol),
            ("sequential.step", self.step),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(
                    field,
                    format!("must be a positive finite number, got {v}"),
                ));
            }
        }
        if !(self.max_box.is_finite() && self.max_box >= 1.0) {
            return Err(invalid(
                "sequential.max_box",
                format!(
                    "must be a finite number of at least 1, got {}",
                    self.max_box
                ),
            ));
        }
        if !(self.improvement_tol.is_finite() && self.improvement_tol >= 0.0) {
            return Err(invalid(
                "sequential.improvement_tol",
                format!(
                    "must be a non-negative finite number, got {}",
                    self.improvement_tol
                ),
            ));
        }
        if let Some(c) = &self.certify {
            c.validate()?;
        }
        Ok(())
    }

    /// Runs Algorithm 4.1 on `nodes` LGL points. The first VMC run is a
    /// multistart over `guesses` ([`solve_multistart`]); every later run starts
    /// from the previous one moved along the improving direction.
    ///
    /// The result is the last accepted run's [`Solution`] (method
    /// `"sequential"`) with [`MethodData::Sequential`]: its subspace and the
    /// history of all runs. Its statistics add up the SQP iterations and QP
    /// solves of every run (rejected ones included); `wall_time` is the whole
    /// method's.
    ///
    /// # Errors
    ///
    /// Invalid settings ([`Sequential::validate`]) and everything
    /// [`solve_multistart`] rejects for the first run; a solve that does not
    /// converge is a status, not an error.
    pub fn solve<M: Model + Clone>(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        guesses: &[Guess],
        options: &SolveOptions,
    ) -> Result<Solution, TranscribeError> {
        self.validate()?;
        let start = Instant::now();
        let first = solve_multistart(&self.vmc, problem, nodes, guesses, options)?.best;
        let first_time = start.elapsed().as_secs_f64();
        self.iterate(problem, first, first_time, start, options)
    }

    /// Algorithm 4.1 from Step 2 on, starting from an existing polynomial-VMC
    /// `solution` of `problem` (its node count, prey and reference point; the
    /// later runs optimize the reference point if [`Sequential::vmc`] does).
    /// The result is as for [`Sequential::solve`], with `solution` as the first
    /// run of the history.
    ///
    /// # Errors
    ///
    /// Invalid settings; [`TranscribeError::Unsupported`] naming
    /// `solution.extras` unless `solution` is a VMC solution
    /// ([`MethodData::Vmc`]).
    pub fn improve<M: Model + Clone>(
        &self,
        problem: &Problem<M>,
        solution: &Solution,
        options: &SolveOptions,
    ) -> Result<Solution, TranscribeError> {
        self.validate()?;
        subspace_of(solution)?;
        let start = Instant::now();
        self.iterate(
            problem,
            solution.clone(),
            solution.stats.wall_time,
            start,
            options,
        )
    }

    /// Steps 2–7 of Algorithm 4.1 from the first run.
    fn iterate<M: Model + Clone>(
        &self,
        problem: &Problem<M>,
        first: Solution,
        first_time: f64,
        start: Instant,
        options: &SolveOptions,
    ) -> Result<Solution, TranscribeError> {
        let mut history = SequentialHistory::default();
        let mut record = SequentialIteration::first(&first, first_time);
        let mut totals = Totals::of(&first);
        let mut current = first;
        let mut warm = options.sqp.clone();
        warm.hessian = self.warm_hessian;
        let mut solver = SqpSolver::new(warm);
        // P5's box relative to the full one: a trust region carried over the runs.
        let mut radius: f64 = 1.0;
        let stop = loop {
            // Runs after the first are accepted only when they converged.
            if !current.converged_at_nodes() {
                break SequentialStop::FirstRunFailed;
            }
            // Step 2: the full-space check of Lemma 3.7.
            if let Some(settings) = &self.certify {
                let clock = Instant::now();
                let c = certify(problem, &current, settings)?;
                record.certify_time = clock.elapsed().as_secs_f64();
                record.residual = Some(c.residual_nnls);
                if c.is_optimal() {
                    break SequentialStop::FullSpaceOptimal;
                }
            }
            if record.iteration == self.max_iterations {
                break SequentialStop::IterationLimit;
            }
            let mut step = Step {
                problem,
                current: &current,
                options,
                solver: &mut solver,
                totals: &mut totals,
                record: &mut record,
                radius: &mut radius,
            };
            match self.advance(&mut step)? {
                Outcome::Accepted { run, nlp_time, xi } => {
                    let gain = current.cost - run.cost;
                    let next = SequentialIteration::run(record.iteration + 1, &run, nlp_time, xi);
                    history
                        .iterations
                        .push(std::mem::replace(&mut record, next));
                    current = *run;
                    if gain <= self.improvement_tol * current.cost.abs() {
                        break SequentialStop::SmallImprovement;
                    }
                }
                Outcome::Stop(stop) => break stop,
            }
        };
        history.iterations.push(record);
        history.stop = stop;
        history.total_time = start.elapsed().as_secs_f64();
        let mut sol = current;
        sol.method = Self::NAME.into();
        sol.stats.iterations = totals.iterations;
        sol.stats.qp_solves = totals.qp_solves;
        sol.stats.qp_iterations = totals.qp_iterations;
        sol.stats.wall_time = history.total_time;
        sol.extras = MethodData::Sequential {
            subspace: Box::new(std::mem::take(&mut sol.extras)),
            history,
        };
        Ok(sol)
    }

    /// Steps 3–7 after the run `step.current`: the gradients, then P5, P6 and
    /// the moved run, halving `ξ` after a worse run and shrinking the box after
    /// every `ξ ≥ ξ_min` failed. Times and rejections go into `step.record`.
    fn advance<M: Model + Clone>(
        &self,
        step: &mut Step<'_, M>,
    ) -> Result<Outcome, TranscribeError> {
        let here = subspace_of(step.current)?;
        let nodes = step.current.nodes();
        // Step 3: the gradients of P5 in all of X_s.
        let clock = Instant::now();
        let mut xs = self.parameter_nlp(step.problem, nodes, &here, step.options.obstacle_form)?;
        let z0 = xs.point(&here.pcps, here.tf);
        let lin = Linearization::at(&mut xs, &z0)?;
        step.record.derivative_time = clock.elapsed().as_secs_f64();
        loop {
            // Step 4: P5.
            let clock = Instant::now();
            let width = self.box_widths(&xs.layout(), &z0, step.current, *step.radius);
            let dir = p5(&lin, &width, &xs, &z0);
            step.record.lp_time += clock.elapsed().as_secs_f64();
            step.record.box_scale = self.step * *step.radius;
            let Some(dir) = dir else {
                return Ok(Outcome::Stop(SequentialStop::LpFailed));
            };
            step.record.lp_z = Some(dir.z);
            // Step 5: P6.
            let clock = Instant::now();
            let mut xi = self.p6(&mut xs, &z0, &dir.d, &lin.c_ineq);
            step.record.line_search_time += clock.elapsed().as_secs_f64();
            // Step 6: a direction below the tolerance (`z` is relative to the box).
            if -dir.z <= self.direction_tol || xi * dir.size * *step.radius <= self.direction_tol {
                return Ok(Outcome::Stop(SequentialStop::SmallDirection));
            }
            // Step 7: Algorithm 4.2 in the moved subspace, never worse than the last run.
            while xi >= self.xi_min {
                let z: Vec<f64> = z0.iter().zip(&dir.d).map(|(a, b)| a + xi * b).collect();
                let clock = Instant::now();
                // A moved subspace the lemmas reject, or a run that cannot be
                // read back, is a failed step like a worse run.
                let run = xs.decode(&z).ok().and_then(|moved| {
                    self.run(
                        step.solver,
                        step.problem,
                        step.current,
                        &moved,
                        step.options,
                    )
                    .ok()
                });
                let nlp_time = clock.elapsed().as_secs_f64();
                if let Some(run) = &run {
                    step.totals.add(run);
                }
                // Algorithm 4.1 judges runs at the nodes; the last run's
                // status says what the dense check found between them. With
                // obstacle rows between the nodes a run clear between them
                // is not traded for a cheaper one that cuts; without them
                // (`clearance_rounds = 0`, the dissertation's NLP) the nodes
                // alone decide.
                let rows = step.options.clearance_rounds > 0;
                let acceptable = |run: &Solution| {
                    run.converged_at_nodes()
                        && run.cost <= step.current.cost
                        && (!rows || run.is_success() || !step.current.is_success())
                };
                match run {
                    Some(run) if acceptable(&run) => {
                        // The next box grows when P6 took (nearly) the whole step
                        // and shrinks when it had to cut it short.
                        *step.radius = (4.0 * xi * *step.radius).clamp(MIN_RADIUS, self.max_box);
                        return Ok(Outcome::Accepted {
                            run: Box::new(run),
                            nlp_time,
                            xi,
                        });
                    }
                    other => step.record.rejected.push(RejectedStep {
                        xi,
                        box_scale: self.step * *step.radius,
                        cost: other.as_ref().map(|r| r.cost).filter(|c| c.is_finite()),
                        status: other.as_ref().map_or(Status::InvalidProblem, |r| r.status),
                        nlp_time,
                    }),
                }
                xi *= 0.5;
            }
            // No step along this direction helped: a smaller box, a new direction.
            *step.radius *= SHRINK;
            if *step.radius < MIN_RADIUS {
                return Ok(Outcome::Stop(SequentialStop::NoImprovement));
            }
        }
    }

    /// The VMC NLP with every parameter of `X_s` a variable, at the subspace `s`.
    fn parameter_nlp<M: Model + Clone>(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        s: &SubspacePoint,
        form: ConstraintForm,
    ) -> Result<VmcNlp<M>, TranscribeError> {
        let vmc = Vmc {
            prey: Prey::Nodes {
                values: s.prey.clone(),
            },
            reference: if self.move_reference {
                ReferencePoint::Optimized(s.reference.clone())
            } else {
                ReferencePoint::Fixed(s.reference.clone())
            },
        };
        // Modes beyond N − 1 repeat themselves at the nodes.
        let modes = self.prey_modes.min(nodes.saturating_sub(2));
        VmcNlp::with_free_prey(&vmc, problem, nodes, &Guess::StraightLine, modes, form)
    }

    /// P5's box half-widths `Δ_j` in the NLP variables (module docs, "Scaling").
    fn box_widths(
        &self,
        layout: &SubspaceLayout,
        z0: &[f64],
        sol: &Solution,
        radius: f64,
    ) -> Vec<f64> {
        let nodes = sol.nodes();
        let r0 = sol.positions.first().cloned().unwrap_or_default();
        let extent = sol
            .positions
            .iter()
            .map(|r| {
                r.iter()
                    .zip(&r0)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let length = if extent > 0.0 { extent } else { 1.0 };
        let step = self.step * radius;
        let mut w = vec![step * length; z0.len()];
        // A node moves in proportion to its share of the interval, N w_k / 2 (one
        // on average): the LGL nodes crowd near the ends, where a displacement
        // changes the velocities and accelerations (through D, D²) the most.
        if let Ok(lgl) = Lgl::new(nodes - 1) {
            let share = |k: usize| 0.5 * (nodes - 1) as f64 * lgl.weights()[k];
            for (j, &k) in layout.pcps.clone().zip(&layout.pcp_nodes) {
                w[j] *= share(k);
            }
        }
        if let Some(i) = layout.tf {
            // The variable is (t_f − t_0) / scale: a relative change of `step`.
            w[i] = step * z0[i].abs().max(f64::MIN_POSITIVE);
        }
        w
    }

    /// P6: the largest `ξ = 2^{−k} ≥ ξ_min` that keeps every inequality at most
    /// as violated as it is at `z0` (up to rounding); `ξ_min` if none does
    /// (Sec. 4.2: `ξ` is bounded below in practice).
    fn p6<M: Model>(&self, xs: &mut VmcNlp<M>, z0: &[f64], d: &[f64], g0: &[f64]) -> f64 {
        let dims = xs.dims();
        let (mut ce, mut ci) = (vec![0.0; dims.m_eq], vec![0.0; dims.m_ineq]);
        let mut xi: f64 = 1.0;
        while xi >= self.xi_min {
            let z: Vec<f64> = z0.iter().zip(d).map(|(a, b)| a + xi * b).collect();
            let ok = xs.constraints(&z, &mut ce, &mut ci).is_ok()
                && ci
                    .iter()
                    .zip(g0)
                    .all(|(g, g0)| *g <= g0.max(0.0) + 1e-10 * (1.0 + g0.abs()));
            if ok {
                return xi;
            }
            xi *= 0.5;
        }
        self.xi_min
    }

    /// One VMC run in the subspace `s`, started from its PCPs and `t_f` with
    /// the obstacle rows between the nodes of the run `from` it moves from,
    /// adding rows where it cuts as [`super::solve`] does; a run that stalls
    /// clear of the obstacles is restarted from its iterate with the other
    /// Hessian mode (as in [`solve_multistart`]).
    fn run<M: Model + Clone>(
        &self,
        solver: &mut SqpSolver,
        problem: &Problem<M>,
        from: &Solution,
        s: &SubspacePoint,
        options: &SolveOptions,
    ) -> Result<Solution, TranscribeError> {
        let start = Instant::now();
        let nodes = from.nodes();
        let vmc = Vmc {
            prey: Prey::Nodes {
                values: s.prey.clone(),
            },
            reference: match self.vmc.reference {
                ReferencePoint::Optimized(_) => ReferencePoint::Optimized(s.reference.clone()),
                _ => ReferencePoint::Fixed(s.reference.clone()),
            },
        };
        let mut nlp = VmcNlp::new(
            &vmc,
            problem,
            nodes,
            &Guess::StraightLine,
            options.obstacle_form,
        )?;
        let x0 = nlp.point(&s.pcps, s.tf);
        nlp.set_initial_point(x0.clone());
        let name = Transcription::<M>::name(&self.vmc);
        let parameters = nlp.dimensions().parameters;
        let rows = clearance::carried(problem, from, name, nodes, parameters)?;
        // A warm run converges in a few iterations or stalls: cap it, and let
        // the other Hessian mode finish a stalled one from where it stopped.
        let full = solver.settings().clone();
        let mut capped = full.clone();
        capped.max_iter = capped.max_iter.min(WARM_MAX_ITER);
        solver.set_settings(capped);
        let first = solve_clear(solver, &mut nlp, problem, &x0, rows.clone(), options);
        solver.set_settings(full);
        let (mut sol, x) = first?;
        if !sol.converged_at_nodes() && sol.check.max_node_penetration() <= 1e-6 {
            let mut other = solver.settings().clone();
            other.hessian = match sol.stats.hessian {
                HessianMode::Exact => HessianMode::Bfgs,
                _ => HessianMode::Exact,
            };
            let (retry, _) = solve_clear(
                &mut SqpSolver::new(other),
                &mut nlp,
                problem,
                &x,
                rows,
                options,
            )?;
            if retry.converged_at_nodes() {
                let before = sol.stats.clone();
                sol = retry;
                sol.stats.iterations += before.iterations;
                sol.stats.qp_solves += before.qp_solves;
                sol.stats.qp_iterations += before.qp_iterations;
            }
        }
        sol.stats.wall_time = start.elapsed().as_secs_f64();
        Ok(sol)
    }
}

/// The VMC subspace of a VMC solution (its PCPs, prey, reference point, `t_f`).
fn subspace_of(sol: &Solution) -> Result<SubspacePoint, TranscribeError> {
    match &sol.extras {
        MethodData::Vmc {
            pcps,
            prey,
            reference,
            ..
        } => Ok(SubspacePoint {
            pcps: pcps.clone(),
            tf: sol.tf,
            reference: reference.clone(),
            prey: prey.clone(),
        }),
        _ => Err(invalid(
            "solution.extras",
            "sequential VMC starts from a polynomial-VMC solution".into(),
        )),
    }
}

/// Values and first derivatives of the parameter NLP at a point (P5's data).
struct Linearization {
    grad: Vec<f64>,
    c_eq: Vec<f64>,
    c_ineq: Vec<f64>,
    /// Jacobians, constraints × variables.
    jac_eq: DMatrix<f64>,
    jac_ineq: DMatrix<f64>,
}

impl Linearization {
    fn at<M: Model>(nlp: &mut VmcNlp<M>, z: &[f64]) -> Result<Self, TranscribeError> {
        let d = nlp.dims();
        let fail = || {
            invalid(
                "sequential",
                "the subspace's derivatives are not finite".into(),
            )
        };
        let mut grad = vec![0.0; d.n];
        nlp.gradient(z, &mut grad).map_err(|_| fail())?;
        let (mut c_eq, mut c_ineq) = (vec![0.0; d.m_eq], vec![0.0; d.m_ineq]);
        nlp.constraints(z, &mut c_eq, &mut c_ineq)
            .map_err(|_| fail())?;
        let (pe, pi) = nlp.jacobian_pattern();
        let (mut ve, mut vi) = (vec![0.0; pe.len()], vec![0.0; pi.len()]);
        nlp.jacobian_values(z, &mut ve, &mut vi)
            .map_err(|_| fail())?;
        let mut jac_eq = DMatrix::zeros(d.m_eq, d.n);
        for ((&r, &c), &v) in pe.rows().iter().zip(pe.cols()).zip(&ve) {
            jac_eq[(r, c)] += v;
        }
        let mut jac_ineq = DMatrix::zeros(d.m_ineq, d.n);
        for ((&r, &c), &v) in pi.rows().iter().zip(pi.cols()).zip(&vi) {
            jac_ineq[(r, c)] += v;
        }
        if grad
            .iter()
            .chain(&c_eq)
            .chain(&c_ineq)
            .chain(jac_eq.iter())
            .chain(jac_ineq.iter())
            .any(|v| !v.is_finite())
        {
            return Err(fail());
        }
        Ok(Self {
            grad,
            c_eq,
            c_ineq,
            jac_eq,
            jac_ineq,
        })
    }
}

/// Solves P5 in `δ = d / Δ` with normalized rows; `None` if the LP fails.
fn p5<M: Model>(
    lin: &Linearization,
    width: &[f64],
    nlp: &VmcNlp<M>,
    z0: &[f64],
) -> Option<Direction> {
    let n = width.len();
    let nv = n + 1; // (δ, z)
    let scaled = |row: &[f64]| -> Vec<f64> { row.iter().zip(width).map(|(a, w)| a * w).collect() };
    let norm2 = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let norm1 = |v: &[f64]| v.iter().map(|x| x.abs()).sum::<f64>();
    let gj = scaled(&lin.grad);
    let nj = norm2(&gj);
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    // ∇J·δ / ‖·‖ − z ≤ 0 (a cost without gradient in X_s: only feasibility moves)
    let reach_j = if nj > 0.0 {
        let mut r: Vec<f64> = gj.iter().map(|g| g / nj).collect();
        let reach = norm1(&r);
        r.push(-1.0);
        rows.push(r);
        rhs.push(0.0);
        reach
    } else {
        0.0
    };
    for i in 0..lin.c_ineq.len() {
        let a = scaled(&lin.jac_ineq.row(i).iter().copied().collect::<Vec<_>>());
        let na = norm2(&a);
        if na == 0.0 {
            continue;
        }
        // A violated row counts as active: the LP stays feasible at δ = 0.
        let b = (-lin.c_ineq[i] / na).max(0.0);
        let mut r: Vec<f64> = a.iter().map(|x| x / na).collect();
        // Rows that cannot bind anywhere in the box are left out (ε-active set).
        if b > norm1(&r) + reach_j {
            continue;
        }
        r.push(-1.0);
        rows.push(r);
        rhs.push(b);
    }
    let a_in = DMatrix::from_fn(rows.len(), nv, |i, j| rows[i][j]);
    let mut eq_rows: Vec<Vec<f64>> = Vec::new();
    let mut eq_rhs = Vec::new();
    for i in 0..lin.c_eq.len() {
        let a = scaled(&lin.jac_eq.row(i).iter().copied().collect::<Vec<_>>());
        let na = norm2(&a);
        if na == 0.0 {
            continue;
        }
        let mut r: Vec<f64> = a.iter().map(|x| x / na).collect();
        r.push(0.0);
        eq_rows.push(r);
        eq_rhs.push(-lin.c_eq[i] / na);
    }
    let a_eq = DMatrix::from_fn(eq_rows.len(), nv, |i, j| eq_rows[i][j]);
    // −1 ≤ δ ≤ 1 within the NLP's variable bounds; z ≤ 0.
    let (mut lb, mut ub) = (vec![0.0; n], vec![0.0; n]);
    nlp.bounds(&mut lb, &mut ub);
    let mut lo = vec![-1.0f64; nv];
    let mut hi = vec![1.0f64; nv];
    for j in 0..n {
        lo[j] = lo[j].max((lb[j] - z0[j]) / width[j]);
        hi[j] = hi[j].min((ub[j] - z0[j]) / width[j]);
        if lo[j] > hi[j] {
            lo[j] = 0.0;
            hi[j] = 0.0;
        }
    }
    lo[n] = f64::NEG_INFINITY;
    hi[n] = 0.0;
    let mut c = vec![0.0; nv];
    c[n] = 1.0;
    let r = linprog(&c, &a_eq, &eq_rhs, &a_in, &rhs, &lo, &hi);
    if r.status != LinprogStatus::Optimal {
        return None;
    }
    let delta = &r.x[..n];
    Some(Direction {
        d: delta.iter().zip(width).map(|(x, w)| x * w).collect(),
        size: delta.iter().fold(0.0f64, |m, x| m.max(x.abs())),
        z: r.x[n].min(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::{RobotCase, robot};

    #[test]
    fn later_runs_keep_the_rows_and_stay_clear_between_the_nodes() {
        // robot Case 3's 25-node VMC minimum cuts between the nodes: the
        // first run adds rows, the moved runs start with them
        let p = robot(RobotCase::Three).unwrap();
        let method = Sequential {
            max_iterations: 3,
            certify: None,
            ..Sequential::default()
        };
        let sol = method
            .solve(&p, 25, &[Guess::Route], &SolveOptions::default())
            .unwrap();
        let MethodData::Sequential { history, .. } = &sol.extras else {
            panic!("sequential data")
        };
        assert!(sol.is_success(), "{:?} {}", sol.status, sol.message);
        assert!(!sol.stats.clearance.is_empty());
        assert!(history.iterations.len() > 1, "{:?}", history.stop);
    }
}

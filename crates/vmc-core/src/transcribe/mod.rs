//! Transcriptions: one [`Problem`], several methods, each producing an
//! [`NlpProblem`] for the SQP and turning its result back into a [`Solution`].
//!
//! - [`Baseline`]: full-space LGL collocation of states and controls (Sec. 3.4).
//! - [`Vmc`]: polynomial Virtual Motion Camouflage, the path control parameters
//!   at the LGL nodes with the boundary conditions computed by Lemmas 3.1–3.6
//!   (Ch. 3, Algorithm 3.4).
//! - [`Bvmc`]: B-spline augmented VMC, the prey a B-spline whose control points
//!   are optimized with the PCPs, boundary conditions by Lemmas 5.1–5.3
//!   (Ch. 5, Algorithm 5.4).
//!
//! On top of them, [`certify()`] checks any method's solution against the
//! full-space problem (Lemma 3.7), and [`Sequential`] improves the VMC
//! subspace run after run (Ch. 4, Algorithm 4.1).
//!
//! Every transcription reports its [`Dimensions`] (parameters, equality and
//! inequality constraints, Table 3.1), counted from the NLP it built.
//!
//! # Node convention
//!
//! `nodes` is always the **number of collocation points**, `N + 1` in the
//! dissertation's notation (`k = 0, …, N`, polynomial degree `N`). A "25-node"
//! solve has 25 points. The dissertation's tables say "n-node" without fixing the
//! convention; this library reads them as points, the literal meaning, and the
//! robot tests compare against them on that reading.
//!
//! # Initial guesses and local minima
//!
//! Obstacle problems have one local minimum per side of each obstacle. A
//! [`Guess`] is the starting trajectory: by default ([`Guess::Route`]) the
//! shortest route around the obstacles ([`crate::route`]) traversed at the
//! top speed, else the straight line, a waypoint path, a sampled trajectory,
//! or a previous [`Solution`] for warm starts and mesh refinement.
//! [`solve_routes`] solves from the `k` best routes (one per homotopy class)
//! in parallel, skipping those whose lower bound cannot beat the best found,
//! and keeps the best; [`solve_multistart`] does the same, one after the
//! other, for any list of guesses (for instance [`detour_guesses`], one
//! waypoint path per combination of sides of the obstacles that block the
//! straight line).
//!
//! # Example
//!
//! ```
//! use vmc_core::scenarios::breakwell;
//! use vmc_core::transcribe::{Baseline, Guess, SolveOptions, solve};
//!
//! let problem = breakwell(1.0 / 9.0)?;
//! let sol = solve(&Baseline::default(), &problem, 25, &Guess::StraightLine, &SolveOptions::default())?;
//! assert!(sol.is_success());
//! assert!((sol.cost - 4.0).abs() < 4e-3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod baseline;
mod bvmc;
pub mod bvmc_lemmas;
pub mod certify;
mod clearance;
mod flat;
mod flat_nlp;
mod fleet;
mod frame;
mod guess;
mod multistart;
mod phantom;
mod rates;
mod refine;
mod sequential;
mod vmc;
pub mod vmc_lemmas;

#[cfg(test)]
mod moving_tests;

pub use crate::solution::Dimensions;
pub use baseline::{Baseline, BaselineNlp};
pub use bvmc::{Bvmc, BvmcNlp, Gauge};
pub use certify::{ActiveConstraint, ActiveKind, Certificate, CertifySettings, Verdict, certify};
pub use fleet::{FleetMethod, FleetSolution, SeparationCheck, solve_fleet};
pub use guess::{
    Candidate, problem_routes, resolve_guess, route_candidates, route_guesses, route_trajectory,
};
pub use multistart::{TAIL_FACTOR, TAIL_MIN_ITERATIONS, solve_candidates, solve_routes};
pub use phantom::{
    CentralPhantom, Centralized, CentralizedPhantom, Decentralized, PHANTOM_CANDIDATES,
    PhantomCandidate, PhantomSolution, solve_centralized, solve_decentralized,
};
pub use refine::{Refine, refine_solution, solve_on_mesh};
pub use sequential::Sequential;
pub use vmc::{Prey, ReferencePoint, Vmc, VmcNlp};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::collocation::CollocationError;
use crate::geometry::{ConstraintForm, PassSide, Shape};
use crate::model::{Model, unwrap_angles};
use crate::nlp::{
    EvalError, HessianMode, NlpProblem, SqpResult, SqpSettings, SqpSolver, Status, WarmStart,
};
use crate::problem::Problem;
use crate::solution::{CheckTolerance, Solution, SolutionError};

/// Errors from transcribing a problem (bad input; a solve that does not converge
/// is a [`Status`], not an error).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TranscribeError {
    /// Fewer nodes than the boundary conditions (or the method) need.
    #[error("nodes: {nodes} nodes are too few (at least {min} needed{reason})")]
    TooFewNodes {
        /// The number given.
        nodes: usize,
        /// The minimum.
        min: usize,
        /// Why, e.g. ` for the boundary conditions`.
        reason: &'static str,
    },
    /// The initial guess does not fit the problem.
    #[error("guess.{field}: {reason}")]
    Guess {
        /// The field of the guess, e.g. `waypoints[1]`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The collocation rule could not be built (e.g. too many nodes).
    #[error("collocation: {0}")]
    Collocation(#[from] CollocationError),
    /// The solution could not be checked.
    #[error("solution: {0}")]
    Solution(#[from] SolutionError),
    /// Invalid solver settings.
    #[error("settings: {0}")]
    Settings(#[from] crate::nlp::SettingsError),
    /// The problem or the method's settings do not fit the method, e.g. polynomial
    /// VMC without a start position or with a prey of the wrong dimension.
    #[error("{field}: {reason}")]
    Unsupported {
        /// The field, e.g. `initial.position` or `prey.coefficients[1]`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The boundary-condition lemmas of polynomial VMC cannot be applied
    /// (Remark 3.3, Lemma 3.5).
    #[error(transparent)]
    Lemma(#[from] vmc_lemmas::LemmaError),
    /// The boundary-condition lemmas of BVMC cannot be applied (Lemmas 5.1–5.3).
    #[error(transparent)]
    SplineLemma(#[from] bvmc_lemmas::SplineLemmaError),
    /// An invalid mesh (its message names the field).
    #[error(transparent)]
    Mesh(#[from] crate::mesh::MeshError),
}

/// A trajectory sampled at increasing times (interpolated linearly).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Strictly increasing times; the last is the final-time guess.
    pub times: Vec<f64>,
    /// States per time.
    pub states: Vec<Vec<f64>>,
    /// Controls per time.
    pub controls: Vec<Vec<f64>>,
}

/// The starting trajectory of a solve.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Guess {
    /// The default: the shortest route from the start to the goal around the
    /// obstacles ([`crate::route`], [`route_guesses`]), traversed at the top
    /// speed the bounds allow (so `t_f` starts at the route's length over
    /// it), states and controls from the flat map along the route's tangent
    /// and curvature. Where nothing blocks the straight line, or the problem
    /// is not planar with a fixed start and goal, it is
    /// [`Guess::StraightLine`]. [`solve`] resolves it; a transcription given
    /// it directly samples the route over the problem's `t_f` guess.
    #[default]
    Route,
    /// The route of rank `k` ([`crate::route`]: the routes in distinct
    /// homotopy classes, which side of each obstacle, shortest first),
    /// turned into a trajectory as [`Guess::Route`] is; rank 0 is
    /// [`Guess::Route`]. A rank past the problem's routes is a
    /// [`TranscribeError::Guess`] naming `route_rank`.
    RouteRank(usize),
    /// A straight line from the start to the goal at constant speed over the
    /// final-time guess; states and controls from the flat map.
    StraightLine,
    /// A user's route: start → waypoints → goal with each corner rounded by
    /// an arc, then timed and mapped like [`Guess::Route`] (top speed,
    /// tangent headings, turn rates from the curvature), so that a solve
    /// from a user's route is as quick as one from ours. `path` is accepted
    /// for it when deserializing. Where the problem is not planar with a
    /// fixed start and goal it is [`Guess::Polyline`].
    #[serde(alias = "path")]
    Waypoints(Vec<Vec<f64>>),
    /// A polyline start → waypoints → goal at constant speed over the
    /// problem's final-time guess, corners kept; states and controls from the
    /// flat map (the guess of the dissertation's tables and of
    /// [`detour_guesses`]).
    Polyline(Vec<Vec<f64>>),
    /// A sampled trajectory, linearly interpolated (time scaled to the problem's
    /// interval; its last time is the final-time guess when `t_f` is free).
    Trajectory(Trajectory),
    /// A previous solution (of any node count), interpolated with its own
    /// Lagrange polynomial: warm starts and mesh refinement.
    Solution(Box<Solution>),
}

/// A transcription method.
pub trait Transcription<M: Model> {
    /// The NLP it builds.
    type Nlp: TranscribedNlp;

    /// The method's name in solutions (`baseline`, `vmc`, ...).
    fn name(&self) -> &'static str;

    /// Builds the NLP of `problem` on `nodes` collocation points (see the module
    /// docs for the convention) started from `guess`, with the obstacle rows in
    /// the default [`ConstraintForm`].
    ///
    /// # Errors
    ///
    /// [`TranscribeError::TooFewNodes`] below [`Problem::min_nodes`] (or the
    /// method's own minimum), [`TranscribeError::Guess`] for a guess that does
    /// not fit, [`TranscribeError::Collocation`] for unsupported node counts.
    fn transcribe(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
    ) -> Result<Self::Nlp, TranscribeError> {
        self.transcribe_with(problem, nodes, guess, ConstraintForm::default())
    }

    /// [`Transcription::transcribe`] with the obstacle rows written in `form`
    /// ([`SolveOptions::obstacle_form`]).
    ///
    /// # Errors
    ///
    /// As [`Transcription::transcribe`].
    fn transcribe_with(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        form: ConstraintForm,
    ) -> Result<Self::Nlp, TranscribeError>;
}

/// An NLP built by a transcription, which knows how to read its solution.
pub trait TranscribedNlp: NlpProblem {
    /// Dimensions of this NLP.
    fn dimensions(&self) -> Dimensions;

    /// The starting point built from the guess.
    fn initial_point(&self) -> &[f64];

    /// The [`Solution`] at an SQP result, with its dense check on `samples`
    /// samples.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Solution`] if the check fails (too few samples,
    /// non-finite values).
    fn solution(&mut self, result: &SqpResult, samples: usize)
    -> Result<Solution, TranscribeError>;

    /// [`TranscribedNlp::solution`] without the dense check (its `check`
    /// left empty): the path of a point, to look at rather than to judge.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Solution`] for non-finite values.
    fn unchecked_solution(&mut self, result: &SqpResult) -> Result<Solution, TranscribeError>;

    /// The variables the planar position at each node depends on, for
    /// obstacle rows between the nodes ([`SolveOptions::clearance_rounds`]); `None` (the
    /// default) where the method has no planar positions to give.
    fn node_position_support(&self) -> Option<Vec<Vec<usize>>> {
        None
    }

    /// The planar position at every node at `x`, into `out` (one per node).
    ///
    /// # Errors
    ///
    /// [`EvalError::Unsupported`] where [`TranscribedNlp::node_position_support`]
    /// is `None`.
    fn node_positions(&mut self, x: &[f64], out: &mut [[f64; 2]]) -> Result<(), EvalError> {
        let _ = (x, out);
        Err(EvalError::Unsupported("node_positions"))
    }

    /// The derivatives of every node's position at `x` on its
    /// [`TranscribedNlp::node_position_support`], into `out` (`out[k][i]` is
    /// `∂p_k/∂x_j` for the `i`-th variable `j` of node `k`'s support).
    ///
    /// # Errors
    ///
    /// As [`TranscribedNlp::node_positions`].
    fn node_position_jacobian(
        &mut self,
        x: &[f64],
        out: &mut [Vec<[f64; 2]>],
    ) -> Result<(), EvalError> {
        let _ = (x, out);
        Err(EvalError::Unsupported("node_position_jacobian"))
    }

    /// [`NlpProblem::hessian_values`] plus the curvature of the node
    /// positions weighted by `position_weights`, `Σ_k w_kᵀ ∇²p_k(x)` (one
    /// weight per node): the share of rows on the positions between the
    /// nodes that their positions' own second derivatives carry. The
    /// default is the Hessian alone, exact where the positions are linear in
    /// the variables (the baseline's are variables).
    ///
    /// # Errors
    ///
    /// As [`NlpProblem::hessian_values`].
    fn hessian_with_positions(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        position_weights: &[[f64; 2]],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let _ = position_weights;
        self.hessian_values(x, obj_factor, lambda_eq, lambda_ineq, out)
    }

    /// The final time at `x` (rows on moving discs, whose positions move
    /// with it).
    ///
    /// # Errors
    ///
    /// As [`TranscribedNlp::node_positions`].
    fn final_time(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let _ = x;
        Err(EvalError::Unsupported("final_time"))
    }

    /// The variable of a free final time and `∂t_f/∂x` of it; `None` for a
    /// fixed one (the default).
    fn final_time_variable(&self) -> Option<(usize, f64)> {
        None
    }
}

/// Options of [`solve`]: the SQP settings and the dense check.
///
/// Unknown fields are an error when deserializing (a misspelt setting must
/// not be ignored silently).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolveOptions {
    /// SQP settings. Default: [`SqpSettings::default`], whose
    /// [`crate::nlp::HessianMode::Auto`] lets each transcription choose: the
    /// baseline uses [`crate::nlp::HessianMode::Hybrid`] (damped BFGS, then
    /// Newton steps once the active set settles: its exact Hessian alone
    /// takes up to 152 iterations over the robot table, `cargo run --release
    /// --example tables -- --hessian exact`), VMC and BVMC damped BFGS,
    /// except on problems with one position component (Breakwell), where
    /// polynomial VMC's Hessian is exact (with a fixed `t_f` and reference
    /// point) and BVMC's Newton steps finish in 3 iterations.
    /// [`crate::solution::SolveStats::hessian`] reports the choice.
    pub sqp: SqpSettings,
    /// Samples of the dense trajectory check. Default 1000.
    pub dense_samples: usize,
    /// How far between the nodes a converged trajectory may cut into an
    /// obstacle or overshoot a bound and still be a success (beyond it the
    /// status is [`Status::ViolatedBetweenNodes`]). Default
    /// [`CheckTolerance::default`]: 1 % of an obstacle's depth, 5 % of a
    /// bound's range.
    pub check_tolerance: CheckTolerance,
    /// How many times a solve that converged at the nodes but cuts into an
    /// obstacle or a moving disc between them beyond the check's tolerance is solved
    /// again with obstacle rows at the cuts (at each local maximum of the
    /// penetration on the dense samples), from its last iterate; rows from
    /// earlier rounds stay. The rows hold on the same interpolant the dense
    /// check samples, and add no variable: VMC and BVMC keep their
    /// parameterization. `0` leaves such a solve
    /// [`Status::ViolatedBetweenNodes`]. Default [`CLEARANCE_ROUNDS`].
    pub clearance_rounds: usize,
    /// With `clearance_rounds > 0` and no rows carried by a warm start, the
    /// first solve starts with rows where the starting path wraps an
    /// obstacle (at the middle of each node interval it runs along the
    /// obstacle, see `clearance::predicted`): where the optimum lies against an
    /// obstacle its interpolant tends to cut in between the nodes, and a
    /// row found there only after the solve costs a second solve. Default
    /// `true`.
    pub predict_clearance: bool,
    /// How many times the SQP iterations or the wall time of the best valid
    /// attempt so far a multistart attempt may take before it is stopped
    /// ([`Status::Interrupted`]; [`solve_candidates`]). At least
    /// 1; `f64::INFINITY` (`null` in JSON) lets every attempt finish.
    /// Default [`TAIL_FACTOR`].
    #[serde(with = "crate::nlp::inf_as_null")]
    pub multistart_tail: f64,
    /// Mesh refinement after the solve ([`refine_solution`]): the baseline
    /// on refined meshes until the path is clear between the nodes; for VMC
    /// and BVMC the refined passes are the baseline started from their path.
    /// Default `None` (no refinement). [`solve`] applies it; the multistart
    /// functions do not (refine their best with [`refine_solution`]).
    pub refine: Option<Refine>,
    /// How an obstacle's `g(r) ≤ 0` is written in the NLP (see
    /// [`ConstraintForm`]), for the static obstacles and the moving discs.
    /// Default [`ConstraintForm::Squared`].
    pub obstacle_form: ConstraintForm,
}

/// The default of [`SolveOptions::clearance_rounds`]: robot Case 3's cuts
/// between the nodes (1–4 % of an obstacle's depth at 25 nodes) are gone
/// after one round for every method; a second and third catch the cuts a
/// first round moves.
pub const CLEARANCE_ROUNDS: usize = 3;

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            sqp: SqpSettings::default(),
            dense_samples: crate::geometry::MIN_DENSE_SAMPLES,
            check_tolerance: CheckTolerance::default(),
            clearance_rounds: CLEARANCE_ROUNDS,
            predict_clearance: true,
            multistart_tail: multistart::TAIL_FACTOR,
            refine: None,
            obstacle_form: ConstraintForm::default(),
        }
    }
}

impl SolveOptions {
    /// Checks the SQP settings and the check's tolerances.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Settings`], [`TranscribeError::Solution`] or
    /// [`TranscribeError::Unsupported`] (`multistart_tail`) naming the field.
    pub fn validate(&self) -> Result<(), TranscribeError> {
        self.sqp.validate()?;
        self.check_tolerance.validate()?;
        if self.multistart_tail.is_nan() || self.multistart_tail < 1.0 {
            return Err(TranscribeError::Unsupported {
                field: "multistart_tail".into(),
                reason: format!("must be at least 1, got {}", self.multistart_tail),
            });
        }
        if let Some(r) = &self.refine {
            r.validate()?;
        }
        Ok(())
    }
}

/// Transcribes `problem` with `method` on `nodes` points, solves it by SQP from
/// `guess` and returns the solution (whatever the status). A solve that
/// converged at the nodes but cuts into an obstacle or overshoots a bound
/// between them beyond [`SolveOptions::check_tolerance`] is
/// [`Status::ViolatedBetweenNodes`], not a success.
///
/// # Errors
///
/// A [`TranscribeError`] for invalid input (too few nodes, a guess that does not
/// fit, invalid settings); never for a solve that does not converge.
pub fn solve<M: Model + Clone, T: Transcription<M>>(
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    guess: &Guess,
    options: &SolveOptions,
) -> Result<Solution, TranscribeError> {
    options.validate()?;
    let mut solver = SqpSolver::new(options.sqp.clone());
    let sol = solve_with(&mut solver, method, problem, nodes, guess, options)?;
    match &options.refine {
        Some(r) => refine_solution(problem, sol, options, r),
        None => Ok(sol),
    }
}

/// [`solve`] with a caller-owned solver (its workspace is reused; the
/// settings are the solver's, not `options.sqp`): the dense check on
/// `options.dense_samples` samples judged by `options.check_tolerance`, and
/// up to `options.clearance_rounds` solves again with obstacle rows where
/// the path cuts between the nodes. A warm start from a solution of the same
/// NLP ([`Guess::Solution`]: the same method, nodes and parameters, as in
/// replanning) starts with that solution's rows
/// ([`crate::solution::SolveStats::clearance`]).
///
/// # Errors
///
/// As [`solve`].
pub fn solve_with<M: Model, T: Transcription<M>>(
    solver: &mut SqpSolver,
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    guess: &Guess,
    options: &SolveOptions,
) -> Result<Solution, TranscribeError> {
    options.check_tolerance.validate()?;
    let start = std::time::Instant::now();
    let guess = &resolve_guess(problem, guess)?;
    let mut nlp = method.transcribe_with(problem, nodes, guess, options.obstacle_form)?;
    let mut rows = match guess {
        Guess::Solution(prev) => {
            let parameters = nlp.dimensions().parameters;
            clearance::carried(problem, prev, method.name(), nodes, parameters)?
        }
        _ => Vec::new(),
    };
    let x0 = nlp.initial_point().to_vec();
    if rows.is_empty() && options.clearance_rounds > 0 && options.predict_clearance {
        rows = clearance::predicted(problem, &start_path(&mut nlp, &x0)?)?;
    }
    let (mut sol, _) = solve_clear(solver, &mut nlp, problem, &x0, rows, options)?;
    sol.stats.wall_time = start.elapsed().as_secs_f64();
    Ok(sol)
}

/// The path of `nlp`'s point `x0` (its nodes and interpolant; the
/// multipliers zero).
fn start_path<N: TranscribedNlp>(nlp: &mut N, x0: &[f64]) -> Result<Solution, TranscribeError> {
    let dims = nlp.dims();
    let at = SqpResult {
        x: x0.to_vec(),
        lambda_eq: vec![0.0; dims.m_eq],
        mu_ineq: vec![0.0; dims.m_ineq],
        z_lower: vec![0.0; dims.n],
        z_upper: vec![0.0; dims.n],
        c_eq: vec![0.0; dims.m_eq],
        c_ineq: vec![0.0; dims.m_ineq],
        ..SqpResult::default()
    };
    nlp.unchecked_solution(&at)
}

/// Solves `nlp` from `x0` with the obstacle rows `rows` (none, those a
/// warm start carries or those [`clearance::predicted`] from `x0`), judges the solution by the dense check and solves
/// again with rows at its cuts up to `options.clearance_rounds` times (see
/// [`solve_with`]). Returns the solution, its statistics covering every
/// solve, and the last iterate of the solve it comes from (the rows add no
/// variable). Carried rows that keep the solve from converging are dropped
/// and the solve repeated without them.
fn solve_clear<M: Model, N: TranscribedNlp>(
    solver: &mut SqpSolver,
    nlp: &mut N,
    problem: &Problem<M>,
    x0: &[f64],
    mut rows: Vec<clearance::ClearanceRow>,
    options: &SolveOptions,
) -> Result<(Solution, Vec<f64>), TranscribeError> {
    let tolerance = &options.check_tolerance;
    let samples = options.dense_samples;
    let mut effort = crate::solution::SolveStats::default();
    let add = |effort: &mut crate::solution::SolveStats, s: &Solution| {
        effort.iterations += s.stats.iterations;
        effort.qp_solves += s.stats.qp_solves;
        effort.qp_iterations += s.stats.qp_iterations;
    };
    // The first solve, with the carried rows if there are any.
    let mut first = None;
    if !rows.is_empty()
        && let Some(mut with) =
            clearance::WithClearance::new(nlp, problem, rows.clone(), options.obstacle_form)
    {
        let result = solver.solve(&mut with, x0);
        let mut sol = with.solution(&result, samples)?;
        sol.dimensions = with.dimensions();
        sol.judge(problem, tolerance);
        add(&mut effort, &sol);
        if sol.converged_at_nodes() {
            first = Some((sol, with.strip(&result)));
        }
    }
    let (mut sol, mut result) = match first {
        Some(f) => f,
        None => {
            rows.clear();
            let result = solver.solve(nlp, x0);
            let mut sol = nlp.solution(&result, samples)?;
            sol.judge(problem, tolerance);
            add(&mut effort, &sol);
            (sol, result)
        }
    };
    // The rows `sol` was solved with.
    let mut held = rows.len();
    for _ in 0..options.clearance_rounds {
        if sol.status != Status::ViolatedBetweenNodes {
            break;
        }
        let new = clearance::cuts(problem, &sol, tolerance.obstacle, samples, &rows)?;
        if new.is_empty() {
            break;
        }
        rows.extend(new);
        let form = options.obstacle_form;
        let Some(mut with) = clearance::WithClearance::new(nlp, problem, rows.clone(), form) else {
            break;
        };
        // The previous multipliers of the inner NLP, none yet for the rows.
        let mut mu = result.mu_ineq.clone();
        mu.resize(with.dims().m_ineq, 0.0);
        let again = solver.solve_warm(
            &mut with,
            WarmStart {
                x: &result.x,
                lambda_eq: &result.lambda_eq,
                mu_ineq: &mu,
            },
        );
        let mut next = with.solution(&again, samples)?;
        next.dimensions = with.dimensions();
        next.judge(problem, tolerance);
        add(&mut effort, &next);
        if !next.converged_at_nodes() {
            // Keep the converged path that cuts a little; say what failed.
            sol.message = format!(
                "{}; solved again with {} obstacle rows between the nodes, it ended {:?}",
                sol.message,
                rows.len(),
                next.stats.sqp_status
            );
            break;
        }
        sol = next;
        result = with.strip(&again);
        held = rows.len();
    }
    sol.stats.clearance_rows = held;
    sol.stats.clearance = rows[..held]
        .iter()
        .map(clearance::ClearanceRow::site)
        .collect();
    sol.stats.iterations = effort.iterations;
    sol.stats.qp_solves = effort.qp_solves;
    sol.stats.qp_iterations = effort.qp_iterations;
    Ok((sol, result.x))
}

/// One attempt of [`solve_multistart`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// The guess it started from.
    pub guess: Guess,
    /// How it ended.
    pub status: Status,
    /// Its cost.
    pub cost: f64,
    /// Its final time.
    pub tf: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// Clarabel's interior-point iterations (the QPs neither active-set
    /// method solved: elastic ones, mostly).
    #[serde(default)]
    pub qp_iterations: usize,
    /// Wall time of the solve, seconds.
    #[serde(default)]
    pub wall_time: f64,
    /// The side of each obstacle it passed on.
    pub sides: Vec<PassSide>,
    /// Whether it was feasible (converged, clear of obstacles at the nodes;
    /// [`Attempt::status`] says whether it is also clear between them).
    pub feasible: bool,
}

/// Result of [`solve_multistart`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultiStart {
    /// The converged solution of least cost (or, if none converged, the attempt
    /// with the smallest constraint violation).
    pub best: Solution,
    /// Index of `best` in `attempts`.
    pub best_index: usize,
    /// Every attempt, in the order tried.
    pub attempts: Vec<Attempt>,
}

/// What ranks a multistart attempt: feasible ones (converged and clear at the
/// nodes) first, of them the valid ones (clear between the nodes too, not
/// [`Status::ViolatedBetweenNodes`]) before the rest, each group by cost,
/// except that at
/// costs within [`Standing::TIE`] (relative: the same minimum, to rounding) a
/// `Solved` attempt beats a `SolvedAcceptable` one and, of two with the same
/// status, the one that took less work wins (whose guess is the one to solve
/// from again): SQP iterations plus the interior-point iterations of the QPs
/// Clarabel solved, each of which costs more than an SQP iteration with the
/// dense active-set QPs (a few elastic QPs can cost more than a whole solve
/// without them; `benches/RESULTS.md`, "Figures behind design choices"). The
/// others rank by their constraint violation.
#[derive(Debug, Clone, Copy)]
pub(super) struct Standing {
    feasible: bool,
    /// Within the dense check's tolerance between the nodes.
    valid: bool,
    cost: f64,
    /// The SQP's status at the nodes.
    status: Status,
    /// SQP iterations plus Clarabel's QP iterations.
    work: usize,
    infeasibility: f64,
}

impl Standing {
    const TIE: f64 = 1e-9;

    pub(super) fn beats(&self, other: &Standing) -> bool {
        match (self.feasible, other.feasible) {
            (true, false) => true,
            (false, true) => false,
            (false, false) => self.infeasibility < other.infeasibility,
            (true, true) if self.valid != other.valid => self.valid,
            (true, true) => {
                let tie = Self::TIE * other.cost.abs().max(1.0);
                let (a, b) = (
                    self.status == Status::Solved,
                    other.status == Status::Solved,
                );
                if (self.cost - other.cost).abs() > tie {
                    self.cost < other.cost
                } else if a != b {
                    a
                } else if self.work != other.work {
                    self.work < other.work
                } else {
                    self.cost < other.cost
                }
            }
        }
    }
}

/// Solves from each guess in turn and keeps the converged solution of least cost
/// (costs within 1e-9 relative are the same minimum, where a `Solved` attempt
/// is kept over a `SolvedAcceptable` one, and else the one that took fewer
/// SQP and Clarabel iterations).
///
/// An attempt that ends without converging but clear of the obstacles at the
/// nodes is restarted from its last iterate (as a [`Guess::Solution`], with a
/// fresh solver), first with the other [`HessianMode`], then with the same one:
/// near a minimum the SQP's line search can stall on a stale BFGS matrix, where
/// exact-Hessian Newton steps finish the solve.
///
/// # Errors
///
/// As [`solve`]; [`TranscribeError::Guess`] for an empty `guesses`.
pub fn solve_multistart<M: Model, T: Transcription<M>>(
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    guesses: &[Guess],
    options: &SolveOptions,
) -> Result<MultiStart, TranscribeError> {
    if guesses.is_empty() {
        return Err(TranscribeError::Guess {
            field: "guesses".into(),
            reason: "at least one guess is needed".into(),
        });
    }
    options.validate()?;
    let mut attempts = Vec::with_capacity(guesses.len());
    let mut best: Option<(usize, Solution)> = None;
    for (i, g) in guesses.iter().enumerate() {
        let (sol, attempt) = attempt(method, problem, nodes, g, options)?;
        attempts.push(attempt);
        let better = match &best {
            None => true,
            Some((j, b)) => Standing::of(&sol, attempts[i].feasible)
                .beats(&Standing::of(b, attempts[*j].feasible)),
        };
        if better {
            best = Some((i, sol));
        }
    }
    let (best_index, best) = best.expect("at least one attempt");
    Ok(MultiStart {
        best,
        best_index,
        attempts,
    })
}

impl Standing {
    /// The standing of a solution of a multistart.
    pub(super) fn of(s: &Solution, feasible: bool) -> Self {
        Standing {
            feasible,
            valid: s.is_success(),
            cost: s.cost,
            status: s.stats.sqp_status,
            work: s.stats.iterations + s.stats.qp_iterations,
            infeasibility: s.stats.kkt.feasibility_unscaled,
        }
    }
}

/// One attempt of a multistart: a solve from `g` with a fresh solver (nothing
/// of another local minimum's solve, BFGS matrix or QP working set, carries
/// over), restarted from its own iterate if it stalls clear of the obstacles
/// (see [`solve_multistart`]).
pub(super) fn attempt<M: Model, T: Transcription<M>>(
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    g: &Guess,
    options: &SolveOptions,
) -> Result<(Solution, Attempt), TranscribeError> {
    let mut sol = solve_with(
        &mut SqpSolver::new(options.sqp.clone()),
        method,
        problem,
        nodes,
        g,
        options,
    )?;
    if !sol.converged_at_nodes()
        && sol.status != Status::Interrupted
        && sol.check.max_node_penetration() <= 1e-6
        && sol.tf.is_finite()
    {
        // Restart a stalled attempt from its own iterate, first with the other
        // Hessian mode (a BFGS run that stalls next to a minimum finishes in a
        // few exact-Hessian Newton steps, and an exact run that crawls far from
        // one does better with BFGS), then with the same mode.
        let restart = Guess::Solution(Box::new(sol.clone()));
        let mut other = options.sqp.clone();
        let mut same = options.sqp.clone();
        (other.hessian, same.hessian) = match sol.stats.hessian {
            HessianMode::Exact => (HessianMode::Bfgs, HessianMode::Exact),
            _ => (HessianMode::Exact, HessianMode::Bfgs),
        };
        for settings in [other, same] {
            let mut solver = SqpSolver::new(settings);
            let again = solve_with(&mut solver, method, problem, nodes, &restart, options)?;
            if again.converged_at_nodes() {
                // The statistics cover both runs.
                let before = sol.stats.clone();
                sol = again;
                sol.stats.iterations += before.iterations;
                sol.stats.qp_solves += before.qp_solves;
                sol.stats.qp_iterations += before.qp_iterations;
                sol.stats.wall_time += before.wall_time;
                break;
            }
        }
    }
    let feasible = sol.converged_at_nodes() && sol.check.max_node_penetration() <= 1e-6;
    let attempt = Attempt {
        guess: g.clone(),
        status: sol.status,
        cost: sol.cost,
        tf: sol.tf,
        iterations: sol.stats.iterations,
        qp_iterations: sol.stats.qp_iterations,
        wall_time: sol.stats.wall_time,
        sides: sol.check.sides(),
        feasible,
    };
    Ok((sol, attempt))
}

/// The keep-out radius of an obstacle around its center (shape extent + buffer
/// + vehicle radius).
fn keep_out_radius(shape: &Shape, margin: f64, center: [f64; 2]) -> f64 {
    let extent = match shape {
        Shape::Circle { radius, .. } => *radius,
        Shape::Polygon { vertices } => vertices
            .iter()
            .map(|v| ((v[0] - center[0]).powi(2) + (v[1] - center[1]).powi(2)).sqrt())
            .fold(0.0, f64::max),
        Shape::Capsule { a, b, radius } => {
            0.5 * ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() + radius
        }
    };
    extent + margin
}

/// Geometric detour guesses around the obstacles that block the straight line.
///
/// The obstacles whose keep-out region the straight segment from the start to
/// the goal (at the final-time guess) comes within 10 % of are "blocking"; for
/// each combination of sides (left or right of each, looking from the start
/// toward the goal) one waypoint per blocking obstacle is placed beside it,
/// `1.2` keep-out radii from its center, in the order of the obstacles along the
/// line. Combinations whose waypoints fall inside an obstacle are dropped; the
/// rest are returned shortest path first, at most `max_guesses` of them. Without
/// blocking obstacles (or without a fixed start and goal) the result is the
/// straight line alone.
pub fn detour_guesses<M: Model>(problem: &Problem<M>, max_guesses: usize) -> Vec<Guess> {
    let obstacles = problem.obstacles();
    let start = problem.initial().position.clone();
    let goal = problem.final_position_at(problem.final_time().guess());
    let (Some(s), Some(g)) = (start, goal) else {
        return vec![Guess::StraightLine];
    };
    if obstacles.is_empty() || s.len() != 2 {
        return vec![Guess::StraightLine];
    }
    let (s, g) = ([s[0], s[1]], [g[0], g[1]]);
    let d = [g[0] - s[0], g[1] - s[1]];
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if len == 0.0 {
        return vec![Guess::StraightLine];
    }
    let (dir, left) = ([d[0] / len, d[1] / len], [-d[1] / len, d[0] / len]);
    // (position along the line, center, keep-out radius) of each blocking obstacle
    let mut blocking: Vec<(f64, [f64; 2], f64)> = Vec::new();
    for o in obstacles.as_slice() {
        let c = o.center();
        let r = keep_out_radius(&o.shape(), o.buffer() + obstacles.vehicle_radius(), c);
        let along = ((c[0] - s[0]) * dir[0] + (c[1] - s[1]) * dir[1]).clamp(0.0, len);
        let q = [s[0] + along * dir[0], s[1] + along * dir[1]];
        let dist = ((c[0] - q[0]).powi(2) + (c[1] - q[1]).powi(2)).sqrt();
        if dist < 1.1 * r {
            blocking.push((along, c, r));
        }
    }
    if blocking.is_empty() {
        return vec![Guess::StraightLine];
    }
    blocking.sort_by(|a, b| a.0.total_cmp(&b.0));
    // 2^k combinations; beyond 10 blocking obstacles only the first 10 vary.
    let k = blocking.len().min(10);
    let mut paths: Vec<(f64, Vec<Vec<f64>>)> = Vec::new();
    'combo: for mask in 0..(1usize << k) {
        let mut pts = Vec::with_capacity(blocking.len());
        for (i, &(_, c, r)) in blocking.iter().enumerate() {
            let side = if i < k && mask & (1 << i) != 0 {
                -1.0
            } else {
                1.0
            };
            let p = [
                c[0] + side * 1.2 * r * left[0],
                c[1] + side * 1.2 * r * left[1],
            ];
            if obstacles.first_containing(p).is_some() {
                continue 'combo;
            }
            pts.push(vec![p[0], p[1]]);
        }
        let mut length = 0.0;
        let mut prev = s;
        for p in pts.iter().map(|p| [p[0], p[1]]).chain([g]) {
            length += ((p[0] - prev[0]).powi(2) + (p[1] - prev[1]).powi(2)).sqrt();
            prev = p;
        }
        paths.push((length, pts));
    }
    paths.sort_by(|a, b| a.0.total_cmp(&b.0));
    let guesses: Vec<Guess> = paths
        .into_iter()
        .take(max_guesses.max(1))
        .map(|(_, p)| Guess::Polyline(p))
        .collect();
    if guesses.is_empty() {
        vec![Guess::StraightLine]
    } else {
        guesses
    }
}

/// Per-node rows of values (states or controls).
pub type Rows = Vec<Vec<f64>>;

/// The final time `guess` starts from: with a free `t_f`, a solution's `t_f`
/// or a trajectory's last time, clamped into the bounds and at least `margin`
/// after `t_0`; otherwise the problem's guess.
pub(crate) fn guess_final_time<M: Model>(problem: &Problem<M>, guess: &Guess, margin: f64) -> f64 {
    let (t0, tf_guess) = (problem.t0(), problem.final_time().guess());
    if !problem.final_time().is_free() {
        return tf_guess;
    }
    let tf = match guess {
        Guess::Solution(s) => s.tf,
        Guess::Trajectory(t) => *t.times.last().unwrap_or(&tf_guess),
        _ => tf_guess,
    };
    let (lo, hi) = problem.final_time().bounds();
    tf.clamp(lo.max(t0 + margin), hi)
}

/// States and controls of `guess` at `times` (ascending, on `[t0, tf]` with `tf`
/// the final-time guess), clamped into the bounds; for transcriptions.
///
/// # Errors
///
/// [`TranscribeError::Guess`] naming the field of a guess that does not fit.
pub fn guess_at<M: Model>(
    problem: &Problem<M>,
    guess: &Guess,
    times: &[f64],
) -> Result<(Rows, Rows), TranscribeError> {
    let dims = problem.dims();
    let (t0, tf) = (problem.t0(), *times.last().unwrap_or(&problem.t0()));
    let bad = |field: String, reason: String| TranscribeError::Guess { field, reason };
    if matches!(
        guess,
        Guess::Route | Guess::RouteRank(_) | Guess::Waypoints(_)
    ) {
        return guess_at(problem, &resolve_guess(problem, guess)?, times);
    }
    let (mut states, mut controls) = match guess {
        Guess::Route | Guess::RouteRank(_) | Guess::Waypoints(_) => {
            unreachable!("resolved above")
        }
        Guess::StraightLine | Guess::Polyline(_) => {
            let n_a = dims.n_a;
            let start = problem
                .initial()
                .position
                .clone()
                .unwrap_or_else(|| vec![0.0; n_a]);
            let goal = problem
                .final_position_at(tf)
                .unwrap_or_else(|| start.clone());
            let mut pts = vec![start];
            if let Guess::Polyline(w) = guess {
                for (i, p) in w.iter().enumerate() {
                    if p.len() != n_a || p.iter().any(|v| !v.is_finite()) {
                        return Err(bad(
                            format!("waypoints[{i}]"),
                            format!("must have {n_a} finite entries"),
                        ));
                    }
                    pts.push(p.clone());
                }
            }
            pts.push(goal);
            polyline(problem, &pts, times)
        }
        Guess::Trajectory(tr) => {
            let n = tr.times.len();
            if n < 2 || tr.states.len() != n || tr.controls.len() != n {
                return Err(bad(
                    "trajectory".into(),
                    "needs at least two times and one state and control row per time".into(),
                ));
            }
            if tr.times.windows(2).any(|w| w[0] >= w[1]) || tr.times.iter().any(|t| !t.is_finite())
            {
                return Err(bad(
                    "trajectory.times".into(),
                    "must be finite and increasing".into(),
                ));
            }
            for (k, (x, u)) in tr.states.iter().zip(&tr.controls).enumerate() {
                if x.len() != dims.n_x || u.len() != dims.n_u {
                    return Err(bad(
                        format!("trajectory.states[{k}]"),
                        format!("needs {} states and {} controls", dims.n_x, dims.n_u),
                    ));
                }
            }
            let (a, b) = (tr.times[0], tr.times[n - 1]);
            let mut xs = Vec::with_capacity(times.len());
            let mut us = Vec::with_capacity(times.len());
            for &t in times {
                let s = a + (t - t0) / (tf - t0) * (b - a);
                let j = tr.times.partition_point(|&ti| ti <= s).clamp(1, n - 1);
                let w = ((s - tr.times[j - 1]) / (tr.times[j] - tr.times[j - 1])).clamp(0.0, 1.0);
                let lerp = |p: &[f64], q: &[f64]| -> Vec<f64> {
                    p.iter().zip(q).map(|(p, q)| p + w * (q - p)).collect()
                };
                xs.push(lerp(&tr.states[j - 1], &tr.states[j]));
                us.push(lerp(&tr.controls[j - 1], &tr.controls[j]));
            }
            (xs, us)
        }
        Guess::Solution(sol) => {
            if sol.states.first().map(Vec::len) != Some(dims.n_x)
                || sol.controls.first().map(Vec::len) != Some(dims.n_u)
            {
                return Err(bad(
                    "solution".into(),
                    format!("needs {} states and {} controls", dims.n_x, dims.n_u),
                ));
            }
            let b = sol
                .interpolator()
                .map_err(|e| bad("solution.times".into(), e.to_string()))?;
            let mut xs = Vec::with_capacity(times.len());
            let mut us = Vec::with_capacity(times.len());
            let mut col = vec![0.0; sol.times.len()];
            let mut at = |rows: &[Vec<f64>], i: usize, s: f64| {
                for (c, r) in col.iter_mut().zip(rows) {
                    *c = r[i];
                }
                b.eval(&col, s).unwrap_or(0.0)
            };
            for &t in times {
                let s = sol.t0 + (t - t0) / (tf - t0) * (sol.tf - sol.t0);
                xs.push((0..dims.n_x).map(|i| at(&sol.states, i, s)).collect());
                us.push((0..dims.n_u).map(|i| at(&sol.controls, i, s)).collect());
            }
            (xs, us)
        }
    };
    if let Some(h) = problem.heading_state() {
        let mut theta: Vec<f64> = states.iter().map(|x| x[h]).collect();
        if let Some(th0) = problem.initial().heading {
            theta[0] = th0;
        }
        unwrap_angles(&mut theta);
        for (x, th) in states.iter_mut().zip(theta) {
            x[h] = th;
        }
    }
    for x in &mut states {
        for (v, b) in x.iter_mut().zip(problem.state_bounds()) {
            *v = v.clamp(b.lower, b.upper);
        }
    }
    for u in &mut controls {
        for (v, b) in u.iter_mut().zip(problem.control_bounds()) {
            *v = v.clamp(b.lower, b.upper);
        }
    }
    Ok((states, controls))
}

/// States and controls along the polyline `pts` traversed at constant speed over
/// `[times[0], times.last()]`, from the flat map (`ṙ` along each segment, `r̈ = 0`).
fn polyline<M: Model>(
    problem: &Problem<M>,
    pts: &[Vec<f64>],
    times: &[f64],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let dims = problem.dims();
    let n_a = dims.n_a;
    let seg_len: Vec<f64> = pts
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(&w[1])
                .map(|(a, b)| (b - a).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let total: f64 = seg_len.iter().sum();
    let (t0, tf) = (times[0], *times.last().unwrap_or(&times[0]));
    let speed = if tf > t0 { total / (tf - t0) } else { 0.0 };
    let rdd = vec![0.0; n_a];
    let mut xs = Vec::with_capacity(times.len());
    let mut us = Vec::with_capacity(times.len());
    for &t in times {
        let mut s = speed * (t - t0);
        let mut seg = 0;
        while seg + 1 < seg_len.len() && s > seg_len[seg] {
            s -= seg_len[seg];
            seg += 1;
        }
        let (a, b, l) = (&pts[seg], &pts[seg + 1], seg_len[seg]);
        let w = if l > 0.0 {
            (s / l).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let r: Vec<f64> = a.iter().zip(b).map(|(a, b)| a + w * (b - a)).collect();
        let rd: Vec<f64> = a
            .iter()
            .zip(b)
            .map(|(a, b)| if l > 0.0 { (b - a) / l * speed } else { 0.0 })
            .collect();
        let mut x = vec![0.0; dims.n_x];
        let mut u = vec![0.0; dims.n_u];
        problem.model().flat_map(&r, &rd, &rdd, t, &mut x, &mut u);
        xs.push(x);
        us.push(u);
    }
    (xs, us)
}

#[cfg(test)]
mod standing_tests {
    use super::*;

    fn at(feasible: bool, cost: f64, status: Status, infeasibility: f64) -> Standing {
        Standing {
            feasible,
            valid: true,
            cost,
            status,
            work: 10,
            infeasibility,
        }
    }

    #[test]
    fn multistart_attempts_rank_by_feasibility_cost_then_status() {
        let solved = at(true, 120.316, Status::Solved, 0.0);
        let acceptable = at(true, 120.316 - 4e-13, Status::SolvedAcceptable, 0.0);
        // the same minimum to rounding: the fully converged attempt wins, either way round
        assert!(solved.beats(&acceptable));
        assert!(!acceptable.beats(&solved));
        // a clearly lower cost wins whatever the status
        let lower = at(true, 120.0, Status::SolvedAcceptable, 0.0);
        assert!(lower.beats(&solved) && !solved.beats(&lower));
        // two Solved attempts at the same minimum: the one with less work
        // (SQP plus Clarabel iterations), whatever the last bits of the
        // costs; else the lower cost
        let quick = Standing {
            work: 4,
            ..at(true, 120.316 + 7e-14, Status::Solved, 0.0)
        };
        assert!(quick.beats(&solved) && !solved.beats(&quick));
        assert!(at(true, 120.316 - 1e-12, Status::Solved, 0.0).beats(&solved));
        assert!(!at(true, 120.316 + 1e-6, Status::Solved, 0.0).beats(&solved));
        // feasible beats infeasible; infeasible ones by their violation
        let stuck = at(false, 100.0, Status::MaxIterations, 1e-2);
        assert!(lower.beats(&stuck) && !stuck.beats(&lower));
        assert!(at(false, 130.0, Status::MaxIterations, 1e-3).beats(&stuck));
        // a path clear between the nodes beats a cheaper one through an
        // obstacle between them, which beats an infeasible one
        let cutting = Standing {
            valid: false,
            ..at(true, 110.0, Status::Solved, 0.0)
        };
        assert!(solved.beats(&cutting) && !cutting.beats(&solved));
        assert!(cutting.beats(&stuck) && !stuck.beats(&cutting));
        let cheaper_cut = Standing {
            cost: 105.0,
            ..cutting
        };
        assert!(cheaper_cut.beats(&cutting));
    }
}

//! Statuses and results of a solve.

use super::settings::HessianMode;
use serde::{Deserialize, Serialize};

/// How a solve ended. Every status comes with the best iterate in [`SqpResult`].
///
/// The default is [`Status::Unsolved`]: a result that no solve has filled in
/// neither succeeded nor failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[non_exhaustive]
pub enum Status {
    /// No solve has run: the status of a default-constructed result (and of
    /// a stored solution that does not record its SQP's status). Never
    /// returned by a solve.
    #[default]
    Unsolved,
    /// Scaled KKT conditions met to `tol`, `tol_feasibility`, `tol_complementarity`.
    Solved,
    /// KKT conditions met to `acceptable_tol` only, and progress stalled.
    SolvedAcceptable,
    /// `max_iter` reached.
    MaxIterations,
    /// `max_time` reached.
    MaxTime,
    /// A stationary point of the constraint violation that is not feasible
    /// (see [`SqpResult::infeasibility_stationarity`]).
    LocallyInfeasible,
    /// The merit line search found no acceptable step.
    LineSearchFailed,
    /// The QP solver failed even after Hessian reset and elastic mode.
    NumericalError,
    /// The objective decreased below `-1e20` (scaled) at a feasible point, or
    /// `|x|` exceeded `1e20`: the problem is probably unbounded.
    Diverging,
    /// The problem is malformed (see [`SqpResult::message`]); no iteration ran.
    InvalidProblem,
    /// A callback returned [`super::EvalError::Abort`].
    UserAbort,
    /// The solve's [`super::Interrupt`] was raised (a multistart stopping an
    /// attempt that cannot win, Ctrl-C in Python); the best iterate so far.
    Interrupted,
    /// Never returned by the SQP: a trajectory solve whose SQP converged at
    /// the nodes (`Solved` or `SolvedAcceptable`, kept in
    /// `SolveStats::sqp_status`) but whose dense check finds an obstacle
    /// penetrated or a bound violated between the nodes beyond the check's
    /// tolerance (`CheckTolerance` of the solution module). More nodes or
    /// mesh refinement bring it below.
    ViolatedBetweenNodes,
}

impl Status {
    /// `true` for [`Status::Solved`] and [`Status::SolvedAcceptable`].
    pub fn is_success(self) -> bool {
        matches!(self, Status::Solved | Status::SolvedAcceptable)
    }

    /// `true` where the SQP converged: [`Status::is_success`], or
    /// [`Status::ViolatedBetweenNodes`] (converged at the nodes only).
    pub fn converged_at_nodes(self) -> bool {
        self.is_success() || self == Status::ViolatedBetweenNodes
    }

    /// Every status, in declaration order (for bindings that mirror the enum).
    pub const ALL: [Status; 13] = [
        Status::Unsolved,
        Status::Solved,
        Status::SolvedAcceptable,
        Status::MaxIterations,
        Status::MaxTime,
        Status::LocallyInfeasible,
        Status::LineSearchFailed,
        Status::NumericalError,
        Status::Diverging,
        Status::InvalidProblem,
        Status::UserAbort,
        Status::Interrupted,
        Status::ViolatedBetweenNodes,
    ];
}

/// Scaled KKT residuals of an iterate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct KktResiduals {
    /// `||∇f + J_E^T lambda + J_I^T mu - z_L + z_U||_inf / s_d` (scaled problem).
    pub stationarity: f64,
    /// Maximum scaled constraint violation (equalities, inequalities; bounds are
    /// kept exactly).
    pub feasibility: f64,
    /// Maximum `|mu_i c_i|` and `|z (x - bound)|` (scaled).
    pub complementarity: f64,
    /// Maximum *unscaled* constraint violation.
    pub feasibility_unscaled: f64,
}

/// Evaluation counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct EvalCounts {
    /// Objective evaluations.
    pub objective: usize,
    /// Gradient evaluations.
    pub gradient: usize,
    /// Constraint evaluations.
    pub constraints: usize,
    /// Jacobian evaluations.
    pub jacobian: usize,
    /// Hessian evaluations.
    pub hessian: usize,
}

/// Wall-time breakdown in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Timings {
    /// Total solve time.
    pub total: f64,
    /// Time in user callbacks (functions and derivatives).
    pub evaluation: f64,
    /// Time in the QP solves (Clarabel's setup, data updates and solves, and
    /// the active-set iterations before them).
    pub qp: f64,
    /// Everything else (linear algebra of the SQP, BFGS, PD-ification, line search).
    pub other: f64,
}

/// Result of [`super::SqpSolver::solve`]; the best iterate for every status.
///
/// Multipliers follow `L = f + lambda^T c_E + mu^T c_I - z_L^T (x - lb) + z_U^T (x - ub)`
/// with `mu, z_L, z_U >= 0`, in the units of the *unscaled* problem.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SqpResult {
    /// Final status.
    pub status: Status,
    /// Human-readable detail (the invalid field, the abort message, ...).
    pub message: String,
    /// Best iterate.
    pub x: Vec<f64>,
    /// Objective at `x`.
    pub f: f64,
    /// Equality multipliers `lambda`.
    pub lambda_eq: Vec<f64>,
    /// Inequality multipliers `mu >= 0`.
    pub mu_ineq: Vec<f64>,
    /// Lower-bound multipliers `z_L >= 0`.
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers `z_U >= 0`.
    pub z_upper: Vec<f64>,
    /// Equality constraint values at `x`.
    pub c_eq: Vec<f64>,
    /// Inequality constraint values at `x`.
    pub c_ineq: Vec<f64>,
    /// KKT residuals at `(x, multipliers)`.
    pub kkt: KktResiduals,
    /// For [`Status::LocallyInfeasible`]: `||J^T y - z_L + z_U||_inf` of the
    /// multipliers `y` (normalized to `||y||_inf <= 1`, the subgradient of the
    /// ℓ1 violation) of the feasibility QP — small at a stationary point of
    /// the violation. `NaN` otherwise.
    pub infeasibility_stationarity: f64,
    /// SQP iterations (accepted steps).
    pub iterations: usize,
    /// QP solves (including resolves for working-set repair and SOC).
    pub qp_solves: usize,
    /// Total Clarabel interior-point iterations.
    pub qp_iterations: usize,
    /// QP solves (of `qp_solves`, second-order corrections included)
    /// answered by the active-set iterations from the predicted active set.
    #[serde(default)]
    pub qp_predicted: usize,
    /// Equality-constrained QPs (one linear solve each) of the active-set
    /// iterations that try the predicted active set before Clarabel.
    #[serde(default)]
    pub eqp_solves: usize,
    /// QP solves (of `qp_solves`) that the dual active-set method took from
    /// nothing after the active-set iterations gave up.
    #[serde(default)]
    pub dual_solves: usize,
    /// Iterations whose QP had the exact Hessian (all of them with
    /// [`HessianMode::Exact`], those of the Newton phase with
    /// [`HessianMode::Hybrid`]).
    #[serde(default)]
    pub exact_hessian_iterations: usize,
    /// Evaluation counts.
    pub evals: EvalCounts,
    /// Wall-time breakdown.
    pub timings: Timings,
    /// The Hessian mode used ([`HessianMode::Auto`] resolved; `Auto` only for
    /// a problem rejected before solving).
    #[serde(default)]
    pub hessian: HessianMode,
}

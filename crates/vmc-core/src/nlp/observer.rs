//! Per-iteration data of a solve, typed: an [`IterationObserver`] passed to
//! [`SqpSolver::set_observer`](super::SqpSolver::set_observer) receives one
//! [`IterationRecord`] per accepted SQP step, with the values of that
//! step's iteration-log line (which stays as it is), so that callers need
//! not parse the log.

/// Which QP gave an iteration's step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Subproblem {
    /// The QP from the last QP's active set (active-set iterations, the
    /// dual method, the sparse KKT system or the equality-constrained QP
    /// on Clarabel), verified as the QP's solution. Log tag `as`.
    ActiveSet,
    /// The QP of the working set on Clarabel. Log tag `ok`.
    Full,
    /// The ℓ1-elastic QP (the linearization was inconsistent). Log tag `el`.
    Elastic,
}

impl Subproblem {
    /// The iteration log's tag (column `qp`).
    pub fn tag(self) -> &'static str {
        match self {
            Subproblem::Elastic => "el",
            Subproblem::ActiveSet => "as",
            Subproblem::Full => "ok",
        }
    }
}

/// One accepted SQP step: the values of its iteration-log line. Residuals,
/// merit and penalty refer to the scaled problem, as in the log.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct IterationRecord {
    /// Iterations done, this one included (`1` for the first step; the
    /// last record's equals [`SqpResult::iterations`](super::SqpResult::iterations)
    /// unless the solve ended before a step). Log column `iter`.
    pub iteration: usize,
    /// Unscaled objective at the new point (`objective`).
    pub objective: f64,
    /// Maximum constraint violation of the problem as stated (unscaled) at
    /// the new point (`inf_pr`).
    pub infeasibility: f64,
    /// Scaled stationarity at the new point with this step's multipliers (`inf_du`).
    pub stationarity: f64,
    /// `||d||_inf` of the QP step (`||d||`).
    pub step_norm: f64,
    /// The line search's step length `alpha` (`1` for a second-order correction).
    pub step_length: f64,
    /// The accepted point is a second-order correction's (`alpha` shows `soc`).
    pub second_order_correction: bool,
    /// ℓ1 merit function at the new point (`merit`).
    pub merit: f64,
    /// Merit penalty `nu` of the step (`nu`).
    pub penalty: f64,
    /// Which QP gave the step (`qp`).
    pub subproblem: Subproblem,
    /// Clarabel iterations of the step's last QP solve (`qp_it`).
    pub qp_iterations: usize,
    /// Inequalities in the QP's working set (`ws`).
    pub working_set: usize,
    /// Augmented-Lagrangian weight of the exact Hessian's convexification (`rho_aug`).
    pub rho_aug: f64,
    /// Diagonal shift of the exact Hessian (`delta`).
    pub hessian_shift: f64,
    /// Constraints in the augmented term (`n_act`).
    pub n_active: usize,
    /// Step bound for the next QP, infinite when none (`bound`).
    pub step_bound: f64,
}

/// Receives the solve's [`IterationRecord`]s. Closures
/// `FnMut(&IterationRecord) + Send` are observers.
pub trait IterationObserver: Send {
    /// Called once per accepted step, after its log line.
    fn iteration(&mut self, record: &IterationRecord);
}

impl<F: FnMut(&IterationRecord) + Send> IterationObserver for F {
    fn iteration(&mut self, record: &IterationRecord) {
        self(record);
    }
}

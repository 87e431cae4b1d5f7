//! The solution of a transcribed problem, whatever the method.
//!
//! Data flows one way: problem → transcription → NLP → SQP → [`Solution`]. A
//! solution holds the nodal values (times, states, controls, positions and
//! velocities `ṙ`), the multipliers, the solver's statistics, the dimensions of the
//! NLP that was solved (Table 3.1) and a [`TrajectoryCheck`] of the finished
//! trajectory: the obstacle constraints and the state and control bounds hold at
//! the nodes only, so the check samples the interpolant densely (at least
//! [`MIN_DENSE_SAMPLES`] times) and reports what happens between them.
//!
//! Between the nodes the trajectory is the Lagrange polynomial through the nodal
//! values (barycentric form, [`Solution::interpolate`]); that is the interpolant
//! of every LGL-based method (Sec. 2.2). A solution on a mesh of several
//! intervals ([`crate::mesh`]) is the Lagrange polynomial of each interval
//! ([`Solution::intervals`]), and a refined one carries its mesh history
//! ([`Solution::refinement`]). Method-specific data (VMC's path control
//! parameters, prey and reference point) goes in [`MethodData`].

use serde::{Deserialize, Serialize};
use thiserror::Error;

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::collocation::CollocationError;
pub use crate::geometry::MIN_DENSE_SAMPLES;
use crate::geometry::{
    GeometryError, MovingClearance, PassSide, PathCheck, check_moving_nodes, check_moving_path,
};
use crate::mesh::{Mesh, Piecewise};
use crate::model::{Bound, Model};
use crate::nlp::{EvalCounts, HessianMode, KktResiduals, SqpResult, Status, Timings};
use crate::problem::Problem;

/// Dimensions of the NLP a transcription built (Tables 3.1 / 5.1), counted from
/// the NLP itself, not from a formula.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dimensions {
    /// Number of nodes (points) of the transcription.
    pub nodes: usize,
    /// Number of optimization parameters (NLP variables).
    pub parameters: usize,
    /// Number of equality constraints.
    pub equalities: usize,
    /// Number of inequality constraints (variable bounds not counted).
    pub inequalities: usize,
    /// Number of variables with at least one finite bound.
    pub bounded_parameters: usize,
}

/// Errors from evaluating or checking a solution.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SolutionError {
    /// The interpolant could not be built or evaluated (e.g. a non-finite time).
    #[error("interpolation: {0}")]
    Interpolation(#[from] CollocationError),
    /// The dense obstacle check failed (e.g. non-finite positions).
    #[error("dense check: {0}")]
    Geometry(#[from] GeometryError),
    /// A tolerance of the check is negative or NaN.
    #[error("check_tolerance.{field}: must be non-negative (got {value})")]
    Tolerance {
        /// `obstacle` or `bound`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// Too few samples for a dense check.
    #[error("samples: a dense check needs at least {min} samples (got {got})")]
    TooFewSamples {
        /// The minimum.
        min: usize,
        /// The number given.
        got: usize,
    },
}

/// Lagrange multipliers of the NLP, arranged by meaning
/// (`L = f + λᵀ c_E + μᵀ c_I`, see [`crate::nlp`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Multipliers {
    /// Multipliers of the dynamics constraints per node (`n_x` each; the baseline's
    /// defects, which approximate the costates scaled by the quadrature weights).
    /// Empty for methods without dynamics constraints.
    pub dynamics: Vec<Vec<f64>>,
    /// Multipliers of the obstacle constraints per node (one per obstacle).
    pub path: Vec<Vec<f64>>,
    /// Multipliers of the boundary conditions, in the transcription's order.
    pub boundary: Vec<f64>,
}

/// The solver's statistics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// SQP iterations.
    pub iterations: usize,
    /// QP solves.
    pub qp_solves: usize,
    /// Interior-point iterations of all QPs.
    pub qp_iterations: usize,
    /// Evaluation counts.
    pub evals: EvalCounts,
    /// Wall-time breakdown of the SQP (seconds).
    pub timings: Timings,
    /// KKT residuals at the returned point.
    pub kkt: KktResiduals,
    /// Wall time of the whole solve including transcription and checks (seconds).
    pub wall_time: f64,
    /// The Hessian mode the SQP used.
    #[serde(default)]
    pub hessian: HessianMode,
    /// Iterations whose QP had the exact Hessian (see
    /// [`SqpResult::exact_hessian_iterations`]).
    #[serde(default)]
    pub exact_hessian_iterations: usize,
    /// How the SQP itself ended, at the nodes. [`Solution::status`] is the same
    /// except where the dense check demoted a converged solve to
    /// [`Status::ViolatedBetweenNodes`]. [`Status::Unsolved`] in a stored
    /// solution that does not record it, which
    /// [`Solution::converged_at_nodes`] then does not count as converged.
    #[serde(default)]
    pub sqp_status: Status,
    /// Obstacle rows added between the nodes where the path cut
    /// ([`crate::transcribe::SolveOptions::clearance_rounds`]); the other
    /// counts cover every solve.
    #[serde(default)]
    pub clearance_rows: usize,
    /// The obstacle rows themselves: what each keeps out and where. A warm
    /// start from this solution ([`crate::transcribe::Guess::Solution`] with
    /// the same method and node count) starts with them, so that a
    /// replanning solve does not find its cuts again.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clearance: Vec<ClearanceSite>,
}

/// What an obstacle row between the nodes keeps the path out of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeepOut {
    /// A static obstacle, by its index in the problem's obstacles.
    Obstacle(usize),
    /// A moving disc, by its index in the problem's moving obstacles: its
    /// position at `t = t_0 + s (t_f − t_0)` moves with the final time.
    Moving(usize),
}

/// An obstacle row between the nodes
/// ([`crate::transcribe::SolveOptions::clearance_rounds`]): `keep` kept out
/// at the normalized time `s` of `[t_0, t_f]`, on the interpolant of the
/// node positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClearanceSite {
    /// What the row keeps out.
    pub keep: KeepOut,
    /// Normalized time in `[0, 1]`.
    pub s: f64,
}

impl SolveStats {
    /// The statistics of an SQP result.
    pub fn from_sqp(r: &SqpResult) -> Self {
        Self {
            iterations: r.iterations,
            qp_solves: r.qp_solves,
            qp_iterations: r.qp_iterations,
            evals: r.evals,
            timings: r.timings,
            kkt: r.kkt,
            wall_time: r.timings.total,
            hessian: r.hessian,
            exact_hessian_iterations: r.exact_hessian_iterations,
            sqp_status: r.status,
            clearance_rows: 0,
            clearance: Vec::new(),
        }
    }
}

/// How far between its nodes a converged trajectory may violate the problem
/// before it is [`Status::ViolatedBetweenNodes`] instead of a success.
///
/// The constraints hold at the nodes only; between them the interpolant may
/// cut into an obstacle or overshoot a bound. A cut is measured against the
/// depth of the obstacle's keep-out region ([`crate::geometry::Obstacle::depth`]:
/// radius, buffer and vehicle radius), so that a path that goes *through* an
/// obstacle between two nodes is never a success. A bound overshoot is
/// measured against the bound's range (`upper − lower`, or for a one-sided
/// bound the larger of its magnitude and the variable's spread over the
/// nodes): interpolated controls overshoot bang-bang limits by a few percent
/// between nodes by construction (the polynomial through a switch rings), which
/// a plant's saturation absorbs; an obstacle cut it cannot.
///
/// `f64::INFINITY` (from JSON, any large number) turns a test off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CheckTolerance {
    /// Penetration of an obstacle's keep-out region (static or moving), relative
    /// to its depth. Default `0.01`.
    pub obstacle: f64,
    /// Violation of a state or control bound, relative to the bound's range.
    /// Default `0.05`.
    pub bound: f64,
}

impl Default for CheckTolerance {
    fn default() -> Self {
        Self {
            obstacle: 0.01,
            bound: 0.05,
        }
    }
}

impl CheckTolerance {
    /// Checks that both tolerances are non-negative (`INFINITY` allowed).
    ///
    /// # Errors
    ///
    /// [`SolutionError::Tolerance`] naming the field.
    pub fn validate(&self) -> Result<(), SolutionError> {
        for (field, value) in [("obstacle", self.obstacle), ("bound", self.bound)] {
            if value.is_nan() || value < 0.0 {
                return Err(SolutionError::Tolerance { field, value });
            }
        }
        Ok(())
    }
}

/// The worst violation between nodes beyond a [`CheckTolerance`], as
/// [`Solution::violation`] reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    /// What is violated, e.g. `obstacle 2`, `moving obstacle 0`, `state v`.
    pub what: String,
    /// How far (a depth or an amount past the bound, in the problem's units).
    pub amount: f64,
    /// The tolerance it exceeds, in the same units.
    pub tolerance: f64,
    /// When.
    pub time: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} violated by {} at t = {} (tolerance {})",
            self.what,
            significant(self.amount, 3),
            significant(self.time, 4),
            significant(self.tolerance, 3)
        )
    }
}

/// `x` with `digits` significant digits in fixed notation.
fn significant(x: f64, digits: i32) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).max(0);
    format!("{x:.*}", decimals as usize)
}

/// Whether a bound is on a state or a control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VariableKind {
    /// A state.
    State,
    /// A control.
    Control,
}

/// The worst violation of one variable's bounds along the interpolant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundViolation {
    /// State or control.
    pub kind: VariableKind,
    /// Index among the states or controls.
    pub index: usize,
    /// Its name (`x`, `theta`, `v`, ...).
    pub name: String,
    /// How far outside its bound (`> 0`).
    pub amount: f64,
    /// When.
    pub time: f64,
    /// The interpolated value there.
    pub value: f64,
}

/// What a dense check of the finished trajectory found.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryCheck {
    /// Number of uniformly spaced samples of the interpolant.
    pub samples: usize,
    /// Obstacles checked at the nodes only (`None` without obstacles).
    pub nodes: Option<PathCheck>,
    /// Obstacles checked on the dense samples, with the closest approach refined
    /// and the side each obstacle is passed on (`None` without obstacles).
    pub dense: Option<PathCheck>,
    /// Per bounded variable that is violated somewhere on the samples, its worst
    /// violation (empty when every bound holds on the interpolant).
    pub bounds: Vec<BoundViolation>,
    /// Closest approach to each moving disc at the nodes (empty without them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moving_nodes: Vec<MovingClearance>,
    /// Closest approach to each moving disc on the dense samples, refined.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moving_dense: Vec<MovingClearance>,
}

impl TrajectoryCheck {
    /// Deepest penetration of a static obstacle or a moving disc on the dense
    /// samples (0 if clear).
    pub fn max_penetration(&self) -> f64 {
        self.dense
            .as_ref()
            .map_or(0.0, PathCheck::max_penetration)
            .max(moving_penetration(&self.moving_dense))
    }

    /// Deepest penetration of a static obstacle or a moving disc at the nodes
    /// (0 if clear).
    pub fn max_node_penetration(&self) -> f64 {
        self.nodes
            .as_ref()
            .map_or(0.0, PathCheck::max_penetration)
            .max(moving_penetration(&self.moving_nodes))
    }

    /// Largest bound violation on the dense samples (0 if none).
    pub fn max_bound_violation(&self) -> f64 {
        self.bounds.iter().map(|b| b.amount).fold(0.0, f64::max)
    }

    /// The side each obstacle is passed on (from the dense check), in obstacle order.
    pub fn sides(&self) -> Vec<PassSide> {
        self.dense.as_ref().map_or_else(Vec::new, PathCheck::sides)
    }
}

fn moving_penetration(c: &[MovingClearance]) -> f64 {
    c.iter().map(|m| -m.clearance).fold(0.0, f64::max)
}

/// Data only some methods have.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum MethodData {
    /// Nothing beyond the common fields (the full-space baseline).
    #[default]
    None,
    /// Polynomial VMC (Ch. 3): the motion-camouflage rule
    /// `r_a,k = r_ref + v_k (r_p,k − r_ref)` at the nodes (Eq. 2.1).
    Vmc {
        /// The path control parameters `v_k` per node, computed ones included.
        pcps: Vec<f64>,
        /// The prey `r_p,k` per node (after Lemmas 3.4 / 3.6).
        prey: Vec<Vec<f64>>,
        /// The reference point `r_ref` (optimized or fixed).
        reference: Vec<f64>,
        /// The free PCPs (`S_v`, Definition 1), NLP variables.
        free_pcps: usize,
        /// PCPs computed by Algorithms 3.1–3.3 (`v_0` and `v_N` included).
        computed_pcps: usize,
        /// Prey node values computed by Lemmas 3.4 / 3.6.
        computed_prey_values: usize,
        /// The component `i` of Lemmas 3.3 / 3.5 (`None` for BC1).
        component: Option<usize>,
    },
    /// B-spline augmented VMC (Ch. 5): the motion-camouflage rule with a
    /// B-spline prey `r_p(t) = Σ_j B_j,d(t) P_j` (Eq. 5.1) on the clamped
    /// uniform knots of Eq. 5.2.
    Bvmc {
        /// The path control parameters `v_k` per node, computed ones included.
        pcps: Vec<f64>,
        /// The prey `r_p(t_k)` per node.
        prey: Vec<Vec<f64>>,
        /// The reference point `r_ref` (optimized or fixed).
        reference: Vec<f64>,
        /// The spline's degree `d`.
        degree: usize,
        /// The knot vector in time, `t_0` and `t_f` repeated `d + 1` times (Eq. 5.2).
        knots: Vec<f64>,
        /// The control points `P_j` (one row of `n_a` coordinates each).
        control_points: Vec<Vec<f64>>,
        /// The free PCPs, NLP variables.
        free_pcps: usize,
        /// PCPs computed by Algorithms 5.1–5.3 (`v_0` and `v_N` included).
        computed_pcps: usize,
        /// Control-point coordinates that are NLP variables (Remarks 5.2–5.4).
        free_control_values: usize,
        /// Control-point coordinates computed by Lemmas 5.1–5.3.
        computed_control_values: usize,
        /// Gauge rows among the equality constraints (see `transcribe::Gauge`).
        gauge_rows: usize,
        /// The component `i` of Lemmas 5.2 / 5.3 (`None` for BC1).
        component: Option<usize>,
    },
    /// Sequential VMC (Algorithm 4.1): the subspace of the last accepted run and
    /// every run, as in Tables 8.5–8.7.
    Sequential {
        /// The data of the last accepted VMC run (a [`MethodData::Vmc`]).
        subspace: Box<MethodData>,
        /// The runs and why the method stopped.
        history: SequentialHistory,
    },
}

/// Why sequential VMC stopped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SequentialStop {
    /// The last run passed the full-space check of Lemma 3.7 (Algorithm 4.1, Step 2).
    FullSpaceOptimal,
    /// The improving feasible direction of P5 and P6 fell below the tolerance (Step 6).
    SmallDirection,
    /// An accepted run improved the cost by less than
    /// [`crate::transcribe::Sequential::improvement_tol`] of it.
    SmallImprovement,
    /// The iteration limit was reached.
    #[default]
    IterationLimit,
    /// Every step down to the smallest `ξ` gave a run that was worse (or failed).
    NoImprovement,
    /// The direction-finding LP (P5) did not solve.
    LpFailed,
    /// The first VMC run did not converge; nothing was improved.
    FirstRunFailed,
}

/// A step of sequential VMC that was rejected: its run was worse than the
/// previous one or did not converge (the fluctuation of Sec. 9.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RejectedStep {
    /// The step length `ξ` along the direction of P5.
    pub xi: f64,
    /// P5's box half-width it came from, relative to the path's extent and `t_f`.
    pub box_scale: f64,
    /// The cost the run reached (`None` when the moved subspace could not be
    /// built or the cost is not finite).
    pub cost: Option<f64>,
    /// How its SQP ended (`InvalidProblem` when the moved subspace could not
    /// be built, e.g. a reference point the boundary-condition lemmas reject).
    pub status: Status,
    /// Wall time of the run (s).
    pub nlp_time: f64,
}

/// One VMC run of sequential VMC and the work that followed it (Tables 8.5–8.7:
/// a run's index and CPU time, then the partial derivatives and the LP that
/// lead to the next run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SequentialIteration {
    /// `0` for the first VMC run, then `1, 2, …`.
    pub iteration: usize,
    /// The run's cost.
    pub cost: f64,
    /// Its final time.
    pub tf: f64,
    /// How its SQP ended.
    pub status: Status,
    /// Its SQP iterations.
    pub sqp_iterations: usize,
    /// The step length `ξ` that led to it (`0` for the first run).
    pub xi: f64,
    /// Wall time of the run: transcription, SQP and solution (s); for the first
    /// run every guess of the multistart.
    pub nlp_time: f64,
    /// Wall time of P5's gradients after the run (s; `0` if none were needed).
    pub derivative_time: f64,
    /// Wall time of the LP P5 after the run (s).
    pub lp_time: f64,
    /// Wall time of the line search P6 after the run (s).
    pub line_search_time: f64,
    /// Wall time of the Lemma 3.7 check of the run (s).
    pub certify_time: f64,
    /// The check's NNLS stationarity residual (`None` when not checked).
    pub residual: Option<f64>,
    /// The optimum `z` of P5 after the run (`≤ 0`, relative to the box; `None`
    /// if P5 was not solved).
    pub lp_z: Option<f64>,
    /// P5's box half-width after the run, relative to the path's extent and
    /// `t_f` (the setting `step` times the trust-region factor; `0` if P5 was
    /// not solved).
    pub box_scale: f64,
    /// Steps after this run whose runs were rejected (worse or not converged)
    /// before the next run was accepted or the method stopped.
    pub rejected: Vec<RejectedStep>,
}

/// The history of a sequential VMC solve.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SequentialHistory {
    /// Every accepted run, first to last; costs never increase.
    pub iterations: Vec<SequentialIteration>,
    /// Why it stopped.
    pub stop: SequentialStop,
    /// Wall time of the whole method (s).
    pub total_time: f64,
}

impl SequentialHistory {
    /// Number of rejected steps over all iterations.
    pub fn rejected_steps(&self) -> usize {
        self.iterations.iter().map(|i| i.rejected.len()).sum()
    }
}

/// One pass of mesh refinement: the mesh solved on and what the solve found
/// (see `transcribe::Refine`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshPass {
    /// The method solved in this pass (the first pass is the method asked
    /// for; every refined pass is the baseline).
    pub method: String,
    /// The mesh (for the first pass of VMC or BVMC, one interval of its nodes).
    pub mesh: Mesh,
    /// How the pass's solve ended (at the nodes and, judged by the solve's
    /// own check tolerance, between them).
    pub status: Status,
    /// Its cost.
    pub cost: f64,
    /// Its final time.
    pub tf: f64,
    /// The worst violation between the nodes (obstacle cut or bound
    /// overshoot), relative to the refinement's tolerance of it: at most 1 is
    /// clear.
    pub violation: f64,
    /// Deepest obstacle penetration on the dense check, in the problem's units.
    pub penetration: f64,
    /// The largest dynamics residual between the nodes, as an estimated
    /// state error relative to the state's magnitude.
    pub residual: f64,
    /// SQP iterations of the pass.
    pub iterations: usize,
    /// Wall time of the pass (transcription, solve, checks), seconds.
    pub wall_time: f64,
}

/// States and controls at one time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// The time.
    pub time: f64,
    /// States.
    pub state: Vec<f64>,
    /// Controls.
    pub control: Vec<f64>,
}

/// A solved (or not) trajectory problem; see the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    /// The transcription, e.g. `baseline`.
    pub method: String,
    /// How the SQP ended; the fields hold the best iterate for every status.
    pub status: Status,
    /// The solver's message (empty when solved).
    pub message: String,
    /// The cost `J` of the problem at the returned point.
    pub cost: f64,
    /// Initial time.
    pub t0: f64,
    /// Final time.
    pub tf: f64,
    /// Node times, ascending, `times[0] = t0`, last `= tf`; on a mesh of
    /// several intervals each inner boundary appears twice (the last node of
    /// one interval, the first of the next).
    pub times: Vec<f64>,
    /// Nodes per mesh interval, in order (empty: one interval through every
    /// node). The state is continuous at a boundary, the control may jump.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub intervals: Vec<usize>,
    /// Names of the states.
    pub state_names: Vec<String>,
    /// Names of the controls.
    pub control_names: Vec<String>,
    /// States per node.
    pub states: Vec<Vec<f64>>,
    /// Controls per node.
    pub controls: Vec<Vec<f64>>,
    /// Positions `r = x_a` per node.
    pub positions: Vec<Vec<f64>>,
    /// Velocities `ṙ = f_a(x, u, t)` per node (from the dynamics).
    pub velocities: Vec<Vec<f64>>,
    /// Multipliers.
    pub multipliers: Multipliers,
    /// Solver statistics and timing.
    pub stats: SolveStats,
    /// The NLP's dimensions.
    pub dimensions: Dimensions,
    /// The dense check of the trajectory.
    pub check: TrajectoryCheck,
    /// Method-specific data.
    #[serde(default)]
    pub extras: MethodData,
    /// The passes of mesh refinement that led to this solution, first to
    /// last (empty without refinement).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub refinement: Vec<MeshPass>,
}

impl Solution {
    /// Whether the solve succeeded: the SQP converged (`Solved` or
    /// `SolvedAcceptable`) and the dense check found the trajectory within its
    /// tolerance between the nodes (not [`Status::ViolatedBetweenNodes`]).
    pub fn is_success(&self) -> bool {
        self.status.is_success()
    }

    /// Whether the SQP converged at the nodes, whatever the dense check found
    /// between them.
    pub fn converged_at_nodes(&self) -> bool {
        self.stats.sqp_status.is_success()
    }

    /// The worst violation between the nodes beyond `tolerance` that the last
    /// [`Solution::run_check`] found, relative to its tolerance (an obstacle
    /// cut of twice its tolerance is worse than a bound overshoot of 1.5 times
    /// its own); `None` when the trajectory is within it.
    pub fn violation<M: Model>(
        &self,
        problem: &Problem<M>,
        tolerance: &CheckTolerance,
    ) -> Option<Violation> {
        let mut worst: Option<(f64, Violation)> = None;
        let mut consider = |what: String, amount: f64, scale: f64, rel: f64, time: f64| {
            let allowed = rel * scale;
            if amount > allowed {
                let ratio = if allowed > 0.0 {
                    amount / allowed
                } else {
                    f64::INFINITY
                };
                if worst.as_ref().is_none_or(|(r, _)| ratio > *r) {
                    let tolerance = allowed;
                    worst = Some((
                        ratio,
                        Violation {
                            what,
                            amount,
                            tolerance,
                            time,
                        },
                    ));
                }
            }
        };
        let obstacles = problem.obstacles();
        let rho = obstacles.vehicle_radius();
        if let Some(dense) = &self.check.dense {
            for (j, (oc, o)) in dense.obstacles.iter().zip(obstacles.as_slice()).enumerate() {
                let depth = -oc.clearance;
                consider(
                    format!("obstacle {j}"),
                    depth,
                    o.depth(rho),
                    tolerance.obstacle,
                    oc.time,
                );
            }
        }
        let moving = problem.moving_obstacles();
        for mc in &self.check.moving_dense {
            if let Some(disc) = moving.get(mc.obstacle) {
                let what = format!("moving obstacle {}", mc.obstacle);
                consider(
                    what,
                    -mc.clearance,
                    disc.radius() + rho,
                    tolerance.obstacle,
                    mc.time,
                );
            }
        }
        for b in &self.check.bounds {
            let (bounds, rows) = match b.kind {
                VariableKind::State => (problem.state_bounds(), &self.states),
                VariableKind::Control => (problem.control_bounds(), &self.controls),
            };
            let Some(bd) = bounds.get(b.index) else {
                continue;
            };
            let kind = match b.kind {
                VariableKind::State => "state",
                VariableKind::Control => "control",
            };
            let scale = if bd.lower.is_finite() && bd.upper.is_finite() {
                bd.upper - bd.lower
            } else {
                let (lo, hi) = rows
                    .iter()
                    .filter_map(|r| r.get(b.index))
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                        (lo.min(v), hi.max(v))
                    });
                let magnitude = if bd.lower.is_finite() {
                    bd.lower
                } else {
                    bd.upper
                };
                magnitude.abs().max(hi - lo)
            };
            consider(
                format!("{kind} {}", b.name),
                b.amount,
                scale,
                tolerance.bound,
                b.time,
            );
        }
        worst.map(|(_, v)| v)
    }

    /// Demotes a converged solve to [`Status::ViolatedBetweenNodes`] when
    /// [`Solution::violation`] finds one, with the violation in the message;
    /// any other status is left as it is.
    pub fn judge<M: Model>(&mut self, problem: &Problem<M>, tolerance: &CheckTolerance) {
        if !self.status.is_success() {
            return;
        }
        if let Some(v) = self.violation(problem, tolerance) {
            self.message = format!(
                "converged at the nodes ({:?}), but between them {v}; more nodes or mesh \
                 refinement reduce it",
                self.status
            );
            self.status = Status::ViolatedBetweenNodes;
        }
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.times.len()
    }

    /// The interpolant through the node times: the barycentric Lagrange
    /// polynomial of each mesh interval.
    ///
    /// # Errors
    ///
    /// [`SolutionError::Interpolation`] for non-finite or repeated node times
    /// within an interval, or intervals that do not add up to the nodes.
    pub fn interpolator(&self) -> Result<Piecewise, SolutionError> {
        Ok(Piecewise::new(&self.times, &self.intervals)?)
    }

    /// States and controls at time `t` (the Lagrange polynomial through the nodes;
    /// exact nodal values at the nodes, extrapolation outside `[t0, tf]`).
    ///
    /// # Errors
    ///
    /// [`SolutionError::Interpolation`] for a non-finite `t`.
    pub fn interpolate(&self, t: f64) -> Result<Sample, SolutionError> {
        let b = self.interpolator()?;
        self.sample_with(&b, t)
    }

    /// [`Solution::interpolate`] at many times, building the interpolant once.
    ///
    /// # Errors
    ///
    /// As [`Solution::interpolate`].
    pub fn sample(&self, times: &[f64]) -> Result<Vec<Sample>, SolutionError> {
        let b = self.interpolator()?;
        times.iter().map(|&t| self.sample_with(&b, t)).collect()
    }

    fn sample_with(&self, b: &Piecewise, t: f64) -> Result<Sample, SolutionError> {
        let mut column = vec![0.0; self.nodes()];
        let mut eval = |rows: &[Vec<f64>], i: usize| -> Result<f64, SolutionError> {
            for (c, r) in column.iter_mut().zip(rows) {
                *c = r[i];
            }
            Ok(b.eval(&column, t)?)
        };
        let n_x = self.states.first().map_or(0, Vec::len);
        let n_u = self.controls.first().map_or(0, Vec::len);
        let state = (0..n_x)
            .map(|i| eval(&self.states, i))
            .collect::<Result<_, _>>()?;
        let control = (0..n_u)
            .map(|i| eval(&self.controls, i))
            .collect::<Result<_, _>>()?;
        Ok(Sample {
            time: t,
            state,
            control,
        })
    }

    /// Checks the trajectory against `problem`'s obstacles (at the nodes and on
    /// `samples` uniform samples of the interpolant) and its state and control
    /// bounds (on the samples), and stores the result in [`Solution::check`].
    ///
    /// # Errors
    ///
    /// [`SolutionError::TooFewSamples`] below [`MIN_DENSE_SAMPLES`];
    /// [`SolutionError::Geometry`] / [`SolutionError::Interpolation`] for
    /// non-finite values (e.g. a diverged solve).
    pub fn run_check<M: Model>(
        &mut self,
        problem: &Problem<M>,
        samples: usize,
    ) -> Result<(), SolutionError> {
        if samples < MIN_DENSE_SAMPLES {
            return Err(SolutionError::TooFewSamples {
                min: MIN_DENSE_SAMPLES,
                got: samples,
            });
        }
        let (t0, tf) = (self.t0, self.tf);
        let b = self.interpolator()?;
        let h = (tf - t0) / (samples - 1) as f64;
        let times: Vec<f64> = (0..samples)
            .map(|k| {
                if k + 1 == samples {
                    tf
                } else {
                    t0 + k as f64 * h
                }
            })
            .collect();
        let mut check = TrajectoryCheck {
            samples,
            ..Default::default()
        };
        let position = |xs: &[f64], ys: &[f64], t: f64| {
            let mut p = [f64::NAN; 2];
            if b.eval_columns(&[xs, ys], t, &mut p).is_err() {
                p = [f64::NAN; 2];
            }
            p
        };
        // Every bounded state and control, checked on the samples.
        let mut bounded: Vec<(VariableKind, usize, Bound, Vec<f64>, String)> = Vec::new();
        let nodes = self.times.len();
        for (kind, bounds, rows, names) in [
            (
                VariableKind::State,
                problem.state_bounds(),
                &self.states,
                &self.state_names,
            ),
            (
                VariableKind::Control,
                problem.control_bounds(),
                &self.controls,
                &self.control_names,
            ),
        ] {
            if bounds.iter().any(|bd| *bd != Bound::FREE) && rows.len() != nodes {
                return Err(CollocationError::LengthMismatch {
                    what: "values",
                    expected: nodes,
                    actual: rows.len(),
                }
                .into());
            }
            for (i, bd) in bounds.iter().enumerate() {
                if *bd != Bound::FREE {
                    let column = rows.iter().map(|r| r[i]).collect();
                    let name = names.get(i).cloned().unwrap_or_default();
                    bounded.push((kind, i, *bd, column, name));
                }
            }
        }
        let obstacles = problem.obstacles();
        let planar = self.positions.first().is_some_and(|p| p.len() == 2);
        let (xs, ys): (Vec<f64>, Vec<f64>) = if planar {
            self.positions.iter().map(|p| (p[0], p[1])).unzip()
        } else {
            Default::default()
        };
        // The Lagrange basis at every sample time (NaN where the time is not
        // finite: the checks report it) times the node values of every
        // sampled column, the path's and the bounded ones, in one product.
        let path_columns = if planar && !obstacles.is_empty() {
            2
        } else {
            0
        };
        let ncols = path_columns + bounded.len();
        let mut basis = vec![f64::NAN; samples * nodes];
        let mut basis_error = None;
        for (row, &t) in basis.chunks_exact_mut(nodes).zip(&times) {
            if let Err(e) = b.basis_into(t, row) {
                row.fill(f64::NAN);
                basis_error.get_or_insert(e);
            }
        }
        let mut node_values = Vec::with_capacity(nodes * ncols);
        if path_columns == 2 {
            node_values.extend_from_slice(&xs);
            node_values.extend_from_slice(&ys);
        }
        for (.., column, _) in &bounded {
            node_values.extend_from_slice(column);
        }
        let mut sampled = vec![0.0; samples * ncols];
        if ncols > 0 {
            matmul(
                MatMut::from_column_major_slice_mut(&mut sampled, samples, ncols),
                Accum::Replace,
                MatRef::from_row_major_slice(&basis, samples, nodes),
                MatRef::from_column_major_slice(&node_values, nodes, ncols),
                1.0,
                Par::Seq,
            );
        }
        let column = |c: usize| &sampled[c * samples..(c + 1) * samples];
        if path_columns == 2 {
            let pts: Vec<[f64; 2]> = self.positions.iter().map(|p| [p[0], p[1]]).collect();
            check.nodes = Some(obstacles.check_nodes(&self.times, &pts)?);
            let points: Vec<[f64; 2]> = column(0)
                .iter()
                .zip(column(1))
                .map(|(&x, &y)| [x, y])
                .collect();
            let dense =
                obstacles.check_sampled_path(t0, tf, &times, &points, |t| position(&xs, &ys, t))?;
            check.dense = Some(dense);
        }
        let moving = problem.moving_obstacles();
        if !moving.is_empty() && planar {
            let rho = obstacles.vehicle_radius();
            let pts: Vec<[f64; 2]> = self.positions.iter().map(|p| [p[0], p[1]]).collect();
            check.moving_nodes = check_moving_nodes(moving, rho, &self.times, &pts)?;
            check.moving_dense =
                check_moving_path(moving, rho, t0, tf, samples, |t| position(&xs, &ys, t))?;
        }
        if let Some(e) = basis_error.filter(|_| !bounded.is_empty()) {
            return Err(e.into());
        }
        // the worst violation of each bound
        let mut worst: Vec<Option<BoundViolation>> = vec![None; bounded.len()];
        for (c, (w, (kind, index, bd, _, name))) in worst.iter_mut().zip(&bounded).enumerate() {
            for (&v, &t) in column(path_columns + c).iter().zip(&times) {
                let amount = (bd.lower - v).max(v - bd.upper);
                if amount > 0.0 && w.as_ref().is_none_or(|w| amount > w.amount) {
                    *w = Some(BoundViolation {
                        kind: *kind,
                        index: *index,
                        name: name.clone(),
                        amount,
                        time: t,
                        value: v,
                    });
                }
            }
        }
        check.bounds = worst.into_iter().flatten().collect();
        self.check = check;
        Ok(())
    }

    /// The solution as JSON.
    ///
    /// # Errors
    ///
    /// A `serde_json` error (not expected for finite data; non-finite numbers are
    /// written as `null`).
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string(self)
    }

    /// A solution from its JSON.
    ///
    /// # Errors
    ///
    /// A `serde_json` error for malformed input.
    pub fn from_json(s: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(s)
    }
}

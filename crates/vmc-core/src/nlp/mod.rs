//! Nonlinear programming: the problem interface and an SQP solver whose QPs
//! are solved by active-set methods, and by Clarabel where those do not apply.
//!
//! Every method of the project ends in one nonlinear program (Sec. 2.4, 3.4)
//!
//! ```text
//! min_x f(x)   s.t.   c_E(x) = 0,   c_I(x) <= 0,   lb <= x <= ub
//! ```
//!
//! with tens to hundreds of variables, sparse collocation Jacobians and many
//! obstacle inequalities of which most are inactive. [`NlpProblem`] is the
//! interface; [`SqpSolver`] solves it; [`linprog`] and [`nnls()`] reuse the same
//! QP engine (Clarabel) for the LP of Sec. 4.2 and the non-negative least
//! squares of Lemma 3.7.
//!
//! # Algorithm
//!
//! A line-search SQP method (Nocedal & Wright 2006, ch. 18, Algorithm 18.3):
//!
//! 1. **Scaling** at `x0` as in IPOPT: the objective and each constraint
//!    whose gradient has an entry above `scaling_max_gradient` (100) are
//!    multiplied by `100 / ||∇(.)(x0)||_inf` (a constraint by
//!    `scaling_target_gradient / ||∇c_i(x0)||_inf`), never by more than one; all tolerances refer to the scaled problem, the
//!    results (`x`, multipliers, constraint values, the log's `inf_pr`) to
//!    the problem as stated. The target is 100 (IPOPT's rule) by default and
//!    1 in `vmc.minimize`: there a badly scaled row (HS106's bilinear rows,
//!    gradients of 5e3 beside the objective's 1) comes to the objective's
//!    size, where at 100 its multiplier and the one penalty that covers all
//!    rows stall the solve.
//! 2. **QP subproblem** `min ½ dᵀBd + ∇fᵀd` subject to the linearized equalities
//!    (Clarabel zero cone), the linearized inequalities of the *working set* and
//!    the bounds (nonnegative cone); see [`qp`](self) internals.
//!    - *Working-set prediction*: inequality `i` is left out of the QP when
//!      `c_i(x) + F ||d_prev||_inf ||∇c_i||_1 + 1e-6 < 0` and its multiplier is zero,
//!      i.e. when no step of `F = 3` times the previous step length can reach it.
//!      Safeguard: after the solve, every omitted constraint whose linearization
//!      the step violates joins the working set. The QP is not solved again
//!      for it: the step stands, and the merit function's model (step 4),
//!      which counts every inequality, charges it the violation. The QPs
//!      that follow in the same iteration (the passes that drop the
//!      augmented term's inactive constraints, the second-order corrections)
//!      include the added constraints; the next iteration predicts its
//!      working set afresh.
//!    - *Elastic mode*: if Clarabel reports the QP infeasible, it is solved again
//!      as the ℓ1-elastic QP (Fletcher's Sℓ1QP) with slacks `p, n >= 0` on the
//!      equalities and `t >= 0` on all inequalities, penalized by the current
//!      merit penalty `nu`, and `nu` is multiplied by ten while the elastic step
//!      leaves more than 10 % of the linearized violation (steering towards
//!      feasibility).
//!    - *Active-set prediction*: every QP, and every second-order
//!      correction, is first solved by primal–dual active-set iterations
//!      (module `active_set`) from the last QP's active set (the inequalities
//!      and bounds whose multipliers exceed `1e-6 ||y||_inf`; empty at the
//!      first iteration): each iteration is the equality-constrained QP of a
//!      working set, solved densely in the range space with one Cholesky
//!      factorization of the QP Hessian per QP; members with negative
//!      multipliers leave, violated constraints join, up to eight times. A
//!      result is kept only if every linearized inequality and bound holds (to
//!      `1e-9` relative) and the multipliers are nonnegative (to
//!      `1e-8 ||y||_inf`): the QP is convex, so such a point is its solution,
//!      not an approximation of it. Near the solution, where the active set
//!      has settled, most QPs end here (robot Case 3's baseline with BFGS at
//!      25 nodes: 282 Clarabel iterations before, 10 after, with the
//!      corrections' QPs included).
//!    - *Dual active-set method*: a QP the iterations do not solve (the
//!      first of a solve, one after a large step) is solved from nothing by
//!      the method of Goldfarb and Idnani (module `dual_active_set`): from
//!      the unconstrained minimizer it adds one violated constraint at a
//!      time, keeping the multipliers nonnegative, and ends at the solution
//!      after finitely many steps or with a proof of infeasibility (then the
//!      elastic QP follows without a Clarabel solve); its active set is
//!      confirmed by one more equality-constrained QP. Clarabel solves what
//!      remains: elastic QPs, degenerate ones, and every QP beyond 400
//!      variables whose Hessian is sparse. On the robot and Breakwell
//!      trajectory NLPs no QP but the elastic ones reaches Clarabel
//!      (`benches/RESULTS.md`). A dense Hessian (BFGS, or the exact one
//!      convexified in the whole triangle) keeps the dense methods up to
//!      2 100 variables: Clarabel's sparse LDLᵀ of a dense `P` costs more per
//!      interior-point iteration than a dense range-space QP costs whole
//!      (`benches/RESULTS.md`, "Figures behind design choices"). Beyond
//!      that, or beyond 400 variables with a sparse Hessian, the prediction
//!      is the single equality-constrained QP of the active set on Clarabel
//!      (all rows in its zero cone).
//!    - *Sparse KKT system*: on a problem beyond 400 variables whose exact
//!      Hessian is sparse (at most 5 % of the triangle: the LGL baseline
//!      from 81 nodes), an exact-Hessian QP is first solved from the last
//!      QP's active set by active-set iterations on the sparse KKT matrix
//!      of `H`, `J_E` and the working set's rows (module `sparse_kkt`):
//!      faer's supernodal `LDLᵀ`, analysed once for the whole solve, with
//!      the inertia correction `H + delta_w I` of IPOPT instead of the
//!      convexification `rho J_AᵀJ_A`, which fills `P` (the defect rows
//!      carry rows of the dense differentiation matrix). Its second-order
//!      corrections reuse the factorization. Where the iterations do not
//!      reach the QP's solution the convexification and the dense methods
//!      follow as before.
//!    - *Step bound*: after a step the line search shortened (`alpha < 1`), the
//!      next QP carries the box `|d_j| <= beta max(1, |x_j|)` with `beta` the
//!      accepted step's length in that norm; `beta` doubles while the steps
//!      reach a tenth of it and is dropped after. A QP step that the model
//!      trusts too far (a strongly curved constraint or objective along it)
//!      otherwise gets cut by backtracking at every iteration: the next QP
//!      solution inside the box is a better direction than a shortened long one
//!      (robot Case 3's BVMC with the exact Hessian: 54 → 13 iterations). A QP
//!      the box makes infeasible is solved again without it before the elastic
//!      mode is considered, and steps at the rounding level (`beta < 1e-6`) set
//!      no bound. The box's multipliers are not bound multipliers and are
//!      discarded.
//!    - *Inexact QPs*: Clarabel's gap and feasibility tolerances are
//!      `clamp(0.01 * KKT error, qp_tol_tight, qp_tol_loose)`, loose far from the
//!      solution and tight near it.
//! 3. **Hessian**: dense damped BFGS (Powell 1978), the exact Lagrangian
//!    Hessian convexified by an augmented-Lagrangian term or shifted by the
//!    smallest `delta I` (to within a factor 1.3) for which a Cholesky
//!    factorization succeeds (see [`HessianMode`] and the `hessian` module),
//!    or the two in turn (`HessianMode::Hybrid`). Far from a solution BFGS
//!    steps are the robust ones; near it Newton steps converge
//!    quadratically where BFGS crawls. So the hybrid mode starts with BFGS
//!    (updated at every iteration, whichever Hessian the QP had) and turns
//!    to the exact Hessian after an iteration with a full step and the
//!    active set of the iteration before (to within one member in 50: on a
//!    fine mesh a bang-bang arc's switching node moves while BFGS
//!    converges). A Newton step that the line search
//!    would shorten is discarded and the iteration done again with BFGS,
//!    and the next attempt waits for twice as many such iterations; an exact
//!    Hessian that needs a diagonal shift hands the next iteration back to
//!    BFGS. On robot Case 3's baseline at 25 nodes: 43 iterations with BFGS,
//!    8 hybrid (4 of them exact), 7 with the exact Hessian alone, which
//!    elsewhere in the robot table takes up to 152 iterations
//!    (`cargo run --release --example tables -- --hessian exact`).
//! 4. **Globalization**: the ℓ1 exact-penalty merit function
//!    `phi(x) = f(x) + nu (||c_E(x)||_1 + ||max(0, c_I(x))||_1)` with Armijo
//!    backtracking on its directional derivative
//!    `D = ∇fᵀd - nu (theta(x) - theta_lin(d))`, and one *second-order
//!    correction* step (N&W eq. 18.44: the QP re-solved with constants
//!    `c(x + d) - J d`; for an exact-Hessian step up to four, each from the
//!    last one's trial point while the violation falls by 1 %, as IPOPT's
//!    `max_soc`) when the full step is rejected, which avoids the Maratos
//!    effect, also after a short step: on the exact-Hessian problems the
//!    damped iterations far from the solution are those where the constraints'
//!    curvature breaks the full step (robot Case 3's BVMC: 200 iterations
//!    without the correction after short steps, 14 with it). A merit function rather than a filter was chosen because it is
//!    simple, has one parameter with a clear meaning, combines naturally with the
//!    elastic mode (which minimizes the same ℓ1 penalty model) and is the
//!    classical choice with a robust convergence theory for SQP.
//!    *Penalty update* (N&W eq. 18.36 with `rho = 0.1`, plus exactness): at each
//!    QP step `nu` must satisfy `nu >= 1.1 ||(lambda, mu)||_inf` and
//!    `nu >= (∇fᵀd + ½ dᵀBd) / (0.9 (theta - theta_lin))`; if not, it is raised to
//!    `max(required, 1.5 nu)`; otherwise it comes down halfway toward the
//!    required value (Powell 1978, `nu = max(required, (nu + required)/2)`,
//!    never below `penalty_init`). A `nu` kept at the size of the first,
//!    far-from-feasible iterations' multipliers makes the merit function reject
//!    every full step for its second-order constraint violation: on robot
//!    Case 3's baseline with the exact Hessian `nu` stayed at 98 against
//!    multipliers of about 9 and the SQP took 60 steps of `alpha = 1/64`
//!    (73 iterations in all, 17 with the decrease).
//!    Steps at the rounding level of `x` (`max_j |s_j| / max(1, |x_j|) <=
//!    1e-13`) three times in a row, after one BFGS reset, end the solve
//!    (`SolvedAcceptable` at an acceptable point, `LineSearchFailed`
//!    otherwise) instead of repeating the same iteration.
//!    Non-finite function values at a trial point count as a rejected trial
//!    (backtracking); the iterates stay inside the bounds (trial points are
//!    clipped).
//! 5. **Termination** on the scaled KKT conditions at `x` with the QP
//!    multipliers: stationarity `||∇L||_inf / s_d <= tol` (`s_d` as in IPOPT),
//!    feasibility `<= tol_feasibility`, complementarity `<= tol_complementarity`
//!    ([`SqpSettings`] for the defaults, all `1e-8`). `SolvedAcceptable` when
//!    `acceptable_tol` has held for `acceptable_iter` iterations or the line
//!    search stalls at such a point. `LocallyInfeasible` when, in elastic mode,
//!    the step vanishes or `nu` exceeds `penalty_max` at an infeasible point; the
//!    normalized multipliers then certify stationarity of the ℓ1 violation
//!    ([`SqpResult::infeasibility_stationarity`]).
//!
//! Sign conventions: `L = f + lambdaᵀc_E + muᵀc_I - z_Lᵀ(x - lb) + z_Uᵀ(x - ub)`,
//! `mu, z_L, z_U >= 0`; all reported multipliers refer to the unscaled problem.
//!
//! ## References
//! - J. Nocedal, S. J. Wright, *Numerical Optimization*, 2nd ed., Springer 2006, ch. 18.
//! - M. J. D. Powell, "A fast algorithm for nonlinearly constrained optimization
//!   calculations", LNM 630, Springer 1978.
//! - R. Fletcher, "An ℓ1 penalty method for nonlinear constraints", in
//!   *Numerical Optimization 1984*, SIAM 1985 (Sℓ1QP, elastic mode).
//! - A. Wächter, L. T. Biegler, "On the implementation of an interior-point
//!   filter line-search algorithm for large-scale nonlinear programming",
//!   Math. Program. 106 (2006) — scaling, `s_d`, inertia correction.
//! - P. J. Goulart, Y. Chen, "Clarabel: An interior-point solver for conic
//!   programs with quadratic objectives", arXiv:2405.12762 (2024).

// Dense numerical kernels index several arrays with one loop variable, and
// `!(a > b)` is the deliberate NaN-rejecting comparison.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod active_set;
mod dual_active_set;
mod hessian;
pub mod hock_schittkowski;
mod interrupt;
mod kernels;
mod lp;
mod nnls;
mod observer;
mod problem;
mod qp;
mod result;
mod settings;
mod sparse_kkt;
mod sqp;

pub use interrupt::{Interrupt, Poll};
pub use lp::{LinprogResult, LinprogStatus, linprog};
pub use nnls::{NnlsResult, nnls};
pub use observer::{IterationObserver, IterationRecord, Subproblem};
pub use problem::{DenseProblem, Dims, EvalError, NlpProblem, Pattern};
pub use result::{EvalCounts, KktResiduals, SqpResult, Status, Timings};
pub(crate) use settings::inf_as_null;
pub use settings::{HessianMode, SettingsError, SqpSettings, SqpSettingsBuilder};
pub use sqp::{SqpSolver, WarmStart};

#[cfg(test)]
mod tests;

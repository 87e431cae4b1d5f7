//! B-spline augmented Virtual Motion Camouflage (BVMC, Ch. 5: Secs. 5.3–5.5,
//! Algorithm 5.4, problem P7).
//!
//! The prey is a clamped uniform B-spline of degree `d` on the normalized time
//! `τ = (t − t_0)/(t_f − t_0) ∈ [0, 1]` (Eqs. 5.1–5.6), one curve per position
//! component, and its control points are optimized together with the path
//! control parameters (PCPs), the reference point and `t_f`. At the `N + 1`
//! LGL nodes, with `d_k = r_p(τ_k) − r_ref`, `Δt = t_f − t_0` and `D_τ = 2 D`,
//!
//! ```text
//! r_a,k = r_ref + v_k d_k                                               (2.1)
//! ṙ_a,k = [(D_τ v)_k d_k + v_k r_p'(τ_k)] / Δt                          (3.3)
//! r̈_a,k = [(D_τ² v)_k d_k + 2 (D_τ v)_k r_p'(τ_k) + v_k r_p''(τ_k)] / Δt²  (3.4)
//! ```
//!
//! where `r_p^(j)(τ_k) = B^(j) P` uses the basis matrices at the nodes. Because
//! the knots are uniform in `τ`, those matrices do not depend on `t_f`: they are
//! computed once per `(N, d, n_control)` when the NLP is built, and the prey's
//! time derivatives are exact (not differentiated through the nodes). States
//! and controls come from the model's flat map, so the dynamics hold by
//! construction.
//!
//! The NLP variables (Set `S_v`, Remarks 5.2–5.4) are the free PCPs, the free
//! control-point coordinates, `t_f` if free and the reference point if
//! optimized; Algorithms 5.1–5.3 ([`super::bvmc_lemmas`]) compute the end PCPs
//! and control points and, for prescribed velocities, `v_1`, `v_{N−1}` and the
//! second (second-to-last) control points of the components `j ≠ i`.
//! Conditions the lemmas do not cover become explicit constraints, exactly as
//! for polynomial VMC ([`super::flat::node_functions`]): a heading with free
//! speed, the model's flat equalities (the boat's Eq. 7.34) at every node; a
//! target moving with `t_f` moves the last control point, `P_last = p + w t_f`,
//! so BC1 still holds.
//!
//! # Derivatives
//!
//! The map from the variables `z` to the node inputs `q_k = (r_a, ṙ_a, r̈_a, t_f)`
//! runs through the lemma outputs (differentiated with one [`Dual64`] per
//! variable: they are `O(N + n_a n_control)` sums), the linear maps `D_τ`,
//! `D_τ²`, `B`, `B'`, `B''`, and the products above (product rule by hand).
//! Local functions of `q_k` (flat map, cost, bounds, obstacles) are
//! differentiated in one pass of a vector dual number over the local inputs.
//! The Lagrangian Hessian of
//! [`HessianMode::Exact`](crate::nlp::HessianMode::Exact) is exact: the
//! curvature of the local functions (hyper-dual numbers over `q_k`), the
//! curvature of the products of PCPs, prey and `1/Δt` (closed form), and, only
//! where the map from `z` to the PCPs and control points is not affine (an
//! optimized reference point, which also scales the PCP variables; prescribed
//! velocities with a moving target), its curvature by hyper-dual numbers. All
//! scratch is allocated when the NLP is built; the callbacks do not allocate.
//!
//! # Gauge
//!
//! The parameterization is redundant: scaling the interior control points
//! about the reference point while dividing the PCPs by the same factor leaves
//! the path unchanged except near the (fixed) end points, and when the
//! reference point is far from the path every radial move of a control point
//! is reproduced by the PCPs. The NLP of P7 then has nearly flat directions,
//! along which the SQP crawls: robot Case 1 at 10 nodes ends at the iteration
//! limit with a reduced-Hessian eigenvalue of `−2·10⁻⁶` (against `0.06` and
//! `3.2` for the others). [`Gauge`] adds linear equality rows on the PCPs that
//! pick one representative: [`Gauge::Mean`] (the default) the one whose PCPs
//! average 1, [`Gauge::Basis`] the one whose `v − 1` is orthogonal to every
//! interior basis function. `v ≡ 1` satisfies both, so every B-spline path is
//! still in the subspace (Remark 5.6).
//!
//! # Hessian modes, gauges and an optimized reference point
//!
//! Measured with `cargo run --release --example bvmc_tables -- --repeat 1`
//! (single solves from the multistart's winning guess; `--exact`, `--gauge
//! basis` for the other rows): with the default [`Gauge::Mean`], damped BFGS
//! (the default [`super::SolveOptions`]) solves every robot case and node
//! count in 10–37 SQP iterations and Snell's river in 29–38, while the exact
//! Hessian needs 4–239 on the robot and 11–51 on Snell's river (its
//! convexification shifts the indefinite Lagrangian Hessian along the
//! remaining nearly flat directions). With [`Gauge::Basis`] on the robot (far
//! reference point) the exact mode is the fast one on Case 3: 4–5 iterations
//! at every node count, 1.1–9.8 ms (robot Case 3 at 25 nodes, `cargo bench
//! --bench trajectory -- bvmc3`, best of 5: 6.8 ms in 5 iterations and 8 QPs,
//! against 16.1 ms in 27 iterations for `Mean` with BFGS), at a final time up
//! to 0.2 % above `Mean`'s; on Case 1 at 25 nodes it takes 235. On Snell's
//! river (reference point near the path) `Basis` costs 1.9 %, so `Mean` with
//! BFGS is the default.
//!
//! With [`ReferencePoint::Optimized`] the reference point is only weakly
//! determined: the path depends on it through `(v − 1)(r_p − r_ref)` with
//! `v ≈ 1`. Its distance `D` from the middle of the path, in particular,
//! only scales the PCPs' effect, so the PCP variables of an optimized
//! reference point are displacements `(v − 1) D` in length units (a PCP
//! variable times `D_0/D`, `D_0` at the starting value): without that the
//! distance and the PCPs form a curved valley (`(v − 1) D` constant) along
//! which the SQP crawls. Even so the optimum may lie far away or at infinity
//! (the limit of parallel rays): started from the fixed-reference solution
//! with up to 1000 iterations, robot Case 1 settles near `[24, −15]` at every
//! node count (10 nodes: 119.8845 s against 120.2507 s fixed), Case 2's
//! reference point runs off along the diagonal (15 nodes: to `[1.7e6,
//! −1.6e6]`, stopping at the acceptable tolerance), and on Snell's river the
//! SQP reaches the iteration limit while the cost still falls (10 nodes:
//! 6.3413 s fixed, 6.3413 s after 1000 iterations with BFGS; the exact mode
//! moves the reference point to `[−9.6, −0.7]` at 6.3338 s). The status says
//! so; the iterate is returned.
//!
//! # Initial guesses
//!
//! [`Guess::StraightLine`] is the dissertation's guess (Secs. 8.1, 8.2, 9.2):
//! the control points evenly spaced on the straight line from the start to the
//! goal (at their Greville abscissae, so the prey moves along it at constant
//! speed) and `v = 1`. A [`Guess::Solution`] of BVMC with the same degree and
//! number of control points restores its control points, PCPs (interpolated to
//! this node count), reference point (when it is optimized) and `t_f`: a warm
//! start reproduces the solution. Every other guess (waypoints, a sampled
//! trajectory, another method's solution) is sampled at the node times, the
//! control points are fitted to it by least squares with the end points fixed,
//! and each node's PCP projects the guessed position onto the ray from the
//! reference point through the prey (`v_k = (r_k − r_ref)·d_k / |d_k|²`). The
//! lemmas then overwrite the computed parameters.
//!
//! # Example
//!
//! ```
//! use vmc_core::scenarios::{RobotCase, robot};
//! use vmc_core::transcribe::{Bvmc, Gauge, Guess, ReferencePoint, SolveOptions, solve};
//!
//! let problem = robot(RobotCase::One)?;
//! let bvmc = Bvmc {
//!     degree: 3,
//!     control_points: 4,
//!     reference: ReferencePoint::Fixed(vec![130.0, -120.0]),
//!     gauge: Gauge::Basis,
//! };
//! let guess = Guess::Waypoints(vec![vec![2.5, 7.0]]);
//! let sol = solve(&bvmc, &problem, 15, &guess, &SolveOptions::default())?;
//! assert!(sol.converged_at_nodes());
//! assert!(sol.tf > 119.0 && sol.tf < 122.0);
//! // Between the 15 nodes the path cuts into C1 by more than 1 % of its
//! // radius: the status says so, and more nodes bring it within.
//! assert_eq!(sol.status, vmc_core::nlp::Status::ViolatedBetweenNodes);
//! let finer = solve(&bvmc, &problem, 25, &Guess::Solution(Box::new(sol)), &SolveOptions::default())?;
//! assert!(finer.is_success());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use nalgebra::{DMatrix, DVector};
use num_dual::{Dual64, HyperDual64};
use serde::{Deserialize, Serialize};

use super::bvmc_lemmas::SplineLemmaPlan;
use super::flat::{self, FlatParts, NodeContext, Tf};
use super::vmc_lemmas::LemmaError;
use super::{
    Dimensions, Guess, ReferencePoint, TranscribeError, TranscribedNlp, Transcription, guess_at,
};
use crate::bspline::{BSplineBasis, BSplineError};
use crate::collocation::{Barycentric, Lgl};
use crate::mc;
use crate::model::{Model, Scalar};
use crate::nlp::{Dims, EvalError, HessianMode, NlpProblem, Pattern, SqpResult};
use crate::problem::{FinalTime, Problem};
use crate::solution::{MethodData, Solution};

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> TranscribeError {
    TranscribeError::Unsupported {
        field: field.into(),
        reason: reason.into(),
    }
}

/// B-spline augmented VMC (Algorithm 5.4): the transcription settings. The
/// SQP's settings are in [`super::SolveOptions`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Bvmc {
    /// Degree `d` of the prey's B-spline (at least 1). Default 3 (cubic, the
    /// robot's choice in Sec. 8.2; Snell's river uses 4).
    pub degree: usize,
    /// Number of control points per component, `n_cp + 1` in the
    /// dissertation's notation (at least `d + 1`). Default 4.
    pub control_points: usize,
    /// The reference point. Default: [`ReferencePoint::Auto`].
    pub reference: ReferencePoint,
    /// Which near-redundancy of the PCPs and the control points is removed
    /// (module docs, "Gauge"). Default: [`Gauge::Mean`].
    pub gauge: Gauge,
}

impl Default for Bvmc {
    fn default() -> Self {
        Self {
            degree: 3,
            control_points: 4,
            reference: ReferencePoint::Auto,
            gauge: Gauge::Mean,
        }
    }
}

/// Linear equality rows on the PCPs that fix the gauge of the motion-camouflage
/// rule: moving the prey toward the reference point while the PCPs grow leaves
/// the path unchanged (exactly for a scaling about `r_ref`, nearly for other
/// moves when `r_ref` is far), so without a gauge the NLP has (nearly) flat
/// directions and the SQP crawls along them (module docs, "Gauge").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gauge {
    /// No gauge row: P7 exactly as stated in the dissertation.
    None,
    /// One row, `Σ_k w_k (v_k − 1) = 0` (the quadrature mean of `v − 1`
    /// vanishes): removes the scaling of the prey about the reference point,
    /// which is a near-symmetry for any reference point.
    #[default]
    Mean,
    /// One row per interior control point `j`, `Σ_k w_k B_j(τ_k) (v_k − 1) = 0`:
    /// also removes the radial moves of each control point, which the PCPs
    /// reproduce when the reference point is far from the path (the robot's
    /// `[130, −120]`), at the price of a smaller subspace when it is near.
    Basis,
}

impl<M: Model + Clone> Transcription<M> for Bvmc {
    type Nlp = BvmcNlp<M>;

    fn name(&self) -> &'static str {
        "bvmc"
    }

    /// Builds P7 for `problem` at `nodes` LGL points started from `guess` (see
    /// the module docs for how guesses map to control points and PCPs).
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Unsupported`] naming the field when the problem lacks
    /// a start or goal position, has a heading condition without planar
    /// positions, the degree or number of control points is invalid, or the
    /// reference point has the wrong size or non-finite numbers;
    /// [`TranscribeError::TooFewNodes`]; [`TranscribeError::SplineLemma`] when
    /// no component satisfies Remark 3.3 or the control points cannot carry the
    /// prescribed velocities; [`TranscribeError::Guess`] for a guess that does
    /// not fit the problem.
    fn transcribe(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
    ) -> Result<BvmcNlp<M>, TranscribeError> {
        BvmcNlp::new(self, problem, nodes, guess)
    }
}

/// Inputs of the product map of one node and component, in this order:
/// `v, D_τ v, D_τ² v, r_p, r_p', r_p'', r_ref, Δt`.
const NW: usize = 8;

/// The BVMC NLP (P7) of one problem at one number of nodes.
pub struct BvmcNlp<M: Model> {
    problem: Problem<M>,
    n: usize,
    na: usize,
    nc: usize,
    degree: usize,
    nq: usize,
    nz: usize,
    d_tau: DMatrix<f64>,
    d2_tau: DMatrix<f64>,
    /// Basis matrices at the nodes on `τ ∈ [0, 1]`, row-major `(N + 1) × n_control`.
    b: [Vec<f64>; 3],
    unit: BSplineBasis,
    tau: Vec<f64>,
    weights: Vec<f64>,
    start: Vec<f64>,
    goal: Vec<f64>,
    drift: Option<Vec<f64>>,
    plan: SplineLemmaPlan,
    /// Nodes with a free PCP, in variable order.
    free_v: Vec<usize>,
    /// Free control-point coordinates `c n_control + j`, in variable order.
    free_cp: Vec<usize>,
    pcp_scale: f64,
    /// The middle of the start and the (guessed) goal: an optimized reference
    /// point's distance from it scales the PCP variables (module docs).
    center: Vec<f64>,
    /// That distance at the reference point's starting value.
    center_distance: f64,
    tf: Tf,
    reference: Result<Vec<f64>, usize>,
    ref_guess: Vec<f64>,
    vel0: Option<Vec<f64>>,
    veln: Option<Vec<f64>>,
    heading0: Option<f64>,
    headingn: Option<f64>,
    final_fixed: bool,
    /// The PCPs and control points are affine in `z` (a fixed reference point,
    /// and no prescribed velocity or a fixed goal), so they add no curvature to
    /// the Hessian.
    lemma_affine: bool,
    /// The gauge rows (module docs, "Gauge"): row `j` holds the coefficients
    /// `g_jk` of `Σ_k g_jk (v_k − 1) = 0`, one row per interior control point.
    gauge: Vec<Vec<f64>>,
    eq_off: Vec<usize>,
    ineq_off: Vec<usize>,
    m_eq: usize,
    m_ineq: usize,
    /// Structural nonzeros of the Jacobians (row-major dense indices).
    pat_eq: Vec<usize>,
    pat_ineq: Vec<usize>,
    x0: Vec<f64>,
    w: Work,
}

/// Preallocated scratch of the callbacks.
#[derive(Default)]
struct Work {
    // values at the last point
    v: Vec<f64>,
    ctrl: Vec<f64>,
    r_ref: Vec<f64>,
    dv: Vec<f64>,
    d2v: Vec<f64>,
    /// `r_p`, `r_p'`, `r_p''` at the nodes (derivatives in `τ`), component-major.
    p: [Vec<f64>; 3],
    dt: f64,
    velf: [Vec<f64>; 2],
    q: Vec<f64>,
    // lemma Jacobian by dual numbers
    zd: Vec<Dual64>,
    vd: Vec<Dual64>,
    ctrld: Vec<Dual64>,
    refd: Vec<Dual64>,
    veld: [Vec<Dual64>; 2],
    /// `∂v/∂z` (row-major `(N+1) × nz`), `∂P/∂z`, `∂r_ref/∂z`, `∂Δt/∂z`.
    vz: Vec<f64>,
    cz: Vec<f64>,
    refz: Vec<f64>,
    dtz: Vec<f64>,
    /// `∂h/∂z = −h² ∂Δt/∂z` of the time scale `h = 1/Δt`.
    hz: Vec<f64>,
    dvz: Vec<f64>,
    d2vz: Vec<f64>,
    /// `∂(B^(j) P)/∂z`, component-major rows.
    pz: [Vec<f64>; 3],
    qz: Vec<f64>,
    // local derivatives
    local_jac: flat::LocalJacobian,
    eq_f: Vec<f64>,
    ineq_f: Vec<f64>,
    // Hessian scratch
    local_hess: flat::LocalHessian,
    gloc: Vec<f64>,
    hess: Vec<f64>,
    wz: Vec<f64>,
    nzi: Vec<usize>,
    nzj: Vec<usize>,
    /// `∂L/∂v` and `∂L/∂P` (the lemma curvature needs them).
    gzeta: Vec<f64>,
    zh: Vec<HyperDual64>,
    vh: Vec<HyperDual64>,
    ctrlh: Vec<HyperDual64>,
    refh: Vec<HyperDual64>,
    velh: [Vec<HyperDual64>; 2],
    // caches
    val_x: Vec<f64>,
    val_ok: bool,
    cost: f64,
    c_eq: Vec<f64>,
    c_ineq: Vec<f64>,
    der_x: Vec<f64>,
    der_ok: bool,
    /// `vz`, `cz`, `refz`, `dtz`, `dvz`, `d2vz` and `pz` hold: with affine
    /// lemmas (`lemma_affine`) they do not depend on `z`.
    lemma_jac_ok: bool,
    grad: Vec<f64>,
    jac_eq: Vec<f64>,
    jac_ineq: Vec<f64>,
}

fn basis_error(e: BSplineError) -> TranscribeError {
    match e {
        BSplineError::DegreeTooHigh { .. } => invalid("degree", e.to_string()),
        BSplineError::TooFewControlPoints { .. } => invalid("control_points", e.to_string()),
        other => invalid("degree", other.to_string()),
    }
}

fn check_point(field: &str, r: &[f64], na: usize) -> Result<(), TranscribeError> {
    if r.len() != na {
        return Err(invalid(
            field,
            format!("needs {na} entries (got {})", r.len()),
        ));
    }
    if let Some(i) = r.iter().position(|x| !x.is_finite()) {
        return Err(invalid(format!("{field}[{i}]"), "must be finite"));
    }
    Ok(())
}

impl<M: Model + Clone> BvmcNlp<M> {
    /// Builds the NLP; see [`Bvmc`]'s [`Transcription::transcribe`].
    ///
    /// # Errors
    ///
    /// As [`Transcription::transcribe`].
    pub fn new(
        bvmc: &Bvmc,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
    ) -> Result<Self, TranscribeError> {
        let dims = problem.dims();
        let na = dims.n_a;
        let start = problem
            .initial()
            .position
            .clone()
            .ok_or_else(|| invalid("initial.position", "BVMC needs a start position"))?;
        let goal = problem
            .terminal()
            .position
            .clone()
            .ok_or_else(|| invalid("final.position", "BVMC needs a goal position"))?;
        if bvmc.degree == 0 {
            return Err(invalid(
                "degree",
                "must be at least 1: the flat map needs the prey's velocity",
            ));
        }
        let unit = BSplineBasis::uniform(bvmc.degree, bvmc.control_points, 0.0, 1.0)
            .map_err(basis_error)?;
        let nc = unit.n_control();
        let drift = problem.terminal().drift.clone();
        let min = problem.min_nodes().max(2);
        if nodes < min {
            return Err(TranscribeError::TooFewNodes {
                nodes,
                min,
                reason: " for the boundary conditions",
            });
        }
        let n = nodes - 1;
        let np = nodes;
        let lgl = Lgl::new(n)?;
        let d_tau = lgl.differentiation_matrix() * 2.0;
        let d2_tau = &d_tau * &d_tau;
        let mut tau: Vec<f64> = lgl.nodes().iter().map(|x| 0.5 * (x + 1.0)).collect();
        // exact end points: the basis is clamped there (Remark 5.1)
        tau[0] = 0.0;
        tau[n] = 1.0;
        let weights = lgl.weights().to_vec();
        let mats = unit.matrices(&tau, 2).map_err(basis_error)?;
        let row_major = |m: &DMatrix<f64>| -> Vec<f64> {
            let mut out = vec![0.0; np * nc];
            for k in 0..np {
                for j in 0..nc {
                    out[k * nc + j] = m[(k, j)];
                }
            }
            out
        };
        let b = [
            row_major(&mats[0]),
            row_major(&mats[1]),
            row_major(&mats[2]),
        ];
        let t0 = problem.t0();
        let gauge_row = |j: usize, scale: f64| -> Vec<f64> {
            let total: f64 = (0..np).map(|k| weights[k] * b[0][k * nc + j]).sum();
            (0..np)
                .map(|k| scale * weights[k] * b[0][k * nc + j] / total)
                .collect()
        };
        let tf_guess = problem.final_time().guess();
        let goal_guess: Vec<f64> = match &drift {
            Some(w) => goal.iter().zip(w).map(|(p, w)| p + w * tf_guess).collect(),
            None => goal.clone(),
        };
        let ref_guess: Vec<f64> = match &bvmc.reference {
            ReferencePoint::Auto => super::vmc::auto_reference(&start, &goal_guess),
            ReferencePoint::Fixed(r) | ReferencePoint::Optimized(r) => {
                check_point("reference", r, na)?;
                r.clone()
            }
        };
        let vel0 = problem.initial().velocity.clone();
        let veln = problem.terminal().velocity.clone();
        let heading0 = problem.initial().heading;
        let headingn = problem.terminal().heading;
        if (heading0.is_some() || headingn.is_some()) && na != 2 {
            return Err(invalid("initial.heading", "a heading needs n_a = 2"));
        }
        let d0: Vec<f64> = (0..na).map(|c| start[c] - ref_guess[c]).collect();
        let dn: Vec<f64> = (0..na).map(|c| goal_guess[c] - ref_guess[c]).collect();
        let plan = SplineLemmaPlan::new(n, &unit, vel0.is_some(), veln.is_some(), &d0, &dn)?;
        let free_v: Vec<usize> = (0..np).filter(|&k| !plan.is_computed_pcp(k)).collect();
        let free_cp: Vec<usize> = (0..na * nc)
            .filter(|&i| !plan.is_computed_control(i / nc, i % nc))
            .collect();
        // PCPs in position units: a unit step of a PCP variable moves its node by
        // about one length unit (the mean distance of the prey from r_ref).
        let pcp_scale = (0..np)
            .map(|k| {
                (0..na)
                    .map(|c| {
                        let p = start[c] + tau[k] * (goal_guess[c] - start[c]);
                        (p - ref_guess[c]).powi(2)
                    })
                    .sum::<f64>()
                    .sqrt()
            })
            .sum::<f64>()
            / np as f64;
        let pcp_scale = if pcp_scale > 0.0 { pcp_scale } else { 1.0 };
        // Rows in position units (`pcp_scale` per unit of v), like the PCP variables.
        let gauge: Vec<Vec<f64>> = match bvmc.gauge {
            Gauge::None => Vec::new(),
            Gauge::Mean if nc > 2 => {
                let total: f64 = weights.iter().sum();
                vec![weights.iter().map(|w| pcp_scale * w / total).collect()]
            }
            Gauge::Mean => Vec::new(),
            Gauge::Basis => (1..nc - 1).map(|j| gauge_row(j, pcp_scale)).collect(),
        };
        let mut nz = free_v.len() + free_cp.len();
        let tf = match problem.final_time() {
            FinalTime::Fixed(tf) => Tf::Fixed(tf),
            FinalTime::Free { guess, .. } => {
                nz += 1;
                Tf::Free {
                    index: nz - 1,
                    scale: (guess - t0).abs().max(1e-8),
                }
            }
        };
        let reference = match &bvmc.reference {
            ReferencePoint::Optimized(_) => {
                nz += na;
                Err(nz - na)
            }
            _ => Ok(ref_guess.clone()),
        };
        // With velocities, the lemma systems divide by `r_a,e − r_ref` at the
        // ends, which moves with an optimized reference point or a moving target;
        // an optimized reference point also scales the PCPs (`ref_factor`).
        let lemma_affine = reference.is_ok() && (!plan.has_velocities() || drift.is_none());
        let center: Vec<f64> = (0..na).map(|c| 0.5 * (start[c] + goal_guess[c])).collect();
        let nq = 3 * na + 1;
        let nzeta = np + na * nc;
        let obs = problem.obstacles().len() + problem.moving_obstacles().len();
        let cap = obs + 2 * (dims.n_x + dims.n_u) + dims.n_flat_eq + 8;
        let d = |len: usize| vec![Dual64::from(0.0); len];
        let hd = |len: usize| vec![HyperDual64::from(0.0); len];
        let w = Work {
            v: vec![0.0; np],
            ctrl: vec![0.0; na * nc],
            r_ref: vec![0.0; na],
            dv: vec![0.0; np],
            d2v: vec![0.0; np],
            p: std::array::from_fn(|_| vec![0.0; na * np]),
            dt: 0.0,
            velf: [vec![0.0; na], vec![0.0; na]],
            q: vec![0.0; np * nq],
            zd: d(nz),
            vd: d(np),
            ctrld: d(na * nc),
            refd: d(na),
            veld: [d(na), d(na)],
            vz: vec![0.0; np * nz],
            cz: vec![0.0; na * nc * nz],
            refz: vec![0.0; na * nz],
            dtz: vec![0.0; nz],
            hz: vec![0.0; nz],
            dvz: vec![0.0; np * nz],
            d2vz: vec![0.0; np * nz],
            pz: std::array::from_fn(|_| vec![0.0; na * np * nz]),
            qz: vec![0.0; np * nq * nz],
            local_jac: flat::LocalJacobian::default(),
            eq_f: vec![0.0; cap],
            ineq_f: vec![0.0; cap],
            local_hess: flat::LocalHessian::default(),
            gloc: vec![0.0; nq],
            hess: vec![0.0; nz * nz],
            wz: vec![0.0; NW * nz],
            nzi: Vec::with_capacity(nz),
            nzj: Vec::with_capacity(nz),
            gzeta: vec![0.0; nzeta],
            zh: hd(nz),
            vh: hd(np),
            ctrlh: hd(na * nc),
            refh: hd(na),
            velh: [hd(na), hd(na)],
            val_x: vec![f64::NAN; nz],
            val_ok: false,
            cost: 0.0,
            c_eq: Vec::new(),
            c_ineq: Vec::new(),
            der_x: vec![f64::NAN; nz],
            der_ok: false,
            lemma_jac_ok: false,
            grad: vec![0.0; nz],
            jac_eq: Vec::new(),
            jac_ineq: Vec::new(),
        };
        let mut nlp = Self {
            problem: problem.clone(),
            n,
            na,
            nc,
            degree: bvmc.degree,
            nq,
            nz,
            d_tau,
            d2_tau,
            b,
            unit,
            tau,
            weights,
            start,
            goal,
            final_fixed: drift.is_none(),
            drift,
            plan,
            free_v,
            free_cp,
            pcp_scale,
            center_distance: ref_guess
                .iter()
                .zip(&center)
                .map(|(r, c)| (r - c) * (r - c))
                .sum::<f64>()
                .sqrt()
                .max(f64::MIN_POSITIVE),
            center,
            tf,
            reference,
            ref_guess,
            vel0,
            veln,
            heading0,
            headingn,
            lemma_affine,
            gauge,
            eq_off: vec![0; np + 1],
            ineq_off: vec![0; np + 1],
            m_eq: 0,
            m_ineq: 0,
            pat_eq: Vec::new(),
            pat_ineq: Vec::new(),
            x0: Vec::new(),
            w,
        };
        // Count the rows of every node, then size the buffers.
        let q0 = vec![0.5; nq];
        let (mut ef, mut inf) = (vec![0.0; cap], vec![0.0; cap]);
        for k in 0..np {
            let mut cost = 0.0;
            let (me, mi) = nlp.local(k, &q0, &mut cost, &mut ef, &mut inf);
            nlp.eq_off[k + 1] = nlp.eq_off[k] + me;
            nlp.ineq_off[k + 1] = nlp.ineq_off[k] + mi;
        }
        nlp.m_eq = nlp.eq_off[np] + nlp.gauge.len();
        nlp.m_ineq = nlp.ineq_off[np];
        let w = &mut nlp.w;
        w.c_eq = vec![0.0; nlp.m_eq];
        w.c_ineq = vec![0.0; nlp.m_ineq];
        w.jac_eq = vec![0.0; nlp.m_eq * nz];
        w.jac_ineq = vec![0.0; nlp.m_ineq * nz];
        let straight = nlp.straight_line(tf_guess);
        nlp.probe_pattern(&straight);
        nlp.x0 = nlp.point_from_guess(guess)?;
        Ok(nlp)
    }
}

impl<M: Model> BvmcNlp<M> {
    /// The problem this NLP was built from.
    pub fn problem(&self) -> &Problem<M> {
        &self.problem
    }

    /// The prey's B-spline basis on the normalized time `τ ∈ [0, 1]`.
    pub fn basis(&self) -> &BSplineBasis {
        &self.unit
    }

    fn goal_at(&self, tf: f64) -> Vec<f64> {
        match &self.drift {
            Some(w) => self.goal.iter().zip(w).map(|(p, w)| p + w * tf).collect(),
            None => self.goal.clone(),
        }
    }

    /// Control points on the straight line from the start to `goal` at their
    /// Greville abscissae `ξ_j = (τ_{j+1} + … + τ_{j+d})/d`: the spline is then
    /// the line traversed at constant speed (linear precision).
    fn greville_line(&self, goal: &[f64]) -> Vec<f64> {
        let (nc, d) = (self.nc, self.degree);
        let knots = self.unit.knots();
        let mut ctrl = vec![0.0; self.na * nc];
        for j in 0..nc {
            let xi = knots[j + 1..=j + d].iter().sum::<f64>() / d as f64;
            for c in 0..self.na {
                ctrl[c * nc + j] = self.start[c] + xi * (goal[c] - self.start[c]);
            }
        }
        ctrl
    }

    /// The dissertation's guess: the straight-line control points, `v = 1`,
    /// `t_f = tf`.
    fn straight_line(&self, tf: f64) -> Vec<f64> {
        let ctrl = self.greville_line(&self.goal_at(tf));
        self.point(&vec![1.0; self.n + 1], &ctrl, tf, &self.ref_guess)
    }

    /// The NLP variables for all PCPs `v`, all control points (component-major),
    /// the final time and the reference point (the computed entries are ignored).
    fn point(&self, v: &[f64], ctrl: &[f64], tf: f64, r_ref: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.nz];
        let factor = self.ref_factor(r_ref);
        for (m, &k) in self.free_v.iter().enumerate() {
            x[m] = (v[k] - 1.0) / factor;
        }
        let off = self.free_v.len();
        for (m, &i) in self.free_cp.iter().enumerate() {
            x[off + m] = ctrl[i];
        }
        if let Tf::Free { index, scale } = self.tf {
            x[index] = (tf - self.problem.t0()) / scale;
        }
        if let Err(i) = self.reference {
            x[i..i + self.na].copy_from_slice(r_ref);
        }
        x
    }

    /// The starting point of `guess` (module docs, "Initial guesses").
    fn point_from_guess(&self, guess: &Guess) -> Result<Vec<f64>, TranscribeError> {
        let (np, na, nc) = (self.n + 1, self.na, self.nc);
        let p = &self.problem;
        let t0 = p.t0();
        let tf_guess = p.final_time().guess();
        let tf = match (guess, self.tf) {
            (Guess::Solution(s), Tf::Free { .. }) => s.tf,
            (Guess::Trajectory(t), Tf::Free { .. }) => *t.times.last().unwrap_or(&tf_guess),
            _ => tf_guess,
        };
        let tf = match self.tf {
            Tf::Free { .. } => {
                let (lo, hi) = p.final_time().bounds();
                tf.clamp(lo.max(t0 + 1e-6 * (tf_guess - t0).abs()), hi)
            }
            Tf::Fixed(tf) => tf,
        };
        if !tf.is_finite() {
            return Err(TranscribeError::Guess {
                field: "solution.tf".into(),
                reason: "must be finite".into(),
            });
        }
        if matches!(guess, Guess::StraightLine) {
            return Ok(self.straight_line(tf));
        }
        if let Guess::Solution(s) = guess
            && let Some(x) = self.warm_start(s, tf)?
        {
            return Ok(x);
        }
        let times: Vec<f64> = self.tau.iter().map(|t| t0 + (tf - t0) * t).collect();
        let (states, _) = guess_at(p, guess, &times)?;
        let goal = self.goal_at(tf);
        let ctrl = self.fit_control_points(&states, &goal);
        let r0 = &self.ref_guess;
        let b0 = &self.b[0];
        let v: Vec<f64> = (0..np)
            .map(|k| {
                let (mut num, mut den) = (0.0, 0.0);
                for c in 0..na {
                    let prey: f64 = (0..nc).map(|j| b0[k * nc + j] * ctrl[c * nc + j]).sum();
                    let d = prey - r0[c];
                    num += (states[k][c] - r0[c]) * d;
                    den += d * d;
                }
                if den > 0.0 { num / den } else { 1.0 }
            })
            .collect();
        Ok(self.point(&v, &ctrl, tf, r0))
    }

    /// A BVMC solution of the same spline restores its control points, PCPs
    /// and (if optimized) reference point; `None` when it does not fit.
    fn warm_start(&self, s: &Solution, tf: f64) -> Result<Option<Vec<f64>>, TranscribeError> {
        let MethodData::Bvmc {
            pcps,
            reference,
            degree,
            control_points,
            ..
        } = &s.extras
        else {
            return Ok(None);
        };
        let (np, na, nc) = (self.n + 1, self.na, self.nc);
        if *degree != self.degree
            || control_points.len() != nc
            || control_points.iter().any(|p| p.len() != na)
            || reference.len() != na
            || pcps.len() != s.times.len()
        {
            return Ok(None);
        }
        let r_ref = match &self.reference {
            Err(_) => reference.clone(),
            Ok(r) if r == reference => r.clone(),
            Ok(_) => return Ok(None),
        };
        let mut ctrl = vec![0.0; na * nc];
        for (j, pt) in control_points.iter().enumerate() {
            for c in 0..na {
                ctrl[c * nc + j] = pt[c];
            }
        }
        let v = if pcps.len() == np {
            pcps.clone()
        } else {
            let span = s.tf - s.t0;
            let taus: Vec<f64> = s.times.iter().map(|t| (t - s.t0) / span).collect();
            let b = Barycentric::new(&taus).map_err(|e| TranscribeError::Guess {
                field: "solution.times".into(),
                reason: e.to_string(),
            })?;
            self.tau
                .iter()
                .map(|&t| b.eval(pcps, t).unwrap_or(1.0))
                .collect()
        };
        Ok(Some(self.point(&v, &ctrl, tf, &r_ref)))
    }

    /// Control points whose B-spline fits the positions of `states` at the
    /// nodes in least squares, with the end points at the start and `goal`.
    fn fit_control_points(&self, states: &[Vec<f64>], goal: &[f64]) -> Vec<f64> {
        let (np, na, nc) = (self.n + 1, self.na, self.nc);
        let b0 = &self.b[0];
        let mut ctrl = vec![0.0; na * nc];
        for c in 0..na {
            ctrl[c * nc] = self.start[c];
            ctrl[c * nc + nc - 1] = goal[c];
        }
        let m = nc - 2;
        if m == 0 {
            return ctrl;
        }
        // Normal equations of the interior points, lightly regularized toward
        // the straight line so that a spline with more control points than
        // nodes still has a unique fit.
        let line = self.greville_line(goal);
        let mut a = DMatrix::<f64>::zeros(m, m);
        for k in 0..np {
            for i in 0..m {
                for j in 0..m {
                    a[(i, j)] += b0[k * nc + 1 + i] * b0[k * nc + 1 + j];
                }
            }
        }
        let eps = 1e-8 * (0..m).map(|i| a[(i, i)]).sum::<f64>().max(1e-300) / m as f64;
        for i in 0..m {
            a[(i, i)] += eps;
        }
        let Some(chol) = a.clone().cholesky() else {
            return ctrl;
        };
        for c in 0..na {
            let mut rhs = DVector::<f64>::zeros(m);
            for k in 0..np {
                let ends = b0[k * nc] * ctrl[c * nc] + b0[k * nc + nc - 1] * ctrl[c * nc + nc - 1];
                let r = states[k][c] - ends;
                for i in 0..m {
                    rhs[i] += b0[k * nc + 1 + i] * r;
                }
            }
            for i in 0..m {
                rhs[i] += eps * line[c * nc + 1 + i];
            }
            let sol = chol.solve(&rhs);
            for i in 0..m {
                ctrl[c * nc + 1 + i] = sol[i];
            }
        }
        ctrl
    }

    /// The Jacobians' structural nonzeros: the union of the nonzeros at three
    /// perturbed points around `base` (an entry that vanishes at all of them is
    /// structurally zero for these smooth maps). Obstacle rows, for instance,
    /// depend only on their node's PCP, the control points whose basis
    /// functions are nonzero there, and `t_f` / the reference point where they
    /// move it.
    fn probe_pattern(&mut self, base: &[f64]) {
        let nz = self.nz;
        let mut used_eq = vec![false; self.m_eq * nz];
        let mut used_ineq = vec![false; self.m_ineq * nz];
        for trial in 0..3 {
            let x: Vec<f64> = base
                .iter()
                .enumerate()
                .map(|(i, &b)| {
                    b + 1e-2 * (1.0 + b.abs()) * ((i * 7 + trial * 13) as f64 * 0.61).sin()
                })
                .collect();
            self.w.der_ok = false;
            if self.ensure_derivatives(&x).is_err() {
                continue;
            }
            for (u, &j) in used_eq.iter_mut().zip(&self.w.jac_eq) {
                *u |= j != 0.0 || j.is_nan();
            }
            for (u, &j) in used_ineq.iter_mut().zip(&self.w.jac_ineq) {
                *u |= j != 0.0 || j.is_nan();
            }
        }
        self.w.der_ok = false;
        self.pat_eq = (0..used_eq.len()).filter(|&i| used_eq[i]).collect();
        self.pat_ineq = (0..used_ineq.len()).filter(|&i| used_ineq[i]).collect();
    }

    /// The BVMC data of Table 5.1 beyond the shared dimensions, with the PCPs,
    /// prey, control points and reference point of the last evaluation.
    fn method_data(&self, reference: Vec<f64>, tf: f64) -> MethodData {
        let (np, na, nc) = (self.n + 1, self.na, self.nc);
        let t0 = self.problem.t0();
        let computed_control_values = self.plan.computed_control_values();
        MethodData::Bvmc {
            pcps: self.w.v.clone(),
            prey: (0..np)
                .map(|k| (0..na).map(|c| self.w.p[0][c * np + k]).collect())
                .collect(),
            reference,
            degree: self.degree,
            knots: self
                .unit
                .knots()
                .iter()
                .map(|s| t0 + s * (tf - t0))
                .collect(),
            control_points: (0..nc)
                .map(|j| (0..na).map(|c| self.w.ctrl[c * nc + j]).collect())
                .collect(),
            free_pcps: self.free_v.len(),
            computed_pcps: 2 + self.plan.computed_pcps().len(),
            free_control_values: self.free_cp.len(),
            computed_control_values,
            gauge_rows: self.gauge.len(),
            component: self.plan.has_velocities().then(|| self.plan.component()),
        }
    }

    /// `∂v/∂z` of a PCP variable: `1/pcp_scale` for a fixed reference point;
    /// for an optimized one scaled by `D_0/D(r_ref)`, `D` the reference
    /// point's distance from the middle of the path, so that a PCP variable is
    /// a displacement in length units whatever the reference point's distance
    /// (module docs, "Hessian modes, gauges and an optimized reference point").
    fn ref_factor<T: Scalar>(&self, r_ref: &[T]) -> T {
        let base = T::from(1.0 / self.pcp_scale);
        if self.reference.is_ok() {
            return base;
        }
        let d2 = r_ref
            .iter()
            .zip(&self.center)
            .fold(T::from(0.0), |acc, (&r, &c)| acc + (r - c) * (r - c));
        base * self.center_distance / d2.sqrt()
    }

    fn tf_of<T: Scalar>(&self, z: &[T]) -> T {
        match self.tf {
            Tf::Fixed(tf) => T::from(tf),
            Tf::Free { index, scale } => z[index] * scale + self.problem.t0(),
        }
    }

    /// Algorithm 5.4, Step 1: all PCPs, control points and the reference point
    /// from `z` (Algorithms 5.1–5.3). Returns `Δt = t_f − t_0`.
    #[allow(clippy::too_many_arguments)]
    fn prep<T: Scalar>(
        &self,
        z: &[T],
        v: &mut [T],
        ctrl: &mut [T],
        r_ref: &mut [T],
        vel: &mut [Vec<T>; 2],
    ) -> Result<T, LemmaError> {
        let tf = self.tf_of(z);
        let dt = tf - self.problem.t0();
        match &self.reference {
            Ok(r) => r_ref.iter_mut().zip(r).for_each(|(a, &b)| *a = T::from(b)),
            Err(i) => r_ref.copy_from_slice(&z[*i..*i + self.na]),
        }
        let factor = self.ref_factor(r_ref);
        for (m, &k) in self.free_v.iter().enumerate() {
            v[k] = z[m] * factor + 1.0;
        }
        let off = self.free_v.len();
        for (m, &i) in self.free_cp.iter().enumerate() {
            ctrl[i] = z[off + m];
        }
        let mut start = [T::from(0.0); 3];
        let mut goal = [T::from(0.0); 3];
        for c in 0..self.na {
            start[c] = T::from(self.start[c]);
            goal[c] = T::from(self.goal[c]);
            if let Some(w) = &self.drift {
                goal[c] += tf * w[c];
            }
        }
        for (buf, given) in vel.iter_mut().zip([&self.vel0, &self.veln]) {
            if let Some(a) = given {
                buf.iter_mut().zip(a).for_each(|(x, &y)| *x = T::from(y));
            }
        }
        let [v0, vn] = vel;
        self.plan.apply(
            &self.d_tau,
            dt,
            v,
            ctrl,
            r_ref,
            &start[..self.na],
            &goal[..self.na],
            [
                self.vel0.as_ref().map(|_| &v0[..]),
                self.veln.as_ref().map(|_| &vn[..]),
            ],
        )?;
        Ok(dt)
    }

    /// The local functions of node `k` at `q = (r, ṙ, r̈, t_f)`.
    fn local<T: Scalar>(
        &self,
        k: usize,
        q: &[T],
        cost: &mut T,
        eq: &mut [T],
        ineq: &mut [T],
    ) -> (usize, usize) {
        flat::node_functions(&self.problem, &self.node(k), q, cost, eq, ineq)
    }

    /// What node `k` imposes (see [`flat::node_functions`]).
    fn node(&self, k: usize) -> NodeContext {
        let n = self.n;
        NodeContext {
            tau: self.tau[k],
            weight: self.weights[k],
            last: k == n,
            heading: if k == 0 {
                self.heading0
            } else if k == n {
                self.headingn
            } else {
                None
            },
            fixed: k == 0 || (k == n && self.final_fixed),
        }
    }

    /// Values at `z`: PCPs, control points, the prey at the nodes, their
    /// derivatives and the local inputs `q`.
    fn eval_nodes(&mut self, z: &[f64]) -> Result<(), LemmaError> {
        let (np, na, nc, nq) = (self.n + 1, self.na, self.nc, self.nq);
        let mut w = std::mem::take(&mut self.w);
        let res = self.prep(z, &mut w.v, &mut w.ctrl, &mut w.r_ref, &mut w.velf);
        let dt = match res {
            Ok(dt) => dt,
            Err(e) => {
                self.w = w;
                return Err(e);
            }
        };
        w.dt = dt;
        matvec(&self.d_tau, &w.v, &mut w.dv);
        matvec(&self.d2_tau, &w.v, &mut w.d2v);
        for (order, out) in w.p.iter_mut().enumerate() {
            let b = &self.b[order];
            for c in 0..na {
                let ctrl = &w.ctrl[c * nc..(c + 1) * nc];
                for k in 0..np {
                    out[c * np + k] = (0..nc).map(|j| b[k * nc + j] * ctrl[j]).sum();
                }
            }
        }
        let h = 1.0 / dt;
        let tf = dt + self.problem.t0();
        for k in 0..np {
            let q = &mut w.q[k * nq..(k + 1) * nq];
            for c in 0..na {
                let i = c * np + k;
                let [r, rd, rdd] = mc::component_scaled(
                    w.r_ref[c],
                    h,
                    [w.v[k], w.dv[k], w.d2v[k]],
                    [w.p[0][i], w.p[1][i], w.p[2][i]],
                );
                (q[c], q[na + c], q[2 * na + c]) = (r, rd, rdd);
            }
            q[3 * na] = tf;
        }
        self.w = w;
        Ok(())
    }

    fn ensure_values(&mut self, z: &[f64]) -> Result<(), EvalError> {
        if self.w.val_ok && self.w.val_x == z {
            return Ok(());
        }
        self.w.val_x.copy_from_slice(z);
        self.w.val_ok = true;
        if self.eval_nodes(z).is_err() {
            self.w.cost = f64::NAN;
            self.w.c_eq.fill(f64::NAN);
            self.w.c_ineq.fill(f64::NAN);
            return Ok(());
        }
        let (np, nq) = (self.n + 1, self.nq);
        let mut w = std::mem::take(&mut self.w);
        let mut total = 0.0;
        for k in 0..np {
            let mut cost = 0.0;
            let (e0, i0) = (self.eq_off[k], self.ineq_off[k]);
            let (me, mi) = self.local(
                k,
                &w.q[k * nq..(k + 1) * nq],
                &mut cost,
                &mut w.eq_f,
                &mut w.ineq_f,
            );
            w.c_eq[e0..e0 + me].copy_from_slice(&w.eq_f[..me]);
            w.c_ineq[i0..i0 + mi].copy_from_slice(&w.ineq_f[..mi]);
            total += cost;
        }
        let g0 = self.eq_off[np];
        for (j, row) in self.gauge.iter().enumerate() {
            w.c_eq[g0 + j] = row.iter().zip(&w.v).map(|(g, v)| g * (v - 1.0)).sum();
        }
        w.cost = total;
        self.w = w;
        Ok(())
    }

    /// The lemmas' derivatives at `z` (`vz`, `cz`, `refz`, `dtz`) by one dual
    /// pass per variable, and through the linear maps those of `v'`, `v''`
    /// and of the prey at the nodes (`dvz`, `d2vz`, `pz`).
    fn lemma_jacobians(&self, z: &[f64], w: &mut Work) {
        let (np, na, nc, nz) = (self.n + 1, self.na, self.nc, self.nz);
        for (i, x) in w.zd.iter_mut().enumerate() {
            *x = Dual64::from(z[i]);
        }
        let mut veld = std::mem::take(&mut w.veld);
        for m in 0..nz {
            w.zd[m].eps = 1.0;
            let dt = self
                .prep(&w.zd, &mut w.vd, &mut w.ctrld, &mut w.refd, &mut veld)
                .expect("the lemmas succeeded at the same point in f64");
            w.zd[m].eps = 0.0;
            for k in 0..np {
                w.vz[k * nz + m] = w.vd[k].eps;
            }
            for i in 0..na * nc {
                w.cz[i * nz + m] = w.ctrld[i].eps;
            }
            for c in 0..na {
                w.refz[c * nz + m] = w.refd[c].eps;
            }
            w.dtz[m] = dt.eps;
        }
        w.veld = veld;
        apply_rows(&self.d_tau, &w.vz, nz, &mut w.dvz);
        apply_rows(&self.d2_tau, &w.vz, nz, &mut w.d2vz);
        // the prey's derivatives at the nodes: basis matrix times ∂(control points)/∂z
        for (order, out) in w.pz.iter_mut().enumerate() {
            for c in 0..na {
                flat::chain_rows(
                    &self.b[order],
                    &w.cz[c * nc * nz..(c + 1) * nc * nz],
                    nc,
                    nz,
                    &mut out[c * np * nz..(c + 1) * np * nz],
                    false,
                );
            }
        }
    }

    /// `∂q/∂z` at `z` (after [`Self::eval_nodes`] at the same point): the
    /// product rule on the lemmas' derivatives, which
    /// [`Self::lemma_jacobians`] computes (once, when they are affine).
    fn node_jacobian(&self, z: &[f64], w: &mut Work) {
        let (np, na, nz, nq) = (self.n + 1, self.na, self.nz, self.nq);
        if !w.lemma_jac_ok {
            self.lemma_jacobians(z, w);
            w.lemma_jac_ok = self.lemma_affine;
        }
        let h = 1.0 / w.dt;
        for (hz, dtz) in w.hz.iter_mut().zip(&w.dtz) {
            *hz = -h * h * dtz;
        }
        for k in 0..np {
            let v = [w.v[k], w.dv[k], w.d2v[k]];
            let rows = k * nz..(k + 1) * nz;
            // this node's rows of r, ṙ and r̈
            let node = &mut w.qz[k * nq * nz..(k + 1) * nq * nz];
            let (r_rows, rest) = node.split_at_mut(na * nz);
            let (v_rows, a_rows) = rest.split_at_mut(na * nz);
            for c in 0..na {
                let i = c * np + k;
                let cols = i * nz..(i + 1) * nz;
                let tangents = mc::ComponentTangents {
                    r_ref: &w.refz[c * nz..(c + 1) * nz],
                    sigma: &w.hz,
                    v: [
                        &w.vz[rows.clone()],
                        &w.dvz[rows.clone()],
                        &w.d2vz[rows.clone()],
                    ],
                    p: [
                        &w.pz[0][cols.clone()],
                        &w.pz[1][cols.clone()],
                        &w.pz[2][cols],
                    ],
                };
                let out = c * nz..(c + 1) * nz;
                mc::component_scaled_jacobian(
                    w.r_ref[c],
                    h,
                    v,
                    [w.p[0][i], w.p[1][i], w.p[2][i]],
                    &tangents,
                    [
                        &mut r_rows[out.clone()],
                        &mut v_rows[out.clone()],
                        &mut a_rows[out],
                    ],
                );
            }
            let base = k * nq * nz + 3 * na * nz;
            w.qz[base..base + nz].copy_from_slice(&w.dtz);
        }
    }

    fn ensure_derivatives(&mut self, z: &[f64]) -> Result<(), EvalError> {
        if self.w.der_ok && self.w.der_x == z {
            return Ok(());
        }
        self.w.der_x.copy_from_slice(z);
        self.w.der_ok = true;
        if self.eval_nodes(z).is_err() {
            self.w.grad.fill(f64::NAN);
            self.w.jac_eq.fill(f64::NAN);
            self.w.jac_ineq.fill(f64::NAN);
            return Ok(());
        }
        let (np, nz, nq) = (self.n + 1, self.nz, self.nq);
        let mut w = std::mem::take(&mut self.w);
        self.node_jacobian(z, &mut w);
        // Local derivatives (forward mode), chained through ∂q/∂z.
        w.grad.fill(0.0);
        w.jac_eq.fill(0.0);
        w.jac_ineq.fill(0.0);
        for k in 0..np {
            let (e0, i0) = (self.eq_off[k], self.ineq_off[k]);
            let (me, mi) = (self.eq_off[k + 1] - e0, self.ineq_off[k + 1] - i0);
            w.local_jac.chain_node(
                &self.problem,
                &self.node(k),
                &w.q[k * nq..(k + 1) * nq],
                &w.qz[k * nq * nz..(k + 1) * nq * nz],
                w.eq_f.len(),
                &mut w.grad,
                &mut w.jac_eq[e0 * nz..(e0 + me) * nz],
                &mut w.jac_ineq[i0 * nz..(i0 + mi) * nz],
            );
        }
        let g0 = self.eq_off[np];
        for (j, coef) in self.gauge.iter().enumerate() {
            let row = &mut w.jac_eq[(g0 + j) * nz..(g0 + j + 1) * nz];
            chain(coef, &w.vz, nz, row);
        }

        self.w = w;
        Ok(())
    }

    /// The [`Solution`] at the SQP's point `result.x`, with the dense check on
    /// `samples` samples.
    fn build_solution(
        &mut self,
        result: &SqpResult,
        samples: usize,
    ) -> Result<Solution, TranscribeError> {
        let x = &result.x;
        let cost = self.objective(x).unwrap_or(result.f);
        self.eval_nodes(x)?;
        let reference = self.w.r_ref.clone();
        let tf = self.tf_of(x);
        let multipliers = flat::multipliers(
            result,
            self.n + 1,
            self.problem.obstacles().len(),
            &self.eq_off,
            &self.ineq_off,
            |k| self.node(k),
        );
        let parts = FlatParts {
            method: "bvmc",
            cost,
            tf,
            q: self.w.q.clone(),
            multipliers,
            dimensions: self.dimensions(),
            extras: self.method_data(reference, tf),
            finite: x.iter().all(|v| v.is_finite()),
        };
        flat::solution(&self.problem, result, parts, samples)
    }

    /// `Σ_k Σ_c` of the curvature of the products of Eqs. 2.1, 3.3, 3.4 weighted
    /// by `g = ∂ℓ_k/∂q_k` (the node's Lagrangian gradient), added to `w.hess`
    /// (lower triangle, row-major `nz × nz`).
    fn product_curvature(&self, k: usize, w: &mut Work) {
        let (np, na, nz) = (self.n + 1, self.na, self.nz);
        let h = 1.0 / w.dt;
        let (h1, h2) = (-h * h, 2.0 * h * h * h); // h', h''
        let (s, s1, s2) = (h * h, -2.0 * h * h * h, 6.0 * h * h * h * h); // h², (h²)', (h²)''
        for c in 0..na {
            let (g0, g1, g2) = (w.gloc[c], w.gloc[na + c], w.gloc[2 * na + c]);
            if g0 == 0.0 && g1 == 0.0 && g2 == 0.0 {
                continue;
            }
            let i = c * np + k;
            let (v, dv, d2v) = (w.v[k], w.dv[k], w.d2v[k]);
            let (p, p1, p2) = (w.p[0][i], w.p[1][i], w.p[2][i]);
            let d = p - w.r_ref[c];
            let a = dv * d + v * p1;
            let bb = d2v * d + 2.0 * dv * p1 + v * p2;
            // rows of ∂w/∂z for w = (v, dv, d2v, p, p1, p2, r, Δt)
            let rows: [&[f64]; NW] = [
                &w.vz[k * nz..(k + 1) * nz],
                &w.dvz[k * nz..(k + 1) * nz],
                &w.d2vz[k * nz..(k + 1) * nz],
                &w.pz[0][i * nz..(i + 1) * nz],
                &w.pz[1][i * nz..(i + 1) * nz],
                &w.pz[2][i * nz..(i + 1) * nz],
                &w.refz[c * nz..(c + 1) * nz],
                &w.dtz,
            ];
            for (a_idx, row) in rows.iter().enumerate() {
                w.wz[a_idx * nz..(a_idx + 1) * nz].copy_from_slice(row);
            }
            // F = g0 (r + v d) + g1 h (dv d + v p1) + g2 h² (d2v d + 2 dv p1 + v p2),
            // d = p − r: the nonzero second derivatives (a < b, and Δt²).
            let (v_, dv_, d2v_, p_, p1_, p2_, r_, t_) = (0, 1, 2, 3, 4, 5, 6, 7);
            let pairs = [
                (v_, p_, g0),
                (v_, r_, -g0),
                (v_, p1_, g1 * h),
                (v_, p2_, g2 * s),
                (v_, t_, g1 * h1 * p1 + g2 * s1 * p2),
                (dv_, p_, g1 * h),
                (dv_, r_, -g1 * h),
                (dv_, p1_, 2.0 * g2 * s),
                (dv_, t_, g1 * h1 * d + 2.0 * g2 * s1 * p1),
                (d2v_, p_, g2 * s),
                (d2v_, r_, -g2 * s),
                (d2v_, t_, g2 * s1 * d),
                (p_, t_, g1 * h1 * dv + g2 * s1 * d2v),
                (r_, t_, -(g1 * h1 * dv + g2 * s1 * d2v)),
                (p1_, t_, g1 * h1 * v + 2.0 * g2 * s1 * dv),
                (p2_, t_, g2 * s1 * v),
            ];
            for (a_idx, b_idx, coef) in pairs {
                if coef != 0.0 {
                    add_sym_outer(w, nz, coef, a_idx, b_idx);
                }
            }
            let tt = g1 * h2 * a + g2 * s2 * bb;
            if tt != 0.0 {
                // the diagonal pair: coef x xᵀ (add_sym_outer doubles it)
                add_sym_outer(w, nz, 0.5 * tt, t_, t_);
            }
        }
    }

    /// The curvature of the lemma outputs, `Σ_i (∂L/∂ζ_i) ∇²_z ζ_i` over the
    /// PCPs and control points `ζ`, added to `w.hess` (only needed where the
    /// lemmas are not affine). `w.gzeta` holds `∂L/∂ζ`.
    fn lemma_curvature(&self, z: &[f64], w: &mut Work) {
        let (np, na, nc, nz) = (self.n + 1, self.na, self.nc, self.nz);
        for (i, x) in w.zh.iter_mut().enumerate() {
            *x = HyperDual64::from(z[i]);
        }
        let mut velh = std::mem::take(&mut w.velh);
        for a in 0..nz {
            for b in 0..=a {
                w.zh[a].eps1 = 1.0;
                w.zh[b].eps2 = 1.0;
                let ok = self
                    .prep(&w.zh, &mut w.vh, &mut w.ctrlh, &mut w.refh, &mut velh)
                    .is_ok();
                w.zh[a].eps1 = 0.0;
                w.zh[b].eps2 = 0.0;
                if !ok {
                    continue;
                }
                let mut hab = 0.0;
                for k in 0..np {
                    hab += w.gzeta[k] * w.vh[k].eps1eps2;
                }
                for i in 0..na * nc {
                    hab += w.gzeta[np + i] * w.ctrlh[i].eps1eps2;
                }
                w.hess[a * nz + b] += hab;
            }
        }
        w.velh = velh;
    }
}

/// `out = a x` for a square `a`.
fn matvec(a: &DMatrix<f64>, x: &[f64], out: &mut [f64]) {
    let n = x.len();
    out.fill(0.0);
    for (j, &xj) in x.iter().enumerate() {
        if xj != 0.0 {
            let col = a.column(j);
            for i in 0..n {
                out[i] += col[i] * xj;
            }
        }
    }
}

/// `out = a X` for row-major `X` (`rows × nz`), skipping zero entries of `X`
/// (most rows of `∂v/∂z` have one entry or none).
fn apply_rows(a: &DMatrix<f64>, x: &[f64], nz: usize, out: &mut [f64]) {
    let n = a.nrows();
    out.fill(0.0);
    for l in 0..n {
        let col = a.column(l);
        for m in 0..nz {
            let xm = x[l * nz + m];
            if xm != 0.0 {
                for i in 0..n {
                    out[i * nz + m] += col[i] * xm;
                }
            }
        }
    }
}

/// `row += Σ_l g[l] qz[l, :]`.
fn chain(g: &[f64], qz: &[f64], nz: usize, row: &mut [f64]) {
    for (l, &gl) in g.iter().enumerate() {
        if gl != 0.0 {
            let src = &qz[l * nz..(l + 1) * nz];
            for (r, &s) in row.iter_mut().zip(src) {
                *r += gl * s;
            }
        }
    }
}

/// `hess += coef (x yᵀ + y xᵀ)` on the lower triangle, with `x`, `y` rows
/// `a`, `b` of `w.wz`, visiting only their nonzero entries.
fn add_sym_outer(w: &mut Work, nz: usize, coef: f64, a: usize, b: usize) {
    let (x, y) = (&w.wz[a * nz..(a + 1) * nz], &w.wz[b * nz..(b + 1) * nz]);
    w.nzi.clear();
    w.nzj.clear();
    w.nzi.extend((0..nz).filter(|&i| x[i] != 0.0));
    w.nzj.extend((0..nz).filter(|&j| y[j] != 0.0));
    for &i in &w.nzi {
        for &j in &w.nzj {
            let v = coef * x[i] * y[j];
            // (i, j) and (j, i): both land on the lower triangle's (max, min)
            let (r, c) = if i >= j { (i, j) } else { (j, i) };
            w.hess[r * nz + c] += v;
            if i == j {
                w.hess[r * nz + c] += v;
            }
        }
    }
}

impl<M: Model> NlpProblem for BvmcNlp<M> {
    fn dims(&self) -> Dims {
        Dims::new(self.nz, self.m_eq, self.m_ineq)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        flat::variable_bounds(self.tf, &self.problem, lb, ub);
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.ensure_values(x)?;
        Ok(self.w.cost)
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.ensure_derivatives(x)?;
        g.copy_from_slice(&self.w.grad);
        Ok(())
    }

    fn constraints(
        &mut self,
        x: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        self.ensure_values(x)?;
        c_eq.copy_from_slice(&self.w.c_eq);
        c_ineq.copy_from_slice(&self.w.c_ineq);
        Ok(())
    }

    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        let nz = self.nz;
        let pat = |idx: &[usize]| {
            Pattern::new(
                idx.iter().map(|i| i / nz).collect(),
                idx.iter().map(|i| i % nz).collect(),
            )
        };
        (pat(&self.pat_eq), pat(&self.pat_ineq))
    }

    fn jacobian_values(
        &mut self,
        x: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        self.ensure_derivatives(x)?;
        for (o, &i) in jac_eq.iter_mut().zip(&self.pat_eq) {
            *o = self.w.jac_eq[i];
        }
        for (o, &i) in jac_ineq.iter_mut().zip(&self.pat_ineq) {
            *o = self.w.jac_ineq[i];
        }
        Ok(())
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        Some(Pattern::dense_lower(self.nz))
    }

    /// With one position component (Breakwell) Newton steps finish in 3
    /// iterations where BFGS takes 11–98 (10–25 nodes). On the planar robot
    /// BFGS is faster and more robust: with the exact Hessian BVMC takes 153
    /// and 106 iterations on Cases 1 and 2 at 25 nodes, against 16 and 19
    /// (`cargo run --release --example bvmc_tables [-- --exact]`).
    fn preferred_hessian(&self) -> HessianMode {
        if self.na == 1 {
            HessianMode::Exact
        } else {
            HessianMode::Bfgs
        }
    }

    /// The exact Lagrangian Hessian (module docs, "Derivatives").
    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.ensure_derivatives(x)?;
        let (np, na, nc, nq, nz) = (self.n + 1, self.na, self.nc, self.nq, self.nz);
        let mut w = std::mem::take(&mut self.w);
        w.hess.fill(0.0);
        w.gzeta.fill(0.0);
        if w.grad.iter().any(|g| !g.is_finite()) {
            out.fill(f64::NAN);
            self.w = w;
            return Ok(());
        }
        for k in 0..np {
            let (e0, i0) = (self.eq_off[k], self.ineq_off[k]);
            // (∂q/∂z)ᵀ ∇²_q ℓ_k (∂q/∂z), and ∇_q ℓ_k
            let weights = flat::NodeWeights {
                objective: obj_factor,
                eq: &lambda_eq[e0..],
                ineq: &lambda_ineq[i0..],
            };
            w.local_hess.chain_node(
                &self.problem,
                &self.node(k),
                &w.q[k * nq..(k + 1) * nq],
                &w.qz[k * nq * nz..(k + 1) * nq * nz],
                weights,
                w.eq_f.len(),
                &mut w.hess,
                &mut w.gloc,
            );
            // the curvature of q(z) itself
            self.product_curvature(k, &mut w);
            if !self.lemma_affine {
                // ∂L/∂v and ∂L/∂P through the node's linear maps
                let h = 1.0 / w.dt;
                for c in 0..na {
                    let (g0, g1, g2) = (w.gloc[c], w.gloc[na + c], w.gloc[2 * na + c]);
                    let i = c * np + k;
                    let d = w.p[0][i] - w.r_ref[c];
                    let (v, dv, d2v, p1, p2) = (w.v[k], w.dv[k], w.d2v[k], w.p[1][i], w.p[2][i]);
                    let fv = g0 * d + g1 * h * p1 + g2 * h * h * p2;
                    let fdv = g1 * h * d + 2.0 * g2 * h * h * p1;
                    let fd2v = g2 * h * h * d;
                    let fp = g0 * v + g1 * h * dv + g2 * h * h * d2v;
                    let fp1 = g1 * h * v + 2.0 * g2 * h * h * dv;
                    let fp2 = g2 * h * h * v;
                    w.gzeta[k] += fv;
                    for l in 0..np {
                        w.gzeta[l] += fdv * self.d_tau[(k, l)] + fd2v * self.d2_tau[(k, l)];
                    }
                    for j in 0..nc {
                        w.gzeta[np + c * nc + j] += fp * self.b[0][k * nc + j]
                            + fp1 * self.b[1][k * nc + j]
                            + fp2 * self.b[2][k * nc + j];
                    }
                }
            }
        }
        if !self.lemma_affine {
            let g0 = self.eq_off[np];
            for (j, coef) in self.gauge.iter().enumerate() {
                for (gz, &c) in w.gzeta.iter_mut().zip(coef) {
                    *gz += lambda_eq[g0 + j] * c;
                }
            }
            self.lemma_curvature(x, &mut w);
        }
        let mut idx = 0;
        for i in 0..nz {
            for j in 0..=i {
                out[idx] = w.hess[i * nz + j];
                idx += 1;
            }
        }
        self.w = w;
        Ok(())
    }
}

impl<M: Model> TranscribedNlp for BvmcNlp<M> {
    fn dimensions(&self) -> Dimensions {
        Dimensions {
            nodes: self.n + 1,
            parameters: self.nz,
            equalities: self.m_eq,
            inequalities: self.m_ineq,
            bounded_parameters: usize::from(matches!(self.tf, Tf::Free { .. })),
        }
    }

    fn initial_point(&self) -> &[f64] {
        &self.x0
    }

    fn solution(
        &mut self,
        result: &SqpResult,
        samples: usize,
    ) -> Result<Solution, TranscribeError> {
        self.build_solution(result, samples)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Obstacle, Obstacles};
    use crate::model::{DoubleIntegrator, Unicycle};
    use crate::problem::Cost;
    use crate::scenarios::{SnellTarget, snell};

    /// A seeded pseudo-random sequence in [-1, 1] (xorshift).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    fn dense_jacobians<M: Model>(nlp: &mut BvmcNlp<M>, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let d = nlp.dims();
        let mut je = vec![0.0; d.m_eq * d.n];
        let mut ji = vec![0.0; d.m_ineq * d.n];
        let (pe, pi) = nlp.jacobian_pattern();
        let (mut ve, mut vi) = (vec![0.0; pe.len()], vec![0.0; pi.len()]);
        nlp.jacobian_values(x, &mut ve, &mut vi).unwrap();
        for (k, v) in ve.iter().enumerate() {
            je[pe.rows()[k] * d.n + pe.cols()[k]] = *v;
        }
        for (k, v) in vi.iter().enumerate() {
            ji[pi.rows()[k] * d.n + pi.cols()[k]] = *v;
        }
        (je, ji)
    }

    fn check_derivatives<M: Model>(nlp: &mut BvmcNlp<M>, x: &[f64], label: &str) {
        let d = nlp.dims();
        let mut g = vec![0.0; d.n];
        nlp.gradient(x, &mut g).unwrap();
        let (je, ji) = dense_jacobians(nlp, x);
        let mut xp = x.to_vec();
        let (mut ep, mut em) = (vec![0.0; d.m_eq], vec![0.0; d.m_eq]);
        let (mut ip, mut im) = (vec![0.0; d.m_ineq], vec![0.0; d.m_ineq]);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs()));
        for j in 0..d.n {
            let h = 1e-6 * x[j].abs().max(1.0);
            xp[j] = x[j] + h;
            let fp = nlp.objective(&xp).unwrap();
            nlp.constraints(&xp, &mut ep, &mut ip).unwrap();
            xp[j] = x[j] - h;
            let fm = nlp.objective(&xp).unwrap();
            nlp.constraints(&xp, &mut em, &mut im).unwrap();
            xp[j] = x[j];
            let fd = (fp - fm) / (2.0 * h);
            assert!(close(g[j], fd), "{label}: grad[{j}] {} vs {fd}", g[j]);
            for r in 0..d.m_eq {
                let fd = (ep[r] - em[r]) / (2.0 * h);
                let a = je[r * d.n + j];
                assert!(close(a, fd), "{label}: jac_eq[{r},{j}] {a} vs {fd}");
            }
            for r in 0..d.m_ineq {
                let fd = (ip[r] - im[r]) / (2.0 * h);
                let a = ji[r * d.n + j];
                assert!(close(a, fd), "{label}: jac_ineq[{r},{j}] {a} vs {fd}");
            }
        }
    }

    /// The Lagrangian Hessian against central differences of the Lagrangian's
    /// gradient `obj ∇f + J_Eᵀ λ + J_Iᵀ μ` at random multipliers.
    fn check_hessian<M: Model>(nlp: &mut BvmcNlp<M>, x: &[f64], seed: u64, label: &str) {
        let d = nlp.dims();
        let mut rng = Rng(seed);
        let lam: Vec<f64> = (0..d.m_eq).map(|_| rng.next()).collect();
        let mu: Vec<f64> = (0..d.m_ineq).map(|_| rng.next().abs()).collect();
        let obj = 0.7;
        let grad_l = |nlp: &mut BvmcNlp<M>, x: &[f64]| -> Vec<f64> {
            let mut g = vec![0.0; d.n];
            nlp.gradient(x, &mut g).unwrap();
            let (je, ji) = dense_jacobians(nlp, x);
            (0..d.n)
                .map(|j| {
                    obj * g[j]
                        + (0..d.m_eq).map(|r| lam[r] * je[r * d.n + j]).sum::<f64>()
                        + (0..d.m_ineq).map(|r| mu[r] * ji[r * d.n + j]).sum::<f64>()
                })
                .collect()
        };
        let pat = nlp.hessian_pattern().unwrap();
        let mut vals = vec![0.0; pat.len()];
        nlp.hessian_values(x, obj, &lam, &mu, &mut vals).unwrap();
        let mut hess = vec![0.0; d.n * d.n];
        for (k, v) in vals.iter().enumerate() {
            let (r, c) = (pat.rows()[k], pat.cols()[k]);
            hess[r * d.n + c] += v;
            if r != c {
                hess[c * d.n + r] += v;
            }
        }
        let scale = hess.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1.0);
        let mut xp = x.to_vec();
        for j in 0..d.n {
            let h = 1e-5 * x[j].abs().max(1.0);
            xp[j] = x[j] + h;
            let gp = grad_l(nlp, &xp);
            xp[j] = x[j] - h;
            let gm = grad_l(nlp, &xp);
            xp[j] = x[j];
            for i in 0..d.n {
                let fd = (gp[i] - gm[i]) / (2.0 * h);
                let a = hess[i * d.n + j];
                assert!(
                    (a - fd).abs() <= 1e-5 * scale,
                    "{label}: hess[{i},{j}] {a} vs {fd} (scale {scale})"
                );
            }
        }
    }

    fn wiggle(x: &mut [f64], amount: f64) {
        for (i, v) in x.iter_mut().enumerate() {
            *v += amount * ((i as f64 * 1.7).sin());
        }
    }

    fn robot() -> Problem<Unicycle> {
        let obstacles =
            Obstacles::new(vec![Obstacle::circle([5.0, 5.0], 2.0, 0.0).unwrap()], 0.0).unwrap();
        Problem::builder(Unicycle::default())
            .final_time(FinalTime::free(120.0))
            .initial_position(vec![1.0, 1.0])
            .initial_heading(0.7)
            .final_position(vec![9.0, 9.0])
            .control_bounds(Unicycle::control_bounds(0.1, 2.0).unwrap().to_vec())
            .obstacles(obstacles)
            .build()
            .unwrap()
    }

    fn bc3_moving() -> Problem<DoubleIntegrator> {
        Problem::builder(DoubleIntegrator::new(2).unwrap())
            .final_time(FinalTime::free(3.0))
            .cost(Cost::control_effort(vec![1.0, 2.0]))
            .initial_position(vec![0.0, 0.0])
            .initial_velocity(vec![1.0, 0.5])
            .final_moving_target(vec![2.0, 1.0], vec![0.1, 0.2])
            .final_velocity(vec![0.0, -1.0])
            .build()
            .unwrap()
    }

    #[test]
    fn derivatives_match_finite_differences() {
        // Snell's river: flat equalities, a moving target, optimized reference
        let p = snell(SnellTarget::Corrected).unwrap();
        let b = Bvmc {
            degree: 4,
            control_points: 5,
            reference: ReferencePoint::Optimized(vec![-0.5, -6.0]),
            ..Bvmc::default()
        };
        let mut nlp = b.transcribe(&p, 8, &Guess::StraightLine).unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, "snell");
        // robot: heading, obstacles, unicycle forms, free t_f
        let b = Bvmc {
            reference: ReferencePoint::Optimized(vec![130.0, -120.0]),
            ..Bvmc::default()
        };
        let mut nlp = b
            .transcribe(&robot(), 8, &Guess::Waypoints(vec![vec![2.5, 7.5]]))
            .unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, "robot");
        // a fixed reference point: affine lemmas, whose derivatives the NLP
        // computes at the first point only; a second point checks them
        let b = Bvmc {
            reference: ReferencePoint::Fixed(vec![130.0, -120.0]),
            ..Bvmc::default()
        };
        let mut nlp = b
            .transcribe(&robot(), 8, &Guess::Waypoints(vec![vec![2.5, 7.5]]))
            .unwrap();
        assert!(nlp.lemma_affine);
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, "robot, fixed reference");
        wiggle(&mut x, 0.3);
        check_derivatives(&mut nlp, &x, "robot, fixed reference, second point");
        // BC3 with a moving target: lemma-computed PCPs and control points
        for reference in [
            ReferencePoint::Fixed(vec![5.0, -4.0]),
            ReferencePoint::Optimized(vec![5.0, -4.0]),
        ] {
            let b = Bvmc {
                degree: 3,
                control_points: 6,
                reference,
                ..Bvmc::default()
            };
            let mut nlp = b
                .transcribe(&bc3_moving(), 7, &Guess::StraightLine)
                .unwrap();
            let mut x = nlp.initial_point().to_vec();
            wiggle(&mut x, 0.05);
            check_derivatives(&mut nlp, &x, "2-D BC3 moving");
        }
    }

    #[test]
    fn exact_hessian_matches_finite_differences() {
        let p = snell(SnellTarget::Corrected).unwrap();
        for reference in [
            ReferencePoint::Fixed(vec![-0.5, -6.0]),
            ReferencePoint::Optimized(vec![-0.5, -6.0]),
        ] {
            let b = Bvmc {
                degree: 4,
                control_points: 5,
                reference,
                ..Bvmc::default()
            };
            let mut nlp = b.transcribe(&p, 7, &Guess::StraightLine).unwrap();
            let mut x = nlp.initial_point().to_vec();
            wiggle(&mut x, 0.05);
            check_hessian(&mut nlp, &x, 5, "snell");
        }
        let b = Bvmc {
            reference: ReferencePoint::Optimized(vec![130.0, -120.0]),
            ..Bvmc::default()
        };
        let mut nlp = b
            .transcribe(&robot(), 7, &Guess::Waypoints(vec![vec![2.5, 7.5]]))
            .unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_hessian(&mut nlp, &x, 6, "robot");
        // not affine: prescribed velocities with an optimized reference point
        for reference in [
            ReferencePoint::Fixed(vec![5.0, -4.0]),
            ReferencePoint::Optimized(vec![5.0, -4.0]),
        ] {
            let b = Bvmc {
                degree: 3,
                control_points: 6,
                reference,
                ..Bvmc::default()
            };
            let mut nlp = b
                .transcribe(&bc3_moving(), 7, &Guess::StraightLine)
                .unwrap();
            let mut x = nlp.initial_point().to_vec();
            wiggle(&mut x, 0.05);
            check_hessian(&mut nlp, &x, 7, "2-D BC3 moving");
        }
    }

    /// The straight-line guess is the straight line traversed at constant
    /// speed: the Greville control points with `v = 1` put node `k` at
    /// `start + τ_k (goal − start)` with velocity `(goal − start)/t_f`.
    #[test]
    fn straight_line_guess_is_uniform_on_the_line() {
        let p = robot();
        for (degree, n_control) in [(3, 4), (3, 7), (4, 5), (2, 6)] {
            let b = Bvmc {
                degree,
                control_points: n_control,
                reference: ReferencePoint::Fixed(vec![130.0, -120.0]),
                ..Bvmc::default()
            };
            let mut nlp = b.transcribe(&p, 11, &Guess::StraightLine).unwrap();
            let x = nlp.initial_point().to_vec();
            nlp.eval_nodes(&x).unwrap();
            let nq = nlp.nq;
            for k in 0..11 {
                let q = &nlp.w.q[k * nq..(k + 1) * nq];
                let t = nlp.tau[k];
                for c in 0..2 {
                    let line = 1.0 + 8.0 * t;
                    assert!((q[c] - line).abs() < 1e-12, "{degree}/{n_control} node {k}");
                    assert!(
                        (q[2 + c] - 8.0 / 120.0).abs() < 1e-12,
                        "velocity at node {k}"
                    );
                    assert!(q[4 + c].abs() < 1e-12, "acceleration at node {k}");
                }
            }
        }
    }

    /// With `v ≡ 1` the aggressor is the prey, so the nodal `(r, ṙ, r̈)` are the
    /// B-spline's values and time derivatives, which [`BSplineBasis::curve`]
    /// evaluates independently on the physical interval `[t_0, t_f]`.
    #[test]
    fn nodal_derivatives_are_the_splines_time_derivatives() {
        let p = snell(SnellTarget::Corrected).unwrap();
        let b = Bvmc {
            degree: 4,
            control_points: 7,
            reference: ReferencePoint::Fixed(vec![-0.5, -6.0]),
            gauge: Gauge::None,
        };
        let mut nlp = b.transcribe(&p, 9, &Guess::StraightLine).unwrap();
        let mut x = nlp.initial_point().to_vec();
        let nv = nlp.free_v.len();
        // bend the prey, keep v = 1
        for (m, xi) in x.iter_mut().enumerate().skip(nv).take(nlp.free_cp.len()) {
            *xi += 0.3 * ((m as f64) * 1.3).sin();
        }
        let tf = nlp.tf_of(&x);
        nlp.eval_nodes(&x).unwrap();
        let nc = nlp.nc;
        let phys = BSplineBasis::uniform(4, 7, 0.0, tf).unwrap();
        let times = Lgl::new(8).unwrap().times(0.0, tf).unwrap();
        for (k, &t) in times.iter().enumerate() {
            let q = &nlp.w.q[k * nlp.nq..(k + 1) * nlp.nq];
            for c in 0..2 {
                let ctrl = &nlp.w.ctrl[c * nc..(c + 1) * nc];
                for order in 0..3 {
                    let want = phys.curve(ctrl, t, order).unwrap();
                    let got = q[order * 2 + c];
                    assert!(
                        (got - want).abs() < 1e-10 * (1.0 + want.abs()),
                        "node {k} c {c} order {order}: {got} vs {want}"
                    );
                }
            }
        }
        // the end control points follow the moving target (Lemma 5.1)
        let goal = [0.11 * tf, 0.07 * tf];
        assert!((nlp.w.ctrl[nc - 1] - goal[0]).abs() < 1e-14);
        assert!((nlp.w.ctrl[2 * nc - 1] - goal[1]).abs() < 1e-14);
    }

    /// The gauge rows: `Mean` pins the quadrature mean of `v − 1`, `Basis` its
    /// projection on each interior basis function; `v ≡ 1` satisfies both.
    #[test]
    fn gauge_rows() {
        let p = robot();
        for (gauge, rows) in [(Gauge::None, 0), (Gauge::Mean, 1), (Gauge::Basis, 3)] {
            let b = Bvmc {
                degree: 3,
                control_points: 5,
                reference: ReferencePoint::Fixed(vec![130.0, -120.0]),
                gauge,
            };
            let mut nlp = b.transcribe(&p, 9, &Guess::StraightLine).unwrap();
            let d = nlp.dims();
            // heading (1) + gauge rows
            assert_eq!(d.m_eq, 1 + rows, "{gauge:?}");
            let mut x = nlp.initial_point().to_vec();
            let (mut ce, mut ci) = (vec![0.0; d.m_eq], vec![0.0; d.m_ineq]);
            nlp.constraints(&x, &mut ce, &mut ci).unwrap();
            assert!(
                ce[1..].iter().all(|c| c.abs() < 1e-12),
                "v = 1 satisfies the gauge"
            );
            if gauge == Gauge::Mean {
                // v − 1 = 0.1 at every free node: the row is pcp_scale × 0.1 × (share of the weight)
                for xi in x.iter_mut().take(nlp.free_v.len()) {
                    *xi = 0.1 * nlp.pcp_scale;
                }
                nlp.constraints(&x, &mut ce, &mut ci).unwrap();
                let w = &nlp.weights;
                let share = (w.iter().sum::<f64>() - w[0] - w[8]) / w.iter().sum::<f64>();
                assert!((ce[1] - 0.1 * nlp.pcp_scale * share).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn bad_settings_name_the_field() {
        let p = robot();
        let field = |b: Bvmc| match b.transcribe(&p, 10, &Guess::StraightLine) {
            Err(TranscribeError::Unsupported { field, .. }) => field,
            Err(e) => panic!("unexpected error {e}"),
            Ok(_) => panic!("accepted"),
        };
        let base = Bvmc::default();
        assert_eq!(
            field(Bvmc {
                degree: 0,
                ..base.clone()
            }),
            "degree"
        );
        assert_eq!(
            field(Bvmc {
                degree: 16,
                control_points: 20,
                ..base.clone()
            }),
            "degree"
        );
        assert_eq!(
            field(Bvmc {
                degree: 3,
                control_points: 3,
                ..base.clone()
            }),
            "control_points"
        );
        assert_eq!(
            field(Bvmc {
                reference: ReferencePoint::Fixed(vec![1.0]),
                ..base.clone()
            }),
            "reference"
        );
        assert_eq!(
            field(Bvmc {
                reference: ReferencePoint::Optimized(vec![1.0, f64::NAN]),
                ..base.clone()
            }),
            "reference[1]"
        );
        // BC3 in two components needs four control points
        let e = Bvmc {
            degree: 2,
            control_points: 3,
            ..base.clone()
        }
        .transcribe(&bc3_moving(), 8, &Guess::StraightLine)
        .err()
        .expect("rejected");
        assert!(
            matches!(
                e,
                TranscribeError::SplineLemma(
                    crate::transcribe::bvmc_lemmas::SplineLemmaError::TooFewControlPoints {
                        n_control: 3,
                        min: 4
                    }
                )
            ),
            "{e}"
        );
        // no start position
        let free = Problem::builder(DoubleIntegrator::new(2).unwrap())
            .final_position(vec![1.0, 1.0])
            .build()
            .unwrap();
        let e = base
            .transcribe(&free, 8, &Guess::StraightLine)
            .err()
            .expect("rejected");
        assert!(e.to_string().starts_with("initial.position"), "{e}");
        let e = base
            .transcribe(&p, 1, &Guess::StraightLine)
            .err()
            .expect("rejected");
        assert!(matches!(e, TranscribeError::TooFewNodes { .. }), "{e}");
    }
}

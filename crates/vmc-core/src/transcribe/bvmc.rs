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
//! The NLP, its derivatives and its exact Lagrangian Hessian are the VMC
//! family's [`FlatNlp`](super::flat_nlp) with the control points as the
//! prey's parameters.
//!
//! # Gauge
//!
//! The parameterization is redundant: scaling the interior control points
//! about the reference point while dividing the PCPs by the same factor leaves
//! the path unchanged except near the (fixed) end points, and when the
//! reference point is far from the path every radial move of a control point
//! is reproduced by the PCPs. The NLP of P7 then has nearly flat directions,
//! along which the SQP crawls. [`Gauge`] adds linear equality rows on the PCPs
//! that pick one representative: [`Gauge::Mean`] (the default) the one whose
//! PCPs average 1, [`Gauge::Basis`] the one whose `v − 1` is orthogonal to
//! every interior basis function. `v ≡ 1` satisfies both, so every B-spline
//! path is still in the subspace (Remark 5.6). With `Mean`, damped BFGS (the
//! default) solves the robot and Snell tables in fewer iterations than the
//! exact Hessian, whose convexification shifts the indefinite Lagrangian
//! Hessian along the remaining nearly flat directions; with `Basis` and a far
//! reference point the exact Hessian is the fast one (the testbed's planner).
//! `benches/RESULTS.md` has the measurements.
//!
//! # An optimized reference point
//!
//! With [`ReferencePoint::Optimized`] the reference point is only weakly
//! determined, and its PCP variables are scaled by its distance from the
//! path ([`Frame::pcp_factor`] says why). Even so the optimum may lie far
//! away or at infinity (the limit of parallel rays); the status says so and
//! the iterate is returned.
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
//! let guess = Guess::Polyline(vec![vec![2.5, 7.0]]);
//! let sol = solve(&bvmc, &problem, 15, &guess, &SolveOptions::default())?;
//! assert!(sol.converged_at_nodes());
//! assert!(sol.tf > 119.0 && sol.tf < 122.0);
//! // Between the 15 nodes the first minimum cut into C1 by more than 1 % of
//! // its radius; the solve added obstacle rows at the cuts and solved again.
//! assert!(sol.is_success());
//! assert!(sol.stats.clearance_rows > 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::bvmc_lemmas::SplineLemmaPlan;
use super::flat_nlp::{Evaluated, FlatNlp, Parameterization};
use super::frame::{Frame, node_major, prey_spline};
use super::vmc_lemmas::LemmaError;
use super::{Guess, ReferencePoint, TranscribeError, Transcription};
use crate::bspline::BSplineBasis;
use crate::collocation::Barycentric;
use crate::geometry::ConstraintForm;
use crate::mc::ComponentPolicy;
use crate::model::{MAX_POSITIONS, Model, Scalar};
use crate::nlp::HessianMode;
use crate::problem::Problem;
use crate::solution::{MethodData, Solution};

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
    fn transcribe_with(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        form: ConstraintForm,
    ) -> Result<BvmcNlp<M>, TranscribeError> {
        BvmcNlp::new(self, problem, nodes, guess, form)
    }
}

/// The BVMC NLP (P7) of one problem at one number of nodes.
pub type BvmcNlp<M> = FlatNlp<M, BvmcMap>;

/// BVMC's parameterization of the subspace: the free PCPs and control-point
/// coordinates as variables, Algorithms 5.1–5.3 for the rest.
#[derive(Debug, Clone)]
pub struct BvmcMap {
    degree: usize,
    /// Control points per component.
    nc: usize,
    na: usize,
    unit: BSplineBasis,
    /// Basis matrices at the nodes on `τ ∈ [0, 1]`, row-major `(N + 1) × n_control`.
    b: [Vec<f64>; 3],
    plan: SplineLemmaPlan,
    /// Nodes with a free PCP, in variable order.
    free_v: Vec<usize>,
    /// Free control-point coordinates `c n_control + j`, in variable order.
    free_cp: Vec<usize>,
    pcp_scale: f64,
    /// The PCPs and control points are affine in `z` (a fixed reference point,
    /// and no prescribed velocity or a fixed goal), so they add no curvature to
    /// the Hessian.
    affine: bool,
    /// The gauge rows (module docs, "Gauge"): row `j` holds the coefficients
    /// `g_jk` of `Σ_k g_jk (v_k − 1) = 0`, one row per interior control point.
    gauge: Vec<Vec<f64>>,
}

impl BvmcMap {
    fn new(bvmc: &Bvmc, frame: &Frame) -> Result<Self, TranscribeError> {
        let unit = prey_spline(bvmc.degree, bvmc.control_points)?;
        let (na, np, nc) = (frame.na, frame.np(), unit.n_control());
        let grid = &frame.grid;
        let b = frame.spline_maps(&unit)?;
        let (d0, dn) = frame.end_offsets();
        let [vel0, veln] = &frame.velocity;
        let (v0, vn) = (vel0.is_some(), veln.is_some());
        let policy = ComponentPolicy::LargestSeparation;
        let plan = SplineLemmaPlan::new(grid.n, &unit, v0, vn, &d0, &dn, policy)?;
        let free_v: Vec<usize> = (0..np).filter(|&k| !plan.is_computed_pcp(k)).collect();
        let free_cp: Vec<usize> = (0..na * nc)
            .filter(|&i| !plan.is_computed_control(i / nc, i % nc))
            .collect();
        // PCPs in position units: a unit step of a PCP variable moves its node by
        // about one length unit (the mean distance of the prey from r_ref).
        let line = frame.line(&frame.goal_at(frame.tf_guess));
        let pcp_scale = frame.mean_distance(|k| line[k].clone());
        // Rows in position units (`pcp_scale` per unit of v), like the PCP variables.
        let weights = &grid.weights;
        let gauge_row = |j: usize| -> Vec<f64> {
            let total: f64 = (0..np).map(|k| weights[k] * b[0][k * nc + j]).sum();
            (0..np)
                .map(|k| pcp_scale * weights[k] * b[0][k * nc + j] / total)
                .collect()
        };
        let gauge: Vec<Vec<f64>> = match bvmc.gauge {
            Gauge::None => Vec::new(),
            Gauge::Mean if nc > 2 => {
                let total: f64 = weights.iter().sum();
                vec![weights.iter().map(|w| pcp_scale * w / total).collect()]
            }
            Gauge::Mean => Vec::new(),
            Gauge::Basis => (1..nc - 1).map(gauge_row).collect(),
        };
        // With velocities, the lemma systems divide by `r_a,e − r_ref` at the
        // ends, which moves with an optimized reference point or a moving target;
        // an optimized reference point also scales the PCPs (`Frame::pcp_factor`).
        let affine =
            !frame.optimized_reference && (!plan.has_velocities() || frame.drift.is_none());
        Ok(Self {
            degree: bvmc.degree,
            nc,
            na,
            unit,
            b,
            plan,
            free_v,
            free_cp,
            pcp_scale,
            affine,
            gauge,
        })
    }

    /// Control points on the straight line from the start to `goal` at their
    /// Greville abscissae `ξ_j = (τ_{j+1} + … + τ_{j+d})/d`: the spline is then
    /// the line traversed at constant speed (linear precision).
    fn greville_line(&self, start: &[f64], goal: &[f64]) -> Vec<f64> {
        let (nc, d) = (self.nc, self.degree);
        let knots = self.unit.knots();
        let mut ctrl = vec![0.0; self.na * nc];
        for j in 0..nc {
            let xi = knots[j + 1..=j + d].iter().sum::<f64>() / d as f64;
            for c in 0..self.na {
                ctrl[c * nc + j] = start[c] + xi * (goal[c] - start[c]);
            }
        }
        ctrl
    }
}

impl Parameterization for BvmcMap {
    const METHOD: &'static str = "bvmc";

    fn free_pcps(&self) -> (&[usize], f64) {
        (&self.free_v, self.pcp_scale)
    }

    fn variables(&self) -> (usize, usize) {
        (self.free_cp.len(), 0)
    }

    fn prey_len(&self) -> usize {
        self.nc
    }

    fn prey_basis(&self) -> &[Vec<f64>; 3] {
        &self.b
    }

    /// Algorithm 5.4, Step 1: all PCPs and control points from `z`
    /// (Algorithms 5.1–5.3).
    fn prep<T: Scalar>(
        &self,
        frame: &Frame,
        z: &[T],
        dt: T,
        r_ref: &[T],
        v: &mut [T],
        ctrl: &mut [T],
    ) -> Result<(), LemmaError> {
        let na = self.na;
        let off = self.free_v.len();
        for (m, &i) in self.free_cp.iter().enumerate() {
            ctrl[i] = z[off + m];
        }
        let tf = dt + frame.t0;
        let mut start = [T::from(0.0); MAX_POSITIONS];
        let mut goal = [T::from(0.0); MAX_POSITIONS];
        for c in 0..na {
            start[c] = T::from(frame.start[c]);
            goal[c] = T::from(frame.goal[c]);
            if let Some(w) = &frame.drift {
                goal[c] += tf * w[c];
            }
        }
        let vel = frame.velocities::<T>();
        self.plan.apply(
            &frame.grid.d_tau,
            dt,
            v,
            ctrl,
            r_ref,
            &start[..na],
            &goal[..na],
            vel.each_ref().map(|v| v.as_ref().map(|v| &v[..na])),
        )
    }

    fn place(&self, ctrl: &[f64], leading: &mut [f64], _: &mut [f64]) {
        for (x, &i) in leading.iter_mut().zip(&self.free_cp) {
            *x = ctrl[i];
        }
    }

    fn affine(&self) -> bool {
        self.affine
    }

    fn pcp_rows(&self) -> &[Vec<f64>] {
        &self.gauge
    }

    /// The control points evenly spaced on the straight line from the start
    /// to the goal (at their Greville abscissae, so the prey moves along it at
    /// constant speed).
    fn line_prey(&self, frame: &Frame, tf: f64) -> Vec<f64> {
        self.greville_line(&frame.start, &frame.goal_at(tf))
    }

    /// Control points whose B-spline fits `positions` at the nodes in least
    /// squares, with the end points at the start and the goal, lightly
    /// regularized toward the straight line so that a spline with more
    /// control points than nodes still has a unique fit.
    fn fit_prey(&self, frame: &Frame, positions: &[Vec<f64>], tf: f64) -> Vec<f64> {
        let (na, nc) = (self.na, self.nc);
        let goal = frame.goal_at(tf);
        let b0 = &self.b[0];
        let mut ctrl = vec![0.0; na * nc];
        for c in 0..na {
            ctrl[c * nc] = frame.start[c];
            ctrl[c * nc + nc - 1] = goal[c];
        }
        let m = nc - 2;
        if m == 0 {
            return ctrl;
        }
        let line = self.greville_line(&frame.start, &goal);
        let mut a = DMatrix::<f64>::zeros(m, m);
        for k in 0..positions.len() {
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
            for (k, pos) in positions.iter().enumerate() {
                let ends = b0[k * nc] * ctrl[c * nc] + b0[k * nc + nc - 1] * ctrl[c * nc + nc - 1];
                let r = pos[c] - ends;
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

    /// A BVMC solution of the same spline restores its control points, PCPs
    /// (interpolated to this node count) and, if optimized, reference point.
    fn warm_start(
        &self,
        frame: &Frame,
        s: &Solution,
    ) -> Result<Option<(Vec<f64>, Vec<f64>, Vec<f64>)>, TranscribeError> {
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
        let (np, na, nc) = (frame.np(), self.na, self.nc);
        if *degree != self.degree
            || control_points.len() != nc
            || control_points.iter().any(|p| p.len() != na)
            || reference.len() != na
            || pcps.len() != s.times.len()
            || (!frame.optimized_reference && frame.ref_guess != *reference)
        {
            return Ok(None);
        }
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
            frame
                .grid
                .tau
                .iter()
                .map(|&t| b.eval(pcps, t).unwrap_or(1.0))
                .collect()
        };
        Ok(Some((v, ctrl, reference.clone())))
    }

    /// The BVMC data of Table 5.1 beyond the shared dimensions.
    fn method_data(&self, frame: &Frame, at: &Evaluated<'_>) -> MethodData {
        let (na, t0) = (self.na, frame.t0);
        MethodData::Bvmc {
            pcps: at.pcps.to_vec(),
            prey: node_major(at.prey_nodes, na),
            reference: at.reference.to_vec(),
            degree: self.degree,
            knots: self
                .unit
                .knots()
                .iter()
                .map(|s| t0 + s * (at.tf - t0))
                .collect(),
            control_points: node_major(at.prey, na),
            free_pcps: self.free_v.len(),
            computed_pcps: 2 + self.plan.computed_pcps().len(),
            free_control_values: self.free_cp.len(),
            computed_control_values: self.plan.computed_control_values(),
            gauge_rows: self.gauge.len(),
            component: self.plan.has_velocities().then(|| self.plan.component()),
        }
    }

    /// With one position component (Breakwell) Newton steps finish in a few
    /// iterations where BFGS takes many; on the planar robot BFGS is faster
    /// and more robust (`cargo run --release --example bvmc_tables [-- --exact]`).
    fn preferred_hessian(&self, frame: &Frame, _tf_fixed: bool) -> HessianMode {
        if frame.na == 1 {
            HessianMode::Exact
        } else {
            HessianMode::Bfgs
        }
    }
}

impl<M: Model + Clone> FlatNlp<M, BvmcMap> {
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
        form: ConstraintForm,
    ) -> Result<Self, TranscribeError> {
        let mut frame = Frame::new(problem, nodes, &bvmc.reference, "BVMC")?;
        frame.obstacle_form = form;
        let map = BvmcMap::new(bvmc, &frame)?;
        Self::assemble(problem, frame, map, guess)
    }
}

impl<M: Model> FlatNlp<M, BvmcMap> {
    /// The prey's B-spline basis on the normalized time `τ ∈ [0, 1]`.
    pub fn basis(&self) -> &BSplineBasis {
        &self.map.unit
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collocation::Lgl;
    use crate::geometry::{Obstacle, Obstacles};
    use crate::model::{DoubleIntegrator, Unicycle};
    use crate::nlp::NlpProblem;
    use crate::problem::FinalTime;
    use crate::scenarios::{SnellTarget, snell};
    use crate::transcribe::TranscribedNlp;
    use crate::transcribe::flat_nlp::checks::{
        bc3_moving, check_derivatives, check_hessian, wiggle,
    };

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
        check_derivatives(&mut nlp, &x, 1e-6, "snell");
        // robot: heading, obstacles, unicycle forms, free t_f
        let b = Bvmc {
            reference: ReferencePoint::Optimized(vec![130.0, -120.0]),
            ..Bvmc::default()
        };
        let mut nlp = b
            .transcribe(&robot(), 8, &Guess::Polyline(vec![vec![2.5, 7.5]]))
            .unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, 1e-6, "robot");
        // a fixed reference point: affine lemmas, whose derivatives the NLP
        // computes at the first point only; a second point checks them
        let b = Bvmc {
            reference: ReferencePoint::Fixed(vec![130.0, -120.0]),
            ..Bvmc::default()
        };
        let mut nlp = b
            .transcribe(&robot(), 8, &Guess::Polyline(vec![vec![2.5, 7.5]]))
            .unwrap();
        assert!(nlp.map.affine());
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, 1e-6, "robot, fixed reference");
        wiggle(&mut x, 0.3);
        check_derivatives(&mut nlp, &x, 1e-6, "robot, fixed reference, second point");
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
            check_derivatives(&mut nlp, &x, 1e-6, "2-D BC3 moving");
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
            .transcribe(&robot(), 7, &Guess::Polyline(vec![vec![2.5, 7.5]]))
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
                let t = nlp.frame.grid.tau[k];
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
        let nv = nlp.map.free_v.len();
        // bend the prey, keep v = 1
        for (m, xi) in x
            .iter_mut()
            .enumerate()
            .skip(nv)
            .take(nlp.map.free_cp.len())
        {
            *xi += 0.3 * ((m as f64) * 1.3).sin();
        }
        let tf = nlp.tf_of(&x);
        nlp.eval_nodes(&x).unwrap();
        let nc = nlp.map.nc;
        let phys = BSplineBasis::uniform(4, 7, 0.0, tf).unwrap();
        let times = Lgl::new(8).unwrap().times(0.0, tf).unwrap();
        for (k, &t) in times.iter().enumerate() {
            let q = &nlp.w.q[k * nlp.nq..(k + 1) * nlp.nq];
            for c in 0..2 {
                let ctrl = &nlp.w.prey[c * nc..(c + 1) * nc];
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
        assert!((nlp.w.prey[nc - 1] - goal[0]).abs() < 1e-14);
        assert!((nlp.w.prey[2 * nc - 1] - goal[1]).abs() < 1e-14);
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
                for xi in x.iter_mut().take(nlp.map.free_v.len()) {
                    *xi = 0.1 * nlp.map.pcp_scale;
                }
                nlp.constraints(&x, &mut ce, &mut ci).unwrap();
                let w = &nlp.frame.grid.weights;
                let share = (w.iter().sum::<f64>() - w[0] - w[8]) / w.iter().sum::<f64>();
                assert!((ce[1] - 0.1 * nlp.map.pcp_scale * share).abs() < 1e-12);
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

//! Polynomial Virtual Motion Camouflage (Ch. 3: Secs. 3.1–3.3, Algorithm 3.4, P4).
//!
//! The aggressor's position at the `N + 1` LGL nodes is
//!
//! ```text
//! r_a,k = r_ref + v_k (r_p,k − r_ref)                              (2.1)
//! ṙ_a,k = (D' v)_k d_k + v_k (D' r_p)_k                            (3.3)
//! r̈_a,k = (D'² v)_k d_k + 2 (D' v)_k (D' r_p)_k + v_k (D'² r_p)_k  (3.4)
//! ```
//!
//! with `d_k = r_p,k − r_ref`, `D' = 2/(t_f − t_0) D`, a polynomial prey `r_p`
//! sampled at the nodes (by default the initial guess's path, which for
//! [`Guess::StraightLine`] is the straight line from the start to the goal),
//! and the path control parameters (PCPs) `v_k`. States and controls come from the
//! model's flat map, so the dynamics hold by construction. The NLP (P4) has as
//! variables the free PCPs (`S_v`, Definition 1), `t_f` if free and the reference
//! point if optimized; Algorithms 3.1–3.3 ([`super::vmc_lemmas`]) compute the rest.
//!
//! Conditions the lemmas do not cover become explicit constraints at the end
//! nodes: a heading with free speed (`ẏ cos θ − ẋ sin θ = 0`, `ẋ cos θ + ẏ sin θ ≥ 0`),
//! the model's flat equalities (the boat) at every node. A target moving with
//! `t_f` moves the prey's end point: `r_p,N = p + w t_f`, so BC1 still holds.
//!
//! # Derivatives
//!
//! The NLP, its derivatives and its exact Lagrangian Hessian are the VMC
//! family's [`FlatNlp`](super::flat_nlp) with the prey's nodal values as its
//! parameters.
//!
//! # Over-determined subspaces
//!
//! With a fixed prey each node has one PCP, the end ones computed by the
//! lemmas, while a model with a flat equality at every node (the boat,
//! `|ṙ − c| = V`) asks one equation of each node: `N + 1` equations on `N − 1`
//! PCPs and `t_f`. Such a subspace holds a feasible path only where the
//! equations happen to agree (a uniform current and the straight line);
//! in Snell's river the SQP's QPs are inconsistent from the first
//! iteration, its penalty grows tenfold per iteration and it gives up. The
//! solution then says so: [`Status::LocallyInfeasible`](crate::nlp::Status)
//! with the counts in its message. [`Prey::FreePolynomial`] gives the prey
//! the missing freedom (as BVMC's control points do).
//!
//! # Nodes
//!
//! `nodes` is the number of LGL points `N + 1`.
//!
//! # Initial guesses
//!
//! The shared [`Guess`] becomes initial PCPs: [`Guess::StraightLine`] is `v = 1`,
//! the aggressor on the prey (the dissertation's guess: the straight line).
//! Every other guess is sampled at the node times; with the default
//! [`Prey::Guess`] the prey runs through those samples and `v = 1` again,
//! with any other prey each node's position `r_k` is projected onto the ray
//! from the reference point through the prey, `v_k = (r_k − r_ref)·d_k / |d_k|²`:
//! the closest path the VMC subspace holds. A [`Guess::Solution`] or [`Guess::Trajectory`] also gives the final-time
//! guess when `t_f` is free. The computed PCPs are then overwritten by the lemmas.
//!
//! # Example
//!
//! With one position component and a fixed `t_f` and reference point,
//! `(r, ṙ, r̈)` are affine in the free PCPs and the Lagrangian Hessian below is
//! exact. VMC's NLP then prefers the exact Hessian, so the default
//! [`HessianMode::Auto`](crate::nlp::HessianMode::Auto) uses it (elsewhere
//! BFGS):
//!
//! ```
//! use vmc_core::nlp::HessianMode;
//! use vmc_core::scenarios::breakwell;
//! use vmc_core::transcribe::{Guess, SolveOptions, Vmc, solve};
//!
//! let problem = breakwell(1.0 / 9.0)?;
//! let options = SolveOptions::default();
//! let sol = solve(&Vmc::default(), &problem, 25, &Guess::StraightLine, &options)?;
//! assert!(sol.is_success());
//! assert!((sol.cost - 4.0).abs() < 4e-3);
//! assert_eq!(sol.stats.hessian, HessianMode::Exact);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};

use super::flat_nlp::{Evaluated, FlatNlp, Parameterization};
use super::frame::{Frame, check_point, invalid, node_major};
use super::vmc_lemmas::{LemmaError, LemmaPlan};
use super::{Guess, TranscribeError, TranscribedNlp, Transcription, guess_at, guess_final_time};
use crate::collocation::{Barycentric, Lgl};
use crate::geometry::ConstraintForm;
use crate::mc::ComponentPolicy;
use crate::model::{Model, Scalar};
use crate::nlp::HessianMode;
use crate::problem::Problem;
use crate::solution::MethodData;

/// The virtual prey `r_p(τ)`, a polynomial in normalized time `τ = (t − t_0)/(t_f − t_0)`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "prey", rename_all = "snake_case")]
pub enum Prey {
    /// The straight line from the start to the goal, uniform in `τ` (the
    /// dissertation's choice), whatever the guess.
    StraightLine,
    /// User coefficients in ascending powers of `τ`, one list per position component.
    /// The polynomial is shifted by an affine function of `τ` so that it starts at
    /// the start and ends at the goal (Remark 3.1).
    Polynomial {
        /// `coefficients[c][p]` multiplies `τ^p` in component `c`.
        coefficients: Vec<Vec<f64>>,
    },
    /// Positions at the LGL points: `values[k]` is the prey at the `k`-th of
    /// `values.len()` points (node-major, like
    /// [`Solution::positions`](crate::solution::Solution::positions)), the
    /// polynomial through them evaluated at the NLP's nodes (exact when the counts
    /// agree). Shifted like [`Prey::Polynomial`] to run from the start to the goal;
    /// sequential VMC (Algorithm 4.1) moves the prey this way.
    Nodes {
        /// `values[k][c]`: component `c` at point `k`.
        values: Vec<Vec<f64>>,
    },
    /// The straight line plus `modes` smooth displacements across the rays
    /// from the reference point, `4τ(1 − τ) P_j(2τ − 1)` for `j < modes`
    /// (`P_j` Legendre, zero at the ends) times each of the `n_a − 1` unit
    /// normals of the node's ray, whose coefficients are NLP variables: a
    /// prey that the optimizer shapes, started at the straight line. Along a
    /// ray the node's PCP already moves the path, so the displacements add
    /// only what the PCPs cannot reach. Needs `n_a ≥ 2` and
    /// `modes ≤ nodes − 2`; see the module docs, "Over-determined subspaces".
    FreePolynomial {
        /// Displacements per component.
        modes: usize,
    },
    /// The initial guess's path: the guess sampled at the node times over its
    /// final time (the polynomial through those points), shifted like
    /// [`Prey::Nodes`] to run from the start to the goal, so that `v = 1`
    /// starts the aggressor on the guess ([`Guess::StraightLine`]: the
    /// straight line). A straight-line prey fixes the aggressor's progress
    /// along the line to the prey's uniform pace, and with a far reference
    /// point the PCPs move it across the line only: a detour around an
    /// obstacle on the line then has to be steep where the pace leaves
    /// little of the speed bound for it. A prey on a detour (the
    /// dissertation's Sec. 9.2 proposal for BVMC's control points) carries
    /// its own pace, and the PCPs shape the path around it. The default.
    #[default]
    Guess,
}

/// The reference point `r_ref`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
// Externally tagged (`"auto"`, `{"fixed": [x, y]}`): serde's internal tagging
// cannot carry a sequence payload.
#[serde(rename_all = "snake_case")]
pub enum ReferencePoint {
    /// Fixed, placed automatically: from the midpoint of start and goal, ten path
    /// lengths (at least 10) along `(1, −1, 1)/√n_a`.
    #[default]
    Auto,
    /// Fixed at the given point.
    Fixed(Vec<f64>),
    /// Optimized, starting from the given point (adds `n_a` NLP variables).
    Optimized(Vec<f64>),
}

/// Polynomial VMC (Algorithm 3.4): the transcription settings. The SQP's
/// settings are in [`super::SolveOptions`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Vmc {
    /// The prey. Default: [`Prey::Guess`], the initial guess's path.
    pub prey: Prey,
    /// The reference point. Default: [`ReferencePoint::Auto`].
    pub reference: ReferencePoint,
}

impl<M: Model + Clone> Transcription<M> for Vmc {
    type Nlp = VmcNlp<M>;

    fn name(&self) -> &'static str {
        "vmc"
    }

    /// Builds P4 for `problem` at `nodes` LGL points started from `guess` (see
    /// the module docs for how guesses map to PCPs).
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Unsupported`] naming the field when the problem lacks a
    /// start or goal position, has a heading condition without planar positions,
    /// or the prey or reference point have the wrong size or non-finite numbers;
    /// [`TranscribeError::TooFewNodes`]; [`TranscribeError::Lemma`] when no
    /// component satisfies Remark 3.3; [`TranscribeError::Guess`] for a guess
    /// that does not fit the problem.
    fn transcribe_with(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        form: ConstraintForm,
    ) -> Result<VmcNlp<M>, TranscribeError> {
        VmcNlp::new(self, problem, nodes, guess, form)
    }
}

/// Where the parameters of the VMC subspace sit among the NLP variables
/// (scaled: PCPs as displacements `(v − 1) s` in the length unit, `t_f` relative
/// to its guess, the reference point and prey displacements in the length unit).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct SubspaceLayout {
    pub pcps: std::ops::Range<usize>,
    pub tf: Option<usize>,
    pub reference: Option<std::ops::Range<usize>>,
    pub prey: std::ops::Range<usize>,
    /// The node of each PCP variable.
    pub pcp_nodes: Vec<usize>,
}

/// The parameters of a VMC subspace and its PCPs (`S_g`, `S_v` and `t_f`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SubspacePoint {
    /// All `N + 1` PCPs.
    pub pcps: Vec<f64>,
    pub tf: f64,
    pub reference: Vec<f64>,
    /// Prey per node, without a moving target's drift (the base of [`Prey::Nodes`]).
    pub prey: Vec<Vec<f64>>,
}

/// The VMC NLP (P4) of one problem at one number of nodes.
pub type VmcNlp<M> = FlatNlp<M, VmcMap>;

/// Polynomial VMC's parameterization of the subspace: the free PCPs (and
/// smooth prey displacements for sequential VMC's derivatives) as variables,
/// the prey at the nodes fixed by the settings, Algorithms 3.1–3.3 for the rest.
#[derive(Debug, Clone)]
pub struct VmcMap {
    /// The prey at the nodes without a moving target's drift (component-major).
    prey_base: Vec<f64>,
    plan: LemmaPlan,
    /// Nodes with a free PCP, in variable order.
    free: Vec<usize>,
    pcp_scale: f64,
    /// Smooth prey displacements as NLP variables ([`VmcNlp::with_free_prey`]):
    /// `prey_modes` per component, their values at the nodes in `mode_values`
    /// (`k m + j`), coefficients last among the variables (component-major).
    prey_modes: usize,
    mode_values: Vec<f64>,
    /// With a [`Prey::FreePolynomial`], the displacements move the prey
    /// across the rays from the reference point only: `n_a − 1` unit normals
    /// of the guessed ray at each node (`(k (n_a − 1) + l) n_a + c`), one set
    /// of coefficients per normal. Along its ray a prey displacement does what
    /// the node's PCP does; left free it makes the subspace's parameters
    /// nearly redundant where the rays are nearly parallel (a far reference
    /// point), and the SQP crawls along that valley. Empty: one set per
    /// component (sequential VMC's displacements).
    normals: Vec<f64>,
    na: usize,
    /// The grid's nodal maps ([`super::frame::Grid::nodal`]).
    nodal: [Vec<f64>; 3],
    /// The PCPs and prey values are affine in the variables: a fixed
    /// reference point, and no prescribed velocity or a fixed goal (with
    /// velocities the lemmas divide by the prey's end offsets, which move
    /// with an optimized reference point or a moving target).
    affine: bool,
}

impl VmcMap {
    /// `guessed` holds the guess's positions at the nodes for a
    /// [`Prey::Guess`] (`None`: the straight line).
    fn new(
        vmc: &Vmc,
        frame: &Frame,
        prey_modes: usize,
        across_rays: bool,
        guessed: Option<&[Vec<f64>]>,
    ) -> Result<Self, TranscribeError> {
        let (na, np) = (frame.na, frame.np());
        let tau = &frame.grid.tau;
        // The prey through the start and the (guessed) goal, Remark 3.1. A moving
        // target adds τ w t_f at evaluation time.
        let line = frame.line(&frame.goal);
        let mut prey_base: Vec<f64> = (0..na)
            .flat_map(|c| line.iter().map(move |p| p[c]))
            .collect();
        match &vmc.prey {
            Prey::StraightLine | Prey::FreePolynomial { .. } => {}
            Prey::Guess => {
                if let Some(values) = guessed {
                    prey_from_nodes(values, frame, &mut prey_base)?;
                }
            }
            Prey::Nodes { values } => prey_from_nodes(values, frame, &mut prey_base)?,
            Prey::Polynomial { coefficients } => {
                polynomial_prey(coefficients, frame, &mut prey_base)?;
            }
        }
        let (d0, dn) = frame.end_offsets();
        let [vel0, veln] = &frame.velocity;
        // Lemma 3.3 divides by the prey's offset in one component: the largest.
        let policy = ComponentPolicy::LargestSeparation;
        let plan = LemmaPlan::new(
            frame.grid.n,
            vel0.is_some(),
            veln.is_some(),
            &d0,
            &dn,
            policy,
        )?;
        let free: Vec<usize> = (0..np).filter(|&k| !plan.is_computed(k)).collect();
        let guessed = node_major(&with_drift(&prey_base, frame, frame.tf_guess), na);
        let pcp_scale = frame.mean_distance(|k| guessed[k].clone());
        let mut mode_values = vec![0.0; np * prey_modes];
        for (k, &t) in tau.iter().enumerate() {
            let x = 2.0 * t - 1.0;
            let bubble = 4.0 * t * (1.0 - t);
            // Legendre recurrence (j + 1) P_{j+1} = (2j + 1) x P_j − j P_{j−1}
            let (mut p0, mut p1) = (1.0, x);
            for j in 0..prey_modes {
                mode_values[k * prey_modes + j] = bubble * p0;
                let p2 = ((2 * j + 3) as f64 * x * p1 - (j + 1) as f64 * p0) / (j + 2) as f64;
                (p0, p1) = (p1, p2);
            }
        }
        let normals = if across_rays {
            ray_normals(frame, &guessed)
        } else {
            Vec::new()
        };
        let affine = !frame.optimized_reference
            && (plan.computed_pcps().is_empty() || frame.drift.is_none());
        Ok(Self {
            prey_base,
            plan,
            free,
            pcp_scale,
            prey_modes,
            mode_values,
            normals,
            na,
            nodal: frame.grid.nodal.clone(),
            affine,
        })
    }

    /// The sets of displacement coefficients: one per normal across the
    /// rays, else one per component.
    fn sets(&self) -> usize {
        self.na - usize::from(!self.normals.is_empty())
    }

    /// Adds the smooth prey displacements to the prey at the nodes: set `l`
    /// at node `k` is `s = Σ_j c_lj b_j(τ_k)`, across the ray along its
    /// `l`-th normal, or without normals in component `l`.
    fn displace<T: Scalar>(&self, frame: &Frame, z: &[T], prey: &mut [T]) {
        let (m, sets) = (self.prey_modes, self.sets());
        if m == 0 {
            return;
        }
        let (na, np, n) = (frame.na, frame.np(), frame.grid.n);
        let off = z.len() - sets * m;
        for l in 0..sets {
            let coef = &z[off + l * m..off + (l + 1) * m];
            for k in 1..n {
                let b = &self.mode_values[k * m..(k + 1) * m];
                if self.normals.is_empty() {
                    for (&bj, &cj) in b.iter().zip(coef) {
                        prey[l * np + k] += cj * bj;
                    }
                    continue;
                }
                let s = b
                    .iter()
                    .zip(coef)
                    .fold(T::from(0.0), |acc, (&bj, &cj)| acc + cj * bj);
                let normal = &self.normals[(k * sets + l) * na..(k * sets + l + 1) * na];
                for (c, &nc) in normal.iter().enumerate() {
                    prey[c * np + k] += s * nc;
                }
            }
        }
    }
}

impl Parameterization for VmcMap {
    const METHOD: &'static str = "vmc";

    fn free_pcps(&self) -> (&[usize], f64) {
        (&self.free, self.pcp_scale)
    }

    fn variables(&self) -> (usize, usize) {
        (0, self.sets() * self.prey_modes)
    }

    fn prey_len(&self) -> usize {
        self.prey_base.len() / self.na
    }

    /// The prey's parameters are its nodal values.
    fn prey_basis(&self) -> &[Vec<f64>; 3] {
        &self.nodal
    }

    /// Algorithm 3.4, Step 2: the full PCP and prey node vectors from `z`.
    fn prep<T: Scalar>(
        &self,
        frame: &Frame,
        z: &[T],
        dt: T,
        r_ref: &[T],
        v: &mut [T],
        prey: &mut [T],
    ) -> Result<(), LemmaError> {
        let na = frame.na;
        let tf = dt + frame.t0;
        for (p, &base) in prey.iter_mut().zip(&self.prey_base) {
            *p = T::from(base);
        }
        add_drift(frame, tf, prey);
        self.displace(frame, z, prey);
        let vel = frame.velocities::<T>();
        let s = dt.recip() * 2.0;
        self.plan.apply(
            &frame.grid.d,
            s,
            v,
            prey,
            r_ref,
            vel.each_ref().map(|v| v.as_ref().map(|v| &v[..na])),
        )
    }

    /// The prey is fixed by the settings; its free displacements start at 0.
    fn place(&self, _prey: &[f64], _leading: &mut [f64], trailing: &mut [f64]) {
        trailing.fill(0.0);
    }

    fn affine(&self) -> bool {
        self.affine
    }

    fn line_prey(&self, frame: &Frame, tf: f64) -> Vec<f64> {
        with_drift(&self.prey_base, frame, tf)
    }

    fn fit_prey(&self, frame: &Frame, _positions: &[Vec<f64>], tf: f64) -> Vec<f64> {
        with_drift(&self.prey_base, frame, tf)
    }

    /// The VMC data of Table 3.1 beyond the shared dimensions.
    fn method_data(&self, frame: &Frame, at: &Evaluated<'_>) -> MethodData {
        MethodData::Vmc {
            pcps: at.pcps.to_vec(),
            prey: node_major(at.prey_nodes, frame.na),
            reference: at.reference.to_vec(),
            free_pcps: self.free.len(),
            computed_pcps: 2 + self.plan.computed_pcps().len(),
            computed_prey_values: self.plan.computed_prey_values(),
            component: (!self.plan.computed_pcps().is_empty()).then(|| self.plan.component()),
        }
    }

    /// Where `q(z)` is affine (one position component, fixed `t_f` and
    /// reference point, no free prey), Newton steps finish in a few
    /// iterations (Breakwell: 1–2). Elsewhere damped BFGS solves the robot
    /// table faster (`cargo run --release --example tables`): each
    /// exact-Hessian iteration pays for the convexification and for QPs the
    /// active-set iterations rarely answer.
    fn preferred_hessian(&self, frame: &Frame, tf_fixed: bool) -> HessianMode {
        if frame.na == 1 && tf_fixed && !frame.optimized_reference && self.prey_modes == 0 {
            HessianMode::Exact
        } else {
            HessianMode::Bfgs
        }
    }
}

impl<M: Model + Clone> FlatNlp<M, VmcMap> {
    /// Builds the NLP; see [`Vmc`]'s [`Transcription::transcribe`].
    ///
    /// # Errors
    ///
    /// As [`Transcription::transcribe`].
    pub fn new(
        vmc: &Vmc,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        form: ConstraintForm,
    ) -> Result<Self, TranscribeError> {
        Self::with_free_prey(vmc, problem, nodes, guess, 0, form)
    }

    /// The NLP with `prey_modes` smooth displacements of the prey per
    /// component as extra variables after the others: every parameter of the
    /// subspace (`X_s` of Lemma 4.1) is then a variable, so its derivatives
    /// give P5's gradients. Displacement `j` is `4τ(1 − τ) P_j(2τ − 1)` (`P_j`
    /// Legendre, so at most one in size and zero at the ends, which Remark 3.1
    /// fixes), its coefficient in the problem's length unit.
    ///
    /// # Errors
    ///
    /// As [`VmcNlp::new`].
    pub(crate) fn with_free_prey(
        vmc: &Vmc,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        prey_modes: usize,
        form: ConstraintForm,
    ) -> Result<Self, TranscribeError> {
        let mut frame = Frame::new(problem, nodes, &vmc.reference, "polynomial VMC")?;
        frame.obstacle_form = form;
        // Sequential VMC's displacements (`prey_modes > 0`) move the prey in
        // every component; a free-polynomial prey's move it across the rays.
        let own = match vmc.prey {
            Prey::FreePolynomial { modes } if prey_modes == 0 => modes,
            _ => 0,
        };
        if own > 0 && frame.na < 2 {
            return Err(invalid(
                "prey.modes",
                "a free-polynomial prey needs at least two position components \
                 (with one, the PCPs already place every node)",
            ));
        }
        if own + 1 > frame.grid.n.max(1) {
            return Err(invalid(
                "prey.modes",
                format!(
                    "at most {} with {nodes} nodes (one per interior node)",
                    frame.grid.n.saturating_sub(1)
                ),
            ));
        }
        let guessed = match (&vmc.prey, guess) {
            (Prey::Guess, g) if !matches!(g, Guess::StraightLine) => {
                Some(positions_at_nodes(problem, &frame, g)?)
            }
            _ => None,
        };
        let map = VmcMap::new(
            vmc,
            &frame,
            prey_modes.max(own),
            own > 0,
            guessed.as_deref(),
        )?;
        Self::assemble(problem, frame, map, guess)
    }
}

impl<M: Model> FlatNlp<M, VmcMap> {
    /// The NLP variables for the PCPs `v` (all `N + 1`; the computed ones are
    /// ignored), the final time `tf` and the reference point's starting value.
    pub(crate) fn point(&self, v: &[f64], tf: f64) -> Vec<f64> {
        self.point_of(v, &self.map.prey_base, tf, &self.frame.ref_guess)
    }

    /// Where each kind of parameter sits among the NLP variables.
    pub(crate) fn layout(&self) -> SubspaceLayout {
        let trail = self.map.variables().1;
        SubspaceLayout {
            pcps: 0..self.map.free.len(),
            tf: self.final_time_variable().map(|(index, _)| index),
            reference: self.reference.as_ref().err().map(|&i| i..i + self.frame.na),
            prey: self.nz - trail..self.nz,
            pcp_nodes: self.map.free.clone(),
        }
    }

    /// The subspace parameters (PCPs, prey, reference point, `t_f`) at the NLP
    /// point `z`.
    ///
    /// # Errors
    ///
    /// [`LemmaError`] if the boundary-condition lemmas fail at `z`.
    pub(crate) fn decode(&self, z: &[f64]) -> Result<SubspacePoint, LemmaError> {
        let (np, na) = (self.frame.np(), self.frame.na);
        let mut v = vec![0.0; np];
        let mut prey = vec![0.0; na * np];
        let mut r_ref = vec![0.0; na];
        let dt = self.prep(z, &mut v, &mut prey, &mut r_ref)?;
        let tf = dt + self.frame.t0;
        add_drift(&self.frame, -tf, &mut prey);
        Ok(SubspacePoint {
            pcps: v,
            tf,
            reference: r_ref,
            prey: node_major(&prey, na),
        })
    }
}

/// The positions of `guess` at the node times over its own final time.
fn positions_at_nodes<M: Model>(
    problem: &Problem<M>,
    frame: &Frame,
    guess: &Guess,
) -> Result<Vec<Vec<f64>>, TranscribeError> {
    let margin = 1e-6 * (problem.final_time().guess() - frame.t0).abs();
    let tf = guess_final_time(problem, guess, margin);
    let times: Vec<f64> = frame
        .grid
        .tau
        .iter()
        .map(|t| frame.t0 + (tf - frame.t0) * t)
        .collect();
    let (states, _) = guess_at(problem, guess, &times)?;
    Ok(states.iter().map(|x| x[..frame.na].to_vec()).collect())
}

/// The prey at the nodes (component-major) with a moving target's drift
/// `τ w t_f` at final time `tf` added to `prey`, the prey without it.
fn with_drift(prey: &[f64], frame: &Frame, tf: f64) -> Vec<f64> {
    let mut prey = prey.to_vec();
    add_drift(frame, tf, &mut prey);
    prey
}

/// Adds a moving target's drift `τ w t_f` at final time `tf` to the prey at
/// the nodes (component-major): the prey's end follows the target (BC1).
fn add_drift<T: Scalar>(frame: &Frame, tf: T, prey: &mut [T]) {
    let np = frame.np();
    if let Some(w) = &frame.drift {
        for (i, p) in prey.iter_mut().enumerate() {
            *p += tf * (frame.grid.tau[i % np] * w[i / np]);
        }
    }
}

/// `n_a − 1` orthonormal normals of the ray from the reference point's guess
/// through `prey[k]` at every node (`(k (n_a − 1) + l) n_a + c`): Gram–Schmidt
/// on the unit vectors, the ray's least aligned first.
fn ray_normals(frame: &Frame, prey: &[Vec<f64>]) -> Vec<f64> {
    let na = frame.na;
    let mut out = Vec::with_capacity(frame.np() * na.saturating_sub(1) * na);
    for p in prey {
        let mut d: Vec<f64> = p.iter().zip(&frame.ref_guess).map(|(p, r)| p - r).collect();
        let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        if len > 0.0 {
            d.iter_mut().for_each(|x| *x /= len);
        } else {
            d = (0..na).map(|c| if c == 0 { 1.0 } else { 0.0 }).collect();
        }
        let mut order: Vec<usize> = (0..na).collect();
        order.sort_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs()));
        let mut basis = vec![d];
        for &i in &order {
            if basis.len() == na {
                break;
            }
            let mut e: Vec<f64> = (0..na).map(|c| if c == i { 1.0 } else { 0.0 }).collect();
            for b in &basis {
                let dot: f64 = e.iter().zip(b).map(|(x, y)| x * y).sum();
                e.iter_mut().zip(b).for_each(|(x, y)| *x -= dot * y);
            }
            let norm = e.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm > 1e-8 {
                e.iter_mut().for_each(|x| *x /= norm);
                basis.push(e);
            }
        }
        for b in &basis[1..] {
            out.extend_from_slice(b);
        }
    }
    out
}

/// The prey of [`Prey::Polynomial`] at the normalized node times
/// (component-major `out[c np + k]`), shifted to run from the start to the goal.
fn polynomial_prey(
    coefficients: &[Vec<f64>],
    frame: &Frame,
    out: &mut [f64],
) -> Result<(), TranscribeError> {
    let (na, tau, start, goal) = (frame.na, &frame.grid.tau, &frame.start, &frame.goal);
    if coefficients.len() != na {
        return Err(invalid(
            "prey.coefficients",
            format!("needs {na} components (got {})", coefficients.len()),
        ));
    }
    let np = tau.len();
    for (c, q) in coefficients.iter().enumerate() {
        if q.is_empty() {
            return Err(invalid(format!("prey.coefficients[{c}]"), "is empty"));
        }
        if let Some(p) = q.iter().position(|x| !x.is_finite()) {
            return Err(invalid(
                format!("prey.coefficients[{c}][{p}]"),
                "must be finite",
            ));
        }
        let eval = |t: f64| q.iter().rev().fold(0.0, |acc, &a| acc * t + a);
        let (a0, a1) = (eval(0.0), eval(1.0));
        for (k, &t) in tau.iter().enumerate() {
            out[c * np + k] = eval(t) + (start[c] - a0) * (1.0 - t) + (goal[c] - a1) * t;
        }
    }
    Ok(())
}

/// The prey of [`Prey::Nodes`] at the normalized node times (component-major
/// `out[c np + k]`), shifted to run from the start to the goal.
fn prey_from_nodes(
    values: &[Vec<f64>],
    frame: &Frame,
    out: &mut [f64],
) -> Result<(), TranscribeError> {
    let (na, tau, start, goal) = (frame.na, &frame.grid.tau, &frame.start, &frame.goal);
    let m = values.len();
    if m < 2 {
        return Err(invalid(
            "prey.values",
            format!("needs at least 2 points (got {m})"),
        ));
    }
    for (k, row) in values.iter().enumerate() {
        check_point(&format!("prey.values[{k}]"), row, na)?;
    }
    let np = tau.len();
    let own: Vec<f64> = Lgl::new(m - 1)?
        .nodes()
        .iter()
        .map(|x| 0.5 * (x + 1.0))
        .collect();
    let same = m == np && own.iter().zip(tau).all(|(a, b)| (a - b).abs() <= 1e-14);
    let b = Barycentric::new(&own)?;
    let mut column = vec![0.0; m];
    for c in 0..na {
        for (v, row) in column.iter_mut().zip(values) {
            *v = row[c];
        }
        let (a0, a1) = (column[0], column[m - 1]);
        for (k, &t) in tau.iter().enumerate() {
            let p = if same { column[k] } else { b.eval(&column, t)? };
            out[c * np + k] = p + (start[c] - a0) * (1.0 - t) + (goal[c] - a1) * t;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Obstacle, Obstacles};
    use crate::model::{Bound, DoubleIntegrator, Unicycle};
    use crate::nlp::NlpProblem;
    use crate::problem::Cost;
    use crate::problem::FinalTime;
    use crate::transcribe::TranscribedNlp;
    use crate::transcribe::flat_nlp::checks::{
        bc3_moving, check_derivatives, check_hessian, wiggle,
    };

    #[test]
    fn derivatives_match_finite_differences() {
        // Breakwell-like, 1-D, BC3
        let p = Problem::builder(DoubleIntegrator::new(1).unwrap())
            .final_time(FinalTime::free(1.5))
            .cost(Cost::control_effort(vec![1.0]))
            .initial_position(vec![0.0])
            .initial_velocity(vec![1.0])
            .final_position(vec![0.1])
            .final_velocity(vec![-1.0])
            .state_bound(
                0,
                Bound {
                    lower: f64::NEG_INFINITY,
                    upper: 0.2,
                },
            )
            .build()
            .unwrap();
        let mut nlp = Vmc::default()
            .transcribe(&p, 9, &Guess::StraightLine)
            .unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, 1e-5, "1-D");
        // robot: heading, obstacles, free t_f, optimized reference point
        let obstacles =
            Obstacles::new(vec![Obstacle::circle([5.0, 5.0], 2.0, 0.0).unwrap()], 0.0).unwrap();
        let p = Problem::builder(Unicycle::default())
            .final_time(FinalTime::free(120.0))
            .initial_position(vec![1.0, 1.0])
            .initial_heading(0.7)
            .final_position(vec![9.0, 9.0])
            .control_bounds(Unicycle::control_bounds(0.1, 2.0).unwrap().to_vec())
            .obstacles(obstacles)
            .build()
            .unwrap();
        let vmc = Vmc {
            reference: ReferencePoint::Optimized(vec![130.0, -120.0]),
            ..Vmc::default()
        };
        let mut nlp = vmc
            .transcribe(&p, 8, &Guess::Polyline(vec![vec![2.5, 7.5]]))
            .unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, 1e-5, "robot");
        // 2-D double integrator, BC3 with a moving target and optimized reference
        let p = bc3_moving();
        let vmc = Vmc {
            reference: ReferencePoint::Optimized(vec![5.0, -4.0]),
            ..Vmc::default()
        };
        let mut nlp = vmc.transcribe(&p, 7, &Guess::StraightLine).unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, 1e-5, "2-D BC3 moving");
        // the same with the prey's free node values as variables (sequential VMC)
        let mut nlp = VmcNlp::with_free_prey(
            &vmc,
            &p,
            7,
            &Guess::StraightLine,
            3,
            ConstraintForm::default(),
        )
        .unwrap();
        assert_eq!(nlp.layout().prey.len(), 2 * 3);
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, 1e-5, "2-D BC3 moving, free prey");
    }

    /// The exact Lagrangian Hessian against differences of the gradient, where
    /// the lemmas are affine (fixed reference point, with a free final time
    /// and prescribed velocities; the Jacobians computed once are checked at
    /// a second point) and where they are not (an optimized reference point,
    /// a moving target, free prey displacements).
    #[test]
    fn exact_hessian_matches_finite_differences() {
        let bc3 = |tf: FinalTime| {
            Problem::builder(DoubleIntegrator::new(2).unwrap())
                .final_time(tf)
                .cost(Cost::control_effort(vec![1.0, 2.0]))
                .initial_position(vec![0.0, 0.0])
                .initial_velocity(vec![1.0, 0.5])
                .final_position(vec![2.0, 1.0])
                .final_velocity(vec![0.0, -1.0])
                .build()
                .unwrap()
        };
        let fixed = Vmc {
            reference: ReferencePoint::Fixed(vec![5.0, -4.0]),
            ..Vmc::default()
        };
        for (tf, label) in [
            (FinalTime::Fixed(3.0), "fixed t_f"),
            (FinalTime::free(3.0), "free t_f"),
        ] {
            let mut nlp = fixed.transcribe(&bc3(tf), 8, &Guess::StraightLine).unwrap();
            assert!(nlp.map.affine(), "{label}");
            let mut x = nlp.initial_point().to_vec();
            wiggle(&mut x, 0.05);
            check_hessian(&mut nlp, &x, 3, label);
            wiggle(&mut x, 0.3);
            check_derivatives(&mut nlp, &x, 1e-5, label);
            check_hessian(&mut nlp, &x, 4, label);
        }
        let moving = bc3_moving();
        let optimized = Vmc {
            reference: ReferencePoint::Optimized(vec![5.0, -4.0]),
            ..Vmc::default()
        };
        for (vmc, label) in [
            (&fixed, "moving target"),
            (&optimized, "optimized reference"),
        ] {
            let mut nlp = vmc.transcribe(&moving, 7, &Guess::StraightLine).unwrap();
            assert!(!nlp.map.affine(), "{label}");
            let mut x = nlp.initial_point().to_vec();
            wiggle(&mut x, 0.05);
            check_hessian(&mut nlp, &x, 5, label);
        }
        let mut nlp = VmcNlp::with_free_prey(
            &fixed,
            &bc3(FinalTime::free(3.0)),
            7,
            &Guess::StraightLine,
            2,
            ConstraintForm::default(),
        )
        .unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_hessian(&mut nlp, &x, 6, "free prey");
    }

    /// A free-polynomial prey's displacements across the rays: exact
    /// derivatives and Hessian, one set of coefficients per normal, the
    /// prey moved across its ray only; the settings it cannot use are named.
    #[test]
    fn free_polynomial_prey_moves_across_the_rays() {
        let p = bc3_moving();
        let vmc = Vmc {
            prey: Prey::FreePolynomial { modes: 2 },
            reference: ReferencePoint::Fixed(vec![5.0, -4.0]),
        };
        let mut nlp = vmc.transcribe(&p, 7, &Guess::StraightLine).unwrap();
        let layout = nlp.layout();
        assert_eq!(layout.prey.len(), 2);
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, 1e-5, "free polynomial");
        check_hessian(&mut nlp, &x, 7, "free polynomial");
        // without prescribed velocities the lemmas compute no prey value
        let plain = Problem::builder(DoubleIntegrator::new(2).unwrap())
            .final_time(FinalTime::free(3.0))
            .cost(Cost::control_effort(vec![1.0, 2.0]))
            .initial_position(vec![0.0, 0.0])
            .final_position(vec![2.0, 1.0])
            .build()
            .unwrap();
        let nlp = vmc.transcribe(&plain, 7, &Guess::StraightLine).unwrap();
        let layout = nlp.layout();
        let mut x = nlp.initial_point().to_vec();
        let s = nlp.decode(&x).unwrap();
        x[layout.prey.start + 1] += 0.25;
        let moved = nlp.decode(&x).unwrap();
        for (k, (a, b)) in s.prey.iter().zip(&moved.prey).enumerate() {
            let step = [b[0] - a[0], b[1] - a[1]];
            let ray = [a[0] - 5.0, a[1] + 4.0];
            let along = (step[0] * ray[0] + step[1] * ray[1]) / ray[0].hypot(ray[1]);
            assert!(along.abs() < 1e-12, "node {k}: {along}");
            let t = nlp.frame.grid.tau[k];
            let expect = 0.25 * 4.0 * t * (1.0 - t) * (2.0 * t - 1.0);
            assert!(
                (step[0].hypot(step[1]) - expect.abs()).abs() < 1e-12,
                "node {k}"
            );
        }
        let too_many = Vmc {
            prey: Prey::FreePolynomial { modes: 6 },
            ..Vmc::default()
        };
        match too_many.transcribe(&p, 7, &Guess::StraightLine) {
            Err(TranscribeError::Unsupported { field, .. }) => assert_eq!(field, "prey.modes"),
            other => panic!("{:?}", other.err()),
        }
        let line = Problem::builder(DoubleIntegrator::new(1).unwrap())
            .final_time(FinalTime::Fixed(1.0))
            .cost(Cost::control_effort(vec![1.0]))
            .initial_position(vec![0.0])
            .final_position(vec![1.0])
            .build()
            .unwrap();
        let one = Vmc {
            prey: Prey::FreePolynomial { modes: 1 },
            ..Vmc::default()
        };
        match one.transcribe(&line, 7, &Guess::StraightLine) {
            Err(TranscribeError::Unsupported { field, .. }) => assert_eq!(field, "prey.modes"),
            other => panic!("{:?}", other.err()),
        }
    }

    fn robot_problem() -> Problem<Unicycle> {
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

    /// A nodal prey through the straight line's own node values is the
    /// straight-line prey; at another node count it is interpolated (exact for
    /// this degree-one prey), and shifted onto the start and the goal.
    #[test]
    fn nodal_prey_reproduces_the_straight_line() {
        let p = robot_problem();
        let reference = ReferencePoint::Fixed(vec![130.0, -120.0]);
        let plain = Vmc {
            reference: reference.clone(),
            ..Vmc::default()
        };
        let mut a = plain.transcribe(&p, 9, &Guess::StraightLine).unwrap();
        let x = a.initial_point().to_vec();
        let (fa, pa) = (a.objective(&x).unwrap(), a.decode(&x).unwrap());
        for (count, offset) in [(9, 0.0), (5, 0.0), (12, 0.3)] {
            // points of another line, moved off the start and goal by `offset`
            let lgl = Lgl::new(count - 1).unwrap();
            let values = lgl
                .nodes()
                .iter()
                .map(|t| {
                    let s = 0.5 * (t + 1.0);
                    vec![1.0 + 8.0 * s + offset, 1.0 + 8.0 * s - offset]
                })
                .collect();
            let nodal = Vmc {
                prey: Prey::Nodes { values },
                reference: reference.clone(),
            };
            let mut b = nodal.transcribe(&p, 9, &Guess::StraightLine).unwrap();
            assert!((b.objective(&x).unwrap() - fa).abs() < 1e-9);
            let pb = b.decode(&x).unwrap();
            for (u, v) in pa.prey.iter().flatten().zip(pb.prey.iter().flatten()) {
                assert!((u - v).abs() < 1e-12, "{count}: {u} vs {v}");
            }
        }
        let bad = Vmc {
            prey: Prey::Nodes {
                values: vec![vec![1.0, 1.0], vec![9.0]],
            },
            ..Vmc::default()
        };
        match bad.transcribe(&p, 9, &Guess::StraightLine) {
            Err(TranscribeError::Unsupported { field, .. }) => assert_eq!(field, "prey.values[1]"),
            other => panic!("{:?}", other.err()),
        }
    }

    /// The default prey runs through the guess at the node times (here a
    /// polyline at constant speed, its points computed independently), so
    /// every starting PCP is 1; from the straight-line guess it is the
    /// straight-line prey, and a guess that does not fit is named.
    #[test]
    fn the_default_prey_follows_the_guess() {
        let p = robot_problem();
        let reference = ReferencePoint::Fixed(vec![130.0, -120.0]);
        let on_guess = Vmc {
            reference: reference.clone(),
            ..Vmc::default()
        };
        assert_eq!(on_guess.prey, Prey::Guess);
        let corner = [2.5, 7.5];
        let guess = Guess::Polyline(vec![corner.to_vec()]);
        let nlp = on_guess.transcribe(&p, 9, &guess).unwrap();
        let s = nlp.decode(nlp.initial_point()).unwrap();
        let legs = [
            (corner[0] - 1.0).hypot(corner[1] - 1.0),
            (9.0 - corner[0]).hypot(9.0 - corner[1]),
        ];
        let tau = &nlp.frame.grid.tau;
        for (k, (&t, prey)) in tau.iter().zip(&s.prey).enumerate() {
            let along = t * (legs[0] + legs[1]);
            let (from, to, f) = if along <= legs[0] {
                ([1.0, 1.0], corner, along / legs[0])
            } else {
                (corner, [9.0, 9.0], (along - legs[0]) / legs[1])
            };
            for c in 0..2 {
                let expect = from[c] + f * (to[c] - from[c]);
                assert!((prey[c] - expect).abs() < 1e-9, "node {k}: {prey:?}");
            }
            assert!((s.pcps[k] - 1.0).abs() < 1e-12, "node {k}: {}", s.pcps[k]);
        }
        let line = Vmc {
            prey: Prey::StraightLine,
            reference,
        };
        let a = on_guess.transcribe(&p, 9, &Guess::StraightLine).unwrap();
        let b = line.transcribe(&p, 9, &Guess::StraightLine).unwrap();
        let c = line.transcribe(&p, 9, &guess).unwrap();
        let (a, b, c) = (
            a.decode(a.initial_point()).unwrap(),
            b.decode(b.initial_point()).unwrap(),
            c.decode(c.initial_point()).unwrap(),
        );
        assert_eq!(a.prey, b.prey);
        assert_eq!(b.prey, c.prey);
        assert!(c.pcps[1..8].iter().all(|v| (v - 1.0).abs() > 1e-3));
        match on_guess.transcribe(&p, 9, &Guess::Polyline(vec![vec![2.5]])) {
            Err(TranscribeError::Guess { field, .. }) => assert_eq!(field, "waypoints[0]"),
            other => panic!("{:?}", other.err()),
        }
    }

    /// `decode` inverts `point`: the PCPs, `t_f`, the reference point and the
    /// prey come back, and a prey coefficient moves the prey by its
    /// displacement `4τ(1 − τ) P_j(2τ − 1)` in its component only.
    #[test]
    fn decode_inverts_point() {
        let p = robot_problem();
        let vmc = Vmc {
            reference: ReferencePoint::Optimized(vec![130.0, -120.0]),
            ..Vmc::default()
        };
        let nlp = VmcNlp::with_free_prey(
            &vmc,
            &p,
            8,
            &Guess::StraightLine,
            3,
            ConstraintForm::default(),
        )
        .unwrap();
        let v: Vec<f64> = (0..8).map(|k| 1.0 + 0.01 * (k as f64).sin()).collect();
        let mut z = nlp.point(&v, 118.0);
        let layout = nlp.layout();
        assert_eq!((layout.pcps.len(), layout.prey.len()), (6, 6));
        let s = nlp.decode(&z).unwrap();
        assert!((s.tf - 118.0).abs() < 1e-12);
        assert_eq!(s.reference, vec![130.0, -120.0]);
        for (a, b) in s.pcps[1..7].iter().zip(&v[1..7]) {
            assert!((a - b).abs() < 1e-14);
        }
        // component 1, mode 2
        z[layout.prey.start + 3 + 2] += 0.25;
        let moved = nlp.decode(&z).unwrap();
        let tau: Vec<f64> = Lgl::new(7)
            .unwrap()
            .nodes()
            .iter()
            .map(|x| 0.5 * (x + 1.0))
            .collect();
        for (k, (a, b)) in s.prey.iter().zip(&moved.prey).enumerate() {
            let (t, x) = (tau[k], 2.0 * tau[k] - 1.0);
            let expect = 0.25 * 4.0 * t * (1.0 - t) * 0.5 * (3.0 * x * x - 1.0);
            assert!((b[0] - a[0]).abs() < 1e-14, "node {k}");
            assert!(
                (b[1] - a[1] - expect).abs() < 1e-14,
                "node {k}: {}",
                b[1] - a[1]
            );
        }
    }
}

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
//! sampled at the nodes (the straight line from the start to the goal by default),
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
//! Every node value depends on the NLP variables `z` through a few global linear
//! maps (rows of `D`, `D²`, the lemma maps) and then through local functions of
//! `(r_a,k, ṙ_a,k, r̈_a,k, t_f)` (the flat map, cost integrand, bounds, obstacles).
//! The Jacobian is assembled by the chain rule: the lemma outputs are differentiated
//! with one [`Dual64`] per variable (they are `O(N)` sums), the linear maps are
//! applied to their Jacobians, and the local functions are differentiated in one
//! pass of a vector dual number over the `3 n_a + 1` local inputs
//! (`flat::LocalJacobian`). All scratch is allocated when the NLP is built or
//! on the first evaluation; later callbacks do not allocate.
//!
//! # Nodes
//!
//! `nodes` is the number of LGL points `N + 1`.
//!
//! # Initial guesses
//!
//! The shared [`Guess`] becomes initial PCPs: [`Guess::StraightLine`] is `v = 1`,
//! the aggressor on the prey (the dissertation's guess; with the default prey it
//! is the straight line). Every other guess is sampled at the node times and each
//! node's position `r_k` is projected onto the ray from the reference point through
//! the prey, `v_k = (r_k − r_ref)·d_k / |d_k|²`: the closest path the VMC subspace
//! holds. A [`Guess::Solution`] or [`Guess::Trajectory`] also gives the final-time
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

use nalgebra::DMatrix;
use num_dual::Dual64;
use serde::{Deserialize, Serialize};

use super::flat::{self, FlatParts, NodeContext, Tf};
use super::vmc_lemmas::{LemmaError, LemmaPlan};
use super::{Dimensions, Guess, TranscribeError, TranscribedNlp, Transcription, guess_at};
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

/// [`ReferencePoint::Auto`]: from the midpoint of `start` and `goal`, ten path
/// lengths (at least 10) along `(1, −1, 1)/√n_a`.
pub(super) fn auto_reference(start: &[f64], goal: &[f64]) -> Vec<f64> {
    let na = start.len();
    let len = start
        .iter()
        .zip(goal)
        .map(|(a, b)| (b - a) * (b - a))
        .sum::<f64>()
        .sqrt();
    let dist = 10.0 * len.max(1.0);
    (0..na)
        .map(|c| {
            let sign = if c % 2 == 0 { 1.0 } else { -1.0 };
            0.5 * (start[c] + goal[c]) + sign * dist / (na as f64).sqrt()
        })
        .collect()
}

/// The virtual prey `r_p(τ)`, a polynomial in normalized time `τ = (t − t_0)/(t_f − t_0)`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "prey", rename_all = "snake_case")]
pub enum Prey {
    /// The straight line from the start to the goal, uniform in `τ` (the dissertation's choice).
    #[default]
    StraightLine,
    /// User coefficients in ascending powers of `τ`, one list per position component.
    /// The polynomial is shifted by an affine function of `τ` so that it starts at
    /// the start and ends at the goal (Remark 3.1).
    Polynomial {
        /// `coefficients[c][p]` multiplies `τ^p` in component `c`.
        coefficients: Vec<Vec<f64>>,
    },
    /// Positions at the LGL points: `values[k]` is the prey at the `k`-th of
    /// `values.len()` points (node-major, like [`Solution::positions`]), the
    /// polynomial through them evaluated at the NLP's nodes (exact when the counts
    /// agree). Shifted like [`Prey::Polynomial`] to run from the start to the goal;
    /// sequential VMC (Algorithm 4.1) moves the prey this way.
    Nodes {
        /// `values[k][c]`: component `c` at point `k`.
        values: Vec<Vec<f64>>,
    },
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
    /// The prey. Default: the straight line.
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
    fn transcribe(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
    ) -> Result<VmcNlp<M>, TranscribeError> {
        VmcNlp::new(self, problem, nodes, guess)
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
pub struct VmcNlp<M: Model> {
    problem: Problem<M>,
    n: usize,
    na: usize,
    nq: usize,
    nz: usize,
    d: DMatrix<f64>,
    d2: DMatrix<f64>,
    tau: Vec<f64>,
    weights: Vec<f64>,
    prey_base: Vec<f64>,
    drift: Option<Vec<f64>>,
    plan: LemmaPlan,
    free: Vec<usize>,
    pcp_scale: f64,
    tf: Tf,
    reference: Result<Vec<f64>, usize>,
    ref_guess: Vec<f64>,
    vel0: Option<Vec<f64>>,
    veln: Option<Vec<f64>>,
    heading0: Option<f64>,
    headingn: Option<f64>,
    final_fixed: bool,
    eq_off: Vec<usize>,
    ineq_off: Vec<usize>,
    m_eq: usize,
    m_ineq: usize,
    /// Structural nonzeros of the Jacobians (row-major dense indices).
    pat_eq: Vec<usize>,
    pat_ineq: Vec<usize>,
    x0: Vec<f64>,
    /// Smooth prey displacements as NLP variables (only for the derivatives of
    /// sequential VMC, [`VmcNlp::with_free_prey`]): `prey_modes` per component,
    /// their values at the nodes in `prey_basis` (`k m + j`), coefficients from
    /// `prey_off` on (component-major).
    prey_modes: usize,
    prey_basis: Vec<f64>,
    prey_off: usize,
    w: Work,
}

/// Preallocated scratch of the callbacks.
struct Work {
    local_hess: flat::LocalHessian,
    gloc: Vec<f64>,
    hess: Vec<f64>,
    v: Vec<f64>,
    prey: Vec<f64>,
    vd: Vec<Dual64>,
    preyd: Vec<Dual64>,
    zd: Vec<Dual64>,
    refd: Vec<Dual64>,
    vel0d: Vec<Dual64>,
    velnd: Vec<Dual64>,
    dv: Vec<f64>,
    d2v: Vec<f64>,
    dp: Vec<f64>,
    d2p: Vec<f64>,
    /// `∂v/∂z` (row-major `(N+1) × nz`), `∂prey/∂z`, and their images under `D`, `D²`.
    vz: Vec<f64>,
    pz: Vec<f64>,
    dvz: Vec<f64>,
    d2vz: Vec<f64>,
    dpz: Vec<f64>,
    d2pz: Vec<f64>,
    sz: Vec<f64>,
    refz: Vec<f64>,
    q: Vec<f64>,
    qz: Vec<f64>,
    local_jac: flat::LocalJacobian,
    eq_f: Vec<f64>,
    ineq_f: Vec<f64>,
    // caches
    val_x: Vec<f64>,
    val_ok: bool,
    cost: f64,
    c_eq: Vec<f64>,
    c_ineq: Vec<f64>,
    der_x: Vec<f64>,
    der_ok: bool,
    grad: Vec<f64>,
    jac_eq: Vec<f64>,
    jac_ineq: Vec<f64>,
}

impl<M: Model + Clone> VmcNlp<M> {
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
    ) -> Result<Self, TranscribeError> {
        Self::build(vmc, problem, nodes, guess, 0)
    }

    /// The NLP with `modes` smooth displacements of the prey per component as
    /// extra variables after the others: every parameter of the subspace
    /// (`X_s` of Lemma 4.1) is then a variable, so its derivatives give P5's
    /// gradients. Displacement `j` is `4τ(1 − τ) P_j(2τ − 1)` (`P_j` Legendre,
    /// so at most one in size and zero at the ends, which Remark 3.1 fixes),
    /// its coefficient in the problem's length unit.
    ///
    /// # Errors
    ///
    /// As [`VmcNlp::new`].
    pub(crate) fn with_free_prey(
        vmc: &Vmc,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        modes: usize,
    ) -> Result<Self, TranscribeError> {
        Self::build(vmc, problem, nodes, guess, modes)
    }

    fn build(
        vmc: &Vmc,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        prey_modes: usize,
    ) -> Result<Self, TranscribeError> {
        let dims = problem.dims();
        let na = dims.n_a;
        let start =
            problem.initial().position.clone().ok_or_else(|| {
                invalid("initial.position", "polynomial VMC needs a start position")
            })?;
        let goal = problem
            .terminal()
            .position
            .clone()
            .ok_or_else(|| invalid("final.position", "polynomial VMC needs a goal position"))?;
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
        let d = lgl.differentiation_matrix().clone();
        let d2 = &d * &d;
        let tau: Vec<f64> = lgl.nodes().iter().map(|x| 0.5 * (x + 1.0)).collect();
        let weights = lgl.weights().to_vec();
        let t0 = problem.t0();
        let tf_guess = problem.final_time().guess();
        // The prey through the start and the (guessed) goal, Remark 3.1. A moving
        // target adds τ w t_f at evaluation time.
        let mut prey_base = vec![0.0; na * np];
        for c in 0..na {
            for k in 0..np {
                let t = tau[k];
                prey_base[c * np + k] = start[c] + t * (goal[c] - start[c]);
            }
        }
        if let Prey::Nodes { values } = &vmc.prey {
            prey_from_nodes(values, na, &tau, &start, &goal, &mut prey_base)?;
        }
        if let Prey::Polynomial { coefficients } = &vmc.prey {
            if coefficients.len() != na {
                return Err(invalid(
                    "prey.coefficients",
                    format!("needs {na} components (got {})", coefficients.len()),
                ));
            }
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
                for k in 0..np {
                    let t = tau[k];
                    prey_base[c * np + k] =
                        eval(t) + (start[c] - a0) * (1.0 - t) + (goal[c] - a1) * t;
                }
            }
        }
        let goal_guess: Vec<f64> = match &drift {
            Some(w) => goal.iter().zip(w).map(|(p, w)| p + w * tf_guess).collect(),
            None => goal.clone(),
        };
        let check_point = |field: &str, r: &[f64]| -> Result<(), TranscribeError> {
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
        };
        let ref_guess: Vec<f64> = match &vmc.reference {
            ReferencePoint::Auto => auto_reference(&start, &goal_guess),
            ReferencePoint::Fixed(r) => {
                check_point("reference", r)?;
                r.clone()
            }
            ReferencePoint::Optimized(r) => {
                check_point("reference", r)?;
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
        let plan = LemmaPlan::new(n, vel0.is_some(), veln.is_some(), &d0, &dn)?;
        let free: Vec<usize> = (0..np).filter(|&k| !plan.is_computed(k)).collect();
        let pcp_scale = (0..np)
            .map(|k| {
                (0..na)
                    .map(|c| {
                        (prey_base[c * np + k]
                            + tau[k] * drift.as_ref().map_or(0.0, |w| w[c] * tf_guess)
                            - ref_guess[c])
                            .powi(2)
                    })
                    .sum::<f64>()
                    .sqrt()
            })
            .sum::<f64>()
            / np as f64;
        let pcp_scale = if pcp_scale > 0.0 { pcp_scale } else { 1.0 };
        let mut nz = free.len();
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
        let reference = match &vmc.reference {
            ReferencePoint::Optimized(_) => {
                nz += na;
                Err(nz - na)
            }
            _ => Ok(ref_guess.clone()),
        };

        let prey_off = nz;
        let mut prey_basis = vec![0.0; np * prey_modes];
        for (k, &t) in tau.iter().enumerate() {
            let x = 2.0 * t - 1.0;
            let bubble = 4.0 * t * (1.0 - t);
            // Legendre recurrence (j + 1) P_{j+1} = (2j + 1) x P_j − j P_{j−1}
            let (mut p0, mut p1) = (1.0, x);
            for j in 0..prey_modes {
                prey_basis[k * prey_modes + j] = bubble * p0;
                let p2 = ((2 * j + 3) as f64 * x * p1 - (j + 1) as f64 * p0) / (j + 2) as f64;
                (p0, p1) = (p1, p2);
            }
        }
        nz += na * prey_modes;
        let nq = 3 * na + 1;
        let mut nlp = Self {
            problem: problem.clone(),
            n,
            na,
            nq,
            nz,
            d,
            d2,
            tau,
            weights,
            prey_base,
            final_fixed: drift.is_none(),
            drift,
            plan,
            free,
            pcp_scale,
            tf,
            reference,
            ref_guess,
            vel0,
            veln,
            heading0,
            headingn,
            eq_off: vec![0; np + 1],
            ineq_off: vec![0; np + 1],
            m_eq: 0,
            m_ineq: 0,
            pat_eq: Vec::new(),
            pat_ineq: Vec::new(),
            x0: Vec::new(),
            prey_modes,
            prey_basis,
            prey_off,
            w: Work {
                local_hess: flat::LocalHessian::default(),
                gloc: vec![0.0; nq],
                hess: vec![0.0; nz * nz],
                v: vec![0.0; np],
                prey: vec![0.0; na * np],
                vd: vec![Dual64::from(0.0); np],
                preyd: vec![Dual64::from(0.0); na * np],
                zd: vec![Dual64::from(0.0); nz],
                refd: vec![Dual64::from(0.0); na],
                vel0d: vec![Dual64::from(0.0); na],
                velnd: vec![Dual64::from(0.0); na],
                dv: vec![0.0; np],
                d2v: vec![0.0; np],
                dp: vec![0.0; na * np],
                d2p: vec![0.0; na * np],
                vz: vec![0.0; np * nz],
                pz: vec![0.0; na * np * nz],
                dvz: vec![0.0; np * nz],
                d2vz: vec![0.0; np * nz],
                dpz: vec![0.0; na * np * nz],
                d2pz: vec![0.0; na * np * nz],
                sz: vec![0.0; nz],
                refz: vec![0.0; na * nz],
                q: vec![0.0; np * nq],
                qz: vec![0.0; np * nq * nz],
                local_jac: flat::LocalJacobian::default(),
                eq_f: Vec::new(),
                ineq_f: Vec::new(),
                val_x: vec![f64::NAN; nz],
                val_ok: false,
                cost: 0.0,
                c_eq: Vec::new(),
                c_ineq: Vec::new(),
                der_x: vec![f64::NAN; nz],
                der_ok: false,
                grad: vec![0.0; nz],
                jac_eq: Vec::new(),
                jac_ineq: Vec::new(),
            },
        };
        // Count the rows of every node with a generous scratch, then size the buffers.
        let obs = problem.obstacles().len() + problem.moving_obstacles().len();
        let cap = obs + 2 * (dims.n_x + dims.n_u) + dims.n_flat_eq + 8;
        nlp.w.eq_f = vec![0.0; cap];
        nlp.w.ineq_f = vec![0.0; cap];
        let q0 = vec![0.5; nq];
        for k in 0..np {
            let (mut ef, mut inf) = (
                std::mem::take(&mut nlp.w.eq_f),
                std::mem::take(&mut nlp.w.ineq_f),
            );
            let mut cost = 0.0;
            let (me, mi) = nlp.local(k, &q0, &mut cost, &mut ef, &mut inf);
            nlp.w.eq_f = ef;
            nlp.w.ineq_f = inf;
            nlp.eq_off[k + 1] = nlp.eq_off[k] + me;
            nlp.ineq_off[k + 1] = nlp.ineq_off[k] + mi;
        }
        nlp.m_eq = nlp.eq_off[np];
        nlp.m_ineq = nlp.ineq_off[np];
        let w = &mut nlp.w;
        w.c_eq = vec![0.0; nlp.m_eq];
        w.c_ineq = vec![0.0; nlp.m_ineq];
        w.jac_eq = vec![0.0; nlp.m_eq * nz];
        w.jac_ineq = vec![0.0; nlp.m_ineq * nz];
        nlp.probe_pattern();
        nlp.x0 = nlp.point_from_guess(guess)?;
        Ok(nlp)
    }
}

impl<M: Model> VmcNlp<M> {
    /// The problem this NLP was built from.
    pub fn problem(&self) -> &Problem<M> {
        &self.problem
    }

    /// The NLP variables for the PCPs `v` (all `N + 1`; the computed ones are
    /// ignored), the final time `tf` and the reference point's starting value.
    pub(crate) fn point(&self, v: &[f64], tf: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.nz];
        for (m, &k) in self.free.iter().enumerate() {
            x[m] = (v[k] - 1.0) * self.pcp_scale;
        }
        if let Tf::Free { index, scale } = self.tf {
            x[index] = (tf - self.problem.t0()) / scale;
        }
        if let Err(i) = self.reference {
            x[i..i + self.na].copy_from_slice(&self.ref_guess);
        }
        x
    }

    /// Replaces the starting point (a warm start in a modified subspace,
    /// Algorithm 4.2).
    ///
    /// # Panics
    ///
    /// If `x0` does not have one entry per variable (a programmer error).
    #[track_caller]
    pub(crate) fn set_initial_point(&mut self, x0: Vec<f64>) {
        assert_eq!(x0.len(), self.nz, "x0 needs one entry per variable");
        self.x0 = x0;
    }

    /// Where each kind of parameter sits among the NLP variables.
    pub(crate) fn layout(&self) -> SubspaceLayout {
        SubspaceLayout {
            pcps: 0..self.free.len(),
            tf: match self.tf {
                Tf::Free { index, .. } => Some(index),
                Tf::Fixed(_) => None,
            },
            reference: self.reference.as_ref().err().map(|&i| i..i + self.na),
            prey: self.prey_off..self.prey_off + self.na * self.prey_modes,
            pcp_nodes: self.free.clone(),
        }
    }

    /// The subspace parameters (PCPs, prey, reference point, `t_f`) at the NLP
    /// point `z`.
    ///
    /// # Errors
    ///
    /// [`LemmaError`] if the boundary-condition lemmas fail at `z`.
    pub(crate) fn decode(&self, z: &[f64]) -> Result<SubspacePoint, LemmaError> {
        let (np, na) = (self.n + 1, self.na);
        let mut v = vec![0.0; np];
        let mut prey = vec![0.0; na * np];
        let mut r_ref = vec![0.0; na];
        let (mut v0, mut vn) = (vec![0.0; na], vec![0.0; na]);
        let (tf, _) = self.prep(z, &mut v, &mut prey, &mut r_ref, &mut v0, &mut vn)?;
        let prey = (0..np)
            .map(|k| {
                (0..na)
                    .map(|c| {
                        let drift = self.drift.as_ref().map_or(0.0, |w| self.tau[k] * w[c] * tf);
                        prey[c * np + k] - drift
                    })
                    .collect()
            })
            .collect();
        Ok(SubspacePoint {
            pcps: v,
            tf,
            reference: r_ref,
            prey,
        })
    }

    /// The starting point of `guess` (module docs, "Initial guesses").
    fn point_from_guess(&self, guess: &Guess) -> Result<Vec<f64>, TranscribeError> {
        let np = self.n + 1;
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
        let v = match guess {
            Guess::StraightLine => vec![1.0; np],
            _ => {
                let times: Vec<f64> = self.tau.iter().map(|t| t0 + (tf - t0) * t).collect();
                let (states, _) = guess_at(p, guess, &times)?;
                let r0 = &self.ref_guess;
                (0..np)
                    .map(|k| {
                        let (mut num, mut den) = (0.0, 0.0);
                        for c in 0..self.na {
                            let d = self.prey_at(c, k, tf) - r0[c];
                            num += (states[k][c] - r0[c]) * d;
                            den += d * d;
                        }
                        if den > 0.0 { num / den } else { 1.0 }
                    })
                    .collect()
            }
        };
        Ok(self.point(&v, tf))
    }

    /// The Jacobians' structural nonzeros: the union of the nonzeros at three
    /// perturbed points (an entry that vanishes at all of them is structurally
    /// zero for these smooth maps). Obstacle rows, for instance, depend only on
    /// their node's PCP (and `t_f` / the reference point where they move it).
    fn probe_pattern(&mut self) {
        let nz = self.nz;
        let mut used_eq = vec![false; self.m_eq * nz];
        let mut used_ineq = vec![false; self.m_ineq * nz];
        let base = self.point(&vec![1.0; self.n + 1], self.problem.final_time().guess());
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

    /// The VMC data of Table 3.1 beyond the shared dimensions, with the PCPs,
    /// prey and reference point of the last evaluation.
    fn method_data(&self, reference: Vec<f64>) -> MethodData {
        let np = self.n + 1;
        MethodData::Vmc {
            pcps: self.w.v.clone(),
            prey: (0..np)
                .map(|k| (0..self.na).map(|c| self.w.prey[c * np + k]).collect())
                .collect(),
            reference,
            free_pcps: self.free.len(),
            computed_pcps: 2 + self.plan.computed_pcps().len(),
            computed_prey_values: self.plan.computed_prey_values(),
            component: (!self.plan.computed_pcps().is_empty()).then(|| self.plan.component()),
        }
    }

    fn prey_at(&self, c: usize, k: usize, tf: f64) -> f64 {
        let np = self.n + 1;
        self.prey_base[c * np + k] + self.drift.as_ref().map_or(0.0, |w| self.tau[k] * w[c] * tf)
    }

    fn tf_of<T: Scalar>(&self, z: &[T]) -> T {
        match self.tf {
            Tf::Fixed(tf) => T::from(tf),
            Tf::Free { index, scale } => z[index] * scale + self.problem.t0(),
        }
    }

    /// Algorithm 3.4, Step 2: the full PCP and prey node vectors from `z`.
    fn prep<T: Scalar>(
        &self,
        z: &[T],
        v: &mut [T],
        prey: &mut [T],
        r_ref: &mut [T],
        vel0: &mut [T],
        veln: &mut [T],
    ) -> Result<(T, T), LemmaError> {
        let np = self.n + 1;
        let tf = self.tf_of(z);
        let s = (tf - self.problem.t0()).recip() * 2.0;
        match &self.reference {
            Ok(r) => r_ref.iter_mut().zip(r).for_each(|(a, &b)| *a = T::from(b)),
            Err(i) => r_ref.copy_from_slice(&z[*i..*i + self.na]),
        }
        for (m, &k) in self.free.iter().enumerate() {
            v[k] = z[m] * (1.0 / self.pcp_scale) + 1.0;
        }
        for c in 0..self.na {
            for k in 0..np {
                let mut p = T::from(self.prey_base[c * np + k]);
                if let Some(w) = &self.drift {
                    p += tf * (self.tau[k] * w[c]);
                }
                prey[c * np + k] = p;
            }
        }
        if let Some(a) = &self.vel0 {
            vel0.iter_mut().zip(a).for_each(|(x, &y)| *x = T::from(y));
        }
        if let Some(a) = &self.veln {
            veln.iter_mut().zip(a).for_each(|(x, &y)| *x = T::from(y));
        }
        let m = self.prey_modes;
        if m > 0 {
            for c in 0..self.na {
                let coef = &z[self.prey_off + c * m..self.prey_off + (c + 1) * m];
                for k in 1..self.n {
                    let b = &self.prey_basis[k * m..(k + 1) * m];
                    for (&bj, &cj) in b.iter().zip(coef) {
                        prey[c * np + k] += cj * bj;
                    }
                }
            }
        }
        self.plan.apply(
            &self.d,
            s,
            v,
            prey,
            r_ref,
            [
                self.vel0.as_ref().map(|_| &*vel0),
                self.veln.as_ref().map(|_| &*veln),
            ],
        )?;
        Ok((tf, s))
    }

    /// The local functions of node `k` at `q = (r, ṙ, r̈, t_f)`: cost contribution,
    /// equalities and inequalities (returns their counts).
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

    /// Values at `z`: PCPs, prey, their derivatives and the local inputs `q`.
    fn eval_nodes(&mut self, z: &[f64]) -> Result<(f64, f64), LemmaError> {
        let np = self.n + 1;
        let na = self.na;
        let mut w = std::mem::replace(&mut self.w, Work::empty());
        let mut r_ref = [0.0; 3];
        let mut vel = [[0.0; 3]; 2];
        let [v0, vn] = &mut vel;
        let res = self.prep(
            z,
            &mut w.v,
            &mut w.prey,
            &mut r_ref[..na],
            &mut v0[..na],
            &mut vn[..na],
        );
        let (tf, s) = match res {
            Ok(x) => x,
            Err(e) => {
                self.w = w;
                return Err(e);
            }
        };
        matvec(&self.d, &w.v, &mut w.dv);
        matvec(&self.d2, &w.v, &mut w.d2v);
        for c in 0..na {
            matvec(
                &self.d,
                &w.prey[c * np..(c + 1) * np],
                &mut w.dp[c * np..(c + 1) * np],
            );
            matvec(
                &self.d2,
                &w.prey[c * np..(c + 1) * np],
                &mut w.d2p[c * np..(c + 1) * np],
            );
        }
        let nq = self.nq;
        for k in 0..np {
            let q = &mut w.q[k * nq..(k + 1) * nq];
            for c in 0..na {
                let i = c * np + k;
                let [r, rd, rdd] = mc::component_scaled(
                    r_ref[c],
                    s,
                    [w.v[k], w.dv[k], w.d2v[k]],
                    [w.prey[i], w.dp[i], w.d2p[i]],
                );
                (q[c], q[na + c], q[2 * na + c]) = (r, rd, rdd);
            }
            q[3 * na] = tf;
        }
        self.w = w;
        Ok((tf, s))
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
        let np = self.n + 1;
        let nq = self.nq;
        let mut w = std::mem::replace(&mut self.w, Work::empty());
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
        w.cost = total;
        self.w = w;
        Ok(())
    }

    fn ensure_derivatives(&mut self, z: &[f64]) -> Result<(), EvalError> {
        if self.w.der_ok && self.w.der_x == z {
            return Ok(());
        }
        self.w.der_x.copy_from_slice(z);
        self.w.der_ok = true;
        let Ok((_tf, s)) = self.eval_nodes(z) else {
            self.w.grad.fill(f64::NAN);
            self.w.jac_eq.fill(f64::NAN);
            self.w.jac_ineq.fill(f64::NAN);
            return Ok(());
        };
        let np = self.n + 1;
        let (na, nz, nq) = (self.na, self.nz, self.nq);
        let mut w = std::mem::replace(&mut self.w, Work::empty());
        // Lemma outputs and all node vectors along each variable (one dual each).
        for (i, x) in w.zd.iter_mut().enumerate() {
            *x = Dual64::from(z[i]);
        }
        let mut vel0 = std::mem::take(&mut w.vel0d);
        let mut veln = std::mem::take(&mut w.velnd);
        for m in 0..nz {
            w.zd[m].eps = 1.0;
            let (_, sd) = self
                .prep(
                    &w.zd,
                    &mut w.vd,
                    &mut w.preyd,
                    &mut w.refd,
                    &mut vel0,
                    &mut veln,
                )
                .expect("lemma succeeded at the same point in f64");
            w.zd[m].eps = 0.0;
            for k in 0..np {
                w.vz[k * nz + m] = w.vd[k].eps;
            }
            for i in 0..na * np {
                w.pz[i * nz + m] = w.preyd[i].eps;
            }
            w.sz[m] = sd.eps;
            for c in 0..na {
                w.refz[c * nz + m] = w.refd[c].eps;
            }
        }
        w.vel0d = vel0;
        w.velnd = veln;
        apply_rows(&self.d, &w.vz, nz, &mut w.dvz);
        apply_rows(&self.d2, &w.vz, nz, &mut w.d2vz);
        for c in 0..na {
            let r = c * np * nz..(c + 1) * np * nz;
            apply_rows(&self.d, &w.pz[r.clone()], nz, &mut w.dpz[r.clone()]);
            apply_rows(&self.d2, &w.pz[r.clone()], nz, &mut w.d2pz[r]);
        }
        // ∂q/∂z per node (product rule on Eqs. 2.1, 3.3, 3.4).
        let mut r_ref = [0.0; 3];
        for (c, r) in r_ref.iter_mut().take(na).enumerate() {
            *r = match &self.reference {
                Ok(r0) => r0[c],
                Err(i) => z[*i + c],
            };
        }
        for k in 0..np {
            let v = [w.v[k], w.dv[k], w.d2v[k]];
            let rows = k * nz..(k + 1) * nz;
            let node = &mut w.qz[k * nq * nz..(k + 1) * nq * nz];
            let (r_rows, rest) = node.split_at_mut(na * nz);
            let (v_rows, a_rows) = rest.split_at_mut(na * nz);
            for (c, &rc) in r_ref.iter().enumerate().take(na) {
                let i = c * np + k;
                let cols = i * nz..(i + 1) * nz;
                let tangents = mc::ComponentTangents {
                    r_ref: &w.refz[c * nz..(c + 1) * nz],
                    sigma: &w.sz,
                    v: [
                        &w.vz[rows.clone()],
                        &w.dvz[rows.clone()],
                        &w.d2vz[rows.clone()],
                    ],
                    p: [&w.pz[cols.clone()], &w.dpz[cols.clone()], &w.d2pz[cols]],
                };
                let out = c * nz..(c + 1) * nz;
                mc::component_scaled_jacobian(
                    rc,
                    s,
                    v,
                    [w.prey[i], w.dp[i], w.d2p[i]],
                    &tangents,
                    [
                        &mut r_rows[out.clone()],
                        &mut v_rows[out.clone()],
                        &mut a_rows[out],
                    ],
                );
            }
            let base = k * nq * nz + 3 * na * nz;
            for m in 0..nz {
                w.qz[base + m] = 0.0;
            }
            if let Tf::Free { index, scale } = self.tf {
                w.qz[base + index] = scale;
            }
        }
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
        let na = self.na;
        let reference = match &self.reference {
            Ok(r0) => r0.clone(),
            Err(i) => x[*i..*i + na].to_vec(),
        };
        let multipliers = flat::multipliers(
            result,
            self.n + 1,
            self.problem.obstacles().len(),
            &self.eq_off,
            &self.ineq_off,
            |k| self.node(k),
        );
        let parts = FlatParts {
            method: "vmc",
            cost,
            tf: self.tf_of(x),
            q: self.w.q.clone(),
            multipliers,
            dimensions: self.dimensions(),
            extras: self.method_data(reference),
            finite: x.iter().all(|v| v.is_finite()),
        };
        flat::solution(&self.problem, result, parts, samples)
    }
}

impl Work {
    fn empty() -> Self {
        Work {
            local_hess: flat::LocalHessian::default(),
            gloc: Vec::new(),
            hess: Vec::new(),
            v: Vec::new(),
            prey: Vec::new(),
            vd: Vec::new(),
            preyd: Vec::new(),
            zd: Vec::new(),
            refd: Vec::new(),
            vel0d: Vec::new(),
            velnd: Vec::new(),
            dv: Vec::new(),
            d2v: Vec::new(),
            dp: Vec::new(),
            d2p: Vec::new(),
            vz: Vec::new(),
            pz: Vec::new(),
            dvz: Vec::new(),
            d2vz: Vec::new(),
            dpz: Vec::new(),
            d2pz: Vec::new(),
            sz: Vec::new(),
            refz: Vec::new(),
            q: Vec::new(),
            qz: Vec::new(),
            local_jac: flat::LocalJacobian::default(),
            eq_f: Vec::new(),
            ineq_f: Vec::new(),
            val_x: Vec::new(),
            val_ok: false,
            cost: 0.0,
            c_eq: Vec::new(),
            c_ineq: Vec::new(),
            der_x: Vec::new(),
            der_ok: false,
            grad: Vec::new(),
            jac_eq: Vec::new(),
            jac_ineq: Vec::new(),
        }
    }
}

/// The prey of [`Prey::Nodes`] at the normalized node times `tau`
/// (component-major `out[c np + k]`), shifted to run from `start` to `goal`.
fn prey_from_nodes(
    values: &[Vec<f64>],
    na: usize,
    tau: &[f64],
    start: &[f64],
    goal: &[f64],
    out: &mut [f64],
) -> Result<(), TranscribeError> {
    let m = values.len();
    if m < 2 {
        return Err(invalid(
            "prey.values",
            format!("needs at least 2 points (got {m})"),
        ));
    }
    for (k, row) in values.iter().enumerate() {
        if row.len() != na {
            return Err(invalid(
                format!("prey.values[{k}]"),
                format!("needs {na} components (got {})", row.len()),
            ));
        }
        if let Some(c) = row.iter().position(|x| !x.is_finite()) {
            return Err(invalid(format!("prey.values[{k}][{c}]"), "must be finite"));
        }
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
/// (most rows of `∂v/∂z` and `∂r_p/∂z` have one entry or none).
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

impl<M: Model> NlpProblem for VmcNlp<M> {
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

    fn hessian_pattern(&self) -> Option<Pattern> {
        Some(Pattern::dense_lower(self.nz))
    }

    /// Where the Hessian below is exact (`q(z)` affine: one position
    /// component, fixed `t_f` and reference point, no free prey), Newton steps
    /// finish in a few iterations (Breakwell: 1–2). Elsewhere it is a
    /// Gauss–Newton-type approximation, and BFGS solves are faster although
    /// longer: over the robot table (`cargo run --release --example tables`)
    /// the multistart takes 2.7–63 ms with BFGS against 4.8–423 ms with it, to
    /// the same indices, because each exact-Hessian iteration pays for the
    /// convexification and for QPs the active-set iterations rarely answer.
    fn preferred_hessian(&self) -> HessianMode {
        let exact = self.na == 1
            && matches!(self.tf, Tf::Fixed(_))
            && self.reference.is_ok()
            && self.prey_modes == 0;
        if exact {
            HessianMode::Exact
        } else {
            HessianMode::Bfgs
        }
    }

    /// `Σ_k (∂q_k/∂z)ᵀ ∇²_q ℓ_k (∂q_k/∂z)` with `ℓ_k` the node's share of the
    /// Lagrangian: exact when `q(z)` is affine (fixed `t_f` and reference point,
    /// one position component, e.g. Breakwell), a Gauss–Newton-type
    /// approximation otherwise (the curvature of `q(z)` itself is left out).
    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.ensure_derivatives(x)?;
        let np = self.n + 1;
        let (nq, nz) = (self.nq, self.nz);
        let mut w = std::mem::replace(&mut self.w, Work::empty());
        w.hess.fill(0.0);
        for k in 0..np {
            let (e0, i0) = (self.eq_off[k], self.ineq_off[k]);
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
}

impl<M: Model> TranscribedNlp for VmcNlp<M> {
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
    use crate::model::{Bound, DoubleIntegrator, Unicycle};
    use crate::problem::Cost;

    fn check_derivatives<M: Model>(nlp: &mut VmcNlp<M>, x: &[f64], label: &str) {
        let d = nlp.dims();
        let mut g = vec![0.0; d.n];
        let mut je = vec![0.0; d.m_eq * d.n];
        let mut ji = vec![0.0; d.m_ineq * d.n];
        nlp.gradient(x, &mut g).unwrap();
        let (pe, pi) = nlp.jacobian_pattern();
        let (mut ve, mut vi) = (vec![0.0; pe.len()], vec![0.0; pi.len()]);
        nlp.jacobian_values(x, &mut ve, &mut vi).unwrap();
        for (k, v) in ve.iter().enumerate() {
            je[pe.rows()[k] * d.n + pe.cols()[k]] = *v;
        }
        for (k, v) in vi.iter().enumerate() {
            ji[pi.rows()[k] * d.n + pi.cols()[k]] = *v;
        }
        let mut xp = x.to_vec();
        let (mut ep, mut em) = (vec![0.0; d.m_eq], vec![0.0; d.m_eq]);
        let (mut ip, mut im) = (vec![0.0; d.m_ineq], vec![0.0; d.m_ineq]);
        for j in 0..d.n {
            let h = 1e-6 * x[j].abs().max(1.0);
            xp[j] = x[j] + h;
            let fp = nlp.objective(&xp).unwrap();
            nlp.constraints(&xp, &mut ep, &mut ip).unwrap();
            xp[j] = x[j] - h;
            let fm = nlp.objective(&xp).unwrap();
            nlp.constraints(&xp, &mut em, &mut im).unwrap();
            xp[j] = x[j];
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * (1.0 + a.abs().max(b.abs()));
            let fd = (fp - fm) / (2.0 * h);
            assert!(close(g[j], fd), "{label}: grad[{j}] {} vs {fd}", g[j]);
            for r in 0..d.m_eq {
                let fd = (ep[r] - em[r]) / (2.0 * h);
                assert!(
                    close(je[r * d.n + j], fd),
                    "{label}: jac_eq[{r},{j}] {} vs {fd}",
                    je[r * d.n + j]
                );
            }
            for r in 0..d.m_ineq {
                let fd = (ip[r] - im[r]) / (2.0 * h);
                assert!(
                    close(ji[r * d.n + j], fd),
                    "{label}: jac_ineq[{r},{j}] {} vs {fd}",
                    ji[r * d.n + j]
                );
            }
        }
    }

    fn wiggle(x: &mut [f64]) {
        for (i, v) in x.iter_mut().enumerate() {
            *v += 0.05 * ((i as f64 * 1.7).sin());
        }
    }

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
        wiggle(&mut x);
        check_derivatives(&mut nlp, &x, "1-D");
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
            .transcribe(&p, 8, &Guess::Waypoints(vec![vec![2.5, 7.5]]))
            .unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x);
        check_derivatives(&mut nlp, &x, "robot");
        // 2-D double integrator, BC3 with a moving target and optimized reference
        let p = Problem::builder(DoubleIntegrator::new(2).unwrap())
            .final_time(FinalTime::free(3.0))
            .cost(Cost::control_effort(vec![1.0, 2.0]))
            .initial_position(vec![0.0, 0.0])
            .initial_velocity(vec![1.0, 0.5])
            .final_moving_target(vec![2.0, 1.0], vec![0.1, 0.2])
            .final_velocity(vec![0.0, -1.0])
            .build()
            .unwrap();
        let vmc = Vmc {
            reference: ReferencePoint::Optimized(vec![5.0, -4.0]),
            ..Vmc::default()
        };
        let mut nlp = vmc.transcribe(&p, 7, &Guess::StraightLine).unwrap();
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x);
        check_derivatives(&mut nlp, &x, "2-D BC3 moving");
        // the same with the prey's free node values as variables (sequential VMC)
        let mut nlp = VmcNlp::with_free_prey(&vmc, &p, 7, &Guess::StraightLine, 3).unwrap();
        assert_eq!(nlp.layout().prey.len(), 2 * 3);
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x);
        check_derivatives(&mut nlp, &x, "2-D BC3 moving, free prey");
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
        let nlp = VmcNlp::with_free_prey(&vmc, &p, 8, &Guess::StraightLine, 3).unwrap();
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

//! The NLP of the VMC family, written once for every parameterization of the
//! motion-camouflage subspace.
//!
//! Polynomial VMC ([`super::Vmc`], P4) and BVMC ([`super::Bvmc`], P7) place the
//! aggressor at the `N + 1` LGL nodes by the motion-camouflage rule
//! ([`crate::mc::component_scaled`]), with `d_k = p_k − r_ref`,
//! `h = 1/(t_f − t_0)` and `D_τ = 2 D` the differentiation matrix on the
//! normalized time `τ ∈ [0, 1]`:
//!
//! ```text
//! r_a,k = r_ref + v_k d_k                                        (2.1)
//! ṙ_a,k = h [(D_τ v)_k d_k + v_k p'_k]                           (3.3)
//! r̈_a,k = h² [(D_τ² v)_k d_k + 2 (D_τ v)_k p'_k + v_k p''_k]    (3.4)
//! ```
//!
//! The prey `p` and its `τ`-derivatives at the nodes are linear maps of the
//! prey's parameters: its nodal values for VMC (`B = I`, `B' = D_τ`,
//! `B'' = D_τ²`), the B-spline's control points for BVMC (the basis matrices).
//! The methods differ only in which PCPs and prey parameters are NLP
//! variables and which the boundary-condition lemmas compute: a
//! [`Parameterization`]. Everything else is here: the final time and an
//! optimized reference point as variables, the node functions
//! ([`flat::node_functions`]) and their rows, the value and derivative caches,
//! the Jacobians' sparsity, the Lagrangian Hessian and the [`Solution`].
//!
//! # Derivatives
//!
//! The lemma outputs (PCPs and prey parameters) are differentiated with one
//! [`Dual64`] per variable (they are `O(N)` sums; once, when they are affine
//! in the variables), pushed through the linear maps, and through the rule by
//! its product-rule Jacobian ([`mc::component_scaled_jacobian`]); the node
//! functions of `q_k = (r_a, ṙ_a, r̈_a, t_f)` are differentiated by one vector
//! dual pass ([`flat::LocalJacobian`]). The Lagrangian Hessian is exact: the
//! curvature of the node functions (second-order dual numbers over `q_k`), of
//! the rule ([`mc::component_scaled_curvature`]) and, where the lemmas are not
//! affine, of the lemma outputs (hyper-dual numbers). All scratch is
//! allocated when the NLP is built; the callbacks do not allocate.

use num_dual::{Dual64, HyperDual64};

use super::flat::{self, FlatParts, NodeContext, Tf};
use super::frame::Frame;
use super::rates::{LocalRates, RateRows};
use super::vmc_lemmas::LemmaError;
use super::{Dimensions, Guess, TranscribeError, TranscribedNlp, guess_at, guess_final_time};
use crate::mc;
use crate::model::{Model, Scalar};
use crate::nlp::{Dims, EvalError, HessianMode, NlpProblem, Pattern, SqpResult, Status};
use crate::problem::{FinalTime, Problem};
use crate::solution::{MethodData, Solution};

/// The values of the last evaluation a method reports in its [`MethodData`].
pub struct Evaluated<'a> {
    /// All `N + 1` PCPs.
    pub pcps: &'a [f64],
    /// The prey's parameters, component-major.
    pub prey: &'a [f64],
    /// The prey at the nodes, component-major `c (N + 1) + k`.
    pub prey_nodes: &'a [f64],
    pub reference: &'a [f64],
    pub tf: f64,
}

/// How a VMC method parameterizes the motion-camouflage subspace: which PCPs
/// and prey parameters are NLP variables, and the lemmas that compute the
/// others from the boundary conditions.
pub trait Parameterization {
    /// The method's name in its solutions.
    const METHOD: &'static str;

    /// The nodes whose PCPs are NLP variables (the first ones, in this
    /// order), and the PCPs' scale: a PCP variable is `(v − 1)` times it
    /// ([`Frame::pcp_factor`]), about one length unit.
    fn free_pcps(&self) -> (&[usize], f64);

    /// The method's other NLP variables: after the PCPs and before `t_f` and
    /// the reference point (when they are variables), and after them.
    fn variables(&self) -> (usize, usize);

    /// The prey's parameters per position component.
    fn prey_len(&self) -> usize;

    /// The prey and its first two `τ`-derivatives at the nodes as linear maps
    /// `B`, `B'`, `B''` of its parameters (row-major `(N + 1) × prey_len`).
    fn prey_basis(&self) -> &[Vec<f64>; 3];

    /// The prey parameters (component-major) and the computed PCPs at the NLP
    /// point `z`, given `Δt = t_f − t_0`, the reference point and the free
    /// PCPs in `v`: the method's variables placed, the rest computed by its
    /// lemmas.
    ///
    /// # Errors
    ///
    /// [`LemmaError`] when a lemma's system is singular at `z`.
    #[allow(clippy::too_many_arguments)]
    fn prep<T: Scalar>(
        &self,
        frame: &Frame,
        z: &[T],
        dt: T,
        r_ref: &[T],
        v: &mut [T],
        prey: &mut [T],
    ) -> Result<(), LemmaError>;

    /// The inverse of [`Parameterization::prep`]'s placement: the method's
    /// variables (`leading`, `trailing`) for the prey parameters (computed
    /// entries are ignored).
    fn place(&self, prey: &[f64], leading: &mut [f64], trailing: &mut [f64]);

    /// Whether [`Parameterization::prep`] is affine in `z`: its Jacobian is
    /// then constant and it adds no curvature to the Hessian.
    fn affine(&self) -> bool;

    /// Whether the end conditions (position, velocity) are equality rows of
    /// the end nodes rather than built in by lemmas (a fleet's vehicles).
    fn boundary_rows(&self) -> bool {
        false
    }

    /// Linear equality rows on the PCPs, `Σ_k g_k (v_k − 1) = 0` (BVMC's gauge).
    fn pcp_rows(&self) -> &[Vec<f64>] {
        &[]
    }

    /// The prey parameters of the straight-line guess with final time `tf`.
    fn line_prey(&self, frame: &Frame, tf: f64) -> Vec<f64>;

    /// Prey parameters fitted to guessed positions at the nodes.
    fn fit_prey(&self, frame: &Frame, positions: &[Vec<f64>], tf: f64) -> Vec<f64>;

    /// The PCPs, prey parameters and reference point of a solution of this
    /// method that fits this NLP (a warm start); `None` otherwise.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Guess`] for a malformed solution.
    #[allow(clippy::type_complexity)]
    fn warm_start(
        &self,
        _frame: &Frame,
        _solution: &Solution,
    ) -> Result<Option<(Vec<f64>, Vec<f64>, Vec<f64>)>, TranscribeError> {
        Ok(None)
    }

    /// The method's data in a [`Solution`].
    fn method_data(&self, frame: &Frame, at: &Evaluated<'_>) -> MethodData;

    /// The Hessian mode [`HessianMode::Auto`] resolves to.
    fn preferred_hessian(&self, frame: &Frame, tf_fixed: bool) -> HessianMode;
}

/// A VMC-family NLP: one problem, one number of nodes, one parameterization.
pub struct FlatNlp<M: Model, P> {
    pub(super) problem: Problem<M>,
    pub(super) frame: Frame,
    pub(super) map: P,
    pub(super) nq: usize,
    pub(super) nz: usize,
    pub(super) tf: Tf,
    /// Fixed, or the index of an optimized one's first coordinate.
    pub(super) reference: Result<Vec<f64>, usize>,
    eq_off: Vec<usize>,
    ineq_off: Vec<usize>,
    /// The control-rate rows, after every node's inequalities.
    rates: RateRows,
    m_eq: usize,
    m_ineq: usize,
    /// Structural nonzeros of the Jacobians (row-major dense indices).
    pat_eq: Vec<usize>,
    pat_ineq: Vec<usize>,
    x0: Vec<f64>,
    pub(super) w: Work,
}

/// Preallocated scratch of the callbacks.
#[derive(Default)]
pub(super) struct Work {
    // values at the last point
    /// The PCPs `v` and `D_τ v`, `D_τ² v` at the nodes.
    pub(super) v: [Vec<f64>; 3],
    /// The prey's parameters, and `B^(j) P` at the nodes (component-major).
    pub(super) prey: Vec<f64>,
    pub(super) p: [Vec<f64>; 3],
    r_ref: Vec<f64>,
    dt: f64,
    pub(super) q: Vec<f64>,
    // lemma Jacobian by dual numbers
    zd: Vec<Dual64>,
    vd: Vec<Dual64>,
    preyd: Vec<Dual64>,
    refd: Vec<Dual64>,
    /// `∂(D_τ^j v)/∂z` (row-major `(N+1) × nz`), `∂P/∂z`, `∂r_ref/∂z`, `∂Δt/∂z`.
    vz: [Vec<f64>; 3],
    cz: Vec<f64>,
    refz: Vec<f64>,
    dtz: Vec<f64>,
    /// `∂h/∂z = −h² ∂Δt/∂z` of the time scale `h = 1/Δt`.
    hz: Vec<f64>,
    /// `∂(B^(j) P)/∂z`, component-major rows.
    pz: [Vec<f64>; 3],
    qz: Vec<f64>,
    /// The Jacobians above hold; with affine lemmas they do not depend on `z`.
    lemma_jac_ok: bool,
    // local derivatives
    local_jac: flat::LocalJacobian,
    eq_f: Vec<f64>,
    ineq_f: Vec<f64>,
    // Hessian scratch
    local_hess: flat::LocalHessian,
    gloc: Vec<f64>,
    hess: Vec<f64>,
    wz: Vec<f64>,
    /// The nonzero entries of each row of `wz`.
    nonzero: [Vec<usize>; mc::COMPONENT_INPUTS],
    /// `∂L/∂v` and `∂L/∂P` (the lemma curvature needs them).
    gzeta: Vec<f64>,
    zh: Vec<HyperDual64>,
    vh: Vec<HyperDual64>,
    preyh: Vec<HyperDual64>,
    refh: Vec<HyperDual64>,
    // caches
    /// The point of the caches below, and what they hold there: nothing (0),
    /// the values (1), also the derivatives (2).
    at: Vec<f64>,
    level: u8,
    cost: f64,
    c_eq: Vec<f64>,
    c_ineq: Vec<f64>,
    grad: Vec<f64>,
    jac_eq: Vec<f64>,
    jac_ineq: Vec<f64>,
    // control rates: the scaled controls at the nodes, their derivatives in
    // z, and the rows' weights on them
    rs: Vec<f64>,
    rsz: Vec<f64>,
    rate_local: Vec<f64>,
    rate_w: Vec<f64>,
    rate_hess: Vec<f64>,
    rate_grad: Vec<f64>,
    rate_tq: Vec<f64>,
    local_rates: LocalRates,
}

impl Work {
    /// Scratch for the sizes of `nlp`, whose rows are counted, with `cap`
    /// rows per node.
    fn new<M: Model, P: Parameterization>(nlp: &FlatNlp<M, P>, cap: usize) -> Self {
        let (np, na, nz, nq) = (nlp.frame.np(), nlp.frame.na, nlp.nz, nlp.nq);
        let (m, m_eq, m_ineq) = (nlp.map.prey_len(), nlp.m_eq, nlp.m_ineq);
        let (rates, inputs) = (&nlp.rates, nlp.rates.inputs());
        let d = |len: usize| vec![Dual64::from(0.0); len];
        let hd = |len: usize| vec![HyperDual64::from(0.0); len];
        Self {
            v: std::array::from_fn(|_| vec![0.0; np]),
            prey: vec![0.0; na * m],
            p: std::array::from_fn(|_| vec![0.0; na * np]),
            r_ref: vec![0.0; na],
            q: vec![0.0; np * nq],
            zd: d(nz),
            vd: d(np),
            preyd: d(na * m),
            refd: d(na),
            vz: std::array::from_fn(|_| vec![0.0; np * nz]),
            cz: vec![0.0; na * m * nz],
            refz: vec![0.0; na * nz],
            dtz: vec![0.0; nz],
            hz: vec![0.0; nz],
            pz: std::array::from_fn(|_| vec![0.0; na * np * nz]),
            qz: vec![0.0; np * nq * nz],
            eq_f: vec![0.0; cap],
            ineq_f: vec![0.0; cap],
            gloc: vec![0.0; nq],
            hess: vec![0.0; nz * nz],
            wz: vec![0.0; mc::COMPONENT_INPUTS * nz],
            nonzero: std::array::from_fn(|_| Vec::with_capacity(nz)),
            gzeta: vec![0.0; np + na * m],
            zh: hd(nz),
            vh: hd(np),
            preyh: hd(na * m),
            refh: hd(na),
            at: vec![f64::NAN; nz],
            c_eq: vec![0.0; m_eq],
            c_ineq: vec![0.0; m_ineq],
            grad: vec![0.0; nz],
            jac_eq: vec![0.0; m_eq * nz],
            jac_ineq: vec![0.0; m_ineq * nz],
            rs: vec![0.0; inputs],
            rsz: vec![0.0; inputs * nz],
            rate_local: vec![0.0; rates.controls.len() * nq],
            rate_w: vec![0.0; inputs],
            rate_hess: vec![0.0; nq * nq],
            rate_grad: vec![0.0; nq],
            rate_tq: vec![0.0; nq * nz],
            ..Self::default()
        }
    }
}

impl<M: Model + Clone, P: Parameterization> FlatNlp<M, P> {
    /// The NLP of `map` on `frame`, started from `guess`.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Guess`] for a guess that does not fit the problem.
    pub(super) fn assemble(
        problem: &Problem<M>,
        frame: Frame,
        map: P,
        guess: &Guess,
    ) -> Result<Self, TranscribeError> {
        let dims = problem.dims();
        let (na, np) = (frame.na, frame.np());
        let (lead, trail) = map.variables();
        let mut nz = map.free_pcps().0.len() + lead;
        let tf = match problem.final_time() {
            FinalTime::Fixed(tf) => Tf::Fixed(tf),
            FinalTime::Free { guess, .. } => {
                nz += 1;
                Tf::Free {
                    index: nz - 1,
                    scale: (guess - frame.t0).abs().max(1e-8),
                }
            }
        };
        let reference = if frame.optimized_reference {
            nz += na;
            Err(nz - na)
        } else {
            Ok(frame.ref_guess.clone())
        };
        nz += trail;
        let nq = 3 * na + 1;
        let obs = problem.obstacles().len() + problem.moving_obstacles().len();
        let cap = obs + 2 * (dims.n_x + dims.n_u) + dims.n_flat_eq + 8;
        let mut nlp = Self {
            problem: problem.clone(),
            frame,
            map,
            nq,
            nz,
            tf,
            reference,
            eq_off: vec![0; np + 1],
            ineq_off: vec![0; np + 1],
            rates: RateRows::new(problem.control_rate_bounds(), np),
            m_eq: 0,
            m_ineq: 0,
            pat_eq: Vec::new(),
            pat_ineq: Vec::new(),
            x0: Vec::new(),
            w: Work::default(),
        };
        // Count the rows of every node, then size the buffers.
        let q0 = vec![0.5; nq];
        let (mut ef, mut inf) = (vec![0.0; cap], vec![0.0; cap]);
        for k in 0..np {
            let mut cost = 0.0;
            let ctx = nlp.node(k);
            let (me, mi) = flat::node_functions(problem, &ctx, &q0, &mut cost, &mut ef, &mut inf);
            nlp.eq_off[k + 1] = nlp.eq_off[k] + me;
            nlp.ineq_off[k + 1] = nlp.ineq_off[k] + mi;
        }
        nlp.m_eq = nlp.eq_off[np] + nlp.map.pcp_rows().len();
        nlp.m_ineq = nlp.ineq_off[np] + nlp.rates.len();
        nlp.w = Work::new(&nlp, cap);
        let straight = nlp.straight_line(nlp.frame.tf_guess);
        nlp.probe_pattern(&straight);
        nlp.x0 = nlp.point_from_guess(guess)?;
        Ok(nlp)
    }
}

impl<M: Model, P: Parameterization> FlatNlp<M, P> {
    /// The problem this NLP was built from.
    pub fn problem(&self) -> &Problem<M> {
        &self.problem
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

    /// The NLP variables for all PCPs `v`, all prey parameters, the final
    /// time and the reference point (computed entries are ignored).
    pub(super) fn point_of(&self, v: &[f64], prey: &[f64], tf: f64, r_ref: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.nz];
        let (lead, trail) = self.map.variables();
        let (free, scale) = self.map.free_pcps();
        let factor = self.frame.pcp_factor(scale, r_ref);
        for (x, &k) in x.iter_mut().zip(free) {
            *x = (v[k] - 1.0) / factor;
        }
        let (head, rest) = x[free.len()..].split_at_mut(lead);
        let tail_start = rest.len() - trail;
        self.map.place(prey, head, &mut rest[tail_start..]);
        if let Tf::Free { index, scale } = self.tf {
            x[index] = (tf - self.frame.t0) / scale;
        }
        if let Err(i) = self.reference {
            x[i..i + self.frame.na].copy_from_slice(r_ref);
        }
        x
    }

    /// The dissertation's guess: the straight-line prey, `v = 1`, `t_f = tf`.
    fn straight_line(&self, tf: f64) -> Vec<f64> {
        let prey = self.map.line_prey(&self.frame, tf);
        self.point_of(
            &vec![1.0; self.frame.np()],
            &prey,
            tf,
            &self.frame.ref_guess,
        )
    }

    /// The final time a guess starts from (its own when `t_f` is free).
    fn guess_tf(&self, guess: &Guess) -> Result<f64, TranscribeError> {
        let p = &self.problem;
        let margin = 1e-6 * (p.final_time().guess() - p.t0()).abs();
        let tf = guess_final_time(p, guess, margin);
        if tf.is_finite() {
            Ok(tf)
        } else {
            Err(TranscribeError::Guess {
                field: "solution.tf".into(),
                reason: "must be finite".into(),
            })
        }
    }

    /// The starting point of `guess`: [`Guess::StraightLine`] is `v = 1` on
    /// the straight-line prey; a fitting solution of the same method is
    /// restored; every other guess is sampled at the node times, the prey
    /// fitted to it, and each node's PCP projects the guessed position onto
    /// the ray from the reference point through the prey
    /// ([`mc::pcp_projection`]). The lemmas then overwrite the computed
    /// parameters.
    fn point_from_guess(&self, guess: &Guess) -> Result<Vec<f64>, TranscribeError> {
        let (np, na) = (self.frame.np(), self.frame.na);
        let tf = self.guess_tf(guess)?;
        if matches!(guess, Guess::StraightLine) {
            return Ok(self.straight_line(tf));
        }
        if let Guess::Solution(s) = guess
            && let Some((v, prey, r_ref)) = self.map.warm_start(&self.frame, s)?
        {
            return Ok(self.point_of(&v, &prey, tf, &r_ref));
        }
        let t0 = self.frame.t0;
        let times: Vec<f64> = self
            .frame
            .grid
            .tau
            .iter()
            .map(|t| t0 + (tf - t0) * t)
            .collect();
        let (states, _) = guess_at(&self.problem, guess, &times)?;
        let positions: Vec<Vec<f64>> = states.iter().map(|x| x[..na].to_vec()).collect();
        let prey = self.map.fit_prey(&self.frame, &positions, tf);
        let mut nodes: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; na * np]);
        self.prey_values(&prey, &mut nodes);
        let r0 = &self.frame.ref_guess;
        let v: Vec<f64> = (0..np)
            .map(|k| {
                let p: Vec<f64> = (0..na).map(|c| nodes[0][c * np + k]).collect();
                mc::pcp_projection(r0, &positions[k], &p).unwrap_or(1.0)
            })
            .collect();
        Ok(self.point_of(&v, &prey, tf, r0))
    }

    /// The Jacobians' structural nonzeros: the union of the nonzeros at three
    /// perturbed points around `base` (an entry that vanishes at all of them
    /// is structurally zero for these smooth maps). Obstacle rows, for
    /// instance, depend only on their node's PCP, the prey parameters that
    /// move the prey there, and `t_f` / the reference point where they move it.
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
            self.w.level = 0;
            if self.ensure(&x, true).is_err() {
                continue;
            }
            for (u, &j) in used_eq.iter_mut().zip(&self.w.jac_eq) {
                *u |= j != 0.0 || j.is_nan();
            }
            for (u, &j) in used_ineq.iter_mut().zip(&self.w.jac_ineq) {
                *u |= j != 0.0 || j.is_nan();
            }
        }
        self.w.level = 0;
        self.pat_eq = (0..used_eq.len()).filter(|&i| used_eq[i]).collect();
        self.pat_ineq = (0..used_ineq.len()).filter(|&i| used_ineq[i]).collect();
    }

    pub(super) fn tf_of<T: Scalar>(&self, z: &[T]) -> T {
        match self.tf {
            Tf::Fixed(tf) => T::from(tf),
            Tf::Free { index, scale } => z[index] * scale + self.frame.t0,
        }
    }

    /// All PCPs, prey parameters and the reference point at `z`; returns
    /// `Δt = t_f − t_0`.
    pub(super) fn prep<T: Scalar>(
        &self,
        z: &[T],
        v: &mut [T],
        prey: &mut [T],
        r_ref: &mut [T],
    ) -> Result<T, LemmaError> {
        let dt = self.tf_of(z) - self.frame.t0;
        match &self.reference {
            Ok(r) => r_ref.iter_mut().zip(r).for_each(|(a, &b)| *a = T::from(b)),
            Err(i) => r_ref.copy_from_slice(&z[*i..*i + self.frame.na]),
        }
        let (free, scale) = self.map.free_pcps();
        let factor = self.frame.pcp_factor(scale, r_ref);
        for (x, &k) in z.iter().zip(free) {
            v[k] = *x * factor + 1.0;
        }
        self.map.prep(&self.frame, z, dt, r_ref, v, prey)?;
        Ok(dt)
    }

    /// What node `k` imposes (see [`flat::node_functions`]).
    fn node(&self, k: usize) -> NodeContext {
        let n = self.frame.grid.n;
        NodeContext {
            tau: self.frame.grid.tau[k],
            weight: self.frame.grid.weights[k],
            last: k == n,
            heading: match k {
                0 => self.frame.heading[0],
                k if k == n => self.frame.heading[1],
                _ => None,
            },
            fixed: k == 0 || (k == n && self.frame.drift.is_none()),
            boundary: self.map.boundary_rows() && (k == 0 || k == n),
            speed: match k {
                0 => self.problem.initial().speed,
                k if k == n => self.problem.terminal().speed,
                _ => None,
            },
            form: self.frame.obstacle_form,
        }
    }

    /// `B^(j) P` at the nodes for the prey parameters `prey` (component-major).
    fn prey_values(&self, prey: &[f64], out: &mut [Vec<f64>; 3]) {
        let (np, na, m) = (self.frame.np(), self.frame.na, self.map.prey_len());
        for c in 0..na {
            let src = &prey[c * m..(c + 1) * m];
            for (o, bj) in out.iter_mut().zip(self.map.prey_basis()) {
                apply_map(bj, m, src, 1, &mut o[c * np..(c + 1) * np]);
            }
        }
    }

    /// Values at `z`: PCPs, prey, their derivatives and the local inputs `q`.
    /// The caches no longer hold at their point.
    pub(super) fn eval_nodes(&mut self, z: &[f64]) -> Result<(), LemmaError> {
        let (np, na, nq) = (self.frame.np(), self.frame.na, self.nq);
        self.w.level = 0;
        let mut w = std::mem::take(&mut self.w);
        let dt = match self.prep(z, &mut w.v[0], &mut w.prey, &mut w.r_ref) {
            Ok(dt) => dt,
            Err(e) => {
                self.w = w;
                return Err(e);
            }
        };
        w.dt = dt;
        let ([_, d1, d2], [v, dv, d2v]) = (&self.frame.grid.nodal, &mut w.v);
        apply_map(d1, np, v, 1, dv);
        apply_map(d2, np, v, 1, d2v);
        self.prey_values(&w.prey, &mut w.p);
        let h = 1.0 / dt;
        let tf = dt + self.frame.t0;
        for k in 0..np {
            let q = &mut w.q[k * nq..(k + 1) * nq];
            for c in 0..na {
                let i = c * np + k;
                let v = w.v.each_ref().map(|x| x[k]);
                let [r, rd, rdd] =
                    mc::component_scaled(w.r_ref[c], h, v, w.p.each_ref().map(|x| x[i]));
                (q[c], q[na + c], q[2 * na + c]) = (r, rd, rdd);
            }
            q[3 * na] = tf;
        }
        self.w = w;
        Ok(())
    }

    /// The lemmas' derivatives at `z` (`vz`, `cz`, `refz`, `dtz`) by one dual
    /// pass per variable, and through the linear maps those of `v'`, `v''`
    /// and of the prey at the nodes (`dvz`, `d2vz`, `pz`).
    fn lemma_jacobians(&self, z: &[f64], w: &mut Work) {
        let (np, na, nz) = (self.frame.np(), self.frame.na, self.nz);
        let m = self.map.prey_len();
        for (i, x) in w.zd.iter_mut().enumerate() {
            *x = Dual64::from(z[i]);
        }
        for j in 0..nz {
            w.zd[j].eps = 1.0;
            let dt = self
                .prep(&w.zd, &mut w.vd, &mut w.preyd, &mut w.refd)
                .expect("the lemmas succeeded at the same point in f64");
            w.zd[j].eps = 0.0;
            for k in 0..np {
                w.vz[0][k * nz + j] = w.vd[k].eps;
            }
            for i in 0..na * m {
                w.cz[i * nz + j] = w.preyd[i].eps;
            }
            for c in 0..na {
                w.refz[c * nz + j] = w.refd[c].eps;
            }
            w.dtz[j] = dt.eps;
        }
        let ([_, d1, d2], [vz, dvz, d2vz]) = (&self.frame.grid.nodal, &mut w.vz);
        apply_map(d1, np, vz, nz, dvz);
        apply_map(d2, np, vz, nz, d2vz);
        for c in 0..na {
            let src = &w.cz[c * m * nz..(c + 1) * m * nz];
            let rows = c * np * nz..(c + 1) * np * nz;
            for (out, bj) in w.pz.iter_mut().zip(self.map.prey_basis()) {
                apply_map(bj, m, src, nz, &mut out[rows.clone()]);
            }
        }
    }

    /// `∂q/∂z` at `z` (after [`Self::eval_nodes`] at the same point): the
    /// product rule on the lemmas' derivatives, which
    /// [`Self::lemma_jacobians`] computes (once, when they are affine).
    fn node_jacobian(&self, z: &[f64], w: &mut Work) {
        let (np, na, nz, nq) = (self.frame.np(), self.frame.na, self.nz, self.nq);
        if !w.lemma_jac_ok {
            self.lemma_jacobians(z, w);
            w.lemma_jac_ok = self.map.affine();
        }
        let h = 1.0 / w.dt;
        for (hz, dtz) in w.hz.iter_mut().zip(&w.dtz) {
            *hz = -h * h * dtz;
        }
        for k in 0..np {
            let v = w.v.each_ref().map(|x| x[k]);
            let rows = k * nz..(k + 1) * nz;
            let node = &mut w.qz[k * nq * nz..(k + 1) * nq * nz];
            for c in 0..na {
                let i = c * np + k;
                let cols = i * nz..(i + 1) * nz;
                let tangents = mc::ComponentTangents {
                    r_ref: &w.refz[c * nz..(c + 1) * nz],
                    sigma: &w.hz,
                    v: w.vz.each_ref().map(|x| &x[rows.clone()]),
                    p: w.pz.each_ref().map(|x| &x[cols.clone()]),
                };
                // this node's rows of r, ṙ and r̈ in component c
                let out = [c, na + c, 2 * na + c].map(|a| a * nz..(a + 1) * nz);
                let out = node.get_disjoint_mut(out).expect("distinct rows");
                let p = w.p.each_ref().map(|x| x[i]);
                mc::component_scaled_jacobian(w.r_ref[c], h, v, p, &tangents, out);
            }
            let base = k * nq * nz + 3 * na * nz;
            w.qz[base..base + nz].copy_from_slice(&w.dtz);
        }
    }

    /// The values at `z` and, with `derivatives`, the gradient and the
    /// Jacobians, in one walk over the nodes (NaN where the lemmas fail).
    /// Cached: the SQP asks for the values and then the derivatives of a point.
    fn ensure(&mut self, z: &[f64], derivatives: bool) -> Result<(), EvalError> {
        let same = self.w.at == z;
        if same && self.w.level > u8::from(derivatives) {
            return Ok(());
        }
        let values = !same || self.w.level == 0;
        if values && self.eval_nodes(z).is_err() {
            let w = &mut self.w;
            w.cost = f64::NAN;
            for b in [
                &mut w.c_eq,
                &mut w.c_ineq,
                &mut w.grad,
                &mut w.jac_eq,
                &mut w.jac_ineq,
            ] {
                b.fill(f64::NAN);
            }
            w.level = 2;
            w.at.copy_from_slice(z);
            return Ok(());
        }
        let (np, nz, nq) = (self.frame.np(), self.nz, self.nq);
        let mut w = std::mem::take(&mut self.w);
        if derivatives {
            self.node_jacobian(z, &mut w);
            w.grad.fill(0.0);
            w.jac_eq.fill(0.0);
            w.jac_ineq.fill(0.0);
        }
        let (rated, r) = (self.rates.len() > 0, self.rates.controls.len());
        let mut total = 0.0;
        for k in 0..np {
            let (e0, e1) = (self.eq_off[k], self.eq_off[k + 1]);
            let (i0, i1) = (self.ineq_off[k], self.ineq_off[k + 1]);
            let (ctx, tau, q) = (
                self.node(k),
                self.frame.grid.tau[k],
                &w.q[k * nq..(k + 1) * nq],
            );
            let qz = &w.qz[k * nq * nz..(k + 1) * nq * nz];
            if values {
                let mut cost = 0.0;
                flat::node_functions(
                    &self.problem,
                    &ctx,
                    q,
                    &mut cost,
                    &mut w.eq_f,
                    &mut w.ineq_f,
                );
                w.c_eq[e0..e1].copy_from_slice(&w.eq_f[..e1 - e0]);
                w.c_ineq[i0..i1].copy_from_slice(&w.ineq_f[..i1 - i0]);
                total += cost;
                if rated {
                    let out = &mut w.rs[k * r..(k + 1) * r];
                    super::rates::scaled_controls(&self.problem, tau, q, &self.rates.controls, out);
                }
            }
            if derivatives {
                w.local_jac.chain_node(
                    &self.problem,
                    &ctx,
                    q,
                    qz,
                    w.eq_f.len(),
                    &mut w.grad,
                    &mut w.jac_eq[e0 * nz..e1 * nz],
                    &mut w.jac_ineq[i0 * nz..i1 * nz],
                );
                if rated {
                    let controls = &self.rates.controls;
                    w.local_rates
                        .jacobian(&self.problem, tau, q, controls, &mut w.rate_local);
                    let out = &mut w.rsz[k * r * nz..(k + 1) * r * nz];
                    flat::chain_rows(&w.rate_local, qz, nq, nz, out, false);
                }
            }
        }
        let (g0, r0, d1) = (
            self.eq_off[np],
            self.ineq_off[np],
            &self.frame.grid.nodal[1],
        );
        for (j, row) in self.map.pcp_rows().iter().enumerate() {
            if values {
                w.c_eq[g0 + j] = row.iter().zip(&w.v[0]).map(|(g, v)| g * (v - 1.0)).sum();
            }
            if derivatives {
                let out = &mut w.jac_eq[(g0 + j) * nz..(g0 + j + 1) * nz];
                flat::chain_rows(row, &w.vz[0], np, nz, out, true);
            }
        }
        if rated && values {
            self.rates.values(d1, &w.rs, &mut w.c_ineq[r0..]);
        }
        if rated && derivatives {
            self.rates
                .jacobian(d1, &w.rsz, nz, &mut w.jac_ineq[r0 * nz..]);
        }
        if values {
            w.cost = total;
        }
        w.level = 1 + u8::from(derivatives);
        w.at.copy_from_slice(z);
        self.w = w;
        Ok(())
    }

    /// The curvature of the rule at node `k` weighted by `w.gloc = ∂ℓ_k/∂q_k`
    /// (the node's Lagrangian gradient), added to `w.hess` (lower triangle,
    /// row-major `nz × nz`); accumulates `∂ℓ_k/∂h` into `sigma` (the curvature
    /// of `h(Δt)` is added once for all nodes). With non-affine lemmas,
    /// `∂ℓ_k/∂v` and `∂ℓ_k/∂P` through the node's linear maps into `w.gzeta`.
    fn rule_curvature(&self, k: usize, w: &mut Work, sigma: &mut f64) {
        let (np, na, nz) = (self.frame.np(), self.frame.na, self.nz);
        let m = self.map.prey_len();
        let h = 1.0 / w.dt;
        for c in 0..na {
            let g = [w.gloc[c], w.gloc[na + c], w.gloc[2 * na + c]];
            if g == [0.0; 3] {
                continue;
            }
            let i = c * np + k;
            let (v, p) = (w.v.each_ref().map(|x| x[k]), w.p.each_ref().map(|x| x[i]));
            // rows of ∂w/∂z for w = (v, v', v'', p, p', p'', r_ref, h)
            let [v0, v1, v2] = w.vz.each_ref().map(|x| &x[k * nz..(k + 1) * nz]);
            let [p0, p1, p2] = w.pz.each_ref().map(|x| &x[i * nz..(i + 1) * nz]);
            let rows = [
                v0,
                v1,
                v2,
                p0,
                p1,
                p2,
                &w.refz[c * nz..(c + 1) * nz],
                &w.hz[..],
            ];
            for ((a, row), idx) in rows.iter().enumerate().zip(&mut w.nonzero) {
                w.wz[a * nz..(a + 1) * nz].copy_from_slice(row);
                idx.clear();
                idx.extend((0..nz).filter(|&i| row[i] != 0.0));
            }
            for (a, b, coef) in mc::component_scaled_curvature(w.r_ref[c], h, v, p, g) {
                if coef != 0.0 {
                    // a diagonal pair is coef x xᵀ, which add_sym_outer doubles
                    let coef = if a == b { 0.5 * coef } else { coef };
                    add_sym_outer(w, nz, coef, a, b);
                }
            }
            let grad = mc::component_scaled_gradient(w.r_ref[c], h, v, p, g);
            *sigma += grad[7];
            if self.map.affine() {
                continue;
            }
            // ∂ℓ_k/∂v and ∂ℓ_k/∂P through the rows k of the linear maps
            let [_, d1, d2] = &self.frame.grid.nodal;
            w.gzeta[k] += grad[0];
            for l in 0..np {
                w.gzeta[l] += grad[1] * d1[k * np + l] + grad[2] * d2[k * np + l];
            }
            let b = self.map.prey_basis();
            for (j, x) in w.gzeta[np + c * m..np + (c + 1) * m].iter_mut().enumerate() {
                *x += grad[3] * b[0][k * m + j]
                    + grad[4] * b[1][k * m + j]
                    + grad[5] * b[2][k * m + j];
            }
        }
    }

    /// The curvature of the lemma outputs, `Σ_i (∂L/∂ζ_i) ∇²_z ζ_i` over the
    /// PCPs and prey parameters `ζ`, added to `w.hess` (only needed where the
    /// lemmas are not affine). `w.gzeta` holds `∂L/∂ζ`.
    fn lemma_curvature(&self, z: &[f64], w: &mut Work) {
        let (np, nz) = (self.frame.np(), self.nz);
        for (i, x) in w.zh.iter_mut().enumerate() {
            *x = HyperDual64::from(z[i]);
        }
        for a in 0..nz {
            for b in 0..=a {
                w.zh[a].eps1 = 1.0;
                w.zh[b].eps2 = 1.0;
                let ok = self
                    .prep(&w.zh, &mut w.vh, &mut w.preyh, &mut w.refh)
                    .is_ok();
                w.zh[a].eps1 = 0.0;
                w.zh[b].eps2 = 0.0;
                if !ok {
                    continue;
                }
                let hab: f64 = w.gzeta[..np]
                    .iter()
                    .zip(&w.vh)
                    .chain(w.gzeta[np..].iter().zip(&w.preyh))
                    .map(|(g, x)| g * x.eps1eps2)
                    .sum();
                w.hess[a * nz + b] += hab;
            }
        }
    }

    /// The [`Solution`] at the SQP's point `result.x`, with the dense check on
    /// `samples` samples where they are given.
    fn build_solution(
        &mut self,
        result: &SqpResult,
        samples: Option<usize>,
    ) -> Result<Solution, TranscribeError> {
        let x = &result.x;
        let cost = self.objective(x).unwrap_or(result.f);
        self.eval_nodes(x)?;
        let tf = self.tf_of(x);
        let multipliers = flat::multipliers(
            result,
            self.frame.np(),
            self.problem.obstacles().len(),
            &self.eq_off,
            &self.ineq_off,
            |k| self.node(k),
        );
        let at = Evaluated {
            pcps: &self.w.v[0],
            prey: &self.w.prey,
            prey_nodes: &self.w.p[0],
            reference: &self.w.r_ref,
            tf,
        };
        let parts = FlatParts {
            method: P::METHOD,
            cost,
            tf,
            q: self.w.q.clone(),
            multipliers,
            dimensions: self.dimensions(),
            extras: self.map.method_data(&self.frame, &at),
            finite: x.iter().all(|v| v.is_finite()),
        };
        let mut sol = flat::solution(&self.problem, result, parts, samples)?;
        self.explain_overdetermined(result, &mut sol);
        Ok(sol)
    }

    /// Names the reason of an infeasible end in a subspace with more
    /// equality rows than variables: a fixed prey leaves one PCP per node,
    /// and a model with a flat equality at every node (the boat's
    /// `|ṙ − c| = V`) asks one equation of it, plus the end conditions. Such
    /// a subspace holds a feasible path only where the equations happen to
    /// agree (a uniform current on the straight line); otherwise the SQP's
    /// QPs are inconsistent from the first iteration and its penalty grows
    /// until it gives up. The end is then the subspace's, not the solver's:
    /// [`Status::LocallyInfeasible`] with the counts.
    fn explain_overdetermined(&self, result: &SqpResult, sol: &mut Solution) {
        let stalled = matches!(
            result.status,
            Status::LocallyInfeasible | Status::NumericalError | Status::MaxIterations
        );
        if !stalled || self.m_eq <= self.nz || result.kkt.feasibility_unscaled <= 1e-6 {
            return;
        }
        if result.status != Status::MaxIterations {
            sol.status = Status::LocallyInfeasible;
        }
        sol.message = format!(
            "the {} subspace is over-determined: {} equality constraints (the model's flat \
             equalities and the end conditions at the nodes) on {} variables, and no path of \
             it meets them (largest violation {:.3e}); give the prey free parameters (a \
             free-polynomial prey, BVMC) ({})",
            P::METHOD,
            self.m_eq,
            self.nz,
            result.kkt.feasibility_unscaled,
            result.message
        );
    }
}

/// `out = B X` for row-major `B` (`rows × m`) and `X` (`m × nz`), skipping
/// the zero entries of `X` (most rows of `∂v/∂z` and `∂P/∂z` have one entry
/// or none).
fn apply_map(b: &[f64], m: usize, x: &[f64], nz: usize, out: &mut [f64]) {
    let rows = b.len() / m;
    out.fill(0.0);
    for l in 0..m {
        for (col, &xl) in x[l * nz..(l + 1) * nz].iter().enumerate() {
            if xl != 0.0 {
                for i in 0..rows {
                    out[i * nz + col] += b[i * m + l] * xl;
                }
            }
        }
    }
}

/// `hess += coef (x yᵀ + y xᵀ)` on the lower triangle, with `x`, `y` rows
/// `a`, `b` of `w.wz`, visiting only their nonzero entries (`w.nonzero`).
fn add_sym_outer(w: &mut Work, nz: usize, coef: f64, a: usize, b: usize) {
    let (x, y) = (&w.wz[a * nz..(a + 1) * nz], &w.wz[b * nz..(b + 1) * nz]);
    for &i in &w.nonzero[a] {
        for &j in &w.nonzero[b] {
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

impl<M: Model, P: Parameterization> NlpProblem for FlatNlp<M, P> {
    fn dims(&self) -> Dims {
        Dims::new(self.nz, self.m_eq, self.m_ineq)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        flat::variable_bounds(self.tf, &self.problem, lb, ub);
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.ensure(x, false)?;
        Ok(self.w.cost)
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.ensure(x, true)?;
        g.copy_from_slice(&self.w.grad);
        Ok(())
    }

    fn constraints(
        &mut self,
        x: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        self.ensure(x, false)?;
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
        self.ensure(x, true)?;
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

    fn preferred_hessian(&self) -> HessianMode {
        self.map
            .preferred_hessian(&self.frame, matches!(self.tf, Tf::Fixed(_)))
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
        self.lagrangian_hessian(x, obj_factor, lambda_eq, lambda_ineq, None, out)
    }
}

impl<M: Model, P: Parameterization> FlatNlp<M, P> {
    /// The exact Lagrangian Hessian, with `Σ_k w_kᵀ ∇²r_a,k` for the
    /// position weights `w_k` where they are given (rows between the nodes,
    /// [`TranscribedNlp::hessian_with_positions`]): they join each node's
    /// `∇_q ℓ_k` before the rule's curvature, which then carries them.
    fn lagrangian_hessian(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        position_weights: Option<&[[f64; 2]]>,
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.ensure(x, true)?;
        let (np, nq, nz) = (self.frame.np(), self.nq, self.nz);
        let mut w = std::mem::take(&mut self.w);
        w.hess.fill(0.0);
        w.gzeta.fill(0.0);
        if w.grad.iter().any(|g| !g.is_finite()) {
            out.fill(f64::NAN);
            self.w = w;
            return Ok(());
        }
        let mut sigma = 0.0;
        let r = self.rates.controls.len();
        if r > 0 {
            let r0 = self.ineq_off[np];
            self.rates
                .input_weights(&self.frame.grid.nodal[1], &lambda_ineq[r0..], &mut w.rate_w);
        }
        for k in 0..np {
            let (q, qz) = (
                &w.q[k * nq..(k + 1) * nq],
                &w.qz[k * nq * nz..(k + 1) * nq * nz],
            );
            // (∂q/∂z)ᵀ ∇²_q ℓ_k (∂q/∂z), and ∇_q ℓ_k
            let weights = flat::NodeWeights {
                objective: obj_factor,
                eq: &lambda_eq[self.eq_off[k]..],
                ineq: &lambda_ineq[self.ineq_off[k]..],
            };
            let (ctx, cap) = (self.node(k), w.eq_f.len());
            w.local_hess.chain_node(
                &self.problem,
                &ctx,
                q,
                qz,
                weights,
                cap,
                &mut w.hess,
                &mut w.gloc,
            );
            if let Some(weights) = position_weights {
                w.gloc[0] += weights[k][0];
                w.gloc[1] += weights[k][1];
            }
            // the rate rows' share: Σ_j ω_kj s_j(q_k), linear in the s
            let weights = &w.rate_w[k * r..(k + 1) * r];
            if weights.iter().any(|&x| x != 0.0) {
                let (tau, controls) = (self.frame.grid.tau[k], &self.rates.controls);
                let (hess, grad) = (&mut w.rate_hess, &mut w.rate_grad);
                w.local_rates
                    .hessian(&self.problem, tau, q, controls, weights, hess, grad);
                flat::add_chained(&w.rate_hess, qz, nq, nz, &mut w.rate_tq, &mut w.hess);
                for (g, x) in w.gloc.iter_mut().zip(&w.rate_grad) {
                    *g += x;
                }
            }
            // the curvature of q(z) itself
            self.rule_curvature(k, &mut w, &mut sigma);
        }
        // h = 1/Δt with Δt affine in z: ∇²h = (2/h) ∇h ∇hᵀ
        if sigma != 0.0 {
            w.wz[7 * nz..8 * nz].copy_from_slice(&w.hz);
            w.nonzero[7].clear();
            w.nonzero[7].extend((0..nz).filter(|&i| w.hz[i] != 0.0));
            let coef = sigma * w.dt;
            add_sym_outer(&mut w, nz, coef, 7, 7);
        }
        if !self.map.affine() {
            let g0 = self.eq_off[np];
            for (j, coef) in self.map.pcp_rows().iter().enumerate() {
                for (gz, &c) in w.gzeta.iter_mut().zip(coef) {
                    *gz += lambda_eq[g0 + j] * c;
                }
            }
            self.lemma_curvature(x, &mut w);
        }
        let lower = (0..nz).flat_map(|i| &w.hess[i * nz..=i * nz + i]);
        out.iter_mut().zip(lower).for_each(|(o, &h)| *o = h);
        self.w = w;
        Ok(())
    }
}

impl<M: Model, P: Parameterization> TranscribedNlp for FlatNlp<M, P> {
    fn dimensions(&self) -> Dimensions {
        Dimensions {
            nodes: self.frame.np(),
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
        self.build_solution(result, Some(samples))
    }

    fn unchecked_solution(&mut self, result: &SqpResult) -> Result<Solution, TranscribeError> {
        self.build_solution(result, None)
    }

    /// Every variable may move a node's position (the prey's control points
    /// and the final time move them all); planar problems only.
    fn node_position_support(&self) -> Option<Vec<Vec<usize>>> {
        (self.frame.na == 2).then(|| vec![(0..self.nz).collect(); self.frame.np()])
    }

    fn node_positions(&mut self, z: &[f64], out: &mut [[f64; 2]]) -> Result<(), EvalError> {
        self.ensure(z, false)?;
        let nq = self.nq;
        let failed = self.w.cost.is_nan();
        for (k, p) in out.iter_mut().enumerate() {
            *p = if failed {
                [f64::NAN; 2]
            } else {
                [self.w.q[k * nq], self.w.q[k * nq + 1]]
            };
        }
        Ok(())
    }

    fn final_time(&mut self, z: &[f64]) -> Result<f64, EvalError> {
        Ok(self.tf_of(z))
    }

    fn hessian_with_positions(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        position_weights: &[[f64; 2]],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let weights = Some(position_weights);
        self.lagrangian_hessian(x, obj_factor, lambda_eq, lambda_ineq, weights, out)
    }

    fn final_time_variable(&self) -> Option<(usize, f64)> {
        match self.tf {
            Tf::Free { index, scale } => Some((index, scale)),
            Tf::Fixed(_) => None,
        }
    }

    fn node_position_jacobian(
        &mut self,
        z: &[f64],
        out: &mut [Vec<[f64; 2]>],
    ) -> Result<(), EvalError> {
        self.ensure(z, true)?;
        let (nq, nz) = (self.nq, self.nz);
        // NaN where the lemmas failed at `z` (the gradient says so)
        let failed = self.w.grad.iter().any(|g| g.is_nan());
        for (k, d) in out.iter_mut().enumerate() {
            let rows = &self.w.qz[k * nq * nz..];
            for (j, e) in d.iter_mut().enumerate() {
                *e = if failed {
                    [f64::NAN; 2]
                } else {
                    [rows[j], rows[nz + j]]
                };
            }
        }
        Ok(())
    }
}

/// Derivative checks of an NLP against central differences, shared by the
/// tests of every parameterization.
#[cfg(test)]
pub(super) mod checks {
    use crate::model::DoubleIntegrator;
    use crate::nlp::NlpProblem;
    use crate::problem::{Cost, FinalTime, Problem};

    /// A planar double integrator with prescribed end velocities and a
    /// moving target (BC3): the lemmas compute PCPs and prey parameters, and
    /// they are not affine in the final time.
    pub fn bc3_moving() -> Problem<DoubleIntegrator> {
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

    /// A seeded pseudo-random sequence in [-1, 1] (xorshift).
    pub struct Rng(pub u64);

    impl Rng {
        pub fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// Moves every coordinate of `x` by up to `amount`.
    pub fn wiggle(x: &mut [f64], amount: f64) {
        for (i, v) in x.iter_mut().enumerate() {
            *v += amount * ((i as f64 * 1.7).sin());
        }
    }

    /// The constraint Jacobians as dense row-major matrices (duplicate
    /// entries summed, as the solver does).
    pub fn dense_jacobians(nlp: &mut impl NlpProblem, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let d = nlp.dims();
        let mut je = vec![0.0; d.m_eq * d.n];
        let mut ji = vec![0.0; d.m_ineq * d.n];
        let (pe, pi) = nlp.jacobian_pattern();
        let (mut ve, mut vi) = (vec![0.0; pe.len()], vec![0.0; pi.len()]);
        nlp.jacobian_values(x, &mut ve, &mut vi).unwrap();
        for (k, v) in ve.iter().enumerate() {
            je[pe.rows()[k] * d.n + pe.cols()[k]] += *v;
        }
        for (k, v) in vi.iter().enumerate() {
            ji[pi.rows()[k] * d.n + pi.cols()[k]] += *v;
        }
        (je, ji)
    }

    /// The gradient and the constraint Jacobians against central differences
    /// (relative tolerance `tol`).
    pub fn check_derivatives(nlp: &mut impl NlpProblem, x: &[f64], tol: f64, label: &str) {
        let d = nlp.dims();
        let mut g = vec![0.0; d.n];
        nlp.gradient(x, &mut g).unwrap();
        let (je, ji) = dense_jacobians(nlp, x);
        let mut xp = x.to_vec();
        let (mut ep, mut em) = (vec![0.0; d.m_eq], vec![0.0; d.m_eq]);
        let (mut ip, mut im) = (vec![0.0; d.m_ineq], vec![0.0; d.m_ineq]);
        let close = |a: f64, b: f64| (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()));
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
    pub fn check_hessian<N: NlpProblem>(nlp: &mut N, x: &[f64], seed: u64, label: &str) {
        let d = nlp.dims();
        let mut rng = Rng(seed);
        let lam: Vec<f64> = (0..d.m_eq).map(|_| rng.next()).collect();
        let mu: Vec<f64> = (0..d.m_ineq).map(|_| rng.next().abs()).collect();
        let obj = 0.7;
        let grad_l = |nlp: &mut N, x: &[f64]| -> Vec<f64> {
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
}

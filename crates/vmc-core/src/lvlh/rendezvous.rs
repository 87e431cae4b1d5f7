//! Energy-optimal motion-camouflage rendezvous in the LVLH frame: minimize
//! `J = ∫ ‖a‖² dt` over the shadower's thrust subject to the CW dynamics
//! (Eq. 7.1) and the MC constraint toward a free (moving) shadowee, with a
//! fixed reference point or, in [`McRendezvous::solve_free_reference`], the
//! reference point a variable within a box (for all three transcriptions).
//!
//! On the MC path `r_a = r_ref + ν (r_p(t) − r_ref)` (Eq. 2.1) the thrust is
//! algebraic in the PCP through the compact form of
//! [`super::motion_camouflage`], `a = A(t) [ν̈, ν̇, ν]ᵀ − b + ν a_p`, so the
//! PCP `ν(t)` is the only unknown. The ends follow Algorithm 7.1: the shadower
//! starts at the reference point (`ν(t0) = 0`) with the PCP rate
//! `ν̇(t0) = ν̇_0`, so its start state is `(r_ref, ν̇_0 (r_p(t0) − r_ref))`,
//! and it ends on the shadowee (`ν(t_f) = 1`) with `ν̇(t_f) = ν̇_f`; `ν̇_f = 0`
//! is a rendezvous with the shadowee's velocity. Three transcriptions of the
//! same problem ([`RendezvousMethod`]):
//!
//! - **VMC** (polynomial, Ch. 3): `ν` at N + 1 LGL nodes, `ν̇ = D ν`,
//!   `ν̈ = D² ν`, the cost by LGL quadrature.
//! - **BVMC** (Ch. 5 with the B-spline on the PCP, since the shadowee's
//!   motion is known): `ν = Σ B_i(t) c_i`, a clamped uniform B-spline with
//!   exact derivatives, the cost by composite LGL quadrature on each knot span.
//! - **Baseline** (full space): states and controls at N + 1 LGL nodes with
//!   the collocated dynamics `D x = f(x, u)`, the same end states, and the MC
//!   condition as line-of-sight constraints at the interior nodes: two rows
//!   `e_{k,m}ᵀ (r_k − r_ref) = 0` per node, with `e_{k,1}, e_{k,2}` orthonormal
//!   to `r_p(t_k) − r_ref`.
//!
//! With a fixed reference the cost is quadratic and every constraint linear
//! in each transcription's variables, so each NLP is a QP; it is solved on the
//! project's SQP ([`crate::nlp`]) with its exact (constant) Hessian, in the
//! orbit's natural units (length `ℓ = ‖r_p(t0) − r_ref‖`, time `1/n`).
//!
//! No MC path can beat the unconstrained minimum-energy CW transfer between
//! the same two states in the same time, which has the closed form of the
//! controllability Gramian ([`GramianRendezvous`]): with `d = x_f − Φ(T) x_0`,
//! `W(T) = ∫_0^T Φ(T − s) B Bᵀ Φ(T − s)ᵀ ds`, the optimal thrust is
//! `u(t) = Bᵀ Φ(T − t)ᵀ W⁻¹ d` and `J* = dᵀ W⁻¹ d`. `W` comes from Van Loan's
//! block exponential, `Φ` from the CW closed form.
//!
//! The dissertation states no such problem and gives no LVLH numbers: every
//! scenario in the tests and benches is the project's own.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use crate::bspline::BSplineBasis;
use crate::collocation::{Barycentric, Lgl};
use crate::mc::{Motion, Pcp};
use crate::model::{ClohessyWiltshire, Model};
use crate::nlp::{Dims, EvalError, NlpProblem, Pattern, SqpResult, SqpSettings, SqpSolver};

use super::motion_camouflage::{compact_form, required_thrust};
use super::{LvlhError, finite, finite_all};

mod free_reference;

/// The energy-optimal MC rendezvous problem (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct McRendezvous {
    cw: ClohessyWiltshire,
    shadowee0: [f64; 6],
    t0: f64,
    t_f: f64,
    r_ref: [f64; 3],
    nu_dot: [f64; 2],
}

/// A transcription of [`McRendezvous`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RendezvousMethod {
    /// Polynomial VMC: the PCP at `nodes` LGL points (`nodes ≥ 5`).
    Vmc {
        /// Number of LGL points N + 1.
        nodes: usize,
    },
    /// BVMC: the PCP as a clamped uniform B-spline.
    Bvmc {
        /// Number of control points (at least `degree + 1` and 5).
        n_control: usize,
        /// Spline degree (2 to 9: `ν̈` must exist).
        degree: usize,
        /// LGL points per knot span of the cost quadrature (at least 3).
        nodes_per_span: usize,
    },
    /// The full-space LGL baseline with line-of-sight constraints
    /// (`nodes ≥ 3` LGL points).
    Baseline {
        /// Number of LGL points N + 1.
        nodes: usize,
    },
}

/// A solved transcription: the plan at its quadrature nodes, and at any time
/// through its own representation.
#[derive(Debug, Clone)]
pub struct RendezvousPlan {
    /// The transcription.
    pub method: RendezvousMethod,
    /// The reference point.
    pub r_ref: [f64; 3],
    /// The quadrature (for the baseline: collocation) node times, ascending.
    pub times: Vec<f64>,
    /// The quadrature weights (sum `t_f − t0`).
    pub weights: Vec<f64>,
    /// The shadower's state `(r, ṙ)` at the nodes.
    pub states: Vec<[f64; 6]>,
    /// The thrust acceleration at the nodes.
    pub thrust: Vec<[f64; 3]>,
    /// The PCP at the nodes; for the baseline the projection
    /// `(r − r_ref)·q / ‖q‖²` with `q = r_p − r_ref`.
    pub nu: Vec<f64>,
    /// `J = ∫ ‖a‖² dt` by the method's quadrature (L²/s³).
    pub cost: f64,
    /// The SQP's report (check `sqp.status`).
    pub sqp: SqpResult,
    curve: Curve,
    problem: McRendezvous,
}

#[derive(Debug, Clone)]
enum Curve {
    Polynomial {
        interp: Barycentric,
        nu: Vec<f64>,
    },
    Spline {
        basis: BSplineBasis,
        control: Vec<f64>,
    },
    States {
        interp: Barycentric,
    },
}

/// The PCP's representation without its coefficients.
#[derive(Debug, Clone)]
enum CurveKind {
    Polynomial(Barycentric),
    Spline(BSplineBasis),
}

impl CurveKind {
    fn with(self, c: Vec<f64>) -> Curve {
        match self {
            Self::Polynomial(interp) => Curve::Polynomial { interp, nu: c },
            Self::Spline(basis) => Curve::Spline { basis, control: c },
        }
    }
}

/// VMC's and BVMC's PCP at their quadrature nodes: `ν = b[0] c`,
/// `ν̇ = b[1] c`, `ν̈ = b[2] c` (physical time).
struct PcpBasis {
    times: Vec<f64>,
    weights: Vec<f64>,
    b: [DMatrix<f64>; 3],
    curve: CurveKind,
}

impl McRendezvous {
    /// The problem for the orbit `cw`, the free shadowee's state
    /// `shadowee0 = (r, ṙ)` at `t0`, the final time `t_f`, the reference
    /// `r_ref` and the PCP rates `nu_dot0 = ν̇(t0)` and `nu_dot_f = ν̇(t_f)`.
    ///
    /// # Errors
    ///
    /// [`LvlhError::NonFinite`] naming the input, [`LvlhError::NonPositiveDuration`]
    /// for `t_f <= t0`, [`LvlhError::ReferenceOnShadowee`] when `r_ref` is the
    /// shadowee's start, and an invalid orbit.
    pub fn new(
        cw: ClohessyWiltshire,
        shadowee0: [f64; 6],
        t0: f64,
        t_f: f64,
        r_ref: [f64; 3],
        nu_dot0: f64,
        nu_dot_f: f64,
    ) -> Result<Self, LvlhError> {
        cw.validate()?;
        finite_all("shadowee0", &shadowee0)?;
        finite("t0", t0)?;
        finite("t_f", t_f)?;
        finite_all("r_ref", &r_ref)?;
        finite("nu_dot0", nu_dot0)?;
        finite("nu_dot_f", nu_dot_f)?;
        if t_f <= t0 {
            return Err(LvlhError::NonPositiveDuration { t_f, t0 });
        }
        let distance = norm(&sub(&shadowee0[..3], &r_ref));
        let scale = norm(&r_ref).max(norm(&shadowee0[..3]));
        if distance <= 1e-12 * scale || distance == 0.0 {
            return Err(LvlhError::ReferenceOnShadowee { distance });
        }
        Ok(Self {
            cw,
            shadowee0,
            t0,
            t_f,
            r_ref,
            nu_dot: [nu_dot0, nu_dot_f],
        })
    }

    /// The orbit.
    pub fn cw(&self) -> &ClohessyWiltshire {
        &self.cw
    }

    /// `(t0, t_f)`.
    pub fn interval(&self) -> (f64, f64) {
        (self.t0, self.t_f)
    }

    /// The reference point.
    pub fn r_ref(&self) -> [f64; 3] {
        self.r_ref
    }

    /// The free shadowee's motion at `t` (closed form; `r_ddot` is its drift,
    /// so `a_p = 0`).
    pub fn shadowee(&self, t: f64) -> Motion<f64, 3> {
        let s = self.cw.propagate(&self.shadowee0, t - self.t0);
        Motion {
            r: [s[0], s[1], s[2]],
            r_dot: [s[3], s[4], s[5]],
            r_ddot: self.cw.drift(&s[..3], &s[3..]),
        }
    }

    /// The shadower's MC state at `t` for the PCP `pcp`.
    pub fn mc_state(&self, t: f64, pcp: &Pcp<f64>) -> [f64; 6] {
        let s = self.shadowee(t);
        let q = sub(&s.r, &self.r_ref);
        std::array::from_fn(|i| {
            if i < 3 {
                self.r_ref[i] + pcp.v * q[i]
            } else {
                pcp.v_dot * q[i - 3] + pcp.v * s.r_dot[i - 3]
            }
        })
    }

    /// The shadower's start state `(r_ref, ν̇_0 (r_p(t0) − r_ref))`.
    pub fn start_state(&self) -> [f64; 6] {
        self.mc_state(
            self.t0,
            &Pcp {
                v: 0.0,
                v_dot: self.nu_dot[0],
                v_ddot: 0.0,
            },
        )
    }

    /// The shadower's end state `(r_p(t_f), ṙ_p(t_f) + ν̇_f (r_p(t_f) − r_ref))`.
    pub fn end_state(&self) -> [f64; 6] {
        self.mc_state(
            self.t_f,
            &Pcp {
                v: 1.0,
                v_dot: self.nu_dot[1],
                v_ddot: 0.0,
            },
        )
    }

    /// The unconstrained minimum-energy CW transfer between the same states
    /// in the same time: a lower bound on every MC path's cost.
    ///
    /// # Errors
    ///
    /// As [`GramianRendezvous::new`].
    pub fn gramian_minimum(&self) -> Result<GramianRendezvous, LvlhError> {
        GramianRendezvous::new(
            self.cw,
            self.start_state(),
            self.end_state(),
            self.t0,
            self.t_f,
        )
    }

    /// Solves one transcription on the SQP with `settings`.
    ///
    /// # Errors
    ///
    /// [`LvlhError::OutOfRange`] naming a node, control-point or degree count
    /// out of range, [`LvlhError::SingularGeometry`] when the line of sight
    /// vanishes at a node (the shadowee passes through the reference point).
    /// A solve that does not converge is a status in `sqp.status`.
    pub fn solve(
        &self,
        method: RendezvousMethod,
        settings: &SqpSettings,
    ) -> Result<RendezvousPlan, LvlhError> {
        if let RendezvousMethod::Baseline { nodes } = method {
            at_least("nodes", nodes, 3)?;
            return self.solve_baseline(nodes, settings);
        }
        let basis = self.pcp_basis(method)?;
        let (c, sqp) = self.solve_pcp(&basis.times, &basis.weights, &basis.b, settings)?;
        Ok(self.pcp_plan(method, basis.times, basis.weights, basis.curve.with(c), sqp))
    }

    /// VMC's and BVMC's PCP representation: its quadrature nodes and weights,
    /// and the matrices of `ν`, `ν̇`, `ν̈` at the nodes in its coefficients.
    fn pcp_basis(&self, method: RendezvousMethod) -> Result<PcpBasis, LvlhError> {
        match method {
            RendezvousMethod::Vmc { nodes } => {
                at_least("nodes", nodes, 5)?;
                let lgl = Lgl::new(nodes - 1)?;
                let times = lgl.times(self.t0, self.t_f)?;
                let d = lgl.differentiation_matrix_on(self.t0, self.t_f)?;
                let dd = &d * &d;
                let weights: Vec<f64> = lgl
                    .weights()
                    .iter()
                    .map(|w| 0.5 * (self.t_f - self.t0) * w)
                    .collect();
                Ok(PcpBasis {
                    times,
                    weights,
                    b: [DMatrix::identity(nodes, nodes), d, dd],
                    curve: CurveKind::Polynomial(lgl.interpolator(self.t0, self.t_f)?),
                })
            }
            RendezvousMethod::Bvmc {
                n_control,
                degree,
                nodes_per_span,
            } => {
                if !(2..=BSplineBasis::MAX_DEGREE).contains(&degree) {
                    return Err(LvlhError::OutOfRange {
                        field: "degree".into(),
                        requirement: "in 2..=9 (the PCP needs a second derivative)",
                        value: degree as f64,
                    });
                }
                at_least("n_control", n_control, (degree + 1).max(5))?;
                at_least("nodes_per_span", nodes_per_span, 3)?;
                let duration = LvlhError::NonPositiveDuration {
                    t_f: self.t_f,
                    t0: self.t0,
                };
                let basis = BSplineBasis::uniform(degree, n_control, self.t0, self.t_f)
                    .map_err(|_| duration.clone())?;
                let (times, weights) = composite_lgl(
                    &basis.knots()[degree..=n_control],
                    &Lgl::new(nodes_per_span - 1)?,
                );
                let mats = basis.matrices(&times, 2).map_err(|_| duration)?;
                Ok(PcpBasis {
                    times,
                    weights,
                    b: [mats[0].clone(), mats[1].clone(), mats[2].clone()],
                    curve: CurveKind::Spline(basis),
                })
            }
            RendezvousMethod::Baseline { .. } => Err(LvlhError::OutOfRange {
                field: "method".into(),
                requirement: "VMC or BVMC (the baseline has no PCP)",
                value: f64::NAN,
            }),
        }
    }

    /// Natural units: length `ℓ = ‖r_p(t0) − r_ref‖`, time `1/n`.
    fn length(&self) -> f64 {
        norm(&sub(&self.shadowee0[..3], &self.r_ref))
    }

    /// The line of sight `q = r_p(t) − r_ref` at each time, checked non-zero.
    fn lines(&self, times: &[f64]) -> Result<Vec<Motion<f64, 3>>, LvlhError> {
        let tol = 1e-9 * self.length();
        let motions: Vec<Motion<f64, 3>> = times.iter().map(|&t| self.shadowee(t)).collect();
        if motions.iter().any(|m| norm(&sub(&m.r, &self.r_ref)) <= tol) {
            return Err(LvlhError::SingularGeometry {
                rank: 0,
                unknowns: 1,
            });
        }
        Ok(motions)
    }

    /// VMC and BVMC: `ν = B₀ c`, `ν̇ = B₁ c`, `ν̈ = B₂ c` at the quadrature
    /// nodes (physical time), the cost `Σ w_k ‖a_k‖²`, four linear end rows.
    fn solve_pcp(
        &self,
        times: &[f64],
        weights: &[f64],
        b: &[DMatrix<f64>; 3],
        settings: &SqpSettings,
    ) -> Result<(Vec<f64>, SqpResult), LvlhError> {
        let (n, l) = (self.cw.mean_motion, self.length());
        let unit = ClohessyWiltshire { mean_motion: 1.0 };
        let r_ref = self.r_ref.map(|x| x / l);
        let nc = b[0].ncols();
        let nq = times.len();
        let motions = self.lines(times)?;
        // a_k = G_k c − b_k in natural units: G_k = A_k0 B₂ₖ/n² + A_k1 B₁ₖ/n + A_k2 B₀ₖ
        let mut g = DMatrix::<f64>::zeros(3 * nq, nc);
        let mut beta = DVector::<f64>::zeros(3 * nq);
        let mut w = DVector::<f64>::zeros(3 * nq);
        for (k, m) in motions.iter().enumerate() {
            let ms = Motion {
                r: m.r.map(|x| x / l),
                r_dot: m.r_dot.map(|x| x / (n * l)),
                r_ddot: [0.0; 3],
            };
            let (a, bk) = compact_form(&unit, &r_ref, &ms);
            for i in 0..3 {
                for j in 0..nc {
                    g[(3 * k + i, j)] = a[i][0] * b[2][(k, j)] / (n * n)
                        + a[i][1] * b[1][(k, j)] / n
                        + a[i][2] * b[0][(k, j)];
                }
                beta[3 * k + i] = bk[i];
                w[3 * k + i] = weights[k] * n;
            }
        }
        let last = nq - 1;
        let mut rows = DMatrix::<f64>::zeros(4, nc);
        for j in 0..nc {
            rows[(0, j)] = b[0][(0, j)];
            rows[(1, j)] = b[1][(0, j)] / n;
            rows[(2, j)] = b[0][(last, j)];
            rows[(3, j)] = b[1][(last, j)] / n;
        }
        let rhs = [0.0, self.nu_dot[0] / n, 1.0, self.nu_dot[1] / n];
        let wg = DMatrix::from_fn(3 * nq, nc, |i, j| w[i] * g[(i, j)]);
        let hessian = g.transpose() * &wg * 2.0;
        let mut nlp = QuadraticNlp {
            g,
            beta,
            w,
            hessian,
            rows,
            rhs: rhs.to_vec(),
            pattern_eq: Vec::new(),
            scratch: Vec::new(),
        };
        nlp.pattern_eq = nlp.rows.transpose().as_slice().to_vec();
        let x0 = self.pcp_guess(times, &b[0]);
        let mut solver = SqpSolver::new(settings.clone());
        let sqp = solver.solve(&mut nlp, &x0);
        Ok((sqp.x.clone(), sqp))
    }

    /// The guess `ν = (t − t0)/(t_f − t0)` through the basis `b0`: a
    /// least-squares fit.
    fn pcp_guess(&self, times: &[f64], b0: &DMatrix<f64>) -> Vec<f64> {
        let tau: Vec<f64> = times
            .iter()
            .map(|t| (t - self.t0) / (self.t_f - self.t0))
            .collect();
        b0.clone()
            .svd(true, true)
            .solve(&DVector::from_vec(tau), 1e-14)
            .map(|v| v.as_slice().to_vec())
            .unwrap_or_else(|_| vec![0.5; b0.ncols()])
    }

    fn pcp_plan(
        &self,
        method: RendezvousMethod,
        times: Vec<f64>,
        weights: Vec<f64>,
        curve: Curve,
        sqp: SqpResult,
    ) -> RendezvousPlan {
        let mut plan = RendezvousPlan {
            method,
            r_ref: self.r_ref,
            weights,
            states: Vec::new(),
            thrust: Vec::new(),
            nu: Vec::new(),
            cost: 0.0,
            sqp,
            curve,
            problem: self.clone(),
            times,
        };
        for k in 0..plan.times.len() {
            let t = plan.times[k];
            let p = plan.pcp_at(t);
            plan.nu.push(p.v);
            plan.states.push(self.mc_state(t, &p));
            let a = required_thrust(&self.cw, &self.r_ref, &p, &self.shadowee(t));
            plan.cost += plan.weights[k] * dot(&a, &a);
            plan.thrust.push(a);
        }
        plan
    }

    fn solve_baseline(
        &self,
        nodes: usize,
        settings: &SqpSettings,
    ) -> Result<RendezvousPlan, LvlhError> {
        let (n, l) = (self.cw.mean_motion, self.length());
        let (mesh, mut nlp) = self.baseline_nlp(nodes, 0)?;
        let (x_start, x_end) = (
            natural(&self.start_state(), n, l),
            natural(&self.end_state(), n, l),
        );
        for (k, s) in [(0, &x_start), (nodes - 1, &x_end)] {
            for (i, &si) in s.iter().enumerate() {
                nlp.push(node_var(k, i), 1.0);
                nlp.close_row(si);
            }
        }
        // line of sight at the interior nodes: two directions normal to q_k
        let r_ref = self.r_ref.map(|x| x / l);
        for (k, m) in mesh.motions.iter().enumerate().take(nodes - 1).skip(1) {
            let q = sub(&m.r, &self.r_ref);
            for e in normals(&q) {
                for (i, &ei) in e.iter().enumerate() {
                    nlp.push(node_var(k, i), ei);
                }
                nlp.close_row(dot(&e, &r_ref));
            }
        }
        let x0: Vec<f64> = (0..nlp.n)
            .map(|j| {
                let (k, i) = (j / 9, j % 9);
                if i < 6 {
                    let tau = (mesh.times[k] - self.t0) / (self.t_f - self.t0);
                    (1.0 - tau) * x_start[i] + tau * x_end[i]
                } else {
                    0.0
                }
            })
            .collect();
        let sqp = SqpSolver::new(settings.clone()).solve(&mut nlp, &x0);
        self.baseline_plan(mesh, sqp, l)
    }

    /// The baseline's LGL mesh and its NLP in natural units with `extra`
    /// variables after the `9 nodes` node variables: the cost and the
    /// collocated dynamics `D x − f(x, u) = 0`; the caller adds the end and
    /// line-of-sight rows.
    fn baseline_nlp(
        &self,
        nodes: usize,
        extra: usize,
    ) -> Result<(BaselineMesh, BaselineNlp), LvlhError> {
        let n = self.cw.mean_motion;
        let lgl = Lgl::new(nodes - 1)?;
        let times = lgl.times(self.t0, self.t_f)?;
        let d = lgl.differentiation_matrix_on(self.t0, self.t_f)? / n;
        let weights: Vec<f64> = lgl
            .weights()
            .iter()
            .map(|w| 0.5 * (self.t_f - self.t0) * w)
            .collect();
        let motions = self.lines(&times)?;
        let nv = 9 * nodes + extra;
        let mut hdiag = vec![0.0; nv];
        for (k, w) in weights.iter().enumerate() {
            for i in 6..9 {
                hdiag[node_var(k, i)] = 2.0 * w * n;
            }
        }
        let mut nlp = BaselineNlp {
            n: nv,
            rows: Vec::new(),
            cols: Vec::new(),
            vals: Vec::new(),
            rhs: Vec::new(),
            bilinear: Vec::new(),
            hdiag,
            lb: vec![f64::NEG_INFINITY; nv],
            ub: vec![f64::INFINITY; nv],
        };
        // collocation D x − f(x, u) = 0 (natural units, n = 1)
        for k in 0..nodes {
            for i in 0..6 {
                for j in 0..nodes {
                    nlp.push(node_var(j, i), d[(k, j)]);
                }
                match i {
                    0..=2 => nlp.push(node_var(k, 3 + i), -1.0),
                    3 => {
                        nlp.push(node_var(k, 0), -3.0);
                        nlp.push(node_var(k, 4), -2.0);
                        nlp.push(node_var(k, 6), -1.0);
                    }
                    4 => {
                        nlp.push(node_var(k, 3), 2.0);
                        nlp.push(node_var(k, 7), -1.0);
                    }
                    _ => {
                        nlp.push(node_var(k, 2), 1.0);
                        nlp.push(node_var(k, 8), -1.0);
                    }
                }
                nlp.close_row(0.0);
            }
        }
        Ok((
            BaselineMesh {
                lgl,
                times,
                weights,
                motions,
            },
            nlp,
        ))
    }

    /// The baseline's plan from the node variables of `sqp.x` (natural units
    /// of length `l`), with this problem's reference.
    fn baseline_plan(
        &self,
        mesh: BaselineMesh,
        sqp: SqpResult,
        l: f64,
    ) -> Result<RendezvousPlan, LvlhError> {
        let n = self.cw.mean_motion;
        let nodes = mesh.times.len();
        let mut states = Vec::with_capacity(nodes);
        let mut thrust = Vec::with_capacity(nodes);
        let mut nu = Vec::with_capacity(nodes);
        let mut cost = 0.0;
        for k in 0..nodes {
            let z = &sqp.x[node_var(k, 0)..node_var(k, 9)];
            let s: [f64; 6] = std::array::from_fn(|i| if i < 3 { z[i] * l } else { z[i] * n * l });
            let a: [f64; 3] = std::array::from_fn(|i| z[6 + i] * n * n * l);
            cost += mesh.weights[k] * dot(&a, &a);
            let q = sub(&mesh.motions[k].r, &self.r_ref);
            nu.push(dot(&sub(&s[..3], &self.r_ref), &q) / dot(&q, &q));
            states.push(s);
            thrust.push(a);
        }
        Ok(RendezvousPlan {
            method: RendezvousMethod::Baseline { nodes },
            r_ref: self.r_ref,
            curve: Curve::States {
                interp: mesh.lgl.interpolator(self.t0, self.t_f)?,
            },
            times: mesh.times,
            weights: mesh.weights,
            states,
            thrust,
            nu,
            cost,
            sqp,
            problem: self.clone(),
        })
    }
}

impl RendezvousPlan {
    /// The problem this plan solves.
    pub fn problem(&self) -> &McRendezvous {
        &self.problem
    }

    /// `(ν, ν̇, ν̈)` at any `t` in `[t0, t_f]` (clamped): the PCP's own
    /// representation for VMC and BVMC; for the baseline, the projection of
    /// the interpolated path on the line of sight (`ν̇ = ν̈ = NaN`).
    pub fn pcp_at(&self, t: f64) -> Pcp<f64> {
        let (t0, tf) = self.problem.interval();
        let t = t.clamp(t0, tf);
        match &self.curve {
            Curve::Polynomial { interp, nu } => {
                let (v, v_dot, v_ddot) =
                    interp
                        .eval_with_derivatives(nu, t)
                        .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
                Pcp { v, v_dot, v_ddot }
            }
            Curve::Spline { basis, control } => {
                let at = |k| basis.curve(control, t, k).unwrap_or(f64::NAN);
                Pcp {
                    v: at(0),
                    v_dot: at(1),
                    v_ddot: at(2),
                }
            }
            Curve::States { .. } => {
                let s = self.state_at(t);
                let q = sub(&self.problem.shadowee(t).r, &self.r_ref);
                Pcp {
                    v: dot(&sub(&s[..3], &self.r_ref), &q) / dot(&q, &q),
                    v_dot: f64::NAN,
                    v_ddot: f64::NAN,
                }
            }
        }
    }

    /// The planned state at any `t` in `[t0, t_f]` (clamped).
    pub fn state_at(&self, t: f64) -> [f64; 6] {
        let (t0, tf) = self.problem.interval();
        let t = t.clamp(t0, tf);
        match &self.curve {
            Curve::States { interp } => std::array::from_fn(|i| {
                let column: Vec<f64> = self.states.iter().map(|s| s[i]).collect();
                interp.eval(&column, t).unwrap_or(f64::NAN)
            }),
            _ => self.problem.mc_state(t, &self.pcp_at(t)),
        }
    }

    /// The planned thrust acceleration at any `t` in `[t0, t_f]` (clamped):
    /// the compact form on the PCP for VMC and BVMC, the interpolated
    /// controls for the baseline.
    pub fn thrust_at(&self, t: f64) -> [f64; 3] {
        let (t0, tf) = self.problem.interval();
        let t = t.clamp(t0, tf);
        match &self.curve {
            Curve::States { interp } => std::array::from_fn(|i| {
                let column: Vec<f64> = self.thrust.iter().map(|a| a[i]).collect();
                interp.eval(&column, t).unwrap_or(f64::NAN)
            }),
            _ => required_thrust(
                &self.problem.cw,
                &self.r_ref,
                &self.pcp_at(t),
                &self.problem.shadowee(t),
            ),
        }
    }
}

/// The minimum-energy CW transfer from `x0` at `t0` to `x_f` at `t_f`
/// (thrust unconstrained): the controllability-Gramian closed form of the
/// [module docs](self).
#[derive(Debug, Clone, PartialEq)]
pub struct GramianRendezvous {
    cw: ClohessyWiltshire,
    t0: f64,
    t_f: f64,
    x0: [f64; 6],
    /// `W⁻¹ d` in natural units.
    lambda: SVector<f64, 6>,
    length: f64,
    /// The minimum `J* = ∫ ‖u‖² dt` (L²/s³).
    pub cost: f64,
}

type M6 = SMatrix<f64, 6, 6>;

impl GramianRendezvous {
    /// The transfer between two states.
    ///
    /// # Errors
    ///
    /// [`LvlhError::NonFinite`] naming `x0`, `x_f`, `t0` or `t_f`,
    /// [`LvlhError::NonPositiveDuration`] for `t_f <= t0`, an invalid orbit.
    pub fn new(
        cw: ClohessyWiltshire,
        x0: [f64; 6],
        x_f: [f64; 6],
        t0: f64,
        t_f: f64,
    ) -> Result<Self, LvlhError> {
        cw.validate()?;
        finite_all("x0", &x0)?;
        finite_all("x_f", &x_f)?;
        finite("t0", t0)?;
        finite("t_f", t_f)?;
        if t_f <= t0 {
            return Err(LvlhError::NonPositiveDuration { t_f, t0 });
        }
        let n = cw.mean_motion;
        let length = norm(&x0[..3]).max(norm(&x_f[..3])).max(1e-300);
        let scale = |s: &[f64; 6]| {
            SVector::<f64, 6>::from_fn(|i, _| {
                if i < 3 {
                    s[i] / length
                } else {
                    s[i] / (n * length)
                }
            })
        };
        let horizon = n * (t_f - t0);
        let (phi, w) = gramian(horizon);
        let d = scale(&x_f) - phi * scale(&x0);
        let chol = w.cholesky().ok_or(LvlhError::NotPositive {
            field: "controllability Gramian",
            requirement: "definite",
        })?;
        let lambda = chol.solve(&d);
        let cost = d.dot(&lambda) * n.powi(3) * length * length;
        Ok(Self {
            cw,
            t0,
            t_f,
            x0,
            lambda,
            length,
            cost,
        })
    }

    /// The optimal thrust `u(t) = Bᵀ Φ(t_f − t)ᵀ W⁻¹ d` (clamped to the interval).
    pub fn thrust_at(&self, t: f64) -> [f64; 3] {
        let n = self.cw.mean_motion;
        let t = t.clamp(self.t0, self.t_f);
        let phi = unit_transition(n * (self.t_f - t));
        let u = phi.transpose() * self.lambda;
        std::array::from_fn(|i| u[3 + i] * n * n * self.length)
    }

    /// The optimal state `x(t) = Φ(t) x0 + W(t) Φ(t_f − t)ᵀ W⁻¹ d` (clamped).
    pub fn state_at(&self, t: f64) -> [f64; 6] {
        let n = self.cw.mean_motion;
        let t = t.clamp(self.t0, self.t_f);
        let (phi_t, w_t) = gramian(n * (t - self.t0));
        let x0 = SVector::<f64, 6>::from_fn(|i, _| {
            if i < 3 {
                self.x0[i] / self.length
            } else {
                self.x0[i] / (n * self.length)
            }
        });
        let x = phi_t * x0 + w_t * unit_transition(n * (self.t_f - t)).transpose() * self.lambda;
        std::array::from_fn(|i| {
            if i < 3 {
                x[i] * self.length
            } else {
                x[i] * n * self.length
            }
        })
    }
}

/// `Φ(τ)` of the CW equations with `n = 1`, from the closed form.
fn unit_transition(tau: f64) -> M6 {
    let cw = ClohessyWiltshire { mean_motion: 1.0 };
    let mut phi = M6::zeros();
    for j in 0..6 {
        let mut e = [0.0; 6];
        e[j] = 1.0;
        let col = cw.propagate(&e, tau);
        for i in 0..6 {
            phi[(i, j)] = col[i];
        }
    }
    phi
}

/// `(Φ(τ), W(τ))` with `n = 1`: Van Loan's block exponential
/// `exp([[−A, BBᵀ], [0, Aᵀ]] τ) = [[·, F₁₂], [0, F₂₂]]`, `Φ = F₂₂ᵀ`, `W = Φ F₁₂`.
fn gramian(tau: f64) -> (M6, M6) {
    let mut a = M6::zeros();
    for i in 0..3 {
        a[(i, 3 + i)] = 1.0;
    }
    a[(3, 0)] = 3.0;
    a[(3, 4)] = 2.0;
    a[(4, 3)] = -2.0;
    a[(5, 2)] = -1.0;
    let mut m = SMatrix::<f64, 12, 12>::zeros();
    m.fixed_view_mut::<6, 6>(0, 0).copy_from(&(-a * tau));
    for i in 3..6 {
        m[(i, 6 + i)] = tau;
    }
    m.fixed_view_mut::<6, 6>(6, 6)
        .copy_from(&(a.transpose() * tau));
    let e = m.exp();
    let phi: M6 = e.fixed_view::<6, 6>(6, 6).transpose();
    let w = phi * e.fixed_view::<6, 6>(0, 6);
    (phi, (w + w.transpose()) * 0.5)
}

/// LGL nodes and weights on each span `[k_s, k_{s+1}]`, with the shared end
/// nodes merged (their weights added).
fn composite_lgl(breaks: &[f64], lgl: &Lgl) -> (Vec<f64>, Vec<f64>) {
    let (mut t, mut w) = (Vec::new(), Vec::new());
    for span in breaks.windows(2) {
        let (mid, half) = (0.5 * (span[0] + span[1]), 0.5 * (span[1] - span[0]));
        for (j, (&x, &wj)) in lgl.nodes().iter().zip(lgl.weights()).enumerate() {
            let tj = if j == 0 {
                span[0]
            } else if j == lgl.n() {
                span[1]
            } else {
                mid + half * x
            };
            if j == 0 && !t.is_empty() {
                *w.last_mut().expect("non-empty") += half * wj;
            } else {
                t.push(tj);
                w.push(half * wj);
            }
        }
    }
    (t, w)
}

/// Two orthonormal vectors normal to `q ≠ 0`.
fn normals(q: &[f64; 3]) -> [[f64; 3]; 2] {
    let qn = norm(q);
    let u = q.map(|x| x / qn);
    let i = (0..3)
        .min_by(|&a, &b| u[a].abs().total_cmp(&u[b].abs()))
        .unwrap_or(0);
    let mut e = [0.0; 3];
    e[i] = 1.0;
    let c = dot(&e, &u);
    let e1 = std::array::from_fn(|j| e[j] - c * u[j]);
    let n1 = norm(&e1);
    let e1 = e1.map(|x| x / n1);
    let e2 = [
        u[1] * e1[2] - u[2] * e1[1],
        u[2] * e1[0] - u[0] * e1[2],
        u[0] * e1[1] - u[1] * e1[0],
    ];
    [e1, e2]
}

fn at_least(field: &str, value: usize, min: usize) -> Result<(), LvlhError> {
    if value < min {
        return Err(LvlhError::OutOfRange {
            field: field.into(),
            requirement: match field {
                "nodes_per_span" => "at least 3",
                "n_control" => "at least max(degree + 1, 5)",
                _ if min == 5 => "at least 5 (four end conditions and one free PCP)",
                _ => "at least 3",
            },
            value: value as f64,
        });
    }
    Ok(())
}

fn sub(a: &[f64], b: &[f64]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// `min Σ w_i (G c − β)_i²` s.t. `rows c = rhs` (the VMC/BVMC QP).
struct QuadraticNlp {
    g: DMatrix<f64>,
    beta: DVector<f64>,
    w: DVector<f64>,
    hessian: DMatrix<f64>,
    rows: DMatrix<f64>,
    rhs: Vec<f64>,
    /// `rows` in row-major order (the dense Jacobian pattern).
    pattern_eq: Vec<f64>,
    scratch: Vec<f64>,
}

impl QuadraticNlp {
    fn residual(&mut self, x: &[f64]) {
        let r = &self.g * DVector::from_column_slice(x) - &self.beta;
        self.scratch.clear();
        self.scratch.extend(r.iter());
    }
}

impl NlpProblem for QuadraticNlp {
    fn dims(&self) -> Dims {
        Dims::new(self.g.ncols(), 4, 0)
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.residual(x);
        Ok(self
            .scratch
            .iter()
            .zip(self.w.iter())
            .map(|(r, w)| w * r * r)
            .sum())
    }

    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        self.residual(x);
        for (j, gj) in grad.iter_mut().enumerate() {
            *gj = 2.0
                * (0..self.scratch.len())
                    .map(|i| self.w[i] * self.scratch[i] * self.g[(i, j)])
                    .sum::<f64>();
        }
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], c_eq: &mut [f64], _: &mut [f64]) -> Result<(), EvalError> {
        for (r, c) in c_eq.iter_mut().enumerate() {
            *c = (0..x.len()).map(|j| self.rows[(r, j)] * x[j]).sum::<f64>() - self.rhs[r];
        }
        Ok(())
    }

    fn jacobian_values(
        &mut self,
        _: &[f64],
        jac: &mut [f64],
        _: &mut [f64],
    ) -> Result<(), EvalError> {
        jac.copy_from_slice(&self.pattern_eq);
        Ok(())
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        Some(Pattern::dense_lower(self.g.ncols()))
    }

    fn preferred_hessian(&self) -> crate::nlp::HessianMode {
        crate::nlp::HessianMode::Exact
    }

    fn hessian_values(
        &mut self,
        _: &[f64],
        obj_factor: f64,
        _: &[f64],
        _: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let mut k = 0;
        for a in 0..self.g.ncols() {
            for b in 0..=a {
                out[k] = obj_factor * self.hessian[(a, b)];
                k += 1;
            }
        }
        Ok(())
    }
}

/// The baseline's node variables: `(r, ṙ, a)` of node `k` at `9 k .. 9 k + 9`.
const fn node_var(k: usize, i: usize) -> usize {
    9 * k + i
}

/// A state in natural units (length `l`, time `1/n`).
fn natural(s: &[f64; 6], n: f64, l: f64) -> [f64; 6] {
    std::array::from_fn(|i| if i < 3 { s[i] / l } else { s[i] / (n * l) })
}

/// The baseline's LGL mesh: nodes, quadrature weights, the shadowee there.
struct BaselineMesh {
    lgl: Lgl,
    times: Vec<f64>,
    weights: Vec<f64>,
    motions: Vec<Motion<f64, 3>>,
}

/// `min Σ h_j x_j² / 2` s.t. sparse equalities, each linear plus a sum of
/// products `x_a x_b`, and `lb ≤ x ≤ ub` (the baseline's NLP: a QP for a
/// fixed reference, which has no products).
struct BaselineNlp {
    n: usize,
    /// The linear part as triplets.
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    rhs: Vec<f64>,
    /// The products `(row, a, b)`: `+ x_a x_b` in row `row`, `a ≠ b`.
    bilinear: Vec<[usize; 3]>,
    /// The Hessian's diagonal (the cost is `Σ hdiag_j x_j² / 2`).
    hdiag: Vec<f64>,
    lb: Vec<f64>,
    ub: Vec<f64>,
}

impl BaselineNlp {
    /// Adds `v x_c` to the row being written.
    fn push(&mut self, c: usize, v: f64) {
        self.rows.push(self.rhs.len());
        self.cols.push(c);
        self.vals.push(v);
    }

    /// Adds `x_a x_b` to the row being written.
    #[track_caller]
    fn push_bilinear(&mut self, a: usize, b: usize) {
        assert_ne!(a, b, "a product of two different variables");
        self.bilinear.push([self.rhs.len(), a, b]);
    }

    /// Ends the row being written with the right-hand side `rhs`.
    fn close_row(&mut self, rhs: f64) {
        self.rhs.push(rhs);
    }
}

impl NlpProblem for BaselineNlp {
    fn dims(&self) -> Dims {
        Dims::new(self.n, self.rhs.len(), 0)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.copy_from_slice(&self.lb);
        ub.copy_from_slice(&self.ub);
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(0.5
            * x.iter()
                .zip(&self.hdiag)
                .map(|(x, h)| h * x * x)
                .sum::<f64>())
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        for ((g, x), h) in g.iter_mut().zip(x).zip(&self.hdiag) {
            *g = h * x;
        }
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], c_eq: &mut [f64], _: &mut [f64]) -> Result<(), EvalError> {
        for (c, r) in c_eq.iter_mut().zip(&self.rhs) {
            *c = -r;
        }
        for k in 0..self.vals.len() {
            c_eq[self.rows[k]] += self.vals[k] * x[self.cols[k]];
        }
        for &[r, a, b] in &self.bilinear {
            c_eq[r] += x[a] * x[b];
        }
        Ok(())
    }

    /// The linear triplets, then `(row, a)` and `(row, b)` of each product.
    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        let (mut rows, mut cols) = (self.rows.clone(), self.cols.clone());
        for &[r, a, b] in &self.bilinear {
            rows.extend([r, r]);
            cols.extend([a, b]);
        }
        (Pattern::new(rows, cols), Pattern::empty())
    }

    fn jacobian_values(
        &mut self,
        x: &[f64],
        jac: &mut [f64],
        _: &mut [f64],
    ) -> Result<(), EvalError> {
        let (linear, products) = jac.split_at_mut(self.vals.len());
        linear.copy_from_slice(&self.vals);
        for (out, &[_, a, b]) in products.chunks_exact_mut(2).zip(&self.bilinear) {
            out[0] = x[b];
            out[1] = x[a];
        }
        Ok(())
    }

    /// The diagonal, then one entry per product (`∂²(x_a x_b)/∂x_a∂x_b = 1`).
    fn hessian_pattern(&self) -> Option<Pattern> {
        let (mut rows, mut cols): (Vec<usize>, Vec<usize>) =
            ((0..self.n).collect(), (0..self.n).collect());
        for &[_, a, b] in &self.bilinear {
            rows.push(a.max(b));
            cols.push(a.min(b));
        }
        Some(Pattern::new(rows, cols))
    }

    fn preferred_hessian(&self) -> crate::nlp::HessianMode {
        crate::nlp::HessianMode::Exact
    }

    fn hessian_values(
        &mut self,
        _: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        _: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let (diagonal, products) = out.split_at_mut(self.n);
        for (o, h) in diagonal.iter_mut().zip(&self.hdiag) {
            *o = obj_factor * h;
        }
        for (o, &[r, ..]) in products.iter_mut().zip(&self.bilinear) {
            *o = lambda_eq[r];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;

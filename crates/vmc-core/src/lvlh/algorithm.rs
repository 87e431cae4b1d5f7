//! Algorithm 7.1 (Lemma 7.2): free-flying motion camouflage toward a moving
//! shadowee.
//!
//! Both vehicles fly free (`a_a = a_p = 0`), so the compact form of
//! [`super::motion_camouflage`] asks `A(t) [ν̈, ν̇, ν]ᵀ = b` at every time (the
//! corrected Eq. 7.10). On N + 1 LGL nodes, with `D = 2/(t_f − t0) D_unit` and
//! `E = D²` (the Ch. 7 notation; `D_unit` is the matrix on `[−1, 1]`), node k
//! gives three rows `A'_k = A(t_k) [E_k; D_k; I_k]` (Eq. 7.11). The ends are
//! known: `ν_0 = 0` (the shadower starts at the reference point) and `ν_N = 1`
//! (it ends on the shadowee), so the interior PCPs `ν*` solve the least
//! squares
//!
//! ```text
//! M ν* ≈ d,   M = [W_a H; w_r D*_0; w_r D*_N] ∈ ℝ^{(3N+5)×(N−1)}     (7.13–7.20)
//! ```
//!
//! where `H` stacks the interior columns of every `A'_k`, `d` holds
//! `b − A'_{k,0} ν_0 − A'_{k,N} ν_N` and the two PCP-rate end conditions
//! `ν̇(t0) = ν̇_0`, `ν̇(t_f) = ν̇_N` (7.16–7.17). The residual `e = d − M ν*`
//! (7.22) has a clear meaning: its node blocks are minus the thrust the path
//! still needs there, and its last two entries are the misses in the end
//! rates. The two kinds have different units (L/s² and 1/s), so they carry
//! the row weights [`RowWeights`]. The objective `f = eᵀe` (7.21) is then
//! minimized over `(r_ref, t_f)` within bounds by the SQP of [`crate::nlp`];
//! its gradient and Gauss–Newton Hessian come from variable projection
//! (`∂f/∂p = −2 eᵀ(∂M/∂p ν* − ∂d/∂p)`, exact because `Mᵀe = 0`), with the
//! derivatives of `M` and `d` by dual numbers. The free shadowee is propagated
//! in closed form ([`ClohessyWiltshire::propagate`]).
//!
//! An exact non-trivial free-flying MC needs `det A(t) ≡ 0`, which generic
//! geometries do not have, so `f > 0` is the normal outcome: the physically
//! meaningful leftover is [`FreeFlyingFit::delta_v_req`], the Δv the path
//! still needs, `(t_f − t0)/2 Σ_k w_k ‖a_a(t_k)‖`.

use nalgebra::DMatrix;
use num_dual::Dual64;

use crate::collocation::Lgl;
use crate::mc::Motion;
use crate::model::{Bound, ClohessyWiltshire, Model, Scalar};
use crate::nlp::{Dims, EvalError, NlpProblem, Pattern, SqpResult, SqpSettings, SqpSolver};

use super::motion_camouflage::compact_form;
use super::{LvlhError, finite, finite_all};

/// Weights of the two kinds of rows of `M`: thrust rows (1/(L/s²)) and
/// PCP-rate rows (s), so that `f` is dimensionless and does not change when
/// the length unit does. Zero drops that kind of row.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RowWeights {
    /// Weight of each thrust-acceleration row.
    pub acceleration: f64,
    /// Weight of the two PCP-rate rows.
    pub rate: f64,
}

impl RowWeights {
    /// The unit weights of the printed algorithm (mixed units).
    pub const UNIT: RowWeights = RowWeights {
        acceleration: 1.0,
        rate: 1.0,
    };

    /// `1/(n² ℓ)` on thrust rows and `1/n` on rate rows: both kinds relative to
    /// the orbit's natural scales for a geometry of size `ℓ`.
    pub fn natural(cw: &ClohessyWiltshire, length: f64) -> Self {
        let n = cw.mean_motion;
        Self {
            acceleration: 1.0 / (n * n * length),
            rate: 1.0 / n,
        }
    }
}

/// The box of the outer minimization: each reference coordinate and the
/// final time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchBounds {
    /// Bounds on `r_ref` (per coordinate).
    pub r_ref: [Bound; 3],
    /// Bounds on `t_f`; the lower end must be after `t0`.
    pub t_f: Bound,
}

/// The least-squares PCP of one `(r_ref, t_f)` (steps 2a–2g and 3).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FreeFlyingFit {
    /// The reference point.
    pub r_ref: [f64; 3],
    /// The final time.
    pub t_f: f64,
    /// The node times `t_0..t_N`.
    pub times: Vec<f64>,
    /// The PCP at the nodes, `[0, ν*, 1]`.
    pub nu: Vec<f64>,
    /// `ν̇ = D ν` at the nodes.
    pub nu_dot: Vec<f64>,
    /// The shadower's position `r_ref + ν (r_p − r_ref)` at the nodes (Eq. 2.1).
    pub shadower: Vec<[f64; 3]>,
    /// The thrust acceleration the path needs at the nodes, `A'_k ν − b`.
    pub thrust: Vec<[f64; 3]>,
    /// `ν̇(t0) − ν̇_0` and `ν̇(t_f) − ν̇_N`.
    pub rate_miss: [f64; 2],
    /// The weighted objective `f = eᵀe` (Eq. 7.21).
    pub f: f64,
    /// The Δv the path still needs, `(t_f − t0)/2 Σ_k w_k ‖a_a(t_k)‖`.
    pub delta_v_req: f64,
}

impl FreeFlyingFit {
    /// `f` with unit row weights at this fit's PCPs: `Σ_k ‖a_a(t_k)‖² + Σ rate misses²`.
    pub fn unweighted_f(&self) -> f64 {
        let a: f64 = self.thrust.iter().flatten().map(|a| a * a).sum();
        a + self.rate_miss[0].powi(2) + self.rate_miss[1].powi(2)
    }
}

/// The result of [`FreeFlyingMc::solve`]: the fit at the SQP's last iterate
/// and the SQP's report (check `sqp.status`).
#[derive(Debug, Clone, PartialEq)]
pub struct FreeFlyingSolution {
    /// The least-squares PCP at the returned `(r_ref, t_f)`.
    pub fit: FreeFlyingFit,
    /// The outer SQP's result; `x` is in the scaled variables
    /// `(r_ref/ℓ, n (t_f − t0))`.
    pub sqp: SqpResult,
}

/// Algorithm 7.1 for one shadowee, orbit, node count and pair of end rates.
///
/// ```
/// use vmc_core::lvlh::{FreeFlyingMc, RowWeights};
/// use vmc_core::model::ClohessyWiltshire;
///
/// // a project scenario: shadowee 1 km cross-track at rest, reference 3 km out
/// let cw = ClohessyWiltshire::from_orbit(398_600.4418, 6778.0)?;
/// let mc = FreeFlyingMc::new(cw, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], 0.0, 2e-4, 8.131436e-4, 14,
///                            RowWeights::UNIT)?;
/// let fit = mc.fit([0.0, 0.0, 3.0], 1233.720)?;
/// // an exact free-flying MC up to the rounding of t_f and of the end rate
/// assert!(fit.f < 1e-16 && fit.delta_v_req < 1e-8);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct FreeFlyingMc {
    cw: ClohessyWiltshire,
    shadowee0: [f64; 6],
    t0: f64,
    nu_dot: [f64; 2],
    weights: RowWeights,
    lgl: Lgl,
    /// `D_unit` and `D_unit²`, row-major.
    d1: Vec<f64>,
    d2: Vec<f64>,
}

impl FreeFlyingMc {
    /// The problem with the shadowee's state `shadowee0 = (r, ṙ)` at `t0`, the
    /// PCP rates `nu_dot0` at `t0` and `nu_dot_f` at `t_f`, `degree` N (N + 1
    /// LGL nodes) and the row weights.
    ///
    /// # Errors
    ///
    /// [`LvlhError`] naming a non-finite input, a degree below 2 or beyond
    /// the LGL range, a negative or non-finite weight, or an invalid orbit.
    pub fn new(
        cw: ClohessyWiltshire,
        shadowee0: [f64; 6],
        t0: f64,
        nu_dot0: f64,
        nu_dot_f: f64,
        degree: usize,
        weights: RowWeights,
    ) -> Result<Self, LvlhError> {
        cw.validate()?;
        finite_all("shadowee0", &shadowee0)?;
        finite("t0", t0)?;
        finite("nu_dot0", nu_dot0)?;
        finite("nu_dot_f", nu_dot_f)?;
        for (field, w) in [
            ("weights.acceleration", weights.acceleration),
            ("weights.rate", weights.rate),
        ] {
            finite(field, w)?;
            if w < 0.0 {
                return Err(LvlhError::OutOfRange {
                    field: field.into(),
                    requirement: "non-negative",
                    value: w,
                });
            }
        }
        if degree < 2 {
            return Err(LvlhError::OutOfRange {
                field: "degree".into(),
                requirement: "at least 2 (one interior PCP)",
                value: degree as f64,
            });
        }
        let lgl = Lgl::new(degree)?;
        let d = lgl.differentiation_matrix();
        let dd = d * d;
        let np = degree + 1;
        let row_major = |m: &DMatrix<f64>| {
            let mut v = Vec::with_capacity(np * np);
            for i in 0..np {
                for j in 0..np {
                    v.push(m[(i, j)]);
                }
            }
            v
        };
        Ok(Self {
            cw,
            shadowee0,
            t0,
            nu_dot: [nu_dot0, nu_dot_f],
            weights,
            d1: row_major(d),
            d2: row_major(&dd),
            lgl,
        })
    }

    /// The polynomial degree N.
    pub fn degree(&self) -> usize {
        self.lgl.n()
    }

    fn rows(&self) -> usize {
        3 * (self.degree() + 1) + 2
    }

    /// The free shadowee's motion at time `t` (closed form).
    pub fn shadowee<T: Scalar>(&self, t: T) -> Motion<T, 3> {
        let s = self.cw.propagate(&self.shadowee0, t - self.t0);
        let f = self.cw.drift(&s[..3], &s[3..]);
        Motion {
            r: [s[0], s[1], s[2]],
            r_dot: [s[3], s[4], s[5]],
            r_ddot: f,
        }
    }

    /// Writes `M` (row-major, `3N + 5` by `N − 1`) and `d` for `(r_ref, t_f)`.
    fn assemble<T: Scalar>(&self, r_ref: &[T; 3], t_f: T, m: &mut [T], d: &mut [T]) {
        let n_deg = self.degree();
        let (np, p) = (n_deg + 1, n_deg - 1);
        let h = t_f - self.t0;
        let sigma = h.recip() * 2.0;
        let sigma2 = sigma * sigma;
        let nu_end = [0.0, 1.0];
        let wa = self.weights.acceleration;
        for (k, &tau) in self.lgl.nodes().iter().enumerate() {
            let t = h * ((tau + 1.0) * 0.5) + self.t0;
            let (a, b) = compact_form(&self.cw, r_ref, &self.shadowee(t));
            for i in 0..3 {
                let row = 3 * k + i;
                // A'_{k,j} = A_i0 E_kj + A_i1 D_kj + A_i2 δ_kj
                let entry = |j: usize| {
                    let mut v = a[i][0] * sigma2 * self.d2[k * np + j]
                        + a[i][1] * sigma * self.d1[k * np + j];
                    if j == k {
                        v += a[i][2];
                    }
                    v
                };
                for j in 1..n_deg {
                    m[row * p + j - 1] = entry(j) * wa;
                }
                d[row] = (b[i] - entry(0) * nu_end[0] - entry(n_deg) * nu_end[1]) * wa;
            }
        }
        let wr = self.weights.rate;
        for (e, k) in [(0usize, 0usize), (1, n_deg)] {
            let row = 3 * np + e;
            for j in 1..n_deg {
                m[row * p + j - 1] = sigma * (self.d1[k * np + j] * wr);
            }
            d[row] = (-sigma * (self.d1[k * np] * nu_end[0] + self.d1[k * np + n_deg] * nu_end[1])
                + self.nu_dot[e])
                * wr;
        }
    }

    fn check_point(&self, r_ref: &[f64; 3], t_f: f64) -> Result<(), LvlhError> {
        finite_all("r_ref", r_ref)?;
        finite("t_f", t_f)?;
        if t_f <= self.t0 {
            return Err(LvlhError::NonPositiveDuration { t_f, t0: self.t0 });
        }
        let r_p0 = &self.shadowee0[..3];
        let distance = (0..3)
            .map(|i| (r_p0[i] - r_ref[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let scale = (0..3)
            .map(|i| r_p0[i].abs().max(r_ref[i].abs()))
            .fold(0.0, f64::max);
        if distance <= 1e-12 * scale || distance == 0.0 {
            return Err(LvlhError::ReferenceOnShadowee { distance });
        }
        Ok(())
    }

    /// The least-squares PCP of Algorithm 7.1 for the reference `r_ref` and
    /// final time `t_f` (steps 2a–2g and 3).
    ///
    /// # Errors
    ///
    /// [`LvlhError::NonFinite`], [`LvlhError::NonPositiveDuration`] for
    /// `t_f <= t0`, [`LvlhError::ReferenceOnShadowee`] when `r_ref` is the
    /// shadowee's start, [`LvlhError::SingularGeometry`] when `M` has lost rank.
    pub fn fit(&self, r_ref: [f64; 3], t_f: f64) -> Result<FreeFlyingFit, LvlhError> {
        self.check_point(&r_ref, t_f)?;
        let ls = self.least_squares(&r_ref, t_f)?;
        Ok(self.report(r_ref, t_f, &ls.nu_star, ls.f))
    }

    fn least_squares(&self, r_ref: &[f64; 3], t_f: f64) -> Result<LeastSquares, LvlhError> {
        let (rows, p) = (self.rows(), self.degree() - 1);
        let mut m = vec![0.0; rows * p];
        let mut d = vec![0.0; rows];
        self.assemble(r_ref, t_f, &mut m, &mut d);
        let mm = DMatrix::from_row_slice(rows, p, &m);
        let svd = mm.clone().svd(true, true);
        let s_max = svd.singular_values.max();
        let tol = rows as f64 * f64::EPSILON * s_max;
        let rank = svd.singular_values.iter().filter(|&&s| s > tol).count();
        if rank < p || s_max == 0.0 {
            return Err(LvlhError::SingularGeometry { rank, unknowns: p });
        }
        let (u, v_t) = (svd.u.as_ref().unwrap(), svd.v_t.as_ref().unwrap());
        let dv = nalgebra::DVector::from_vec(d);
        let ut_d = u.transpose() * &dv;
        let mut y = ut_d.clone();
        for (i, &s) in svd.singular_values.iter().enumerate() {
            y[i] /= s;
        }
        let nu_star = v_t.transpose() * y;
        let e = &dv - &mm * &nu_star;
        Ok(LeastSquares {
            f: e.norm_squared(),
            nu_star: nu_star.as_slice().to_vec(),
            e: e.as_slice().to_vec(),
            u: u.clone(),
        })
    }

    fn report(&self, r_ref: [f64; 3], t_f: f64, nu_star: &[f64], f: f64) -> FreeFlyingFit {
        let n_deg = self.degree();
        let np = n_deg + 1;
        let mut nu = Vec::with_capacity(np);
        nu.push(0.0);
        nu.extend_from_slice(nu_star);
        nu.push(1.0);
        let h = t_f - self.t0;
        let sigma = 2.0 / h;
        let apply = |mat: &[f64], scale: f64| -> Vec<f64> {
            (0..np)
                .map(|k| scale * (0..np).map(|j| mat[k * np + j] * nu[j]).sum::<f64>())
                .collect()
        };
        let nu_dot = apply(&self.d1, sigma);
        let nu_ddot = apply(&self.d2, sigma * sigma);
        let times = self.lgl.times(self.t0, t_f).unwrap_or_default();
        let mut shadower = Vec::with_capacity(np);
        let mut thrust = Vec::with_capacity(np);
        let mut delta_v = 0.0;
        for k in 0..np {
            let s = self.shadowee(times[k]);
            shadower.push(std::array::from_fn(|i| {
                r_ref[i] + nu[k] * (s.r[i] - r_ref[i])
            }));
            let pcp = crate::mc::Pcp {
                v: nu[k],
                v_dot: nu_dot[k],
                v_ddot: nu_ddot[k],
            };
            let a = super::motion_camouflage::required_thrust(&self.cw, &r_ref, &pcp, &s);
            delta_v += self.lgl.weights()[k] * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            thrust.push(a);
        }
        FreeFlyingFit {
            r_ref,
            t_f,
            rate_miss: [nu_dot[0] - self.nu_dot[0], nu_dot[n_deg] - self.nu_dot[1]],
            times,
            nu,
            nu_dot,
            shadower,
            thrust,
            f,
            delta_v_req: 0.5 * h * delta_v,
        }
    }

    /// The outer minimization of Algorithm 7.1: `f(r_ref, t_f)` over the box
    /// `bounds`, from the guess, by the SQP with `settings` (an exact
    /// Gauss–Newton Hessian is used unless `settings.hessian` says otherwise).
    ///
    /// # Errors
    ///
    /// [`LvlhError::BadBound`] for an empty bound, a `t_f` bound not after
    /// `t0` or a guess outside the box; every error of [`FreeFlyingMc::fit`]
    /// at the guess. A solve that does not converge is a status in
    /// `sqp.status`, with its last iterate.
    pub fn solve(
        &self,
        r_ref: [f64; 3],
        t_f: f64,
        bounds: &SearchBounds,
        settings: &SqpSettings,
    ) -> Result<FreeFlyingSolution, LvlhError> {
        self.check_point(&r_ref, t_f)?;
        let named: [(String, Bound, f64); 4] = [
            ("r_ref[0]".into(), bounds.r_ref[0], r_ref[0]),
            ("r_ref[1]".into(), bounds.r_ref[1], r_ref[1]),
            ("r_ref[2]".into(), bounds.r_ref[2], r_ref[2]),
            ("t_f".into(), bounds.t_f, t_f),
        ];
        for (field, b, guess) in &named {
            if b.lower.is_nan() || b.upper.is_nan() || b.lower > b.upper {
                return Err(LvlhError::BadBound {
                    field: field.clone(),
                    reason: format!("empty bound [{}, {}]", b.lower, b.upper),
                });
            }
            if !b.contains(*guess) {
                return Err(LvlhError::BadBound {
                    field: field.clone(),
                    reason: format!("guess {guess} outside [{}, {}]", b.lower, b.upper),
                });
            }
        }
        if bounds.t_f.lower <= self.t0 {
            return Err(LvlhError::BadBound {
                field: "t_f".into(),
                reason: format!(
                    "lower end {} must be after t0 = {}",
                    bounds.t_f.lower, self.t0
                ),
            });
        }
        self.least_squares(&r_ref, t_f)?;
        let length = {
            let l = r_ref.iter().map(|x| x * x).sum::<f64>().sqrt();
            if l > 0.0 { l } else { 1.0 }
        };
        let mut outer = Outer::new(self, length, bounds);
        let x0 = outer.scale(&r_ref, t_f);
        let mut solver = SqpSolver::new(settings.clone());
        let sqp = solver.solve(&mut outer, &x0);
        let (r, tf) = outer.unscale(&sqp.x);
        let fit = self.fit(r, tf)?;
        Ok(FreeFlyingSolution { fit, sqp })
    }
}

struct LeastSquares {
    f: f64,
    nu_star: Vec<f64>,
    e: Vec<f64>,
    u: DMatrix<f64>,
}

/// The outer NLP in the scaled variables `x = (r_ref/ℓ, n (t_f − t0))`.
struct Outer<'a> {
    mc: &'a FreeFlyingMc,
    length: f64,
    lb: [f64; 4],
    ub: [f64; 4],
    cache_x: Option<[f64; 4]>,
    f: f64,
    grad: [f64; 4],
    /// Gauss–Newton `JᵀJ` (the objective is `eᵀe`, its Hessian ≈ 2 JᵀJ).
    jtj: [[f64; 4]; 4],
    m: Vec<Dual64>,
    d: Vec<Dual64>,
}

impl<'a> Outer<'a> {
    fn new(mc: &'a FreeFlyingMc, length: f64, b: &SearchBounds) -> Self {
        let n = mc.cw.mean_motion;
        let lb = [
            b.r_ref[0].lower / length,
            b.r_ref[1].lower / length,
            b.r_ref[2].lower / length,
            n * (b.t_f.lower - mc.t0),
        ];
        let ub = [
            b.r_ref[0].upper / length,
            b.r_ref[1].upper / length,
            b.r_ref[2].upper / length,
            n * (b.t_f.upper - mc.t0),
        ];
        let (rows, p) = (mc.rows(), mc.degree() - 1);
        Self {
            mc,
            length,
            lb,
            ub,
            cache_x: None,
            f: f64::NAN,
            grad: [f64::NAN; 4],
            jtj: [[f64::NAN; 4]; 4],
            m: vec![Dual64::from(0.0); rows * p],
            d: vec![Dual64::from(0.0); rows],
        }
    }

    fn scale(&self, r_ref: &[f64; 3], t_f: f64) -> [f64; 4] {
        [
            r_ref[0] / self.length,
            r_ref[1] / self.length,
            r_ref[2] / self.length,
            self.mc.cw.mean_motion * (t_f - self.mc.t0),
        ]
    }

    fn unscale(&self, x: &[f64]) -> ([f64; 3], f64) {
        (
            [x[0] * self.length, x[1] * self.length, x[2] * self.length],
            self.mc.t0 + x[3] / self.mc.cw.mean_motion,
        )
    }

    /// `f`, its gradient and `JᵀJ` at `x`, once per point.
    fn evaluate(&mut self, x: &[f64]) {
        let key = [x[0], x[1], x[2], x[3]];
        if self.cache_x == Some(key) {
            return;
        }
        self.cache_x = Some(key);
        let (r_ref, t_f) = self.unscale(x);
        let ls = match self
            .mc
            .check_point(&r_ref, t_f)
            .and_then(|()| self.mc.least_squares(&r_ref, t_f))
        {
            Ok(ls) => ls,
            Err(_) => {
                // the solver backtracks from non-finite values
                self.f = f64::NAN;
                self.grad = [f64::NAN; 4];
                self.jtj = [[f64::NAN; 4]; 4];
                return;
            }
        };
        self.f = ls.f;
        let (rows, p) = (self.mc.rows(), self.mc.degree() - 1);
        let rank = ls.u.ncols();
        let mut grad = [0.0; 4];
        let jac: [Vec<f64>; 4] = std::array::from_fn(|dir| {
            let seed = |i: usize| Dual64::new(x[i], if i == dir { 1.0 } else { 0.0 });
            let r: [Dual64; 3] = std::array::from_fn(|i| seed(i) * self.length);
            let tf = seed(3) / self.mc.cw.mean_motion + self.mc.t0;
            self.mc.assemble(&r, tf, &mut self.m, &mut self.d);
            // g = ∂M/∂p ν* − ∂d/∂p, and the residual's derivative −P⊥ g
            let g: Vec<f64> = (0..rows)
                .map(|i| {
                    (0..p)
                        .map(|j| self.m[i * p + j].eps * ls.nu_star[j])
                        .sum::<f64>()
                        - self.d[i].eps
                })
                .collect();
            let proj: Vec<f64> = (0..rank)
                .map(|c| (0..rows).map(|i| ls.u[(i, c)] * g[i]).sum())
                .collect();
            grad[dir] = -2.0 * (0..rows).map(|i| ls.e[i] * g[i]).sum::<f64>();
            (0..rows)
                .map(|i| -(g[i] - (0..rank).map(|c| ls.u[(i, c)] * proj[c]).sum::<f64>()))
                .collect()
        });
        self.grad = grad;
        self.jtj = std::array::from_fn(|a| {
            std::array::from_fn(|b| (0..rows).map(|i| jac[a][i] * jac[b][i]).sum())
        });
    }
}

impl NlpProblem for Outer<'_> {
    fn dims(&self) -> Dims {
        Dims::new(4, 0, 0)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.copy_from_slice(&self.lb);
        ub.copy_from_slice(&self.ub);
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.evaluate(x);
        Ok(self.f)
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.evaluate(x);
        g.copy_from_slice(&self.grad);
        Ok(())
    }

    fn constraints(&mut self, _x: &[f64], _e: &mut [f64], _i: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }

    fn jacobian_values(
        &mut self,
        _x: &[f64],
        _e: &mut [f64],
        _i: &mut [f64],
    ) -> Result<(), EvalError> {
        Ok(())
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        Some(Pattern::dense_lower(4))
    }

    fn preferred_hessian(&self) -> crate::nlp::HessianMode {
        crate::nlp::HessianMode::Exact
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        _lambda_eq: &[f64],
        _lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.evaluate(x);
        let mut k = 0;
        for a in 0..4 {
            for b in 0..=a {
                out[k] = 2.0 * obj_factor * self.jtj[a][b];
                k += 1;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;

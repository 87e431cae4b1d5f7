//! The continuous–discrete extended Kalman filter of Sec. 7.4, with which the
//! shadowee asks whether the shadower flies motion camouflage, and a windowed
//! χ² detection rule on its normalized innovations.
//!
//! State (10): `x = [r_a, V_a, r_ref, ν]`; the shadowee's own motion
//! `(r_p, ṙ_p)` is a known input. The process model (Eqs. 7.24–7.28, with
//! Eq. 7.28's `3n² x_a` in place of the printed `2n² x_a`) is free CW motion of
//! the shadower, a constant reference and the MC rule's PCP rate (Eq. 7.26,
//! Eq. 6.14 with the shadower's speed):
//!
//! ```text
//! ν̇ = −(s/ρ²) ν + Ψ,   Ψ = √( ν² s²/ρ⁴ − ν² ‖ṙ_p‖²/ρ² + ‖V_a‖²/ρ² ),
//! q = r_p − r_ref,  s = qᵀ ṙ_p,  ρ = ‖q‖,
//! ```
//!
//! which for a shadowee fixed at the origin (Case 1) is `ν̇ = ‖V_a‖/‖r_ref‖`
//! (Eq. 7.25). Between measurements the estimate and its covariance
//! (`Ṗ = F P + P Fᵀ + Q`) are integrated by RK4; `F` is the Jacobian of
//! Eqs. 7.29–7.30 with the entries `R_x, R_y, R_z, R_ν` the text names but
//! does not write:
//!
//! ```text
//! ∂ν̇/∂r_ref = ν ṙ_p/ρ² − 2ν s q/ρ⁴ + (1/(2Ψ)) [−2ν² s ṙ_p/ρ⁴ + 4ν² s² q/ρ⁶ + 2(‖V_a‖² − ν²‖ṙ_p‖²) q/ρ⁴]
//! ∂ν̇/∂ν     = −s/ρ² + (1/Ψ)(ν s²/ρ⁴ − ν ‖ṙ_p‖²/ρ²)
//! ∂ν̇/∂V_a   = V_a/(Ψ ρ²)
//! ```
//!
//! # Measurements, and what they can tell
//!
//! [`MeasurementModel::AsPrinted`] is Eqs. 7.31–7.32: the shadower's position
//! is measured, and the model predicts it by the MC rule,
//! `h = r_ref + ν (r_p − r_ref)` (`(1 − ν) r_ref` in Case 1). Then `r_a` and
//! `V_a` never enter `h`: `y_a` is unobservable and the other shadower states
//! reach `h` only through the one scalar `‖V_a‖`. In Case 1 only the product
//! `(1 − ν) r_ref` is observable: every `(ν′, r_ref′)` with
//! `(1 − ν′) r_ref′ = (1 − ν) r_ref` and `r_ref′ ∥ r_ref` gives the same
//! measurements forever. [`MeasurementModel::PositionAndLine`] is the variant
//! of the specification: the position measures `r_a` itself, and a
//! pseudo-measurement `r_a − (r_ref + ν(r_p − r_ref)) = 0` of variance
//! [`NoiseModel::line`] ties the state to the MC line. Tests check only
//! observable quantities: the full 10-state NEES is not a consistency measure
//! in Case 1, because the linearization sees the `(ν, ‖r_ref‖)` ambiguity as
//! observable (its direction turns as `ν` grows), so `P` shrinks where the
//! error cannot.
//!
//! Detection ([`Detector`]): under "the shadower flies MC" the normalized
//! innovation squared (NIS) of a consistent filter is χ²(m) at every update,
//! so the sum over a window of `W` updates is χ²(W m); a sum above its
//! `1 − α` quantile says "not MC".
//!
//! The dissertation gives no noise levels, covariances, step sizes or
//! detection rule: every number here is a parameter.

use nalgebra::{SMatrix, SVector};

use crate::model::ClohessyWiltshire;

use super::{LvlhError, finite, finite_all};

/// The filter state `[r_a, V_a, r_ref, ν]`.
pub type State = SVector<f64, 10>;
/// A 10 × 10 covariance.
pub type Covariance = SMatrix<f64, 10, 10>;

/// Where the shadowee is (the known input of the process model).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum EkfCase {
    /// Case 1: the shadowee is fixed at the LVLH origin.
    ShadoweeAtOrigin,
    /// Case 2: the shadowee flies free from this state `(r, ṙ)` at `t = 0`.
    MovingShadowee([f64; 6]),
}

/// The measurement model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum MeasurementModel {
    /// Eqs. 7.31–7.32: the measured position is predicted by the MC rule,
    /// `h = r_ref + ν (r_p − r_ref)`; 3 rows.
    AsPrinted,
    /// The measured position is `r_a`, plus the pseudo-measurement
    /// `r_a − (r_ref + ν (r_p − r_ref)) = 0`; 6 rows.
    PositionAndLine,
}

impl MeasurementModel {
    /// Number of measurement rows.
    pub fn rows(self) -> usize {
        match self {
            MeasurementModel::AsPrinted => 3,
            MeasurementModel::PositionAndLine => 6,
        }
    }
}

/// Noise levels: white process noise densities and measurement variances.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NoiseModel {
    /// Spectral density of the acceleration noise on `V_a` (L²/s³).
    pub cw: f64,
    /// Spectral density of the reference's random walk (L²/s).
    pub reference: f64,
    /// Spectral density of the PCP's random walk (1/s).
    pub pcp: f64,
    /// Variance of each component of the position measurement (L²).
    pub position: f64,
    /// Variance of each component of the pseudo-measurement (L²), used by
    /// [`MeasurementModel::PositionAndLine`].
    pub line: f64,
}

/// One measurement update: the innovation and its normalized square.
#[derive(Debug, Clone, PartialEq)]
pub struct Innovation {
    /// `z − h(x̂⁻)`.
    pub residual: Vec<f64>,
    /// The normalized innovation squared `νᵀ S⁻¹ ν`.
    pub nis: f64,
}

/// The continuous–discrete EKF of Sec. 7.4.
#[derive(Debug, Clone)]
pub struct Ekf {
    cw: ClohessyWiltshire,
    case: EkfCase,
    model: MeasurementModel,
    noise: NoiseModel,
    q: Covariance,
    /// The estimate.
    pub x: State,
    /// Its covariance.
    pub p: Covariance,
    /// The estimate's time.
    pub t: f64,
    /// Largest RK4 step between measurements (s).
    pub max_step: f64,
}

impl Ekf {
    /// A filter at time `t0` with the estimate `x0` and covariance `p0`.
    ///
    /// # Errors
    ///
    /// [`LvlhError`] naming a non-finite input, a negative noise level (or a
    /// zero measurement variance), a non-positive `max_step`, or a `p0` that is
    /// not symmetric positive semidefinite.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cw: ClohessyWiltshire,
        case: EkfCase,
        model: MeasurementModel,
        noise: NoiseModel,
        x0: State,
        p0: Covariance,
        t0: f64,
        max_step: f64,
    ) -> Result<Self, LvlhError> {
        use crate::model::Model;
        cw.validate()?;
        if let EkfCase::MovingShadowee(s) = &case {
            finite_all("case.shadowee0", s)?;
        }
        finite_all("x0", x0.as_slice())?;
        finite_all("p0", p0.as_slice())?;
        finite("t0", t0)?;
        for (field, v, zero_ok) in [
            ("noise.cw", noise.cw, true),
            ("noise.reference", noise.reference, true),
            ("noise.pcp", noise.pcp, true),
            ("noise.position", noise.position, false),
            (
                "noise.line",
                noise.line,
                model == MeasurementModel::AsPrinted,
            ),
            ("max_step", max_step, false),
        ] {
            finite(field, v)?;
            if v < 0.0 || (!zero_ok && v == 0.0) {
                return Err(LvlhError::OutOfRange {
                    field: field.into(),
                    requirement: if zero_ok { "non-negative" } else { "positive" },
                    value: v,
                });
            }
        }
        let sym = (p0 - p0.transpose()).abs().max() <= 1e-12 * p0.abs().max();
        let psd = sym && p0.symmetric_eigenvalues().min() >= -1e-12 * p0.abs().max();
        if !psd {
            return Err(LvlhError::NotPositive {
                field: "p0",
                requirement: "semidefinite",
            });
        }
        let mut q = Covariance::zeros();
        for i in 3..6 {
            q[(i, i)] = noise.cw;
        }
        for i in 6..9 {
            q[(i, i)] = noise.reference;
        }
        q[(9, 9)] = noise.pcp;
        Ok(Self {
            cw,
            case,
            model,
            noise,
            q,
            x: x0,
            p: p0,
            t: t0,
            max_step,
        })
    }

    /// The shadowee's `(r_p, ṙ_p)` at time `t`.
    pub fn shadowee(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        match &self.case {
            EkfCase::ShadoweeAtOrigin => ([0.0; 3], [0.0; 3]),
            EkfCase::MovingShadowee(s0) => {
                let s = self.cw.propagate(s0, t);
                ([s[0], s[1], s[2]], [s[3], s[4], s[5]])
            }
        }
    }

    /// The process model `ẋ = f(x, t)` (noise-free).
    pub fn process(&self, x: &State, t: f64) -> State {
        let n = self.cw.mean_motion;
        let (r_p, v_p) = self.shadowee(t);
        let mut dx = State::zeros();
        for i in 0..3 {
            dx[i] = x[3 + i];
        }
        dx[3] = 2.0 * n * x[4] + 3.0 * n * n * x[0];
        dx[4] = -2.0 * n * x[3];
        dx[5] = -n * n * x[2];
        dx[9] = Pcp::at(x, &r_p, &v_p).rate;
        dx
    }

    /// The process Jacobian `F = ∂f/∂x` (Eqs. 7.29–7.30).
    pub fn process_jacobian(&self, x: &State, t: f64) -> Covariance {
        let n = self.cw.mean_motion;
        let (r_p, v_p) = self.shadowee(t);
        let mut f = Covariance::zeros();
        for i in 0..3 {
            f[(i, 3 + i)] = 1.0;
        }
        f[(3, 0)] = 3.0 * n * n;
        f[(3, 4)] = 2.0 * n;
        f[(4, 3)] = -2.0 * n;
        f[(5, 2)] = -n * n;
        let pcp = Pcp::at(x, &r_p, &v_p);
        for i in 0..3 {
            f[(9, 3 + i)] = pcp.d_velocity[i];
            f[(9, 6 + i)] = pcp.d_reference[i];
        }
        f[(9, 9)] = pcp.d_nu;
        f
    }

    /// The predicted measurement `h(x)` at time `t` (`rows()` entries).
    pub fn measurement(&self, x: &State, t: f64) -> Vec<f64> {
        let (r_p, _) = self.shadowee(t);
        let line: [f64; 3] = std::array::from_fn(|i| x[6 + i] + x[9] * (r_p[i] - x[6 + i]));
        match self.model {
            MeasurementModel::AsPrinted => line.to_vec(),
            MeasurementModel::PositionAndLine => {
                let mut h = vec![x[0], x[1], x[2]];
                h.extend((0..3).map(|i| x[i] - line[i]));
                h
            }
        }
    }

    /// The measurement Jacobian `H = ∂h/∂x`, row-major (`rows()` × 10).
    pub fn measurement_jacobian(&self, x: &State, t: f64) -> Vec<[f64; 10]> {
        let (r_p, _) = self.shadowee(t);
        // the MC line's rows: [O_{3×6}, (1 − ν) I₃, r_p − r_ref]
        let line_rows: Vec<[f64; 10]> = (0..3)
            .map(|i| {
                let mut row = [0.0; 10];
                row[6 + i] = 1.0 - x[9];
                row[9] = r_p[i] - x[6 + i];
                row
            })
            .collect();
        match self.model {
            MeasurementModel::AsPrinted => line_rows,
            MeasurementModel::PositionAndLine => {
                let mut rows: Vec<[f64; 10]> = (0..3)
                    .map(|i| {
                        let mut row = [0.0; 10];
                        row[i] = 1.0;
                        row
                    })
                    .collect();
                rows.extend(line_rows.iter().enumerate().map(|(i, l)| {
                    let mut row = l.map(|v| -v);
                    row[i] = 1.0;
                    row
                }));
                rows
            }
        }
    }

    fn covariance_rate(&self, x: &State, p: &Covariance, t: f64) -> Covariance {
        let f = self.process_jacobian(x, t);
        let fp = f * p;
        fp + fp.transpose() + self.q
    }

    /// Integrates the estimate and its covariance to time `t` (RK4 in steps of
    /// at most `max_step`; `t` before the estimate's time is ignored).
    pub fn predict(&mut self, t: f64) {
        let span = t - self.t;
        if span.is_nan() || span <= 0.0 {
            return;
        }
        let steps = (span / self.max_step).ceil().max(1.0) as usize;
        let h = span / steps as f64;
        for _ in 0..steps {
            let (x, p, t0) = (self.x, self.p, self.t);
            let k1 = (self.process(&x, t0), self.covariance_rate(&x, &p, t0));
            let (x2, p2) = (x + k1.0 * (h / 2.0), p + k1.1 * (h / 2.0));
            let k2 = (
                self.process(&x2, t0 + h / 2.0),
                self.covariance_rate(&x2, &p2, t0 + h / 2.0),
            );
            let (x3, p3) = (x + k2.0 * (h / 2.0), p + k2.1 * (h / 2.0));
            let k3 = (
                self.process(&x3, t0 + h / 2.0),
                self.covariance_rate(&x3, &p3, t0 + h / 2.0),
            );
            let (x4, p4) = (x + k3.0 * h, p + k3.1 * h);
            let k4 = (
                self.process(&x4, t0 + h),
                self.covariance_rate(&x4, &p4, t0 + h),
            );
            self.x = x + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (h / 6.0);
            let p_new = p + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (h / 6.0);
            self.p = (p_new + p_new.transpose()) * 0.5;
            self.t = t0 + h;
        }
    }

    /// Predicts to `t` and updates with the measured position `z` (3 entries,
    /// the shadower's position; the pseudo-measurement is added here).
    ///
    /// # Errors
    ///
    /// [`LvlhError::NonFinite`] naming `z` if it is not finite,
    /// [`LvlhError::NotPositive`] if the innovation covariance is singular.
    pub fn step(&mut self, t: f64, z: &[f64; 3]) -> Result<Innovation, LvlhError> {
        finite_all("z", z)?;
        self.predict(t);
        match self.model {
            MeasurementModel::AsPrinted => self.update::<3>(z),
            MeasurementModel::PositionAndLine => self.update::<6>(z),
        }
    }

    fn update<const M: usize>(&mut self, z: &[f64; 3]) -> Result<Innovation, LvlhError> {
        let h = self.measurement(&self.x, self.t);
        let rows = self.measurement_jacobian(&self.x, self.t);
        let hm = SMatrix::<f64, M, 10>::from_fn(|i, j| rows[i][j]);
        let mut r = SMatrix::<f64, M, M>::zeros();
        let mut zv = SVector::<f64, M>::zeros();
        for i in 0..M {
            if i < 3 {
                r[(i, i)] = self.noise.position;
                zv[i] = z[i];
            } else {
                r[(i, i)] = self.noise.line;
            }
        }
        let innov = zv - SVector::<f64, M>::from_iterator(h);
        let ph = self.p * hm.transpose();
        let s = hm * ph + r;
        let chol = s.cholesky().ok_or(LvlhError::NotPositive {
            field: "innovation covariance",
            requirement: "definite",
        })?;
        let s_inv_innov = chol.solve(&innov);
        let nis = innov.dot(&s_inv_innov);
        let k = ph * chol.inverse();
        self.x += k * innov;
        // Joseph form keeps P symmetric positive semidefinite
        let ikh = Covariance::identity() - k * hm;
        self.p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        Ok(Innovation {
            residual: innov.as_slice().to_vec(),
            nis,
        })
    }
}

/// The PCP rate of the MC rule and its derivatives at a state.
struct Pcp {
    rate: f64,
    d_velocity: [f64; 3],
    d_reference: [f64; 3],
    d_nu: f64,
}

impl Pcp {
    fn at(x: &State, r_p: &[f64; 3], v_p: &[f64; 3]) -> Self {
        let q: [f64; 3] = std::array::from_fn(|i| r_p[i] - x[6 + i]);
        let v_a = [x[3], x[4], x[5]];
        let nu = x[9];
        let rho2 = q.iter().map(|v| v * v).sum::<f64>();
        let (rho4, rho6) = (rho2 * rho2, rho2 * rho2 * rho2);
        let s: f64 = (0..3).map(|i| q[i] * v_p[i]).sum();
        let vp2: f64 = v_p.iter().map(|v| v * v).sum();
        let va2: f64 = v_a.iter().map(|v| v * v).sum();
        // a negative radicand means no MC path at this speed; take Ψ = 0 there
        let psi = (nu * nu * s * s / rho4 - nu * nu * vp2 / rho2 + va2 / rho2)
            .max(0.0)
            .sqrt();
        let rate = -s / rho2 * nu + psi;
        let inv = if psi > 0.0 { 1.0 / psi } else { 0.0 };
        let d_velocity = v_a.map(|v| v * inv / rho2);
        let d_reference = std::array::from_fn(|i| {
            nu * v_p[i] / rho2 - 2.0 * nu * s * q[i] / rho4
                + 0.5
                    * inv
                    * (-2.0 * nu * nu * s * v_p[i] / rho4
                        + 4.0 * nu * nu * s * s * q[i] / rho6
                        + 2.0 * (va2 - nu * nu * vp2) * q[i] / rho4)
        });
        let d_nu = -s / rho2 + inv * (nu * s * s / rho4 - nu * vp2 / rho2);
        Self {
            rate,
            d_velocity,
            d_reference,
            d_nu,
        }
    }
}

/// A windowed χ² test on the normalized innovations: "the shadower flies MC"
/// is rejected when the sum of the last `window` NIS values exceeds the
/// `1 − false_alarm` quantile of χ²(window · rows).
#[derive(Debug, Clone)]
pub struct Detector {
    window: usize,
    threshold: f64,
    recent: std::collections::VecDeque<f64>,
    sum: f64,
}

/// What the detector says after an update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum DetectorVerdict {
    /// Fewer than `window` updates so far.
    Undecided,
    /// The innovations are consistent with MC.
    ConsistentWithMc,
    /// The innovations are too large for MC.
    NotMc,
}

impl Detector {
    /// A detector over `window` updates of `rows` measurement rows at the
    /// false-alarm probability `false_alarm` per decision.
    ///
    /// # Errors
    ///
    /// [`LvlhError::OutOfRange`] naming `window`, `rows` or `false_alarm`
    /// (which must lie in `(0, 0.5)`).
    pub fn new(window: usize, rows: usize, false_alarm: f64) -> Result<Self, LvlhError> {
        for (field, v) in [("window", window), ("rows", rows)] {
            if v == 0 {
                return Err(LvlhError::OutOfRange {
                    field: field.into(),
                    requirement: "positive",
                    value: 0.0,
                });
            }
        }
        if !(false_alarm > 0.0 && false_alarm < 0.5) {
            return Err(LvlhError::OutOfRange {
                field: "false_alarm".into(),
                requirement: "in (0, 0.5)",
                value: false_alarm,
            });
        }
        Ok(Self {
            window,
            threshold: chi2_quantile(1.0 - false_alarm, (window * rows) as f64),
            recent: std::collections::VecDeque::with_capacity(window),
            sum: 0.0,
        })
    }

    /// The threshold on the windowed NIS sum.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Adds one NIS value and decides.
    pub fn push(&mut self, nis: f64) -> DetectorVerdict {
        if self.recent.len() == self.window {
            self.sum -= self.recent.pop_front().unwrap_or(0.0);
        }
        self.recent.push_back(nis);
        self.sum += nis;
        if self.recent.len() < self.window {
            DetectorVerdict::Undecided
        } else if self.sum > self.threshold {
            DetectorVerdict::NotMc
        } else {
            DetectorVerdict::ConsistentWithMc
        }
    }
}

/// The standard normal quantile (Acklam's rational approximation, relative
/// error below 1.2e−9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// The `p` quantile of χ²(k) by the Wilson–Hilferty cube (relative error
/// under 1% for k ≥ 3 and p in [0.01, 0.99], shrinking as k grows).
pub fn chi2_quantile(p: f64, k: f64) -> f64 {
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + normal_quantile(p) * c.sqrt()).powi(3)
}

#[cfg(test)]
mod tests;

//! A 3-DOF point-mass aircraft (Eq. 6.1): the electronic combat air vehicles
//! of Ch. 6 and their phantom.
//!
//! States `(r_E, r_N, r_U, V, γ, χ)` in east-north-up metres, airspeed,
//! flight-path angle and heading (measured from East toward North, since
//! `ṙ_E = V cos χ cos γ`); controls `(T, n, μ)`: thrust (N), load factor
//! (g's) and bank angle (rad):
//!
//! ```text
//! ṙ_E = V cos χ cos γ        V̇ = g [(T − D)/W − sin γ]
//! ṙ_N = V sin χ cos γ        γ̇ = (g/V)(k_n n cos μ − cos γ)
//! ṙ_U = V sin γ              χ̇ = g k_n n sin μ / (V cos γ)
//! ```
//!
//! with the drag `D = ½ρV²S C_D0 + 2k k_n² n² W²/(ρV²S)` (Eq. 6.2) and the
//! weight `W` in newtons. The flat map (Eqs. 6.4–6.12) recovers every state
//! and control from `ṙ` and `r̈`: with `V_h = √(ṙ_E² + ṙ_N²)`,
//!
//! ```text
//! V = ‖ṙ‖   V̇ = ṙᵀr̈/V   γ = atan2(ṙ_U, V_h)   χ = atan2(ṙ_N, ṙ_E)
//! γ̇ = (r̈_U V² − ṙ_U ṙᵀr̈)/(V² V_h)      χ̇ = (r̈_N ṙ_E − ṙ_N r̈_E)/V_h²
//! a = χ̇ V cos γ/g = k_n n sin μ         b = γ̇ V/g + cos γ = k_n n cos μ
//! μ = atan(a/b) ∈ (−90°, 90°)   n = sign(b) √(a² + b²)/k_n   T = W (sin γ + V̇/g) + D
//! ```
//!
//! The bank angle takes the principal branch and the load factor the sign of
//! `b`, so a push-over (`b < 0`) is a negative load factor at a bank inside
//! ±90° rather than a bank beyond it (the bounds allow `n ≥ −1.5` and
//! `|μ| ≤ 80°`). At `b = 0` the bank is ±90°.

use serde::{Deserialize, Serialize};

use super::{Bound, Model, ModelDims, ModelError, Scalar, atan2, positive};

/// The aircraft's constants (Sec. 6.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aircraft {
    /// Wing area `S` (m²). Default 37.16.
    pub wing_area: f64,
    /// Zero-lift drag coefficient `C_D0`. Default 0.02.
    pub zero_lift_drag: f64,
    /// Induced drag coefficient `k`. Default 0.1.
    pub induced_drag: f64,
    /// Load-factor effectiveness `k_n`. Default 1.
    pub load_factor_effectiveness: f64,
    /// Gravity `g` (m/s²). Default 9.81.
    pub gravity: f64,
    /// Air density `ρ` (kg/m³), constant. Default 1.2251.
    pub air_density: f64,
    /// Weight `W` (N). Default 14515 kg × g = 142 392.15 N (the text's
    /// "W = 14515 g").
    pub weight: f64,
}

impl Default for Aircraft {
    fn default() -> Self {
        Self {
            wing_area: 37.16,
            zero_lift_drag: 0.02,
            induced_drag: 0.1,
            load_factor_effectiveness: 1.0,
            gravity: 9.81,
            air_density: 1.2251,
            weight: 14515.0 * 9.81,
        }
    }
}

impl Aircraft {
    /// The drag `D(V, n)` (Eq. 6.2).
    pub fn drag<T: Scalar>(&self, speed: T, load_factor: T) -> T {
        let qs2 = speed * speed * (self.air_density * self.wing_area); // ρV²S = 2qS
        let kn = self.load_factor_effectiveness;
        qs2 * (0.5 * self.zero_lift_drag)
            + load_factor
                * load_factor
                * (2.0 * self.induced_drag * kn * kn * self.weight * self.weight)
                / qs2
    }

    /// The speed of least drag in level flight (`n = 1`),
    /// `(4k k_n²/C_D0)^¼ √(W/(ρS))`.
    pub fn min_drag_speed(&self) -> f64 {
        let kn = self.load_factor_effectiveness;
        (4.0 * self.induced_drag * kn * kn / self.zero_lift_drag).powf(0.25)
            * (self.weight / (self.air_density * self.wing_area)).sqrt()
    }
}

/// Bounds on the aircraft's speed, angles, controls and control rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightEnvelope {
    /// Airspeed `V` (m/s).
    pub speed: Bound,
    /// Flight-path angle `γ` (rad).
    pub flight_path: Bound,
    /// Heading `χ` (rad).
    pub heading: Bound,
    /// Thrust `T` (N).
    pub thrust: Bound,
    /// Load factor `n` (g's).
    pub load_factor: Bound,
    /// Bank angle `μ` (rad).
    pub bank: Bound,
    /// Thrust rate `Ṫ` (N/s).
    pub thrust_rate: Bound,
    /// Load-factor rate `ṅ` (1/s).
    pub load_factor_rate: Bound,
    /// Bank rate `μ̇` (rad/s).
    pub bank_rate: Bound,
}

fn interval(lower: f64, upper: f64) -> Bound {
    Bound { lower, upper }
}

fn degrees(lower: f64, upper: f64) -> Bound {
    interval(lower.to_radians(), upper.to_radians())
}

impl FlightEnvelope {
    /// The bounds of Sec. 8.3, which the phantom-track simulations use.
    pub fn section_8_3() -> Self {
        Self {
            speed: interval(0.0, 200.0),
            flight_path: degrees(-10.0, 10.0),
            heading: degrees(-50.0, 50.0),
            thrust: interval(0.0, 2.29e5),
            load_factor: interval(-1.5, 3.0),
            bank: degrees(-80.0, 80.0),
            thrust_rate: interval(-3e5, 3e5),
            load_factor_rate: interval(-1.0, 1.0),
            bank_rate: degrees(-125.0, 125.0),
        }
    }

    /// The tighter bounds stated in Sec. 6.1 (they conflict with Sec. 8.3's).
    pub fn section_6_1() -> Self {
        Self {
            speed: interval(0.0, 200.0),
            flight_path: degrees(-25.0, 25.0),
            heading: degrees(-50.0, 50.0),
            thrust: interval(0.0, 229_124.0),
            load_factor: interval(-1.5, 3.0),
            bank: degrees(-25.0, 25.0),
            thrust_rate: interval(-3e4, 3e4),
            load_factor_rate: interval(-0.5, 0.5),
            bank_rate: degrees(-10.0, 10.0),
        }
    }

    /// The state bounds in the model's order (positions free).
    pub fn state_bounds(&self) -> Vec<Bound> {
        vec![
            Bound::FREE,
            Bound::FREE,
            Bound::FREE,
            self.speed,
            self.flight_path,
            self.heading,
        ]
    }

    /// The control bounds in the model's order `(T, n, μ)`.
    pub fn control_bounds(&self) -> Vec<Bound> {
        vec![self.thrust, self.load_factor, self.bank]
    }

    /// The control-rate bounds in the model's order `(Ṫ, ṅ, μ̇)`.
    pub fn control_rate_bounds(&self) -> Vec<Bound> {
        vec![self.thrust_rate, self.load_factor_rate, self.bank_rate]
    }
}

impl Model for Aircraft {
    fn dims(&self) -> ModelDims {
        ModelDims {
            n_x: 6,
            n_u: 3,
            n_a: 3,
            n_flat_eq: 0,
        }
    }

    fn state_names(&self) -> Vec<String> {
        ["east", "north", "up", "speed", "gamma", "chi"]
            .map(String::from)
            .to_vec()
    }

    fn control_names(&self) -> Vec<String> {
        ["thrust", "load_factor", "bank"].map(String::from).to_vec()
    }

    fn validate(&self) -> Result<(), ModelError> {
        positive("wing_area", self.wing_area, false)?;
        positive("zero_lift_drag", self.zero_lift_drag, false)?;
        positive("induced_drag", self.induced_drag, false)?;
        positive(
            "load_factor_effectiveness",
            self.load_factor_effectiveness,
            false,
        )?;
        positive("gravity", self.gravity, false)?;
        positive("air_density", self.air_density, false)?;
        positive("weight", self.weight, false)
    }

    fn dynamics<T: Scalar>(&self, x: &[T], u: &[T], _t: T, dx: &mut [T]) {
        let (v, gamma, chi) = (x[3], x[4], x[5]);
        let (thrust, n, mu) = (u[0], u[1], u[2]);
        let g = self.gravity;
        let kn = self.load_factor_effectiveness;
        let (sg, cg) = gamma.sin_cos();
        let (sc, cc) = chi.sin_cos();
        let (sm, cm) = mu.sin_cos();
        dx[0] = v * cc * cg;
        dx[1] = v * sc * cg;
        dx[2] = v * sg;
        dx[3] = ((thrust - self.drag(v, n)) / self.weight - sg) * g;
        dx[4] = (n * cm * kn - cg) * g / v;
        dx[5] = n * sm * (g * kn) / (v * cg);
    }

    /// Written with two reciprocals and the identity `V cos γ = V_h`, so
    /// that the exact Hessian's second-order dual pass (every operation on
    /// a value, a gradient and a Hessian) divides as little as it can:
    /// `a = (r̈_N ṙ_E − ṙ_N r̈_E)/(g V_h)`, `b = (r̈_U V² − ṙ_U ṙᵀr̈)/(g V V_h) + V_h/V`.
    fn flat_map<T: Scalar>(&self, r: &[T], rd: &[T], rdd: &[T], _t: T, x: &mut [T], u: &mut [T]) {
        let g = self.gravity;
        let kn = self.load_factor_effectiveness;
        let vh2 = rd[0] * rd[0] + rd[1] * rd[1];
        let vh = vh2.sqrt();
        let v2 = vh2 + rd[2] * rd[2];
        let v = v2.sqrt();
        let (inv_v, inv_vh) = (v.recip(), vh.recip());
        let rv = rd[0] * rdd[0] + rd[1] * rdd[1] + rd[2] * rdd[2];
        let gamma = atan2(rd[2], vh);
        let chi = atan2(rd[1], rd[0]);
        let a = (rdd[1] * rd[0] - rd[1] * rdd[0]) * inv_vh * (1.0 / g);
        let b = (rdd[2] * v2 - rd[2] * rv) * (inv_v * inv_vh) * (1.0 / g) + vh * inv_v;
        let mu = if b.re() != 0.0 {
            (a / b).atan()
        } else {
            T::from(std::f64::consts::FRAC_PI_2.copysign(a.re()))
        };
        let sign = if b.re() < 0.0 { -1.0 } else { 1.0 };
        let n = (a * a + b * b).sqrt() * (sign / kn);
        // D = ½ρV²S C_D0 + 2k k_n² n² W²/(ρV²S), by 1/V²
        let rho_s = self.air_density * self.wing_area;
        let induced = 2.0 * self.induced_drag * kn * kn * self.weight * self.weight / rho_s;
        let drag = v2 * (0.5 * rho_s * self.zero_lift_drag) + n * n * (inv_v * inv_v) * induced;
        x[..3].copy_from_slice(&r[..3]);
        x[3] = v;
        x[4] = gamma;
        x[5] = chi;
        u[0] = (rd[2] + rv * (1.0 / g)) * inv_v * self.weight + drag;
        u[1] = n;
        u[2] = mu;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    fn plane() -> Aircraft {
        Aircraft::default()
    }

    /// `ṙ` and `r̈` along the flow of the dynamics at `(x, u)`: `r̈ = (∂ṙ/∂x) ẋ`.
    fn flight_derivatives(m: &Aircraft, x: &[f64; 6], u: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
        let mut dx = [0.0; 6];
        m.dynamics(x, u, 0.0, &mut dx);
        let xd: Vec<Dual64> = x
            .iter()
            .zip(&dx)
            .map(|(&a, &d)| Dual64::new(a, d))
            .collect();
        let ud: Vec<Dual64> = u
            .iter()
            .zip(&[0.0; 3])
            .map(|(&a, &d)| Dual64::new(a, d))
            .collect();
        let mut f = [Dual64::from(0.0); 6];
        m.dynamics(&xd, &ud, Dual64::from(0.0), &mut f);
        ([f[0].re, f[1].re, f[2].re], [f[0].eps, f[1].eps, f[2].eps])
    }

    fn flat(m: &Aircraft, rd: [f64; 3], rdd: [f64; 3]) -> ([f64; 6], [f64; 3]) {
        let (mut x, mut u) = ([0.0; 6], [0.0; 3]);
        m.flat_map(&[0.0; 3], &rd, &rdd, 0.0, &mut x, &mut u);
        (x, u)
    }

    /// Level flight at constant speed: no bank, `n = 1/k_n`, `T = D(V, 1)`
    /// (the specification's P3, from an independent script).
    #[test]
    fn level_flight_needs_the_drag_as_thrust() {
        let m = plane();
        for (speed, thrust) in [
            (150.0, 14201.9410),
            (140.0, 13467.4769),
            (100.0, 13459.9514),
        ] {
            let (x, u) = flat(&m, [speed, 0.0, 0.0], [0.0; 3]);
            assert!((x[3] - speed).abs() < 1e-12 && x[4] == 0.0 && x[5] == 0.0);
            assert!(u[2].abs() < 1e-15 && (u[1] - 1.0).abs() < 1e-15);
            assert!((u[0] - thrust).abs() < 1e-4, "V = {speed}: T = {}", u[0]);
        }
    }

    /// The speed of least drag and the least drag `2 k_n W √(k C_D0)` (P4).
    #[test]
    fn least_drag_is_at_the_minimum_drag_speed() {
        let m = plane();
        let v = m.min_drag_speed();
        assert!((v - 118.2706).abs() < 1e-4, "{v}");
        let d = m.drag(v, 1.0);
        assert!((d - 12735.9411).abs() < 1e-4, "{d}");
        assert!(m.drag(0.99 * v, 1.0) > d && m.drag(1.01 * v, 1.0) > d);
    }

    /// A level coordinated turn at 150 m/s and 30° of bank turns at
    /// `g tan μ / V` with `n = 1/cos μ` (P5); heading north-east.
    #[test]
    fn a_level_turn_recovers_its_bank_and_load_factor() {
        let m = plane();
        let (speed, bank, chi) = (150.0, 30f64.to_radians(), 0.4f64);
        let rate = m.gravity * bank.tan() / speed;
        assert!((rate - 0.037759).abs() < 1e-6);
        let rd = [speed * chi.cos(), speed * chi.sin(), 0.0];
        let rdd = [-speed * rate * chi.sin(), speed * rate * chi.cos(), 0.0];
        let (x, u) = flat(&m, rd, rdd);
        assert!((x[5] - chi).abs() < 1e-14);
        assert!((u[2] - bank).abs() < 1e-12, "bank {}", u[2]);
        assert!((u[1] - 1.154701).abs() < 1e-6, "n {}", u[1]);
        assert!((u[0] - 15521.5676).abs() < 1e-4, "T {}", u[0]);
        // turning the other way banks the other way
        let (_, u) = flat(&m, rd, rdd.map(|a| -a));
        assert!((u[2] + bank).abs() < 1e-12);
    }

    /// A straight climb at 5°: `n = cos γ`, `T = W sin γ + D` (P6).
    #[test]
    fn a_straight_climb_needs_weight_and_drag() {
        let m = plane();
        let (speed, gamma) = (150.0, 5f64.to_radians());
        let (x, u) = flat(
            &m,
            [speed * gamma.cos(), 0.0, speed * gamma.sin()],
            [0.0; 3],
        );
        assert!((x[4] - gamma).abs() < 1e-14);
        assert!((u[1] - 0.996195).abs() < 1e-6, "n {}", u[1]);
        assert!((u[0] - 26582.1625).abs() < 1e-4, "T {}", u[0]);
    }

    /// The flat map inverts the dynamics (P2) at states and controls across
    /// the envelope, push-overs (`n < 0`) included, and the lift identity
    /// `k_n |n| g = ‖(I − ṙṙᵀ/V²)(r̈ + g e_U)‖` holds (P7).
    #[test]
    fn the_flat_map_inverts_the_dynamics() {
        let m = plane();
        let cases = [
            ([10.0, -20.0, 3000.0, 150.0, 0.05, 0.3], [20000.0, 1.2, 0.4]),
            ([0.0, 0.0, 1000.0, 120.0, -0.15, -0.7], [5000.0, 2.5, -1.2]),
            ([0.0, 0.0, 1000.0, 180.0, 0.1, 2.0], [150000.0, -0.8, 0.3]),
            ([0.0, 0.0, 1000.0, 90.0, 0.0, -2.5], [0.0, 0.3, -0.2]),
        ];
        for (x, u) in cases {
            let (rd, rdd) = flight_derivatives(&m, &x, &u);
            let (mut xf, mut uf) = ([0.0; 6], [0.0; 3]);
            m.flat_map(&x[..3], &rd, &rdd, 0.0, &mut xf, &mut uf);
            for i in 0..6 {
                assert!(
                    (xf[i] - x[i]).abs() < 1e-12 * (1.0 + x[i].abs()),
                    "x[{i}] {xf:?} {x:?}"
                );
            }
            for i in 0..3 {
                assert!(
                    (uf[i] - u[i]).abs() < 1e-9 * (1.0 + u[i].abs()),
                    "u[{i}] {uf:?} {u:?}"
                );
            }
            let v2: f64 = rd.iter().map(|a| a * a).sum();
            let w = [rdd[0], rdd[1], rdd[2] + m.gravity];
            let along: f64 = rd.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / v2;
            let normal = (0..3)
                .map(|i| (w[i] - along * rd[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            let lift = m.load_factor_effectiveness * u[1].abs() * m.gravity;
            assert!(
                (normal - lift).abs() < 1e-12 * lift.max(1.0),
                "{normal} vs {lift}"
            );
        }
    }

    /// The flat controls of a polynomial path, fed to the dynamics from the
    /// path's flat initial state, fly the path (P1: 30 s, RK4).
    #[test]
    fn flat_controls_fly_the_path() {
        let m = plane();
        let c = [
            [0.0, 150.0, 0.3, -0.01],
            [0.0, 25.0, -0.2, 0.008],
            [3000.0, 8.0, 0.05, -0.002],
        ];
        let path = |t: f64| -> [[f64; 3]; 3] {
            let mut out = [[0.0; 3]; 3];
            for i in 0..3 {
                let [a0, a1, a2, a3] = c[i];
                out[0][i] = a0 + t * (a1 + t * (a2 + t * a3));
                out[1][i] = a1 + t * (2.0 * a2 + 3.0 * a3 * t);
                out[2][i] = 2.0 * a2 + 6.0 * a3 * t;
            }
            out
        };
        let state_control = |t: f64| {
            let [r, rd, rdd] = path(t);
            let (mut x, mut u) = ([0.0; 6], [0.0; 3]);
            m.flat_map(&r, &rd, &rdd, t, &mut x, &mut u);
            (x, u)
        };
        let f = |t: f64, x: &[f64; 6]| {
            let (_, u) = state_control(t);
            let mut dx = [0.0; 6];
            m.dynamics(x, &u, t, &mut dx);
            dx
        };
        let (mut x, _) = state_control(0.0);
        let h = 0.005;
        let mut worst = 0.0f64;
        for step in 0..6000 {
            let t = step as f64 * h;
            let add = |x: &[f64; 6], k: &[f64; 6], s: f64| std::array::from_fn(|i| x[i] + s * k[i]);
            let k1 = f(t, &x);
            let k2 = f(t + 0.5 * h, &add(&x, &k1, 0.5 * h));
            let k3 = f(t + 0.5 * h, &add(&x, &k2, 0.5 * h));
            let k4 = f(t + h, &add(&x, &k3, h));
            for i in 0..6 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            let r = path(t + h)[0];
            for i in 0..3 {
                worst = worst.max((x[i] - r[i]).abs());
            }
        }
        assert!(worst < 1e-6, "the path drifts by {worst} m");
    }

    /// Eqs. 6.4–6.12 as the text writes them (the flat map before its
    /// rewrite with fewer divisions).
    fn textbook_flat_map<T: Scalar>(m: &Aircraft, rd: &[T], rdd: &[T]) -> [T; 6] {
        let g = m.gravity;
        let kn = m.load_factor_effectiveness;
        let vh2 = rd[0] * rd[0] + rd[1] * rd[1];
        let vh = vh2.sqrt();
        let v2 = vh2 + rd[2] * rd[2];
        let v = v2.sqrt();
        let rv = rd[0] * rdd[0] + rd[1] * rdd[1] + rd[2] * rdd[2];
        let vdot = rv / v;
        let gamma_dot = (rdd[2] * v2 - rd[2] * rv) / (v2 * vh);
        let chi_dot = (rdd[1] * rd[0] - rd[1] * rdd[0]) / vh2;
        let cos_gamma = vh / v;
        let a = chi_dot * v * cos_gamma / g;
        let b = gamma_dot * v / g + cos_gamma;
        let mu = (a / b).atan();
        let sign = if b.re() < 0.0 { -1.0 } else { 1.0 };
        let n = (a * a + b * b).sqrt() * (sign / kn);
        let thrust = (rd[2] / v + vdot / g) * m.weight + m.drag(v, n);
        [v, atan2(rd[2], vh), atan2(rd[1], rd[0]), thrust, n, mu]
    }

    /// The flat map, its gradient and its Hessian in `(ṙ, r̈)` (second-order
    /// dual numbers) agree with the text's form, climbing and diving,
    /// turning both ways, pushing over.
    #[test]
    fn the_flat_map_and_its_second_derivatives_match_the_text() {
        use num_dual::Dual2SVec64;
        let m = plane();
        let cases = [
            ([150.0, 20.0, 5.0], [0.3, -2.0, 0.4]),
            ([-40.0, 130.0, -12.0], [4.0, 1.0, -3.0]),
            ([90.0, -60.0, 2.0], [-1.5, -6.0, -25.0]),
            ([180.0, 0.5, 0.0], [0.0, 9.0, 0.0]),
        ];
        for (rd, rdd) in cases {
            let q: Vec<Dual2SVec64<6>> = rd
                .iter()
                .chain(&rdd)
                .enumerate()
                .map(|(i, &x)| Dual2SVec64::<6>::from_re(x).derivative(i))
                .collect();
            let zero = Dual2SVec64::<6>::from_re(0.0);
            let (mut x, mut u) = ([zero; 6], [zero; 3]);
            m.flat_map(&[zero; 3], &q[..3], &q[3..], zero, &mut x, &mut u);
            let ours = [x[3], x[4], x[5], u[0], u[1], u[2]];
            let text = textbook_flat_map(&m, &q[..3], &q[3..]);
            for (o, (a, b)) in ours.iter().zip(&text).enumerate() {
                let scale = 1.0 + b.re.abs();
                assert!(
                    (a.re - b.re).abs() < 1e-12 * scale,
                    "output {o}: {a:?} {b:?}"
                );
                let (ga, gb) = (a.v1.0.unwrap(), b.v1.0.unwrap());
                let (ha, hb) = (a.v2.0.unwrap(), b.v2.0.unwrap());
                let gs = 1.0 + gb.amax();
                let hs = 1.0 + hb.amax();
                assert!((ga - gb).amax() < 1e-11 * gs, "gradient of output {o}");
                assert!((ha - hb).amax() < 1e-10 * hs, "Hessian of output {o}");
            }
        }
    }

    #[test]
    fn bad_constants_are_named() {
        let m = Aircraft {
            weight: -1.0,
            ..Aircraft::default()
        };
        assert!(m.validate().unwrap_err().to_string().contains("weight"));
        let m = Aircraft {
            air_density: f64::NAN,
            ..Aircraft::default()
        };
        assert!(
            m.validate()
                .unwrap_err()
                .to_string()
                .contains("air_density")
        );
    }

    /// Sec. 8.3's envelope is the default and Sec. 6.1's the tighter variant.
    #[test]
    fn envelopes_hold_the_stated_bounds() {
        let e = FlightEnvelope::section_8_3();
        assert_eq!(e.control_bounds()[0].upper, 2.29e5);
        assert!((e.bank.upper - 80f64.to_radians()).abs() < 1e-15);
        let tight = FlightEnvelope::section_6_1();
        assert!(tight.bank.upper < e.bank.upper && tight.thrust_rate.upper < e.thrust_rate.upper);
        assert_eq!(e.state_bounds().len(), 6);
        assert_eq!(e.control_rate_bounds().len(), 3);
    }
}

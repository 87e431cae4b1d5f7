//! Relative motion near a circular orbit: the Clohessy–Wiltshire equations
//! (Eq. 7.1) with the thrust acceleration as the control.
//!
//! The local-vertical local-horizontal (LVLH) frame rides on a circular orbit
//! of mean motion `n = √(μ/R³)`: `x` is radial (outward), `y` along-track and
//! `z` cross-track. States `(x, y, z, vx, vy, vz)`, controls `(ax, ay, az)`:
//!
//! ```text
//! a_x = ẍ − 2n ẏ − 3n² x
//! a_y = ÿ + 2n ẋ                                                       (7.1)
//! a_z = z̈ + n² z
//! ```
//!
//! The flat map is injective (`u` is read off `r̈` and the drift), so a
//! motion-camouflage path gives its thrust at once. Free motion (`a = 0`) has
//! the closed-form state transition [`ClohessyWiltshire::propagate`], so a
//! free shadowee is propagated exactly rather than integrated, and two
//! integrals, [`ClohessyWiltshire::energy`] and
//! [`ClohessyWiltshire::drift_integral`], that thrust changes at the rates
//! `v·a` and `a_y`.
//!
//! Lengths are in any unit `L` (the tests use km) and times in seconds; the
//! dissertation fixes neither, nor any orbit.

use serde::{Deserialize, Serialize};

use super::{Model, ModelDims, ModelError, Scalar, positive};

/// The Clohessy–Wiltshire model of a circular reference orbit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClohessyWiltshire {
    /// Mean motion `n` of the reference orbit (rad/s), positive.
    pub mean_motion: f64,
}

impl ClohessyWiltshire {
    /// A model of mean motion `n` (rad/s).
    ///
    /// # Errors
    ///
    /// [`ModelError`] naming `mean_motion` unless it is finite and positive.
    pub fn new(mean_motion: f64) -> Result<Self, ModelError> {
        let m = Self { mean_motion };
        m.validate()?;
        Ok(m)
    }

    /// The model of a circular orbit of radius `radius` about a body of
    /// gravitational parameter `mu` (consistent units, e.g. km and km³/s²):
    /// `n = √(μ/R³)`.
    ///
    /// # Errors
    ///
    /// [`ModelError`] naming `mu` or `radius` unless both are finite and positive.
    pub fn from_orbit(mu: f64, radius: f64) -> Result<Self, ModelError> {
        positive("mu", mu, false)?;
        positive("radius", radius, false)?;
        Self::new((mu / radius.powi(3)).sqrt())
    }

    /// The orbital period `2π/n` (s).
    pub fn period(&self) -> f64 {
        std::f64::consts::TAU / self.mean_motion
    }

    /// The free drift `f(r, ṙ)` of Eq. 7.1, so that `r̈ = f + a`.
    pub fn drift<T: Scalar>(&self, r: &[T], rd: &[T]) -> [T; 3] {
        let n = self.mean_motion;
        [
            rd[1] * (2.0 * n) + r[0] * (3.0 * n * n),
            rd[0] * (-2.0 * n),
            r[2] * (-n * n),
        ]
    }

    /// The free state at time `t` after the state `s0` (`t` may be negative):
    /// the closed-form solution of Eq. 7.1 with `a = 0`. With `c = cos nt`,
    /// `s = sin nt`:
    ///
    /// ```text
    /// x = (4 − 3c) x₀ + (s/n) ẋ₀ + (2/n)(1 − c) ẏ₀
    /// y = 6(s − nt) x₀ + y₀ − (2/n)(1 − c) ẋ₀ + ((4s − 3nt)/n) ẏ₀
    /// z = c z₀ + (s/n) ż₀
    /// ẋ = 3ns x₀ + c ẋ₀ + 2s ẏ₀
    /// ẏ = −6n(1 − c) x₀ − 2s ẋ₀ + (4c − 3) ẏ₀
    /// ż = −ns z₀ + c ż₀
    /// ```
    ///
    /// Generic in `t` so that a final time can be differentiated through it.
    pub fn propagate<T: Scalar>(&self, s0: &[f64; 6], t: T) -> [T; 6] {
        let n = self.mean_motion;
        let nt = t * n;
        let (s, c) = nt.sin_cos();
        let [x0, y0, z0, u0, v0, w0] = *s0;
        let one_c = -c + 1.0;
        [
            (-c * 3.0 + 4.0) * x0 + s * (u0 / n) + one_c * (2.0 * v0 / n),
            (s - nt) * (6.0 * x0) + y0 - one_c * (2.0 * u0 / n) + (s * 4.0 - nt * 3.0) * (v0 / n),
            c * z0 + s * (w0 / n),
            s * (3.0 * n * x0) + c * u0 + s * (2.0 * v0),
            one_c * (-6.0 * n * x0) - s * (2.0 * u0) + (c * 4.0 - 3.0) * v0,
            s * (-n * z0) + c * w0,
        ]
    }

    /// The energy-like integral `E = ½‖v‖² − (3/2)n²x² + ½n²z²`, constant in
    /// free motion; under thrust `dE/dt = v·a`.
    pub fn energy(&self, s: &[f64; 6]) -> f64 {
        let n2 = self.mean_motion * self.mean_motion;
        0.5 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]) - 1.5 * n2 * s[0] * s[0]
            + 0.5 * n2 * s[2] * s[2]
    }

    /// The along-track integral `C = ẏ + 2nx`, constant in free motion; under
    /// thrust `dC/dt = a_y`. It is zero exactly when the free motion has no
    /// secular drift (see [`ClohessyWiltshire::drift_rate`]).
    pub fn drift_integral(&self, s: &[f64; 6]) -> f64 {
        s[4] + 2.0 * self.mean_motion * s[0]
    }

    /// The secular along-track drift per unit time, `−3(ẏ + 2nx)`: the mean of
    /// `ẏ` over an orbit (from [`ClohessyWiltshire::propagate`], the terms in
    /// `nt`). Zero exactly when `ẏ₀ = −2n x₀`, and then the free motion is
    /// `2π/n`-periodic.
    pub fn drift_rate(&self, s: &[f64; 6]) -> f64 {
        -3.0 * self.drift_integral(s)
    }
}

const STATES: [&str; 6] = ["x", "y", "z", "vx", "vy", "vz"];
const CONTROLS: [&str; 3] = ["ax", "ay", "az"];

impl Model for ClohessyWiltshire {
    fn dims(&self) -> ModelDims {
        ModelDims {
            n_x: 6,
            n_u: 3,
            n_a: 3,
            n_flat_eq: 0,
        }
    }

    fn state_names(&self) -> Vec<String> {
        STATES.iter().map(|s| s.to_string()).collect()
    }

    fn control_names(&self) -> Vec<String> {
        CONTROLS.iter().map(|s| s.to_string()).collect()
    }

    fn validate(&self) -> Result<(), ModelError> {
        positive("mean_motion", self.mean_motion, false)
    }

    fn dynamics<T: Scalar>(&self, x: &[T], u: &[T], _t: T, dx: &mut [T]) {
        let f = self.drift(&x[..3], &x[3..6]);
        dx[..3].copy_from_slice(&x[3..6]);
        for i in 0..3 {
            dx[3 + i] = f[i] + u[i];
        }
    }

    fn flat_map<T: Scalar>(&self, r: &[T], rd: &[T], rdd: &[T], _t: T, x: &mut [T], u: &mut [T]) {
        x[..3].copy_from_slice(&r[..3]);
        x[3..6].copy_from_slice(&rd[..3]);
        let f = self.drift(r, rd);
        for i in 0..3 {
            u[i] = rdd[i] - f[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The test orbit: μ⊕ = 398600.4418 km³/s², R = 6778 km (a test choice;
    /// the dissertation gives no orbit).
    fn test_orbit() -> ClohessyWiltshire {
        ClohessyWiltshire::from_orbit(398_600.441_8, 6778.0).unwrap()
    }

    fn rk4_step(m: &ClohessyWiltshire, s: &mut [f64; 6], a: &[f64; 3], h: f64) {
        let f = |s: &[f64; 6]| {
            let mut d = [0.0; 6];
            m.dynamics(&s[..], &a[..], 0.0, &mut d);
            d
        };
        let add = |s: &[f64; 6], k: &[f64; 6], c: f64| -> [f64; 6] {
            std::array::from_fn(|i| s[i] + c * k[i])
        };
        let k1 = f(s);
        let k2 = f(&add(s, &k1, h / 2.0));
        let k3 = f(&add(s, &k2, h / 2.0));
        let k4 = f(&add(s, &k3, h));
        for i in 0..6 {
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    const S0: [f64; 6] = [0.8, -1.5, 0.4, 6e-4, -1.2e-3, 3e-4];

    #[test]
    fn the_test_orbit_has_its_mean_motion_and_period() {
        let m = test_orbit();
        assert!((m.mean_motion - 1.131401e-3).abs() < 5e-10);
        assert!((m.period() - 5553.456).abs() < 5e-3);
    }

    #[test]
    fn the_closed_form_agrees_with_an_integration_over_three_orbits() {
        let m = test_orbit();
        let (h, steps) = (0.25, (3.0 * m.period() / 0.25) as usize);
        let mut s = S0;
        let mut worst: f64 = 0.0;
        for k in 1..=steps {
            rk4_step(&m, &mut s, &[0.0; 3], h);
            if k % 400 == 0 || k == steps {
                let exact = m.propagate(&S0, k as f64 * h);
                for i in 0..3 {
                    worst = worst.max((exact[i] - s[i]).abs());
                }
            }
        }
        assert!(worst < 2e-11, "closed form vs RK4: {worst:e} km");
    }

    #[test]
    fn propagation_composes_and_runs_backwards() {
        let m = test_orbit();
        let (t1, t2) = (1234.5, 3456.7);
        let direct = m.propagate(&S0, t1 + t2);
        let twice = m.propagate(&m.propagate(&S0, t1), t2);
        let back = m.propagate(&m.propagate(&S0, t1), -t1);
        for i in 0..6 {
            assert!((direct[i] - twice[i]).abs() < 1e-12 * (1.0 + direct[i].abs()));
            assert!((back[i] - S0[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn the_difference_of_free_motions_is_free() {
        let m = test_orbit();
        let s1 = [0.1, 0.2, -0.3, 1e-4, 2e-4, -5e-4];
        let diff: [f64; 6] = std::array::from_fn(|i| S0[i] - s1[i]);
        let t: f64 = 2718.0;
        let (a, b, d) = (
            m.propagate(&S0, t),
            m.propagate(&s1, t),
            m.propagate(&diff, t),
        );
        for i in 0..6 {
            assert!((a[i] - b[i] - d[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn the_propagated_state_satisfies_the_free_dynamics() {
        // the velocity rows are the time derivative of the position rows
        // (dual numbers in t), and the acceleration is the drift
        use num_dual::Dual64;
        let m = test_orbit();
        for &t in &[0.0, 700.0, 4000.0, 12000.0] {
            let s = m.propagate(&S0, Dual64::new(t, 1.0));
            let f = m.drift(&s[..3], &s[3..]);
            for i in 0..3 {
                assert!((s[i].eps - s[3 + i].re).abs() < 1e-15);
                assert!((s[3 + i].eps - f[i].re).abs() < 1e-17);
            }
        }
    }

    #[test]
    fn the_integrals_hold_free_and_change_with_thrust_as_stated() {
        let m = test_orbit();
        let (e0, c0) = (m.energy(&S0), m.drift_integral(&S0));
        for &t in &[500.0, 5000.0, 15000.0] {
            let s = m.propagate(&S0, t);
            assert!((m.energy(&s) - e0).abs() < 5e-11 * e0.abs());
            assert!((m.drift_integral(&s) - c0).abs() < 5e-11 * c0.abs());
        }
        // under a constant thrust, E − E₀ = a·(r − r₀) and C − C₀ = a_y t
        let a = [2e-7, -3e-7, 1e-7];
        let (h, steps) = (0.5, 8000);
        let mut s = S0;
        for _ in 0..steps {
            rk4_step(&m, &mut s, &a, h);
        }
        let t = h * steps as f64;
        let work: f64 = (0..3).map(|i| a[i] * (s[i] - S0[i])).sum();
        let de = m.energy(&s) - e0;
        assert!((de - work).abs() < 5e-11 * work.abs(), "{de:e} vs {work:e}");
        let dc = m.drift_integral(&s) - c0;
        assert!((dc - a[1] * t).abs() < 5e-11 * (a[1] * t).abs());
    }

    #[test]
    fn no_drift_means_periodic_motion() {
        let m = test_orbit();
        let n = m.mean_motion;
        let mut s0 = S0;
        s0[4] = -2.0 * n * s0[0];
        assert_eq!(m.drift_rate(&s0), 0.0);
        let s = m.propagate(&s0, m.period());
        for i in 0..6 {
            assert!((s[i] - s0[i]).abs() < 1e-12, "state {i}");
        }
        // with drift, one orbit moves the along-track position by T times the rate
        let s = m.propagate(&S0, m.period());
        let moved = s[1] - S0[1];
        assert!((moved - m.drift_rate(&S0) * m.period()).abs() < 1e-11 * moved.abs());
    }

    #[test]
    fn the_flat_map_inverts_the_dynamics() {
        let m = test_orbit();
        let (x, u) = (S0, [1e-6, -2e-6, 3e-7]);
        let mut dx = [0.0; 6];
        m.dynamics(&x, &u, 0.0, &mut dx);
        let (mut xf, mut uf) = ([0.0; 6], [0.0; 3]);
        m.flat_map(&x[..3], &x[3..], &dx[3..], 0.0, &mut xf, &mut uf);
        assert_eq!(xf, x);
        for i in 0..3 {
            assert!((uf[i] - u[i]).abs() < 1e-20);
        }
    }

    #[test]
    fn bad_orbits_are_named() {
        for (r, field) in [
            (ClohessyWiltshire::new(0.0), "mean_motion"),
            (ClohessyWiltshire::new(f64::NAN), "mean_motion"),
            (ClohessyWiltshire::from_orbit(-1.0, 7000.0), "mu"),
            (ClohessyWiltshire::from_orbit(1.0, f64::INFINITY), "radius"),
        ] {
            let e = r.unwrap_err();
            assert!(e.to_string().starts_with(field), "{e}");
        }
    }
}

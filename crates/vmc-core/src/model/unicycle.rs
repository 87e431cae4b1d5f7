//! The two-wheel unicycle robot (Eq. 7.35, Sec. 8.2).

use serde::{Deserialize, Serialize};

use super::{Bound, Model, ModelDims, ModelError, Scalar, atan2};

/// Which way the robot faces relative to its velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gear {
    /// Heading along the velocity, `v = +‖ṙ‖ ≥ 0` (the dissertation's choice).
    #[default]
    Forward,
    /// Heading against the velocity, `v = −‖ṙ‖ ≤ 0`.
    Reverse,
}

/// `ẋ = v cos θ`, `ẏ = v sin θ`, `θ̇ = ω`; states `(x, y, theta)`, controls `(v, omega)`.
///
/// The flat map (Sec. 8.2, with the errata of the design notes):
///
/// ```text
/// θ = atan2(ẏ, ẋ),   v = ‖ṙ‖,   ω = (ÿẋ − ẍẏ)/(ẋ² + ẏ²)
/// ```
///
/// Both signs `v = ±‖ṙ‖` satisfy the dynamics (with `θ` shifted by π); [`Gear`]
/// picks one, forward by default. The map is singular at rest (`ṙ = 0`): the
/// heading is undefined and `‖ṙ‖` is not differentiable there, so at exactly
/// `ṙ = 0` it returns `θ = v = ω = 0` (with zero derivatives) rather than NaN.
/// Constraints should use the smooth polynomial forms
/// ([`Unicycle::speed_constraint`], [`Unicycle::turn_rate_constraints`],
/// [`Unicycle::heading_constraints`]) instead of bounds on `v`, `ω`, `θ`.
///
/// `θ` lies in `(−π, π]` and jumps by 2π when the heading crosses ±π; its
/// derivatives are continuous there (see [`atan2`]). Use [`unwrap_angles`] to
/// make a sampled heading continuous (e.g. to warm-start a baseline solve).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Unicycle {
    /// Forward (default) or reverse.
    #[serde(default)]
    pub gear: Gear,
}

impl Unicycle {
    /// `ẋ² + ẏ²` (= `v²`).
    pub fn speed_squared<T: Scalar>(rd: &[T]) -> T {
        rd[0] * rd[0] + rd[1] * rd[1]
    }

    /// `|v| ≤ v_max` as the smooth `ẋ² + ẏ² − v_max² ≤ 0`.
    pub fn speed_constraint<T: Scalar>(rd: &[T], v_max: f64) -> T {
        Self::speed_squared(rd) - v_max * v_max
    }

    /// `|ω| ≤ ω_max` as two polynomial constraints `≤ 0`, free of the division by
    /// the speed: `±(ÿẋ − ẍẏ) − ω_max (ẋ² + ẏ²)`. Equivalent to the bound wherever
    /// the robot moves.
    pub fn turn_rate_constraints<T: Scalar>(rd: &[T], rdd: &[T], omega_max: f64) -> [T; 2] {
        let num = rdd[1] * rd[0] - rdd[0] * rd[1];
        let cap = Self::speed_squared(rd) * omega_max;
        [num - cap, -num - cap]
    }

    /// The range of the speed `‖ṙ‖` that the bound on `v` allows in this gear.
    fn speed_range(&self, v: Bound) -> (f64, f64) {
        match self.gear {
            Gear::Forward => (v.lower, v.upper),
            Gear::Reverse => (-v.upper, -v.lower),
        }
    }

    /// Box bounds `|v| ≤ v_max`, `|ω| ≤ ω_max` on the controls (baseline form).
    ///
    /// # Errors
    ///
    /// [`ModelError::OutOfRange`] / [`ModelError::NonFinite`] naming `v_max` or
    /// `omega_max` unless positive.
    pub fn control_bounds(v_max: f64, omega_max: f64) -> Result<[Bound; 2], ModelError> {
        Ok([
            Bound::symmetric("v_max", v_max)?,
            Bound::symmetric("omega_max", omega_max)?,
        ])
    }
}

impl Model for Unicycle {
    fn dims(&self) -> ModelDims {
        ModelDims {
            n_x: 3,
            n_u: 2,
            n_a: 2,
            n_flat_eq: 0,
        }
    }

    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "y".into(), "theta".into()]
    }

    fn control_names(&self) -> Vec<String> {
        vec!["v".into(), "omega".into()]
    }

    fn dynamics<T: Scalar>(&self, x: &[T], u: &[T], _t: T, dx: &mut [T]) {
        let (s, c) = x[2].sin_cos();
        dx[0] = u[0] * c;
        dx[1] = u[0] * s;
        dx[2] = u[1];
    }

    fn heading_index(&self) -> Option<usize> {
        Some(2)
    }

    /// A heading boundary condition `θ = θ₀` on the velocity direction:
    /// returns `(h, g)` with the equality `h = ẏ cos θ₀ − ẋ sin θ₀ = 0` (ṙ parallel
    /// to the heading) and the inequality `g = −(ẋ cos θ₀ + ẏ sin θ₀) ≤ 0` (pointing
    /// forward; backward in [`Gear::Reverse`]). Unlike `atan2(ẏ, ẋ) − θ₀` this is
    /// smooth, has no 2π ambiguity, and leaves the speed free.
    fn heading_constraints<T: Scalar>(&self, rd: &[T], theta0: f64) -> (T, T) {
        let (s, c) = theta0.sin_cos();
        let along = rd[0] * c + rd[1] * s;
        let h = rd[1] * c - rd[0] * s;
        match self.gear {
            Gear::Forward => (h, -along),
            Gear::Reverse => (h, along),
        }
    }

    /// The speed bound as `‖ṙ‖² ≤ v_max²` (and `‖ṙ‖² ≥ v_min²` for a positive
    /// minimum speed in the gear's direction), the turn rate's as
    /// [`Unicycle::turn_rate_constraints`]' division-free rows: one row per
    /// finite end.
    fn flat_control_bound_rows(&self, bounds: &[Bound]) -> Option<usize> {
        let (lo, hi) = self.speed_range(bounds[0]);
        Some(
            usize::from(hi.is_finite())
                + usize::from(lo > 0.0)
                + usize::from(bounds[1].upper.is_finite())
                + usize::from(bounds[1].lower.is_finite()),
        )
    }

    fn flat_control_bounds<T: Scalar>(
        &self,
        bounds: &[Bound],
        _r: &[T],
        rd: &[T],
        rdd: &[T],
        _t: T,
        out: &mut [T],
    ) -> usize {
        let s2 = Self::speed_squared(rd);
        let (lo, hi) = self.speed_range(bounds[0]);
        let mut m = 0;
        if hi.is_finite() {
            out[m] = s2 - hi.max(0.0).powi(2);
            m += 1;
        }
        if lo > 0.0 {
            out[m] = -s2 + lo * lo;
            m += 1;
        }
        let num = rdd[1] * rd[0] - rdd[0] * rd[1];
        let omega = bounds[1];
        if omega.upper.is_finite() {
            out[m] = num - s2 * omega.upper;
            m += 1;
        }
        if omega.lower.is_finite() {
            out[m] = s2 * omega.lower - num;
            m += 1;
        }
        m
    }

    fn flat_map<T: Scalar>(&self, r: &[T], rd: &[T], rdd: &[T], _t: T, x: &mut [T], u: &mut [T]) {
        x[0] = r[0];
        x[1] = r[1];
        let s2 = Self::speed_squared(rd);
        if s2.re() == 0.0 {
            x[2] = T::from(0.0);
            u[0] = T::from(0.0);
            u[1] = T::from(0.0);
            return;
        }
        let speed = s2.sqrt();
        let (theta, v) = match self.gear {
            Gear::Forward => (atan2(rd[1], rd[0]), speed),
            Gear::Reverse => (atan2(-rd[1], -rd[0]), -speed),
        };
        x[2] = theta;
        u[0] = v;
        u[1] = (rdd[1] * rd[0] - rdd[0] * rd[1]) / s2;
    }
}

/// Removes the 2π jumps of a sampled angle in place, so that consecutive values
/// differ by at most π.
pub fn unwrap_angles(theta: &mut [f64]) {
    use std::f64::consts::{PI, TAU};
    let mut offset = 0.0;
    for k in 1..theta.len() {
        let raw = theta[k] + offset;
        let jump = raw - theta[k - 1];
        let turns = ((jump + PI) / TAU).floor();
        offset -= turns * TAU;
        theta[k] = raw - turns * TAU;
    }
}

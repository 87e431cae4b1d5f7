//! The Breakwell problem: `min ½∫₀¹ u² dt`, `ẍ = u`, `x(0) = 0`, `ẋ(0) = 1`,
//! `x(1) = 0`, `ẋ(1) = −1`, `x(t) ≤ l`, `t_f = 1` (Bryson & Ho, Sec. 3.11).
//!
//! The optimum has three regimes: unconstrained for `l ≥ 1/4`
//! (`x = t(1 − t)`, `J* = 2`), touching the bound at `t = ½` for
//! `1/6 ≤ l ≤ 1/4` (`J* = 2 + 6(1 − 4l)²`), and a boundary arc on
//! `[3l, 1 − 3l]` for `l ≤ 1/6` (`J* = 4/(9l)`). With one position state the VMC
//! subspace is the full space (Sec. 3.4), so every method must reach `J*`.

use crate::model::{Bound, DoubleIntegrator};
use crate::problem::{Cost, FinalTime, Problem, ProblemError};

/// The Breakwell problem with state bound `x ≤ l`.
///
/// # Errors
///
/// [`ProblemError::EmptyBound`] (field `state_bounds[0]`) for a NaN `l`;
/// [`ProblemError::Invalid`] (field `initial.position[0]`) for `l < 0`, which
/// excludes the start.
pub fn breakwell(l: f64) -> Result<Problem<DoubleIntegrator>, ProblemError> {
    Problem::builder(DoubleIntegrator { dim: 1 })
        .final_time(FinalTime::Fixed(1.0))
        .cost(Cost::control_effort(vec![1.0]))
        .initial_position(vec![0.0])
        .initial_velocity(vec![1.0])
        .final_position(vec![0.0])
        .final_velocity(vec![-1.0])
        .state_bound(
            0,
            Bound {
                lower: f64::NEG_INFINITY,
                upper: l,
            },
        )
        .build()
}

/// The analytic optimal cost `J*(l)` for `l > 0` (NaN otherwise).
pub fn breakwell_optimum(l: f64) -> f64 {
    if l.is_nan() || l <= 0.0 {
        f64::NAN
    } else if l >= 0.25 {
        2.0
    } else if l >= 1.0 / 6.0 {
        2.0 + 6.0 * (1.0 - 4.0 * l).powi(2)
    } else {
        4.0 / (9.0 * l)
    }
}

/// The analytic optimal `(x(t), ẋ(t), u(t))` for `l > 0` and `t ∈ [0, 1]`
/// (`None` otherwise).
pub fn breakwell_state(l: f64, t: f64) -> Option<(f64, f64, f64)> {
    if l.is_nan() || l <= 0.0 || !(0.0..=1.0).contains(&t) {
        return None;
    }
    // The optimum is symmetric: x(1 − t) = x(t), ẋ(1 − t) = −ẋ(t).
    let (s, sign) = if t <= 0.5 { (t, 1.0) } else { (1.0 - t, -1.0) };
    let (x, v, u) = if l >= 0.25 {
        (s * (1.0 - s), 1.0 - 2.0 * s, -2.0)
    } else if l >= 1.0 / 6.0 {
        // Cubic x = s + a s² + b s³ on [0, ½] touching the bound at s = ½:
        // ẋ(½) = 1 + a + ¾ b = 0 and x(½) = ½ + a/4 + b/8 = l.
        let b = 4.0 - 16.0 * l;
        let a = -1.0 - 0.75 * b;
        (
            s + a * s * s + b * s * s * s,
            1.0 + 2.0 * a * s + 3.0 * b * s * s,
            2.0 * a + 6.0 * b * s,
        )
    } else if s <= 3.0 * l {
        let q = 1.0 - s / (3.0 * l);
        (l * (1.0 - q * q * q), q * q, -2.0 * q / (3.0 * l))
    } else {
        (l, 0.0, 0.0)
    };
    Some((x, sign * v, u))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `½∫u²` of the analytic solution by the trapezoidal rule matches `J*`,
    /// and the boundary conditions hold, in every regime.
    #[test]
    fn analytic_solution_is_consistent() {
        for l in [0.05, 1.0 / 9.0, 0.15, 0.2, 0.24, 0.3] {
            let n = 200_000;
            let mut j = 0.0;
            for k in 0..=n {
                let t = k as f64 / n as f64;
                let u = breakwell_state(l, t).unwrap().2;
                let w = if k == 0 || k == n { 0.5 } else { 1.0 };
                j += w * 0.5 * u * u / n as f64;
                assert!(breakwell_state(l, t).unwrap().0 <= l + 1e-12);
            }
            assert!((j - breakwell_optimum(l)).abs() < 1e-6, "l = {l}: {j}");
            let (x0, v0, _) = breakwell_state(l, 0.0).unwrap();
            let (x1, v1, _) = breakwell_state(l, 1.0).unwrap();
            assert!(x0.abs() < 1e-15 && (v0 - 1.0).abs() < 1e-15);
            assert!(x1.abs() < 1e-15 && (v1 + 1.0).abs() < 1e-15);
        }
        assert_eq!(breakwell_optimum(1.0 / 9.0), 4.0);
        assert!((breakwell_optimum(0.2) - 2.24).abs() < 1e-12);
    }
}

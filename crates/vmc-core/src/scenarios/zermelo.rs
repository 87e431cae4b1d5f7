//! Zermelo's navigation problem with a linear current (Bryson & Ho, Sec. 2.7;
//! the current of Snell's river, Sec. 8.1, without its obstacle and moving
//! target): a boat at `V = 1 m/s` through `u_c = −y`, `v_c = 0` (in units
//! of `V` and `h = 1 m`), from `[3.5, −1.8] m` to the origin in minimum time.
//!
//! The costate of `x` is constant and that of `y` grows with it, so the
//! heading obeys the navigation law `θ̇ = cos² θ`: `tan θ = tan θ_0 + t`.
//! With `θ` as the independent variable, `dy/dθ = sin θ / cos² θ` and
//! `dx/dθ = (cos θ − y) / cos² θ` integrate in closed form to the path
//! through the origin
//!
//! ```text
//! y(θ) = sec θ − sec θ_f
//! x(θ) = G(θ) − G(θ_f),   G(θ) = ½ ln|sec θ + tan θ| − ½ sec θ tan θ + sec θ_f tan θ
//! t_f  = tan θ_f − tan θ_0
//! ```
//!
//! [`zermelo_optimum`] solves `x(θ_0) = 3.5`, `y(θ_0) = −1.8` for `θ_0`,
//! `θ_f` (`t_f ≈ 5.2649 s`: the boat heads north-west into the current that
//! carries it east, and is swept west once north of `y = 0`).

use crate::model::{Boat, CurrentField};
use crate::problem::{FinalTime, Problem, ProblemError};

/// Start position (m).
pub const ZERMELO_START: [f64; 2] = [3.5, -1.8];

/// Zermelo's problem: minimum time, free `t_f` (guess 5 s, `t_f ≥ 0`),
/// the boat at 1 m/s in the shear current `u_c = −y`.
///
/// # Errors
///
/// None for the built-in data (the builder's validation is kept for safety).
pub fn zermelo() -> Result<Problem<Boat>, ProblemError> {
    let boat = Boat {
        speed: 1.0,
        current: CurrentField::Shear {
            speed: 1.0,
            depth: 1.0,
        },
    };
    Problem::builder(boat)
        .final_time(FinalTime::free(5.0))
        .initial_position(ZERMELO_START.to_vec())
        .final_position(vec![0.0, 0.0])
        .build()
}

/// The analytic optimum of [`zermelo`]: the initial and final headings and
/// the minimum time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZermeloOptimum {
    /// Initial heading `θ_0` (rad).
    pub theta0: f64,
    /// Final heading `θ_f` (rad), on the branch of `tan` that `θ_0` starts.
    pub thetaf: f64,
    /// Minimum time `t_f = tan θ_f − tan θ_0` (s).
    pub tf: f64,
}

impl ZermeloOptimum {
    /// The heading at time `t`: `tan θ = tan θ_0 + t` on `θ_0`'s branch.
    pub fn heading(&self, t: f64) -> f64 {
        let branch = ((self.theta0 - self.theta0.tan().atan()) / std::f64::consts::PI).round();
        (self.theta0.tan() + t).atan() + branch * std::f64::consts::PI
    }

    /// The position at time `t` on the optimal path.
    pub fn position(&self, t: f64) -> [f64; 2] {
        zermelo_path(self.heading(t), self.thetaf)
    }
}

/// `(x, y)` at heading `theta` on the extremal that reaches the origin with
/// heading `thetaf`.
fn zermelo_path(theta: f64, thetaf: f64) -> [f64; 2] {
    let sec = |a: f64| 1.0 / a.cos();
    let g = |a: f64| {
        0.5 * (sec(a) + a.tan()).abs().ln() - 0.5 * sec(a) * a.tan() + sec(thetaf) * a.tan()
    };
    [g(theta) - g(thetaf), sec(theta) - sec(thetaf)]
}

/// The optimum of [`zermelo`]: Newton's method on the two end conditions
/// from `θ_0 = 1.8`, `θ_f = 4.2` rad (heading north-west, arriving
/// south-west), with difference Jacobians.
pub fn zermelo_optimum() -> ZermeloOptimum {
    let residual = |v: [f64; 2]| {
        let [x, y] = zermelo_path(v[0], v[1]);
        [x - ZERMELO_START[0], y - ZERMELO_START[1]]
    };
    let mut v = [1.8, 4.2];
    for _ in 0..50 {
        let r = residual(v);
        if r[0].abs().max(r[1].abs()) < 1e-14 {
            break;
        }
        let h = 1e-7;
        let mut j = [[0.0; 2]; 2];
        for (c, col) in [0, 1].into_iter().zip([[h, 0.0], [0.0, h]]) {
            let a = residual([v[0] + col[0], v[1] + col[1]]);
            let b = residual([v[0] - col[0], v[1] - col[1]]);
            j[0][c] = (a[0] - b[0]) / (2.0 * h);
            j[1][c] = (a[1] - b[1]) / (2.0 * h);
        }
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        v[0] -= (j[1][1] * r[0] - j[0][1] * r[1]) / det;
        v[1] -= (j[0][0] * r[1] - j[1][0] * r[0]) / det;
    }
    ZermeloOptimum {
        theta0: v[0],
        thetaf: v[1],
        tf: v[1].tan() - v[0].tan(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;

    /// The closed form starts at the start, ends at the origin at `t_f`, and
    /// its velocity is the dynamics' with the navigation law's heading.
    #[test]
    fn the_closed_form_is_an_extremal_through_both_ends() {
        let opt = zermelo_optimum();
        assert!((opt.tf - 5.264932).abs() < 1e-5, "{opt:?}");
        let [x0, y0] = opt.position(0.0);
        assert!((x0 - ZERMELO_START[0]).abs() < 1e-10 && (y0 - ZERMELO_START[1]).abs() < 1e-10);
        let [xf, yf] = opt.position(opt.tf);
        assert!(xf.abs() < 1e-10 && yf.abs() < 1e-10);
        let p = zermelo().unwrap();
        for i in 0..=20 {
            let t = opt.tf * i as f64 / 20.0;
            let h = 1e-6;
            let (a, b) = (opt.position(t + h), opt.position(t - h));
            let rd = [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)];
            let mut dx = [0.0; 2];
            p.model()
                .dynamics(&opt.position(t), &[opt.heading(t)], t, &mut dx);
            assert!(
                (rd[0] - dx[0]).abs() < 1e-6 && (rd[1] - dx[1]).abs() < 1e-6,
                "t {t}"
            );
        }
    }
}

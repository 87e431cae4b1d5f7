//! Snell's river (Sec. 8.1, Eqs. 7.33–7.34, Table 8.1): a boat at constant
//! speed `V = 1 m/s` through a sheared current `u_c = −V y / h`, `v_c = 0`
//! (`h = 1 m`), from `[−3.86, 1.86] m` to a target that moves with the final
//! time, in minimum time, keeping out of the circle `(x − 1.5)² + (y − 1.7)² = 1`.
//!
//! The heading `θ` is eliminated by the flat map; only velocities with
//! `(ẋ + V y/h)² + ẏ² = V²` are reachable (Eq. 7.34), an equality at every node.
//!
//! The target is printed as `[0 − 0.11 t_f, 0 − 0.07 t_f] m`. With that sign the
//! minimum time is about 5.01 s, far from Table 8.1; with `[+0.11 t_f, +0.07 t_f]`
//! it is about 6.33 s, Table 8.1's 6.32–6.34 s (SCENARIOS.md). The corrected
//! sign is the default ([`SnellTarget::Corrected`]); the printed one stays
//! available ([`SnellTarget::Printed`]).

use serde::{Deserialize, Serialize};

use crate::geometry::{Obstacle, Obstacles};
use crate::model::Boat;
use crate::problem::{FinalTime, Problem, ProblemError};

/// Start position (m).
pub const SNELL_START: [f64; 2] = [-3.86, 1.86];
/// The target's velocity with the corrected sign, `r(t_f) = w t_f` (m/s).
pub const SNELL_TARGET_DRIFT: [f64; 2] = [0.11, 0.07];
/// Center and radius of the obstacle (m).
pub const SNELL_OBSTACLE: ([f64; 2], f64) = ([1.5, 1.7], 1.0);
/// The reference point of BVMC, fixed there or optimized from it (m).
pub const SNELL_REFERENCE: [f64; 2] = [-0.5, -6.0];
/// Degree of BVMC's B-spline prey in Sec. 8.1.
pub const SNELL_BVMC_DEGREE: usize = 4;
/// Number of control points of BVMC's prey in Sec. 8.1.
pub const SNELL_BVMC_CONTROL_POINTS: usize = 5;

/// Waypoints of a path that loops south of the start (m), the shape of the
/// optimum (SCENARIOS.md): at the start the current (`−1.86 m/s` in `x`) is
/// faster than the boat, so the straight line toward the target runs against
/// it and no time parameterization of it is feasible; south of `y = 0` the
/// current turns and carries the boat east. A guess for any method
/// (`Guess::Polyline`).
pub const SNELL_LOOP_WAYPOINTS: [[f64; 2]; 2] = [[-5.0, 0.0], [-3.0, -1.0]];

/// The sign of the moving target.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SnellTarget {
    /// `[+0.11 t_f, +0.07 t_f]`: reproduces Table 8.1 (the default).
    #[default]
    Corrected,
    /// `[−0.11 t_f, −0.07 t_f]`, as printed in Sec. 8.1.
    Printed,
}

impl SnellTarget {
    /// The target's velocity `w` in `r(t_f) = w t_f`.
    pub fn drift(self) -> [f64; 2] {
        let [a, b] = SNELL_TARGET_DRIFT;
        match self {
            SnellTarget::Corrected => [a, b],
            SnellTarget::Printed => [-a, -b],
        }
    }
}

/// Table 8.1's baseline minimum times `(nodes, t_f)`; "n-node" read as `n` points.
pub const SNELL_BASELINE_INDICES: [(usize, f64); 4] = [
    (10, 6.344486),
    (15, 6.329424),
    (20, 6.324757),
    (25, 6.325828),
];

/// Table 8.1's BVMC minimum times `(nodes, optimized reference, fixed reference)`.
pub const SNELL_BVMC_INDICES: [(usize, f64, f64); 4] = [
    (10, 6.363182, 6.374644),
    (15, 6.371427, 6.370314),
    (20, 6.388621, 6.370426),
    (25, 6.388511, 6.373432),
];

/// Snell's river with the target's sign `target`: minimum time, free `t_f`
/// (guess 6 s, `t_f ≥ 0`), the boat of [`Boat::snell_river`].
///
/// # Errors
///
/// None for the built-in data (the builder's validation is kept for safety).
pub fn snell(target: SnellTarget) -> Result<Problem<Boat>, ProblemError> {
    let (center, radius) = SNELL_OBSTACLE;
    let obstacles = Obstacle::circle(center, radius, 0.0)
        .and_then(|o| Obstacles::new(vec![o], 0.0))
        .map_err(|e| ProblemError::Invalid {
            field: "obstacles".into(),
            reason: e.to_string(),
        })?;
    Problem::builder(Boat::snell_river())
        .final_time(FinalTime::free(6.0))
        .initial_position(SNELL_START.to_vec())
        .final_moving_target(vec![0.0, 0.0], target.drift().to_vec())
        .obstacles(obstacles)
        .build()
}

//! The minimum-time mobile robot among obstacles (Sec. 8.2, Tables 8.2–8.4).
//!
//! Unicycle `ẋ = v cos θ`, `ẏ = v sin θ`, `θ̇ = ω` (Eq. 7.35) with `|v| ≤ 0.1 m/s`
//! and `|ω| ≤ 135°/s`, from `[1, 1]` heading 45° to `[9, 9]` (final heading free)
//! in minimum time, avoiding keep-out circles:
//!
//! | obstacle | center | radius   |
//! |----------|--------|----------|
//! | C1       | (5, 5) | 2        |
//! | C2       | (4, 4) | 2        |
//! | C3       | (6, 7) | 1        |
//! | C4       | (8, 8) | √0.5     |
//! | C5       | (8, 6) | 1        |
//!
//! Case 1 has C1; Case 2 has C2, C3, C4; Case 3 has C2, C3, C4, C5. There is a
//! local minimum per side of each obstacle: the best known passes either side of
//! C1 in Case 1, south-east (right, looking from the start) of C2, C3, C4 in
//! Case 2 and north-west (left) of all four in Case 3.

use serde::{Deserialize, Serialize};

use crate::geometry::{Obstacle, Obstacles};
use crate::model::{Bound, Unicycle};
use crate::problem::{FinalTime, Problem, ProblemError};

/// Start position (m).
pub const ROBOT_START: [f64; 2] = [1.0, 1.0];
/// Goal position (m).
pub const ROBOT_GOAL: [f64; 2] = [9.0, 9.0];
/// Initial heading, 45° (rad).
pub const ROBOT_THETA0: f64 = std::f64::consts::FRAC_PI_4;
/// Speed bound (m/s).
pub const ROBOT_V_MAX: f64 = 0.1;
/// Turn-rate bound, 135°/s (rad/s).
pub const ROBOT_OMEGA_MAX: f64 = 135.0 * std::f64::consts::PI / 180.0;

/// Center and radius of obstacle `C1`..`C5` (`index` 1 to 5).
///
/// # Panics
///
/// Unless `1 <= index <= 5`.
pub fn robot_obstacle(index: usize) -> ([f64; 2], f64) {
    match index {
        1 => ([5.0, 5.0], 2.0),
        2 => ([4.0, 4.0], 2.0),
        3 => ([6.0, 7.0], 1.0),
        4 => ([8.0, 8.0], 0.5f64.sqrt()),
        5 => ([8.0, 6.0], 1.0),
        _ => panic!("robot obstacles are C1 to C5, not C{index}"),
    }
}

/// The three obstacle cases of Sec. 8.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotCase {
    /// C1 (Table 8.2).
    One,
    /// C2, C3, C4 (Table 8.3).
    Two,
    /// C2, C3, C4, C5 (Table 8.4).
    Three,
}

impl RobotCase {
    /// All cases.
    pub const ALL: [RobotCase; 3] = [RobotCase::One, RobotCase::Two, RobotCase::Three];

    /// The case with number 1, 2 or 3.
    pub fn from_number(n: usize) -> Option<Self> {
        match n {
            1 => Some(RobotCase::One),
            2 => Some(RobotCase::Two),
            3 => Some(RobotCase::Three),
            _ => None,
        }
    }

    /// The case number (1, 2 or 3).
    pub fn number(self) -> usize {
        match self {
            RobotCase::One => 1,
            RobotCase::Two => 2,
            RobotCase::Three => 3,
        }
    }

    /// The obstacle numbers (`C_i`) of the case, in the order they appear in the problem.
    pub fn obstacle_numbers(self) -> &'static [usize] {
        match self {
            RobotCase::One => &[1],
            RobotCase::Two => &[2, 3, 4],
            RobotCase::Three => &[2, 3, 4, 5],
        }
    }

    /// The fixed reference point of polynomial VMC for this case (Sec. 8.2).
    pub fn vmc_reference_point(self) -> [f64; 2] {
        match self {
            RobotCase::One => [130.0, -120.0],
            RobotCase::Two => [150.0, -160.0],
            RobotCase::Three => [100.0, -100.0],
        }
    }

    /// The dissertation's baseline minimum times `(nodes, t_f)` (Tables 8.2–8.4,
    /// "Baseline approach, Index (s)"); "n-node" read as `n` points.
    pub fn baseline_indices(self) -> [(usize, f64); 4] {
        match self {
            RobotCase::One => [
                (10, 120.8123),
                (15, 120.2759),
                (20, 120.3392),
                (25, 120.3258),
            ],
            RobotCase::Two => [
                (10, 121.9482),
                (15, 121.9222),
                (20, 122.0689),
                (25, 121.8265),
            ],
            RobotCase::Three => [
                (10, 121.9482),
                (15, 121.9222),
                (20, 122.0691),
                (25, 121.8265),
            ],
        }
    }

    /// The dissertation's polynomial-VMC minimum times `(nodes, t_f)` (Tables 8.2–8.4).
    pub fn vmc_indices(self) -> [(usize, f64); 4] {
        match self {
            RobotCase::One => [
                (10, 122.4358),
                (15, 121.9288),
                (20, 121.1358),
                (25, 121.0189),
            ],
            RobotCase::Two => [
                (10, 124.9275),
                (15, 124.6273),
                (20, 125.1759),
                (25, 125.9641),
            ],
            RobotCase::Three => [
                (10, 128.9249),
                (15, 125.4656),
                (20, 125.9822),
                (25, 125.9872),
            ],
        }
    }
}

/// The robot problem of `case`: free `t_f` (guess 120 s, `t_f ≥ 0`), heading
/// 45° at the start, final heading free, `|v| ≤ 0.1`, `|ω| ≤ 135°/s`.
///
/// # Errors
///
/// None for the built-in data (the builder's validation is kept for safety).
pub fn robot(case: RobotCase) -> Result<Problem<Unicycle>, ProblemError> {
    let obstacles = case
        .obstacle_numbers()
        .iter()
        .map(|&i| {
            let (c, r) = robot_obstacle(i);
            Obstacle::circle(c, r, 0.0)
        })
        .collect::<Result<Vec<_>, _>>()
        .and_then(|o| Obstacles::new(o, 0.0))
        .map_err(|e| ProblemError::Invalid {
            field: "obstacles".into(),
            reason: e.to_string(),
        })?;
    Problem::builder(Unicycle::default())
        .final_time(FinalTime::free(120.0))
        .initial_position(ROBOT_START.to_vec())
        .initial_heading(ROBOT_THETA0)
        .final_position(ROBOT_GOAL.to_vec())
        .control_bounds(vec![
            Bound {
                lower: -ROBOT_V_MAX,
                upper: ROBOT_V_MAX,
            },
            Bound {
                lower: -ROBOT_OMEGA_MAX,
                upper: ROBOT_OMEGA_MAX,
            },
        ])
        .obstacles(obstacles)
        .build()
}

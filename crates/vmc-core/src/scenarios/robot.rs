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
/// BVMC's reference point in Sec. 8.2, the same for every case (m).
pub const ROBOT_BVMC_REFERENCE: [f64; 2] = [130.0, -120.0];
/// BVMC's prey in Sec. 8.2: a B-spline of this degree ...
pub const ROBOT_BVMC_DEGREE: usize = 3;
/// ... with this many control points.
pub const ROBOT_BVMC_CONTROL_POINTS: usize = 4;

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

/// One node count of the dissertation's sequential-VMC tables (Tables 8.5–8.7):
/// three VMC runs with the partial derivatives and the LP between them, CPU
/// times in seconds (MATLAB). "n-node" read as `n` points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SequentialColumn {
    /// Number of nodes.
    pub nodes: usize,
    /// The "baseline" index (s) as printed in the table (Table 8.6's 25-node
    /// value, 126.3240, differs from Table 8.3's 121.8265, which its difference
    /// percentages use).
    pub baseline: f64,
    /// The baseline's CPU time.
    pub baseline_time: f64,
    /// The index (s) of the 1st, 2nd and 3rd VMC run.
    pub index: [f64; 3],
    /// Their difference % to the baseline, as printed. Recomputed from the
    /// indices, every column of a table refers to one baseline index,
    /// [`RobotCase::sequential_reference`], not to its own node count's.
    pub difference: [f64; 3],
    /// Their CPU times.
    pub vmc_time: [f64; 3],
    /// CPU time of the partial derivatives after the 1st and the 2nd run.
    pub derivative_time: [f64; 2],
    /// CPU time of the linear program after the 1st and the 2nd run.
    pub lp_time: [f64; 2],
    /// "Total Time (s)" of the three runs.
    pub total_time: f64,
}

impl RobotCase {
    /// The baseline index the difference percentages of Tables 8.2–8.7 refer
    /// to (recomputed from the printed numbers): the 25-node baseline for
    /// Cases 1 and 3 (as Sec. 8.2 says for Case 1), the 20-node one for Case 2.
    pub fn sequential_reference(self) -> f64 {
        match self {
            RobotCase::One => 120.3258,
            RobotCase::Two => 122.0689,
            RobotCase::Three => 121.8265,
        }
    }

    /// The dissertation's sequential-VMC results of this case (Tables 8.5, 8.6
    /// and 8.7 for Cases 1, 2 and 3), one column per node count.
    pub fn sequential_table(self) -> [SequentialColumn; 4] {
        #[allow(clippy::too_many_arguments)]
        fn col(
            nodes: usize,
            baseline: (f64, f64),
            index: [f64; 3],
            difference: [f64; 3],
            vmc_time: [f64; 3],
            derivative_time: [f64; 2],
            lp_time: [f64; 2],
            total_time: f64,
        ) -> SequentialColumn {
            SequentialColumn {
                nodes,
                baseline: baseline.0,
                baseline_time: baseline.1,
                index,
                difference,
                vmc_time,
                derivative_time,
                lp_time,
                total_time,
            }
        }
        match self {
            RobotCase::One => [
                col(
                    10,
                    (120.8123, 3.6499),
                    [122.4358, 122.3267, 122.2621],
                    [1.7536, 1.6629, 1.6092],
                    [1.0727, 0.1112, 0.0472],
                    [0.1128, 0.0625],
                    [0.3014, 0.0253],
                    1.7331,
                ),
                col(
                    15,
                    (120.2759, 14.2157),
                    [121.9288, 121.664, 121.4213],
                    [1.3322, 1.1122, 0.9104],
                    [1.1632, 0.0926, 0.0782],
                    [0.1405, 0.0752],
                    [0.3535, 0.0709],
                    1.9741,
                ),
                col(
                    20,
                    (120.3392, 31.7255),
                    [121.1358, 121.1245, 121.1026],
                    [0.6732, 0.6638, 0.6455],
                    [1.3078, 0.1358, 0.1196],
                    [0.1797, 0.1150],
                    [0.3789, 0.0746],
                    2.3114,
                ),
                col(
                    25,
                    (120.3258, 24.0594),
                    [121.0189, 120.9588, 120.9458],
                    [0.5760, 0.5261, 0.5153],
                    [1.5735, 0.1775, 0.1848],
                    [0.2326, 0.1648],
                    [0.4048, 0.1511],
                    2.8892,
                ),
            ],
            RobotCase::Two => [
                col(
                    10,
                    (121.9482, 7.0953),
                    [124.9275, 124.8041, 124.6834],
                    [2.341806, 2.240733, 2.1418],
                    [1.121679, 0.081145, 0.0524],
                    [0.1214, 0.0520],
                    [0.304219, 0.023058],
                    1.7559,
                ),
                col(
                    15,
                    (121.9222, 8.9596),
                    [124.6273, 124.5641, 124.525],
                    [2.095851, 2.044089, 2.0121],
                    [1.232665, 0.118672, 0.0773],
                    [0.1576, 0.0929],
                    [0.375177, 0.082097],
                    2.1365,
                ),
                col(
                    20,
                    (122.0689, 19.2836),
                    [125.1759, 125.103, 125.0275],
                    [2.545254, 2.485552, 2.4237],
                    [1.273912, 0.157525, 0.1350],
                    [0.2133, 0.1472],
                    [0.555894, 0.188599],
                    2.6714,
                ),
                col(
                    25,
                    (126.3240, 57.0197),
                    [125.9641, 125.8638, 125.7633],
                    [3.191031, 3.108811, 3.0265],
                    [2.278369, 0.380844, 0.1443],
                    [0.2821, 0.2143],
                    [0.568205, 0.155109],
                    4.0232,
                ),
            ],
            RobotCase::Three => [
                col(
                    10,
                    (121.9482, 3.6936),
                    [128.9249, 128.5055, 128.102],
                    [5.8267, 5.4824, 5.1512],
                    [1.1766, 0.0786, 0.0650],
                    [0.1233, 0.0574],
                    [0.3099, 0.0324],
                    1.8432,
                ),
                col(
                    15,
                    (121.9222, 9.1304),
                    [125.4656, 125.3132, 125.1939],
                    [2.9871, 2.8621, 2.7641],
                    [1.2771, 0.0849, 0.0722],
                    [0.1693, 0.1043],
                    [0.3234, 0.0642],
                    2.0954,
                ),
                col(
                    20,
                    (122.0691, 21.7263),
                    [125.9822, 125.8301, 125.8022],
                    [3.4112, 3.2863, 3.2634],
                    [1.5672, 0.1757, 0.1118],
                    [0.2342, 0.1650],
                    [0.4478, 0.3446],
                    3.0463,
                ),
                col(
                    25,
                    (121.8265, 59.8025),
                    [125.9872, 125.9609, 125.9273],
                    [3.4153, 3.3937, 3.3661],
                    [2.4650, 0.1859, 0.1731],
                    [0.3074, 0.2439],
                    [0.6382, 0.1510],
                    4.1645,
                ),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The transcribed tables agree with themselves: the first run is Tables
    /// 8.2–8.4's VMC index, every difference % is the index against
    /// [`RobotCase::sequential_reference`] (to the printed digits), the runs
    /// never get worse, and the baseline column is Tables 8.2–8.4's except for
    /// Table 8.6's 25-node entry.
    #[test]
    fn sequential_tables_are_consistent() {
        for case in RobotCase::ALL {
            let reference = case.sequential_reference();
            let table = case.sequential_table();
            for ((col, (nodes, vmc)), (_, base)) in table
                .iter()
                .zip(case.vmc_indices())
                .zip(case.baseline_indices())
            {
                assert_eq!(col.nodes, nodes);
                assert_eq!(col.index[0], vmc, "case {} {nodes}", case.number());
                if !(case == RobotCase::Two && nodes == 25) {
                    assert_eq!(col.baseline, base, "case {} {nodes}", case.number());
                }
                for (i, d) in col.index.iter().zip(col.difference) {
                    let recomputed = 100.0 * (i - reference) / reference;
                    assert!(
                        (recomputed - d).abs() < 1e-3,
                        "case {} {nodes}: {recomputed} vs {d}",
                        case.number()
                    );
                }
                assert!(col.index.windows(2).all(|w| w[1] <= w[0]));
                let parts: f64 = col.vmc_time.iter().sum::<f64>()
                    + col.derivative_time.iter().sum::<f64>()
                    + col.lp_time.iter().sum::<f64>();
                assert!(
                    (parts - col.total_time).abs() < 1e-3,
                    "case {} {nodes}",
                    case.number()
                );
            }
        }
    }
}

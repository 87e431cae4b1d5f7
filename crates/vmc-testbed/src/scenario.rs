//! Scenarios: the arena, camera, robots, obstacles (with the times they appear)
//! and every stage's settings, read from TOML.
//!
//! The three cases ship with the binary ([`Scenario::case`]): Case 1 is the
//! dissertation's (Sec. 8.4, SCENARIOS.md), Cases 2 and 3 are layouts of the
//! same kind documented in their files (`scenarios/case2.toml`,
//! `scenarios/case3.toml`). Every field but the robots and obstacles has a
//! default, stated on the settings structs; unknown keys are rejected so a typo
//! does not silently fall back to a default.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::camera::CameraSettings;
use crate::controller::ControllerSettings;
use crate::link::LinkSettings;
use crate::planner::PlannerSettings;
use crate::robot::Hardware;
use crate::testbed::LoopSettings;
use crate::vision::VisionSettings;

/// The embedded scenario files, Cases 1 to 3.
pub const CASES: [&str; 3] = [
    include_str!("../scenarios/case1.toml"),
    include_str!("../scenarios/case2.toml"),
    include_str!("../scenarios/case3.toml"),
];

/// The crossing layout of the fault tests (`scenarios/crossing.toml`): the
/// robots' straight paths cross, and a column of obstacles whose upper gap a
/// fourth one closes at 5 s.
pub const CROSSING: &str = include_str!("../scenarios/crossing.toml");

/// Errors from reading or validating a scenario; each names the field.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The TOML does not parse or does not fit the schema.
    #[error("scenario TOML: {0}")]
    Parse(#[from] toml::de::Error),
    /// A value is out of range.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field, e.g. `robots[1].goal`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// No embedded case with this number.
    #[error("case {0} does not exist (cases 1, 2 and 3 ship with the binary)")]
    UnknownCase(usize),
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// The floor seen by the camera: `[0, width] × [0, height]` cm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arena {
    /// Width along `x` (cm).
    pub width: f64,
    /// Height along `y` (cm).
    pub height: f64,
}

impl Default for Arena {
    /// 280 × 210 cm (4:3, the camera's aspect).
    fn default() -> Self {
        Self {
            width: 280.0,
            height: 210.0,
        }
    }
}

/// One robot: where it starts and where it must go, and its marker colour.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Name in the tables, e.g. `Robot 1`.
    pub name: String,
    /// Start position (cm).
    pub start: [f64; 2],
    /// Start heading (rad).
    #[serde(default)]
    pub heading: f64,
    /// Goal position (cm); the final heading is free.
    pub goal: [f64; 2],
    /// Colour of the robot's body marker (RGB); the heading dot uses
    /// [`CameraSettings::heading_color`].
    pub color: [u8; 3],
}

/// One obstacle: a disc on the floor, visible from `appears_at` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Center (cm).
    pub center: [f64; 2],
    /// Radius of the physical disc the camera sees (cm). Default 6. The
    /// planner keeps the robot's center [`PlannerSettings::buffer`] from the
    /// obstacle's center (the dissertation's `a_buf`), which must exceed this
    /// radius plus the robot's [`Hardware::radius`].
    #[serde(default = "default_obstacle_radius")]
    pub radius: f64,
    /// When it appears (s of simulated time). Default 0 (known from the start).
    #[serde(default)]
    pub appears_at: f64,
}

fn default_obstacle_radius() -> f64 {
    6.0
}

/// A complete scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, e.g. `Case 1`.
    pub name: String,
    /// What the layout shows.
    #[serde(default)]
    pub description: String,
    /// The floor.
    #[serde(default)]
    pub arena: Arena,
    /// The robots, in priority order (the first plans first).
    pub robots: Vec<RobotSpec>,
    /// The obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// The overhead camera.
    #[serde(default)]
    pub camera: CameraSettings,
    /// Segmentation, calibration and tracking.
    #[serde(default)]
    pub vision: VisionSettings,
    /// The trajectory planner.
    #[serde(default)]
    pub planner: PlannerSettings,
    /// The tracking controller.
    #[serde(default)]
    pub controller: ControllerSettings,
    /// The robots' hardware (shared by all robots).
    #[serde(default)]
    pub hardware: Hardware,
    /// The in-process link's packet loss and the acknowledgement timeout.
    #[serde(default)]
    pub link: LinkSettings,
    /// The loop: triggers, limits and seeds.
    #[serde(rename = "loop", default)]
    pub run: LoopSettings,
}

impl Scenario {
    /// Parses and validates a scenario.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Parse`] for TOML that does not fit the schema (unknown
    /// keys included), [`ScenarioError::Invalid`] naming the first invalid field.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text)?;
        s.validate()?;
        Ok(s)
    }

    /// Embedded case `n` (1, 2 or 3).
    ///
    /// # Errors
    ///
    /// [`ScenarioError::UnknownCase`] for another `n`.
    pub fn case(n: usize) -> Result<Self, ScenarioError> {
        let text = n
            .checked_sub(1)
            .and_then(|i| CASES.get(i))
            .ok_or(ScenarioError::UnknownCase(n))?;
        Self::from_toml(text)
    }

    /// The obstacles visible at time `t`, with their indices.
    pub fn visible_obstacles(&self, t: f64) -> impl Iterator<Item = (usize, &ObstacleSpec)> {
        self.obstacles
            .iter()
            .enumerate()
            .filter(move |(_, o)| o.appears_at <= t)
    }

    /// Checks every field (also run by [`Scenario::from_toml`]).
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let a = self.arena;
        positive("arena.width", a.width)?;
        positive("arena.height", a.height)?;
        if self.robots.is_empty() {
            return Err(invalid("robots", "at least one robot is needed"));
        }
        let inside = |field: String, p: [f64; 2]| -> Result<(), ScenarioError> {
            for (c, v) in p.into_iter().enumerate() {
                finite(&format!("{field}[{c}]"), v)?;
            }
            if p[0] < 0.0 || p[0] > a.width || p[1] < 0.0 || p[1] > a.height {
                return Err(invalid(field, "lies outside the arena"));
            }
            Ok(())
        };
        let marker_colors = [
            self.camera.floor_color,
            self.camera.heading_color,
            self.camera.obstacle_color,
            self.camera.fiducial_color,
        ];
        for (i, r) in self.robots.iter().enumerate() {
            inside(format!("robots[{i}].start"), r.start)?;
            inside(format!("robots[{i}].goal"), r.goal)?;
            finite(&format!("robots[{i}].heading"), r.heading)?;
            let tol = self.vision.color_tolerance;
            let near = |c: [u8; 3]| color_distance(c, r.color) < 2.0 * tol;
            if marker_colors.iter().any(|&c| near(c))
                || self.robots[..i].iter().any(|o| near(o.color))
            {
                return Err(invalid(
                    format!("robots[{i}].color"),
                    "too close to another marker colour for the segmentation",
                ));
            }
            for (j, o) in self.robots[..i].iter().enumerate() {
                let d = crate::geom::distance(r.start, o.start);
                if d < self.planner.separation {
                    return Err(invalid(
                        format!("robots[{i}].start"),
                        format!("closer than planner.separation to robots[{j}].start"),
                    ));
                }
            }
        }
        for (j, o) in self.obstacles.iter().enumerate() {
            inside(format!("obstacles[{j}].center"), o.center)?;
            positive(&format!("obstacles[{j}].radius"), o.radius)?;
            finite(&format!("obstacles[{j}].appears_at"), o.appears_at)?;
            if o.appears_at < 0.0 {
                return Err(invalid(
                    format!("obstacles[{j}].appears_at"),
                    "must not be negative",
                ));
            }
            if o.radius + self.hardware.radius > self.planner.buffer {
                return Err(invalid(
                    format!("obstacles[{j}].radius"),
                    "plus hardware.radius exceeds planner.buffer: a robot on the buffer would touch it",
                ));
            }
        }
        self.camera.validate()?;
        self.vision.validate()?;
        self.planner.validate()?;
        self.controller.validate()?;
        self.hardware.validate()?;
        self.link.validate()?;
        self.run.validate()?;
        Ok(())
    }
}

/// Euclidean distance of two RGB colours.
pub fn color_distance(a: [u8; 3], b: [u8; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// `Err` naming `field` unless `v` is finite.
///
/// # Errors
///
/// [`ScenarioError::Invalid`].
pub fn finite(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite (got {v})")))
    }
}

/// `Err` naming `field` unless `v` is finite and positive.
///
/// # Errors
///
/// [`ScenarioError::Invalid`].
pub fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be positive (got {v})")))
    }
}

/// `Err` naming `field` unless `v` is finite and not negative.
///
/// # Errors
///
/// [`ScenarioError::Invalid`].
pub fn non_negative(field: &str, v: f64) -> Result<(), ScenarioError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must not be negative (got {v})")))
    }
}

/// `Err` naming `field` unless `0 <= v < 1`.
///
/// # Errors
///
/// [`ScenarioError::Invalid`].
pub fn fraction(field: &str, v: f64) -> Result<(), ScenarioError> {
    non_negative(field, v)?;
    if v < 1.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be below 1 (got {v})")))
    }
}

/// `Err` naming `field` with `reason`.
///
/// # Errors
///
/// Always [`ScenarioError::Invalid`].
pub fn reject<T>(field: &str, reason: impl Into<String>) -> Result<T, ScenarioError> {
    Err(invalid(field, reason))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_cases_parse() {
        for n in 1..=3 {
            let s = Scenario::case(n).unwrap();
            assert_eq!(s.robots.len(), 2, "case {n}");
            assert!(s.obstacles.iter().any(|o| o.appears_at > 0.0), "case {n}");
        }
        assert!(matches!(
            Scenario::case(4),
            Err(ScenarioError::UnknownCase(4))
        ));
    }

    /// Case 1 is SCENARIOS.md's testbed case exactly.
    #[test]
    fn case_1_has_the_dissertations_numbers() {
        let s = Scenario::case(1).unwrap();
        assert_eq!(s.robots[0].start, [33.6, 140.8]);
        assert_eq!(s.robots[0].goal, [248.0, 184.0]);
        assert_eq!(s.robots[1].start, [35.2, 70.2]);
        assert_eq!(s.robots[1].goal, [248.0, 8.0]);
        let known: Vec<[f64; 2]> = s
            .obstacles
            .iter()
            .filter(|o| o.appears_at == 0.0)
            .map(|o| o.center)
            .collect();
        assert_eq!(known, [[86.8, 171.2], [113.6, 146.0], [146.0, 125.6]]);
        let later: Vec<[f64; 2]> = s
            .obstacles
            .iter()
            .filter(|o| o.appears_at > 0.0)
            .map(|o| o.center)
            .collect();
        assert_eq!(later, [[178.8, 20.2], [186.8, 113.6]]);
        assert_eq!(s.planner.v_max, 22.4);
        assert_eq!(s.planner.omega_max, 1.5);
        assert_eq!(s.planner.buffer, 17.6);
        assert_eq!(s.planner.separation, 17.6);
    }

    #[test]
    fn errors_name_the_field() {
        let base = CASES[0];
        let cases = [
            (
                base.replace("goal = [248.0, 184.0]", "goal = [348.0, 184.0]"),
                "robots[0].goal",
            ),
            (
                base.replace("start = [35.2, 70.2]", "start = [35.2, 140.8]"),
                "robots[1].start",
            ),
            (
                base.replace(
                    "center = [86.8, 171.2]",
                    "center = [86.8, 171.2]\nradius = 12.0",
                ),
                "obstacles[0].radius",
            ),
            (
                base.replace("color = [200, 30, 30]", "color = [30, 40, 170]"),
                "robots[0].color",
            ),
            (
                base.replace("[planner]", "[planner]\nnodes = 2"),
                "planner.nodes",
            ),
            (
                base.replace("v_max = 22.4", "v_max = -1.0"),
                "planner.v_max",
            ),
            (
                base.replace("[camera]", "[camera]\nframe_rate = 0.0"),
                "camera.frame_rate",
            ),
            (
                base.replace("[camera]", "[camera]\ndrop_rate = 1.0"),
                "camera.drop_rate",
            ),
            (
                base.replace("[planner]", "[planner]\nslow_speed = 1.5"),
                "planner.slow_speed",
            ),
            (
                base.replace("[planner]", "[planner]\nwaits = [2.0, -1.0]"),
                "planner.waits[1]",
            ),
            (
                base.replace("[planner]", "[planner]\nbudget = 0"),
                "planner.budget",
            ),
            (
                format!("{base}\n[loop]\nretry_period = 0.0\n"),
                "loop.retry_period",
            ),
            (
                format!("{base}\n[loop]\ntrigger_hold = -0.1\n"),
                "loop.trigger_hold",
            ),
        ];
        for (text, want) in cases {
            match Scenario::from_toml(&text) {
                Err(ScenarioError::Invalid { field, .. }) => assert_eq!(field, want),
                other => panic!("{want}: {other:?}"),
            }
        }
        // unknown keys are errors, not defaults
        let e =
            Scenario::from_toml(&base.replace("[planner]", "[planner]\nnodez = 12")).unwrap_err();
        assert!(e.to_string().contains("nodez"), "{e}");
    }
}

//! What a run reports: per robot and section the planning time, tries, planned
//! minimum time, time taken, arrival, closest approaches and replans (the
//! columns of Tables 8.13–8.15 and more), per robot its replans by what
//! started them, its time stopped and why any planning attempt was rejected,
//! the safety and vision summaries, as a table, as JSON, and as a figure of
//! the planned and driven paths ([`crate::figure`], like Fig. 8.23).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::geom::Pose;
use crate::link::LinkStats;
use crate::planner::Try;
use crate::vision::Calibration;

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    /// Every robot reached its goal.
    Completed,
    /// These robots have no plan (and stand still); the others arrived.
    Stuck {
        /// The robots without a plan.
        robots: Vec<usize>,
    },
    /// `loop.max_time` passed.
    TimedOut,
    /// More than `loop.max_replans` replans.
    TooManyReplans {
        /// How many.
        replans: usize,
    },
    /// A robot stayed unreachable or unseen for `loop.link_give_up`.
    LinkLost {
        /// The robot.
        robot: usize,
    },
    /// The transport failed.
    LinkFailed {
        /// Why.
        reason: String,
    },
    /// The camera could not be calibrated or read.
    VisionFailed {
        /// Why.
        reason: String,
    },
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Completed => write!(f, "completed: every robot at its goal"),
            Outcome::Stuck { robots } => {
                let names: Vec<String> =
                    robots.iter().map(|r| format!("robot {}", r + 1)).collect();
                write!(f, "stuck: no plan for {} (stopped)", names.join(", "))
            }
            Outcome::TimedOut => write!(f, "timed out"),
            Outcome::TooManyReplans { replans } => write!(f, "gave up after {replans} replans"),
            Outcome::LinkLost { robot } => write!(f, "robot {} unreachable: stopped", robot + 1),
            Outcome::LinkFailed { reason } => write!(f, "link failed: {reason}"),
            Outcome::VisionFailed { reason } => write!(f, "vision failed: {reason}"),
        }
    }
}

/// One robot's section: a plan and its execution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectionRecord {
    /// Robot index.
    pub robot: usize,
    /// Robot name.
    pub name: String,
    /// Section number of this robot (1-based).
    pub section: usize,
    /// Loop time its plan started at (s), after any turn on the spot.
    pub start: f64,
    /// Time spent turning on the spot toward the plan's start heading before
    /// the plan started (s; 0 when the plan starts along the robot's heading).
    pub turn_time: f64,
    /// Why it was planned.
    pub started_by: String,
    /// The kind of trigger ([`crate::testbed::Trigger::kind`]).
    pub cause: String,
    /// Where the robot stood when it planned (ground truth, cm).
    pub start_position: Option<[f64; 2]>,
    /// Planning CPU time of the planning thread (s).
    pub cpu_time: f64,
    /// Planning wall time (s).
    pub wall_time: f64,
    /// Tries: initial guesses solved from (as in Tables 8.13–8.15).
    pub tries: usize,
    /// Solves, refinements of a try included.
    pub solves: usize,
    /// The method of the accepted plan.
    pub method: Option<String>,
    /// The guess of the accepted plan.
    pub guess: Option<String>,
    /// The planner's rung that gave the plan ([`crate::planner::Rung`]).
    pub rung: Option<String>,
    /// Section time at which the plan starts (s; the robot waits until then).
    pub delay: f64,
    /// Planned minimum time (the performance index, s).
    pub planned_time: Option<f64>,
    /// Time from the section's start to arrival or interruption (s).
    pub time_taken: Option<f64>,
    /// Whether the robot arrived in this section.
    pub arrived: bool,
    /// Closest approach of the robot's center to each obstacle's center
    /// during the section (ground truth, cm; `None` while not visible).
    pub closest_obstacles: Vec<Option<f64>>,
    /// Closest approach to each other robot (ground truth, cm).
    pub closest_robots: Vec<Option<f64>>,
    /// What ended the section.
    pub ended_by: Option<String>,
    /// Why there was no plan.
    pub failure: Option<String>,
    /// Adjustments the planner made.
    pub notes: Vec<String>,
    /// Every try.
    pub attempts: Vec<Try>,
    /// The planned path (arena cm).
    pub path: Vec<[f64; 2]>,
}

/// Per robot, at the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSummary {
    /// Name.
    pub name: String,
    /// Whether it reached its goal.
    pub arrived: bool,
    /// Its true final pose.
    pub final_pose: Pose,
    /// Its distance from the goal (cm).
    pub goal_error: f64,
    /// Sections after the first.
    pub replans: usize,
    /// Those sections by what started them ([`crate::testbed::Trigger::kind`]).
    pub replans_by: std::collections::BTreeMap<String, usize>,
    /// Time stopped short of its goal (s): settling before planning,
    /// pauses, waiting for a plan's start or without a plan.
    pub stopped_time: f64,
    /// Every rejected planning attempt: section, rung, method, guess and
    /// refinement, and why (which constraint, where).
    pub rejections: Vec<String>,
    /// Whether it ended without a plan.
    pub stuck: bool,
}

/// Safety on the ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafetySummary {
    /// The obstacles' buffer (cm).
    pub buffer: f64,
    /// The robots' least distance `d_r` (cm).
    pub separation: f64,
    /// Least distance of a robot's center to a visible obstacle's center (cm).
    pub min_obstacle_distance: f64,
    /// `(robot, obstacle, time)` of it.
    pub min_obstacle: Option<(usize, usize, f64)>,
    /// Frames in which a robot was inside an obstacle's buffer.
    pub buffer_violations: usize,
    /// Least distance between two robots (cm).
    pub min_robot_distance: f64,
    /// `(robot, robot, time)` of it.
    pub min_robot: Option<(usize, usize, f64)>,
    /// Frames in which two robots were closer than `d_r`.
    pub separation_violations: usize,
}

impl SafetySummary {
    /// Nothing measured yet, against an obstacle `buffer` and the robots'
    /// least distance `separation` (cm).
    pub fn new(buffer: f64, separation: f64) -> Self {
        Self {
            buffer,
            separation,
            min_obstacle_distance: f64::INFINITY,
            min_obstacle: None,
            buffer_violations: 0,
            min_robot_distance: f64::INFINITY,
            min_robot: None,
            separation_violations: 0,
        }
    }
}

/// Vision against the ground truth.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VisionSummary {
    /// Robot detections compared.
    pub detections: usize,
    /// Robots not found in a delivered frame.
    pub missed: usize,
    /// Largest position error (cm).
    pub max_position_error: f64,
    /// Mean position error (cm).
    pub mean_position_error: f64,
    /// Largest heading error (rad).
    pub max_heading_error: f64,
}

impl VisionSummary {
    /// Takes one robot's detection (or miss) against its true pose.
    pub fn add(&mut self, seen: Option<&Pose>, truth: &Pose) {
        let Some(p) = seen else {
            self.missed += 1;
            return;
        };
        let e = p.distance(truth);
        let n = self.detections as f64;
        self.mean_position_error = (self.mean_position_error * n + e) / (n + 1.0);
        self.detections += 1;
        self.max_position_error = self.max_position_error.max(e);
        self.max_heading_error = self
            .max_heading_error
            .max(crate::geom::wrap_angle(p.theta - truth.theta).abs());
    }
}

/// Everything a run reports.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// The planner's method.
    pub method: String,
    /// How it ended.
    pub outcome: Outcome,
    /// Simulated time at the end (s).
    pub sim_time: f64,
    /// Wall time of the run (s).
    pub wall_time: f64,
    /// Per robot.
    pub robots: Vec<RobotSummary>,
    /// Every section of every robot.
    pub sections: Vec<SectionRecord>,
    /// Safety on the ground truth.
    pub safety: SafetySummary,
    /// Vision errors.
    pub vision: VisionSummary,
    /// Link counts.
    pub link: LinkStats,
    /// Events logged, by kind.
    pub events: Vec<(String, usize)>,
    /// The obstacles' buffer (cm).
    pub buffer: f64,
    /// `d_r` (cm).
    pub separation: f64,
    /// Planned paths: (robot, points).
    #[serde(skip)]
    pub planned: Vec<(usize, Vec<[f64; 2]>)>,
    /// Driven (true) paths per robot.
    #[serde(skip)]
    pub driven: Vec<Vec<[f64; 2]>>,
    /// The last camera frame.
    #[serde(skip)]
    pub last_frame: Option<RgbImage>,
    /// The camera calibration.
    pub calibration: Option<Calibration>,
    /// Obstacles (center, radius).
    pub obstacles: Vec<([f64; 2], f64)>,
    /// When each obstacle appears (s, scenario order).
    pub obstacle_times: Vec<f64>,
    /// The arena.
    pub arena: crate::scenario::Arena,
    /// Times the robots were paused (a robot unreachable or unseen).
    pub pauses: usize,
    /// Robot colours.
    pub colors: Vec<[u8; 3]>,
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

impl Report {
    /// Sections of robot `i`, in order.
    pub fn sections_of(&self, i: usize) -> impl Iterator<Item = &SectionRecord> {
        self.sections.iter().filter(move |s| s.robot == i)
    }

    /// The table (Tables 8.13–8.15 and the rest of each section).
    pub fn table(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "{} — {} — {} ({:.1} s simulated, {:.2} s wall)",
            self.scenario, self.method, self.outcome, self.sim_time, self.wall_time
        );
        let sections = self
            .robots
            .iter()
            .enumerate()
            .map(|(i, _)| self.sections_of(i).count())
            .max()
            .unwrap_or(0);
        // The dissertation's layout: CPU time, tries and index per section.
        let _ = write!(t, "\n{:<10}", "");
        for title in ["CPU time (ms)", "tries", "performance index (s)"] {
            let _ = write!(t, "| {:<w$}", title, w = 9 * sections);
        }
        let _ = write!(t, "\n{:<10}", "");
        for _ in 0..3 {
            let _ = write!(t, "|");
            for k in 1..=sections {
                let _ = write!(t, " {:<8}", format!("S{k}"));
            }
        }
        t.push('\n');
        for (i, r) in self.robots.iter().enumerate() {
            let rows: Vec<&SectionRecord> = self.sections_of(i).collect();
            let _ = write!(t, "{:<10}", r.name);
            let cell = |f: &dyn Fn(&SectionRecord) -> String| -> String {
                (0..sections)
                    .map(|k| format!(" {:<8}", rows.get(k).map_or_else(String::new, |s| f(s))))
                    .collect()
            };
            let _ = write!(t, "|{}", cell(&|s| format!("{:.1}", 1e3 * s.cpu_time)));
            let _ = write!(t, "|{}", cell(&|s| s.tries.to_string()));
            let _ = write!(t, "|{}", cell(&|s| opt(s.planned_time, 2)));
            t.push('\n');
        }
        let _ = writeln!(
            t,
            "\n| robot | section | started by | CPU (ms) | tries | method | rung | planned t_f (s) | taken (s) | arrived | closest to obstacles (cm) | closest robot (cm) | ended by |"
        );
        let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for s in &self.sections {
            let obstacles: Vec<String> = s
                .closest_obstacles
                .iter()
                .enumerate()
                .filter_map(|(j, d)| d.map(|d| format!("O{} {d:.1}", j + 1)))
                .collect();
            let robots: Vec<String> = s
                .closest_robots
                .iter()
                .enumerate()
                .filter_map(|(j, d)| d.map(|d| format!("R{} {d:.1}", j + 1)))
                .collect();
            let _ = writeln!(
                t,
                "| {} | S{} | {} | {:.1} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                s.name,
                s.section,
                s.started_by,
                1e3 * s.cpu_time,
                s.tries,
                s.method.as_deref().unwrap_or("-"),
                s.rung.as_deref().unwrap_or("-"),
                opt(s.planned_time, 2),
                opt(s.time_taken, 2),
                if s.arrived { "yes" } else { "no" },
                obstacles.join(", "),
                robots.join(", "),
                s.ended_by.as_deref().unwrap_or("-"),
            );
        }
        let _ = writeln!(t);
        for (i, r) in self.robots.iter().enumerate() {
            let by: Vec<String> = r
                .replans_by
                .iter()
                .map(|(k, n)| format!("{n} {k}"))
                .collect();
            let _ = writeln!(
                t,
                "{}: {}, {:.1} cm from the goal, {} replans{}, stopped {:.1} s{}",
                r.name,
                if r.arrived {
                    "arrived"
                } else {
                    "did not arrive"
                },
                r.goal_error,
                r.replans,
                if by.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", by.join(", "))
                },
                r.stopped_time,
                if r.stuck { ", no plan (stopped)" } else { "" }
            );
            const SHOWN: usize = 8;
            for why in r.rejections.iter().take(SHOWN) {
                let _ = writeln!(t, "  rejected: {why}");
            }
            if r.rejections.len() > SHOWN {
                let _ = writeln!(
                    t,
                    "  ... and {} more rejected attempts (report.json)",
                    r.rejections.len() - SHOWN
                );
            }
            // What the planner adjusted, and the rungs its budget ended.
            for s in self.sections_of(i) {
                for note in &s.notes {
                    let _ = writeln!(t, "  S{} note: {note}", s.section);
                }
            }
        }
        if self.pauses > 0 {
            let _ = writeln!(
                t,
                "paused {} times (a robot unreachable or unseen)",
                self.pauses
            );
        }
        let s = &self.safety;
        let _ = writeln!(
            t,
            "safety (ground truth): closest obstacle center {:.1} cm (buffer {:.1}), closest robots {:.1} cm (d_r {:.1}); {} buffer and {} separation violations",
            s.min_obstacle_distance,
            self.buffer,
            s.min_robot_distance,
            self.separation,
            s.buffer_violations,
            s.separation_violations
        );
        let v = &self.vision;
        let _ = writeln!(
            t,
            "vision: {} robot detections, {} missed; position error mean {:.2} cm, max {:.2} cm; heading error max {:.3} rad",
            v.detections,
            v.missed,
            v.mean_position_error,
            v.max_position_error,
            v.max_heading_error
        );
        let _ = writeln!(
            t,
            "link: {} commands sent, {} acknowledged",
            self.link.sent, self.link.acked
        );
        t
    }

    /// The figure ([`crate::figure`]): axes in cm, obstacles and buffers,
    /// planned and driven paths, the robots where they replanned, a legend.
    pub fn figure(&self) -> RgbImage {
        crate::figure::draw(self)
    }

    /// Writes `report.json`, `report.txt` and `paths.png` into `dir`; returns
    /// the files written.
    ///
    /// # Errors
    ///
    /// I/O errors, or an image that cannot be encoded.
    pub fn write(&self, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir)?;
        let json = dir.join("report.json");
        std::fs::write(
            &json,
            serde_json::to_string_pretty(self).map_err(std::io::Error::other)?,
        )?;
        let txt = dir.join("report.txt");
        std::fs::write(&txt, self.table())?;
        let png = dir.join("paths.png");
        self.figure().save(&png).map_err(std::io::Error::other)?;
        Ok(vec![json, txt, png])
    }
}

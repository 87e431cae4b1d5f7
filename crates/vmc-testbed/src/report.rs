//! What a run reports: per robot and section the planning time, tries, planned
//! minimum time, time taken, arrival, closest approaches and replans (the
//! columns of Tables 8.13–8.15 and more), the safety and vision summaries, as a
//! table, as JSON, and as a picture of the planned and driven paths over the
//! last camera frame (like Fig. 8.23).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_hollow_circle_mut, draw_line_segment_mut};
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
            "\n| robot | section | started by | CPU (ms) | tries | method | planned t_f (s) | taken (s) | arrived | closest to obstacles (cm) | closest robot (cm) | ended by |"
        );
        let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|---|---|");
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
                "| {} | S{} | {} | {:.1} | {} | {} | {} | {} | {} | {} | {} | {} |",
                s.name,
                s.section,
                s.started_by,
                1e3 * s.cpu_time,
                s.tries,
                s.method.as_deref().unwrap_or("-"),
                opt(s.planned_time, 2),
                opt(s.time_taken, 2),
                if s.arrived { "yes" } else { "no" },
                obstacles.join(", "),
                robots.join(", "),
                s.ended_by.as_deref().unwrap_or("-"),
            );
        }
        let _ = writeln!(t);
        for r in &self.robots {
            let _ = writeln!(
                t,
                "{}: {}, {:.1} cm from the goal, {} replans{}",
                r.name,
                if r.arrived {
                    "arrived"
                } else {
                    "did not arrive"
                },
                r.goal_error,
                r.replans,
                if r.stuck { ", no plan (stopped)" } else { "" }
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

    /// The picture: planned paths (thin) and driven paths (thick) over the last
    /// frame, with the obstacles' buffers.
    pub fn figure(&self) -> Option<RgbImage> {
        let cal = self.calibration?;
        let mut img = self.last_frame.clone()?;
        let px = |p: [f64; 2]| {
            let q = cal.to_pixel.apply(p);
            (q[0] as f32, q[1] as f32)
        };
        let scale = |p: [f64; 2]| cal.to_pixel.area_scale(p).sqrt();
        for (c, _) in &self.obstacles {
            let (u, v) = px(*c);
            let r = (self.buffer * scale(*c)).round() as i32;
            draw_hollow_circle_mut(&mut img, (u as i32, v as i32), r, Rgb([30, 40, 170]));
        }
        let light = |c: [u8; 3]| Rgb(c.map(|v| (u16::from(v) / 2 + 120).min(255) as u8));
        for (i, path) in &self.planned {
            let color = light(self.colors.get(*i).copied().unwrap_or([0, 0, 0]));
            for (k, w) in path.windows(2).enumerate() {
                if k % 2 == 0 {
                    draw_line_segment_mut(&mut img, px(w[0]), px(w[1]), color);
                }
            }
        }
        for (i, path) in self.driven.iter().enumerate() {
            let c = self.colors.get(i).copied().unwrap_or([0, 0, 0]);
            let color = Rgb(c.map(|v| (f32::from(v) * 0.6) as u8));
            for w in path.windows(2) {
                let (a, b) = (px(w[0]), px(w[1]));
                for (du, dv) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)] {
                    draw_line_segment_mut(
                        &mut img,
                        (a.0 + du, a.1 + dv),
                        (b.0 + du, b.1 + dv),
                        color,
                    );
                }
            }
        }
        Some(img)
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
        let mut files = vec![json, txt];
        if let Some(img) = self.figure() {
            let png = dir.join("paths.png");
            img.save(&png).map_err(std::io::Error::other)?;
            files.push(png);
        }
        Ok(files)
    }
}

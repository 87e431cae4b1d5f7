//! The loop: camera → vision → planner → controller → link → robots.
//!
//! One control step per camera frame. The loop first calibrates the camera
//! from the fiducials, then runs in phases:
//!
//! - **stopping**: every robot is commanded to stand still; once all have been
//!   at rest for `settle_time` (seen by the camera), can be reached (recent
//!   acknowledgements) and are tracked, the robots plan in priority order from
//!   their tracked poses;
//! - **aligning**: a robot whose plan starts in another direction than it
//!   faces (a plan made with a free start heading, see
//!   [`crate::planner::PlannerSettings::turn_in_place`]) turns on the spot;
//!   when all are aligned a new *section* starts, the same clock for all;
//! - **executing**: each robot with a plan tracks it; a robot within
//!   `arrive_tolerance` of its goal has arrived and stops.
//!
//! A section ends — all robots stop and replan — when the world model changes
//! or a plan stops being safe: a new obstacle is confirmed; a robot's path
//! error has stayed above what its plan's clearance absorbs, or it is unsafe
//! now, or it lags its plan by more than `max_lag` (see [`crate::tracking`]:
//! a small error is the controller's job, not a replan); a robot has not
//! arrived `overtime` after its plan's end.
//!
//! - **paused**: a robot that cannot be reached or is not seen stops (its
//!   firmware's timeout does it if the link is down) and the others are
//!   stopped with it, the section's clock held; when all are back and at
//!   rest, each resumes the same plan from where it stands — unless one was
//!   displaced from its path by more than `resume_tolerance`, or the robots'
//!   delays would bring them closer than `d_r`: then they replan.
//!
//! A robot's plan may start later than the section (the planner's wait rung);
//! it stands still until then. A robot for which no plan is found stays
//! stopped (a parked disc for the others) and plans again every
//! `retry_period` against the others' remaining plans, joining the running
//! section; the run ends when every robot has arrived or is stuck with nobody
//! left moving, or at a limit (`max_time`, `max_replans`, `link_give_up`).
//!
//! Safety is measured on the simulated ground truth, between frames too
//! (straight segments between consecutive true positions): the closest
//! approach of each robot to each visible obstacle's center and to every other
//! robot.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use thiserror::Error;
use vmc_core::model::Unicycle;
use vmc_core::solution::Solution;
use vmc_core::transcribe::{Trajectory, Transcription};

use crate::camera::{Camera, CameraError, Frame, Scene, SimCamera};
use crate::controller::{Controller, Kanayama, Reference, wheel_speeds};
use crate::geom::{Pose, distance, point_segment_distance};
use crate::guess::KeepOut;
use crate::link::{InProcessLink, Link, LinkError};
use crate::planner::{
    PlanCurve, PlanOutcome, PlanRequest, Planner, PlannerMethod, plan_disc, remainder, shift_disc,
};
use crate::report::{Outcome, Report, RobotSummary, SafetySummary, SectionRecord, VisionSummary};
use crate::robot::{RobotTruth, WheelSpeeds};
use crate::scenario::{Scenario, ScenarioError, non_negative, positive, reject};
use crate::tracking::{self, Monitor};
use crate::udp::{UdpLink, UdpTimeouts};
use crate::vision::{Detections, Palette, TrackStatus, Tracker, Vision, VisionError};

/// Errors that end a run before it can report (bad setup, I/O); everything
/// that happens to the robots is in the [`Report`] instead.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TestbedError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The camera failed.
    #[error("camera: {0}")]
    Camera(#[from] CameraError),
    /// The link could not be set up.
    #[error("link: {0}")]
    Link(#[from] LinkError),
    /// The event log could not be written.
    #[error("event log: {0}")]
    Io(#[from] std::io::Error),
}

/// Settings of the loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoopSettings {
    /// The least path error a plan absorbs (cm): a robot farther than this
    /// from its planned path, and farther than the plan's clearance there
    /// allows, for `trigger_hold`, ends the section. Default 2.5 (half the
    /// planner's margin: the other half is what a plan may dip between nodes).
    pub deviation_tolerance: f64,
    /// How long a path error above its allowance must last to end the
    /// section (s); twice the allowance ends it at once. Default 0.4.
    pub trigger_hold: f64,
    /// A robot off its path whose measured clearance from a buffer (where it
    /// stands, or where it would stop if told to now), or from `d_r` to
    /// another robot, falls below this is unsafe: the section ends at once
    /// (cm). It is also subtracted from a plan's clearance in the allowance.
    /// Default 1.
    pub safety_reserve: f64,
    /// A robot further behind its plan than this ends the section (s); less
    /// is made up by the tracking law. Default 2.
    pub max_lag: f64,
    /// After a pause, a robot farther than this from its path was displaced
    /// and the robots replan (cm). Default 5.
    pub resume_tolerance: f64,
    /// A robot without a plan plans again this often while the others drive
    /// (s). Default 1.
    pub retry_period: f64,
    /// Least time at rest before planning (s). Default 0.5.
    pub settle_time: f64,
    /// "At rest": moved less than this (cm) over the last `rest_window`. Default 1.
    pub rest_tolerance: f64,
    /// Window of the rest test (s). Default 0.4.
    pub rest_window: f64,
    /// A robot this close to its goal has arrived (cm). Default 3.
    pub arrive_tolerance: f64,
    /// Time after a plan's end to arrive before replanning (s). Default 4.
    pub overtime: f64,
    /// Longest run (s of simulated time). Default 120.
    pub max_time: f64,
    /// Most replans (sections after the first) before giving up. Default 12.
    pub max_replans: usize,
    /// A robot unreachable (or untracked) this long ends the run (s). Default 6.
    pub link_give_up: f64,
    /// Seed of the robots' motor noise. Default 1.
    pub seed: u64,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            deviation_tolerance: 2.5,
            trigger_hold: 0.4,
            safety_reserve: 1.0,
            max_lag: 2.0,
            resume_tolerance: 5.0,
            retry_period: 1.0,
            settle_time: 0.5,
            rest_tolerance: 1.0,
            rest_window: 0.4,
            arrive_tolerance: 3.0,
            overtime: 4.0,
            max_time: 120.0,
            max_replans: 12,
            link_give_up: 6.0,
            seed: 1,
        }
    }
}

impl LoopSettings {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming `loop.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("loop.deviation_tolerance", self.deviation_tolerance)?;
        non_negative("loop.trigger_hold", self.trigger_hold)?;
        non_negative("loop.safety_reserve", self.safety_reserve)?;
        positive("loop.max_lag", self.max_lag)?;
        positive("loop.resume_tolerance", self.resume_tolerance)?;
        positive("loop.retry_period", self.retry_period)?;
        non_negative("loop.settle_time", self.settle_time)?;
        positive("loop.rest_tolerance", self.rest_tolerance)?;
        positive("loop.rest_window", self.rest_window)?;
        positive("loop.arrive_tolerance", self.arrive_tolerance)?;
        positive("loop.overtime", self.overtime)?;
        positive("loop.max_time", self.max_time)?;
        positive("loop.link_give_up", self.link_give_up)?;
        if self.max_time > 3600.0 {
            return reject("loop.max_time", "must be at most 3600 s");
        }
        Ok(())
    }
}

/// Why a section ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Trigger {
    /// The first plan.
    Start,
    /// An obstacle was confirmed.
    NewObstacle {
        /// Its center (cm).
        center: [f64; 2],
    },
    /// A robot left its path.
    OffPath {
        /// The robot.
        robot: usize,
        /// Its distance from the reference (cm).
        deviation: f64,
    },
    /// A robot did not arrive in time.
    NotArrived {
        /// The robot.
        robot: usize,
    },
    /// A robot's track was lost.
    TrackLost {
        /// The robot.
        robot: usize,
    },
    /// A robot stopped acknowledging commands.
    LinkLost {
        /// The robot.
        robot: usize,
    },
    /// A robot did not turn to its plan's start heading in time.
    NotTurning {
        /// The robot.
        robot: usize,
    },
    /// A robot came closer to a buffer, or to another robot, than the
    /// safety reserve, or the robots' delays would bring them that close.
    Unsafe {
        /// The robot.
        robot: usize,
        /// Its clearance (cm; negative: inside).
        clearance: f64,
    },
    /// A robot fell too far behind its plan.
    Lagging {
        /// The robot.
        robot: usize,
        /// How far behind (s).
        lag: f64,
    },
    /// After a pause, a robot was no longer on its path.
    Displaced {
        /// The robot.
        robot: usize,
        /// Its distance from the path (cm).
        distance: f64,
    },
    /// A robot without a plan planned again and joined the section.
    Retry {
        /// The robot.
        robot: usize,
    },
}

impl Trigger {
    /// The kind of trigger, for counting: `start`, `new obstacle`, `off
    /// path`, `late`, `not seen`, `unreachable`, `not turning`, `unsafe`,
    /// `lagging`, `displaced`, `retry`.
    pub fn kind(&self) -> &'static str {
        match self {
            Trigger::Start => "start",
            Trigger::NewObstacle { .. } => "new obstacle",
            Trigger::OffPath { .. } => "off path",
            Trigger::NotArrived { .. } => "late",
            Trigger::TrackLost { .. } => "not seen",
            Trigger::LinkLost { .. } => "unreachable",
            Trigger::NotTurning { .. } => "not turning",
            Trigger::Unsafe { .. } => "unsafe",
            Trigger::Lagging { .. } => "lagging",
            Trigger::Displaced { .. } => "displaced",
            Trigger::Retry { .. } => "retry",
        }
    }
}

impl std::fmt::Display for Trigger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Trigger::Start => write!(f, "start"),
            Trigger::NewObstacle { center } => {
                write!(f, "new obstacle at ({:.1}, {:.1})", center[0], center[1])
            }
            Trigger::OffPath { robot, deviation } => {
                write!(f, "robot {} off path by {deviation:.1} cm", robot + 1)
            }
            Trigger::NotArrived { robot } => write!(f, "robot {} late", robot + 1),
            Trigger::TrackLost { robot } => write!(f, "robot {} not seen", robot + 1),
            Trigger::LinkLost { robot } => write!(f, "robot {} unreachable", robot + 1),
            Trigger::NotTurning { robot } => write!(f, "robot {} not turning", robot + 1),
            Trigger::Unsafe { robot, clearance } => {
                write!(f, "robot {} unsafe, clearance {clearance:.1} cm", robot + 1)
            }
            Trigger::Lagging { robot, lag } => {
                write!(f, "robot {} lagging by {lag:.1} s", robot + 1)
            }
            Trigger::Displaced { robot, distance } => {
                write!(f, "robot {} displaced by {distance:.1} cm", robot + 1)
            }
            Trigger::Retry { robot } => write!(f, "robot {} retries", robot + 1),
        }
    }
}

/// One line of the JSON-lines event log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The camera was calibrated.
    Calibrated {
        /// Time (s).
        t: f64,
    },
    /// Calibration failed on a frame.
    CalibrationFailed {
        /// Time (s).
        t: f64,
        /// Why.
        error: String,
    },
    /// A frame's detections.
    Detection {
        /// Time (s).
        t: f64,
        /// Frame number.
        frame: u64,
        /// Each robot's pose (`null` when not found).
        robots: Vec<Option<Pose>>,
        /// Obstacle centers seen.
        obstacles: Vec<[f64; 2]>,
    },
    /// No frame came.
    FrameDropped {
        /// Time (s).
        t: f64,
    },
    /// An obstacle joined the world model.
    NewObstacle {
        /// Time (s).
        t: f64,
        /// Its center (cm).
        center: [f64; 2],
    },
    /// A robot's track was lost or found again.
    Track {
        /// Time (s).
        t: f64,
        /// The robot.
        robot: usize,
        /// Whether it is tracked now.
        tracked: bool,
    },
    /// A robot's link went down or came back.
    Link {
        /// Time (s).
        t: f64,
        /// The robot.
        robot: usize,
        /// Whether it can be reached now.
        up: bool,
    },
    /// The robots were told to stop, to replan.
    Replan {
        /// Time (s).
        t: f64,
        /// Why.
        trigger: Trigger,
    },
    /// A robot planned.
    Plan {
        /// Time (s).
        t: f64,
        /// The robot.
        robot: usize,
        /// Its section number (1-based).
        section: usize,
        /// Tries.
        tries: usize,
        /// Planning time (s).
        cpu_time: f64,
        /// Planned minimum time (s), if a plan was found.
        tf: Option<f64>,
        /// Why not.
        failure: Option<String>,
    },
    /// A section started.
    Start {
        /// Time (s).
        t: f64,
    },
    /// The robots were stopped with the section's clock held.
    Paused {
        /// Time (s).
        t: f64,
        /// The robot that cannot be reached or seen.
        robot: usize,
        /// Why: `unreachable` or `not seen`.
        why: String,
    },
    /// The robots went on with their plans after a pause.
    Resumed {
        /// Time (s).
        t: f64,
        /// How long the pause lasted (s).
        paused: f64,
    },
    /// A wheel command.
    Command {
        /// Time (s).
        t: f64,
        /// The robot.
        robot: usize,
        /// Body speed asked for (cm/s).
        v: f64,
        /// Turn rate asked for (rad/s).
        omega: f64,
        /// Wheel speeds sent.
        wheels: WheelSpeeds,
    },
    /// A robot reached its goal.
    Arrived {
        /// Time (s).
        t: f64,
        /// The robot.
        robot: usize,
        /// Its distance from the goal (cm, ground truth).
        error: f64,
    },
    /// The run ended.
    Finished {
        /// Time (s).
        t: f64,
        /// How.
        outcome: Outcome,
    },
}

/// Where the robots are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkChoice {
    /// Simulated robots in this process.
    InProcess,
    /// A `vmc-testbed robot-sim` at this address.
    Udp(std::net::SocketAddr, UdpTimeouts),
}

/// Options of a run (not part of the scenario).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Pace the simulated time to the wall clock.
    pub realtime: bool,
    /// Write every frame as PNG into this folder.
    pub frames: Option<PathBuf>,
    /// Write the JSON-lines event log here.
    pub events: Option<PathBuf>,
    /// Log a `command` event per robot and frame (large logs). Default true.
    pub log_commands: bool,
    /// The robots' transport.
    pub link: LinkChoice,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            realtime: false,
            frames: None,
            events: None,
            log_commands: true,
            link: LinkChoice::InProcess,
        }
    }
}

/// Runs the scenario with the planner its settings name and the given transport.
///
/// # Errors
///
/// [`TestbedError`] for a setup that cannot run (the robots' fate is in the report).
pub fn run(scenario: &Scenario, options: &RunOptions) -> Result<Report, TestbedError> {
    match scenario.planner.method {
        PlannerMethod::Bvmc => {
            run_with(scenario, &Planner::bvmc(scenario.planner.clone()), options)
        }
        PlannerMethod::Vmc => run_with(scenario, &Planner::vmc(scenario.planner.clone()), options),
    }
}

/// Runs the scenario with `planner`.
///
/// # Errors
///
/// As [`run`].
pub fn run_with<P: Transcription<Unicycle>>(
    scenario: &Scenario,
    planner: &Planner<P>,
    options: &RunOptions,
) -> Result<Report, TestbedError> {
    scenario.validate()?;
    let poses: Vec<Pose> = scenario
        .robots
        .iter()
        .map(|r| Pose::new(r.start[0], r.start[1], r.heading))
        .collect();
    let colors: Vec<[u8; 3]> = scenario.robots.iter().map(|r| r.color).collect();
    let mut camera = SimCamera::new(
        &scenario.camera,
        &scenario.arena,
        colors.clone(),
        scenario.hardware.radius,
    )?;
    if let Some(dir) = &options.frames {
        camera.dump_to(dir)?;
    }
    let seed = scenario.run.seed;
    match options.link {
        LinkChoice::InProcess => {
            let mut link = InProcessLink::new(&scenario.hardware, &poses, &scenario.link, seed);
            run_loop(scenario, planner, &mut link, &mut camera, options)
        }
        LinkChoice::Udp(addr, timeouts) => {
            let mut link = UdpLink::connect(addr, &scenario.hardware, &poses, seed, timeouts)?;
            let r = run_loop(scenario, planner, &mut link, &mut camera, options);
            link.quit();
            r
        }
    }
}

struct EventLog {
    out: Option<std::io::BufWriter<std::fs::File>>,
    commands: bool,
    counts: std::collections::BTreeMap<&'static str, usize>,
}

impl EventLog {
    fn new(options: &RunOptions) -> Result<Self, TestbedError> {
        let out = match &options.events {
            Some(p) => {
                if let Some(dir) = p.parent() {
                    std::fs::create_dir_all(dir)?;
                }
                Some(std::io::BufWriter::new(std::fs::File::create(p)?))
            }
            None => None,
        };
        Ok(Self {
            out,
            commands: options.log_commands,
            counts: Default::default(),
        })
    }

    fn push(&mut self, e: Event) -> Result<(), TestbedError> {
        let kind = match &e {
            Event::Calibrated { .. } => "calibrated",
            Event::CalibrationFailed { .. } => "calibration_failed",
            Event::Detection { .. } => "detection",
            Event::FrameDropped { .. } => "frame_dropped",
            Event::NewObstacle { .. } => "new_obstacle",
            Event::Track { .. } => "track",
            Event::Link { .. } => "link",
            Event::Replan { .. } => "replan",
            Event::Plan { .. } => "plan",
            Event::Start { .. } => "start",
            Event::Paused { .. } => "paused",
            Event::Resumed { .. } => "resumed",
            Event::Command { .. } => "command",
            Event::Arrived { .. } => "arrived",
            Event::Finished { .. } => "finished",
        };
        if kind == "command" && !self.commands {
            return Ok(());
        }
        *self.counts.entry(kind).or_default() += 1;
        if let Some(w) = &mut self.out {
            serde_json::to_writer(&mut *w, &e).map_err(std::io::Error::other)?;
            w.write_all(b"\n")?;
        }
        Ok(())
    }
}

/// What the loop knows about one robot.
struct RobotState {
    plan: Option<Solution>,
    curve: Option<PlanCurve>,
    /// Section time of the plan's time 0 (s): the planner's start delay, plus
    /// the lag taken over when the robots resume after a pause.
    offset: f64,
    monitor: Monitor,
    arrived: bool,
    /// No plan could be found in the current section.
    stuck: bool,
    link_up: bool,
    /// Loop time of the robot's last planning (s), for the retries.
    last_plan: f64,
    /// Section time at which the robots were last told to stop (s).
    stop_at: Option<f64>,
    /// Time stopped short of its goal (s).
    stopped: f64,
    sections: Vec<SectionRecord>,
    /// Every true position (time, point) for the figure.
    driven: Vec<(f64, [f64; 2])>,
}

impl RobotState {
    /// Plan time at section time `ts`.
    fn plan_time(&self, ts: f64) -> f64 {
        ts - self.offset
    }
}

enum Phase {
    Calibrating,
    Stopping {
        since: f64,
        trigger: Trigger,
    },
    /// Everyone stopped and the section's clock held at `frozen` (s of
    /// section time) while a robot cannot be reached or seen.
    Paused {
        since: f64,
        frozen: f64,
    },
    /// Robots whose plan starts in another direction turn on the spot first;
    /// the section's clock starts when all are aligned.
    Aligning {
        since: f64,
    },
    Executing {
        start: f64,
    },
}

/// Heading error below which a robot is aligned with its plan (rad).
const ALIGNED: f64 = 0.05;

/// How far ahead of a robot's progress its plan's clearance sets the path
/// error it absorbs, and how far ahead the robots' plans are checked against
/// each other with their actual progress (s).
const LOOK_AHEAD: f64 = 2.0;

fn run_loop<P: Transcription<Unicycle>, L: Link, C: Camera>(
    sc: &Scenario,
    planner: &Planner<P>,
    link: &mut L,
    camera: &mut C,
    options: &RunOptions,
) -> Result<Report, TestbedError> {
    let wall = Instant::now();
    let n = sc.robots.len();
    let ls = &sc.run;
    let ps = planner.settings();
    let mut log = EventLog::new(options)?;
    let colors: Vec<[u8; 3]> = sc.robots.iter().map(|r| r.color).collect();
    let cs = &sc.camera;
    let palette = Palette::new(
        cs.fiducial_color,
        cs.obstacle_color,
        cs.heading_color,
        &colors,
    );
    let mut vision = Vision::new(&sc.vision, palette, cs.fiducial_points(&sc.arena), n);
    let mut tracker = Tracker::new(&sc.vision, n);
    let law = Kanayama::new(&sc.controller, ps.v_max);
    let dt = cs.period();
    let mut robots: Vec<RobotState> = (0..n)
        .map(|_| RobotState {
            plan: None,
            curve: None,
            offset: 0.0,
            monitor: Monitor::default(),
            arrived: false,
            stuck: false,
            link_up: true,
            last_plan: f64::NEG_INFINITY,
            stop_at: None,
            stopped: 0.0,
            sections: Vec::new(),
            driven: Vec::new(),
        })
        .collect();
    let mut safety = SafetySummary::new(ps.buffer, ps.separation);
    let mut vis = VisionSummary::default();
    let mut phase = Phase::Calibrating;
    let mut t = 0.0;
    let mut truth: Vec<RobotTruth> = link.advance(0.0)?.unwrap_or_default();
    let mut last_frame: Option<Frame> = None;
    let mut unreachable_since: Vec<Option<f64>> = vec![None; n];
    let mut replans = 0usize;
    let mut commands = vec![WheelSpeeds::STOP; n];
    // When every robot had arrived or was without a plan (s).
    let mut settled_at: Option<f64> = None;
    for (r, tr) in robots.iter_mut().zip(&truth) {
        r.driven.push((0.0, tr.pose.position()));
    }
    let outcome = loop {
        // Sense.
        let scene = Scene {
            robots: truth.iter().map(|r| r.pose).collect(),
            obstacles: sc
                .visible_obstacles(t)
                .map(|(_, o)| (o.center, o.radius))
                .collect(),
        };
        let frame = camera.capture(t, &scene)?;
        if let Phase::Calibrating = phase {
            if let Some(f) = &frame {
                match vision.calibrate(&f.image) {
                    Ok(_) => {
                        log.push(Event::Calibrated { t })?;
                        phase = Phase::Stopping {
                            since: t,
                            trigger: Trigger::Start,
                        };
                    }
                    Err(e) => log.push(Event::CalibrationFailed {
                        t,
                        error: e.to_string(),
                    })?,
                }
            }
            if matches!(phase, Phase::Calibrating) && t > ls.link_give_up {
                break Outcome::VisionFailed {
                    reason: "no calibration".into(),
                };
            }
        }
        let detections: Option<Detections> = match (&frame, vision.calibration()) {
            (Some(f), Some(_)) => match vision.detect(&f.image, t) {
                Ok(d) => Some(d),
                Err(VisionError::NotCalibrated) => None,
                Err(e) => {
                    break Outcome::VisionFailed {
                        reason: e.to_string(),
                    };
                }
            },
            _ => None,
        };
        match (&frame, &detections) {
            (None, _) => log.push(Event::FrameDropped { t })?,
            (Some(f), Some(d)) => {
                log.push(Event::Detection {
                    t,
                    frame: f.index,
                    robots: d.robots.clone(),
                    obstacles: d.obstacles.iter().map(|o| o.center).collect(),
                })?;
                for (seen, tr) in d.robots.iter().zip(&truth) {
                    vis.add(seen.as_ref(), &tr.pose);
                }
            }
            _ => {}
        }
        if frame.is_some() {
            last_frame = frame;
        }
        let ev = tracker.update(t, detections.as_ref());
        let known: Vec<KeepOut> = tracker
            .known_obstacles()
            .iter()
            .map(|o| ps.keep_out(o.center, o.radius))
            .collect();
        let mut trigger: Option<Trigger> = None;
        for &k in &ev.new_obstacles {
            let center = tracker.obstacles()[k].center;
            log.push(Event::NewObstacle { t, center })?;
            // Obstacles seen during the first look are the known ones.
            if matches!(
                phase,
                Phase::Executing { .. } | Phase::Aligning { .. } | Phase::Paused { .. }
            ) {
                trigger.get_or_insert(Trigger::NewObstacle { center });
            }
        }
        for &i in &ev.lost {
            log.push(Event::Track {
                t,
                robot: i,
                tracked: false,
            })?;
        }
        for &i in &ev.reacquired {
            log.push(Event::Track {
                t,
                robot: i,
                tracked: true,
            })?;
        }
        for (i, r) in robots.iter_mut().enumerate() {
            let up = link
                .last_ack(i)
                .is_some_and(|a| t - a <= sc.link.ack_timeout)
                || t < sc.link.ack_timeout;
            if up != r.link_up {
                log.push(Event::Link { t, robot: i, up })?;
                r.link_up = up;
            }
            let reachable = up && tracker.status(i) != TrackStatus::Lost;
            match (reachable, unreachable_since[i]) {
                (false, None) => unreachable_since[i] = Some(t),
                (true, Some(_)) => unreachable_since[i] = None,
                _ => {}
            }
        }
        if let Some(i) =
            (0..n).find(|&i| unreachable_since[i].is_some_and(|s| t - s > ls.link_give_up))
        {
            break Outcome::LinkLost { robot: i };
        }

        // Decide and act.
        let mut next_phase = None;
        match &phase {
            Phase::Calibrating => commands.fill(WheelSpeeds::STOP),
            Phase::Executing { start } => {
                let start = *start;
                let ts = t - start;
                commands.fill(WheelSpeeds::STOP);
                let poses: Vec<Option<Pose>> = (0..n).map(|i| tracker.pose(i, t)).collect();
                // A robot that cannot be reached or is not seen: everyone stops
                // and the clock is held (its firmware stops it if the link is down).
                let absent = (0..n).find_map(|i| {
                    if robots[i].arrived || robots[i].curve.is_none() {
                        None
                    } else if !robots[i].link_up {
                        Some((i, "unreachable"))
                    } else if tracker.status(i) == TrackStatus::Lost {
                        Some((i, "not seen"))
                    } else {
                        None
                    }
                });
                if let Some((i, why)) = absent {
                    log.push(Event::Paused {
                        t,
                        robot: i,
                        why: why.into(),
                    })?;
                    next_phase = Some(Phase::Paused {
                        since: t,
                        frozen: ts,
                    });
                } else {
                    // Each robot's progress along its plan and path error, for
                    // the check of the robots against each other.
                    let mut progress: Vec<Option<Progress>> = vec![None; n];
                    for i in 0..n {
                        let others: Vec<[f64; 2]> = (0..n)
                            .filter(|&j| j != i)
                            .filter_map(|j| poses[j].map(|p| p.position()))
                            .collect();
                        let r = &mut robots[i];
                        if r.arrived {
                            continue;
                        }
                        let (Some(curve), Some(pose)) = (&r.curve, poses[i]) else {
                            continue;
                        };
                        let tau = r.plan_time(ts);
                        let goal = sc.robots[i].goal;
                        if distance(pose.position(), goal) <= ls.arrive_tolerance {
                            r.arrived = true;
                            let error = distance(truth[i].pose.position(), goal);
                            log.push(Event::Arrived { t, robot: i, error })?;
                            if let Some(s) = r.sections.last_mut() {
                                s.arrived = true;
                                s.time_taken = Some(tau);
                                s.ended_by = Some("arrived".into());
                            }
                            continue;
                        }
                        if tau < 0.0 {
                            // Waiting for its plan's start.
                            progress[i] = Some(Progress {
                                progress: tau,
                                tau,
                                path_error: 0.0,
                            });
                            continue;
                        }
                        let e = tracking::measure(
                            curve,
                            pose.position(),
                            tau,
                            ls.deviation_tolerance,
                            ls.safety_reserve,
                            LOOK_AHEAD,
                            |p| static_clearance(p, &known),
                        );
                        progress[i] = Some(Progress {
                            progress: e.progress,
                            tau,
                            path_error: e.path_error,
                        });
                        // Where the robot would stand if told to stop now: a
                        // frame on (the command may be lost) and its braking.
                        let reference = Reference::of_plan(curve, tau);
                        let reach =
                            reference.v * (dt + reference.v / (2.0 * sc.hardware.accel_max));
                        let (sin, cos) = pose.theta.sin_cos();
                        let ahead = [pose.x + reach * cos, pose.y + reach * sin];
                        let clearance = others
                            .iter()
                            .map(|&q| distance(q, pose.position()) - ps.separation)
                            .fold(
                                static_clearance(pose.position(), &known)
                                    .min(static_clearance(ahead, &known)),
                                f64::min,
                            );
                        // Unsafe only off the path: a plan that had to start
                        // close to a keep-out is followed, not replanned.
                        if clearance < ls.safety_reserve
                            && e.path_error > 0.5 * ls.deviation_tolerance
                        {
                            trigger.get_or_insert(Trigger::Unsafe {
                                robot: i,
                                clearance,
                            });
                        }
                        if r.monitor.update(t, &e, ls.trigger_hold) == tracking::Verdict::OffPath {
                            trigger.get_or_insert(Trigger::OffPath {
                                robot: i,
                                deviation: e.path_error,
                            });
                        }
                        if e.lag > ls.max_lag {
                            trigger.get_or_insert(Trigger::Lagging {
                                robot: i,
                                lag: e.lag,
                            });
                        }
                        let (_, tf) = curve.span();
                        if tau > tf + ls.overtime {
                            trigger.get_or_insert(Trigger::NotArrived { robot: i });
                        }
                        let (v, w) = law.command(&pose, &reference);
                        commands[i] = wheel_speeds(v, w, &sc.hardware);
                        if options.log_commands {
                            log.push(Event::Command {
                                t,
                                robot: i,
                                v,
                                omega: w,
                                wheels: commands[i],
                            })?;
                        }
                    }
                    if trigger.is_none() {
                        trigger = converging(
                            &robots,
                            &progress,
                            &poses,
                            ps.separation,
                            ls.safety_reserve,
                        );
                    }
                    // Nobody left moving, and each robot without a plan has
                    // tried again since (or cannot).
                    if let Some(settled) = settled_at {
                        let retried = robots.iter().all(|r| !r.stuck || r.last_plan >= settled);
                        if retried || t - settled > 3.0 * ls.retry_period + ls.settle_time {
                            break outcome_of(&robots);
                        }
                    }
                    if let Some(tr) = trigger.take() {
                        log.push(Event::Replan {
                            t,
                            trigger: tr.clone(),
                        })?;
                        for r in robots.iter_mut().filter(|r| !r.arrived) {
                            let taken = r.plan_time(ts);
                            r.stop_at = Some(ts);
                            if let Some(s) = r.sections.last_mut() {
                                s.time_taken = Some(taken.max(0.0));
                                s.ended_by = Some(tr.to_string());
                            }
                        }
                        commands.fill(WheelSpeeds::STOP);
                        next_phase = Some(Phase::Stopping {
                            since: t,
                            trigger: tr,
                        });
                    } else {
                        // A robot without a plan tries again, joining the section.
                        for i in 0..n {
                            let r = &robots[i];
                            if !r.stuck
                                || r.arrived
                                || t - r.last_plan < ls.retry_period
                                || !r.link_up
                                || !tracker.at_rest(i, t, ls.rest_window, ls.rest_tolerance)
                            {
                                continue;
                            }
                            join(
                                sc,
                                planner,
                                &tracker,
                                &known,
                                &mut robots,
                                i,
                                t,
                                ts,
                                &truth,
                                &mut log,
                            )?;
                        }
                    }
                }
            }
            Phase::Paused { since, frozen } => {
                let (since, frozen) = (*since, *frozen);
                commands.fill(WheelSpeeds::STOP);
                let ready = t - since >= ls.settle_time
                    && (0..n).all(|i| {
                        robots[i].arrived
                            || (robots[i].link_up
                                && tracker.at_rest(i, t, ls.rest_window, ls.rest_tolerance))
                    });
                let outcome = if let Some(tr) = trigger.take() {
                    Some(Err(tr))
                } else if ready {
                    Some(resume(&mut robots, &tracker, t, frozen, ls, ps))
                } else {
                    None
                };
                match outcome {
                    Some(Ok(())) => {
                        log.push(Event::Resumed {
                            t,
                            paused: t - since,
                        })?;
                        for r in &mut robots {
                            r.monitor.reset();
                        }
                        next_phase = Some(Phase::Executing { start: t - frozen });
                    }
                    Some(Err(tr)) => {
                        log.push(Event::Replan {
                            t,
                            trigger: tr.clone(),
                        })?;
                        for r in robots.iter_mut().filter(|r| !r.arrived) {
                            let taken = r.plan_time(frozen);
                            r.stop_at = Some(frozen);
                            if let Some(s) = r.sections.last_mut() {
                                s.time_taken = Some(taken.max(0.0));
                                s.ended_by = Some(tr.to_string());
                            }
                        }
                        next_phase = Some(Phase::Stopping {
                            since: t,
                            trigger: tr,
                        });
                    }
                    None => {}
                }
            }
            Phase::Aligning { since } => {
                let mut aligned = true;
                let mut turning = None;
                for (i, r) in robots.iter().enumerate() {
                    commands[i] = WheelSpeeds::STOP;
                    let (Some(plan), Some(pose)) = (&r.plan, tracker.pose(i, t)) else {
                        continue;
                    };
                    let Some(&theta) = plan.states.first().and_then(|x| x.get(2)) else {
                        continue;
                    };
                    let e = crate::geom::wrap_angle(theta - pose.theta);
                    if e.abs() > ALIGNED {
                        aligned = false;
                        turning.get_or_insert(i);
                        let w = (3.0 * e).clamp(-ps.omega_max, ps.omega_max);
                        commands[i] = wheel_speeds(0.0, w, &sc.hardware);
                    }
                }
                let absent = (0..n).any(|i| {
                    !robots[i].arrived
                        && robots[i].curve.is_some()
                        && (!robots[i].link_up || tracker.status(i) == TrackStatus::Lost)
                });
                if let Some(tr) = trigger.take() {
                    log.push(Event::Replan {
                        t,
                        trigger: tr.clone(),
                    })?;
                    next_phase = Some(Phase::Stopping {
                        since: t,
                        trigger: tr,
                    });
                } else if absent {
                    // Hold everyone still (and the turning timer) until all are back.
                    commands.fill(WheelSpeeds::STOP);
                    next_phase = Some(Phase::Aligning { since: t });
                } else if aligned {
                    log.push(Event::Start { t })?;
                    for r in robots.iter_mut().filter(|r| r.plan.is_some()) {
                        if let Some(s) = r.sections.last_mut() {
                            s.start = t;
                            s.turn_time = t - *since;
                        }
                    }
                    next_phase = Some(Phase::Executing { start: t });
                } else if t - *since > ls.settle_time + std::f64::consts::PI / ps.omega_max * 2.0 {
                    // Not turning as told: stop and look again.
                    let tr = Trigger::NotTurning {
                        robot: turning.unwrap_or(0),
                    };
                    log.push(Event::Replan {
                        t,
                        trigger: tr.clone(),
                    })?;
                    next_phase = Some(Phase::Stopping {
                        since: t,
                        trigger: tr,
                    });
                }
            }
            Phase::Stopping { since, trigger } => {
                let since = *since;
                commands.fill(WheelSpeeds::STOP);
                let ready = t - since >= ls.settle_time
                    && (0..n).all(|i| {
                        robots[i].arrived
                            || (robots[i].link_up
                                && tracker.at_rest(i, t, ls.rest_window, ls.rest_tolerance))
                    });
                if ready {
                    if *trigger != Trigger::Start {
                        replans += 1;
                        if replans > ls.max_replans {
                            break Outcome::TooManyReplans { replans };
                        }
                    }
                    let resume = plan_all(
                        sc,
                        planner,
                        &tracker,
                        &known,
                        &mut robots,
                        t,
                        trigger,
                        &truth,
                        &mut log,
                    )?;
                    if resume {
                        next_phase = Some(Phase::Aligning { since: t });
                    } else {
                        break outcome_of(&robots);
                    }
                }
            }
        }
        if let Some(p) = next_phase {
            phase = p;
        }
        let settled = robots.iter().all(|r| r.arrived || r.stuck);
        settled_at = if settled {
            settled_at.or(Some(t))
        } else {
            None
        };
        for (r, c) in robots.iter_mut().zip(&commands) {
            if !r.arrived && *c == WheelSpeeds::STOP && !matches!(phase, Phase::Calibrating) {
                r.stopped += dt;
            }
        }
        for (i, c) in commands.iter().enumerate() {
            link.send(i, *c, t)?;
        }

        // Advance.
        let next = t + dt;
        if next > ls.max_time {
            break Outcome::TimedOut;
        }
        let new_truth = match link.advance(next) {
            Ok(Some(tr)) => tr,
            Ok(None) => truth.clone(),
            Err(e) => {
                break Outcome::LinkFailed {
                    reason: e.to_string(),
                };
            }
        };
        let visible: Vec<(usize, [f64; 2])> = sc
            .visible_obstacles(next)
            .map(|(j, o)| (j, o.center))
            .collect();
        let active: Vec<Option<usize>> = robots
            .iter()
            .map(|r| (!r.sections.is_empty()).then(|| r.sections.len() - 1))
            .collect();
        safety.add(&truth, &new_truth, &visible, next, |i, j, d| {
            if let Some(k) = active[i] {
                robots_min(&mut robots[i].sections[k], j, d);
            }
        });
        for (r, tr) in robots.iter_mut().zip(&new_truth) {
            r.driven.push((next, tr.pose.position()));
        }
        truth = new_truth;
        t = next;
        if options.realtime {
            let ahead = t - wall.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(std::time::Duration::from_secs_f64(ahead));
            }
        }
    };
    // Stop everything (best effort) and close the books.
    for i in 0..n {
        let _ = link.send(i, WheelSpeeds::STOP, t);
    }
    log.push(Event::Finished {
        t,
        outcome: outcome.clone(),
    })?;
    if let Some(w) = &mut log.out {
        w.flush()?;
    }
    let summaries = robots
        .iter()
        .enumerate()
        .map(|(i, r)| RobotSummary {
            name: sc.robots[i].name.clone(),
            arrived: r.arrived,
            final_pose: truth.get(i).map(|t| t.pose).unwrap_or_default(),
            goal_error: truth
                .get(i)
                .map_or(f64::NAN, |t| distance(t.pose.position(), sc.robots[i].goal)),
            replans: r.sections.len().saturating_sub(1),
            replans_by: r.sections.iter().skip(1).fold(
                std::collections::BTreeMap::new(),
                |mut m, s| {
                    *m.entry(s.cause.clone()).or_default() += 1;
                    m
                },
            ),
            stopped_time: r.stopped,
            rejections: r
                .sections
                .iter()
                .flat_map(|s| {
                    s.attempts.iter().filter_map(move |a| {
                        let why = a.rejected.as_ref()?;
                        let refinement = if a.round > 0 {
                            format!(", refinement {}", a.round)
                        } else {
                            String::new()
                        };
                        Some(format!(
                            "S{} {}, {} from {}{refinement}: {why}",
                            s.section, a.rung, a.method, a.guess
                        ))
                    })
                })
                .collect(),
            stuck: r.stuck,
        })
        .collect();
    let mut sections = Vec::new();
    let mut planned = Vec::new();
    let mut driven = Vec::new();
    for (i, r) in robots.into_iter().enumerate() {
        for s in &r.sections {
            planned.push((i, s.path.clone()));
        }
        sections.extend(r.sections);
        driven.push(r.driven.into_iter().map(|d| d.1).collect());
    }
    Ok(Report {
        scenario: sc.name.clone(),
        method: planner.method_name().to_owned(),
        outcome,
        sim_time: t,
        wall_time: wall.elapsed().as_secs_f64(),
        robots: summaries,
        sections,
        safety,
        vision: vis,
        link: link.stats(),
        events: log
            .counts
            .iter()
            .map(|(k, v)| ((*k).to_owned(), *v))
            .collect(),
        buffer: ps.buffer,
        separation: ps.separation,
        planned,
        driven,
        last_frame: last_frame.map(|f| f.image),
        calibration: vision.calibration().copied(),
        obstacles: sc.obstacles.iter().map(|o| (o.center, o.radius)).collect(),
        obstacle_times: sc.obstacles.iter().map(|o| o.appears_at).collect(),
        arena: sc.arena,
        pauses: log.counts.get("paused").copied().unwrap_or(0),
        colors,
    })
}

fn robots_min(s: &mut SectionRecord, what: Target, d: f64) {
    let slot = match what {
        Target::Obstacle(j) => s.closest_obstacles.get_mut(j),
        Target::Robot(j) => s.closest_robots.get_mut(j),
    };
    if let Some(slot) = slot {
        *slot = Some(slot.map_or(d, |v: f64| v.min(d)));
    }
}

/// What a closest approach is to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Obstacle `j` (scenario order).
    Obstacle(usize),
    /// Robot `j`.
    Robot(usize),
}

fn outcome_of(robots: &[RobotState]) -> Outcome {
    if robots.iter().all(|r| r.arrived) {
        Outcome::Completed
    } else {
        Outcome::Stuck {
            robots: robots
                .iter()
                .enumerate()
                .filter(|(_, r)| !r.arrived)
                .map(|(i, _)| i)
                .collect(),
        }
    }
}

/// Plans every robot that has not arrived, in priority order — or with the
/// robots that find no plan first, when that leaves fewer without one (a
/// crossing where the second robot cannot get round the first one's plan is
/// often easy the other way round); returns whether any robot has a plan to
/// execute.
#[allow(clippy::too_many_arguments)]
fn plan_all<P: Transcription<Unicycle>>(
    sc: &Scenario,
    planner: &Planner<P>,
    tracker: &Tracker,
    known: &[KeepOut],
    robots: &mut [RobotState],
    t: f64,
    trigger: &Trigger,
    truth: &[RobotTruth],
    log: &mut EventLog,
) -> Result<bool, TestbedError> {
    let n = robots.len();
    let poses: Vec<Option<Pose>> = (0..n).map(|i| tracker.pose(i, t)).collect();
    // The previous plans' remainders, from where the robots were told to stop.
    let warm: Vec<Option<Trajectory>> = robots
        .iter()
        .map(|r| remainder(r.plan.as_ref()?, r.plan_time(r.stop_at?).max(0.0)))
        .collect();
    let round = Round {
        sc,
        planner,
        known,
        poses: &poses,
        warm: &warm,
        arrived: &robots.iter().map(|r| r.arrived).collect::<Vec<_>>(),
    };
    let mut order: Vec<usize> = (0..n).collect();
    // The first pass may leave a robot's ladder for the swap below (when the
    // robots before it close its way at rest); the swapped pass has no swap
    // to leave it for.
    let mut outcomes = round.pass(&order, n > 1);
    let mut swapped = None;
    let stuck = round.stuck(&outcomes);
    if !stuck.is_empty() && n > 1 {
        let mut other_order = stuck.clone();
        other_order.extend(order.iter().filter(|i| !stuck.contains(i)));
        let mut other = round.pass(&other_order, false);
        if round.stuck(&other).len() < stuck.len() {
            for (o, spent) in other.iter_mut().zip(outcomes) {
                absorb(o, spent);
            }
            outcomes = other;
            swapped = Some(other_order.clone());
            order = other_order;
        } else {
            for (o, spent) in outcomes.iter_mut().zip(other) {
                absorb(o, spent);
            }
            // The swap did not help: a robot whose ladder was left for it
            // climbs the rest, around every other robot's plan.
            for i in 0..n {
                if outcomes[i]
                    .as_ref()
                    .is_some_and(|o| o.deferred && o.plan.is_none())
                {
                    let others: Vec<usize> = (0..n).filter(|&j| j != i).collect();
                    let out = round.one(i, &others, &outcomes, &[], false);
                    merge(&mut outcomes[i], out);
                }
            }
        }
    }
    // A robot still without a plan stands where it is: a higher-priority plan
    // that passes too close is planned again around it, then it tries once more.
    let stuck = round.stuck(&outcomes);
    if !stuck.is_empty() {
        let rank = |i: usize| order.iter().position(|&k| k == i).unwrap_or(n);
        let apart = planner.settings().separation + planner.settings().separation_margin;
        let mut changed = false;
        for j in 0..n {
            let conflict = outcomes[j]
                .as_ref()
                .and_then(|o| o.plan.as_ref())
                .is_some_and(|p| {
                    stuck.iter().any(|&f| {
                        rank(f) > rank(j) && passes_near(p, poses[f].map(|q| q.position()), apart)
                    })
                });
            if conflict {
                let out = round.one(j, &order[..rank(j)], &outcomes, &stuck, false);
                merge(&mut outcomes[j], out);
                changed = true;
            }
        }
        if changed {
            for &f in &stuck {
                let out = round.one(f, &order[..rank(f)], &outcomes, &[], false);
                merge(&mut outcomes[f], out);
            }
        }
    }
    for (i, out) in outcomes.into_iter().enumerate() {
        let Some(mut out) = out else { continue };
        if let Some(order) = &swapped {
            out.notes.push(format!(
                "priorities swapped: {}",
                order
                    .iter()
                    .map(|k| sc.robots[*k].name.as_str())
                    .collect::<Vec<_>>()
                    .join(" before ")
            ));
        }
        let r = &mut robots[i];
        r.plan = out.plan.clone();
        r.curve = r.plan.as_ref().and_then(PlanCurve::new);
        r.offset = out.delay;
        r.stuck = out.plan.is_none();
        r.last_plan = t;
        r.stop_at = None;
        r.monitor.reset();
        let record = section_record(sc, r, i, t, trigger, &out, truth);
        log.push(Event::Plan {
            t,
            robot: i,
            section: record.section,
            tries: record.tries,
            cpu_time: record.cpu_time,
            tf: record.planned_time,
            failure: record.failure.clone(),
        })?;
        r.sections.push(record);
    }
    Ok(robots.iter().any(|r| r.plan.is_some()))
}

/// What one planning round knows: the world and every robot's pose.
struct Round<'a, P> {
    sc: &'a Scenario,
    planner: &'a Planner<P>,
    known: &'a [KeepOut],
    poses: &'a [Option<Pose>],
    warm: &'a [Option<Trajectory>],
    arrived: &'a [bool],
}

impl<P: Transcription<Unicycle>> Round<'_, P> {
    /// Plans the robots in `order`, each against the plans before it (`defer`:
    /// see [`PlanRequest::may_defer`]).
    fn pass(&self, order: &[usize], defer: bool) -> Vec<Option<PlanOutcome>> {
        let mut out: Vec<Option<PlanOutcome>> = vec![None; self.poses.len()];
        for (rank, &i) in order.iter().enumerate() {
            if self.arrived[i] || self.poses[i].is_none() {
                continue;
            }
            out[i] = Some(self.one(i, &order[..rank], &out, &[], defer));
        }
        out
    }

    /// Robots planned without a plan.
    fn stuck(&self, out: &[Option<PlanOutcome>]) -> Vec<usize> {
        (0..out.len())
            .filter(|&i| out[i].as_ref().is_some_and(|o| o.plan.is_none()))
            .collect()
    }

    /// Plans robot `i` around the plans of the robots `higher` (from their
    /// start delays), the robots that have arrived or have no plan, and those
    /// in `extra_parked` (`defer`: see [`PlanRequest::may_defer`]).
    fn one(
        &self,
        i: usize,
        higher: &[usize],
        out: &[Option<PlanOutcome>],
        extra_parked: &[usize],
        defer: bool,
    ) -> PlanOutcome {
        let ps = self.planner.settings();
        let apart = ps.separation + ps.separation_margin;
        let mut moving = Vec::new();
        let mut parked = Vec::new();
        for (j, pj) in self.poses.iter().enumerate() {
            if j == i {
                continue;
            }
            let Some(pj) = pj else { continue };
            let planned = out[j]
                .as_ref()
                .and_then(|o| o.plan.as_ref().map(|p| (p, o.delay)));
            match planned {
                Some((plan, delay)) if higher.contains(&j) => {
                    match plan_disc(plan, apart, ps.disc_samples_per_node)
                        .and_then(|d| shift_disc(&d, delay))
                    {
                        Ok(d) => moving.push(d),
                        Err(_) => parked.push(pj.position()),
                    }
                }
                _ if self.arrived[j]
                    || extra_parked.contains(&j)
                    || out[j].as_ref().is_some_and(|o| o.plan.is_none()) =>
                {
                    parked.push(pj.position());
                }
                _ => {}
            }
        }
        let req = PlanRequest {
            start: self.poses[i].unwrap_or_default(),
            goal: self.sc.robots[i].goal,
            obstacles: self.known.to_vec(),
            moving,
            parked,
            warm: self.warm[i].clone(),
            arena: self.sc.arena,
            may_turn: true,
            may_defer: defer,
        };
        self.planner.plan(&req)
    }
}

/// The section record of a robot's new plan (or its failure).
fn section_record(
    sc: &Scenario,
    r: &RobotState,
    i: usize,
    t: f64,
    trigger: &Trigger,
    out: &PlanOutcome,
    truth: &[RobotTruth],
) -> SectionRecord {
    let path = r
        .curve
        .as_ref()
        .map(|c| {
            let (a, b) = c.span();
            (0..=100)
                .map(|k| c.eval(a + (b - a) * f64::from(k) / 100.0).0)
                .collect()
        })
        .unwrap_or_default();
    let accepted = out.tries.iter().find(|x| x.accepted);
    SectionRecord {
        robot: i,
        name: sc.robots[i].name.clone(),
        section: r.sections.len() + 1,
        start: t,
        turn_time: 0.0,
        started_by: trigger.to_string(),
        cause: trigger.kind().to_owned(),
        start_position: truth.get(i).map(|x| x.pose.position()),
        cpu_time: out.cpu_time,
        wall_time: out.wall_time,
        tries: out.tries.iter().filter(|x| x.round == 0).count(),
        solves: out.tries.len(),
        method: accepted.map(|a| a.method.clone()),
        guess: accepted.map(|a| a.guess.clone()),
        rung: out.rung.map(|g| g.to_string()),
        delay: out.delay,
        planned_time: r.plan.as_ref().map(|p| p.tf),
        time_taken: None,
        arrived: false,
        closest_obstacles: vec![None; sc.obstacles.len()],
        closest_robots: vec![None; sc.robots.len()],
        ended_by: out.failure.clone().map(|f| format!("no plan: {f}")),
        failure: out.failure.clone(),
        notes: out.notes.clone(),
        attempts: out.tries.clone(),
        path,
    }
}

/// A robot without a plan plans again while the others drive: from where it
/// stands and its heading, around the rest of their plans (as they are now
/// in time) and the robots that stand still. It joins the running section
/// with a plan that starts now (or after a wait); a failure adds its tries to
/// the robot's last section.
#[allow(clippy::too_many_arguments)]
fn join<P: Transcription<Unicycle>>(
    sc: &Scenario,
    planner: &Planner<P>,
    tracker: &Tracker,
    known: &[KeepOut],
    robots: &mut [RobotState],
    i: usize,
    t: f64,
    ts: f64,
    truth: &[RobotTruth],
    log: &mut EventLog,
) -> Result<(), TestbedError> {
    let ps = planner.settings();
    let apart = ps.separation + ps.separation_margin;
    let Some(pose) = tracker.pose(i, t) else {
        return Ok(());
    };
    let mut moving = Vec::new();
    let mut parked = Vec::new();
    for (j, rj) in robots.iter().enumerate() {
        let Some(pj) = tracker.pose(j, t) else {
            continue;
        };
        if j == i {
            continue;
        }
        match &rj.plan {
            Some(plan) if !rj.arrived && !rj.stuck => {
                // Its plan time `ts - offset` is this plan's time 0.
                match plan_disc(plan, apart, ps.disc_samples_per_node)
                    .and_then(|d| shift_disc(&d, rj.offset - ts))
                {
                    Ok(d) => moving.push(d),
                    Err(_) => parked.push(pj.position()),
                }
            }
            _ => parked.push(pj.position()),
        }
    }
    let req = PlanRequest {
        start: pose,
        goal: sc.robots[i].goal,
        obstacles: known.to_vec(),
        moving,
        parked,
        warm: None,
        arena: sc.arena,
        may_turn: false,
        may_defer: false,
    };
    let out = planner.plan(&req);
    let r = &mut robots[i];
    r.last_plan = t;
    if out.plan.is_none() {
        if let Some(s) = r.sections.last_mut() {
            s.cpu_time += out.cpu_time;
            s.wall_time += out.wall_time;
            s.solves += out.tries.len();
            s.attempts.extend(out.tries);
            s.failure = out.failure.clone();
        }
        return Ok(());
    }
    r.plan = out.plan.clone();
    r.curve = r.plan.as_ref().and_then(PlanCurve::new);
    r.offset = ts + out.delay;
    r.stuck = false;
    r.monitor.reset();
    let trigger = Trigger::Retry { robot: i };
    let mut record = section_record(sc, r, i, t, &trigger, &out, truth);
    record.start = t;
    log.push(Event::Plan {
        t,
        robot: i,
        section: record.section,
        tries: record.tries,
        cpu_time: record.cpu_time,
        tf: record.planned_time,
        failure: None,
    })?;
    r.sections.push(record);
    Ok(())
}

/// After a pause: whether the robots can go on with their plans, each from
/// where it stands (its lag taken over when that keeps them apart). `Err`
/// with the trigger of a replan when a robot was displaced from its path.
fn resume(
    robots: &mut [RobotState],
    tracker: &Tracker,
    t: f64,
    frozen: f64,
    ls: &LoopSettings,
    ps: &crate::planner::PlannerSettings,
) -> Result<(), Trigger> {
    let mut lagged: Vec<f64> = robots.iter().map(|r| r.offset).collect();
    for (i, r) in robots.iter().enumerate() {
        if r.arrived {
            continue;
        }
        let (Some(c), Some(p)) = (&r.curve, tracker.pose(i, t)) else {
            continue;
        };
        let tau = r.plan_time(frozen);
        if tau <= 0.0 {
            continue;
        }
        let q = tracking::nearest_time(c, p.position(), tau - 3.0, tau + 0.5);
        let d = distance(c.eval(q).0, p.position());
        if d > ls.resume_tolerance {
            return Err(Trigger::Displaced {
                robot: i,
                distance: d,
            });
        }
        lagged[i] = r.offset + (tau - q);
    }
    // The lags are taken over when that keeps the robots as far apart as
    // their plans do (or `d_r` plus the reserve); otherwise the tracking law
    // makes them up, watched by the check of the robots' progress.
    let kept: Vec<f64> = robots.iter().map(|r| r.offset).collect();
    let keep = ps.separation + ls.safety_reserve;
    let base = closest_plans(robots, tracker, t, &kept, frozen).map_or(f64::INFINITY, |c| c.1);
    let with_lags =
        closest_plans(robots, tracker, t, &lagged, frozen).map_or(f64::INFINITY, |c| c.1);
    if with_lags >= keep.min(base - ls.safety_reserve) {
        for (r, o) in robots.iter_mut().zip(lagged) {
            r.offset = o;
        }
    }
    Ok(())
}

/// The closest approach of the robots' plans from section time `from` on,
/// each plan starting at its `offsets` (a robot without a plan, or arrived,
/// stands where it is): the lower-priority robot of the closest pair and the
/// distance.
fn closest_plans(
    robots: &[RobotState],
    tracker: &Tracker,
    t: f64,
    offsets: &[f64],
    from: f64,
) -> Option<(usize, f64)> {
    let n = robots.len();
    let end = robots
        .iter()
        .zip(offsets)
        .filter_map(|(r, o)| r.curve.as_ref().map(|c| c.span().1 + o))
        .fold(from, f64::max);
    let at = |i: usize, ts: f64| -> Option<[f64; 2]> {
        let r = &robots[i];
        match (&r.curve, r.arrived) {
            (Some(c), false) => Some(c.eval(ts - offsets[i]).0),
            _ => tracker.pose(i, t).map(|p| p.position()),
        }
    };
    let steps = (((end - from) / 0.05).ceil() as usize).clamp(1, 4000);
    let mut best: Option<(usize, f64)> = None;
    for k in 0..=steps {
        let ts = from + (end - from) * k as f64 / steps as f64;
        for i in 0..n {
            for j in i + 1..n {
                if robots[i].curve.is_none() && robots[j].curve.is_none() {
                    continue;
                }
                let (Some(a), Some(b)) = (at(i, ts), at(j, ts)) else {
                    continue;
                };
                let d = distance(a, b);
                if best.is_none_or(|b| d < b.1) {
                    best = Some((j, d));
                }
            }
        }
    }
    best
}

/// Whether the robots, each going on from its progress along its plan (a
/// waiting robot from its start), come closer over the next `LOOK_AHEAD`
/// seconds than `d_r` plus `reserve` plus their path errors, and closer than
/// their plans come at the same times: the trigger of a replan when lags
/// break the plans' coordination (and not when the plans themselves had to
/// start close together).
fn converging(
    robots: &[RobotState],
    progress: &[Option<Progress>],
    poses: &[Option<Pose>],
    separation: f64,
    reserve: f64,
) -> Option<Trigger> {
    let n = robots.len();
    let limit = separation + reserve;
    // (where it will be, where its plan says, its path error)
    let at = |i: usize, s: f64| -> Option<([f64; 2], [f64; 2], f64)> {
        match (&robots[i].curve, progress[i]) {
            (Some(c), Some(p)) if !robots[i].arrived => Some((
                c.eval((p.progress + s).max(0.0)).0,
                c.eval((p.tau + s).max(0.0)).0,
                p.path_error,
            )),
            _ => poses[i].map(|p| (p.position(), p.position(), 0.0)),
        }
    };
    for i in 0..n {
        for j in i + 1..n {
            if progress[i].is_none() && progress[j].is_none() {
                continue;
            }
            for k in 0..=20 {
                let s = LOOK_AHEAD * f64::from(k) / 20.0;
                let (Some((a, pa, ea)), Some((b, pb, eb))) = (at(i, s), at(j, s)) else {
                    continue;
                };
                let d = distance(a, b) - ea - eb;
                if d < limit && d < distance(pa, pb) - reserve {
                    return Some(Trigger::Unsafe {
                        robot: j,
                        clearance: d - separation,
                    });
                }
            }
        }
    }
    None
}

/// A robot's progress along its plan.
#[derive(Debug, Clone, Copy)]
struct Progress {
    /// Plan time of the nearest point of the path (s).
    progress: f64,
    /// Plan time now (s).
    tau: f64,
    /// Distance from the path (cm).
    path_error: f64,
}

/// Margin of `p` over the buffers of the obstacles at `centers` (cm;
/// negative: inside one), infinite without obstacles.
fn static_clearance(p: [f64; 2], known: &[KeepOut]) -> f64 {
    known
        .iter()
        .map(|k| distance(p, k.center) - k.radius)
        .fold(f64::INFINITY, f64::min)
}

fn merge(slot: &mut Option<PlanOutcome>, more: PlanOutcome) {
    match slot {
        Some(o) => {
            o.tries.extend(more.tries);
            o.cpu_time += more.cpu_time;
            o.wall_time += more.wall_time;
            o.notes.extend(more.notes);
            o.plan = more.plan;
            o.rung = more.rung;
            o.delay = more.delay;
            o.failure = more.failure;
            o.deferred = more.deferred;
        }
        None => *slot = Some(more),
    }
}

/// Adds the tries, time and notes of a discarded outcome to `slot`, keeping
/// its plan.
fn absorb(slot: &mut Option<PlanOutcome>, spent: Option<PlanOutcome>) {
    let (Some(o), Some(spent)) = (slot.as_mut(), spent) else {
        return;
    };
    let mut tries = spent.tries;
    tries.append(&mut o.tries);
    o.tries = tries;
    let mut notes = spent.notes;
    notes.append(&mut o.notes);
    o.notes = notes;
    o.cpu_time += spent.cpu_time;
    o.wall_time += spent.wall_time;
}

fn passes_near(plan: &Solution, point: Option<[f64; 2]>, radius: f64) -> bool {
    let (Some(p), Some(c)) = (point, PlanCurve::new(plan)) else {
        return false;
    };
    let (a, b) = c.span();
    (0..=200).any(|k| distance(c.eval(a + (b - a) * f64::from(k) / 200.0).0, p) < radius)
}

impl SafetySummary {
    /// Takes the motion from `before` to `after` (straight segments) at time
    /// `t`, with the obstacles `visible` then; `each(i, target, distance)` gets
    /// every closest approach.
    pub fn add<F: FnMut(usize, Target, f64)>(
        &mut self,
        before: &[RobotTruth],
        after: &[RobotTruth],
        visible: &[(usize, [f64; 2])],
        t: f64,
        mut each: F,
    ) {
        let (buffer, separation) = (self.buffer, self.separation);
        for (i, (a, b)) in before.iter().zip(after).enumerate() {
            let (pa, pb) = (a.pose.position(), b.pose.position());
            for &(j, c) in visible {
                let d = point_segment_distance(c, pa, pb);
                each(i, Target::Obstacle(j), d);
                if d < self.min_obstacle_distance {
                    self.min_obstacle_distance = d;
                    self.min_obstacle = Some((i, j, t));
                }
                if d < buffer {
                    self.buffer_violations += 1;
                }
            }
            for (j, (c, e)) in before.iter().zip(after).enumerate() {
                if j == i {
                    continue;
                }
                // The relative motion is a straight segment too.
                let d0 = [pa[0] - c.pose.x, pa[1] - c.pose.y];
                let d1 = [pb[0] - e.pose.x, pb[1] - e.pose.y];
                let d = point_segment_distance([0.0, 0.0], d0, d1);
                each(i, Target::Robot(j), d);
                if j > i {
                    if d < self.min_robot_distance {
                        self.min_robot_distance = d;
                        self.min_robot = Some((i, j, t));
                    }
                    if d < separation {
                        self.separation_violations += 1;
                    }
                }
            }
        }
    }
}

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
//! A section ends — all robots stop and replan — when the world model changes:
//! a new obstacle is confirmed, a robot is farther than `deviation_tolerance`
//! from where its plan says it should be, a robot has not arrived
//! `overtime` after its plan's end, a track is lost or a robot cannot be
//! reached. A robot for which no plan is found stays stopped (a parked disc for
//! the others) and is reported; the run ends when every robot has arrived or is
//! stuck, or at a limit (`max_time`, `max_replans`, `link_give_up`).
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
use vmc_core::transcribe::Transcription;

use crate::camera::{Camera, CameraError, Frame, Scene, SimCamera};
use crate::controller::{Controller, Kanayama, Reference, wheel_speeds};
use crate::geom::{Pose, distance, point_segment_distance};
use crate::link::{InProcessLink, Link, LinkError};
use crate::planner::{
    PlanCurve, PlanOutcome, PlanRequest, Planner, PlannerMethod, plan_disc, remainder,
};
use crate::report::{Outcome, Report, RobotSummary, SafetySummary, SectionRecord, VisionSummary};
use crate::robot::{RobotTruth, WheelSpeeds};
use crate::scenario::{Scenario, ScenarioError, non_negative, positive, reject};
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
    /// A robot this far from its reference ends the section (cm). Default 2.5.
    pub deviation_tolerance: f64,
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
    arrived: bool,
    /// No plan could be found in the current section.
    stuck: bool,
    link_up: bool,
    sections: Vec<SectionRecord>,
    /// Every true position (time, point) for the figure.
    driven: Vec<(f64, [f64; 2])>,
}

enum Phase {
    Calibrating,
    Stopping {
        since: f64,
        trigger: Trigger,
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
            arrived: false,
            stuck: false,
            link_up: true,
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
        let known = tracker.known_obstacles();
        let mut trigger: Option<Trigger> = None;
        for &k in &ev.new_obstacles {
            let center = tracker.obstacles()[k].center;
            log.push(Event::NewObstacle { t, center })?;
            // Obstacles seen during the first look are the known ones.
            if matches!(phase, Phase::Executing { .. }) {
                trigger.get_or_insert(Trigger::NewObstacle { center });
            }
        }
        for &i in &ev.lost {
            log.push(Event::Track {
                t,
                robot: i,
                tracked: false,
            })?;
            trigger.get_or_insert(Trigger::TrackLost { robot: i });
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
            if !up && !r.arrived {
                trigger.get_or_insert(Trigger::LinkLost { robot: i });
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
                let ts = t - *start;
                for (i, r) in robots.iter_mut().enumerate() {
                    commands[i] = WheelSpeeds::STOP;
                    if r.arrived {
                        continue;
                    }
                    let (Some(curve), Some(pose)) = (&r.curve, tracker.pose(i, t)) else {
                        continue;
                    };
                    let goal = sc.robots[i].goal;
                    if distance(pose.position(), goal) <= ls.arrive_tolerance {
                        r.arrived = true;
                        let error = distance(truth[i].pose.position(), goal);
                        log.push(Event::Arrived { t, robot: i, error })?;
                        if let Some(s) = r.sections.last_mut() {
                            s.arrived = true;
                            s.time_taken = Some(ts);
                            s.ended_by = Some("arrived".into());
                        }
                        continue;
                    }
                    let reference = Reference::of_plan(curve, ts);
                    let deviation = pose.distance(&reference.pose);
                    let (_, tf) = curve.span();
                    if ts <= tf && deviation > ls.deviation_tolerance {
                        trigger.get_or_insert(Trigger::OffPath {
                            robot: i,
                            deviation,
                        });
                    }
                    if ts > tf + ls.overtime {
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
                if robots.iter().all(|r| r.arrived || r.stuck) {
                    break outcome_of(&robots);
                }
                if let Some(tr) = trigger.take() {
                    log.push(Event::Replan {
                        t,
                        trigger: tr.clone(),
                    })?;
                    for r in robots.iter_mut().filter(|r| !r.arrived) {
                        if let Some(s) = r.sections.last_mut() {
                            s.time_taken = Some(ts);
                            s.ended_by = Some(tr.to_string());
                        }
                    }
                    commands.fill(WheelSpeeds::STOP);
                    next_phase = Some(Phase::Stopping {
                        since: t,
                        trigger: tr,
                    });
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
                if let Some(tr) = trigger.take() {
                    log.push(Event::Replan {
                        t,
                        trigger: tr.clone(),
                    })?;
                    next_phase = Some(Phase::Stopping {
                        since: t,
                        trigger: tr,
                    });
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
                        since,
                        trigger,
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

/// Plans every robot that has not arrived, in priority order; returns whether
/// any robot has a plan to execute.
#[allow(clippy::too_many_arguments)]
fn plan_all<P: Transcription<Unicycle>>(
    sc: &Scenario,
    planner: &Planner<P>,
    tracker: &Tracker,
    known: &[[f64; 2]],
    robots: &mut [RobotState],
    t: f64,
    stopped_at: f64,
    trigger: &Trigger,
    log: &mut EventLog,
) -> Result<bool, TestbedError> {
    let ps = planner.settings();
    let n = robots.len();
    let apart = ps.separation + ps.separation_margin;
    let poses: Vec<Option<Pose>> = (0..n).map(|i| tracker.pose(i, t)).collect();
    // The previous plans' remainders, from where the robots were told to stop.
    let warm: Vec<_> = robots
        .iter()
        .map(|r| {
            let start = r.sections.last().map(|s| s.start)?;
            remainder(r.plan.as_ref()?, stopped_at - start)
        })
        .collect();
    for r in robots.iter_mut() {
        r.plan = None;
        r.curve = None;
        r.stuck = false;
    }
    let plan_one = |i: usize, robots: &[RobotState], extra_parked: &[usize]| {
        let mut moving = Vec::new();
        let mut parked = Vec::new();
        for j in 0..n {
            if j == i {
                continue;
            }
            let Some(pj) = poses[j] else { continue };
            match &robots[j].plan {
                Some(plan) if j < i => match plan_disc(plan, apart, ps.disc_samples_per_node) {
                    Ok(d) => moving.push(d),
                    Err(_) => parked.push(pj.position()),
                },
                _ if robots[j].arrived || robots[j].stuck || extra_parked.contains(&j) => {
                    parked.push(pj.position());
                }
                _ => {}
            }
        }
        let req = PlanRequest {
            start: poses[i].unwrap_or_default(),
            goal: sc.robots[i].goal,
            obstacles: known.to_vec(),
            moving,
            parked,
            warm: warm[i].clone(),
            arena: sc.arena,
        };
        planner.plan(&req)
    };
    let mut outcomes: Vec<Option<PlanOutcome>> = vec![None; n];
    for i in 0..n {
        if robots[i].arrived || poses[i].is_none() {
            continue;
        }
        let out = plan_one(i, robots, &[]);
        robots[i].stuck = out.plan.is_none();
        robots[i].plan = out.plan.clone();
        outcomes[i] = Some(out);
    }
    // A robot without a plan stands where it is: a higher-priority plan that
    // passes too close is planned again around it, then it tries once more.
    let stuck: Vec<usize> = (0..n).filter(|&i| robots[i].stuck).collect();
    if !stuck.is_empty() {
        let mut changed = false;
        for j in 0..n {
            let conflict = robots[j].plan.as_ref().is_some_and(|p| {
                stuck
                    .iter()
                    .any(|&f| f > j && passes_near(p, poses[f].map(|q| q.position()), apart))
            });
            if conflict {
                let out = plan_one(j, robots, &stuck);
                merge(&mut outcomes[j], out);
                let o = outcomes[j].as_ref().expect("merged");
                robots[j].plan = o.plan.clone();
                robots[j].stuck = o.plan.is_none();
                changed = true;
            }
        }
        if changed {
            for &f in &stuck {
                let out = plan_one(f, robots, &[]);
                merge(&mut outcomes[f], out);
                let o = outcomes[f].as_ref().expect("merged");
                robots[f].plan = o.plan.clone();
                robots[f].stuck = o.plan.is_none();
            }
        }
    }
    for (i, out) in outcomes.into_iter().enumerate() {
        let Some(out) = out else { continue };
        let r = &mut robots[i];
        r.curve = r.plan.as_ref().and_then(PlanCurve::new);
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
        let record = SectionRecord {
            robot: i,
            name: sc.robots[i].name.clone(),
            section: r.sections.len() + 1,
            start: t,
            turn_time: 0.0,
            started_by: trigger.to_string(),
            cpu_time: out.cpu_time,
            wall_time: out.wall_time,
            tries: out.tries.iter().filter(|x| x.round == 0).count(),
            solves: out.tries.len(),
            method: accepted.map(|a| a.method.clone()),
            guess: accepted.map(|a| a.guess.clone()),
            planned_time: r.plan.as_ref().map(|p| p.tf),
            time_taken: None,
            arrived: false,
            closest_obstacles: vec![None; sc.obstacles.len()],
            closest_robots: vec![None; n],
            ended_by: out.failure.clone().map(|f| format!("no plan: {f}")),
            failure: out.failure.clone(),
            notes: out.notes.clone(),
            attempts: out.tries.clone(),
            path,
        };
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

fn merge(slot: &mut Option<PlanOutcome>, more: PlanOutcome) {
    match slot {
        Some(o) => {
            o.tries.extend(more.tries);
            o.cpu_time += more.cpu_time;
            o.wall_time += more.wall_time;
            o.notes.extend(more.notes);
            o.plan = more.plan;
            o.failure = more.failure;
        }
        None => *slot = Some(more),
    }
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

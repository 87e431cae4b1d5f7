//! # vmc-testbed
//!
//! The camera-to-robot replanning loop of the dissertation's mobile-robot testbed
//! (Sec. 8.4): an overhead camera sees two differential-drive robots and the
//! obstacles; a minimum-time planner plans Robot 1 first and Robot 2 against
//! Robot 1's plan (`‖r₂ − r₁(t)‖ ≥ d_r`); the robots track their paths; when new
//! obstacles appear (or a robot leaves its path) the robots stop, replan from
//! where they are, and go on.
//!
//! Each stage is a module with a small trait, so a real device can replace the
//! simulated one:
//!
//! | stage | trait | simulated | other |
//! |---|---|---|---|
//! | [`camera`] | [`camera::Camera`] | [`camera::SimCamera`] (renders RGB frames) | [`camera::FolderCamera`] (replays images) |
//! | [`vision`] | — | segmentation, components, [`geom::Homography`], [`vision::Tracker`] | |
//! | [`planner`] | [`planner::Planner`] over any `Transcription` | BVMC, LGL baseline fallback | polynomial VMC by one setting |
//! | [`controller`] | [`controller::Controller`] | Kanayama tracking law → wheel speeds | |
//! | [`link`] | [`link::Link`] | [`link::InProcessLink`] | [`udp::UdpLink`] to `vmc-testbed robot-sim` |
//! | [`robot`] | — | [`robot::SimRobot`]: differential drive, motor limits, noise, command timeout | |
//!
//! [`testbed::run`] runs the loop on a [`scenario::Scenario`] and returns a
//! [`report::Report`] (the tables of Tables 8.13–8.15, JSON, a figure like
//! Fig. 8.23 drawn by [`figure`], a JSON-lines event log). [`tracking`]
//! decides when a tracking error is the controller's job and when it is a
//! replan; [`faults`] gives the fault variants of a scenario the loop is
//! tested under.
//!
//! Units: centimetres, seconds, radians, arena coordinates with `x` to the right
//! and `y` up as seen by the camera.
#![deny(missing_docs)]

pub mod camera;
pub mod controller;
pub mod faults;
pub mod figure;
pub mod geom;
pub mod guess;
pub mod link;
pub mod planner;
pub mod report;
pub mod robot;
pub mod scenario;
pub mod testbed;
pub mod tracking;
pub mod udp;
pub mod vision;

//! Fault variants of a scenario: the same layout with a clean camera, link
//! and drive, or with one kind of fault turned up, or with all of them.
//!
//! The loop must bring every robot to its goal safely under each; the tests
//! and the `faults` example run every case under every variant. A variant
//! only changes settings that already exist in the scenario file
//! (`[camera]`, `[link]`, `[hardware]`), so any variant can be written out
//! and run from the command line as well.

use serde::{Deserialize, Serialize};

use crate::scenario::Scenario;

/// A fault variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Fault {
    /// No pixel noise, no dropped frames, no lost packets, ideal wheels.
    Clean,
    /// 15 % of the camera's frames dropped (pixel noise at its default).
    FrameDrops,
    /// 20 % of the commands and acknowledgements lost, and a 1 s outage of
    /// every packet (from 7 to 8 s, while the robots drive their second plans).
    LinkLoss,
    /// 5 % fixed gain error per wheel and 5 % speed noise.
    WheelErrors,
    /// All of the above together.
    All,
}

impl Fault {
    /// Every variant, the clean one first.
    pub const ALL: [Fault; 5] = [
        Fault::Clean,
        Fault::FrameDrops,
        Fault::LinkLoss,
        Fault::WheelErrors,
        Fault::All,
    ];

    /// The outage of [`Fault::LinkLoss`] (s).
    pub const OUTAGE: [f64; 2] = [7.0, 8.0];

    /// A short description for tables.
    pub fn describe(self) -> &'static str {
        match self {
            Fault::Clean => "no faults (no pixel noise, no drops)",
            Fault::FrameDrops => "15 % of camera frames dropped",
            Fault::LinkLoss => "20 % of commands lost, a 1 s link outage",
            Fault::WheelErrors => "5 % wheel bias and noise",
            Fault::All => "all of the above together",
        }
    }

    /// The scenario under this fault.
    pub fn apply(self, scenario: &Scenario) -> Scenario {
        let mut s = scenario.clone();
        let frames = |s: &mut Scenario| s.camera.drop_rate = 0.15;
        let link = |s: &mut Scenario| {
            s.link.loss.drop_rate = 0.2;
            s.link.loss.outages = vec![Self::OUTAGE];
        };
        let wheels = |s: &mut Scenario| {
            s.hardware.wheel_bias = 0.05;
            s.hardware.wheel_noise = 0.05;
        };
        match self {
            Fault::Clean => {
                s.camera.noise = 0.0;
                s.camera.drop_rate = 0.0;
                s.link.loss = crate::link::LossModel::default();
                s.hardware.wheel_bias = 0.0;
                s.hardware.wheel_noise = 0.0;
            }
            Fault::FrameDrops => frames(&mut s),
            Fault::LinkLoss => link(&mut s),
            Fault::WheelErrors => wheels(&mut s),
            Fault::All => {
                frames(&mut s);
                link(&mut s);
                wheels(&mut s);
            }
        }
        s
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.describe())
    }
}

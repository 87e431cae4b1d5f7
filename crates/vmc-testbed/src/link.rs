//! The link from the planner's computer to the robots.
//!
//! Commands are wheel speeds, sent fire-and-forget with a sequence number per
//! robot; each robot acknowledges what it hears. A lost command leaves the
//! robot on its previous one, and a robot that hears nothing for its timeout
//! stops (see [`crate::robot`]). The loop watches the acknowledgements to tell
//! a dead link from a robot that is merely off its path.
//!
//! [`InProcessLink`] drives simulated robots in the same process (the
//! default); [`crate::udp::UdpLink`] talks to a separate `vmc-testbed
//! robot-sim` process over UDP. Both lose packets by the same [`LossModel`].
//!
//! A link also owns the simulated clock of the world it drives:
//! [`Link::advance`] moves the robots to a time and returns their true state,
//! which only the simulated camera uses. A link to real robots would wait for
//! the wall clock and return `None`.

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geom::Pose;
use crate::robot::{Hardware, RobotTruth, SimRobot, WheelSpeeds};
use crate::scenario::{ScenarioError, fraction, reject};

/// Errors of a link (the loop reports them and stops; nothing panics).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LinkError {
    /// A socket operation failed.
    #[error("link I/O: {0}")]
    Io(#[from] std::io::Error),
    /// The simulator did not answer a clock step in time.
    #[error("robot simulator did not answer step {seq} after {tries} tries")]
    NoAnswer {
        /// The step's sequence number.
        seq: u64,
        /// How often it was sent.
        tries: usize,
    },
    /// A message could not be understood.
    #[error("bad message: {0}")]
    Protocol(String),
}

/// Packet loss: a random share of packets, plus outages during which every
/// packet is lost (times in simulated seconds).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LossModel {
    /// Share of packets lost at random, in `[0, 1)`. Default 0.
    pub drop_rate: f64,
    /// `[start, end]` windows of total loss. Default none.
    pub outages: Vec<[f64; 2]>,
}

impl LossModel {
    /// Checks the fields.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming `<prefix>.drop_rate` or `<prefix>.outages[i]`.
    pub fn validate(&self, prefix: &str) -> Result<(), ScenarioError> {
        fraction(&format!("{prefix}.drop_rate"), self.drop_rate)?;
        for (i, w) in self.outages.iter().enumerate() {
            if !(w[0].is_finite() && w[1].is_finite() && w[0] <= w[1]) {
                return reject(
                    &format!("{prefix}.outages[{i}]"),
                    "must be [start, end] with start <= end",
                );
            }
        }
        Ok(())
    }

    /// Whether a packet at time `t` is lost (one draw of `rng`).
    pub fn drops(&self, t: f64, rng: &mut SmallRng) -> bool {
        let random = self.drop_rate > 0.0 && rng.random::<f64>() < self.drop_rate;
        random || self.outages.iter().any(|w| w[0] <= t && t <= w[1])
    }
}

/// Settings of the link (the in-process one loses packets by `loss`; a UDP
/// robot simulator takes its loss from its own command line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinkSettings {
    /// Packet loss of the in-process link. Default none.
    pub loss: LossModel,
    /// A robot whose last acknowledgement is older than this is unreachable
    /// (s). Default 0.6.
    pub ack_timeout: f64,
    /// Seed of the loss draws. Default 11.
    pub seed: u64,
}

impl Default for LinkSettings {
    fn default() -> Self {
        Self {
            loss: LossModel::default(),
            ack_timeout: 0.6,
            seed: 11,
        }
    }
}

impl LinkSettings {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming `link.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.loss.validate("link.loss")?;
        crate::scenario::positive("link.ack_timeout", self.ack_timeout)
    }
}

/// Counts of a link.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkStats {
    /// Commands sent.
    pub sent: u64,
    /// Acknowledgements received.
    pub acked: u64,
}

/// A transport of wheel commands to the robots.
pub trait Link {
    /// Sends wheel speeds to robot `robot` at loop time `t` (fire-and-forget).
    ///
    /// # Errors
    ///
    /// [`LinkError::Io`] if the transport itself fails (not for a lost packet).
    fn send(&mut self, robot: usize, command: WheelSpeeds, t: f64) -> Result<(), LinkError>;

    /// Moves the world to time `t` and returns the robots' true state
    /// (simulation) or `None` (real robots).
    ///
    /// # Errors
    ///
    /// [`LinkError`] if the simulator cannot be reached.
    fn advance(&mut self, t: f64) -> Result<Option<Vec<RobotTruth>>, LinkError>;

    /// Loop time of the last acknowledgement from robot `robot`.
    fn last_ack(&self, robot: usize) -> Option<f64>;

    /// Counts so far.
    fn stats(&self) -> LinkStats;
}

/// Simulated robots in this process.
#[derive(Debug)]
pub struct InProcessLink {
    robots: Vec<SimRobot>,
    seq: Vec<u64>,
    acks: Vec<Option<f64>>,
    loss: LossModel,
    rng: SmallRng,
    stats: LinkStats,
}

impl InProcessLink {
    /// Robots of hardware `hw` at `poses` (time 0), with the loss of `settings`;
    /// robot `i`'s noise is seeded by `seed + i`.
    pub fn new(hw: &Hardware, poses: &[Pose], settings: &LinkSettings, seed: u64) -> Self {
        let robots = poses
            .iter()
            .enumerate()
            .map(|(i, p)| SimRobot::new(hw, *p, 0.0, seed.wrapping_add(i as u64)))
            .collect();
        Self {
            robots,
            seq: vec![0; poses.len()],
            acks: vec![None; poses.len()],
            loss: settings.loss.clone(),
            rng: SmallRng::seed_from_u64(settings.seed),
            stats: LinkStats::default(),
        }
    }
}

impl Link for InProcessLink {
    fn send(&mut self, robot: usize, command: WheelSpeeds, t: f64) -> Result<(), LinkError> {
        let Some(r) = self.robots.get_mut(robot) else {
            return Err(LinkError::Protocol(format!("no robot {robot}")));
        };
        self.seq[robot] += 1;
        self.stats.sent += 1;
        if !self.loss.drops(t, &mut self.rng) {
            r.receive(self.seq[robot], command);
            if !self.loss.drops(t, &mut self.rng) {
                self.acks[robot] = Some(t);
                self.stats.acked += 1;
            }
        }
        Ok(())
    }

    fn advance(&mut self, t: f64) -> Result<Option<Vec<RobotTruth>>, LinkError> {
        for r in &mut self.robots {
            r.advance(t);
        }
        Ok(Some(self.robots.iter().map(SimRobot::truth).collect()))
    }

    fn last_ack(&self, robot: usize) -> Option<f64> {
        self.acks.get(robot).copied().flatten()
    }

    fn stats(&self) -> LinkStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loss_model_drops_the_share_and_the_outages() {
        let m = LossModel {
            drop_rate: 0.25,
            outages: vec![[10.0, 11.0]],
        };
        let mut rng = SmallRng::seed_from_u64(1);
        let lost = (0..20_000).filter(|_| m.drops(0.0, &mut rng)).count();
        // binomial: mean 5000, sd 61
        assert!((lost as f64 - 5000.0).abs() < 300.0, "{lost}");
        assert!((0..100).all(|_| m.drops(10.5, &mut rng)));
        let none = LossModel::default();
        assert!((0..100).all(|_| !none.drops(10.5, &mut rng)));
        assert!(
            LossModel {
                drop_rate: 1.0,
                outages: vec![]
            }
            .validate("l")
            .is_err()
        );
        assert!(
            LossModel {
                drop_rate: 0.0,
                outages: vec![[2.0, 1.0]]
            }
            .validate("l")
            .is_err()
        );
    }

    #[test]
    fn in_process_robots_stop_during_an_outage() {
        let hw = Hardware::default();
        let settings = LinkSettings {
            loss: LossModel {
                drop_rate: 0.0,
                outages: vec![[1.0, 3.0]],
            },
            ..LinkSettings::default()
        };
        let mut link = InProcessLink::new(&hw, &[Pose::default()], &settings, 1);
        let go = WheelSpeeds {
            left: 15.0,
            right: 15.0,
        };
        let mut t = 0.0;
        let mut x_at = Vec::new();
        while t < 4.0 {
            link.send(0, go, t).unwrap();
            t += 0.05;
            let truth = link.advance(t).unwrap().unwrap();
            x_at.push((t, truth[0].pose.x, truth[0].timed_out));
        }
        // stopped by its own timeout within the outage, moving again after it
        let stopped: Vec<_> = x_at.iter().filter(|s| s.0 > 1.5 && s.0 < 3.0).collect();
        assert!(stopped.iter().all(|s| s.2));
        assert!((stopped[0].1 - stopped[stopped.len() - 1].1).abs() < 1e-12);
        assert!(x_at.last().unwrap().1 > stopped[0].1 + 5.0);
        assert!(link.last_ack(0).unwrap() > 3.0);
        assert!(link.stats().acked < link.stats().sent);
    }
}

//! Simulated differential-drive robots: kinematics, motor limits, noise and the
//! firmware's command timeout.
//!
//! A robot has two wheels `track` apart. Its body moves with
//!
//! ```text
//! v = (v_r + v_l)/2,   ω = (v_r − v_l)/track,
//! ẋ = v cos θ,  ẏ = v sin θ,  θ̇ = ω                       (Eq. 7.35)
//! ```
//!
//! The motors follow the commanded wheel speeds within `wheel_max` and at most
//! `accel_max` of acceleration; each wheel has a fixed gain error (a wheel
//! radius mismatch, drawn once per robot within `±wheel_bias`) and a random
//! speed error (`wheel_noise`, relative, redrawn every `noise_period`). The
//! firmware keeps the last command it heard and stops the motors when it has
//! heard nothing for `timeout` seconds — the safety rule a robot on a lossy
//! radio link needs. Integration is exact for constant wheel speeds (arcs)
//! over substeps of `substep` seconds.

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::geom::{Pose, wrap_angle};
use crate::scenario::{ScenarioError, fraction, non_negative, positive};

/// The robots' hardware, shared by all robots of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Hardware {
    /// Distance between the wheels (cm). Default 12 (a Lego NXT base).
    pub track: f64,
    /// Radius of the robot's enclosing circle (cm), drawn by the camera. Default
    /// 8.8 (the dissertation's `d_r` = 17.6 cm is its diameter).
    pub radius: f64,
    /// Largest wheel speed (cm/s). Default 32: above the planner's `V_max` =
    /// 22.4 cm/s so that a robot at full speed can still correct and turn
    /// (`V_max + ω_max track/2 = 31.4`).
    pub wheel_max: f64,
    /// Largest wheel acceleration (cm/s²). Default 250.
    pub accel_max: f64,
    /// Largest fixed relative gain error per wheel. Default 0.03.
    pub wheel_bias: f64,
    /// Standard deviation of the relative wheel-speed noise. Default 0.03.
    pub wheel_noise: f64,
    /// How long one noise draw lasts (s). Default 0.1.
    pub noise_period: f64,
    /// The firmware stops the motors after this long without a command (s).
    /// Default 0.3.
    pub timeout: f64,
    /// Integration substep (s). Default 0.002.
    pub substep: f64,
}

impl Default for Hardware {
    fn default() -> Self {
        Self {
            track: 12.0,
            radius: 8.8,
            wheel_max: 32.0,
            accel_max: 250.0,
            wheel_bias: 0.03,
            wheel_noise: 0.03,
            noise_period: 0.1,
            timeout: 0.3,
            substep: 0.002,
        }
    }
}

impl Hardware {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming `hardware.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("hardware.track", self.track)?;
        positive("hardware.radius", self.radius)?;
        positive("hardware.wheel_max", self.wheel_max)?;
        positive("hardware.accel_max", self.accel_max)?;
        fraction("hardware.wheel_bias", self.wheel_bias)?;
        non_negative("hardware.wheel_noise", self.wheel_noise)?;
        positive("hardware.noise_period", self.noise_period)?;
        positive("hardware.timeout", self.timeout)?;
        positive("hardware.substep", self.substep)?;
        Ok(())
    }

    /// The body speed and turn rate of wheel speeds `(left, right)`.
    pub fn body_velocity(&self, w: WheelSpeeds) -> (f64, f64) {
        (0.5 * (w.left + w.right), (w.right - w.left) / self.track)
    }
}

/// Left and right wheel speeds (cm/s).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WheelSpeeds {
    /// Left wheel.
    pub left: f64,
    /// Right wheel.
    pub right: f64,
}

impl WheelSpeeds {
    /// Both wheels still.
    pub const STOP: WheelSpeeds = WheelSpeeds {
        left: 0.0,
        right: 0.0,
    };
}

/// The state of a simulated robot that the world (the camera) sees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotTruth {
    /// Pose.
    pub pose: Pose,
    /// Actual wheel speeds.
    pub wheels: WheelSpeeds,
    /// Whether the firmware's timeout has stopped the motors.
    pub timed_out: bool,
}

/// One simulated robot: firmware (last command, sequence number, timeout) and
/// motors and kinematics.
#[derive(Debug, Clone)]
pub struct SimRobot {
    hw: Hardware,
    pose: Pose,
    time: f64,
    wheels: WheelSpeeds,
    command: WheelSpeeds,
    last_seq: Option<u64>,
    last_heard: f64,
    gain: [f64; 2],
    noise: [f64; 2],
    noise_until: f64,
    normal: Normal<f64>,
    rng: SmallRng,
}

impl SimRobot {
    /// A robot at `pose` at time `t0`, its noise seeded by `seed`. It has
    /// heard nothing yet, so it stands still.
    pub fn new(hw: &Hardware, pose: Pose, t0: f64, seed: u64) -> Self {
        let mut rng = SmallRng::seed_from_u64(seed);
        let b = hw.wheel_bias;
        let gain = [
            1.0 + rng.random_range(-b..=b),
            1.0 + rng.random_range(-b..=b),
        ];
        let normal =
            Normal::new(0.0, hw.wheel_noise).unwrap_or(Normal::new(0.0, 0.0).expect("σ = 0"));
        Self {
            hw: hw.clone(),
            pose,
            time: t0,
            wheels: WheelSpeeds::STOP,
            command: WheelSpeeds::STOP,
            last_seq: None,
            last_heard: f64::NEG_INFINITY,
            gain,
            noise: [0.0; 2],
            noise_until: t0,
            normal,
            rng,
        }
    }

    /// The firmware receives command number `seq`; an older or repeated number
    /// (a late or duplicated packet) is ignored. Returns whether it was taken.
    pub fn receive(&mut self, seq: u64, command: WheelSpeeds) -> bool {
        if self.last_seq.is_some_and(|s| seq <= s) {
            return false;
        }
        let ok = command.left.is_finite() && command.right.is_finite();
        if !ok {
            return false;
        }
        self.last_seq = Some(seq);
        self.command = command;
        self.last_heard = self.time;
        true
    }

    /// Whether the firmware has heard nothing for its timeout.
    pub fn timed_out(&self) -> bool {
        self.time - self.last_heard > self.hw.timeout
    }

    /// The state the world sees.
    pub fn truth(&self) -> RobotTruth {
        RobotTruth {
            pose: self.pose,
            wheels: self.wheels,
            timed_out: self.timed_out(),
        }
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Advances to time `t` (nothing if `t` is not later).
    pub fn advance(&mut self, t: f64) {
        while self.time < t {
            let dt = self.hw.substep.min(t - self.time);
            self.step(dt);
        }
    }

    fn step(&mut self, dt: f64) {
        let hw = &self.hw;
        if self.time >= self.noise_until {
            self.noise = [
                self.normal.sample(&mut self.rng),
                self.normal.sample(&mut self.rng),
            ];
            self.noise_until = self.time + hw.noise_period;
        }
        let target = if self.timed_out() {
            WheelSpeeds::STOP
        } else {
            self.command
        };
        let dv = hw.accel_max * dt;
        let approach = |w: f64, c: f64| {
            let c = c.clamp(-hw.wheel_max, hw.wheel_max);
            w + (c - w).clamp(-dv, dv)
        };
        self.wheels = WheelSpeeds {
            left: approach(self.wheels.left, target.left),
            right: approach(self.wheels.right, target.right),
        };
        let actual = WheelSpeeds {
            left: self.wheels.left * self.gain[0] * (1.0 + self.noise[0]),
            right: self.wheels.right * self.gain[1] * (1.0 + self.noise[1]),
        };
        let (v, w) = hw.body_velocity(actual);
        self.pose = integrate(self.pose, v, w, dt);
        self.time += dt;
    }
}

/// The pose after moving at constant `v` and `w` for `dt`: an arc (exact).
pub fn integrate(p: Pose, v: f64, w: f64, dt: f64) -> Pose {
    let th = p.theta + w * dt;
    let (dx, dy) = if (w * dt).abs() < 1e-9 {
        let m = 0.5 * (p.theta + th);
        (v * dt * m.cos(), v * dt * m.sin())
    } else {
        let r = v / w;
        (
            r * (th.sin() - p.theta.sin()),
            -r * (th.cos() - p.theta.cos()),
        )
    };
    Pose::new(p.x + dx, p.y + dy, wrap_angle(th))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> Hardware {
        Hardware {
            wheel_bias: 0.0,
            wheel_noise: 0.0,
            accel_max: 1e9,
            ..Hardware::default()
        }
    }

    #[test]
    fn arcs_are_exact() {
        // A full circle of radius 10 at 5 cm/s returns to the start.
        let p0 = Pose::new(1.0, 2.0, 0.3);
        let (v, r) = (5.0, 10.0);
        let period = 2.0 * std::f64::consts::PI * r / v;
        let mut p = p0;
        for _ in 0..1000 {
            p = integrate(p, v, v / r, period / 1000.0);
        }
        assert!(p.distance(&p0) < 1e-9 && wrap_angle(p.theta - p0.theta).abs() < 1e-9);
        // Half a circle from heading 0 at the origin ends at (0, 2r).
        let h = integrate(Pose::new(0.0, 0.0, 0.0), v, v / r, period / 2.0);
        assert!((h.x).abs() < 1e-9 && (h.y - 2.0 * r).abs() < 1e-9);
    }

    #[test]
    fn wheels_give_the_body_velocity() {
        let hw = quiet();
        let mut r = SimRobot::new(&hw, Pose::default(), 0.0, 1);
        assert!(r.receive(
            1,
            WheelSpeeds {
                left: 10.0,
                right: 10.0 + 0.5 * hw.track
            }
        ));
        r.advance(0.2);
        // v = 13, ω = 6/12: an arc of radius 26 for 0.2 s
        let want = integrate(Pose::default(), 13.0, 0.5, 0.2);
        assert!(
            r.truth().pose.distance(&want) < 1e-9,
            "{:?} vs {want:?}",
            r.truth().pose
        );
    }

    #[test]
    fn motor_limits_hold() {
        let hw = Hardware {
            wheel_bias: 0.0,
            wheel_noise: 0.0,
            ..Hardware::default()
        };
        let mut r = SimRobot::new(&hw, Pose::default(), 0.0, 1);
        r.receive(
            1,
            WheelSpeeds {
                left: 100.0,
                right: 100.0,
            },
        );
        r.advance(0.04);
        // accelerating at 250 cm/s² for 0.04 s: 10 cm/s
        assert!((r.truth().wheels.left - 10.0).abs() < 1e-9);
        r.receive(
            2,
            WheelSpeeds {
                left: 100.0,
                right: 100.0,
            },
        );
        r.advance(0.25);
        assert_eq!(r.truth().wheels.left, hw.wheel_max);
    }

    #[test]
    fn silence_stops_the_robot_and_old_packets_are_ignored() {
        let hw = quiet();
        let mut r = SimRobot::new(&hw, Pose::default(), 0.0, 1);
        assert!(r.receive(
            5,
            WheelSpeeds {
                left: 20.0,
                right: 20.0
            }
        ));
        assert!(!r.receive(
            4,
            WheelSpeeds {
                left: -20.0,
                right: -20.0
            }
        ));
        assert!(!r.receive(
            5,
            WheelSpeeds {
                left: -20.0,
                right: -20.0
            }
        ));
        assert!(!r.receive(
            6,
            WheelSpeeds {
                left: f64::NAN,
                right: 0.0
            }
        ));
        r.advance(0.2);
        assert!(!r.truth().timed_out && r.truth().wheels.left == 20.0);
        r.advance(0.31);
        assert!(r.truth().timed_out);
        assert_eq!(r.truth().wheels, WheelSpeeds::STOP);
        let x = r.truth().pose.x;
        assert!((x - 20.0 * 0.3).abs() < 0.05, "{x}");
        r.advance(2.0);
        assert_eq!(r.truth().pose.x, x);
        // a new command wakes it
        assert!(r.receive(
            7,
            WheelSpeeds {
                left: 5.0,
                right: 5.0
            }
        ));
        r.advance(2.1);
        assert!(r.truth().pose.x > x);
    }

    #[test]
    fn noise_is_seeded() {
        let hw = Hardware::default();
        let run = |seed| {
            let mut r = SimRobot::new(&hw, Pose::default(), 0.0, seed);
            for k in 0..20 {
                r.receive(
                    k + 1,
                    WheelSpeeds {
                        left: 20.0,
                        right: 21.0,
                    },
                );
                r.advance(0.1 * (k + 1) as f64);
            }
            r.truth().pose
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }
}

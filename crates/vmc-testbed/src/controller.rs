//! Trajectory tracking: the reference pose and velocities of a plan, the
//! unicycle tracking law of Kanayama et al. (1990), and the conversion to
//! saturated wheel speeds.
//!
//! With the error in the robot's frame,
//!
//! ```text
//! e_x =  cos θ (x_r − x) + sin θ (y_r − y)
//! e_y = −sin θ (x_r − x) + cos θ (y_r − y)
//! e_θ = θ_r − θ
//! v = v_r cos e_θ + k_x e_x
//! ω = ω_r + v_r (k_y e_y + k_θ sin e_θ)
//! ```
//!
//! (Y. Kanayama, Y. Kimura, F. Miyazaki, T. Noguchi, "A stable tracking
//! control method for an autonomous mobile robot", ICRA 1990), which is
//! asymptotically stable for `v_r > 0` with positive gains. The wheel speeds
//! `v ∓ ω track/2` are scaled down together when one exceeds the motor limit,
//! which keeps the curvature `ω/v` of the command.

use serde::{Deserialize, Serialize};

use crate::geom::{Pose, wrap_angle};
use crate::planner::PlanCurve;
use crate::robot::{Hardware, WheelSpeeds};
use crate::scenario::{ScenarioError, positive};

/// Gains of the tracking law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSettings {
    /// Along-track gain `k_x` (1/s). Default 3.
    pub kx: f64,
    /// Cross-track gain `k_y` (1/cm²). Default 0.0064 (Kanayama's 64 m⁻²).
    pub ky: f64,
    /// Heading gain `k_θ` (1/cm). Default 0.16 (Kanayama's 16 m⁻¹).
    pub ktheta: f64,
    /// Gain toward the goal once the plan has ended (1/s). Default 1.5.
    pub k_goal: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            kx: 3.0,
            ky: 0.0064,
            ktheta: 0.16,
            k_goal: 1.5,
        }
    }
}

impl ControllerSettings {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming `controller.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("controller.kx", self.kx)?;
        positive("controller.ky", self.ky)?;
        positive("controller.ktheta", self.ktheta)?;
        positive("controller.k_goal", self.k_goal)?;
        Ok(())
    }
}

/// Where the robot should be, and how it should move there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// Reference pose.
    pub pose: Pose,
    /// Reference speed (cm/s).
    pub v: f64,
    /// Reference turn rate (rad/s).
    pub omega: f64,
}

impl Reference {
    /// The plan's reference at section time `t`: `θ = atan2(ẏ, ẋ)`, `v = ‖ṙ‖`,
    /// `ω = (ÿẋ − ẍẏ)/‖ṙ‖²` (Sec. 8.2 with the errata); after the plan's end,
    /// its end point at rest.
    pub fn of_plan(curve: &PlanCurve, t: f64) -> Self {
        let (_, tf) = curve.span();
        let (r, v, a) = curve.eval(t);
        let s2 = v[0] * v[0] + v[1] * v[1];
        let theta = if s2 > 0.0 { v[1].atan2(v[0]) } else { 0.0 };
        if t >= tf || s2 == 0.0 {
            return Self {
                pose: Pose::new(r[0], r[1], theta),
                v: 0.0,
                omega: 0.0,
            };
        }
        Self {
            pose: Pose::new(r[0], r[1], theta),
            v: s2.sqrt(),
            omega: (a[1] * v[0] - a[0] * v[1]) / s2,
        }
    }
}

/// A tracking law: pose and reference to body speed and turn rate.
pub trait Controller {
    /// `(v, ω)` for a robot at `pose` tracking `reference`.
    fn command(&self, pose: &Pose, reference: &Reference) -> (f64, f64);
}

/// Kanayama's law; at rest references (after a plan's end) it steers to the
/// reference point with a point-stabilizing law instead.
#[derive(Debug, Clone)]
pub struct Kanayama {
    settings: ControllerSettings,
    v_max: f64,
}

impl Kanayama {
    /// The law with `settings`, moving toward a goal at most at `v_max`.
    pub fn new(settings: &ControllerSettings, v_max: f64) -> Self {
        Self {
            settings: settings.clone(),
            v_max,
        }
    }
}

impl Controller for Kanayama {
    fn command(&self, pose: &Pose, r: &Reference) -> (f64, f64) {
        let k = &self.settings;
        let (dx, dy) = (r.pose.x - pose.x, r.pose.y - pose.y);
        let (s, c) = pose.theta.sin_cos();
        let ex = c * dx + s * dy;
        let ey = -s * dx + c * dy;
        let eth = wrap_angle(r.pose.theta - pose.theta);
        if r.v > 0.0 {
            let v = r.v * eth.cos() + k.kx * ex;
            let w = r.omega + r.v * (k.ky * ey + k.ktheta * eth.sin());
            return (v, w);
        }
        // Go to the point: turn toward it, drive as it comes into view.
        let dist = dx.hypot(dy);
        let bearing = wrap_angle(dy.atan2(dx) - pose.theta);
        let v = (k.k_goal * dist).min(self.v_max) * bearing.cos().max(0.0);
        (v, 2.0 * k.k_goal * bearing)
    }
}

/// Wheel speeds of `(v, ω)` for a drive of `hw`, scaled into the motor limit.
pub fn wheel_speeds(v: f64, omega: f64, hw: &Hardware) -> WheelSpeeds {
    let half = 0.5 * omega * hw.track;
    let (l, r) = (v - half, v + half);
    let m = l.abs().max(r.abs());
    let scale = if m > hw.wheel_max {
        hw.wheel_max / m
    } else {
        1.0
    };
    if !(l.is_finite() && r.is_finite()) {
        return WheelSpeeds::STOP;
    }
    WheelSpeeds {
        left: l * scale,
        right: r * scale,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{SimRobot, integrate};

    #[test]
    fn saturation_keeps_the_curvature() {
        let hw = Hardware::default();
        let w = wheel_speeds(30.0, 1.5, &hw);
        let (v, om) = hw.body_velocity(w);
        assert!(w.left.abs().max(w.right.abs()) <= hw.wheel_max + 1e-12);
        assert!((om / v - 1.5 / 30.0).abs() < 1e-12);
        let w = wheel_speeds(10.0, 0.5, &hw);
        assert_eq!(hw.body_velocity(w), (10.0, 0.5));
        assert_eq!(wheel_speeds(f64::NAN, 0.0, &hw), WheelSpeeds::STOP);
    }

    /// The closed loop converges onto a circular reference from an offset start
    /// (the stability the law is known for), with the wheel saturation and
    /// acceleration limits of the simulated robot in the loop.
    #[test]
    fn tracks_a_circle_from_an_offset_start() {
        let hw = Hardware {
            wheel_noise: 0.0,
            wheel_bias: 0.02,
            ..Hardware::default()
        };
        let law = Kanayama::new(&ControllerSettings::default(), 22.4);
        let (rad, v) = (60.0, 18.0);
        let reference = |t: f64| {
            let a = v / rad * t;
            Reference {
                pose: Pose::new(140.0 + rad * a.sin(), 100.0 - rad * a.cos(), a),
                v,
                omega: v / rad,
            }
        };
        let mut robot = SimRobot::new(&hw, Pose::new(145.0, 36.0, 0.3), 0.0, 1);
        let dt = 1.0 / 15.0;
        let mut worst_late: f64 = 0.0;
        for k in 0..300 {
            let t = k as f64 * dt;
            let p = robot.truth().pose;
            let (cv, cw) = law.command(&p, &reference(t));
            robot.receive(k + 1, wheel_speeds(cv, cw, &hw));
            robot.advance(t + dt);
            if t > 10.0 {
                worst_late = worst_late.max(robot.truth().pose.distance(&reference(t + dt).pose));
            }
        }
        assert!(worst_late < 0.5, "{worst_late}");
    }

    #[test]
    fn steers_to_the_point_after_the_plan() {
        let law = Kanayama::new(&ControllerSettings::default(), 22.4);
        let goal = Reference {
            pose: Pose::new(100.0, 100.0, 0.0),
            v: 0.0,
            omega: 0.0,
        };
        let mut p = Pose::new(80.0, 90.0, 2.0);
        for _ in 0..600 {
            let (v, w) = law.command(&p, &goal);
            p = integrate(p, v, w, 0.02);
        }
        assert!(p.distance(&goal.pose) < 0.1, "{p:?}");
    }
}

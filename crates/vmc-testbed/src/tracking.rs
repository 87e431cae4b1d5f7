//! When a tracking error is the controller's job and when it is a replan.
//!
//! A robot follows its plan in time: at section time `τ` its reference is the
//! plan's point at `τ`. Its distance from that point mixes two errors that the
//! plan's margins treat differently:
//!
//! - the **path error**, the distance to the nearest point of the planned
//!   path (the robot's *progress* `p` is that point's plan time). Only this
//!   one brings a robot nearer an obstacle than its plan; the plan keeps its
//!   margin (minus what it may dip between nodes) from every keep-out at its
//!   closest approach, and much more elsewhere. So the error a plan can
//!   absorb is its clearance near the robot, less a reserve, and never less
//!   than `loop.deviation_tolerance`;
//! - the **lag** `τ − p`, the time the robot is behind (lost commands, wheel
//!   errors, a stop). Against obstacles it costs nothing; against the other
//!   robots it matters because their plans keep `d_r` at equal times. The
//!   tracking law closes it with the wheels' headroom above `V_max`.
//!
//! A small error that the controller removes is not a replan: an error above
//! the allowance must last `loop.trigger_hold` seconds (and is forgotten only
//! once it falls below a fraction of the allowance again, so that noise on
//! the boundary does not start and stop the timer), unless it exceeds twice
//! the allowance. A robot that is actually unsafe — its measured clearance
//! from a buffer or from another robot below `loop.safety_reserve` — replans
//! at once.

use serde::{Deserialize, Serialize};

use crate::geom::distance;
use crate::planner::PlanCurve;

/// The error is forgotten once it falls below this share of the allowance.
const REARM: f64 = 0.6;

/// A robot's tracking error against its plan at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackingError {
    /// Distance from the reference at the robot's plan time (cm).
    pub deviation: f64,
    /// Distance from the nearest point of the planned path near the
    /// reference (cm).
    pub path_error: f64,
    /// The plan time of that point (s).
    pub progress: f64,
    /// Plan time minus progress: how far behind its plan the robot is (s).
    pub lag: f64,
    /// The path error the plan absorbs here (cm).
    pub allowance: f64,
}

/// Measures the error of a robot at `position` at plan time `tau` against
/// `curve`. `clearance(point)` is the margin of a point of the plan over the
/// hard keep-outs (cm); the allowance is the least clearance of the path
/// from a little behind the robot's progress to `look_ahead` seconds beyond
/// it, less `reserve`, and at least `floor`.
pub fn measure(
    curve: &PlanCurve,
    position: [f64; 2],
    tau: f64,
    floor: f64,
    reserve: f64,
    look_ahead: f64,
    clearance: impl Fn([f64; 2]) -> f64,
) -> TrackingError {
    let (t0, tf) = curve.span();
    let tau_c = tau.clamp(t0, tf);
    let deviation = distance(curve.eval(tau_c).0, position);
    let progress = nearest_time(curve, position, tau_c - 3.0, tau_c + 0.5);
    let path_error = distance(curve.eval(progress).0, position);
    let (a, b) = ((progress - 0.5).max(t0), (progress + look_ahead).min(tf));
    let steps = 24;
    let least = (0..=steps)
        .map(|k| a + (b - a) * f64::from(k) / f64::from(steps))
        .map(|t| clearance(curve.eval(t).0))
        .fold(f64::INFINITY, f64::min);
    TrackingError {
        deviation,
        path_error,
        progress,
        lag: tau_c - progress,
        allowance: (least - reserve).max(floor),
    }
}

/// The time in `[from, to]` (clamped to the plan) at which the plan passes
/// nearest to `position`: a coarse scan, then a finer one around its best.
pub fn nearest_time(curve: &PlanCurve, position: [f64; 2], from: f64, to: f64) -> f64 {
    let (t0, tf) = curve.span();
    let (a, b) = (from.clamp(t0, tf), to.clamp(t0, tf));
    let d = |t: f64| distance(curve.eval(t).0, position);
    let scan = |a: f64, b: f64, n: u32| {
        (0..=n)
            .map(|k| a + (b - a) * f64::from(k) / f64::from(n))
            .map(|t| (t, d(t)))
            .fold(
                (a, f64::INFINITY),
                |best, x| if x.1 < best.1 { x } else { best },
            )
            .0
    };
    let coarse = scan(a, b, 40);
    let h = (b - a) / 40.0;
    scan((coarse - h).max(a), (coarse + h).min(b), 20)
}

/// What the monitor asks of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Keep tracking.
    Track,
    /// The path error has stayed above the allowance (or is far above it).
    OffPath,
}

/// The hysteresis of one robot's off-path trigger.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Monitor {
    over_since: Option<f64>,
}

impl Monitor {
    /// Takes the error at time `t`; `hold` is how long an error above the
    /// allowance may last (s).
    pub fn update(&mut self, t: f64, e: &TrackingError, hold: f64) -> Verdict {
        if e.path_error > 2.0 * e.allowance {
            return Verdict::OffPath;
        }
        if e.path_error > e.allowance {
            let since = *self.over_since.get_or_insert(t);
            if t - since >= hold {
                return Verdict::OffPath;
            }
        } else if e.path_error < REARM * e.allowance {
            self.over_since = None;
        }
        Verdict::Track
    }

    /// Forgets the error (a new plan).
    pub fn reset(&mut self) {
        self.over_since = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight plan along `y = 0` at 20 cm/s for 10 s.
    fn line() -> PlanCurve {
        let times: Vec<f64> = (0..6).map(|k| 2.0 * f64::from(k)).collect();
        let points: Vec<[f64; 2]> = times.iter().map(|&t| [20.0 * t, 0.0]).collect();
        PlanCurve::from_nodes(&times, &points).expect("a curve")
    }

    #[test]
    fn lag_is_not_path_error() {
        let c = line();
        // 2 s behind, exactly on the path
        let e = measure(&c, [60.0, 0.0], 5.0, 2.5, 1.0, 1.5, |_| 50.0);
        assert!(e.path_error < 0.05, "{e:?}");
        assert!((e.lag - 2.0).abs() < 0.01 && (e.deviation - 40.0).abs() < 1e-6);
        // far from keep-outs a large error is absorbed; near them the floor
        assert!((e.allowance - 49.0).abs() < 1e-9);
        let near = measure(&c, [100.0, 3.0], 5.0, 2.5, 1.0, 1.5, |p| {
            distance(p, [110.0, 22.0]) - 20.0
        });
        assert!((near.path_error - 3.0).abs() < 1e-3);
        assert_eq!(near.allowance, 2.5);
    }

    #[test]
    fn a_short_excursion_is_not_a_replan() {
        let e = |path_error| TrackingError {
            deviation: path_error,
            path_error,
            progress: 0.0,
            lag: 0.0,
            allowance: 3.0,
        };
        let mut m = Monitor::default();
        assert_eq!(m.update(0.0, &e(3.5), 0.4), Verdict::Track);
        assert_eq!(m.update(0.2, &e(3.5), 0.4), Verdict::Track);
        // back under the allowance but not under the re-arm level: the timer runs on
        assert_eq!(m.update(0.3, &e(2.5), 0.4), Verdict::Track);
        assert_eq!(m.update(0.45, &e(3.2), 0.4), Verdict::OffPath);
        m.reset();
        assert_eq!(m.update(1.0, &e(3.5), 0.4), Verdict::Track);
        assert_eq!(m.update(1.1, &e(1.0), 0.4), Verdict::Track);
        assert_eq!(m.update(1.5, &e(3.5), 0.4), Verdict::Track);
        // far above the allowance: at once
        assert_eq!(m.update(1.6, &e(6.5), 0.4), Verdict::OffPath);
    }
}

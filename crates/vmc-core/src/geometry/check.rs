//! Dense (continuous) checks of a finished trajectory against the obstacles.
//!
//! Constraints hold at the nodes only; between nodes the interpolant can cut a
//! corner of an obstacle. The dense check samples the path at no fewer than
//! [`MIN_DENSE_SAMPLES`] times, reports the worst penetration and, per obstacle,
//! the minimum clearance and the side the path passes it on.

use serde::{Deserialize, Serialize};

use super::shape::{Obstacles, finite_or};
use super::{GeometryError, cross, sub};

/// The fewest samples a dense check accepts.
pub const MIN_DENSE_SAMPLES: usize = 1000;

/// Which side of an obstacle a path passes, looking from its start toward its goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PassSide {
    /// The path passes left of the obstacle (the obstacle is on the vehicle's right).
    Left,
    /// The path passes right of the obstacle (the obstacle is on the vehicle's left).
    Right,
    /// The closest approach lies on the line through the obstacle's center parallel
    /// to start→goal (e.g. a straight path through the center), or start = goal.
    Undecided,
}

/// Closest approach of the path to one obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObstacleClearance {
    /// Index of the obstacle.
    pub obstacle: usize,
    /// Minimum of `sd − buffer − vehicle_radius` along the path (negative: penetration).
    pub clearance: f64,
    /// Time of the closest approach.
    pub time: f64,
    /// Position at the closest approach.
    pub point: [f64; 2],
    /// Side passed, by the sign of `(goal − start) × (point − center)`.
    pub side: PassSide,
}

/// The deepest penetration found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Penetration {
    /// Index of the obstacle.
    pub obstacle: usize,
    /// Depth (`> 0`) into the obstacle's keep-out region (shape + buffer + vehicle).
    pub depth: f64,
    /// Time of the deepest point.
    pub time: f64,
    /// Position of the deepest point.
    pub point: [f64; 2],
}

/// Result of a dense path check or a node check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathCheck {
    /// Number of path evaluations (samples plus refinement).
    pub samples: usize,
    /// Closest approach to each obstacle, in obstacle order.
    pub obstacles: Vec<ObstacleClearance>,
    /// The deepest penetration over all obstacles, `None` if the path is clear.
    pub worst: Option<Penetration>,
}

impl PathCheck {
    /// Whether no obstacle is penetrated.
    pub fn is_clear(&self) -> bool {
        self.worst.is_none()
    }

    /// The worst penetration depth, 0 if the path is clear.
    pub fn max_penetration(&self) -> f64 {
        self.worst.map_or(0.0, |w| w.depth)
    }

    /// The smallest clearance over all obstacles (`None` without obstacles).
    pub fn min_clearance(&self) -> Option<f64> {
        self.obstacles
            .iter()
            .map(|o| o.clearance)
            .min_by(f64::total_cmp)
    }

    /// The side each obstacle is passed on, in obstacle order.
    pub fn sides(&self) -> Vec<PassSide> {
        self.obstacles.iter().map(|o| o.side).collect()
    }
}

impl Obstacles {
    /// Densely checks the path `t ↦ path(t)` on `[t0, tf]` at `samples` uniformly
    /// spaced times (end points included), then refines each obstacle's closest
    /// approach by a golden-section search between the neighbouring samples.
    ///
    /// The side of each obstacle is judged against the straight line from
    /// `path(t0)` to `path(tf)`.
    ///
    /// # Errors
    ///
    /// [`GeometryError::TooFewSamples`] if `samples < MIN_DENSE_SAMPLES`;
    /// [`GeometryError::NonFinite`] for non-finite times, `tf <= t0`
    /// ([`GeometryError::OutOfRange`]), or a non-finite path point (field `path`).
    pub fn check_path<F: FnMut(f64) -> [f64; 2]>(
        &self,
        t0: f64,
        tf: f64,
        samples: usize,
        mut path: F,
    ) -> Result<PathCheck, GeometryError> {
        validate_span(t0, tf, samples)?;
        let h = (tf - t0) / (samples - 1) as f64;
        let times: Vec<f64> = (0..samples)
            .map(|k| {
                if k + 1 == samples {
                    tf
                } else {
                    t0 + k as f64 * h
                }
            })
            .collect();
        let points: Vec<[f64; 2]> = times.iter().map(|&t| path(t)).collect();
        self.check_sampled_path(t0, tf, &times, &points, path)
    }

    /// [`Obstacles::check_path`] with the path already sampled at `times`
    /// (`t0 + k h`, the last one `tf`, as there): `path` is called only to
    /// refine each closest approach.
    pub(crate) fn check_sampled_path<F: FnMut(f64) -> [f64; 2]>(
        &self,
        t0: f64,
        tf: f64,
        times: &[f64],
        points: &[[f64; 2]],
        mut path: F,
    ) -> Result<PathCheck, GeometryError> {
        let samples = times.len();
        validate_span(t0, tf, samples)?;
        let h = (tf - t0) / (samples - 1) as f64;
        let mut check = self.scan(times, points, 1)?;
        // Golden-section refinement of each closest approach between its neighbours.
        for oc in &mut check.obstacles {
            let j = oc.obstacle;
            let (a, b) = ((oc.time - h).max(t0), (oc.time + h).min(tf));
            let (t, evaluations) = golden_section(a, b, |t| self.clearance(j, path(t)));
            check.samples += evaluations;
            let p = path(t);
            let c = self.clearance(j, p);
            check.samples += 1;
            if c.is_finite() && c < oc.clearance {
                oc.clearance = c;
                oc.time = t;
                oc.point = p;
            }
        }
        let (start, goal) = (points[0], points[samples - 1]);
        for oc in &mut check.obstacles {
            oc.side = self.side(start, goal, oc.obstacle, oc.point);
        }
        check.worst = worst(&check.obstacles);
        Ok(check)
    }

    /// Densely checks a sampled path (`times[k]`, `points[k]`), which must have at
    /// least [`MIN_DENSE_SAMPLES`] samples; the side is judged against the line from
    /// the first to the last point.
    ///
    /// # Errors
    ///
    /// [`GeometryError::TooFewSamples`], [`GeometryError::LengthMismatch`] if the
    /// slices differ in length, [`GeometryError::NonFinite`] for non-finite values.
    pub fn check_samples(
        &self,
        times: &[f64],
        points: &[[f64; 2]],
    ) -> Result<PathCheck, GeometryError> {
        self.scan(times, points, MIN_DENSE_SAMPLES)
    }

    /// Checks a point set such as the collocation nodes (any number ≥ 1); the side
    /// is judged against the line from the first to the last point.
    ///
    /// # Errors
    ///
    /// As [`Obstacles::check_samples`], with a minimum of one point.
    pub fn check_nodes(
        &self,
        times: &[f64],
        points: &[[f64; 2]],
    ) -> Result<PathCheck, GeometryError> {
        self.scan(times, points, 1)
    }

    fn scan(
        &self,
        times: &[f64],
        points: &[[f64; 2]],
        min: usize,
    ) -> Result<PathCheck, GeometryError> {
        if points.len() < min {
            return Err(GeometryError::TooFewSamples {
                field: "points",
                min,
                got: points.len(),
            });
        }
        if times.len() != points.len() {
            return Err(GeometryError::LengthMismatch {
                field: "times",
                expected: points.len(),
                got: times.len(),
            });
        }
        for (k, (t, p)) in times.iter().zip(points).enumerate() {
            super::check_finite(|| format!("times[{k}]"), *t)?;
            if !(p[0].is_finite() && p[1].is_finite()) {
                super::check_point(&format!("path[{k}]"), *p)?;
            }
        }
        let (start, goal) = (points[0], points[points.len() - 1]);
        let obstacles: Vec<ObstacleClearance> = (0..self.len())
            .map(|j| {
                let (k, clearance) = points
                    .iter()
                    .map(|p| self.clearance(j, *p))
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap_or((0, f64::INFINITY));
                ObstacleClearance {
                    obstacle: j,
                    clearance,
                    time: times[k],
                    point: points[k],
                    side: self.side(start, goal, j, points[k]),
                }
            })
            .collect();
        Ok(PathCheck {
            samples: points.len(),
            worst: worst(&obstacles),
            obstacles,
        })
    }

    /// The side of obstacle `j` a path from `start` to `goal` passes on, given its
    /// closest approach `point`: the sign of `(goal − start) × (point − center)`.
    pub fn side(&self, start: [f64; 2], goal: [f64; 2], j: usize, point: [f64; 2]) -> PassSide {
        let d = sub(goal, start);
        let e = sub(point, self.as_slice()[j].center());
        let c = cross(d, e);
        let scale = super::norm(d) * super::norm(e);
        if c > 1e-12 * scale {
            PassSide::Left
        } else if c < -1e-12 * scale {
            PassSide::Right
        } else {
            PassSide::Undecided
        }
    }
}

/// Bracket shrinks of [`golden_section`]: `0.618⁴⁰ ≈ 4e-9` of the bracket.
const GOLDEN_STEPS: usize = 40;

/// The midpoint of the final bracket of a golden-section search for the
/// minimum of `f` on `[a, b]`, and the number of evaluations of `f`: one per
/// shrink, each reusing the interior point that stays.
pub(super) fn golden_section<F: FnMut(f64) -> f64>(
    mut a: f64,
    mut b: f64,
    mut f: F,
) -> (f64, usize) {
    let invphi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - invphi * (b - a), a + invphi * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..GOLDEN_STEPS {
        // a NaN on the left keeps the right part, as a larger value would
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - invphi * (b - a);
            fc = f(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + invphi * (b - a);
            fd = f(d);
        }
    }
    (0.5 * (a + b), GOLDEN_STEPS + 2)
}

fn worst(obstacles: &[ObstacleClearance]) -> Option<Penetration> {
    obstacles
        .iter()
        .filter(|o| o.clearance < 0.0)
        .min_by(|a, b| a.clearance.total_cmp(&b.clearance))
        .map(|o| Penetration {
            obstacle: o.obstacle,
            depth: -o.clearance,
            time: o.time,
            point: o.point,
        })
}

/// At least [`MIN_DENSE_SAMPLES`] samples on a finite span `t0 < tf`.
fn validate_span(t0: f64, tf: f64, samples: usize) -> Result<(), GeometryError> {
    if samples < MIN_DENSE_SAMPLES {
        return Err(GeometryError::TooFewSamples {
            field: "samples",
            min: MIN_DENSE_SAMPLES,
            got: samples,
        });
    }
    finite_or("t0", t0)?;
    finite_or("tf", tf)?;
    if tf <= t0 {
        return Err(GeometryError::OutOfRange {
            field: "tf".into(),
            requirement: "greater than t0",
            value: tf,
        });
    }
    Ok(())
}

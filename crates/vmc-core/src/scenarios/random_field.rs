//! Seeded random obstacle fields for the robot of Sec. 8.2: reproducible
//! Monte-Carlo studies of the methods.
//!
//! The vehicle, its bounds and its boundary conditions are the robot's
//! ([`super::robot()`]: a unicycle from `[1, 1]` heading 45° to `[9, 9]` in
//! minimum time, `|v| ≤ 0.1 m/s`, `|ω| ≤ 135°/s`); the obstacles are circles
//! drawn from the seed:
//!
//! 1. a *blocking* circle centered near the straight line (its center within
//!    half a radius of the line, between 35 % and 65 % of the way), so that the
//!    straight line is never feasible;
//! 2. a *corridor*: the polyline start → waypoint → goal, the waypoint beside
//!    the blocking circle on a side drawn from the seed, with a clear
//!    half-width [`RandomField::corridor`] on either side;
//! 3. the other circles, centers uniform in the square `[0, 10]²`, radii
//!    uniform in [`RandomField::radius`], redrawn while they would cut into the
//!    corridor (they may overlap each other and the blocking circle).
//!
//! The corridor keeps every field feasible (the start and the goal are clear
//! by at least the half-width, and a path exists that a unicycle can follow),
//! whatever the seed; it is returned by [`random_field_corridor`] and is a
//! natural initial guess.
//!
//! The numbers come from SplitMix64 (Steele, Lea and Flood, "Fast splittable
//! pseudorandom number generators", OOPSLA 2014), written out here so that a
//! seed gives the same field on every platform and with every version of the
//! dependencies.

use serde::{Deserialize, Serialize};

use super::robot::{ROBOT_GOAL, ROBOT_OMEGA_MAX, ROBOT_START, ROBOT_THETA0, ROBOT_V_MAX};
use crate::geometry::{Obstacle, Obstacles};
use crate::model::{Bound, Unicycle};
use crate::problem::{FinalTime, Problem, ProblemError};

/// The side of the field: obstacle centers are drawn in `[0, FIELD_SIZE]²`.
pub const FIELD_SIZE: f64 = 10.0;

/// Draws of one obstacle before [`random_field`] gives up. Within the
/// validated ranges a circle always has room (the corner of the square away
/// from the corridor's waypoint is about 7 m from it, more than the largest
/// radius plus the widest half-width), so this only bounds the loop.
const MAX_DRAWS: usize = 10_000;

/// Settings of [`random_field`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomField {
    /// Number of circles, the blocking one included, at least 1. Default 5.
    pub obstacles: usize,
    /// Range `[min, max]` of the radii (m), `0 < min ≤ max ≤ 3`. Default `[0.5, 1.5]`.
    pub radius: [f64; 2],
    /// Clear half-width of the corridor (m), `> 0`. Default 0.3.
    pub corridor: f64,
}

impl Default for RandomField {
    fn default() -> Self {
        Self {
            obstacles: 5,
            radius: [0.5, 1.5],
            corridor: 0.3,
        }
    }
}

impl RandomField {
    fn validate(&self) -> Result<(), ProblemError> {
        let invalid = |field: &str, reason: String| ProblemError::Invalid {
            field: field.into(),
            reason,
        };
        if self.obstacles == 0 {
            return Err(invalid("obstacles", "at least 1 (the blocking one)".into()));
        }
        let [lo, hi] = self.radius;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi && hi <= 3.0) {
            return Err(invalid(
                "radius",
                format!("[{lo}, {hi}]: expected 0 < min <= max <= 3"),
            ));
        }
        if !(self.corridor.is_finite() && self.corridor > 0.0 && self.corridor <= 2.0) {
            return Err(invalid(
                "corridor",
                format!("{}: expected 0 < corridor <= 2", self.corridor),
            ));
        }
        Ok(())
    }
}

/// SplitMix64: 64 bits of state, every seed (0 included) a good stream.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` from the top 53 bits.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// Distance from `p` to the segment `a`–`b`.
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

fn polyline_distance(p: [f64; 2], path: &Corridor) -> f64 {
    segment_distance(p, path[0], path[1]).min(segment_distance(p, path[1], path[2]))
}

/// A circle: center and radius.
type Circle = ([f64; 2], f64);
/// A corridor: start, waypoint, goal.
type Corridor = [[f64; 2]; 3];

/// The circles and the corridor of a seed.
fn draw(seed: u64, settings: &RandomField) -> Result<(Vec<Circle>, Corridor), ProblemError> {
    settings.validate()?;
    let mut rng = SplitMix64(seed);
    let (s, g) = (ROBOT_START, ROBOT_GOAL);
    let (dx, dy) = (g[0] - s[0], g[1] - s[1]);
    let len = dx.hypot(dy);
    let (ux, uy) = (dx / len, dy / len);
    let normal = [-uy, ux];
    let [r_lo, r_hi] = settings.radius;
    let half = settings.corridor;

    // 1. The blocking circle: its center within half a radius of the line.
    let r0 = rng.uniform(r_lo, r_hi);
    let along = rng.uniform(0.35, 0.65) * len;
    let off = rng.uniform(-0.5, 0.5) * r0;
    let c0 = [
        s[0] + along * ux + off * normal[0],
        s[1] + along * uy + off * normal[1],
    ];

    // 2. The corridor: a waypoint beside the blocking circle, pushed out until
    // both legs clear it by the half-width.
    let side = if rng.unit() < 0.5 { 1.0 } else { -1.0 };
    let mut reach = r0 + half;
    let corridor = loop {
        let w = [
            c0[0] + side * reach * normal[0],
            c0[1] + side * reach * normal[1],
        ];
        let path = [s, w, g];
        if polyline_distance(c0, &path) >= r0 + half {
            break path;
        }
        reach += 0.05;
    };

    // 3. The other circles, redrawn while they cut into the corridor.
    let mut circles = vec![(c0, r0)];
    for k in 1..settings.obstacles {
        let mut placed = false;
        for _ in 0..MAX_DRAWS {
            let c = [rng.uniform(0.0, FIELD_SIZE), rng.uniform(0.0, FIELD_SIZE)];
            let r = rng.uniform(r_lo, r_hi);
            if polyline_distance(c, &corridor) >= r + half {
                circles.push((c, r));
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(ProblemError::Invalid {
                field: format!("obstacles[{k}]"),
                reason: format!(
                    "no place clear of the corridor after {MAX_DRAWS} draws (corridor {half} too wide?)"
                ),
            });
        }
    }
    Ok((circles, corridor))
}

/// The robot problem of Sec. 8.2 among the random circles of `seed` (see the
/// module docs): free `t_f` guessed at 1.2 × the straight line at full speed.
///
/// # Errors
///
/// [`ProblemError::Invalid`] naming `obstacles`, `radius` or `corridor` when a
/// setting is out of range, or `obstacles[k]` when circle `k` finds no place
/// clear of the corridor.
pub fn random_field(seed: u64, settings: &RandomField) -> Result<Problem<Unicycle>, ProblemError> {
    let (circles, _) = draw(seed, settings)?;
    let obstacles = circles
        .iter()
        .map(|&(c, r)| Obstacle::circle(c, r, 0.0))
        .collect::<Result<Vec<_>, _>>()
        .and_then(|o| Obstacles::new(o, 0.0))
        .map_err(|e| ProblemError::Invalid {
            field: "obstacles".into(),
            reason: e.to_string(),
        })?;
    let line = (ROBOT_GOAL[0] - ROBOT_START[0]).hypot(ROBOT_GOAL[1] - ROBOT_START[1]);
    Problem::builder(Unicycle::default())
        .final_time(FinalTime::free(1.2 * line / ROBOT_V_MAX))
        .initial_position(ROBOT_START.to_vec())
        .initial_heading(ROBOT_THETA0)
        .final_position(ROBOT_GOAL.to_vec())
        .control_bounds(vec![
            Bound {
                lower: -ROBOT_V_MAX,
                upper: ROBOT_V_MAX,
            },
            Bound {
                lower: -ROBOT_OMEGA_MAX,
                upper: ROBOT_OMEGA_MAX,
            },
        ])
        .obstacles(obstacles)
        .build()
}

/// The clear corridor of `seed`'s field: start, waypoint, goal.
///
/// # Errors
///
/// As [`random_field`].
pub fn random_field_corridor(
    seed: u64,
    settings: &RandomField,
) -> Result<[[f64; 2]; 3], ProblemError> {
    draw(seed, settings).map(|(_, corridor)| corridor)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every field of 500 seeds: the same for the same seed, the straight line
    /// blocked, the start, the goal and the corridor clear by the half-width.
    #[test]
    fn fields_are_reproducible_blocked_and_feasible() {
        let settings = RandomField::default();
        for seed in 0..500 {
            let p = random_field(seed, &settings).unwrap();
            assert_eq!(p.obstacles().len(), settings.obstacles);
            let json = serde_json::to_string(&p).unwrap();
            assert_eq!(
                json,
                serde_json::to_string(&random_field(seed, &settings).unwrap()).unwrap()
            );
            let corridor = random_field_corridor(seed, &settings).unwrap();
            let obstacles = p.obstacles();
            let blocked = (0..obstacles.len()).any(|j| {
                (0..=200).any(|k| {
                    let t = f64::from(k) / 200.0;
                    let q = [
                        ROBOT_START[0] + t * (ROBOT_GOAL[0] - ROBOT_START[0]),
                        ROBOT_START[1] + t * (ROBOT_GOAL[1] - ROBOT_START[1]),
                    ];
                    obstacles.clearance(j, q) < 0.0
                })
            });
            assert!(blocked, "seed {seed}: the straight line is clear");
            for leg in corridor.windows(2) {
                for k in 0..=200 {
                    let t = f64::from(k) / 200.0;
                    let q = [
                        leg[0][0] + t * (leg[1][0] - leg[0][0]),
                        leg[0][1] + t * (leg[1][1] - leg[0][1]),
                    ];
                    for j in 0..obstacles.len() {
                        assert!(
                            obstacles.clearance(j, q) >= settings.corridor - 1e-9,
                            "seed {seed}: obstacle {j} cuts the corridor"
                        );
                    }
                }
            }
        }
        assert_ne!(
            serde_json::to_string(&random_field(1, &settings).unwrap()).unwrap(),
            serde_json::to_string(&random_field(2, &settings).unwrap()).unwrap()
        );
    }

    /// Out-of-range settings name their field.
    #[test]
    fn bad_settings_name_the_field() {
        let bad = |s: RandomField| match random_field(0, &s) {
            Err(ProblemError::Invalid { field, .. }) => field,
            other => panic!("expected an error, got {other:?}"),
        };
        let d = RandomField::default();
        assert_eq!(
            bad(RandomField {
                obstacles: 0,
                ..d.clone()
            }),
            "obstacles"
        );
        assert_eq!(
            bad(RandomField {
                radius: [1.0, 0.5],
                ..d.clone()
            }),
            "radius"
        );
        assert_eq!(
            bad(RandomField {
                radius: [0.0, 0.5],
                ..d.clone()
            }),
            "radius"
        );
        assert_eq!(
            bad(RandomField {
                corridor: f64::NAN,
                ..d.clone()
            }),
            "corridor"
        );
        // The largest circles with the widest corridor still find room: the
        // corner of the square away from the waypoint is 7 m from the corridor.
        let crowded = RandomField {
            obstacles: 40,
            radius: [3.0, 3.0],
            corridor: 2.0,
        };
        assert_eq!(random_field(0, &crowded).unwrap().obstacles().len(), 40);
    }
}

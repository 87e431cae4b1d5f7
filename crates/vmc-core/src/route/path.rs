//! A route: a chain of segments and circular arcs.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::graph::{norm, sub};

/// A piece of a route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "piece", rename_all = "snake_case")]
pub enum Piece {
    /// The segment `from` → `to`.
    Line {
        /// First point.
        from: [f64; 2],
        /// Last point.
        to: [f64; 2],
    },
    /// The arc of the circle around `center` from angle `start` over the
    /// signed angle `sweep` (positive: counter-clockwise).
    Arc {
        /// Center of the circle.
        center: [f64; 2],
        /// Its radius.
        radius: f64,
        /// Angle of the first point (rad).
        start: f64,
        /// Signed angle swept (rad).
        sweep: f64,
    },
}

/// A point of a route with its direction and curvature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoutePoint {
    /// Position.
    pub position: [f64; 2],
    /// Unit tangent (direction of travel).
    pub tangent: [f64; 2],
    /// Signed curvature (positive: turning left), `1/radius` on an arc.
    pub curvature: f64,
}

impl Piece {
    /// Length of the piece.
    pub fn length(&self) -> f64 {
        match self {
            Piece::Line { from, to } => norm(sub(*to, *from)),
            Piece::Arc { radius, sweep, .. } => radius * sweep.abs(),
        }
    }

    /// The same piece traversed the other way.
    pub fn reversed(&self) -> Piece {
        match *self {
            Piece::Line { from, to } => Piece::Line { from: to, to: from },
            Piece::Arc {
                center,
                radius,
                start,
                sweep,
            } => Piece::Arc {
                center,
                radius,
                start: start + sweep,
                sweep: -sweep,
            },
        }
    }

    /// The point at arc length `s` from the piece's start (clamped).
    pub fn at(&self, s: f64) -> RoutePoint {
        match *self {
            Piece::Line { from, to } => {
                let d = sub(to, from);
                let l = norm(d);
                let w = if l > 0.0 {
                    (s / l).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let tangent = if l > 0.0 {
                    [d[0] / l, d[1] / l]
                } else {
                    [1.0, 0.0]
                };
                RoutePoint {
                    position: [from[0] + w * d[0], from[1] + w * d[1]],
                    tangent,
                    curvature: 0.0,
                }
            }
            Piece::Arc {
                center,
                radius,
                start,
                sweep,
            } => {
                let l = radius * sweep.abs();
                let w = if l > 0.0 {
                    (s / l).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let t = start + w * sweep;
                let dir = sweep.signum();
                RoutePoint {
                    position: [center[0] + radius * t.cos(), center[1] + radius * t.sin()],
                    tangent: [-dir * t.sin(), dir * t.cos()],
                    curvature: if radius > 0.0 { dir / radius } else { 0.0 },
                }
            }
        }
    }

    /// The piece as a polyline from `from` to `to` (its exact ends), arcs in
    /// chords of at most `pi / 64`.
    pub(super) fn chords(&self, from: [f64; 2], to: [f64; 2]) -> Vec<[f64; 2]> {
        match *self {
            Piece::Line { .. } => vec![from, to],
            Piece::Arc {
                center,
                radius,
                start,
                sweep,
            } => {
                let n = (sweep.abs() / (PI / 64.0)).ceil().max(1.0) as usize;
                let mut pts = Vec::with_capacity(n + 1);
                pts.push(from);
                for i in 1..n {
                    let t = start + sweep * i as f64 / n as f64;
                    pts.push([center[0] + radius * t.cos(), center[1] + radius * t.sin()]);
                }
                pts.push(to);
                pts
            }
        }
    }
}

/// A route from a start to a goal: segments tangent to the keep-outs and
/// arcs along them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Route {
    /// The pieces, start to goal (zero-length ones dropped).
    pub pieces: Vec<Piece>,
    /// Total length.
    pub length: f64,
    /// A lower bound on the length of every path of the route's class
    /// around the keep-outs proper (without the route's clearance): the
    /// length less the clearance times the angle turned on each arc (the
    /// derivative of the shortest length with respect to a uniform growth of
    /// the bodies, which is convex in it).
    pub lower_bound: f64,
    /// The H-signature per obstacle (in the order of the problem's
    /// obstacles): `1` or `-1` where the route passes left of it, seen from
    /// the start toward the goal, crossing its ray, `0` where it passes
    /// right (or the obstacle was left out of the search).
    pub signature: Vec<i8>,
}

impl Route {
    /// The start.
    pub fn start(&self) -> [f64; 2] {
        self.pieces
            .first()
            .map_or([f64::NAN; 2], |p| p.at(0.0).position)
    }

    /// The point at arc length `s` from the start (clamped to the route).
    pub fn at(&self, s: f64) -> RoutePoint {
        let mut s = s.max(0.0);
        for (i, p) in self.pieces.iter().enumerate() {
            let l = p.length();
            if s <= l || i + 1 == self.pieces.len() {
                return p.at(s);
            }
            s -= l;
        }
        RoutePoint {
            position: [f64::NAN; 2],
            tangent: [1.0, 0.0],
            curvature: 0.0,
        }
    }

    /// The route as a polyline, start and goal included, each arc in chords
    /// of at most `max_angle` (radians, at least `1e-3`).
    pub fn polyline(&self, max_angle: f64) -> Vec<[f64; 2]> {
        let max_angle = max_angle.max(1e-3);
        let mut out = vec![self.start()];
        for p in &self.pieces {
            if let Piece::Arc { sweep, .. } = p {
                let n = (sweep.abs() / max_angle).ceil().max(1.0) as usize;
                let l = p.length();
                for i in 1..n {
                    out.push(p.at(l * i as f64 / n as f64).position);
                }
            }
            out.push(p.at(p.length()).position);
        }
        out
    }
}

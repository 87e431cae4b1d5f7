//! The keep-out regions as convex bodies and the tangent visibility graph
//! around them.

use std::f64::consts::{PI, TAU};

use super::path::Piece;
use crate::geometry::{Obstacles, Shape};

/// A keep-out region: the convex hull of `core` grown by `radius`.
#[derive(Debug, Clone)]
pub(super) struct Body {
    /// The index of the obstacle in [`Obstacles`].
    pub obstacle: usize,
    /// One point (circle), two (capsule) or a counter-clockwise convex polygon.
    pub core: Vec<[f64; 2]>,
    /// Keep-out radius around the core, clearance included.
    pub radius: f64,
    /// How much of `radius` is the route's clearance (for the lower bound).
    pub grown: f64,
    /// Where the body's H-signature ray starts (inside the body).
    pub reference: [f64; 2],
}

/// The bodies of the obstacles whose keep-out (grown by `clearance` of its
/// depth) contains neither `start` nor `goal`.
pub(super) fn bodies(
    obstacles: &Obstacles,
    start: [f64; 2],
    goal: [f64; 2],
    clearance: f64,
) -> Vec<Body> {
    let rho = obstacles.vehicle_radius();
    let mut out = Vec::new();
    for (j, o) in obstacles.as_slice().iter().enumerate() {
        let margin = o.buffer() + rho;
        let grown = clearance * o.depth(rho);
        let (core, r) = match o.shape() {
            Shape::Circle { center, radius } => (vec![center], radius),
            Shape::Capsule { a, b, radius } if a == b => (vec![a], radius),
            Shape::Capsule { a, b, radius } => (vec![a, b], radius),
            Shape::Polygon { vertices } => (vertices, 0.0),
        };
        let body = Body {
            obstacle: j,
            core,
            radius: r + margin + grown,
            grown,
            reference: o.center(),
        };
        // A keep-out around an end point is left out; so is one the start or
        // the goal only grazes, where no tangent leaves it.
        let tol = 1e-9 * (1.0 + body.radius);
        if body.clearance(start) <= tol || body.clearance(goal) <= tol {
            continue;
        }
        out.push(body);
    }
    out
}

impl Body {
    fn tol(&self) -> f64 {
        1e-9 * (1.0 + self.radius)
    }

    /// Distance from `p` to the core.
    fn core_distance(&self, p: [f64; 2]) -> f64 {
        match self.core.len() {
            1 => norm(sub(p, self.core[0])),
            2 => point_segment(p, self.core[0], self.core[1]),
            n => {
                let inside = (0..n).all(|i| {
                    cross(
                        sub(self.core[(i + 1) % n], self.core[i]),
                        sub(p, self.core[i]),
                    ) >= 0.0
                });
                if inside {
                    0.0
                } else {
                    (0..n)
                        .map(|i| point_segment(p, self.core[i], self.core[(i + 1) % n]))
                        .fold(f64::INFINITY, f64::min)
                }
            }
        }
    }

    /// Distance from `p` to the body (negative inside, `0` inside the core).
    pub fn clearance(&self, p: [f64; 2]) -> f64 {
        self.core_distance(p) - self.radius
    }

    /// Whether `p` lies strictly inside a polygonal core.
    fn strictly_inside(&self, p: [f64; 2]) -> bool {
        let n = self.core.len();
        n > 2
            && (0..n).all(|i| {
                let e = sub(self.core[(i + 1) % n], self.core[i]);
                cross(e, sub(p, self.core[i])) > 1e-12 * dot(e, e)
            })
    }

    /// Whether the segment `a`–`b` keeps out of the body (touching allowed).
    ///
    /// A segment through the core is blocked whatever the radius (a polygon
    /// without a buffer has radius 0 before the clearance); one along a core
    /// edge only touches it.
    pub fn segment_clear(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let n = self.core.len();
        if n == 1 {
            return point_segment(self.core[0], a, b) >= self.radius - self.tol();
        }
        let edges = if n == 2 { 1 } else { n };
        let crosses =
            (0..edges).any(|i| segments_intersect(a, b, self.core[i], self.core[(i + 1) % n]));
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        if crosses || [a, b, mid].iter().any(|&p| self.strictly_inside(p)) {
            return false;
        }
        let ends = (0..edges).flat_map(|i| {
            let (p, q) = (self.core[i], self.core[(i + 1) % n]);
            [point_segment(a, p, q), point_segment(b, p, q)]
        });
        let verts = self.core.iter().map(|&v| point_segment(v, a, b));
        ends.chain(verts).fold(f64::INFINITY, f64::min) >= self.radius - self.tol()
    }
}

/// One disc of a body: a core point grown by the body's radius.
#[derive(Debug, Clone, Copy)]
struct Disc {
    center: [f64; 2],
    radius: f64,
    body: usize,
}

/// An edge of the graph.
#[derive(Debug, Clone)]
pub(super) struct Edge {
    pub to: usize,
    pub length: f64,
    /// The piece from this edge's source to `to`.
    pub piece: Piece,
    /// Signed crossings `(body, ±1)` of the H-signature rays along the piece.
    pub crossings: Vec<(usize, i8)>,
    /// The angle the piece turns about each body's reference point.
    pub winding: Vec<f64>,
    /// The clearance growth of the arc's body times its angle (0 on segments).
    pub slack: f64,
}

/// The tangent visibility graph; node 0 is the start, node 1 the goal.
#[derive(Debug, Clone)]
pub(super) struct TangentGraph {
    pub points: Vec<[f64; 2]>,
    pub edges: Vec<Vec<Edge>>,
    /// Number of bodies (signature length).
    pub bodies: usize,
}

impl TangentGraph {
    pub fn new(bodies: &[Body], start: [f64; 2], goal: [f64; 2]) -> Self {
        let discs: Vec<Disc> = bodies
            .iter()
            .enumerate()
            .flat_map(|(b, body)| {
                body.core.iter().map(move |&c| Disc {
                    center: c,
                    radius: body.radius,
                    body: b,
                })
            })
            .collect();
        // The rays leave on the left of start -> goal.
        let d = sub(goal, start);
        let l = norm(d);
        let ray = if l > 0.0 {
            [-d[1] / l, d[0] / l]
        } else {
            [0.0, 1.0]
        };
        let mut g = Self {
            points: vec![start, goal],
            edges: vec![Vec::new(), Vec::new()],
            bodies: bodies.len(),
        };
        // (node, angle) of the tangent points on each disc
        let mut on_disc: Vec<Vec<(usize, f64)>> = vec![Vec::new(); discs.len()];
        let clear = |a: [f64; 2], b: [f64; 2]| bodies.iter().all(|body| body.segment_clear(a, b));
        let add_segment = |g: &mut Self,
                           on_disc: &mut Vec<Vec<(usize, f64)>>,
                           a: ([f64; 2], Option<(usize, f64)>),
                           b: ([f64; 2], Option<(usize, f64)>)| {
            if !clear(a.0, b.0) {
                return;
            }
            let mut node = |g: &mut Self, p: ([f64; 2], Option<(usize, f64)>), end: usize| match p.1
            {
                None => end,
                Some((disc, angle)) => {
                    g.points.push(p.0);
                    g.edges.push(Vec::new());
                    let i = g.points.len() - 1;
                    on_disc[disc].push((i, angle));
                    i
                }
            };
            let i = node(g, a, 0);
            let j = node(g, b, 1);
            g.link(i, j, Piece::Line { from: a.0, to: b.0 }, 0.0, bodies, ray);
        };
        add_segment(&mut g, &mut on_disc, (start, None), (goal, None));
        for (k, dk) in discs.iter().enumerate() {
            for (angle, p) in point_tangents(start, dk) {
                add_segment(&mut g, &mut on_disc, (start, None), (p, Some((k, angle))));
            }
            for (angle, p) in point_tangents(goal, dk) {
                // node 1 is the goal: the segment runs from the disc to it
                add_segment(&mut g, &mut on_disc, (p, Some((k, angle))), (goal, None));
            }
            for (m, dm) in discs.iter().enumerate().skip(k + 1) {
                for ((a1, p1), (a2, p2)) in bitangents(dk, dm) {
                    add_segment(
                        &mut g,
                        &mut on_disc,
                        (p1, Some((k, a1))),
                        (p2, Some((m, a2))),
                    );
                }
            }
        }
        // Arcs between neighbouring tangent points on each disc.
        for (k, pts) in on_disc.iter_mut().enumerate() {
            let disc = discs[k];
            pts.sort_by(|a, b| a.1.total_cmp(&b.1));
            let n = pts.len();
            if n < 2 {
                continue;
            }
            // with two points, both arcs between them
            for i in 0..n {
                let (a, b) = (pts[i], pts[(i + 1) % n]);
                g.arc(a, b, disc, bodies, ray);
            }
        }
        g
    }

    /// The counter-clockwise arc from tangent point `a` to `b` on `disc`, if
    /// it keeps out of every body.
    fn arc(
        &mut self,
        a: (usize, f64),
        b: (usize, f64),
        disc: Disc,
        bodies: &[Body],
        ray: [f64; 2],
    ) {
        let mut sweep = b.1 - a.1;
        if sweep < 0.0 {
            sweep += TAU;
        }
        let steps = (sweep / (PI / 32.0)).ceil().max(1.0) as usize;
        let r = disc.radius;
        for s in 1..steps {
            let t = a.1 + sweep * s as f64 / steps as f64;
            let p = [disc.center[0] + r * t.cos(), disc.center[1] + r * t.sin()];
            if bodies.iter().any(|body| body.clearance(p) < -body.tol()) {
                return;
            }
        }
        let piece = Piece::Arc {
            center: disc.center,
            radius: r,
            start: a.1,
            sweep,
        };
        let slack = bodies[disc.body].grown * sweep;
        self.link(a.0, b.0, piece, slack, bodies, ray);
    }

    /// Adds the edge `i -> j` along `piece` and its reverse.
    fn link(
        &mut self,
        i: usize,
        j: usize,
        piece: Piece,
        slack: f64,
        bodies: &[Body],
        ray: [f64; 2],
    ) {
        let pts = piece.chords(self.points[i], self.points[j]);
        let mut crossings = Vec::new();
        let winding: Vec<f64> = bodies
            .iter()
            .map(|body| {
                pts.windows(2)
                    .map(|w| {
                        let (a, b) = (sub(w[0], body.reference), sub(w[1], body.reference));
                        cross(a, b).atan2(dot(a, b))
                    })
                    .sum()
            })
            .collect();
        for (b, body) in bodies.iter().enumerate() {
            let c: i32 = pts
                .windows(2)
                .map(|w| ray_crossing(w[0], w[1], body.reference, ray))
                .sum();
            if c != 0 {
                crossings.push((b, c.clamp(-1, 1) as i8));
            }
        }
        let length = piece.length();
        let back: Vec<(usize, i8)> = crossings.iter().map(|&(b, c)| (b, -c)).collect();
        self.edges[j].push(Edge {
            to: i,
            length,
            piece: piece.reversed(),
            crossings: back,
            winding: winding.iter().map(|w| -w).collect(),
            slack,
        });
        self.edges[i].push(Edge {
            to: j,
            length,
            piece,
            crossings,
            winding,
            slack,
        });
    }
}

/// The signed crossing of `p -> q` with the ray from `c` along `u`: `+1`
/// from its right to its left side, `-1` the other way. Half-open sides
/// make the counts add up along a polyline whatever it touches.
fn ray_crossing(p: [f64; 2], q: [f64; 2], c: [f64; 2], u: [f64; 2]) -> i32 {
    let (cp, cq) = (cross(u, sub(p, c)), cross(u, sub(q, c)));
    let (sp, sq) = (cp > 0.0, cq > 0.0);
    if sp == sq {
        return 0;
    }
    let s = cp / (cp - cq);
    let x = [p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])];
    if dot(sub(x, c), u) < 0.0 {
        return 0;
    }
    if sq { 1 } else { -1 }
}

/// The tangent points `(angle, point)` on `disc` of the lines through `p`.
fn point_tangents(p: [f64; 2], disc: &Disc) -> Vec<(f64, [f64; 2])> {
    let v = sub(p, disc.center);
    let d = norm(v);
    if d <= disc.radius {
        return Vec::new();
    }
    let alpha = v[1].atan2(v[0]);
    let beta = (disc.radius / d).acos();
    let mut out = vec![at(disc, alpha + beta)];
    if disc.radius > 0.0 {
        out.push(at(disc, alpha - beta));
    }
    out
}

/// The outer and inner bitangents of two discs, as pairs of tangent points
/// `((angle on a, point), (angle on b, point))`.
#[allow(clippy::type_complexity)]
fn bitangents(a: &Disc, b: &Disc) -> Vec<((f64, [f64; 2]), (f64, [f64; 2]))> {
    let v = sub(b.center, a.center);
    let d = norm(v);
    let mut out = Vec::new();
    if d == 0.0 {
        return out;
    }
    let theta = v[1].atan2(v[0]);
    if d > (a.radius - b.radius).abs() {
        let gamma = ((a.radius - b.radius) / d).acos();
        for s in [1.0, -1.0] {
            let t = theta + s * gamma;
            out.push((at(a, t), at(b, t)));
        }
    }
    if d > a.radius + b.radius {
        let gamma = ((a.radius + b.radius) / d).acos();
        for s in [1.0, -1.0] {
            let t = theta + s * gamma;
            out.push((at(a, t), at(b, t + PI)));
        }
    }
    if a.radius == 0.0 && b.radius == 0.0 {
        out.truncate(1);
    }
    out
}

/// The point of `disc` at `angle`, with the angle wrapped into `(-pi, pi]`.
fn at(disc: &Disc, angle: f64) -> (f64, [f64; 2]) {
    let a = (angle.sin()).atan2(angle.cos());
    (
        a,
        [
            disc.center[0] + disc.radius * a.cos(),
            disc.center[1] + disc.radius * a.sin(),
        ],
    )
}

fn segments_intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let d1 = cross(sub(b, a), sub(c, a));
    let d2 = cross(sub(b, a), sub(d, a));
    let d3 = cross(sub(d, c), sub(a, c));
    let d4 = cross(sub(d, c), sub(b, c));
    ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
}

pub(super) fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let s = if l2 > 0.0 {
        (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(p, [a[0] + s * ab[0], a[1] + s * ab[1]]))
}

pub(super) fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

pub(super) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

pub(super) fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

//! Obstacle shapes, their validation, signed distances and NLP constraints.

use num_dual::DualNum;
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::ConvexPolygon;
use serde::{Deserialize, Serialize};

use super::{
    GeometryError, check_finite, check_non_negative, check_point, cross, dot, from_parry, norm,
    sub, to_parry,
};

/// The geometric part of an obstacle description (serde: tagged by `"shape"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Shape {
    /// A disc `‖r − center‖ ≤ radius`.
    Circle {
        /// Center `[x, y]`.
        center: [f64; 2],
        /// Radius, `≥ 0` (0 is a point obstacle, useful with a buffer).
        radius: f64,
    },
    /// A convex polygon; either orientation is accepted and stored counter-clockwise.
    Polygon {
        /// At least three vertices in order around the boundary, strictly convex.
        vertices: Vec<[f64; 2]>,
    },
    /// The set of points within `radius` of the segment from `a` to `b`.
    Capsule {
        /// First end of the core segment.
        a: [f64; 2],
        /// Second end of the core segment (may equal `a`: a disc).
        b: [f64; 2],
        /// Radius, `≥ 0` (0 is a segment, useful with a buffer).
        radius: f64,
    },
}

/// Serializable description of an obstacle: a [`Shape`] and its buffer.
///
/// Deserializing an [`Obstacle`] goes through this type and [`Obstacle::new`], so
/// invalid JSON is rejected with the same errors as the constructors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObstacleSpec {
    /// The shape.
    #[serde(flatten)]
    pub shape: Shape,
    /// Keep-out margin around the shape, `≥ 0` (default 0).
    #[serde(default)]
    pub buffer: f64,
}

/// Which function of the distance becomes the NLP constraint `g(r) ≤ 0`.
///
/// Both describe the same feasible set.
///
/// - [`Squared`](ConstraintForm::Squared) (the default):
///   `g = (R + b + rho)² − ‖r − c‖²` for circles (the dissertation's form, Sec. 8.2)
///   and `g = (R + b + rho)² − dist(r, segment)²` for capsules. It is a polynomial for
///   circles — smooth everywhere, with an exact Hessian and a gradient even at the
///   center, where the signed distance has none — and it reproduces the
///   dissertation's constraint scaling. Polygons have no squared form and always use
///   the signed distance.
/// - [`SignedDistance`](ConstraintForm::SignedDistance): `g = b + rho − sd(r)`. Its
///   gradient has unit length everywhere, so it is better scaled when obstacle sizes
///   differ by orders of magnitude; it is the form of the dense check.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintForm {
    /// `(R + margin)² − squared distance to the core` (circles, capsules).
    #[default]
    Squared,
    /// `margin − signed distance` (every shape).
    SignedDistance,
}

/// Signed distance of a point to a shape, with its gradient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedDistance {
    /// Distance to the boundary, negative inside (the buffer is not subtracted).
    pub value: f64,
    /// Gradient of `value` w.r.t. the point: the outward unit normal at `closest`.
    pub gradient: [f64; 2],
    /// The closest point on the boundary.
    pub closest: [f64; 2],
}

#[derive(Debug, Clone)]
enum Geom {
    Circle {
        center: [f64; 2],
        radius: f64,
    },
    Polygon {
        poly: ConvexPolygon,
        /// Counter-clockwise vertices and outward edge normals (edge `i` runs from
        /// vertex `i` to `i + 1`), kept as arrays for the generic-scalar path.
        vertices: Vec<[f64; 2]>,
        normals: Vec<[f64; 2]>,
    },
    Capsule {
        a: [f64; 2],
        b: [f64; 2],
        radius: f64,
    },
}

/// A validated obstacle: a circle, convex polygon or capsule with a buffer.
///
/// Serializes as its [`ObstacleSpec`]; deserialization validates.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "ObstacleSpec", into = "ObstacleSpec")]
pub struct Obstacle {
    geom: Geom,
    buffer: f64,
}

enum PolyFeature {
    Edge(usize),
    Vertex(usize),
}

impl Obstacle {
    /// Validates a description.
    ///
    /// # Errors
    ///
    /// [`GeometryError::NonFinite`] for NaN or infinite numbers,
    /// [`GeometryError::OutOfRange`] for a negative radius or buffer, and for
    /// polygons [`GeometryError::TooFewVertices`], [`GeometryError::Degenerate`]
    /// (repeated or collinear consecutive vertices) or [`GeometryError::NonConvex`].
    pub fn new(spec: ObstacleSpec) -> Result<Self, GeometryError> {
        check_non_negative("buffer", spec.buffer)?;
        let geom = match spec.shape {
            Shape::Circle { center, radius } => {
                check_point("center", center)?;
                check_non_negative("radius", radius)?;
                Geom::Circle { center, radius }
            }
            Shape::Capsule { a, b, radius } => {
                check_point("a", a)?;
                check_point("b", b)?;
                check_non_negative("radius", radius)?;
                Geom::Capsule { a, b, radius }
            }
            Shape::Polygon { vertices } => polygon_geom(vertices)?,
        };
        Ok(Self {
            geom,
            buffer: spec.buffer,
        })
    }

    /// A keep-out circle of the given center, radius and buffer.
    ///
    /// # Errors
    ///
    /// As [`Obstacle::new`].
    pub fn circle(center: [f64; 2], radius: f64, buffer: f64) -> Result<Self, GeometryError> {
        Self::new(ObstacleSpec {
            shape: Shape::Circle { center, radius },
            buffer,
        })
    }

    /// A convex polygon (either orientation) with a buffer.
    ///
    /// # Errors
    ///
    /// As [`Obstacle::new`].
    pub fn polygon(vertices: Vec<[f64; 2]>, buffer: f64) -> Result<Self, GeometryError> {
        Self::new(ObstacleSpec {
            shape: Shape::Polygon { vertices },
            buffer,
        })
    }

    /// A capsule around the segment `a`–`b` with a buffer.
    ///
    /// # Errors
    ///
    /// As [`Obstacle::new`].
    pub fn capsule(
        a: [f64; 2],
        b: [f64; 2],
        radius: f64,
        buffer: f64,
    ) -> Result<Self, GeometryError> {
        Self::new(ObstacleSpec {
            shape: Shape::Capsule { a, b, radius },
            buffer,
        })
    }

    /// The shape (polygons with their vertices counter-clockwise).
    pub fn shape(&self) -> Shape {
        match &self.geom {
            Geom::Circle { center, radius } => Shape::Circle {
                center: *center,
                radius: *radius,
            },
            Geom::Polygon { vertices, .. } => Shape::Polygon {
                vertices: vertices.clone(),
            },
            Geom::Capsule { a, b, radius } => Shape::Capsule {
                a: *a,
                b: *b,
                radius: *radius,
            },
        }
    }

    /// The keep-out margin around the shape.
    pub fn buffer(&self) -> f64 {
        self.buffer
    }

    /// A reference point: the circle's center, the polygon's vertex centroid, the
    /// capsule's segment midpoint. Used to tell which side a path passes on.
    pub fn center(&self) -> [f64; 2] {
        match &self.geom {
            Geom::Circle { center, .. } => *center,
            Geom::Polygon { vertices, .. } => {
                let n = vertices.len() as f64;
                let s = vertices
                    .iter()
                    .fold([0.0, 0.0], |s, v| [s[0] + v[0], s[1] + v[1]]);
                [s[0] / n, s[1] / n]
            }
            Geom::Capsule { a, b, .. } => [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])],
        }
    }

    /// Signed distance from `p` to the shape's boundary (negative inside; the
    /// buffer is not subtracted) with its gradient and the closest boundary point.
    ///
    /// Circles and capsules are analytic; polygons use parry's point projection
    /// (`PointQuery::project_local_point`, whose inside flag gives the sign) outside
    /// and the edge half-planes inside. At a circle's center (or on a capsule's core
    /// segment) the gradient is not unique and an arbitrary unit vector is returned;
    /// on a polygon's boundary it is the normal of the nearest edge.
    pub fn signed_distance(&self, p: [f64; 2]) -> SignedDistance {
        match &self.geom {
            Geom::Circle { center, radius } => round_sd(p, *center, *radius),
            Geom::Capsule { a, b, radius } => round_sd(p, closest_on_segment(p, *a, *b), *radius),
            Geom::Polygon { .. } => self.polygon_query(p).1,
        }
    }

    /// How deep the keep-out region (shape + buffer + vehicle radius) is from
    /// its [`Obstacle::center`]: the radius of a circle or capsule, the distance
    /// from a polygon's vertex centroid to its nearest edge, plus the buffer
    /// and the vehicle radius. The scale of [`crate::solution::CheckTolerance`]'s
    /// relative penetration: a path cannot go through the obstacle without
    /// penetrating at least this deep.
    pub fn depth(&self, vehicle_radius: f64) -> f64 {
        let core = match &self.geom {
            Geom::Circle { radius, .. } | Geom::Capsule { radius, .. } => *radius,
            Geom::Polygon { .. } => -self.polygon_query(self.center()).1.value,
        };
        core + self.buffer + vehicle_radius
    }

    /// Clearance `sd(p) − buffer − vehicle_radius`: positive when the vehicle is clear.
    pub fn clearance(&self, p: [f64; 2], vehicle_radius: f64) -> f64 {
        self.distance(p) - self.buffer - vehicle_radius
    }

    /// [`Obstacle::signed_distance`]'s value alone (no gradient or closest
    /// point to compute).
    fn distance(&self, p: [f64; 2]) -> f64 {
        match &self.geom {
            Geom::Circle { center, radius } => norm(sub(p, *center)) - radius,
            Geom::Capsule { a, b, radius } => norm(sub(p, closest_on_segment(p, *a, *b))) - radius,
            Geom::Polygon { .. } => self.polygon_query(p).1.value,
        }
    }

    /// Whether a vehicle of the given radius at `p` violates the obstacle (with buffer).
    pub fn contains(&self, p: [f64; 2], vehicle_radius: f64) -> bool {
        self.clearance(p, vehicle_radius) < 0.0
    }

    /// Axis-aligned bounds `(min, max)` of the keep-out region (shape + buffer +
    /// vehicle radius).
    pub fn aabb(&self, vehicle_radius: f64) -> ([f64; 2], [f64; 2]) {
        let m = self.buffer + vehicle_radius;
        let (lo, hi, r) = match &self.geom {
            Geom::Circle { center, radius } => (*center, *center, *radius),
            Geom::Capsule { a, b, radius } => (
                [a[0].min(b[0]), a[1].min(b[1])],
                [a[0].max(b[0]), a[1].max(b[1])],
                *radius,
            ),
            Geom::Polygon { poly, .. } => {
                let bb = poly.local_aabb();
                (from_parry(bb.mins), from_parry(bb.maxs), 0.0)
            }
        };
        let m = m + r;
        ([lo[0] - m, lo[1] - m], [hi[0] + m, hi[1] + m])
    }

    /// The constraint `g(p) ≤ 0` and its gradient w.r.t. `p`, in `f64`.
    ///
    /// See [`ConstraintForm`]; polygons always use the signed-distance form.
    pub fn constraint_with_gradient(
        &self,
        p: [f64; 2],
        vehicle_radius: f64,
        form: ConstraintForm,
    ) -> (f64, [f64; 2]) {
        let margin = self.buffer + vehicle_radius;
        let core = match (&self.geom, form) {
            (_, ConstraintForm::SignedDistance) | (Geom::Polygon { .. }, _) => None,
            (Geom::Circle { center, radius }, ConstraintForm::Squared) => Some((*center, *radius)),
            (Geom::Capsule { a, b, radius }, ConstraintForm::Squared) => {
                Some((closest_on_segment(p, *a, *b), *radius))
            }
        };
        match core {
            Some((q, radius)) => {
                let d = sub(p, q);
                let m = radius + margin;
                (m * m - dot(d, d), [-2.0 * d[0], -2.0 * d[1]])
            }
            None => {
                let sd = self.signed_distance(p);
                (margin - sd.value, [-sd.gradient[0], -sd.gradient[1]])
            }
        }
    }

    /// The constraint `g(r) ≤ 0` for any scalar type, so that automatic
    /// differentiation gives its exact first and second derivatives.
    ///
    /// Circles and capsules are analytic. For polygons, the nearest feature (an
    /// edge, or a vertex when outside) is found in `f64` by parry's projection and
    /// the distance to that feature, `n_iᵀ(r − a_i)` or `‖r − v_i‖`, is evaluated in
    /// `T`; its value and gradient are exact, its Hessian is that of the active piece
    /// (see the module docs on smoothness).
    ///
    /// The signed-distance form of a circle has no derivative at its center
    /// (`‖r − c‖` at `r = c`): there the derivatives are not finite.
    pub fn constraint<T: DualNum<Primitive = f64> + Copy>(
        &self,
        r: [T; 2],
        vehicle_radius: f64,
        form: ConstraintForm,
    ) -> T {
        let margin = self.buffer + vehicle_radius;
        let squared = form == ConstraintForm::Squared;
        match &self.geom {
            Geom::Circle { center, radius } => {
                circle_constraint(r, *center, *radius + margin, form)
            }
            Geom::Capsule { a, b, radius } => {
                let q = closest_on_segment_t(r, *a, *b);
                let d = [r[0] - q[0], r[1] - q[1]];
                let d2 = d[0] * d[0] + d[1] * d[1];
                let m = *radius + margin;
                if squared { -d2 + m * m } else { -d2.sqrt() + m }
            }
            Geom::Polygon {
                vertices, normals, ..
            } => {
                let sd = match self.polygon_query([r[0].re(), r[1].re()]).0 {
                    PolyFeature::Edge(i) => {
                        let (n, a) = (normals[i], vertices[i]);
                        (r[0] - a[0]) * n[0] + (r[1] - a[1]) * n[1]
                    }
                    PolyFeature::Vertex(i) => {
                        let v = vertices[i];
                        let d = [r[0] - v[0], r[1] - v[1]];
                        (d[0] * d[0] + d[1] * d[1]).sqrt()
                    }
                };
                -sd + margin
            }
        }
    }

    /// Nearest feature and signed distance of a polygon.
    ///
    /// Outside, parry's projection (GJK) gives the exact closest point. Inside,
    /// parry's EPA projection is only approximate for polygons with many vertices
    /// (0.52 instead of 0.60 for a point inside a 256-gon), so the depth comes
    /// exactly from the edge half-planes: `sd = max_i n_iᵀ(r − a_i)`.
    fn polygon_query(&self, p: [f64; 2]) -> (PolyFeature, SignedDistance) {
        let Geom::Polygon {
            poly,
            vertices,
            normals,
        } = &self.geom
        else {
            unreachable!("polygon_query on a non-polygon")
        };
        let proj = poly.project_local_point(to_parry(p), false);
        let c = from_parry(proj.point);
        let d = sub(p, c);
        let dist = norm(d);
        if !proj.is_inside && dist > 0.0 {
            let sd = SignedDistance {
                value: dist,
                gradient: [d[0] / dist, d[1] / dist],
                closest: c,
            };
            // In a vertex's Voronoi region the closest point is that vertex.
            let (iv, dv) = vertices
                .iter()
                .enumerate()
                .map(|(i, v)| (i, norm(sub(c, *v))))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::INFINITY));
            if dv <= 1e-9 * (1.0 + dist) {
                return (PolyFeature::Vertex(iv), sd);
            }
            let i = (0..normals.len())
                .min_by(|&i, &j| {
                    let (ei, ej) = (
                        dot(normals[i], sub(c, vertices[i])),
                        dot(normals[j], sub(c, vertices[j])),
                    );
                    ei.abs().total_cmp(&ej.abs())
                })
                .unwrap_or(0);
            return (PolyFeature::Edge(i), sd);
        }
        let edge_value = |i: usize| dot(normals[i], sub(p, vertices[i]));
        let i = (0..normals.len())
            .max_by(|&i, &j| edge_value(i).total_cmp(&edge_value(j)))
            .unwrap_or(0);
        let (e, n) = (edge_value(i), normals[i]);
        let sd = SignedDistance {
            value: e,
            gradient: n,
            closest: [p[0] - e * n[0], p[1] - e * n[1]],
        };
        (PolyFeature::Edge(i), sd)
    }
}

/// The circle constraint in generic scalars: `(R + margin)² − ‖r − c‖²` (squared
/// form, the default) or `R + margin − ‖r − c‖` (signed distance). `radius` is the
/// total keep-out radius (shape radius + buffer + vehicle radius).
pub fn circle_constraint<T: DualNum<Primitive = f64> + Copy>(
    r: [T; 2],
    center: [f64; 2],
    radius: f64,
    form: ConstraintForm,
) -> T {
    let d = [r[0] - center[0], r[1] - center[1]];
    let d2 = d[0] * d[0] + d[1] * d[1];
    match form {
        ConstraintForm::Squared => -d2 + radius * radius,
        ConstraintForm::SignedDistance => -d2.sqrt() + radius,
    }
}

impl TryFrom<ObstacleSpec> for Obstacle {
    type Error = GeometryError;
    fn try_from(spec: ObstacleSpec) -> Result<Self, GeometryError> {
        Self::new(spec)
    }
}

impl From<Obstacle> for ObstacleSpec {
    fn from(o: Obstacle) -> Self {
        ObstacleSpec {
            shape: o.shape(),
            buffer: o.buffer,
        }
    }
}

fn round_sd(p: [f64; 2], core: [f64; 2], radius: f64) -> SignedDistance {
    let d = sub(p, core);
    let dist = norm(d);
    let n = if dist > 0.0 {
        [d[0] / dist, d[1] / dist]
    } else {
        [1.0, 0.0]
    };
    SignedDistance {
        value: dist - radius,
        gradient: n,
        closest: [core[0] + radius * n[0], core[1] + radius * n[1]],
    }
}

fn closest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    if l2 == 0.0 {
        return a;
    }
    let s = (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0);
    [a[0] + s * ab[0], a[1] + s * ab[1]]
}

/// The closest point in generic scalars; the clamping is decided on the real part
/// (an end point is a constant, the interior point moves with `r`).
fn closest_on_segment_t<T: DualNum<Primitive = f64> + Copy>(
    r: [T; 2],
    a: [f64; 2],
    b: [f64; 2],
) -> [T; 2] {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let s = if l2 > 0.0 {
        ((r[0] - a[0]) * ab[0] + (r[1] - a[1]) * ab[1]) / l2
    } else {
        T::from(0.0)
    };
    if s.re() <= 0.0 {
        [T::from(a[0]), T::from(a[1])]
    } else if s.re() >= 1.0 {
        [T::from(b[0]), T::from(b[1])]
    } else {
        [s * ab[0] + a[0], s * ab[1] + a[1]]
    }
}

fn polygon_geom(mut vertices: Vec<[f64; 2]>) -> Result<Geom, GeometryError> {
    let n = vertices.len();
    if n < 3 {
        return Err(GeometryError::TooFewVertices { count: n });
    }
    for (i, v) in vertices.iter().enumerate() {
        check_point(&format!("vertices[{i}]"), *v)?;
    }
    let extent = vertices
        .iter()
        .fold(0.0_f64, |m, v| m.max(norm(sub(*v, vertices[0]))));
    let tol = 1e-12 * extent * extent;
    let area2: f64 = (0..n)
        .map(|i| cross(vertices[i], vertices[(i + 1) % n]))
        .sum();
    if area2.abs() <= tol {
        return Err(GeometryError::Degenerate { index: 0 });
    }
    let ccw = area2 > 0.0;
    // Index in the caller's order, whichever way we store the polygon.
    let given = |i: usize| if ccw { i } else { n - 1 - i };
    if !ccw {
        vertices.reverse();
    }
    let mut turning = 0.0;
    for i in 0..n {
        let prev = vertices[(i + n - 1) % n];
        let (v, next) = (vertices[i], vertices[(i + 1) % n]);
        let (e0, e1) = (sub(v, prev), sub(next, v));
        let c = cross(e0, e1);
        if c.abs() <= tol || norm(e0) == 0.0 || norm(e1) == 0.0 {
            return Err(GeometryError::Degenerate { index: given(i) });
        }
        if c < 0.0 {
            return Err(GeometryError::NonConvex { index: given(i) });
        }
        turning += c.atan2(dot(e0, e1));
    }
    // All left turns but winding twice or more (a pentagram) is not convex either.
    if (turning - std::f64::consts::TAU).abs() > 1e-6 {
        return Err(GeometryError::NonConvex { index: given(0) });
    }
    let normals: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let e = sub(vertices[(i + 1) % n], vertices[i]);
            let l = norm(e);
            [e[1] / l, -e[0] / l]
        })
        .collect();
    let poly = ConvexPolygon::from_convex_polyline_unmodified(
        vertices.iter().copied().map(to_parry).collect(),
    )
    .ok_or(GeometryError::Degenerate { index: 0 })?;
    Ok(Geom::Polygon {
        poly,
        vertices,
        normals,
    })
}

/// A validated set of obstacles and the radius of the vehicle that must avoid them.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(try_from = "ObstaclesSpec", into = "ObstaclesSpec")]
pub struct Obstacles {
    obstacles: Vec<Obstacle>,
    vehicle_radius: f64,
}

#[derive(Serialize, Deserialize)]
struct ObstaclesSpec {
    obstacles: Vec<Obstacle>,
    #[serde(default)]
    vehicle_radius: f64,
}

impl TryFrom<ObstaclesSpec> for Obstacles {
    type Error = GeometryError;
    fn try_from(s: ObstaclesSpec) -> Result<Self, GeometryError> {
        Self::new(s.obstacles, s.vehicle_radius)
    }
}

impl From<Obstacles> for ObstaclesSpec {
    fn from(o: Obstacles) -> Self {
        ObstaclesSpec {
            obstacles: o.obstacles,
            vehicle_radius: o.vehicle_radius,
        }
    }
}

impl Obstacles {
    /// Obstacles avoided by a disc-shaped vehicle of radius `vehicle_radius` (0 for a point).
    ///
    /// # Errors
    ///
    /// [`GeometryError::NonFinite`] / [`GeometryError::OutOfRange`] for a NaN or
    /// negative `vehicle_radius`.
    pub fn new(obstacles: Vec<Obstacle>, vehicle_radius: f64) -> Result<Self, GeometryError> {
        check_non_negative("vehicle_radius", vehicle_radius)?;
        Ok(Self {
            obstacles,
            vehicle_radius,
        })
    }

    /// The obstacles.
    pub fn as_slice(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.obstacles.len()
    }

    /// Whether there are no obstacles.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
    }

    /// The vehicle radius (added to every buffer).
    pub fn vehicle_radius(&self) -> f64 {
        self.vehicle_radius
    }

    /// Clearance of the vehicle at `p` from obstacle `j` (negative: penetration).
    ///
    /// # Panics
    ///
    /// If `j >= self.len()`.
    pub fn clearance(&self, j: usize, p: [f64; 2]) -> f64 {
        self.obstacles[j].clearance(p, self.vehicle_radius)
    }

    /// The first obstacle the vehicle at `p` penetrates, if any (for validating a
    /// start or goal).
    pub fn first_containing(&self, p: [f64; 2]) -> Option<usize> {
        self.obstacles
            .iter()
            .position(|o| o.contains(p, self.vehicle_radius))
    }

    /// Number of constraints for `nodes` points: one per node per obstacle.
    pub fn num_constraints(&self, nodes: usize) -> usize {
        nodes * self.obstacles.len()
    }

    /// Evaluates `g(r_k) ≤ 0` for every node `k` and obstacle `j` into
    /// `g[k * len + j]`, and optionally its gradient w.r.t. `r_k` into
    /// `grad[k * len + j]` (each constraint depends on its own node's point only,
    /// so the Jacobian pattern is fixed: two entries per row).
    ///
    /// # Panics
    ///
    /// If `g` (or `grad`) does not have length `points.len() * self.len()`.
    #[track_caller]
    pub fn constraints(
        &self,
        points: &[[f64; 2]],
        form: ConstraintForm,
        g: &mut [f64],
        mut grad: Option<&mut [[f64; 2]]>,
    ) {
        let m = self.num_constraints(points.len());
        assert_eq!(g.len(), m, "g must have one entry per node and obstacle");
        if let Some(grad) = grad.as_deref() {
            assert_eq!(
                grad.len(),
                m,
                "grad must have one entry per node and obstacle"
            );
        }
        let nobs = self.obstacles.len();
        for (k, p) in points.iter().enumerate() {
            for (j, o) in self.obstacles.iter().enumerate() {
                let (v, dv) = o.constraint_with_gradient(*p, self.vehicle_radius, form);
                g[k * nobs + j] = v;
                if let Some(grad) = grad.as_deref_mut() {
                    grad[k * nobs + j] = dv;
                }
            }
        }
    }

    /// Generic-scalar constraints `g(r) ≤ 0` of one point against every obstacle,
    /// written into `out[j]` (see [`Obstacle::constraint`]).
    ///
    /// # Panics
    ///
    /// If `out.len() != self.len()`.
    #[track_caller]
    pub fn constraints_generic<T: DualNum<Primitive = f64> + Copy>(
        &self,
        r: [T; 2],
        form: ConstraintForm,
        out: &mut [T],
    ) {
        assert_eq!(
            out.len(),
            self.obstacles.len(),
            "out must have one entry per obstacle"
        );
        for (o, g) in self.obstacles.iter().zip(out) {
            *g = o.constraint(r, self.vehicle_radius, form);
        }
    }
}

pub(super) fn finite_or(field: &'static str, v: f64) -> Result<(), GeometryError> {
    check_finite(|| field.to_owned(), v)
}

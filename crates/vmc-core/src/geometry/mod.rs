//! Obstacles, signed distances and dense collision checks (parry2d-f64).
//!
//! Trajectory problems keep a vehicle — a point, or a disc of radius `rho` — out
//! of a set of obstacles. The dissertation states every obstacle as a keep-out
//! circle, e.g. Sec. 8.2's (C1) `(x − 5)² + (y − 5)² = 4`, imposed at every node
//! `r_k` as
//!
//! ```text
//! (r_k − c)ᵀ (r_k − c) ≥ (R + b)²                                  (squared form)
//! ```
//!
//! This module generalizes that to circles, convex polygons and capsules, each
//! with a buffer `b` (keep-out margin) that the vehicle radius adds to. With the
//! signed distance `sd(r)` of a point to the shape (negative inside), the NLP
//! constraint per obstacle per node is
//!
//! ```text
//! g(r) = b + rho − sd(r) ≤ 0                                (signed-distance form)
//! ```
//!
//! See [`ConstraintForm`] for which form is used and why.
//!
//! A [`MovingDisc`] is a time-varying keep-out disc (another vehicle's planned
//! trajectory); its constraint depends on the node time, hence on a free `t_f`.
//!
//! # Smoothness
//!
//! - Circles: `sd` is smooth except at the center; the squared form is a quadratic,
//!   smooth everywhere (including the center, where `sd` has no gradient).
//! - Capsules: `sd` is C¹ outside the core segment (the curvature jumps where the
//!   closest point switches from an end cap to the side); the squared form is C¹.
//! - Convex polygons: outside, `sd` is the distance to a convex set, which is C¹: its
//!   gradient `(r − c)/‖r − c‖` (`c` the closest boundary point) is continuous, but
//!   the Hessian jumps on the rays that bound each vertex's Voronoi region (zero
//!   curvature next to an edge, `1/‖r − v‖` next to a vertex). Inside, `sd` is the
//!   largest of the edge functions `n_iᵀ(r − a_i)` and has a kink on the medial axis
//!   (where two edges are equally near). Inside points are infeasible, so an SQP only
//!   meets that kink while restoring feasibility.
//!
//! # Types
//!
//! Points are `[f64; 2]` in the public API; parry's glam vectors appear only in
//! the private conversion functions `to_parry` / `from_parry`.
//!
//! # Example
//!
//! ```
//! use vmc_core::geometry::{ConstraintForm, Obstacle, Obstacles};
//!
//! let c1 = Obstacle::circle([5.0, 5.0], 2.0, 0.0)?;
//! let obstacles = Obstacles::new(vec![c1], 0.0)?;
//! // one constraint g <= 0 per node and obstacle, with its gradient
//! let nodes = [[1.0, 1.0], [5.0, 5.0]];
//! let mut g = [0.0; 2];
//! let mut grad = [[0.0; 2]; 2];
//! obstacles.constraints(&nodes, ConstraintForm::SignedDistance, &mut g, Some(&mut grad));
//! assert!(g[0] < 0.0 && g[1] > 0.0);
//! // dense check of a finished path (straight line through C1)
//! let check = obstacles.check_path(0.0, 1.0, 1000, |t| [1.0 + 8.0 * t, 1.0 + 8.0 * t])?;
//! assert!((check.worst.unwrap().depth - 2.0).abs() < 1e-9);
//! # Ok::<(), vmc_core::geometry::GeometryError>(())
//! ```

mod check;
mod moving;
mod shape;

pub use check::{MIN_DENSE_SAMPLES, ObstacleClearance, PassSide, PathCheck, Penetration};
pub use moving::{
    MovingClearance, MovingDisc, MovingDiscSpec, check_moving_nodes, check_moving_path,
    moving_disc_constraints,
};
pub use shape::{
    ConstraintForm, Obstacle, ObstacleSpec, Obstacles, Shape, SignedDistance, circle_constraint,
};

use parry2d_f64::math::Vector;
use thiserror::Error;

/// Errors from building obstacles or checking paths; each names the offending field.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum GeometryError {
    /// A number is NaN or infinite.
    #[error("{field} must be finite (got {value})")]
    NonFinite {
        /// The field, e.g. `vertices[2]` or `buffer`.
        field: String,
        /// The value found.
        value: f64,
    },
    /// A radius, buffer or other length is negative (or not positive where it must be).
    #[error("{field} must be {requirement} (got {value})")]
    OutOfRange {
        /// The field, e.g. `radius`.
        field: String,
        /// What was required, e.g. `non-negative`.
        requirement: &'static str,
        /// The value found.
        value: f64,
    },
    /// A polygon has fewer than three vertices.
    #[error("vertices: a polygon needs at least 3 vertices (got {count})")]
    TooFewVertices {
        /// Number of vertices given.
        count: usize,
    },
    /// The polygon turns the wrong way at a vertex, or winds more than once.
    #[error("vertices: the polygon is not convex at vertex {index}")]
    NonConvex {
        /// Index of the offending vertex (in the order given).
        index: usize,
    },
    /// Repeated or collinear consecutive vertices, or zero area.
    #[error(
        "vertices: the polygon is degenerate at vertex {index} (repeated or collinear vertices)"
    )]
    Degenerate {
        /// Index of the offending vertex (in the order given).
        index: usize,
    },
    /// A dense check was given too few samples.
    #[error("{field}: a dense check needs at least {min} samples (got {got})")]
    TooFewSamples {
        /// The field, `samples` or `points`.
        field: &'static str,
        /// The minimum.
        min: usize,
        /// The number given.
        got: usize,
    },
    /// Two inputs that must have the same length do not.
    #[error("{field}: expected length {expected} (got {got})")]
    LengthMismatch {
        /// The field whose length is wrong.
        field: &'static str,
        /// The expected length.
        expected: usize,
        /// The length given.
        got: usize,
    },
}

/// The single conversion point from our `[f64; 2]` points to parry's vectors.
#[inline]
fn to_parry(p: [f64; 2]) -> Vector {
    Vector::new(p[0], p[1])
}

/// The single conversion point from parry's vectors back to `[f64; 2]`.
#[inline]
fn from_parry(v: Vector) -> [f64; 2] {
    [v.x, v.y]
}

fn check_finite(field: impl FnOnce() -> String, value: f64) -> Result<(), GeometryError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(GeometryError::NonFinite {
            field: field(),
            value,
        })
    }
}

fn check_point(field: &str, p: [f64; 2]) -> Result<(), GeometryError> {
    for (i, v) in p.into_iter().enumerate() {
        check_finite(|| format!("{field}[{i}]"), v)?;
    }
    Ok(())
}

fn check_non_negative(field: &str, value: f64) -> Result<(), GeometryError> {
    check_finite(|| field.to_owned(), value)?;
    if value < 0.0 {
        return Err(GeometryError::OutOfRange {
            field: field.to_owned(),
            requirement: "non-negative",
            value,
        });
    }
    Ok(())
}

#[inline]
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
/// `|a|`: the plain formula where the squares neither overflow nor
/// underflow, `hypot` (several times slower; a dense check's clearances spent
/// a third of their time in it) elsewhere.
fn norm(a: [f64; 2]) -> f64 {
    let m = a[0].abs().max(a[1].abs());
    if m > 1e-150 && m < 1e150 {
        (a[0] * a[0] + a[1] * a[1]).sqrt()
    } else {
        a[0].hypot(a[1])
    }
}

#[cfg(test)]
mod tests;

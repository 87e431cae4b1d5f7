//! Global routes: the shortest paths from a start to a goal around the
//! inflated obstacles, one per homotopy class, shortest first.
//!
//! Obstacle problems have one local minimum per way around the obstacles
//! (which side of each), and a local solver started on the wrong side, or
//! on the straight line through an obstacle's center, stays there. Before
//! any local solve, this module finds the globally shortest paths in the
//! plane minus the keep-out regions, each in its own class: they are the
//! initial guesses of every method and the candidates of a multistart
//! (see [`crate::transcribe::Guess::Route`]).
//!
//! # Method
//!
//! Every keep-out region (shape + buffer + vehicle radius, [`crate::geometry`])
//! is a convex *body*: the convex hull of a few core points, grown by a
//! radius `R` (a circle is one point, a capsule two, a convex polygon its
//! vertices with `R` its buffer plus the vehicle radius). The boundary of a
//! body is made of arcs of the discs of radius `R` around its core points and
//! of segments tangent to two of them, so a shortest path around bodies
//! consists of segments tangent to these discs and arcs along them (the
//! *tangent visibility graph*, Latombe, *Robot Motion Planning*, 1991,
//! Ch. 4; Liu and Arimoto, "Path planning using a tangent graph for mobile
//! robots among polygonal and curved obstacles", IJRR 11(4), 1992). The
//! graph's nodes are the tangent points of the collision-free bitangents
//! between every two discs and of the tangents from the start and the goal;
//! its edges are those segments and the collision-free arcs between
//! neighbouring tangent points on a disc. Overlapping bodies need nothing
//! special: a bitangent or an arc that enters another body is not an edge.
//!
//! Classes are told apart by the H-signature (Bhattacharya, Likhachev and
//! Kumar, "Topological constraints in search-based robot path planning",
//! Autonomous Robots 33(3), 2012): a ray leaves each body's reference point
//! ([`crate::geometry::Obstacle::center`]) on the left of the start→goal
//! line, and a path's signature counts its signed crossings of each ray.
//! Passing left of a body crosses its ray once, passing right does not; two
//! paths with the same ends and different signatures cannot be deformed into
//! each other without entering an obstacle. An A* search over (node,
//! signature) pairs returns the shortest path of each signature in order of
//! length, so the `k` best routes come out of one search.
//!
//! Each body is grown by a small [`RouteOptions::clearance`] so that a route
//! (and a guess built from it) keeps clear of the keep-out instead of
//! grazing it; [`Route::lower_bound`] is a lower bound on the length of any
//! path in the route's class around the keep-outs proper.
//!
//! # Example
//!
//! ```
//! use vmc_core::geometry::{Obstacle, Obstacles};
//! use vmc_core::route::{RouteOptions, routes};
//!
//! // a unit disc between the start and the goal: two routes, mirror images
//! let obstacles = Obstacles::new(vec![Obstacle::circle([0.0, 0.0], 1.0, 0.0)?], 0.0)?;
//! let options = RouteOptions { clearance: 0.0, ..RouteOptions::default() };
//! let found = routes(&obstacles, [-3.0, 0.0], [3.0, 0.0], 4, &options);
//! assert_eq!(found.len(), 2);
//! // tangent, arc, tangent: 2 sqrt(8) + 2 (pi/2 - acos(1/3))
//! let exact = 2.0 * 8f64.sqrt() + 2.0 * (std::f64::consts::FRAC_PI_2 - (1.0f64 / 3.0).acos());
//! assert!((found[0].length - exact).abs() < 1e-9);
//! assert!((found[1].length - exact).abs() < 1e-9);
//! # Ok::<(), vmc_core::geometry::GeometryError>(())
//! ```

mod graph;
mod path;
mod search;

#[cfg(test)]
mod tests;

pub use path::{Piece, Route};

use serde::{Deserialize, Serialize};

use crate::geometry::Obstacles;

/// Settings of [`routes`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RouteOptions {
    /// Extra growth of each keep-out, relative to its depth
    /// ([`crate::geometry::Obstacle::depth`]), so that a route keeps clear of
    /// it. Default 0.02 (2 %).
    pub clearance: f64,
    /// Search states expanded before the search gives up on finding more
    /// routes (it returns those found). Default 200 000.
    pub max_expansions: usize,
}

impl Default for RouteOptions {
    fn default() -> Self {
        Self {
            clearance: 0.02,
            max_expansions: 200_000,
        }
    }
}

/// The `k` shortest routes from `start` to `goal` around `obstacles`, one per
/// homotopy class, shortest first.
///
/// The straight segment is the only route when nothing blocks it. An
/// obstacle whose keep-out contains the start or the goal is left out of
/// the search (a vehicle standing in a keep-out may leave it). The result is
/// empty if no route exists (the goal walled in), if `k == 0`, or if a
/// coordinate is not finite.
pub fn routes(
    obstacles: &Obstacles,
    start: [f64; 2],
    goal: [f64; 2],
    k: usize,
    options: &RouteOptions,
) -> Vec<Route> {
    if k == 0 || !start.iter().chain(&goal).all(|v| v.is_finite()) {
        return Vec::new();
    }
    let clearance = if options.clearance.is_finite() {
        options.clearance.max(0.0)
    } else {
        0.0
    };
    let bodies = graph::bodies(obstacles, start, goal, clearance);
    let g = graph::TangentGraph::new(&bodies, start, goal);
    search::k_shortest(&g, &bodies, obstacles.len(), k, options.max_expansions)
}

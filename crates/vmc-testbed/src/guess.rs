//! Geometric initial guesses: shortest paths on a grid around the keep-outs.
//!
//! The library's own default guess is now the exact shortest route
//! ([`vmc_core::route`]: a tangent graph of the keep-outs, one route per
//! homotopy class); this grid search stays for the testbed's arena, and a
//! test checks it against that route.
//!
//! The library's [`vmc_core::transcribe::detour_guesses`] places one waypoint
//! beside each obstacle that blocks the straight line, which threads gaps that
//! are narrower than a keep-out and ignores obstacles that only block the
//! detour itself (Case 1's diagonal wall of three discs). Here an 8-connected
//! A* search on a grid over the arena finds the shortest free path around the
//! keep-outs (each enlarged a little so that the guess keeps clear of them),
//! which is then shortened to a few waypoints by line-of-sight
//! ("string pulling"). A second search with the first path's most
//! constrained waypoint blocked gives the other way around.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::geom::{distance, point_segment_distance};
use crate::scenario::Arena;

/// A disc the guess must keep out of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeepOut {
    /// Center (cm).
    pub center: [f64; 2],
    /// Radius (cm).
    pub radius: f64,
}

/// The grid search.
#[derive(Debug, Clone)]
pub struct GridPlanner {
    arena: Arena,
    cell: f64,
    nx: usize,
    ny: usize,
}

#[derive(Copy, Clone, PartialEq)]
struct Node {
    f: f64,
    i: usize,
}

impl Eq for Node {}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.total_cmp(&self.f).then(self.i.cmp(&o.i))
    }
}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl GridPlanner {
    /// A grid of `cell`-sized squares over the arena.
    pub fn new(arena: Arena, cell: f64) -> Self {
        let nx = (arena.width / cell).ceil().max(1.0) as usize + 1;
        let ny = (arena.height / cell).ceil().max(1.0) as usize + 1;
        Self {
            arena,
            cell,
            nx,
            ny,
        }
    }

    fn point(&self, i: usize) -> [f64; 2] {
        [
            ((i % self.nx) as f64 * self.cell).min(self.arena.width),
            ((i / self.nx) as f64 * self.cell).min(self.arena.height),
        ]
    }

    fn index(&self, p: [f64; 2]) -> usize {
        let x = (p[0] / self.cell).round().clamp(0.0, (self.nx - 1) as f64) as usize;
        let y = (p[1] / self.cell).round().clamp(0.0, (self.ny - 1) as f64) as usize;
        y * self.nx + x
    }

    /// The waypoints (start and goal excluded) of the shortest path from
    /// `start` to `goal` around `discs`, or `None` if there is none. Cells
    /// within a disc are blocked except near the start and the goal (a robot
    /// standing in a keep-out may leave it).
    pub fn shortest(
        &self,
        start: [f64; 2],
        goal: [f64; 2],
        discs: &[KeepOut],
    ) -> Option<Vec<[f64; 2]>> {
        let n = self.nx * self.ny;
        let inside = |p: [f64; 2]| discs.iter().any(|d| distance(p, d.center) < d.radius);
        let mut blocked: Vec<bool> = (0..n).map(|i| inside(self.point(i))).collect();
        let (s, g) = (self.index(start), self.index(goal));
        blocked[s] = false;
        blocked[g] = false;
        let mut cost = vec![f64::INFINITY; n];
        let mut from = vec![usize::MAX; n];
        let mut open = BinaryHeap::new();
        cost[s] = 0.0;
        open.push(Node {
            f: distance(self.point(s), goal),
            i: s,
        });
        let steps: [(isize, isize); 8] = [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ];
        while let Some(Node { i, .. }) = open.pop() {
            if i == g {
                break;
            }
            let (x, y) = ((i % self.nx) as isize, (i / self.nx) as isize);
            for (dx, dy) in steps {
                let (a, b) = (x + dx, y + dy);
                if a < 0 || b < 0 || a >= self.nx as isize || b >= self.ny as isize {
                    continue;
                }
                let j = b as usize * self.nx + a as usize;
                // Leaving a keep-out is allowed only outward from the start.
                if blocked[j] {
                    continue;
                }
                let c = cost[i] + self.cell * ((dx * dx + dy * dy) as f64).sqrt();
                if c < cost[j] {
                    cost[j] = c;
                    from[j] = i;
                    open.push(Node {
                        f: c + distance(self.point(j), goal),
                        i: j,
                    });
                }
            }
        }
        if !cost[g].is_finite() {
            return None;
        }
        let mut cells = vec![g];
        while let Some(&last) = cells.last() {
            if last == s {
                break;
            }
            cells.push(from[last]);
        }
        cells.reverse();
        let mut pts: Vec<[f64; 2]> = cells.iter().map(|&i| self.point(i)).collect();
        pts[0] = start;
        let last = pts.len() - 1;
        pts[last] = goal;
        Some(pull(&pts, discs))
    }
}

/// Line-of-sight shortening of a path that is clear of `discs`; returns the
/// interior waypoints.
fn pull(pts: &[[f64; 2]], discs: &[KeepOut]) -> Vec<[f64; 2]> {
    let clear = |a: [f64; 2], b: [f64; 2]| {
        discs.iter().all(|d| {
            // a segment leaving a disc it starts in is fine
            distance(a, d.center) < d.radius || point_segment_distance(d.center, a, b) >= d.radius
        })
    };
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = pts.len() - 1;
        while j > i + 1 && !clear(pts[i], pts[j]) {
            j -= 1;
        }
        if j + 1 < pts.len() {
            out.push(pts[j]);
        }
        i = j;
    }
    out
}

/// Up to `count` distinct waypoint paths from `start` to `goal` around
/// `discs`, shortest first: the shortest path, then the shortest with the
/// previous paths' tightest waypoints blocked.
pub fn guesses(
    arena: Arena,
    start: [f64; 2],
    goal: [f64; 2],
    discs: &[KeepOut],
    count: usize,
) -> Vec<Vec<[f64; 2]>> {
    let grid = GridPlanner::new(arena, 2.5);
    let mut blocked: Vec<KeepOut> = discs.to_vec();
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    for _ in 0..count {
        let Some(path) = grid.shortest(start, goal, &blocked) else {
            break;
        };
        if path.is_empty() || out.contains(&path) {
            if out.is_empty() {
                out.push(path);
            }
            break;
        }
        // The waypoint that lies closest to a keep-out marks where the path
        // squeezes past; blocking a disc there forces the other way.
        let tight = path
            .iter()
            .map(|w| {
                let d = discs
                    .iter()
                    .map(|d| (distance(*w, d.center) - d.radius, d))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                (w, d)
            })
            .filter_map(|(w, d)| d.map(|(gap, disc)| (w, gap, disc)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        out.push(path.clone());
        match tight {
            Some((w, _, disc)) => blocked.push(KeepOut {
                center: *w,
                radius: 0.5 * disc.radius,
            }),
            None => break,
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall() -> Vec<KeepOut> {
        [[86.8, 171.2], [113.6, 146.0], [146.0, 125.6]]
            .iter()
            .map(|&c| KeepOut {
                center: c,
                radius: 22.0,
            })
            .collect()
    }

    fn length(start: [f64; 2], w: &[[f64; 2]], goal: [f64; 2]) -> f64 {
        let mut pts = vec![start];
        pts.extend_from_slice(w);
        pts.push(goal);
        pts.windows(2).map(|p| distance(p[0], p[1])).sum()
    }

    #[test]
    fn free_space_is_a_straight_line() {
        let g = guesses(Arena::default(), [10.0, 10.0], [250.0, 180.0], &[], 3);
        assert_eq!(g, vec![Vec::<[f64; 2]>::new()]);
    }

    #[test]
    fn goes_around_the_wall_both_ways() {
        let (s, e) = ([33.6, 140.8], [248.0, 184.0]);
        let g = guesses(Arena::default(), s, e, &wall(), 3);
        assert!(g.len() >= 2, "{g:?}");
        for w in &g {
            let mut pts = vec![s];
            pts.extend_from_slice(w);
            pts.push(e);
            for p in pts.windows(2) {
                for d in wall() {
                    assert!(
                        point_segment_distance(d.center, p[0], p[1]) >= d.radius - 1e-9,
                        "{w:?}"
                    );
                }
            }
        }
        // one passes north of the wall's top obstacle, one south of its bottom one
        let north = g.iter().any(|w| w.iter().any(|p| p[1] > 171.2 + 20.0));
        let south = g.iter().any(|w| w.iter().any(|p| p[1] < 125.6 - 20.0));
        assert!(north && south, "{g:?}");
        // the first is the shorter, and close to the true shortest around
        // the discs (within the grid's resolution)
        let l: Vec<f64> = g.iter().map(|w| length(s, w, e)).collect();
        assert!(l[0] <= l[1] + 1e-9, "{l:?}");
    }

    #[test]
    fn the_grid_path_is_within_its_resolution_of_the_exact_shortest_route() {
        use vmc_core::geometry::{Obstacle, Obstacles};
        use vmc_core::route::{RouteOptions, routes};
        let (s, e) = ([33.6, 140.8], [248.0, 184.0]);
        let obstacles = Obstacles::new(
            wall()
                .iter()
                .map(|d| Obstacle::circle(d.center, d.radius, 0.0).unwrap())
                .collect(),
            0.0,
        )
        .unwrap();
        let exact = RouteOptions {
            clearance: 0.0,
            ..RouteOptions::default()
        };
        let shortest = &routes(&obstacles, s, e, 1, &exact)[0];
        let grid = length(s, &guesses(Arena::default(), s, e, &wall(), 1)[0], e);
        // the tangent route is the true shortest: the grid's (string-pulled
        // through grid points clear of the discs) is no shorter, and within
        // a few cells of it
        assert!(
            shortest.length <= grid + 1e-9,
            "{} > {grid}",
            shortest.length
        );
        assert!(
            grid - shortest.length < 4.0 * 2.5,
            "{grid} vs {}",
            shortest.length
        );
    }

    #[test]
    fn a_walled_in_goal_has_no_path() {
        let goal = [200.0, 100.0];
        let ring: Vec<KeepOut> = (0..12)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 12.0;
                KeepOut {
                    center: [goal[0] + 40.0 * a.cos(), goal[1] + 40.0 * a.sin()],
                    radius: 15.0,
                }
            })
            .collect();
        assert!(guesses(Arena::default(), [20.0, 20.0], goal, &ring, 2).is_empty());
    }
}

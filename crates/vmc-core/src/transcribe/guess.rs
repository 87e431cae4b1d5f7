//! Initial trajectories from global routes: the default guess of every
//! method and the candidates of a multistart.
//!
//! A [`Route`] (or a user's waypoints, [`Guess::Waypoints`]) is a planar path;
//! a guess also needs a time law, states and controls. The path is
//! traversed at one constant speed: the largest the bounds allow along it
//! when `t_f` is free (so the final-time guess is the route's length over
//! the top speed, a sensible start for a minimum-time problem whatever the
//! problem's own `t_f` guess), the length over the interval when it is
//! fixed. States and controls come from the model's flat map with the
//! path's tangent and curvature, `ṙ = v t`, `r̈ = v² κ n`, so headings and
//! turn rates are those of the path (a route is tangent-continuous: its
//! segments are tangent to its arcs; waypoints get their corners rounded
//! first). The result is a sampled [`Guess::Trajectory`], which every
//! transcription fits in its own way (the baseline samples it at its
//! nodes, VMC and BVMC fit the prey and project the PCPs).

use super::{Guess, Trajectory, TranscribeError};
use crate::model::{Model, unwrap_angles};
use crate::problem::{Mayer, Problem};
use crate::route::{Piece, Route, RouteOptions, routes};

/// Samples of a route trajectory: enough that linear interpolation between
/// them stays within 1e-4 of the path on a quarter circle.
const SAMPLES: usize = 201;

/// A multistart candidate: a guess and, where known, a lower bound on the
/// cost of any solution from it (for a minimum-time problem, the route's
/// [`Route::lower_bound`] over the top speed).
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The starting trajectory.
    pub guess: Guess,
    /// A lower bound on the cost of the local minimum it leads to.
    pub lower_bound: Option<f64>,
}

/// The start and goal of a planar problem (the goal at the final-time
/// guess), or `None` if either is not fixed or the positions are not 2-D.
fn ends<M: Model>(problem: &Problem<M>) -> Option<([f64; 2], [f64; 2])> {
    let s = problem.initial().position.clone()?;
    let g = problem.final_position_at(problem.final_time().guess())?;
    (s.len() == 2 && g.len() == 2).then(|| ([s[0], s[1]], [g[0], g[1]]))
}

/// The `k` best routes of `problem` from its start to its goal, shortest
/// first (see [`crate::route`]); empty for a problem that is not planar with
/// a fixed start and goal.
pub fn problem_routes<M: Model>(problem: &Problem<M>, k: usize) -> Vec<Route> {
    match ends(problem) {
        Some((s, g)) => routes(problem.obstacles(), s, g, k, &RouteOptions::default()),
        None => Vec::new(),
    }
}

/// The `k` best routes of `problem` as multistart candidates, shortest
/// first. Where nothing blocks the straight line (no obstacle in the way, or
/// a problem that is not planar) the one candidate is
/// [`Guess::StraightLine`].
pub fn route_candidates<M: Model>(problem: &Problem<M>, k: usize) -> Vec<Candidate> {
    let found = problem_routes(problem, k.max(1));
    let straight = found.first().is_none_or(|r| r.pieces.len() == 1);
    if straight {
        return vec![Candidate {
            guess: Guess::StraightLine,
            lower_bound: None,
        }];
    }
    let max_speed = if minimum_time(problem) {
        line_speed(problem)
    } else {
        None
    };
    found
        .iter()
        .map(|r| Candidate {
            guess: route_trajectory(problem, r),
            lower_bound: max_speed.map(|v| r.lower_bound / v),
        })
        .collect()
}

/// The guesses of [`route_candidates`].
pub fn route_guesses<M: Model>(problem: &Problem<M>, k: usize) -> Vec<Guess> {
    route_candidates(problem, k)
        .into_iter()
        .map(|c| c.guess)
        .collect()
}

/// Whether the cost is `t_f − t_0` alone (a route over the top speed bounds it).
fn minimum_time<M: Model>(problem: &Problem<M>) -> bool {
    let c = problem.cost();
    problem.final_time().is_free()
        && c.lagrange.is_empty()
        && c.mayer.len() == 1
        && matches!(c.mayer[0], Mayer::FinalTime)
}

/// Replaces [`Guess::Route`], [`Guess::RouteRank`] and [`Guess::Waypoints`]
/// by the sampled trajectory they stand for; every other guess is returned
/// as it is.
///
/// # Errors
///
/// [`TranscribeError::Guess`] for waypoints of the wrong dimension or not
/// finite, or a route rank past the problem's routes.
pub fn resolve_guess<M: Model>(
    problem: &Problem<M>,
    guess: &Guess,
) -> Result<Guess, TranscribeError> {
    match guess {
        Guess::Route => Ok(route_guesses(problem, 1)
            .into_iter()
            .next()
            .unwrap_or(Guess::StraightLine)),
        Guess::RouteRank(k) => {
            let mut found = route_guesses(problem, k.saturating_add(1));
            if *k < found.len() {
                Ok(found.swap_remove(*k))
            } else {
                Err(TranscribeError::Guess {
                    field: "route_rank".into(),
                    reason: format!(
                        "{k} is past the problem's routes around its obstacles \
                         (ranks 0 to {})",
                        found.len().saturating_sub(1)
                    ),
                })
            }
        }
        Guess::Waypoints(w) => {
            let n_a = problem.dims().n_a;
            for (i, p) in w.iter().enumerate() {
                if p.len() != n_a || p.iter().any(|v| !v.is_finite()) {
                    return Err(TranscribeError::Guess {
                        field: format!("waypoints[{i}]"),
                        reason: format!("must have {n_a} finite entries"),
                    });
                }
            }
            let Some((s, g)) = ends(problem) else {
                return Ok(Guess::Polyline(w.clone()));
            };
            let mut pts = vec![s];
            pts.extend(w.iter().map(|p| [p[0], p[1]]));
            pts.push(g);
            Ok(route_trajectory(problem, &rounded(&pts)))
        }
        other => Ok(other.clone()),
    }
}

/// The polyline `pts` with each interior corner rounded by a circular arc
/// tangent to both segments, a quarter of the shorter segment from the
/// corner (so that the arcs of neighbouring corners cannot overlap).
pub(crate) fn rounded(pts: &[[f64; 2]]) -> Route {
    let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
    let norm = |a: [f64; 2]| a[0].hypot(a[1]);
    // drop repeated points
    let mut p: Vec<[f64; 2]> = Vec::with_capacity(pts.len());
    for &q in pts {
        if p.last().is_none_or(|&l| norm(sub(q, l)) > 0.0) {
            p.push(q);
        }
    }
    let mut pieces = Vec::new();
    let mut at = p[0];
    for i in 1..p.len() {
        let (a, b) = (p[i - 1], p[i]);
        if i + 1 == p.len() {
            pieces.push(Piece::Line { from: at, to: b });
            break;
        }
        let c = p[i + 1];
        let (u, w) = (sub(b, a), sub(c, b));
        let (lu, lw) = (norm(u), norm(w));
        let (u, w) = ([u[0] / lu, u[1] / lu], [w[0] / lw, w[1] / lw]);
        let turn = (u[0] * w[1] - u[1] * w[0]).atan2(u[0] * w[0] + u[1] * w[1]);
        if turn.abs() < 1e-9 || turn.abs() > std::f64::consts::PI - 1e-6 {
            // straight on, or a reversal that no arc rounds
            pieces.push(Piece::Line { from: at, to: b });
            at = b;
            continue;
        }
        let d = 0.25 * lu.min(lw);
        let radius = d / (0.5 * turn.abs()).tan();
        let enter = [b[0] - d * u[0], b[1] - d * u[1]];
        let exit = [b[0] + d * w[0], b[1] + d * w[1]];
        pieces.push(Piece::Line {
            from: at,
            to: enter,
        });
        // the center is on the inside of the turn
        let s = turn.signum();
        let center = [enter[0] - s * radius * u[1], enter[1] + s * radius * u[0]];
        let start = (enter[1] - center[1]).atan2(enter[0] - center[0]);
        pieces.push(Piece::Arc {
            center,
            radius,
            start,
            sweep: turn,
        });
        at = exit;
    }
    let length = pieces.iter().map(Piece::length).sum();
    Route {
        pieces,
        length,
        lower_bound: 0.0,
        signature: Vec::new(),
    }
}

/// The route traversed at one constant speed, sampled as a
/// [`Guess::Trajectory`]: the top speed along it when `t_f` is free (the
/// problem's `t_f` guess where no bound limits the speed), the length over
/// the interval when `t_f` is fixed.
pub fn route_trajectory<M: Model>(problem: &Problem<M>, route: &Route) -> Guess {
    let dims = problem.dims();
    let t0 = problem.t0();
    let length = route.length;
    let tf = match problem.final_time() {
        ft if ft.is_free() => {
            let (lo, hi) = ft.bounds();
            let tf = match route_speed(problem, route) {
                Some(v) if length > 0.0 => t0 + length / v,
                _ => ft.guess(),
            };
            tf.clamp(lo.max(t0 + 1e-9 * (ft.guess() - t0).abs()), hi)
        }
        ft => ft.guess(),
    };
    let speed = if tf > t0 { length / (tf - t0) } else { 0.0 };
    let mut times = Vec::with_capacity(SAMPLES);
    let mut states = Vec::with_capacity(SAMPLES);
    let mut controls = Vec::with_capacity(SAMPLES);
    for i in 0..SAMPLES {
        let w = i as f64 / (SAMPLES - 1) as f64;
        let t = t0 + w * (tf - t0);
        let (x, u) = flat(problem, route, w * length, speed, t);
        times.push(t);
        states.push(x);
        controls.push(u);
    }
    if let Some(h) = problem.heading_state() {
        let mut theta: Vec<f64> = states.iter().map(|x| x[h]).collect();
        unwrap_angles(&mut theta);
        for (x, th) in states.iter_mut().zip(theta) {
            x[h] = th;
        }
    }
    debug_assert!(states.iter().all(|x| x.len() == dims.n_x));
    Guess::Trajectory(Trajectory {
        times,
        states,
        controls,
    })
}

/// States and controls at arc length `s` of `route` traversed at `speed`.
fn flat<M: Model>(
    problem: &Problem<M>,
    route: &Route,
    s: f64,
    speed: f64,
    t: f64,
) -> (Vec<f64>, Vec<f64>) {
    let dims = problem.dims();
    let p = route.at(s);
    let (tg, k) = (p.tangent, p.curvature);
    let rd = [speed * tg[0], speed * tg[1]];
    let a = speed * speed * k;
    let rdd = [-a * tg[1], a * tg[0]];
    let mut x = vec![0.0; dims.n_x];
    let mut u = vec![0.0; dims.n_u];
    problem
        .model()
        .flat_map(&p.position, &rd, &rdd, t, &mut x, &mut u);
    (x, u)
}

/// The states and controls at a speed, written into the caller's buffers.
type FlatAt<'a> = dyn Fn(f64, &mut [f64], &mut [f64]) + 'a;

/// The largest speed at which `at(speed)` (states and controls) stays
/// within the problem's bounds: a bracket found by doubling, then bisection
/// to 1e-9 relative; `None` if speeds beyond 1e12 are within them or not
/// even a crawl is (a start outside them).
fn largest_speed<M: Model>(problem: &Problem<M>, at: &FlatAt<'_>) -> Option<f64> {
    let dims = problem.dims();
    let (mut x, mut u) = (vec![0.0; dims.n_x], vec![0.0; dims.n_u]);
    let within = |v: &[f64], b: &[crate::model::Bound]| {
        v.iter()
            .zip(b)
            .all(|(v, b)| v.is_finite() && *v >= b.lower && *v <= b.upper)
    };
    let mut feasible = |v: f64| {
        at(v, &mut x, &mut u);
        within(&x, problem.state_bounds()) && within(&u, problem.control_bounds())
    };
    let (mut lo, mut hi) = (0.0, 1e-6);
    while feasible(hi) {
        lo = hi;
        hi *= 8.0;
        if hi > 1e12 {
            return None;
        }
    }
    while hi - lo > 1e-9 * hi {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo > 0.0).then_some(lo)
}

/// The largest speed the bounds allow on a straight line in any of 16
/// directions from the start: the top speed of a minimum-time lower bound.
fn line_speed<M: Model>(problem: &Problem<M>) -> Option<f64> {
    let start = problem.initial().position.clone()?;
    if start.len() != 2 {
        return None;
    }
    let t0 = problem.t0();
    let rdd = [0.0; 2];
    (0..16)
        .filter_map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 16.0;
            let dir = [a.cos(), a.sin()];
            largest_speed(problem, &|v, x, u| {
                let rd = [v * dir[0], v * dir[1]];
                problem.model().flat_map(&start, &rd, &rdd, t0, x, u);
            })
        })
        .reduce(f64::max)
}

/// The largest constant speed the bounds allow along `route` (at 17 points
/// of it, with their curvature); `None` if no bound limits it.
fn route_speed<M: Model>(problem: &Problem<M>, route: &Route) -> Option<f64> {
    let t0 = problem.t0();
    (0..=16)
        .filter_map(|i| {
            let p = route.at(route.length * i as f64 / 16.0);
            largest_speed(problem, &|v, x, u| {
                let rd = [v * p.tangent[0], v * p.tangent[1]];
                let a = v * v * p.curvature;
                let rdd = [-a * p.tangent[1], a * p.tangent[0]];
                problem.model().flat_map(&p.position, &rd, &rdd, t0, x, u);
            })
        })
        .reduce(f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::{ROBOT_V_MAX, RobotCase, robot};
    use crate::transcribe::{Bvmc, SolveOptions, solve};

    #[test]
    fn a_route_is_timed_at_the_top_speed_with_tangent_headings() {
        let p = robot(RobotCase::Three).unwrap();
        let route = &problem_routes(&p, 1)[0];
        let Guess::Trajectory(tr) = route_trajectory(&p, route) else {
            panic!("a trajectory")
        };
        // t_f = length / v_max, every sample at the top speed
        let tf = *tr.times.last().unwrap();
        assert!((tf - p.t0() - route.length / ROBOT_V_MAX).abs() < 1e-6 * tf);
        for (i, (x, u)) in tr.states.iter().zip(&tr.controls).enumerate() {
            assert!((u[0] - ROBOT_V_MAX).abs() < 1e-9, "{u:?}");
            let s = route.length * i as f64 / (tr.times.len() - 1) as f64;
            let pt = route.at(s);
            assert!((x[0] - pt.position[0]).abs() < 1e-9 && (x[1] - pt.position[1]).abs() < 1e-9);
            // the heading is the tangent's (unwrapped), the turn rate v * curvature
            assert!((x[2].cos() - pt.tangent[0]).abs() < 1e-9);
            assert!((x[2].sin() - pt.tangent[1]).abs() < 1e-9);
            assert!((u[1] - ROBOT_V_MAX * pt.curvature).abs() < 1e-9);
        }
    }

    #[test]
    fn rounded_corners_are_tangent_and_shorter_than_the_polyline() {
        let pts = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [8.0, 3.0]];
        let r = rounded(&pts);
        assert!(r.length < 4.0 + 3.0 + 4.0);
        assert!(r.length > 8.0f64.hypot(3.0));
        for w in r.pieces.windows(2) {
            let (a, b) = (w[0].at(w[0].length()), w[1].at(0.0));
            assert!((a.position[0] - b.position[0]).abs() < 1e-12);
            assert!((a.position[1] - b.position[1]).abs() < 1e-12);
            assert!((a.tangent[0] - b.tangent[0]).abs() < 1e-12);
            assert!((a.tangent[1] - b.tangent[1]).abs() < 1e-12);
        }
        let end = r.at(r.length).position;
        assert!((end[0] - 8.0).abs() < 1e-12 && (end[1] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_users_path_through_the_routes_corners_reaches_the_same_minimum() {
        let p = robot(RobotCase::Two).unwrap();
        let route = &problem_routes(&p, 1)[0];
        // the route's polyline, coarsely: a user's few waypoints
        let pts = route.polyline(0.5);
        let waypoints: Vec<Vec<f64>> = pts[1..pts.len() - 1].iter().map(|q| q.to_vec()).collect();
        let options = SolveOptions::default();
        let ours = solve(&Bvmc::default(), &p, 25, &Guess::Route, &options).unwrap();
        let theirs = solve(
            &Bvmc::default(),
            &p,
            25,
            &Guess::Waypoints(waypoints),
            &options,
        )
        .unwrap();
        assert!(ours.is_success() && theirs.is_success());
        assert!(
            (ours.tf - theirs.tf).abs() < 1e-6 * ours.tf,
            "{} vs {}",
            ours.tf,
            theirs.tf
        );
        // in comparable iterations (the polyline of the same corners, timed
        // over the problem's t_f guess, is what `waypoints` used to be)
        let (a, b) = (ours.stats.iterations, theirs.stats.iterations);
        assert!(
            b <= a + a / 2 + 3,
            "{b} iterations from the waypoints, {a} from the route"
        );
    }

    #[test]
    fn waypoints_in_json_are_a_route_and_a_polyline_keeps_its_corners() {
        let w = vec![vec![2.5, 7.5]];
        let g: Guess = serde_json::from_str(r#"{"waypoints": [[2.5, 7.5]]}"#).unwrap();
        assert_eq!(g, Guess::Waypoints(w.clone()));
        let g: Guess = serde_json::from_str(r#"{"path": [[2.5, 7.5]]}"#).unwrap();
        assert_eq!(g, Guess::Waypoints(w.clone()));
        let g: Guess = serde_json::from_str(r#"{"polyline": [[2.5, 7.5]]}"#).unwrap();
        assert_eq!(g, Guess::Polyline(w.clone()));
        let p = robot(RobotCase::One).unwrap();
        // waypoints are rounded and timed at the top speed, a polyline not
        let Guess::Trajectory(tr) = resolve_guess(&p, &Guess::Waypoints(w.clone())).unwrap() else {
            panic!("a trajectory")
        };
        assert!(
            tr.controls
                .iter()
                .all(|u| (u[0] - ROBOT_V_MAX).abs() < 1e-9)
        );
        assert_eq!(
            resolve_guess(&p, &Guess::Polyline(w.clone())).unwrap(),
            Guess::Polyline(w)
        );
    }

    #[test]
    fn a_route_rank_picks_that_route_and_a_rank_past_them_is_named() {
        let p = robot(RobotCase::Three).unwrap();
        let four = route_guesses(&p, 4);
        assert_eq!(four.len(), 4);
        assert_eq!(
            resolve_guess(&p, &Guess::RouteRank(0)).unwrap(),
            resolve_guess(&p, &Guess::Route).unwrap()
        );
        for (k, g) in four.iter().enumerate() {
            assert_eq!(&resolve_guess(&p, &Guess::RouteRank(k)).unwrap(), g, "{k}");
        }
        // the shortest route's minimum is the best of the four (the
        // multistart's), the second's no cheaper
        let o = SolveOptions::default();
        let first = solve(&Bvmc::default(), &p, 25, &Guess::RouteRank(0), &o).unwrap();
        let second = solve(&Bvmc::default(), &p, 25, &Guess::RouteRank(1), &o).unwrap();
        assert!(first.is_success() && second.is_success());
        assert!(
            second.tf >= first.tf - 1e-6 * first.tf,
            "{} vs {}",
            second.tf,
            first.tf
        );
        // nothing in the way: one route, the straight line
        let free = crate::scenarios::breakwell(1.0 / 9.0).unwrap();
        assert_eq!(
            resolve_guess(&free, &Guess::RouteRank(0)).unwrap(),
            Guess::StraightLine
        );
        let past = resolve_guess(&free, &Guess::RouteRank(1));
        assert!(
            matches!(&past, Err(TranscribeError::Guess { field, reason })
                if field == "route_rank" && reason.contains("ranks 0 to 0")),
            "{past:?}"
        );
        let g: Guess = serde_json::from_str(r#"{"route_rank": 2}"#).unwrap();
        assert_eq!(g, Guess::RouteRank(2));
    }

    #[test]
    fn without_an_obstacle_in_the_way_the_default_is_the_straight_line() {
        let p = crate::scenarios::breakwell(1.0 / 9.0).unwrap();
        assert_eq!(
            resolve_guess(&p, &Guess::Route).unwrap(),
            Guess::StraightLine
        );
        assert_eq!(route_guesses(&p, 4), vec![Guess::StraightLine]);
        let bad = resolve_guess(
            &robot(RobotCase::One).unwrap(),
            &Guess::Waypoints(vec![vec![1.0]]),
        );
        assert!(
            matches!(bad, Err(TranscribeError::Guess { field, .. }) if field == "waypoints[0]")
        );
    }
}

use std::f64::consts::{FRAC_PI_2, PI};

use super::*;
use crate::geometry::{Obstacle, Obstacles};
use crate::scenarios::{RandomField, random_field};

fn exact() -> RouteOptions {
    RouteOptions {
        clearance: 0.0,
        ..RouteOptions::default()
    }
}

/// Tangent, arc, tangent around one disc of radius `r` at `c` from `p` to
/// `q`, the arc on the side where the angle `p c q` is `angle`.
fn around(p: [f64; 2], q: [f64; 2], c: [f64; 2], r: f64, angle: f64) -> f64 {
    let (dp, dq) = (
        (p[0] - c[0]).hypot(p[1] - c[1]),
        (q[0] - c[0]).hypot(q[1] - c[1]),
    );
    (dp * dp - r * r).sqrt()
        + (dq * dq - r * r).sqrt()
        + r * (angle - (r / dp).acos() - (r / dq).acos())
}

/// The least clearance of a route from every obstacle, densely sampled.
fn least_clearance(obstacles: &Obstacles, route: &Route) -> f64 {
    let n = 4000;
    (0..=n)
        .map(|i| route.at(route.length * i as f64 / n as f64).position)
        .flat_map(|p| (0..obstacles.len()).map(move |j| obstacles.clearance(j, p)))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn free_space_is_the_straight_line() {
    let found = routes(&Obstacles::default(), [0.0, 0.0], [3.0, 4.0], 5, &exact());
    assert_eq!(found.len(), 1);
    assert!((found[0].length - 5.0).abs() < 1e-12);
    assert_eq!(found[0].pieces.len(), 1);
}

#[test]
fn one_circle_has_the_analytic_tangent_arc_tangent_length_both_ways() {
    let obstacles =
        Obstacles::new(vec![Obstacle::circle([1.0, 0.5], 1.5, 0.25).unwrap()], 0.1).unwrap();
    let (s, g) = ([-3.0, 0.5], [5.0, 0.5]);
    let found = routes(&obstacles, s, g, 4, &exact());
    assert_eq!(found.len(), 2, "{found:?}");
    let r = 1.5 + 0.25 + 0.1;
    let l = around(s, g, [1.0, 0.5], r, PI);
    for route in &found {
        assert!((route.length - l).abs() < 1e-9, "{} vs {l}", route.length);
        // three pieces, each tangent to the next
        assert_eq!(route.pieces.len(), 3);
        assert!(least_clearance(&obstacles, route) > -1e-9);
    }
    // mirror images: one passes left (crossing the ray), one right
    let mut sig: Vec<i8> = found.iter().map(|r| r.signature[0].abs()).collect();
    sig.sort();
    assert_eq!(sig, vec![0, 1]);
    for i in 0..=50 {
        let s = found[0].length * i as f64 / 50.0;
        let (a, b) = (found[0].at(s).position, found[1].at(s).position);
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - 0.5 + (b[1] - 0.5)).abs() < 1e-9);
    }
}

#[test]
fn clearance_grows_the_route_and_the_lower_bound_stays_below_the_exact_length() {
    let obstacles =
        Obstacles::new(vec![Obstacle::circle([0.0, 0.0], 1.0, 0.0).unwrap()], 0.0).unwrap();
    let (s, g) = ([-3.0, 0.0], [3.0, 0.2]);
    let exact_routes = routes(&obstacles, s, g, 2, &exact());
    let grown = routes(&obstacles, s, g, 2, &RouteOptions::default());
    assert_eq!(grown.len(), 2);
    for (e, r) in exact_routes.iter().zip(&grown) {
        assert_eq!(e.signature, r.signature);
        assert!(r.length > e.length);
        assert!(
            r.lower_bound <= e.length + 1e-12,
            "{} > {}",
            r.lower_bound,
            e.length
        );
        assert!(e.length - r.lower_bound < 0.01 * e.length);
        // the route keeps 2 % of the radius clear
        assert!(least_clearance(&obstacles, r) > 0.02 - 1e-6);
    }
}

#[test]
fn a_square_is_passed_over_its_corners() {
    let square = Obstacle::polygon(
        vec![[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
        0.0,
    )
    .unwrap();
    let obstacles = Obstacles::new(vec![square], 0.0).unwrap();
    let found = routes(&obstacles, [-3.0, 0.0], [3.0, 0.0], 4, &exact());
    assert_eq!(found.len(), 2, "{found:?}");
    for r in &found {
        assert!(
            (r.length - (2.0 * 5f64.sqrt() + 2.0)).abs() < 1e-9,
            "{}",
            r.length
        );
        assert!(least_clearance(&obstacles, r) > -1e-9);
    }
}

#[test]
fn a_capsule_is_passed_around_its_end_caps() {
    let capsule = Obstacle::capsule([0.0, -1.0], [0.0, 1.0], 0.3, 0.2).unwrap();
    let obstacles = Obstacles::new(vec![capsule], 0.0).unwrap();
    let (s, g) = ([-3.0, 0.0], [3.0, 0.0]);
    let found = routes(&obstacles, s, g, 4, &exact());
    assert_eq!(found.len(), 2);
    // over the cap at [0, 1]: the angle p c q through the top
    let angle = 2.0 * PI - 2.0 * 3f64.atan();
    let l = around(s, g, [0.0, 1.0], 0.5, angle);
    for r in &found {
        assert!((r.length - l).abs() < 1e-9, "{} vs {l}", r.length);
        assert!(least_clearance(&obstacles, r) > -1e-9);
    }
}

#[test]
fn overlapping_circles_leave_no_route_between_them() {
    // two discs overlapping on the straight line: no way between them
    let obstacles = Obstacles::new(
        vec![
            Obstacle::circle([0.0, 0.9], 1.0, 0.0).unwrap(),
            Obstacle::circle([0.0, -0.9], 1.0, 0.0).unwrap(),
        ],
        0.0,
    )
    .unwrap();
    let (s, g) = ([-4.0, 0.0], [4.0, 0.0]);
    let found = routes(&obstacles, s, g, 8, &exact());
    assert_eq!(found.len(), 2, "{found:?}");
    for r in &found {
        // both on the same side: left of both or right of both
        assert_eq!(
            r.signature[0].abs(),
            r.signature[1].abs(),
            "{:?}",
            r.signature
        );
        assert!(least_clearance(&obstacles, r) > -1e-9);
        let l = around(s, g, [0.0, 0.9], 1.0, PI + 2.0 * (0.9f64 / 4.0).atan());
        assert!((r.length - l).abs() < 1e-9, "{} vs {l}", r.length);
    }
}

#[test]
fn a_wall_of_overlapping_circles_on_one_side_leaves_only_the_other() {
    // a chain of overlapping discs from the straight line up to y = 40: the
    // way over it is far longer than the way under, and none threads the chain
    let wall: Vec<Obstacle> = (0..21)
        .map(|i| Obstacle::circle([0.0, 2.0 * i as f64 - 0.5], 1.2, 0.0).unwrap())
        .collect();
    let obstacles = Obstacles::new(wall, 0.0).unwrap();
    let found = routes(&obstacles, [-3.0, 0.0], [3.0, 0.0], 6, &exact());
    assert_eq!(
        found.len(),
        2,
        "{:?}",
        found.iter().map(|r| &r.signature).collect::<Vec<_>>()
    );
    assert!(
        found[0].signature.iter().all(|&s| s == 0),
        "under the wall first"
    );
    assert!(
        found[1].signature.iter().all(|&s| s == -1),
        "then over all of it"
    );
    assert!(found[1].length > 70.0);
    for r in &found {
        assert!(least_clearance(&obstacles, r) > -1e-9);
    }
}

#[test]
fn a_walled_in_goal_has_no_route() {
    let goal = [0.0, 0.0];
    let ring: Vec<Obstacle> = (0..12)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 12.0;
            Obstacle::circle([3.0 * a.cos(), 3.0 * a.sin()], 1.0, 0.0).unwrap()
        })
        .collect();
    let obstacles = Obstacles::new(ring, 0.0).unwrap();
    assert!(routes(&obstacles, [10.0, 1.0], goal, 3, &exact()).is_empty());
}

#[test]
fn routes_on_random_fields_are_clear_distinct_and_in_order() {
    for seed in 0..30 {
        let problem = random_field(seed, &RandomField::default()).unwrap();
        let obstacles = problem.obstacles();
        let found = routes(
            obstacles,
            [1.0, 1.0],
            [9.0, 9.0],
            16,
            &RouteOptions::default(),
        );
        assert!(!found.is_empty(), "seed {seed}");
        for (i, r) in found.iter().enumerate() {
            assert!(least_clearance(obstacles, r) > 0.0, "seed {seed} route {i}");
            assert!(r.lower_bound <= r.length);
            if i > 0 {
                assert!(found[i - 1].length <= r.length + 1e-12);
                assert!(found[..i].iter().all(|o| o.signature != r.signature));
            }
            // the pieces join up
            let mut at = [1.0, 1.0];
            for p in &r.pieces {
                let a = p.at(0.0).position;
                assert!((a[0] - at[0]).abs() < 1e-9 && (a[1] - at[1]).abs() < 1e-9);
                at = p.at(p.length()).position;
            }
            assert!((at[0] - 9.0).abs() < 1e-9 && (at[1] - 9.0).abs() < 1e-9);
        }
    }
}

#[test]
fn the_routes_are_tangent_where_pieces_meet() {
    let problem = random_field(3, &RandomField::default()).unwrap();
    let found = routes(
        problem.obstacles(),
        [1.0, 1.0],
        [9.0, 9.0],
        4,
        &RouteOptions::default(),
    );
    for r in &found {
        for w in r.pieces.windows(2) {
            let (a, b) = (w[0].at(w[0].length()).tangent, w[1].at(0.0).tangent);
            assert!((a[0] * b[1] - a[1] * b[0]).abs() < 1e-6 && a[0] * b[0] + a[1] * b[1] > 0.0);
        }
    }
    let _ = FRAC_PI_2;
}

use approx::assert_abs_diff_eq;
use num_dual::Dual64;
use proptest::prelude::*;

use super::*;

fn hexagon() -> Obstacle {
    // An irregular convex hexagon, given clockwise to exercise reorientation.
    let mut v = vec![
        [0.0, 0.0],
        [3.0, -0.5],
        [4.5, 1.0],
        [4.0, 3.0],
        [1.5, 3.5],
        [-0.5, 2.0],
    ];
    v.reverse();
    Obstacle::polygon(v, 0.1).unwrap()
}

fn shapes() -> Vec<Obstacle> {
    vec![
        Obstacle::circle([1.0, 2.0], 1.5, 0.2).unwrap(),
        hexagon(),
        Obstacle::capsule([0.0, 0.0], [3.0, 1.0], 0.7, 0.1).unwrap(),
    ]
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = sub(b, a);
    let s = (dot(sub(p, a), ab) / dot(ab, ab)).clamp(0.0, 1.0);
    norm(sub(p, [a[0] + s * ab[0], a[1] + s * ab[1]]))
}

fn poly_vertices(o: &Obstacle) -> Vec<[f64; 2]> {
    match o.shape() {
        Shape::Polygon { vertices } => vertices,
        _ => unreachable!(),
    }
}

/// Brute force: distance to a dense sampling of the boundary; sign by half-planes.
fn brute_sd(v: &[[f64; 2]], p: [f64; 2], per_edge: usize) -> f64 {
    let n = v.len();
    let mut best = f64::INFINITY;
    let mut inside = true;
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        inside &= cross(sub(b, a), sub(p, a)) > 0.0;
        for k in 0..=per_edge {
            let s = k as f64 / per_edge as f64;
            let q = [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])];
            best = best.min(norm(sub(p, q)));
        }
    }
    if inside { -best } else { best }
}

#[test]
fn polygon_is_stored_counter_clockwise() {
    let v = poly_vertices(&hexagon());
    let area2: f64 = (0..v.len())
        .map(|i| cross(v[i], v[(i + 1) % v.len()]))
        .sum();
    assert!(area2 > 0.0);
}

#[test]
fn polygon_signed_distance_matches_brute_force() {
    let o = hexagon();
    let v = poly_vertices(&o);
    let per_edge = 20_000;
    // Sampling spacing bounds the brute-force error from above.
    let spacing = 4.0 / per_edge as f64;
    let mut rng = 12345u64;
    let mut next = || {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..300 {
        let p = [-3.0 + 10.0 * next(), -3.0 + 9.0 * next()];
        let sd = o.signed_distance(p);
        let bf = brute_sd(&v, p, per_edge);
        assert!(
            sd.value <= bf.abs().copysign(bf) + 1e-9 || sd.value.signum() == bf.signum(),
            "sign at {p:?}"
        );
        assert_abs_diff_eq!(sd.value, bf, epsilon = spacing);
        // The closest point is on the boundary and at the reported distance.
        assert_abs_diff_eq!(norm(sub(p, sd.closest)), sd.value.abs(), epsilon = 1e-9);
        let on_boundary = (0..v.len())
            .map(|i| seg_dist(sd.closest, v[i], v[(i + 1) % v.len()]))
            .fold(f64::INFINITY, f64::min);
        assert_abs_diff_eq!(on_boundary, 0.0, epsilon = 1e-9);
    }
}

#[test]
fn circle_agrees_with_many_sided_polygon_to_chord_error() {
    let (c, r, n) = ([2.0, -1.0], 1.5, 256);
    let circle = Obstacle::circle(c, r, 0.0).unwrap();
    let verts: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect();
    let poly = Obstacle::polygon(verts, 0.0).unwrap();
    let chord = r * (1.0 - (std::f64::consts::PI / n as f64).cos());
    for k in 0..100 {
        let a = 0.37 * k as f64;
        for rho in [0.3, 0.9, 1.2, 1.6, 3.0, 10.0] {
            let p = [c[0] + rho * a.cos(), c[1] + rho * a.sin()];
            let (sc, sp) = (circle.signed_distance(p), poly.signed_distance(p));
            assert!(
                (sc.value - sp.value).abs() <= chord + 1e-12,
                "at {p:?}: {sc:?} {sp:?}"
            );
            assert!(norm(sub(sc.gradient, sp.gradient)) < 0.05);
        }
    }
}

fn fd_gradient(f: impl Fn([f64; 2]) -> f64, p: [f64; 2]) -> [f64; 2] {
    let h = 1e-6;
    [
        (f([p[0] + h, p[1]]) - f([p[0] - h, p[1]])) / (2.0 * h),
        (f([p[0], p[1] + h]) - f([p[0], p[1] - h])) / (2.0 * h),
    ]
}

/// Away from the medial axis (inside), the core (circle center, capsule segment)
/// and the boundary, where the distance is not differentiable.
fn smooth_at(o: &Obstacle, p: [f64; 2]) -> bool {
    let sd = o.signed_distance(p).value;
    if sd.abs() < 1e-3 {
        return false;
    }
    match o.shape() {
        Shape::Circle { center, .. } => norm(sub(p, center)) > 1e-3,
        Shape::Capsule { a, b, .. } => seg_dist(p, a, b) > 1e-3,
        Shape::Polygon { vertices } => {
            if sd > 0.0 {
                return true;
            }
            let n = vertices.len();
            let mut e: Vec<f64> = (0..n)
                .map(|i| {
                    let t = sub(vertices[(i + 1) % n], vertices[i]);
                    cross(t, sub(p, vertices[i])) / norm(t)
                })
                .collect();
            e.sort_by(f64::total_cmp);
            e[1] - e[0] > 1e-3
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    #[test]
    fn gradients_match_finite_differences(x in -3.0..7.0f64, y in -3.0..6.0f64, rho in 0.0..0.5f64) {
        let p = [x, y];
        for o in shapes() {
            prop_assume!(smooth_at(&o, p));
            for form in [ConstraintForm::Squared, ConstraintForm::SignedDistance] {
                let (g, dg) = o.constraint_with_gradient(p, rho, form);
                let fd = fd_gradient(|q| o.constraint_with_gradient(q, rho, form).0, p);
                let tol = 1e-6 * (1.0 + g.abs());
                prop_assert!((dg[0] - fd[0]).abs() < tol && (dg[1] - fd[1]).abs() < tol,
                    "{o:?} {form:?} at {p:?}: {dg:?} vs {fd:?}");
                // The generic-scalar path: same value, same gradient.
                let gx = o.constraint([Dual64::from(x).derivative(), Dual64::from(y)], rho, form);
                let gy = o.constraint([Dual64::from(x), Dual64::from(y).derivative()], rho, form);
                prop_assert!((gx.re - g).abs() < 1e-12 * (1.0 + g.abs()));
                prop_assert!((gx.eps - dg[0]).abs() < 1e-9 && (gy.eps - dg[1]).abs() < 1e-9);
            }
            let sd = o.signed_distance(p);
            prop_assert!((norm(sd.gradient) - 1.0).abs() < 1e-12);
            // the clearance's value-only path is the signed distance's value
            prop_assert_eq!(o.clearance(p, rho), sd.value - o.buffer() - rho);
        }
    }
}

#[test]
fn polygon_generic_hessian_is_zero_next_to_an_edge() {
    // Outside the middle of an edge the distance is affine: its Hessian vanishes
    // (whereas ‖r − c‖ with c frozen would not).
    let o = Obstacle::polygon(vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]], 0.0).unwrap();
    let (_, _, h) = num_dual::hessian(
        |r: nalgebra::SVector<num_dual::Dual2Vec64<nalgebra::Const<2>>, 2>| {
            o.constraint([r[0], r[1]], 0.0, ConstraintForm::SignedDistance)
        },
        &nalgebra::SVector::from([1.0, -0.5]),
    );
    assert_abs_diff_eq!(h.norm(), 0.0, epsilon = 1e-14);
    // Next to a vertex it is the distance to the vertex: curvature 1/d across.
    let (v, _, h) = num_dual::hessian(
        |r: nalgebra::SVector<num_dual::Dual2Vec64<nalgebra::Const<2>>, 2>| {
            o.constraint([r[0], r[1]], 0.0, ConstraintForm::SignedDistance)
        },
        &nalgebra::SVector::from([3.0, 3.0]),
    );
    assert_abs_diff_eq!(v, -(2.0f64).sqrt(), epsilon = 1e-12);
    assert_abs_diff_eq!(h.trace(), -1.0 / 2.0f64.sqrt(), epsilon = 1e-12);
}

#[test]
fn squared_form_is_the_dissertation_circle_constraint() {
    // C1 of Sec. 8.2: (x − 5)² + (y − 5)² ≥ 4.
    let o = Obstacles::new(vec![Obstacle::circle([5.0, 5.0], 2.0, 0.0).unwrap()], 0.0).unwrap();
    let mut g = [0.0; 3];
    let mut grad = [[0.0; 2]; 3];
    let pts = [[1.0, 1.0], [5.0, 5.0], [7.0, 5.0]];
    o.constraints(&pts, ConstraintForm::Squared, &mut g, Some(&mut grad));
    assert_eq!(g, [4.0 - 32.0, 4.0, 0.0]);
    assert_eq!(grad[1], [0.0, 0.0]);
    assert_eq!(grad[0], [8.0, 8.0]);
    let gc = circle_constraint(
        [Dual64::from(1.0).derivative(), Dual64::from(1.0)],
        [5.0, 5.0],
        2.0,
        ConstraintForm::Squared,
    );
    assert_eq!((gc.re, gc.eps), (-28.0, 8.0));
}

#[test]
fn constraint_layout_is_node_major_and_includes_vehicle_radius() {
    let obs = Obstacles::new(
        vec![
            Obstacle::circle([0.0, 0.0], 1.0, 0.5).unwrap(),
            Obstacle::capsule([5.0, 0.0], [5.0, 2.0], 0.5, 0.0).unwrap(),
        ],
        0.25,
    )
    .unwrap();
    let pts = [[3.0, 0.0], [5.0, 4.0]];
    let mut g = vec![0.0; obs.num_constraints(pts.len())];
    obs.constraints(&pts, ConstraintForm::SignedDistance, &mut g, None);
    assert_abs_diff_eq!(g[0], 1.75 - 3.0, epsilon = 1e-15); // node 0, circle
    assert_abs_diff_eq!(g[1], 0.75 - 2.0, epsilon = 1e-15); // node 0, capsule
    assert_abs_diff_eq!(g[2], 1.75 - 41f64.sqrt(), epsilon = 1e-15);
    assert_abs_diff_eq!(g[3], 0.75 - 2.0, epsilon = 1e-15);
    let mut out = [Dual64::from(0.0); 2];
    obs.constraints_generic(
        [Dual64::from(3.0), Dual64::from(0.0)],
        ConstraintForm::SignedDistance,
        &mut out,
    );
    assert_abs_diff_eq!(out[0].re, g[0], epsilon = 1e-15);
}

#[test]
fn dense_check_finds_penetration_of_a_segment_through_a_circle() {
    // Straight line (0,0) → (10,0) in t ∈ [0, 2]; circle centered (5, 1), R = 2:
    // deepest at t = 1, point (5, 0), depth R − 1 = 1; enters at x = 5 − √3.
    let obs = Obstacles::new(vec![Obstacle::circle([5.0, 1.0], 2.0, 0.0).unwrap()], 0.0).unwrap();
    let check = obs.check_path(0.0, 2.0, 1001, |t| [5.0 * t, 0.0]).unwrap();
    let w = check.worst.expect("penetration");
    assert_eq!(w.obstacle, 0);
    assert_abs_diff_eq!(w.depth, 1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(w.time, 1.0, epsilon = 1e-6);
    assert_abs_diff_eq!(w.point[0], 5.0, epsilon = 1e-5);
    assert!(!check.is_clear());
    // The path runs below the center: the obstacle is on the left, passed on the right.
    assert_eq!(check.sides(), vec![PassSide::Right]);
    // Off-grid deepest point: refinement recovers it to well below the sample spacing.
    let check = obs
        .check_path(0.0, 2.0, 1000, |t| [5.0 * t + 1e-3, 0.0])
        .unwrap();
    assert_abs_diff_eq!(check.worst.unwrap().time, 1.0 - 2e-4, epsilon = 1e-7);
    // The buffer and the vehicle radius deepen it.
    let obs = Obstacles::new(vec![Obstacle::circle([5.0, 1.0], 2.0, 0.3).unwrap()], 0.2).unwrap();
    let check = obs.check_path(0.0, 2.0, 1000, |t| [5.0 * t, 0.0]).unwrap();
    assert_abs_diff_eq!(check.max_penetration(), 1.5, epsilon = 1e-9);
}

#[test]
fn golden_section_finds_the_minimum_with_one_evaluation_per_shrink() {
    // A smooth and a kinked minimum, inside and at the end of the bracket.
    for (a, b, want) in [(0.0, 1.0, 0.3), (-2.0, 0.5, -0.71), (0.0, 1.0, 1.0)] {
        let mut calls = 0;
        let (t, evaluations) = check::golden_section(a, b, |t| {
            calls += 1;
            if want == 0.3 {
                (t - want) * (t - want) + 1.0
            } else {
                (t - want).abs()
            }
        });
        assert_eq!(evaluations, calls);
        assert_eq!(evaluations, 42);
        // the final bracket is 0.618⁴⁰ (b − a) ≈ 4e-9 (b − a) wide
        assert!((t - want).abs() <= 1e-8 * (b - a), "{t} vs {want}");
    }
}

#[test]
fn dense_check_sees_corner_cutting_between_clear_nodes() {
    // Nodes on either side of a square are clear; the chord between them is not.
    let sq =
        Obstacle::polygon(vec![[4.0, -1.0], [6.0, -1.0], [6.0, 1.0], [4.0, 1.0]], 0.0).unwrap();
    let obs = Obstacles::new(vec![sq], 0.0).unwrap();
    let nodes = obs
        .check_nodes(&[0.0, 1.0], &[[0.0, 0.5], [10.0, 0.5]])
        .unwrap();
    assert!(nodes.is_clear());
    let times: Vec<f64> = (0..2000).map(|k| k as f64 / 1999.0).collect();
    let pts: Vec<[f64; 2]> = times.iter().map(|t| [10.0 * t, 0.5]).collect();
    let dense = obs.check_samples(&times, &pts).unwrap();
    assert_abs_diff_eq!(dense.max_penetration(), 0.5, epsilon = 1e-12);
    assert_eq!(dense.sides(), vec![PassSide::Left]);
}

#[test]
fn side_of_each_obstacle_relative_to_start_goal_line() {
    // Robot-like: (1,1) → (9,9); north-west arc is Left, south-east arc is Right.
    let obs = Obstacles::new(
        vec![
            Obstacle::circle([5.0, 5.0], 2.0, 0.0).unwrap(),
            Obstacle::circle([8.0, 6.0], 1.0, 0.0).unwrap(),
        ],
        0.0,
    )
    .unwrap();
    let around = |sign: f64| {
        move |t: f64| {
            let s = 1.0 + 8.0 * t;
            let bump = 3.5 * (std::f64::consts::PI * t).sin();
            [s - sign * bump, s + sign * bump]
        }
    };
    let nw = obs.check_path(0.0, 1.0, 1000, around(1.0)).unwrap();
    assert_eq!(nw.sides()[0], PassSide::Left);
    assert!(nw.is_clear());
    let se = obs.check_path(0.0, 1.0, 1000, around(-1.0)).unwrap();
    assert_eq!(se.sides()[0], PassSide::Right);
    // The straight line passes C5 = (8, 6) on the left (north-west of it).
    let line = obs
        .check_path(0.0, 1.0, 1000, |t| [1.0 + 8.0 * t; 2])
        .unwrap();
    assert_eq!(line.sides(), vec![PassSide::Undecided, PassSide::Left]);
    assert_abs_diff_eq!(line.obstacles[0].clearance, -2.0, epsilon = 1e-9);
}

#[test]
fn dense_check_rejects_bad_input() {
    let obs = Obstacles::new(vec![Obstacle::circle([0.0, 0.0], 1.0, 0.0).unwrap()], 0.0).unwrap();
    assert_eq!(
        obs.check_path(0.0, 1.0, 999, |t| [t, 0.0]).unwrap_err(),
        GeometryError::TooFewSamples {
            field: "samples",
            min: MIN_DENSE_SAMPLES,
            got: 999
        }
    );
    assert!(matches!(
        obs.check_path(1.0, 1.0, 1000, |t| [t, 0.0]),
        Err(GeometryError::OutOfRange { ref field, .. }) if field == "tf"
    ));
    assert!(matches!(
        obs.check_path(0.0, 1.0, 1000, |t| [t, if t > 0.5 { f64::NAN } else { 0.0 }]),
        Err(GeometryError::NonFinite { ref field, .. }) if field.starts_with("path[")
    ));
    assert!(matches!(
        obs.check_samples(&[0.0; 1000], &[[0.0; 2]; 1001]),
        Err(GeometryError::LengthMismatch { field: "times", .. })
    ));
}

#[test]
fn validation_names_the_field() {
    let err = |r: Result<Obstacle, GeometryError>| r.unwrap_err();
    assert!(matches!(err(Obstacle::circle([0.0, f64::NAN], 1.0, 0.0)),
        GeometryError::NonFinite { ref field, .. } if field == "center[1]"));
    assert!(matches!(err(Obstacle::circle([0.0, 0.0], -1.0, 0.0)),
        GeometryError::OutOfRange { ref field, .. } if field == "radius"));
    assert!(matches!(err(Obstacle::circle([0.0, 0.0], 1.0, -0.1)),
        GeometryError::OutOfRange { ref field, .. } if field == "buffer"));
    assert!(
        matches!(err(Obstacle::capsule([0.0, 0.0], [f64::INFINITY, 0.0], 1.0, 0.0)),
        GeometryError::NonFinite { ref field, .. } if field == "b[0]")
    );
    assert_eq!(
        err(Obstacle::polygon(vec![[0.0, 0.0], [1.0, 0.0]], 0.0)),
        GeometryError::TooFewVertices { count: 2 }
    );
    assert!(
        matches!(err(Obstacle::polygon(vec![[0.0, 0.0], [1.0, 0.0], [f64::NAN, 1.0]], 0.0)),
        GeometryError::NonFinite { ref field, .. } if field == "vertices[2][0]")
    );
    // A dart: reflex at vertex 3 (in the caller's order, both orientations).
    let dart = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [1.0, 0.5], [0.0, 2.0]];
    assert_eq!(
        err(Obstacle::polygon(dart.clone(), 0.0)),
        GeometryError::NonConvex { index: 3 }
    );
    let mut rev = dart;
    rev.reverse();
    assert_eq!(
        err(Obstacle::polygon(rev, 0.0)),
        GeometryError::NonConvex { index: 1 }
    );
    // Collinear and repeated vertices, zero area.
    assert_eq!(
        err(Obstacle::polygon(
            vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]],
            0.0
        )),
        GeometryError::Degenerate { index: 1 }
    );
    assert_eq!(
        err(Obstacle::polygon(
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            0.0
        )),
        GeometryError::Degenerate { index: 1 }
    );
    assert_eq!(
        err(Obstacle::polygon(
            vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]],
            0.0
        )),
        GeometryError::Degenerate { index: 0 }
    );
    // A pentagram turns left everywhere but winds twice.
    let star: Vec<[f64; 2]> = (0..5)
        .map(|k| {
            let a = std::f64::consts::TAU * (2 * k) as f64 / 5.0;
            [a.cos(), a.sin()]
        })
        .collect();
    assert!(matches!(
        err(Obstacle::polygon(star, 0.0)),
        GeometryError::NonConvex { .. }
    ));
    assert!(matches!(Obstacles::new(vec![], f64::NAN),
        Err(GeometryError::NonFinite { ref field, .. }) if field == "vehicle_radius"));
}

#[test]
fn serde_round_trip_and_validation_on_deserialize() {
    let obs = Obstacles::new(shapes(), 0.3).unwrap();
    let json = serde_json::to_string(&obs).unwrap();
    let back: Obstacles = serde_json::from_str(&json).unwrap();
    assert_eq!(serde_json::to_string(&back).unwrap(), json);
    let c: Obstacle =
        serde_json::from_str(r#"{"shape":"circle","center":[5,5],"radius":2}"#).unwrap();
    assert_eq!(c.buffer(), 0.0);
    let bad = serde_json::from_str::<Obstacle>(r#"{"shape":"circle","center":[5,5],"radius":-2}"#);
    assert!(bad.unwrap_err().to_string().contains("radius"));
    let bad = serde_json::from_str::<Obstacle>(
        r#"{"shape":"polygon","vertices":[[0,0],[2,0],[2,2],[1,0.5],[0,2]],"buffer":0.1}"#,
    );
    assert!(bad.unwrap_err().to_string().contains("not convex"));
}

#[test]
fn helpers_inside_and_bounds() {
    let obs = Obstacles::new(shapes(), 0.1).unwrap();
    assert_eq!(obs.first_containing([1.0, 2.0]), Some(0));
    assert_eq!(obs.first_containing([20.0, 20.0]), None);
    // Just outside the circle's radius but inside radius + buffer + vehicle.
    assert_eq!(obs.first_containing([1.0, 2.0 + 1.75]), Some(0));
    assert_eq!(obs.first_containing([1.0, 2.0 + 1.85]), None);
    let (lo, hi) = obs.as_slice()[0].aabb(0.1);
    assert_eq!((lo, hi), ([1.0 - 1.8, 2.0 - 1.8], [1.0 + 1.8, 2.0 + 1.8]));
    let (lo, hi) = obs.as_slice()[1].aabb(0.0);
    assert_eq!((lo, hi), ([-0.6, -0.6], [4.6, 3.6]));
    let (lo, hi) = obs.as_slice()[2].aabb(0.0);
    for (a, b) in lo.into_iter().chain(hi).zip([-0.8, -0.8, 3.8, 1.8]) {
        assert_abs_diff_eq!(a, b, epsilon = 1e-15);
    }
    assert_eq!(obs.as_slice()[2].center(), [1.5, 0.5]);
    // Inside a polygon: negative distance to the nearest edge, outward gradient.
    let sq = Obstacle::polygon(vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]], 0.0).unwrap();
    let sd = sq.signed_distance([3.0, 2.0]);
    assert_abs_diff_eq!(sd.value, -1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(sd.gradient[0], 1.0, epsilon = 1e-12);
    let sd = sq.signed_distance([4.0, 2.0]);
    assert_eq!((sd.value, sd.gradient), (0.0, [1.0, 0.0]));
}

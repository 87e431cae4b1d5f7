//! Snell's river (Sec. 8.1, Table 8.1) by the LGL baseline and by BVMC
//! (degree 4, 5 control points, reference point at `[−0.5, −6]`), with the
//! target's sign corrected as SCENARIOS.md describes.
//!
//! Guesses: the straight line toward the target runs against a current faster
//! than the boat, so both methods also start from the loop south of the start
//! ([`SNELL_LOOP_WAYPOINTS`], the optimum's shape) and keep the best converged
//! result.

use vmc::collocation::Barycentric;
use vmc::model::{Model, unwrap_angles};
use vmc::nlp::Status;
use vmc::problem::Problem;
use vmc::scenarios::{
    SNELL_BASELINE_INDICES, SNELL_BVMC_CONTROL_POINTS, SNELL_BVMC_DEGREE, SNELL_LOOP_WAYPOINTS,
    SNELL_REFERENCE, SnellTarget, snell, zermelo, zermelo_optimum,
};
use vmc::solution::{MethodData, Solution};
use vmc::transcribe::{
    Baseline, Bvmc, Guess, Prey, ReferencePoint, SolveOptions, TranscribedNlp, Transcription, Vmc,
    solve, solve_multistart,
};

fn guesses() -> Vec<Guess> {
    vec![
        Guess::Polyline(SNELL_LOOP_WAYPOINTS.iter().map(|p| p.to_vec()).collect()),
        Guess::StraightLine,
    ]
}

fn bvmc(reference: ReferencePoint) -> Bvmc {
    Bvmc {
        degree: SNELL_BVMC_DEGREE,
        control_points: SNELL_BVMC_CONTROL_POINTS,
        reference,
        ..Bvmc::default()
    }
}

fn fixed() -> Bvmc {
    bvmc(ReferencePoint::Fixed(SNELL_REFERENCE.to_vec()))
}

fn best<T: Transcription<vmc::model::Boat>>(method: &T, nodes: usize) -> Solution {
    let p = snell(SnellTarget::Corrected).unwrap();
    let ms = solve_multistart(method, &p, nodes, &guesses(), &SolveOptions::default()).unwrap();
    for a in &ms.attempts {
        eprintln!(
            "  {nodes}: {:?} tf {:.5} it {}",
            a.status, a.tf, a.iterations
        );
    }
    ms.best
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b
}

/// Largest violation of Eq. 7.34, `|(ẋ + V y/h)² + ẏ² − V²|`, at the nodes.
fn speed_error(problem: &Problem<vmc::model::Boat>, s: &Solution) -> f64 {
    let mut worst = 0.0f64;
    for ((r, rd), &t) in s.positions.iter().zip(&s.velocities).zip(&s.times) {
        let mut h = [0.0];
        problem
            .model()
            .flat_equalities(r, rd, &[0.0, 0.0], t, &mut h);
        worst = worst.max(h[0].abs());
    }
    worst
}

/// Table 8.1's baseline: at every node count solved, within 0.5 % of the
/// dissertation's index for the same count, clear of the obstacle.
#[test]
fn baseline_reproduces_table_8_1() {
    let p = snell(SnellTarget::Corrected).unwrap();
    for (nodes, reported) in SNELL_BASELINE_INDICES {
        let s = best(&Baseline::default(), nodes);
        eprintln!(
            "baseline {nodes}: {:?} tf {:.6} (Table 8.1: {reported}), {:+.3} %",
            s.status,
            s.tf,
            100.0 * (s.tf - reported) / reported
        );
        assert!(
            s.is_success(),
            "{nodes} nodes: {:?} {}",
            s.status,
            s.message
        );
        assert!(rel(s.tf, reported) <= 0.005, "{nodes} nodes: tf {}", s.tf);
        assert!(s.check.max_node_penetration() < 1e-6);
        assert!(speed_error(&p, &s) < 1e-6);
    }
}

/// BVMC with the reference point fixed at `[−0.5, −6]`: solved at every node
/// count, within Table 8.1's 1 % of the baseline at the same count, Eq. 7.34
/// at every node, clear of the obstacle, the prey's B-spline in the solution.
#[test]
fn bvmc_fixed_reference_within_one_percent_of_the_baseline() {
    let p = snell(SnellTarget::Corrected).unwrap();
    for (nodes, _) in SNELL_BASELINE_INDICES {
        let base = best(&Baseline::default(), nodes);
        let s = best(&fixed(), nodes);
        eprintln!(
            "bvmc fixed {nodes}: {:?} tf {:.6}, baseline {:.6}, {:+.3} %, {} it",
            s.status,
            s.tf,
            base.tf,
            100.0 * (s.tf - base.tf) / base.tf,
            s.stats.iterations
        );
        assert!(
            s.is_success(),
            "{nodes} nodes: {:?} {}",
            s.status,
            s.message
        );
        assert!(
            rel(s.tf, base.tf) <= 0.01,
            "{nodes} nodes: {} vs {}",
            s.tf,
            base.tf
        );
        assert!(s.check.max_node_penetration() < 1e-6);
        assert!(speed_error(&p, &s) < 1e-6, "{}", speed_error(&p, &s));
        let MethodData::Bvmc {
            degree,
            control_points,
            knots,
            reference,
            ..
        } = &s.extras
        else {
            panic!("BVMC data expected, got {:?}", s.extras);
        };
        assert_eq!((*degree, control_points.len(), knots.len()), (4, 5, 10));
        assert_eq!(reference, &SNELL_REFERENCE.to_vec());
        // the prey runs from the start to the target where it is at t_f
        assert_eq!(control_points[0], vec![-3.86, 1.86]);
        let goal = SnellTarget::Corrected.drift().map(|w| w * s.tf);
        assert!((control_points[4][0] - goal[0]).abs() < 1e-12);
        assert!((control_points[4][1] - goal[1]).abs() < 1e-12);
        assert!((knots[9] - s.tf).abs() < 1e-12 && knots[0] == 0.0);
    }
}

/// The heading recovered by the flat map, interpolated between the nodes by
/// the nodes' Lagrange polynomial and fed to the dynamics (Eq. 7.33),
/// re-integrated by RK4 (200 steps between nodes) from the start: at 25 nodes
/// the simulated boat passes every planned node within 0.1 mm (the path is
/// about 9.2 m long; measured 8e-6 m for the baseline, 1e-7 m for BVMC) and
/// meets the moving target within 0.1 mm.
#[test]
fn recovered_heading_reintegrates_the_path() {
    let p = snell(SnellTarget::Corrected).unwrap();
    let boat = *p.model();
    for (name, s) in [
        ("baseline", best(&Baseline::default(), 25)),
        ("bvmc", best(&fixed(), 25)),
    ] {
        assert!(s.is_success(), "{name}");
        let mut theta: Vec<f64> = s.controls.iter().map(|u| u[0]).collect();
        unwrap_angles(&mut theta);
        let interp = Barycentric::new(&s.times).unwrap();
        let heading = |t: f64| interp.eval(&theta, t).unwrap();
        let f = |t: f64, x: [f64; 2]| {
            let mut dx = [0.0; 2];
            boat.dynamics(&x, &[heading(t)], t, &mut dx);
            dx
        };
        let rk4 = |t: f64, x: [f64; 2], h: f64| {
            let k1 = f(t, x);
            let k2 = f(
                t + 0.5 * h,
                [x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]],
            );
            let k3 = f(
                t + 0.5 * h,
                [x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]],
            );
            let k4 = f(t + h, [x[0] + h * k3[0], x[1] + h * k3[1]]);
            [
                x[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                x[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            ]
        };
        // 200 RK4 steps between consecutive nodes, compared at every node
        let mut x = [s.positions[0][0], s.positions[0][1]];
        let (mut worst, mut length) = (0.0f64, 0.0);
        for k in 1..s.times.len() {
            let (a, b) = (s.times[k - 1], s.times[k]);
            let h = (b - a) / 200.0;
            for i in 0..200 {
                let y = rk4(a + i as f64 * h, x, h);
                length += (y[0] - x[0]).hypot(y[1] - x[1]);
                x = y;
            }
            let r = &s.positions[k];
            worst = worst.max((x[0] - r[0]).hypot(x[1] - r[1]));
        }
        let goal = SnellTarget::Corrected.drift().map(|w| w * s.tf);
        let miss = (x[0] - goal[0]).hypot(x[1] - goal[1]);
        eprintln!(
            "{name}: path {length:.3} m, worst node deviation {worst:.2e} m, target miss {miss:.2e} m"
        );
        assert!(worst < 1e-4, "{name}: {worst}");
        assert!(miss < 1e-4, "{name}: {miss}");
    }
}

/// The printed sign of the target gives a much shorter trip (SCENARIOS.md:
/// about 5.01 s with an independent LGL solver).
#[test]
fn printed_target_sign_variant() {
    let p = snell(SnellTarget::Printed).unwrap();
    assert_eq!(SnellTarget::Printed.drift(), [-0.11, -0.07]);
    let ms = solve_multistart(
        &Baseline::default(),
        &p,
        25,
        &guesses(),
        &SolveOptions::default(),
    )
    .unwrap();
    let s = ms.best;
    eprintln!("printed sign: {:?} tf {:.5}", s.status, s.tf);
    assert!(s.is_success(), "{:?}", s.status);
    assert!(rel(s.tf, 5.01) < 0.005, "tf {}", s.tf);
}

/// Table 5.1 for Snell's river at 25 nodes, counted from the NLPs: the
/// baseline optimizes states, controls and t_f under the collocated dynamics;
/// VMC the free PCPs and t_f; BVMC also the free control-point coordinates
/// (3 interior points × 2) and, optimized, the reference point. VMC and BVMC
/// keep Eq. 7.34 as an equality at every node (the lemmas cannot cover it);
/// BVMC's gauge adds one row.
#[test]
fn dimensions_table_5_1() {
    let p = snell(SnellTarget::Corrected).unwrap();
    let g = Guess::StraightLine;
    let base = Baseline::default()
        .transcribe(&p, 25, &g)
        .unwrap()
        .dimensions();
    let vmc = Vmc {
        reference: ReferencePoint::Fixed(SNELL_REFERENCE.to_vec()),
        ..Vmc::default()
    }
    .transcribe(&p, 25, &g)
    .unwrap()
    .dimensions();
    let fixed = fixed().transcribe(&p, 25, &g).unwrap().dimensions();
    let opt = bvmc(ReferencePoint::Optimized(SNELL_REFERENCE.to_vec()))
        .transcribe(&p, 25, &g)
        .unwrap()
        .dimensions();
    eprintln!("baseline {base:?}\nvmc {vmc:?}\nbvmc fixed {fixed:?}\nbvmc optimized {opt:?}");
    // 23 interior PCPs + t_f; + 6 control-point coordinates; + 2 reference coordinates
    assert_eq!(
        (vmc.parameters, fixed.parameters, opt.parameters),
        (24, 30, 32)
    );
    assert_eq!(
        (vmc.equalities, fixed.equalities, opt.equalities),
        (25, 26, 26)
    );
    // the obstacle at the 23 interior nodes and at the moving target's node
    assert_eq!((vmc.inequalities, fixed.inequalities), (24, 24));
    // states (2) and the heading (1) at 25 nodes and t_f; dynamics (2 × 25),
    // start and target (2 + 2); the obstacle at every node
    assert_eq!(
        (base.parameters, base.equalities, base.inequalities),
        (76, 54, 25)
    );
}

/// Polynomial VMC with its defaults (the straight-line prey): one PCP per
/// node against Eq. 7.34 at every node is one equation too many (25 rows on
/// 24 variables at 25 nodes), and no path of the subspace meets them. The
/// solve says so within a few iterations, quicker than the baseline's solve
/// of the same problem, and names the reason; `t_f` stays finite.
#[test]
fn vmc_straight_line_prey_fails_fast_and_names_the_reason() {
    let p = snell(SnellTarget::Corrected).unwrap();
    let options = SolveOptions::default();
    let base = solve(&Baseline::default(), &p, 25, &Guess::Route, &options).unwrap();
    assert!(base.is_success(), "{:?} {}", base.status, base.message);
    for reference in [
        ReferencePoint::Auto,
        ReferencePoint::Fixed(SNELL_REFERENCE.to_vec()),
    ] {
        let vmc = Vmc {
            reference,
            ..Vmc::default()
        };
        let s = solve(&vmc, &p, 25, &Guess::Route, &options).unwrap();
        eprintln!(
            "vmc {:?}: {:?} tf {:.4} in {} it, {:.4} s (baseline {} it, {:.4} s): {}",
            vmc.reference,
            s.status,
            s.tf,
            s.stats.iterations,
            s.stats.wall_time,
            base.stats.iterations,
            base.stats.wall_time,
            s.message
        );
        assert_eq!(s.status, Status::LocallyInfeasible);
        assert!(s.message.contains("over-determined"), "{}", s.message);
        assert!(
            s.message.contains("25 equality constraints"),
            "{}",
            s.message
        );
        assert!(s.stats.iterations <= base.stats.iterations.max(20));
        assert!(s.tf.is_finite() && s.tf < 10.0 * base.tf, "tf {}", s.tf);
    }
}

/// A free-polynomial prey (six displacements across the rays from Sec. 8.1's
/// reference point) gives the subspace the freedom the boat's equality
/// takes: solved, within 1 % of the baseline's minimum time at the same
/// node count, Eq. 7.34 at every node, clear of the obstacle.
#[test]
fn vmc_free_polynomial_prey_within_one_percent_of_the_baseline() {
    let p = snell(SnellTarget::Corrected).unwrap();
    let options = SolveOptions::default();
    let vmc = Vmc {
        prey: Prey::FreePolynomial { modes: 6 },
        reference: ReferencePoint::Fixed(SNELL_REFERENCE.to_vec()),
    };
    for nodes in [20, 25] {
        let base = solve(&Baseline::default(), &p, nodes, &Guess::Route, &options).unwrap();
        let s = solve(&vmc, &p, nodes, &Guess::Route, &options).unwrap();
        eprintln!(
            "vmc free prey {nodes}: {:?} tf {:.5}, baseline {:.5}, {:+.3} %, {} it",
            s.status,
            s.tf,
            base.tf,
            100.0 * (s.tf - base.tf) / base.tf,
            s.stats.iterations
        );
        assert!(base.is_success());
        assert!(
            s.is_success(),
            "{nodes} nodes: {:?} {}",
            s.status,
            s.message
        );
        assert!(rel(s.tf, base.tf) <= 0.01, "{nodes} nodes: tf {}", s.tf);
        assert!(speed_error(&p, &s) < 1e-6);
        assert!(s.check.max_node_penetration() < 1e-6);
    }
}

/// Zermelo's problem in the same current (no obstacle, fixed goal): the
/// baseline reaches the closed-form minimum time; polynomial VMC with its
/// defaults either comes within 2 % of the baseline or ends with the
/// over-determined subspace named in its status, well inside the SQP's
/// iteration limit.
#[test]
fn zermelo_closed_form_and_vmc() {
    let p = zermelo().unwrap();
    let opt = zermelo_optimum();
    let options = SolveOptions::default();
    let base = solve(&Baseline::default(), &p, 25, &Guess::Route, &options).unwrap();
    eprintln!(
        "zermelo baseline: {:?} tf {:.6} (closed form {:.6}), {} it",
        base.status, base.tf, opt.tf, base.stats.iterations
    );
    assert!(base.is_success(), "{:?} {}", base.status, base.message);
    assert!(rel(base.tf, opt.tf) < 1e-4, "tf {}", base.tf);
    for (t, r) in base.times.iter().zip(&base.positions) {
        let q = opt.position(*t);
        assert!(
            (r[0] - q[0]).hypot(r[1] - q[1]) < 1e-3,
            "t {t}: {r:?} vs {q:?}"
        );
    }
    let s = solve(&Vmc::default(), &p, 25, &Guess::Route, &options).unwrap();
    eprintln!(
        "zermelo vmc: {:?} tf {:.6}, {} it, {:.4} s: {}",
        s.status, s.tf, s.stats.iterations, s.stats.wall_time, s.message
    );
    if s.is_success() {
        assert!(rel(s.tf, base.tf) <= 0.02, "tf {}", s.tf);
    } else {
        assert_eq!(s.status, Status::LocallyInfeasible, "{}", s.message);
        assert!(s.message.contains("over-determined"), "{}", s.message);
        assert!(
            s.stats.iterations <= 60,
            "{} iterations",
            s.stats.iterations
        );
    }
}

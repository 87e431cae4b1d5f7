//! Moving discs in the transcriptions: derivatives w.r.t. a free `t_f` against
//! central differences, a disc that sits still against the same static circle,
//! a crossing disc solved by both methods, dimensions and validation.

use crate::geometry::{ConstraintForm, MovingDisc, Obstacle, Obstacles};
use crate::model::Unicycle;
use crate::nlp::{Dims, NlpProblem, Pattern};
use crate::problem::{FinalTime, Problem, ProblemBuilder, ProblemError};
use crate::scenarios::{RobotCase, robot_obstacle};
use crate::transcribe::{
    Baseline, Guess, Prey, ReferencePoint, SolveOptions, TranscribedNlp, Transcription, Vmc, solve,
};

fn dense(p: &Pattern, vals: &[f64], nrows: usize, ncols: usize) -> Vec<f64> {
    let mut m = vec![0.0; nrows * ncols];
    for ((&i, &j), v) in p.rows().iter().zip(p.cols()).zip(vals) {
        m[i * ncols + j] += v;
    }
    m
}

/// The inequality Jacobian against central differences of the constraints, and
/// (when `hessian`) the exact Lagrangian Hessian against differences of the
/// Lagrangian's gradient.
fn check_against_differences<N: NlpProblem>(nlp: &mut N, x: &[f64], hessian: bool) {
    let Dims { n, m_eq, m_ineq } = nlp.dims();
    let (pe, pi) = nlp.jacobian_pattern();
    let jac = |nlp: &mut N, x: &[f64]| {
        let (mut je, mut ji) = (vec![0.0; pe.len()], vec![0.0; pi.len()]);
        nlp.jacobian_values(x, &mut je, &mut ji).unwrap();
        (dense(&pe, &je, m_eq, n), dense(&pi, &ji, m_ineq, n))
    };
    let (_, ji) = jac(nlp, x);
    let mu: Vec<f64> = (0..m_ineq).map(|i| 0.2 + (i % 3) as f64 * 0.4).collect();
    let lag_grad = |nlp: &mut N, x: &[f64]| -> Vec<f64> {
        let (_, ji) = jac(nlp, x);
        (0..n)
            .map(|j| (0..m_ineq).map(|i| mu[i] * ji[i * n + j]).sum())
            .collect()
    };
    let hd = nlp.hessian_pattern().filter(|_| hessian).map(|ph| {
        let mut hv = vec![0.0; ph.len()];
        nlp.hessian_values(x, 0.0, &vec![0.0; m_eq], &mu, &mut hv)
            .unwrap();
        dense(&ph, &hv, n, n)
    });
    let (mut ce, mut cp, mut cm) = (vec![0.0; m_eq], vec![0.0; m_ineq], vec![0.0; m_ineq]);
    let mut xp = x.to_vec();
    for j in 0..n {
        let h = 1e-6 * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        nlp.constraints(&xp, &mut ce, &mut cp).unwrap();
        let lp = lag_grad(nlp, &xp);
        xp[j] = x[j] - h;
        nlp.constraints(&xp, &mut ce, &mut cm).unwrap();
        let lm = lag_grad(nlp, &xp);
        xp[j] = x[j];
        for i in 0..m_ineq {
            let fd = (cp[i] - cm[i]) / (2.0 * h);
            let ex = ji[i * n + j];
            assert!(
                (fd - ex).abs() < 1e-5 * (1.0 + fd.abs()),
                "J_I[{i},{j}]: {fd} vs {ex}"
            );
        }
        if let Some(hd) = &hd {
            for i in j..n {
                let fd = (lp[i] - lm[i]) / (2.0 * h);
                let ex = hd[i * n + j];
                assert!(
                    (fd - ex).abs() < 1e-4 * (1.0 + fd.abs()),
                    "H[{i},{j}]: {fd} vs {ex}"
                );
            }
        }
    }
}

/// A disc of radius 1 crossing the robot's straight line from `[9, 1]` to
/// `[1, 9]` over 120 s: it reaches the line's midpoint `[5, 5]` at 60 s, when
/// the robot would be there too (113 s for the whole line at 0.1 m/s).
fn crossing() -> MovingDisc {
    let times: Vec<f64> = (0..=12).map(|i| 10.0 * i as f64).collect();
    let points = times
        .iter()
        .map(|t| [9.0 - 8.0 * t / 120.0, 1.0 + 8.0 * t / 120.0])
        .collect();
    MovingDisc::new(times, points, 1.0).unwrap()
}

fn robot_builder(obstacles: Obstacles) -> ProblemBuilder<Unicycle> {
    Problem::builder(Unicycle::default())
        .final_time(FinalTime::free(120.0))
        .initial_position(vec![1.0, 1.0])
        .initial_heading(std::f64::consts::FRAC_PI_4)
        .final_position(vec![9.0, 9.0])
        .control_bounds(
            Unicycle::control_bounds(0.1, 135f64.to_radians())
                .unwrap()
                .to_vec(),
        )
        .obstacles(obstacles)
}

fn c1_static() -> Obstacles {
    let (c, r) = robot_obstacle(1);
    Obstacles::new(vec![Obstacle::circle(c, r, 0.0).unwrap()], 0.0).unwrap()
}

fn c1_moving() -> MovingDisc {
    let (c, r) = robot_obstacle(1);
    MovingDisc::stationary(c, r).unwrap()
}

/// The straight-line prey: its subspace has to bend around the discs, so
/// their rows are active (a prey on a detour guess can pass them clear).
fn vmc() -> Vmc {
    Vmc {
        prey: Prey::StraightLine,
        reference: ReferencePoint::Fixed(RobotCase::One.vmc_reference_point().to_vec()),
    }
}

fn wiggled(x0: &[f64]) -> Vec<f64> {
    x0.iter()
        .enumerate()
        .map(|(i, v)| v + 0.03 * ((i as f64 * 1.3).sin()))
        .collect()
}

/// Rows between the nodes on a moving disc depend on `t_f` through the
/// disc's position at `t_0 + s (t_f − t_0)`: their Jacobian (both methods)
/// and the baseline's exact Hessian against differences.
#[test]
fn rows_between_the_nodes_on_a_moving_disc_differentiate_through_the_final_time() {
    use super::clearance::{ClearanceRow, Keep, WithClearance};
    let p = robot_builder(Obstacles::default())
        .moving_obstacles(vec![crossing()])
        .build()
        .unwrap();
    let guess = Guess::Polyline(vec![vec![6.0, 3.0]]);
    let o = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    for nodes in [7, 9] {
        let sol = solve(&Baseline::new(), &p, nodes, &guess, &o).unwrap();
        let rows: Vec<ClearanceRow> = [0.31, 0.55, 0.8]
            .iter()
            .map(|&s| ClearanceRow::at(&sol, Keep::Moving(0), s).unwrap())
            .collect();
        let mut nlp = Baseline::new().transcribe(&p, nodes, &guess).unwrap();
        let x = wiggled(nlp.initial_point());
        let mut with =
            WithClearance::new(&mut nlp, &p, rows.clone(), ConstraintForm::default()).unwrap();
        check_against_differences(&mut with, &x, true);
        let mut nlp = vmc().transcribe(&p, nodes, &guess).unwrap();
        let x = wiggled(nlp.initial_point());
        let mut with = WithClearance::new(&mut nlp, &p, rows, ConstraintForm::default()).unwrap();
        check_against_differences(&mut with, &x, false);
    }
}

#[test]
fn moving_rows_differentiate_through_the_final_time() {
    let p = robot_builder(c1_static())
        .moving_obstacles(vec![crossing()])
        .build()
        .unwrap();
    let guess = Guess::Polyline(vec![vec![6.0, 3.0]]);
    let mut nlp = Baseline::new().transcribe(&p, 7, &guess).unwrap();
    let x = wiggled(nlp.initial_point());
    check_against_differences(&mut nlp, &x, true);
    let mut nlp = vmc().transcribe(&p, 9, &guess).unwrap();
    let x = wiggled(nlp.initial_point());
    check_against_differences(&mut nlp, &x, false);
    // The t_f column of a moving row is not zero: the node times move with t_f.
    let (_, pi) = nlp.jacobian_pattern();
    let tf_col = nlp.dims().n - 1;
    assert!(pi.cols().contains(&tf_col));
}

#[test]
fn dimensions_count_the_moving_rows() {
    let with = robot_builder(c1_static())
        .moving_obstacles(vec![crossing(), crossing()])
        .build()
        .unwrap();
    let without = robot_builder(c1_static()).build().unwrap();
    let g = Guess::StraightLine;
    let (b1, b0) = (
        Baseline::new()
            .transcribe(&with, 8, &g)
            .unwrap()
            .dimensions(),
        Baseline::new()
            .transcribe(&without, 8, &g)
            .unwrap()
            .dimensions(),
    );
    // every node, both discs
    assert_eq!(b1.inequalities - b0.inequalities, 16);
    assert_eq!(
        (b1.parameters, b1.equalities),
        (b0.parameters, b0.equalities)
    );
    let (v1, v0) = (
        vmc().transcribe(&with, 8, &g).unwrap().dimensions(),
        vmc().transcribe(&without, 8, &g).unwrap().dimensions(),
    );
    // interior nodes only: the end points are fixed by the boundary conditions
    assert_eq!(v1.inequalities - v0.inequalities, 12);
    assert_eq!(v1.parameters, v0.parameters);
}

#[test]
fn a_disc_that_sits_still_is_the_static_circle() {
    let fixed = robot_builder(c1_static()).build().unwrap();
    let moving = robot_builder(Obstacles::default())
        .moving_obstacles(vec![c1_moving()])
        .build()
        .unwrap();
    let guess = Guess::Polyline(vec![vec![2.6, 7.4]]);
    // the node rows alone, then with the rows between the nodes too
    let nodal = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    for o in [nodal, SolveOptions::default()] {
        a_disc_that_sits_still_is_the_static_circle_with(&fixed, &moving, &guess, &o);
    }
}

fn a_disc_that_sits_still_is_the_static_circle_with(
    fixed: &Problem<Unicycle>,
    moving: &Problem<Unicycle>,
    guess: &Guess,
    o: &SolveOptions,
) {
    for (name, a, b) in [
        (
            "vmc",
            solve(&vmc(), fixed, 15, guess, o).unwrap(),
            solve(&vmc(), moving, 15, guess, o).unwrap(),
        ),
        (
            "baseline",
            solve(&Baseline::new(), fixed, 12, guess, o).unwrap(),
            solve(&Baseline::new(), moving, 12, guess, o).unwrap(),
        ),
    ] {
        assert!(
            a.converged_at_nodes() && b.converged_at_nodes(),
            "{name}: {:?} {:?}",
            a.status,
            b.status
        );
        assert_eq!(a.stats.clearance_rows, b.stats.clearance_rows, "{name}");
        assert_eq!(a.status, b.status, "{name}");
        assert!(
            (a.tf - b.tf).abs() < 1e-6 * a.tf,
            "{name}: {} vs {}",
            a.tf,
            b.tf
        );
        for (p, q) in a.positions.iter().zip(&b.positions) {
            assert!(
                (p[0] - q[0]).abs() < 1e-5 && (p[1] - q[1]).abs() < 1e-5,
                "{name}"
            );
        }
        // the same closest approach, reported by the static and the moving check
        let (s, m) = (
            a.check.dense.as_ref().unwrap().obstacles[0],
            b.check.moving_dense[0],
        );
        assert!(
            (s.clearance - m.clearance).abs() < 1e-6,
            "{name}: {s:?} {m:?}"
        );
        assert!((a.check.max_penetration() - b.check.max_penetration()).abs() < 1e-6);
    }
}

#[test]
fn both_methods_avoid_a_crossing_disc() {
    let free = robot_builder(Obstacles::default()).build().unwrap();
    let p = robot_builder(Obstacles::default())
        .moving_obstacles(vec![crossing()])
        .build()
        .unwrap();
    // the node rows alone: the contact is at a node
    let o = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    let straight = solve(&vmc(), &free, 12, &Guess::StraightLine, &o).unwrap();
    assert!(straight.is_success());
    // Without the disc the straight line meets it (at about 57 s).
    let d = crossing();
    let hit = (0..=1000)
        .map(|i| straight.tf * i as f64 / 1000.0)
        .map(|t| {
            let s = straight.interpolate(t).unwrap().state;
            d.clearance([s[0], s[1]], t, 0.0)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(hit < -0.5, "{hit}");
    let guess = Guess::Polyline(vec![vec![3.0, 6.5]]);
    for (name, s) in [
        ("vmc", solve(&vmc(), &p, 15, &guess, &o).unwrap()),
        (
            "baseline",
            solve(&Baseline::new(), &p, 12, &guess, &o).unwrap(),
        ),
    ] {
        assert!(
            s.converged_at_nodes(),
            "{name}: {:?} {}",
            s.status,
            s.message
        );
        assert!(s.check.max_node_penetration() < 1e-6, "{name}");
        // Between nodes the interpolant can cut into a disc that moves a long way
        // between node times; the dense check reports it, and agrees with brute
        // force on a 20 000-point sampling.
        let brute = (0..=20_000)
            .map(|i| s.tf * i as f64 / 20_000.0)
            .map(|t| {
                let x = s.interpolate(t).unwrap().state;
                d.clearance([x[0], x[1]], t, 0.0)
            })
            .fold(f64::INFINITY, f64::min);
        let dense = s.check.moving_dense[0].clearance;
        eprintln!("{name}: tf {:.3}, dense clearance {dense:.4}", s.tf);
        assert!(
            dense <= brute + 1e-9 && dense > brute - 1e-5,
            "{name}: {dense} vs {brute}"
        );
        // the disc is active: the path is longer than the free straight line
        assert!(
            s.tf > straight.tf + 1.0,
            "{name}: {} vs {}",
            s.tf,
            straight.tf
        );
        let m = s.check.moving_nodes[0];
        assert!(
            m.clearance.abs() < 1e-4,
            "{name}: touches the disc at a node: {m:?}"
        );
    }
    // With the defaults, rows between the nodes where a path cut the disc:
    // clear on the dense check, and no faster than the nodal minimum.
    let d0 = SolveOptions::default();
    for (name, nodal, s) in [
        (
            "vmc",
            solve(&vmc(), &p, 15, &guess, &o).unwrap(),
            solve(&vmc(), &p, 15, &guess, &d0).unwrap(),
        ),
        (
            "baseline",
            solve(&Baseline::new(), &p, 12, &guess, &o).unwrap(),
            solve(&Baseline::new(), &p, 12, &guess, &d0).unwrap(),
        ),
    ] {
        eprintln!(
            "{name}: {:?} -> {:?} with {} rows, tf {:.4} -> {:.4}, dense clearance {:.4} -> {:.4}",
            nodal.status,
            s.status,
            s.stats.clearance_rows,
            nodal.tf,
            s.tf,
            nodal.check.moving_dense[0].clearance,
            s.check.moving_dense[0].clearance
        );
        assert!(s.is_success(), "{name}: {:?} {}", s.status, s.message);
        if nodal.status == crate::nlp::Status::ViolatedBetweenNodes {
            assert!(s.stats.clearance_rows > 0, "{name}");
            assert!(s.tf >= nodal.tf - 1e-6 * nodal.tf, "{name}");
        }
    }
}

#[test]
fn builder_rejects_moving_discs_that_cannot_fit() {
    let field = |e: ProblemError| match e {
        ProblemError::Invalid { field, .. } => field,
        other => panic!("unexpected {other:?}"),
    };
    let on_start = MovingDisc::new(vec![0.0, 10.0], vec![[1.5, 1.0], [5.0, 1.0]], 1.0).unwrap();
    let e = robot_builder(Obstacles::default())
        .moving_obstacles(vec![crossing(), on_start])
        .build()
        .unwrap_err();
    assert_eq!(field(e.clone()), "moving_obstacles[1]");
    assert!(e.to_string().contains("initial.position"), "{e}");
    // it leaves the start, but ends on the goal and waits there
    let to_goal = MovingDisc::new(vec![0.0, 10.0], vec![[5.0, 1.0], [9.0, 9.5]], 1.0).unwrap();
    let e = robot_builder(Obstacles::default())
        .moving_obstacles(vec![to_goal])
        .build()
        .unwrap_err();
    assert_eq!(field(e.clone()), "moving_obstacles[0]");
    assert!(e.to_string().contains("final.position"), "{e}");
    let e = Problem::builder(crate::model::DoubleIntegrator::new(1).unwrap())
        .moving_obstacles(vec![crossing()])
        .build()
        .unwrap_err();
    assert_eq!(field(e), "moving_obstacles");
}

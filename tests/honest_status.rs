//! A solve is a success only when its path is valid between the nodes too:
//! the dense check's violations beyond `SolveOptions::check_tolerance` turn a
//! converged SQP into `Status::ViolatedBetweenNodes`.

use vmc::nlp::Status;
use vmc::scenarios::{RobotCase, breakwell, robot};
use vmc::solution::CheckTolerance;
use vmc::transcribe::{
    Baseline, Bvmc, Guess, ReferencePoint, SolveOptions, TranscribeError, Transcription, Vmc,
    detour_guesses, solve, solve_multistart,
};

fn vmc(case: RobotCase) -> Vmc {
    Vmc {
        reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
        ..Vmc::default()
    }
}

/// Polynomial VMC on robot Case 2 from the straight line converges at the
/// nodes on a path that zig-zags through C2 between them: not a success, and
/// the message names the obstacle. With the tests off the same point is
/// `Solved`, bit for bit. (No obstacle rows between the nodes here: the
/// status is what this test is about.)
#[test]
fn a_path_through_an_obstacle_between_nodes_is_not_solved() {
    let p = robot(RobotCase::Two).unwrap();
    let o = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    let s = solve(&vmc(RobotCase::Two), &p, 25, &Guess::StraightLine, &o).unwrap();
    assert!(s.converged_at_nodes(), "{:?}", s.stats.sqp_status);
    assert_eq!(s.status, Status::ViolatedBetweenNodes);
    assert!(!s.is_success());
    assert!(s.check.max_node_penetration() < 1e-6, "clear at the nodes");
    // C2 has radius 2: the cut goes most of the way through it
    let depth = s.check.max_penetration();
    assert!(depth > 1.0, "depth {depth}");
    // the message names the worst cut relative to its obstacle's depth
    let v = s.violation(&p, &o.check_tolerance).unwrap();
    let j: usize = v.what.strip_prefix("obstacle ").unwrap().parse().unwrap();
    let clearance = s.check.dense.as_ref().unwrap().obstacles[j].clearance;
    assert_eq!(v.amount, -clearance);
    let radius = [2.0, 1.0, 0.5f64.sqrt()][j];
    assert!((v.tolerance - 0.01 * radius).abs() < 1e-12, "{v:?}");
    assert!(v.amount > 10.0 * v.tolerance, "{v:?}");
    assert!(s.message.contains(&v.what), "{}", s.message);

    // (the zig-zag also overshoots the speed bound by 11 % of its range)
    let lax = SolveOptions {
        check_tolerance: CheckTolerance {
            obstacle: f64::INFINITY,
            bound: f64::INFINITY,
        },
        ..o.clone()
    };
    let same = solve(&vmc(RobotCase::Two), &p, 25, &Guess::StraightLine, &lax).unwrap();
    assert_eq!(same.status, s.stats.sqp_status);
    assert_eq!(same.cost, s.cost);
}

/// The baseline's best route on Case 1 at 25 nodes cuts C1 by less than 1 %
/// of its radius between the nodes: `Solved`. The multistart keeps it.
#[test]
fn a_path_within_the_tolerance_is_solved() {
    let p = robot(RobotCase::One).unwrap();
    let o = SolveOptions::default();
    let ms = solve_multistart(&Baseline::default(), &p, 25, &detour_guesses(&p, 4), &o).unwrap();
    let s = &ms.best;
    assert_eq!(s.status, Status::Solved, "{}", s.message);
    let depth = s.check.max_penetration();
    assert!(depth < 0.01 * 2.0, "depth {depth}");
    assert!(s.violation(&p, &o.check_tolerance).is_none());
}

/// Breakwell's state bound `x ≤ 1/9` overshoots between 10 nodes by about
/// 1.4 % of its scale (`1/9`): within the default 5 %, beyond 1 %.
#[test]
fn a_bound_overshoot_beyond_its_tolerance_is_named() {
    let p = breakwell(1.0 / 9.0).unwrap();
    let solve_with = |bound: f64| {
        let o = SolveOptions {
            check_tolerance: CheckTolerance {
                bound,
                ..CheckTolerance::default()
            },
            ..SolveOptions::default()
        };
        solve(&Baseline::default(), &p, 10, &Guess::StraightLine, &o).unwrap()
    };
    let default = solve_with(0.05);
    assert_eq!(default.status, Status::Solved);
    let amount = default.check.max_bound_violation();
    assert!(
        amount > 0.01 / 9.0 && amount < 0.05 / 9.0,
        "overshoot {amount}"
    );
    let strict = solve_with(0.01);
    assert_eq!(strict.status, Status::ViolatedBetweenNodes);
    assert!(strict.message.contains("state x"), "{}", strict.message);
    assert_eq!(strict.cost, default.cost);
}

#[test]
fn a_negative_tolerance_is_a_named_error() {
    let p = breakwell(1.0 / 9.0).unwrap();
    let o = SolveOptions {
        check_tolerance: CheckTolerance {
            obstacle: -0.1,
            ..CheckTolerance::default()
        },
        ..SolveOptions::default()
    };
    let e = solve(&Baseline::default(), &p, 10, &Guess::StraightLine, &o).unwrap_err();
    assert!(matches!(e, TranscribeError::Solution(_)), "{e:?}");
    assert!(e.to_string().contains("check_tolerance.obstacle"), "{e}");
}

/// Robot Case 3's minimum at 25 nodes cuts into the obstacles between the
/// nodes for every method (1–4 % of an obstacle's depth). With the rounds
/// (the defaults without the rows predicted from the route, which
/// `clearance::tests` checks, and with them)
/// the solve adds obstacle rows at the cuts and solves again: clear on the
/// dense check, at a cost no lower than the cut path's (the rows only
/// constrain it) and, for the baseline, within 5e-4 of the 100-node optimum
/// (an independent, finer transcription whose own cuts are below 1e-4 of
/// an obstacle's depth; measured 3.2e-4 above it: a degree-24 path that is
/// clear everywhere costs that much more than one clear at its nodes).
#[test]
fn obstacle_rows_between_the_nodes_clear_robot_case_3() {
    let p = robot(RobotCase::Three).unwrap();
    let rounds = SolveOptions {
        predict_clearance: false,
        ..SolveOptions::default()
    };
    let without = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    fn check<T: Transcription<vmc::model::Unicycle>>(
        method: &T,
        p: &vmc::problem::Problem<vmc::model::Unicycle>,
        defaults: &SolveOptions,
        without: &SolveOptions,
    ) -> f64 {
        let name = method.name();
        let cut = solve(method, p, 25, &Guess::Route, without).unwrap();
        assert_eq!(
            cut.status,
            Status::ViolatedBetweenNodes,
            "{name}: {}",
            cut.message
        );
        assert_eq!(cut.stats.clearance_rows, 0);
        let s = solve(method, p, 25, &Guess::Route, defaults).unwrap();
        assert_eq!(s.status, Status::Solved, "{name}: {}", s.message);
        assert!(s.stats.clearance_rows > 0, "{name}");
        assert!(s.check.max_node_penetration() < 1e-6, "{name}");
        assert!(
            s.violation(p, &defaults.check_tolerance).is_none(),
            "{name}"
        );
        // the rows constrain the same minimum: not cheaper, barely dearer
        assert!(
            s.cost >= cut.cost - 1e-6 * cut.cost,
            "{name}: {} < {}",
            s.cost,
            cut.cost
        );
        assert!(
            s.cost <= cut.cost * 1.01,
            "{name}: {} vs {}",
            s.cost,
            cut.cost
        );
        assert!(
            s.stats.iterations > cut.stats.iterations,
            "{name}: both solves counted"
        );
        // the default, rows predicted before the first solve: as clear,
        // within the same 1 % of the cut path
        let d = solve(method, p, 25, &Guess::Route, &SolveOptions::default()).unwrap();
        assert_eq!(d.status, Status::Solved, "{name}: {}", d.message);
        assert!(d.check.max_node_penetration() < 1e-6, "{name}");
        assert!(
            d.cost >= cut.cost - 1e-6 * cut.cost && d.cost <= cut.cost * 1.01,
            "{name}: {} vs {}",
            d.cost,
            cut.cost
        );
        s.cost
    }
    let base = check(&Baseline::default(), &p, &rounds, &without);
    check(&Vmc::default(), &p, &rounds, &without);
    check(&Bvmc::default(), &p, &rounds, &without);
    let fine = solve(&Baseline::default(), &p, 100, &Guess::Route, &without).unwrap();
    assert!(fine.converged_at_nodes(), "{}", fine.message);
    assert!(
        (base - fine.cost).abs() < 5e-4 * fine.cost,
        "25 nodes with rows {base} against 100 nodes {}",
        fine.cost
    );
}

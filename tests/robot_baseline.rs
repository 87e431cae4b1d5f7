//! Minimum-time robot, Cases 1–3 (Sec. 8.2), with the LGL baseline and the
//! library's multi-start over geometric detour guesses.

use vmc::geometry::PassSide;
use vmc::nlp::HessianMode;
use vmc::scenarios::{RobotCase, robot};
use vmc::solution::Solution;
use vmc::transcribe::{Baseline, SolveOptions, detour_guesses, solve, solve_multistart};

fn best(case: RobotCase, nodes: usize) -> (Solution, usize) {
    let p = robot(case).unwrap();
    let guesses = detour_guesses(&p, 4);
    // the dissertation's NLP: the obstacles kept out at the nodes only
    let nodal = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    let ms = solve_multistart(&Baseline::new(), &p, nodes, &guesses, &nodal).unwrap();
    for a in &ms.attempts {
        eprintln!(
            "  case {} {nodes}: {:?} tf {:.4} it {} sides {:?}",
            case.number(),
            a.status,
            a.tf,
            a.iterations,
            a.sides
        );
    }
    (ms.best, guesses.len())
}

fn check_case(case: RobotCase, sides: &[PassSide]) {
    for (nodes, reported) in case.baseline_indices() {
        let (sol, tried) = best(case, nodes);
        assert!(
            sol.converged_at_nodes(),
            "case {} {nodes}: {:?}",
            case.number(),
            sol.status
        );
        let diff = (sol.tf - reported) / reported;
        eprintln!(
            "case {} {nodes} nodes: tf {:.4} (dissertation {reported}, {:+.3} %), {} it, {:.1} ms best solve (eval {:.1}, QP {:.1}, other {:.1} ms), {} guesses, node pen. {:.1e}, dense pen. {:.3e}, sides {:?}",
            case.number(),
            sol.tf,
            100.0 * diff,
            sol.stats.iterations,
            1e3 * sol.stats.wall_time,
            1e3 * sol.stats.timings.evaluation,
            1e3 * sol.stats.timings.qp,
            1e3 * sol.stats.timings.other,
            tried,
            sol.check.max_node_penetration(),
            sol.check.max_penetration(),
            sol.check.sides()
        );
        assert!(sol.check.max_node_penetration() < 1e-6);
        // 1 % is the tables' own consistency, not our accuracy: Tables 8.3 and
        // 8.4 print the same baseline indices at 10, 15 and 25 nodes for Case 2
        // and Case 3 (121.9482, 121.9222, 121.8265), though Case 3 has one more
        // obstacle on the route, so one of them is a copy. Measured (nodal
        // NLP, detours): Case 1 −0.86 % at 10 nodes, within 0.21 % from 15;
        // Case 2 −0.46 to −0.67 %; Case 3 −0.20 to +0.29 %.
        assert!(
            diff.abs() < 0.01,
            "case {} {nodes}: tf {}",
            case.number(),
            sol.tf
        );
        if !sides.is_empty() {
            assert_eq!(sol.check.sides(), sides, "case {} {nodes}", case.number());
        }
    }
}

/// The default (hybrid) Hessian reaches the minimum that BFGS alone reaches
/// from the same guess, and ends with Newton steps.
#[test]
fn hybrid_hessian_reaches_the_bfgs_minimum() {
    for case in RobotCase::ALL {
        let p = robot(case).unwrap();
        let guess = detour_guesses(&p, 4).remove(0);
        for nodes in [10, 25] {
            let mut bfgs = SolveOptions::default();
            bfgs.sqp.hessian = HessianMode::Bfgs;
            let reference = solve(&Baseline::new(), &p, nodes, &guess, &bfgs).unwrap();
            let hybrid = solve(
                &Baseline::new(),
                &p,
                nodes,
                &guess,
                &SolveOptions::default(),
            )
            .unwrap();
            let tag = format!("case {} {nodes}", case.number());
            eprintln!(
                "{tag}: tf {:.8} in {} BFGS iterations, {:.8} in {} hybrid ({} exact)",
                reference.tf,
                reference.stats.iterations,
                hybrid.tf,
                hybrid.stats.iterations,
                hybrid.stats.exact_hessian_iterations
            );
            assert!(
                reference.converged_at_nodes() && hybrid.converged_at_nodes(),
                "{tag}"
            );
            assert_eq!(hybrid.stats.hessian, HessianMode::Hybrid, "{tag}");
            assert!(hybrid.stats.exact_hessian_iterations > 0, "{tag}");
            assert!(
                (hybrid.tf - reference.tf).abs() <= 1e-6 * reference.tf,
                "{tag}: {} against {}",
                hybrid.tf,
                reference.tf
            );
        }
    }
}

#[test]
fn case_1() {
    check_case(RobotCase::One, &[]);
}

#[test]
fn case_2_passes_south_east() {
    check_case(RobotCase::Two, &[PassSide::Right; 3]);
}

#[test]
fn case_3_passes_north_west() {
    check_case(RobotCase::Three, &[PassSide::Left; 4]);
}

//! Minimum-time robot (Sec. 8.2) by polynomial VMC with the dissertation's
//! reference points and the library's multi-start over its routes and
//! geometric detours, the prey on each guess ([`Prey::Guess`], the default).
//!
//! The dissertation's straight-line prey cannot reach Tables 8.3–8.4's VMC
//! indices: it fixes the path's pace along the line, and with the far
//! reference points the PCPs move the path across the line only, so the
//! detours around C2 and C4 (on the line) cost more than the indices allow
//! (benches/RESULTS.md, "Polynomial VMC on robot Cases 2 and 3").

mod common;

use vmc::scenarios::{RobotCase, robot};
use vmc::solution::{MethodData, Solution};
use vmc::transcribe::{
    Guess, Prey, ReferencePoint, SolveOptions, TranscribedNlp, Transcription, Vmc, detour_guesses,
    route_guesses, solve_multistart,
};

fn vmc(case: RobotCase) -> Vmc {
    Vmc {
        reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
        ..Vmc::default()
    }
}

/// The four shortest routes, then four geometric detours.
fn guesses(case: RobotCase) -> Vec<Guess> {
    let p = robot(case).unwrap();
    let mut g = route_guesses(&p, 4);
    g.extend(detour_guesses(&p, 4));
    g
}

/// The dissertation's NLP: the obstacles kept out at the nodes only.
fn at_the_nodes() -> SolveOptions {
    SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    }
}

fn best(method: &Vmc, case: RobotCase, nodes: usize, options: &SolveOptions) -> Solution {
    let p = robot(case).unwrap();
    let ms = solve_multistart(method, &p, nodes, &guesses(case), options).unwrap();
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
    ms.best
}

/// Table 8.2: at every node count VMC is solved, clear of the obstacle at the
/// nodes, no better than our own baseline on the same NLP minus its
/// discretization error ([`common::full_space_floor`]), and no worse than
/// the dissertation's VMC index.
#[test]
fn case_1_within_the_dissertations_gap() {
    let case = RobotCase::One;
    for ((nodes, baseline), (_, reported)) in
        case.baseline_indices().into_iter().zip(case.vmc_indices())
    {
        let s = best(&vmc(case), case, nodes, &at_the_nodes());
        assert!(
            s.converged_at_nodes(),
            "{nodes} nodes: {:?} {}",
            s.status,
            s.message
        );
        eprintln!(
            "case 1 {nodes} nodes: tf {:.4} (dissertation VMC {reported}, baseline {baseline}), {} it, node pen. {:.1e}, dense pen. {:.3e}, sides {:?}",
            s.tf,
            s.stats.iterations,
            s.check.max_node_penetration(),
            s.check.max_penetration(),
            s.check.sides()
        );
        assert!(s.check.max_node_penetration() < 1e-6, "{nodes} nodes");
        let p = robot(case).unwrap();
        let (own, floor) =
            common::full_space_floor(&p, nodes, &detour_guesses(&p, 4), &at_the_nodes());
        assert!(
            s.tf >= floor && s.tf <= reported,
            "{nodes} nodes: tf {} (our baseline {own}, floor {floor})",
            s.tf
        );
        assert!(matches!(s.extras, MethodData::Vmc { .. }));
    }
}

/// Tables 8.3–8.4's VMC indices for Cases 2 and 3, with the dissertation's
/// reference points, reached with the prey on the guess by paths clear of
/// the obstacles everywhere (the dissertation's NLP kept them out at the
/// nodes only), and no better than our baseline on the same NLP minus its
/// discretization error.
#[test]
fn cases_2_and_3_reach_the_dissertations_vmc_indices() {
    let everywhere = SolveOptions::default();
    for case in [RobotCase::Two, RobotCase::Three] {
        let p = robot(case).unwrap();
        for (nodes, reported) in case.vmc_indices() {
            let s = best(&vmc(case), case, nodes, &everywhere);
            eprintln!(
                "case {} {nodes} nodes: tf {:.4} (dissertation VMC {reported})",
                case.number(),
                s.tf
            );
            assert!(s.is_success(), "{:?} {}", s.status, s.message);
            let (own, floor) = common::full_space_floor(&p, nodes, &guesses(case), &everywhere);
            assert!(
                s.tf >= floor,
                "{nodes} nodes: tf {} (our baseline {own}, floor {floor})",
                s.tf
            );
            assert!(
                s.tf <= reported * (1.0 + 1e-4),
                "case {} {nodes} nodes: tf {} above {reported}",
                case.number(),
                s.tf
            );
        }
    }
}

/// The cause of the gap: with the dissertation's straight-line prey the same
/// multi-start lands above Tables 8.3–8.4's 25-node VMC indices (the PCPs
/// cannot change the path's pace along the line), and its subspace is one
/// the default prey's multi-start can leave.
#[test]
fn a_straight_line_prey_stays_above_the_dissertations_indices() {
    for case in [RobotCase::Two, RobotCase::Three] {
        let line = Vmc {
            prey: Prey::StraightLine,
            ..vmc(case)
        };
        let (nodes, reported) = case.vmc_indices()[3];
        let on_line = best(&line, case, nodes, &at_the_nodes());
        let on_guess = best(&vmc(case), case, nodes, &at_the_nodes());
        assert!(on_line.converged_at_nodes(), "{:?}", on_line.status);
        assert!(
            on_line.tf > reported && on_guess.tf < reported,
            "case {}: straight-line prey {}, prey on the guess {}, dissertation {reported}",
            case.number(),
            on_line.tf,
            on_guess.tf
        );
    }
}

/// A previous solution as the guess reproduces its PCPs and final time.
#[test]
fn warm_start_from_a_solution() {
    let p = robot(RobotCase::One).unwrap();
    let s = best(&vmc(RobotCase::One), RobotCase::One, 10, &at_the_nodes());
    assert!(s.converged_at_nodes(), "{:?}", s.status);
    let mut nlp = vmc(RobotCase::One)
        .transcribe(&p, 10, &Guess::Solution(Box::new(s.clone())))
        .unwrap();
    let x0 = nlp.initial_point().to_vec();
    let j0 = vmc::nlp::NlpProblem::objective(&mut nlp, &x0).unwrap();
    assert!((j0 - s.cost).abs() < 1e-9 * s.cost, "{j0} vs {}", s.cost);
}

#[test]
fn dimensions_are_counted_from_the_nlp() {
    let case = RobotCase::Three;
    let p = robot(case).unwrap();
    let nlp = vmc(case).transcribe(&p, 25, &Guess::StraightLine).unwrap();
    let d = nlp.dimensions();
    // 23 free PCPs + t_f; heading equality; heading sign + 4 obstacles x 23
    // interior nodes + (speed, 2 turn rate) x 25 nodes
    assert_eq!(
        (
            d.parameters,
            d.equalities,
            d.inequalities,
            d.bounded_parameters
        ),
        (24, 1, 1 + 92 + 75, 1)
    );
}

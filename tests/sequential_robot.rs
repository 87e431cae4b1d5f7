//! Sequential VMC (Algorithm 4.1) on the minimum-time robot, Cases 1–3 at
//! 10/15/20/25 nodes (Tables 8.5–8.7), against our own LGL baseline at the same
//! node count (its best over the geometric detour guesses).
//!
//! The dissertation's three VMC runs improve t_f by 0.01–0.7 %; these runs
//! start from polynomial VMC with the dissertation's reference points (Cases 2
//! and 3 land 5–8 % above the baseline) and must end at least as close to the
//! baseline as the dissertation's third run, with t_f never increasing.

mod common;

use vmc::scenarios::{RobotCase, robot};
use vmc::solution::{MethodData, SequentialStop, Solution};
use vmc::transcribe::{
    Baseline, Prey, ReferencePoint, Sequential, SolveOptions, Vmc, detour_guesses, solve_multistart,
};

/// The dissertation's NLP: the obstacles kept out at the nodes only (Tables
/// 8.5–8.7 are of Algorithm 4.1 without rows between the nodes).
fn nodal() -> SolveOptions {
    SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    }
}

fn baseline(case: RobotCase, nodes: usize) -> Solution {
    let p = robot(case).unwrap();
    let ms = solve_multistart(
        &Baseline::new(),
        &p,
        nodes,
        &detour_guesses(&p, 4),
        &nodal(),
    )
    .unwrap();
    assert!(
        ms.best.converged_at_nodes(),
        "baseline {nodes}: {:?}",
        ms.best.status
    );
    ms.best
}

fn check_case(case: RobotCase) {
    let p = robot(case).unwrap();
    let guesses = detour_guesses(&p, 4);
    let method = Sequential {
        // Algorithm 4.1 from the dissertation's first run: the straight-line
        // prey, whatever the guess.
        vmc: Vmc {
            prey: Prey::StraightLine,
            reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
        },
        ..Sequential::default()
    };
    for col in case.sequential_table() {
        let nodes = col.nodes;
        let base = baseline(case, nodes);
        let sol = method.solve(&p, nodes, &guesses, &nodal()).unwrap();
        let label = format!("case {} {nodes} nodes", case.number());
        let MethodData::Sequential { subspace, history } = &sol.extras else {
            panic!("{label}: {:?}", sol.extras);
        };
        let pct = |tf: f64| 100.0 * (tf - base.tf) / base.tf;
        let runs: Vec<String> = history
            .iterations
            .iter()
            .map(|i| format!("{:.4} ({:+.3} %)", i.tf, pct(i.tf)))
            .collect();
        eprintln!(
            "{label}: baseline {:.4}; runs {}; stop {:?}, {} rejected; dissertation {:?} ({:?} %)",
            base.tf,
            runs.join(", "),
            history.stop,
            history.rejected_steps(),
            col.index,
            col.difference
        );
        assert!(sol.converged_at_nodes(), "{label}: {:?}", sol.status);
        assert_eq!(sol.method, "sequential");
        // three or more improving iterations, t_f never increasing, until the
        // gains are small or the runs are spent
        assert!(
            matches!(
                history.stop,
                SequentialStop::IterationLimit | SequentialStop::SmallImprovement
            ),
            "{label}: {:?}",
            history.stop
        );
        if history.stop == SequentialStop::SmallImprovement {
            let [.., a, b] = &history.iterations[..] else {
                panic!("{label}: a small improvement needs two runs");
            };
            assert!(a.tf - b.tf <= 1e-5 * b.tf, "{label}: {} -> {}", a.tf, b.tf);
        }
        assert!(history.iterations.len() >= 4, "{label}");
        for (k, w) in history.iterations.windows(2).enumerate() {
            assert!(
                w[1].tf <= w[0].tf,
                "{label}: run {} {} > {}",
                k + 1,
                w[1].tf,
                w[0].tf
            );
            assert!(w[1].status.converged_at_nodes() && w[1].xi > 0.0);
            // each rejected step was worse than the run it tried to improve, or failed
            for r in &w[0].rejected {
                assert!(
                    !r.status.converged_at_nodes() || r.cost.is_some_and(|c| c > w[0].cost),
                    "{label}: {r:?}"
                );
            }
        }
        let last = history.iterations.last().unwrap();
        assert_eq!((last.tf, last.cost), (sol.tf, sol.cost));
        // at least as close to the baseline as the dissertation's third run
        let diff = pct(sol.tf);
        assert!(
            diff <= col.difference[2],
            "{label}: {diff:.3} % > {} %",
            col.difference[2]
        );
        // and no better than the full space allows, up to its discretization
        let (_, floor) = common::full_space_floor(&p, nodes, &guesses, &nodal());
        assert!(sol.tf >= floor, "{label}: {} below {floor}", sol.tf);
        assert!(sol.check.max_node_penetration() < 1e-6, "{label}");
        // the final trajectory is a VMC trajectory of its subspace (Eq. 2.1)
        let MethodData::Vmc {
            pcps,
            prey,
            reference,
            ..
        } = subspace.as_ref()
        else {
            panic!("{label}: {subspace:?}");
        };
        for ((r, v), q) in sol.positions.iter().zip(pcps).zip(prey) {
            for c in 0..2 {
                let mc = reference[c] + v * (q[c] - reference[c]);
                assert!((r[c] - mc).abs() < 1e-9, "{label}: {} vs {mc}", r[c]);
            }
        }
    }
}

#[test]
fn case_1() {
    check_case(RobotCase::One);
}

#[test]
fn case_2() {
    check_case(RobotCase::Two);
}

#[test]
fn case_3() {
    check_case(RobotCase::Three);
}

//! Sequential VMC (Algorithm 4.1) on robot Cases 1–3 at 25 nodes: one
//! improving iteration (derivatives, LP P5, line search P6, the warm-started
//! run and the Lemma 3.7 checks, from a stored first VMC run) and the whole
//! method (the first run over the straight line and the detours, then twenty
//! iterations). Each row is the best of `REPEATS` and is followed by its
//! per-stage times as in Table 8.5: the NLP of each run, the partial
//! derivatives and the LP after it.
//!
//! Run: `cargo bench --bench sequential` (`-- case2` etc. for one case). The
//! full tables at every node count: `cargo run --release --example
//! sequential_tables`.

use std::time::Instant;

use vmc::scenarios::{RobotCase, robot};
use vmc::solution::{MethodData, SequentialHistory, Solution};
use vmc::transcribe::{
    Guess, ReferencePoint, Sequential, SolveOptions, Vmc, detour_guesses, solve_multistart,
};

const NODES: usize = 25;
const REPEATS: usize = 5;

fn history(sol: &Solution) -> &SequentialHistory {
    match &sol.extras {
        MethodData::Sequential { history, .. } => history,
        other => panic!("not a sequential solution: {other:?}"),
    }
}

fn best_of<F: FnMut() -> Solution>(mut f: F) -> (Solution, f64) {
    let mut best: Option<(Solution, f64)> = None;
    for _ in 0..REPEATS {
        let clock = Instant::now();
        let s = f();
        let t = clock.elapsed().as_secs_f64();
        if best.as_ref().is_none_or(|b| t < b.1) {
            best = Some((s, t));
        }
    }
    best.expect("at least one repeat")
}

fn stages(h: &SequentialHistory) {
    println!(
        "    | run | t_f (s) | NLP (ms) | derivatives (ms) | LP (ms) | line search (ms) | check (ms) | SQP it |"
    );
    println!("    |---|---|---|---|---|---|---|---|");
    for it in &h.iterations {
        println!(
            "    | {} | {:.4} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
            it.iteration + 1,
            it.tf,
            1e3 * it.nlp_time,
            1e3 * it.derivative_time,
            1e3 * it.lp_time,
            1e3 * it.line_search_time,
            1e3 * it.certify_time,
            it.sqp_iterations
        );
    }
}

fn main() {
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a.starts_with("case"))
        .collect();
    // the dissertation's NLP: the obstacles kept out at the nodes only
    let options = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    for case in RobotCase::ALL {
        let name = format!("case{}", case.number());
        if !filter.is_empty() && !filter.contains(&name) {
            continue;
        }
        let problem = robot(case).expect("robot problem");
        let mut guesses = vec![Guess::StraightLine];
        guesses.extend(detour_guesses(&problem, 4));
        guesses.dedup();
        let vmc = Vmc {
            reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
            ..Vmc::default()
        };
        let first = solve_multistart(&vmc, &problem, NODES, &guesses, &options)
            .expect("first run")
            .best;
        let one = Sequential {
            vmc: vmc.clone(),
            max_iterations: 1,
            ..Sequential::default()
        };
        let (s, t) = best_of(|| one.improve(&problem, &first, &options).expect("iteration"));
        println!(
            "sequential/{name}/{NODES}/one_iteration  {:.2} ms  t_f {:.4} -> {:.4}",
            1e3 * t,
            first.tf,
            s.tf
        );
        stages(history(&s));
        let whole = Sequential {
            vmc,
            ..Sequential::default()
        };
        let (s, t) = best_of(|| {
            whole
                .solve(&problem, NODES, &guesses, &options)
                .expect("sequential")
        });
        let h = history(&s);
        println!(
            "sequential/{name}/{NODES}/whole  {:.2} ms  {} runs, t_f {:.4} -> {:.4}, {:?}",
            1e3 * t,
            h.iterations.len(),
            h.iterations[0].tf,
            s.tf,
            h.stop
        );
        stages(h);
    }
}

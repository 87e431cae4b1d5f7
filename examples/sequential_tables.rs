//! Prints the dissertation's sequential-VMC tables (Tables 8.5–8.7) as this
//! library reproduces them: for each robot case and node count our LGL
//! baseline (best over the straight line and the geometric detours), then every
//! sequential-VMC run with its t_f, its difference % to our baseline and the
//! time of each stage (the run's NLP, then the partial derivatives, the LP P5,
//! the line search P6 and the Lemma 3.7 check that follow it), next to the
//! dissertation's three runs. The first run is polynomial VMC with the
//! dissertation's reference point over the same guesses.
//!
//! Run: `cargo run --release --example sequential_tables [-- --iterations 20
//! --max-box 1 --improvement-tol 1e-5]` (`--improvement-tol 0`: every run
//! up to the iteration limit)
//!
//! The dissertation's difference % refer to one baseline per case
//! ([`RobotCase::sequential_reference`]); ours refer to our baseline at the same
//! node count.

use std::time::Instant;

use vmc::scenarios::{RobotCase, robot};
use vmc::solution::MethodData;
use vmc::transcribe::{
    Baseline, Guess, Prey, ReferencePoint, Sequential, SolveOptions, Vmc, detour_guesses,
    solve_multistart,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arg = |name: &str| std::env::args().skip_while(|a| a != name).nth(1);
    let iterations: usize = arg("--iterations").map_or(Ok(20), |s| s.parse())?;
    let defaults = Sequential::default();
    let max_box: f64 = arg("--max-box").map_or(Ok(defaults.max_box), |s| s.parse())?;
    let improvement_tol: f64 =
        arg("--improvement-tol").map_or(Ok(defaults.improvement_tol), |s| s.parse())?;
    // the dissertation's NLP: the obstacles kept out at the nodes only
    let options = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    println!("nodes = LGL points N + 1; times in ms (wall, single thread)\n");
    for case in RobotCase::ALL {
        let problem = robot(case)?;
        let mut guesses = vec![Guess::StraightLine];
        guesses.extend(detour_guesses(&problem, 4));
        guesses.dedup();
        let method = Sequential {
            // Algorithm 4.1 from the dissertation's first run: the straight-line
            // prey, whatever the guess.
            vmc: Vmc {
                prey: Prey::StraightLine,
                reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
            },
            max_iterations: iterations,
            max_box,
            improvement_tol,
            ..Sequential::default()
        };
        println!(
            "Case {} (obstacles C{:?}), reference point {:?}",
            case.number(),
            case.obstacle_numbers(),
            case.vmc_reference_point()
        );
        for col in case.sequential_table() {
            let nodes = col.nodes;
            let clock = Instant::now();
            let base =
                solve_multistart(&Baseline::new(), &problem, nodes, &guesses, &options)?.best;
            let base_ms = 1e3 * clock.elapsed().as_secs_f64();
            let sol = method.solve(&problem, nodes, &guesses, &options)?;
            let MethodData::Sequential { history, .. } = &sol.extras else {
                return Err("not a sequential solution".into());
            };
            println!(
                "\n{nodes} nodes: baseline t_f {:.4} ({:?}, {base_ms:.1} ms; dissertation {:.4}, {:.2} s); \
                 sequential {:.1} ms in total (dissertation {:.2} s for 3 runs), stop {:?}, {} rejected steps",
                base.tf,
                base.status,
                col.baseline,
                col.baseline_time,
                1e3 * history.total_time,
                col.total_time,
                history.stop,
                history.rejected_steps()
            );
            println!(
                "| run | t_f (s) | diff. % | dissertation t_f | its diff. % | NLP | derivatives | LP | line search | check | SQP it |"
            );
            println!("|---|---|---|---|---|---|---|---|---|---|---|");
            for it in &history.iterations {
                let k = it.iteration;
                let (dt, dd) = if k < 3 {
                    (
                        format!("{:.4}", col.index[k]),
                        format!("{:.4}", col.difference[k]),
                    )
                } else {
                    (String::new(), String::new())
                };
                println!(
                    "| {} | {:.4} | {:+.3} | {dt} | {dd} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
                    k + 1,
                    it.tf,
                    100.0 * (it.tf - base.tf) / base.tf,
                    1e3 * it.nlp_time,
                    1e3 * it.derivative_time,
                    1e3 * it.lp_time,
                    1e3 * it.line_search_time,
                    1e3 * it.certify_time,
                    it.sqp_iterations
                );
            }
        }
        println!();
    }
    Ok(())
}

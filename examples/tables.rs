//! Prints the dissertation's robot tables (Tables 8.2–8.4) as this library
//! reproduces them: for each case and node count the performance index t_f,
//! its difference to the dissertation's baseline, the number of guesses the
//! multistart tried and its total time, and the SQP iterations, status and
//! solve time of one solve from the winning guess (medians of repeated runs,
//! single thread). A winner that needed the multistart's restart shows the
//! status of the single solve from its guess.
//!
//! Run: `cargo run --release --example tables [-- --repeat 10]`

use std::time::Instant;

use vmc::scenarios::{RobotCase, robot};
use vmc::transcribe::{Baseline, Guess, SolveOptions, detour_guesses, solve, solve_multistart};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeat: usize = std::env::args()
        .skip_while(|a| a != "--repeat")
        .nth(1)
        .map_or(Ok(5), |s| s.parse())?;
    let options = SolveOptions::default();
    println!("nodes = LGL points N + 1; times: median of {repeat} solves from the winning guess\n");
    for case in RobotCase::ALL {
        let problem = robot(case)?;
        println!(
            "Case {} (obstacles {:?})",
            case.number(),
            case.obstacle_numbers()
        );
        println!(
            "| method | nodes | index t_f (s) | dissertation | difference % | guesses | multistart (ms) | single solve: SQP it | status | time (ms) |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|");
        for (nodes, published) in case.baseline_indices() {
            let mut guesses = vec![Guess::StraightLine];
            guesses.extend(detour_guesses(&problem, 4));
            guesses.dedup();
            let mut total = Vec::with_capacity(repeat);
            let mut ms = None;
            for _ in 0..repeat {
                let start = Instant::now();
                ms = Some(solve_multistart(
                    &Baseline::default(),
                    &problem,
                    nodes,
                    &guesses,
                    &options,
                )?);
                total.push(start.elapsed().as_secs_f64());
            }
            let ms = ms.expect("repeat >= 1");
            let winner = &ms.attempts[ms.best_index].guess;
            let mut times = Vec::with_capacity(repeat);
            let mut last = None;
            for _ in 0..repeat {
                let start = Instant::now();
                let sol = solve(&Baseline::default(), &problem, nodes, winner, &options)?;
                times.push(start.elapsed().as_secs_f64());
                last = Some(sol);
            }
            let sol = last.expect("repeat >= 1");
            println!(
                "| baseline | {nodes} | {:.4} | {published:.4} | {:+.3} | {}{} | {:.1} | {} | {:?} | {:.2} |",
                ms.best.tf,
                100.0 * (ms.best.tf - published) / published,
                ms.attempts.len(),
                if ms.best.is_success() {
                    String::new()
                } else {
                    format!(" (best: {:?})", ms.best.status)
                },
                1e3 * median(total),
                sol.stats.iterations,
                sol.status,
                1e3 * median(times),
            );
        }
        println!();
    }
    Ok(())
}

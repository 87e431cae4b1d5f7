//! Prints the dissertation's robot tables (Tables 8.2–8.4) as this library
//! reproduces them, baseline and polynomial VMC (with the dissertation's
//! reference points): for each case and node count the performance index t_f,
//! the dissertation's index for the same method and the difference, the
//! difference % to the dissertation's baseline (the tables' "Difference %"
//! column), the number of guesses the multistart tried and its total time, and
//! the SQP iterations, status and time of one solve from the winning guess
//! (medians of repeated runs, single thread). The baseline's multi-start
//! tries the straight line and the geometric detours; polynomial VMC's, whose
//! prey follows the guess, also the four shortest routes.
//!
//! Run: `cargo run --release --example tables [-- --repeat 10] [--hessian exact|bfgs|hybrid]`
//! (`--hessian` overrides the default `HessianMode::Auto` for every solve).

use std::time::Instant;

use vmc::model::Unicycle;
use vmc::nlp::HessianMode;
use vmc::problem::Problem;
use vmc::scenarios::{RobotCase, robot};
use vmc::transcribe::{
    Baseline, Guess, ReferencePoint, SolveOptions, Transcription, Vmc, detour_guesses,
    route_guesses, solve, solve_multistart,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The dissertation's straight line, then the geometric detours; with
/// `routes`, the four shortest routes between them (polynomial VMC's prey
/// follows the guess, so its multi-start tries the routes' subspaces too).
fn guesses(problem: &Problem<Unicycle>, routes: bool) -> Vec<Guess> {
    let mut guesses = vec![Guess::StraightLine];
    if routes {
        guesses.extend(route_guesses(problem, 4));
    }
    guesses.extend(detour_guesses(problem, 4));
    guesses.dedup();
    guesses
}

#[allow(clippy::too_many_arguments)]
fn row<T: Transcription<Unicycle>>(
    name: &str,
    method: &T,
    problem: &Problem<Unicycle>,
    guesses: &[Guess],
    nodes: usize,
    published: f64,
    published_baseline: f64,
    repeat: usize,
    options: &SolveOptions,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut total = Vec::with_capacity(repeat);
    let mut ms = None;
    for _ in 0..repeat {
        let start = Instant::now();
        ms = Some(solve_multistart(method, problem, nodes, guesses, options)?);
        total.push(start.elapsed().as_secs_f64());
    }
    let ms = ms.expect("repeat >= 1");
    let winner = &ms.attempts[ms.best_index].guess;
    let mut single = Vec::with_capacity(repeat);
    let mut last = None;
    for _ in 0..repeat {
        let start = Instant::now();
        last = Some(solve(method, problem, nodes, winner, options)?);
        single.push(start.elapsed().as_secs_f64());
    }
    let sol = last.expect("repeat >= 1");
    let tf = ms.best.tf;
    println!(
        "| {name} | {nodes} | {tf:.4}{} | {published:.4} | {:+.2} | {:.2} | {} | {:.1} | {} | {:?} | {:.2} |",
        if ms.best.is_success() {
            String::new()
        } else {
            format!(" ({:?})", ms.best.status)
        },
        100.0 * (tf - published) / published,
        100.0 * (tf - published_baseline) / published_baseline,
        ms.attempts.len(),
        1e3 * median(total),
        sol.stats.iterations,
        sol.status,
        1e3 * median(single),
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeat: usize = std::env::args()
        .skip_while(|a| a != "--repeat")
        .nth(1)
        .map_or(Ok(5), |s| s.parse())?;
    let mut options = SolveOptions::default();
    match std::env::args()
        .skip_while(|a| a != "--hessian")
        .nth(1)
        .as_deref()
    {
        None => {}
        Some("exact") => options.sqp.hessian = HessianMode::Exact,
        Some("bfgs") => options.sqp.hessian = HessianMode::Bfgs,
        Some("hybrid") => options.sqp.hessian = HessianMode::Hybrid,
        Some(other) => {
            return Err(format!("--hessian: expected exact, bfgs or hybrid, got {other}").into());
        }
    }
    println!(
        "nodes = LGL points N + 1; times: medians of {repeat} runs; Hessian {:?}\n",
        options.sqp.hessian
    );
    for case in RobotCase::ALL {
        let problem = robot(case)?;
        let vmc = Vmc {
            reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
            ..Vmc::default()
        };
        println!(
            "Case {} (obstacles C{:?}); VMC reference point {:?}",
            case.number(),
            case.obstacle_numbers(),
            case.vmc_reference_point()
        );
        println!(
            "| method | nodes | index t_f (s) | dissertation | diff. to it % | diff. to dissertation baseline % | guesses | multistart (ms) | single solve: SQP it | status | time (ms) |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|");
        for (k, (nodes, base)) in case.baseline_indices().into_iter().enumerate() {
            row(
                "baseline",
                &Baseline::default(),
                &problem,
                &guesses(&problem, false),
                nodes,
                base,
                base,
                repeat,
                &options,
            )?;
            let published_vmc = case.vmc_indices()[k].1;
            row(
                "VMC",
                &vmc,
                &problem,
                &guesses(&problem, true),
                nodes,
                published_vmc,
                base,
                repeat,
                &options,
            )?;
        }
        println!();
    }
    Ok(())
}

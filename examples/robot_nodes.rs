//! Robot Case 3 (minimum time among circles, Sec. 8.2) at growing node counts:
//! the LGL baseline and BVMC solved once from the best route's waypoints, with
//! the SQP iterations, Clarabel iterations and the time in evaluations, QPs
//! and the rest. The route is the multistart's winner at 25 nodes (straight
//! line and the geometric detours), so that every node count starts from the
//! same waypoints.
//!
//! `--chain` starts BVMC at each node count from its solution at the one
//! before (a warm start that separates the guess from the local
//! convergence); `--gauge` picks BVMC's gauge rows (default `mean`).
//!
//! Run: `cargo run --release --example robot_nodes [-- --nodes 25 50 100 200 400]
//! [--hessian exact|bfgs|hybrid] [--max-time 120] [--verbose] [--only baseline|bvmc]
//! [--chain] [--gauge mean|basis|none]`

use std::time::Instant;

use vmc::nlp::HessianMode;
use vmc::scenarios::{
    ROBOT_BVMC_CONTROL_POINTS, ROBOT_BVMC_DEGREE, ROBOT_BVMC_REFERENCE, RobotCase, robot,
};
use vmc::solution::Solution;
use vmc::transcribe::{
    Baseline, Bvmc, Gauge, Guess, ReferencePoint, SolveOptions, detour_guesses, solve,
    solve_multistart,
};

fn line(method: &str, nodes: usize, s: &Solution, wall: f64) {
    let t = &s.stats.timings;
    println!(
        "| {method} | {nodes} | {:.6} | {:?} | {} | {} | {} | {:?} {} | {:.1} | {:.1} | {:.1} | {:.1} |",
        s.tf,
        s.status,
        s.stats.iterations,
        s.stats.qp_solves,
        s.stats.qp_iterations,
        s.stats.hessian,
        s.stats.exact_hessian_iterations,
        1e3 * wall,
        1e3 * t.evaluation,
        1e3 * t.qp,
        1e3 * t.other,
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let mut nodes = vec![25, 50, 100, 200, 400];
    let mut options = SolveOptions::default();
    let mut only: Option<String> = None;
    let mut chain = false;
    let mut gauge = Gauge::Mean;
    let mut i = 1;
    while i < args.len() {
        match args[i].as_str() {
            "--nodes" => {
                nodes.clear();
                while i + 1 < args.len() && !args[i + 1].starts_with("--") {
                    i += 1;
                    nodes.push(args[i].parse()?);
                }
            }
            "--hessian" => {
                i += 1;
                options.sqp.hessian = match args[i].as_str() {
                    "exact" => HessianMode::Exact,
                    "bfgs" => HessianMode::Bfgs,
                    "hybrid" => HessianMode::Hybrid,
                    h => return Err(format!("unknown Hessian mode {h}").into()),
                };
            }
            "--max-time" => {
                i += 1;
                options.sqp.max_time = args[i].parse()?;
            }
            "--verbose" => options.sqp.verbose = true,
            "--chain" => chain = true,
            "--gauge" => {
                i += 1;
                gauge = match args[i].as_str() {
                    "none" => Gauge::None,
                    "mean" => Gauge::Mean,
                    "basis" => Gauge::Basis,
                    g => return Err(format!("unknown gauge {g}").into()),
                };
            }
            "--only" => {
                i += 1;
                only = Some(args[i].clone());
            }
            a => return Err(format!("unknown argument {a}").into()),
        }
        i += 1;
    }
    let p = robot(RobotCase::Three)?;
    let mut guesses = vec![Guess::StraightLine];
    guesses.extend(detour_guesses(&p, 4));
    guesses.dedup();
    let quiet = SolveOptions {
        sqp: vmc::nlp::SqpSettings {
            verbose: false,
            ..options.sqp.clone()
        },
        ..options.clone()
    };
    let ms = solve_multistart(&Baseline::default(), &p, 25, &guesses, &quiet)?;
    let route = ms.attempts[ms.best_index].guess.clone();
    println!("route: {route:?}");
    let bvmc = Bvmc {
        degree: ROBOT_BVMC_DEGREE,
        control_points: ROBOT_BVMC_CONTROL_POINTS,
        reference: ReferencePoint::Fixed(ROBOT_BVMC_REFERENCE.to_vec()),
        gauge,
    };
    println!(
        "| method | nodes | t_f | status | SQP it | QPs | Clarabel it | Hessian (exact it) | ms | eval ms | QP ms | other ms |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut previous: Option<Solution> = None;
    for &n in &nodes {
        if only.as_deref() != Some("bvmc") {
            let start = Instant::now();
            let s = solve(&Baseline::default(), &p, n, &route, &options)?;
            line("baseline", n, &s, start.elapsed().as_secs_f64());
        }
        if only.as_deref() != Some("baseline") {
            let start = Instant::now();
            let guess = match (&previous, chain) {
                (Some(prev), true) => Guess::Solution(Box::new(prev.clone())),
                _ => route.clone(),
            };
            let s = solve(&bvmc, &p, n, &guess, &options)?;
            line("bvmc", n, &s, start.elapsed().as_secs_f64());
            previous = Some(s);
        }
    }
    Ok(())
}

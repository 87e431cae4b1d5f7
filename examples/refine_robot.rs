//! Mesh refinement on robot Case 3 (Sec. 8.2): the baseline at 25 nodes from
//! the multistart's best route, then the same solve refined, with each pass's
//! mesh, and the refined path checked on 10 000 samples.
//!
//! Run: `cargo run --release --example refine_robot [-- --max-time 60]`

use std::time::Instant;

use vmc::scenarios::{RobotCase, robot};
use vmc::transcribe::{
    Baseline, Guess, Refine, SolveOptions, detour_guesses, solve, solve_multistart,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let mut refine = Refine::default();
    if let Some(i) = args.iter().position(|a| a == "--max-time") {
        refine.max_time = args.get(i + 1).ok_or("--max-time needs seconds")?.parse()?;
    }
    let p = robot(RobotCase::Three)?;
    let mut guesses = vec![Guess::StraightLine];
    guesses.extend(detour_guesses(&p, 4));
    guesses.dedup();
    let options = SolveOptions::default();
    let ms = solve_multistart(&Baseline::default(), &p, 25, &guesses, &options)?;
    let route = ms.attempts[ms.best_index].guess.clone();
    let start = Instant::now();
    let plain = solve(&Baseline::default(), &p, 25, &route, &options)?;
    let t_plain = start.elapsed().as_secs_f64();
    println!(
        "plain 25 nodes: t_f = {:.6}, {:?}, penetration {:.2e} m, {} it, {:.1} ms",
        plain.tf,
        plain.status,
        plain.check.max_penetration(),
        plain.stats.iterations,
        1e3 * t_plain
    );
    let refined_options = SolveOptions {
        refine: Some(refine),
        ..options.clone()
    };
    let start = Instant::now();
    let mut sol = solve(&Baseline::default(), &p, 25, &route, &refined_options)?;
    let t_refined = start.elapsed().as_secs_f64();
    for pass in &sol.refinement {
        println!(
            "  pass: {} nodes {:?}, t_f = {:.6}, {:?}, penetration {:.2e}, residual {:.2e}, {} it, {:.1} ms",
            pass.mesh.nodes(),
            pass.mesh.interval_nodes(),
            pass.tf,
            pass.status,
            pass.penetration,
            pass.residual,
            pass.iterations,
            1e3 * pass.wall_time
        );
    }
    sol.run_check(&p, 10_000)?;
    println!(
        "refined: {} nodes, t_f = {:.6} (100-node optimum 122.164519: {:+.1e}), {:?}, \
         penetration on 10 000 samples {:.2e} m, {:.1} ms = {:.1} x plain\n  {}",
        sol.nodes(),
        sol.tf,
        sol.tf - 122.164519,
        sol.status,
        sol.check.max_penetration(),
        1e3 * t_refined,
        t_refined / t_plain,
        sol.message
    );
    Ok(())
}

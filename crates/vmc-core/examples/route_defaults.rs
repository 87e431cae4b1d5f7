//! What a user gets with the defaults: every method from the default guess
//! (the best route, [`Guess::Route`]) on robot Cases 1–3 and on seeded
//! random obstacle fields, against the best of 16 routes solved by
//! [`solve_routes`].
//!
//! ```text
//! cargo run --release -p vmc-core --example route_defaults [-- --repeat 11 --seeds 30]
//! ```

use std::time::Instant;

use vmc_core::model::Unicycle;
use vmc_core::problem::Problem;
use vmc_core::scenarios::{RandomField, RobotCase, random_field, robot};
use vmc_core::solution::Solution;
use vmc_core::transcribe::{
    Baseline, Bvmc, Guess, SolveOptions, Transcription, Vmc, solve, solve_routes,
};

const NODES: usize = 25;

fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The default solve, timed end to end (route search included) `repeat` times.
fn default_solve<T: Transcription<Unicycle>>(
    method: &T,
    p: &Problem<Unicycle>,
    repeat: usize,
) -> (Solution, f64) {
    let options = SolveOptions::default();
    let mut times = Vec::new();
    let mut sol = None;
    for _ in 0..repeat {
        let t = Instant::now();
        let s = solve(method, p, NODES, &Guess::default(), &options).expect("valid input");
        times.push(t.elapsed().as_secs_f64() * 1e3);
        sol = Some(s);
    }
    (sol.expect("repeat >= 1"), median(times))
}

fn multistart<T: Transcription<Unicycle> + Sync>(
    method: &T,
    p: &Problem<Unicycle>,
    k: usize,
) -> (Solution, f64, usize) {
    let t = Instant::now();
    let ms = solve_routes(method, p, NODES, k, &SolveOptions::default()).expect("valid input");
    (ms.best, t.elapsed().as_secs_f64() * 1e3, ms.attempts.len())
}

fn run<T: Transcription<Unicycle> + Sync>(name: &str, method: &T, repeat: usize, seeds: u64) {
    for case in RobotCase::ALL {
        let p = robot(case).expect("robot case");
        let (sol, ms) = default_solve(method, &p, repeat);
        let (best, ms16, tried) = multistart(method, &p, 16);
        let gap = 100.0 * (sol.tf / best.tf - 1.0);
        println!(
            "| {case:?} | {name} | {:?} | {:.3} | {:+.2} % | {:.4} | {ms:.1} | {ms16:.0} ({tried} of 16 solved) |",
            sol.status,
            sol.tf,
            gap,
            sol.check.max_penetration(),
        );
    }
    let (mut within, mut valid, mut false_success) = (0, 0, 0);
    let (mut times, mut times4) = (Vec::new(), Vec::new());
    let mut at_zero = 0;
    for seed in 0..seeds {
        let p = random_field(seed, &RandomField::default()).expect("field");
        let (sol, ms) = default_solve(method, &p, 1);
        times.push(ms);
        let (best, _, _) = multistart(method, &p, 16);
        let (_, ms4, _) = multistart(method, &p, 4);
        times4.push(ms4);
        let ok = sol.is_success();
        valid += ok as usize;
        at_zero += (sol.stats.iterations == 0) as usize;
        false_success += (sol.converged_at_nodes() && !ok) as usize;
        let reference = if best.is_success() && (!ok || best.cost < sol.cost) {
            best.cost
        } else {
            sol.cost
        };
        within += (ok && sol.cost <= reference * 1.005) as usize;
    }
    let worst = times.iter().copied().fold(0.0, f64::max);
    let worst4 = times4.iter().copied().fold(0.0, f64::max);
    println!(
        "FIELDS | {name} | valid {valid}/{seeds} | within 0.5 % of the best of 16 routes {within}/{seeds} | converged at the nodes but not clear between them {false_success} | stopped at iteration 0 {at_zero} | median {:.1} ms, worst {worst:.1} ms | multistart 4: median {:.1} ms, worst {worst4:.1} ms |",
        median(times),
        median(times4),
    );
}

fn main() {
    let repeat = arg("--repeat", 11);
    let seeds = arg("--seeds", 30) as u64;
    println!(
        "| case | method | status | t_f | vs best of 16 routes | deepest penetration (dense) | median ms | multistart 16 ms |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    run("Baseline", &Baseline::default(), repeat, seeds);
    run("Vmc", &Vmc::default(), repeat, seeds);
    run("Bvmc", &Bvmc::default(), repeat, seeds);
}

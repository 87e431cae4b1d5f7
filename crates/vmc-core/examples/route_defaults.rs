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
    Baseline, Bvmc, Guess, SolveOptions, Transcription, Vmc, route_candidates, solve, solve_routes,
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

/// The multistart over the `k` best routes: the least cost of its attempts
/// that converged clear of the obstacles at the nodes, the least of those
/// also clear between the nodes, its time (ms) and the number solved. An
/// `exhaustive` multistart lets every attempt finish (the reference "best
/// of 16 routes"); otherwise the defaults stop the tail.
fn multistart<T: Transcription<Unicycle> + Sync>(
    method: &T,
    p: &Problem<Unicycle>,
    k: usize,
    exhaustive: bool,
) -> (f64, f64, f64, usize) {
    let options = SolveOptions {
        multistart_tail: if exhaustive {
            f64::INFINITY
        } else {
            SolveOptions::default().multistart_tail
        },
        ..SolveOptions::default()
    };
    let t = Instant::now();
    let ms = solve_routes(method, p, NODES, k, &options).expect("valid input");
    let ms_time = t.elapsed().as_secs_f64() * 1e3;
    let least = |valid: bool| {
        ms.attempts
            .iter()
            .filter(|a| {
                a.feasible
                    && (!valid
                        || a.status == vmc_core::nlp::Status::Solved
                        || a.status == vmc_core::nlp::Status::SolvedAcceptable)
            })
            .map(|a| a.cost)
            .fold(f64::INFINITY, f64::min)
    };
    (least(false), least(true), ms_time, ms.attempts.len())
}

/// Converged and clear of the obstacles at the nodes.
fn feasible(s: &Solution) -> bool {
    s.converged_at_nodes() && s.check.max_node_penetration() <= 1e-6
}

fn run_cases<T: Transcription<Unicycle> + Sync>(name: &str, method: &T, repeat: usize) {
    for case in RobotCase::ALL {
        let p = robot(case).expect("robot case");
        let (sol, ms) = default_solve(method, &p, repeat);
        let (best, _, _, _) = multistart(method, &p, 16, true);
        let (_, _, ms16, tried) = multistart(method, &p, 16, false);
        let best = if feasible(&sol) {
            best.min(sol.cost)
        } else {
            best
        };
        let gap = 100.0 * (sol.cost / best - 1.0);
        let old = solve(
            method,
            &p,
            NODES,
            &Guess::StraightLine,
            &SolveOptions::default(),
        )
        .expect("valid input");
        println!(
            "| {} | {name} | {:?} | {:.3} | {:+.2} % | {:.4} | {ms:.1} | {ms16:.0} ({tried} of 16 tried) | {:?}, {:.3} |",
            case.number(),
            sol.status,
            sol.tf,
            gap,
            sol.check.max_penetration(),
            old.status,
            old.tf,
        );
    }
}

fn run_fields<T: Transcription<Unicycle> + Sync>(name: &str, method: &T, seeds: u64) {
    let (mut within, mut within_valid, mut valid, mut cut) = (0, 0, 0, 0);
    let (mut times, mut times4) = (Vec::new(), Vec::new());
    let mut at_zero = 0;
    for seed in 0..seeds {
        let p = random_field(seed, &RandomField::default()).expect("field");
        let (sol, ms) = default_solve(method, &p, 1);
        times.push(ms);
        let (best, best_valid, _, _) = multistart(method, &p, 16, true);
        let (_, _, ms4, _) = multistart(method, &p, 4, false);
        times4.push(ms4);
        let ok = sol.is_success();
        valid += ok as usize;
        at_zero += (sol.stats.iterations == 0) as usize;
        cut += (feasible(&sol) && !ok) as usize;
        let f = feasible(&sol);
        within += (f && sol.cost <= best.min(sol.cost) * 1.005) as usize;
        within_valid += (ok && sol.cost <= best_valid.min(sol.cost) * 1.005) as usize;
    }
    let worst = times.iter().copied().fold(0.0, f64::max);
    let worst4 = times4.iter().copied().fold(0.0, f64::max);
    println!(
        "| {name} | {within}/{seeds} | {valid}/{seeds} | {within_valid}/{seeds} | {cut} | {at_zero} | {:.1} / {worst:.1} | {:.1} / {worst4:.1} |",
        median(times),
        median(times4),
    );
}

/// Median time (µs) of the route search and the guesses built from it.
fn route_time(p: &Problem<Unicycle>, k: usize) -> f64 {
    let times = (0..51)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(route_candidates(p, k));
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    median(times)
}

fn main() {
    let repeat = arg("--repeat", 11);
    let seeds = arg("--seeds", 30) as u64;
    let p3 = robot(RobotCase::Three).expect("robot case");
    let field = random_field(0, &RandomField::default()).expect("field");
    println!(
        "route search and guesses (median µs): Case 3 k=1 {:.0}, k=16 {:.0}; field 0 k=1 {:.0}, k=16 {:.0}",
        route_time(&p3, 1),
        route_time(&p3, 16),
        route_time(&field, 1),
        route_time(&field, 16),
    );
    println!();
    println!(
        "| case | method | status | t_f | vs best of 16 routes | deepest penetration (dense) | median ms | multistart 16 ms | straight line (the old default) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    run_cases("Baseline", &Baseline::default(), repeat);
    run_cases("Vmc", &Vmc::default(), repeat);
    run_cases("Bvmc", &Bvmc::default(), repeat);
    println!();
    println!(
        "| method | within 0.5 % of the best of 16 routes | valid (`Solved`) | valid and within 0.5 % of the best valid | converged at the nodes, cut between them | stopped at iteration 0 | median / worst ms | multistart 4: median / worst ms |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    run_fields("Baseline", &Baseline::default(), seeds);
    run_fields("Vmc", &Vmc::default(), seeds);
    run_fields("Bvmc", &Bvmc::default(), seeds);
}

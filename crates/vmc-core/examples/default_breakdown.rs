//! Where the time of a default solve goes: robot Cases 1–3 at 25 nodes, each
//! method with no guess and no options (as `vmc.solve` runs it), split into
//! the route search and the guess built from it (`route`), the first solve
//! from that guess with its transcription and dense check (`first`; of it,
//! `transcr` is the transcription alone) and the solves again with obstacle
//! rows where the path cut between the nodes (`again`: the total less the
//! other two). Medians over `--repeat` runs, in milliseconds; `it` counts the
//! SQP iterations of every solve, `rows` the obstacle rows kept.
//!
//! ```text
//! cargo run --release -p vmc-core --example default_breakdown [-- --repeat 21]
//! ```

use std::time::Instant;

use vmc_core::model::Unicycle;
use vmc_core::problem::Problem;
use vmc_core::scenarios::{RobotCase, robot};
use vmc_core::transcribe::{
    Baseline, Bvmc, Guess, SolveOptions, Transcription, Vmc, resolve_guess, solve,
};

const NODES: usize = 25;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn row<T: Transcription<Unicycle>>(name: &str, method: &T, p: &Problem<Unicycle>, repeat: usize) {
    let options = SolveOptions::default();
    let first_only = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    let (mut total, mut route, mut transcribe, mut first) = (vec![], vec![], vec![], vec![]);
    let mut last = None;
    for _ in 0..repeat {
        let t = Instant::now();
        let s = solve(method, p, NODES, &Guess::default(), &options).expect("valid input");
        total.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let g = resolve_guess(p, &Guess::default()).expect("valid guess");
        route.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let _ = solve(method, p, NODES, &g, &first_only).expect("valid input");
        first.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let _ = method
            .transcribe_with(p, NODES, &g, options.obstacle_form)
            .expect("valid input");
        transcribe.push(t.elapsed().as_secs_f64() * 1e3);
        last = Some(s);
    }
    let s = last.expect("repeat >= 1");
    let (total, route, transcribe, first) = (
        median(total),
        median(route),
        median(transcribe),
        median(first),
    );
    println!(
        "{name:<16} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>5} {:>5} {:>22} {:.4}",
        total,
        route,
        first,
        transcribe,
        total - route - first,
        s.stats.iterations,
        s.stats.clearance_rows,
        format!("{:?}", s.status),
        s.cost,
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let repeat = args
        .iter()
        .position(|a| a == "--repeat")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(21);
    println!(
        "{:<16} {:>8} {:>8} {:>8} {:>8} {:>8} {:>5} {:>5} {:>22} cost",
        "row", "total", "route", "first", "transcr", "again", "it", "rows", "status"
    );
    for case in RobotCase::ALL {
        let p = robot(case).expect("robot case");
        let k = case.number();
        row(&format!("robot{k}/baseline"), &Baseline::new(), &p, repeat);
        row(&format!("robot{k}/vmc"), &Vmc::default(), &p, repeat);
        row(&format!("robot{k}/bvmc"), &Bvmc::default(), &p, repeat);
    }
}

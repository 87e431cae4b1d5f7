//! Planning latency of the loop: every robot's planning CPU time and work (SQP
//! iterations, solves) per section over the three embedded cases (in-process
//! simulation), with the median and the worst per robot and section and over
//! all.
//!
//! ```text
//! cargo run --release -p vmc-testbed --example latency [-- --nodes 12 --repeat 3 --hessian exact|bfgs --budget 400]
//! cargo run --release -p vmc-testbed --example latency -- --scenario crates/vmc-testbed/scenarios/corridor.toml
//! ```
//!
//! Each case (or each `--scenario` file instead of the cases) is run
//! `--repeat` times (seeds unchanged, so the same sections come back) and
//! each section's planning time is the median of its runs; the work is the
//! same in every run.

use vmc_testbed::scenario::Scenario;
use vmc_testbed::testbed::{RunOptions, run};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let arg = |name: &str| text(name).map(|s| s.parse::<f64>().expect("a number"));
    let repeat = arg("--repeat").unwrap_or(3.0) as usize;
    let hessian = text("--hessian");
    let scenarios: Vec<(String, Scenario)> = match text("--scenario") {
        Some(path) => {
            let toml = std::fs::read_to_string(&path).expect("a readable scenario file");
            vec![(path, Scenario::from_toml(&toml).expect("a valid scenario"))]
        }
        None => (1..=3)
            .map(|case| {
                let sc = Scenario::case(case).expect("embedded case");
                (case.to_string(), sc)
            })
            .collect(),
    };
    let mut all = Vec::new();
    // (robot, section) -> times over the cases
    let mut cells: std::collections::BTreeMap<(usize, usize), Vec<f64>> = Default::default();
    println!(
        "| case | robot | section | started by | tries | solves | SQP iterations | planned t_f (s) | planning CPU (ms) | wall (ms) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (case, mut sc) in scenarios {
        if let Some(n) = arg("--nodes") {
            sc.planner.nodes = n as usize;
        }
        if let Some(b) = arg("--budget") {
            sc.planner.budget = b as usize;
        }
        match hessian.as_deref() {
            Some("exact") => sc.planner.hessian = Some(vmc_core::nlp::HessianMode::Exact),
            Some("bfgs") => sc.planner.hessian = Some(vmc_core::nlp::HessianMode::Bfgs),
            _ => {}
        }
        let runs: Vec<_> = (0..repeat.max(1))
            .map(|_| {
                run(
                    &sc,
                    &RunOptions {
                        log_commands: false,
                        ..RunOptions::default()
                    },
                )
                .expect("runs")
            })
            .collect();
        let first = &runs[0];
        for (k, s) in first.sections.iter().enumerate() {
            let mut walls: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.sections.get(k))
                .map(|x| 1e3 * x.wall_time)
                .collect();
            let wall = median(&mut walls);
            let mut times: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.sections.get(k))
                .filter(|x| x.robot == s.robot && x.section == s.section)
                .map(|x| 1e3 * x.cpu_time)
                .collect();
            let t = median(&mut times);
            println!(
                "| {case} | {} | S{} | {} | {} | {} | {} | {} | {t:.1} | {wall:.1} |",
                s.name,
                s.section,
                s.started_by,
                s.tries,
                s.solves,
                s.attempts.iter().map(|a| a.iterations).sum::<usize>(),
                s.planned_time.map_or("-".into(), |v| format!("{v:.2}")),
            );
            all.push(t);
            cells.entry((s.robot, s.section)).or_default().push(t);
        }
        eprintln!("case {case}: {}", first.outcome);
    }
    println!("\n| robot | section | median (ms) | worst (ms) | sections |");
    println!("|---|---|---|---|---|");
    for ((robot, section), mut v) in cells {
        let worst = v.iter().copied().fold(0.0, f64::max);
        let n = v.len();
        println!(
            "| Robot {} | S{section} | {:.1} | {worst:.1} | {n} |",
            robot + 1,
            median(&mut v)
        );
    }
    let worst = all.iter().copied().fold(0.0, f64::max);
    let n = all.len();
    println!(
        "\nall {n} plans: median {:.1} ms, worst {worst:.1} ms",
        median(&mut all)
    );
}

//! The loop under faults: every layout (Cases 1–3 and the crossing layout)
//! under every fault variant ([`vmc_testbed::faults::Fault`]), in process,
//! with the outcome, each robot's arrival and replans (by what started them),
//! and the safety on the ground truth.
//!
//! ```text
//! cargo run --release -p vmc-testbed --example faults [-- --layout crossing --fault all]
//! ```

use std::collections::BTreeMap;

use vmc_testbed::faults::Fault;
use vmc_testbed::report::Report;
use vmc_testbed::scenario::{CROSSING, Scenario};
use vmc_testbed::testbed::{RunOptions, run};

fn layouts() -> Vec<(String, Scenario)> {
    let mut v: Vec<(String, Scenario)> = (1..=3)
        .map(|n| {
            (
                format!("case{n}"),
                Scenario::case(n).expect("embedded case"),
            )
        })
        .collect();
    v.push((
        "crossing".into(),
        Scenario::from_toml(CROSSING).expect("embedded layout"),
    ));
    v
}

/// What started a section, without its numbers.
fn kind(started_by: &str) -> &str {
    let words = [
        "new obstacle",
        "off path",
        "late",
        "not seen",
        "unreachable",
        "not turning",
        "displaced",
        "unsafe",
        "retry",
    ];
    words
        .iter()
        .find(|w| started_by.contains(*w))
        .copied()
        .unwrap_or(started_by)
}

fn robots(report: &Report) -> String {
    report
        .robots
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut by: BTreeMap<&str, usize> = BTreeMap::new();
            for s in report.sections_of(i).skip(1) {
                *by.entry(kind(&s.started_by)).or_default() += 1;
            }
            let by: Vec<String> = by.iter().map(|(k, n)| format!("{n} {k}")).collect();
            format!(
                "R{}: {}, {} replans{}{}",
                i + 1,
                if r.arrived { "arrived" } else { "not arrived" },
                r.replans,
                if by.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", by.join(", "))
                },
                if r.stuck { ", no plan" } else { "" },
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let only_layout = arg("--layout");
    let only_fault = arg("--fault");
    println!(
        "| layout | variant | outcome | robots | violations (buffer, separation) | closest (obstacle, robot; cm) | plans: median, worst CPU (ms) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (name, sc) in layouts() {
        if only_layout.as_ref().is_some_and(|l| *l != name) {
            continue;
        }
        for fault in Fault::ALL {
            let tag = serde_json::to_string(&fault).unwrap_or_default();
            if only_fault
                .as_ref()
                .is_some_and(|f| *f != tag.trim_matches('"'))
            {
                continue;
            }
            let s = fault.apply(&sc);
            let report = run(
                &s,
                &RunOptions {
                    log_commands: false,
                    ..RunOptions::default()
                },
            )
            .expect("the loop runs");
            let mut cpu: Vec<f64> = report.sections.iter().map(|s| 1e3 * s.cpu_time).collect();
            cpu.sort_by(f64::total_cmp);
            let median = cpu.get(cpu.len() / 2).copied().unwrap_or(f64::NAN);
            let worst = cpu.last().copied().unwrap_or(f64::NAN);
            let safety = &report.safety;
            println!(
                "| {name} | {} | {} | {} | {}, {} | {:.1}, {:.1} | {median:.1}, {worst:.1} |",
                fault,
                report.outcome,
                robots(&report),
                safety.buffer_violations,
                safety.separation_violations,
                safety.min_obstacle_distance,
                safety.min_robot_distance,
            );
            if std::env::var_os("FAULTS_VERBOSE").is_some() {
                eprintln!("{}", report.table());
            }
        }
    }
}

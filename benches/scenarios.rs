//! The dissertation's scenarios as `cargo bench` rows: Breakwell (`l = 1/9`)
//! and the minimum-time robot Cases 1–3 (Sec. 8.2) at 10, 15, 20 and 25 nodes,
//! by the LGL baseline and by polynomial VMC.
//!
//! Each row times one solve from the guess that wins the multistart (the
//! straight line and the geometric detours, found once before timing), as the
//! dissertation's tables time one solve. The baseline uses the default SQP
//! settings (damped BFGS); VMC uses the exact Hessian, which needs fewer
//! iterations on these problems (`cargo bench --bench trajectory` compares
//! the two). The status, index and iteration count of each row are printed
//! to stderr.
//!
//! Run: `cargo bench --bench scenarios` (criterion filters apply, e.g.
//! `-- robot3` or `-- vmc`); `examples/tables.rs` prints the same problems as
//! the dissertation's tables.

use std::cell::OnceCell;
use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use vmc::model::Model;
use vmc::nlp::HessianMode;
use vmc::problem::Problem;
use vmc::scenarios::{RobotCase, breakwell, robot};
use vmc::transcribe::{
    Baseline, Guess, ReferencePoint, SolveOptions, Transcription, Vmc, detour_guesses, solve,
    solve_multistart,
};

const NODES: [usize; 4] = [10, 15, 20, 25];

fn options(mode: HessianMode) -> SolveOptions {
    let mut o = SolveOptions::default();
    o.sqp.hessian = mode;
    o
}

/// One row: finds the winning guess on first use, then times single solves.
fn row<M: Model, T: Transcription<M>>(
    c: &mut Criterion,
    name: &str,
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    guesses: &[Guess],
    opts: &SolveOptions,
) {
    let winner: OnceCell<Guess> = OnceCell::new();
    c.bench_function(name, |b| {
        let guess = winner.get_or_init(|| {
            let ms = solve_multistart(method, problem, nodes, guesses, opts).expect("multistart");
            let sol = &ms.best;
            eprintln!(
                "{name}: {:?} index {:.6} after {} SQP iterations (guess {} of {})",
                sol.status,
                sol.cost,
                sol.stats.iterations,
                ms.best_index + 1,
                ms.attempts.len()
            );
            ms.attempts[ms.best_index].guess.clone()
        });
        b.iter(|| {
            black_box(
                solve(method, problem, nodes, guess, opts)
                    .expect("solve")
                    .cost,
            )
        });
    });
}

fn breakwell_rows(c: &mut Criterion) {
    let p = breakwell(1.0 / 9.0).expect("breakwell");
    let guesses = [Guess::StraightLine];
    for nodes in NODES {
        row(
            c,
            &format!("breakwell/baseline/{nodes}"),
            &Baseline::new(),
            &p,
            nodes,
            &guesses,
            &options(HessianMode::Bfgs),
        );
        row(
            c,
            &format!("breakwell/vmc/{nodes}"),
            &Vmc::default(),
            &p,
            nodes,
            &guesses,
            &options(HessianMode::Exact),
        );
    }
}

fn robot_rows(c: &mut Criterion) {
    for case in RobotCase::ALL {
        let p = robot(case).expect("robot case");
        let mut guesses = vec![Guess::StraightLine];
        guesses.extend(detour_guesses(&p, 4));
        guesses.dedup();
        let vmc = Vmc {
            reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
            ..Vmc::default()
        };
        for nodes in NODES {
            let k = case.number();
            row(
                c,
                &format!("robot{k}/baseline/{nodes}"),
                &Baseline::new(),
                &p,
                nodes,
                &guesses,
                &options(HessianMode::Bfgs),
            );
            row(
                c,
                &format!("robot{k}/vmc/{nodes}"),
                &vmc,
                &p,
                nodes,
                &guesses,
                &options(HessianMode::Exact),
            );
        }
    }
}

criterion_group! {
    name = scenarios;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = breakwell_rows, robot_rows
}
criterion_main!(scenarios);

//! The dissertation's scenarios as `cargo bench` rows: Breakwell (`l = 1/9`),
//! the minimum-time robot Cases 1–3 (Sec. 8.2) and Snell's river (Sec. 8.1)
//! at 10, 15, 20 and 25 nodes, by the LGL baseline, polynomial VMC (Breakwell
//! and the robot) and BVMC with its reference point fixed and optimized (the
//! robot and Snell's river).
//!
//! Each row times one solve from the guess that wins the multistart (the
//! straight line and the geometric detours, found once before timing), as the
//! dissertation's tables time one solve. Every row uses the default
//! `HessianMode::Auto`: the exact Hessian for polynomial VMC, damped BFGS for
//! the baseline and BVMC (`cargo bench --bench trajectory` compares the two). An optimized
//! reference point starts from the fixed one's solution (a warm start, as in
//! the tests) and may end at the iteration limit where it does not settle
//! (robot Cases 2–3). The status, index and iteration count of each row are
//! printed to stderr.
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
use vmc::scenarios::{
    ROBOT_BVMC_CONTROL_POINTS, ROBOT_BVMC_DEGREE, ROBOT_BVMC_REFERENCE, RobotCase,
    SNELL_BVMC_CONTROL_POINTS, SNELL_BVMC_DEGREE, SNELL_LOOP_WAYPOINTS, SNELL_REFERENCE,
    SnellTarget, breakwell, robot, snell,
};
use vmc::transcribe::{
    Baseline, Bvmc, Guess, ReferencePoint, SolveOptions, Transcription, Vmc, detour_guesses, solve,
    solve_multistart,
};

const NODES: [usize; 4] = [10, 15, 20, 25];

fn options(mode: HessianMode) -> SolveOptions {
    let mut o = SolveOptions::default();
    o.sqp.hessian = mode;
    o
}

/// The row of an optimized reference point: its solve starts from the fixed
/// reference point's best solution (found once, before timing).
fn optimized_row<M: Model + Clone, T: Transcription<M>, F: Transcription<M>>(
    c: &mut Criterion,
    name: &str,
    (method, fixed): (&T, &F),
    problem: &Problem<M>,
    nodes: usize,
    guesses: &[Guess],
    opts: &SolveOptions,
) {
    let warm: OnceCell<Guess> = OnceCell::new();
    c.bench_function(name, |b| {
        let guess = warm.get_or_init(|| {
            let best = solve_multistart(fixed, problem, nodes, guesses, opts)
                .expect("multistart")
                .best;
            let guess = Guess::Solution(Box::new(best));
            let sol = solve(method, problem, nodes, &guess, opts).expect("solve");
            eprintln!(
                "{name}: {:?} index {:.6} after {} SQP iterations (from the fixed reference point's solution)",
                sol.status, sol.cost, sol.stats.iterations
            );
            guess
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

/// One row: finds the winning guess on first use, then times single solves.
fn row<M: Model + Clone, T: Transcription<M>>(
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
            &options(HessianMode::Auto),
        );
        row(
            c,
            &format!("breakwell/vmc/{nodes}"),
            &Vmc::default(),
            &p,
            nodes,
            &guesses,
            &options(HessianMode::Auto),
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
        let bvmc = Bvmc {
            degree: ROBOT_BVMC_DEGREE,
            control_points: ROBOT_BVMC_CONTROL_POINTS,
            reference: ReferencePoint::Fixed(ROBOT_BVMC_REFERENCE.to_vec()),
            ..Bvmc::default()
        };
        let bvmc_opt = Bvmc {
            reference: ReferencePoint::Optimized(ROBOT_BVMC_REFERENCE.to_vec()),
            ..bvmc.clone()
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
                &options(HessianMode::Auto),
            );
            row(
                c,
                &format!("robot{k}/vmc/{nodes}"),
                &vmc,
                &p,
                nodes,
                &guesses,
                &options(HessianMode::Auto),
            );
            row(
                c,
                &format!("robot{k}/bvmc/{nodes}"),
                &bvmc,
                &p,
                nodes,
                &guesses,
                &options(HessianMode::Auto),
            );
            optimized_row(
                c,
                &format!("robot{k}/bvmc-opt/{nodes}"),
                (&bvmc_opt, &bvmc),
                &p,
                nodes,
                &guesses,
                &options(HessianMode::Auto),
            );
        }
    }
}

fn snell_rows(c: &mut Criterion) {
    let p = snell(SnellTarget::Corrected).expect("snell");
    // the loop south of the start (the optimum's shape), then the straight line
    let guesses = [
        Guess::Polyline(SNELL_LOOP_WAYPOINTS.iter().map(|w| w.to_vec()).collect()),
        Guess::StraightLine,
    ];
    let bvmc = Bvmc {
        degree: SNELL_BVMC_DEGREE,
        control_points: SNELL_BVMC_CONTROL_POINTS,
        reference: ReferencePoint::Fixed(SNELL_REFERENCE.to_vec()),
        ..Bvmc::default()
    };
    let bvmc_opt = Bvmc {
        reference: ReferencePoint::Optimized(SNELL_REFERENCE.to_vec()),
        ..bvmc.clone()
    };
    for nodes in NODES {
        let auto = options(HessianMode::Auto);
        row(
            c,
            &format!("snell/baseline/{nodes}"),
            &Baseline::new(),
            &p,
            nodes,
            &guesses,
            &auto,
        );
        row(
            c,
            &format!("snell/bvmc/{nodes}"),
            &bvmc,
            &p,
            nodes,
            &guesses,
            &auto,
        );
        optimized_row(
            c,
            &format!("snell/bvmc-opt/{nodes}"),
            (&bvmc_opt, &bvmc),
            &p,
            nodes,
            &guesses,
            &auto,
        );
    }
}

criterion_group! {
    name = scenarios;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = breakwell_rows, robot_rows, snell_rows
}
criterion_main!(scenarios);

//! Prints the BVMC tables: Snell's river (Table 8.1) and the robot Cases 1–3
//! (Tables 8.2–8.4) by the LGL baseline, polynomial VMC and BVMC at
//! 10/15/20/25 nodes, each with its final time, SQP iterations and the median
//! time of a single solve from the multistart's winning guess (single thread),
//! then the dimension table (Table 5.1) at 25 nodes.
//!
//! BVMC runs with the reference point fixed (as in the tests) and optimized
//! from the same point (started from the fixed solution, up to 1000 SQP
//! iterations; its status is shown: the reference point is weakly determined
//! and the SQP does not always settle).
//!
//! Run: `cargo run --release --example bvmc_tables [-- --repeat 10] [--exact | --hybrid | --bfgs] [--gauge basis|none]`

use std::time::Instant;

use vmc::model::Model;
use vmc::nlp::HessianMode;
use vmc::problem::Problem;
use vmc::scenarios::{
    ROBOT_BVMC_CONTROL_POINTS, ROBOT_BVMC_DEGREE, ROBOT_BVMC_REFERENCE, RobotCase,
    SNELL_BASELINE_INDICES, SNELL_BVMC_CONTROL_POINTS, SNELL_BVMC_DEGREE, SNELL_BVMC_INDICES,
    SNELL_LOOP_WAYPOINTS, SNELL_REFERENCE, SnellTarget, robot, snell,
};
use vmc::solution::Solution;
use vmc::transcribe::{
    Baseline, Bvmc, Dimensions, Gauge, Guess, ReferencePoint, SolveOptions, TranscribedNlp,
    Transcription, Vmc, detour_guesses, solve, solve_multistart,
};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The multistart's best solution and the median time (ms) of `repeat`
/// single solves from its winning guess.
fn run<M: Model + Clone, T: Transcription<M>>(
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    guesses: &[Guess],
    options: &SolveOptions,
    repeat: usize,
) -> Result<(Solution, f64), Box<dyn std::error::Error>> {
    let ms = solve_multistart(method, problem, nodes, guesses, options)?;
    let winner = ms.attempts[ms.best_index].guess.clone();
    let mut times = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let start = Instant::now();
        let s = solve(method, problem, nodes, &winner, options)?;
        times.push(start.elapsed().as_secs_f64());
        std::hint::black_box(s);
    }
    Ok((ms.best, 1e3 * median(times)))
}

fn cell(s: &Solution, ms: f64) -> String {
    let status = if s.is_success() {
        String::new()
    } else {
        format!(" ({:?})", s.status)
    };
    format!("{:.4}{status} | {} | {ms:.2}", s.tf, s.stats.iterations)
}

fn optimized<M: Model + Clone>(
    fixed: &Bvmc,
    problem: &Problem<M>,
    nodes: usize,
    from: &Solution,
    options: &SolveOptions,
) -> Result<Solution, Box<dyn std::error::Error>> {
    let ReferencePoint::Fixed(r) = &fixed.reference else {
        unreachable!("a fixed reference point")
    };
    let method = Bvmc {
        reference: ReferencePoint::Optimized(r.clone()),
        ..fixed.clone()
    };
    // the reference point travels far (module docs of `Bvmc`): more iterations
    let mut options = options.clone();
    options.sqp.max_iter = 1000;
    Ok(solve(
        &method,
        problem,
        nodes,
        &Guess::Solution(Box::new(from.clone())),
        &options,
    )?)
}

fn dims(d: Dimensions) -> String {
    format!("{} / {} / {}", d.parameters, d.equalities, d.inequalities)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let repeat: usize = args
        .iter()
        .skip_while(|a| *a != "--repeat")
        .nth(1)
        .map_or(Ok(5), |s| s.parse())?;
    let mut options = SolveOptions::default();
    if args.iter().any(|a| a == "--exact") {
        options.sqp.hessian = HessianMode::Exact;
    }
    if args.iter().any(|a| a == "--hybrid") {
        options.sqp.hessian = HessianMode::Hybrid;
    }
    if args.iter().any(|a| a == "--bfgs") {
        options.sqp.hessian = HessianMode::Bfgs;
    }
    let gauge = match args
        .iter()
        .skip_while(|a| *a != "--gauge")
        .nth(1)
        .map(String::as_str)
    {
        Some("basis") => Gauge::Basis,
        Some("none") => Gauge::None,
        _ => Gauge::Mean,
    };
    println!(
        "nodes = LGL points N + 1; times: median of {repeat} single solves from the winning guess (ms); Hessian {:?}; BVMC gauge {gauge:?}\n",
        options.sqp.hessian
    );

    // Snell's river
    let p = snell(SnellTarget::Corrected)?;
    let loop_guess = Guess::Polyline(SNELL_LOOP_WAYPOINTS.iter().map(|p| p.to_vec()).collect());
    let guesses = [loop_guess, Guess::StraightLine];
    let fixed = Bvmc {
        degree: SNELL_BVMC_DEGREE,
        control_points: SNELL_BVMC_CONTROL_POINTS,
        reference: ReferencePoint::Fixed(SNELL_REFERENCE.to_vec()),
        gauge,
    };
    println!(
        "Snell's river (target sign corrected), BVMC degree 4 with 5 control points, reference [-0.5, -6]"
    );
    println!(
        "| nodes | baseline t_f \\| it \\| ms | Table 8.1 | BVMC fixed t_f \\| it \\| ms | vs baseline % | Table 8.1 BVMC fixed | BVMC optimized t_f (status) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for ((nodes, published), (_, _, published_fixed)) in
        SNELL_BASELINE_INDICES.into_iter().zip(SNELL_BVMC_INDICES)
    {
        let (base, tb) = run(&Baseline::default(), &p, nodes, &guesses, &options, repeat)?;
        let (ours, to) = run(&fixed, &p, nodes, &guesses, &options, repeat)?;
        let opt = optimized(&fixed, &p, nodes, &ours, &options)?;
        println!(
            "| {nodes} | {} | {published} | {} | {:+.3} | {published_fixed} | {:.4} ({:?}, {} it) |",
            cell(&base, tb),
            cell(&ours, to),
            100.0 * (ours.tf - base.tf) / base.tf,
            opt.tf,
            opt.status,
            opt.stats.iterations
        );
    }

    // the robot
    let fixed = Bvmc {
        degree: ROBOT_BVMC_DEGREE,
        control_points: ROBOT_BVMC_CONTROL_POINTS,
        reference: ReferencePoint::Fixed(ROBOT_BVMC_REFERENCE.to_vec()),
        gauge,
    };
    for case in RobotCase::ALL {
        let p = robot(case)?;
        let mut guesses = vec![Guess::StraightLine];
        guesses.extend(detour_guesses(&p, 4));
        guesses.dedup();
        let vmc = Vmc {
            reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
            ..Vmc::default()
        };
        println!(
            "\nRobot Case {} (obstacles C{:?}); VMC reference {:?}, BVMC cubic with 4 control points, reference [130, -120]",
            case.number(),
            case.obstacle_numbers(),
            case.vmc_reference_point()
        );
        println!(
            "| nodes | baseline t_f \\| it \\| ms | VMC t_f \\| it \\| ms | BVMC fixed t_f \\| it \\| ms | BVMC vs baseline % | BVMC vs VMC % | BVMC optimized t_f (status) |"
        );
        println!("|---|---|---|---|---|---|---|");
        for (nodes, _) in case.baseline_indices() {
            let (base, tb) = run(&Baseline::default(), &p, nodes, &guesses, &options, repeat)?;
            let (poly, tv) = run(&vmc, &p, nodes, &guesses, &options, repeat)?;
            let (ours, to) = run(&fixed, &p, nodes, &guesses, &options, repeat)?;
            let opt = optimized(&fixed, &p, nodes, &ours, &options)?;
            println!(
                "| {nodes} | {} | {} | {} | {:+.3} | {:+.3} | {:.4} ({:?}, {} it) |",
                cell(&base, tb),
                cell(&poly, tv),
                cell(&ours, to),
                100.0 * (ours.tf - base.tf) / base.tf,
                100.0 * (ours.tf - poly.tf) / poly.tf,
                opt.tf,
                opt.status,
                opt.stats.iterations
            );
        }
    }

    // Table 5.1
    println!("\nTable 5.1 at 25 nodes (parameters / equalities / inequalities, from the NLPs)");
    println!("| problem | baseline | VMC | BVMC fixed | BVMC optimized |");
    println!("|---|---|---|---|---|");
    let g = Guess::StraightLine;
    let with_optimized = |b: &Bvmc| Bvmc {
        reference: match &b.reference {
            ReferencePoint::Fixed(r) => ReferencePoint::Optimized(r.clone()),
            r => r.clone(),
        },
        ..b.clone()
    };
    let p = snell(SnellTarget::Corrected)?;
    let snell_fixed = Bvmc {
        degree: SNELL_BVMC_DEGREE,
        control_points: SNELL_BVMC_CONTROL_POINTS,
        reference: ReferencePoint::Fixed(SNELL_REFERENCE.to_vec()),
        gauge,
    };
    let vmc = Vmc {
        reference: ReferencePoint::Fixed(SNELL_REFERENCE.to_vec()),
        ..Vmc::default()
    };
    println!(
        "| Snell's river | {} | {} | {} | {} |",
        dims(Baseline::default().transcribe(&p, 25, &g)?.dimensions()),
        dims(vmc.transcribe(&p, 25, &g)?.dimensions()),
        dims(snell_fixed.transcribe(&p, 25, &g)?.dimensions()),
        dims(
            with_optimized(&snell_fixed)
                .transcribe(&p, 25, &g)?
                .dimensions()
        ),
    );
    for case in RobotCase::ALL {
        let p = robot(case)?;
        let vmc = Vmc {
            reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
            ..Vmc::default()
        };
        println!(
            "| robot Case {} | {} | {} | {} | {} |",
            case.number(),
            dims(Baseline::default().transcribe(&p, 25, &g)?.dimensions()),
            dims(vmc.transcribe(&p, 25, &g)?.dimensions()),
            dims(fixed.transcribe(&p, 25, &g)?.dimensions()),
            dims(with_optimized(&fixed).transcribe(&p, 25, &g)?.dimensions()),
        );
    }
    Ok(())
}

//! Trajectory NLP timings: the LGL baseline of robot Case 3 (Sec. 8.2) and of
//! Breakwell (`l = 1/9`) at 25 nodes, solved by the SQP with each Hessian mode.
//!
//! For every run it prints the status, SQP iterations, QP solves, Clarabel
//! iterations and the time breakdown (best of `REPEATS` solves from the same
//! point, so that the numbers are those of a warm cache, not of a first call).
//! The robot starts from the first geometric detour guess, as the tests do.
//!
//! Run: `cargo bench --bench trajectory` (optionally `-- robot` or `-- breakwell`
//! to run one problem, `-- verbose` for the SQP iteration log, `-- once` for a
//! single solve, `-- bfgs`, `-- exact` or `-- hybrid` for some of the Hessian
//! modes). The row
//! `bvmc3/solve` times the phases of a whole solve as `transcribe::solve`
//! runs them (transcription, SQP, solution with its dense check).

use std::time::Instant;

use vmc::nlp::{HessianMode, SqpResult, SqpSettings, SqpSolver};
use vmc::scenarios::{
    ROBOT_BVMC_CONTROL_POINTS, ROBOT_BVMC_DEGREE, ROBOT_BVMC_REFERENCE, RobotCase, breakwell, robot,
};
use vmc::transcribe::{
    Baseline, Bvmc, Gauge, Guess, ReferencePoint, SolveOptions, TranscribedNlp, Transcription, Vmc,
    detour_guesses,
};

const NODES: usize = 25;
const REPEATS: usize = 20;

fn run<N: TranscribedNlp>(
    name: &str,
    nlp: &mut N,
    mode: HessianMode,
    verbose: bool,
    repeats: usize,
) {
    let x0 = nlp.initial_point().to_vec();
    let d = nlp.dims();
    let settings = SqpSettings {
        hessian: mode,
        verbose,
        ..SqpSettings::default()
    };
    let mut best: Option<SqpResult> = None;
    for rep in 0..repeats {
        // A fresh solver each time: nothing carries over between repeats.
        let mut solver = SqpSolver::new(SqpSettings {
            verbose: verbose && rep == 0,
            ..settings.clone()
        });
        let r = solver.solve(nlp, &x0);
        if best
            .as_ref()
            .is_none_or(|b| r.timings.total < b.timings.total)
        {
            best = Some(r);
        }
    }
    let r = best.expect("at least one repeat");
    let t = &r.timings;
    println!(
        "{name:<10} {mode:<6?} n={} m_eq={} m_in={} | {:?} it={} (exact {}) qp={} qp_it={} eqp={} dual={} f={:.8} | \
         total {:.2} ms (eval {:.2}, qp {:.2}, other {:.2}) {:.2} ms/qp",
        d.n,
        d.m_eq,
        d.m_ineq,
        r.status,
        r.iterations,
        r.exact_hessian_iterations,
        r.qp_solves,
        r.qp_iterations,
        r.eqp_solves,
        r.dual_solves,
        r.f,
        1e3 * t.total,
        1e3 * t.evaluation,
        1e3 * t.qp,
        1e3 * t.other,
        1e3 * t.qp / r.qp_solves.max(1) as f64,
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let verbose = args.iter().any(|a| a == "verbose");
    let once = args.iter().any(|a| a == "once");
    let repeats = if once { 1 } else { REPEATS };
    let want = |p: &str| {
        let named: Vec<&String> = args
            .iter()
            .filter(|a| {
                !a.starts_with('-')
                    && !["verbose", "once", "bfgs", "exact", "hybrid"].contains(&a.as_str())
            })
            .collect();
        named.is_empty() || named.iter().any(|a| p.contains(a.as_str()))
    };
    let all = [
        ("bfgs", HessianMode::Bfgs),
        ("exact", HessianMode::Exact),
        ("hybrid", HessianMode::Hybrid),
    ];
    let named_mode = |name: &str| args.iter().any(|a| a == name);
    let any_named = all.iter().any(|(name, _)| named_mode(name));
    let modes: Vec<HessianMode> = all
        .iter()
        .filter(|(name, _)| !any_named || named_mode(name))
        .map(|&(_, mode)| mode)
        .collect();
    if want("robot3") {
        let p = robot(RobotCase::Three).expect("robot case 3");
        let guess = detour_guesses(&p, 4).remove(0);
        for &mode in &modes {
            let mut nlp = Baseline::new()
                .transcribe(&p, NODES, &guess)
                .expect("transcription");
            run("robot3", &mut nlp, mode, verbose, repeats);
        }
    }
    if want("vmc3") {
        let p = robot(RobotCase::Three).expect("robot case 3");
        let guess = detour_guesses(&p, 4).remove(0);
        let vmc = Vmc {
            reference: ReferencePoint::Fixed(RobotCase::Three.vmc_reference_point().to_vec()),
            ..Vmc::default()
        };
        for &mode in &modes {
            let mut nlp = vmc.transcribe(&p, NODES, &guess).expect("transcription");
            run("vmc3", &mut nlp, mode, verbose, repeats);
        }
    }
    if want("bvmc3") {
        let p = robot(RobotCase::Three).expect("robot case 3");
        // the north-west detour: Case 3's best homotopy class (SCENARIOS.md)
        let guess = detour_guesses(&p, 4).remove(0);
        for gauge in [Gauge::Mean, Gauge::Basis] {
            let bvmc = Bvmc {
                degree: ROBOT_BVMC_DEGREE,
                control_points: ROBOT_BVMC_CONTROL_POINTS,
                reference: ReferencePoint::Fixed(ROBOT_BVMC_REFERENCE.to_vec()),
                gauge,
            };
            for &mode in &modes {
                let mut nlp = bvmc.transcribe(&p, NODES, &guess).expect("transcription");
                run(
                    &format!("bvmc3/{gauge:?}"),
                    &mut nlp,
                    mode,
                    verbose,
                    repeats,
                );
            }
        }
    }
    if want("solve") {
        // What a user's `transcribe::solve` spends on BVMC's Case 3 beyond the
        // SQP: the transcription and the solution with its dense check.
        let p = robot(RobotCase::Three).expect("robot case 3");
        let guess = detour_guesses(&p, 4).remove(0);
        let bvmc = Bvmc {
            degree: ROBOT_BVMC_DEGREE,
            control_points: ROBOT_BVMC_CONTROL_POINTS,
            reference: ReferencePoint::Fixed(ROBOT_BVMC_REFERENCE.to_vec()),
            gauge: Gauge::Mean,
        };
        let options = SolveOptions::default();
        let mut phases: [Vec<f64>; 3] = Default::default();
        for _ in 0..10 * repeats {
            let t0 = Instant::now();
            let mut nlp = bvmc.transcribe(&p, NODES, &guess).expect("transcription");
            let t1 = Instant::now();
            let x0 = nlp.initial_point().to_vec();
            let r = SqpSolver::new(options.sqp.clone()).solve(&mut nlp, &x0);
            let t2 = Instant::now();
            let sol = nlp.solution(&r, options.dense_samples).expect("solution");
            let t3 = Instant::now();
            assert!(sol.status.is_success(), "{:?}", sol.status);
            for (v, d) in phases.iter_mut().zip([t1 - t0, t2 - t1, t3 - t2]) {
                v.push(d.as_secs_f64());
            }
        }
        let [tr, sqp, so] = phases.map(|mut v| {
            v.sort_by(f64::total_cmp);
            1e3 * v[v.len() / 2]
        });
        println!(
            "bvmc3/solve (medians of {}): transcription {tr:.3} ms, SQP {sqp:.3} ms, \
             solution with its {}-sample dense check {so:.3} ms, total {:.3} ms",
            10 * repeats,
            options.dense_samples,
            tr + sqp + so
        );
    }
    if want("breakwell") {
        let p = breakwell(1.0 / 9.0).expect("breakwell");
        for &mode in &modes {
            let mut nlp = Baseline::new()
                .transcribe(&p, NODES, &Guess::StraightLine)
                .expect("transcription");
            run("breakwell", &mut nlp, mode, verbose, repeats);
        }
    }
}

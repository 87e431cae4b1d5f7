//! Free-flying MC in LVLH (Ch. 7): Algorithm 7.1 at N = 14 from a poor guess,
//! and one step of the Sec. 7.4 EKF (prediction over 10 s in two RK4 steps,
//! then the update).
//!
//! The scenario is the project's own (the dissertation gives no LVLH
//! numbers): the orbit μ⊕, R = 6778 km; the exact case of the spec's truth
//! L7 (shadowee at rest 1 km cross-track, reference 3 km cross-track,
//! ν̇₀ = 2e−4 1/s), started from r_ref = (0.05, −0.05, 2.8) km and 1.1 t_f.
//! The SQP's stationarity tolerance is 1e-10. Each row is the median and the
//! best of `REPEATS` timed runs.
//!
//! The energy-optimal MC rendezvous (also the project's scenario: the
//! shadowee (0.5, −1, 0.3) km, (5, −11, 2)e−4 km/s, reference (3, 2, 1.5) km,
//! ν̇₀ = 2e−4 1/s, ν̇_f = 0, t_f = 1500 s) by VMC, BVMC, the full-space
//! baseline and the Gramian closed form, VMC and BVMC with the reference
//! point optimized in a box around the shadowee's start; and the 200-seed
//! Monte Carlo of the EKF detector (`lvlh::simulation`, default settings,
//! rayon), timed 5 times.
//!
//! Run: `cargo bench --bench lvlh`.

use std::hint::black_box;
use std::time::Instant;

use vmc::lvlh::{
    CrossTrackFree, Ekf, EkfCase, FreeFlyingMc, MeasurementModel, NoiseModel, RendezvousMethod,
    RowWeights, Scenario, SearchBounds, SimulationConfig, ekf::Covariance, ekf::State,
};
use vmc::model::Bound;
use vmc::nlp::SqpSettings;

const REPEATS: usize = 200;

fn timed<F: FnMut()>(mut f: F, inner: usize) -> (f64, f64) {
    let mut times: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let clock = Instant::now();
            for _ in 0..inner {
                f();
            }
            clock.elapsed().as_secs_f64() / inner as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[REPEATS / 2], times[0])
}

fn main() {
    let cw = vmc::scenarios::rendezvous_orbit();
    let n = cw.mean_motion;
    let nu_dot0 = 2e-4;
    let t_f = (2.0 * n).atan2(2.0 * nu_dot0) / n;
    let path = CrossTrackFree::new(&cw, 3.0, nu_dot0).expect("path");
    let nu_dot_f = {
        // ν = (z_a − 3)/(z_p − 3) on the z-axis; ν̇ at arrival
        let (s, c) = (n * t_f).sin_cos();
        let (za, za_dot) = (
            3.0 * c - 2.0 * nu_dot0 / n * s,
            -3.0 * n * s - 2.0 * nu_dot0 * c,
        );
        let (zp, zp_dot) = (c, -n * s);
        (za_dot * (zp - 3.0) - (za - 3.0) * zp_dot) / (zp - 3.0).powi(2)
    };
    let mc = FreeFlyingMc::new(
        cw,
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        0.0,
        nu_dot0,
        nu_dot_f,
        14,
        RowWeights::natural(&cw, 3.0),
    )
    .expect("problem");
    let bounds = SearchBounds {
        r_ref: [
            Bound::new("x", -1.0, 1.0).unwrap(),
            Bound::new("y", -1.0, 1.0).unwrap(),
            Bound::new("z", 2.0, 4.0).unwrap(),
        ],
        t_f: Bound::new("t_f", 0.5 * t_f, 2.0 * t_f).unwrap(),
    };
    let settings = SqpSettings {
        tol: 1e-10,
        ..SqpSettings::default()
    };
    let sol = mc
        .solve([0.05, -0.05, 2.8], 1.1 * t_f, &bounds, &settings)
        .expect("solve");
    let (med, best) = timed(
        || {
            black_box(
                mc.solve([0.05, -0.05, 2.8], 1.1 * t_f, &bounds, &settings)
                    .ok(),
            );
        },
        1,
    );
    println!("| case | median | best | notes |");
    println!("|---|---|---|---|");
    println!(
        "| Algorithm 7.1, N = 14, poor guess | {:.3} ms | {:.3} ms | {:?}, {} SQP iterations, |r_ref − r_ref*| = {:.1e} km, |t_f − t_f*| = {:.1e} s, f = {:.1e} |",
        1e3 * med,
        1e3 * best,
        sol.sqp.status,
        sol.sqp.iterations,
        (0..3)
            .map(|i| (sol.fit.r_ref[i] - [0.0, 0.0, 3.0][i]).abs())
            .fold(0.0, f64::max),
        (sol.fit.t_f - t_f).abs(),
        sol.fit.f,
    );
    let (med, best) = timed(
        || {
            black_box(mc.fit([0.05, -0.05, 2.8], 1.1 * t_f).ok());
        },
        10,
    );
    println!(
        "| one least-squares PCP fit (steps 2a–2g), N = 14 | {:.1} µs | {:.1} µs | |",
        1e6 * med,
        1e6 * best
    );

    let truth = |t: f64| {
        let s = path.state(t);
        let mut x = State::zeros();
        x.fixed_rows_mut::<6>(0).copy_from_slice(&s);
        x[8] = 3.0;
        x[9] = path.pcp(t).v;
        x
    };
    let noise = NoiseModel {
        cw: 1e-14,
        reference: 1e-10,
        pcp: 1e-12,
        position: 1e-6,
        line: 1e-8,
    };
    let p0 = Covariance::identity() * 1e-4;
    for model in [
        MeasurementModel::AsPrinted,
        MeasurementModel::PositionAndLine,
    ] {
        let ekf0 = Ekf::new(
            cw,
            EkfCase::ShadoweeAtOrigin,
            model,
            noise,
            truth(0.0),
            p0,
            0.0,
            5.0,
        )
        .expect("filter");
        let z = {
            let x = truth(10.0);
            [x[0], x[1], x[2]]
        };
        let (med, best) = timed(
            || {
                let mut ekf = ekf0.clone();
                black_box(ekf.step(10.0, &z).ok());
            },
            100,
        );
        println!(
            "| one EKF step ({model:?}: 10 s in 2 RK4 steps, then the update) | {:.2} µs | {:.2} µs | |",
            1e6 * med,
            1e6 * best
        );
    }

    let problem = vmc::scenarios::rendezvous();
    let qp = SqpSettings::default();
    for (label, method) in [
        ("VMC, 16 nodes", RendezvousMethod::Vmc { nodes: 16 }),
        (
            "BVMC, 10 control points, degree 4, 8 nodes per span",
            RendezvousMethod::Bvmc {
                n_control: 10,
                degree: 4,
                nodes_per_span: 8,
            },
        ),
        (
            "full-space baseline, 24 nodes",
            RendezvousMethod::Baseline { nodes: 24 },
        ),
    ] {
        let plan = problem.solve(method, &qp).expect("plan");
        let (med, best) = timed(
            || {
                black_box(problem.solve(method, &qp).ok());
            },
            1,
        );
        println!(
            "| MC rendezvous, {label} | {:.3} ms | {:.3} ms | {:?}, {} SQP iterations, J = {:.6e} km²/s³ |",
            1e3 * med,
            1e3 * best,
            plan.sqp.status,
            plan.sqp.iterations,
            plan.cost
        );
    }
    // the reference point optimized in a box around the shadowee's start
    let reference_bounds = [
        Bound::new("x", -2.0, 3.5).unwrap(),
        Bound::new("y", -3.5, 2.5).unwrap(),
        Bound::new("z", -2.0, 2.5).unwrap(),
    ];
    for (label, method) in [
        ("VMC, 16 nodes", RendezvousMethod::Vmc { nodes: 16 }),
        (
            "BVMC, 10 control points, degree 4, 8 nodes per span",
            RendezvousMethod::Bvmc {
                n_control: 10,
                degree: 4,
                nodes_per_span: 8,
            },
        ),
        (
            "full-space baseline, 24 nodes",
            RendezvousMethod::Baseline { nodes: 24 },
        ),
    ] {
        let plan = problem
            .solve_free_reference(method, &reference_bounds, &qp)
            .expect("plan");
        let (med, best) = timed(
            || {
                black_box(
                    problem
                        .solve_free_reference(method, &reference_bounds, &qp)
                        .ok(),
                );
            },
            1,
        );
        println!(
            "| MC rendezvous, reference optimized, {label} | {:.3} ms | {:.3} ms | {:?}, {} SQP iterations, J = {:.6e} km²/s³ at r_ref = ({:.4}, {:.4}, {:.4}) km |",
            1e3 * med,
            1e3 * best,
            plan.sqp.status,
            plan.sqp.iterations,
            plan.cost,
            plan.r_ref[0],
            plan.r_ref[1],
            plan.r_ref[2]
        );
    }
    let gram = problem.gramian_minimum().expect("gramian");
    let (med, best) = timed(
        || {
            black_box(problem.gramian_minimum().ok());
        },
        10,
    );
    println!(
        "| unconstrained CW minimum (Gramian closed form) | {:.1} µs | {:.1} µs | J* = {:.6e} km²/s³ |",
        1e6 * med,
        1e6 * best,
        gram.cost
    );
    let scenario = Scenario::new(SimulationConfig::default()).expect("scenario");
    let mut walls: Vec<f64> = (0..5)
        .map(|_| {
            let clock = Instant::now();
            black_box(scenario.monte_carlo(200, 0).ok());
            clock.elapsed().as_secs_f64()
        })
        .collect();
    walls.sort_by(f64::total_cmp);
    let s = scenario.monte_carlo(200, 0).expect("monte carlo");
    println!(
        "| Monte Carlo, 200 seeds × 2 truths, {} updates each ({} threads) | {:.1} ms | {:.1} ms | detection {:.3}, false alarms {:.4} per decision, NIS mean {:.3}, position NEES mean {:.3}, inside 95% bounds {:.2} / {:.2} |",
        s.times.len(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        1e3 * walls[2],
        1e3 * walls[0],
        s.detection_rate,
        s.false_alarm_rate,
        s.nis_grand_mean,
        s.nees_grand_mean,
        s.nis_inside,
        s.nees_inside
    );
}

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
//! Run: `cargo bench --bench lvlh`.

use std::hint::black_box;
use std::time::Instant;

use vmc::lvlh::{
    CrossTrackFree, Ekf, EkfCase, FreeFlyingMc, MeasurementModel, NoiseModel, RowWeights,
    SearchBounds, ekf::Covariance, ekf::State,
};
use vmc::model::{Bound, ClohessyWiltshire};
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
    let cw = ClohessyWiltshire::from_orbit(398_600.441_8, 6778.0).expect("test orbit");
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
}

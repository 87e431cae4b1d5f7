//! The EKF of Sec. 7.4: Jacobians against differences (spec truth L9), the
//! filter on a noise-free MC truth (L12), consistency on seeded runs and
//! detection. Scenarios are the project's own (the dissertation gives no
//! numbers): the orbit μ⊕, R = 6778 km, lengths in km.

use super::*;
use crate::lvlh::CrossTrackFree;
use crate::scenarios::{RENDEZVOUS_SHADOWEE as SHADOWEE, rendezvous_orbit as cw};

fn general_state() -> State {
    State::from_column_slice(&[0.8, -0.4, 1.2, 1e-3, -5e-4, 8e-4, 2.0, 1.0, 3.0, 0.4])
}

fn quiet() -> NoiseModel {
    NoiseModel {
        cw: 0.0,
        reference: 0.0,
        pcp: 0.0,
        position: 1e-6,
        line: 1e-8,
    }
}

fn filter(case: EkfCase, model: MeasurementModel, x0: State, p0: Covariance) -> Ekf {
    Ekf::new(cw(), case, model, quiet(), x0, p0, 0.0, 5.0).unwrap()
}

fn central<const M: usize>(f: impl Fn(&State) -> [f64; M], x: &State, j: usize) -> [f64; M] {
    let h = 1e-5 * x[j].abs().max(1e-6);
    let (mut xp, mut xm) = (*x, *x);
    xp[j] += h;
    xm[j] -= h;
    let (fp, fm) = (f(&xp), f(&xm));
    std::array::from_fn(|i| (fp[i] - fm[i]) / (2.0 * h))
}

#[test]
fn the_process_jacobian_matches_central_differences() {
    let ekf = filter(
        EkfCase::MovingShadowee(SHADOWEE),
        MeasurementModel::AsPrinted,
        general_state(),
        Covariance::identity(),
    );
    let x = general_state();
    let t = 700.0;
    let f = ekf.process_jacobian(&x, t);
    for j in 0..10 {
        let col = central::<10>(|x| ekf.process(x, t).into(), &x, j);
        for i in 0..10 {
            let scale = f.row(i).abs().max().max(1e-30);
            assert!(
                (f[(i, j)] - col[i]).abs() < 3e-10 * scale,
                "F[{i},{j}] = {} vs {}",
                f[(i, j)],
                col[i]
            );
        }
    }
}

#[test]
fn case_one_reduces_to_the_printed_a2_row() {
    let ekf = filter(
        EkfCase::ShadoweeAtOrigin,
        MeasurementModel::AsPrinted,
        general_state(),
        Covariance::identity(),
    );
    let x = general_state();
    let f = ekf.process_jacobian(&x, 0.0);
    let v = [x[3], x[4], x[5]];
    let r = [x[6], x[7], x[8]];
    let (nv, nr) = (
        v.iter().map(|a| a * a).sum::<f64>().sqrt(),
        r.iter().map(|a| a * a).sum::<f64>().sqrt(),
    );
    assert!((ekf.process(&x, 0.0)[9] - nv / nr).abs() < 1e-18);
    for i in 0..3 {
        assert!((f[(9, 3 + i)] - v[i] / (nv * nr)).abs() < 1e-15);
        assert!((f[(9, 6 + i)] + nv * r[i] / nr.powi(3)).abs() < 1e-18);
        assert_eq!(f[(9, i)], 0.0);
    }
    assert!(f[(9, 9)].abs() < 1e-20);
}

#[test]
fn the_measurement_jacobians_match_central_differences() {
    for model in [
        MeasurementModel::AsPrinted,
        MeasurementModel::PositionAndLine,
    ] {
        let ekf = filter(
            EkfCase::MovingShadowee(SHADOWEE),
            model,
            general_state(),
            Covariance::identity(),
        );
        let (x, t) = (general_state(), 900.0);
        let h = ekf.measurement_jacobian(&x, t);
        assert_eq!(h.len(), model.rows());
        let columns: Vec<[f64; 6]> = (0..10)
            .map(|j| {
                central(
                    |x| {
                        let m = ekf.measurement(x, t);
                        std::array::from_fn::<f64, 6, _>(|i| m.get(i).copied().unwrap_or(0.0))
                    },
                    &x,
                    j,
                )
            })
            .collect();
        for (i, row) in h.iter().enumerate() {
            for (j, (value, column)) in row.iter().zip(&columns).enumerate() {
                assert!((value - column[i]).abs() < 1e-9, "{model:?} H[{i},{j}]");
            }
        }
    }
}

/// The exact Case-1 MC of Lemma 7.1(1): z_ref = 3 km, ν̇₀ = 2e−4 1/s.
fn mc_truth() -> (CrossTrackFree, impl Fn(f64) -> State) {
    let path = CrossTrackFree::new(&cw(), 3.0, 2e-4).unwrap();
    let truth = move |t: f64| {
        let s = path.state(t);
        let mut x = State::zeros();
        for i in 0..6 {
            x[i] = s[i];
        }
        x[8] = 3.0;
        x[9] = path.pcp(t).v;
        x
    };
    (path, truth)
}

#[test]
fn the_filter_stays_on_a_noise_free_mc_truth() {
    let (path, truth) = mc_truth();
    let p0 = Covariance::from_diagonal(&SVector::from([
        1e-4, 1e-4, 1e-4, 1e-8, 1e-8, 1e-8, 1e-4, 1e-4, 1e-4, 1e-4,
    ]));
    for model in [
        MeasurementModel::AsPrinted,
        MeasurementModel::PositionAndLine,
    ] {
        let mut ekf = filter(EkfCase::ShadoweeAtOrigin, model, truth(0.0), p0);
        let steps = (path.first_arrival() / 10.0) as usize;
        for k in 1..=steps {
            let t = 10.0 * k as f64;
            let x = truth(t);
            let inn = ekf.step(t, &[x[0], x[1], x[2]]).unwrap();
            assert!(
                inn.residual.iter().all(|r| r.abs() < 1e-11),
                "{model:?} t = {t}: {:?}",
                inn.residual
            );
            assert!((ekf.x - x).abs().max() < 1e-10, "{model:?} t = {t}");
        }
    }
}

/// A seeded normal generator (splitmix64 and Box–Muller).
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn sample(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

const SIGMA: f64 = 1e-3;

fn p0_spread() -> Covariance {
    Covariance::from_diagonal(&SVector::from([
        1e-4, 1e-4, 1e-4, 1e-10, 1e-10, 1e-10, 1e-4, 1e-4, 1e-4, 1e-4,
    ]))
}

/// One seeded run on the MC truth from a start drawn from P₀; returns the
/// filter and the NIS values.
fn seeded_run(seed: u64) -> (Ekf, State, Vec<f64>) {
    let (path, truth) = mc_truth();
    let mut rng = Normal(seed);
    let p0 = p0_spread();
    let mut x0 = truth(0.0);
    for i in 0..10 {
        x0[i] += p0[(i, i)].sqrt() * rng.sample();
    }
    let noise = NoiseModel {
        position: SIGMA * SIGMA,
        ..quiet()
    };
    let mut ekf = Ekf::new(
        cw(),
        EkfCase::ShadoweeAtOrigin,
        MeasurementModel::AsPrinted,
        noise,
        x0,
        p0,
        0.0,
        5.0,
    )
    .unwrap();
    let mut nis = Vec::new();
    let steps = (path.first_arrival() / 10.0) as usize;
    for k in 1..=steps {
        let t = 10.0 * k as f64;
        let x = truth(t);
        let z = [
            x[0] + SIGMA * rng.sample(),
            x[1] + SIGMA * rng.sample(),
            x[2] + SIGMA * rng.sample(),
        ];
        nis.push(ekf.step(t, &z).unwrap().nis);
    }
    (ekf, truth(10.0 * steps as f64), nis)
}

#[test]
fn the_observable_position_converges_from_a_poor_start() {
    // (1 − ν̂) r̂_ref is the observable part; ν̂ and ‖r̂_ref‖ need not converge
    // separately (the Case-1 ambiguity)
    let (ekf, x, _) = seeded_run(7);
    let r_hat: [f64; 3] = std::array::from_fn(|i| (1.0 - ekf.x[9]) * ekf.x[6 + i]);
    let err = (0..3)
        .map(|i| (r_hat[i] - x[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(err < 3.0 * SIGMA, "{err}");
}

#[test]
fn the_innovations_are_consistent_on_seeded_runs() {
    // time-averaged NIS of one run, and NEES at the end over 20 runs, inside
    // their two-sided 95% χ² bounds
    let (_, _, nis) = seeded_run(11);
    let k = nis.len() as f64;
    let mean = nis.iter().sum::<f64>() / k;
    let (lo, hi) = (
        chi2_quantile(0.025, 3.0 * k) / k,
        chi2_quantile(0.975, 3.0 * k) / k,
    );
    assert!(
        lo < mean && mean < hi,
        "NIS mean {mean} outside [{lo}, {hi}]"
    );
    // NEES of the observable position (1 − ν) r_ref (3 dof) at the end, over
    // 20 runs. The full 10-state NEES is not a consistency measure here: the
    // linearization sees the Case-1 ambiguity of (ν, ‖r_ref‖) as observable
    // because its direction turns with ν, so P shrinks where the error cannot.
    let runs = 20;
    let mut nees = 0.0;
    for seed in 0..runs {
        let (ekf, x, _) = seeded_run(100 + seed);
        let g = |x: &State| SVector::<f64, 3>::from_fn(|i, _| (1.0 - x[9]) * x[6 + i]);
        let jac = SMatrix::<f64, 3, 10>::from_fn(|i, j| match j {
            9 => -ekf.x[6 + i],
            j if j == 6 + i => 1.0 - ekf.x[9],
            _ => 0.0,
        });
        let e = g(&x) - g(&ekf.x);
        let s = jac * ekf.p * jac.transpose();
        let chol = s
            .cholesky()
            .expect("the position covariance stays positive definite");
        nees += e.dot(&chol.solve(&e));
    }
    let r = runs as f64;
    let mean = nees / r;
    let (lo, hi) = (
        chi2_quantile(0.025, 3.0 * r) / r,
        chi2_quantile(0.975, 3.0 * r) / r,
    );
    assert!(
        lo < mean && mean < hi,
        "NEES mean {mean} outside [{lo}, {hi}]"
    );
}

#[test]
fn the_detector_tells_mc_from_free_flight() {
    let (path, truth) = mc_truth();
    let noise = NoiseModel {
        position: SIGMA * SIGMA,
        ..quiet()
    };
    // a free flight that leaves the line of sight: same start, a sideways push
    let mut free0 = truth(0.0);
    free0[3] += 2e-4;
    let free = |t: f64| {
        let s0: [f64; 6] = std::array::from_fn(|i| free0[i]);
        cw().propagate(&s0, t)
    };
    let mut verdicts = [Vec::new(), Vec::new()];
    for (which, verdict) in verdicts.iter_mut().enumerate() {
        let mut rng = Normal(5);
        let mut ekf = Ekf::new(
            cw(),
            EkfCase::ShadoweeAtOrigin,
            MeasurementModel::AsPrinted,
            noise,
            truth(0.0),
            p0_spread(),
            0.0,
            5.0,
        )
        .unwrap();
        let mut det = Detector::new(10, 3, 0.01).unwrap();
        for k in 1..=(path.first_arrival() / 10.0) as usize {
            let t = 10.0 * k as f64;
            let r = if which == 0 {
                let x = truth(t);
                [x[0], x[1], x[2]]
            } else {
                let s = free(t);
                [s[0], s[1], s[2]]
            };
            let z = r.map(|v| v + SIGMA * rng.sample());
            verdict.push(det.push(ekf.step(t, &z).unwrap().nis));
        }
    }
    let count = |v: &[DetectorVerdict], w| v.iter().filter(|&&x| x == w).count();
    let decided = verdicts[0].len() - 9;
    assert_eq!(count(&verdicts[0], DetectorVerdict::Undecided), 9);
    assert!(
        count(&verdicts[0], DetectorVerdict::NotMc) <= decided / 20,
        "false alarms"
    );
    assert!(
        count(&verdicts[1], DetectorVerdict::NotMc) >= decided / 2,
        "missed detections"
    );
}

#[test]
fn the_chi_square_quantiles_are_close_to_the_tables() {
    // tabulated: χ²₀.₉₅(3) = 7.8147, χ²₀.₉₉(30) = 50.892, χ²₀.₀₂₅(300) = 253.912
    assert!((chi2_quantile(0.95, 3.0) / 7.8147 - 1.0).abs() < 1e-2);
    assert!((chi2_quantile(0.99, 30.0) / 50.892 - 1.0).abs() < 1e-3);
    assert!((chi2_quantile(0.025, 300.0) / 253.912 - 1.0).abs() < 1e-4);
    assert!((normal_quantile(0.975) - 1.959_963_985).abs() < 1e-8);
}

#[test]
fn bad_input_is_named() {
    let x0 = general_state();
    let mut p0 = Covariance::identity();
    p0[(0, 1)] = 0.5;
    let e = Ekf::new(
        cw(),
        EkfCase::ShadoweeAtOrigin,
        MeasurementModel::AsPrinted,
        quiet(),
        x0,
        p0,
        0.0,
        5.0,
    )
    .unwrap_err();
    assert!(matches!(e, LvlhError::NotPositive { field: "p0", .. }));
    let bad = NoiseModel {
        position: 0.0,
        ..quiet()
    };
    let e = Ekf::new(
        cw(),
        EkfCase::ShadoweeAtOrigin,
        MeasurementModel::AsPrinted,
        bad,
        x0,
        Covariance::identity(),
        0.0,
        5.0,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("noise.position"), "{e}");
    let e = Ekf::new(
        cw(),
        EkfCase::ShadoweeAtOrigin,
        MeasurementModel::PositionAndLine,
        quiet(),
        x0,
        Covariance::identity(),
        0.0,
        0.0,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("max_step"), "{e}");
    let mut ekf = filter(
        EkfCase::ShadoweeAtOrigin,
        MeasurementModel::AsPrinted,
        x0,
        Covariance::identity(),
    );
    assert!(
        ekf.step(10.0, &[f64::NAN, 0.0, 0.0])
            .unwrap_err()
            .to_string()
            .starts_with("z[0]")
    );
    assert!(
        Detector::new(0, 3, 0.01)
            .unwrap_err()
            .to_string()
            .starts_with("window")
    );
    assert!(
        Detector::new(5, 3, 0.7)
            .unwrap_err()
            .to_string()
            .starts_with("false_alarm")
    );
}

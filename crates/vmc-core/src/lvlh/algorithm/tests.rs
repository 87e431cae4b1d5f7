//! Algorithm 7.1 against its exact case (spec truth L7), its identities and its
//! errors. Every scenario is the project's own: the dissertation gives no LVLH
//! numbers. The orbit is μ⊕ = 398600.4418 km³/s², R = 6778 km.

use super::*;
use crate::nlp::Status;

fn cw() -> ClohessyWiltshire {
    ClohessyWiltshire::from_orbit(398_600.441_8, 6778.0).unwrap()
}

/// The exact case: shadowee at rest 1 km cross-track, reference 3 km
/// cross-track, ν̇₀ = 2e−4 1/s. Everything stays on the z-axis, where free CW
/// motion is harmonic, so the shadower's free path from the reference with
/// velocity ν̇₀ (r_p − r_ref) is an exact free-flying MC.
struct Exact {
    n: f64,
    nu_dot0: f64,
}

impl Exact {
    const SHADOWEE: [f64; 6] = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    const R_REF: [f64; 3] = [0.0, 0.0, 3.0];

    fn new() -> Self {
        Self {
            n: cw().mean_motion,
            nu_dot0: 2e-4,
        }
    }

    /// Arrival: 3c − (2ν̇₀/n) s = c, i.e. t_f = atan2(2n, 2ν̇₀)/n.
    fn t_f(&self) -> f64 {
        (2.0 * self.n).atan2(2.0 * self.nu_dot0) / self.n
    }

    /// `(ν, ν̇)` from z_a = 3c − (2ν̇₀/n) s and z_p = c: ν = (z_a − 3)/(z_p − 3).
    fn nu(&self, t: f64) -> (f64, f64) {
        let n = self.n;
        let (s, c) = (n * t).sin_cos();
        let v0 = -2.0 * self.nu_dot0;
        let (za, za_dot) = (3.0 * c + v0 / n * s, -3.0 * n * s + v0 * c);
        let (zp, zp_dot) = (c, -n * s);
        let nu = (za - 3.0) / (zp - 3.0);
        let nu_dot = (za_dot * (zp - 3.0) - (za - 3.0) * zp_dot) / (zp - 3.0).powi(2);
        (nu, nu_dot)
    }

    fn problem(&self, degree: usize, weights: RowWeights) -> FreeFlyingMc {
        let nu_dot_f = self.nu(self.t_f()).1;
        FreeFlyingMc::new(
            cw(),
            Self::SHADOWEE,
            0.0,
            self.nu_dot0,
            nu_dot_f,
            degree,
            weights,
        )
        .unwrap()
    }
}

#[test]
fn the_exact_case_has_its_arrival_time_and_end_rate() {
    let ex = Exact::new();
    assert!((ex.t_f() - 1233.720).abs() < 5e-4);
    let (nu, nu_dot) = ex.nu(ex.t_f());
    assert!((nu - 1.0).abs() < 1e-14);
    assert!((nu_dot - 8.131436e-4).abs() < 5e-10);
    assert_eq!(ex.nu(0.0), (0.0, ex.nu_dot0));
}

#[test]
fn the_exact_case_converges_spectrally() {
    // f (unit weights, (km/s²)²) and max |ν − ν_exact| at N = 6, 10, 14, 20;
    // an independent implementation measured f = 2.6e−16, 2.6e−20, 4.1e−26,
    // 1.1e−31 and errors 1.1e−4, 1.3e−7, 9.4e−11, 1.3e−12
    let ex = Exact::new();
    let mut last = (f64::INFINITY, f64::INFINITY);
    for (degree, f_ref, err_ref) in [
        (6, 2.6e-16, 1.1e-4),
        (10, 2.6e-20, 1.3e-7),
        (14, 4.1e-26, 9.4e-11),
        (20, 1.1e-31, 1.3e-12),
    ] {
        let fit = ex
            .problem(degree, RowWeights::UNIT)
            .fit(Exact::R_REF, ex.t_f())
            .unwrap();
        let err = fit
            .times
            .iter()
            .zip(&fit.nu)
            .map(|(&t, &nu)| (nu - ex.nu(t).0).abs())
            .fold(0.0, f64::max);
        // the same magnitudes, to within a factor 2; at N = 20 both reach the
        // rounding floor, where only the upper side means anything
        let floor = degree == 20;
        assert!(
            fit.f < 2.0 * f_ref && (floor || fit.f > 0.5 * f_ref),
            "N = {degree}: f = {:e}",
            fit.f
        );
        assert!(
            err < 2.0 * err_ref && (floor || err > 0.5 * err_ref),
            "N = {degree}: {err:e}"
        );
        // e's thrust rows are minus the thrust: equal up to the rounding of
        // terms of size n² ‖r‖ (km/s²)
        let rounding = 1e3 * f64::EPSILON * ex.n * ex.n * 3.0 * ((3 * degree + 5) as f64).sqrt();
        assert!((fit.unweighted_f().sqrt() - fit.f.sqrt()).abs() <= rounding);
        // falling faster than any power of N
        assert!(fit.f < 1e-3 * last.0 && err < 1e-1 * last.1);
        last = (fit.f, err);
        // the path lies on the line of sight and ends on the shadowee
        let end = ex.problem(degree, RowWeights::UNIT).shadowee(ex.t_f());
        let last_pos = fit.shadower[degree];
        assert!((0..3).all(|i| (last_pos[i] - end.r[i]).abs() < 1e-15));
    }
}

fn box_around(r: [f64; 3], half: f64, t_f: (f64, f64)) -> SearchBounds {
    SearchBounds {
        r_ref: std::array::from_fn(|i| Bound::new("r_ref", r[i] - half, r[i] + half).unwrap()),
        t_f: Bound::new("t_f", t_f.0, t_f.1).unwrap(),
    }
}

#[test]
fn the_minimizer_recovers_the_reference_and_the_final_time() {
    // from a poor guess, with the natural row weights; the discrete
    // minimizer approaches the exact (r_ref, t_f) spectrally in N
    let ex = Exact::new();
    let t_f = ex.t_f();
    let bounds = box_around([0.0, 0.0, 3.0], 1.0, (0.5 * t_f, 2.0 * t_f));
    let settings = SqpSettings {
        tol: 1e-14,
        ..SqpSettings::default()
    };
    let mut errors = Vec::new();
    for degree in [10, 14, 20] {
        let mc = ex.problem(degree, RowWeights::natural(&cw(), 3.0));
        let sol = mc
            .solve([0.05, -0.05, 2.8], 1.1 * t_f, &bounds, &settings)
            .unwrap();
        assert!(
            sol.sqp.status.is_success(),
            "N = {degree}: {:?}",
            sol.sqp.status
        );
        let fit = &sol.fit;
        let r_err = (0..3)
            .map(|i| (fit.r_ref[i] - Exact::R_REF[i]).abs())
            .fold(0.0, f64::max);
        let t_err = (fit.t_f - t_f).abs() / t_f;
        errors.push(r_err.max(t_err));
        if degree == 20 {
            assert!(r_err < 1e-10, "N = {degree}: {:?}", fit.r_ref);
            assert!(t_err < 1e-10, "N = {degree}: {}", fit.t_f);
            assert!(fit.delta_v_req < 1e-12);
        }
    }
    assert!(
        errors[1] < 1e-2 * errors[0] && errors[2] < errors[1],
        "{errors:?}"
    );
}

#[test]
fn the_gradient_matches_differences_of_the_objective() {
    // a general geometry (project choice): a drifting shadowee, an off-axis reference
    let mc = FreeFlyingMc::new(
        cw(),
        [0.5, -1.0, 0.3, 5e-4, -1.1e-3, 2e-4],
        0.0,
        2e-4,
        5e-4,
        14,
        RowWeights::natural(&cw(), 2.0),
    )
    .unwrap();
    let bounds = box_around([1.2, 0.4, -1.5], 5.0, (100.0, 9000.0));
    let mut outer = Outer::new(&mc, 2.0, &bounds);
    let x = outer.scale(&[1.2, 0.4, -1.5], 2500.0);
    let mut g = [0.0; 4];
    outer.gradient(&x, &mut g).unwrap();
    for j in 0..4 {
        let h = 1e-6;
        let (mut xp, mut xm) = (x, x);
        xp[j] += h;
        xm[j] -= h;
        let fd = (outer.objective(&xp).unwrap() - outer.objective(&xm).unwrap()) / (2.0 * h);
        assert!((g[j] - fd).abs() < 1e-6 * g.iter().map(|v| v.abs()).fold(0.0, f64::max));
    }
}

#[test]
fn the_general_case_needs_thrust_and_says_how_much() {
    // no exact free MC exists here: f > 0 and Δv_req is the quadrature of the
    // thrust the path needs; flying it free instead leaves the planned path by
    // at most max ‖Φ_rv‖ Δv_req (the CW response to the missing impulses)
    let m = cw();
    let mc = FreeFlyingMc::new(
        m,
        [0.5, -1.0, 0.3, 5e-4, -1.1e-3, 2e-4],
        0.0,
        2e-4,
        5e-4,
        14,
        RowWeights::natural(&m, 2.0),
    )
    .unwrap();
    let fit = mc.fit([1.2, 0.4, -1.5], 2500.0).unwrap();
    assert!(fit.f > 0.0 && fit.delta_v_req > 0.0);
    let quad: f64 = fit
        .thrust
        .iter()
        .zip(mc.lgl.weights())
        .map(|(a, w)| w * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())
        .sum::<f64>()
        * 0.5
        * fit.t_f;
    assert!((quad - fit.delta_v_req).abs() <= 1e-14 * quad);
    let s_ref0 = mc.shadowee(0.0);
    let v0: [f64; 3] = std::array::from_fn(|i| fit.nu_dot[0] * (s_ref0.r[i] - fit.r_ref[i]));
    let start = [
        fit.r_ref[0],
        fit.r_ref[1],
        fit.r_ref[2],
        v0[0],
        v0[1],
        v0[2],
    ];
    // ‖Φ_rv(τ)‖ ≤ its Frobenius norm; take the worst over the interval
    let phi_rv = |tau: f64| -> f64 {
        (0..3)
            .map(|j| {
                let mut e = [0.0; 6];
                e[3 + j] = 1.0;
                let s = m.propagate(&e, tau);
                s[0] * s[0] + s[1] * s[1] + s[2] * s[2]
            })
            .sum::<f64>()
            .sqrt()
    };
    let gain = (0..=200)
        .map(|k| phi_rv(fit.t_f * k as f64 / 200.0))
        .fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    for (k, &t) in fit.times.iter().enumerate() {
        let free = m.propagate(&start, t);
        let p = fit.shadower[k];
        worst = worst.max(
            ((free[0] - p[0]).powi(2) + (free[1] - p[1]).powi(2) + (free[2] - p[2]).powi(2)).sqrt(),
        );
    }
    assert!(
        worst > 0.0 && worst <= 1.01 * gain * fit.delta_v_req,
        "{worst} vs {}",
        gain * fit.delta_v_req
    );
}

#[test]
fn natural_weights_make_the_objective_independent_of_the_length_unit() {
    let m = cw();
    let s_km = [0.5, -1.0, 0.3, 5e-4, -1.1e-3, 2e-4];
    let s_m: [f64; 6] = std::array::from_fn(|i| 1000.0 * s_km[i]);
    let km = FreeFlyingMc::new(m, s_km, 0.0, 2e-4, 5e-4, 10, RowWeights::natural(&m, 2.0)).unwrap();
    let metres =
        FreeFlyingMc::new(m, s_m, 0.0, 2e-4, 5e-4, 10, RowWeights::natural(&m, 2000.0)).unwrap();
    let a = km.fit([1.2, 0.4, -1.5], 2500.0).unwrap();
    let b = metres.fit([1200.0, 400.0, -1500.0], 2500.0).unwrap();
    assert!((a.f - b.f).abs() < 1e-12 * a.f);
    assert!((1000.0 * a.delta_v_req - b.delta_v_req).abs() < 1e-10 * b.delta_v_req);
    // unit weights mix the units: the same geometry in metres weighs differently
    let km1 = FreeFlyingMc::new(m, s_km, 0.0, 2e-4, 5e-4, 10, RowWeights::UNIT).unwrap();
    let m1 = FreeFlyingMc::new(m, s_m, 0.0, 2e-4, 5e-4, 10, RowWeights::UNIT).unwrap();
    let (a1, b1) = (
        km1.fit([1.2, 0.4, -1.5], 2500.0).unwrap(),
        m1.fit([1200.0, 400.0, -1500.0], 2500.0).unwrap(),
    );
    assert!((a1.nu[3] - b1.nu[3]).abs() > 1e-6);
}

#[test]
fn bad_input_gets_named_errors() {
    let m = cw();
    let ex = Exact::new();
    let mc = ex.problem(10, RowWeights::UNIT);
    assert!(matches!(
        mc.fit(Exact::R_REF, 0.0),
        Err(LvlhError::NonPositiveDuration { t0, .. }) if t0 == 0.0
    ));
    assert!(matches!(
        mc.fit(Exact::R_REF, -5.0),
        Err(LvlhError::NonPositiveDuration { .. })
    ));
    assert!(matches!(
        mc.fit([0.0, 0.0, 1.0], 1000.0),
        Err(LvlhError::ReferenceOnShadowee { .. })
    ));
    let e = mc.fit([f64::NAN, 0.0, 1.0], 1000.0).unwrap_err();
    assert!(e.to_string().starts_with("r_ref[0]"), "{e}");
    // thrust rows weighted out leave two rate rows for nine unknowns
    let blind = FreeFlyingMc::new(
        m,
        Exact::SHADOWEE,
        0.0,
        2e-4,
        8e-4,
        10,
        RowWeights {
            acceleration: 0.0,
            rate: 1.0,
        },
    )
    .unwrap();
    assert!(matches!(
        blind.fit(Exact::R_REF, 1000.0),
        Err(LvlhError::SingularGeometry {
            rank: 2,
            unknowns: 9
        })
    ));
    for (r, field) in [
        (
            FreeFlyingMc::new(m, Exact::SHADOWEE, 0.0, 2e-4, 8e-4, 1, RowWeights::UNIT),
            "degree",
        ),
        (
            FreeFlyingMc::new(
                m,
                [0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0],
                0.0,
                2e-4,
                8e-4,
                8,
                RowWeights::UNIT,
            ),
            "shadowee0[2]",
        ),
        (
            FreeFlyingMc::new(
                m,
                Exact::SHADOWEE,
                0.0,
                2e-4,
                8e-4,
                8,
                RowWeights {
                    acceleration: -1.0,
                    rate: 1.0,
                },
            ),
            "weights.acceleration",
        ),
    ] {
        let e = r.unwrap_err();
        assert!(e.to_string().starts_with(field), "{e}");
    }
    // bounds: empty, t_f not after t0, a guess outside
    let s = SqpSettings::default();
    let good = box_around(Exact::R_REF, 1.0, (500.0, 2000.0));
    let mut empty = good;
    empty.r_ref[1] = Bound {
        lower: 1.0,
        upper: -1.0,
    };
    let mut early = good;
    early.t_f = Bound {
        lower: 0.0,
        upper: 2000.0,
    };
    for (b, r, tf, field) in [
        (empty, Exact::R_REF, 1000.0, "r_ref[1]"),
        (early, Exact::R_REF, 1000.0, "t_f"),
        (good, Exact::R_REF, 3000.0, "t_f"),
        (good, [0.0, 0.0, 5.0], 1000.0, "r_ref[2]"),
    ] {
        match mc.solve(r, tf, &b, &s) {
            Err(LvlhError::BadBound { field: f, .. }) => assert_eq!(f, field),
            other => panic!("expected a bad bound on {field}, got {other:?}"),
        }
    }
    let sol = mc.solve(Exact::R_REF, 1000.0, &good, &s).unwrap();
    assert_ne!(sol.sqp.status, Status::InvalidProblem);
}

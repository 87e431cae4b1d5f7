use std::f64::consts::{FRAC_PI_4, PI, TAU};

use approx::assert_abs_diff_eq;
use num_dual::{Dual, Dual64};

use super::*;

/// An analytic position path `r(t)`, generic so num-dual can differentiate it.
trait Path {
    fn r<T: Scalar>(&self, t: T) -> Vec<T>;
}

fn d1<P: Path, T: Scalar>(p: &P, t: T) -> Vec<T> {
    p.r(Dual::from_re(t).derivative())
        .iter()
        .map(|d| d.eps)
        .collect()
}

fn d2<P: Path, T: Scalar>(p: &P, t: T) -> Vec<T> {
    d1(p, Dual::from_re(t).derivative())
        .iter()
        .map(|d| d.eps)
        .collect()
}

/// `(x(t), u(t))` from the flat map along the path, and the flat equalities.
fn flat<M: Model, P: Path, T: Scalar>(m: &M, p: &P, t: T) -> (Vec<T>, Vec<T>, Vec<T>) {
    let d = m.dims();
    let (r, rd, rdd) = (p.r(t), d1(p, t), d2(p, t));
    let mut x = vec![T::from(0.0); d.n_x];
    let mut u = vec![T::from(0.0); d.n_u];
    let mut h = vec![T::from(0.0); d.n_flat_eq];
    m.flat_map(&r, &rd, &rdd, t, &mut x, &mut u);
    m.flat_equalities(&r, &rd, &rdd, t, &mut h);
    (x, u, h)
}

/// Asserts `f(x(t), u(t), t) = d/dt x(t)` (all states, by differentiating the flat
/// map along the path in time) and that the flat equalities vanish.
fn assert_flat_consistent<M: Model, P: Path>(m: &M, p: &P, times: impl Iterator<Item = f64>) {
    let d = m.dims();
    for t in times {
        let (x, u, h) = flat(m, p, t);
        let mut dx = vec![0.0; d.n_x];
        m.dynamics(&x, &u, t, &mut dx);
        let (xd, _, _) = flat(m, p, Dual64::from(t).derivative());
        for i in 0..d.n_x {
            assert_abs_diff_eq!(dx[i], xd[i].eps, epsilon = 1e-12 * (1.0 + dx[i].abs()));
        }
        assert_eq!(&x[..d.n_a], &p.r(t)[..], "x_a = r");
        for hi in h {
            assert_abs_diff_eq!(hi, 0.0, epsilon = 1e-12);
        }
    }
}

fn grid(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |k| a + (b - a) * k as f64 / (n - 1) as f64)
}

struct Di(usize);
impl Path for Di {
    fn r<T: Scalar>(&self, t: T) -> Vec<T> {
        let all = [
            (t * 2.0).sin() + t.powi(3) * 0.2,
            (t * 0.1).exp() * t.cos(),
            (t * t + 1.0).ln() - t,
        ];
        all[..self.0].to_vec()
    }
}

#[test]
fn double_integrator_flat_map_satisfies_dynamics() {
    for dim in 1..=3 {
        let m = DoubleIntegrator::new(dim).unwrap();
        assert_eq!(
            m.dims(),
            ModelDims {
                n_x: 2 * dim,
                n_u: dim,
                n_a: dim,
                n_flat_eq: 0
            }
        );
        assert_flat_consistent(&m, &Di(dim), grid(-1.0, 2.0, 31));
    }
    assert_eq!(
        DoubleIntegrator::new(2).unwrap().state_names(),
        ["x", "y", "vx", "vy"]
    );
    assert_eq!(
        DoubleIntegrator::new(3).unwrap().control_names(),
        ["ax", "ay", "az"]
    );
}

/// A wobbly loop: speed between 0.7 and 3.3, heading sweeping through ±π twice.
struct Loop;
impl Path for Loop {
    fn r<T: Scalar>(&self, t: T) -> Vec<T> {
        vec![
            t.cos() * 2.0 + (t * 2.0).cos() * 0.3 + t * 0.1,
            t.sin() * 2.0 + (t * 3.0).sin() * 0.2,
        ]
    }
}

#[test]
fn unicycle_flat_map_satisfies_dynamics_through_the_branch_cut() {
    for gear in [Gear::Forward, Gear::Reverse] {
        let m = Unicycle { gear };
        assert_flat_consistent(&m, &Loop, grid(0.0, 2.0 * TAU, 401));
        // v has the gear's sign, and equals ±‖ṙ‖.
        let (_, u, _) = flat(&m, &Loop, 1.0);
        let speed = Unicycle::speed_squared(&d1(&Loop, 1.0)).sqrt();
        assert_abs_diff_eq!(
            u[0],
            if gear == Gear::Forward { speed } else { -speed },
            epsilon = 1e-15
        );
    }
    // The heading crosses ±π: sampled finely, it jumps by exactly 2π while θ̇ = ω
    // stays continuous, and unwrapping removes the jumps.
    let m = Unicycle::default();
    let times: Vec<f64> = grid(0.0, TAU, 20_001).collect();
    let mut theta: Vec<f64> = times.iter().map(|&t| flat(&m, &Loop, t).0[2]).collect();
    let jumps = theta
        .windows(2)
        .filter(|w| (w[1] - w[0]).abs() > PI)
        .count();
    assert!(jumps >= 1);
    for w in theta.windows(2) {
        let d = w[1] - w[0];
        assert!(d.abs() < 1e-2 || (d.abs() - TAU).abs() < 1e-2);
    }
    unwrap_angles(&mut theta);
    let h = times[1] - times[0];
    for k in 1..times.len() - 1 {
        let omega = flat(&m, &Loop, times[k]).1[1];
        let fd = (theta[k + 1] - theta[k - 1]) / (2.0 * h);
        assert_abs_diff_eq!(fd, omega, epsilon = 1e-5);
    }
}

#[test]
fn atan2_matches_std_and_has_finite_derivatives_everywhere() {
    for k in 0..720 {
        let a = -PI + TAU * k as f64 / 720.0;
        for rho in [1e-3, 1.0, 7.0] {
            let (y, x) = (rho * a.sin(), rho * a.cos());
            for (y, x) in [(y, x), (0.0, x), (y, 0.0)] {
                if x == 0.0 && y == 0.0 {
                    continue;
                }
                let v = atan2(Dual64::from(y).derivative(), Dual64::from(x));
                let w = atan2(Dual64::from(y), Dual64::from(x).derivative());
                assert_abs_diff_eq!(v.re, y.atan2(x), epsilon = 1e-15);
                let r2 = x * x + y * y;
                assert_abs_diff_eq!(v.eps, x / r2, epsilon = 1e-12 / r2);
                assert_abs_diff_eq!(w.eps, -y / r2, epsilon = 1e-12 / r2);
            }
        }
    }
    // Straight north: num-dual's atan(y/x) form divides by zero here.
    let v = atan2(Dual64::from(1.0), Dual64::from(0.0).derivative());
    assert_eq!((v.re, v.eps), (PI / 2.0, -1.0));
    // Either side of the cut at ±π.
    let above = atan2(Dual64::from(1e-12).derivative(), Dual64::from(-1.0));
    let below = atan2(Dual64::from(-1e-12).derivative(), Dual64::from(-1.0));
    assert_abs_diff_eq!(above.re, PI, epsilon = 1e-11);
    assert_abs_diff_eq!(below.re, -PI, epsilon = 1e-11);
    assert_abs_diff_eq!(above.eps, below.eps, epsilon = 1e-15);
    assert_eq!(
        atan2(Dual64::from(0.0), Dual64::from(0.0).derivative()).eps,
        0.0
    );
}

#[test]
fn unicycle_at_rest_returns_zeros_not_nan() {
    let m = Unicycle::default();
    let (mut x, mut u) = ([Dual64::from(9.0); 3], [Dual64::from(9.0); 2]);
    let z = Dual64::from(0.0).derivative();
    m.flat_map(&[z, z], &[z, z], &[z, z], z, &mut x, &mut u);
    assert!(
        x.iter()
            .chain(&u)
            .all(|v| v.re.is_finite() && v.eps.is_finite())
    );
    assert_eq!((x[2].re, u[0].re, u[1].re), (0.0, 0.0, 0.0));
}

#[test]
fn unicycle_constraint_forms_agree_with_the_flat_map() {
    let m = Unicycle::default();
    let (r, rd, rdd) = ([1.0, 1.0], [0.06, 0.07], [0.01, -0.02]);
    let (mut x, mut u) = ([0.0f64; 3], [0.0f64; 2]);
    m.flat_map(&r, &rd, &rdd, 0.0, &mut x, &mut u);
    let v2 = Unicycle::speed_squared(&rd);
    assert_abs_diff_eq!(v2, u[0] * u[0], epsilon = 1e-16);
    assert_abs_diff_eq!(
        Unicycle::speed_constraint(&rd, 0.1),
        v2 - 0.01,
        epsilon = 1e-16
    );
    let om = u[1].abs();
    for (omega_max, active) in [(om * 1.01, false), (om * 0.99, true)] {
        let g = Unicycle::turn_rate_constraints(&rd, &rdd, omega_max);
        assert_eq!(g.iter().any(|g| *g > 0.0), active);
    }
    // θ₀ = 45° (Sec. 8.2): forward along the diagonal satisfies both parts.
    let (h, g) = m.heading_constraints(&[0.1, 0.1], FRAC_PI_4);
    assert_abs_diff_eq!(h, 0.0, epsilon = 1e-16);
    assert!(g < 0.0);
    let (h, g) = m.heading_constraints(&[-0.1, -0.1], FRAC_PI_4);
    assert_abs_diff_eq!(h, 0.0, epsilon = 1e-16);
    assert!(g > 0.0);
    let (_, g) = Unicycle {
        gear: Gear::Reverse,
    }
    .heading_constraints(&[-0.1, -0.1], FRAC_PI_4);
    assert!(g < 0.0);
    assert!(m.heading_constraints(&[0.1f64, 0.0], FRAC_PI_4).0.abs() > 0.05);
    let b = Unicycle::control_bounds(0.1, 135f64.to_radians()).unwrap();
    assert_eq!(
        b[0],
        Bound {
            lower: -0.1,
            upper: 0.1
        }
    );
}

/// The boat steering with θ(t) = t in Sec. 8.1's shear current, integrated by
/// hand: ẏ = sin t, ẋ = cos t − y.
struct BoatPath;
impl Path for BoatPath {
    fn r<T: Scalar>(&self, t: T) -> Vec<T> {
        let (x0, y0) = (-3.86, 1.86);
        vec![t.sin() * 2.0 - t * (1.0 + y0) + x0, -t.cos() + (1.0 + y0)]
    }
}

#[test]
fn boat_flat_map_and_equality_on_an_exact_trajectory() {
    let m = Boat::snell_river();
    m.validate().unwrap();
    assert_flat_consistent(&m, &BoatPath, grid(0.0, 6.0, 61));
    for t in grid(0.0, 6.0, 13) {
        let theta = flat(&m, &BoatPath, t).1[0];
        let wrapped = (t + PI).rem_euclid(TAU) - PI;
        assert_abs_diff_eq!(theta, wrapped, epsilon = 1e-12);
    }
    // Off the reachable circle the equality is what Eq. 7.34 says: (ẋ + Vy)² + ẏ² − V².
    let (r, rd) = ([0.3, 0.5], [0.2, -0.4]);
    let mut h = [0.0];
    m.flat_equalities(&r, &rd, &[0.0, 0.0], 0.0, &mut h);
    assert_abs_diff_eq!(h[0], (0.2 + 0.5f64).powi(2) + 0.16 - 1.0, epsilon = 1e-15);
}

#[test]
fn boat_flat_map_recovers_the_heading_of_an_integrated_trajectory() {
    let m = Boat {
        speed: 1.3,
        current: CurrentField::Linear {
            a: [[0.1, -0.5], [0.2, 0.0]],
            b: [0.1, -0.2],
        },
    };
    let heading = |t: f64| 0.3 + 0.8 * (1.3 * t).sin();
    let f = |t: f64, x: [f64; 2]| {
        let mut dx = [0.0; 2];
        m.dynamics(&x, &[heading(t)], t, &mut dx);
        dx
    };
    let h = 1e-3;
    let mut xs = vec![[-3.86, 1.86]];
    for k in 0..3000 {
        let (t, x) = (k as f64 * h, xs[k]);
        let k1 = f(t, x);
        let k2 = f(
            t + h / 2.0,
            [x[0] + h / 2.0 * k1[0], x[1] + h / 2.0 * k1[1]],
        );
        let k3 = f(
            t + h / 2.0,
            [x[0] + h / 2.0 * k2[0], x[1] + h / 2.0 * k2[1]],
        );
        let k4 = f(t + h, [x[0] + h * k3[0], x[1] + h * k3[1]]);
        xs.push([
            x[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            x[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        ]);
    }
    for k in (1..3000).step_by(97) {
        let t = k as f64 * h;
        let rd = [
            (xs[k + 1][0] - xs[k - 1][0]) / (2.0 * h),
            (xs[k + 1][1] - xs[k - 1][1]) / (2.0 * h),
        ];
        let (mut x, mut u, mut eq) = ([0.0; 2], [0.0], [0.0]);
        m.flat_map(&xs[k], &rd, &[0.0; 2], t, &mut x, &mut u);
        m.flat_equalities(&xs[k], &rd, &[0.0; 2], t, &mut eq);
        assert_abs_diff_eq!(eq[0], 0.0, epsilon = 1e-6);
        assert_abs_diff_eq!(u[0], heading(t), epsilon = 1e-6);
    }
}

/// Directional derivatives by num-dual vs central finite differences of the
/// dynamics (w.r.t. x, u, t) and of the flat map and equalities (w.r.t. r, ṙ, r̈, t).
fn assert_derivatives_match_fd(m: &AnyModel, x: &[f64], u: &[f64], z: &[f64]) {
    let d = m.dims();
    let (nx, nu, na) = (d.n_x, d.n_u, d.n_a);
    let t = 0.7;
    let eval_dyn = |x: &[Dual64], u: &[Dual64], t: Dual64| {
        let mut dx = vec![Dual64::from(0.0); nx];
        m.dynamics(x, u, t, &mut dx);
        dx
    };
    let eval_flat = |z: &[Dual64], t: Dual64| {
        let (mut x, mut u, mut h) = (
            vec![Dual64::from(0.0); nx],
            vec![Dual64::from(0.0); nu],
            vec![Dual64::from(0.0); d.n_flat_eq],
        );
        m.flat_map(&z[..na], &z[na..2 * na], &z[2 * na..], t, &mut x, &mut u);
        m.flat_equalities(&z[..na], &z[na..2 * na], &z[2 * na..], t, &mut h);
        x.into_iter().chain(u).chain(h).collect::<Vec<_>>()
    };
    let lift = |v: &[f64], seed: Option<usize>, step: f64| -> Vec<Dual64> {
        v.iter()
            .enumerate()
            .map(|(i, &a)| match seed {
                Some(j) if j == i => Dual64::new(a + step, 1.0),
                _ => Dual64::from(a),
            })
            .collect()
    };
    let eps = 1e-6;
    let check = |ad: Vec<Dual64>, plus: Vec<Dual64>, minus: Vec<Dual64>| {
        for ((a, p), q) in ad.iter().zip(&plus).zip(&minus) {
            let fd = (p.re - q.re) / (2.0 * eps);
            assert_abs_diff_eq!(a.eps, fd, epsilon = 1e-6 * (1.0 + fd.abs()));
        }
    };
    let xu: Vec<f64> = x.iter().chain(u).copied().collect();
    for j in 0..=xu.len() {
        let (seed, ts) = if j < xu.len() {
            (Some(j), None)
        } else {
            (None, Some(()))
        };
        let at = |s: f64| {
            let v = lift(&xu, seed, if seed.is_some() { s } else { 0.0 });
            let tt = if ts.is_some() {
                Dual64::new(t + s, 1.0)
            } else {
                Dual64::from(t)
            };
            eval_dyn(&v[..nx], &v[nx..], tt)
        };
        check(at(0.0), at(eps), at(-eps));
    }
    for j in 0..=z.len() {
        let at = |s: f64| {
            if j < z.len() {
                eval_flat(&lift(z, Some(j), s), Dual64::from(t))
            } else {
                eval_flat(&lift(z, None, 0.0), Dual64::new(t + s, 1.0))
            }
        };
        check(at(0.0), at(eps), at(-eps));
    }
}

#[test]
fn derivatives_match_finite_differences() {
    // (model, x, u, z = [r, ṙ, r̈])
    type Case = (AnyModel, Vec<f64>, Vec<f64>, Vec<f64>);
    let models: [Case; 4] = [
        (
            DoubleIntegrator::new(2).unwrap().into(),
            vec![1.0, 2.0, 0.3, -0.4],
            vec![0.5, 0.1],
            vec![1.0, 2.0, 0.3, -0.4, 0.5, 0.1],
        ),
        (
            Unicycle::default().into(),
            vec![1.0, 2.0, 2.9],
            vec![0.1, 0.3],
            vec![1.0, 2.0, -0.07, 0.02, 0.01, -0.03],
        ),
        (
            Boat::snell_river().into(),
            vec![-3.0, 1.5],
            vec![0.4],
            vec![-3.0, 1.5, -0.6, 0.8, 0.0, 0.0],
        ),
        (
            Boat {
                speed: 2.0,
                current: CurrentField::Uniform {
                    velocity: [0.3, -0.2],
                },
            }
            .into(),
            vec![0.5, 0.5],
            vec![-2.0],
            vec![0.5, 0.5, 0.0, 1.9, 0.0, 0.0],
        ),
    ];
    for (m, x, u, z) in &models {
        m.validate().unwrap();
        assert_derivatives_match_fd(m, x, u, z);
    }
}

#[test]
fn validation_names_the_field() {
    let field = |e: ModelError| match e {
        ModelError::NonFinite { field, .. }
        | ModelError::OutOfRange { field, .. }
        | ModelError::EmptyBound { field, .. } => field,
    };
    assert_eq!(field(DoubleIntegrator::new(0).unwrap_err()), "dim");
    assert_eq!(field(DoubleIntegrator::new(4).unwrap_err()), "dim");
    let mut boat = Boat::snell_river();
    boat.speed = 0.0;
    assert!(
        matches!(boat.validate(), Err(ModelError::OutOfRange { ref field, .. }) if field == "speed")
    );
    boat.speed = f64::NAN;
    assert!(
        matches!(boat.validate(), Err(ModelError::NonFinite { ref field, .. }) if field == "speed")
    );
    boat.speed = 1.0;
    boat.current = CurrentField::Shear {
        speed: 1.0,
        depth: 0.0,
    };
    assert_eq!(field(boat.validate().unwrap_err()), "current.depth");
    boat.current = CurrentField::Linear {
        a: [[0.0, f64::INFINITY], [0.0, 0.0]],
        b: [0.0; 2],
    };
    assert_eq!(field(boat.validate().unwrap_err()), "current.a[0][1]");
    assert_eq!(
        field(AnyModel::from(boat).validate().unwrap_err()),
        "current.a[0][1]"
    );
    assert_eq!(
        field(Unicycle::control_bounds(-0.1, 1.0).unwrap_err()),
        "v_max"
    );
    assert_eq!(
        field(Unicycle::control_bounds(0.1, f64::NAN).unwrap_err()),
        "omega_max"
    );
    assert_eq!(field(Bound::new("x", 1.0, 0.0).unwrap_err()), "x");
    assert!(
        Bound::new("x", f64::NEG_INFINITY, 0.0)
            .unwrap()
            .contains(-1e300)
    );
    assert!(Bound::symmetric("a_max", f64::INFINITY).is_ok());
}

#[test]
fn any_model_serializes_with_tags_and_delegates() {
    let models: Vec<AnyModel> = vec![
        DoubleIntegrator::new(1).unwrap().into(),
        Unicycle::default().into(),
        Boat::snell_river().into(),
    ];
    let json = serde_json::to_string(&models).unwrap();
    assert_eq!(
        json,
        r#"[{"model":"double_integrator","dim":1},{"model":"unicycle","gear":"forward"},{"model":"boat","speed":1.0,"current":{"kind":"shear","speed":1.0,"depth":1.0}}]"#
    );
    let back: Vec<AnyModel> = serde_json::from_str(&json).unwrap();
    assert_eq!(back, models);
    let u: AnyModel = serde_json::from_str(r#"{"model":"unicycle"}"#).unwrap();
    assert_eq!(u.dims(), Unicycle::default().dims());
    assert_eq!(back[2].dims().n_flat_eq, 1);
    assert_eq!(back[1].state_names(), ["x", "y", "theta"]);
    assert_eq!(back[2].control_names(), ["theta"]);
}

#[test]
fn unwrap_angles_removes_jumps() {
    let mut a: Vec<f64> = (0..50)
        .map(|k| (0.3 * k as f64 + PI).rem_euclid(TAU) - PI)
        .collect();
    unwrap_angles(&mut a);
    for (k, v) in a.iter().enumerate() {
        assert_abs_diff_eq!(*v, 0.3 * k as f64, epsilon = 1e-12);
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 200,
        rng_seed: proptest::test_runner::RngSeed::Fixed(11),
        ..Default::default()
    })]

    #[test]
    fn derivatives_match_finite_differences_at_random_points(
        v in proptest::collection::vec(-2.0..2.0f64, 6),
        theta in -3.2..3.2f64,
        w in -1.0..1.0f64,
    ) {
        proptest::prop_assume!(v[2] * v[2] + v[3] * v[3] > 1e-2);
        let boat = Boat { speed: 1.5, current: CurrentField::Linear { a: [[0.1, -0.5], [0.2, 0.3]], b: [0.1, -0.2] } };
        let cases: [(AnyModel, Vec<f64>, Vec<f64>); 3] = [
            (DoubleIntegrator::new(3).unwrap().into(), v.clone(), v[..3].to_vec()),
            (Unicycle { gear: Gear::Reverse }.into(), vec![v[0], v[1], theta], vec![v[4], w]),
            (boat.into(), vec![v[0], v[1]], vec![theta]),
        ];
        for (m, x, u) in &cases {
            let na = m.dims().n_a;
            let z: Vec<f64> = v[..na].iter().chain(&v[2..2 + na]).chain(&v[4..4 + na.min(2)]).chain(&v[..na.saturating_sub(2)]).copied().collect();
            assert_derivatives_match_fd(m, x, u, &z);
        }
    }
}

//! Time-varying obstacles: a disc whose center moves along a sampled trajectory.
//!
//! The lower-priority robot of the testbed (Sec. 8.4) must keep
//! `‖r₂(t) − r₁(t)‖ ≥ d_r` against the higher-priority robot's planned
//! trajectory `r₁(t)`. At node `k` of a transcription the constraint is
//!
//! ```text
//! g_k = (R + rho)² − ‖r_k − c(t_k)‖² ≤ 0            (squared form)
//! g_k = R + rho − ‖r_k − c(t_k)‖ ≤ 0                (signed-distance form)
//! ```
//!
//! with `t_k = t_0 + (t_f − t_0) τ_k`: for a free final time the node times move
//! with `t_f`, so `g_k` depends on `t_f` through `c(t_k)`. The center `c(t)` is
//! the piecewise-cubic Hermite interpolant of the samples `(t_i, c_i, ċ_i)`,
//! evaluated in generic scalars so that automatic differentiation gives
//! `∂g/∂t_f` exactly. It is C¹ on `[t_first, t_last]`; before the first sample
//! it stays at the first point and after the last sample it holds the last point
//! (a robot that has arrived waits at its goal). Where the last velocity is not
//! zero the hold is a kink in `t` (C⁰ only); an SQP step across it sees the
//! derivative of the piece it lands on.

use num_dual::DualNum;
use serde::{Deserialize, Serialize};

use super::shape::ConstraintForm;
use super::{GeometryError, check_non_negative, check_point};

/// A disc of radius `radius` whose center follows a sampled trajectory.
///
/// Serializes as its samples; deserialization validates (see [`MovingDisc::new`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MovingDiscSpec", into = "MovingDiscSpec")]
pub struct MovingDisc {
    times: Vec<f64>,
    points: Vec<[f64; 2]>,
    velocities: Vec<[f64; 2]>,
    radius: f64,
}

/// Serializable description of a [`MovingDisc`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MovingDiscSpec {
    /// Strictly increasing sample times.
    pub times: Vec<f64>,
    /// Center at each time.
    pub points: Vec<[f64; 2]>,
    /// Center velocity at each time (estimated from the points when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocities: Option<Vec<[f64; 2]>>,
    /// Keep-out radius around the center (the vehicle radius is added).
    pub radius: f64,
}

impl TryFrom<MovingDiscSpec> for MovingDisc {
    type Error = GeometryError;
    fn try_from(s: MovingDiscSpec) -> Result<Self, GeometryError> {
        match s.velocities {
            Some(v) => Self::with_velocities(s.times, s.points, v, s.radius),
            None => Self::new(s.times, s.points, s.radius),
        }
    }
}

impl From<MovingDisc> for MovingDiscSpec {
    fn from(d: MovingDisc) -> Self {
        MovingDiscSpec {
            times: d.times,
            points: d.points,
            velocities: Some(d.velocities),
            radius: d.radius,
        }
    }
}

/// Closest approach of a path to one moving disc.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MovingClearance {
    /// Index of the moving disc.
    pub obstacle: usize,
    /// Minimum of `‖r(t) − c(t)‖ − radius − vehicle_radius` (negative: penetration).
    pub clearance: f64,
    /// Time of the closest approach.
    pub time: f64,
    /// The path's position then.
    pub point: [f64; 2],
    /// The disc's center then.
    pub center: [f64; 2],
}

impl MovingDisc {
    /// A disc through the samples `(times[i], points[i])`, with the velocities
    /// estimated by the three-point (parabola) derivative on the non-uniform
    /// grid, one-sided at the ends. One sample is a disc that sits still.
    ///
    /// # Errors
    ///
    /// As [`MovingDisc::with_velocities`].
    pub fn new(times: Vec<f64>, points: Vec<[f64; 2]>, radius: f64) -> Result<Self, GeometryError> {
        validate_samples(&times, &points)?;
        let velocities = estimate_velocities(&times, &points);
        Self::with_velocities(times, points, velocities, radius)
    }

    /// A disc through the samples `(times[i], points[i])` with the given center
    /// velocities (e.g. the planned trajectory's own `ṙ` at its nodes).
    ///
    /// # Errors
    ///
    /// [`GeometryError::TooFewSamples`] (field `times`) without samples,
    /// [`GeometryError::LengthMismatch`] (`points`, `velocities`),
    /// [`GeometryError::NonFinite`] naming `times[i]`, `points[i][c]` or
    /// `velocities[i][c]`, [`GeometryError::OutOfRange`] for a time not after the
    /// previous one (`times[i]`) or a negative `radius`.
    pub fn with_velocities(
        times: Vec<f64>,
        points: Vec<[f64; 2]>,
        velocities: Vec<[f64; 2]>,
        radius: f64,
    ) -> Result<Self, GeometryError> {
        validate_samples(&times, &points)?;
        if velocities.len() != times.len() {
            return Err(GeometryError::LengthMismatch {
                field: "velocities",
                expected: times.len(),
                got: velocities.len(),
            });
        }
        for (i, v) in velocities.iter().enumerate() {
            check_point(&format!("velocities[{i}]"), *v)?;
        }
        check_non_negative("radius", radius)?;
        Ok(Self {
            times,
            points,
            velocities,
            radius,
        })
    }

    /// A disc that sits at `center` for all time.
    ///
    /// # Errors
    ///
    /// [`GeometryError::NonFinite`] / [`GeometryError::OutOfRange`] for a
    /// non-finite center or a negative radius.
    pub fn stationary(center: [f64; 2], radius: f64) -> Result<Self, GeometryError> {
        Self::with_velocities(vec![0.0], vec![center], vec![[0.0; 2]], radius)
    }

    /// The sample times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The sampled centers.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// The center velocities at the samples.
    pub fn velocities(&self) -> &[[f64; 2]] {
        &self.velocities
    }

    /// The keep-out radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The center at time `t` (any scalar type, so its derivative in `t` comes
    /// from automatic differentiation): the cubic Hermite piece of the interval
    /// holding `t` (the samples' closed span), the first point before the first
    /// sample, the last point after the last.
    pub fn center<T: DualNum<Primitive = f64> + Copy>(&self, t: T) -> [T; 2] {
        let n = self.times.len();
        let tr = t.re();
        if n == 1 || tr < self.times[0] || tr.is_nan() {
            let p = self.points[0];
            return [T::from(p[0]), T::from(p[1])];
        }
        if tr > self.times[n - 1] {
            let p = self.points[n - 1];
            return [T::from(p[0]), T::from(p[1])];
        }
        let i = self.times.partition_point(|&ti| ti <= tr).clamp(1, n - 1) - 1;
        let h = self.times[i + 1] - self.times[i];
        let s = (t - self.times[i]) * (1.0 / h);
        let s2 = s * s;
        let s3 = s2 * s;
        let h00 = s3 * 2.0 - s2 * 3.0 + 1.0;
        let h10 = s3 - s2 * 2.0 + s;
        let h01 = -(s3 * 2.0) + s2 * 3.0;
        let h11 = s3 - s2;
        let (p0, p1) = (self.points[i], self.points[i + 1]);
        let (m0, m1) = (self.velocities[i], self.velocities[i + 1]);
        let c = |a: usize| h00 * p0[a] + h10 * (h * m0[a]) + h01 * p1[a] + h11 * (h * m1[a]);
        [c(0), c(1)]
    }

    /// The constraint `g(r, t) ≤ 0` of a vehicle of radius `vehicle_radius` at
    /// `r` and time `t`, in the given form (see the module docs).
    pub fn constraint<T: DualNum<Primitive = f64> + Copy>(
        &self,
        r: [T; 2],
        t: T,
        vehicle_radius: f64,
        form: ConstraintForm,
    ) -> T {
        let c = self.center(t);
        let d = [r[0] - c[0], r[1] - c[1]];
        let d2 = d[0] * d[0] + d[1] * d[1];
        let m = self.radius + vehicle_radius;
        match form {
            ConstraintForm::Squared => -d2 + m * m,
            ConstraintForm::SignedDistance => -d2.sqrt() + m,
        }
    }

    /// Clearance `‖p − c(t)‖ − radius − vehicle_radius` (negative: penetration).
    pub fn clearance(&self, p: [f64; 2], t: f64, vehicle_radius: f64) -> f64 {
        let c = self.center(t);
        (p[0] - c[0]).hypot(p[1] - c[1]) - self.radius - vehicle_radius
    }
}

/// The constraints of one point `r` at time `t` against every moving disc,
/// written into `out[j]`: the one evaluation every transcription uses.
///
/// # Panics
///
/// If `out.len() != discs.len()`.
#[track_caller]
pub fn moving_disc_constraints<T: DualNum<Primitive = f64> + Copy>(
    discs: &[MovingDisc],
    r: [T; 2],
    t: T,
    vehicle_radius: f64,
    form: ConstraintForm,
    out: &mut [T],
) {
    assert_eq!(out.len(), discs.len(), "out must have one entry per disc");
    for (d, g) in discs.iter().zip(out) {
        *g = d.constraint(r, t, vehicle_radius, form);
    }
}

/// Closest approach of the sampled path (`times[k]`, `points[k]`) to each disc,
/// e.g. at the collocation nodes (any number of points ≥ 1).
///
/// # Errors
///
/// [`GeometryError::TooFewSamples`] without points,
/// [`GeometryError::LengthMismatch`] if the slices differ in length,
/// [`GeometryError::NonFinite`] for non-finite values.
pub fn check_moving_nodes(
    discs: &[MovingDisc],
    vehicle_radius: f64,
    times: &[f64],
    points: &[[f64; 2]],
) -> Result<Vec<MovingClearance>, GeometryError> {
    if points.is_empty() {
        return Err(GeometryError::TooFewSamples {
            field: "points",
            min: 1,
            got: 0,
        });
    }
    if times.len() != points.len() {
        return Err(GeometryError::LengthMismatch {
            field: "times",
            expected: points.len(),
            got: times.len(),
        });
    }
    for (k, (t, p)) in times.iter().zip(points).enumerate() {
        super::check_finite(|| format!("times[{k}]"), *t)?;
        if !(p[0].is_finite() && p[1].is_finite()) {
            check_point(&format!("path[{k}]"), *p)?;
        }
    }
    Ok(discs
        .iter()
        .enumerate()
        .map(|(j, d)| {
            let (k, clearance) = points
                .iter()
                .zip(times)
                .map(|(p, &t)| d.clearance(*p, t, vehicle_radius))
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::INFINITY));
            MovingClearance {
                obstacle: j,
                clearance,
                time: times[k],
                point: points[k],
                center: d.center(times[k]),
            }
        })
        .collect())
}

/// Densely checks the path `t ↦ path(t)` on `[t0, tf]` against each disc at
/// `samples` uniform times, refining each closest approach by golden-section
/// search between the neighbouring samples (as [`super::Obstacles::check_path`]).
///
/// # Errors
///
/// [`GeometryError::TooFewSamples`] below [`super::MIN_DENSE_SAMPLES`],
/// [`GeometryError::NonFinite`] / [`GeometryError::OutOfRange`] for bad times,
/// [`GeometryError::NonFinite`] for a non-finite path point.
pub fn check_moving_path<F: FnMut(f64) -> [f64; 2]>(
    discs: &[MovingDisc],
    vehicle_radius: f64,
    t0: f64,
    tf: f64,
    samples: usize,
    mut path: F,
) -> Result<Vec<MovingClearance>, GeometryError> {
    if samples < super::MIN_DENSE_SAMPLES {
        return Err(GeometryError::TooFewSamples {
            field: "samples",
            min: super::MIN_DENSE_SAMPLES,
            got: samples,
        });
    }
    super::check_finite(|| "t0".into(), t0)?;
    super::check_finite(|| "tf".into(), tf)?;
    if tf <= t0 {
        return Err(GeometryError::OutOfRange {
            field: "tf".into(),
            requirement: "greater than t0",
            value: tf,
        });
    }
    let h = (tf - t0) / (samples - 1) as f64;
    let times: Vec<f64> = (0..samples)
        .map(|k| {
            if k + 1 == samples {
                tf
            } else {
                t0 + k as f64 * h
            }
        })
        .collect();
    let points: Vec<[f64; 2]> = times.iter().map(|&t| path(t)).collect();
    let mut out = check_moving_nodes(discs, vehicle_radius, &times, &points)?;
    for (mc, d) in out.iter_mut().zip(discs) {
        let (a, b) = ((mc.time - h).max(t0), (mc.time + h).min(tf));
        let (t, _) =
            super::check::golden_section(a, b, |t| d.clearance(path(t), t, vehicle_radius));
        let p = path(t);
        let c = d.clearance(p, t, vehicle_radius);
        if c.is_finite() && c < mc.clearance {
            mc.clearance = c;
            mc.time = t;
            mc.point = p;
            mc.center = d.center(t);
        }
    }
    Ok(out)
}

fn validate_samples(times: &[f64], points: &[[f64; 2]]) -> Result<(), GeometryError> {
    if times.is_empty() {
        return Err(GeometryError::TooFewSamples {
            field: "times",
            min: 1,
            got: 0,
        });
    }
    if points.len() != times.len() {
        return Err(GeometryError::LengthMismatch {
            field: "points",
            expected: times.len(),
            got: points.len(),
        });
    }
    for (i, (&t, p)) in times.iter().zip(points).enumerate() {
        super::check_finite(|| format!("times[{i}]"), t)?;
        check_point(&format!("points[{i}]"), *p)?;
        if i > 0 && t <= times[i - 1] {
            return Err(GeometryError::OutOfRange {
                field: format!("times[{i}]"),
                requirement: "greater than the previous time",
                value: t,
            });
        }
    }
    Ok(())
}

/// Derivative at each sample of the parabola through it and its neighbours
/// (exact for quadratics on any grid); linear for two samples, zero for one.
fn estimate_velocities(times: &[f64], points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = times.len();
    if n == 1 {
        return vec![[0.0; 2]];
    }
    if n == 2 {
        let h = times[1] - times[0];
        let v = [
            (points[1][0] - points[0][0]) / h,
            (points[1][1] - points[0][1]) / h,
        ];
        return vec![v; 2];
    }
    (0..n)
        .map(|i| {
            // Three consecutive samples around i (shifted inward at the ends).
            let j = i.clamp(1, n - 2);
            let (ta, tb, tc) = (times[j - 1], times[j], times[j + 1]);
            let t = times[i];
            // Derivatives of the Lagrange basis of (ta, tb, tc) at t.
            let la = ((t - tb) + (t - tc)) / ((ta - tb) * (ta - tc));
            let lb = ((t - ta) + (t - tc)) / ((tb - ta) * (tb - tc));
            let lc = ((t - ta) + (t - tb)) / ((tc - ta) * (tc - tb));
            let (pa, pb, pc) = (points[j - 1], points[j], points[j + 1]);
            [
                la * pa[0] + lb * pb[0] + lc * pc[0],
                la * pa[1] + lb * pb[1] + lc * pc[1],
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use num_dual::Dual64;

    use super::*;

    /// A cubic trajectory and its derivative.
    fn cubic(t: f64) -> ([f64; 2], [f64; 2]) {
        (
            [
                1.0 + 2.0 * t - 0.3 * t * t + 0.05 * t * t * t,
                -2.0 + 0.5 * t * t - 0.02 * t * t * t,
            ],
            [2.0 - 0.6 * t + 0.15 * t * t, t - 0.06 * t * t],
        )
    }

    fn sampled(times: &[f64]) -> MovingDisc {
        let (p, v): (Vec<_>, Vec<_>) = times.iter().map(|&t| cubic(t)).unzip();
        MovingDisc::with_velocities(times.to_vec(), p, v, 0.5).unwrap()
    }

    #[test]
    fn hermite_reproduces_a_cubic_and_its_time_derivative() {
        let d = sampled(&[0.0, 0.7, 2.0, 2.3, 4.0]);
        for k in 0..=80 {
            let t = 4.0 * k as f64 / 80.0;
            let (p, v) = cubic(t);
            let c = d.center(Dual64::new(t, 1.0));
            for a in 0..2 {
                assert!(
                    (c[a].re - p[a]).abs() < 1e-12,
                    "t {t}: {} vs {}",
                    c[a].re,
                    p[a]
                );
                assert!(
                    (c[a].eps - v[a]).abs() < 1e-11,
                    "t {t}: {} vs {}",
                    c[a].eps,
                    v[a]
                );
            }
        }
    }

    #[test]
    fn holds_its_end_points_outside_the_samples() {
        let d = sampled(&[1.0, 2.0, 3.0]);
        for (t, want) in [
            (-5.0, cubic(1.0).0),
            (0.99, cubic(1.0).0),
            (3.01, cubic(3.0).0),
            (1e9, cubic(3.0).0),
        ] {
            let c = d.center(Dual64::new(t, 1.0));
            assert_eq!([c[0].re, c[1].re], want, "t {t}");
            assert_eq!([c[0].eps, c[1].eps], [0.0, 0.0], "t {t}");
        }
        let s = MovingDisc::stationary([3.0, 4.0], 1.0).unwrap();
        assert_eq!(s.center(-7.0), [3.0, 4.0]);
        assert_eq!(s.center(7.0), [3.0, 4.0]);
    }

    #[test]
    fn estimated_velocities_are_exact_for_quadratics() {
        let times = vec![0.0, 0.3, 1.1, 1.5, 3.0];
        let q = |t: f64| [2.0 - t + 0.4 * t * t, 0.5 * t * t];
        let dq = |t: f64| [-1.0 + 0.8 * t, t];
        let d = MovingDisc::new(times.clone(), times.iter().map(|&t| q(t)).collect(), 1.0).unwrap();
        for (v, &t) in d.velocities().iter().zip(&times) {
            assert!((v[0] - dq(t)[0]).abs() < 1e-12 && (v[1] - dq(t)[1]).abs() < 1e-12);
        }
        // two samples: the chord's slope
        let d = MovingDisc::new(vec![0.0, 2.0], vec![[0.0, 0.0], [4.0, 2.0]], 1.0).unwrap();
        assert_eq!(d.velocities(), &[[2.0, 1.0], [2.0, 1.0]]);
        assert_eq!(d.center(1.0), [2.0, 1.0]);
    }

    #[test]
    fn constraint_derivatives_match_central_differences() {
        let d = sampled(&[0.0, 1.0, 2.5, 4.0]);
        let r = [1.5, -0.5];
        for form in [ConstraintForm::Squared, ConstraintForm::SignedDistance] {
            for t in [0.4, 1.7, 3.1] {
                let g = |r: [f64; 2], t: f64| d.constraint(r, t, 0.2, form);
                let h = 1e-6;
                let fd_t = (g(r, t + h) - g(r, t - h)) / (2.0 * h);
                let fd_x = (g([r[0] + h, r[1]], t) - g([r[0] - h, r[1]], t)) / (2.0 * h);
                let gt = d.constraint(
                    [Dual64::from(r[0]), Dual64::from(r[1])],
                    Dual64::new(t, 1.0),
                    0.2,
                    form,
                );
                let gx = d.constraint(
                    [Dual64::new(r[0], 1.0), Dual64::from(r[1])],
                    Dual64::from(t),
                    0.2,
                    form,
                );
                assert!(
                    (gt.eps - fd_t).abs() < 1e-6 * (1.0 + fd_t.abs()),
                    "{form:?} t {t}: {} vs {fd_t}",
                    gt.eps
                );
                assert!(
                    (gx.eps - fd_x).abs() < 1e-6 * (1.0 + fd_x.abs()),
                    "{form:?} t {t}: {} vs {fd_x}",
                    gx.eps
                );
                assert!((gt.re - g(r, t)).abs() < 1e-14);
            }
        }
        let mut out = [0.0; 2];
        moving_disc_constraints(
            &[d.clone(), d.clone()],
            r,
            1.0,
            0.2,
            ConstraintForm::Squared,
            &mut out,
        );
        assert_eq!(out[0], d.constraint(r, 1.0, 0.2, ConstraintForm::Squared));
        assert_eq!(out[0], out[1]);
    }

    #[test]
    fn dense_check_finds_the_analytic_closest_approach() {
        // Path (t, 0) against a disc moving from (10, 1) to (0, 1) over [0, 10]:
        // the relative position (2t − 10, −1) is shortest (1) at t = 5.
        let d = MovingDisc::new(vec![0.0, 10.0], vec![[10.0, 1.0], [0.0, 1.0]], 1.5).unwrap();
        let c = check_moving_path(std::slice::from_ref(&d), 0.5, 0.0, 10.0, 1001, |t| [t, 0.0])
            .unwrap();
        assert!((c[0].clearance - (1.0 - 2.0)).abs() < 1e-9, "{:?}", c[0]);
        assert!((c[0].time - 5.0).abs() < 1e-6);
        assert!((c[0].center[0] - 5.0).abs() < 1e-6);
        // At three nodes the closest is at t = 5 too; at two nodes it is 9 away.
        let n = check_moving_nodes(
            std::slice::from_ref(&d),
            0.5,
            &[0.0, 5.0, 10.0],
            &[[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]],
        )
        .unwrap();
        assert_eq!(n[0].time, 5.0);
        let n = check_moving_nodes(&[d], 0.5, &[0.0, 10.0], &[[0.0, 0.0], [10.0, 0.0]]).unwrap();
        assert!((n[0].clearance - (101f64.sqrt() - 2.0)).abs() < 1e-12);
    }

    #[test]
    fn bad_samples_name_the_field() {
        let field = |e: GeometryError| match e {
            GeometryError::NonFinite { field, .. } | GeometryError::OutOfRange { field, .. } => {
                field
            }
            GeometryError::TooFewSamples { field, .. }
            | GeometryError::LengthMismatch { field, .. } => field.to_owned(),
            other => panic!("unexpected {other:?}"),
        };
        let p = vec![[0.0; 2]; 3];
        let cases = [
            (MovingDisc::new(vec![], vec![], 1.0), "times"),
            (MovingDisc::new(vec![0.0, 1.0], p.clone(), 1.0), "points"),
            (
                MovingDisc::new(vec![0.0, 1.0, 1.0], p.clone(), 1.0),
                "times[2]",
            ),
            (
                MovingDisc::new(vec![0.0, f64::NAN, 1.0], p.clone(), 1.0),
                "times[1]",
            ),
            (
                MovingDisc::new(
                    vec![0.0, 1.0, 2.0],
                    vec![[0.0; 2], [0.0, f64::INFINITY], [0.0; 2]],
                    1.0,
                ),
                "points[1][1]",
            ),
            (
                MovingDisc::new(vec![0.0, 1.0, 2.0], p.clone(), -1.0),
                "radius",
            ),
            (
                MovingDisc::with_velocities(vec![0.0, 1.0, 2.0], p.clone(), vec![[0.0; 2]; 2], 1.0),
                "velocities",
            ),
            (MovingDisc::stationary([f64::NAN, 0.0], 1.0), "points[0][0]"),
        ];
        for (k, (r, want)) in cases.into_iter().enumerate() {
            assert_eq!(field(r.unwrap_err()), want, "case {k}");
        }
        let e = check_moving_path(&[], 0.0, 0.0, 1.0, 10, |t| [t, t]).unwrap_err();
        assert!(matches!(
            e,
            GeometryError::TooFewSamples {
                field: "samples",
                ..
            }
        ));
    }

    #[test]
    fn json_round_trip_validates() {
        let d = sampled(&[0.0, 1.0, 2.0]);
        let s = serde_json::to_string(&d).unwrap();
        assert_eq!(serde_json::from_str::<MovingDisc>(&s).unwrap(), d);
        let est: MovingDisc =
            serde_json::from_str(r#"{"times": [0, 2], "points": [[0, 0], [4, 2]], "radius": 1}"#)
                .unwrap();
        assert_eq!(est.velocities(), &[[2.0, 1.0], [2.0, 1.0]]);
        let bad = serde_json::from_str::<MovingDisc>(
            r#"{"times": [1, 0], "points": [[0, 0], [4, 2]], "radius": 1}"#,
        );
        assert!(bad.unwrap_err().to_string().contains("times[1]"));
    }
}

//! Clamped uniform B-spline bases and their derivatives (dissertation Sec. 5.2).
//!
//! The B-spline augmented VMC (BVMC, Ch. 5) represents each component of the
//! virtual prey motion by a B-spline curve of degree d (Eq. 5.1),
//!
//! ```text
//! f(t) = sum_{i=0}^{n_cp} B_{i,d}(t) P_i,    t in [t_0, t_f],
//! ```
//!
//! over the non-periodic (clamped) knot vector of Eq. 5.2: t_0 and t_f repeated
//! d + 1 times and uniformly spaced interior knots, k + 1 knots in all with
//! n_cp = k − d − 1 (Eq. 5.6).
//!
//! **Counting convention.** The dissertation has n_cp + 1 control points
//! P_0..P_{n_cp}. This API takes their *count* `n_control = n_cp + 1`, so there
//! are `n_control + d + 1` knots and `n_control − d` polynomial pieces.
//!
//! The basis functions follow the Cox–de Boor recursion (Eq. 5.3 and Eq. 5.4 as
//! corrected in DESIGN.md: the recursion index is m, with 0/0 = 0) and the
//! derivatives Eq. 5.5, evaluated as in *The NURBS Book* (Piegl & Tiller,
//! Algorithms A2.1–A2.3): only the d + 1 functions that are nonzero at t are
//! computed, on the stack, from the knot span containing t. Half-open spans
//! [tau_s, tau_{s+1}) are used everywhere except at t = t_f, which belongs to
//! the last span, so B_{n_cp,d}(t_f) = 1 (Remark 5.1) and derivatives there
//! are the left limits. At interior knots, derivatives of order d are the
//! right limits.
//!
//! Because the knots are uniform on [t_0, t_f], the basis values at times
//! mapped affinely from [−1, 1] (such as the LGL node times) do not depend on
//! t_0 and t_f, and the j-th derivative scales by (1/(t_f − t_0))^j. A
//! transcription with free final time can therefore precompute its basis
//! matrices once on a reference interval.
//!
//! ```
//! use vmc_core::bspline::BSplineBasis;
//!
//! // Cubic, 6 control points (n_cp = 5) on [0, 10].
//! let basis = BSplineBasis::uniform(3, 6, 0.0, 10.0)?;
//! assert_eq!(basis.knots(), &[0.0, 0.0, 0.0, 0.0, 10.0 / 3.0, 20.0 / 3.0, 10.0, 10.0, 10.0, 10.0]);
//! let p = [1.0, 2.0, 0.0, -1.0, 3.0, 4.0];
//! assert_eq!(basis.curve(&p, 0.0, 0)?, 1.0); // Remark 5.1: interpolates P_0 ...
//! assert_eq!(basis.curve(&p, 10.0, 0)?, 4.0); // ... and P_{n_cp}.
//! let b = basis.matrix(&[0.0, 2.5, 10.0], 1)?; // first derivatives, 3 x 6
//! assert_eq!(b.shape(), (3, 6));
//! # Ok::<(), vmc_core::bspline::BSplineError>(())
//! ```

use nalgebra::DMatrix;
use num_dual::DualNum;

/// Errors from building or evaluating a B-spline basis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BSplineError {
    /// The degree exceeds [`BSplineBasis::MAX_DEGREE`].
    #[error("B-spline degree {degree} exceeds the supported maximum {max}")]
    DegreeTooHigh {
        /// The requested degree.
        degree: usize,
        /// Largest supported degree.
        max: usize,
    },
    /// A degree-d spline needs at least d + 1 control points.
    #[error("a degree-{degree} B-spline needs at least {} control points, got {n_control}", degree + 1)]
    TooFewControlPoints {
        /// The requested degree.
        degree: usize,
        /// The requested number of control points.
        n_control: usize,
    },
    /// The time interval is not finite, not increasing, or too short to hold
    /// distinct knots.
    #[error("time interval [{t0}, {tf}] must be finite with t0 < tf and distinct knots")]
    InvalidInterval {
        /// Initial time.
        t0: f64,
        /// Final time.
        tf: f64,
    },
    /// An evaluation time lies outside [t0, tf] (or is NaN).
    #[error("time {t} is outside the spline's interval [{t0}, {tf}]")]
    TimeOutOfRange {
        /// The offending time.
        t: f64,
        /// Initial time.
        t0: f64,
        /// Final time.
        tf: f64,
    },
    /// A slice does not have the length the basis expects.
    #[error("{what} has length {actual}, expected {expected}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        actual: usize,
    },
}

/// Scratch size for the stack-allocated recursion tables.
const MAXP1: usize = BSplineBasis::MAX_DEGREE + 1;

/// The basis of clamped uniform B-splines of one degree and control-point
/// count on [t0, tf] (Eqs. 5.2–5.6).
#[derive(Debug, Clone, PartialEq)]
pub struct BSplineBasis {
    degree: usize,
    n_control: usize,
    t0: f64,
    tf: f64,
    knots: Vec<f64>,
}

impl BSplineBasis {
    /// Largest supported degree (the recursion tables live on the stack).
    pub const MAX_DEGREE: usize = 15;

    /// The clamped uniform basis of degree `degree` with `n_control`
    /// (= n_cp + 1) control points on [t0, tf]. Degree 0 (piecewise constant)
    /// is allowed.
    ///
    /// # Errors
    ///
    /// [`BSplineError::DegreeTooHigh`], [`BSplineError::TooFewControlPoints`]
    /// if `n_control < degree + 1`, [`BSplineError::InvalidInterval`] if the
    /// times are not finite with `t0 < tf`, or the interior knots would not be
    /// distinct in floating point.
    pub fn uniform(
        degree: usize,
        n_control: usize,
        t0: f64,
        tf: f64,
    ) -> Result<Self, BSplineError> {
        if degree > Self::MAX_DEGREE {
            return Err(BSplineError::DegreeTooHigh {
                degree,
                max: Self::MAX_DEGREE,
            });
        }
        if n_control < degree + 1 {
            return Err(BSplineError::TooFewControlPoints { degree, n_control });
        }
        if !(t0.is_finite() && tf.is_finite() && t0 < tf && (tf - t0).is_finite()) {
            return Err(BSplineError::InvalidInterval { t0, tf });
        }
        let pieces = n_control - degree;
        let mut knots = Vec::with_capacity(n_control + degree + 1);
        knots.extend(std::iter::repeat_n(t0, degree + 1));
        knots.extend((1..pieces).map(|j| t0 + (tf - t0) * j as f64 / pieces as f64));
        knots.extend(std::iter::repeat_n(tf, degree + 1));
        if knots[degree..=n_control].windows(2).any(|w| w[0] >= w[1]) {
            return Err(BSplineError::InvalidInterval { t0, tf });
        }
        Ok(Self {
            degree,
            n_control,
            t0,
            tf,
            knots,
        })
    }

    /// The degree d.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The number of control points, n_cp + 1 in the dissertation's notation.
    pub fn n_control(&self) -> usize {
        self.n_control
    }

    /// The interval (t0, tf).
    pub fn interval(&self) -> (f64, f64) {
        (self.t0, self.tf)
    }

    /// The knot vector tau_0..tau_k of Eq. 5.2, k + 1 = n_control + d + 1 entries.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The knot span s with tau_s <= t < tau_{s+1} (s = n_control − 1 at
    /// t = tf); the nonzero basis functions at t are B_{s−d..=s}.
    /// Times within a relative 1e-12 of the interval are clamped into it.
    ///
    /// # Errors
    ///
    /// [`BSplineError::TimeOutOfRange`] for times outside [t0, tf] or NaN.
    pub fn span(&self, t: f64) -> Result<usize, BSplineError> {
        let t = self.clamp(t)?;
        Ok(self.span_of(t))
    }

    fn clamp(&self, t: f64) -> Result<f64, BSplineError> {
        let (t0, tf) = (self.t0, self.tf);
        let tol = 1e-12 * (tf - t0).max(t0.abs()).max(tf.abs());
        if t >= t0 - tol && t <= tf + tol {
            Ok(t.clamp(t0, tf))
        } else {
            Err(BSplineError::TimeOutOfRange { t, t0, tf })
        }
    }

    /// A2.1 in O(1): the uniform spacing gives the span directly, and the
    /// stored knots (rounded differently) settle the last bit.
    fn span_of(&self, t: f64) -> usize {
        let (d, last) = (self.degree, self.n_control - 1);
        let pieces = (self.n_control - d) as f64;
        let guess = ((t - self.t0) / (self.tf - self.t0) * pieces).floor();
        let mut s = (d + guess.max(0.0) as usize).min(last);
        while s > d && t < self.knots[s] {
            s -= 1;
        }
        while s < last && t >= self.knots[s + 1] {
            s += 1;
        }
        s
    }

    /// Writes the d + 1 basis functions that can be nonzero at `t` into `out`
    /// and returns the index of the first: `out[j]` is B_{first+j,d}(t).
    /// No allocation.
    ///
    /// # Errors
    ///
    /// [`BSplineError::LengthMismatch`] unless `out.len() == d + 1`;
    /// [`BSplineError::TimeOutOfRange`].
    pub fn nonzero(&self, t: f64, out: &mut [f64]) -> Result<usize, BSplineError> {
        self.nonzero_derivatives(t, 0, out)
    }

    /// Writes the derivatives of orders 0..=`order` of the d + 1 basis
    /// functions that can be nonzero at `t`, row by order:
    /// `out[k * (d + 1) + j]` is the k-th derivative of B_{first+j,d} at `t`.
    /// Returns `first`. Orders above d are written as zeros. No allocation.
    ///
    /// # Errors
    ///
    /// [`BSplineError::LengthMismatch`] unless `out.len() == (order + 1) * (d + 1)`;
    /// [`BSplineError::TimeOutOfRange`].
    pub fn nonzero_derivatives(
        &self,
        t: f64,
        order: usize,
        out: &mut [f64],
    ) -> Result<usize, BSplineError> {
        let w = self.degree + 1;
        let expected = (order + 1).saturating_mul(w);
        if out.len() != expected {
            return Err(BSplineError::LengthMismatch {
                what: "basis buffer",
                expected,
                actual: out.len(),
            });
        }
        let t = self.clamp(t)?;
        let span = self.span_of(t);
        // Monomorphize the common degrees so their recursion tables are small
        // (the tables are zeroed on every call).
        let args = (self.degree, self.knots.as_slice(), span, t, order);
        match self.degree {
            0 => ders_basis_funs::<1>(args, out),
            1 => ders_basis_funs::<2>(args, out),
            2 => ders_basis_funs::<3>(args, out),
            3 => ders_basis_funs::<4>(args, out),
            4 => ders_basis_funs::<5>(args, out),
            5 => ders_basis_funs::<6>(args, out),
            _ => ders_basis_funs::<MAXP1>(args, out),
        }
        Ok(span - self.degree)
    }

    /// All `n_control` basis functions' `order`-th derivatives at `t`
    /// (zeros outside the local support).
    ///
    /// # Errors
    ///
    /// [`BSplineError::TimeOutOfRange`].
    pub fn basis(&self, t: f64, order: usize) -> Result<Vec<f64>, BSplineError> {
        if order > self.degree {
            self.clamp(t)?;
            return Ok(vec![0.0; self.n_control]);
        }
        let w = self.degree + 1;
        let mut buf = vec![0.0; (order + 1) * w];
        let first = self.nonzero_derivatives(t, order, &mut buf)?;
        let mut row = vec![0.0; self.n_control];
        row[first..first + w].copy_from_slice(&buf[order * w..]);
        Ok(row)
    }

    /// The basis matrix of derivative order `order` at `times`: rows are
    /// times, columns control points, so `matrix * P` evaluates the curve's
    /// derivative at every time.
    ///
    /// # Errors
    ///
    /// [`BSplineError::TimeOutOfRange`] for the first time outside [t0, tf].
    pub fn matrix(&self, times: &[f64], order: usize) -> Result<DMatrix<f64>, BSplineError> {
        Ok(self
            .matrices(times, order)?
            .pop()
            .expect("orders 0..=order"))
    }

    /// The basis matrices of orders 0..=`max_order` at `times` (element k is
    /// the k-th derivative), computed in one pass over the times; a
    /// transcription precomputes B, B' and B'' at its nodes with
    /// `matrices(&nodes, 2)`.
    ///
    /// # Errors
    ///
    /// [`BSplineError::TimeOutOfRange`] for the first time outside [t0, tf].
    pub fn matrices(
        &self,
        times: &[f64],
        max_order: usize,
    ) -> Result<Vec<DMatrix<f64>>, BSplineError> {
        let w = self.degree + 1;
        let mut mats = vec![DMatrix::zeros(times.len(), self.n_control); max_order + 1];
        let mut buf = vec![0.0; (max_order + 1) * w];
        for (row, &t) in times.iter().enumerate() {
            let first = self.nonzero_derivatives(t, max_order, &mut buf)?;
            for (k, m) in mats.iter_mut().enumerate() {
                for j in 0..w {
                    m[(row, first + j)] = buf[k * w + j];
                }
            }
        }
        Ok(mats)
    }

    /// The `order`-th derivative at `t` of the curve with the given control
    /// points (Eq. 5.1 and its derivatives). Generic over the scalar so that
    /// dual-number control points give exact derivatives with respect to them.
    /// No allocation.
    ///
    /// # Errors
    ///
    /// [`BSplineError::LengthMismatch`] unless `control.len() == n_control`;
    /// [`BSplineError::TimeOutOfRange`].
    pub fn curve<T>(&self, control: &[T], t: f64, order: usize) -> Result<T, BSplineError>
    where
        T: DualNum<Primitive = f64>,
    {
        if control.len() != self.n_control {
            return Err(BSplineError::LengthMismatch {
                what: "control points",
                expected: self.n_control,
                actual: control.len(),
            });
        }
        if order > self.degree {
            self.clamp(t)?;
            return Ok(T::from(0.0));
        }
        let w = self.degree + 1;
        let len = (order + 1) * w;
        let mut small = [0.0; 3 * MAXP1];
        let mut large;
        let buf = if len <= small.len() {
            &mut small[..len]
        } else {
            large = [0.0; MAXP1 * MAXP1];
            &mut large[..len]
        };
        let first = self.nonzero_derivatives(t, order, buf)?;
        Ok(control[first..first + w]
            .iter()
            .zip(&buf[order * w..])
            .fold(T::from(0.0), |acc, (p, &b)| acc + p.clone() * b))
    }
}

/// *The NURBS Book* A2.3 (A2.2 for the values). In the triangular table
/// `ndu`, the upper part holds the basis functions of degrees 0..=d and
/// the lower part the knot differences; every divisor spans the nonempty
/// span [tau_s, tau_{s+1}], so the 0/0 cases of Eq. 5.4 never arise.
/// `W >= d + 1` sizes the stack tables.
fn ders_basis_funs<const W: usize>(
    (p, u, span, t, order): (usize, &[f64], usize, f64, usize),
    out: &mut [f64],
) {
    let stride = p + 1;
    let mut ndu = [[0.0; W]; W];
    let mut left = [0.0; W];
    let mut right = [0.0; W];
    ndu[0][0] = 1.0;
    for j in 1..=p {
        left[j] = t - u[span + 1 - j];
        right[j] = u[span + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            ndu[j][r] = right[r + 1] + left[j - r];
            let temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    for j in 0..=p {
        out[j] = ndu[j][p];
    }
    let nd = order.min(p);
    out[stride * (nd + 1)..].fill(0.0);
    // a[s] holds the coefficients of Eq. 5.5 unrolled to order k, in two
    // alternating rows.
    let mut a = [[0.0; W]; 2];
    for r in 0..=p {
        let (mut s1, mut s2) = (0, 1);
        a[0][0] = 1.0;
        for k in 1..=nd {
            let mut d = 0.0;
            let pk = p - k;
            if r >= k {
                a[s2][0] = a[s1][0] / ndu[pk + 1][r - k];
                d = a[s2][0] * ndu[r - k][pk];
            }
            let j1 = if r + 1 >= k { 1 } else { k - r };
            let j2 = if r <= pk + 1 { k - 1 } else { p - r };
            for j in j1..=j2 {
                let idx = r + j - k;
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                d += a[s2][j] * ndu[idx][pk];
            }
            if r <= pk {
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                d += a[s2][k] * ndu[r][pk];
            }
            out[k * stride + r] = d;
            std::mem::swap(&mut s1, &mut s2);
        }
    }
    let mut factor = p as f64;
    for k in 1..=nd {
        out[k * stride..(k + 1) * stride]
            .iter_mut()
            .for_each(|b| *b *= factor);
        factor *= (p - k) as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use num_dual::Dual64;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    fn config() -> Config {
        Config {
            cases: 128,
            rng_seed: RngSeed::Fixed(51),
            failure_persistence: None,
            ..Config::default()
        }
    }

    /// 0/0 = 0 convention of the corrected Eq. 5.4.
    fn ratio(num: f64, den: f64) -> f64 {
        if den == 0.0 { 0.0 } else { num / den }
    }

    /// The full Cox–de Boor table of Eqs. 5.3–5.4 (index m), written
    /// independently of A2.2; the last nonempty span is closed at t_f.
    fn cox_de_boor(knots: &[f64], i: usize, m: usize, t: f64) -> f64 {
        if m == 0 {
            let tf = knots[knots.len() - 1];
            let last_nonempty = knots[i] < knots[i + 1] && knots[i + 1] == tf;
            let inside = knots[i] <= t && (t < knots[i + 1] || (t == tf && last_nonempty));
            return if inside { 1.0 } else { 0.0 };
        }
        ratio(t - knots[i], knots[i + m] - knots[i]) * cox_de_boor(knots, i, m - 1, t)
            + ratio(knots[i + m + 1] - t, knots[i + m + 1] - knots[i + 1])
                * cox_de_boor(knots, i + 1, m - 1, t)
    }

    /// Eq. 5.5 applied recursively j times.
    fn cox_de_boor_derivative(knots: &[f64], i: usize, m: usize, j: usize, t: f64) -> f64 {
        if j == 0 {
            return cox_de_boor(knots, i, m, t);
        }
        if m == 0 {
            return 0.0;
        }
        m as f64
            * (ratio(
                cox_de_boor_derivative(knots, i, m - 1, j - 1, t),
                knots[i + m] - knots[i],
            ) - ratio(
                cox_de_boor_derivative(knots, i + 1, m - 1, j - 1, t),
                knots[i + m + 1] - knots[i + 1],
            ))
    }

    /// De Boor's algorithm for the curve value (corner cutting on the control
    /// points, no basis functions).
    fn de_boor(basis: &BSplineBasis, control: &[f64], t: f64) -> f64 {
        let (p, u) = (basis.degree(), basis.knots());
        let s = basis.span(t).unwrap();
        let mut d: Vec<f64> = (0..=p).map(|j| control[j + s - p]).collect();
        for r in 1..=p {
            for j in (r..=p).rev() {
                let i = j + s - p;
                let alpha = (t - u[i]) / (u[i + p + 1 - r] - u[i]);
                d[j] = (1.0 - alpha) * d[j - 1] + alpha * d[j];
            }
        }
        d[p]
    }

    /// Elementary symmetric polynomial e_k of `xs`.
    fn elementary_symmetric(xs: &[f64], k: usize) -> f64 {
        let mut e = vec![0.0; k + 1];
        e[0] = 1.0;
        for &x in xs {
            for j in (1..=k).rev() {
                e[j] += x * e[j - 1];
            }
        }
        e[k]
    }

    fn binomial(n: usize, k: usize) -> f64 {
        (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
    }

    /// Control points of t^k (k <= d): P_i = e_k(tau_{i+1}..tau_{i+d}) / C(d, k),
    /// from the blossom of t^k.
    fn monomial_control(basis: &BSplineBasis, k: usize) -> Vec<f64> {
        let (d, u) = (basis.degree(), basis.knots());
        (0..basis.n_control())
            .map(|i| elementary_symmetric(&u[i + 1..=i + d], k) / binomial(d, k))
            .collect()
    }

    #[test]
    fn knot_vector_matches_eq_5_2() {
        let b = BSplineBasis::uniform(2, 5, 1.0, 4.0).unwrap();
        // n_cp = 4, k = n_cp + d + 1 = 7: eight knots.
        assert_eq!(b.knots(), &[1.0, 1.0, 1.0, 2.0, 3.0, 4.0, 4.0, 4.0]);
        assert_eq!(
            (b.degree(), b.n_control(), b.interval()),
            (2, 5, (1.0, 4.0))
        );
        // The Bezier case: no interior knots.
        let bez = BSplineBasis::uniform(3, 4, 0.0, 1.0).unwrap();
        assert_eq!(bez.knots(), &[0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]);
        let t = 0.3;
        let row = bez.basis(t, 0).unwrap();
        let bernstein = [
            (1.0 - t).powi(3),
            3.0 * t * (1.0 - t).powi(2),
            3.0 * t * t * (1.0 - t),
            t.powi(3),
        ];
        for (r, e) in row.iter().zip(bernstein) {
            assert_relative_eq!(*r, e, epsilon = 1e-15);
        }
    }

    #[test]
    fn spans_at_knots_and_endpoints() {
        let b = BSplineBasis::uniform(3, 7, 0.0, 4.0).unwrap();
        assert_eq!(b.span(0.0).unwrap(), 3);
        assert_eq!(b.span(1.0).unwrap(), 4);
        assert_eq!(b.span(0.999_999).unwrap(), 3);
        assert_eq!(b.span(3.0).unwrap(), 6);
        assert_eq!(b.span(4.0).unwrap(), 6);
        // Round-off beyond the ends is clamped.
        assert_eq!(b.span(4.0 + 1e-13).unwrap(), 6);
        assert_eq!(b.span(-1e-13).unwrap(), 3);
    }

    #[test]
    fn endpoint_interpolation_remark_5_1() {
        for (d, n) in [(0, 3), (1, 2), (2, 3), (3, 4), (3, 10), (5, 9)] {
            let b = BSplineBasis::uniform(d, n, -2.0, 3.0).unwrap();
            let mut e0 = vec![0.0; n];
            e0[0] = 1.0;
            let mut ef = vec![0.0; n];
            ef[n - 1] = 1.0;
            assert_eq!(b.basis(-2.0, 0).unwrap(), e0);
            assert_eq!(b.basis(3.0, 0).unwrap(), ef);
            let p: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 2.0).collect();
            assert_eq!(b.curve(&p, -2.0, 0).unwrap(), p[0]);
            assert_eq!(b.curve(&p, 3.0, 0).unwrap(), p[n - 1]);
        }
    }

    #[test]
    fn reproduces_polynomials_and_their_derivatives() {
        for (d, n) in [(1, 4), (2, 6), (3, 4), (3, 10), (4, 7), (6, 12)] {
            let b = BSplineBasis::uniform(d, n, 0.5, 3.0).unwrap();
            for k in 0..=d {
                let p = monomial_control(&b, k);
                for step in 0..=40 {
                    let t = 0.5 + 2.5 * step as f64 / 40.0;
                    let kf = k as f64;
                    let exact = [
                        t.powi(k as i32),
                        if k >= 1 {
                            kf * t.powi(k as i32 - 1)
                        } else {
                            0.0
                        },
                        if k >= 2 {
                            kf * (kf - 1.0) * t.powi(k as i32 - 2)
                        } else {
                            0.0
                        },
                    ];
                    for (order, e) in exact.iter().enumerate() {
                        let got = b.curve(&p, t, order).unwrap();
                        assert_relative_eq!(got, *e, epsilon = 1e-10, max_relative = 1e-10);
                    }
                }
            }
        }
    }

    #[test]
    fn high_order_derivatives_match_the_leading_coefficient() {
        // The d-th derivative of t^d is d!, and every higher one vanishes.
        let b = BSplineBasis::uniform(4, 8, 0.0, 1.0).unwrap();
        let p = monomial_control(&b, 4);
        assert_relative_eq!(b.curve(&p, 0.37, 4).unwrap(), 24.0, max_relative = 1e-9);
        assert_eq!(b.curve(&p, 0.37, 5).unwrap(), 0.0);
        let mut buf = vec![f64::NAN; 7 * 5];
        b.nonzero_derivatives(0.37, 6, &mut buf).unwrap();
        assert!(buf[5 * 5..].iter().all(|&x| x == 0.0));
    }

    #[test]
    fn matrices_agree_with_pointwise_rows() {
        let b = BSplineBasis::uniform(3, 10, 0.0, 5.0).unwrap();
        let times = [0.0, 0.4, 1.3, 2.5, 4.99, 5.0];
        let mats = b.matrices(&times, 2).unwrap();
        for (k, m) in mats.iter().enumerate() {
            assert_eq!(m, &b.matrix(&times, k).unwrap());
            for (r, &t) in times.iter().enumerate() {
                let row: Vec<f64> = m.row(r).iter().copied().collect();
                assert_eq!(row, b.basis(t, k).unwrap());
            }
        }
    }

    #[test]
    fn dual_control_points_give_the_basis_as_gradient() {
        let b = BSplineBasis::uniform(3, 6, 0.0, 2.0).unwrap();
        let t = 1.234;
        let row = b.basis(t, 1).unwrap();
        for (i, &bi) in row.iter().enumerate() {
            let p: Vec<Dual64> = (0..6)
                .map(|j| {
                    let x = Dual64::from(j as f64 * 0.5);
                    if j == i { x.derivative() } else { x }
                })
                .collect();
            let c = b.curve(&p, t, 1).unwrap();
            assert_relative_eq!(c.eps, bi, epsilon = 1e-14);
        }
    }

    #[test]
    fn invalid_input_is_rejected() {
        assert_eq!(
            BSplineBasis::uniform(3, 3, 0.0, 1.0).unwrap_err(),
            BSplineError::TooFewControlPoints {
                degree: 3,
                n_control: 3
            }
        );
        assert_eq!(
            BSplineBasis::uniform(3, 3, 0.0, 1.0)
                .unwrap_err()
                .to_string(),
            "a degree-3 B-spline needs at least 4 control points, got 3"
        );
        assert_eq!(
            BSplineBasis::uniform(16, 20, 0.0, 1.0).unwrap_err(),
            BSplineError::DegreeTooHigh {
                degree: 16,
                max: 15
            }
        );
        for (t0, tf) in [
            (1.0, 1.0),
            (1.0, 0.0),
            (f64::NAN, 1.0),
            (0.0, f64::INFINITY),
        ] {
            assert!(matches!(
                BSplineBasis::uniform(2, 5, t0, tf),
                Err(BSplineError::InvalidInterval { .. })
            ));
        }
        // Interior knots that round to the same value.
        assert!(matches!(
            BSplineBasis::uniform(1, 50, 1e16, 1e16 + 4.0),
            Err(BSplineError::InvalidInterval { .. })
        ));
        let b = BSplineBasis::uniform(2, 5, 0.0, 1.0).unwrap();
        assert_eq!(
            b.span(1.1).unwrap_err(),
            BSplineError::TimeOutOfRange {
                t: 1.1,
                t0: 0.0,
                tf: 1.0
            }
        );
        assert!(matches!(
            b.basis(f64::NAN, 0),
            Err(BSplineError::TimeOutOfRange { .. })
        ));
        assert!(
            matches!(b.matrix(&[0.5, -0.1], 0), Err(BSplineError::TimeOutOfRange { t, .. }) if t == -0.1)
        );
        assert!(matches!(
            b.curve(&[0.0; 5], 2.0, 4),
            Err(BSplineError::TimeOutOfRange { .. })
        ));
        assert_eq!(
            b.nonzero(0.5, &mut [0.0; 2]).unwrap_err(),
            BSplineError::LengthMismatch {
                what: "basis buffer",
                expected: 3,
                actual: 2
            }
        );
        assert_eq!(
            b.curve(&[0.0; 4], 0.5, 0).unwrap_err(),
            BSplineError::LengthMismatch {
                what: "control points",
                expected: 5,
                actual: 4
            }
        );
    }

    proptest! {
        #![proptest_config(config())]

        #[test]
        fn basis_properties(
            degree in 0usize..=6,
            extra in 0usize..=10,
            t0 in -5.0f64..5.0,
            length in 0.1f64..20.0,
            s in 0.0f64..=1.0,
            control in proptest::collection::vec(-3.0f64..3.0, 17),
        ) {
            let n = degree + 1 + extra;
            let tf = t0 + length;
            let b = BSplineBasis::uniform(degree, n, t0, tf).unwrap();
            let t = if s == 1.0 { tf } else { (t0 + s * length).min(tf) };
            let rows: Vec<Vec<f64>> = (0..=3).map(|k| b.basis(t, k).unwrap()).collect();
            let u = b.knots();
            // Partition of unity; derivatives of the sum vanish.
            prop_assert!((rows[0].iter().sum::<f64>() - 1.0).abs() < 1e-13);
            for (k, row) in rows.iter().enumerate().skip(1) {
                let scale = length.powi(-(k as i32)) * ((n as f64).powi(k as i32));
                prop_assert!(row.iter().sum::<f64>().abs() < 1e-11 * scale);
            }
            for i in 0..n {
                // Non-negativity and local support on [tau_i, tau_{i+d+1}].
                prop_assert!(rows[0][i] >= 0.0);
                if t < u[i] || t > u[i + degree + 1] {
                    for row in &rows {
                        prop_assert_eq!(row[i], 0.0);
                    }
                }
                // Agreement with the textbook recursion (Eqs. 5.4–5.5).
                for (k, row) in rows.iter().enumerate() {
                    let naive = cox_de_boor_derivative(u, i, degree, k, t);
                    let scale = length.powi(-(k as i32)) * ((n as f64).powi(k as i32));
                    prop_assert!((row[i] - naive).abs() < 1e-12 * scale, "B^({k})_{i} {} vs {naive}", row[i]);
                }
            }
            // The curve against de Boor's algorithm.
            let p = &control[..n];
            let c = b.curve(p, t, 0).unwrap();
            prop_assert!((c - de_boor(&b, p, t)).abs() < 1e-12);
        }

        #[test]
        fn derivatives_match_finite_differences(
            degree in 2usize..=6,
            extra in 0usize..=8,
            s in 0.02f64..0.98,
            control in proptest::collection::vec(-3.0f64..3.0, 15),
        ) {
            let n = degree + 1 + extra;
            let (t0, tf) = (1.0, 3.5);
            let b = BSplineBasis::uniform(degree, n, t0, tf).unwrap();
            let p = &control[..n];
            let t = t0 + s * (tf - t0);
            // Stay inside one span so the central differences see one polynomial.
            let span = b.span(t).unwrap();
            let u = b.knots();
            let h = 1e-5 * (u[span + 1] - u[span]);
            let t = t.clamp(u[span] + 2.0 * h, u[span + 1] - 2.0 * h);
            let f = |t: f64, k: usize| b.curve(p, t, k).unwrap();
            let fd1 = (f(t + h, 0) - f(t - h, 0)) / (2.0 * h);
            let fd2 = (f(t + h, 1) - f(t - h, 1)) / (2.0 * h);
            prop_assert!((f(t, 1) - fd1).abs() < 1e-6 * (1.0 + fd1.abs()), "{} vs {fd1}", f(t, 1));
            prop_assert!((f(t, 2) - fd2).abs() < 1e-6 * (1.0 + fd2.abs()), "{} vs {fd2}", f(t, 2));
        }
    }
}

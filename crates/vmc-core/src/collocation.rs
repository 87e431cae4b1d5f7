//! Legendre–Gauss–Lobatto (LGL) collocation and barycentric interpolation
//! (dissertation Sec. 2.2).
//!
//! VMC discretizes the path control parameter (PCP) history v(t) at the N + 1
//! LGL nodes, the roots of (1 − tbar²) L'_N(tbar) on [−1, 1], and represents it
//! by the Lagrange interpolating polynomial through them (Eqs. 2.2–2.3). With
//! the scaled time tbar = (2t − t_f − t_0)/(t_f − t_0), derivatives in physical
//! time are (Eq. 2.4)
//!
//! ```text
//! d^n v / dt^n = [2 / (t_f − t_0)]^n D^n v,
//! ```
//!
//! and integrals become the quadrature of Eq. 3.7,
//! `int L dt ~ (t_f − t_0)/2 sum_k w_k L(v_k)`.
//!
//! [`Lgl`] holds the nodes, the weights w_j = 2 / (N (N + 1) L_N(tbar_j)²) and
//! the differentiation matrix D on [−1, 1]. [`Barycentric`] evaluates the
//! interpolant through values at any distinct nodes, with its first and second
//! derivatives, at arbitrary points: dense checks of a finished trajectory and
//! warm starts from one mesh to another both go through it.
//!
//! Convention: `N` is the polynomial degree, so there are N + 1 nodes, indexed
//! 0..=N in ascending order (tbar_0 = −1, tbar_N = 1).
//!
//! ```
//! use vmc_core::collocation::Lgl;
//!
//! let lgl = Lgl::new(4)?;
//! assert_eq!(lgl.nodes().len(), 5);
//! // The weights integrate polynomials of degree <= 2N - 1 exactly.
//! let int_x6: f64 = lgl.nodes().iter().zip(lgl.weights()).map(|(x, w)| w * x.powi(6)).sum();
//! assert!((int_x6 - 2.0 / 7.0).abs() < 1e-14);
//!
//! // Derivative of t^2 on [0, 2] at the physical node times.
//! let t = lgl.times(0.0, 2.0)?;
//! let d = lgl.differentiation_matrix_on(0.0, 2.0)?;
//! let f = nalgebra::DVector::from_iterator(5, t.iter().map(|t| t * t));
//! let df = d * f;
//! assert!((df[4] - 4.0).abs() < 1e-12);
//! # Ok::<(), vmc_core::collocation::CollocationError>(())
//! ```
//!
//! ## References
//!
//! - G. Elnagar, M. Kazemi, M. Razzaghi, "The pseudospectral Legendre method for
//!   discretizing optimal control problems", IEEE TAC 40(10), 1995 (the matrix D).
//! - J.-P. Berrut, L. N. Trefethen, "Barycentric Lagrange interpolation", SIAM
//!   Review 46(3), 2004.
//! - C. Schneider, W. Werner, "Some new aspects of rational interpolation",
//!   Math. Comp. 47, 1986 (derivatives of the barycentric form).

use nalgebra::DMatrix;

/// Errors from building or evaluating collocation objects.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CollocationError {
    /// The polynomial degree N is outside `Lgl::MIN_N..=Lgl::MAX_N`.
    #[error("LGL polynomial degree N = {n} is outside the supported range {min}..={max}")]
    DegreeOutOfRange {
        /// The requested degree.
        n: usize,
        /// Smallest supported degree.
        min: usize,
        /// Largest supported degree.
        max: usize,
    },
    /// The time interval is not finite or not increasing.
    #[error("time interval [{t0}, {tf}] must be finite with t0 < tf")]
    InvalidInterval {
        /// Initial time.
        t0: f64,
        /// Final time.
        tf: f64,
    },
    /// An interpolant needs at least one node.
    #[error("barycentric interpolation needs at least one node")]
    NoNodes,
    /// An interpolation node is NaN or infinite.
    #[error("interpolation node {index} is not finite ({value})")]
    NonFiniteNode {
        /// Position of the node in the input.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Two interpolation nodes coincide.
    #[error("interpolation nodes {first} and {second} coincide (both {value})")]
    DuplicateNodes {
        /// Position of one node in the input.
        first: usize,
        /// Position of the other node in the input.
        second: usize,
        /// Their common value.
        value: f64,
    },
    /// A slice does not have the length the object expects.
    #[error("{what} has length {actual}, expected {expected}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        actual: usize,
    },
    /// An evaluation point is NaN or infinite.
    #[error("evaluation point {index} is not finite ({value})")]
    NonFinitePoint {
        /// Position of the point in the input.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Only derivatives of order 0, 1 and 2 are provided.
    #[error("derivative order {order} is not supported (at most {max})")]
    DerivativeOrder {
        /// The requested order.
        order: usize,
        /// Largest supported order.
        max: usize,
    },
}

/// Coefficients (alpha_k, beta_k) = ((2k + 1)/(k + 1), k/(k + 1)), k = 1..n−1,
/// of the three-term recurrence P_{k+1} = alpha_k x P_k − beta_k P_{k−1},
/// precomputed so the Newton loop needs no divisions.
fn legendre_recurrence(n: usize) -> Vec<(f64, f64)> {
    (1..n)
        .map(|k| {
            let kf = k as f64;
            ((2.0 * kf + 1.0) / (kf + 1.0), kf / (kf + 1.0))
        })
        .collect()
}

/// (P_n(x), P_{n−1}(x)) for n = coeffs.len() + 1.
fn legendre_pair(coeffs: &[(f64, f64)], x: f64) -> (f64, f64) {
    coeffs.iter().fold((x, 1.0), |(p, p_prev), &(alpha, beta)| {
        (alpha * x * p - beta * p_prev, p)
    })
}

fn check_interval(t0: f64, tf: f64) -> Result<(), CollocationError> {
    if t0.is_finite() && tf.is_finite() && t0 < tf && (tf - t0).is_finite() {
        Ok(())
    } else {
        Err(CollocationError::InvalidInterval { t0, tf })
    }
}

/// Legendre–Gauss–Lobatto nodes, quadrature weights and differentiation matrix
/// on [−1, 1] for polynomial degree N (N + 1 nodes).
///
/// Construction costs O(N²) (Newton iteration on the interior nodes and the
/// dense N + 1 by N + 1 matrix D); build it once per mesh and reuse it.
#[derive(Debug, Clone, PartialEq)]
pub struct Lgl {
    n: usize,
    nodes: Vec<f64>,
    weights: Vec<f64>,
    /// L_N at the nodes: they give w, D and the barycentric weights in closed form.
    legendre: Vec<f64>,
    d: DMatrix<f64>,
}

impl Lgl {
    /// Smallest supported degree: N = 1 gives the two endpoints.
    pub const MIN_N: usize = 1;
    /// Largest supported degree (D alone then takes 32 MB).
    pub const MAX_N: usize = 2000;

    /// Builds the LGL rule of polynomial degree `n` (so `n + 1` nodes).
    ///
    /// The interior nodes are the roots of L'_N, found by Newton's method on
    /// (1 − x²) L'_N(x) from the Chebyshev–Gauss–Lobatto points. Endpoints are
    /// exactly ±1, nodes are exactly antisymmetric (x_{N−j} = −x_j, the middle
    /// node of an even N is exactly 0), weights exactly symmetric, and
    /// D_{N−i,N−j} = −D_{ij} holds exactly.
    ///
    /// # Errors
    ///
    /// [`CollocationError::DegreeOutOfRange`] unless `MIN_N <= n <= MAX_N`.
    pub fn new(n: usize) -> Result<Self, CollocationError> {
        if !(Self::MIN_N..=Self::MAX_N).contains(&n) {
            return Err(CollocationError::DegreeOutOfRange {
                n,
                min: Self::MIN_N,
                max: Self::MAX_N,
            });
        }
        let nf = n as f64;
        let mut nodes = vec![0.0; n + 1];
        let mut legendre = vec![0.0; n + 1];
        let coeffs = legendre_recurrence(n);
        let sign_n = if n.is_multiple_of(2) { 1.0 } else { -1.0 };
        // Only the left half is computed; the rest follows from the parity of
        // L_N so that the symmetries hold exactly rather than to round-off.
        for j in 0..=n / 2 {
            let x = if j == 0 {
                -1.0
            } else if 2 * j == n {
                0.0
            } else {
                newton_lgl(&coeffs, -(std::f64::consts::PI * j as f64 / nf).cos())
            };
            let (p, _) = legendre_pair(&coeffs, x);
            nodes[j] = x;
            nodes[n - j] = -x;
            legendre[j] = p;
            legendre[n - j] = sign_n * p;
        }
        let scale = 2.0 / (nf * (nf + 1.0));
        let weights = legendre.iter().map(|p| scale / (p * p)).collect();

        let mut d = DMatrix::zeros(n + 1, n + 1);
        for i in 0..=n / 2 {
            if 2 * i == n {
                // The middle row is antisymmetric about its centre; its diagonal is 0.
                for j in (0..=n).filter(|&j| j != i) {
                    d[(i, j)] = legendre[i] / (legendre[j] * (nodes[i] - nodes[j]));
                }
                continue;
            }
            let mut diag = 0.0;
            for j in (0..=n).filter(|&j| j != i) {
                let dij = legendre[i] / (legendre[j] * (nodes[i] - nodes[j]));
                d[(i, j)] = dij;
                d[(n - i, n - j)] = -dij;
                diag -= dij;
            }
            // Negative sum trick: rows of D sum to zero, so constants are
            // differentiated to exactly zero (Baltensperger & Trummer 2003).
            d[(i, i)] = diag;
            d[(n - i, n - i)] = -diag;
        }
        Ok(Self {
            n,
            nodes,
            weights,
            legendre,
            d,
        })
    }

    /// Polynomial degree N (the number of nodes is N + 1).
    pub fn n(&self) -> usize {
        self.n
    }

    /// The N + 1 nodes tbar_j on [−1, 1], ascending.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// Quadrature weights w_j on [−1, 1] (they sum to 2). On [t_0, t_f]
    /// multiply by (t_f − t_0)/2 (Eq. 3.7).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The differentiation matrix D on [−1, 1]: (D f)_i is the derivative at
    /// node i of the interpolant through the values f_j.
    pub fn differentiation_matrix(&self) -> &DMatrix<f64> {
        &self.d
    }

    /// The differentiation matrix in physical time on [t0, tf]:
    /// D' = 2/(tf − t0) D (Sec. 3.2).
    ///
    /// # Errors
    ///
    /// [`CollocationError::InvalidInterval`] unless both times are finite and `t0 < tf`.
    pub fn differentiation_matrix_on(
        &self,
        t0: f64,
        tf: f64,
    ) -> Result<DMatrix<f64>, CollocationError> {
        check_interval(t0, tf)?;
        Ok(&self.d * (2.0 / (tf - t0)))
    }

    /// The physical node times t_j = (t0 + tf)/2 + (tf − t0) tbar_j / 2,
    /// ascending, with t_0 = t0 and t_N = tf exactly (and t_j = tbar_j
    /// exactly on [−1, 1]).
    ///
    /// # Errors
    ///
    /// [`CollocationError::InvalidInterval`] unless both times are finite,
    /// `t0 < tf`, and the interval is long enough relative to its magnitude
    /// for the node times to be distinct in floating point.
    pub fn times(&self, t0: f64, tf: f64) -> Result<Vec<f64>, CollocationError> {
        check_interval(t0, tf)?;
        let (mid, half) = (0.5 * t0 + 0.5 * tf, 0.5 * (tf - t0));
        let mut t: Vec<f64> = self.nodes.iter().map(|&x| mid + half * x).collect();
        t[0] = t0;
        t[self.n] = tf;
        if t.windows(2).any(|w| w[0] >= w[1]) {
            return Err(CollocationError::InvalidInterval { t0, tf });
        }
        Ok(t)
    }

    /// The barycentric interpolant through the node times on [t0, tf], with the
    /// closed-form weights lambda_j = 1/L_N(tbar_j) instead of the O(N²) products.
    ///
    /// # Errors
    ///
    /// [`CollocationError::InvalidInterval`] unless both times are finite and `t0 < tf`.
    pub fn interpolator(&self, t0: f64, tf: f64) -> Result<Barycentric, CollocationError> {
        let nodes = self.times(t0, tf)?;
        Ok(Barycentric {
            ascending: nodes.windows(2).all(|w| w[0] < w[1]),
            nodes,
            lambda: self.legendre.iter().map(|p| 1.0 / p).collect(),
        })
    }
}

/// Newton's method on f(x) = (1 − x²) L'_N(x) = N (L_{N−1} − x L_N), with
/// f'(x) = −N (N + 1) L_N from Legendre's equation, so each step only needs
/// the recurrence: x ← x − (x L_N − L_{N−1}) / ((N + 1) L_N).
fn newton_lgl(coeffs: &[(f64, f64)], mut x: f64) -> f64 {
    let np1 = coeffs.len() as f64 + 2.0;
    // Quadratic convergence from the Chebyshev guess takes a handful of steps;
    // the cap only guards against a stall at round-off level.
    for _ in 0..100 {
        let (p, p_prev) = legendre_pair(coeffs, x);
        let dx = (x * p - p_prev) / (np1 * p);
        x -= dx;
        if dx.abs() <= 1e-15 {
            break;
        }
    }
    x
}

/// Barycentric Lagrange interpolation (second, "true" form) through values at
/// distinct nodes, with first and second derivatives.
///
/// All evaluations anchor at the node nearest to the evaluation point, which
/// keeps them accurate arbitrarily close to a node and exact at it: the value
/// there is the nodal value itself, and the derivatives are the rows of the
/// differentiation matrices. Derivatives use the divided-difference identity
/// p'(x) = p[x, x] evaluated by the barycentric formula (Schneider & Werner).
///
/// ```
/// use vmc_core::collocation::Barycentric;
///
/// let interp = Barycentric::new(&[0.0, 0.5, 1.0, 2.0])?;
/// let f: Vec<f64> = interp.nodes().iter().map(|t| t * t * t).collect();
/// let (p, dp, ddp) = interp.eval_with_derivatives(&f, 1.5)?;
/// assert!((p - 3.375).abs() < 1e-13 && (dp - 6.75).abs() < 1e-12 && (ddp - 9.0).abs() < 1e-11);
/// # Ok::<(), vmc_core::collocation::CollocationError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Barycentric {
    nodes: Vec<f64>,
    lambda: Vec<f64>,
    /// The nodes are in increasing order (the nearest one is then found by
    /// bisection).
    ascending: bool,
}

impl Barycentric {
    /// Interpolant through the given distinct nodes, in any order.
    ///
    /// The weights lambda_j = 1 / prod_{k≠j} (x_j − x_k) are computed in O(n²)
    /// with each factor scaled by 4/(max − min) so large node sets neither
    /// underflow nor overflow.
    ///
    /// # Errors
    ///
    /// [`CollocationError::NoNodes`] for an empty slice,
    /// [`CollocationError::NonFiniteNode`] and [`CollocationError::DuplicateNodes`].
    pub fn new(nodes: &[f64]) -> Result<Self, CollocationError> {
        if nodes.is_empty() {
            return Err(CollocationError::NoNodes);
        }
        if let Some((index, &value)) = nodes.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(CollocationError::NonFiniteNode { index, value });
        }
        let mut order: Vec<usize> = (0..nodes.len()).collect();
        order.sort_by(|&a, &b| nodes[a].total_cmp(&nodes[b]));
        for pair in order.windows(2) {
            if nodes[pair[0]] == nodes[pair[1]] {
                let (first, second) = (pair[0].min(pair[1]), pair[0].max(pair[1]));
                return Err(CollocationError::DuplicateNodes {
                    first,
                    second,
                    value: nodes[first],
                });
            }
        }
        let span = nodes[order[order.len() - 1]] - nodes[order[0]];
        let scale = if span > 0.0 { 4.0 / span } else { 1.0 };
        let mut lambda: Vec<f64> = nodes
            .iter()
            .enumerate()
            .map(|(j, &xj)| {
                let prod: f64 = nodes
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| k != j)
                    .map(|(_, &xk)| scale * (xj - xk))
                    .product();
                1.0 / prod
            })
            .collect();
        let max = lambda.iter().fold(0.0_f64, |m, l| m.max(l.abs()));
        lambda.iter_mut().for_each(|l| *l /= max);
        Ok(Self {
            nodes: nodes.to_vec(),
            lambda,
            ascending: nodes.windows(2).all(|w| w[0] < w[1]),
        })
    }

    /// The interpolation nodes, in the order given.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// The barycentric weights lambda_j (normalized; only their ratios matter).
    pub fn barycentric_weights(&self) -> &[f64] {
        &self.lambda
    }

    /// The node nearest to `x` and h = x − x_i. Every evaluation is anchored
    /// there: with c_j = lambda_j/(x − x_j) and B = sum_{j≠i} c_j, the
    /// barycentric denominator times h, lambda_i + h B, has no cancellation.
    fn nearest(&self, x: f64) -> (usize, f64) {
        if self.ascending {
            // the first node above x, or the one below it if that is nearer
            let above = self.nodes.partition_point(|&xj| xj <= x);
            let i = match above {
                0 => 0,
                k if k == self.nodes.len() => k - 1,
                k if x - self.nodes[k - 1] <= self.nodes[k] - x => k - 1,
                k => k,
            };
            return (i, x - self.nodes[i]);
        }
        // (x is finite: the callers check it, so every distance compares)
        let mut i = 0;
        let mut best = f64::INFINITY;
        for (j, &xj) in self.nodes.iter().enumerate() {
            let d = (x - xj).abs();
            if d < best {
                best = d;
                i = j;
            }
        }
        (i, x - self.nodes[i])
    }

    /// sum_{j≠i} c_j (f_j − f_i) and B in one pass.
    fn first_pass(&self, values: &[f64], i: usize, x: f64) -> (f64, f64) {
        let fi = values[i];
        self.others(i, x).fold((0.0, 0.0), |(s, b), (j, c, _)| {
            (s + c * (values[j] - fi), b + c)
        })
    }

    /// (j, c_j = lambda_j/(x − x_j), 1/(x − x_j)) for every node j but the anchor.
    fn others(&self, i: usize, x: f64) -> impl Iterator<Item = (usize, f64, f64)> + '_ {
        self.nodes
            .iter()
            .zip(&self.lambda)
            .enumerate()
            .filter(move |&(j, _)| j != i)
            .map(move |(j, (&xj, &lj))| {
                let delta = 1.0 / (x - xj);
                (j, lj * delta, delta)
            })
    }

    fn check(&self, values: &[f64], x: f64) -> Result<(), CollocationError> {
        if values.len() != self.nodes.len() {
            return Err(CollocationError::LengthMismatch {
                what: "values",
                expected: self.nodes.len(),
                actual: values.len(),
            });
        }
        if !x.is_finite() {
            return Err(CollocationError::NonFinitePoint { index: 0, value: x });
        }
        Ok(())
    }

    /// Value at `x` of the interpolant through `values` (one per node).
    ///
    /// # Errors
    ///
    /// [`CollocationError::LengthMismatch`] if `values` does not have one entry
    /// per node, [`CollocationError::NonFinitePoint`] if `x` is not finite.
    pub fn eval(&self, values: &[f64], x: f64) -> Result<f64, CollocationError> {
        self.check(values, x)?;
        let (i, h) = self.nearest(x);
        let (sum, b) = self.first_pass(values, i, x);
        Ok(values[i] + h * sum / (self.lambda[i] + h * b))
    }

    /// The Lagrange basis at `x` into `out` (one entry per node): the
    /// interpolant through any `values` is `Σ_j out[j] values[j]`, and the
    /// entries sum to one. Sampling many columns at the same points this way
    /// costs the divisions once per point.
    ///
    /// # Errors
    ///
    /// [`CollocationError::LengthMismatch`] (`what = "out"`) if `out` does not
    /// have one entry per node, [`CollocationError::NonFinitePoint`] if `x`
    /// is not finite.
    pub fn basis_into(&self, x: f64, out: &mut [f64]) -> Result<(), CollocationError> {
        if out.len() != self.nodes.len() {
            return Err(CollocationError::LengthMismatch {
                what: "out",
                expected: self.nodes.len(),
                actual: out.len(),
            });
        }
        if !x.is_finite() {
            return Err(CollocationError::NonFinitePoint { index: 0, value: x });
        }
        let (i, h) = self.nearest(x);
        // anchored at the nearest node: l_j = h c_j / (lambda_i + h B) for
        // j ≠ i, l_i = lambda_i / (lambda_i + h B), with no cancellation
        // (the nodes before and after i in plain loops, which vectorize)
        let mut b = 0.0;
        for range in [0..i, i + 1..self.nodes.len()] {
            let terms = out[range.clone()]
                .iter_mut()
                .zip(&self.nodes[range.clone()])
                .zip(&self.lambda[range.clone()]);
            for ((o, &xj), &lj) in terms {
                *o = lj / (x - xj);
            }
            b += out[range].iter().sum::<f64>();
        }
        let scale = h / (self.lambda[i] + h * b);
        for v in out.iter_mut() {
            *v *= scale;
        }
        out[i] = self.lambda[i] / (self.lambda[i] + h * b);
        Ok(())
    }

    /// Values at `x` of the interpolants through each of `columns` (one value
    /// per node each) into `out`: one pass over the nodes for all of them, so
    /// that sampling a trajectory's states and controls at a time costs one set
    /// of divisions, not one per column. Each value is that of [`Self::eval`]
    /// to rounding.
    ///
    /// # Errors
    ///
    /// As for [`Barycentric::eval`], for any column;
    /// [`CollocationError::LengthMismatch`] (`what = "out"`) if `out` does not
    /// have one entry per column.
    pub fn eval_columns(
        &self,
        columns: &[&[f64]],
        x: f64,
        out: &mut [f64],
    ) -> Result<(), CollocationError> {
        if out.len() != columns.len() {
            return Err(CollocationError::LengthMismatch {
                what: "out",
                expected: columns.len(),
                actual: out.len(),
            });
        }
        for c in columns {
            self.check(c, x)?;
        }
        let (i, h) = self.nearest(x);
        out.fill(0.0);
        let mut b = 0.0;
        for (j, c, _) in self.others(i, x) {
            b += c;
            for (acc, col) in out.iter_mut().zip(columns) {
                *acc += c * (col[j] - col[i]);
            }
        }
        let scale = h / (self.lambda[i] + h * b);
        for (acc, col) in out.iter_mut().zip(columns) {
            *acc = col[i] + scale * *acc;
        }
        Ok(())
    }

    /// Value, first and second derivative at `x` of the interpolant through
    /// `values` (one per node).
    ///
    /// # Errors
    ///
    /// As for [`Barycentric::eval`].
    pub fn eval_with_derivatives(
        &self,
        values: &[f64],
        x: f64,
    ) -> Result<(f64, f64, f64), CollocationError> {
        self.check(values, x)?;
        let (i, h) = self.nearest(x);
        // Successive divided differences at the anchor: q_i = p[x, x_i],
        // r_i = p[x, x, x_i], s_i = p[x, x, x, x_i]; each is the barycentric
        // interpolant (times h, so no cancellation) of the previous level's
        // divided differences at the other nodes.
        let fi = values[i];
        let (sum, b) = self.first_pass(values, i, x);
        let g = 1.0 / (self.lambda[i] + h * b);
        let q_i = g * sum;
        let p = fi + h * q_i;
        let q = |j: usize, delta: f64| (p - values[j]) * delta;
        let r_i = g * self
            .others(i, x)
            .map(|(j, c, d)| c * (q(j, d) - q_i))
            .sum::<f64>();
        let dp = q_i + h * r_i;
        let s_i = g * self
            .others(i, x)
            .map(|(j, c, d)| c * ((dp - q(j, d)) * d - r_i))
            .sum::<f64>();
        Ok((p, dp, 2.0 * (r_i + h * s_i)))
    }

    /// The interpolation matrix at `points`: row k holds the cardinal functions'
    /// `order`-th derivatives at `points[k]`, so `matrix * values` gives the
    /// interpolant's derivative of that order at every point. `order` 0 is the
    /// plain interpolation matrix; at the nodes themselves order 1 and 2 give
    /// the differentiation matrices D and D².
    ///
    /// # Errors
    ///
    /// [`CollocationError::DerivativeOrder`] for `order > 2`,
    /// [`CollocationError::NonFinitePoint`] naming the first non-finite point.
    pub fn matrix(&self, points: &[f64], order: usize) -> Result<DMatrix<f64>, CollocationError> {
        if order > 2 {
            return Err(CollocationError::DerivativeOrder { order, max: 2 });
        }
        if let Some((index, &value)) = points.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(CollocationError::NonFinitePoint { index, value });
        }
        let n = self.nodes.len();
        let mut m = DMatrix::zeros(points.len(), n);
        let mut rows = vec![0.0; 3 * n];
        for (k, &x) in points.iter().enumerate() {
            self.cardinal_row(x, order, &mut rows);
            m.row_mut(k)
                .copy_from_slice(&rows[order * n..(order + 1) * n]);
        }
        Ok(m)
    }

    /// Coefficient rows (as linear forms in the nodal values) of the same
    /// recursion as [`Barycentric::eval_with_derivatives`]: `rows` holds
    /// [value | first | second derivative], filled up to `order`.
    fn cardinal_row(&self, x: f64, order: usize, rows: &mut [f64]) {
        let n = self.nodes.len();
        let (i, h) = self.nearest(x);
        let (b, c2, c3) = self
            .others(i, x)
            .fold((0.0, 0.0, 0.0), |(b, c2, c3), (_, c, d)| {
                (b + c, c2 + c * d, c3 + c * d * d)
            });
        let g = 1.0 / (self.lambda[i] + h * b);
        // a: p; Q: q_i (stored in p1 first); R: r_i (in p2 first).
        let (a, rest) = rows.split_at_mut(n);
        let (q, p2) = rest.split_at_mut(n);
        a[i] = 0.0;
        q[i] = -b * g;
        for (j, c, _) in self.others(i, x) {
            a[j] = h * c * g;
            q[j] = c * g;
        }
        // Divide rather than multiply by g so that a_i is exactly 1 at a node.
        a[i] = self.lambda[i] / (self.lambda[i] + h * b);
        if order == 0 {
            return;
        }
        // R = g (C2 a − u − B Q) with u_j = c_j delta_j off the anchor.
        for j in 0..n {
            p2[j] = g * (c2 * a[j] - b * q[j]);
        }
        for (j, c, d) in self.others(i, x) {
            p2[j] -= g * c * d;
        }
        // p' = q_i + h r_i, written over Q.
        let p1 = q;
        for j in 0..n {
            p1[j] += h * p2[j];
        }
        if order == 1 {
            return;
        }
        // S = g (C2 P1 − C3 a + w − B R) with w_j = c_j delta_j² off the anchor;
        // p'' = 2 (r_i + h s_i), written over R.
        for j in 0..n {
            let s = g * (c2 * p1[j] - c3 * a[j] - b * p2[j]);
            p2[j] = 2.0 * (p2[j] + h * s);
        }
        for (j, c, d) in self.others(i, x) {
            p2[j] += 2.0 * h * g * c * d * d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    /// f = sum_k a_k P_k and its first two derivatives, by the recurrences
    /// P'_{k+1} = P'_{k-1} + (2k+1) P_k and P''_{k+1} = P''_{k-1} + (2k+1) P'_k.
    fn legendre_series(a: &[f64], x: f64) -> (f64, f64, f64) {
        let (mut f, mut df, mut ddf) = (0.0, 0.0, 0.0);
        let (mut p0, mut p1) = (1.0, x);
        let (mut d0, mut d1) = (0.0, 1.0);
        let (mut dd0, mut dd1) = (0.0, 0.0);
        for (k, &ak) in a.iter().enumerate() {
            f += ak * p0;
            df += ak * d0;
            ddf += ak * dd0;
            let kf = k as f64 + 1.0;
            let p2 = ((2.0 * kf + 1.0) * x * p1 - kf * p0) / (kf + 1.0);
            let d2 = d0 + (2.0 * kf + 1.0) * p1;
            let dd2 = dd0 + (2.0 * kf + 1.0) * d1;
            (p0, p1, d0, d1, dd0, dd1) = (p1, p2, d1, d2, dd1, dd2);
        }
        (f, df, ddf)
    }

    /// Seeded splitmix64 in [0, 1), so failures reproduce.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// (P_n(x), P_{n-1}(x)) by the textbook form of the recurrence, kept
    /// separate from the one the constructor uses.
    fn legendre_pair(n: usize, x: f64) -> (f64, f64) {
        let (mut p_prev, mut p) = (1.0, x);
        for k in 1..n {
            let kf = k as f64;
            let p_next = ((2.0 * kf + 1.0) * x * p - kf * p_prev) / (kf + 1.0);
            p_prev = p;
            p = p_next;
        }
        (p, p_prev)
    }

    fn config() -> Config {
        Config {
            cases: 64,
            rng_seed: RngSeed::Fixed(20_240_601),
            failure_persistence: None,
            ..Config::default()
        }
    }

    #[test]
    fn closed_form_nodes_and_weights() {
        let close = |got: &[f64], want: &[f64]| {
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(want) {
                assert_relative_eq!(g, w, epsilon = 1e-15, max_relative = 1e-15);
            }
        };
        let l1 = Lgl::new(1).unwrap();
        close(l1.nodes(), &[-1.0, 1.0]);
        close(l1.weights(), &[1.0, 1.0]);
        let l2 = Lgl::new(2).unwrap();
        close(l2.nodes(), &[-1.0, 0.0, 1.0]);
        close(l2.weights(), &[1.0 / 3.0, 4.0 / 3.0, 1.0 / 3.0]);
        let l3 = Lgl::new(3).unwrap();
        let a = (0.2_f64).sqrt();
        close(l3.nodes(), &[-1.0, -a, a, 1.0]);
        close(l3.weights(), &[1.0 / 6.0, 5.0 / 6.0, 5.0 / 6.0, 1.0 / 6.0]);
        let l4 = Lgl::new(4).unwrap();
        let b = (3.0_f64 / 7.0).sqrt();
        close(l4.nodes(), &[-1.0, -b, 0.0, b, 1.0]);
        close(
            l4.weights(),
            &[0.1, 49.0 / 90.0, 32.0 / 45.0, 49.0 / 90.0, 0.1],
        );
        let l5 = Lgl::new(5).unwrap();
        let s7 = 7.0_f64.sqrt();
        let (inner, outer) = (
            (1.0 / 3.0 - 2.0 * s7 / 21.0).sqrt(),
            (1.0 / 3.0 + 2.0 * s7 / 21.0).sqrt(),
        );
        close(l5.nodes(), &[-1.0, -outer, -inner, inner, outer, 1.0]);
        let (wi, wo) = ((14.0 + s7) / 30.0, (14.0 - s7) / 30.0);
        close(l5.weights(), &[1.0 / 15.0, wo, wi, wi, wo, 1.0 / 15.0]);
        // D for N = 2 is known exactly.
        let d = l2.differentiation_matrix();
        let want =
            DMatrix::from_row_slice(3, 3, &[-1.5, 2.0, -0.5, -0.5, 0.0, 0.5, 0.5, -2.0, 1.5]);
        assert!((d - want).amax() < 1e-15);
    }

    #[test]
    fn exact_symmetries() {
        for n in [1, 2, 3, 10, 25, 50, 101] {
            let lgl = Lgl::new(n).unwrap();
            let (x, w, d) = (lgl.nodes(), lgl.weights(), lgl.differentiation_matrix());
            assert_eq!((x[0], x[n]), (-1.0, 1.0));
            for j in 0..=n {
                assert_eq!(x[j], -x[n - j]);
                assert_eq!(w[j], w[n - j]);
                for k in 0..=n {
                    assert_eq!(d[(j, k)], -d[(n - j, n - k)]);
                }
            }
            assert!(
                x.windows(2).all(|p| p[0] < p[1]),
                "nodes ascending for N = {n}"
            );
            // Endpoint diagonal entries agree with the closed form -N(N+1)/4.
            let nf = n as f64;
            assert_relative_eq!(d[(0, 0)], -nf * (nf + 1.0) / 4.0, max_relative = 1e-12);
        }
    }

    #[test]
    fn degree_range_is_checked() {
        assert_eq!(
            Lgl::new(0).unwrap_err(),
            CollocationError::DegreeOutOfRange {
                n: 0,
                min: 1,
                max: Lgl::MAX_N
            }
        );
        assert!(matches!(
            Lgl::new(Lgl::MAX_N + 1),
            Err(CollocationError::DegreeOutOfRange { n, .. }) if n == Lgl::MAX_N + 1
        ));
    }

    #[test]
    fn interval_is_checked() {
        let lgl = Lgl::new(3).unwrap();
        // Too short for distinct node times at this magnitude.
        assert!(matches!(
            lgl.times(1e16, 1e16 + 4.0),
            Err(CollocationError::InvalidInterval { .. })
        ));
        assert!(matches!(
            lgl.interpolator(1e16, 1e16 + 4.0),
            Err(CollocationError::InvalidInterval { .. })
        ));
        for (t0, tf) in [
            (1.0, 1.0),
            (2.0, 1.0),
            (f64::NAN, 1.0),
            (0.0, f64::INFINITY),
            (-f64::MAX, f64::MAX),
        ] {
            let err = CollocationError::InvalidInterval { t0, tf };
            let same = |e: CollocationError| format!("{e}") == format!("{err}");
            assert!(same(lgl.times(t0, tf).unwrap_err()));
            assert!(same(lgl.differentiation_matrix_on(t0, tf).unwrap_err()));
            assert!(same(lgl.interpolator(t0, tf).unwrap_err()));
        }
    }

    #[test]
    fn physical_times_and_scaled_matrix() {
        let lgl = Lgl::new(7).unwrap();
        let (t0, tf) = (0.3, 2.9);
        let t = lgl.times(t0, tf).unwrap();
        assert_eq!((t[0], t[7]), (t0, tf));
        for (tj, xj) in t.iter().zip(lgl.nodes()) {
            assert_relative_eq!((2.0 * tj - tf - t0) / (tf - t0), xj, epsilon = 1e-15);
        }
        // D' differentiates sin exactly up to the interpolation error.
        let d = lgl.differentiation_matrix_on(t0, tf).unwrap();
        let f = nalgebra::DVector::from_iterator(8, t.iter().map(|t| (t * t * t) - 2.0 * t));
        let df = d * f;
        for (dfj, tj) in df.iter().zip(&t) {
            assert_relative_eq!(*dfj, 3.0 * tj * tj - 2.0, epsilon = 1e-12);
        }
    }

    #[test]
    fn quadrature_is_exact_to_degree_2n_minus_1_and_not_beyond() {
        for n in 1..=30 {
            let lgl = Lgl::new(n).unwrap();
            let quad = |k: usize, m: usize| -> f64 {
                lgl.nodes()
                    .iter()
                    .zip(lgl.weights())
                    .map(|(&x, w)| {
                        let pk = if k == 0 { 1.0 } else { legendre_pair(k, x).0 };
                        let pm = if m == 0 { 1.0 } else { legendre_pair(m, x).0 };
                        w * pk * pm
                    })
                    .sum()
            };
            for k in 0..=n {
                for m in 0..=(2 * n - 1 - k).min(n) {
                    let exact = if k == m {
                        2.0 / (2.0 * k as f64 + 1.0)
                    } else {
                        0.0
                    };
                    assert_relative_eq!(quad(k, m), exact, epsilon = 1e-14);
                }
            }
            // The LGL rule's first failure: sum w P_N^2 = 2/N instead of 2/(2N+1).
            assert_relative_eq!(quad(n, n), 2.0 / n as f64, max_relative = 1e-13);
        }
    }

    #[test]
    fn differentiates_monomials_exactly() {
        for n in 1..=16 {
            let lgl = Lgl::new(n).unwrap();
            let d = lgl.differentiation_matrix();
            for k in 0..=n {
                let f = nalgebra::DVector::from_iterator(
                    n + 1,
                    lgl.nodes().iter().map(|x| x.powi(k as i32)),
                );
                let df = d * f;
                for (dfj, xj) in df.iter().zip(lgl.nodes()) {
                    let exact = if k == 0 {
                        0.0
                    } else {
                        k as f64 * xj.powi(k as i32 - 1)
                    };
                    assert_relative_eq!(*dfj, exact, epsilon = 1e-12);
                }
            }
        }
    }

    #[test]
    fn newton_accuracy_at_large_n() {
        for n in [300, 1000, Lgl::MAX_N] {
            let lgl = Lgl::new(n).unwrap();
            let x = lgl.nodes();
            // The residual of (1 - x^2) P'_N / N = P_{N-1} - x P_N, divided by
            // its slope -(N+1) P_N, estimates each node's error.
            for &xj in &x[1..n] {
                let (p, p_prev) = legendre_pair(n, xj);
                let err = (p_prev - xj * p) / ((n as f64 + 1.0) * p);
                assert!(err.abs() < 1e-15, "N = {n}, x = {xj}: error {err}");
            }
            assert!(x.windows(2).all(|p| p[0] < p[1]));
            let sum: f64 = lgl.weights().iter().sum();
            assert!((sum - 2.0).abs() < 1e-13, "N = {n}: sum of weights {sum}");
        }
    }

    #[test]
    fn nodes_match_golub_welsch() {
        // Interior LGL nodes are the zeros of the Jacobi polynomial P^(1,1)_{N-1},
        // the eigenvalues of its symmetric Jacobi matrix.
        let n = 300;
        let m = n - 1;
        let mut jac = DMatrix::zeros(m, m);
        for k in 1..m {
            let kf = k as f64;
            let beta = (kf * (kf + 2.0) / ((2.0 * kf + 1.0) * (2.0 * kf + 3.0))).sqrt();
            jac[(k - 1, k)] = beta;
            jac[(k, k - 1)] = beta;
        }
        let mut eig: Vec<f64> = jac.symmetric_eigenvalues().iter().copied().collect();
        eig.sort_by(f64::total_cmp);
        let lgl = Lgl::new(n).unwrap();
        for (x, e) in lgl.nodes()[1..n].iter().zip(&eig) {
            assert!((x - e).abs() < 1e-13, "{x} vs {e}");
        }
    }

    #[test]
    fn interpolation_is_exact_at_nodes_and_gives_d_there() {
        let lgl = Lgl::new(12).unwrap();
        let interp = lgl.interpolator(-1.0, 1.0).unwrap();
        let x = interp.nodes();
        assert_eq!(x, lgl.nodes());
        let f: Vec<f64> = x.iter().map(|x| (3.0 * x).sin()).collect();
        for (j, &xj) in x.iter().enumerate() {
            assert_eq!(interp.eval(&f, xj).unwrap(), f[j]);
            assert_eq!(interp.eval_with_derivatives(&f, xj).unwrap().0, f[j]);
        }
        let m0 = interp.matrix(x, 0).unwrap();
        assert_eq!(m0, DMatrix::identity(13, 13));
        let m1 = interp.matrix(x, 1).unwrap();
        assert!((&m1 - lgl.differentiation_matrix()).amax() < 1e-12);
        let m2 = interp.matrix(x, 2).unwrap();
        let d = lgl.differentiation_matrix();
        assert!((&m2 - d * d).amax() < 1e-9 * (d * d).amax());
    }

    #[test]
    fn generic_nodes_reproduce_polynomials() {
        // Unordered, unevenly spaced nodes on [2, 5].
        let nodes = [3.1, 2.0, 4.4, 2.5, 5.0, 3.7];
        let interp = Barycentric::new(&nodes).unwrap();
        let poly = |t: f64| {
            (
                t.powi(5) - 3.0 * t.powi(3) + t - 7.0,
                5.0 * t.powi(4) - 9.0 * t * t + 1.0,
                20.0 * t.powi(3) - 18.0 * t,
            )
        };
        let f: Vec<f64> = nodes.iter().map(|&t| poly(t).0).collect();
        let mut rng = Rng(3);
        for _ in 0..200 {
            let t = 1.5 + 4.0 * rng.uniform();
            let (p, dp, ddp) = interp.eval_with_derivatives(&f, t).unwrap();
            let (e, de, dde) = poly(t);
            assert_relative_eq!(p, e, max_relative = 1e-12, epsilon = 1e-10);
            assert_relative_eq!(dp, de, max_relative = 1e-11, epsilon = 1e-9);
            assert_relative_eq!(ddp, dde, max_relative = 1e-10, epsilon = 1e-8);
            assert_relative_eq!(
                interp.eval(&f, t).unwrap(),
                p,
                max_relative = 1e-13,
                epsilon = 1e-12
            );
        }
        // A single node interpolates a constant.
        let one = Barycentric::new(&[0.7]).unwrap();
        assert_eq!(
            one.eval_with_derivatives(&[4.0], 3.0).unwrap(),
            (4.0, 0.0, 0.0)
        );
    }

    #[test]
    fn columns_are_evaluated_together_as_one_by_one() {
        let nodes = [3.1, 2.0, 4.4, 2.5, 5.0, 3.7];
        let interp = Barycentric::new(&nodes).unwrap();
        let cubic: Vec<f64> = nodes.iter().map(|&t| t * t * t - 2.0 * t).collect();
        let ones = vec![1.0; nodes.len()];
        let line: Vec<f64> = nodes.iter().map(|&t| 4.0 - t).collect();
        let columns = [&cubic[..], &ones[..], &line[..]];
        let mut out = [0.0; 3];
        let mut rng = Rng(5);
        // Random points, and the nodes themselves (h = 0) and points next to them.
        let points = (0..100)
            .map(|_| 1.5 + 4.0 * rng.uniform())
            .chain(nodes.iter().flat_map(|&t| [t, t + 1e-13]));
        for t in points {
            interp.eval_columns(&columns, t, &mut out).unwrap();
            // polynomials of degree < 6 are reproduced exactly: a cubic, a line,
            // and the constant (partition of unity)
            assert_relative_eq!(
                out[0],
                t * t * t - 2.0 * t,
                max_relative = 1e-12,
                epsilon = 1e-11
            );
            assert_relative_eq!(out[1], 1.0, epsilon = 1e-14);
            assert_relative_eq!(out[2], 4.0 - t, max_relative = 1e-13, epsilon = 1e-12);
            for (v, col) in out.iter().zip(columns) {
                assert_relative_eq!(
                    *v,
                    interp.eval(col, t).unwrap(),
                    max_relative = 1e-14,
                    epsilon = 1e-14
                );
            }
        }
        assert_eq!(
            interp
                .eval_columns(&columns, 3.0, &mut [0.0; 2])
                .unwrap_err(),
            CollocationError::LengthMismatch {
                what: "out",
                expected: 3,
                actual: 2
            }
        );
        assert_eq!(
            interp
                .eval_columns(&[&cubic[..], &[1.0]], 3.0, &mut out[..2])
                .unwrap_err(),
            CollocationError::LengthMismatch {
                what: "values",
                expected: 6,
                actual: 1
            }
        );
    }

    #[test]
    fn the_basis_sums_to_one_and_reproduces_polynomials() {
        // in any order, and in increasing order (the nearest node by bisection)
        for nodes in [
            [3.1, 2.0, 4.4, 2.5, 5.0, 3.7],
            [2.0, 2.5, 3.1, 3.7, 4.4, 5.0],
        ] {
            basis_sums_to_one_and_reproduces_polynomials(nodes);
        }
    }

    #[test]
    fn the_nearest_node_by_bisection_is_the_nearest() {
        let nodes = [2.0, 2.5, 3.1, 3.7, 4.4, 5.0];
        let interp = Barycentric::new(&nodes).unwrap();
        assert!(interp.ascending);
        let mut rng = Rng(4);
        // random points, beyond both ends, and the midpoints (ties: the lower)
        let points = (0..200)
            .map(|_| 1.0 + 5.0 * rng.uniform())
            .chain(nodes.windows(2).map(|w| 0.5 * (w[0] + w[1])))
            .chain(nodes);
        for x in points {
            let brute = (0..nodes.len())
                .min_by(|&a, &b| (x - nodes[a]).abs().total_cmp(&(x - nodes[b]).abs()))
                .unwrap();
            assert_eq!(interp.nearest(x).0, brute, "x = {x}");
        }
        assert!(!Barycentric::new(&[3.1, 2.0, 4.4]).unwrap().ascending);
    }

    fn basis_sums_to_one_and_reproduces_polynomials(nodes: [f64; 6]) {
        let interp = Barycentric::new(&nodes).unwrap();
        let quintic: Vec<f64> = nodes
            .iter()
            .map(|&t| t.powi(5) - 3.0 * t * t + 1.0)
            .collect();
        let mut l = [0.0; 6];
        let mut rng = Rng(9);
        let points = (0..100)
            .map(|_| 1.5 + 4.0 * rng.uniform())
            .chain(nodes.iter().flat_map(|&t| [t, t - 1e-12]));
        for t in points {
            interp.basis_into(t, &mut l).unwrap();
            assert_relative_eq!(l.iter().sum::<f64>(), 1.0, epsilon = 1e-13);
            let p: f64 = l.iter().zip(&quintic).map(|(a, b)| a * b).sum();
            assert_relative_eq!(
                p,
                t.powi(5) - 3.0 * t * t + 1.0,
                max_relative = 1e-12,
                epsilon = 1e-10
            );
            assert_relative_eq!(
                p,
                interp.eval(&quintic, t).unwrap(),
                max_relative = 1e-12,
                epsilon = 1e-10
            );
        }
        // at a node, the basis is that node's unit vector
        interp.basis_into(nodes[2], &mut l).unwrap();
        assert_eq!(l, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        interp.basis_into(nodes[5], &mut l).unwrap();
        assert_eq!(l, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(matches!(
            interp.basis_into(3.0, &mut [0.0; 5]),
            Err(CollocationError::LengthMismatch {
                what: "out",
                expected: 6,
                actual: 5
            })
        ));
        assert!(matches!(
            interp.basis_into(f64::NAN, &mut l),
            Err(CollocationError::NonFinitePoint { .. })
        ));
    }

    #[test]
    fn derivatives_stay_accurate_next_to_a_node() {
        let lgl = Lgl::new(20).unwrap();
        let interp = lgl.interpolator(0.0, 10.0).unwrap();
        let a: Vec<f64> = (0..=20).map(|k| 1.0 / (k as f64 + 1.0)).collect();
        let map = |t: f64| (2.0 * t - 10.0) / 10.0;
        let t = lgl.times(0.0, 10.0).unwrap();
        let f: Vec<f64> = t.iter().map(|&t| legendre_series(&a, map(t)).0).collect();
        for h in [1e-15, 1e-12, 1e-9, -1e-10] {
            let x = t[5] + h;
            let (p, dp, ddp) = interp.eval_with_derivatives(&f, x).unwrap();
            let (e, de, dde) = legendre_series(&a, map(x));
            assert_relative_eq!(p, e, epsilon = 1e-13);
            assert_relative_eq!(dp, de * 0.2, epsilon = 1e-12);
            assert_relative_eq!(ddp, dde * 0.04, epsilon = 1e-10);
        }
    }

    #[test]
    fn errors_decay_spectrally_for_a_smooth_function() {
        // f = 1/(1 + 4 t^2) is analytic in a Bernstein ellipse of parameter
        // rho = (1 + sqrt 5)/2, so interpolation and differentiation errors
        // fall like rho^-N.
        let f = |t: f64| 1.0 / (1.0 + 4.0 * t * t);
        let df = |t: f64| -8.0 * t / (1.0 + 4.0 * t * t).powi(2);
        let rho = 0.5 * (1.0 + 5.0_f64.sqrt());
        let samples: Vec<f64> = (0..=200).map(|k| -1.0 + k as f64 / 100.0).collect();
        let mut previous = f64::INFINITY;
        for n in [8, 16, 32, 64] {
            let lgl = Lgl::new(n).unwrap();
            let interp = lgl.interpolator(-1.0, 1.0).unwrap();
            let fv: Vec<f64> = lgl.nodes().iter().map(|&t| f(t)).collect();
            let err = samples
                .iter()
                .map(|&t| (interp.eval(&fv, t).unwrap() - f(t)).abs())
                .fold(0.0, f64::max);
            let d_err = (lgl.differentiation_matrix() * nalgebra::DVector::from_column_slice(&fv))
                .iter()
                .zip(lgl.nodes())
                .map(|(d, &t)| (d - df(t)).abs())
                .fold(0.0, f64::max);
            assert!(err < 10.0 * rho.powi(-(n as i32)) + 1e-15, "N = {n}: {err}");
            assert!(
                d_err < 10.0 * (n * n) as f64 * rho.powi(-(n as i32)) + 1e-12,
                "N = {n}: {d_err}"
            );
            assert!(err < previous);
            previous = err;
        }
    }

    #[test]
    fn bad_interpolation_input_is_rejected() {
        assert_eq!(
            Barycentric::new(&[]).unwrap_err(),
            CollocationError::NoNodes
        );
        assert_eq!(
            Barycentric::new(&[0.0, f64::NAN]).unwrap_err().to_string(),
            "interpolation node 1 is not finite (NaN)"
        );
        assert_eq!(
            Barycentric::new(&[0.0, 1.0, 0.5, 1.0]).unwrap_err(),
            CollocationError::DuplicateNodes {
                first: 1,
                second: 3,
                value: 1.0
            }
        );
        let interp = Barycentric::new(&[0.0, 1.0]).unwrap();
        assert_eq!(
            interp.eval(&[1.0], 0.5).unwrap_err(),
            CollocationError::LengthMismatch {
                what: "values",
                expected: 2,
                actual: 1
            }
        );
        assert!(matches!(
            interp.eval_with_derivatives(&[1.0, 2.0], f64::INFINITY),
            Err(CollocationError::NonFinitePoint { .. })
        ));
        assert_eq!(
            interp.matrix(&[0.0, 0.5], 3).unwrap_err(),
            CollocationError::DerivativeOrder { order: 3, max: 2 }
        );
        assert!(matches!(
            interp.matrix(&[0.0, f64::NAN], 0),
            Err(CollocationError::NonFinitePoint { index: 1, .. })
        ));
    }

    proptest! {
        #![proptest_config(config())]

        #[test]
        fn d_and_interpolation_are_exact_for_degree_n(
            n in 1usize..=40,
            coeffs in proptest::collection::vec(-1.0f64..1.0, 41),
            points in proptest::collection::vec(-1.0f64..1.0, 8),
        ) {
            let lgl = Lgl::new(n).unwrap();
            let a = &coeffs[..=n];
            let f: Vec<f64> = lgl.nodes().iter().map(|&x| legendre_series(a, x).0).collect();
            let df = lgl.differentiation_matrix() * nalgebra::DVector::from_column_slice(&f);
            let scale = (n * n) as f64;
            for (dfj, &xj) in df.iter().zip(lgl.nodes()) {
                let exact = legendre_series(a, xj).1;
                prop_assert!((dfj - exact).abs() < 1e-13 * scale * (1.0 + exact.abs()), "{dfj} vs {exact}");
            }
            let interp = lgl.interpolator(-1.0, 1.0).unwrap();
            let mats: Vec<DMatrix<f64>> = (0..3).map(|k| interp.matrix(&points, k).unwrap()).collect();
            let fv = nalgebra::DVector::from_column_slice(&f);
            for (k, &x) in points.iter().enumerate() {
                let (p, dp, ddp) = interp.eval_with_derivatives(&f, x).unwrap();
                let (e, de, dde) = legendre_series(a, x);
                prop_assert!((p - e).abs() < 1e-13 * n as f64);
                prop_assert!((dp - de).abs() < 1e-13 * scale * (1.0 + de.abs()));
                prop_assert!((ddp - dde).abs() < 1e-13 * scale * scale * (1.0 + dde.abs()));
                for (order, want) in [p, dp, ddp].into_iter().enumerate() {
                    let got = (mats[order].row(k) * &fv)[0];
                    prop_assert!((got - want).abs() < 1e-12 * scale.powi(order as i32) * (1.0 + want.abs()));
                }
            }
        }
    }
}

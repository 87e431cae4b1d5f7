//! The nonlinear program `min f(x) s.t. c_E(x) = 0, c_I(x) <= 0, lb <= x <= ub`.
//!
//! [`NlpProblem`] is the interface every transcription (and the Python callback
//! layer) implements. Values are written into caller-owned buffers; the sparsity
//! patterns of the Jacobians (and, optionally, of the Lagrangian Hessian) are
//! declared once and stay fixed for the whole solve, so the solver can build its
//! QP structure once and only refill numbers.
//!
//! Sign conventions (used by the solver's multipliers and by
//! [`NlpProblem::hessian_values`]):
//!
//! ```text
//! L(x, lambda, mu, z_L, z_U) = f(x) + lambda^T c_E(x) + mu^T c_I(x)
//!                              + z_U^T (x - ub) + z_L^T (lb - x)
//! with mu >= 0, z_L >= 0, z_U >= 0, so that at a KKT point
//! grad f + J_E^T lambda + J_I^T mu - z_L + z_U = 0.
//! ```

use serde::{Deserialize, Serialize};

/// Dimensions of a nonlinear program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Dims {
    /// Number of variables `n`.
    pub n: usize,
    /// Number of equality constraints `c_E(x) = 0`.
    pub m_eq: usize,
    /// Number of inequality constraints `c_I(x) <= 0`.
    pub m_ineq: usize,
}

impl Dims {
    /// Dimensions `(n, m_eq, m_ineq)`.
    pub const fn new(n: usize, m_eq: usize, m_ineq: usize) -> Self {
        Self { n, m_eq, m_ineq }
    }
}

/// A fixed sparsity pattern as triplet coordinates `(rows[k], cols[k])`.
///
/// The k-th value written by the matching `*_values` callback belongs to entry
/// `(rows[k], cols[k])`. Duplicate coordinates are allowed; their values are
/// summed. The solver checks every index against the problem dimensions before
/// it starts (an out-of-range index is [`super::Status::InvalidProblem`]).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Pattern {
    rows: Vec<usize>,
    cols: Vec<usize>,
}

impl Pattern {
    /// A pattern from row and column index lists (checked against the problem
    /// by the solver, not here: the lists may have different lengths, which the
    /// solver reports as an invalid problem).
    pub fn new(rows: Vec<usize>, cols: Vec<usize>) -> Self {
        Self { rows, cols }
    }

    /// The empty pattern (no entries).
    pub fn empty() -> Self {
        Self::default()
    }

    /// All entries of an `nrows x ncols` matrix in row-major order, so that a
    /// dense row-major buffer is a valid value array.
    pub fn dense(nrows: usize, ncols: usize) -> Self {
        let mut rows = Vec::with_capacity(nrows * ncols);
        let mut cols = Vec::with_capacity(nrows * ncols);
        for i in 0..nrows {
            for j in 0..ncols {
                rows.push(i);
                cols.push(j);
            }
        }
        Self { rows, cols }
    }

    /// The lower triangle (`row >= col`) of an `n x n` matrix, row by row:
    /// `(0,0), (1,0), (1,1), (2,0), ...`.
    pub fn dense_lower(n: usize) -> Self {
        let mut rows = Vec::with_capacity(n * (n + 1) / 2);
        let mut cols = Vec::with_capacity(n * (n + 1) / 2);
        for i in 0..n {
            for j in 0..=i {
                rows.push(i);
                cols.push(j);
            }
        }
        Self { rows, cols }
    }

    /// Number of entries (triplets, duplicates counted).
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// `true` if the pattern has no entries.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Row indices.
    pub fn rows(&self) -> &[usize] {
        &self.rows
    }

    /// Column indices.
    pub fn cols(&self) -> &[usize] {
        &self.cols
    }

    /// Checks lengths and index ranges; `what` names the field in the message.
    pub(crate) fn validate(
        &self,
        nrows: usize,
        ncols: usize,
        lower: bool,
        what: &str,
    ) -> Result<(), String> {
        if self.rows.len() != self.cols.len() {
            return Err(format!(
                "{what}: {} row indices but {} column indices",
                self.rows.len(),
                self.cols.len()
            ));
        }
        for (k, (&i, &j)) in self.rows.iter().zip(&self.cols).enumerate() {
            if i >= nrows || j >= ncols {
                return Err(format!(
                    "{what}: entry {k} at ({i}, {j}) is outside the {nrows} x {ncols} matrix"
                ));
            }
            if lower && j > i {
                return Err(format!(
                    "{what}: entry {k} at ({i}, {j}) is above the diagonal (lower triangle expected)"
                ));
            }
        }
        Ok(())
    }
}

/// Why a user evaluation did not produce numbers.
///
/// Non-finite numbers (NaN, ±inf) are *not* errors: the solver detects them
/// and backtracks. An [`EvalError::Abort`] stops the solve at once with
/// [`super::Status::UserAbort`] and the best iterate found so far; a binding
/// can keep the original exception on its side and re-raise it unchanged.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The user asked the solver to stop (for example, a Python callback raised).
    #[error("evaluation aborted: {0}")]
    Abort(String),
    /// The callback is not implemented by this problem (for example an exact
    /// Hessian requested from a problem that only has first derivatives).
    #[error("evaluation not supported: {0}")]
    Unsupported(&'static str),
}

/// A nonlinear program `min f(x) s.t. c_E(x) = 0, c_I(x) <= 0, lb <= x <= ub`.
///
/// All callbacks write into buffers of the declared sizes and must not
/// allocate per call to keep the solver allocation-free in its iterations.
/// Constraints and Jacobians are evaluated at the same `x` in sequence
/// (`constraints` then `jacobian_values`), so an implementation may cache
/// shared work keyed on `x`.
pub trait NlpProblem {
    /// Problem dimensions; must not change during a solve.
    fn dims(&self) -> Dims;

    /// Writes variable bounds (`-inf`/`+inf` for none). Default: unbounded.
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(f64::NEG_INFINITY);
        ub.fill(f64::INFINITY);
    }

    /// Objective value `f(x)`.
    ///
    /// # Errors
    /// [`EvalError::Abort`] stops the solver.
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError>;

    /// Objective gradient into `g` (length `n`).
    ///
    /// # Errors
    /// [`EvalError::Abort`] stops the solver.
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError>;

    /// Constraint values: `c_eq` (length `m_eq`, target 0) and `c_ineq`
    /// (length `m_ineq`, feasible when `<= 0`).
    ///
    /// # Errors
    /// [`EvalError::Abort`] stops the solver.
    fn constraints(
        &mut self,
        x: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError>;

    /// Sparsity of the Jacobians `(J_E, J_I)`, as triplets. Default: dense,
    /// row-major ([`Pattern::dense`]).
    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        let d = self.dims();
        (Pattern::dense(d.m_eq, d.n), Pattern::dense(d.m_ineq, d.n))
    }

    /// Jacobian values in the order of [`NlpProblem::jacobian_pattern`].
    ///
    /// # Errors
    /// [`EvalError::Abort`] stops the solver.
    fn jacobian_values(
        &mut self,
        x: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError>;

    /// Lower-triangle sparsity of the Lagrangian Hessian, or `None` if the
    /// problem provides no second derivatives (the default).
    fn hessian_pattern(&self) -> Option<Pattern> {
        None
    }

    /// What [`HessianMode::Auto`](super::HessianMode::Auto) uses when the
    /// problem provides a Hessian: problems whose Newton steps are cheap and
    /// reliable from anywhere say [`HessianMode::Exact`](super::HessianMode::Exact),
    /// those whose Newton steps pay off near a solution
    /// [`HessianMode::Hybrid`](super::HessianMode::Hybrid). Default
    /// [`HessianMode::Bfgs`](super::HessianMode::Bfgs) (damped BFGS).
    fn preferred_hessian(&self) -> super::HessianMode {
        super::HessianMode::Bfgs
    }

    /// Values of the lower triangle of
    /// `obj_factor * ∇²f + Σ lambda_eq_i ∇²c_E,i + Σ lambda_ineq_i ∇²c_I,i`
    /// in the order of [`NlpProblem::hessian_pattern`].
    ///
    /// # Errors
    /// [`EvalError::Unsupported`] by default; [`EvalError::Abort`] stops the solver.
    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let _ = (x, obj_factor, lambda_eq, lambda_ineq, out);
        Err(EvalError::Unsupported("hessian_values"))
    }
}

type ScalarFn<'a> = Box<dyn FnMut(&[f64]) -> Result<f64, EvalError> + Send + 'a>;
type VectorFn<'a> = Box<dyn FnMut(&[f64], &mut [f64]) -> Result<(), EvalError> + Send + 'a>;
type HessFn<'a> =
    Box<dyn FnMut(&[f64], f64, &[f64], &[f64], &mut [f64]) -> Result<(), EvalError> + Send + 'a>;

/// A dense problem given by closures (tests, small problems, Python callbacks).
///
/// Jacobians are dense row-major `m x n`; the Hessian, if given, is the dense
/// lower triangle row by row ([`Pattern::dense_lower`]). Missing derivatives are
/// approximated by central differences with step `h_j = eps^(1/3) max(1, |x_j|)`
/// (error `O(h^2)`, about 1e-10 relative for smooth functions of unit scale),
/// costing `2n` function evaluations per gradient or Jacobian. Every
/// difference point lies within the bounds: next to a bound the formula is the
/// one-sided `(∓3 f(x) ± 4 f(x ± h) ∓ f(x ± 2h)) / 2h` of the same order (and
/// `h` at most a quarter of the interval), so a function defined only on the
/// box is never evaluated outside it.
///
/// # Example
/// ```
/// use vmc_core::nlp::{DenseProblem, SqpSolver, SqpSettings, Status};
/// // min (x0 - 1)^2 + (x1 - 2)^2  s.t.  x0 + x1 = 1
/// let mut p = DenseProblem::new(2, |x: &[f64]| Ok((x[0] - 1.0).powi(2) + (x[1] - 2.0).powi(2)))
///     .with_eq(1, |x: &[f64], c: &mut [f64]| { c[0] = x[0] + x[1] - 1.0; Ok(()) });
/// let mut solver = SqpSolver::new(SqpSettings::default());
/// let r = solver.solve(&mut p, &[0.0, 0.0]);
/// assert_eq!(r.status, Status::Solved);
/// assert!((r.x[0] - 0.0).abs() < 1e-6 && (r.x[1] - 1.0).abs() < 1e-6);
/// ```
pub struct DenseProblem<'a> {
    n: usize,
    m_eq: usize,
    m_ineq: usize,
    lb: Vec<f64>,
    ub: Vec<f64>,
    f: ScalarFn<'a>,
    grad: Option<VectorFn<'a>>,
    c_eq: Option<VectorFn<'a>>,
    jac_eq: Option<VectorFn<'a>>,
    c_ineq: Option<VectorFn<'a>>,
    jac_ineq: Option<VectorFn<'a>>,
    hess: Option<HessFn<'a>>,
    work_x: Vec<f64>,
    work_c: Vec<f64>,
    work_c2: Vec<f64>,
    work_c0: Vec<f64>,
    /// The last objective value and its point (the base of one-sided differences).
    last_f: Option<(Vec<f64>, f64)>,
}

impl<'a> DenseProblem<'a> {
    /// An unconstrained problem in `n` variables with objective `f`.
    pub fn new(n: usize, f: impl FnMut(&[f64]) -> Result<f64, EvalError> + Send + 'a) -> Self {
        Self {
            n,
            m_eq: 0,
            m_ineq: 0,
            lb: vec![f64::NEG_INFINITY; n],
            ub: vec![f64::INFINITY; n],
            f: Box::new(f),
            grad: None,
            c_eq: None,
            jac_eq: None,
            c_ineq: None,
            jac_ineq: None,
            hess: None,
            work_x: vec![0.0; n],
            work_c: Vec::new(),
            work_c2: Vec::new(),
            work_c0: Vec::new(),
            last_f: None,
        }
    }

    /// Sets the objective gradient (otherwise central differences).
    pub fn with_gradient(
        mut self,
        g: impl FnMut(&[f64], &mut [f64]) -> Result<(), EvalError> + Send + 'a,
    ) -> Self {
        self.grad = Some(Box::new(g));
        self
    }

    /// Sets the bounds (vectors of length `n`; checked by the solver).
    pub fn with_bounds(mut self, lb: Vec<f64>, ub: Vec<f64>) -> Self {
        self.lb = lb;
        self.ub = ub;
        self
    }

    /// Sets `m` equality constraints `c(x) = 0`.
    pub fn with_eq(
        mut self,
        m: usize,
        c: impl FnMut(&[f64], &mut [f64]) -> Result<(), EvalError> + Send + 'a,
    ) -> Self {
        self.m_eq = m;
        self.c_eq = Some(Box::new(c));
        self.resize_work();
        self
    }

    /// Sets the dense row-major Jacobian of the equalities.
    pub fn with_eq_jacobian(
        mut self,
        j: impl FnMut(&[f64], &mut [f64]) -> Result<(), EvalError> + Send + 'a,
    ) -> Self {
        self.jac_eq = Some(Box::new(j));
        self
    }

    /// Sets `m` inequality constraints `c(x) <= 0`.
    pub fn with_ineq(
        mut self,
        m: usize,
        c: impl FnMut(&[f64], &mut [f64]) -> Result<(), EvalError> + Send + 'a,
    ) -> Self {
        self.m_ineq = m;
        self.c_ineq = Some(Box::new(c));
        self.resize_work();
        self
    }

    /// Sets the dense row-major Jacobian of the inequalities.
    pub fn with_ineq_jacobian(
        mut self,
        j: impl FnMut(&[f64], &mut [f64]) -> Result<(), EvalError> + Send + 'a,
    ) -> Self {
        self.jac_ineq = Some(Box::new(j));
        self
    }

    /// Sets the Lagrangian Hessian callback
    /// `(x, obj_factor, lambda_eq, lambda_ineq, lower_triangle_out)`.
    pub fn with_hessian(
        mut self,
        h: impl FnMut(&[f64], f64, &[f64], &[f64], &mut [f64]) -> Result<(), EvalError> + Send + 'a,
    ) -> Self {
        self.hess = Some(Box::new(h));
        self
    }

    fn resize_work(&mut self) {
        let m = self.m_eq.max(self.m_ineq);
        self.work_c.resize(m, 0.0);
        self.work_c2.resize(m, 0.0);
        self.work_c0.resize(m, 0.0);
    }
}

fn fd_step(x: f64) -> f64 {
    f64::EPSILON.cbrt() * x.abs().max(1.0)
}

/// Where the difference points of one variable go, with the step `h`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stencil {
    /// `x ± h`, both within the bounds.
    Central(f64),
    /// `x + h, x + 2h` (next to the lower bound) or, with `h < 0`, `x - |h|, x - 2|h|`.
    OneSided(f64),
    /// `lb = ub`: the variable cannot move, its derivative is not needed.
    Fixed,
}

/// The stencil for `x` in `[lb, ub]`: central where it fits, else one-sided
/// away from the nearer bound; `h` is at most a quarter of the interval, so
/// one of the two always fits.
fn stencil(x: f64, lb: f64, ub: f64) -> Stencil {
    let width = ub - lb;
    if width <= 0.0 {
        return Stencil::Fixed;
    }
    let h = fd_step(x).min(0.25 * width);
    if x - h >= lb && x + h <= ub {
        Stencil::Central(h)
    } else if x + 2.0 * h <= ub {
        Stencil::OneSided(h)
    } else {
        Stencil::OneSided(-h)
    }
}

/// Bound `j` of a list that may be too short (the solver reports that; no panic here).
fn side(b: &[f64], j: usize, none: f64) -> f64 {
    b.get(j).copied().unwrap_or(none)
}

/// The derivative from the values at the stencil's points (`f0` at `x`,
/// needed by one-sided stencils only).
fn difference(st: Stencil, f0: f64, f1: f64, f2: f64) -> f64 {
    match st {
        // f1 = f(x + h), f2 = f(x - h)
        Stencil::Central(h) => (f1 - f2) / (2.0 * h),
        // f1 = f(x + h), f2 = f(x + 2h), h of either sign
        Stencil::OneSided(h) => (-3.0 * f0 + 4.0 * f1 - f2) / (2.0 * h),
        Stencil::Fixed => 0.0,
    }
}

/// The two difference points of a stencil (the second is unused when fixed).
fn points(st: Stencil, x: f64) -> (f64, f64) {
    match st {
        Stencil::Central(h) => (x + h, x - h),
        Stencil::OneSided(h) => (x + h, x + 2.0 * h),
        Stencil::Fixed => (x, x),
    }
}

/// Difference Jacobian (row-major `m x n`) of `c` at `x` within `[lb, ub]`;
/// `c0` holds `c(x)` when `c0_known`, else it is evaluated if a stencil needs it.
#[allow(clippy::too_many_arguments)]
fn difference_jacobian(
    c: &mut VectorFn<'_>,
    x: &[f64],
    (lb, ub): (&[f64], &[f64]),
    m: usize,
    work_x: &mut [f64],
    (c0, c0_known): (&mut [f64], bool),
    cp: &mut [f64],
    cm: &mut [f64],
    out: &mut [f64],
) -> Result<(), EvalError> {
    let n = x.len();
    let mut have_c0 = c0_known;
    work_x.copy_from_slice(x);
    for j in 0..n {
        let st = stencil(
            x[j],
            side(lb, j, f64::NEG_INFINITY),
            side(ub, j, f64::INFINITY),
        );
        if st == Stencil::Fixed {
            for i in 0..m {
                out[i * n + j] = 0.0;
            }
            continue;
        }
        if matches!(st, Stencil::OneSided(_)) && !have_c0 {
            c(x, &mut c0[..m])?;
            have_c0 = true;
        }
        let (p1, p2) = points(st, x[j]);
        work_x[j] = p1;
        c(work_x, &mut cp[..m])?;
        work_x[j] = p2;
        c(work_x, &mut cm[..m])?;
        work_x[j] = x[j];
        for i in 0..m {
            out[i * n + j] = difference(st, c0[i], cp[i], cm[i]);
        }
    }
    Ok(())
}

impl NlpProblem for DenseProblem<'_> {
    fn dims(&self) -> Dims {
        Dims::new(self.n, self.m_eq, self.m_ineq)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        // Length mismatches are reported by the solver's validation; copy what fits.
        for (d, s) in lb
            .iter_mut()
            .zip(self.lb.iter().chain(std::iter::repeat(&f64::NAN)))
        {
            *d = *s;
        }
        for (d, s) in ub
            .iter_mut()
            .zip(self.ub.iter().chain(std::iter::repeat(&f64::NAN)))
        {
            *d = *s;
        }
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let v = (self.f)(x)?;
        if self.grad.is_none() {
            match self.last_f.as_mut() {
                Some((lx, lf)) if lx.len() == x.len() => {
                    lx.copy_from_slice(x);
                    *lf = v;
                }
                _ => self.last_f = Some((x.to_vec(), v)),
            }
        }
        Ok(v)
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        if let Some(grad) = self.grad.as_mut() {
            return grad(x, g);
        }
        let mut f0 = match &self.last_f {
            Some((lx, lf)) if lx.as_slice() == x => Some(*lf),
            _ => None,
        };
        self.work_x.copy_from_slice(x);
        for j in 0..self.n {
            let st = stencil(
                x[j],
                side(&self.lb, j, f64::NEG_INFINITY),
                side(&self.ub, j, f64::INFINITY),
            );
            if st == Stencil::Fixed {
                g[j] = 0.0;
                continue;
            }
            let base = match (st, f0) {
                (Stencil::OneSided(_), None) => {
                    let v = (self.f)(x)?;
                    f0 = Some(v);
                    v
                }
                (_, v) => v.unwrap_or(f64::NAN),
            };
            let (p1, p2) = points(st, x[j]);
            self.work_x[j] = p1;
            let f1 = (self.f)(&self.work_x)?;
            self.work_x[j] = p2;
            let f2 = (self.f)(&self.work_x)?;
            self.work_x[j] = x[j];
            g[j] = difference(st, base, f1, f2);
        }
        Ok(())
    }

    fn constraints(
        &mut self,
        x: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        if let Some(c) = self.c_eq.as_mut() {
            c(x, c_eq)?;
        }
        if let Some(c) = self.c_ineq.as_mut() {
            c(x, c_ineq)?;
        }
        Ok(())
    }

    fn jacobian_values(
        &mut self,
        x: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let bounds = (self.lb.as_slice(), self.ub.as_slice());
        if self.m_eq > 0 {
            if let Some(j) = self.jac_eq.as_mut() {
                j(x, jac_eq)?;
            } else if let Some(c) = self.c_eq.as_mut() {
                difference_jacobian(
                    c,
                    x,
                    bounds,
                    self.m_eq,
                    &mut self.work_x,
                    (&mut self.work_c0, false),
                    &mut self.work_c,
                    &mut self.work_c2,
                    jac_eq,
                )?;
            }
        }
        if self.m_ineq > 0 {
            if let Some(j) = self.jac_ineq.as_mut() {
                j(x, jac_ineq)?;
            } else if let Some(c) = self.c_ineq.as_mut() {
                difference_jacobian(
                    c,
                    x,
                    bounds,
                    self.m_ineq,
                    &mut self.work_x,
                    (&mut self.work_c0, false),
                    &mut self.work_c,
                    &mut self.work_c2,
                    jac_ineq,
                )?;
            }
        }
        Ok(())
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        self.hess.as_ref().map(|_| Pattern::dense_lower(self.n))
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        match self.hess.as_mut() {
            Some(h) => h(x, obj_factor, lambda_eq, lambda_ineq, out),
            None => Err(EvalError::Unsupported("hessian_values")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// `f = exp(x0) + x0 x1^3` and its gradient; the closure records the
    /// largest distance outside `[lb, ub]` of any point it was called at.
    fn recorded(lb: [f64; 2], ub: [f64; 2]) -> (DenseProblem<'static>, Arc<Mutex<f64>>) {
        let outside = Arc::new(Mutex::new(0.0f64));
        let o = outside.clone();
        let f = move |x: &[f64]| {
            let mut w = o.lock().unwrap();
            for j in 0..2 {
                *w = w.max(lb[j] - x[j]).max(x[j] - ub[j]);
            }
            Ok(x[0].exp() + x[0] * x[1].powi(3))
        };
        let p = DenseProblem::new(2, f).with_bounds(lb.to_vec(), ub.to_vec());
        (p, outside)
    }

    fn exact(x: &[f64]) -> [f64; 2] {
        [x[0].exp() + x[1].powi(3), 3.0 * x[0] * x[1] * x[1]]
    }

    #[test]
    fn differences_stay_in_the_box_and_keep_their_order() {
        // at each bound, next to it, inside, and in an interval narrower than the step
        let cases: [([f64; 2], [f64; 2], [f64; 2]); 5] = [
            ([0.0, 1.0], [2.0, 3.0], [0.0, 1.0]),
            ([0.0, 1.0], [2.0, 3.0], [2.0, 3.0]),
            ([0.0, 1.0], [2.0, 3.0], [1e-7, 3.0 - 1e-7]),
            ([0.0, 1.0], [2.0, 3.0], [1.0, 2.0]),
            ([0.5, 1.0], [0.5 + 1e-7, 3.0], [0.5, 1.5]),
        ];
        for (lb, ub, x) in cases {
            let (mut p, outside) = recorded(lb, ub);
            let _ = p.objective(&x).unwrap();
            let mut g = [0.0; 2];
            p.gradient(&x, &mut g).unwrap();
            assert_eq!(
                *outside.lock().unwrap(),
                0.0,
                "evaluated outside at x = {x:?}"
            );
            let e = exact(&x);
            let f = x[0].exp() + x[0] * x[1].powi(3);
            for (j, (&gj, &ej)) in g.iter().zip(&e).enumerate() {
                // truncation O(h^2) (about 1e-10 at h = eps^(1/3)) plus the
                // rounding error of the values, 8 eps |f| / h where h is cut
                // to a quarter of a narrow interval
                let h = (f64::EPSILON.cbrt() * x[j].abs().max(1.0)).min(0.25 * (ub[j] - lb[j]));
                let tol = 1e-8 * ej.abs().max(1.0) + 8.0 * f64::EPSILON * f.abs().max(1.0) / h;
                assert!((gj - ej).abs() <= tol, "x = {x:?}: g[{j}] = {gj} vs {ej}");
            }
        }
    }

    #[test]
    fn one_sided_differences_evaluate_the_base_point_when_not_cached() {
        let (mut p, outside) = recorded([0.0, 1.0], [2.0, 3.0]);
        let x = [0.0, 3.0];
        let mut g = [0.0; 2];
        p.gradient(&x, &mut g).unwrap();
        assert_eq!(*outside.lock().unwrap(), 0.0);
        let e = exact(&x);
        assert!((g[0] - e[0]).abs() <= 1e-8 * e[0].abs());
        assert!((g[1] - e[1]).abs() <= 1e-8 * e[1].abs().max(1.0));
    }

    #[test]
    fn fixed_variables_have_no_derivative_and_no_evaluation_outside() {
        let (mut p, outside) = recorded([1.0, 1.0], [1.0, 3.0]);
        let x = [1.0, 2.0];
        let mut g = [f64::NAN; 2];
        p.gradient(&x, &mut g).unwrap();
        assert_eq!(*outside.lock().unwrap(), 0.0);
        assert_eq!(g[0], 0.0);
        assert!((g[1] - exact(&x)[1]).abs() <= 1e-8 * exact(&x)[1]);
    }

    #[test]
    fn constraint_jacobians_stay_in_the_box() {
        // c(x) = [sqrt(x0) + x1, ln(x1)], defined on x0 >= 0, x1 > 0 only
        let c = |x: &[f64], out: &mut [f64]| {
            assert!(x[0] >= 0.0 && x[1] >= 0.5, "evaluated outside at {x:?}");
            out[0] = x[0].sqrt() + x[1];
            out[1] = x[1].ln();
            Ok(())
        };
        let mut p = DenseProblem::new(2, |x: &[f64]| Ok(x[0] + x[1]))
            .with_bounds(vec![0.0, 0.5], vec![4.0, 2.0])
            .with_ineq(2, c);
        let x = [4.0, 0.5];
        let mut je: [f64; 0] = [];
        let mut ji = [0.0; 4];
        p.jacobian_values(&x, &mut je, &mut ji).unwrap();
        let expected = [0.25, 1.0, 0.0, 2.0];
        for (k, (a, b)) in ji.iter().zip(expected).enumerate() {
            assert!((a - b).abs() <= 1e-8, "entry {k}: {a} vs {b}");
        }
    }
}

//! Linear programs on Clarabel (the LP of sequential VMC, Sec. 4.2).
//!
//! ```text
//! min_x cᵀx   s.t.   A_eq x = b_eq,   A_in x <= b_in,   lb <= x <= ub
//! ```

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// How [`linprog`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum LinprogStatus {
    /// Optimal solution found.
    Optimal,
    /// The constraints are inconsistent.
    Infeasible,
    /// The objective is unbounded below on the feasible set.
    Unbounded,
    /// Clarabel stopped early (iteration limit, numerical trouble); `x` is its last iterate.
    NumericalError,
    /// Sizes or numbers are invalid (see `message`).
    InvalidProblem,
}

/// Result of [`linprog`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinprogResult {
    /// Final status.
    pub status: LinprogStatus,
    /// Detail for invalid problems.
    pub message: String,
    /// Solution.
    pub x: Vec<f64>,
    /// Objective `cᵀx`.
    pub objective: f64,
    /// Equality multipliers `y_eq` (`c + A_eqᵀ y_eq + A_inᵀ y_in - z_L + z_U = 0`).
    pub y_eq: Vec<f64>,
    /// Inequality multipliers `y_in >= 0`.
    pub y_in: Vec<f64>,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// Dense matrices as a CSC with `rows` stacked row blocks.
pub(crate) fn push_dense_block(
    entries: &mut Vec<(usize, usize, f64)>,
    a: &DMatrix<f64>,
    row0: usize,
    sign: f64,
) {
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            let v = a[(i, j)];
            if v != 0.0 {
                entries.push((row0 + i, j, sign * v));
            }
        }
    }
}

pub(crate) fn csc_from_entries(
    m: usize,
    n: usize,
    mut e: Vec<(usize, usize, f64)>,
) -> CscMatrix<f64> {
    e.sort_unstable_by_key(|&(r, c, _)| (c, r));
    let mut colptr = vec![0usize; n + 1];
    let mut rowval = Vec::with_capacity(e.len());
    let mut nzval: Vec<f64> = Vec::with_capacity(e.len());
    let mut last = None;
    for (r, c, v) in e {
        if last == Some((r, c)) {
            *nzval.last_mut().expect("entry") += v;
        } else {
            rowval.push(r);
            nzval.push(v);
            colptr[c + 1] += 1;
            last = Some((r, c));
        }
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

pub(crate) fn quiet_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        ..DefaultSettings::default()
    }
}

/// Solves the linear program `min cᵀx s.t. A_eq x = b_eq, A_in x <= b_in, lb <= x <= ub`.
///
/// `a_eq`/`a_in` may have zero rows; `lb`/`ub` entries may be infinite.
/// Invalid sizes or non-finite data give [`LinprogStatus::InvalidProblem`].
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// use vmc_core::nlp::{linprog, LinprogStatus};
/// // max x + y s.t. x + 2y <= 4, 3x + y <= 6, x, y >= 0  ->  (1.6, 1.2)
/// let a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 1.0]);
/// let r = linprog(&[-1.0, -1.0], &DMatrix::zeros(0, 2), &[], &a, &[4.0, 6.0],
///                 &[0.0, 0.0], &[f64::INFINITY; 2]);
/// assert_eq!(r.status, LinprogStatus::Optimal);
/// assert!((r.x[0] - 1.6).abs() < 1e-6 && (r.x[1] - 1.2).abs() < 1e-6);
/// ```
pub fn linprog(
    c: &[f64],
    a_eq: &DMatrix<f64>,
    b_eq: &[f64],
    a_in: &DMatrix<f64>,
    b_in: &[f64],
    lb: &[f64],
    ub: &[f64],
) -> LinprogResult {
    let n = c.len();
    let invalid = |msg: String| LinprogResult {
        status: LinprogStatus::InvalidProblem,
        message: msg,
        x: vec![f64::NAN; n],
        objective: f64::NAN,
        y_eq: Vec::new(),
        y_in: Vec::new(),
        iterations: 0,
    };
    let checks: [(&str, bool); 6] = [
        (
            "a_eq: column count differs from c",
            a_eq.ncols() == n || a_eq.nrows() == 0,
        ),
        (
            "b_eq: length differs from a_eq rows",
            b_eq.len() == a_eq.nrows(),
        ),
        (
            "a_in: column count differs from c",
            a_in.ncols() == n || a_in.nrows() == 0,
        ),
        (
            "b_in: length differs from a_in rows",
            b_in.len() == a_in.nrows(),
        ),
        ("lb: length differs from c", lb.len() == n),
        ("ub: length differs from c", ub.len() == n),
    ];
    for (msg, ok) in checks {
        if !ok {
            return invalid(msg.into());
        }
    }
    if c.iter()
        .chain(b_eq)
        .chain(b_in)
        .chain(a_eq.iter())
        .chain(a_in.iter())
        .any(|v| !v.is_finite())
    {
        return invalid("c, A or b: non-finite entry".into());
    }
    for j in 0..n {
        if lb[j].is_nan() || ub[j].is_nan() || lb[j] > ub[j] {
            return invalid(format!("bounds: lb[{j}] = {} > ub[{j}] = {}", lb[j], ub[j]));
        }
    }
    let (me, mi) = (a_eq.nrows(), a_in.nrows());
    let mut e = Vec::new();
    let mut b = Vec::with_capacity(me + mi + 2 * n);
    if me > 0 {
        push_dense_block(&mut e, a_eq, 0, 1.0);
        b.extend_from_slice(b_eq);
    }
    if mi > 0 {
        push_dense_block(&mut e, a_in, me, 1.0);
        b.extend_from_slice(b_in);
    }
    let mut row = me + mi;
    for j in 0..n {
        if ub[j].is_finite() {
            e.push((row, j, 1.0));
            b.push(ub[j]);
            row += 1;
        }
        if lb[j].is_finite() {
            e.push((row, j, -1.0));
            b.push(-lb[j]);
            row += 1;
        }
    }
    let a = csc_from_entries(row, n, e);
    let p = CscMatrix::new(n, n, vec![0; n + 1], Vec::new(), Vec::new());
    let mut cones = Vec::new();
    if me > 0 {
        cones.push(SupportedConeT::ZeroConeT(me));
    }
    if row > me {
        cones.push(SupportedConeT::NonnegativeConeT(row - me));
    }
    let mut solver = match DefaultSolver::new(&p, c, &a, &b, &cones, quiet_settings()) {
        Ok(s) => s,
        Err(err) => return invalid(format!("clarabel setup: {err}")),
    };
    solver.solve();
    let s = &solver.solution;
    let status = match s.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => LinprogStatus::Optimal,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            LinprogStatus::Infeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            LinprogStatus::Unbounded
        }
        _ => LinprogStatus::NumericalError,
    };
    let x = s.x.clone();
    LinprogResult {
        status,
        message: String::new(),
        objective: c.iter().zip(&x).map(|(a, b)| a * b).sum(),
        x,
        y_eq: s.z[..me].to_vec(),
        y_in: s.z[me..me + mi].to_vec(),
        iterations: s.iterations,
    }
}

//! Non-negative least squares on Clarabel (the optimality check of Lemma 3.7).
//!
//! ```text
//! min_x ||A x - b||_2^2   s.t.   x >= 0
//! ```
//!
//! Solved as the QP `min rᵀr` over `(x, r)` with `A x - r = b`, `x >= 0`, which
//! keeps the conditioning of `A` (instead of squaring it in `AᵀA`).

use clarabel::solver::{DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::lp::{csc_from_entries, push_dense_block, quiet_settings};

/// Result of [`nnls`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NnlsResult {
    /// `true` if Clarabel solved the QP (to full or reduced accuracy).
    pub solved: bool,
    /// Detail when not solved (invalid input or the Clarabel status).
    pub message: String,
    /// Minimizer `x >= 0`.
    pub x: Vec<f64>,
    /// Residual norm `||A x - b||_2`.
    pub residual_norm: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// Solves `min ||A x - b||^2 s.t. x >= 0`.
///
/// Invalid sizes or non-finite data give `solved = false` with a message.
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// use vmc_core::nlp::nnls;
/// let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
/// let r = nnls(&a, &[1.0, -1.0]);
/// assert!(r.solved && (r.x[0] - 1.0).abs() < 1e-7 && r.x[1].abs() < 1e-7);
/// ```
pub fn nnls(a: &DMatrix<f64>, b: &[f64]) -> NnlsResult {
    let (m, n) = a.shape();
    let fail = |msg: String| NnlsResult {
        solved: false,
        message: msg,
        x: vec![f64::NAN; n],
        residual_norm: f64::NAN,
        iterations: 0,
    };
    if b.len() != m {
        return fail(format!("b: length {} but A has {m} rows", b.len()));
    }
    if a.iter().chain(b).any(|v| !v.is_finite()) {
        return fail("A or b: non-finite entry".into());
    }
    let nv = n + m;
    let mut e = Vec::new();
    push_dense_block(&mut e, a, 0, 1.0);
    for i in 0..m {
        e.push((i, n + i, -1.0));
    }
    for j in 0..n {
        e.push((m + j, j, -1.0));
    }
    let amat = csc_from_entries(m + n, nv, e);
    let mut rhs = b.to_vec();
    rhs.extend(std::iter::repeat_n(0.0, n));
    let pe: Vec<(usize, usize, f64)> = (0..m).map(|i| (n + i, n + i, 2.0)).collect();
    let p = csc_from_entries(nv, nv, pe);
    let q = vec![0.0; nv];
    let cones = [
        SupportedConeT::ZeroConeT(m),
        SupportedConeT::NonnegativeConeT(n),
    ];
    let mut solver = match DefaultSolver::new(&p, &q, &amat, &rhs, &cones, quiet_settings()) {
        Ok(s) => s,
        Err(err) => return fail(format!("clarabel setup: {err}")),
    };
    solver.solve();
    let s = &solver.solution;
    let solved = matches!(s.status, SolverStatus::Solved | SolverStatus::AlmostSolved);
    let x: Vec<f64> = s.x[..n].iter().map(|v| v.max(0.0)).collect();
    let r = a * nalgebra::DVector::from_column_slice(&x) - nalgebra::DVector::from_column_slice(b);
    NnlsResult {
        solved,
        message: if solved {
            String::new()
        } else {
            format!("clarabel status {:?}", s.status)
        },
        x,
        residual_norm: r.norm(),
        iterations: s.iterations,
    }
}

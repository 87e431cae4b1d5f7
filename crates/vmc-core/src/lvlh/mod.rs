//! Free-flying motion camouflage in the LVLH frame (dissertation Ch. 7).
//!
//! A shadower (the aggressor) and a shadowee (the prey) move relative to a
//! circular orbit under the Clohessy–Wiltshire equations
//! ([`crate::model::ClohessyWiltshire`], Eq. 7.1). The shadower camouflages
//! its motion behind a fixed reference point `r_ref` when it stays on the line
//! from `r_ref` to the shadowee, `r_a = r_ref + ν (r_p − r_ref)` (Eq. 2.1).
//!
//! - [`motion_camouflage`]: the thrust such a path needs, in the compact form
//!   `a = A(t) [ν̈, ν̇, ν]ᵀ − b + ν a_p` (Eqs. 7.2–7.4, 7.10 corrected), its
//!   determinant, and Lemma 7.1 part (1), the only free-flying closed form.
//! - [`algorithm`]: Algorithm 7.1, the least-squares PCP for a given
//!   `(r_ref, t_f)` and the outer minimization over both, with the Δv the path
//!   still needs.
//! - [`ekf`]: the continuous–discrete extended Kalman filter of Sec. 7.4 and a
//!   windowed χ² rule that tells whether the shadower flies MC.
//!
//! Two findings of the specification shape the module. Lemma 7.1 part (2)
//! (free in-plane MC along a line through the shadowee) is false: it is kept
//! only as a counterexample test, and its path is given its required thrust,
//! never called free. A non-trivial exact free-flying MC needs `det A(t) ≡ 0`
//! on the whole interval, so Algorithm 7.1 normally ends with a least-squares
//! compromise that needs some thrust (reported as Δv).
//!
//! The dissertation gives no LVLH numbers at all (no orbit, states, times or
//! noise levels). Every scenario in this module's tests and benches is the
//! project's own choice and is labelled so.

pub mod algorithm;
pub mod ekf;
pub mod motion_camouflage;

pub use algorithm::{FreeFlyingFit, FreeFlyingMc, FreeFlyingSolution, RowWeights, SearchBounds};
pub use ekf::{Detector, DetectorVerdict, Ekf, EkfCase, Innovation, MeasurementModel, NoiseModel};
pub use motion_camouflage::{CrossTrackFree, compact_form, determinant, required_thrust};

use crate::collocation::CollocationError;
use crate::model::ModelError;

/// Errors of the LVLH module; each names the offending field or condition.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LvlhError {
    /// A number is NaN or infinite.
    #[error("{field} must be finite (got {value})")]
    NonFinite {
        /// The field, e.g. `r_ref[2]`.
        field: String,
        /// The value found.
        value: f64,
    },
    /// A parameter is outside its range.
    #[error("{field} must be {requirement} (got {value})")]
    OutOfRange {
        /// The field, e.g. `nodes`.
        field: String,
        /// What was required.
        requirement: &'static str,
        /// The value found.
        value: f64,
    },
    /// The reference point lies on the shadowee at the start: the line of
    /// sight has no direction, so the PCP is undefined.
    #[error("r_ref lies on the shadowee at t0 (distance {distance})")]
    ReferenceOnShadowee {
        /// `‖r_p(t0) − r_ref‖`.
        distance: f64,
    },
    /// The final time is not after the initial time.
    #[error("t_f must be after t0 (t_f = {t_f}, t0 = {t0})")]
    NonPositiveDuration {
        /// Final time.
        t_f: f64,
        /// Initial time.
        t0: f64,
    },
    /// The least-squares matrix of Algorithm 7.1 has lost rank: the geometry
    /// does not determine the PCPs (for example a reference and a shadowee
    /// that both stay at the origin).
    #[error("singular geometry: the PCP least squares has rank {rank} < {unknowns} unknowns")]
    SingularGeometry {
        /// Numerical rank of `M`.
        rank: usize,
        /// Number of interior PCPs.
        unknowns: usize,
    },
    /// A bound with `lower > upper`, a NaN end, or a guess outside its bound.
    #[error("{field}: {reason}")]
    BadBound {
        /// The bounded quantity.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A covariance or noise matrix is not symmetric positive (semi)definite.
    #[error("{field} must be symmetric positive {requirement}")]
    NotPositive {
        /// The matrix.
        field: &'static str,
        /// `definite` or `semidefinite`.
        requirement: &'static str,
    },
    /// Invalid model parameters.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Invalid collocation parameters.
    #[error(transparent)]
    Collocation(#[from] CollocationError),
}

pub(crate) fn finite(field: impl Into<String>, value: f64) -> Result<(), LvlhError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(LvlhError::NonFinite {
            field: field.into(),
            value,
        })
    }
}

pub(crate) fn finite_all(field: &str, values: &[f64]) -> Result<(), LvlhError> {
    for (i, &v) in values.iter().enumerate() {
        finite(format!("{field}[{i}]"), v)?;
    }
    Ok(())
}

//! The double integrator `r̈ = u` in 1, 2 or 3 dimensions (Breakwell is the 1-D case).

use serde::{Deserialize, Serialize};

use super::{Bound, Model, ModelDims, ModelError, Scalar};

const POS: [&str; 3] = ["x", "y", "z"];
const VEL: [&str; 3] = ["vx", "vy", "vz"];
const ACC: [&str; 3] = ["ax", "ay", "az"];

/// `x = (r, ṙ)`, `u = r̈`, `ẋ = (ṙ, u)`; flat map `x = (r, ṙ)`, `u = r̈` (injective).
///
/// States are named `x, y, z` and `vx, vy, vz`, controls `ax, ay, az` (the first
/// `dim` of each).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DoubleIntegrator {
    /// Number of position dimensions, 1 to 3.
    pub dim: usize,
}

impl DoubleIntegrator {
    /// A double integrator in `dim` dimensions.
    ///
    /// # Errors
    ///
    /// [`ModelError::OutOfRange`] (field `dim`) unless `1 <= dim <= 3`.
    pub fn new(dim: usize) -> Result<Self, ModelError> {
        let m = Self { dim };
        m.validate()?;
        Ok(m)
    }

    /// Symmetric acceleration bounds `|u_i| <= a_max` on every axis.
    ///
    /// # Errors
    ///
    /// [`ModelError::OutOfRange`] unless `a_max > 0`.
    pub fn control_bounds(&self, a_max: f64) -> Result<Vec<Bound>, ModelError> {
        Ok(vec![Bound::symmetric("a_max", a_max)?; self.dim])
    }
}

impl Model for DoubleIntegrator {
    fn dims(&self) -> ModelDims {
        ModelDims {
            n_x: 2 * self.dim,
            n_u: self.dim,
            n_a: self.dim,
            n_flat_eq: 0,
        }
    }

    fn state_names(&self) -> Vec<String> {
        let d = self.dim.min(3);
        POS[..d]
            .iter()
            .chain(&VEL[..d])
            .map(|s| s.to_string())
            .collect()
    }

    fn control_names(&self) -> Vec<String> {
        ACC[..self.dim.min(3)]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn validate(&self) -> Result<(), ModelError> {
        if !(1..=3).contains(&self.dim) {
            return Err(ModelError::OutOfRange {
                field: "dim".into(),
                requirement: "1, 2 or 3",
                value: self.dim as f64,
            });
        }
        Ok(())
    }

    fn dynamics<T: Scalar>(&self, x: &[T], u: &[T], _t: T, dx: &mut [T]) {
        let d = self.dim;
        dx[..d].copy_from_slice(&x[d..2 * d]);
        dx[d..2 * d].copy_from_slice(&u[..d]);
    }

    fn flat_map<T: Scalar>(&self, r: &[T], rd: &[T], rdd: &[T], _t: T, x: &mut [T], u: &mut [T]) {
        let d = self.dim;
        x[..d].copy_from_slice(&r[..d]);
        x[d..2 * d].copy_from_slice(&rd[..d]);
        u[..d].copy_from_slice(&rdd[..d]);
    }
}

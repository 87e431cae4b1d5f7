//! A boat in a current: Zermelo's navigation problem, Snell's river (Eq. 7.33, Sec. 8.1).

use serde::{Deserialize, Serialize};

use super::{Model, ModelDims, ModelError, Scalar, atan2, finite, positive};

/// The water's velocity `(u_c, v_c)(x, y, t)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CurrentField {
    /// The same velocity everywhere.
    Uniform {
        /// `[u_c, v_c]`.
        velocity: [f64; 2],
    },
    /// Linear shear `u_c = −speed · y / depth`, `v_c = 0` (Sec. 8.1: speed = V, depth = h = 1 m).
    Shear {
        /// Speed scale of the shear (m/s).
        speed: f64,
        /// Length scale `h` (m), positive.
        depth: f64,
    },
    /// Affine field `(u_c, v_c) = A [x, y]ᵀ + b`.
    Linear {
        /// Row-major matrix `A`.
        a: [[f64; 2]; 2],
        /// Offset `b`.
        b: [f64; 2],
    },
}

impl CurrentField {
    /// The current at position `r` and time `t`.
    pub fn velocity<T: Scalar>(&self, r: [T; 2], _t: T) -> [T; 2] {
        match *self {
            CurrentField::Uniform { velocity } => [T::from(velocity[0]), T::from(velocity[1])],
            CurrentField::Shear { speed, depth } => [r[1] * (-speed / depth), T::from(0.0)],
            CurrentField::Linear { a, b } => [
                r[0] * a[0][0] + r[1] * a[0][1] + b[0],
                r[0] * a[1][0] + r[1] * a[1][1] + b[1],
            ],
        }
    }

    /// Checks the parameters (fields named `current.*`).
    ///
    /// # Errors
    ///
    /// [`ModelError::NonFinite`] for NaN/infinite numbers, [`ModelError::OutOfRange`]
    /// for a non-positive shear depth.
    pub fn validate(&self) -> Result<(), ModelError> {
        match *self {
            CurrentField::Uniform { velocity } => {
                finite("current.velocity[0]", velocity[0])?;
                finite("current.velocity[1]", velocity[1])
            }
            CurrentField::Shear { speed, depth } => {
                finite("current.speed", speed)?;
                positive("current.depth", depth, false)
            }
            CurrentField::Linear { a, b } => {
                for (i, row) in a.iter().enumerate() {
                    for (j, v) in row.iter().enumerate() {
                        finite(&format!("current.a[{i}][{j}]"), *v)?;
                    }
                }
                finite("current.b[0]", b[0])?;
                finite("current.b[1]", b[1])
            }
        }
    }
}

/// `ẋ = V cos θ + u_c(x, y)`, `ẏ = V sin θ + v_c(x, y)` with constant speed `V`
/// through the water; states `(x, y)` (all positions), control `theta`.
///
/// Flat map `θ = atan2(ẏ − v_c, ẋ − u_c)`. It is not injective: only velocities
/// with `‖ṙ − c‖ = V` are reachable, so the model declares one flat equality
/// (Eq. 7.34 for the shear current `u_c = −V y / h`, `v_c = 0`):
///
/// ```text
/// (ẋ − u_c)² + (ẏ − v_c)² − V² = 0
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Boat {
    /// Speed through the water `V` (m/s), positive.
    pub speed: f64,
    /// The current.
    pub current: CurrentField,
}

impl Boat {
    /// Sec. 8.1's river: `V = 1 m/s`, `u_c = −V y / h`, `v_c = 0`, `h = 1 m`.
    pub fn snell_river() -> Self {
        Self {
            speed: 1.0,
            current: CurrentField::Shear {
                speed: 1.0,
                depth: 1.0,
            },
        }
    }

    /// The velocity relative to the water, `ṙ − c(r, t)`.
    pub fn relative_velocity<T: Scalar>(&self, r: &[T], rd: &[T], t: T) -> [T; 2] {
        let c = self.current.velocity([r[0], r[1]], t);
        [rd[0] - c[0], rd[1] - c[1]]
    }
}

impl Model for Boat {
    fn dims(&self) -> ModelDims {
        ModelDims {
            n_x: 2,
            n_u: 1,
            n_a: 2,
            n_flat_eq: 1,
        }
    }

    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "y".into()]
    }

    fn control_names(&self) -> Vec<String> {
        vec!["theta".into()]
    }

    fn validate(&self) -> Result<(), ModelError> {
        positive("speed", self.speed, false)?;
        self.current.validate()
    }

    fn dynamics<T: Scalar>(&self, x: &[T], u: &[T], t: T, dx: &mut [T]) {
        let c = self.current.velocity([x[0], x[1]], t);
        let (s, co) = u[0].sin_cos();
        dx[0] = co * self.speed + c[0];
        dx[1] = s * self.speed + c[1];
    }

    fn flat_map<T: Scalar>(&self, r: &[T], rd: &[T], _rdd: &[T], t: T, x: &mut [T], u: &mut [T]) {
        x[0] = r[0];
        x[1] = r[1];
        let w = self.relative_velocity(r, rd, t);
        u[0] = atan2(w[1], w[0]);
    }

    fn flat_equalities<T: Scalar>(&self, r: &[T], rd: &[T], _rdd: &[T], t: T, out: &mut [T]) {
        let w = self.relative_velocity(r, rd, t);
        out[0] = w[0] * w[0] + w[1] * w[1] - self.speed * self.speed;
    }
}

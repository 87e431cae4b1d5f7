//! Vehicle models: dynamics and their flat (differential-inclusion) maps.
//!
//! A model is the system of Sec. 2.3,
//!
//! ```text
//! ẋ = f(x, u, t),   x ∈ ℝⁿ, u ∈ ℝᵐ                                   (2.5)
//! ```
//!
//! whose state splits, after Assumption 2.1, into the "position" states `x_a ∈ ℝ^{n_a}`
//! and the "state rates" `x_sr`, with `ẋ_a = f_a(x, t)` and `ẋ_sr = f_sr(x, u, t)`.
//! Assumption 2.2 (differential inclusion) asks that the state rates and the controls
//! can be recovered from the position path `r(t) = x_a(t)` and its derivatives:
//!
//! ```text
//! x_sr = f_a⁻¹(x_a, ẋ_a, t),   u = f_sr⁻¹(x, ẋ, t)
//! ```
//!
//! Every [`Model`] therefore offers two forms of the same physics: the dynamics
//! (used by the baseline collocation, which keeps states and controls as unknowns)
//! and the flat map `(r, ṙ, r̈, t) → (x, u)` (used by VMC, which only parameterizes
//! `r`). Where the map is not injective — the boat of Eq. 7.33 must move with speed
//! `V` relative to the water, so `ṙ` lies on a circle — the model declares the
//! equality constraints that restrict `(r, ṙ, r̈, t)` to where it is (Eq. 7.34).
//!
//! Both forms are written once, generic over the [`Scalar`] type, so every
//! derivative an NLP needs (Jacobians w.r.t. parameters, t_f, even Hessians) comes
//! from forward-mode automatic differentiation with `num-dual`.
//!
//! # Conventions
//!
//! - The position states are the **first** `n_a` states (Assumption 2.1's
//!   "rearranged"); `x[..n_a]` is `r` and the flat map writes it back unchanged.
//! - Slices passed to the trait methods have the lengths given by [`Model::dims`];
//!   implementations may panic otherwise (a programmer error, not user input).
//!
//! # Holding a model
//!
//! The trait methods are generic over the scalar, so `Model` is not object safe.
//! Transcriptions are generic (`Baseline<M: Model>`), which monomorphizes the hot
//! evaluation loops; [`AnyModel`] is the closed set of built-in models (serde,
//! Python, the command line) and itself implements `Model` by one `match` per call.
//! A Rust user adds a vehicle by implementing `Model` for their own type.
//!
//! # Example
//!
//! ```
//! use vmc_core::model::{Model, Unicycle};
//!
//! let robot = Unicycle::default();
//! // moving north-east at 0.1 m/s and turning left
//! let (r, rd, rdd) = ([1.0, 1.0], [0.1 / 2f64.sqrt(); 2], [-0.001, 0.001]);
//! let (mut x, mut u) = ([0.0; 3], [0.0; 2]);
//! robot.flat_map(&r, &rd, &rdd, 0.0, &mut x, &mut u);
//! assert!((x[2] - std::f64::consts::FRAC_PI_4).abs() < 1e-15); // theta
//! assert!((u[0] - 0.1).abs() < 1e-15); // v
//! // the dynamics reproduce the path's velocity
//! let mut dx = [0.0; 3];
//! robot.dynamics(&x, &u, 0.0, &mut dx);
//! assert!((dx[0] - rd[0]).abs() < 1e-15 && (dx[1] - rd[1]).abs() < 1e-15);
//! ```

mod aircraft;
mod boat;
mod clohessy_wiltshire;
mod double_integrator;
mod unicycle;

pub use aircraft::{Aircraft, FlightEnvelope};
pub use boat::{Boat, CurrentField};
pub use clohessy_wiltshire::ClohessyWiltshire;
pub use double_integrator::DoubleIntegrator;
pub use unicycle::{Gear, Unicycle, unwrap_angles};

use num_dual::DualNum;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The most states a model may have: the transcriptions evaluate a node's
/// states in a fixed buffer of this size (checked when a problem is built).
pub const MAX_STATES: usize = 12;
/// The most controls a model may have (as [`MAX_STATES`]).
pub const MAX_CONTROLS: usize = 12;
/// The most position components `n_a` (Sec. 2.3: planar or spatial paths).
pub const MAX_POSITIONS: usize = 3;

/// The scalar types models are written for: `f64` and every `num-dual` number over it.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Dimensions of a model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelDims {
    /// Number of states `n`.
    pub n_x: usize,
    /// Number of controls `m`.
    pub n_u: usize,
    /// Number of position states `n_a` (the first `n_a` states).
    pub n_a: usize,
    /// Number of equality constraints the flat map needs (0 when it is injective).
    pub n_flat_eq: usize,
}

/// Errors from validating model parameters or bounds; each names the field.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter is NaN or infinite.
    #[error("{field} must be finite (got {value})")]
    NonFinite {
        /// The field, e.g. `speed`.
        field: String,
        /// The value found.
        value: f64,
    },
    /// A parameter is outside its range.
    #[error("{field} must be {requirement} (got {value})")]
    OutOfRange {
        /// The field, e.g. `current.depth`.
        field: String,
        /// What was required, e.g. `positive`.
        requirement: &'static str,
        /// The value found.
        value: f64,
    },
    /// A bound with `lower > upper` or a NaN end.
    #[error("{field}: empty bound [{lower}, {upper}]")]
    EmptyBound {
        /// The bounded variable.
        field: String,
        /// Lower end.
        lower: f64,
        /// Upper end.
        upper: f64,
    },
}

/// A vehicle model: dynamics and flat map, generic over the scalar type.
pub trait Model: Send + Sync {
    /// State, control and position dimensions.
    fn dims(&self) -> ModelDims;

    /// Names of the states, for solutions and plots (ASCII, e.g. `theta`).
    fn state_names(&self) -> Vec<String>;

    /// Names of the controls.
    fn control_names(&self) -> Vec<String>;

    /// Checks the parameters.
    ///
    /// # Errors
    ///
    /// A [`ModelError`] naming the first invalid field.
    fn validate(&self) -> Result<(), ModelError> {
        Ok(())
    }

    /// The dynamics `dx = f(x, u, t)` (Eq. 2.5).
    fn dynamics<T: Scalar>(&self, x: &[T], u: &[T], t: T, dx: &mut [T]);

    /// The flat map `(r, ṙ, r̈, t) → (x, u)` (Assumption 2.2); `r` and its
    /// derivatives have `n_a` entries, `x[..n_a] = r`.
    fn flat_map<T: Scalar>(&self, r: &[T], rd: &[T], rdd: &[T], t: T, x: &mut [T], u: &mut [T]);

    /// Index of the state that is the heading `θ` of a planar path (the
    /// direction of `ṙ`, or against it in reverse), if the model has one:
    /// heading boundary conditions fix it in the baseline, and guesses unwrap
    /// it. Default `None`.
    fn heading_index(&self) -> Option<usize> {
        None
    }

    /// A heading boundary condition `θ = θ₀` on a planar path's velocity
    /// direction, smooth and with the speed free: `(h, g)` with the equality
    /// `h = ẏ cos θ₀ − ẋ sin θ₀ = 0` (ṙ parallel to the heading) and the
    /// inequality `g ≤ 0` that picks the direction, by default
    /// `g = −(ẋ cos θ₀ + ẏ sin θ₀)` (moving along the heading).
    fn heading_constraints<T: Scalar>(&self, rd: &[T], theta0: f64) -> (T, T) {
        let (s, c) = theta0.sin_cos();
        (rd[1] * c - rd[0] * s, -(rd[0] * c + rd[1] * s))
    }

    /// How many rows [`Model::flat_control_bounds`] writes for the control
    /// bounds `bounds`, or `None` (the default) when the VMC family bounds the
    /// flat map's controls directly (`lower ≤ u ≤ upper`, one row per finite
    /// end).
    fn flat_control_bound_rows(&self, bounds: &[Bound]) -> Option<usize> {
        let _ = bounds;
        None
    }

    /// The control bounds as smooth inequalities `≤ 0` in the flat variables,
    /// where bounding the flat map's controls would not be smooth (the
    /// unicycle's `v = ‖ṙ‖`, `ω = (ÿẋ − ẍẏ)/‖ṙ‖²`); writes and returns
    /// [`Model::flat_control_bound_rows`] rows. Never called when that is
    /// `None`.
    fn flat_control_bounds<T: Scalar>(
        &self,
        bounds: &[Bound],
        r: &[T],
        rd: &[T],
        rdd: &[T],
        t: T,
        out: &mut [T],
    ) -> usize {
        let _ = (bounds, r, rd, rdd, t, out);
        0
    }

    /// The equality constraints `h(r, ṙ, r̈, t) = 0` (`n_flat_eq` of them) without
    /// which `(x, u)` from [`Model::flat_map`] would not satisfy the dynamics.
    fn flat_equalities<T: Scalar>(&self, r: &[T], rd: &[T], rdd: &[T], t: T, out: &mut [T]) {
        let _ = (r, rd, rdd, t);
        debug_assert!(
            out.is_empty(),
            "flat_equalities: model declares n_flat_eq > 0 but does not implement it"
        );
    }
}

/// A closed interval `[lower, upper]` for one variable (infinite ends allowed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bound {
    /// Lower end (may be `-inf`).
    pub lower: f64,
    /// Upper end (may be `+inf`).
    pub upper: f64,
}

impl Bound {
    /// No bound: `(-inf, inf)`.
    pub const FREE: Bound = Bound {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
    };

    /// `[lower, upper]`.
    ///
    /// # Errors
    ///
    /// [`ModelError::EmptyBound`] if an end is NaN or `lower > upper`.
    pub fn new(field: &str, lower: f64, upper: f64) -> Result<Self, ModelError> {
        if lower.is_nan() || upper.is_nan() || lower > upper {
            return Err(ModelError::EmptyBound {
                field: field.to_owned(),
                lower,
                upper,
            });
        }
        Ok(Self { lower, upper })
    }

    /// `[-max, max]`.
    ///
    /// # Errors
    ///
    /// [`ModelError::OutOfRange`] unless `max` is positive (`inf` allowed).
    pub fn symmetric(field: &str, max: f64) -> Result<Self, ModelError> {
        positive(field, max, true)?;
        Ok(Self {
            lower: -max,
            upper: max,
        })
    }

    /// Whether `v` lies in the interval.
    pub fn contains(&self, v: f64) -> bool {
        self.lower <= v && v <= self.upper
    }
}

/// Checks that `value` is finite (or `+inf` when `allow_inf`) and positive.
fn positive(field: &str, value: f64, allow_inf: bool) -> Result<(), ModelError> {
    if value.is_nan() || (!allow_inf && value.is_infinite()) {
        return Err(ModelError::NonFinite {
            field: field.to_owned(),
            value,
        });
    }
    if value <= 0.0 {
        return Err(ModelError::OutOfRange {
            field: field.to_owned(),
            requirement: "positive",
            value,
        });
    }
    Ok(())
}

fn finite(field: &str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::NonFinite {
            field: field.to_owned(),
            value,
        })
    }
}

/// Four-quadrant arctangent `atan2(y, x)` with derivatives that stay finite
/// everywhere except at the origin.
///
/// `num-dual`'s `atan2` differentiates `atan(y / x)`, which divides by zero for
/// headings of ±90° (`x = 0`). Here the quotient is always taken with the larger
/// of `|x|`, `|y|` in the denominator and the quadrant enters as a constant
/// offset, so the derivative `(x dy − y dx)/(x² + y²)` is exact and finite, and the
/// value equals `f64::atan2` (range `(−π, π]`). At `x = y = 0` the angle is
/// undefined: 0 is returned, with zero derivatives.
pub fn atan2<T: Scalar>(y: T, x: T) -> T {
    use std::f64::consts::{FRAC_PI_2, PI};
    let (yr, xr) = (y.re(), x.re());
    if xr == 0.0 && yr == 0.0 {
        return T::from(0.0);
    }
    if xr.abs() >= yr.abs() {
        let base = (y / x).atan();
        if xr > 0.0 {
            base
        } else if yr >= 0.0 {
            base + PI
        } else {
            base - PI
        }
    } else {
        let base = -(x / y).atan();
        if yr > 0.0 {
            base + FRAC_PI_2
        } else {
            base - FRAC_PI_2
        }
    }
}

/// The built-in models, as one serializable type (tagged by `"model"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum AnyModel {
    /// See [`DoubleIntegrator`].
    DoubleIntegrator(DoubleIntegrator),
    /// See [`Unicycle`].
    Unicycle(Unicycle),
    /// See [`Boat`].
    Boat(Boat),
}

macro_rules! delegate {
    ($self:ident, $m:ident => $e:expr) => {
        match $self {
            AnyModel::DoubleIntegrator($m) => $e,
            AnyModel::Unicycle($m) => $e,
            AnyModel::Boat($m) => $e,
        }
    };
}

impl Model for AnyModel {
    fn dims(&self) -> ModelDims {
        delegate!(self, m => m.dims())
    }
    fn state_names(&self) -> Vec<String> {
        delegate!(self, m => m.state_names())
    }
    fn control_names(&self) -> Vec<String> {
        delegate!(self, m => m.control_names())
    }
    fn validate(&self) -> Result<(), ModelError> {
        delegate!(self, m => m.validate())
    }
    fn dynamics<T: Scalar>(&self, x: &[T], u: &[T], t: T, dx: &mut [T]) {
        delegate!(self, m => m.dynamics(x, u, t, dx))
    }
    fn flat_map<T: Scalar>(&self, r: &[T], rd: &[T], rdd: &[T], t: T, x: &mut [T], u: &mut [T]) {
        delegate!(self, m => m.flat_map(r, rd, rdd, t, x, u))
    }
    fn flat_equalities<T: Scalar>(&self, r: &[T], rd: &[T], rdd: &[T], t: T, out: &mut [T]) {
        delegate!(self, m => m.flat_equalities(r, rd, rdd, t, out))
    }
    fn heading_index(&self) -> Option<usize> {
        delegate!(self, m => m.heading_index())
    }
    fn heading_constraints<T: Scalar>(&self, rd: &[T], theta0: f64) -> (T, T) {
        delegate!(self, m => m.heading_constraints(rd, theta0))
    }
    fn flat_control_bound_rows(&self, bounds: &[Bound]) -> Option<usize> {
        delegate!(self, m => m.flat_control_bound_rows(bounds))
    }
    fn flat_control_bounds<T: Scalar>(
        &self,
        bounds: &[Bound],
        r: &[T],
        rd: &[T],
        rdd: &[T],
        t: T,
        out: &mut [T],
    ) -> usize {
        delegate!(self, m => m.flat_control_bounds(bounds, r, rd, rdd, t, out))
    }
}

impl From<DoubleIntegrator> for AnyModel {
    fn from(m: DoubleIntegrator) -> Self {
        AnyModel::DoubleIntegrator(m)
    }
}

impl From<Unicycle> for AnyModel {
    fn from(m: Unicycle) -> Self {
        AnyModel::Unicycle(m)
    }
}

impl From<Boat> for AnyModel {
    fn from(m: Boat) -> Self {
        AnyModel::Boat(m)
    }
}

#[cfg(test)]
mod tests;

//! The optimal-control problem P1 (Sec. 2.4), stated once, independent of how it
//! is transcribed.
//!
//! ```text
//! min  J = Φ(x(t_f), t_f) + ∫_{t_0}^{t_f} L(x, u, t) dt
//! s.t. ẋ = f(x, u, t)                                  (the model, Eq. 2.5)
//!      boundary conditions on r = x_a, ṙ and the heading at t_0 and t_f
//!      r(t_f) = p + w t_f                                (a target moving with t_f)
//!      x_lb ≤ x ≤ x_ub,  u_lb ≤ u ≤ u_ub                 (state and control bounds)
//!      r(t) outside every obstacle                       (path constraints)
//!      t_f fixed, or free in [t_f,lb, t_f,ub]
//! ```
//!
//! A [`Problem`] is built by [`ProblemBuilder`], which validates every number and
//! names the offending field in its [`ProblemError`]. The problem never knows
//! whether it becomes a full-space collocation ([`crate::transcribe`]'s baseline)
//! or a VMC subspace problem: boundary conditions stay data ("heading θ₀ at t₀"),
//! and each transcription translates them (the baseline fixes the heading state,
//! VMC constrains the direction of ṙ). The number of nodes is a parameter of the
//! transcription, not of the problem.
//!
//! # Heading
//!
//! A heading is the direction `θ = atan2(ẏ, ẋ)` of a planar position path
//! (`n_a = 2`). A model with a heading state ([`Model::heading_index`], the
//! [`crate::model::Unicycle`]'s `theta`) carries its heading as that state; see
//! [`Problem::heading_state`].
//!
//! # Example
//!
//! ```
//! use vmc_core::model::{Bound, DoubleIntegrator};
//! use vmc_core::problem::{Cost, FinalTime, Problem};
//!
//! // Breakwell: ½∫u², ẍ = u, x(0) = 0, ẋ(0) = 1, x(1) = 0, ẋ(1) = −1, x ≤ 1/9
//! let problem = Problem::builder(DoubleIntegrator::new(1)?)
//!     .final_time(FinalTime::Fixed(1.0))
//!     .cost(Cost::control_effort(vec![1.0]))
//!     .initial_position(vec![0.0])
//!     .initial_velocity(vec![1.0])
//!     .final_position(vec![0.0])
//!     .final_velocity(vec![-1.0])
//!     .state_bound(0, Bound { lower: f64::NEG_INFINITY, upper: 1.0 / 9.0 })
//!     .build()?;
//! assert_eq!(problem.min_nodes(), 4);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geometry::{MovingDisc, Obstacles};
use crate::model::{AnyModel, Bound, Model, ModelDims, ModelError, Scalar};

/// Errors from building a [`Problem`]; each names the field, e.g.
/// `initial.position[1]`, `final_time.upper`, `obstacles[2]`.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ProblemError {
    /// A number is NaN or infinite.
    #[error("{field} must be finite (got {value})")]
    NonFinite {
        /// The field, e.g. `initial.position[1]`.
        field: String,
        /// The value found.
        value: f64,
    },
    /// A bound with `lower > upper` or a NaN end.
    #[error("{field}: empty bound [{lower}, {upper}]")]
    EmptyBound {
        /// The field, e.g. `state_bounds[0]` or `final_time`.
        field: String,
        /// Lower end.
        lower: f64,
        /// Upper end.
        upper: f64,
    },
    /// A vector has the wrong length for the model.
    #[error("{field} must have {expected} entries (got {got})")]
    Dimension {
        /// The field, e.g. `final.velocity`.
        field: String,
        /// The length the model needs.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// The start or the (fixed) goal lies inside an obstacle.
    #[error("{field} lies inside obstacles[{obstacle}]")]
    InsideObstacle {
        /// `initial.position` or `final.position`.
        field: String,
        /// Index of the obstacle.
        obstacle: usize,
    },
    /// A value is outside its admissible range.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The model's own parameters are invalid.
    #[error("model: {0}")]
    Model(#[from] ModelError),
    /// A model dimension outside what the transcriptions support
    /// ([`crate::model::MAX_STATES`], [`crate::model::MAX_CONTROLS`], `n_a`
    /// from 1 to [`crate::model::MAX_POSITIONS`] and at most `n_x`).
    #[error("{field}: {got} is outside the supported range {min}..={max}")]
    ModelSize {
        /// `model.n_x`, `model.n_u`, `model.n_a` or `model.n_flat_eq`.
        field: &'static str,
        /// The smallest supported value.
        min: usize,
        /// The largest supported value.
        max: usize,
        /// The model's value.
        got: usize,
    },
}

/// The model's sizes against the fixed local buffers of the transcriptions.
fn validate_dims(dims: ModelDims) -> Result<(), ProblemError> {
    use crate::model::{MAX_CONTROLS, MAX_POSITIONS, MAX_STATES};
    let check = |field, min, max, got| {
        if (min..=max).contains(&got) {
            Ok(())
        } else {
            Err(ProblemError::ModelSize {
                field,
                min,
                max,
                got,
            })
        }
    };
    check("model.n_x", 1, MAX_STATES, dims.n_x)?;
    check("model.n_u", 0, MAX_CONTROLS, dims.n_u)?;
    check("model.n_a", 1, MAX_POSITIONS.min(dims.n_x), dims.n_a)?;
    check("model.n_flat_eq", 0, MAX_STATES, dims.n_flat_eq)
}

fn finite(field: impl FnOnce() -> String, value: f64) -> Result<(), ProblemError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ProblemError::NonFinite {
            field: field(),
            value,
        })
    }
}

fn finite_vec(field: &str, v: &[f64], expected: usize) -> Result<(), ProblemError> {
    if v.len() != expected {
        return Err(ProblemError::Dimension {
            field: field.to_owned(),
            expected,
            got: v.len(),
        });
    }
    for (i, &x) in v.iter().enumerate() {
        finite(|| format!("{field}[{i}]"), x)?;
    }
    Ok(())
}

/// No end of any bound is finite (the default, left out of a problem's JSON).
fn all_free(bounds: &[Bound]) -> bool {
    bounds.iter().all(|b| *b == Bound::FREE)
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ProblemError {
    ProblemError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// The final time: fixed, or free within bounds from a guess.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FinalTime {
    /// `t_f` is given.
    Fixed(f64),
    /// `t_f` is a variable in `[lower, upper]` (`upper` may be `+inf`), started at `guess`.
    Free {
        /// Initial guess, `lower ≤ guess ≤ upper`, `guess > t0`.
        guess: f64,
        /// Lower bound, `≥ t0`.
        lower: f64,
        /// Upper bound (may be `+inf`).
        upper: f64,
    },
}

impl FinalTime {
    /// Free `t_f ∈ [t0, ∞)` from `guess` (`t0` is taken from the problem).
    pub fn free(guess: f64) -> Self {
        FinalTime::Free {
            guess,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
        }
    }

    /// Whether `t_f` is a decision variable.
    pub fn is_free(&self) -> bool {
        matches!(self, FinalTime::Free { .. })
    }

    /// The fixed value or the guess.
    pub fn guess(&self) -> f64 {
        match *self {
            FinalTime::Fixed(tf) => tf,
            FinalTime::Free { guess, .. } => guess,
        }
    }

    /// `(lower, upper)`; equal for a fixed `t_f`.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            FinalTime::Fixed(tf) => (tf, tf),
            FinalTime::Free { lower, upper, .. } => (lower, upper),
        }
    }
}

/// A Mayer (end-point) term `Φ(x(t_f), t_f)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "term", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Mayer {
    /// `t_f − t_0` (minimum time).
    FinalTime,
    /// `½ Σ_i w_i (x_i(t_f) − target_i)²`.
    FinalState {
        /// One weight per state, `≥ 0`.
        weights: Vec<f64>,
        /// One target per state.
        target: Vec<f64>,
    },
}

impl Mayer {
    /// The term at the final state `x_f` and final time `tf` (with `t0` the initial time).
    pub fn eval<T: Scalar>(&self, x_f: &[T], tf: T, t0: f64) -> T {
        match self {
            Mayer::FinalTime => tf - t0,
            Mayer::FinalState { weights, target } => {
                let mut s = T::from(0.0);
                for ((&x, &w), &c) in x_f.iter().zip(weights).zip(target) {
                    let d = x - c;
                    s += d * d * (0.5 * w);
                }
                s
            }
        }
    }
}

/// A Lagrange (running) term `L(x, u, t)` of `∫ L dt`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "term", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Lagrange {
    /// `½ Σ_i w_i u_i²` (control effort; Breakwell's ½u²).
    ControlEffort {
        /// One weight per control, `≥ 0`.
        weights: Vec<f64>,
    },
    /// `½ Σ_i w_i (x_i − target_i)²`.
    StateQuadratic {
        /// One weight per state, `≥ 0`.
        weights: Vec<f64>,
        /// One target per state.
        target: Vec<f64>,
    },
    /// `1` (so `∫ L dt = t_f − t_0`, minimum time as a running cost).
    Time,
}

impl Lagrange {
    /// The integrand at `(x, u, t)`.
    pub fn eval<T: Scalar>(&self, x: &[T], u: &[T], _t: T) -> T {
        match self {
            Lagrange::ControlEffort { weights } => {
                let mut s = T::from(0.0);
                for (&u, &w) in u.iter().zip(weights) {
                    s += u * u * (0.5 * w);
                }
                s
            }
            Lagrange::StateQuadratic { weights, target } => {
                let mut s = T::from(0.0);
                for ((&x, &w), &c) in x.iter().zip(weights).zip(target) {
                    let d = x - c;
                    s += d * d * (0.5 * w);
                }
                s
            }
            Lagrange::Time => T::from(1.0),
        }
    }
}

/// The cost `J = Σ Mayer terms + ∫ Σ Lagrange terms dt`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Cost {
    /// End-point terms.
    #[serde(default)]
    pub mayer: Vec<Mayer>,
    /// Running terms.
    #[serde(default)]
    pub lagrange: Vec<Lagrange>,
}

impl Cost {
    /// `J = t_f − t_0`.
    pub fn minimum_time() -> Self {
        Self {
            mayer: vec![Mayer::FinalTime],
            lagrange: Vec::new(),
        }
    }

    /// `J = ∫ ½ Σ w_i u_i² dt`.
    pub fn control_effort(weights: Vec<f64>) -> Self {
        Self {
            mayer: Vec::new(),
            lagrange: vec![Lagrange::ControlEffort { weights }],
        }
    }

    /// Sum of the Mayer terms.
    pub fn mayer_value<T: Scalar>(&self, x_f: &[T], tf: T, t0: f64) -> T {
        let mut s = T::from(0.0);
        for m in &self.mayer {
            s += m.eval(x_f, tf, t0);
        }
        s
    }

    /// Sum of the Lagrange integrands.
    pub fn lagrange_value<T: Scalar>(&self, x: &[T], u: &[T], t: T) -> T {
        let mut s = T::from(0.0);
        for l in &self.lagrange {
            s += l.eval(x, u, t);
        }
        s
    }

    fn validate(&self, dims: ModelDims) -> Result<(), ProblemError> {
        let weights = |field: &str, w: &[f64], n: usize| -> Result<(), ProblemError> {
            finite_vec(field, w, n)?;
            if let Some(i) = w.iter().position(|&w| w < 0.0) {
                return Err(invalid(format!("{field}[{i}]"), "must be non-negative"));
            }
            Ok(())
        };
        for (k, m) in self.mayer.iter().enumerate() {
            if let Mayer::FinalState { weights: w, target } = m {
                weights(&format!("cost.mayer[{k}].weights"), w, dims.n_x)?;
                finite_vec(&format!("cost.mayer[{k}].target"), target, dims.n_x)?;
            }
        }
        for (k, l) in self.lagrange.iter().enumerate() {
            match l {
                Lagrange::ControlEffort { weights: w } => {
                    weights(&format!("cost.lagrange[{k}].weights"), w, dims.n_u)?
                }
                Lagrange::StateQuadratic { weights: w, target } => {
                    weights(&format!("cost.lagrange[{k}].weights"), w, dims.n_x)?;
                    finite_vec(&format!("cost.lagrange[{k}].target"), target, dims.n_x)?;
                }
                Lagrange::Time => {}
            }
        }
        Ok(())
    }
}

/// Conditions at one end of the trajectory (all optional).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Endpoint {
    /// Position `r = x_a` (`n_a` entries). At `t_f` the target is
    /// `position + drift · t_f` when [`Endpoint::drift`] is set.
    pub position: Option<Vec<f64>>,
    /// Velocity of a target moving with `t_f` (final end only): `r(t_f) = p + w t_f`.
    pub drift: Option<Vec<f64>>,
    /// Velocity `ṙ` (the state rates of Sec. 2.3), `n_a` entries.
    pub velocity: Option<Vec<f64>>,
    /// Heading `θ` (rad) of a planar path: the direction of `ṙ`, or the model's
    /// `theta` state. Exclusive with [`Endpoint::velocity`].
    pub heading: Option<f64>,
    /// A window on the speed `‖ṙ‖` (the phantom's soft end speeds of
    /// Sec. 8.3). Exclusive with [`Endpoint::velocity`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<Bound>,
}

impl Endpoint {
    /// Number of conditions on each position component at this end: the position
    /// (1) and its first derivative (velocity or heading, 1).
    fn order(&self) -> usize {
        usize::from(self.position.is_some())
            + usize::from(self.velocity.is_some() || self.heading.is_some())
    }

    fn validate(&self, name: &str, n_a: usize) -> Result<(), ProblemError> {
        if let Some(p) = &self.position {
            finite_vec(&format!("{name}.position"), p, n_a)?;
        }
        if let Some(w) = &self.drift {
            if name == "initial" {
                return Err(invalid(
                    "initial.drift",
                    "a moving target is only allowed at the final time",
                ));
            }
            if self.position.is_none() {
                return Err(invalid(
                    format!("{name}.drift"),
                    "a moving target needs a position",
                ));
            }
            finite_vec(&format!("{name}.drift"), w, n_a)?;
        }
        if let Some(v) = &self.velocity {
            finite_vec(&format!("{name}.velocity"), v, n_a)?;
        }
        if let Some(theta) = self.heading {
            finite(|| format!("{name}.heading"), theta)?;
            if n_a != 2 {
                return Err(invalid(
                    format!("{name}.heading"),
                    format!("a heading needs a planar position (n_a = 2, got {n_a})"),
                ));
            }
            if self.velocity.is_some() {
                return Err(invalid(
                    format!("{name}.heading"),
                    "give either a velocity or a heading, not both",
                ));
            }
        }
        if let Some(b) = self.speed {
            if b.lower.is_nan() || b.upper.is_nan() || b.lower > b.upper || b.upper < 0.0 {
                return Err(ProblemError::EmptyBound {
                    field: format!("{name}.speed"),
                    lower: b.lower,
                    upper: b.upper,
                });
            }
            if self.velocity.is_some() {
                return Err(invalid(
                    format!("{name}.speed"),
                    "give either a velocity or a speed window, not both",
                ));
            }
        }
        Ok(())
    }
}

/// A validated optimal-control problem P1 (Sec. 2.4) for the model `M`.
///
/// Built by [`Problem::builder`]; all fields are read through accessors so a
/// problem stays valid.
#[derive(Debug, Clone, Serialize)]
pub struct Problem<M: Model = AnyModel> {
    model: M,
    t0: f64,
    final_time: FinalTime,
    cost: Cost,
    initial: Endpoint,
    #[serde(rename = "final")]
    terminal: Endpoint,
    state_bounds: Vec<Bound>,
    control_bounds: Vec<Bound>,
    /// Bounds on the controls' time derivatives (the aircraft's `Ṫ`, `ṅ`,
    /// `μ̇`), imposed at the nodes through the differentiation matrix.
    #[serde(skip_serializing_if = "all_free")]
    control_rate_bounds: Vec<Bound>,
    obstacles: Obstacles,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    moving_obstacles: Vec<MovingDisc>,
    #[serde(skip)]
    heading_state: Option<usize>,
}

impl<M: Model> Problem<M> {
    /// A builder for a problem of `model` (minimum time, `t0 = 0`, free `t_f`
    /// guessed at 1, no conditions, bounds or obstacles until set).
    pub fn builder(model: M) -> ProblemBuilder<M> {
        let dims = model.dims();
        ProblemBuilder {
            problem: Problem {
                model,
                t0: 0.0,
                final_time: FinalTime::free(1.0),
                cost: Cost::minimum_time(),
                initial: Endpoint::default(),
                terminal: Endpoint::default(),
                state_bounds: vec![Bound::FREE; dims.n_x],
                control_bounds: vec![Bound::FREE; dims.n_u],
                control_rate_bounds: vec![Bound::FREE; dims.n_u],
                obstacles: Obstacles::default(),
                moving_obstacles: Vec::new(),
                heading_state: None,
            },
            state_bound_error: None,
        }
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The model's dimensions.
    pub fn dims(&self) -> ModelDims {
        self.model.dims()
    }

    /// Initial time `t_0`.
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// The final time (fixed or free). For a free `t_f`, the lower bound is at
    /// least `t_0`.
    pub fn final_time(&self) -> FinalTime {
        self.final_time
    }

    /// The cost.
    pub fn cost(&self) -> &Cost {
        &self.cost
    }

    /// Conditions at `t_0`.
    pub fn initial(&self) -> &Endpoint {
        &self.initial
    }

    /// Conditions at `t_f`.
    pub fn terminal(&self) -> &Endpoint {
        &self.terminal
    }

    /// Bounds on each state (`Bound::FREE` where none).
    pub fn state_bounds(&self) -> &[Bound] {
        &self.state_bounds
    }

    /// Bounds on each control.
    pub fn control_bounds(&self) -> &[Bound] {
        &self.control_bounds
    }

    /// Bounds on each control's time derivative (`Bound::FREE` where none).
    pub fn control_rate_bounds(&self) -> &[Bound] {
        &self.control_rate_bounds
    }

    /// The obstacles the position path must avoid.
    pub fn obstacles(&self) -> &Obstacles {
        &self.obstacles
    }

    /// The time-varying keep-out discs (e.g. another robot's planned
    /// trajectory), each constrained at every node time; the vehicle radius of
    /// [`Problem::obstacles`] is added to their radii.
    pub fn moving_obstacles(&self) -> &[MovingDisc] {
        &self.moving_obstacles
    }

    /// Index of the model's heading state ([`Model::heading_index`]) on a
    /// planar path, if it has one.
    pub fn heading_state(&self) -> Option<usize> {
        self.heading_state
    }

    /// The target position at `t_f = tf`: `p + w tf` (moving target) or `p`.
    pub fn final_position_at(&self, tf: f64) -> Option<Vec<f64>> {
        let p = self.terminal.position.as_ref()?;
        Some(match &self.terminal.drift {
            Some(w) => p.iter().zip(w).map(|(p, w)| p + w * tf).collect(),
            None => p.clone(),
        })
    }

    /// The fewest nodes any polynomial transcription needs for the boundary
    /// conditions: a position polynomial through `n` nodes has `n` coefficients
    /// per component, and the conditions at both ends (position, and velocity or
    /// heading) each take one. Never less than 2 (the two end points).
    pub fn min_nodes(&self) -> usize {
        (self.initial.order() + self.terminal.order()).max(2)
    }

    /// Number of scalar boundary conditions (the `l` of Table 3.1): positions and
    /// velocities per component, one per heading.
    pub fn num_boundary_conditions(&self) -> usize {
        let n_a = self.dims().n_a;
        let count = |e: &Endpoint| {
            n_a * (usize::from(e.position.is_some()) + usize::from(e.velocity.is_some()))
                + usize::from(e.heading.is_some())
        };
        count(&self.initial) + count(&self.terminal)
    }
}

/// The moving discs need a planar path, a start outside each disc at `t0` and
/// a fixed goal outside the point each disc finally holds.
fn validate_moving<M: Model>(p: &Problem<M>, n_a: usize) -> Result<(), ProblemError> {
    if p.moving_obstacles.is_empty() {
        return Ok(());
    }
    if n_a != 2 {
        return Err(invalid(
            "moving_obstacles",
            format!("moving obstacles need a planar position (n_a = 2, got {n_a})"),
        ));
    }
    let rho = p.obstacles.vehicle_radius();
    for (j, d) in p.moving_obstacles.iter().enumerate() {
        if let Some(s) = &p.initial.position
            && d.clearance([s[0], s[1]], p.t0, rho) < 0.0
        {
            return Err(invalid(
                format!("moving_obstacles[{j}]"),
                "covers initial.position at t0",
            ));
        }
        if let (Some(g), None) = (&p.terminal.position, &p.terminal.drift)
            && d.clearance([g[0], g[1]], f64::INFINITY, rho) < 0.0
        {
            return Err(invalid(
                format!("moving_obstacles[{j}]"),
                "finally holds a point that covers final.position",
            ));
        }
    }
    Ok(())
}

/// Builder of [`Problem`]; [`ProblemBuilder::build`] validates everything.
#[derive(Debug, Clone)]
pub struct ProblemBuilder<M: Model = AnyModel> {
    problem: Problem<M>,
    state_bound_error: Option<ProblemError>,
}

impl<M: Model> ProblemBuilder<M> {
    /// Initial time (default 0).
    pub fn t0(mut self, t0: f64) -> Self {
        self.problem.t0 = t0;
        self
    }

    /// Final time (default free, guess 1).
    pub fn final_time(mut self, tf: FinalTime) -> Self {
        self.problem.final_time = tf;
        self
    }

    /// Cost (default minimum time).
    pub fn cost(mut self, cost: Cost) -> Self {
        self.problem.cost = cost;
        self
    }

    /// `r(t_0) = p`.
    pub fn initial_position(mut self, p: Vec<f64>) -> Self {
        self.problem.initial.position = Some(p);
        self
    }

    /// `ṙ(t_0) = v`.
    pub fn initial_velocity(mut self, v: Vec<f64>) -> Self {
        self.problem.initial.velocity = Some(v);
        self
    }

    /// `‖ṙ(t_0)‖` within `window`.
    pub fn initial_speed(mut self, window: Bound) -> Self {
        self.problem.initial.speed = Some(window);
        self
    }

    /// `‖ṙ(t_f)‖` within `window`.
    pub fn final_speed(mut self, window: Bound) -> Self {
        self.problem.terminal.speed = Some(window);
        self
    }

    /// Heading `θ(t_0) = theta` (rad).
    pub fn initial_heading(mut self, theta: f64) -> Self {
        self.problem.initial.heading = Some(theta);
        self
    }

    /// `r(t_f) = p`.
    pub fn final_position(mut self, p: Vec<f64>) -> Self {
        self.problem.terminal.position = Some(p);
        self
    }

    /// A target moving with `t_f`: `r(t_f) = p + w t_f`.
    pub fn final_moving_target(mut self, p: Vec<f64>, w: Vec<f64>) -> Self {
        self.problem.terminal.position = Some(p);
        self.problem.terminal.drift = Some(w);
        self
    }

    /// `ṙ(t_f) = v`.
    pub fn final_velocity(mut self, v: Vec<f64>) -> Self {
        self.problem.terminal.velocity = Some(v);
        self
    }

    /// Heading `θ(t_f) = theta` (rad).
    pub fn final_heading(mut self, theta: f64) -> Self {
        self.problem.terminal.heading = Some(theta);
        self
    }

    /// Bounds on all states (one per state).
    pub fn state_bounds(mut self, bounds: Vec<Bound>) -> Self {
        self.problem.state_bounds = bounds;
        self
    }

    /// Bound on state `i`; an out-of-range `i` is reported by `build`.
    pub fn state_bound(mut self, i: usize, bound: Bound) -> Self {
        match self.problem.state_bounds.get_mut(i) {
            Some(b) => *b = bound,
            None => {
                self.state_bound_error
                    .get_or_insert(ProblemError::Dimension {
                        field: format!("state_bounds[{i}]"),
                        expected: self.problem.state_bounds.len(),
                        got: i + 1,
                    });
            }
        }
        self
    }

    /// Bounds on all controls (one per control).
    pub fn control_bounds(mut self, bounds: Vec<Bound>) -> Self {
        self.problem.control_bounds = bounds;
        self
    }

    /// Bounds on the controls' time derivatives (one per control), imposed at
    /// the nodes: `du/dt = (D u)_k / (t_f − t_0)` with the LGL
    /// differentiation matrix `D` of the nodal controls (Eq. 2.4).
    pub fn control_rate_bounds(mut self, bounds: Vec<Bound>) -> Self {
        self.problem.control_rate_bounds = bounds;
        self
    }

    /// Obstacles (positions must be planar).
    pub fn obstacles(mut self, obstacles: Obstacles) -> Self {
        self.problem.obstacles = obstacles;
        self
    }

    /// Time-varying keep-out discs (positions must be planar), written in the
    /// same [`crate::geometry::ConstraintForm`] as the static obstacles (a transcription
    /// choice: [`crate::transcribe::SolveOptions::obstacle_form`]).
    pub fn moving_obstacles(mut self, discs: Vec<MovingDisc>) -> Self {
        self.problem.moving_obstacles = discs;
        self
    }

    /// Validates and returns the problem.
    ///
    /// # Errors
    ///
    /// A [`ProblemError`] naming the first invalid field: non-finite numbers,
    /// wrong vector lengths, empty bounds, a final time not after `t0`, a heading
    /// on a non-planar path, obstacles for a non-planar path, a start or fixed
    /// goal inside an obstacle (`obstacles[j]`) or outside the state bounds, a
    /// moving disc that covers the start at `t0` or finally covers a fixed goal
    /// (`moving_obstacles[j]`), or invalid model parameters.
    pub fn build(self) -> Result<Problem<M>, ProblemError> {
        if let Some(e) = self.state_bound_error {
            return Err(e);
        }
        let mut p = self.problem;
        p.model.validate()?;
        let dims = p.model.dims();
        validate_dims(dims)?;
        finite(|| "t0".into(), p.t0)?;
        match &mut p.final_time {
            FinalTime::Fixed(tf) => {
                finite(|| "final_time".into(), *tf)?;
                if *tf <= p.t0 {
                    return Err(invalid("final_time", format!("must exceed t0 = {}", p.t0)));
                }
            }
            FinalTime::Free {
                guess,
                lower,
                upper,
            } => {
                finite(|| "final_time.guess".into(), *guess)?;
                if lower.is_nan() {
                    return Err(ProblemError::NonFinite {
                        field: "final_time.lower".into(),
                        value: *lower,
                    });
                }
                if upper.is_nan() || *upper == f64::NEG_INFINITY {
                    return Err(ProblemError::NonFinite {
                        field: "final_time.upper".into(),
                        value: *upper,
                    });
                }
                *lower = lower.max(p.t0);
                if *lower > *upper {
                    return Err(ProblemError::EmptyBound {
                        field: "final_time".into(),
                        lower: *lower,
                        upper: *upper,
                    });
                }
                if *upper <= p.t0 {
                    return Err(invalid(
                        "final_time.upper",
                        format!("must exceed t0 = {}", p.t0),
                    ));
                }
                if *guess <= p.t0 || *guess < *lower || *guess > *upper {
                    return Err(invalid(
                        "final_time.guess",
                        format!("must lie in ({}, {}] and after t0", lower, upper),
                    ));
                }
            }
        }
        p.cost.validate(dims)?;
        p.initial.validate("initial", dims.n_a)?;
        p.terminal.validate("final", dims.n_a)?;
        let bounds = |field: &str, b: &[Bound], n: usize| -> Result<(), ProblemError> {
            if b.len() != n {
                return Err(ProblemError::Dimension {
                    field: field.to_owned(),
                    expected: n,
                    got: b.len(),
                });
            }
            for (i, b) in b.iter().enumerate() {
                if b.lower.is_nan() || b.upper.is_nan() || b.lower > b.upper {
                    return Err(ProblemError::EmptyBound {
                        field: format!("{field}[{i}]"),
                        lower: b.lower,
                        upper: b.upper,
                    });
                }
                if b.lower == f64::INFINITY || b.upper == f64::NEG_INFINITY {
                    return Err(ProblemError::EmptyBound {
                        field: format!("{field}[{i}]"),
                        lower: b.lower,
                        upper: b.upper,
                    });
                }
            }
            Ok(())
        };
        bounds("state_bounds", &p.state_bounds, dims.n_x)?;
        bounds("control_bounds", &p.control_bounds, dims.n_u)?;
        bounds("control_rate_bounds", &p.control_rate_bounds, dims.n_u)?;
        for (name, e) in [("initial", &p.initial), ("final", &p.terminal)] {
            if let (Some(pos), None) = (&e.position, &e.drift) {
                for (i, &v) in pos.iter().enumerate() {
                    if !p.state_bounds[i].contains(v) {
                        return Err(invalid(
                            format!("{name}.position[{i}]"),
                            format!("lies outside state_bounds[{i}]"),
                        ));
                    }
                }
            }
        }
        if !p.obstacles.is_empty() {
            if dims.n_a != 2 {
                return Err(invalid(
                    "obstacles",
                    format!(
                        "obstacles need a planar position (n_a = 2, got {})",
                        dims.n_a
                    ),
                ));
            }
            for (name, e) in [("initial", &p.initial), ("final", &p.terminal)] {
                if let (Some(pos), None) = (&e.position, &e.drift)
                    && let Some(j) = p.obstacles.first_containing([pos[0], pos[1]])
                {
                    return Err(ProblemError::InsideObstacle {
                        field: format!("{name}.position"),
                        obstacle: j,
                    });
                }
            }
        }
        validate_moving(&p, dims.n_a)?;
        p.heading_state = p
            .model
            .heading_index()
            .filter(|&i| dims.n_a == 2 && i < dims.n_x);
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacle;
    use crate::model::{DoubleIntegrator, Unicycle};

    fn robot() -> ProblemBuilder<Unicycle> {
        let obstacles = Obstacles::new(
            vec![
                Obstacle::circle([5.0, 5.0], 2.0, 0.0).unwrap(),
                Obstacle::circle([8.0, 2.0], 1.0, 0.0).unwrap(),
            ],
            0.0,
        )
        .unwrap();
        Problem::builder(Unicycle::default())
            .final_time(FinalTime::free(120.0))
            .initial_position(vec![1.0, 1.0])
            .initial_heading(0.7)
            .final_position(vec![9.0, 9.0])
            .obstacles(obstacles)
    }

    fn field(e: ProblemError) -> String {
        match e {
            ProblemError::NonFinite { field, .. }
            | ProblemError::EmptyBound { field, .. }
            | ProblemError::Dimension { field, .. }
            | ProblemError::InsideObstacle { field, .. }
            | ProblemError::Invalid { field, .. } => field,
            ProblemError::ModelSize { field, .. } => field.to_owned(),
            ProblemError::Model(m) => format!("model: {m}"),
        }
    }

    /// A chain of integrators with `n_x` states, `n_a` of them positions.
    #[derive(Debug, Clone)]
    struct Chain {
        n_x: usize,
        n_a: usize,
    }

    impl Model for Chain {
        fn dims(&self) -> ModelDims {
            ModelDims {
                n_x: self.n_x,
                n_u: 1,
                n_a: self.n_a,
                n_flat_eq: 0,
            }
        }
        fn state_names(&self) -> Vec<String> {
            (0..self.n_x).map(|i| format!("x{i}")).collect()
        }
        fn control_names(&self) -> Vec<String> {
            vec!["u".into()]
        }
        fn dynamics<T: Scalar>(&self, x: &[T], u: &[T], _t: T, dx: &mut [T]) {
            dx[..self.n_x - 1].copy_from_slice(&x[1..self.n_x]);
            dx[self.n_x - 1] = u[0];
        }
        fn flat_map<T: Scalar>(
            &self,
            r: &[T],
            rd: &[T],
            rdd: &[T],
            _t: T,
            x: &mut [T],
            u: &mut [T],
        ) {
            x.fill(T::from(0.0));
            x[..self.n_a].copy_from_slice(r);
            let _ = (rd, rdd);
            u[0] = T::from(0.0);
        }
    }

    #[test]
    fn model_sizes_beyond_the_local_buffers_are_named_errors() {
        let build = |n_x, n_a| {
            Problem::builder(Chain { n_x, n_a })
                .final_time(FinalTime::Fixed(1.0))
                .initial_position(vec![0.0; n_a])
                .final_position(vec![1.0; n_a])
                .build()
        };
        assert!(build(12, 1).is_ok());
        match build(13, 1) {
            Err(ProblemError::ModelSize {
                field, max, got, ..
            }) => assert_eq!((field, max, got), ("model.n_x", 12, 13)),
            other => panic!("expected a ModelSize error, got {other:?}"),
        }
        assert_eq!(field(build(6, 4).unwrap_err()), "model.n_a");
        let e = build(13, 1).unwrap_err().to_string();
        assert!(e.contains("model.n_x") && e.contains("13"), "{e}");
    }

    #[test]
    fn valid_robot_problem() {
        let p = robot().build().unwrap();
        assert_eq!(p.heading_state(), Some(2));
        assert_eq!(p.min_nodes(), 3);
        assert_eq!(p.num_boundary_conditions(), 5);
        assert_eq!(p.final_time().bounds(), (0.0, f64::INFINITY));
    }

    #[test]
    fn errors_name_the_field() {
        let cases: Vec<(ProblemBuilder<Unicycle>, &str)> = vec![
            (
                robot().initial_position(vec![1.0, f64::NAN]),
                "initial.position[1]",
            ),
            (robot().initial_position(vec![1.0]), "initial.position"),
            (
                robot().final_velocity(vec![0.0, f64::INFINITY]),
                "final.velocity[1]",
            ),
            (robot().initial_heading(f64::NAN), "initial.heading"),
            (
                robot().final_time(FinalTime::Free {
                    guess: 1.0,
                    lower: 0.0,
                    upper: f64::NAN,
                }),
                "final_time.upper",
            ),
            (
                robot().final_time(FinalTime::Free {
                    guess: 5.0,
                    lower: 3.0,
                    upper: 2.0,
                }),
                "final_time",
            ),
            (
                robot().final_time(FinalTime::free(-1.0)),
                "final_time.guess",
            ),
            (robot().final_time(FinalTime::Fixed(0.0)), "final_time"),
            (robot().t0(f64::INFINITY), "t0"),
            (
                robot().control_bounds(vec![
                    Bound {
                        lower: 1.0,
                        upper: 0.0,
                    };
                    2
                ]),
                "control_bounds[0]",
            ),
            (robot().control_bounds(vec![Bound::FREE]), "control_bounds"),
            (
                robot().state_bound(
                    2,
                    Bound {
                        lower: 0.0,
                        upper: f64::NAN,
                    },
                ),
                "state_bounds[2]",
            ),
            (robot().state_bound(7, Bound::FREE), "state_bounds[7]"),
            (
                robot().state_bound(
                    0,
                    Bound {
                        lower: 2.0,
                        upper: 10.0,
                    },
                ),
                "initial.position[0]",
            ),
            (robot().final_position(vec![5.0, 5.5]), "final.position"),
            (robot().initial_position(vec![8.0, 2.5]), "initial.position"),
            (
                robot().cost(Cost::control_effort(vec![1.0])),
                "cost.lagrange[0].weights",
            ),
            (
                robot().cost(Cost::control_effort(vec![1.0, -1.0])),
                "cost.lagrange[0].weights[1]",
            ),
            (robot().initial_velocity(vec![0.1, 0.0]), "initial.heading"),
        ];
        for (k, (b, want)) in cases.into_iter().enumerate() {
            let e = b.build().expect_err(want);
            assert_eq!(field(e), want, "case {k}");
        }
    }

    #[test]
    fn inside_obstacle_names_the_obstacle() {
        let e = robot()
            .initial_position(vec![8.0, 2.5])
            .build()
            .unwrap_err();
        assert_eq!(
            e,
            ProblemError::InsideObstacle {
                field: "initial.position".into(),
                obstacle: 1
            }
        );
        assert_eq!(e.to_string(), "initial.position lies inside obstacles[1]");
    }

    #[test]
    fn moving_target_and_dimension_errors() {
        let di = || Problem::builder(DoubleIntegrator::new(1).unwrap());
        let p = di()
            .final_moving_target(vec![1.0], vec![0.5])
            .build()
            .unwrap();
        assert_eq!(p.final_position_at(2.0), Some(vec![2.0]));
        let mut b = di().initial_position(vec![0.0]);
        b.problem.initial.drift = Some(vec![1.0]);
        assert_eq!(field(b.build().unwrap_err()), "initial.drift");
        assert_eq!(
            field(di().initial_heading(0.0).build().unwrap_err()),
            "initial.heading"
        );
        let obstacles =
            Obstacles::new(vec![Obstacle::circle([5.0, 5.0], 1.0, 0.0).unwrap()], 0.0).unwrap();
        assert_eq!(
            field(di().obstacles(obstacles).build().unwrap_err()),
            "obstacles"
        );
        let e = Problem::builder(DoubleIntegrator { dim: 4 })
            .build()
            .unwrap_err();
        assert!(matches!(e, ProblemError::Model(_)));
    }

    #[test]
    fn cost_terms_evaluate() {
        let c = Cost::control_effort(vec![2.0]);
        assert_eq!(c.lagrange_value(&[0.0], &[3.0], 0.0), 9.0);
        assert_eq!(Cost::minimum_time().mayer_value(&[0.0], 5.0, 1.0), 4.0);
        let m = Mayer::FinalState {
            weights: vec![2.0, 0.0],
            target: vec![1.0, 0.0],
        };
        assert_eq!(m.eval(&[3.0, 7.0], 0.0, 0.0), 4.0);
    }
}

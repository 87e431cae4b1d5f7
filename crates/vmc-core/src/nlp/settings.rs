//! Settings of the SQP solver: one struct, every default stated on its field.

use serde::{Deserialize, Serialize};

use super::interrupt::Interrupt;

/// How the QP Hessian `B ≈ ∇²L` is obtained.
///
/// Serialized in snake_case (`"bfgs"`); the PascalCase names of earlier
/// releases (`"Bfgs"`) are still read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HessianMode {
    /// The problem's choice ([`super::NlpProblem::preferred_hessian`]) if it
    /// provides a Hessian, else [`HessianMode::Bfgs`].
    #[default]
    #[serde(alias = "Auto")]
    Auto,
    /// Dense damped BFGS (Powell 1978), started from a scaled identity; always
    /// positive definite. Good for `n` up to a few hundred.
    #[serde(alias = "Bfgs")]
    Bfgs,
    /// The problem's exact Lagrangian Hessian ([`super::NlpProblem::hessian_values`]),
    /// kept in its sparsity pattern and made positive definite by an
    /// augmented-Lagrangian term or the smallest tried diagonal shift
    /// `delta I` for which a Cholesky factorization succeeds.
    #[serde(alias = "Exact")]
    Exact,
    /// [`HessianMode::Bfgs`] until the active set settles, then
    /// [`HessianMode::Exact`] for the fast local convergence of Newton steps;
    /// an iteration whose Newton step the line search would shorten is done
    /// again with BFGS, and an exact Hessian that needs a diagonal shift
    /// hands the next iteration back to BFGS (see the [module docs](super)).
    /// Needs a Hessian; above 200 variables it is BFGS alone unless the
    /// convexifier's pattern is the whole triangle (Jacobian rows whose
    /// products fill a quarter of it, as the LGL baseline's do, up to 2 100
    /// variables).
    #[serde(alias = "Hybrid")]
    Hybrid,
}

/// Invalid settings (the field is named in the message).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SettingsError {
    /// A field has a value outside its admissible range.
    #[error("invalid setting `{field}`: {reason}")]
    Invalid {
        /// Name of the offending field.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
}

/// Settings of [`super::SqpSolver`].
///
/// Tolerances refer to the *scaled* problem (the objective and each
/// constraint whose largest gradient entry at `x0` exceeds
/// [`SqpSettings::scaling_max_gradient`] multiplied by the factor that makes
/// it that threshold, for a constraint [`SqpSettings::scaling_target_gradient`]); stationarity is additionally divided
/// by IPOPT's multiplier-size factor `s_d = max(1, ||y||_1 / (100 (m + n)))`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SqpSettings {
    /// Maximum number of SQP iterations. Default `200`.
    pub max_iter: usize,
    /// Maximum wall time in seconds (checked between iterations and passed to
    /// every QP). Default `f64::INFINITY` (serialized as `null`).
    #[serde(with = "inf_as_null")]
    pub max_time: f64,
    /// Stationarity tolerance `||∇L||_inf / s_d` (scaled). Default `1e-8`.
    pub tol: f64,
    /// Primal feasibility tolerance on scaled constraints (max violation).
    /// Default `1e-8`.
    pub tol_feasibility: f64,
    /// Complementarity tolerance `max |mu_i c_i|, |z (x - bound)|` (scaled).
    /// Default `1e-8`.
    pub tol_complementarity: f64,
    /// Looser tolerance (all three measures) for [`super::Status::SolvedAcceptable`].
    /// Default `1e-5`.
    pub acceptable_tol: f64,
    /// Consecutive iterations meeting `acceptable_tol` without meeting `tol`
    /// after which the solver stops with `SolvedAcceptable`. Default `15`.
    pub acceptable_iter: usize,
    /// Hessian approximation. Default [`HessianMode::Auto`].
    pub hessian: HessianMode,
    /// A function (the objective, a constraint) whose gradient at `x0` has
    /// an entry larger than this is scaled (IPOPT's
    /// `nlp_scaling_max_gradient`). Default `100.0`.
    pub scaling_max_gradient: f64,
    /// The largest gradient entry at `x0` of a constraint that
    /// [`SqpSettings::scaling_max_gradient`] scales: its factor is this over
    /// its largest entry (the objective is brought to the threshold itself,
    /// whatever this is). The default, equal to the threshold, is IPOPT's
    /// rule, under which the trajectory NLPs were tuned; `vmc.minimize` (the
    /// general NLPs of Python users) uses `1.0`, which brings the rows that
    /// need scaling at all to the objective's size rather than just under
    /// the threshold: HS106 and HS116 (variables of 10 to 10⁴, multipliers
    /// to 10³) end at `max_iter` 13 % and 9 % above the optimum with IPOPT's
    /// rule and reach it with `1.0`. Default `100.0`; at most
    /// `scaling_max_gradient`.
    pub scaling_target_gradient: f64,
    /// Smallest scaling factor applied. Default `1e-8`.
    pub scaling_min_factor: f64,
    /// Armijo constant of the merit line search. Default `1e-4`.
    pub armijo: f64,
    /// Backtracking factor of the line search. Default `0.5`.
    pub backtrack: f64,
    /// Smallest step length before the line search fails. Default `1e-10`.
    pub min_step: f64,
    /// Try a second-order correction when the full step is rejected.
    /// Default `true`.
    pub second_order_correction: bool,
    /// Initial ℓ1 penalty parameter `nu`. Default `1.0`.
    pub penalty_init: f64,
    /// Penalty values above this end the solve as locally infeasible (if
    /// infeasible) or with a numerical error. Default `1e10`.
    pub penalty_max: f64,
    /// Leave inequality constraints that cannot become active within the
    /// predicted step out of the QP (working-set prediction). Default `true`.
    pub working_set: bool,
    /// Safety factor on the predicted step length used by the working-set
    /// rule: constraint `i` is omitted when `c_i + factor ||d_prev||_inf ||∇c_i||_1 < 0`.
    /// Default `3.0`.
    pub working_set_factor: f64,
    /// Try the equality-constrained QP of the last QP's active set before the
    /// full QP, and keep its solution when it satisfies the full QP's
    /// optimality conditions (active-set prediction, module docs). Default `true`.
    pub active_set_prediction: bool,
    /// Bound the QP step after a short line-search step (the step bound of
    /// the module docs). Default `true`.
    pub step_bound: bool,
    /// Reuse the Clarabel solver (update data instead of rebuilding) when the
    /// QP structure did not change. Default `true`.
    pub qp_reuse: bool,
    /// Clarabel tolerance used far from the solution (gap and feasibility).
    /// Default `1e-6`.
    pub qp_tol_loose: f64,
    /// Clarabel tolerance used near the solution. Default `1e-10`.
    pub qp_tol_tight: f64,
    /// Maximum Clarabel iterations per QP. Default `100`.
    pub qp_max_iter: u32,
    /// Clarabel's data equilibration (Ruiz scaling). Default `true`.
    pub qp_equilibrate: bool,
    /// Print one line per iteration to stderr (or to the sink given to
    /// [`super::SqpSolver::set_log_sink`]). Default `false`.
    pub verbose: bool,
    /// Keep the BFGS matrix of the previous solve for a warm start of the same
    /// problem structure. Default `true`.
    pub warm_start_hessian: bool,
    /// Polled once per iteration; when raised the solve ends with
    /// [`super::Status::Interrupted`]. Default: never (not serialized).
    #[serde(skip)]
    pub interrupt: Interrupt,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iter: 200,
            max_time: f64::INFINITY,
            tol: 1e-8,
            tol_feasibility: 1e-8,
            tol_complementarity: 1e-8,
            acceptable_tol: 1e-5,
            acceptable_iter: 15,
            hessian: HessianMode::Auto,
            scaling_max_gradient: 100.0,
            scaling_target_gradient: 100.0,
            scaling_min_factor: 1e-8,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-10,
            second_order_correction: true,
            penalty_init: 1.0,
            penalty_max: 1e10,
            working_set: true,
            working_set_factor: 3.0,
            active_set_prediction: true,
            step_bound: true,
            qp_reuse: true,
            qp_tol_loose: 1e-6,
            qp_tol_tight: 1e-10,
            qp_max_iter: 100,
            qp_equilibrate: true,
            verbose: false,
            warm_start_hessian: true,
            interrupt: Interrupt::default(),
        }
    }
}

fn positive(field: &'static str, v: f64) -> Result<(), SettingsError> {
    if v.is_nan() || v <= 0.0 {
        return Err(SettingsError::Invalid {
            field,
            reason: format!("must be positive, got {v}"),
        });
    }
    Ok(())
}

fn finite_positive(field: &'static str, v: f64) -> Result<(), SettingsError> {
    positive(field, v)?;
    if !v.is_finite() {
        return Err(SettingsError::Invalid {
            field,
            reason: "must be finite".into(),
        });
    }
    Ok(())
}

fn open_unit(field: &'static str, v: f64) -> Result<(), SettingsError> {
    if !(v > 0.0 && v < 1.0) {
        return Err(SettingsError::Invalid {
            field,
            reason: format!("must lie in (0, 1), got {v}"),
        });
    }
    Ok(())
}

impl SqpSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`SettingsError::Invalid`] naming the first offending field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        positive("max_time", self.max_time)?;
        finite_positive("tol", self.tol)?;
        finite_positive("tol_feasibility", self.tol_feasibility)?;
        finite_positive("tol_complementarity", self.tol_complementarity)?;
        finite_positive("acceptable_tol", self.acceptable_tol)?;
        finite_positive("scaling_max_gradient", self.scaling_max_gradient)?;
        finite_positive("scaling_target_gradient", self.scaling_target_gradient)?;
        if self.scaling_target_gradient > self.scaling_max_gradient {
            return Err(SettingsError::Invalid {
                field: "scaling_target_gradient",
                reason: format!(
                    "must be <= scaling_max_gradient ({}), got {}",
                    self.scaling_max_gradient, self.scaling_target_gradient
                ),
            });
        }
        finite_positive("scaling_min_factor", self.scaling_min_factor)?;
        open_unit("armijo", self.armijo)?;
        open_unit("backtrack", self.backtrack)?;
        open_unit("min_step", self.min_step)?;
        finite_positive("penalty_init", self.penalty_init)?;
        finite_positive("penalty_max", self.penalty_max)?;
        finite_positive("working_set_factor", self.working_set_factor)?;
        finite_positive("qp_tol_loose", self.qp_tol_loose)?;
        finite_positive("qp_tol_tight", self.qp_tol_tight)?;
        if self.qp_max_iter == 0 {
            return Err(SettingsError::Invalid {
                field: "qp_max_iter",
                reason: "must be at least 1".into(),
            });
        }
        if self.penalty_max < self.penalty_init {
            return Err(SettingsError::Invalid {
                field: "penalty_max",
                reason: "must be >= penalty_init".into(),
            });
        }
        Ok(())
    }

    /// A builder starting from the defaults.
    pub fn builder() -> SqpSettingsBuilder {
        SqpSettingsBuilder(Self::default())
    }
}

/// Builder of [`SqpSettings`]; [`SqpSettingsBuilder::build`] validates.
#[derive(Debug, Clone)]
pub struct SqpSettingsBuilder(SqpSettings);

macro_rules! setter {
    ($($name:ident: $t:ty),* $(,)?) => {
        $(
            #[doc = concat!("Sets [`SqpSettings::", stringify!($name), "`].")]
            pub fn $name(mut self, v: $t) -> Self {
                self.0.$name = v;
                self
            }
        )*
    };
}

impl SqpSettingsBuilder {
    setter!(
        max_iter: usize,
        max_time: f64,
        tol: f64,
        tol_feasibility: f64,
        tol_complementarity: f64,
        acceptable_tol: f64,
        acceptable_iter: usize,
        hessian: HessianMode,
        scaling_max_gradient: f64,
        scaling_target_gradient: f64,
        armijo: f64,
        backtrack: f64,
        min_step: f64,
        second_order_correction: bool,
        penalty_init: f64,
        penalty_max: f64,
        working_set: bool,
        working_set_factor: f64,
        active_set_prediction: bool,
        step_bound: bool,
        qp_reuse: bool,
        qp_tol_loose: f64,
        qp_tol_tight: f64,
        qp_max_iter: u32,
        qp_equilibrate: bool,
        verbose: bool,
        warm_start_hessian: bool,
        interrupt: Interrupt,
    );

    /// Validates and returns the settings.
    ///
    /// # Errors
    /// [`SettingsError::Invalid`] naming the first offending field.
    pub fn build(self) -> Result<SqpSettings, SettingsError> {
        self.0.validate()?;
        Ok(self.0)
    }
}

/// JSON has no infinity: `+inf` is written as `null` and read back.
pub(crate) mod inf_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_some(v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hessian_modes_are_snake_case_and_read_the_old_names() {
        for (mode, name, old) in [
            (HessianMode::Auto, "auto", "Auto"),
            (HessianMode::Bfgs, "bfgs", "Bfgs"),
            (HessianMode::Exact, "exact", "Exact"),
            (HessianMode::Hybrid, "hybrid", "Hybrid"),
        ] {
            assert_eq!(serde_json::to_string(&mode).unwrap(), format!("\"{name}\""));
            for spelling in [name, old] {
                let back: HessianMode = serde_json::from_str(&format!("\"{spelling}\"")).unwrap();
                assert_eq!(back, mode);
            }
        }
        assert!(serde_json::from_str::<HessianMode>("\"BFGS\"").is_err());
    }
}

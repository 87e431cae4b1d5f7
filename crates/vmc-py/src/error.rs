//! One place that maps every core error to a typed Python exception.
//!
//! Bad input becomes [`InvalidInputError`], a `ValueError` subclass, so callers
//! may catch either. Its attributes say what was rejected: `field` (the input
//! path the core names, e.g. `initial.position`, `check_tolerance.obstacle`),
//! `expected` and `got` where the core knows them, and `reason`; `str(exc)` is
//! the core's message. A failure that is not the caller's input (a singular
//! system at an iterate, a panicked batch item, a solve the caller asked to
//! raise on) becomes [`SolverError`].
//!
//! Every variant of every core error has its own arm below. The core's enums
//! are `#[non_exhaustive]`, so stable Rust demands a wildcard arm; building
//! with `RUSTFLAGS="--cfg exhaustive_check" cargo +nightly check -p vmc-py`
//! turns a variant the wildcard would swallow into an error. Variants that
//! need nothing special are named beside the wildcard all the same, so that
//! each one is seen to be decided.
#![cfg_attr(exhaustive_check, deny(non_exhaustive_omitted_patterns))]

use std::fmt::Display;

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use vmc_core::batch::{BatchError, BatchSetupError};
use vmc_core::bspline::BSplineError;
use vmc_core::collocation::CollocationError;
use vmc_core::geometry::GeometryError;
use vmc_core::lvlh::LvlhError;
use vmc_core::mc::McError;
use vmc_core::model::ModelError;
use vmc_core::nlp::{EvalError, SettingsError};
use vmc_core::problem::ProblemError;
use vmc_core::solution::SolutionError;
use vmc_core::transcribe::TranscribeError;
use vmc_core::transcribe::bvmc_lemmas::SplineLemmaError;
use vmc_core::transcribe::vmc_lemmas::LemmaError;

create_exception!(
    vmc,
    InvalidInputError,
    PyValueError,
    "An argument was rejected by validation (a ValueError).\n\n\
     `field` names the rejected input (e.g. 'initial.position', 'nodes'), \
     `expected` and `got` hold the requirement and the value given where known \
     (an int for an exact length or count, a (min, max) tuple for an inclusive \
     range with None for an open end, a str for a requirement such as 'finite'; \
     a pair of floats given is an interval or a bound), and `reason` says what \
     is wrong; each is None when unknown."
);
create_exception!(
    vmc,
    SolverError,
    PyRuntimeError,
    "A solve failed for a reason other than bad input, or the caller asked for an \
     exception instead of a status.\n\n`solution` holds the best iterate and \
     `status` its status name when a solve returned one (None otherwise)."
);

/// A value of `expected` or `got`.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// An exact count or length.
    Int(i64),
    /// A number given.
    Float(f64),
    /// A requirement in words (`finite`, `positive`) or a text given.
    Text(String),
    /// An inclusive range of counts; `None` is an open end.
    Range(Option<i64>, Option<i64>),
    /// Two numbers: an interval or a bound `(lower, upper)`.
    Pair(f64, f64),
}

impl Value {
    /// A count or length.
    pub fn count(n: usize) -> Self {
        Value::Int(Value::to_i64(n))
    }

    fn range(min: usize, max: usize) -> Self {
        Value::Range(Some(Value::to_i64(min)), Some(Value::to_i64(max)))
    }

    /// At least `min`.
    pub fn at_least(min: usize) -> Self {
        Value::Range(Some(Value::to_i64(min)), None)
    }

    fn to_i64(n: usize) -> i64 {
        i64::try_from(n).unwrap_or(i64::MAX)
    }

    /// A requirement in words or a text given.
    pub fn text(s: impl Into<String>) -> Self {
        Value::Text(s.into())
    }

    fn to_object<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        use pyo3::IntoPyObjectExt;
        match self {
            Value::Int(n) => n.into_bound_py_any(py),
            Value::Float(x) => x.into_bound_py_any(py),
            Value::Text(s) => s.into_bound_py_any(py),
            Value::Range(lo, hi) => (*lo, *hi).into_bound_py_any(py),
            Value::Pair(a, b) => (*a, *b).into_bound_py_any(py),
        }
    }
}

/// A rejected input: the message and the attributes of its [`InvalidInputError`].
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    message: String,
    field: Option<String>,
    expected: Option<Value>,
    got: Option<Value>,
    reason: String,
}

impl Rejected {
    /// `message` as it is, no field known; the reason is the message.
    pub fn message(message: impl Display) -> Self {
        let message = message.to_string();
        Self {
            reason: message.clone(),
            message,
            field: None,
            expected: None,
            got: None,
        }
    }

    /// The message `"{field}: {reason}"`.
    pub fn at(field: impl Into<String>, reason: impl Display) -> Self {
        let field = field.into();
        let reason = reason.to_string();
        Self {
            message: format!("{field}: {reason}"),
            field: Some(field),
            expected: None,
            got: None,
            reason,
        }
    }

    /// The core's `message` about `field`: the reason is the message without
    /// the field it opens with (`"{field}: "` or `"{field} "`).
    fn core(message: impl Display, field: impl Into<String>) -> Self {
        let message = message.to_string();
        let field = field.into();
        let reason = message
            .strip_prefix(field.as_str())
            .and_then(|rest| rest.strip_prefix(": ").or_else(|| rest.strip_prefix(' ')))
            .unwrap_or(&message)
            .to_owned();
        Self {
            message,
            field: Some(field),
            expected: None,
            got: None,
            reason,
        }
    }

    /// Names the field (the message is unchanged).
    pub fn field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }

    /// The requirement.
    pub fn expected(mut self, v: Value) -> Self {
        self.expected = Some(v);
        self
    }

    /// The value given.
    pub fn got(mut self, v: Value) -> Self {
        self.got = Some(v);
        self
    }

    /// Replaces the reason.
    pub fn reason(mut self, reason: impl Into<String>) -> Self {
        self.reason = reason.into();
        self
    }

    /// The same rejection inside `parent`: the field becomes `parent.field`
    /// (or `parent`), the message `message` (what the caller shows).
    fn within(mut self, parent: &str, message: impl Display) -> Self {
        self.field = Some(match self.field {
            Some(f) => format!("{parent}.{f}"),
            None => parent.to_owned(),
        });
        self.message = message.to_string();
        self
    }

    /// The message `"{prefix}: {message}"`, the attributes unchanged.
    pub fn prefixed(mut self, prefix: &str) -> Self {
        self.message = format!("{prefix}: {}", self.message);
        self
    }
}

impl From<Rejected> for PyErr {
    fn from(r: Rejected) -> PyErr {
        Python::attach(|py| {
            let err = InvalidInputError::new_err(r.message);
            let value = err.value(py);
            let set = || -> PyResult<()> {
                value.setattr("field", r.field)?;
                value.setattr("expected", r.expected.map(|v| v.to_object(py)).transpose()?)?;
                value.setattr("got", r.got.map(|v| v.to_object(py)).transpose()?)?;
                value.setattr("reason", r.reason)
            };
            match set() {
                Ok(()) => err,
                Err(e) => e,
            }
        })
    }
}

/// `InvalidInputError("{field}: {reason}")` naming `field`.
pub fn invalid_at(field: impl Into<String>, reason: impl Display) -> PyErr {
    Rejected::at(field, reason).into()
}

/// A [`SolverError`] with `message` and no solution attached.
pub fn solver_error(message: impl Display) -> PyErr {
    SolverError::new_err(message.to_string())
}

/// A [`SolverError`] carrying `solution` (the best iterate) and its `status`.
pub fn solve_failed(py: Python<'_>, message: String, status: String, solution: Py<PyAny>) -> PyErr {
    let err = SolverError::new_err(message);
    let value = err.value(py);
    let set = || -> PyResult<()> {
        value.setattr("status", status)?;
        value.setattr("solution", solution)
    };
    match set() {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// What a core error says about the input, or that it is not about the input.
enum Mapped {
    Invalid(Rejected),
    Solver(String),
}

impl From<Mapped> for PyErr {
    fn from(m: Mapped) -> PyErr {
        match m {
            Mapped::Invalid(r) => r.into(),
            Mapped::Solver(message) => solver_error(message),
        }
    }
}

/// Maps a core error to its Python exception.
pub trait IntoPyErr {
    /// The Python exception for this error.
    fn into_py_err(self) -> PyErr;
}

/// `result.map_err(IntoPyErr::into_py_err)` in one call.
pub fn py_err<T, E: IntoPyErr>(result: Result<T, E>) -> PyResult<T> {
    result.map_err(IntoPyErr::into_py_err)
}

/// A number that must be finite.
fn non_finite(message: impl Display, field: impl Into<String>, value: f64) -> Rejected {
    Rejected::core(message, field)
        .expected(Value::text("finite"))
        .got(Value::Float(value))
}

/// A number outside its range (`requirement`, e.g. `positive`).
fn out_of_range(
    message: impl Display,
    field: impl Into<String>,
    requirement: &str,
    value: f64,
) -> Rejected {
    Rejected::core(message, field)
        .expected(Value::text(requirement))
        .got(Value::Float(value))
}

/// A bound `[lower, upper]` that is empty.
fn empty_bound(
    message: impl Display,
    field: impl Into<String>,
    lower: f64,
    upper: f64,
) -> Rejected {
    Rejected::core(message, field)
        .expected(Value::text("lower <= upper"))
        .got(Value::Pair(lower, upper))
}

/// A length or count that must equal `expected`.
fn length(
    message: impl Display,
    field: impl Into<String>,
    expected: usize,
    got: usize,
) -> Rejected {
    Rejected::core(message, field)
        .expected(Value::count(expected))
        .got(Value::count(got))
}

/// A count below `min`.
fn too_few(message: impl Display, field: impl Into<String>, min: usize, got: usize) -> Rejected {
    Rejected::core(message, field)
        .expected(Value::at_least(min))
        .got(Value::count(got))
}

fn collocation(e: &CollocationError) -> Rejected {
    let message = e.to_string();
    match *e {
        CollocationError::DegreeOutOfRange { n, min, max } => Rejected::core(message, "n")
            .expected(Value::range(min, max))
            .got(Value::count(n)),
        CollocationError::InvalidInterval { t0, tf } => Rejected::core(message, "interval")
            .expected(Value::text("finite with t0 < tf"))
            .got(Value::Pair(t0, tf)),
        CollocationError::NoNodes => too_few(message, "nodes", 1, 0),
        CollocationError::NonFiniteNode { index, value } => {
            non_finite(message, format!("nodes[{index}]"), value)
        }
        CollocationError::DuplicateNodes { second, value, .. } => {
            Rejected::core(message, format!("nodes[{second}]"))
                .expected(Value::text("distinct nodes"))
                .got(Value::Float(value))
        }
        CollocationError::LengthMismatch {
            what,
            expected,
            actual,
        } => length(message, what, expected, actual),
        CollocationError::NonFinitePoint { index, value } => {
            non_finite(message, format!("points[{index}]"), value)
        }
        CollocationError::DerivativeOrder { order, max } => Rejected::core(message, "derivative")
            .expected(Value::range(0, max))
            .got(Value::count(order)),
        _ => Rejected::message(message),
    }
}

fn bspline(e: &BSplineError) -> Rejected {
    let message = e.to_string();
    match *e {
        BSplineError::DegreeTooHigh { degree, max } => Rejected::core(message, "degree")
            .expected(Value::range(0, max))
            .got(Value::count(degree)),
        BSplineError::TooFewControlPoints { degree, n_control } => {
            too_few(message, "n_control", degree + 1, n_control)
        }
        BSplineError::InvalidInterval { t0, tf } => Rejected::core(message, "interval")
            .expected(Value::text("finite with t0 < tf and distinct knots"))
            .got(Value::Pair(t0, tf)),
        BSplineError::TimeOutOfRange { t, t0, tf } => Rejected::core(message, "t")
            .expected(Value::Pair(t0, tf))
            .got(Value::Float(t)),
        BSplineError::LengthMismatch {
            what,
            expected,
            actual,
        } => length(message, what, expected, actual),
        _ => Rejected::message(message),
    }
}

fn geometry(e: &GeometryError) -> Rejected {
    let message = e.to_string();
    match e {
        GeometryError::NonFinite { field, value } => non_finite(message, field.clone(), *value),
        GeometryError::OutOfRange {
            field,
            requirement,
            value,
        } => out_of_range(message, field.clone(), requirement, *value),
        GeometryError::TooFewVertices { count } => too_few(message, "vertices", 3, *count),
        GeometryError::NonConvex { index } => Rejected::core(message, "vertices")
            .field(format!("vertices[{index}]"))
            .expected(Value::text("convex")),
        GeometryError::Degenerate { index } => {
            Rejected::core(message, "vertices").field(format!("vertices[{index}]"))
        }
        GeometryError::TooFewSamples { field, min, got } => too_few(message, *field, *min, *got),
        GeometryError::LengthMismatch {
            field,
            expected,
            got,
        } => length(message, *field, *expected, *got),
        _ => Rejected::message(message),
    }
}

/// A geometry error of the item `parent` (e.g. `obstacles[1]`), the message
/// prefixed with it.
pub fn geometry_within(parent: &str, e: &GeometryError) -> PyErr {
    geometry(e).within(parent, format!("{parent}: {e}")).into()
}

fn model(e: &ModelError) -> Rejected {
    let message = e.to_string();
    match e {
        ModelError::NonFinite { field, value } => non_finite(message, field.clone(), *value),
        ModelError::OutOfRange {
            field,
            requirement,
            value,
        } => out_of_range(message, field.clone(), requirement, *value),
        ModelError::EmptyBound {
            field,
            lower,
            upper,
        } => empty_bound(message, field.clone(), *lower, *upper),
        _ => Rejected::message(message),
    }
}

fn problem(e: &ProblemError) -> Rejected {
    let message = e.to_string();
    match e {
        ProblemError::NonFinite { field, value } => non_finite(message, field.clone(), *value),
        ProblemError::EmptyBound {
            field,
            lower,
            upper,
        } => empty_bound(message, field.clone(), *lower, *upper),
        ProblemError::Dimension {
            field,
            expected,
            got,
        } => length(message, field.clone(), *expected, *got),
        ProblemError::InsideObstacle { field, obstacle } => Rejected::core(message, field.clone())
            .expected(Value::text("outside every obstacle"))
            .reason(format!("lies inside obstacles[{obstacle}]")),
        ProblemError::Invalid { field, .. } => Rejected::core(message, field.clone()),
        ProblemError::Model(inner) => model(inner).within("model", message),
        ProblemError::ModelSize {
            field,
            min,
            max,
            got,
        } => Rejected::core(message, *field)
            .expected(Value::range(*min, *max))
            .got(Value::count(*got)),
        _ => Rejected::message(message),
    }
}

/// `field` is where the caller passed the sample count (`samples` for a
/// dense check, `dense_samples` in the solve options).
fn solution(e: &SolutionError, samples_field: &str) -> Rejected {
    let message = e.to_string();
    match e {
        SolutionError::Interpolation(inner) => {
            let r = collocation(inner);
            // The interpolant's nodes are the solution's node times; its points
            // are the times asked for, evaluated one at a time (so the core's
            // index of a bad point is always 0: name the argument instead).
            let r = match *inner {
                CollocationError::NoNodes => r.field("solution.times"),
                CollocationError::NonFiniteNode { index, .. } => {
                    r.field(format!("solution.times[{index}]"))
                }
                CollocationError::DuplicateNodes { second, .. } => {
                    r.field(format!("solution.times[{second}]"))
                }
                CollocationError::NonFinitePoint { .. } => r.field("times"),
                CollocationError::DegreeOutOfRange { .. }
                | CollocationError::InvalidInterval { .. }
                | CollocationError::LengthMismatch { .. }
                | CollocationError::DerivativeOrder { .. } => r,
                _ => r,
            };
            Rejected { message, ..r }
        }
        SolutionError::Geometry(inner) => Rejected {
            message,
            ..geometry(inner)
        },
        SolutionError::Tolerance { field, value } => out_of_range(
            message,
            format!("check_tolerance.{field}"),
            "non-negative",
            *value,
        ),
        SolutionError::TooFewSamples { min, got } => {
            too_few(message, "samples", *min, *got).field(samples_field)
        }
        _ => Rejected::message(message),
    }
}

/// The rejection of invalid SQP settings, naming the setting.
pub fn settings(e: &SettingsError) -> Rejected {
    let message = e.to_string();
    match e {
        SettingsError::Invalid { field, reason } => Rejected::core(message, *field).reason(reason),
        _ => Rejected::message(message),
    }
}

fn lemma(e: &LemmaError) -> Mapped {
    let message = e.to_string();
    match e {
        LemmaError::TooFewNodes { nodes, min } => {
            Mapped::Invalid(too_few(message, "nodes", *min, *nodes))
        }
        LemmaError::Degenerate { .. } => {
            Mapped::Invalid(Rejected::core(message, "reference_point"))
        }
        // The system is solved at every iterate; singular at one is a
        // numerical failure of the solve, not a property of the input.
        LemmaError::Singular { .. } => Mapped::Solver(message),
        _ => Mapped::Invalid(Rejected::message(message)),
    }
}

fn spline_lemma(e: &SplineLemmaError) -> Mapped {
    let message = e.to_string();
    match e {
        SplineLemmaError::Pcp(inner) => lemma(inner),
        SplineLemmaError::TooFewControlPoints { n_control, min } => {
            Mapped::Invalid(too_few(message, "control_points", *min, *n_control))
        }
        _ => Mapped::Invalid(Rejected::message(message)),
    }
}

fn transcribe(e: &TranscribeError) -> Mapped {
    let message = e.to_string();
    Mapped::Invalid(match e {
        TranscribeError::TooFewNodes { nodes, min, .. } => too_few(message, "nodes", *min, *nodes),
        TranscribeError::Guess { field, reason } => {
            Rejected::core(message, format!("guess.{field}")).reason(reason)
        }
        TranscribeError::Collocation(inner) => match *inner {
            // The transcriptions ask for degree N = nodes - 1: say it in nodes.
            CollocationError::DegreeOutOfRange { n, min, max } => Rejected {
                message,
                ..collocation(inner)
                    .field("nodes")
                    .expected(Value::range(min + 1, max + 1))
                    .got(Value::count(n + 1))
            },
            CollocationError::InvalidInterval { .. }
            | CollocationError::NoNodes
            | CollocationError::NonFiniteNode { .. }
            | CollocationError::DuplicateNodes { .. }
            | CollocationError::LengthMismatch { .. }
            | CollocationError::NonFinitePoint { .. }
            | CollocationError::DerivativeOrder { .. } => Rejected {
                message,
                ..collocation(inner)
            },
            _ => Rejected {
                message,
                ..collocation(inner)
            },
        },
        TranscribeError::Solution(inner) => match inner {
            // The dense check of the solve's own iterate: its geometry and
            // interpolation errors are about the values the solver produced.
            SolutionError::Geometry(_) | SolutionError::Interpolation(_) => {
                return Mapped::Solver(message);
            }
            SolutionError::Tolerance { .. } | SolutionError::TooFewSamples { .. } => Rejected {
                message,
                ..solution(inner, "dense_samples")
            },
            _ => Rejected {
                message,
                ..solution(inner, "dense_samples")
            },
        },
        TranscribeError::Settings(inner) => {
            let r = settings(inner);
            let field = r.field.as_deref().map(|f| format!("sqp.{f}"));
            Rejected {
                message,
                field,
                ..r
            }
        }
        TranscribeError::Unsupported { field, reason } => {
            Rejected::core(message, field.clone()).reason(reason)
        }
        TranscribeError::Lemma(inner) => return lemma(inner),
        TranscribeError::SplineLemma(inner) => return spline_lemma(inner),
        _ => Rejected::message(message),
    })
}

/// A panicked or cancelled item is not the caller's input.
fn batch(e: &BatchError) -> Mapped {
    match e {
        BatchError::Transcribe(inner) => transcribe(inner),
        BatchError::Panicked { .. } | BatchError::Cancelled { .. } => Mapped::Solver(e.to_string()),
        _ => Mapped::Solver(e.to_string()),
    }
}

fn batch_setup(e: &BatchSetupError) -> Mapped {
    match e {
        BatchSetupError::Pool { .. } => Mapped::Solver(e.to_string()),
        _ => Mapped::Solver(e.to_string()),
    }
}

/// A callback that aborts or lacks a derivative stops the solver, whatever
/// the input.
fn eval(e: &EvalError) -> Mapped {
    match e {
        EvalError::Abort(_) | EvalError::Unsupported(_) => Mapped::Solver(e.to_string()),
        _ => Mapped::Solver(e.to_string()),
    }
}

fn mc(e: &McError) -> Rejected {
    let message = e.to_string();
    match *e {
        McError::ComponentOutOfRange { index, na } => Rejected::core(message, "component")
            .expected(Value::range(0, na.saturating_sub(1)))
            .got(Value::count(index)),
        McError::Degenerate { .. } => Rejected::core(message, "reference_point"),
        _ => Rejected::message(message),
    }
}

fn lvlh(e: &LvlhError) -> Mapped {
    let message = e.to_string();
    Mapped::Invalid(match e {
        LvlhError::NonFinite { field, value } => non_finite(message, field.clone(), *value),
        LvlhError::OutOfRange {
            field,
            requirement,
            value,
        } => out_of_range(message, field.clone(), requirement, *value),
        LvlhError::ReferenceOnShadowee { .. } => Rejected::core(message, "r_ref"),
        LvlhError::NonPositiveDuration { t_f, t0 } => Rejected::core(message, "t_f")
            .expected(Value::text("after t0"))
            .got(Value::Pair(*t0, *t_f)),
        LvlhError::SingularGeometry { .. } => return Mapped::Solver(message),
        LvlhError::BadBound { field, .. } => Rejected::core(message, field.clone()),
        LvlhError::NotPositive { field, .. } if *field == "p0" => Rejected::core(message, "p0"),
        LvlhError::NotPositive { .. } => return Mapped::Solver(message),
        LvlhError::Model(m) => model(m),
        LvlhError::Collocation(c) => collocation(c),
        _ => Rejected::message(message),
    })
}

impl IntoPyErr for LvlhError {
    fn into_py_err(self) -> PyErr {
        lvlh(&self).into()
    }
}

fn solution_alone(e: &SolutionError) -> Rejected {
    solution(e, "samples")
}

/// `IntoPyErr` through each error type's mapping function above.
macro_rules! into_py_err_by {
    ($($error:ty => $map:ident),* $(,)?) => {$(
        impl IntoPyErr for $error {
            fn into_py_err(self) -> PyErr {
                $map(&self).into()
            }
        }
    )*};
}

into_py_err_by!(
    CollocationError => collocation,
    BSplineError => bspline,
    GeometryError => geometry,
    ModelError => model,
    ProblemError => problem,
    SolutionError => solution_alone,
    SettingsError => settings,
    LemmaError => lemma,
    SplineLemmaError => spline_lemma,
    TranscribeError => transcribe,
    BatchError => batch,
    BatchSetupError => batch_setup,
    EvalError => eval,
    McError => mc,
);

/// Registers the exception classes on the module, with the attributes'
/// defaults on the classes so that an exception raised from Python has them.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let invalid = py.get_type::<InvalidInputError>();
    for name in ["field", "expected", "got", "reason"] {
        invalid.setattr(name, py.None())?;
    }
    let solver = py.get_type::<SolverError>();
    for name in ["solution", "status"] {
        solver.setattr(name, py.None())?;
    }
    m.add("InvalidInputError", invalid)?;
    m.add("SolverError", solver)?;
    Ok(())
}

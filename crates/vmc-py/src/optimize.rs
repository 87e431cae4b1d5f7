//! Binding of the SQP solver for Python callbacks (`vmc.minimize`).
//!
//! The Python layer (`python/vmc/optimize.py`) parses SciPy-style arguments
//! into plain callables and arrays; this module wraps them as an
//! [`NlpProblem`], solves with the GIL released between callbacks, and hands
//! back a dict. A domain error inside a callback (`ZeroDivisionError`,
//! `OverflowError`, `FloatingPointError`, or the `ValueError` of `math`'s
//! domain checks) and a complex result count as non-finite values: the solver
//! shortens the step, as IPOPT and SNOPT do. Any other exception aborts the
//! solve and is re-raised unchanged, and so is a domain error at the start,
//! where there is no step to shorten.

use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFloatingPointError, PyOverflowError, PyValueError, PyZeroDivisionError};
use pyo3::prelude::*;

use crate::interrupt::detach_interruptible;
use crate::ocp::status_name;
use pyo3::types::PyDict;
use vmc_core::nlp::{
    DenseProblem, EvalError, HessianMode, Interrupt, SqpResult, SqpSettings, SqpSolver, Status,
};

use crate::error::{Rejected, Value, settings};

/// What the callbacks raised: the first exception that aborts the solve, and
/// the first domain error (kept for re-raising when the start is outside the
/// domain) with the number of evaluations they made non-finite.
#[derive(Clone, Default)]
struct Raised(Arc<Mutex<RaisedSlots>>);

#[derive(Default)]
struct RaisedSlots {
    abort: Option<PyErr>,
    domain: Option<PyErr>,
    domain_count: usize,
}

/// `math`'s messages for arguments outside a function's domain (Python 3.9–3.14).
const DOMAIN_MESSAGES: [&str; 3] = [
    "math domain error",
    "expected a positive input",
    "expected a nonnegative input",
];

/// Whether `err` says the function is not defined at the point (not a bug in it).
fn is_domain_error(py: Python<'_>, err: &PyErr) -> bool {
    if err.is_instance_of::<PyZeroDivisionError>(py)
        || err.is_instance_of::<PyOverflowError>(py)
        || err.is_instance_of::<PyFloatingPointError>(py)
    {
        return true;
    }
    if err.get_type(py).is(py.get_type::<PyValueError>()) {
        let text = err.value(py).to_string();
        return DOMAIN_MESSAGES.iter().any(|m| text.contains(m));
    }
    false
}

impl Raised {
    /// A callback's exception: a domain error becomes `Ok(())` (the caller
    /// writes NaN), anything else an abort.
    fn store(&self, py: Python<'_>, err: PyErr) -> Result<(), EvalError> {
        let mut slot = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if is_domain_error(py, &err) {
            slot.domain_count += 1;
            if slot.domain.is_none() {
                slot.domain = Some(err);
            }
            return Ok(());
        }
        let message = err.to_string();
        if slot.abort.is_none() {
            slot.abort = Some(err);
        }
        Err(EvalError::Abort(message))
    }

    fn take(&self) -> RaisedSlots {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|p| p.into_inner()))
    }
}

/// Whether a callback's return value is complex (a real power of a negative
/// number in Python): no real value exists there.
fn is_complex(py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<bool> {
    py.import("numpy")?
        .call_method1("iscomplexobj", (value,))?
        .extract()
}

/// `f(x)` copied into `out` (any array-like of `out.len()` numbers; NaN where complex).
fn read_into(
    py: Python<'_>,
    f: &Py<PyAny>,
    what: &str,
    x: &[f64],
    out: &mut [f64],
) -> PyResult<()> {
    let arg = PyArray1::from_slice(py, x);
    let value = f.call1(py, (arg,))?.into_bound(py);
    if is_complex(py, &value)? {
        out.fill(f64::NAN);
        return Ok(());
    }
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (value, "float64"))?
        .call_method0("ravel")?;
    let arr = arr.cast_into::<PyArray1<f64>>()?;
    if arr.len() != out.len() {
        return Err(Rejected::message(format!(
            "{what} returned {} values, expected {}",
            arr.len(),
            out.len()
        ))
        .field(what)
        .expected(Value::count(out.len()))
        .got(Value::count(arr.len()))
        .into());
    }
    out.copy_from_slice(arr.readonly().as_slice()?);
    Ok(())
}

/// `f(x)` as a scalar (NaN where complex).
fn read_scalar(py: Python<'_>, f: &Py<PyAny>, x: &[f64]) -> PyResult<f64> {
    let arg = PyArray1::from_slice(py, x);
    let value = f.call1(py, (arg,))?.into_bound(py);
    if is_complex(py, &value)? {
        return Ok(f64::NAN);
    }
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (value, "float64"))?;
    let size: usize = arr.getattr("size")?.extract()?;
    if size != 1 {
        return Err(
            Rejected::message(format!("fun must return a scalar, got {size} values"))
                .field("fun")
                .expected(Value::count(1))
                .got(Value::count(size))
                .into(),
        );
    }
    arr.call_method0("item")?.extract()
}

/// Calls `f(x)` into `out`; a domain error leaves NaN there.
fn call_into(
    f: &Py<PyAny>,
    what: &str,
    x: &[f64],
    out: &mut [f64],
    raised: &Raised,
) -> Result<(), EvalError> {
    Python::attach(|py| {
        read_into(py, f, what, x, out).or_else(|e| {
            raised.store(py, e)?;
            out.fill(f64::NAN);
            Ok(())
        })
    })
}

/// Calls the objective; a domain error gives NaN.
fn call_scalar(f: &Py<PyAny>, x: &[f64], raised: &Raised) -> Result<f64, EvalError> {
    Python::attach(|py| read_scalar(py, f, x).or_else(|e| raised.store(py, e).map(|()| f64::NAN)))
}

/// `minimize`'s default [`SqpSettings::scaling_target_gradient`]: a row or
/// objective whose gradient at `x0` exceeds the threshold is brought to the
/// size of a unit gradient, not just under the threshold (the general NLPs
/// of the Hock–Schittkowski set: HS106 and HS116 need it).
const MINIMIZE_SCALING_TARGET: f64 = 1.0;

/// `minimize`'s default iteration limit, SNOPT's for major iterations
/// (the trajectory solves keep the core's 200): a general NLP may need
/// more than 200 SQP iterations (HS116 takes 242).
const MINIMIZE_MAX_ITER: usize = 1000;

fn settings_from(options: Option<&Bound<'_, PyDict>>) -> PyResult<SqpSettings> {
    let mut s = SqpSettings {
        max_iter: MINIMIZE_MAX_ITER,
        ..SqpSettings::default()
    };
    let Some(options) = options else {
        s.scaling_target_gradient = MINIMIZE_SCALING_TARGET;
        return Ok(s);
    };
    let mut target = None;
    for (key, value) in options.iter() {
        let key: String = key.extract()?;
        match key.as_str() {
            "maxiter" | "max_iter" => s.max_iter = value.extract()?,
            "max_time" => s.max_time = value.extract()?,
            "tol" => s.tol = value.extract()?,
            "tol_feasibility" => s.tol_feasibility = value.extract()?,
            "tol_complementarity" => s.tol_complementarity = value.extract()?,
            "acceptable_tol" => s.acceptable_tol = value.extract()?,
            "acceptable_iter" => s.acceptable_iter = value.extract()?,
            "disp" | "verbose" => s.verbose = value.extract()?,
            "second_order_correction" => s.second_order_correction = value.extract()?,
            "working_set" => s.working_set = value.extract()?,
            "qp_reuse" => s.qp_reuse = value.extract()?,
            "step_bound" => s.step_bound = value.extract()?,
            "penalty_init" => s.penalty_init = value.extract()?,
            "penalty_max" => s.penalty_max = value.extract()?,
            "scaling_max_gradient" => s.scaling_max_gradient = value.extract()?,
            "scaling_target_gradient" => target = Some(value.extract()?),
            "scaling_min_factor" => s.scaling_min_factor = value.extract()?,
            "hessian" => {
                let mode: String = value.extract()?;
                s.hessian = match mode.to_ascii_lowercase().as_str() {
                    "auto" => HessianMode::Auto,
                    "bfgs" => HessianMode::Bfgs,
                    "exact" => HessianMode::Exact,
                    "hybrid" => HessianMode::Hybrid,
                    other => {
                        return Err(Rejected::message(format!(
                            "options['hessian'] = {other:?}: expected 'auto', 'bfgs', 'exact' or 'hybrid'"
                        ))
                        .field("hessian")
                        .expected(Value::text("'auto', 'bfgs', 'exact' or 'hybrid'"))
                        .got(Value::text(other))
                        .into());
                    }
                }
            }
            other => {
                return Err(Rejected::message(format!(
                    "unknown option {other:?}; known: maxiter, max_time, tol, tol_feasibility, \
                     tol_complementarity, acceptable_tol, acceptable_iter, disp, hessian, \
                     second_order_correction, working_set, qp_reuse, step_bound, \
                     penalty_init, penalty_max, scaling_max_gradient, \
                     scaling_target_gradient, scaling_min_factor"
                ))
                .field(other)
                .reason("unknown option")
                .into());
            }
        }
    }
    s.scaling_target_gradient =
        target.unwrap_or_else(|| MINIMIZE_SCALING_TARGET.min(s.scaling_max_gradient));
    s.validate()
        .map_err(|e| PyErr::from(settings(&e).prefixed("options")))?;
    Ok(s)
}

fn result_dict<'py>(py: Python<'py>, r: &SqpResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x", PyArray1::from_slice(py, &r.x))?;
    d.set_item("fun", r.f)?;
    d.set_item("status", status_name(r.status))?;
    d.set_item("success", r.status.is_success())?;
    d.set_item("message", &r.message)?;
    d.set_item("nit", r.iterations)?;
    d.set_item("nfev", r.evals.objective)?;
    d.set_item("ngev", r.evals.gradient)?;
    d.set_item("ncev", r.evals.constraints)?;
    d.set_item("njev", r.evals.jacobian)?;
    d.set_item("nhev", r.evals.hessian)?;
    d.set_item("lambda_eq", PyArray1::from_slice(py, &r.lambda_eq))?;
    d.set_item("mu_ineq", PyArray1::from_slice(py, &r.mu_ineq))?;
    d.set_item("z_lower", PyArray1::from_slice(py, &r.z_lower))?;
    d.set_item("z_upper", PyArray1::from_slice(py, &r.z_upper))?;
    d.set_item("c_eq", PyArray1::from_slice(py, &r.c_eq))?;
    d.set_item("c_ineq", PyArray1::from_slice(py, &r.c_ineq))?;
    d.set_item("stationarity", r.kkt.stationarity)?;
    d.set_item("feasibility", r.kkt.feasibility)?;
    d.set_item("complementarity", r.kkt.complementarity)?;
    d.set_item("max_violation", r.kkt.feasibility_unscaled)?;
    d.set_item("qp_solves", r.qp_solves)?;
    d.set_item("qp_iterations", r.qp_iterations)?;
    let t = PyDict::new(py);
    t.set_item("total", r.timings.total)?;
    t.set_item("evaluation", r.timings.evaluation)?;
    t.set_item("qp", r.timings.qp)?;
    t.set_item("other", r.timings.other)?;
    d.set_item("timings", t)?;
    Ok(d)
}

/// Solves `min fun(x) s.t. eq_fun(x) = 0, ineq_fun(x) <= 0, lb <= x <= ub` by SQP.
///
/// The low-level entry point behind `vmc.minimize`; every callable takes a
/// 1-D float array. Jacobians are dense row-major `(m, n)`; a missing
/// derivative is replaced by central differences.
#[pyfunction]
#[pyo3(signature = (
    fun, x0, *, jac = None, m_eq = 0, eq_fun = None, eq_jac = None,
    m_ineq = 0, ineq_fun = None, ineq_jac = None, lb = None, ub = None, options = None
))]
#[allow(clippy::too_many_arguments)]
pub fn _minimize<'py>(
    py: Python<'py>,
    fun: Py<PyAny>,
    x0: Vec<f64>,
    jac: Option<Py<PyAny>>,
    m_eq: usize,
    eq_fun: Option<Py<PyAny>>,
    eq_jac: Option<Py<PyAny>>,
    m_ineq: usize,
    ineq_fun: Option<Py<PyAny>>,
    ineq_jac: Option<Py<PyAny>>,
    lb: Option<Vec<f64>>,
    ub: Option<Vec<f64>>,
    options: Option<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = x0.len();
    if n == 0 {
        return Err(Rejected::message("x0 must have at least one element")
            .field("x0")
            .expected(Value::at_least(1))
            .got(Value::count(0))
            .into());
    }
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(
            Rejected::message(format!("x0[{i}] = {} is not finite", x0[i]))
                .field(format!("x0[{i}]"))
                .expected(Value::text("finite"))
                .got(Value::Float(x0[i]))
                .into(),
        );
    }
    if m_eq > 0 && eq_fun.is_none() {
        return Err(Rejected::message("m_eq > 0 needs eq_fun")
            .field("eq_fun")
            .into());
    }
    if m_ineq > 0 && ineq_fun.is_none() {
        return Err(Rejected::message("m_ineq > 0 needs ineq_fun")
            .field("ineq_fun")
            .into());
    }
    let mut settings = settings_from(options.as_ref())?;
    let interrupt = Interrupt::new();
    settings.interrupt = interrupt.clone();
    let lb = lb.unwrap_or_else(|| vec![f64::NEG_INFINITY; n]);
    let ub = ub.unwrap_or_else(|| vec![f64::INFINITY; n]);
    for (name, b) in [("lb", &lb), ("ub", &ub)] {
        if b.len() != n {
            return Err(Rejected::message(format!(
                "bounds: {name} has {} entries, expected {n}",
                b.len()
            ))
            .field(name)
            .expected(Value::count(n))
            .got(Value::count(b.len()))
            .into());
        }
    }

    let raised = Raised::default();
    let result = detach_interruptible(py, &interrupt, || {
        let r = raised.clone();
        let mut problem =
            DenseProblem::new(n, move |x: &[f64]| call_scalar(&fun, x, &r)).with_bounds(lb, ub);
        if let Some(g) = jac {
            let r = raised.clone();
            problem = problem
                .with_gradient(move |x: &[f64], out: &mut [f64]| call_into(&g, "jac", x, out, &r));
        }
        if let Some(c) = eq_fun.filter(|_| m_eq > 0) {
            let r = raised.clone();
            problem = problem.with_eq(m_eq, move |x: &[f64], out: &mut [f64]| {
                call_into(&c, "equality constraint", x, out, &r)
            });
            if let Some(j) = eq_jac {
                let r = raised.clone();
                problem = problem.with_eq_jacobian(move |x: &[f64], out: &mut [f64]| {
                    call_into(&j, "equality constraint jac", x, out, &r)
                });
            }
        }
        if let Some(c) = ineq_fun.filter(|_| m_ineq > 0) {
            let r = raised.clone();
            problem = problem.with_ineq(m_ineq, move |x: &[f64], out: &mut [f64]| {
                call_into(&c, "inequality constraint", x, out, &r)
            });
            if let Some(j) = ineq_jac {
                let r = raised.clone();
                problem = problem.with_ineq_jacobian(move |x: &[f64], out: &mut [f64]| {
                    call_into(&j, "inequality constraint jac", x, out, &r)
                });
            }
        }
        SqpSolver::new(settings).solve(&mut problem, &x0)
    })?;
    let raised = raised.take();
    if let Some(err) = raised.abort {
        return Err(err);
    }
    if result.status == Status::NumericalError && result.iterations == 0 {
        // not defined at the start: the user's exception says why
        if let Some(err) = raised.domain {
            return Err(err);
        }
    }
    if result.status == Status::InvalidProblem {
        // The solver reports what it rejects as a status and a message only.
        return Err(Rejected::message(result.message).into());
    }
    let d = result_dict(py, &result)?;
    d.set_item("ndomain", raised.domain_count)?;
    Ok(d)
}

/// Registers the functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_minimize, m)?)?;
    Ok(())
}

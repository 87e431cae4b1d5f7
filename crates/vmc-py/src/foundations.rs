//! Bindings of the foundations: LGL collocation and B-spline bases.

use nalgebra::DMatrix;
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1};
use pyo3::prelude::*;
use vmc_core::bspline::BSplineBasis;
use vmc_core::collocation::Lgl;

use crate::error::{Rejected, Value, py_err};

/// A column-major nalgebra matrix as a C-ordered numpy array.
pub fn matrix_to_numpy<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// Legendre–Gauss–Lobatto nodes, quadrature weights and differentiation matrix.
#[pyfunction]
#[pyo3(signature = (n, *, interval = (-1.0, 1.0)), text_signature = "(n, *, interval=(-1.0, 1.0))")]
#[allow(clippy::type_complexity)]
pub fn lgl<'py>(
    py: Python<'py>,
    n: i64,
    interval: (f64, f64),
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
)> {
    let n = usize::try_from(n).map_err(|_| {
        PyErr::from(
            Rejected::message(format!(
                "n = {n}: the LGL degree must be a positive integer"
            ))
            .field("n")
            .expected(Value::at_least(1))
            .got(Value::Int(n)),
        )
    })?;
    let (t0, tf) = interval;
    let rule = py_err(Lgl::new(n))?;
    let nodes = py_err(rule.times(t0, tf))?;
    let half = 0.5 * (tf - t0);
    let weights: Vec<f64> = rule.weights().iter().map(|w| w * half).collect();
    let d = py_err(rule.differentiation_matrix_on(t0, tf))?;
    Ok((
        PyArray1::from_vec(py, nodes),
        PyArray1::from_vec(py, weights),
        matrix_to_numpy(py, &d),
    ))
}

/// The clamped uniform knot vector of a degree-`degree` spline with `n_control` control points.
#[pyfunction]
#[pyo3(
    signature = (degree, n_control, *, interval = (0.0, 1.0)),
    text_signature = "(degree, n_control, *, interval=(0.0, 1.0))"
)]
pub fn bspline_knots<'py>(
    py: Python<'py>,
    degree: usize,
    n_control: usize,
    interval: (f64, f64),
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let basis = py_err(BSplineBasis::uniform(
        degree, n_control, interval.0, interval.1,
    ))?;
    Ok(PyArray1::from_slice(py, basis.knots()))
}

/// The basis matrix B[k, i] = d^derivative B_i / dt^derivative (t_k).
#[pyfunction]
#[pyo3(
    signature = (degree, n_control, t, *, interval = (0.0, 1.0), derivative = 0),
    text_signature = "(degree, n_control, t, *, interval=(0.0, 1.0), derivative=0)"
)]
pub fn bspline_basis<'py>(
    py: Python<'py>,
    degree: usize,
    n_control: usize,
    t: PyArrayLike1<'py, f64, AllowTypeChange>,
    interval: (f64, f64),
    derivative: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let basis = py_err(BSplineBasis::uniform(
        degree, n_control, interval.0, interval.1,
    ))?;
    let times = t.as_slice()?.to_vec();
    let m = py_err(basis.matrix(&times, derivative))?;
    Ok(matrix_to_numpy(py, &m))
}

/// Registers the functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(lgl, m)?)?;
    m.add_function(wrap_pyfunction!(bspline_knots, m)?)?;
    m.add_function(wrap_pyfunction!(bspline_basis, m)?)?;
    Ok(())
}

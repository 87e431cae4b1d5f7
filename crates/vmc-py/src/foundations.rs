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
///
/// On ``interval = (t0, tf)`` the nodes are the physical times, the weights
/// are scaled by (tf − t0)/2 and D by 2/(tf − t0) (Eq. 2.4), so ``D @ f(t)``
/// approximates f'(t), exactly for polynomials of degree ``n`` or less.
///
/// Parameters
/// ----------
/// n : int
///     The polynomial degree N (N + 1 nodes), at least 1.
/// interval : tuple of float, optional
///     ``(t0, tf)``, default ``(-1, 1)``.
///
/// Returns
/// -------
/// nodes : numpy.ndarray, shape (n + 1,)
///     The nodes in increasing order, ``t0`` and ``tf`` included.
/// weights : numpy.ndarray, shape (n + 1,)
///     The quadrature weights (exact for degree 2n − 1).
/// D : numpy.ndarray, shape (n + 1, n + 1)
///     The differentiation matrix.
///
/// Raises
/// ------
/// InvalidInputError
///     For ``n < 1`` or an empty interval (``field`` names it).
///
/// Examples
/// --------
/// >>> import numpy as np, vmc
/// >>> t, w, D = vmc.lgl(4, interval=(0.0, 2.0))
/// >>> bool(np.allclose(D @ t**3, 3 * t**2)), round(float(w @ t**2), 12)
/// (True, 2.666666666667)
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

/// The clamped uniform knot vector of a B-spline (Eqs. 5.2, 5.6).
///
/// Parameters
/// ----------
/// degree : int
///     The spline's degree d.
/// n_control : int
///     Control points (n_cp + 1 in the dissertation's notation), more than ``degree``.
/// interval : tuple of float, optional
///     ``(t0, tf)``, default ``(0, 1)``.
///
/// Returns
/// -------
/// numpy.ndarray, shape (n_control + degree + 1,)
///     The knots: ``t0`` and ``tf`` repeated ``degree + 1`` times, uniform between.
///
/// Raises
/// ------
/// InvalidInputError
///     For too few control points or an empty interval.
///
/// Examples
/// --------
/// >>> import vmc
/// >>> vmc.bspline_knots(2, 4).tolist()
/// [0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0]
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

/// The basis matrix of a clamped uniform B-spline at the times ``t``.
///
/// ``B[k, i]`` is the ``derivative``-th derivative of the basis function B_i
/// at ``t[k]``, so ``B @ c`` evaluates the spline with control points ``c``.
///
/// Parameters
/// ----------
/// degree : int
///     The spline's degree d.
/// n_control : int
///     Control points, more than ``degree``.
/// t : array_like, shape (K,)
///     Times in ``interval``.
/// interval : tuple of float, optional
///     ``(t0, tf)``, default ``(0, 1)``.
/// derivative : int, optional
///     The derivative order (default 0, the values).
///
/// Returns
/// -------
/// numpy.ndarray, shape (K, n_control)
///     The basis matrix.
///
/// Raises
/// ------
/// InvalidInputError
///     For too few control points, an empty interval or a time outside it.
///
/// Examples
/// --------
/// The values are a partition of unity:
///
/// >>> import numpy as np, vmc
/// >>> B = vmc.bspline_basis(3, 6, np.linspace(0.0, 1.0, 5))
/// >>> B.shape, bool(np.allclose(B.sum(axis=1), 1.0))
/// ((5, 6), True)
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

"""vmc.bspline_basis against scipy.interpolate.BSpline (an independent implementation)."""

import numpy as np
import pytest
from scipy.interpolate import BSpline

import vmc


def scipy_knots(degree: int, count: int, t0: float, tf: float) -> np.ndarray:
    """Clamped uniform knots: t0 and tf repeated degree+1 times, interior uniform."""
    interior = np.linspace(t0, tf, count - degree + 1)[1:-1]
    return np.concatenate((np.full(degree + 1, t0), interior, np.full(degree + 1, tf)))


def scipy_basis(degree, count, t, t0, tf, derivative):
    knots = scipy_knots(degree, count, t0, tf)
    out = np.empty((len(t), count))
    for i in range(count):
        coef = np.zeros(count)
        coef[i] = 1.0
        spline = BSpline(knots, coef, degree, extrapolate=False)
        out[:, i] = spline.derivative(derivative)(t) if derivative else spline(t)
    return out


@pytest.mark.parametrize("degree,count", [(1, 2), (2, 5), (3, 4), (3, 10), (4, 5), (5, 9)])
@pytest.mark.parametrize("derivative", [0, 1, 2])
def test_basis_matches_scipy(degree, count, derivative):
    t0, tf = 0.5, 3.0
    t = np.linspace(t0, tf, 57)[:-1]  # scipy evaluates the right end by extrapolation
    ours = vmc.bspline_basis(degree, count, t, interval=(t0, tf), derivative=derivative)
    # scipy rejects derivative orders above the degree; those are identically zero
    ref = scipy_basis(degree, count, t, t0, tf, derivative) if derivative <= degree else np.zeros_like(ours)
    assert ours.shape == (len(t), count)
    np.testing.assert_allclose(ours, ref, atol=1e-11 * max(1.0, np.abs(ref).max()))


def test_knots_match_the_clamped_uniform_vector():
    np.testing.assert_allclose(vmc.bspline_knots(3, 7, interval=(0.0, 2.0)), scipy_knots(3, 7, 0.0, 2.0))


def test_right_endpoint_is_interpolated():
    basis = vmc.bspline_basis(3, 6, np.array([0.0, 1.0]))
    np.testing.assert_allclose(basis[0], np.eye(6)[0])
    np.testing.assert_allclose(basis[1], np.eye(6)[-1])


def test_partition_of_unity():
    t = np.random.default_rng(1).uniform(0.0, 1.0, 200)
    np.testing.assert_allclose(vmc.bspline_basis(4, 8, t).sum(axis=1), 1.0, atol=1e-14)


def test_invalid_combination_is_a_value_error():
    with pytest.raises(ValueError):
        vmc.bspline_basis(4, 3, np.array([0.5]))  # fewer control points than degree + 1

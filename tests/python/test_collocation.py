"""vmc.lgl against numpy's Legendre polynomials (an independent implementation)."""

import numpy as np
import numpy.polynomial.legendre as npleg
import pytest

import vmc


def reference_lgl(n: int):
    """LGL nodes from numpy: the endpoints and the roots of P_N'."""
    coef = np.zeros(n + 1)
    coef[n] = 1.0
    interior = np.sort(npleg.legroots(npleg.legder(coef)).real)
    nodes = np.concatenate(([-1.0], interior, [1.0]))
    weights = 2.0 / (n * (n + 1) * npleg.legval(nodes, coef) ** 2)
    return nodes, weights


@pytest.mark.parametrize("n", [2, 3, 4, 7, 10, 25, 40])
def test_nodes_and_weights_match_numpy(n):
    nodes, weights, d = vmc.lgl(n)
    ref_nodes, ref_weights = reference_lgl(n)
    assert nodes.shape == (n + 1,) and weights.shape == (n + 1,) and d.shape == (n + 1, n + 1)
    np.testing.assert_allclose(nodes, ref_nodes, atol=1e-12)
    np.testing.assert_allclose(weights, ref_weights, rtol=1e-10)


@pytest.mark.parametrize("n", [3, 8, 20])
def test_differentiation_matrix_is_exact_on_polynomials(n):
    nodes, _, d = vmc.lgl(n)
    rng = np.random.default_rng(n)
    coef = rng.standard_normal(n + 1)  # a degree-N polynomial in the Legendre basis
    values = npleg.legval(nodes, coef)
    exact = npleg.legval(nodes, npleg.legder(coef))
    np.testing.assert_allclose(d @ values, exact, atol=1e-10 * max(1.0, np.abs(exact).max()))


@pytest.mark.parametrize("n", [4, 9])
def test_quadrature_is_exact_to_degree_2n_minus_1(n):
    nodes, weights, _ = vmc.lgl(n)
    for k in range(2 * n):
        exact = 0.0 if k % 2 else 2.0 / (k + 1)
        assert weights @ nodes**k == pytest.approx(exact, abs=1e-13)


def test_interval_scaling():
    t0, tf = 2.0, 7.0
    nodes, weights, d = vmc.lgl(12, interval=(t0, tf))
    ref_nodes, ref_weights, ref_d = vmc.lgl(12)
    np.testing.assert_allclose(nodes, t0 + (ref_nodes + 1.0) * (tf - t0) / 2.0, atol=1e-13)
    np.testing.assert_allclose(weights, ref_weights * (tf - t0) / 2.0, rtol=1e-13)
    np.testing.assert_allclose(d, ref_d * 2.0 / (tf - t0), rtol=1e-13, atol=1e-13)
    # d/dt of t^3 on the physical interval
    np.testing.assert_allclose(d @ nodes**3, 3 * nodes**2, rtol=1e-10)


@pytest.mark.parametrize("bad", [0, -1])
def test_invalid_node_count_is_a_value_error(bad):
    with pytest.raises(ValueError, match="n"):
        vmc.lgl(bad)


def test_reversed_interval_is_a_value_error():
    with pytest.raises(ValueError):
        vmc.lgl(5, interval=(1.0, 0.0))

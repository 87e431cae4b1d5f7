"""vmc.minimize on the Hock–Schittkowski set, against the published optima and SciPy's SLSQP."""

import numpy as np
import pytest
from scipy.optimize import Bounds, minimize as scipy_minimize

import vmc
from hs_problems import PROBLEMS


def max_violation(p, x):
    v = 0.0
    for c in p["constraints"]:
        val = np.atleast_1d(c["fun"](x))
        v = max(v, np.abs(val).max() if c["type"] == "eq" else max(0.0, -val.min()))
    if p["bounds"]:
        for xi, (lo, hi) in zip(x, p["bounds"]):
            v = max(v, (lo - xi) if lo is not None else 0.0, (xi - hi) if hi is not None else 0.0)
    return v


@pytest.mark.parametrize("name", sorted(PROBLEMS))
@pytest.mark.parametrize("derivatives", ["analytic", "finite-differences"])
def test_reaches_published_optimum(name, derivatives):
    p = PROBLEMS[name]
    cons = p["constraints"] if derivatives == "analytic" else [
        {k: v for k, v in c.items() if k != "jac"} for c in p["constraints"]]
    jac = p["jac"] if derivatives == "analytic" else None
    res = vmc.minimize(p["fun"], p["x0"], jac=jac, bounds=p["bounds"], constraints=cons)
    assert res.status == vmc.Status.SOLVED, res.message
    assert res.success
    assert res.fun == pytest.approx(p["fstar"], rel=1e-6, abs=1e-6)
    assert max_violation(p, res.x) <= 1e-8 * max(1.0, np.abs(res.x).max())
    np.testing.assert_allclose(res.x, p["xstar"], atol=1e-4)


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_agrees_with_slsqp_and_satisfies_kkt(name):
    p = PROBLEMS[name]
    ours = vmc.minimize(p["fun"], p["x0"], jac=p["jac"], bounds=p["bounds"], constraints=p["constraints"])
    ref = scipy_minimize(p["fun"], p["x0"], jac=p["jac"], bounds=p["bounds"], constraints=p["constraints"],
                         method="SLSQP", options={"ftol": 1e-10, "maxiter": 500})
    # SLSQP sometimes reaches the optimum yet reports a line-search or iteration-limit status
    assert ours.success
    assert ours.fun == pytest.approx(ref.fun, rel=1e-6, abs=1e-6)
    # KKT stationarity with the returned multipliers in the documented sign convention
    grad = p["jac"](ours.x)
    eqs = [c for c in p["constraints"] if c["type"] == "eq"]
    ineqs = [c for c in p["constraints"] if c["type"] == "ineq"]
    jeq = np.vstack([np.atleast_2d(c["jac"](ours.x)) for c in eqs]) if eqs else np.zeros((0, len(grad)))
    jin = np.vstack([np.atleast_2d(c["jac"](ours.x)) for c in ineqs]) if ineqs else np.zeros((0, len(grad)))
    assert np.all(ours.mu_ineq >= -1e-10)
    residual = grad - jeq.T @ ours.lambda_eq - jin.T @ ours.mu_ineq - ours.z_lower + ours.z_upper
    assert np.abs(residual).max() <= 1e-6 * max(1.0, np.abs(grad).max())


def test_result_fields_and_bounds_object():
    p = PROBLEMS["hs071"]
    res = vmc.minimize(p["fun"], p["x0"], jac=p["jac"], bounds=Bounds([1] * 4, [5] * 4),
                       constraints=p["constraints"])
    assert res.success and res.fun == pytest.approx(p["fstar"], rel=1e-6)
    for key in ("x", "fun", "jac", "success", "status", "message", "nit", "nfev", "njev",
                "lambda_eq", "mu_ineq", "z_lower", "z_upper", "timings"):
        assert key in res
    np.testing.assert_allclose(res.jac, p["jac"](res.x))
    assert res.nit > 0 and res.timings["total"] > 0
    assert "status" in repr(res)


def test_jac_true_means_fun_returns_value_and_gradient():
    res = vmc.minimize(lambda x: (float(np.sum((x - 3.0) ** 2)), 2 * (x - 3.0)), [0.0, 1.0], jac=True)
    assert res.success
    np.testing.assert_allclose(res.x, [3.0, 3.0], atol=1e-8)


def test_args_are_passed_through():
    res = vmc.minimize(lambda x, a: float(np.sum((x - a) ** 2)), [0.0], args=(2.5,))
    assert res.success and res.x[0] == pytest.approx(2.5, abs=1e-7)


def test_callback_exception_propagates_unchanged():
    class Boom(Exception):
        pass

    calls = []

    def fun(x):
        calls.append(1)
        if len(calls) > 3:
            raise Boom("from the objective")
        return float(np.sum(x**2))

    with pytest.raises(Boom, match="from the objective"):
        vmc.minimize(fun, [1.0, 2.0])


def test_contradictory_constraints_are_locally_infeasible():
    cons = [dict(type="ineq", fun=lambda x: x[0] - 2.0), dict(type="ineq", fun=lambda x: 1.0 - x[0])]
    res = vmc.minimize(lambda x: float(x[0] ** 2 + x[1] ** 2), [0.0, 0.0], constraints=cons)
    assert res.status == vmc.Status.LOCALLY_INFEASIBLE
    assert not res.success


def test_unbounded_objective_terminates():
    res = vmc.minimize(lambda x: float(-x[0]), [0.0], options={"maxiter": 50})
    assert not res.success


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(bounds=[(0, 1)]), "bounds"),
        (dict(constraints=[dict(type="le", fun=lambda x: x[0])]), "type"),
        (dict(options={"maxiterations": 3}), "unknown option"),
        (dict(options={"tol": -1.0}), "tol"),
        (dict(options={"scaling_target_gradient": 200.0}), "scaling_target_gradient"),
        (dict(options={"scaling_max_gradient": 0.0}), "scaling_max_gradient"),
    ],
)
def test_bad_input_is_a_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        vmc.minimize(lambda x: float(np.sum(x**2)), [1.0, 2.0], **kwargs)


def test_non_finite_start_is_rejected():
    with pytest.raises(vmc.InvalidInputError, match="x0"):
        vmc.minimize(lambda x: float(np.sum(x**2)), [np.nan, 1.0])

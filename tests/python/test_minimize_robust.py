"""vmc.minimize where functions are not defined everywhere, and its multistart."""

import math

import numpy as np
import pytest

import vmc


def test_log_at_its_bound_is_never_evaluated_outside():
    # min x - log(x) + (y - 2)^2 on x >= 1e-6: optimum x = 1, y = 2, f = 1; the
    # start sits on the bound, where central differences would call log(x - h)
    seen = []

    def f(v):
        seen.append(v[0])
        return v[0] - math.log(v[0]) + (v[1] - 2) ** 2

    r = vmc.minimize(f, [1e-6, 0.0], bounds=[(1e-6, None), (None, None)])
    assert r.success, r.message
    assert min(seen) >= 1e-6
    assert r.fun == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(r.x, [1.0, 2.0], atol=1e-5)
    assert r.ndomain == 0


def test_gradient_at_a_bound_is_one_sided():
    # the optimum of min (x + 1)^2 on x >= 0 is on the bound; the reported
    # gradient there is 2 (x + 1) = 2, computed without leaving the bounds
    def f(v):
        if v[0] < 0:
            raise AssertionError("evaluated below the bound")
        return (v[0] + 1) ** 2

    r = vmc.minimize(f, [3.0], bounds=[(0, None)])
    assert r.success
    assert r.x[0] == pytest.approx(0.0, abs=1e-10)
    assert r.jac[0] == pytest.approx(2.0, rel=1e-8)


@pytest.mark.parametrize("error", ["sqrt", "log", "zero", "overflow", "complex"])
def test_domain_errors_at_trial_points_shorten_the_step(error):
    # min 10 ((x - 0.3)^2 + (y - 0.3)^2) with a term defined on the unit disc
    # only: from the origin the first full step (6, 6) leaves the disc and the
    # solver has to come back. Optimum (0.3, 0.3) inside, f = 0.
    def f(v):
        r2 = 1.0 - v[0] ** 2 - v[1] ** 2
        if error == "sqrt":
            pad = math.sqrt(r2)
        elif error == "log":
            pad = math.log(r2 + 1.0)
        elif error == "zero":
            pad = 0.0 if r2 >= 0 else 1.0 / 0.0
        elif error == "overflow":
            pad = 0.0 if r2 >= 0 else math.exp(1e6)
        else:
            pad = float(r2) ** 0.5  # a Python complex for r2 < 0
        return 10 * ((v[0] - 0.3) ** 2 + (v[1] - 0.3) ** 2) + 0.0 * pad

    r = vmc.minimize(f, [0.0, 0.0])
    assert r.success, r.message
    assert r.fun == pytest.approx(0.0, abs=1e-10)
    np.testing.assert_allclose(r.x, [0.3, 0.3], atol=1e-6)
    # the first full step leaves the disc: the errors did happen
    assert (r.ndomain > 0) == (error != "complex")


def test_a_domain_error_in_a_constraint_shortens_the_step():
    # min 10 x subject to sqrt(x) >= 0.5, a constraint undefined for x < 0: from
    # x = 4 the first full step goes to the linearization's x = -2
    cons = {"type": "ineq", "fun": lambda v: math.sqrt(v[0]) - 0.5}
    r = vmc.minimize(lambda v: 10 * v[0], [4.0], constraints=cons)
    assert r.success, r.message
    assert r.x[0] == pytest.approx(0.25, abs=1e-7)
    assert r.ndomain > 0


def test_a_domain_error_at_the_start_propagates_unchanged():
    with pytest.raises(ValueError, match="math domain error"):
        vmc.minimize(lambda v: math.log(v[0]), [-1.0])


def test_other_exceptions_propagate_unchanged():
    class Boom(ValueError):
        pass

    calls = []

    def f(v):
        calls.append(1)
        if len(calls) > 3:
            raise Boom("not a domain error")
        return (v[0] - 1) ** 2

    with pytest.raises(Boom, match="not a domain error"):
        vmc.minimize(f, [5.0])

    def g(v):
        if v[0] < 4.9:
            raise ValueError("a bug, not a domain")
        return (v[0] - 1) ** 2

    with pytest.raises(ValueError, match="a bug, not a domain"):
        vmc.minimize(g, [5.0])


def _six_hump(v):
    x, y = v
    return (4 - 2.1 * x ** 2 + x ** 4 / 3) * x ** 2 + x * y + (-4 + 4 * y ** 2) * y ** 2


def test_multistart_finds_the_global_minimum_and_reports_every_attempt():
    # the six-hump camel function: six local minima, the global ones f = -1.0316285
    # at (±0.0898, ∓0.7126); from (1.6, 0.57) a local solve ends in the local minimum f = 2.104
    bounds = [(-3, 3), (-2, 2)]
    single = vmc.minimize(_six_hump, [1.6, 0.57], bounds=bounds)
    assert single.success and single.fun > -1.0
    r = vmc.minimize(_six_hump, [1.6, 0.57], bounds=bounds, multistart=12, seed=3)
    assert r.success
    assert r.fun == pytest.approx(-1.031628453, abs=1e-7)
    assert len(r.attempts) == 12
    np.testing.assert_array_equal(r.attempts[0]["x0"], [1.6, 0.57])
    assert r.attempts[0]["fun"] == pytest.approx(single.fun, abs=1e-9)
    for a in r.attempts[1:]:
        assert -3 <= a["x0"][0] <= 3 and -2 <= a["x0"][1] <= 2
    best = r.attempts[r.best_attempt]
    assert best["fun"] == r.fun
    assert all(r.fun <= a["fun"] + 1e-12 for a in r.attempts if a["success"])
    # seeded: the same starts again
    again = vmc.minimize(_six_hump, [1.6, 0.57], bounds=bounds, multistart=12, seed=3)
    for a, b in zip(r.attempts, again.attempts):
        np.testing.assert_array_equal(a["x0"], b["x0"])


def test_multistart_survives_starts_outside_the_domain():
    # log(x) is undefined for x <= 0; random starts in [-1, 1] land there half the time
    def f(v):
        return v[0] - math.log(v[0]) if v[0] > 0 else math.log(v[0])

    r = vmc.minimize(f, [0.5], bounds=[(-1, 1)], multistart=6, seed=0)
    assert r.success
    assert r.x[0] == pytest.approx(1.0, abs=1e-6)
    failed = [a for a in r.attempts if a["status"] == vmc.Status.NUMERICAL_ERROR]
    assert failed and all(a["x0"][0] <= 0 for a in failed)


@pytest.mark.parametrize("k", [0, -1, 2.5, True])
def test_multistart_must_be_a_positive_integer(k):
    with pytest.raises(vmc.InvalidInputError, match="multistart"):
        vmc.minimize(_six_hump, [0.0, 0.0], multistart=k)

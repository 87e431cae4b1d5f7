"""``vmc.minimize``: the SQP solver with ``scipy.optimize.minimize`` conventions.

Constraints are dicts ``{'type': 'eq' | 'ineq', 'fun': f, 'jac': J, 'args': ()}``
where ``'ineq'`` means ``f(x) >= 0`` (SciPy's convention; the solver itself
works with ``c(x) <= 0``). Bounds are a sequence of ``(lo, hi)`` pairs with
``None`` for an infinite side, or any object with ``lb`` and ``ub`` arrays such
as ``scipy.optimize.Bounds``.

Missing derivatives (``jac=None``, a constraint without ``'jac'``) are replaced
by central differences with step ``eps**(1/3) * max(1, |x_j|)``, accurate to
about ``1e-10`` relative for smooth functions — two evaluations per variable;
next to a bound they are one-sided differences of the same order, so no
function is evaluated outside the bounds.

``multistart=k`` solves from ``x0`` and ``k - 1`` seeded random points in the
bounds on ``min(k, os.cpu_count())`` threads and returns the best result with
every attempt in ``result.attempts``. The solver releases the GIL between
callbacks, so the SQP's own work (QPs, factorizations) runs in parallel while
the Python callbacks take turns: the speed-up is that of the solver's share of
the time.
"""

from __future__ import annotations

import enum
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable, Dict, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _vmc
from ._errors import invalid

_InvalidInput = _vmc.InvalidInputError


class Status(str, enum.Enum):
    """How a solve ended; compares equal to its name (``Status.SOLVED == "Solved"``)."""

    #: No solve has run (a result nothing filled in, a stored solution that does not
    #: record its SQP's status); never returned by a solve.
    UNSOLVED = "Unsolved"
    SOLVED = "Solved"
    SOLVED_ACCEPTABLE = "SolvedAcceptable"
    MAX_ITERATIONS = "MaxIterations"
    MAX_TIME = "MaxTime"
    LOCALLY_INFEASIBLE = "LocallyInfeasible"
    LINE_SEARCH_FAILED = "LineSearchFailed"
    NUMERICAL_ERROR = "NumericalError"
    DIVERGING = "Diverging"
    INVALID_PROBLEM = "InvalidProblem"
    USER_ABORT = "UserAbort"
    #: Stopped from outside: Ctrl-C, or a multistart attempt that could not win.
    INTERRUPTED = "Interrupted"
    #: Trajectory solves only: converged at the nodes, but between them the path
    #: cuts into an obstacle or overshoots a bound beyond the dense check's tolerance.
    VIOLATED_BETWEEN_NODES = "ViolatedBetweenNodes"

    def __str__(self) -> str:
        return self.value


class OptimizeResult(dict):
    """The result of :func:`minimize`, a dict with attribute access like SciPy's.

    The multipliers satisfy
    ``grad f = sum lambda_i grad h_i + sum mu_i grad g_i + z_lower - z_upper``
    for equalities ``h(x) = 0`` and inequalities ``g(x) >= 0`` (``mu >= 0``).

    Attributes
    ----------
    x : numpy.ndarray
        The solution (the best iterate when the solve failed).
    fun : float
        The objective at ``x``.
    jac : numpy.ndarray
        The objective's gradient at ``x``.
    success : bool
        Whether the solve converged (``Solved`` or ``SolvedAcceptable``).
    status : Status
        How the solve ended.
    message : str
        Why it ended, in words.
    nit : int
        SQP iterations.
    nfev, njev, ngev, ncev, nhev : int
        Evaluations of the objective, its gradient, the constraints, their
        Jacobians and the Hessian.
    lambda_eq : numpy.ndarray
        One multiplier per equality component, in the order given.
    mu_ineq : numpy.ndarray
        One multiplier per inequality component, in the order given.
    z_lower, z_upper : numpy.ndarray
        The bound multipliers.
    stationarity, feasibility, complementarity : float
        The scaled KKT residuals.
    max_violation : float
        The largest unscaled constraint or bound violation.
    qp_solves, qp_iterations : int
        The QP subproblems solved and their iterations.
    timings : dict
        Seconds spent, by part of the solver.
    """

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    def __setattr__(self, name: str, value: Any) -> None:
        self[name] = value

    def __dir__(self) -> Iterable[str]:
        return list(self.keys())

    def __repr__(self) -> str:
        keys = ("status", "success", "fun", "x", "nit", "nfev", "njev", "max_violation", "message")
        width = max(len(k) for k in keys)
        return "\n".join(f"{k.rjust(width)}: {self[k]!r}" for k in keys if k in self)


BoundsLike = Union[Sequence[Tuple[Optional[float], Optional[float]]], Any]


def _bounds(bounds: Optional[BoundsLike], n: int) -> Tuple[Optional[list], Optional[list]]:
    if bounds is None:
        return None, None
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lb = np.broadcast_to(np.asarray(bounds.lb, dtype=float), (n,))
        ub = np.broadcast_to(np.asarray(bounds.ub, dtype=float), (n,))
        return lb.tolist(), ub.tolist()
    pairs = list(bounds)
    if len(pairs) != n:
        raise invalid("bounds", f"bounds has {len(pairs)} pairs, expected {n} (one per variable)",
                      expected=n, got=len(pairs))
    lb, ub = [], []
    for i, pair in enumerate(pairs):
        try:
            lo, hi = pair
        except (TypeError, ValueError) as exc:
            raise invalid(f"bounds[{i}]", f"bounds[{i}] must be a (lo, hi) pair") from exc
        lb.append(-np.inf if lo is None else float(lo))
        ub.append(np.inf if hi is None else float(hi))
    return lb, ub


def _stack(
    funs: Sequence[Tuple[Callable, Tuple, int]], sign: float
) -> Callable[[np.ndarray], np.ndarray]:
    def stacked(x: np.ndarray) -> np.ndarray:
        return sign * np.concatenate([np.atleast_1d(np.asarray(f(x, *a), dtype=float)).ravel() for f, a, _ in funs])

    return stacked


def _stack_jac(
    jacs: Sequence[Tuple[Callable, Tuple, int]], sign: float, n: int
) -> Callable[[np.ndarray], np.ndarray]:
    def stacked(x: np.ndarray) -> np.ndarray:
        return sign * np.vstack([np.asarray(j(x, *a), dtype=float).reshape(m, n) for j, a, m in jacs])

    return stacked


def _constraints(constraints: Union[Mapping, Sequence[Mapping]], x0: np.ndarray) -> Dict[str, Any]:
    if isinstance(constraints, Mapping):
        constraints = [constraints]
    groups: Dict[str, list] = {"eq": [], "ineq": []}
    for i, con in enumerate(constraints):
        if not isinstance(con, Mapping):
            raise invalid(f"constraints[{i}]", f"constraints[{i}] must be a dict with 'type' and 'fun'")
        kind = con.get("type")
        if kind not in groups:
            raise invalid(f"constraints[{i}].type", f"constraints[{i}]['type'] = {kind!r}: expected 'eq' or 'ineq'",
                          expected="'eq' or 'ineq'")
        if not callable(con.get("fun")):
            raise invalid(f"constraints[{i}].fun", f"constraints[{i}]['fun'] must be callable")
        args = tuple(con.get("args", ()))
        m = np.atleast_1d(np.asarray(con["fun"](x0, *args), dtype=float)).size
        groups[kind].append((con["fun"], con.get("jac"), args, m))
    out: Dict[str, Any] = {}
    for kind, sign in (("eq", 1.0), ("ineq", -1.0)):  # 'ineq' f >= 0  <=>  -f <= 0
        items = groups[kind]
        m = sum(it[3] for it in items)
        out[f"m_{kind}"] = m
        if m == 0:
            continue
        out[f"{kind}_fun"] = _stack([(f, a, k) for f, _, a, k in items], sign)
        if all(callable(j) for _, j, _, _ in items):
            out[f"{kind}_jac"] = _stack_jac([(j, a, k) for _, j, a, k in items], sign, x0.size)
    return out


def minimize(
    fun: Callable[..., Any],
    x0: Any,
    args: Tuple = (),
    jac: Union[None, bool, Callable[..., Any]] = None,
    bounds: Optional[BoundsLike] = None,
    constraints: Union[Mapping, Sequence[Mapping]] = (),
    options: Optional[Mapping[str, Any]] = None,
    multistart: Optional[int] = None,
    seed: Optional[int] = None,
) -> OptimizeResult:
    """Minimize ``fun(x, *args)`` subject to constraints and bounds by SQP.

    The arguments follow :func:`scipy.optimize.minimize`. A solve that does
    not converge is not an exception: check ``result.success`` and
    ``result.status``. A callback that raises a domain error
    (``ZeroDivisionError``, ``OverflowError``, ``FloatingPointError``, the
    ``ValueError`` of ``math``'s domain checks) or returns a complex or
    non-finite value makes the solver shorten its step (``result.ndomain``
    counts the domain errors); one at ``x0`` and any other exception propagate
    unchanged.

    Parameters
    ----------
    fun : callable
        ``fun(x, *args) -> float``, or ``(float, gradient)`` with ``jac=True``.
    x0 : array_like
        The starting point (flattened to 1-D).
    args : tuple, optional
        Extra arguments passed to ``fun``, ``jac`` and the constraints' callables.
    jac : callable, True or None, optional
        ``jac(x, *args)`` returning the gradient, ``True`` if ``fun`` returns
        ``(f, grad)``, or ``None`` (default) for central differences.
    bounds : sequence of (lo, hi) or Bounds, optional
        One pair per variable with ``None`` for an infinite side, or any object
        with ``lb`` and ``ub`` arrays such as :class:`scipy.optimize.Bounds`.
    constraints : dict or sequence of dict, optional
        ``{'type': 'eq' | 'ineq', 'fun': f, 'jac': J, 'args': ()}``; ``'ineq'``
        means ``f(x) >= 0``.
    options : dict, optional
        ``maxiter`` (default 1000), ``max_time`` (seconds), ``tol``, ``tol_feasibility``,
        ``tol_complementarity``, ``acceptable_tol``, ``acceptable_iter``,
        ``disp`` (print the iteration log), ``hessian`` (``'auto'``, the
        default, or ``'bfgs'``: callbacks give no Hessian, so both mean damped
        BFGS), ``second_order_correction``, ``working_set``, ``qp_reuse``,
        ``step_bound``, ``penalty_init``, ``penalty_max``,
        ``scaling_max_gradient`` and ``scaling_target_gradient`` (a constraint
        whose gradient at ``x0`` has an entry above the first, default 100,
        is scaled so that its largest entry is the second, default 1, the
        objective so that it is the first; never scaled up) and ``scaling_min_factor``. See :class:`vmc.SqpSettings`.
    multistart : int, optional
        ``k >= 1`` also solves from ``k - 1`` random points
        (``numpy.random.default_rng(seed)``): uniform in ``[lb_j, ub_j]`` where
        both bounds are finite, else in ``x0_j ± 2 max(1, |x0_j|)`` cut at the
        finite bound. The result is the best attempt's (a success with the
        least objective; without one, the least violation).
    seed : int, optional
        The seed of the multistart's random points.

    Returns
    -------
    OptimizeResult
        The solution, its multipliers and statistics; with ``multistart``
        also ``attempts`` (one dict per start: ``x0``, ``x``, ``fun``,
        ``status``, ``success``, ``nit``, ``max_violation``, ``message``) and
        ``best_attempt``, its index.

    Raises
    ------
    InvalidInputError
        Invalid input (a ``ValueError`` naming the field).

    Examples
    --------
    Hock–Schittkowski problem 71:

    >>> import vmc
    >>> res = vmc.minimize(
    ...     lambda x: x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
    ...     [1.0, 5.0, 5.0, 1.0],
    ...     bounds=[(1, 5)] * 4,
    ...     constraints=[
    ...         {"type": "ineq", "fun": lambda x: x[0] * x[1] * x[2] * x[3] - 25.0},
    ...         {"type": "eq", "fun": lambda x: x @ x - 40.0},
    ...     ],
    ... )
    >>> res.success, round(res.fun, 6)
    (True, 17.014017)
    """
    x0 = np.atleast_1d(np.asarray(x0, dtype=float)).ravel()
    n = x0.size
    args = tuple(args)
    lb, ub = _bounds(bounds, n)
    cons = _constraints(constraints, x0)
    opts = dict(options or {})
    if multistart is None:
        return _solve_once(fun, jac, args, x0, lb, ub, cons, opts)
    if isinstance(multistart, bool) or not isinstance(multistart, (int, np.integer)) or multistart < 1:
        raise invalid("multistart", f"multistart = {multistart!r}: expected an integer >= 1", expected=">= 1",
                      got=repr(multistart))
    starts = [x0] + list(_random_starts(x0, lb, ub, int(multistart) - 1, seed))

    def attempt(k: int) -> Union[OptimizeResult, BaseException]:
        try:
            return _solve_once(fun, jac, args, starts[k], lb, ub, cons, dict(opts))
        except (ArithmeticError, ValueError) as exc:
            # a random start outside the functions' domain is a failed attempt,
            # not the end of the multistart (the user's own x0 still raises)
            if k == 0 or isinstance(exc, _InvalidInput):
                raise
            return exc

    workers = max(1, min(len(starts), os.cpu_count() or 1))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        outcomes = list(pool.map(attempt, range(len(starts))))
    attempts = []
    for k, out in enumerate(outcomes):
        if isinstance(out, BaseException):
            attempts.append(dict(x0=starts[k], x=starts[k], fun=float("nan"), status=Status.NUMERICAL_ERROR,
                                 success=False, nit=0, max_violation=float("inf"),
                                 message=f"not defined at the start: {type(out).__name__}: {out}"))
        else:
            attempts.append(dict(x0=starts[k], x=out["x"], fun=out["fun"], status=out["status"],
                                 success=out["success"], nit=out["nit"], max_violation=out["max_violation"],
                                 message=out["message"]))
    best = min(range(len(starts)), key=lambda k: _rank(attempts[k]))
    result = outcomes[best]
    assert isinstance(result, OptimizeResult)
    result["attempts"] = attempts
    result["best_attempt"] = best
    return result


def _rank(a: Mapping[str, Any]) -> Tuple[int, float]:
    """Successes first (least objective), then the rest by violation."""
    if a["success"] and np.isfinite(a["fun"]):
        return (0, float(a["fun"]))
    v = float(a["max_violation"])
    return (1, v if np.isfinite(v) else float("inf"))


def _random_starts(x0: np.ndarray, lb: Optional[list], ub: Optional[list], count: int,
                   seed: Optional[int]) -> Iterable[np.ndarray]:
    """Uniform in the box where it is finite, else in a window of width 4 max(1, |x0_j|) around x0_j."""
    rng = np.random.default_rng(seed)
    s = 2.0 * np.maximum(1.0, np.abs(x0))
    lbv = np.full(x0.size, -np.inf) if lb is None else np.asarray(lb, dtype=float)
    ubv = np.full(x0.size, np.inf) if ub is None else np.asarray(ub, dtype=float)
    lo, hi = x0 - s, x0 + s
    only_lb = np.isfinite(lbv) & ~np.isfinite(ubv)
    only_ub = ~np.isfinite(lbv) & np.isfinite(ubv)
    lo = np.where(only_lb, np.maximum(lbv, lo), lo)
    hi = np.where(only_lb, lo + 2.0 * s, hi)
    hi = np.where(only_ub, np.minimum(ubv, hi), hi)
    lo = np.where(only_ub, hi - 2.0 * s, lo)
    both = np.isfinite(lbv) & np.isfinite(ubv)
    lo = np.where(both, lbv, lo)
    hi = np.where(both, ubv, hi)
    for _ in range(count):
        yield rng.uniform(lo, hi)


def _solve_once(fun: Callable[..., Any], jac: Union[None, bool, Callable[..., Any]], args: Tuple, x0: np.ndarray,
                lb: Optional[list], ub: Optional[list], cons: Dict[str, Any],
                options: Dict[str, Any]) -> OptimizeResult:
    if jac is True:
        cache: Dict[str, Any] = {}

        def value_and_grad(x: np.ndarray) -> Tuple[float, np.ndarray]:
            if cache.get("x") is None or not np.array_equal(cache["x"], x):
                f, g = fun(x, *args)
                cache.update(x=np.array(x), f=float(f), g=np.asarray(g, dtype=float))
            return cache["f"], cache["g"]

        objective: Callable = lambda x: value_and_grad(x)[0]  # noqa: E731
        gradient: Optional[Callable] = lambda x: value_and_grad(x)[1]  # noqa: E731
    else:
        objective = lambda x: fun(x, *args)  # noqa: E731
        gradient = (lambda x: jac(x, *args)) if callable(jac) else None  # noqa: E731
    raw = _vmc._minimize(objective, x0.tolist(), jac=gradient, lb=lb, ub=ub, options=options, **cons)
    result = OptimizeResult(raw)
    result["status"] = Status(raw["status"])
    # The solver's Lagrangian is f + lambda^T c_eq + mu^T c_ineq with c_ineq = -g for
    # SciPy's g(x) >= 0; flipping lambda gives grad f = J_eq^T lambda + J_g^T mu + z_lower - z_upper.
    result["lambda_eq"] = -np.asarray(raw["lambda_eq"])
    x = result["x"]
    result["jac"] = (np.asarray(gradient(x), dtype=float) if gradient is not None
                     else _difference_gradient(objective, x, lb, ub))
    if not result["message"]:
        result["message"] = str(result["status"])
    return result


def _difference_gradient(f: Callable[[np.ndarray], float], x: np.ndarray, lb: Optional[list],
                         ub: Optional[list]) -> np.ndarray:
    """Central differences, one-sided next to a bound (points stay in the bounds)."""
    lo = np.full(x.size, -np.inf) if lb is None else np.asarray(lb, dtype=float)
    hi = np.full(x.size, np.inf) if ub is None else np.asarray(ub, dtype=float)
    g = np.zeros_like(x)
    f0 = None
    for j in range(x.size):
        width = hi[j] - lo[j]
        if width <= 0:
            continue
        h = min(np.finfo(float).eps ** (1.0 / 3.0) * max(1.0, abs(x[j])), 0.25 * width)
        xp, xm = x.copy(), x.copy()
        if x[j] - h >= lo[j] and x[j] + h <= hi[j]:
            xp[j] += h
            xm[j] -= h
            g[j] = (f(xp) - f(xm)) / (2.0 * h)
            continue
        if x[j] + 2 * h > hi[j]:
            h = -h
        if f0 is None:
            f0 = f(x)
        xp[j] += h
        xm[j] += 2 * h
        g[j] = (-3.0 * f0 + 4.0 * f(xp) - f(xm)) / (2.0 * h)
    return g

"""``vmc.minimize``: the SQP solver with ``scipy.optimize.minimize`` conventions.

Constraints are dicts ``{'type': 'eq' | 'ineq', 'fun': f, 'jac': J, 'args': ()}``
where ``'ineq'`` means ``f(x) >= 0`` (SciPy's convention; the solver itself
works with ``c(x) <= 0``). Bounds are a sequence of ``(lo, hi)`` pairs with
``None`` for an infinite side, or any object with ``lb`` and ``ub`` arrays such
as ``scipy.optimize.Bounds``.

Missing derivatives (``jac=None``, a constraint without ``'jac'``) are replaced
by central differences with step ``eps**(1/3) * max(1, |x_j|)``, accurate to
about ``1e-10`` relative for smooth functions — two evaluations per variable.
"""

from __future__ import annotations

import enum
from typing import Any, Callable, Dict, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _vmc
from ._errors import invalid


class Status(str, enum.Enum):
    """How a solve ended; compares equal to its name (``Status.SOLVED == "Solved"``)."""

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
    #: Trajectory solves only: converged at the nodes, but between them the path
    #: cuts into an obstacle or overshoots a bound beyond the dense check's tolerance.
    VIOLATED_BETWEEN_NODES = "ViolatedBetweenNodes"

    def __str__(self) -> str:
        return self.value


class OptimizeResult(dict):
    """The result of :func:`minimize`, a dict with attribute access like SciPy's.

    Fields: ``x``, ``fun``, ``jac`` (objective gradient at ``x``), ``success``,
    ``status`` (:class:`Status`), ``message``, ``nit``, ``nfev``, ``njev``,
    ``ngev``, ``ncev``, ``nhev``; the multipliers ``lambda_eq`` and ``mu_ineq``
    (one per constraint component, in the order given) with
    ``grad f = sum lambda_i grad h_i + sum mu_i grad g_i + z_lower - z_upper``
    for equalities ``h(x) = 0`` and inequalities ``g(x) >= 0``, ``mu >= 0``, and the bound multipliers
    ``z_lower``, ``z_upper``; the scaled KKT residuals ``stationarity``,
    ``feasibility``, ``complementarity``, the unscaled ``max_violation``;
    ``qp_solves``, ``qp_iterations`` and ``timings`` (seconds).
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
) -> OptimizeResult:
    """Minimize ``fun(x, *args)`` subject to constraints and bounds by SQP.

    Parameters follow :func:`scipy.optimize.minimize`: ``jac`` is a callable
    returning the gradient, ``True`` if ``fun`` returns ``(f, grad)``, or
    ``None`` for central differences. ``options`` keys: ``maxiter``,
    ``max_time`` (seconds), ``tol``, ``tol_feasibility``,
    ``tol_complementarity``, ``acceptable_tol``, ``acceptable_iter``,
    ``disp`` (print the iteration log), ``hessian`` (``'auto'``, the default,
    or ``'bfgs'``: callbacks give no Hessian, so both mean damped BFGS),
    ``second_order_correction``, ``working_set``, ``qp_reuse``.

    A solve that does not converge is not an exception: check ``result.success``
    and ``result.status``. Invalid input raises :class:`vmc.InvalidInputError`
    (a ``ValueError``); an exception raised inside a callback propagates
    unchanged.
    """
    x0 = np.atleast_1d(np.asarray(x0, dtype=float)).ravel()
    n = x0.size
    args = tuple(args)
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
    lb, ub = _bounds(bounds, n)
    cons = _constraints(constraints, x0)
    raw = _vmc._minimize(objective, x0.tolist(), jac=gradient, lb=lb, ub=ub, options=dict(options or {}), **cons)
    result = OptimizeResult(raw)
    result["status"] = Status(raw["status"])
    # The solver's Lagrangian is f + lambda^T c_eq + mu^T c_ineq with c_ineq = -g for
    # SciPy's g(x) >= 0; flipping lambda gives grad f = J_eq^T lambda + J_g^T mu + z_lower - z_upper.
    result["lambda_eq"] = -np.asarray(raw["lambda_eq"])
    x = result["x"]
    result["jac"] = np.asarray(gradient(x), dtype=float) if gradient is not None else _central_gradient(objective, x)
    if not result["message"]:
        result["message"] = str(result["status"])
    return result


def _central_gradient(f: Callable[[np.ndarray], float], x: np.ndarray) -> np.ndarray:
    g = np.empty_like(x)
    for j in range(x.size):
        h = np.finfo(float).eps ** (1.0 / 3.0) * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        g[j] = (f(xp) - f(xm)) / (2.0 * h)
    return g

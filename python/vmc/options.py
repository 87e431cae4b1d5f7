"""Typed solve options: the core's ``SolveOptions`` and ``SqpSettings`` as dataclasses.

:func:`vmc.solve`, :func:`vmc.solve_many`, :func:`vmc.solve_fleet` and
:func:`vmc.distributed.solve_many` take either these objects or the plain dict
of the same names. A field left at ``None`` is the core's default, which
:meth:`SolveOptions.defaults` reads from the core itself (so the two cannot
drift apart). Enumerated values are snake_case (``hessian='bfgs'``); the
PascalCase spellings of earlier releases (``'Bfgs'``) are still accepted.

Examples
--------
>>> import vmc
>>> opts = vmc.SolveOptions(sqp=vmc.SqpSettings(max_iter=100, hessian="bfgs"), clearance_rounds=1)
>>> opts.to_dict()
{'sqp': {'max_iter': 100, 'hessian': 'bfgs'}, 'clearance_rounds': 1}
>>> vmc.SolveOptions.defaults().clearance_rounds
3
"""

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Union

from . import _vmc
from ._errors import invalid_at
from ._json import strict_dumps

__all__ = ["CheckTolerance", "SolveOptions", "SqpSettings", "options_dict", "options_json"]

#: The values of ``SqpSettings.hessian``.
HESSIANS = ("auto", "bfgs", "exact", "hybrid")
#: The values of ``SolveOptions.obstacle_form``.
OBSTACLE_FORMS = ("squared", "signed_distance")
# Fields whose JSON ``null`` means "no limit" (infinity) rather than "unset".
_UNBOUNDED = ("max_time", "multistart_tail")


@dataclass
class SqpSettings:
    """Settings of the SQP solver (the core's ``SqpSettings``; ``None`` is its default).

    Parameters
    ----------
    max_iter : int, optional
        Most SQP iterations (core default 200).
    max_time : float, optional
        Wall-time limit in seconds; ``math.inf`` for none (the default).
    tol, tol_feasibility, tol_complementarity : float, optional
        Stationarity, feasibility and complementarity tolerances of the
        scaled problem (default 1e-8 each).
    acceptable_tol : float, optional
        The looser tolerance of ``SolvedAcceptable`` (default 1e-5).
    acceptable_iter : int, optional
        Consecutive acceptable iterations that end the solve (default 15).
    hessian : {'auto', 'bfgs', 'exact', 'hybrid'}, optional
        How the QP Hessian is obtained (default ``'auto'``: the method's choice).
    scaling_max_gradient, scaling_target_gradient, scaling_min_factor : float, optional
        Gradient scaling at the start: a function whose gradient has an entry
        above ``scaling_max_gradient`` (default 100) is scaled so that its
        largest entry is that, for a constraint ``scaling_target_gradient``
        (default 100; 1 in :func:`vmc.minimize`), by no less than
        ``scaling_min_factor`` (default 1e-8).
    armijo, backtrack, min_step : float, optional
        The merit line search (defaults 1e-4, 0.5, 1e-10).
    second_order_correction : bool, optional
        Try a second-order correction of a rejected full step (default True).
    penalty_init, penalty_max : float, optional
        The ℓ1 penalty's start and ceiling (defaults 1 and 1e10).
    working_set : bool, optional
        Leave out inequalities that cannot become active (default True).
    working_set_factor : float, optional
        Safety factor of that rule (default 3).
    active_set_prediction : bool, optional
        Try the last active set's equality QP first (default True).
    step_bound : bool, optional
        Bound the step after a short line-search step (default True).
    qp_reuse : bool, optional
        Reuse Clarabel's structure between QPs (default True).
    qp_tol_loose, qp_tol_tight : float, optional
        Clarabel's tolerances far from and near the solution (1e-6, 1e-10).
    qp_max_iter : int, optional
        Clarabel iterations per QP (default 100).
    qp_equilibrate : bool, optional
        Clarabel's Ruiz scaling (default True).
    verbose : bool, optional
        One line per iteration on stderr (default False).
    warm_start_hessian : bool, optional
        Keep the BFGS matrix for a warm start (default True).
    """

    max_iter: Optional[int] = None
    max_time: Optional[float] = None
    tol: Optional[float] = None
    tol_feasibility: Optional[float] = None
    tol_complementarity: Optional[float] = None
    acceptable_tol: Optional[float] = None
    acceptable_iter: Optional[int] = None
    hessian: Optional[str] = None
    scaling_max_gradient: Optional[float] = None
    scaling_target_gradient: Optional[float] = None
    scaling_min_factor: Optional[float] = None
    armijo: Optional[float] = None
    backtrack: Optional[float] = None
    min_step: Optional[float] = None
    second_order_correction: Optional[bool] = None
    penalty_init: Optional[float] = None
    penalty_max: Optional[float] = None
    working_set: Optional[bool] = None
    working_set_factor: Optional[float] = None
    active_set_prediction: Optional[bool] = None
    step_bound: Optional[bool] = None
    qp_reuse: Optional[bool] = None
    qp_tol_loose: Optional[float] = None
    qp_tol_tight: Optional[float] = None
    qp_max_iter: Optional[int] = None
    qp_equilibrate: Optional[bool] = None
    verbose: Optional[bool] = None
    warm_start_hessian: Optional[bool] = None

    def to_dict(self) -> Dict[str, Any]:
        """The fields that are set, in the core's names and spellings."""
        return _normalize_sqp(_set_fields(self), "options.sqp")


@dataclass
class CheckTolerance:
    """How far between the nodes a path may cut an obstacle or overshoot a bound.

    Parameters
    ----------
    obstacle : float, optional
        Penetration relative to the obstacle's depth (default 0.01).
    bound : float, optional
        Violation relative to the bound's range (default 0.05).
    """

    obstacle: Optional[float] = None
    bound: Optional[float] = None

    def to_dict(self) -> Dict[str, Any]:
        """The fields that are set."""
        return _set_fields(self)


@dataclass
class SolveOptions:
    """Options of :func:`vmc.solve` (the core's ``SolveOptions``; ``None`` is its default).

    Parameters
    ----------
    sqp : SqpSettings, optional
        The SQP's settings.
    dense_samples : int, optional
        Samples of the dense check between the nodes (default 1000).
    check_tolerance : CheckTolerance, optional
        The dense check's tolerances.
    clearance_rounds : int, optional
        How many times a path that cuts an obstacle between the nodes is
        solved again with obstacle rows at the cuts (default 3; 0 for none).
    predict_clearance : bool, optional
        With ``clearance_rounds > 0``, start the first solve with obstacle
        rows where the starting path wraps an obstacle, where the optimum's
        interpolant tends to cut between the nodes (default ``True``).
    multistart_tail : float, optional
        A multistart attempt taking this many times the iterations or time of
        the best one so far is stopped (default 4; ``math.inf`` lets every
        attempt finish).
    obstacle_form : {'squared', 'signed_distance'}, optional
        How an obstacle's constraint is written in the NLP (default ``'squared'``).
    """

    sqp: Optional[SqpSettings] = None
    dense_samples: Optional[int] = None
    check_tolerance: Optional[CheckTolerance] = None
    clearance_rounds: Optional[int] = None
    predict_clearance: Optional[bool] = None
    multistart_tail: Optional[float] = None
    obstacle_form: Optional[str] = None

    def to_dict(self) -> Dict[str, Any]:
        """The fields that are set, nested, in the core's names and spellings."""
        out: Dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            if isinstance(value, (SqpSettings, CheckTolerance)):
                value = value.to_dict()
            out[f.name] = value
        return _normalize(out)

    @classmethod
    def defaults(cls) -> "SolveOptions":
        """Every field at the core's default, read from the core."""
        core = json.loads(_vmc.default_solve_options())
        sqp = core.pop("sqp")
        tol = core.pop("check_tolerance")
        core.pop("refine", None)  # solve's own ``refine=`` argument
        for name in _UNBOUNDED:
            if name in core and core[name] is None:
                core[name] = math.inf
        if sqp.get("max_time", 0.0) is None:
            sqp["max_time"] = math.inf
        sqp["hessian"] = _snake(sqp["hessian"])
        return cls(sqp=SqpSettings(**sqp), check_tolerance=CheckTolerance(**tol), **core)


def _set_fields(obj: Any) -> Dict[str, Any]:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if getattr(obj, f.name) is not None}


def _snake(name: str) -> str:
    out = []
    for i, ch in enumerate(name):
        if ch.isupper() and i > 0:
            out.append("_")
        out.append(ch.lower())
    return "".join(out)


def _choice(value: Any, allowed: tuple, where: str) -> str:
    if not isinstance(value, str) or _snake(value) not in allowed:
        choices = ", ".join(repr(a) for a in allowed)
        raise invalid_at(where, f"{value!r}: expected one of {choices}", expected=choices, got=repr(value))
    return _snake(value)


def _normalize_sqp(sqp: Mapping[str, Any], where: str) -> Dict[str, Any]:
    out = dict(sqp)
    if "hessian" in out:
        out["hessian"] = _choice(out["hessian"], HESSIANS, f"{where}.hessian")
    return out


def _normalize(options: Mapping[str, Any]) -> Dict[str, Any]:
    """A user's options dict in the core's spellings (snake_case enums)."""
    out = dict(options)
    if isinstance(out.get("sqp"), SqpSettings):
        out["sqp"] = out["sqp"].to_dict()
    elif isinstance(out.get("sqp"), Mapping):
        out["sqp"] = _normalize_sqp(out["sqp"], "options.sqp")
    if isinstance(out.get("check_tolerance"), CheckTolerance):
        out["check_tolerance"] = out["check_tolerance"].to_dict()
    if "obstacle_form" in out and out["obstacle_form"] is not None:
        out["obstacle_form"] = _choice(out["obstacle_form"], OBSTACLE_FORMS, "options.obstacle_form")
    return out


def options_dict(options: Union[SolveOptions, Mapping[str, Any], None]) -> Optional[Dict[str, Any]]:
    """``options`` (a :class:`SolveOptions`, a dict or ``None``) as a dict in the core's spellings."""
    if options is None:
        return None
    if isinstance(options, SolveOptions):
        return options.to_dict()
    if isinstance(options, Mapping):
        return _normalize(options)
    raise invalid_at("options", f"expected a vmc.SolveOptions or a dict, got {type(options).__name__}")


def options_json(options: Union[SolveOptions, Mapping[str, Any], None]) -> Optional[str]:
    """The JSON the core reads for ``options`` (a :class:`SolveOptions`, a dict or ``None``).

    Unset (``None``) entries are left out, except where ``None`` is how a
    dict says "no limit" (``multistart_tail``, ``sqp.max_time``); infinity
    is written as JSON ``null`` there.
    """
    data = options_dict(options)
    if data is None:
        return None
    return strict_dumps(data, "options", _UNBOUNDED)

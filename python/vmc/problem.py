"""Optimal-control problems (P1, Sec. 2.4), methods and solutions.

A problem is stated once — model, cost, boundary conditions, bounds, obstacles —
and solved by any method::

    import vmc
    problem = vmc.scenarios.robot(case=3)
    sol = vmc.solve(problem, method=vmc.Baseline(), nodes=25)
    print(sol.status, sol.tf)

The Rust core validates everything; bad input raises :class:`vmc.InvalidInputError`
(a ``ValueError``) naming the field. A solve that does not converge is not an
exception: check ``sol.success`` and ``sol.status``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _vmc
from ._errors import invalid, invalid_at
from ._json import strict_dumps
from .guesses import GuessLike, guess_json
from .optimize import Status
from .options import SolveOptions, options_dict, options_json
from .stats import SolveStats

Vector = Sequence[float]

# ---------------------------------------------------------------- models


@dataclass(frozen=True)
class DoubleIntegrator:
    """The double integrator r'' = u; states (r, r'), controls r''.

    Parameters
    ----------
    dim : {1, 2, 3}, optional
        Position components (default 1).
    """

    dim: int = 1

    def spec(self) -> Dict[str, Any]:
        """The model in the schema of :meth:`Problem.from_dict` (a JSON-compatible dict)."""
        return {"model": "double_integrator", "dim": self.dim}


@dataclass(frozen=True)
class Unicycle:
    """Two-wheel robot (Eq. 7.35): x' = v cos(theta), y' = v sin(theta), theta' = omega.

    States ``(x, y, theta)``, controls ``(v, omega)``.

    Parameters
    ----------
    gear : {'forward', 'reverse'}, optional
        Heading along the velocity, ``v >= 0`` (default, the dissertation's
        choice), or against it, ``v <= 0``.
    """

    gear: str = "forward"

    def spec(self) -> Dict[str, Any]:
        """The model in the schema of :meth:`Problem.from_dict` (a JSON-compatible dict)."""
        return {"model": "unicycle", "gear": self.gear}


@dataclass(frozen=True)
class Shear:
    """River current u_c = -speed * y / depth, v_c = 0 (Sec. 8.1).

    Parameters
    ----------
    speed : float, optional
        The current's speed at ``y = -depth`` (default 1).
    depth : float, optional
        The length over which it grows linearly (default 1).
    """

    speed: float = 1.0
    depth: float = 1.0

    def spec(self) -> Dict[str, Any]:
        """The current in the schema of :meth:`Problem.from_dict` (a JSON-compatible dict)."""
        return {"kind": "shear", "speed": self.speed, "depth": self.depth}


@dataclass(frozen=True)
class Uniform:
    """A uniform current.

    Parameters
    ----------
    velocity : tuple of 2 floats, optional
        The current's velocity (default at rest).
    """

    velocity: Tuple[float, float] = (0.0, 0.0)

    def spec(self) -> Dict[str, Any]:
        """The current in the schema of :meth:`Problem.from_dict` (a JSON-compatible dict)."""
        return {"kind": "uniform", "velocity": list(self.velocity)}


@dataclass(frozen=True)
class Boat:
    """Boat at constant speed in a current (Eq. 7.33); the heading theta is the control.

    Parameters
    ----------
    speed : float, optional
        The boat's speed through the water (default 1).
    current : Shear or Uniform, optional
        The current (default ``Shear()``).
    """

    speed: float = 1.0
    current: Union[Shear, Uniform] = field(default_factory=Shear)

    def spec(self) -> Dict[str, Any]:
        """The model in the schema of :meth:`Problem.from_dict` (a JSON-compatible dict)."""
        return {"model": "boat", "speed": self.speed, "current": self.current.spec()}


Model = Union[DoubleIntegrator, Unicycle, Boat]

# ------------------------------------------------------------- obstacles


@dataclass(frozen=True)
class Circle:
    """A disc obstacle.

    Parameters
    ----------
    center : tuple of 2 floats
        Its centre.
    radius : float
        Its radius (positive).
    buffer : float, optional
        Keep-out distance added to the radius (default 0).
    """

    center: Tuple[float, float]
    radius: float
    buffer: float = 0.0

    def spec(self) -> Dict[str, Any]:
        """The obstacle in the schema of :meth:`Problem.from_dict` (a JSON-compatible dict)."""
        return {"shape": "circle", "center": list(self.center), "radius": self.radius, "buffer": self.buffer}


@dataclass(frozen=True)
class Polygon:
    """A convex polygon obstacle.

    Parameters
    ----------
    vertices : sequence of (x, y)
        At least three vertices in order, either orientation.
    buffer : float, optional
        Keep-out distance around it (default 0).
    """

    vertices: Sequence[Tuple[float, float]]
    buffer: float = 0.0

    def spec(self) -> Dict[str, Any]:
        """The obstacle in the schema of :meth:`Problem.from_dict` (a JSON-compatible dict)."""
        return {"shape": "polygon", "vertices": [list(v) for v in self.vertices], "buffer": self.buffer}


@dataclass(frozen=True)
class Capsule:
    """Points within ``radius`` of the segment from ``a`` to ``b`` (a wall with round ends).

    Parameters
    ----------
    a, b : tuple of 2 floats
        The segment's ends.
    radius : float
        Its half-thickness (positive).
    buffer : float, optional
        Keep-out distance around it (default 0).
    """

    a: Tuple[float, float]
    b: Tuple[float, float]
    radius: float
    buffer: float = 0.0

    def spec(self) -> Dict[str, Any]:
        """The obstacle in the schema of :meth:`Problem.from_dict` (a JSON-compatible dict)."""
        return {"shape": "capsule", "a": list(self.a), "b": list(self.b), "radius": self.radius,
                "buffer": self.buffer}


Obstacle = Union[Circle, Polygon, Capsule]

# ---------------------------------------------------------------- problem

CostLike = Union[str, Dict[str, Any]]


def _cost_spec(cost: CostLike, weights: Optional[Vector]) -> Dict[str, Any]:
    if isinstance(cost, dict):
        return cost
    if cost == "minimum_time":
        return {"mayer": [{"term": "final_time"}], "lagrange": []}
    if cost == "control_effort":
        if weights is None:
            raise invalid("cost_weights", "cost='control_effort' needs cost_weights (one per control)")
        return {"mayer": [], "lagrange": [{"term": "control_effort", "weights": list(map(float, weights))}]}
    raise invalid("cost", f"cost = {cost!r}: expected 'minimum_time', 'control_effort' or a dict")


class Problem:
    """An optimal-control problem: ``min J`` subject to the model, conditions, bounds, obstacles.

    Parameters
    ----------
    model : DoubleIntegrator, Unicycle or Boat
        The vehicle's dynamics.
    t0 : float, optional
        The initial time (default 0).
    tf : float, optional
        A fixed final time. Without it the final time is free, from ``tf_guess``
        within ``tf_bounds``.
    tf_guess : float, optional
        The free final time's starting value (default 1).
    tf_bounds : (float or None, float or None), optional
        Bounds on the free final time (default unbounded).
    cost : str or dict, optional
        ``'minimum_time'`` (default), ``'control_effort'`` (½ Σ w u², with
        ``cost_weights``), or the core's dict form ``{'mayer': [...], 'lagrange': [...]}``.
    cost_weights : sequence of float, optional
        One weight per control for ``'control_effort'``.
    initial_position, initial_velocity, final_position, final_velocity : sequence of float, optional
        Boundary conditions (``None``: free).
    initial_heading, final_heading : float, optional
        Boundary headings in radians (unicycle, boat).
    final_drift : sequence of float, optional
        A moving target: ``r(t_f) = final_position + final_drift * t_f``.
    state_bounds, control_bounds : sequence of (lo, hi), optional
        One pair per state / control (``None`` or ``±inf`` for free).
    obstacles : sequence of Circle, Polygon or Capsule, optional
        The obstacles, each with its keep-out buffer.
    vehicle_radius : float, optional
        Added to every obstacle's buffer (default 0).

    Raises
    ------
    vmc.InvalidInputError
        Naming the field of the first invalid input.
    """

    def __init__(
        self,
        model: Model,
        *,
        t0: float = 0.0,
        tf: Optional[float] = None,
        tf_guess: float = 1.0,
        tf_bounds: Tuple[Optional[float], Optional[float]] = (None, None),
        cost: CostLike = "minimum_time",
        cost_weights: Optional[Vector] = None,
        initial_position: Optional[Vector] = None,
        initial_velocity: Optional[Vector] = None,
        initial_heading: Optional[float] = None,
        final_position: Optional[Vector] = None,
        final_drift: Optional[Vector] = None,
        final_velocity: Optional[Vector] = None,
        final_heading: Optional[float] = None,
        state_bounds: Optional[Sequence[Tuple[Optional[float], Optional[float]]]] = None,
        control_bounds: Optional[Sequence[Tuple[Optional[float], Optional[float]]]] = None,
        obstacles: Sequence[Obstacle] = (),
        vehicle_radius: float = 0.0,
    ) -> None:
        def vec(v: Optional[Vector]) -> Optional[List[float]]:
            return None if v is None else [float(a) for a in np.atleast_1d(np.asarray(v, dtype=float))]

        def finite_or_none(v: Optional[float]) -> Optional[float]:
            return None if v is None or math.isinf(float(v)) else float(v)

        def pairs(b):
            if b is None:
                return None
            return [[finite_or_none(lo), finite_or_none(hi)] for lo, hi in b]

        if tf is not None:
            final_time: Dict[str, Any] = {"fixed": float(tf)}
        else:
            lo, hi = tf_bounds
            final_time = {"guess": float(tf_guess), "lower": finite_or_none(lo), "upper": finite_or_none(hi)}
        spec = {
            "model": model.spec(),
            "t0": float(t0),
            "final_time": final_time,
            "cost": _cost_spec(cost, cost_weights),
            "initial_position": vec(initial_position),
            "initial_velocity": vec(initial_velocity),
            "initial_heading": None if initial_heading is None else float(initial_heading),
            "final_position": vec(final_position),
            "final_drift": vec(final_drift),
            "final_velocity": vec(final_velocity),
            "final_heading": None if final_heading is None else float(final_heading),
            "state_bounds": pairs(state_bounds),
            "control_bounds": pairs(control_bounds),
            "obstacles": [o.spec() for o in obstacles],
            "vehicle_radius": float(vehicle_radius),
        }
        self._inner = _vmc.Problem(_dumps(spec))

    @classmethod
    def _wrap(cls, inner: Any) -> "Problem":
        p = cls.__new__(cls)
        p._inner = inner
        return p

    def to_dict(self) -> Dict[str, Any]:
        """The validated problem as the core sees it (JSON-compatible dict), in the schema of :meth:`from_dict`."""
        return json.loads(self._inner.to_json())

    @classmethod
    def from_dict(cls, data: Dict[str, Any]) -> "Problem":
        """A problem from a dict in the schema of :meth:`to_dict` (so ``Problem.from_dict(p.to_dict())`` is ``p``).

        Fields (all but ``model`` optional)::

            model            {"model": "unicycle" | "double_integrator" | "boat", ...its parameters}
                             ({"model": "unicycle", "gear": "forward"}, {"model": "double_integrator",
                             "dim": 2}, {"model": "boat", "speed": 1, "current": {"kind": "shear", ...}})
            t0               number (default 0)
            final_time       {"fixed": tf} or {"free": {"guess": g, "lower": lo, "upper": hi}}
                             (default free from 1; a missing bound is unbounded)
            cost             {"mayer": [{"term": "final_time"}], "lagrange": [...]} (default minimum time)
            initial, final   {"position": [...], "velocity": [...], "heading": rad};
                             final also "drift" (a moving target r(t_f) = position + drift t_f)
            state_bounds     one {"lower": lo, "upper": hi} or [lo, hi] per state (a missing end is free)
            control_bounds   the same per control
            obstacles        {"obstacles": [{"shape": "circle", "center": [x, y], "radius": r,
                             "buffer": b}, ...], "vehicle_radius": r}, or just the list
            moving_obstacles [{"times": [...], "points": [[x, y], ...], "radius": r}]

        ``None`` and ``±inf`` are a missing value (TOML has no null). Errors raise
        :class:`vmc.InvalidInputError` naming the field (``initial.heading``,
        ``state_bounds[2]``, ``obstacles[1]``).
        """
        if not isinstance(data, dict):
            raise invalid_at("problem", f"expected a dict, got {type(data).__name__}")
        return cls._wrap(_vmc.problem_from_dict(_dumps(_infinite_to_none(data))))

    @classmethod
    def from_file(cls, path: Union[str, "os.PathLike[str]"]) -> "Problem":
        """A problem from a ``.toml`` or ``.json`` file in the schema of :meth:`from_dict`."""
        return cls.from_dict(_read_table(path))

    @property
    def obstacles(self) -> List[Dict[str, Any]]:
        """Obstacle descriptions (``shape``, geometry, ``buffer``)."""
        return list(self.to_dict()["obstacles"]["obstacles"])

    @property
    def vehicle_radius(self) -> float:
        """The radius added to every obstacle's buffer (0 for a point vehicle)."""
        return float(self.to_dict()["obstacles"].get("vehicle_radius", 0.0))

    def __repr__(self) -> str:
        return repr(self._inner)


def _infinite_to_none(v: Any) -> Any:
    """``±inf`` as a missing value (the JSON the core reads has no infinity, TOML no null)."""
    if isinstance(v, dict):
        return {k: _infinite_to_none(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_infinite_to_none(x) for x in v]
    if isinstance(v, float) and math.isinf(v):
        return None
    return v


def _read_table(path: Union[str, "os.PathLike[str]"]) -> Dict[str, Any]:
    """A ``.toml`` or ``.json`` file as a dict."""
    name = os.fspath(path)
    suffix = os.path.splitext(name)[1].lower()
    try:
        if suffix == ".json":
            with open(name, encoding="utf-8") as f:
                data = json.load(f)
        elif suffix == ".toml":
            try:
                import tomllib  # type: ignore[import-not-found]
            except ImportError:  # Python < 3.11
                import tomli as tomllib  # type: ignore[import-not-found,no-redef]
            with open(name, "rb") as f:
                data = tomllib.load(f)
        else:
            raise invalid_at(name, "expected a .toml or .json file")
    except (OSError, ValueError) as exc:
        if isinstance(exc, _vmc.InvalidInputError):
            raise
        raise invalid_at(name, str(exc)) from exc
    if not isinstance(data, dict):
        raise invalid_at(name, "expected a table (dict) at the top level")
    return data


def _dumps(obj: Any) -> str:
    """Strict JSON for the core (no NaN/Infinity literals; unset dict entries dropped)."""
    return strict_dumps(obj, "problem")


# ---------------------------------------------------------------- methods


@dataclass(frozen=True)
class Baseline:
    """Full-space LGL collocation of states and controls (Sec. 3.4, Table 3.1).

    No settings: states and controls at every node and ``t_f`` are the
    variables, the dynamics the collocation defects. The reference optimum
    for the other methods.
    """

    def spec(self) -> Dict[str, Any]:
        """The method as the core reads it (a JSON-compatible dict); bad fields raise InvalidInputError."""
        return {"method": "baseline"}


@dataclass(frozen=True)
class Vmc:
    """Polynomial Virtual Motion Camouflage (Ch. 3): PCPs at the nodes, a polynomial prey.

    Parameters
    ----------
    reference : sequence of float, optional
        The reference point (``n_a`` numbers); ``None`` places it
        automatically far from the path.
    optimize_reference : bool, optional
        Optimize the reference point too, starting from ``reference``
        (default False).
    prey_coefficients : sequence of sequences of float, optional
        One list per position component of coefficients in ascending powers of
        the normalized time (shifted so the prey runs from start to goal);
        ``None`` is the prey of ``straight_line_prey``.
    prey_modes : int, optional
        A free prey instead: the straight line plus ``prey_modes`` smooth
        displacements across the rays from the reference point, whose
        coefficients the optimizer shapes with the PCPs (needs a 2-D or 3-D
        position and at most ``nodes - 2`` modes). The cure when the
        straight-line prey leaves the subspace over-determined, as in a strong
        current (Snell's river).
    straight_line_prey : bool, optional
        The dissertation's prey, the straight line from the start to the goal
        at a uniform pace, whatever the guess. Default False: the prey
        follows the guess's path (the route by default), so the PCPs shape
        the path around it; from the straight-line guess both are the
        straight line. A straight-line prey fixes the progress along the
        line, and with a far reference point the PCPs can then only move the
        path across it (``benches/RESULTS.md`` compares the two on the
        robot cases).
    """

    reference: Optional[Sequence[float]] = None
    optimize_reference: bool = False
    prey_coefficients: Optional[Sequence[Sequence[float]]] = None
    prey_modes: Optional[int] = None
    straight_line_prey: bool = False

    def spec(self) -> Dict[str, Any]:
        """The method as the core reads it (a JSON-compatible dict); bad fields raise InvalidInputError."""
        if self.reference is None:
            if self.optimize_reference:
                raise invalid("reference", "Vmc: optimize_reference needs a starting reference point")
            reference: Any = "auto"
        else:
            key = "optimized" if self.optimize_reference else "fixed"
            reference = {key: [float(v) for v in self.reference]}
        prey: Dict[str, Any] = {"prey": "straight_line" if self.straight_line_prey else "guess"}
        if self.prey_coefficients is not None and self.prey_modes is not None:
            raise invalid("prey_modes", "Vmc: give prey_coefficients or prey_modes, not both")
        if self.prey_coefficients is not None:
            prey = {"prey": "polynomial", "coefficients": [[float(c) for c in row] for row in self.prey_coefficients]}
        if self.prey_modes is not None:
            modes = self.prey_modes
            if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)) or modes < 1:
                raise invalid("prey_modes", f"Vmc.prey_modes = {modes!r}: expected a positive integer",
                              expected=(1, None))
            prey = {"prey": "free_polynomial", "modes": int(modes)}
        return {"method": "vmc", "prey": prey, "reference": reference}


@dataclass(frozen=True)
class Bvmc:
    """B-spline augmented VMC (Ch. 5): the prey is a B-spline whose control points are optimized with the PCPs.

    Parameters
    ----------
    degree : int, optional
        The prey's clamped uniform B-spline degree (default 3; the robot of
        Sec. 8.2 uses 3, Snell's river 4).
    control_points : int, optional
        Its number of control points, n_cp + 1 (default 4; Snell's river 5).
    reference : sequence of float, optional
        The reference point; ``None`` places it automatically far from the path.
    optimize_reference : bool, optional
        Optimize it too, starting from ``reference`` (default False).
    gauge : {'mean', 'basis', 'none'}, optional
        Linear rows on the PCPs that remove the near-redundancy of PCPs and
        control points (default ``'mean'``; see the Rust docs of
        ``transcribe::Gauge``).
    """

    degree: int = 3
    control_points: int = 4
    reference: Optional[Sequence[float]] = None
    optimize_reference: bool = False
    gauge: str = "mean"

    def spec(self) -> Dict[str, Any]:
        """The method as the core reads it (a JSON-compatible dict); bad fields raise InvalidInputError."""
        if self.gauge not in ("mean", "basis", "none"):
            raise invalid("gauge", f"Bvmc.gauge = {self.gauge!r}: expected 'mean', 'basis' or 'none'",
                          expected="'mean', 'basis' or 'none'")
        for name in ("degree", "control_points"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise invalid(name, f"Bvmc.{name} = {value!r}: expected a non-negative integer", expected=(0, None))
        if self.reference is None:
            if self.optimize_reference:
                raise invalid("reference", "Bvmc: optimize_reference needs a starting reference point")
            reference: Any = "auto"
        else:
            key = "optimized" if self.optimize_reference else "fixed"
            reference = {key: [float(v) for v in self.reference]}
        return {"method": "bvmc", "degree": int(self.degree), "control_points": int(self.control_points),
                "reference": reference, "gauge": self.gauge}


@dataclass(frozen=True)
class CertifySettings:
    """Tolerances of the full-space optimality check (Lemma 3.7), see :func:`certify`.

    Parameters
    ----------
    active_tol : float, optional
        An inequality or bound is active within this (linearized) distance of
        its boundary, in the baseline's scaled variables (default 1e-4).
    stationarity_tol : float, optional
        The largest relative NNLS stationarity residual of an optimum
        (default 1e-3).
    feasibility_tol : float, optional
        The largest full-space constraint violation, defects as rates
        (default 1e-3).
    rcond : float, optional
        The pseudo-inverse's singular-value cutoff (default 1e-10).
    """

    active_tol: float = 1e-4
    stationarity_tol: float = 1e-3
    feasibility_tol: float = 1e-3
    rcond: float = 1e-10

    def spec(self) -> Dict[str, Any]:
        """The settings as the core reads them (a JSON-compatible dict)."""
        return {"active_tol": float(self.active_tol), "stationarity_tol": float(self.stationarity_tol),
                "feasibility_tol": float(self.feasibility_tol), "rcond": float(self.rcond)}


@dataclass(frozen=True)
class Sequential:
    """Sequential VMC (Ch. 4, Algorithm 4.1).

    VMC, then the direction-finding LP (P5), the feasibility line search (P6)
    and a warm-started VMC run in the moved subspace, repeated; each run no
    worse than the one before. The iteration history is
    :attr:`Solution.history`.

    Parameters
    ----------
    vmc : Vmc, optional
        The first run (prey, reference point).
    max_iterations : int, optional
        Runs after the first (default 20).
    xi_min : float, optional
        The smallest step of P6 (default 0.02).
    direction_tol : float, optional
        Stop when P5's improvement is below it (default 1e-6).
    step : float, optional
        P5's box relative to the path's extent and t_f (default 0.05).
    max_box : float, optional
        The largest box, as a multiple of ``step``, to which it grows after
        runs that took the whole step (default 1).
    improvement_tol : float, optional
        Stop when a run improves the cost by at most this, relative (default 1e-5).
    prey_modes : int, optional
        Smooth prey displacements per component (default 4).
    warm_hessian : {'exact', 'bfgs', 'hybrid'}, optional
        The Hessian of the warm-started runs (default ``'exact'``).
    move_reference : bool, optional
        Move the reference point too (default True).
    certify : CertifySettings or None, optional
        The Lemma 3.7 check after each run; ``None`` skips it.
    """

    vmc: Vmc = field(default_factory=Vmc)
    max_iterations: int = 20
    xi_min: float = 0.02
    direction_tol: float = 1e-6
    step: float = 0.05
    max_box: float = 1.0
    improvement_tol: float = 1e-5
    prey_modes: int = 4
    warm_hessian: str = "exact"
    move_reference: bool = True
    certify: Optional[CertifySettings] = field(default_factory=CertifySettings)

    def spec(self) -> Dict[str, Any]:
        """The method as the core reads it (a JSON-compatible dict); bad fields raise InvalidInputError."""
        hessians = {"exact": "Exact", "bfgs": "Bfgs", "hybrid": "Hybrid"}
        if self.warm_hessian not in hessians:
            raise invalid("warm_hessian",
                          f"Sequential: warm_hessian = {self.warm_hessian!r}: expected 'exact', 'bfgs' or 'hybrid'",
                          expected="'exact', 'bfgs' or 'hybrid'")
        for name in ("max_iterations", "prey_modes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise invalid(name, f"Sequential: {name} = {value!r}: expected a non-negative integer",
                              expected=(0, None))
        inner = {k: v for k, v in self.vmc.spec().items() if k != "method"}
        return {"method": "sequential", "vmc": inner, "max_iterations": int(self.max_iterations),
                "xi_min": float(self.xi_min), "direction_tol": float(self.direction_tol), "step": float(self.step),
                "max_box": float(self.max_box), "improvement_tol": float(self.improvement_tol),
                "prey_modes": int(self.prey_modes), "warm_hessian": hessians[self.warm_hessian],
                "move_reference": bool(self.move_reference),
                "certify": None if self.certify is None else self.certify.spec()}


Method = Union[Baseline, Vmc, Bvmc, Sequential]

# --------------------------------------------------------------- solution


class Solution:
    """A trajectory from :func:`solve`: status, cost, arrays at the nodes, checks, statistics.

    Arrays (numpy): ``times`` (nodes,), ``states`` (nodes, n_x), ``controls``
    (nodes, n_u), ``positions`` and ``velocities`` (nodes, n_a). ``sample(t)``
    interpolates states and controls at any times. ``check`` holds the dense
    (≥ 1000 samples) collision and bound check, ``stats`` the SQP statistics
    and timing, ``dimensions`` the NLP's size (Table 3.1).

    Attributes
    ----------
    problem : Problem
        The problem solved.
    method : str
        ``'baseline'``, ``'vmc'``, ``'bvmc'`` or ``'sequential'``.
    status : Status
        How the solve ended (check it first).
    success : bool
        ``Solved`` or ``SolvedAcceptable``.
    message : str
        Detail of the status (the worst violation between the nodes, ...).
    cost : float
        The objective J.
    tf : float
        The final time.
    times : numpy.ndarray
        The node times, shape (nodes,).
    states : numpy.ndarray
        The states at the nodes, shape (nodes, n_x).
    controls : numpy.ndarray
        The controls at the nodes, shape (nodes, n_u).
    positions : numpy.ndarray
        The position states at the nodes, shape (nodes, n_a).
    velocities : numpy.ndarray
        Their rates at the nodes, shape (nodes, n_a).
    state_names : list of str
        Names of the columns of ``states``.
    control_names : list of str
        Names of the columns of ``controls``.
    stats : SolveStats
        SQP statistics: ``iterations``, ``qp_solves``, ``wall_time`` (s),
        ``sqp_status``, ... (attributes; also readable as a mapping,
        ``stats["iterations"]``)
    check : dict
        The dense check: ``samples``, per obstacle its depth and side, the worst.
    dimensions : dict
        The NLP's size: ``parameters``, ``equalities``, ``inequalities``.
    multipliers : dict
        The NLP's multipliers at the solution.
    extras : dict or None
        The method's own data (PCPs, prey, reference point, B-spline, history).
    """

    def __init__(self, inner: Any, problem: Problem) -> None:
        self._inner = inner
        self.problem = problem
        self._data: Optional[Dict[str, Any]] = None

    def _json(self) -> Dict[str, Any]:
        if self._data is None:
            self._data = json.loads(self._inner.to_json())
        return self._data

    method = property(lambda self: self._inner.method)
    status = property(lambda self: Status(self._inner.status))
    success = property(lambda self: self._inner.success)
    #: The SQP converged at the nodes: a success, or ``ViolatedBetweenNodes``.
    converged_at_nodes = property(lambda self: self._inner.converged_at_nodes)
    message = property(lambda self: self._inner.message)
    cost = property(lambda self: self._inner.cost)
    tf = property(lambda self: self._inner.tf)
    times = property(lambda self: self._inner.times)
    states = property(lambda self: self._inner.states)
    controls = property(lambda self: self._inner.controls)
    positions = property(lambda self: self._inner.positions)
    velocities = property(lambda self: self._inner.velocities)
    state_names = property(lambda self: self._inner.state_names)
    control_names = property(lambda self: self._inner.control_names)
    stats = property(lambda self: SolveStats(self._json()["stats"]))
    check = property(lambda self: self._json()["check"])
    dimensions = property(lambda self: self._json()["dimensions"])
    multipliers = property(lambda self: self._json()["multipliers"])
    extras = property(lambda self: self._json().get("extras"))

    def _method_data(self, *kinds: str) -> Optional[Dict[str, Any]]:
        extras = self.extras
        if isinstance(extras, dict) and extras.get("kind") == "sequential":
            extras = extras.get("subspace")  # the last run's subspace
        return extras if isinstance(extras, dict) and extras.get("kind") in kinds else None

    @property
    def history(self) -> Optional["SequentialHistory"]:
        """Sequential VMC: every run and the work between them (``None`` for other methods)."""
        extras = self.extras
        if not (isinstance(extras, dict) and extras.get("kind") == "sequential"):
            return None
        return SequentialHistory._from_dict(extras["history"])

    @property
    def intervals(self) -> List[int]:
        """Nodes per mesh interval (empty for one interval through every node)."""
        return list(self._json().get("intervals", []))

    @property
    def refinement(self) -> List[Dict[str, Any]]:
        """The passes of mesh refinement, first to last (empty without ``refine``).

        Each pass is a dict: ``method``, ``mesh`` (``boundaries`` in normalized
        time and ``degrees``), ``status``, ``cost``, ``tf``, ``violation``
        (worst between the nodes relative to its tolerance; at most 1 is
        clear), ``penetration``, ``residual``, ``iterations``, ``wall_time``.
        """
        return list(self._json().get("refinement", []))

    @property
    def pcps(self) -> Optional[np.ndarray]:
        """VMC and BVMC: the path control parameters at the nodes (``None`` for other methods)."""
        data = self._method_data("vmc", "bvmc")
        return None if data is None else np.asarray(data["pcps"])

    @property
    def prey(self) -> Optional[np.ndarray]:
        """VMC and BVMC: the prey at the nodes, shape (nodes, n_a)."""
        data = self._method_data("vmc", "bvmc")
        return None if data is None else np.asarray(data["prey"])

    @property
    def reference_point(self) -> Optional[np.ndarray]:
        """VMC and BVMC: the reference point (fixed or optimized)."""
        data = self._method_data("vmc", "bvmc")
        return None if data is None else np.asarray(data["reference"])

    @property
    def control_points(self) -> Optional[np.ndarray]:
        """BVMC: the prey's B-spline control points, shape (n_control, n_a)."""
        data = self._method_data("bvmc")
        return None if data is None else np.asarray(data["control_points"])

    @property
    def knots(self) -> Optional[np.ndarray]:
        """BVMC: the prey's knot vector in time (t0 and tf repeated degree + 1 times)."""
        data = self._method_data("bvmc")
        return None if data is None else np.asarray(data["knots"])

    @property
    def degree(self) -> Optional[int]:
        """BVMC: the degree of the prey's B-spline."""
        data = self._method_data("bvmc")
        return None if data is None else int(data["degree"])

    def prey_curve(self, t: Union[float, Sequence[float]]) -> Optional[np.ndarray]:
        """BVMC: the prey's B-spline at times ``t`` (Eq. 5.1), shape (len(t), n_a); ``None`` otherwise."""
        data = self._method_data("bvmc")
        if data is None:
            return None
        cp = np.asarray(data["control_points"], dtype=float)
        basis = _vmc.bspline_basis(int(data["degree"]), len(cp), np.atleast_1d(np.asarray(t, dtype=float)),
                                   interval=(float(self.times[0]), float(self.tf)))
        return basis @ cp

    @property
    def attempts(self) -> Optional[List[Dict[str, Any]]]:
        """Every guess tried by a multistart solve, with its status, cost and pass sides."""
        raw = self._inner.attempts_json
        return None if raw is None else json.loads(raw)

    @property
    def max_penetration(self) -> float:
        """Deepest obstacle penetration of the dense check (0 if clear)."""
        dense = self.check.get("dense") or {}
        worst = dense.get("worst")
        return float(worst["depth"]) if worst else 0.0

    @property
    def sides(self) -> List[str]:
        """Which side (``left``/``right`` looking from start to goal) each obstacle was passed on."""
        dense = self.check.get("dense") or {}
        return [o.get("side", "undecided") for o in dense.get("obstacles", [])]

    def sample(self, t: Union[float, Sequence[float]]) -> Tuple[np.ndarray, np.ndarray]:
        """States and controls at times ``t`` (Lagrange interpolation through the nodes)."""
        return self._inner.sample([float(x) for x in np.atleast_1d(np.asarray(t, dtype=float))])

    def to_json(self) -> str:
        """The whole solution as JSON (read back by ``{'solution': json.loads(...)}`` guesses, as
        :class:`vmc.WarmStart` does)."""
        return self._inner.to_json()

    def __getstate__(self) -> Dict[str, Any]:
        # the parsed JSON is a cache: pickles carry the compact core form only
        return {"_inner": self._inner, "problem": self.problem, "_data": None}

    def __repr__(self) -> str:
        return (f"Solution(method={self.method!r}, status={self.status.value}, cost={self.cost:.6g}, "
                f"tf={self.tf:.6g}, nodes={len(self.times)}, iterations={self.stats['iterations']})")


@dataclass(frozen=True)
class SequentialHistory:
    """The runs of a sequential VMC solve as a table (Tables 8.5–8.7), one row per run.

    Arrays are numpy, one entry per run, the first run at 0.

    Attributes
    ----------
    iteration : numpy.ndarray
        The run's number.
    cost, tf : numpy.ndarray
        The run's cost and final time.
    xi : numpy.ndarray
        The step that led to the run.
    nlp_time : numpy.ndarray
        The run's NLP solve (s).
    derivative_time, lp_time, line_search_time : numpy.ndarray
        The work after the run toward the next one (s).
    certify_time, residual : numpy.ndarray
        Its Lemma 3.7 check: time and residual (NaN when not checked).
    lp_z : numpy.ndarray
        P5's optimum after it (NaN if none).
    box_scale : numpy.ndarray
        P5's box after it.
    rejected : numpy.ndarray
        Steps after it whose runs were worse.
    status : list of str
        Each run's status.
    rejected_steps : list of list of dict
        Per run, the rejected steps (``xi``, ``cost``, ``status``, ``nlp_time``).
    stop : str
        Why the method stopped.
    total_time : float
        The whole solve (s).
    """

    iteration: np.ndarray
    cost: np.ndarray
    tf: np.ndarray
    xi: np.ndarray
    nlp_time: np.ndarray
    derivative_time: np.ndarray
    lp_time: np.ndarray
    line_search_time: np.ndarray
    certify_time: np.ndarray
    residual: np.ndarray
    lp_z: np.ndarray
    box_scale: np.ndarray
    rejected: np.ndarray
    status: List[str]
    rejected_steps: List[List[Dict[str, Any]]]
    stop: str
    total_time: float

    @classmethod
    def _from_dict(cls, h: Dict[str, Any]) -> "SequentialHistory":
        rows = h["iterations"]

        def col(key: str, dtype: Any = float) -> np.ndarray:
            return np.array([np.nan if r.get(key) is None else r[key] for r in rows], dtype=dtype)

        return cls(iteration=col("iteration", int), cost=col("cost"), tf=col("tf"), xi=col("xi"),
                   nlp_time=col("nlp_time"), derivative_time=col("derivative_time"), lp_time=col("lp_time"),
                   line_search_time=col("line_search_time"), certify_time=col("certify_time"),
                   residual=col("residual"), lp_z=col("lp_z"), box_scale=col("box_scale"),
                   rejected=np.array([len(r["rejected"]) for r in rows], dtype=int),
                   status=[r["status"] for r in rows], rejected_steps=[list(r["rejected"]) for r in rows],
                   stop=h["stop"], total_time=float(h["total_time"]))

    def __len__(self) -> int:
        return len(self.iteration)

    def table(self) -> str:
        """The history as text, one line per run (times in ms)."""
        lines = ["run       cost          t_f    xi      NLP ms  deriv ms     LP ms  rejected"]
        for k in range(len(self)):
            lines.append(f"{self.iteration[k]:3d} {self.cost[k]:12.6f} {self.tf[k]:12.6f} {self.xi[k]:5.3f} "
                         f"{self.nlp_time[k] * 1e3:11.2f} {self.derivative_time[k] * 1e3:9.2f} "
                         f"{self.lp_time[k] * 1e3:9.2f} {self.rejected[k]:9d}")
        lines.append(f"stop: {self.stop}, total {self.total_time * 1e3:.1f} ms")
        return "\n".join(lines)


@dataclass(frozen=True)
class Certificate:
    """The outcome of :func:`certify` (Lemma 3.7).

    Attributes
    ----------
    verdict : {'optimal', 'not_stationary', 'infeasible'}
        What the check found.
    residual_ls, residual_nnls : float
        Relative stationarity residuals of the least-squares and the
        non-negative multipliers.
    min_multiplier_ls : float or None
        The most negative least-squares multiplier of an active inequality or
        bound (``None`` if none is active).
    gradient_norm : float
        The cost gradient's largest entry in the scaled variables (the
        residuals are relative to it).
    rank : int
        The numerical rank of the active inequalities' and the equalities'
        gradients (after the ``rcond`` cutoff).
    equalities : int
        The equality constraints used (defects and boundary conditions).
    active : list of dict
        The active set (``kind``, ``node``, ``index``, ``distance``,
        ``multiplier_ls``, ``multiplier_nnls``).
    defect_violation, boundary_violation, inequality_violation : float
        Full-space constraint violations.
    settings : CertifySettings
        The tolerances used.
    nodes : int
        The node count checked.
    method : str
        The method of the checked solution.
    """

    verdict: str
    residual_ls: float
    residual_nnls: float
    min_multiplier_ls: Optional[float]
    gradient_norm: float
    rank: int
    equalities: int
    active: List[Dict[str, Any]]
    defect_violation: float
    boundary_violation: float
    inequality_violation: float
    settings: CertifySettings
    nodes: int
    method: str

    @property
    def optimal(self) -> bool:
        """``True`` when the verdict is ``'optimal'``."""
        return self.verdict == "optimal"


def certify(solution: "Solution", settings: Optional[CertifySettings] = None) -> Certificate:
    """Checks ``solution`` against the full-space problem P1 at its node count (Lemma 3.7, Eq. 3.31).

    The LGL baseline's NLP is evaluated at the solution's states, controls and
    t_f; multipliers are estimated on the active set by least squares and by
    non-negative least squares. Works for the solution of any method.

    P1 keeps the obstacles out at the nodes only: a solution solved again with
    obstacle rows between the nodes (``stats["clearance_rows"] > 0``) is not
    stationary for P1 alone where a row is active. To certify the nodal
    minimum, solve with ``options={"clearance_rounds": 0}``.

    Parameters
    ----------
    solution : Solution
        A solution of :func:`solve` (its problem is the one checked against).
    settings : CertifySettings, optional
        The tolerances (default :class:`CertifySettings`'s).

    Returns
    -------
    Certificate
        The verdict (``'optimal'``, ``'not_stationary'`` or ``'infeasible'``),
        the residuals, the active set and the multipliers.

    Raises
    ------
    vmc.InvalidInputError
        If ``solution`` is not a :class:`Solution` or the settings are invalid.
    """
    if not isinstance(solution, Solution):
        raise invalid("solution", "certify: solution must be a vmc.Solution")
    raw = _vmc.certify(solution.problem._inner, solution._inner,
                       settings=None if settings is None else _dumps(settings.spec()))
    d = json.loads(raw)
    return Certificate(verdict=d["verdict"], residual_ls=float(d["residual_ls"]),
                       residual_nnls=float(d["residual_nnls"]), min_multiplier_ls=d["min_multiplier_ls"],
                       gradient_norm=float(d["gradient_norm"]), rank=int(d["rank"]), equalities=int(d["equalities"]),
                       active=list(d["active"]), defect_violation=float(d["defect_violation"]),
                       boundary_violation=float(d["boundary_violation"]),
                       inequality_violation=float(d["inequality_violation"]),
                       settings=CertifySettings(**d["settings"]), nodes=int(d["nodes"]), method=d["method"])


def solve(
    problem: Problem,
    method: Method = Baseline(),
    nodes: int = 25,
    *,
    guess: Optional[GuessLike] = None,
    multistart: int = 0,
    options: Union[SolveOptions, Dict[str, Any], None] = None,
    raise_on_failure: bool = False,
    refine: Union[bool, Dict[str, Any], None] = None,
) -> Solution:
    """Transcribe ``problem`` with ``method`` on ``nodes`` LGL points and solve it by SQP.

    Parameters
    ----------
    problem : Problem
        The optimal-control problem P1.
    method : Baseline, Vmc, Bvmc or Sequential, optional
        The transcription (default the LGL baseline).
    nodes : int, optional
        Collocation points N + 1 (default 25).
    guess : Guess, str or dict, optional
        Where the SQP starts (:mod:`vmc.guesses`). Without one the solve
        starts from the shortest route around the obstacles, traversed at
        the top speed the bounds allow (:class:`vmc.Route`, ``"route"``; the
        straight line where nothing blocks it). Others:
        :class:`vmc.StraightLine` (``"straight_line"``);
        ``vmc.Waypoints([[x, y], ...])`` (``{'waypoints': [[x, y], ...]}``:
        your own route, corners rounded, timed from the speed bound, as the
        default route is; ``'path'`` is the same); ``vmc.Polyline([[x, y],
        ...])`` (``{'polyline': ...}``: the plain polyline over the
        problem's ``t_f`` guess); ``vmc.Trajectory(times, states,
        controls)`` (``{'trajectory': ...}``); or a previous solution,
        ``vmc.WarmStart(sol)`` (``{'solution': json.loads(sol.to_json())}``),
        which also brings its obstacle rows between the nodes (same method
        and node count).
    multistart : int, optional
        ``k`` solves from the ``k`` shortest routes in distinct homotopy
        classes (which side of each obstacle) in parallel, after ``guess``
        if one is given, skipping a route whose length over the top speed
        cannot beat the best minimum time found, stopping an attempt that
        takes ``multistart_tail`` times the iterations or the time of the
        best converged one (status ``Interrupted``), and keeps the best
        result (:attr:`Solution.attempts` lists those solved). Default 0:
        one solve.
    options : SolveOptions or dict, optional
        The core's ``SolveOptions`` (:class:`vmc.SolveOptions`, or a dict of
        the same names), e.g. ``vmc.SolveOptions(sqp=vmc.SqpSettings(max_iter=100,
        hessian='bfgs'))`` or ``{'sqp': {'max_iter': 100,
        'hessian': 'bfgs'}, 'dense_samples': 2000, 'check_tolerance':
        {'obstacle': 0.01, 'bound': 0.05}, 'clearance_rounds': 3,
        'multistart_tail': 4.0}`` (``None`` for ``multistart_tail`` lets
        every attempt finish; ``clearance_rounds`` is how many times a
        path that cuts an obstacle between the nodes is solved again with
        obstacle rows at the cuts, ``0`` for none; ``obstacle_form``,
        ``'squared'`` by default or ``'signed_distance'``, is how the
        obstacles are written in the NLP).
        Ctrl-C stops the solve at its next SQP iteration and raises
        ``KeyboardInterrupt``.
    raise_on_failure : bool, optional
        Raise :class:`vmc.SolverError` instead of returning a solve that did
        not succeed (default False).

    Returns
    -------
    Solution
        The solution, or the best iterate with its status when the solve did
        not succeed.

    Raises
    ------
    vmc.InvalidInputError
        For bad input (a ``ValueError`` naming the field), whatever
        ``raise_on_failure`` says.
    vmc.SolverError
        With ``raise_on_failure=True``, for a solve that did not succeed; its
        ``solution`` is that :class:`Solution` and ``status`` its status.

    Notes
    -----
    The constraints hold at the nodes; between them a dense check samples the
    interpolant. A solve that converged at the nodes but cuts into an obstacle
    deeper than ``check_tolerance['obstacle']`` of its depth (radius, buffer and
    vehicle radius; default 1 %), or overshoots a bound by more than
    ``check_tolerance['bound']`` of its range (default 5 %), has the status
    ``ViolatedBetweenNodes`` and ``success = False``; the message names the
    worst violation and ``stats['sqp_status']`` keeps the SQP's own status.
    More nodes reduce it, and so does mesh refinement: ``refine=True`` (or a
    dict of the core's ``Refine`` settings, e.g. ``{'tolerance': 1e-6,
    'max_passes': 8}``) solves the baseline again on meshes of several LGL
    intervals, split where the path cuts an obstacle or overshoots a bound
    and raised in degree where the dynamics residual between the nodes is
    large, warm-started each time, until the path is clear between the nodes
    to ``tolerance`` of each obstacle's depth (default 1e-6) or a budget is
    spent; VMC and BVMC solutions are refined through the baseline started
    from their path (the message says so). :attr:`Solution.refinement` lists
    every pass.

    With :class:`Sequential` the guess and the routes are tried for the first
    VMC run; :attr:`Solution.history` then lists every run.
    The GIL is released while solving.

    Examples
    --------
    >>> import vmc
    >>> sol = vmc.solve(vmc.scenarios.breakwell(), vmc.Baseline(), nodes=25)
    >>> sol.status
    <Status.SOLVED: 'Solved'>
    """
    if not isinstance(problem, Problem):
        raise invalid("problem", "problem must be a vmc.Problem")
    if refine is not None and refine is not False:
        if refine is True:
            settings: Dict[str, Any] = {}
        elif isinstance(refine, dict):
            settings = dict(refine)
        else:
            raise invalid("refine", f"refine = {refine!r}: expected True, False, None or a dict of settings")
        options = dict(options_dict(options) or {})
        options["refine"] = settings
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)) or nodes < 1:
        raise invalid("nodes", f"nodes = {nodes!r}: expected a positive integer", expected=(1, None))
    try:
        inner = _vmc.solve(problem._inner, _dumps(method.spec()), int(nodes),
                           guess=guess_json(guess),
                           options=options_json(options), multistart=int(multistart),
                           raise_on_failure=bool(raise_on_failure))
    except _vmc.SolverError as exc:
        if isinstance(exc.solution, _vmc.Solution):
            # Hand back the solution as the caller knows it, with its problem.
            exc.solution = Solution(exc.solution, problem)
            exc.status = exc.solution.status
        raise
    return Solution(inner, problem)

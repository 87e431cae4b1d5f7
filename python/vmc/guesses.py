"""Typed guesses: where the SQP starts, as the core's ``Guess`` enum.

:func:`vmc.solve`, :func:`vmc.solve_many`, :func:`vmc.distributed.solve_many`
and the ``solve`` table of a sweep given as a dict take these objects, or the
name or dict they stand for (:meth:`Guess.spec`): ``"route"``,
``{"route_rank": k}``, ``"straight_line"``, ``{"waypoints": [...]}``, ``{"polyline": [...]}``,
``{"trajectory": {...}}`` or ``{"solution": ...}``. Each is a frozen
dataclass, checked when it is made (a bad value raises
:class:`vmc.InvalidInputError` naming the field, e.g. ``guess.points[2]``);
what depends on the problem (a point's dimension, the number of states) is
checked by the solve. They pickle, so they travel to worker processes.

Examples
--------
>>> import vmc
>>> vmc.Waypoints([(2.0, 1.0), (4.0, 3.0)]).spec()
{'waypoints': [[2.0, 1.0], [4.0, 3.0]]}
>>> vmc.StraightLine().spec()
'straight_line'
"""

import json
import math
from dataclasses import dataclass
from numbers import Real
from typing import Any, ClassVar, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ._errors import invalid_at
from ._json import strict_dumps

__all__ = ["Guess", "Polyline", "Route", "StraightLine", "Trajectory", "WarmStart", "Waypoints",
           "guess_json", "guess_spec"]

#: What the core reads for a guess: a name or a one-key dict.
Spec = Union[str, Dict[str, Any]]

Rows = Tuple[Tuple[float, ...], ...]
#: A table of numbers as given: rows of floats, or a 2-D numpy array.
Table = Union[Sequence[Sequence[float]], np.ndarray]


class Guess:
    """The base of the typed guesses; :meth:`spec` is what the core reads."""

    def spec(self) -> Spec:
        """The name or dict of this guess that the core reads."""
        raise NotImplementedError


#: Every form a guess may take: a typed guess, or the name or dict it stands for.
GuessLike = Union[Guess, str, Mapping[str, Any]]


def _number(value: Any, field: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (Real, np.floating, np.integer)):
        raise invalid_at(field, f"{value!r}: expected a number", expected="finite", got=repr(value))
    x = float(value)
    if not math.isfinite(x):
        raise invalid_at(field, f"{x!r}: expected a finite number", expected="finite", got=x)
    return x


def _sequence(value: Any, field: str) -> Sequence[Any]:
    if isinstance(value, np.ndarray):
        return list(value)
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise invalid_at(field, f"expected a sequence, got {type(value).__name__}", got=type(value).__name__)
    return value


def _row(value: Any, field: str) -> Tuple[float, ...]:
    return tuple(_number(v, f"{field}[{j}]") for j, v in enumerate(_sequence(value, field)))


def _rows(value: Any, field: str, nonempty: bool) -> Rows:
    """A table of finite numbers, every row as long as the first (and, if ``nonempty``, not empty)."""
    rows = tuple(_row(r, f"{field}[{i}]") for i, r in enumerate(_sequence(value, field)))
    for i, r in enumerate(rows):
        if (nonempty and not r) or len(r) != len(rows[0]):
            width: Union[int, str] = len(rows[0]) if rows[0] or not nonempty else "at least 1"
            raise invalid_at(f"{field}[{i}]", f"{len(r)} entries, expected {width}", expected=width, got=len(r))
    return rows


@dataclass(frozen=True)
class Route(Guess):
    """The default: the shortest route around the obstacles at the top speed.

    The route around the obstacles inflated by their buffers, traversed at
    the top speed the bounds allow (so ``t_f`` starts at its length over
    that speed); the straight line where nothing blocks it, or where the
    problem is not planar with a fixed start and goal. The same as
    ``guess=None`` and ``"route"``.

    Parameters
    ----------
    rank : int, optional
        Which route: the routes pass the obstacles on different sides (one
        per homotopy class), shortest first; 0 (the default) is the
        shortest. ``Route(rank=k)`` is ``{"route_rank": k}``; a rank past the
        problem's routes is an error of the solve naming ``guess.route_rank``.
    """

    rank: int = 0

    def __post_init__(self) -> None:
        r = self.rank
        if isinstance(r, (bool, np.bool_)) or not isinstance(r, (int, np.integer)) or r < 0:
            raise invalid_at("guess.rank", f"{r!r}: expected a non-negative integer", expected=(0, None),
                             got=repr(r))
        object.__setattr__(self, "rank", int(r))

    def spec(self) -> Spec:
        """``"route"``, or ``{"route_rank": rank}`` for a rank above 0."""
        return "route" if self.rank == 0 else {"route_rank": self.rank}


@dataclass(frozen=True)
class StraightLine(Guess):
    """The straight line from start to goal at constant speed over the ``t_f`` guess.

    The same as ``"straight_line"``.
    """

    def spec(self) -> Spec:
        """``"straight_line"``."""
        return "straight_line"


@dataclass(frozen=True)
class _Points(Guess):
    """A guess given by the points between start and goal, under the core's ``key``."""

    points: Table
    key: ClassVar[str] = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", _rows(self.points, "guess.points", nonempty=True))

    def spec(self) -> Spec:
        """``{key: [[x, y], ...]}``."""
        return {self.key: [list(p) for p in self.points]}


@dataclass(frozen=True)
class Waypoints(_Points):
    """Your own route: start, ``points``, goal, each corner rounded by an arc.

    Timed at the top speed the bounds allow, with tangent headings and turn
    rates, as :class:`Route` is; where the problem is not planar with a fixed
    start and goal it is the :class:`Polyline` through ``points``. The same
    as ``{"waypoints": points}``.

    Parameters
    ----------
    points : sequence of sequences of float
        The waypoints between start and goal, each of the problem's position
        dimension (``n_a`` numbers); may be empty.
    """

    key: ClassVar[str] = "waypoints"


@dataclass(frozen=True)
class Polyline(_Points):
    """The polyline start, ``points``, goal at constant speed over the problem's ``t_f`` guess.

    Corners kept (the dissertation's guess; :func:`vmc.scenarios.snell_guess`
    is one). The same as ``{"polyline": points}``.

    Parameters
    ----------
    points : sequence of sequences of float
        The corners between start and goal, each of ``n_a`` numbers; may be empty.
    """

    key: ClassVar[str] = "polyline"


@dataclass(frozen=True)
class Trajectory(Guess):
    """A sampled trajectory, interpolated linearly.

    Its times are scaled to the problem's interval; with a free final time
    its last time is the ``t_f`` guess. The same as
    ``{"trajectory": {"times": ..., "states": ..., "controls": ...}}``.

    Parameters
    ----------
    times : sequence of float
        At least two, finite and strictly increasing.
    states : sequence of sequences of float
        One row of ``n_x`` states per time.
    controls : sequence of sequences of float
        One row of ``n_u`` controls per time.
    """

    times: Union[Sequence[float], np.ndarray]
    states: Table
    controls: Table

    def __post_init__(self) -> None:
        times = _row(self.times, "guess.times")
        if len(times) < 2:
            raise invalid_at("guess.times", f"{len(times)} times, expected at least 2", expected=(2, None),
                             got=len(times))
        for k in range(1, len(times)):
            if times[k] <= times[k - 1]:
                raise invalid_at(f"guess.times[{k}]", f"{times[k]!r} after {times[k - 1]!r}: times must increase",
                                 expected="increasing", got=times[k])
        object.__setattr__(self, "times", times)
        for name in ("states", "controls"):
            rows = _rows(getattr(self, name), f"guess.{name}", nonempty=False)
            if len(rows) != len(times):
                raise invalid_at(f"guess.{name}", f"{len(rows)} rows for {len(times)} times",
                                 expected=len(times), got=len(rows))
            object.__setattr__(self, name, rows)

    def spec(self) -> Spec:
        """``{"trajectory": {"times": [...], "states": [[...], ...], "controls": [[...], ...]}}``."""
        return {"trajectory": {"times": list(self.times), "states": [list(r) for r in self.states],
                               "controls": [list(r) for r in self.controls]}}


@dataclass(frozen=True, eq=False)
class WarmStart(Guess):
    """A previous solution, of any method and node count: a warm start.

    Interpolated with its own Lagrange polynomial; a solve with the same
    method and node count also starts with its obstacle rows between the
    nodes (replanning). The same as ``{"solution": json.loads(solution.to_json())}``.
    Two warm starts are equal when they are the same object.

    Parameters
    ----------
    solution : Solution
        The solution to start from (a :class:`vmc.Solution`, or one of the
        vehicles of a :class:`vmc.FleetSolution`).
    """

    solution: Any

    def __post_init__(self) -> None:
        if not callable(getattr(self.solution, "to_json", None)):
            raise invalid_at("guess.solution", f"expected a vmc.Solution, got {type(self.solution).__name__}",
                             got=type(self.solution).__name__)

    def spec(self) -> Spec:
        """``{"solution": {...}}``, the solution's JSON."""
        return {"solution": json.loads(self.solution.to_json())}


def guess_spec(guess: Optional[GuessLike], field: str = "guess") -> Optional[Spec]:
    """``guess`` (a :class:`Guess`, a name, a dict or ``None``) as the name or dict the core reads.

    A name or dict is passed on as it is (the core checks it); anything else
    raises :class:`vmc.InvalidInputError` about ``field``.
    """
    if guess is None or isinstance(guess, str):
        return guess
    if isinstance(guess, Guess):
        return guess.spec()
    if isinstance(guess, Mapping):
        return dict(guess)
    raise invalid_at(field, f"expected a guess such as vmc.Route() or vmc.Waypoints(...), a name such as "
                            f"'route', or a dict, got {type(guess).__name__}", got=type(guess).__name__)


def guess_json(guess: Optional[GuessLike], field: str = "guess") -> Optional[str]:
    """The JSON the core reads for ``guess`` (see :func:`guess_spec`); ``None`` for the default."""
    spec = guess_spec(guess, field)
    return None if spec is None else strict_dumps(spec, field)


def is_guess(value: Any) -> bool:
    """Whether ``value`` is one guess (typed, a name, a dict or ``None``) rather than a list of them."""
    return value is None or isinstance(value, (Guess, str, Mapping))

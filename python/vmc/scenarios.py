"""The dissertation's scenarios with all their numbers (see SCENARIOS.md)."""

from __future__ import annotations

import json
from typing import Any, Dict, List, Sequence, Tuple

from . import _vmc
from ._errors import invalid, invalid_at
from .problem import Problem

#: Snell's river: the reference point of BVMC in Sec. 8.1 (fixed there or optimized from it).
SNELL_REFERENCE = tuple(_vmc.SNELL_REFERENCE)
#: Snell's river: BVMC's prey in Sec. 8.1, (degree, number of control points).
SNELL_BVMC = tuple(_vmc.SNELL_BVMC)
#: Robot: BVMC's reference point in Sec. 8.2 (all cases).
ROBOT_BVMC_REFERENCE = tuple(_vmc.ROBOT_BVMC_REFERENCE)
#: Robot: BVMC's prey in Sec. 8.2, (degree, number of control points).
ROBOT_BVMC = tuple(_vmc.ROBOT_BVMC)
#: Robot: polynomial VMC's fixed reference point of each case in Sec. 8.2, by case number.
ROBOT_VMC_REFERENCE = {case: tuple(point) for case, point in _vmc.ROBOT_VMC_REFERENCE}
#: The LVLH rendezvous (Ch. 7, the project's numbers): the shadowee's [x, y, z, vx, vy, vz]
#: at t = 0 (km, km/s), the fixed reference point (km), the final time (s) and the PCP's
#: rates at t = 0 and t_f (1/s).
RENDEZVOUS_SHADOWEE = tuple(_vmc.RENDEZVOUS_SHADOWEE)
RENDEZVOUS_REFERENCE = tuple(_vmc.RENDEZVOUS_REFERENCE)
RENDEZVOUS_TF = float(_vmc.RENDEZVOUS_TF)
RENDEZVOUS_NU_DOT = tuple(_vmc.RENDEZVOUS_NU_DOT)


def breakwell(l: float = 1.0 / 9.0) -> Problem:
    """Breakwell's problem: min ½∫u², x'' = u, x(0)=0, x'(0)=1, x(1)=0, x'(1)=-1, x ≤ l.

    Parameters
    ----------
    l : float, optional
        The bound on x (default 1/9, where the optimum is J* = 4).

    Returns
    -------
    Problem
    """
    return Problem._wrap(_vmc.scenario_breakwell(float(l)))


def breakwell_optimum(l: float) -> float:
    """The analytic optimal cost J*(l) of :func:`breakwell` (all three regimes).

    Parameters
    ----------
    l : float
        The bound on x.

    Returns
    -------
    float
        2 for l ≥ 1/4, 2 + 6(1 − 4l)² for 1/6 ≤ l ≤ 1/4, 4/(9l) for l ≤ 1/6.
    """
    return _vmc.breakwell_optimum(float(l))


def robot(case: int = 1) -> Problem:
    """The minimum-time unicycle robot among circular obstacles (Sec. 8.2), Case 1, 2 or 3.

    Parameters
    ----------
    case : int, optional
        1 (obstacle C1), 2 (C2, C3, C4) or 3 (C2, C3, C4, C5); default 1.

    Returns
    -------
    Problem
        From [1, 1] at heading 45° to [9, 9], ``|v| <= 0.1`` m/s,
        ``|omega| <= 135`` °/s, minimum time.
    """
    return Problem._wrap(_vmc.scenario_robot(int(case)))


def snell(printed_sign: bool = False) -> Problem:
    """Snell's river (Sec. 8.1): a boat at 1 m/s in the current u = -y, v = 0 meets a moving target in minimum time.

    The target is ``[0.11 t_f, 0.07 t_f]`` — the sign corrected as SCENARIOS.md
    describes (it reproduces Table 8.1's 6.32–6.34 s); ``printed_sign=True``
    uses the printed ``[-0.11 t_f, -0.07 t_f]`` (about 5.01 s).

    Parameters
    ----------
    printed_sign : bool, optional
        Use the target's sign as printed in Sec. 8.1 (default False).

    Returns
    -------
    Problem
    """
    return Problem._wrap(_vmc.scenario_snell(bool(printed_sign)))


def snell_guess() -> Dict[str, Any]:
    """A guess for :func:`snell`: the loop south of the start (the optimum's shape).

    At the start the current is faster than the boat, so the straight line
    toward the target has no feasible time parameterization.

    Returns
    -------
    dict
        ``{"polyline": [[x, y], ...]}``, a ``guess`` for :func:`vmc.solve`.
    """
    return {"polyline": [list(p) for p in _vmc.SNELL_LOOP_WAYPOINTS]}


def random_field(seed: int, obstacles: int = 5, radius: Sequence[float] = (0.5, 1.5),
                 corridor: float = 0.3) -> Problem:
    """The robot of :func:`robot` among ``obstacles`` random circles drawn from ``seed``.

    The same seed gives the same field on every machine. The first circle
    blocks the straight line from the start ``[1, 1]`` to the goal ``[9, 9]``;
    the others have centers uniform in ``[0, 10]²`` and may overlap; radii are
    uniform in ``radius = (min, max)``. A corridor start → waypoint → goal
    (see :func:`random_field_corridor`) is kept clear by ``corridor`` on either
    side, so every field is feasible and the start and goal are clear.
    Bad settings raise :class:`vmc.InvalidInputError` naming the field.

    Parameters
    ----------
    seed : int
        The field's seed, in [0, 2**64).
    obstacles : int, optional
        Number of circles (default 5).
    radius : (float, float), optional
        Smallest and largest radius (default (0.5, 1.5)).
    corridor : float, optional
        Half-width of the clear corridor (default 0.3).

    Returns
    -------
    Problem
    """
    return Problem._wrap(_field(seed, obstacles, radius, corridor)[0])


def random_field_corridor(seed: int, obstacles: int = 5, radius: Sequence[float] = (0.5, 1.5),
                          corridor: float = 0.3) -> List[Tuple[float, float]]:
    """The clear corridor of :func:`random_field`'s field: start, waypoint, goal.

    ``{"polyline": [corridor[1]]}`` is a guess that avoids every circle.

    Parameters
    ----------
    seed, obstacles, radius, corridor
        As for :func:`random_field`.

    Returns
    -------
    list of (float, float)
        The start, the waypoint and the goal.
    """
    return [(float(x), float(y)) for x, y in _field(seed, obstacles, radius, corridor)[1]]


def _field(seed: int, obstacles: int, radius: Sequence[float], corridor: float) -> Tuple[Any, List[List[float]]]:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
        raise invalid("seed", f"seed = {seed!r}: expected an integer in [0, 2**64)", expected=(0, 2**64 - 1))
    if isinstance(obstacles, bool) or not isinstance(obstacles, int) or obstacles < 0:
        raise invalid("obstacles", f"obstacles = {obstacles!r}: expected a positive integer", expected=(1, None))
    try:
        lo, hi = (float(r) for r in radius)
    except (TypeError, ValueError) as exc:
        raise invalid("radius", f"radius = {radius!r}: expected (min, max)") from exc
    settings = {"obstacles": obstacles, "radius": [lo, hi], "corridor": float(corridor)}
    try:
        text = json.dumps(settings, allow_nan=False)
    except ValueError as exc:
        raise invalid_at("random_field", f"every number must be finite ({settings})", expected="finite") from exc
    return _vmc.scenario_random_field(seed, text)

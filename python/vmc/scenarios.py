"""The dissertation's scenarios with all their numbers (see SCENARIOS.md)."""

from __future__ import annotations

from typing import Any, Dict

from . import _vmc
from .problem import Problem

#: Snell's river: the reference point of BVMC in Sec. 8.1 (fixed there or optimized from it).
SNELL_REFERENCE = tuple(_vmc.SNELL_REFERENCE)
#: Snell's river: BVMC's prey in Sec. 8.1, (degree, number of control points).
SNELL_BVMC = tuple(_vmc.SNELL_BVMC)
#: Robot: BVMC's reference point in Sec. 8.2 (all cases) and its prey, degree 3 with 4 control points.
ROBOT_BVMC_REFERENCE = (130.0, -120.0)
ROBOT_BVMC = (3, 4)


def breakwell(l: float = 1.0 / 9.0) -> Problem:
    """Breakwell's problem: min ½∫u², x'' = u, x(0)=0, x'(0)=1, x(1)=0, x'(1)=-1, x ≤ l."""
    return Problem._wrap(_vmc.scenario_breakwell(float(l)))


def breakwell_optimum(l: float) -> float:
    """The analytic optimal cost J*(l) of :func:`breakwell` (all three regimes)."""
    return _vmc.breakwell_optimum(float(l))


def robot(case: int = 1) -> Problem:
    """The minimum-time unicycle robot among circular obstacles (Sec. 8.2), Case 1, 2 or 3."""
    return Problem._wrap(_vmc.scenario_robot(int(case)))


def snell(printed_sign: bool = False) -> Problem:
    """Snell's river (Sec. 8.1): a boat at 1 m/s in the current u = -y, v = 0 meets a moving target in minimum time.

    The target is ``[0.11 t_f, 0.07 t_f]`` — the sign corrected as SCENARIOS.md
    describes (it reproduces Table 8.1's 6.32–6.34 s); ``printed_sign=True``
    uses the printed ``[-0.11 t_f, -0.07 t_f]`` (about 5.01 s).
    """
    return Problem._wrap(_vmc.scenario_snell(bool(printed_sign)))


def snell_guess() -> Dict[str, Any]:
    """A guess for :func:`snell`: the loop south of the start (the optimum's shape).

    At the start the current is faster than the boat, so the straight line
    toward the target has no feasible time parameterization.
    """
    return {"waypoints": [list(p) for p in _vmc.SNELL_LOOP_WAYPOINTS]}

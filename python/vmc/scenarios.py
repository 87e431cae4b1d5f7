"""The dissertation's scenarios with all their numbers (see SCENARIOS.md)."""

from __future__ import annotations

from . import _vmc
from .problem import Problem


def breakwell(l: float = 1.0 / 9.0) -> Problem:
    """Breakwell's problem: min ½∫u², x'' = u, x(0)=0, x'(0)=1, x(1)=0, x'(1)=-1, x ≤ l."""
    return Problem._wrap(_vmc.scenario_breakwell(float(l)))


def breakwell_optimum(l: float) -> float:
    """The analytic optimal cost J*(l) of :func:`breakwell` (all three regimes)."""
    return _vmc.breakwell_optimum(float(l))


def robot(case: int = 1) -> Problem:
    """The minimum-time unicycle robot among circular obstacles (Sec. 8.2), Case 1, 2 or 3."""
    return Problem._wrap(_vmc.scenario_robot(int(case)))

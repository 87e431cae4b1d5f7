"""Fleets: several vehicles solved together, sharing one final time and, in
the VMC family, one prey, with minimum separations between pairs of them::

    import vmc
    fleet = [vmc.Vehicle(problem_a, reference=[2, -10]),
             vmc.Vehicle(problem_b, reference=[-10, 0])]
    sol = vmc.solve_fleet(fleet, vmc.Vmc(), nodes=16, separations=[(0, 1, 1.0)])
    print(sol.status, sol.cost, sol.separations[0]["between_nodes"])

Under motion camouflage vehicle ``i`` is at ``R_i + v_i (r_p - R_i)``: its
reference point ``R_i`` and the shared prey ``r_p``. Every vehicle has the
same model, initial time and final time; the cost is the sum of the
vehicles'. :class:`Baseline` solves every vehicle in full space (the fleet's
reference solution). A separation ``(a, b, d)`` keeps ``|r_a - r_b| >= d`` at
the nodes; the dense check judges it between them (status
``ViolatedBetweenNodes`` below ``(1 - check_tolerance['obstacle']) d``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from . import _vmc
from ._errors import invalid
from .optimize import Status
from .problem import Baseline, Bvmc, Problem, Solution, Vmc, _dumps
from .options import SolveOptions, options_json


@dataclass(frozen=True)
class Vehicle:
    """One vehicle of a fleet.

    Parameters
    ----------
    problem : Problem
        Its model, boundary conditions, bounds and obstacles.
    reference : sequence of float
        Its fixed reference point (``n_a`` numbers).
    """

    problem: Problem
    reference: Sequence[float]


class FleetSolution:
    """A solved (or not) fleet: status, the sum of the costs, each vehicle's :class:`Solution`.

    ``separations`` lists one dict per separation: ``separation``
    (``{'vehicles': [a, b], 'distance': d}``), ``at_nodes`` and
    ``between_nodes`` (the smallest distance at the nodes and on the dense
    check's samples) and ``multipliers`` (one per node).

    Attributes
    ----------
    vehicles : list of Solution
        Each vehicle's solution, in the order given.
    separations : list of dict
        One per separation, as above.
    method : str
        The fleet's method.
    status : Status
        How the solve ended.
    success : bool
        ``Solved`` or ``SolvedAcceptable``.
    message : str
        Detail of the status.
    cost : float
        The sum of the vehicles' costs.
    tf : float
        The shared final time.
    """

    def __init__(self, inner: Any, problems: Sequence[Problem]) -> None:
        self._inner = inner
        self.vehicles: List[Solution] = [Solution(s, p) for s, p in zip(inner.vehicles, problems)]
        self.separations: List[Dict[str, Any]] = json.loads(inner.separations_json())

    method = property(lambda self: self._inner.method)
    status = property(lambda self: Status(self._inner.status))
    success = property(lambda self: self._inner.success)
    message = property(lambda self: self._inner.message)
    cost = property(lambda self: self._inner.cost)
    tf = property(lambda self: self._inner.tf)

    def __repr__(self) -> str:
        return repr(self._inner)


def _fleet_method(method: Union[Baseline, Vmc, Bvmc]) -> Dict[str, Any]:
    if isinstance(method, Baseline):
        return {"method": "baseline"}
    if isinstance(method, (Vmc, Bvmc)):
        if method.reference is not None or method.optimize_reference:
            raise invalid("method.reference", "a fleet takes each vehicle's reference point (Vehicle.reference)")
        if isinstance(method, Vmc):
            if method.prey_coefficients is not None:
                raise invalid("method.prey_coefficients", "a fleet's prey is optimized at every node")
            if method.prey_modes is not None:
                raise invalid("method.prey_modes", "a fleet's prey is optimized at every node")
            return {"method": "vmc"}
        spec = method.spec()
        return {"method": "bvmc", "degree": spec["degree"], "control_points": spec["control_points"]}
    raise invalid("method", f"method = {method!r}: expected vmc.Baseline(), vmc.Vmc() or vmc.Bvmc(...)")


def solve_fleet(
    vehicles: Sequence[Vehicle],
    method: Union[Baseline, Vmc, Bvmc] = Vmc(),
    nodes: int = 16,
    *,
    separations: Sequence[Tuple[int, int, float]] = (),
    options: Union[SolveOptions, Dict[str, Any], None] = None,
) -> FleetSolution:
    """Solve the fleet ``vehicles`` by ``method`` on ``nodes`` LGL points from their straight lines.

    ``separations``: triples ``(a, b, distance)``. ``options`` is the core's
    ``SolveOptions`` dict as for :func:`vmc.solve`. Bad input raises
    :class:`vmc.InvalidInputError` naming the field (``vehicles[1].problem.model``,
    ``separations[0].distance``, ...); a solve that does not succeed returns its
    best iterate with its status. The GIL is released while solving.

    Parameters
    ----------
    vehicles : sequence of Vehicle
        The vehicles, each with its problem (one model for all) and reference point.
    method : Baseline, Vmc or Bvmc, optional
        The transcription (default :class:`Vmc`); without reference points of its own.
    nodes : int, optional
        Collocation points N + 1 (default 16).
    separations : sequence of (int, int, float), optional
        ``(a, b, distance)``: vehicles ``a`` and ``b`` keep at least ``distance`` apart.
    options : SolveOptions or dict, optional
        The core's ``SolveOptions`` as for :func:`vmc.solve`.

    Returns
    -------
    FleetSolution
        The fleet's status and cost, each vehicle's :class:`Solution` and the
        separations' distances at and between the nodes.
    """
    vehicles = list(vehicles)
    for i, v in enumerate(vehicles):
        if not isinstance(v, Vehicle) or not isinstance(v.problem, Problem):
            raise invalid(f"vehicles[{i}]", "expected a vmc.Vehicle(problem, reference)")
    if isinstance(nodes, bool) or not isinstance(nodes, int) or nodes < 1:
        raise invalid("nodes", f"nodes = {nodes!r}: expected a positive integer", expected=(1, None))
    seps = [(int(a), int(b), float(d)) for a, b, d in separations]
    inner = _vmc.solve_fleet(
        [v.problem._inner for v in vehicles],
        [[float(x) for x in v.reference] for v in vehicles],
        _dumps(_fleet_method(method)),
        int(nodes),
        separations=seps,
        options=options_json(options),
    )
    return FleetSolution(inner, [v.problem for v in vehicles])

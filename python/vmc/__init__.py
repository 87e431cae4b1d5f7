"""vmc: rapid nonlinear constrained optimal trajectory design by Virtual Motion Camouflage.

The numerics live in the compiled extension ``vmc._vmc`` (a Rust core); this
package re-exports it with numpy arrays in and out.

Foundations:

- :func:`lgl` — Legendre–Gauss–Lobatto nodes, weights and differentiation matrix.
- :func:`bspline_basis`, :func:`bspline_knots` — clamped uniform B-spline bases.

Trajectories:

- :class:`Problem` with the models :class:`DoubleIntegrator`, :class:`Unicycle`,
  :class:`Boat` and the obstacles :class:`Circle`, :class:`Polygon`, :class:`Capsule`;
- :func:`solve` with a method (:class:`Baseline`, :class:`Vmc`, :class:`Bvmc`, :class:`Sequential`)
  returning a :class:`Solution` (with :attr:`Solution.history` for sequential VMC);
- :func:`certify` — the full-space optimality check of Lemma 3.7 of any solution;
- :func:`solve_fleet` — several :class:`Vehicle` s sharing a final time (and a
  prey), with separations, returning a :class:`FleetSolution`;
- :func:`solve_many` — many solves at once on every core (in input order, each
  item isolated); :mod:`vmc.distributed` — the same over a Dask cluster;
- :mod:`vmc.scenarios` — the dissertation's problems; :mod:`vmc.plot` — figures.

Options: :class:`SolveOptions`, :class:`SqpSettings` and :class:`CheckTolerance`
(typed; a dict of the same names works too). Guesses (:mod:`vmc.guesses`):
:class:`Route`, :class:`StraightLine`, :class:`Waypoints`, :class:`Polyline`,
:class:`Trajectory` and :class:`WarmStart` (typed; the names and dicts they
stand for work too).

Optimization:

- :func:`minimize` — the SQP solver (QP subproblems on Clarabel) with
  ``scipy.optimize.minimize`` conventions, returning an :class:`OptimizeResult`.
"""

from ._vmc import (
    InvalidInputError,
    SolverError,
    __version__,
    bspline_basis,
    bspline_knots,
    lgl,
)
from . import plot, scenarios
from .optimize import OptimizeResult, Status, minimize
from .options import CheckTolerance, SolveOptions, SqpSettings
from .guesses import Guess, Polyline, Route, StraightLine, Trajectory, WarmStart, Waypoints
from .stats import SolveStats
from .batch import solve_many
from .fleet import FleetSolution, Vehicle, solve_fleet
from .problem import (
    Baseline,
    Boat,
    Bvmc,
    Capsule,
    Certificate,
    CertifySettings,
    Circle,
    DoubleIntegrator,
    Polygon,
    Problem,
    Sequential,
    SequentialHistory,
    Shear,
    Solution,
    Uniform,
    Unicycle,
    Vmc,
    certify,
    solve,
)

__all__ = [
    "Baseline",
    "Boat",
    "Bvmc",
    "Capsule",
    "Certificate",
    "CertifySettings",
    "Circle",
    "DoubleIntegrator",
    "Polygon",
    "Problem",
    "Sequential",
    "SequentialHistory",
    "Shear",
    "Solution",
    "Uniform",
    "Unicycle",
    "Vmc",
    "Vehicle",
    "FleetSolution",
    "plot",
    "scenarios",
    "certify",
    "solve",
    "solve_many",
    "solve_fleet",
    "InvalidInputError",
    "SolverError",
    "__version__",
    "bspline_basis",
    "bspline_knots",
    "lgl",
    "minimize",
    "OptimizeResult",
    "Status",
    "SolveOptions",
    "SqpSettings",
    "CheckTolerance",
    "Guess",
    "Route",
    "StraightLine",
    "Waypoints",
    "Polyline",
    "Trajectory",
    "WarmStart",
    "SolveStats",
]

"""vmc: rapid nonlinear constrained optimal trajectory design by Virtual Motion Camouflage.

The numerics live in the compiled extension ``vmc._vmc`` (a Rust core); this
package re-exports it with numpy arrays in and out.

Foundations:

- :func:`lgl` — Legendre–Gauss–Lobatto nodes, weights and differentiation matrix.
- :func:`bspline_basis`, :func:`bspline_knots` — clamped uniform B-spline bases.

Trajectories:

- :class:`Problem` with the models :class:`DoubleIntegrator`, :class:`Unicycle`,
  :class:`Boat` and the obstacles :class:`Circle`, :class:`Polygon`, :class:`Capsule`;
- :func:`solve` with a method (:class:`Baseline`, :class:`Vmc`, :class:`Bvmc`) returning a :class:`Solution`;
- :mod:`vmc.scenarios` — the dissertation's problems; :mod:`vmc.plot` — figures.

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
from .problem import (
    Baseline,
    Boat,
    Bvmc,
    Capsule,
    Circle,
    DoubleIntegrator,
    Polygon,
    Problem,
    Shear,
    Solution,
    Uniform,
    Unicycle,
    Vmc,
    solve,
)

__all__ = [
    "Baseline",
    "Boat",
    "Bvmc",
    "Capsule",
    "Circle",
    "DoubleIntegrator",
    "Polygon",
    "Problem",
    "Shear",
    "Solution",
    "Uniform",
    "Unicycle",
    "Vmc",
    "plot",
    "scenarios",
    "solve",
    "InvalidInputError",
    "SolverError",
    "__version__",
    "bspline_basis",
    "bspline_knots",
    "lgl",
    "minimize",
    "OptimizeResult",
    "Status",
]

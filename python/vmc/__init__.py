"""vmc: rapid nonlinear constrained optimal trajectory design by Virtual Motion Camouflage.

The numerics live in the compiled extension ``vmc._vmc`` (a Rust core); this
package re-exports it with numpy arrays in and out.

Foundations:

- :func:`lgl` — Legendre–Gauss–Lobatto nodes, weights and differentiation matrix.
- :func:`bspline_basis`, :func:`bspline_knots` — clamped uniform B-spline bases.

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
from .optimize import OptimizeResult, Status, minimize

__all__ = [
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

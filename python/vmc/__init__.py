"""vmc: rapid nonlinear constrained optimal trajectory design by Virtual Motion Camouflage.

The numerics live in the compiled extension ``vmc._vmc`` (a Rust core); this
package re-exports it with numpy arrays in and out.

Foundations:

- :func:`lgl` — Legendre–Gauss–Lobatto nodes, weights and differentiation matrix.
- :func:`bspline_basis`, :func:`bspline_knots` — clamped uniform B-spline bases.
"""

from ._vmc import (
    InvalidInputError,
    SolverError,
    __version__,
    bspline_basis,
    bspline_knots,
    lgl,
)

__all__ = [
    "InvalidInputError",
    "SolverError",
    "__version__",
    "bspline_basis",
    "bspline_knots",
    "lgl",
]

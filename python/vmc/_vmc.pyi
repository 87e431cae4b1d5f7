"""Type stubs of the compiled extension (checked by mypy.stubtest)."""

from typing import Any, Callable, Dict, List, Optional, Tuple, Union, final

import numpy as np
import numpy.typing as npt

__version__: str
__all__ = [
    "InvalidInputError",
    "SolverError",
    "__version__",
    "bspline_basis",
    "bspline_knots",
    "lgl",
    "_minimize",
    "Problem",
    "Solution",
    "scenario_breakwell",
    "scenario_robot",
    "scenario_snell",
    "SNELL_LOOP_WAYPOINTS",
    "SNELL_REFERENCE",
    "STATUS_NAMES",
    "SNELL_BVMC",
    "ROBOT_BVMC_REFERENCE",
    "ROBOT_BVMC",
    "ROBOT_VMC_REFERENCE",
    "RENDEZVOUS_SHADOWEE",
    "RENDEZVOUS_REFERENCE",
    "RENDEZVOUS_TF",
    "RENDEZVOUS_NU_DOT",
    "breakwell_optimum",
    "solve",
    "certify",
    "default_solve_options",
    "problem_from_dict",
    "solution_from_json",
    "scenario_random_field",
    "solve_many",
    "FleetSolution",
    "solve_fleet",
    "solve_phantom",
    "lvlh_simulate",
    "lvlh_monte_carlo",
    "lvlh_rendezvous",
]

class InvalidInputError(ValueError):
    """An argument was rejected by validation (a ValueError).

    ``field`` names the rejected input (``'initial.position'``, ``'nodes'``),
    ``expected`` and ``got`` hold the requirement and the value given where
    known (an int for an exact length or count, a ``(min, max)`` tuple for an
    inclusive range with ``None`` for an open end, a str for a requirement such
    as ``'finite'``; a pair of floats given is an interval or a bound), and
    ``reason`` says what is wrong; each is ``None`` when unknown.
    """

    field: Optional[str]
    expected: Union[int, float, str, Tuple[Optional[float], Optional[float]], None]
    got: Union[int, float, str, Tuple[float, float], None]
    reason: Optional[str]

class SolverError(RuntimeError):
    """A solve failed for a reason other than bad input, or the caller asked for an exception.

    ``solution`` holds the best iterate and ``status`` its status name when a
    solve returned one (``None`` otherwise).
    """

    solution: Any
    status: Optional[str]

def lgl(
    n: int, *, interval: Tuple[float, float] = (-1.0, 1.0)
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Legendre–Gauss–Lobatto nodes, quadrature weights and differentiation matrix.

    On ``interval = (t0, tf)`` the nodes are the physical times, the weights
    are scaled by (tf − t0)/2 and D by 2/(tf − t0) (Eq. 2.4), so ``D @ f(t)``
    approximates f'(t), exactly for polynomials of degree ``n`` or less.

    Parameters
    ----------
    n : int
        The polynomial degree N (N + 1 nodes), at least 1.
    interval : tuple of float, optional
        ``(t0, tf)``, default ``(-1, 1)``.

    Returns
    -------
    nodes : numpy.ndarray, shape (n + 1,)
        The nodes in increasing order, ``t0`` and ``tf`` included.
    weights : numpy.ndarray, shape (n + 1,)
        The quadrature weights (exact for degree 2n − 1).
    D : numpy.ndarray, shape (n + 1, n + 1)
        The differentiation matrix.

    Raises
    ------
    InvalidInputError
        For ``n < 1`` or an empty interval (``field`` names it).

    Examples
    --------
    >>> import numpy as np, vmc
    >>> t, w, D = vmc.lgl(4, interval=(0.0, 2.0))
    >>> bool(np.allclose(D @ t**3, 3 * t**2)), round(float(w @ t**2), 12)
    (True, 2.666666666667)
    """

def bspline_knots(
    degree: int, n_control: int, *, interval: Tuple[float, float] = (0.0, 1.0)
) -> npt.NDArray[np.float64]:
    """The clamped uniform knot vector of a B-spline (Eqs. 5.2, 5.6).

    Parameters
    ----------
    degree : int
        The spline's degree d.
    n_control : int
        Control points (n_cp + 1 in the dissertation's notation), more than ``degree``.
    interval : tuple of float, optional
        ``(t0, tf)``, default ``(0, 1)``.

    Returns
    -------
    numpy.ndarray, shape (n_control + degree + 1,)
        The knots: ``t0`` and ``tf`` repeated ``degree + 1`` times, uniform between.

    Raises
    ------
    InvalidInputError
        For too few control points or an empty interval.

    Examples
    --------
    >>> import vmc
    >>> vmc.bspline_knots(2, 4).tolist()
    [0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0]
    """

def bspline_basis(
    degree: int,
    n_control: int,
    t: npt.ArrayLike,
    *,
    interval: Tuple[float, float] = (0.0, 1.0),
    derivative: int = 0,
) -> npt.NDArray[np.float64]:
    """The basis matrix of a clamped uniform B-spline at the times ``t``.

    ``B[k, i]`` is the ``derivative``-th derivative of the basis function B_i
    at ``t[k]``, so ``B @ c`` evaluates the spline with control points ``c``.

    Parameters
    ----------
    degree : int
        The spline's degree d.
    n_control : int
        Control points, more than ``degree``.
    t : array_like, shape (K,)
        Times in ``interval``.
    interval : tuple of float, optional
        ``(t0, tf)``, default ``(0, 1)``.
    derivative : int, optional
        The derivative order (default 0, the values).

    Returns
    -------
    numpy.ndarray, shape (K, n_control)
        The basis matrix.

    Raises
    ------
    InvalidInputError
        For too few control points, an empty interval or a time outside it.

    Examples
    --------
    The values are a partition of unity:

    >>> import numpy as np, vmc
    >>> B = vmc.bspline_basis(3, 6, np.linspace(0.0, 1.0, 5))
    >>> B.shape, bool(np.allclose(B.sum(axis=1), 1.0))
    ((5, 6), True)
    """

def _minimize(
    fun: Callable[[npt.NDArray[np.float64]], Any],
    x0: List[float],
    *,
    jac: Optional[Callable[[npt.NDArray[np.float64]], Any]] = None,
    m_eq: int = 0,
    eq_fun: Optional[Callable[[npt.NDArray[np.float64]], Any]] = None,
    eq_jac: Optional[Callable[[npt.NDArray[np.float64]], Any]] = None,
    m_ineq: int = 0,
    ineq_fun: Optional[Callable[[npt.NDArray[np.float64]], Any]] = None,
    ineq_jac: Optional[Callable[[npt.NDArray[np.float64]], Any]] = None,
    lb: Optional[List[float]] = None,
    ub: Optional[List[float]] = None,
    options: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """Low-level SQP entry point behind :func:`vmc.minimize` (``c_ineq(x) <= 0``)."""

@final
class Problem:
    """A validated optimal-control problem (built from a JSON spec by :class:`vmc.Problem`)."""

    def __new__(cls, spec: str) -> "Problem": ...
    def to_json(self) -> str: ...
    def __reduce__(self) -> Tuple[Callable[[str], "Problem"], Tuple[str]]: ...

@final
class Solution:
    """A transcribed and solved trajectory (wrapped by :class:`vmc.Solution`)."""

    @property
    def method(self) -> str: ...
    @property
    def status(self) -> str: ...
    @property
    def success(self) -> bool: ...
    @property
    def converged_at_nodes(self) -> bool: ...
    @property
    def message(self) -> str: ...
    @property
    def cost(self) -> float: ...
    @property
    def tf(self) -> float: ...
    @property
    def times(self) -> npt.NDArray[np.float64]: ...
    @property
    def states(self) -> npt.NDArray[np.float64]: ...
    @property
    def controls(self) -> npt.NDArray[np.float64]: ...
    @property
    def positions(self) -> npt.NDArray[np.float64]: ...
    @property
    def velocities(self) -> npt.NDArray[np.float64]: ...
    @property
    def state_names(self) -> List[str]: ...
    @property
    def control_names(self) -> List[str]: ...
    @property
    def attempts_json(self) -> Optional[str]: ...
    def sample(self, times: List[float]) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def to_json(self) -> str: ...
    def __reduce__(self) -> Tuple[Callable[..., "Solution"], Tuple[str, Optional[str]]]: ...

def scenario_breakwell(l: float) -> Problem: ...
def scenario_robot(case: int) -> Problem: ...
def scenario_snell(printed_sign: bool = False) -> Problem: ...

SNELL_LOOP_WAYPOINTS: List[List[float]]
SNELL_REFERENCE: List[float]
STATUS_NAMES: List[str]
SNELL_BVMC: Tuple[int, int]
ROBOT_BVMC_REFERENCE: List[float]
ROBOT_BVMC: Tuple[int, int]
ROBOT_VMC_REFERENCE: List[Tuple[int, List[float]]]
RENDEZVOUS_SHADOWEE: List[float]
RENDEZVOUS_REFERENCE: List[float]
RENDEZVOUS_TF: float
RENDEZVOUS_NU_DOT: List[float]
def breakwell_optimum(l: float) -> float: ...
def solve(
    problem: Problem,
    method: str,
    nodes: int,
    *,
    guess: Optional[str] = None,
    options: Optional[str] = None,
    multistart: int = 0,
    raise_on_failure: bool = False,
) -> Solution: ...
def certify(problem: Problem, solution: Solution, *, settings: Optional[str] = None) -> str: ...
def default_solve_options() -> str:
    """The core's default ``SolveOptions`` as JSON (infinite limits as ``null``)."""
    ...

@final
class FleetSolution:
    """A solved (or not) fleet: the status, the sum of the costs, each vehicle's solution."""

    @property
    def method(self) -> str: ...
    @property
    def status(self) -> str: ...
    @property
    def success(self) -> bool: ...
    @property
    def message(self) -> str: ...
    @property
    def cost(self) -> float: ...
    @property
    def tf(self) -> float: ...
    @property
    def vehicles(self) -> List[Solution]: ...
    def separations_json(self) -> str: ...

def solve_fleet(
    problems: List[Problem],
    references: List[List[float]],
    method: str,
    nodes: int,
    *,
    separations: List[Tuple[int, int, float]] = ...,
    options: Optional[str] = None,
) -> FleetSolution: ...
def solve_phantom(
    ecavs: List[int],
    approach: str,
    nodes: int,
    *,
    candidates: Optional[List[Tuple[int, int, int]]] = None,
    phantom: Optional[str] = None,
    options: Optional[str] = None,
) -> str:
    """The phantom track of Sec. 8.3 solved by ``approach``, as JSON."""

def problem_from_dict(json: str) -> Problem:
    """A problem from its ``Problem.to_dict()`` form as JSON."""

def solution_from_json(json: str, attempts: Optional[str] = None) -> Solution:
    """A solution from ``Solution.to_json()`` and the multistart attempts (JSON)."""

def scenario_random_field(seed: int, settings: Optional[str] = None) -> Tuple[Problem, List[List[float]]]:
    """The seeded random field (``RandomField`` settings as JSON) and its clear corridor."""

def solve_many(
    problems: List[Problem],
    methods: List[str],
    nodes: List[int],
    *,
    guesses: Optional[List[Optional[str]]] = None,
    options: Optional[str] = None,
    multistart: int = 0,
    workers: int = 0,
    on_item: Optional[Callable[[int, Any], Any]] = None,
) -> List[Any]:
    """Solves every problem on ``workers`` threads (0: one per core), GIL released; a Solution or an exception per item."""

def lvlh_simulate(truth: str, seed: int, *, config: Optional[str] = None) -> str:
    """One seeded LVLH run of the truth ``'mc'`` or ``'non_mc'``, as JSON."""

def lvlh_monte_carlo(seeds: int, *, first_seed: int = 0, config: Optional[str] = None) -> str:
    """The LVLH Monte Carlo over ``seeds`` seeds (both truths), as JSON."""

def lvlh_rendezvous(
    shadowee0: List[float],
    r_ref: List[float],
    t_f: float,
    *,
    method: str = "vmc",
    nodes: int = 16,
    n_control: int = 10,
    degree: int = 4,
    nu_dot0: float = 2e-4,
    nu_dot_f: float = 0.0,
    mean_motion: Optional[float] = None,
    reference_bounds: Optional[List[Tuple[float, float]]] = None,
) -> str:
    """The energy-optimal MC rendezvous and its Gramian bound, as JSON."""

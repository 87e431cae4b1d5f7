"""The solver's statistics as typed objects (:attr:`vmc.Solution.stats`).

:class:`SolveStats` has an attribute for each of the core's ``SolveStats``
fields, with the nested counts, timings and residuals as small dataclasses; it
is also a read-only mapping of the core's JSON, so ``sol.stats["iterations"]``
and ``sol.stats.get("clearance_rows")`` work as they did when it was a dict.

Examples
--------
>>> import vmc
>>> sol = vmc.solve(vmc.scenarios.breakwell(), vmc.Vmc(), nodes=15)
>>> sol.stats.iterations == sol.stats["iterations"]
True
>>> sol.stats.sqp_status
<Status.SOLVED: 'Solved'>
"""

from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, Mapping

from .optimize import Status

__all__ = ["EvalCounts", "KktResiduals", "SolveStats", "Timings"]


@dataclass(frozen=True)
class EvalCounts:
    """How many times each function of the NLP was evaluated."""

    objective: int
    gradient: int
    constraints: int
    jacobian: int
    hessian: int


@dataclass(frozen=True)
class Timings:
    """Where the SQP's wall time went (seconds)."""

    total: float
    #: In the NLP's functions and derivatives.
    evaluation: float
    #: In the QP solves.
    qp: float
    #: Everything else (the SQP's linear algebra, BFGS, line search).
    other: float


@dataclass(frozen=True)
class KktResiduals:
    """The KKT residuals at the returned point (scaled, except ``feasibility_unscaled``)."""

    stationarity: float
    feasibility: float
    complementarity: float
    feasibility_unscaled: float


def _fields(cls: type, data: Mapping[str, Any]) -> Any:
    names = cls.__dataclass_fields__  # type: ignore[attr-defined]
    return cls(**{k: data[k] for k in names})


class SolveStats(Mapping[str, Any]):
    """The statistics of one solve (every count covers every SQP run of it).

    Attributes
    ----------
    iterations : int
        SQP iterations.
    qp_solves : int
        QP solves.
    qp_iterations : int
        Interior-point iterations of all QPs.
    evals : EvalCounts
        Function evaluations.
    timings : Timings
        The SQP's wall time by part.
    kkt : KktResiduals
        The KKT residuals at the returned point.
    wall_time : float
        The whole solve's wall time, transcription and checks included (s).
    hessian : str
        The Hessian the SQP used (``'bfgs'``, ``'exact'``, ``'hybrid'``).
    exact_hessian_iterations : int
        Iterations whose QP had the exact Hessian.
    sqp_status : Status
        How the SQP itself ended, at the nodes (the solution's status differs
        where the dense check found a cut between them).
    clearance_rows : int
        Obstacle rows added between the nodes.
    clearance : list of dict
        Those rows: what each keeps out and where.
    """

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any]) -> None:
        self._data: Dict[str, Any] = dict(data)

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return (f"SolveStats(iterations={self.iterations}, qp_solves={self.qp_solves}, "
                f"wall_time={self.wall_time:.3g}, sqp_status={self.sqp_status.value!r})")

    def to_dict(self) -> Dict[str, Any]:
        """The core's JSON form (a copy)."""
        return dict(self._data)

    @property
    def iterations(self) -> int:
        return int(self._data["iterations"])

    @property
    def qp_solves(self) -> int:
        return int(self._data["qp_solves"])

    @property
    def qp_iterations(self) -> int:
        return int(self._data["qp_iterations"])

    @property
    def evals(self) -> EvalCounts:
        return _fields(EvalCounts, self._data["evals"])

    @property
    def timings(self) -> Timings:
        return _fields(Timings, self._data["timings"])

    @property
    def kkt(self) -> KktResiduals:
        return _fields(KktResiduals, self._data["kkt"])

    @property
    def wall_time(self) -> float:
        return float(self._data["wall_time"])

    @property
    def hessian(self) -> str:
        return str(self._data.get("hessian", "auto"))

    @property
    def exact_hessian_iterations(self) -> int:
        return int(self._data.get("exact_hessian_iterations", 0))

    @property
    def sqp_status(self) -> Status:
        return Status(self._data["sqp_status"])

    @property
    def clearance_rows(self) -> int:
        return int(self._data.get("clearance_rows", 0))

    @property
    def clearance(self) -> List[Dict[str, Any]]:
        return list(self._data.get("clearance", []))

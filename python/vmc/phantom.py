"""The phantom track of Sec. 8.3 (Ch. 6): electronic combat air vehicles
(ECAVs) fly on the lines from their radars to one phantom, so that the radar
network sees an aircraft that is not there::

    import vmc.phantom
    sol = vmc.phantom.solve(ecavs=(1, 2, 3, 4), approach="centralized", nodes=14)
    print(sol.status, sol.cost, sol.best_degrees)
    sol.plot("phantom.png")

``approach="decentralized"`` is the dissertation's two loops: six polynomial
phantoms (degrees ``(E, N, U)``) fitted to the soft end speeds within the
phantom's bounds and Lemma 6.3's test, then every ECAV alone by polynomial
VMC, in parallel; the best candidate wins. ``"centralized"`` solves the
phantom (a cubic by default) and every ECAV's PCPs in one NLP from the best
decentralized result, so it is never worse. The cost is ``J = sum_i int T_i^2 dt`` (N^2 s).
The mission time (26.3135 s) and the phantom's shape are not in the text;
its absolute indices cannot be reproduced (see ``PHANTOM_LVLH.md``).
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _vmc
from .optimize import Status
from .problem import _dumps

#: The radars of Sec. 8.3 (east-north-up m); ECAV ``i`` deceives radar ``i``.
RADARS = np.array(
    [[1000.0, -4000.0, 10.0], [0.0, 4000.0, 60.0], [-10000.0, -7000.0, -30.0], [5000.0, -9000.0, 50.0]]
)

_STATE_NAMES = ("east", "north", "up", "speed", "gamma", "chi")
_CONTROL_NAMES = ("thrust", "load_factor", "bank")


def _arrays(sol: Dict[str, Any]) -> Dict[str, Any]:
    """One aircraft's trajectory at the nodes as numpy arrays."""
    return {
        "status": Status(sol["status"]),
        "cost": float("inf") if sol["cost"] is None else sol["cost"],
        "times": np.asarray(sol["times"], dtype=float),
        "positions": np.asarray(sol["positions"], dtype=float),
        "states": np.asarray(sol["states"], dtype=float),
        "controls": np.asarray(sol["controls"], dtype=float),
        "iterations": sol["stats"]["iterations"],
        "wall_time": sol["stats"]["wall_time"],
    }


class PhantomSolution:
    """A solved (or not) phantom track.

    Attributes
    ----------
    approach : str
        ``'decentralized'`` or ``'centralized'``.
    status : Status
        ``Solved`` when every ECAV of the answer succeeded (dense checks included).
    cost : float
        ``J = sum_i int T_i^2 dt`` of the answer (N^2 s).
    ecavs : list of dict
        Per ECAV: ``times``, ``positions`` (nodes x 3), ``states`` (nodes x 6:
        east, north, up, speed, gamma, chi), ``controls`` (nodes x 3: thrust,
        load_factor, bank), ``status``, ``cost``, ``iterations``, ``wall_time``.
    phantom : dict
        ``times`` and ``positions`` of the phantom at the nodes.
    candidates : list of dict
        The decentralized candidates: ``degrees``, ``cost`` (``None`` for a
        candidate given up), ``lost`` (why it was given up), ``end_speeds``,
        ``rejected`` (``None`` or why the phantom failed the first loop).
    best_degrees : tuple of int or None
        The winning decentralized candidate.
    wall_time : float
        Seconds: the whole decentralized solve, or the centralized solve alone.
    """

    def __init__(self, approach: str, data: Dict[str, Any], ecav_numbers: Sequence[int]) -> None:
        self.approach = approach
        self.ecav_numbers = tuple(ecav_numbers)
        dec = data["decentralized"] if approach == "centralized" else data
        self.candidates: List[Dict[str, Any]] = [
            {
                "degrees": tuple(c["degrees"]),
                "cost": c["cost"],
                "end_speeds": tuple(c["end_speeds"]),
                "rejected": c["rejected"],
                "lost": c.get("lost"),
            }
            for c in dec["candidates"]
        ]
        best = dec["best"]
        self.best_degrees: Optional[Tuple[int, ...]] = None if best is None else tuple(dec["candidates"][best]["degrees"])
        inf = float("inf")
        self.decentralized_cost: float = inf if dec["cost"] is None else dec["cost"]
        if approach == "centralized":
            self.status = Status(data["status"])
            self.message: str = data["message"]
            self.cost: float = inf if data["cost"] is None else data["cost"]
            self.wall_time: float = data["wall_time"]
            self.ecavs = [_arrays(e) for e in data["ecavs"]]
            p = _arrays(data["phantom"])
            self.phantom = {"times": p["times"], "positions": p["positions"], "states": p["states"]}
        else:
            self.status = Status(data["status"])
            self.message = data["message"]
            self.cost = self.decentralized_cost
            self.wall_time = data["wall_time"]
            self.ecavs = [] if best is None else [_arrays(e) for e in dec["candidates"][best]["ecavs"]]
            self.phantom = {"times": np.zeros(0), "positions": np.zeros((0, 3))}
            if best is not None:
                coefficients = dec["candidates"][best]["coefficients"]
                times = self.ecavs[0]["times"]
                tau = (times - times[0]) / (times[-1] - times[0])
                positions = np.array([[np.polyval(list(reversed(k)), s) for k in coefficients] for s in tau])
                self.phantom = {"times": times, "positions": positions}

    @property
    def success(self) -> bool:
        """``True`` when the status is ``Solved``."""
        return self.status == Status.SOLVED

    def __repr__(self) -> str:
        return (
            f"PhantomSolution(approach={self.approach}, status={self.status}, ecavs={list(self.ecav_numbers)}, "
            f"cost={self.cost:.6g}, best_degrees={self.best_degrees})"
        )

    def plot(self, path: Optional[str] = None, lines_of_sight: int = 4):
        """The 3-D geometry (phantom, ECAVs, radars, a few lines of sight) and
        the ECAVs' speed, flight-path angle, heading, thrust, load factor and
        bank against time (Figs. 8.13–8.19). Saved to ``path`` when given;
        returns the matplotlib figure."""
        import matplotlib

        if path is not None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(14, 8))
        ax = fig.add_subplot(1, 2, 1, projection="3d")
        pt = self.phantom["positions"]
        if len(pt):
            ax.plot(pt[:, 0], pt[:, 1], pt[:, 2], "k-", lw=2, label="phantom")
        for e, n in zip(self.ecavs, self.ecav_numbers):
            r = e["positions"]
            ax.plot(r[:, 0], r[:, 1], r[:, 2], "-", label=f"ECAV {n}")
            radar = RADARS[n - 1]
            ax.scatter(*radar, marker="^", s=40)
            for k in np.linspace(0, len(r) - 1, lines_of_sight).round().astype(int):
                if len(pt):
                    ax.plot(*zip(radar, pt[k]), color="0.7", lw=0.6)
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.set_zlabel("up (m)")
        ax.legend(loc="upper left", fontsize=8)
        ax.set_title(f"{self.approach}: J = {self.cost:.4g} N² s")
        rows = [
            ("speed (m/s)", lambda e: e["states"][:, 3]),
            ("γ (deg)", lambda e: np.degrees(e["states"][:, 4])),
            ("χ (deg)", lambda e: np.degrees(e["states"][:, 5])),
            ("thrust (kN)", lambda e: e["controls"][:, 0] / 1e3),
            ("load factor", lambda e: e["controls"][:, 1]),
            ("bank (deg)", lambda e: np.degrees(e["controls"][:, 2])),
        ]
        for i, (label, value) in enumerate(rows):
            a = fig.add_subplot(3, 4, 3 + (i // 2) * 4 + i % 2)
            for e, n in zip(self.ecavs, self.ecav_numbers):
                a.plot(e["times"], value(e), ".-", label=f"ECAV {n}")
            a.set_ylabel(label, fontsize=8)
            a.tick_params(labelsize=7)
        fig.tight_layout()
        if path is not None:
            fig.savefig(path, dpi=120)
        return fig


def solve(
    ecavs: Sequence[int] = (1, 2, 3, 4),
    approach: str = "decentralized",
    nodes: int = 14,
    *,
    candidates: Optional[Sequence[Tuple[int, int, int]]] = None,
    phantom: Any = (3, 4),
    options: Optional[Dict[str, Any]] = None,
) -> PhantomSolution:
    """Solves the phantom track of Sec. 8.3.

    Parameters
    ----------
    ecavs : sequence of int
        The ECAVs, numbered 1-4 as in the dissertation (``(1, 2)`` is the
        second row of Tables 8.9-8.10).
    approach : {'decentralized', 'centralized'}
        The dissertation's two loops, or one NLP from their best result.
    nodes : int
        LGL points ("n-node" read as n points).
    candidates : sequence of (int, int, int), optional
        The phantom's polynomial degrees ``(E, N, U)``; default the six of Sec. 8.3.
    phantom : (int, int) or 'nodal'
        The centralized phantom: a B-spline ``(degree, control_points)``
        (default ``(3, 4)``, any cubic) or ``'nodal'``, its value at every
        node (far freer: the ECAVs glide and ``J`` falls toward 0).
    options : dict, optional
        Solve options, as for :func:`vmc.solve`.

    Returns
    -------
    PhantomSolution
    """
    raw = _vmc.solve_phantom(
        list(ecavs),
        approach,
        nodes,
        candidates=None if candidates is None else [tuple(c) for c in candidates],
        phantom=json.dumps(
            {"shape": "nodal"}
            if phantom == "nodal"
            else {"shape": "spline", "degree": int(phantom[0]), "control_points": int(phantom[1])}
        ),
        options=None if options is None else _dumps(options),
    )
    return PhantomSolution(approach, json.loads(raw), ecavs)

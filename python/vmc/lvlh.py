"""Free-flying motion camouflage in the LVLH frame (Ch. 7): does the shadower
fly motion camouflage? A seeded simulation of the shadowee's extended Kalman
filter (Sec. 7.4) and its windowed chi-square detector, a Monte Carlo over
seeds, and the energy-optimal MC rendezvous::

    import vmc.lvlh
    run = vmc.lvlh.simulate("non_mc", seed=1)
    print(run.first_detection)
    summary = vmc.lvlh.monte_carlo(seeds=200)
    print(summary.detection_rate, summary.false_alarm_rate)
    vmc.lvlh.plot(run, "lvlh.png")

Every scenario here is the project's own: the dissertation gives no LVLH
numbers (no orbit, states, times, noise levels or detection rule). The
defaults: the orbit of radius 6778 km about the Earth (lengths in km), the
shadowee at the LVLH origin, the reference 3 km cross-track, measurements
every 10 s with sigma = 1 m per axis. The ``"mc"`` truth is the exact
free-flying MC of Lemma 7.1(1); the ``"non_mc"`` truth is the Gramian
minimum-energy transfer from the same start, pushed sideways, to the same
arrival. Consistency is judged on observable quantities only (the NIS and the
observable position ``(1 - nu) r_ref``): ``nu`` and ``|r_ref|`` cannot be
estimated separately when the shadowee sits at the origin.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from . import _vmc
from .scenarios import RENDEZVOUS_NU_DOT, RENDEZVOUS_REFERENCE, RENDEZVOUS_SHADOWEE, RENDEZVOUS_TF

__all__ = [
    "CHI2_3_BOUNDS",
    "Config",
    "MonteCarlo",
    "Rendezvous",
    "Run",
    "monte_carlo",
    "plot",
    "rendezvous",
    "simulate",
]

#: The two-sided 95% bounds of one chi-square(3) value (the quantiles 0.025
#: and 0.975), against which each update's NIS is drawn.
CHI2_3_BOUNDS = (0.2157953, 9.3484036)


@dataclass
class Config:
    """The simulation's settings (``None`` keeps the core's default).

    Attributes
    ----------
    z_ref : float
        The reference's cross-track offset (km); default 3.
    nu_dot0 : float
        The PCP rate at ``t = 0`` (1/s); default 2e-4.
    push : float
        The non-MC truth's sideways start velocity (km/s); default 2e-4.
    interval : float
        Seconds between measurements; default 10.
    sigma : float
        Measurement standard deviation per axis (km); default 1e-3.
    p0_diagonal : sequence of 10 floats
        The diagonal of the initial covariance of ``[r_a, V_a, r_ref, nu]``.
    window : int
        The detector's window (updates); default 10.
    false_alarm : float
        The detector's false-alarm probability per decision; default 0.01.
    max_step : float
        The filter's largest RK4 step (s); default 5.
    """

    z_ref: Optional[float] = None
    nu_dot0: Optional[float] = None
    push: Optional[float] = None
    interval: Optional[float] = None
    sigma: Optional[float] = None
    p0_diagonal: Optional[Sequence[float]] = None
    window: Optional[int] = None
    false_alarm: Optional[float] = None
    max_step: Optional[float] = None

    def to_json(self) -> str:
        """The core's ``SimulationConfig`` JSON (set fields only)."""
        d: Dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if v is not None:
                d[name] = [float(x) for x in v] if name == "p0_diagonal" else v
        return json.dumps(d)


def _config(config: Optional[Config]) -> Optional[str]:
    return None if config is None else config.to_json()


@dataclass
class Run:
    """One simulated run (arrays over the measurement updates).

    Attributes
    ----------
    truth_kind : str
        ``'mc'`` or ``'non_mc'``.
    times : ndarray (K,)
    truth : ndarray (K, 6)
        The shadower's true state.
    measurements : ndarray (K, 3)
    estimate, sigma : ndarray (K, 10)
        The estimate ``[r_a, V_a, r_ref, nu]`` and ``sqrt(diag P)`` after each update.
    position_error, position_sigma : ndarray (K, 3)
        The observable position ``(1 - nu) r_ref`` minus the truth, and its
        standard deviation.
    nis, nees_position : ndarray (K,)
        NIS (chi-square with 3 degrees of freedom under MC) and the NEES of the
        observable position.
    verdicts : list of str
        ``'Undecided'``, ``'ConsistentWithMc'`` or ``'NotMc'``.
    first_detection : float or None
        The time of the first ``'NotMc'``.
    threshold_window : int
        The detector's window (for the plot's bounds).
    """

    truth_kind: str
    times: np.ndarray
    truth: np.ndarray
    measurements: np.ndarray
    estimate: np.ndarray
    sigma: np.ndarray
    position_error: np.ndarray
    position_sigma: np.ndarray
    nis: np.ndarray
    nees_position: np.ndarray
    verdicts: list
    first_detection: Optional[float]
    threshold_window: int = 10

    @property
    def nu_truth(self) -> np.ndarray:
        """The true PCP: the projection of the truth on the line from the
        reference ``(0, 0, z_ref)`` to the shadowee at the origin."""
        z_ref = float(np.median(self.estimate[:, 8]))
        return 1.0 - self.truth[:, 2] / z_ref


def simulate(truth: str = "mc", seed: int = 0, config: Optional[Config] = None) -> Run:
    """One seeded run of the truth ``'mc'`` or ``'non_mc'``.

    Parameters
    ----------
    truth : {'mc', 'non_mc'}, optional
        The shadower flies motion camouflage (Lemma 7.1(1)) or a Gramian
        transfer pushed sideways (default ``'mc'``).
    seed : int, optional
        The measurement noise's seed (default 0).
    config : Config, optional
        The simulation's settings (default: the core's).

    Returns
    -------
    Run
        The truth, the measurements, the filter's estimates and the detector's
        verdicts at each update.

    Raises
    ------
    vmc.InvalidInputError
        For a bad ``truth`` or setting (``field`` names it).
    """
    d = json.loads(_vmc.lvlh_simulate(truth, seed, config=_config(config)))
    arr = {k: np.asarray(d[k], dtype=float) for k in (
        "times", "truth", "measurements", "estimate", "sigma", "position_error",
        "position_sigma", "nis", "nees_position")}
    return Run(
        truth_kind="mc" if d["truth_kind"] == "Mc" else "non_mc",
        verdicts=list(d["verdicts"]),
        first_detection=d["first_detection"],
        threshold_window=(config.window if config is not None and config.window else 10),
        **arr,
    )


@dataclass
class MonteCarlo:
    """The Monte-Carlo summary.

    Attributes
    ----------
    seeds : int
    detection_rate : float
        Fraction of non-MC runs flagged ``'NotMc'`` at least once.
    mean_detection_time : float
        Mean first-detection time of the flagged runs (s; NaN if none).
    false_alarm_rate : float
        Fraction of decided verdicts on the MC truth that say ``'NotMc'``.
    false_alarm_runs : float
        Fraction of MC runs with at least one false alarm.
    times, nis_mean, nees_mean : ndarray
        Run-averaged NIS and observable-position NEES at each update.
    bounds : tuple of float
        Two-sided 95% bounds of a run average of a chi-square(3) quantity.
    nis_inside, nees_inside : float
        Fractions of updates whose averages lie within ``bounds``.
    nis_grand_mean, nees_grand_mean : float
        Averages over every run and update (3 when consistent).
    wall_time : float
        Seconds for the whole Monte Carlo.
    """

    seeds: int
    detection_rate: float
    mean_detection_time: float
    false_alarm_rate: float
    false_alarm_runs: float
    times: np.ndarray
    nis_mean: np.ndarray
    nees_mean: np.ndarray
    bounds: tuple
    nis_inside: float
    nees_inside: float
    nis_grand_mean: float
    nees_grand_mean: float
    wall_time: float = field(default=0.0)


def monte_carlo(seeds: int = 200, first_seed: int = 0, config: Optional[Config] = None) -> MonteCarlo:
    """Both truths for ``seeds`` seeds, in parallel in the core (GIL released).

    Parameters
    ----------
    seeds : int, optional
        Runs of each truth (default 200).
    first_seed : int, optional
        The first seed; run ``k`` uses ``first_seed + k`` (default 0).
    config : Config, optional
        The simulation's settings (default: the core's).

    Returns
    -------
    MonteCarlo
        Detection and false-alarm rates and the filter's consistency.

    Raises
    ------
    vmc.InvalidInputError
        For ``seeds = 0`` or a bad setting.
    """
    import time

    clock = time.perf_counter()
    d = json.loads(_vmc.lvlh_monte_carlo(seeds, first_seed=first_seed, config=_config(config)))
    wall = time.perf_counter() - clock
    return MonteCarlo(
        seeds=d["seeds"],
        detection_rate=d["detection_rate"],
        mean_detection_time=float("nan") if d["mean_detection_time"] is None else d["mean_detection_time"],
        false_alarm_rate=d["false_alarm_rate"],
        false_alarm_runs=d["false_alarm_runs"],
        times=np.asarray(d["times"], dtype=float),
        nis_mean=np.asarray(d["nis_mean"], dtype=float),
        nees_mean=np.asarray(d["nees_mean"], dtype=float),
        bounds=tuple(d["bounds"]),
        nis_inside=d["nis_inside"],
        nees_inside=d["nees_inside"],
        nis_grand_mean=d["nis_grand_mean"],
        nees_grand_mean=d["nees_grand_mean"],
        wall_time=wall,
    )


@dataclass
class Rendezvous:
    """An energy-optimal MC rendezvous plan at its nodes.

    Attributes
    ----------
    method, status : str
    iterations : int
    r_ref : ndarray (3,)
    times : ndarray (K,)
    states, thrust, shadowee : ndarray (K, 6), (K, 3), (K, 3)
    nu : ndarray (K,)
    cost : float
        ``int |a|^2 dt`` (km^2/s^3).
    gramian_cost : float
        The unconstrained CW minimum between the same states (a lower bound).
    """

    method: str
    status: str
    iterations: int
    r_ref: np.ndarray
    times: np.ndarray
    states: np.ndarray
    thrust: np.ndarray
    shadowee: np.ndarray
    nu: np.ndarray
    cost: float
    gramian_cost: float


def rendezvous(
    shadowee0: Sequence[float] = RENDEZVOUS_SHADOWEE,
    r_ref: Sequence[float] = RENDEZVOUS_REFERENCE,
    t_f: float = RENDEZVOUS_TF,
    *,
    method: str = "vmc",
    nodes: int = 16,
    n_control: int = 10,
    degree: int = 4,
    nu_dot0: float = RENDEZVOUS_NU_DOT[0],
    nu_dot_f: float = RENDEZVOUS_NU_DOT[1],
    mean_motion: Optional[float] = None,
    reference_bounds: Optional[Sequence[Tuple[float, float]]] = None,
) -> Rendezvous:
    """The energy-optimal MC rendezvous toward a free shadowee from a fixed or optimized reference.

    Minimizes ``int |a|^2 dt`` subject to the Clohessy–Wiltshire dynamics and
    the motion-camouflage constraint; the defaults are the project's scenario.

    Parameters
    ----------
    shadowee0 : sequence of 6 floats, optional
        The shadowee's ``[x, y, z, vx, vy, vz]`` at ``t = 0`` (km, km/s).
    r_ref : sequence of 3 floats, optional
        The fixed reference point (km).
    t_f : float, optional
        The final time (s).
    method : {'vmc', 'bvmc', 'baseline'}, optional
        The PCP at LGL nodes, a clamped B-spline PCP, or the full-space
        baseline with the line of sight as rows (default ``'vmc'``).
    nodes : int, optional
        LGL points (for BVMC: per knot span); default 16.
    n_control, degree : int, optional
        BVMC's control points and degree (defaults 10 and 4).
    nu_dot0, nu_dot_f : float, optional
        The PCP's rate at ``t = 0`` and ``t_f`` (1/s).
    mean_motion : float, optional
        The orbit's mean motion (rad/s; default the core's).
    reference_bounds : sequence of 3 (lower, upper) pairs, optional
        Optimize the reference point within this box (km), started from
        ``r_ref``, by any ``method``. The shadower starts at the reference
        (``nu(0) = 0``), so this also chooses where it starts; the plan's
        ``r_ref`` is the optimized point.

    Returns
    -------
    Rendezvous
        The plan at its nodes, its cost and the Gramian lower bound between
        its end states.

    Raises
    ------
    vmc.InvalidInputError
        For a bad argument (a reference on the shadowee, ``t_f <= 0``, an
        unknown method); ``field`` names it.
    """
    d = json.loads(_vmc.lvlh_rendezvous(
        [float(x) for x in shadowee0], [float(x) for x in r_ref], float(t_f), method=method, nodes=nodes,
        n_control=n_control, degree=degree, nu_dot0=nu_dot0, nu_dot_f=nu_dot_f, mean_motion=mean_motion,
        reference_bounds=None if reference_bounds is None else [(float(lo), float(hi)) for lo, hi in reference_bounds]))
    return Rendezvous(
        method=d["method"], status=d["status"], iterations=d["iterations"],
        r_ref=np.asarray(d["r_ref"], dtype=float), times=np.asarray(d["times"], dtype=float),
        states=np.asarray(d["states"], dtype=float), thrust=np.asarray(d["thrust"], dtype=float),
        shadowee=np.asarray(d["shadowee"], dtype=float), nu=np.asarray(d["nu"], dtype=float),
        cost=d["cost"], gramian_cost=d["gramian_cost"])


def plot(runs: Any, path: Optional[str] = None) -> Any:
    """A figure of one run or of several (for example an MC and a non-MC run).

    Four panels: the 3-D LVLH geometry, the PCP, the observable-position errors
    with ±3σ, and the NIS with the detector's per-update 95 % bounds.

    Parameters
    ----------
    runs : Run or sequence of Run
        What to draw.
    path : str, optional
        Where to write the figure (not written when ``None``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if isinstance(runs, Run):
        runs = [runs]
    fig = plt.figure(figsize=(11, 8))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    ax_nu = fig.add_subplot(2, 2, 2)
    ax_err = fig.add_subplot(2, 2, 3)
    ax_nis = fig.add_subplot(2, 2, 4)
    colors = {"mc": "tab:blue", "non_mc": "tab:red"}
    for run in runs:
        c = colors.get(run.truth_kind, "k")
        label = "MC truth" if run.truth_kind == "mc" else "non-MC truth"
        ax3.plot(run.truth[:, 0], run.truth[:, 1], run.truth[:, 2], color=c, label=label)
        ax3.scatter(*run.measurements.T, s=2, color=c, alpha=0.3)
        ax_nu.plot(run.times, run.estimate[:, 9], color=c, label=f"{label}: estimated nu")
        if run.truth_kind == "mc":
            ax_nu.plot(run.times, run.nu_truth, "k--", lw=1, label="true nu")
            for i, name in enumerate("xyz"):
                ax_err.plot(run.times, 1e3 * run.position_error[:, i], label=f"{name} error")
                ax_err.fill_between(run.times, -3e3 * run.position_sigma[:, i], 3e3 * run.position_sigma[:, i],
                                    alpha=0.15)
        ax_nis.semilogy(run.times, run.nis, color=c, lw=1, label=label)
        if run.first_detection is not None:
            ax_nis.axvline(run.first_detection, color=c, ls=":", lw=1)
    lo, hi = CHI2_3_BOUNDS
    ax_nis.axhline(lo, color="k", ls="--", lw=0.8)
    ax_nis.axhline(hi, color="k", ls="--", lw=0.8, label="chi2(3) 95% bounds")
    ax3.scatter([0.0], [0.0], [0.0], marker="*", s=80, color="k", label="shadowee")
    z_ref = float(np.median(runs[0].estimate[:, 8]))
    ax3.scatter([0.0], [0.0], [z_ref], marker="^", s=40, color="tab:green", label="reference")
    ax3.set_xlabel("x radial (km)")
    ax3.set_ylabel("y along-track (km)")
    ax3.set_zlabel("z cross-track (km)")
    ax3.legend(fontsize=7)
    ax3.set_title("LVLH geometry (project scenario)")
    ax_nu.set_xlabel("t (s)")
    ax_nu.set_ylabel("nu")
    ax_nu.legend(fontsize=7)
    ax_err.set_xlabel("t (s)")
    ax_err.set_ylabel("observable position error (m), +-3 sigma")
    ax_err.legend(fontsize=7)
    ax_nis.set_xlabel("t (s)")
    ax_nis.set_ylabel("NIS")
    ax_nis.legend(fontsize=7)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig

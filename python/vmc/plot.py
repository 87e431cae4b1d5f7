"""Figures of a :class:`vmc.Solution` (matplotlib; ``pip install vmc[plot]``).

- :func:`trajectory` — the path (nodes and the dense interpolant) with the
  obstacles and their buffers, start and goal, and the method's extras where
  present (VMC: the prey and the reference point; BVMC: the prey's B-spline
  and its control points);
- :func:`time_histories` — every state and control against time;
- :func:`plot` — both in one figure;
- :func:`history` — sequential VMC: the cost against the iteration (rejected
  steps marked) and the time of each stage per run (Tables 8.5–8.7).

Each returns the matplotlib figure and draws nothing on screen by itself.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Sequence

import numpy as np

from .problem import Solution


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ImportError("vmc.plot needs matplotlib: pip install 'vmc[plot]'") from exc
    return plt


def _outline(obstacle: Dict[str, Any], grow: float, n: int = 200) -> np.ndarray:
    """Boundary points of an obstacle grown by ``grow`` (the buffer)."""
    shape = obstacle["shape"]
    s = np.linspace(0.0, 2.0 * np.pi, n)
    if shape == "circle":
        c, r = np.asarray(obstacle["center"]), obstacle["radius"] + grow
        return np.column_stack((c[0] + r * np.cos(s), c[1] + r * np.sin(s)))
    if shape == "capsule":
        a, b, r = np.asarray(obstacle["a"]), np.asarray(obstacle["b"]), obstacle["radius"] + grow
        d = b - a
        angle = np.arctan2(d[1], d[0]) if np.any(d) else 0.0
        half = n // 2
        s1 = np.linspace(angle - np.pi / 2, angle + np.pi / 2, half)
        s2 = np.linspace(angle + np.pi / 2, angle + 3 * np.pi / 2, n - half)
        return np.vstack((np.column_stack((b[0] + r * np.cos(s1), b[1] + r * np.sin(s1))),
                          np.column_stack((a[0] + r * np.cos(s2), a[1] + r * np.sin(s2)))))
    if shape == "polygon":
        v = np.asarray(obstacle["vertices"], dtype=float)
        if grow <= 0:
            return np.vstack((v, v[:1]))
        # Minkowski sum with a disc: each vertex contributes an arc between its edge normals.
        pts = []
        for i in range(len(v)):
            prev, cur, nxt = v[i - 1], v[i], v[(i + 1) % len(v)]
            n0 = np.array([(cur - prev)[1], -(cur - prev)[0]])
            n1 = np.array([(nxt - cur)[1], -(nxt - cur)[0]])
            a0, a1 = np.arctan2(n0[1], n0[0]), np.arctan2(n1[1], n1[0])
            if a1 < a0:
                a1 += 2 * np.pi
            arc = np.linspace(a0, a1, 12)
            pts.append(np.column_stack((cur[0] + grow * np.cos(arc), cur[1] + grow * np.sin(arc))))
        out = np.vstack(pts)
        return np.vstack((out, out[:1]))
    raise ValueError(f"unknown obstacle shape {shape!r}")


def trajectory(solution: Solution, ax: Any = None, *, samples: int = 400, title: Optional[str] = None) -> Any:
    """The planar path of ``solution`` with its problem's obstacles; returns the figure.

    Parameters
    ----------
    solution : Solution
        A solution with at least two position components.
    ax : matplotlib.axes.Axes, optional
        Where to draw (default: a new figure).
    samples : int, optional
        Points of the interpolated path (default 400).
    title : str, optional
        The axes' title (default: method, status, cost and t_f).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 6))
    else:
        fig = ax.figure
    pos = np.asarray(solution.positions)
    if pos.shape[1] < 2:
        raise ValueError("trajectory() needs planar positions; use time_histories() for 1-D problems")
    radius = solution.problem.vehicle_radius
    for k, obs in enumerate(solution.problem.obstacles):
        body = _outline(obs, 0.0)
        ax.fill(body[:, 0], body[:, 1], color="0.6", alpha=0.6, label="obstacle" if k == 0 else None)
        grow = obs.get("buffer", 0.0) + radius
        if grow > 0:
            keep_out = _outline(obs, grow)
            ax.plot(keep_out[:, 0], keep_out[:, 1], "--", color="0.4", lw=0.8,
                    label="buffer" if k == 0 else None)
    t = np.linspace(solution.times[0], solution.times[-1], samples)
    states, _ = solution.sample(t)
    ax.plot(states[:, 0], states[:, 1], "-", color="C0", lw=1.5, label=f"{solution.method} (interpolant)")
    ax.plot(pos[:, 0], pos[:, 1], "o", color="C0", ms=3.5, label="nodes")
    extras = solution.extras
    data = extras if isinstance(extras, dict) else {}
    prey = data.get("prey") if isinstance(data, dict) else None
    curve = solution.prey_curve(t)
    if curve is not None:
        ax.plot(curve[:, 0], curve[:, 1], ":", color="C1", label=f"prey (B-spline, degree {solution.degree})")
    elif prey:
        prey = np.asarray(prey)
        ax.plot(prey[:, 0], prey[:, 1], ":", color="C1", label="prey")
    ref = data.get("reference") if isinstance(data, dict) else None
    if ref is not None:
        # A far reference point would squash the figure: draw the line of sight instead.
        view = np.array(ax.get_xlim() + ax.get_ylim())
        ref = np.asarray(ref, dtype=float)
        inside = view[0] <= ref[0] <= view[1] and view[2] <= ref[1] <= view[3]
        if inside:
            ax.plot([ref[0]], [ref[1]], "x", color="C3", ms=8, label="reference point")
        else:
            d = (ref - pos[0]) / np.linalg.norm(ref - pos[0])
            ax.annotate(f"reference point ({ref[0]:.4g}, {ref[1]:.4g})", xy=pos[0] + 0.5 * d, xytext=pos[0] + 1.5 * d,
                        arrowprops=dict(arrowstyle="<-", color="C3"), color="C3", fontsize="small")
    controls = data.get("control_points") if isinstance(data, dict) else None
    if controls:
        cp = np.asarray(controls)
        ax.plot(cp[:, 0], cp[:, 1], "s--", color="C1", ms=4, lw=0.6, label="prey control points")
    ax.plot(pos[0, 0], pos[0, 1], "^", color="C2", ms=9, label="start")
    ax.plot(pos[-1, 0], pos[-1, 1], "*", color="C3", ms=11, label="goal")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(solution.state_names[0])
    ax.set_ylabel(solution.state_names[1])
    ax.set_title(title or f"{solution.method}: {solution.status.value}, J = {solution.cost:.6g}, t_f = {solution.tf:.6g}")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, lw=0.3)
    return fig


def time_histories(solution: Solution, axes: Optional[Sequence[Any]] = None, *, samples: int = 400) -> Any:
    """Every state and control of ``solution`` against time; returns the figure.

    Parameters
    ----------
    solution : Solution
    axes : sequence of matplotlib.axes.Axes, optional
        One per state and control (default: a new figure).
    samples : int, optional
        Points of the interpolated curves (default 400).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    names = list(solution.state_names) + list(solution.control_names)
    if axes is None:
        fig, axes = plt.subplots(len(names), 1, figsize=(7, 1.6 * len(names)), sharex=True, squeeze=False)
        axes = axes[:, 0]
    else:
        fig = axes[0].figure
    t = np.linspace(solution.times[0], solution.times[-1], samples)
    states, controls = solution.sample(t)
    dense = np.hstack((states, controls))
    nodal = np.hstack((np.asarray(solution.states), np.asarray(solution.controls)))
    for k, (ax, name) in enumerate(zip(axes, names)):
        ax.plot(t, dense[:, k], "-", color="C0", lw=1.2)
        ax.plot(solution.times, nodal[:, k], "o", color="C0", ms=3)
        ax.set_ylabel(name)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel("t")
    return fig


def plot(solution: Solution, *, samples: int = 400) -> Any:
    """The trajectory (planar problems) next to the time histories; returns the figure.

    Parameters
    ----------
    solution : Solution
    samples : int, optional
        Points of the interpolated curves (default 400).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    names = list(solution.state_names) + list(solution.control_names)
    planar = np.asarray(solution.positions).shape[1] >= 2
    fig = plt.figure(figsize=(13 if planar else 7, max(5.0, 1.5 * len(names))))
    grid = fig.add_gridspec(len(names), 2 if planar else 1, width_ratios=[1.2, 1] if planar else None)
    if planar:
        trajectory(solution, fig.add_subplot(grid[:, 0]), samples=samples)
    column = 1 if planar else 0
    first = fig.add_subplot(grid[0, column])
    axes = [first] + [fig.add_subplot(grid[k, column], sharex=first) for k in range(1, len(names))]
    time_histories(solution, axes, samples=samples)
    fig.tight_layout()
    return fig


def history(solution: Solution, axes: Optional[Sequence[Any]] = None) -> Any:
    """Sequential VMC's runs: cost against iteration, and NLP / derivative / LP time per run.

    Rejected steps (runs that ended worse, Sec. 9.2) are marked with ``x`` next
    to the run they tried to improve. Returns the figure.

    Parameters
    ----------
    solution : Solution
        A solution of :class:`vmc.Sequential`.
    axes : pair of matplotlib.axes.Axes, optional
        The cost's and the times' axes (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        If ``solution`` has no sequential history.
    """
    h = solution.history
    if h is None:
        raise ValueError("history() needs a sequential VMC solution (method=vmc.Sequential(...))")
    plt = _pyplot()
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    else:
        fig = axes[0].figure
    ax, at = axes[0], axes[1]
    ax.plot(h.iteration, h.cost, "o-", color="C0", label="accepted run")
    first = True
    for k, steps in enumerate(h.rejected_steps):
        costs = [s["cost"] for s in steps if s.get("cost") is not None and np.isfinite(s["cost"])]
        if costs:
            ax.plot([h.iteration[k] + 0.5] * len(costs), costs, "x", color="C3",
                    label="rejected step" if first else None)
            first = False
    ax.set_ylabel("cost J")
    ax.set_title(f"{solution.method}: {len(h) - 1} iterations, stop: {h.stop}")
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize="small")
    bottom = np.zeros(len(h))
    for values, name, color in ((h.nlp_time, "NLP", "C0"), (h.derivative_time, "derivatives", "C1"),
                                (h.lp_time, "LP", "C2")):
        ms = 1e3 * values
        at.bar(h.iteration, ms, bottom=bottom, color=color, label=name)
        bottom = bottom + ms
    at.set_xlabel("iteration (0 = first VMC run)")
    at.set_ylabel("time (ms)")
    at.grid(True, lw=0.3, axis="y")
    at.legend(loc="best", fontsize="small")
    return fig

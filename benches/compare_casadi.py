"""The LGL baseline transcription in CasADi + IPOPT next to vmc's, in one process.

Run from the repository root after `pip install .`:

    pip install casadi            # bench-only dependency
    python benches/compare_casadi.py [--repeat 10] [--nodes 10 15 20 25]

For each problem (Breakwell l = 1/9, robot Cases 1-3) and node count, both
solvers get the same transcription (Sec. 3.4: states and controls at the N + 1
LGL points from `vmc.lgl`, defects D x - (t_f - t0)/2 f(x, u) = 0, boundary
conditions as equalities, bounds as variable bounds, obstacles as squared-distance
inequalities (x - c)^2 + (y - c)^2 >= R^2 at every node, minimum time or
½∫u²) and the same initial guess: vmc first runs its multistart (straight line
and geometric detours) and the winning guess is handed to both solvers for the
timed runs. IPOPT uses MUMPS and its exact Hessian (CasADi's automatic
differentiation), tolerance 1e-8. The table reports both objectives, their
relative difference, iterations, median wall times of a complete solve
(problem construction excluded for both) and the ratio CasADi/vmc.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time

import numpy as np

import vmc

try:
    import casadi as ca
except ImportError as exc:  # pragma: no cover - bench-only dependency
    raise SystemExit("compare_casadi.py needs casadi: pip install casadi") from exc


def polyline_guess(start, goal, waypoints, tf, times):
    """Positions, headings and constant speed along start -> waypoints -> goal over [0, tf]."""
    pts = np.array([start] + [list(w) for w in waypoints] + [goal], dtype=float)
    seg = np.diff(pts, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    total = lengths.sum()
    cum = np.concatenate(([0.0], np.cumsum(lengths)))
    s = times / tf * total
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    frac = (s - cum[k]) / np.maximum(lengths[k], 1e-300)
    pos = pts[k] + seg[k] * frac[:, None]
    heading = np.arctan2(seg[k, 1], seg[k, 0])
    return pos, heading, total / tf


class CasadiRobot:
    """Robot Cases 1-3 (unicycle, minimum time) on the LGL baseline transcription."""

    def __init__(self, problem: vmc.Problem, nodes: int):
        d = problem.to_dict()
        self.start = d["initial"]["position"]
        self.theta0 = d["initial"]["heading"]
        self.goal = d["final"]["position"]
        self.tf_guess = d["final_time"]["free"]["guess"]
        v_max = d["control_bounds"][0]["upper"]
        w_max = d["control_bounds"][1]["upper"]
        tau, _, dmat = vmc.lgl(nodes - 1)
        self.tau = tau
        n = nodes
        x = ca.SX.sym("x", n)
        y = ca.SX.sym("y", n)
        th = ca.SX.sym("th", n)
        v = ca.SX.sym("v", n)
        w = ca.SX.sym("w", n)
        tf = ca.SX.sym("tf")
        D = ca.DM(dmat)
        half = tf / 2
        g = [D @ x - half * v * ca.cos(th), D @ y - half * v * ca.sin(th), D @ th - half * w,
             ca.vertcat(x[0] - self.start[0], y[0] - self.start[1], th[0] - self.theta0,
                        x[-1] - self.goal[0], y[-1] - self.goal[1])]
        lbg = [0.0] * (3 * n + 5)
        ubg = [0.0] * (3 * n + 5)
        for o in d["obstacles"]["obstacles"]:
            (cx, cy), r = o["center"], o["radius"] + o.get("buffer", 0.0)
            g.append((x - cx) ** 2 + (y - cy) ** 2)
            lbg += [r * r] * n
            ubg += [ca.inf] * n
        z = ca.vertcat(x, y, th, v, w, tf)
        self.lbx = [-ca.inf] * (3 * n) + [-v_max] * n + [-w_max] * n + [0.0]
        self.ubx = [ca.inf] * (3 * n) + [v_max] * n + [w_max] * n + [ca.inf]
        self.lbg, self.ubg, self.n = lbg, ubg, n
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-8,
                "ipopt.max_iter": 3000}
        self.solver = ca.nlpsol("robot", "ipopt", {"x": z, "f": tf, "g": ca.vertcat(*g)}, opts)

    def x0(self, waypoints):
        times = (self.tau + 1) / 2 * self.tf_guess
        pos, heading, speed = polyline_guess(self.start, self.goal, waypoints, self.tf_guess, times)
        n = self.n
        return np.concatenate((pos[:, 0], pos[:, 1], heading, np.full(n, speed), np.zeros(n), [self.tf_guess]))

    def solve(self, x0):
        sol = self.solver(x0=x0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        st = self.solver.stats()
        return st["success"], float(sol["f"]), st["iter_count"]


class CasadiBreakwell:
    """Breakwell (x'' = u, ½∫u², x <= l, t_f = 1) on the LGL baseline transcription."""

    def __init__(self, l: float, nodes: int):
        tau, wts, dmat = vmc.lgl(nodes - 1)
        n = nodes
        x = ca.SX.sym("x", n)
        v = ca.SX.sym("v", n)
        u = ca.SX.sym("u", n)
        D = ca.DM(dmat)
        half = 0.5  # (t_f - t0)/2 with t_f = 1
        f = half * ca.dot(ca.DM(wts), 0.5 * u**2)
        g = ca.vertcat(D @ x - half * v, D @ v - half * u, x[0], v[0] - 1.0, x[-1], v[-1] + 1.0)
        self.lbx = [-ca.inf] * n + [-ca.inf] * (2 * n)
        self.ubx = [l] * n + [ca.inf] * (2 * n)
        self.lbg = self.ubg = [0.0] * (2 * n + 4)
        self.times = (tau + 1) / 2
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-8}
        self.solver = ca.nlpsol("breakwell", "ipopt", {"x": ca.vertcat(x, v, u), "f": f, "g": g}, opts)

    def x0(self, _waypoints):
        t = self.times
        return np.concatenate((np.zeros_like(t), 1.0 - 2.0 * t, np.full_like(t, -2.0)))  # straight x(0)=x(1)=0

    def solve(self, x0):
        sol = self.solver(x0=x0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        st = self.solver.stats()
        return st["success"], float(sol["f"]), st["iter_count"]


def median(fn, repeat):
    out, times = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--nodes", type=int, nargs="+", default=[10, 15, 20, 25])
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; python {platform.python_version()}, "
          f"vmc {vmc.__version__}, casadi {ca.__version__} (IPOPT, MUMPS)")
    print(f"median of {args.repeat} solves; nodes = LGL points N + 1\n")
    print("| problem | nodes | J CasADi+IPOPT | J vmc baseline | rel. diff | it IPOPT | it vmc "
          "| t IPOPT | t vmc | IPOPT/vmc |")
    print("|" + "---|" * 10)
    problems = [("breakwell 1/9", lambda: vmc.scenarios.breakwell(1 / 9), lambda n: CasadiBreakwell(1 / 9, n))]
    problems += [(f"robot {c}", (lambda c=c: vmc.scenarios.robot(c)),
                  (lambda n, c=c: CasadiRobot(vmc.scenarios.robot(c), n))) for c in (1, 2, 3)]
    for name, make, make_casadi in problems:
        problem = make()
        for nodes in args.nodes:
            # The guess: vmc's multistart winner (the straight line for Breakwell).
            best = vmc.solve(problem, vmc.Baseline(), nodes, multistart=4 if problem.obstacles else 0)
            guess = None
            waypoints = []
            if best.attempts:
                winner = min((a for a in best.attempts if a["feasible"]), key=lambda a: a["cost"], default=None)
                if winner is not None and isinstance(winner["guess"], dict) and "waypoints" in winner["guess"]:
                    guess = winner["guess"]
                    waypoints = guess["waypoints"]
            ours, t_ours = median(lambda: vmc.solve(problem, vmc.Baseline(), nodes, guess=guess), args.repeat)
            cas = make_casadi(nodes)
            x0 = cas.x0(waypoints)
            (ok, f_cas, it_cas), t_cas = median(lambda: cas.solve(x0), args.repeat)
            diff = abs(f_cas - ours.cost) / max(1.0, abs(f_cas))
            flag = "" if ok and ours.success else " (not both converged)"
            print(f"| {name} | {nodes} | {f_cas:.6f} | {ours.cost:.6f} | {diff:.1e}{flag} | {it_cas} "
                  f"| {ours.stats['iterations']} | {t_cas * 1e3:.2f} ms | {t_ours * 1e3:.2f} ms "
                  f"| {t_cas / t_ours:.2f} |")


if __name__ == "__main__":
    main()

"""The headline figures: what a user gets from the public API with the defaults, next to CasADi + IPOPT.

Run from the repository root after `pip install .`:

    pip install casadi            # bench-only dependency
    python benches/headline.py [--repeat 11] [--nodes 25]

For each problem (robot Cases 1-3, Breakwell l = 1/9, Snell's river) every
method is called as a new user calls it: `vmc.solve(problem, method, nodes)`
with no guess and no options, so the time includes the route search, the
guess, the solve and the dense check. Methods: `vmc.Baseline()`, `vmc.Vmc()`,
`vmc.Bvmc()` with their defaults.

The peer, CasADi + IPOPT (MUMPS, exact Hessian, tol 1e-8) on the same LGL
baseline transcription (`compare_casadi.CasadiBaseline`), gets the same
information twice over: from the straight line between the ends (what a user
of IPOPT starts from) and from our default guess, the best route (the NLP
point of a zero-iteration baseline solve). Its time is the solve alone
(the NLP built beforehand), so the ratios favour it.

"valid" is `Solution.success`: converged and clear between the nodes on the
dense check; `ViolatedBetweenNodes` converged at the nodes but cuts into an
obstacle between them beyond the tolerance. "J vs IPOPT" compares with
IPOPT's objective from the best route (a different transcription's
optimum for VMC and BVMC, which optimize over a subspace: a few per cent
above is their price). Times are medians in milliseconds.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

import vmc

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare_casadi import CasadiBaseline, ca  # noqa: E402  (bench-only dependency, same folder)


def median_time(fn, repeat):
    out, times = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def straight_line_x0(cas: CasadiBaseline, problem: vmc.Problem, nodes: int):
    """The straight line between the ends at the t_f guess: states interpolated, controls zero."""
    start = vmc.solve(problem, vmc.Baseline(), nodes, guess="straight_line", options={"sqp": {"max_iter": 0}})
    return cas.x0(start)


def problems():
    out = {f"robot {c}": vmc.scenarios.robot(c) for c in (1, 2, 3)}
    out["Breakwell"] = vmc.scenarios.breakwell(1 / 9)
    out["Snell"] = vmc.scenarios.snell()
    return out


def methods():
    return {"Baseline": vmc.Baseline(), "VMC": vmc.Vmc(), "BVMC": vmc.Bvmc()}


def status(sol):
    return "valid" if sol.success else str(sol.status)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=11)
    ap.add_argument("--nodes", type=int, default=25)
    args = ap.parse_args()
    nodes = args.nodes
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}; "
          f"python {platform.python_version()}, vmc {vmc.__version__}, casadi {ca.__version__}; "
          f"{nodes} nodes, median of {args.repeat}\n")
    print("| problem | method | defaults: status | J | J vs IPOPT | ms | IPOPT from the straight line: "
          "status, J, ms | IPOPT from the best route: J, ms | speed-up vs IPOPT (straight / route) |")
    print("|" + "---|" * 9)
    for name, problem in problems().items():
        cas = CasadiBaseline(problem, nodes)
        route = vmc.solve(problem, vmc.Baseline(), nodes, options={"sqp": {"max_iter": 0}})
        x_route = cas.x0(route)
        try:
            x_line = straight_line_x0(cas, problem, nodes)
        except (ValueError, RuntimeError):
            x_line = None
        (ok_r, f_r, _, _, _), t_r = median_time(lambda: cas.solve(x_route), args.repeat)
        if x_line is not None:
            (ok_l, f_l, _, _, _), t_l = median_time(lambda: cas.solve(x_line), args.repeat)
            line = f"{'converged' if ok_l else 'failed'}, {f_l:.4f}, {t_l * 1e3:.1f}"
        else:
            ok_l, t_l, line = False, None, "–"
        for mname, method in methods().items():
            try:
                sol, t = median_time(lambda: vmc.solve(problem, method, nodes), args.repeat)
            except (ValueError, RuntimeError) as exc:
                print(f"| {name} | {mname} | not offered: {exc} | | | | | | |")
                continue
            gap = f"{100 * (sol.cost / f_r - 1):+.2f} %" if ok_r and np.isfinite(sol.cost) else "–"
            up_l = f"{t_l / t:.1f}×" if t_l is not None and ok_l else "–"
            up_r = f"{t_r / t:.1f}×" if ok_r else "–"
            print(f"| {name} | {mname} | {status(sol)} | {sol.cost:.4f} | {gap} | {t * 1e3:.1f} | {line} | "
                  f"{f_r:.4f}{'' if ok_r else ' (failed)'}, {t_r * 1e3:.1f} | {up_l} / {up_r} |", flush=True)


if __name__ == "__main__":
    main()

"""Robot Case 3 at growing node counts: vmc's baseline and BVMC next to CasADi + IPOPT, one run.

Run from the repository root (needs `pip install casadi` and the `vmc` package for the
transcription's description and starting point):

    cargo build --release --example robot_nodes
    python benches/robot_nodes.py [--nodes 25 50 100 200 400] [--repeat 3] [--max-time 120]

vmc's side is `examples/robot_nodes.rs` (release build, run here as a subprocess): the route is
the multistart's winner at 25 nodes (straight line and the geometric detours), and every node
count is one solve of the baseline and of BVMC (cubic, 4 control points, reference [130, -120])
from its waypoints. IPOPT gets the same transcription (`compare_casadi.py`'s `CasadiBaseline`)
from vmc's starting iterate for the same waypoints. Times are medians of `--repeat` solves for
IPOPT and one solve for vmc (whose solves repeat to within a few percent); the growth exponent
of a column is the slope of log time over log nodes between consecutive rows.
"""

from __future__ import annotations

import argparse
import ast
import math
import os
import platform
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))

import compare_casadi as cc  # noqa: E402  (CasADi's transcription of the baseline)
import vmc  # noqa: E402

BINARY = os.path.join("target", "release", "examples", "robot_nodes")


def ours(nodes, max_time):
    """Route and {(method, nodes): row} from the Rust example."""
    binary = os.environ.get("ROBOT_NODES_BIN", BINARY)
    out = subprocess.run([binary, "--nodes", *map(str, nodes), "--max-time", str(max_time)],
                         check=True, capture_output=True, text=True).stdout
    route, rows = None, {}
    for line in out.splitlines():
        if line.startswith("route: Waypoints("):
            route = ast.literal_eval(line[len("route: Waypoints("):-1])
        elif line.startswith("| baseline") or line.startswith("| bvmc"):
            c = [x.strip() for x in line.strip("|").split("|")]
            rows[(c[0], int(c[1]))] = {"tf": float(c[2]), "status": c[3], "it": int(c[4]),
                                       "clarabel": int(c[6]), "ms": float(c[8])}
    return route, rows


def slope(t1, t0, n1, n0):
    if t0 is None or t1 is None:
        return "–"
    return f"{math.log(t1 / t0) / math.log(n1 / n0):.2f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--nodes", type=int, nargs="+", default=[25, 50, 100, 200, 400])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--max-time", type=float, default=120.0)
    args = ap.parse_args()
    import casadi as ca

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}; "
          f"python {platform.python_version()}, casadi {ca.__version__} (IPOPT, MUMPS)")
    route, rows = ours(args.nodes, args.max_time)
    print(f"route (winner at 25 nodes): {route}\n")
    problem = vmc.scenarios.robot(3)
    guess = {"waypoints": [list(p) for p in route]}
    print("| nodes | t_f IPOPT | t_f base | t_f BVMC | it IPOPT / base / BVMC | ms IPOPT | ms base "
          "| ms BVMC | base / IPOPT | IPOPT / BVMC | exp. IPOPT / base / BVMC |")
    print("|" + "---|" * 11)
    prev = None
    for nodes in args.nodes:
        start = vmc.solve(problem, vmc.Baseline(), nodes, guess=guess, options={"sqp": {"max_iter": 0}})
        cas = cc.CasadiBaseline(problem, nodes)
        x0 = cas.x0(start)
        (ok, f_cas, it_cas, _, tf_cas), t_cas = cc.median(lambda: cas.solve(x0), args.repeat)
        b, v = rows[("baseline", nodes)], rows[("bvmc", nodes)]
        t_b, t_v = b["ms"] / 1e3, v["ms"] / 1e3

        def tag(r):
            return "" if r["status"] in ("Solved", "SolvedAcceptable") else f" ({r['status']})"

        exps = "–"
        if prev is not None:
            n0, c0, b0, v0 = prev
            exps = " / ".join((slope(t_cas, c0, nodes, n0), slope(t_b, b0, nodes, n0), slope(t_v, v0, nodes, n0)))
        print(f"| {nodes} | {tf_cas:.6f}{'' if ok else ' (not converged)'} | {b['tf']:.6f}{tag(b)} "
              f"| {v['tf']:.6f}{tag(v)} | {it_cas} / {b['it']} / {v['it']} | {t_cas * 1e3:.1f} "
              f"| {b['ms']:.1f} | {v['ms']:.1f} | {t_b / t_cas:.2f} | {t_cas / t_v:.2f} | {exps} |",
              flush=True)
        prev = (nodes, t_cas, t_b, t_v)


if __name__ == "__main__":
    main()

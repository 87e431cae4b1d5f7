"""The Hock–Schittkowski collection through vmc.minimize, SciPy's SLSQP and IPOPT.

Run from the repository root after `pip install .` (or `maturin develop`):

    pip install scipy casadi      # bench-only dependencies
    python benches/compare_hs_collection.py [--solvers vmc,slsqp,ipopt] [--only hs013,hs054] [--multistart 8]

Every solver starts from the standard point of Hock & Schittkowski (1981).
vmc and SLSQP get the functions only (finite-difference derivatives, as a
user without gradients calls them); IPOPT gets CasADi's automatic derivatives
of the same expressions and its exact Hessian. A problem counts as solved
when the result is feasible to 1e-6 and its objective is within 1e-5
(relative to max(1, |f*|)) of the published optimum, whatever the solver's
own status says; a claimed success away from the optimum is listed apart.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "python"))
import hs_collection  # noqa: E402
from hs_collection import PROBLEMS, reached, violation  # noqa: E402


MULTISTART = None


def run_vmc(p, options):
    import vmc

    r = vmc.minimize(p.fun, p.x0, bounds=p.bounds, constraints=p.constraints(), options=options,
                     multistart=MULTISTART, seed=0 if MULTISTART else None)
    return dict(ok=bool(r.success), x=np.asarray(r.x), f=float(r.fun), it=r.nit, status=str(r.status))


def run_slsqp(p, options):
    from scipy.optimize import minimize

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = minimize(p.fun, p.x0, bounds=p.bounds, constraints=p.constraints(), method="SLSQP",
                     options={"ftol": 1e-10, "maxiter": 500})
    return dict(ok=bool(r.success), x=np.asarray(r.x), f=float(r.fun), it=r.nit, status=str(r.status))


class _Symbolic:
    """`hs_collection.M` on CasADi symbols."""

    def __init__(self, ca):
        self.exp, self.log, self.sin, self.cos, self.sqrt, self.erf = ca.exp, ca.log, ca.sin, ca.cos, ca.sqrt, ca.erf


def run_ipopt(p, options):
    import casadi as ca

    n = len(p.x0)
    x = ca.SX.sym("x", n)
    saved = hs_collection.M
    hs_collection.M = _Symbolic(ca)
    try:
        f = p.fun(x)
        g, lbg, ubg = [], [], []
        for fun, lo in ((p.eq, 0.0), (p.ineq, ca.inf)):
            if fun is not None:
                vals = fun(x)
                g += vals
                lbg += [0.0] * len(vals)
                ubg += [0.0 if lo == 0.0 else ca.inf] * len(vals)
    finally:
        hs_collection.M = saved
    lbx = [-ca.inf if b[0] is None else b[0] for b in (p.bounds or [(None, None)] * n)]
    ubx = [ca.inf if b[1] is None else b[1] for b in (p.bounds or [(None, None)] * n)]
    nlp = {"x": x, "f": f, "g": ca.vertcat(*g) if g else ca.SX(0, 1)}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-8, "ipopt.sb": "yes"}
    solver = ca.nlpsol("s", "ipopt", nlp, opts)
    sol = solver(x0=p.x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    st = solver.stats()
    return dict(ok=bool(st["success"]), x=np.asarray(sol["x"]).ravel(), f=float(sol["f"]), it=st["iter_count"],
                status=st["return_status"])


RUNNERS = {"vmc": run_vmc, "slsqp": run_slsqp, "ipopt": run_ipopt}


def solve_all(solver, names, options=None):
    """`{name: row}` for one solver; a row has ok, f, it, status, solved, violation, ms."""
    rows = {}
    for name in names:
        p = PROBLEMS[name]
        t = time.perf_counter()
        try:
            r = RUNNERS[solver](p, options)
        except Exception as exc:  # a solver that raises has not solved the problem
            r = dict(ok=False, x=np.asarray(p.x0), f=math.nan, it=0, status=f"raised {type(exc).__name__}: {exc}")
        r["ms"] = 1e3 * (time.perf_counter() - t)
        r["solved"] = reached(p, list(r["x"]), r["f"])
        try:
            r["violation"] = violation(p, list(r["x"]))
        except (ValueError, OverflowError, ZeroDivisionError):
            r["violation"] = math.nan
        rows[name] = r
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--solvers", default="vmc,slsqp,ipopt", help="comma-separated: vmc, slsqp, ipopt")
    ap.add_argument("--only", default="", help="comma-separated problem names (default: all)")
    ap.add_argument("--details", action="store_true", help="one line per problem and solver")
    ap.add_argument("--multistart", type=int, default=None, help="vmc: multistart=K (seed 0)")
    args = ap.parse_args()
    global MULTISTART
    MULTISTART = args.multistart
    names = [s for s in args.only.split(",") if s] or sorted(PROBLEMS)
    solvers = [s for s in args.solvers.split(",") if s]
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}; "
          f"python {platform.python_version()}, numpy {np.__version__}")
    print(f"{len(names)} problems\n")
    results = {s: solve_all(s, names) for s in solvers}
    if args.details:
        for name in names:
            for s in solvers:
                r = results[s][name]
                print(f"{name} {s:<6} {'SOLVED' if r['solved'] else 'failed':<6} f={r['f']:.10g} "
                      f"f*={PROBLEMS[name].fstar:.10g} viol={r['violation']:.1e} it={r['it']} "
                      f"{r['ms']:.1f} ms {r['status']}")
        print()
    print("| solver | solved | reported success | success away from the optimum | total time (s) | median ms |")
    print("|---|---|---|---|---|---|")
    for s in solvers:
        rows = results[s].values()
        solved = sum(r["solved"] for r in rows)
        claimed = sum(r["ok"] for r in rows)
        false_ok = sum(r["ok"] and not r["solved"] for r in rows)
        ms = sorted(r["ms"] for r in rows)
        print(f"| {s} | {solved}/{len(names)} | {claimed} | {false_ok} | {sum(ms) / 1e3:.2f} | "
              f"{ms[len(ms) // 2]:.1f} |")
    for s in solvers:
        failed = [f"{n} ({r['status']})" for n, r in results[s].items() if not r["solved"]]
        print(f"\n{s} not solved ({len(failed)}): " + ", ".join(failed))


if __name__ == "__main__":
    main()

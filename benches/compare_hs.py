"""Hock–Schittkowski problems through vmc.minimize, SciPy's SLSQP and IPOPT (CasADi).

Run from the repository root after `pip install .`:

    pip install casadi scipy     # bench-only dependencies
    python benches/compare_hs.py [--repeat 30]

Every solver starts from the standard point of Hock & Schittkowski (1981) with
exact first derivatives (vmc and SLSQP get the hand-written gradients and
Jacobians of tests/python/hs_problems.py; IPOPT gets CasADi's automatic
derivatives of the same expressions, and its own exact Hessian). The table
reports success, the objective reached, its relative error to the published
optimum, iterations and the median wall time of a complete solve (Python
overhead included for all three, so the figures compare what a Python user
sees).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "python"))
from hs_problems import PROBLEMS  # noqa: E402

import vmc  # noqa: E402
from scipy.optimize import minimize as scipy_minimize  # noqa: E402

try:
    import casadi as ca

    ca.GlobalOptions.setNumpyMode(-1)  # the definitions call numpy on symbols by design
except ImportError:  # pragma: no cover - bench-only dependency
    ca = None
except AttributeError:  # older CasADi without numpy modes
    pass


def median_time(run, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def run_vmc(p):
    r = vmc.minimize(p["fun"], p["x0"], jac=p["jac"], bounds=p["bounds"], constraints=p["constraints"])
    return r.success, r.fun, r.nit


def run_slsqp(p):
    r = scipy_minimize(p["fun"], p["x0"], jac=p["jac"], bounds=p["bounds"], constraints=p["constraints"],
                       method="SLSQP", options={"ftol": 1e-10, "maxiter": 500})
    return r.success, r.fun, r.nit


class CasadiMath:
    """The subset of `math` used by the problem definitions, on CasADi symbols."""

    log = staticmethod(ca.log) if ca else None
    sqrt = staticmethod(ca.sqrt) if ca else None


def build_ipopt(p):
    n = p["x0"].size
    x = ca.SX.sym("x", n)
    # The definitions index x[i] and use **, numpy and math.log; swap `math` for
    # CasADi's functions so the same expressions build a symbolic graph.
    import hs_problems

    saved = hs_problems.math
    hs_problems.math = CasadiMath
    try:
        f = p["fun"](x)
        g, lbg, ubg = [], [], []
        for c in p["constraints"]:
            val = c["fun"](x)
            if isinstance(val, np.ndarray):  # the vector-valued definitions build object arrays
                val = ca.vertcat(*val.tolist())
            m = val.shape[0]
            g.append(val)
            lbg += [0.0] * m
            ubg += [0.0 if c["type"] == "eq" else ca.inf] * m
    finally:
        hs_problems.math = saved
    lbx = [-ca.inf] * n
    ubx = [ca.inf] * n
    if p["bounds"]:
        for i, (lo, hi) in enumerate(p["bounds"]):
            lbx[i] = -ca.inf if lo is None else lo
            ubx[i] = ca.inf if hi is None else hi
    nlp = {"x": x, "f": f, "g": ca.vertcat(*g)}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-8, "ipopt.sb": "yes"}
    solver = ca.nlpsol("s", "ipopt", nlp, opts)
    return solver, dict(x0=p["x0"], lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)


def run_ipopt(solver, args):
    sol = solver(**args)
    stats = solver.stats()
    return stats["success"], float(sol["f"]), stats["iter_count"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.processor() or platform.platform()}")
    print(f"python {platform.python_version()}, vmc {vmc.__version__}, numpy {np.__version__}, "
          f"casadi {ca.__version__ if ca else 'not installed'}")
    print(f"median of {args.repeat} solves per cell\n")
    header = f"| problem | f* | {'solver':<7} | ok | f reached | rel. error | iter | median time |"
    print(header)
    print("|" + "|".join("---" for _ in range(8)) + "|")
    ratios = []
    for name in sorted(PROBLEMS):
        p = PROBLEMS[name]
        rows = []
        (ok, f, it), t = median_time(lambda: run_vmc(p), args.repeat)
        rows.append(("vmc", ok, f, it, t))
        t_vmc = t
        (ok, f, it), t = median_time(lambda: run_slsqp(p), args.repeat)
        rows.append(("SLSQP", ok, f, it, t))
        if ca is not None:
            solver, sargs = build_ipopt(p)
            (ok, f, it), t = median_time(lambda: run_ipopt(solver, sargs), args.repeat)
            rows.append(("IPOPT", ok, f, it, t))
            ratios.append(t / t_vmc)
        for solver_name, ok, f, it, t in rows:
            err = abs(f - p["fstar"]) / max(1.0, abs(p["fstar"]))
            print(f"| {name} | {p['fstar']:.6g} | {solver_name:<7} | {'yes' if ok else 'no'} | {f:.10g} | "
                  f"{err:.1e} | {it} | {t * 1e3:.3f} ms |")
    if ratios:
        print(f"\nIPOPT time / vmc time: median {statistics.median(ratios):.2f}, "
              f"min {min(ratios):.2f}, max {max(ratios):.2f}")


if __name__ == "__main__":
    main()

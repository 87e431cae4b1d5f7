"""A Monte-Carlo study of the methods on seeded random obstacle fields.

Run from the repository root after `pip install .` (matplotlib for the figure):

    python benches/montecarlo.py [--fields 1000] [--nodes 25] [--obstacles 5] [--guess route]
                                 [--table target/montecarlo.csv] [--figure benches/montecarlo.png]

Each field is `vmc.scenarios.random_field(seed)` for seeds 0, 1, ...: the
minimum-time unicycle robot of Sec. 8.2 from [1, 1] to [9, 9] among circles,
one of them blocking the straight line, a corridor kept clear so that every
field is feasible. Every field is solved by the LGL baseline, polynomial VMC
(the reference point [130, -120], the dissertation's for Case 1) and BVMC
(degree 3, 4 control points, reference [130, -120]) at the same node count,
as a user calls them: with the defaults (the shortest route around the
obstacles as the guess, obstacle rows where a path cuts between the nodes),
no multistart, by `vmc.solve_many` on every core. `--guess straight_line`
starts every solve from the straight line instead (the study's first run).

Reported per method:

- success: the solver's status is Solved or SolvedAcceptable;
- between-node penetration of the successful solves: the deepest obstacle
  penetration the dense check (>= 1000 samples along the interpolated path)
  finds, median, 90th percentile and worst, and the share of solves within
  1 cm (the obstacle constraints hold at the nodes only);
- the cost (minimum time t_f) relative to the baseline's on the fields both
  solved (median, 90th percentile, the share within 1 %, and the histogram);
- solve time (median, 90th percentile, max; the histogram);
- the deepest between-node penetration among the successful solves.
"""

from __future__ import annotations

import argparse
import csv
import time
from typing import Dict, List

import numpy as np

import vmc

METHODS = {
    "baseline": vmc.Baseline(),
    "vmc": vmc.Vmc(reference=vmc.scenarios.ROBOT_VMC_REFERENCE[1]),
    "bvmc": vmc.Bvmc(reference=vmc.scenarios.ROBOT_BVMC_REFERENCE),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fields", type=int, default=1000)
    parser.add_argument("--nodes", type=int, default=25)
    parser.add_argument("--obstacles", type=int, default=5)
    parser.add_argument("--guess", choices=("route", "straight_line"), default="route",
                        help="the guess of every solve (default: the library's, the route)")
    parser.add_argument("--table", default="target/montecarlo.csv")
    parser.add_argument("--figure", default="benches/montecarlo.png")
    parser.add_argument("--from-table", action="store_true",
                        help="report the existing --table instead of solving again")
    args = parser.parse_args()
    if args.from_table:
        with open(args.table, newline="") as f:
            rows = [dict(r, seed=int(r["seed"]), success=r["success"] == "True") for r in csv.DictReader(f)]
        args.fields = len(rows) // len(METHODS)
        report(rows, args)
        return

    problems = [vmc.scenarios.random_field(seed, obstacles=args.obstacles) for seed in range(args.fields)]
    rows: List[Dict[str, object]] = []
    results: Dict[str, list] = {}
    for name, method in METHODS.items():
        t = time.perf_counter()
        results[name] = vmc.solve_many(problems, method, args.nodes, guess=args.guess, progress=False)
        print(f"{name}: {len(problems)} fields in {time.perf_counter() - t:.1f} s")
    for seed in range(args.fields):
        for name in METHODS:
            s = results[name][seed]
            if isinstance(s, BaseException):
                rows.append(dict(seed=seed, method=name, status="Error", success=False, cost=np.nan,
                                 wall_time=np.nan, iterations=0, max_penetration=np.nan))
                continue
            rows.append(dict(seed=seed, method=name, status=s.status.value, success=bool(s.success),
                             cost=s.cost, wall_time=s.stats["wall_time"], iterations=s.stats["iterations"],
                             max_penetration=s.max_penetration))
    if args.table:
        with open(args.table, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    report(rows, args)


def report(rows: List[Dict[str, object]], args: argparse.Namespace) -> None:
    """The table (markdown) and the figure of the study's rows."""

    def column(name: str, key: str) -> np.ndarray:
        return np.array([r[key] for r in rows if r["method"] == name], dtype=float)

    base_ok = column("baseline", "success").astype(bool)
    base_cost = column("baseline", "cost")
    guess = getattr(args, "guess", "route").replace("_", " ")
    print(f"\n{args.fields} random fields ({args.obstacles} circles), {args.nodes} nodes, {guess} guess\n")
    print("| method | success | cost / baseline: median | p90 | within 1 % | "
          "time (ms): median | p90 | max | penetration (mm): median | p90 | worst | within 1 cm |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    ratios: Dict[str, np.ndarray] = {}
    times: Dict[str, np.ndarray] = {}
    for name in METHODS:
        ok = column(name, "success").astype(bool)
        pen = 1e3 * column(name, "max_penetration")[ok]
        both = ok & base_ok
        ratio = column(name, "cost")[both] / base_cost[both]
        ratios[name] = ratio
        wall = 1e3 * column(name, "wall_time")
        times[name] = wall[np.isfinite(wall)]
        print(f"| {name} | {100 * ok.mean():.1f} % | "
              f"{np.median(ratio):.4f} | {np.percentile(ratio, 90):.4f} | {100 * np.mean(ratio <= 1.01):.1f} % | "
              f"{np.median(times[name]):.1f} | {np.percentile(times[name], 90):.1f} | {times[name].max():.0f} | "
              f"{np.median(pen):.1f} | {np.percentile(pen, 90):.1f} | {pen.max():.0f} | "
              f"{100 * np.mean(pen <= 10.0):.1f} % |")

    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
        for name in ("vmc", "bvmc"):
            a.hist(np.clip(ratios[name], 0.98, 1.10), bins=np.linspace(0.98, 1.10, 61), histtype="step",
                   label=name)
        a.set_yscale("log")
        a.set_xlabel("cost / baseline cost (fields both solved; the ends gather the rest)")
        a.set_ylabel("fields")
        a.legend()
        edges = np.logspace(np.log10(max(0.1, min(t.min() for t in times.values()))),
                            np.log10(max(t.max() for t in times.values())), 50)
        for name in METHODS:
            b.hist(times[name], bins=edges, histtype="step", label=name)
        b.set_xscale("log")
        b.set_xlabel("solve time (ms)")
        b.legend()
        fig.suptitle(f"{args.fields} random fields, {args.nodes} nodes")
        fig.tight_layout()
        fig.savefig(args.figure, dpi=110)
        print(f"\nfigure {args.figure}")


if __name__ == "__main__":
    main()

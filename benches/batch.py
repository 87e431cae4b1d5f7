"""Throughput of many solves: one at a time, vmc.solve_many, and Dask.

Run from the repository root after `pip install ".[distributed]"`:

    python benches/batch.py [--problems 200] [--dask-problems 1000] [--nodes 25] [--repeat 3]

The problems are the robot of Sec. 8.2 among seeded random circles
(`vmc.scenarios.random_field(seed)`, seeds 0, 1, ...), solved by BVMC (degree
3, 4 control points, the reference point [130, -120] of Sec. 8.2) from the
straight line. Three measurements:

1. `--problems` problems: a Python loop of `vmc.solve` (serial), then
   `vmc.solve_many(workers=1)` and `vmc.solve_many(workers=2)`; the speed-up
   is serial time / solve_many time. The batch's results are checked equal to
   the loop's (status, cost to the bit, iterations).
2. `--dask-problems` problems: `vmc.solve_many` on every core against
   `vmc.distributed.solve_many` on a `LocalCluster` of 2 worker processes x
   1 thread, started (and warmed up on a few problems) before the clock
   starts; their results are checked equal too.

CPU time is this process's (every thread), in the best run. Each figure is
the best of `--repeat` runs (the machine is shared; the best is
the least disturbed). Throughput is solves per second of wall time.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Callable, List

import vmc


def best_of(repeat: int, run: Callable[[], List[vmc.Solution]]) -> "tuple[float, float, List[vmc.Solution]]":
    """The best wall time of `repeat` runs, the CPU time of this process (all threads) in that run, the results."""
    best, cpu, out = float("inf"), float("nan"), []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = run()
        wall = time.perf_counter() - t
        if wall < best:
            best, cpu = wall, time.process_time() - c
    return best, cpu, out


def check_equal(a: List[vmc.Solution], b: List[vmc.Solution], what: str) -> None:
    for i, (x, y) in enumerate(zip(a, b)):
        if isinstance(x, BaseException) or isinstance(y, BaseException):
            assert type(x) is type(y), f"{what}: item {i}: {x!r} vs {y!r}"
            continue
        assert (x.status, x.cost, x.stats["iterations"]) == (y.status, y.cost, y.stats["iterations"]), \
            f"{what}: item {i} differs"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--problems", type=int, default=200)
    parser.add_argument("--dask-problems", type=int, default=1000)
    parser.add_argument("--nodes", type=int, default=25)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    method = vmc.Bvmc(reference=vmc.scenarios.ROBOT_BVMC_REFERENCE)
    cores = os.cpu_count()
    print(f"BVMC at {args.nodes} nodes on random fields; {cores} cores; best of {args.repeat}")

    problems = [vmc.scenarios.random_field(seed) for seed in range(args.problems)]
    serial_t, serial_c, serial = best_of(args.repeat, lambda: [vmc.solve(p, method, args.nodes) for p in problems])
    one_t, one_c, one = best_of(args.repeat, lambda: vmc.solve_many(problems, method, args.nodes, workers=1,
                                                              progress=False))
    two_t, two_c, two = best_of(args.repeat, lambda: vmc.solve_many(problems, method, args.nodes, workers=2,
                                                              progress=False))
    check_equal(serial, one, "workers=1")
    check_equal(serial, two, "workers=2")
    ok = sum(1 for s in serial if s.success)
    n = len(problems)
    print(f"\n{n} problems ({ok} solved)")
    print("| run | wall time (s) | CPU time (s) | solves/s | speed-up vs serial |")
    print("|---|---:|---:|---:|---:|")
    for name, t, c in [("serial loop of vmc.solve", serial_t, serial_c),
                       ("vmc.solve_many, workers=1", one_t, one_c), ("vmc.solve_many, workers=2", two_t, two_c)]:
        print(f"| {name} | {t:.2f} | {c:.2f} | {n / t:.1f} | {serial_t / t:.2f}x |")

    if args.dask_problems <= 0:
        return
    import distributed
    from vmc.distributed import solve_many as dask_solve_many

    problems = [vmc.scenarios.random_field(seed) for seed in range(args.dask_problems)]
    n = len(problems)
    many_t, _, many = best_of(args.repeat, lambda: vmc.solve_many(problems, method, args.nodes, progress=False))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as cluster, distributed.Client(cluster) as client:
        dask_solve_many(problems[:8], method, args.nodes, client=client, progress=False)  # warm-up
        dask_t, _, remote = best_of(args.repeat, lambda: dask_solve_many(
            problems, method, args.nodes, client=client, progress=False))
    check_equal(many, remote, "dask")
    print(f"\n{n} problems ({sum(1 for s in many if s.success)} solved)")
    print("| run | wall time (s) | solves/s | throughput vs solve_many |")
    print("|---|---:|---:|---:|")
    for name, t in [("vmc.solve_many, 2 threads", many_t),
                    ("vmc.distributed.solve_many, LocalCluster 2 workers x 1 thread", dask_t)]:
        print(f"| {name} | {t:.2f} | {n / t:.1f} | {many_t / t:.2f} |")


if __name__ == "__main__":
    main()

"""The ``vmc`` command line.

    vmc solve robot --case 3 --method baseline --nodes 25 --plot robot.png
    vmc solve robot --case 1 --method sequential --iterations 10
    vmc solve robot --case 3 --method bvmc
    vmc solve snell --method bvmc --plot snell.png
    vmc solve breakwell --l 0.1111 --nodes 60 --json
    vmc solve phantom --ecavs 4 --method centralized --nodes 10 --plot phantom.png
    vmc solve my_problem.toml --method bvmc          (a problem file, see Problem.from_dict)
    vmc sweep sweep.toml [--scheduler tcp://host:8786]  (see vmc.sweep)
    vmc lvlh simulate [--truth non_mc] [--seed 1] [--plot lvlh.png]   (the project's LVLH scenario)
    vmc lvlh montecarlo [--seeds 200] [--plot nis.png]
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

from . import _vmc, scenarios
from .problem import Baseline, Bvmc, Problem, Sequential, Solution, Vmc, solve


def _method(args: argparse.Namespace):
    if args.method == "baseline":
        return Baseline()
    reference = args.reference
    if args.method == "bvmc":
        # the dissertation's BVMC settings: Sec. 8.2 (robot), Sec. 8.1 (Snell's river)
        degree, control_points = {"robot": scenarios.ROBOT_BVMC, "snell": scenarios.SNELL_BVMC}.get(
            args.scenario, (3, 4))
        if reference is None:
            reference = {"robot": scenarios.ROBOT_BVMC_REFERENCE, "snell": scenarios.SNELL_REFERENCE}.get(
                args.scenario)
        return Bvmc(degree=args.degree if args.degree is not None else degree,
                    control_points=args.control_points if args.control_points is not None else control_points,
                    reference=reference, optimize_reference=args.optimize_reference)
    if reference is None and args.scenario == "robot":
        reference = scenarios.ROBOT_VMC_REFERENCE[args.case]
    if reference is None and args.scenario == "snell":
        reference = scenarios.SNELL_REFERENCE
    vmc = Vmc(reference=reference, optimize_reference=args.optimize_reference)
    if args.method == "sequential":
        return Sequential(vmc=vmc, max_iterations=args.iterations)
    return vmc


SCENARIOS = ("robot", "breakwell", "snell", "phantom")


def _problem(args: argparse.Namespace) -> Problem:
    if args.scenario not in SCENARIOS:
        return Problem.from_file(args.scenario)
    if args.scenario == "robot":
        return scenarios.robot(args.case)
    if args.scenario == "breakwell":
        return scenarios.breakwell(args.l)
    if args.scenario == "snell":
        return scenarios.snell(printed_sign=args.printed_sign)
    raise AssertionError(args.scenario)  # pragma: no cover


def _summary(sol: Solution) -> str:
    stats = sol.stats
    check = sol.check
    dims = sol.dimensions
    lines = [
        f"method      {sol.method}",
        f"status      {sol.status.value}" + (f" ({sol.message})" if sol.message else ""),
        f"cost        {sol.cost:.9g}",
        f"t_f         {sol.tf:.9g}",
        f"nodes       {len(sol.times)}",
        f"NLP         {dims['parameters']} parameters, {dims['equalities']} equalities, "
        f"{dims['inequalities']} inequalities",
        f"iterations  {stats['iterations']} SQP, {stats['qp_solves']} QPs"
        + (f", {stats['clearance_rows']} obstacle rows between the nodes" if stats.get("clearance_rows") else ""),
        f"solve time  {stats['wall_time'] * 1e3:.2f} ms",
    ]
    if sol.problem.obstacles:
        lines.append(f"penetration {sol.max_penetration:.3g} (worst of {check.get('samples', 0)} dense samples)")
        lines.append(f"sides       {', '.join(sol.sides)}")
    if sol.attempts:
        ok = sum(1 for a in sol.attempts if a["feasible"])
        lines.append(f"guesses     {len(sol.attempts)} tried, {ok} feasible")
    history = sol.history
    if history is not None:
        lines.append(f"sequential  {len(history) - 1} iterations, {int(history.rejected.sum())} rejected steps, "
                     f"stop: {history.stop}")
        lines.extend("  " + line for line in history.table().splitlines())
    return "\n".join(lines)


#: Exit status of ``vmc solve`` when the SQP converged at the nodes but the path
#: cuts into an obstacle or overshoots a bound between them (``ViolatedBetweenNodes``).
EXIT_VIOLATED_BETWEEN_NODES = 3


def exit_code(sol: Solution) -> int:
    """0 for a success, 3 for ``ViolatedBetweenNodes``, 1 for any other status.

    Parameters
    ----------
    sol : Solution

    Returns
    -------
    int
    """
    if sol.success:
        return 0
    return EXIT_VIOLATED_BETWEEN_NODES if sol.converged_at_nodes else 1


def main(argv: Optional[List[str]] = None) -> int:
    """The ``vmc`` command: ``vmc solve ...`` or ``vmc sweep ...`` (see the module docs).

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program's name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 for a success, 3 for ``ViolatedBetweenNodes``, 1 for
        another status, 2 for bad input.
    """
    parser = argparse.ArgumentParser(prog="vmc", description="Trajectory optimization by Virtual Motion Camouflage.")
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="solve one of the dissertation's scenarios or a problem file")
    s.add_argument("scenario", metavar="SCENARIO|FILE",
                   help="robot, breakwell, snell, phantom, or a .toml/.json problem file (the schema of Problem.from_dict)")
    s.add_argument("--case", type=int, default=1, help="robot case 1, 2 or 3 (default 1)")
    s.add_argument("--l", type=float, default=1.0 / 9.0, help="Breakwell's state bound (default 1/9)")
    s.add_argument("--printed-sign", action="store_true",
                   help="Snell's river: the target's sign as printed in Sec. 8.1 (default: corrected)")
    s.add_argument("--method", choices=["baseline", "vmc", "bvmc", "sequential", "decentralized", "centralized"],
                   default=None, help="default: baseline (phantom: decentralized)")
    s.add_argument("--ecavs", type=int, default=4,
                   help="phantom: the ECAVs 1..n of Sec. 8.3 (default 4)")
    s.add_argument("--iterations", type=int, default=20,
                   help="sequential VMC: runs after the first (default 20)")
    s.add_argument("--reference", type=float, nargs=2, metavar=("X", "Y"),
                   help="VMC/BVMC reference point (default: the dissertation's for the robot and Snell's river)")
    s.add_argument("--optimize-reference", action="store_true", help="VMC/BVMC: optimize the reference point")
    s.add_argument("--degree", type=int, help="BVMC: the prey's B-spline degree (default: the dissertation's)")
    s.add_argument("--control-points", type=int,
                   help="BVMC: the prey's number of control points (default: the dissertation's)")
    s.add_argument("--nodes", type=int, default=25, help="LGL points N + 1 (default 25)")
    s.add_argument("--multistart", type=int, default=4,
                   help="best routes around the obstacles solved in parallel (default 4; 0 for one solve from the best route)")
    s.add_argument("--clearance-rounds", type=int, default=3, metavar="N",
                   help="solve again up to N times with obstacle rows where the path cuts between the nodes "
                        "(default 3; 0 for none)")
    s.add_argument("--plot", metavar="PNG", help="write a figure of the solution")
    s.add_argument("--json", action="store_true", help="print the solution as JSON instead of a summary")
    w = sub.add_parser("sweep", help="solve a sweep described in a TOML file (see vmc.sweep)")
    w.add_argument("file", help="the sweep file (.toml)")
    w.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask scheduler (tcp://host:8786) to solve on; default: this machine's cores")
    w.add_argument("--out", metavar="PATH", help="the table (.csv or .parquet); default: the file's [output] table")
    w.add_argument("--figures", metavar="DIR", help="where to write the figures; default: the file's [output]")
    v = sub.add_parser("lvlh", help="the LVLH EKF detector of Ch. 7 on the project's own scenario")
    v.add_argument("action", choices=["simulate", "montecarlo"])
    v.add_argument("--truth", choices=["mc", "non_mc", "both"], default="both",
                   help="simulate: the truth flown (default both)")
    v.add_argument("--seed", type=int, default=0, help="simulate: the seed (default 0)")
    v.add_argument("--seeds", type=int, default=200, help="montecarlo: number of seeds (default 200)")
    v.add_argument("--plot", metavar="PNG", help="write a figure")
    args = parser.parse_args(argv)
    if args.command == "lvlh":
        return _lvlh(args)
    if args.command == "sweep":
        from .sweep import main as sweep_main

        return sweep_main(args)
    if args.scenario == "phantom":
        return _phantom(args)
    if args.method is None:
        args.method = "baseline"
    if args.method in ("decentralized", "centralized"):
        print(f"vmc: error: --method {args.method} is for the phantom track", file=sys.stderr)
        return 2
    try:
        problem = _problem(args)
        # Snell's river: the straight line runs against the current; start from the loop south of the start
        guess = scenarios.snell_guess() if args.scenario == "snell" else None
        options = {"clearance_rounds": args.clearance_rounds}
        sol = solve(problem, _method(args), args.nodes, guess=guess, multistart=args.multistart, options=options)
    except _vmc.InvalidInputError as exc:
        print(f"vmc: error: {exc}", file=sys.stderr)
        return 2
    print(sol.to_json() if args.json else _summary(sol))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from .plot import plot

        plot(sol).savefig(args.plot, dpi=120)
        if not args.json:
            print(f"plot        {args.plot}")
    return exit_code(sol)


def _phantom(args: argparse.Namespace) -> int:
    from . import phantom

    approach = args.method or "decentralized"
    if approach not in ("decentralized", "centralized"):
        print(f"vmc: error: the phantom track is solved by --method decentralized or centralized, not {approach}",
              file=sys.stderr)
        return 2
    nodes = args.nodes if args.nodes != 25 else 14  # the phantom's default is Table 8.10's largest
    try:
        sol = phantom.solve(ecavs=range(1, args.ecavs + 1), approach=approach, nodes=nodes)
    except _vmc.InvalidInputError as exc:
        print(f"vmc: error: {exc}", file=sys.stderr)
        return 2
    lines = [
        f"approach    {sol.approach}",
        f"status      {sol.status.value} ({sol.message})",
        f"ECAVs       {', '.join(map(str, sol.ecav_numbers))}",
        f"nodes       {nodes}",
        f"index J     {sol.cost:.6e} N^2 s (decentralized {sol.decentralized_cost:.6e})",
        f"phantom     degrees {sol.best_degrees} (best decentralized candidate)",
        f"solve time  {sol.wall_time * 1e3:.2f} ms",
    ]
    for n, e in zip(sol.ecav_numbers, sol.ecavs):
        lines.append(f"ECAV {n}      {e['status'].value}, J {e['cost']:.6e}, {e['iterations']} SQP iterations")
    print("\n".join(lines))
    if args.plot:
        sol.plot(args.plot)
        print(f"plot        {args.plot}")
    return 0 if sol.success else 1


def _lvlh(args: argparse.Namespace) -> int:
    from . import lvlh

    print("scenario    the project's own (the dissertation gives no LVLH numbers)")
    try:
        if args.action == "simulate":
            kinds = ["mc", "non_mc"] if args.truth == "both" else [args.truth]
            runs = [lvlh.simulate(k, seed=args.seed) for k in kinds]
            for run in runs:
                det = "none" if run.first_detection is None else f"{run.first_detection:.0f} s"
                alarms = sum(v == "NotMc" for v in run.verdicts)
                print(f"{run.truth_kind:<11} {len(run.times)} updates, mean NIS {run.nis.mean():.3f}, "
                      f"NotMc verdicts {alarms}, first detection {det}")
            if args.plot:
                import matplotlib

                matplotlib.use("Agg")
                lvlh.plot(runs, args.plot)
                print(f"plot        {args.plot}")
            return 0
        mc = lvlh.monte_carlo(seeds=args.seeds)
    except _vmc.InvalidInputError as exc:
        print(f"vmc: error: {exc}", file=sys.stderr)
        return 2
    lines = [
        f"seeds       {mc.seeds} per truth",
        f"detection   {mc.detection_rate:.3f} of non-MC runs (mean first detection {mc.mean_detection_time:.0f} s)",
        f"false alarm {mc.false_alarm_rate:.4f} per decision, {mc.false_alarm_runs:.3f} of MC runs",
        f"NIS         mean {mc.nis_grand_mean:.3f} (3 if consistent), {mc.nis_inside:.2f} of updates in "
        f"[{mc.bounds[0]:.3f}, {mc.bounds[1]:.3f}]",
        f"NEES        observable position: mean {mc.nees_grand_mean:.3f}, {mc.nees_inside:.2f} of updates in bounds",
        f"wall time   {mc.wall_time * 1e3:.1f} ms",
    ]
    print("\n".join(lines))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(mc.times, mc.nis_mean, label="run-averaged NIS")
        ax.plot(mc.times, mc.nees_mean, label="run-averaged position NEES")
        for b in mc.bounds:
            ax.axhline(b, color="k", ls="--", lw=0.8)
        ax.set_xlabel("t (s)")
        ax.set_title(f"LVLH EKF consistency, {mc.seeds} seeds (project scenario)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"plot        {args.plot}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

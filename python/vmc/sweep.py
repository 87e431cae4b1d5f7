"""Sweeps described in a file: ``vmc sweep sweep.toml [--scheduler ADDRESS]``.

A sweep is a scenario generator, parameter ranges, methods and node counts;
every combination is solved (on this machine's cores by :func:`vmc.solve_many`,
or on a Dask cluster by :func:`vmc.distributed.solve_many`) and written as one
row per solve to a CSV or Parquet table, with figures::

    [scenario]
    generator = "random_field"       # random_field | robot | breakwell | file
    seeds = { start = 0, count = 100 }   # random_field: the seeds (or a list)
    corridor = 0.3                   # fixed parameters of the generator

    [scenario.sweep]                 # every combination of these values
    obstacles = [3, 5, 8]

    [solve]
    methods = ["baseline", "vmc", { method = "bvmc", reference = [130, -120] }]
    nodes = [15, 25]
    multistart = 0                   # see vmc.solve
    guess = "route"                  # see vmc.solve: "route" (default), "straight_line" or a table
    workers = 0                      # threads on this machine (0: one per core)

    [solve.options]                  # vmc.SolveOptions, e.g.
    clearance_rounds = 3
    sqp = { max_iter = 300, hessian = "bfgs" }

    [output]
    table = "sweep.csv"              # .csv or .parquet (pandas + pyarrow)
    figures = "sweep-figures"        # a directory (matplotlib), optional

Generators: ``random_field`` (:func:`vmc.scenarios.random_field`, parameters
``obstacles``, ``radius``, ``corridor``; one problem per seed), ``robot``
(parameter ``case``), ``breakwell`` (parameter ``l``) and ``file`` (parameter
``path``: a problem file in the schema of :meth:`vmc.Problem.from_dict`).
Methods are names (``baseline``, ``vmc``, ``bvmc``, ``sequential``) or tables of
a ``method`` name and the method's fields. Relative paths are relative to the
sweep file. Columns: the swept parameters (and ``seed``), ``method``,
``nodes``, ``status``, ``success``, ``cost``, ``tf``, ``iterations``,
``wall_time`` (s), ``max_penetration`` (the dense check's, between the nodes
included) and ``error`` (the item's exception, if any).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import os
import sys
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from . import _vmc, scenarios
from ._errors import invalid_at
from .batch import solve_many
from .guesses import is_guess
from .problem import Baseline, Bvmc, Method, Problem, Sequential, Solution, Vmc, _read_table

GENERATORS = ("random_field", "robot", "breakwell", "file")
COLUMNS = ["method", "nodes", "status", "success", "cost", "tf", "iterations", "wall_time", "max_penetration",
           "error"]


def method_from_spec(spec: Any, field: str = "solve.methods") -> Method:
    """A method from its name or a table ``{method = name, ...fields}``.

    Parameters
    ----------
    spec : str or dict
        ``'baseline'``, ``'vmc'``, ``'bvmc'``, ``'sequential'``, or a dict with
        ``method`` and the method's fields.
    field : str, optional
        The name used in errors (default ``'solve.methods'``).

    Returns
    -------
    Baseline, Vmc, Bvmc or Sequential
    """
    classes: Dict[str, Callable[..., Method]] = {"baseline": Baseline, "vmc": Vmc, "bvmc": Bvmc,
                                                 "sequential": Sequential}
    if isinstance(spec, str):
        spec = {"method": spec}
    if not isinstance(spec, dict) or spec.get("method") not in classes:
        raise invalid_at(field, f"{spec!r}: expected one of {', '.join(classes)} or a table with 'method'")
    fields = {k: v for k, v in spec.items() if k != "method"}
    if spec["method"] == "sequential" and isinstance(fields.get("vmc"), dict):
        fields["vmc"] = Vmc(**fields["vmc"])
    try:
        return classes[spec["method"]](**fields)
    except TypeError as exc:
        raise invalid_at(field, str(exc)) from exc


def _seeds(value: Any) -> List[int]:
    if isinstance(value, dict):
        unknown = set(value) - {"start", "count"}
        if unknown or "count" not in value:
            raise invalid_at("scenario.seeds", "expected {start = s, count = n} or a list of seeds")
        start = value.get("start", 0)
        return list(range(int(start), int(start) + int(value["count"])))
    if isinstance(value, list) and all(isinstance(s, int) for s in value):
        return list(value)
    raise invalid_at("scenario.seeds", f"{value!r}: expected {{start = s, count = n}} or a list of seeds")


def problems_of(scenario: Dict[str, Any], base: str = ".") -> Tuple[List[Problem], List[Dict[str, Any]]]:
    """The problems of a ``[scenario]`` table and the parameters of each (the table's columns).

    Parameters
    ----------
    scenario : dict
        The ``[scenario]`` table.
    base : str, optional
        The directory relative paths are relative to (default ``'.'``).

    Returns
    -------
    problems : list of Problem
    params : list of dict
        The swept parameters (and ``seed``) of each problem.
    """
    scenario = dict(scenario)
    generator = scenario.pop("generator", None)
    if generator not in GENERATORS:
        raise invalid_at("scenario.generator", f"{generator!r}: expected one of {', '.join(GENERATORS)}")
    sweep = scenario.pop("sweep", {})
    if not isinstance(sweep, dict) or not all(isinstance(v, list) and v for v in sweep.values()):
        raise invalid_at("scenario.sweep", "expected a table of non-empty lists of values")
    seeds = _seeds(scenario.pop("seeds")) if "seeds" in scenario else None
    if generator == "random_field" and seeds is None:
        raise invalid_at("scenario.seeds", "random_field needs seeds")
    names = list(sweep)
    problems: List[Problem] = []
    params: List[Dict[str, Any]] = []
    for combo in itertools.product(*(sweep[k] for k in names)):
        values = dict(scenario, **dict(zip(names, combo)))
        shown = dict(zip(names, combo))
        try:
            if generator == "random_field":
                for seed in seeds or []:
                    problems.append(scenarios.random_field(seed, **values))
                    params.append(dict(shown, seed=seed))
                continue
            if generator == "robot":
                problem = scenarios.robot(**values)
            elif generator == "breakwell":
                problem = scenarios.breakwell(**values)
            else:
                path = values.pop("path")
                problem = Problem.from_file(os.path.join(base, path))
                shown.setdefault("path", path)
        except TypeError as exc:
            raise invalid_at("scenario", str(exc)) from exc
        except KeyError as exc:
            raise invalid_at("scenario", f"missing {exc}") from exc
        problems.append(problem)
        params.append(shown)
    return problems, params


def _row(item: Any) -> Dict[str, Any]:
    if isinstance(item, Solution):
        return {"status": item.status.value, "success": bool(item.success), "cost": item.cost, "tf": item.tf,
                "iterations": int(item.stats["iterations"]), "wall_time": float(item.stats["wall_time"]),
                "max_penetration": item.max_penetration, "error": ""}
    return {"status": "Error", "success": False, "cost": float("nan"), "tf": float("nan"), "iterations": 0,
            "wall_time": float("nan"), "max_penetration": float("nan"), "error": f"{type(item).__name__}: {item}"}


def run(config: Dict[str, Any], base: str = ".", scheduler: Optional[str] = None,
        progress: bool = True) -> List[Dict[str, Any]]:
    """Solves the sweep of a parsed sweep file; one row (a dict) per solve.

    Parameters
    ----------
    config : dict
        The parsed file: ``scenario``, ``solve`` and ``output`` tables (built
        in Python, ``solve["guess"]`` may also be a :mod:`vmc.guesses` object).
    base : str, optional
        The directory relative paths are relative to (default ``'.'``).
    scheduler : str, optional
        A Dask scheduler address; ``None`` solves on this machine's cores.
    progress : bool, optional
        Draw a progress bar (default True).

    Returns
    -------
    list of dict
        One row per solve, with the columns of the module docs.
    """
    unknown = set(config) - {"scenario", "solve", "output"}
    if unknown:
        raise invalid_at(sorted(unknown)[0], "unknown table, expected scenario, solve, output")
    if "scenario" not in config:
        raise invalid_at("scenario", "missing")
    problems, params = problems_of(config["scenario"], base)
    solve = dict(config.get("solve", {}))
    specs = solve.pop("methods", ["baseline"])
    methods = [method_from_spec(m, f"solve.methods[{i}]") for i, m in enumerate(specs)]
    nodes = solve.pop("nodes", [25])
    nodes = nodes if isinstance(nodes, list) else [nodes]
    multistart = solve.pop("multistart", 0)
    workers = solve.pop("workers", 0) or None
    guess = solve.pop("guess", None)
    if not is_guess(guess):
        raise invalid_at("solve.guess", f"{guess!r}: expected a name such as 'route', a table or a vmc guess")
    options = solve.pop("options", None)
    if options is not None and not isinstance(options, dict):
        raise invalid_at("solve.options", f"{options!r}: expected a table of vmc.SolveOptions fields")
    if solve:
        raise invalid_at(f"solve.{sorted(solve)[0]}",
                         "unknown field, expected methods, nodes, multistart, guess, options, workers")
    jobs = [(p, m, k) for p in range(len(problems)) for m in range(len(methods)) for k in nodes]
    args = ([problems[p] for p, _, _ in jobs], [methods[m] for _, m, _ in jobs], [k for _, _, k in jobs])
    if scheduler is None:
        results = solve_many(*args, guess=guess, multistart=multistart, options=options, workers=workers,
                             progress=progress)
    else:
        from .distributed import solve_many as distributed_solve_many

        results = distributed_solve_many(*args, guess=guess, multistart=multistart, options=options,
                                         client=scheduler, progress=progress)
    rows = []
    for (p, m, k), item in zip(jobs, results):
        name = specs[m] if isinstance(specs[m], str) else specs[m]["method"]
        rows.append(dict(params[p], method=name, nodes=k, **_row(item)))
    return rows


def write_table(rows: List[Dict[str, Any]], path: str) -> None:
    """The rows as CSV, or as Parquet for a ``.parquet`` path (pandas and pyarrow).

    Parameters
    ----------
    rows : list of dict
        The rows of :func:`run`.
    path : str
        A ``.csv`` or ``.parquet`` file.
    """
    columns = list(dict.fromkeys(k for r in rows for k in r))
    if path.endswith(".parquet"):
        import pandas as pd

        pd.DataFrame(rows, columns=columns).to_parquet(path, index=False)
        return
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)


def write_figures(rows: List[Dict[str, Any]], directory: str) -> List[str]:
    """Success rate, cost and solve-time distributions per method and node count (matplotlib).

    Parameters
    ----------
    rows : list of dict
        The rows of :func:`run`.
    directory : str
        Where to write the figures (created if missing).

    Returns
    -------
    list of str
        The files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    os.makedirs(directory, exist_ok=True)
    groups: Dict[Tuple[str, int], List[Dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["method"], r["nodes"]), []).append(r)
    labels = [f"{m} {k}" for m, k in groups]
    written = []
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    axes[0].bar(labels, [100 * np.mean([r["success"] for r in g]) for g in groups.values()])
    axes[0].set_ylabel("success (%)")
    for label, g in zip(labels, groups.values()):
        ok = [r for r in g if r["success"]]
        axes[1].hist([r["cost"] for r in ok], bins=30, histtype="step", label=label)
        axes[2].hist([1e3 * r["wall_time"] for r in ok], bins=30, histtype="step", label=label)
    axes[1].set_xlabel("cost of the successful solves")
    axes[2].set_xlabel("solve time (ms)")
    axes[2].legend(fontsize=8)
    for ax in axes:
        ax.tick_params(axis="x", labelsize=8)
    fig.tight_layout()
    path = os.path.join(directory, "sweep.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def main(args: argparse.Namespace) -> int:
    """``vmc sweep``: 0 when every solve succeeded, 1 when some did not, 2 for a bad sweep file.

    Parameters
    ----------
    args : argparse.Namespace
        ``file``, ``scheduler``, ``out`` and ``figures`` of the command line.

    Returns
    -------
    int
        The exit status.
    """
    try:
        config = _read_table(args.file)
        base = os.path.dirname(os.path.abspath(args.file))
        output = dict(config.get("output", {}))
        rows = run(config, base, scheduler=args.scheduler)
    except _vmc.InvalidInputError as exc:
        print(f"vmc: error: {exc}", file=sys.stderr)
        return 2
    table = args.out or os.path.join(base, output.get("table", "sweep.csv"))
    write_table(rows, table)
    print(f"table       {table} ({len(rows)} solves, {sum(r['success'] for r in rows)} successful)")
    figures = args.figures or (os.path.join(base, output["figures"]) if "figures" in output else None)
    if figures:
        for path in write_figures(rows, figures):
            print(f"figure      {path}")
    return 0 if all(r["success"] for r in rows) else 1

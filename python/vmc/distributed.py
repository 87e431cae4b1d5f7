"""Sweeps on a Dask cluster: :func:`solve_many` over the workers of a ``dask.distributed`` client.

Needs the ``distributed`` extra (``pip install "vmc[distributed]"``). The
problems are cut into chunks; each chunk travels to a worker by pickle, is
solved there by :func:`vmc.solve_many` on the worker's threads, and its
solutions travel back by pickle. Every item is solved as :func:`vmc.solve`
solves it alone, so the results equal those of :func:`vmc.solve_many` on one
machine, item by item, in input order::

    from dask.distributed import Client
    import vmc, vmc.distributed

    problems = [vmc.scenarios.random_field(seed) for seed in range(1000)]
    with Client("tcp://scheduler:8786") as client:
        solutions = vmc.distributed.solve_many(problems, vmc.Bvmc(), 25, client=client)
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from . import _vmc
from ._errors import invalid, invalid_at
from .batch import Result, _guesses, _listed, _show_progress
from .batch import solve_many as _local_solve_many
from .guesses import GuessLike
from .problem import Method, Problem
from .options import SolveOptions


def _require_distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError('vmc.distributed needs Dask: pip install "vmc[distributed]"') from exc
    return distributed


def _solve_chunk(chunk: Tuple[List[Problem], List[Method], List[int], List[Union[str, Dict[str, Any], None]]],
                 multistart: int, options: Union[SolveOptions, Dict[str, Any], None]) -> List[Result]:
    """Runs on a worker: one chunk by the Rust batch on the worker's threads."""
    distributed = _require_distributed()
    try:
        threads = distributed.get_worker().state.nthreads
    except (ValueError, AttributeError):  # not on a worker (a synchronous scheduler)
        threads = None
    problems, methods, nodes, guesses = chunk
    return _local_solve_many(problems, methods, nodes, guess=guesses, multistart=multistart, options=options,
                             workers=threads, progress=False)


def local_cluster(workers: Optional[int] = None, threads: int = 1) -> Any:
    """A ``LocalCluster`` of ``workers`` processes (default: one per core) of ``threads`` threads, no dashboard.

    Parameters
    ----------
    workers : int, optional
        Worker processes (default: one per core).
    threads : int, optional
        Threads per worker (default 1).

    Returns
    -------
    distributed.LocalCluster
        The cluster; close it when done (or use it as a context manager).
    """
    distributed = _require_distributed()
    return distributed.LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=threads,
                                    processes=True, dashboard_address=None)


def solve_many(
    problems: Sequence[Problem],
    method: Union[Method, Sequence[Method]],
    nodes: Union[int, Sequence[int]] = 25,
    *,
    client: Any = None,
    chunk_size: Optional[int] = None,
    guess: Union[GuessLike, Sequence[Optional[GuessLike]], None] = None,
    multistart: int = 0,
    options: Union[SolveOptions, Dict[str, Any], None] = None,
    progress: bool = True,
    errors: str = "return",
) -> List[Result]:
    """:func:`vmc.solve_many` over a Dask cluster; the same arguments and results, in input order.

    ``client``: a ``dask.distributed.Client``, a scheduler address
    (``"tcp://host:8786"``), or ``None`` for a :func:`local_cluster` started for
    this call and closed after it. ``chunk_size``: problems per task (default:
    about four tasks per worker thread, so that fast workers take more).
    ``progress``: a bar of the finished chunks on stderr when it is a terminal.

    Parameters
    ----------
    problems, method, nodes, guess, multistart, options, errors
        As for :func:`vmc.solve_many`.
    client : dask.distributed.Client or str, optional
        A client, a scheduler address, or ``None`` for a :func:`local_cluster`
        started for this call and closed after it.
    chunk_size : int, optional
        Problems per task (default: about four tasks per worker thread).
    progress : bool, optional
        A bar of the finished chunks on stderr when it is a terminal (default True).

    Returns
    -------
    list of Solution or BaseException
        One entry per problem, in input order, equal to :func:`vmc.solve_many`'s.
    """
    distributed = _require_distributed()
    problems = list(problems)
    for i, p in enumerate(problems):
        if not isinstance(p, Problem):
            raise invalid_at(f"problems[{i}]", f"expected a vmc.Problem, got {type(p).__name__}")
    if errors not in ("return", "raise"):
        raise invalid("errors", f"errors = {errors!r}: expected 'return' or 'raise'", expected="'return' or 'raise'")
    n = len(problems)
    if n == 0:
        return []
    methods = _listed("method", method, n, lambda m: hasattr(m, "spec"))
    node_list = _listed("nodes", nodes, n, lambda k: isinstance(k, int))
    guesses = _guesses(guess, n)

    def pick(values: List[Any], i: int) -> Any:
        return values[0] if len(values) == 1 else values[i]

    owned: List[Any] = []
    if client is None:
        cluster = local_cluster()
        owned.append(cluster)
        client = distributed.Client(cluster)
        owned.insert(0, client)
    elif isinstance(client, str):
        client = distributed.Client(client)
        owned.append(client)
    try:
        threads = max(1, sum(client.nthreads().values()))
        size = chunk_size if chunk_size is not None else max(1, math.ceil(n / (4 * threads)))
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise invalid("chunk_size", f"chunk_size = {chunk_size!r}: expected a positive integer",
                          expected=(1, None))
        chunks = []
        for start in range(0, n, size):
            idx = range(start, min(n, start + size))
            chunks.append(([problems[i] for i in idx], [pick(methods, i) for i in idx],
                           [pick(node_list, i) for i in idx], [pick(guesses, i) for i in idx]))
        futures = client.map(_solve_chunk, chunks, multistart=multistart, options=options, pure=False)
        if _show_progress(progress):
            try:
                from tqdm.auto import tqdm

                with tqdm(total=len(futures), desc="vmc.distributed", unit="chunk", file=sys.stderr) as bar:
                    for _ in distributed.as_completed(futures):
                        bar.update(1)
            except ImportError:
                distributed.wait(futures)
        results: List[Result] = [r for part in client.gather(futures) for r in part]
    finally:
        for thing in owned:
            thing.close()
    if errors == "raise":
        for r in results:
            if isinstance(r, BaseException):
                raise r
    return results

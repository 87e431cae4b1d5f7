"""``vmc.solve_many``: many problems solved at once, one solve per core.

Every item is solved exactly as :func:`vmc.solve` solves it alone (the same
status, the same cost to the bit, the same iterations), on a pool of Rust
threads with the GIL released; the results come back in input order. Each item
is isolated: invalid input for one item, a panic in its solve, or an exception
raised by ``callback`` for it is that item's entry (an exception object) and the
other items go on. A solve that does not converge is a :class:`vmc.Solution`
with its status, as with :func:`vmc.solve`.
"""

from __future__ import annotations

import sys
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _vmc
from ._errors import invalid, invalid_at
from .guesses import GuessLike, guess_json, guess_spec, is_guess
from .problem import Method, Problem, Solution, _dumps
from .options import SolveOptions, options_json

#: What one item of :func:`solve_many` is: its solution, or the exception that stopped it.
Result = Union[Solution, BaseException]


def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise invalid(name, f"{name} = {value!r}: expected a positive integer", expected=(1, None))
    return int(value)


def _listed(name: str, value: Any, n: int, single: Callable[[Any], bool]) -> List[Any]:
    """One value for every item, or one per item."""
    if single(value):
        return [value]
    values = list(value)
    if len(values) != n:
        raise invalid_at(name, f"{len(values)} entries for {n} problems (give one, or one per problem)",
                         expected=f"1 or {n}", got=len(values))
    return values


def _guesses(guess: Any, n: int) -> List[Any]:
    """One guess for every item, or one per item; a value that is no guess names ``guess`` or ``guess[i]``."""
    if is_guess(guess):
        return [guess]
    if not isinstance(guess, Sequence):
        guess_spec(guess, "guess")  # not a guess: raises
    values = _listed("guess", guess, n, is_guess)
    for i, g in enumerate(values):
        if not is_guess(g):
            guess_spec(g, f"guess[{i}]")
    return values


class _Bar:
    """A progress bar on stderr: tqdm's when it is installed, a plain one otherwise."""

    def __init__(self, total: int, desc: str) -> None:
        self.total, self.done = total, 0
        try:
            from tqdm.auto import tqdm

            self._tqdm: Any = tqdm(total=total, desc=desc, unit="solve", file=sys.stderr)
        except ImportError:
            self._tqdm = None
            self._desc = desc

    def update(self) -> None:
        self.done += 1
        if self._tqdm is not None:
            self._tqdm.update(1)
        else:
            width = 30
            filled = width * self.done // max(self.total, 1)
            sys.stderr.write(f"\r{self._desc} [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total}")
            sys.stderr.flush()

    def close(self) -> None:
        if self._tqdm is not None:
            self._tqdm.close()
        else:
            sys.stderr.write("\n")


def _show_progress(progress: bool) -> bool:
    stream = sys.stderr
    return bool(progress) and hasattr(stream, "isatty") and stream.isatty()


def solve_many(
    problems: Sequence[Problem],
    method: Union[Method, Sequence[Method]],
    nodes: Union[int, Sequence[int]] = 25,
    *,
    guess: Union[GuessLike, Sequence[Optional[GuessLike]], None] = None,
    multistart: int = 0,
    options: Union[SolveOptions, Dict[str, Any], None] = None,
    workers: Optional[int] = None,
    progress: bool = True,
    callback: Optional[Callable[[int, Solution], Any]] = None,
    errors: str = "return",
) -> List[Result]:
    """Solve every problem of ``problems``, each as :func:`vmc.solve` would, on ``workers`` threads.

    ``method``, ``nodes`` and ``guess`` are one value for every problem or a
    sequence with one per problem; ``multistart`` and ``options`` are those of
    :func:`vmc.solve`. ``workers``: threads (``None``: one per core; 1 solves in
    order on one thread). ``progress``: a progress bar on stderr while solving
    (tqdm's if installed), shown only when stderr is a terminal.

    ``callback(index, solution)`` is called on the calling thread as each item
    finishes (in completion order, with the GIL); if it raises, the exception
    (with the solution as its ``solution`` attribute) becomes that item's entry.

    Returns one entry per problem, in input order: a :class:`vmc.Solution`, or
    the exception that stopped the item (:class:`vmc.InvalidInputError` for
    input the solver rejects, :class:`vmc.SolverError` for a solve that
    panicked, or the callback's exception). ``errors='raise'`` raises the
    first such exception instead. Ctrl-C cancels the items not yet started and
    raises ``KeyboardInterrupt``. Arguments that cannot describe any batch
    (a wrong type, mismatched lengths) raise :class:`vmc.InvalidInputError`
    before anything is solved.

    Parameters
    ----------
    problems : sequence of Problem
        The problems.
    method : method or sequence of methods
        One for every problem, or one per problem.
    nodes : int or sequence of int, optional
        Collocation points N + 1, one value or one per problem (default 25).
    guess : Guess, str, dict or a sequence of them, optional
        As for :func:`vmc.solve` (a :mod:`vmc.guesses` object, a name or a
        dict), one value or one per problem.
    multistart : int, optional
        As for :func:`vmc.solve` (default 0).
    options : SolveOptions or dict, optional
        The core's ``SolveOptions``, as for :func:`vmc.solve`.
    workers : int, optional
        Threads (``None``: one per core).
    progress : bool, optional
        Draw a progress bar on stderr when it is a terminal (default True).
    callback : callable, optional
        ``callback(index, solution)``, called on this thread as each item finishes.
    errors : {'return', 'raise'}, optional
        Return each item's exception as its entry (default), or raise the first.

    Returns
    -------
    list of Solution or BaseException
        One entry per problem, in input order.
    """
    problems = list(problems)
    for i, p in enumerate(problems):
        if not isinstance(p, Problem):
            raise invalid_at(f"problems[{i}]", f"expected a vmc.Problem, got {type(p).__name__}")
    if errors not in ("return", "raise"):
        raise invalid("errors", f"errors = {errors!r}: expected 'return' or 'raise'", expected="'return' or 'raise'")
    n = len(problems)
    methods = _listed("method", method, n, lambda m: hasattr(m, "spec"))
    node_list = [_positive_int(f"nodes[{i}]" if not isinstance(nodes, (int, np.integer)) else "nodes", k)
                 for i, k in enumerate(_listed("nodes", nodes, n, lambda k: isinstance(k, (int, np.integer))))]
    guesses = _guesses(guess, n)
    threads = 0 if workers is None else _positive_int("workers", workers)
    if isinstance(multistart, bool) or not isinstance(multistart, (int, np.integer)) or multistart < 0:
        raise invalid("multistart", f"multistart = {multistart!r}: expected a non-negative integer",
                      expected=(0, None))
    if n == 0:
        return []

    wrapped: Dict[int, Result] = {}
    bar = _Bar(n, "vmc.solve_many") if _show_progress(progress) else None

    def on_item(index: int, raw: Any) -> None:
        item: Result = Solution(raw, problems[index]) if isinstance(raw, _vmc.Solution) else raw
        if callback is not None and isinstance(item, Solution):
            try:
                callback(index, item)
            except Exception as exc:  # the item's failure, not the batch's
                exc.solution = item  # type: ignore[attr-defined]
                item = exc
        wrapped[index] = item
        if bar is not None:
            bar.update()

    try:
        raw = _vmc.solve_many([p._inner for p in problems], [_dumps(m.spec()) for m in methods], node_list,
                              guesses=[guess_json(g, "guess" if len(guesses) == 1 else f"guess[{i}]")
                                       for i, g in enumerate(guesses)],
                              options=options_json(options), multistart=int(multistart),
                              workers=threads,
                              on_item=on_item if (bar is not None or callback is not None) else None)
    finally:
        if bar is not None:
            bar.close()
    results: List[Result] = []
    for i, r in enumerate(raw):
        if i in wrapped:
            results.append(wrapped[i])
        else:
            results.append(Solution(r, problems[i]) if isinstance(r, _vmc.Solution) else r)
    if errors == "raise":
        for r in results:
            if isinstance(r, BaseException):
                raise r
    return results

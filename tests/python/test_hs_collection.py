"""The share of the Hock–Schittkowski collection that vmc.minimize solves.

Finite-difference derivatives from the standard starts (hs_collection.py);
"solved" means the published optimum reached, feasible (see `reached`). The
floor is the measured count less a margin for platform rounding; the problems
that fail today are local minima from the standard start (hs016, hs033,
hs055, hs059, hs097, hs098) and the degenerate hs013 (no KKT multipliers
at its optimum).
"""

import pytest

import vmc
from hs_collection import PROBLEMS, reached

#: Solved at least this many of the 96 problems (measured 89 on 2026-12-21, see
#: benches/RESULTS.md; one problem of margin for platform rounding).
MIN_SOLVED = 88


def _solve(name):
    p = PROBLEMS[name]
    r = vmc.minimize(p.fun, p.x0, bounds=p.bounds, constraints=p.constraints())
    return r, reached(p, list(r.x), float(r.fun))


def test_solved_share_of_the_collection():
    solved = [name for name in sorted(PROBLEMS) if _solve(name)[1]]
    failed = sorted(set(PROBLEMS) - set(solved))
    assert len(PROBLEMS) == 96
    assert len(solved) >= MIN_SOLVED, f"solved {len(solved)}/{len(PROBLEMS)}; not solved: {failed}"


@pytest.mark.parametrize("name", ["hs025", "hs062", "hs072", "hs074", "hs104", "hs106", "hs110", "hs112",
                                  "hs116"])
def test_hard_members_are_solved(name):
    # functions undefined outside their bounds (hs025, hs062, hs104, hs110,
    # hs112: log(x_j / sum x) at x_j = 1e-6) and badly scaled ones (hs072,
    # hs074; hs106 and hs116: variables of 10 to 1e4, multipliers to 1e3)
    r, ok = _solve(name)
    assert ok, f"{name}: {r.status} f = {r.fun} (f* = {PROBLEMS[name].fstar}), violation {r.max_violation}"

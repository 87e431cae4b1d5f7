"""A broad set of Hock–Schittkowski problems for solved-share tests and benches.

Source: W. Hock, K. Schittkowski, "Test Examples for Nonlinear Programming
Codes", Lecture Notes in Economics and Mathematical Systems 187, Springer 1981
(problem numbers as there; the standard starting points; `fstar` is the
published optimal value, to the digits given there or in its closed form).

Each problem gives plain functions only (no derivatives): the objective, a
list-valued function of the equalities `h(x) = 0` and one of the inequalities
`g(x) >= 0`, bounds as `(lo, hi)` pairs with `None` for an infinite side, the
start `x0` and `fstar`. Elementary functions go through the namespace `M`, so
that a bench can swap it for a symbolic one (CasADi) and build the same
expressions for IPOPT.
"""

from __future__ import annotations

import math
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple


class M:
    """The elementary functions the definitions use (swappable for symbolic ones)."""

    exp = staticmethod(math.exp)
    log = staticmethod(math.log)
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    sqrt = staticmethod(math.sqrt)
    erf = staticmethod(math.erf)


Bound = Tuple[Optional[float], Optional[float]]


class Problem(NamedTuple):
    name: str
    fun: Callable
    x0: List[float]
    fstar: float
    bounds: Optional[List[Bound]] = None
    eq: Optional[Callable] = None
    ineq: Optional[Callable] = None

    def constraints(self) -> list:
        """SciPy-style constraint dicts ('ineq' means g(x) >= 0)."""
        out = []
        if self.eq is not None:
            out.append(dict(type="eq", fun=self.eq))
        if self.ineq is not None:
            out.append(dict(type="ineq", fun=self.ineq))
        return out


PROBLEMS: Dict[str, Problem] = {}


def _add(number: int, fun, x0, fstar, bounds=None, eq=None, ineq=None):
    name = f"hs{number:03d}"
    n = len(x0)
    if bounds is not None:
        assert len(bounds) == n, name
    PROBLEMS[name] = Problem(name, fun, [float(v) for v in x0], float(fstar), bounds, eq, ineq)


N = None
SQ2 = math.sqrt(2.0)
SQ3 = math.sqrt(3.0)


def _rosen(x):
    return 100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2


_add(1, _rosen, [-2, 1], 0.0, [(N, N), (-1.5, N)])
_add(2, _rosen, [-2, 1], 4.941229522, [(N, N), (1.5, N)])
_add(3, lambda x: x[1] + 1e-5 * (x[1] - x[0]) ** 2, [10, 1], 0.0, [(N, N), (0, N)])
_add(4, lambda x: (x[0] + 1) ** 3 / 3 + x[1], [1.125, 0.125], 8 / 3, [(1, N), (0, N)])
_add(5, lambda x: M.sin(x[0] + x[1]) + (x[0] - x[1]) ** 2 - 1.5 * x[0] + 2.5 * x[1] + 1, [0, 0],
     -SQ3 / 2 - math.pi / 3, [(-1.5, 4), (-3, 3)])
_add(6, lambda x: (1 - x[0]) ** 2, [-1.2, 1], 0.0, eq=lambda x: [10 * (x[1] - x[0] ** 2)])
_add(7, lambda x: M.log(1 + x[0] ** 2) - x[1], [2, 2], -SQ3,
     eq=lambda x: [(1 + x[0] ** 2) ** 2 + x[1] ** 2 - 4])
_add(8, lambda x: -1.0 + 0 * x[0], [2, 1], -1.0,
     eq=lambda x: [x[0] ** 2 + x[1] ** 2 - 25, x[0] * x[1] - 9])
_add(9, lambda x: M.sin(math.pi * x[0] / 12) * M.cos(math.pi * x[1] / 16), [0, 0], -0.5,
     eq=lambda x: [4 * x[0] - 3 * x[1]])
_add(10, lambda x: x[0] - x[1], [-10, 10], -1.0,
     ineq=lambda x: [-3 * x[0] ** 2 + 2 * x[0] * x[1] - x[1] ** 2 + 1])
_add(11, lambda x: (x[0] - 5) ** 2 + x[1] ** 2 - 25, [4.9, 0.1], -8.498464223,
     ineq=lambda x: [x[1] - x[0] ** 2])
_add(12, lambda x: 0.5 * x[0] ** 2 + x[1] ** 2 - x[0] * x[1] - 7 * x[0] - 7 * x[1], [0, 0], -30.0,
     ineq=lambda x: [25 - 4 * x[0] ** 2 - x[1] ** 2])
# HS13: the constraint qualification fails at the optimum (1, 0)
_add(13, lambda x: (x[0] - 2) ** 2 + x[1] ** 2, [-2, -2], 1.0, [(0, N), (0, N)],
     ineq=lambda x: [(1 - x[0]) ** 3 - x[1]])
_add(14, lambda x: (x[0] - 2) ** 2 + (x[1] - 1) ** 2, [2, 2], 9 - 2.875 * math.sqrt(7),
     eq=lambda x: [x[0] - 2 * x[1] + 1], ineq=lambda x: [-0.25 * x[0] ** 2 - x[1] ** 2 + 1])
_add(15, _rosen, [-2, 1], 306.5, [(N, 0.5), (N, N)],
     ineq=lambda x: [x[0] * x[1] - 1, x[0] + x[1] ** 2])
_add(16, _rosen, [-2, 1], 0.25, [(-0.5, 0.5), (N, 1)],
     ineq=lambda x: [x[0] + x[1] ** 2, x[0] ** 2 + x[1]])
_add(17, _rosen, [-2, 1], 1.0, [(-0.5, 0.5), (N, 1)],
     ineq=lambda x: [x[1] ** 2 - x[0], x[0] ** 2 - x[1]])
_add(18, lambda x: 0.01 * x[0] ** 2 + x[1] ** 2, [2, 2], 5.0, [(2, 50), (0, 50)],
     ineq=lambda x: [x[0] * x[1] - 25, x[0] ** 2 + x[1] ** 2 - 25])
_add(19, lambda x: (x[0] - 10) ** 3 + (x[1] - 20) ** 3, [20.1, 5.84], -6961.81387558, [(13, 100), (0, 100)],
     ineq=lambda x: [(x[0] - 5) ** 2 + (x[1] - 5) ** 2 - 100, -(x[1] - 5) ** 2 - (x[0] - 6) ** 2 + 82.81])
_add(20, _rosen, [-2, 1], 40.19872981, [(-0.5, 0.5), (N, N)],
     ineq=lambda x: [x[0] + x[1] ** 2, x[0] ** 2 + x[1], x[0] ** 2 + x[1] ** 2 - 1])
_add(21, lambda x: 0.01 * x[0] ** 2 + x[1] ** 2 - 100, [-1, -1], -99.96, [(2, 50), (-50, 50)],
     ineq=lambda x: [10 * x[0] - x[1] - 10])
_add(22, lambda x: (x[0] - 2) ** 2 + (x[1] - 1) ** 2, [2, 2], 1.0,
     ineq=lambda x: [-x[0] - x[1] + 2, -x[0] ** 2 + x[1]])
_add(23, lambda x: x[0] ** 2 + x[1] ** 2, [3, 1], 2.0, [(-50, 50)] * 2,
     ineq=lambda x: [x[0] + x[1] - 1, x[0] ** 2 + x[1] ** 2 - 1, 9 * x[0] ** 2 + x[1] ** 2 - 9,
                     x[0] ** 2 - x[1], x[1] ** 2 - x[0]])
_add(24, lambda x: ((x[0] - 3) ** 2 - 9) * x[1] ** 3 / (27 * SQ3), [1, 0.5], -1.0, [(0, N), (0, N)],
     ineq=lambda x: [x[0] / SQ3 - x[1], x[0] + SQ3 * x[1], 6 - x[0] - SQ3 * x[1]])


def _hs25(x):
    s = 0.0
    for i in range(1, 100):
        u = 25 + (-50 * math.log(0.01 * i)) ** (2 / 3)
        s += (-0.01 * i + M.exp(-((u - x[1]) ** x[2]) / x[0])) ** 2
    return s


_add(25, _hs25, [100, 12.5, 3], 0.0, [(0.1, 100), (0, 25.6), (0, 5)])
_add(26, lambda x: (x[0] - x[1]) ** 2 + (x[1] - x[2]) ** 4, [-2.6, 2, 2], 0.0,
     eq=lambda x: [(1 + x[1] ** 2) * x[0] + x[2] ** 4 - 3])
_add(27, lambda x: 0.01 * (x[0] - 1) ** 2 + (x[1] - x[0] ** 2) ** 2, [2, 2, 2], 0.04,
     eq=lambda x: [x[0] + x[2] ** 2 + 1])
_add(28, lambda x: (x[0] + x[1]) ** 2 + (x[1] + x[2]) ** 2, [-4, 1, 1], 0.0,
     eq=lambda x: [x[0] + 2 * x[1] + 3 * x[2] - 1])
_add(29, lambda x: -x[0] * x[1] * x[2], [1, 1, 1], -16 * SQ2,
     ineq=lambda x: [48 - x[0] ** 2 - 2 * x[1] ** 2 - 4 * x[2] ** 2])
_add(30, lambda x: x[0] ** 2 + x[1] ** 2 + x[2] ** 2, [1, 1, 1], 1.0, [(1, 10), (-10, 10), (-10, 10)],
     ineq=lambda x: [x[0] ** 2 + x[1] ** 2 - 1])
_add(31, lambda x: 9 * x[0] ** 2 + x[1] ** 2 + 9 * x[2] ** 2, [1, 1, 1], 6.0, [(-10, 10), (1, 10), (-10, 1)],
     ineq=lambda x: [x[0] * x[1] - 1])
_add(32, lambda x: (x[0] + 3 * x[1] + x[2]) ** 2 + 4 * (x[0] - x[1]) ** 2, [0.1, 0.7, 0.2], 1.0, [(0, N)] * 3,
     eq=lambda x: [1 - x[0] - x[1] - x[2]], ineq=lambda x: [6 * x[1] + 4 * x[2] - x[0] ** 3 - 3])
_add(33, lambda x: (x[0] - 1) * (x[0] - 2) * (x[0] - 3) + x[2], [0, 0, 3], SQ2 - 6, [(0, N), (0, N), (0, 5)],
     ineq=lambda x: [x[2] ** 2 - x[0] ** 2 - x[1] ** 2, x[0] ** 2 + x[1] ** 2 + x[2] ** 2 - 4])
_add(34, lambda x: -x[0], [0, 1.05, 2.9], -math.log(math.log(10)), [(0, 100), (0, 100), (0, 10)],
     ineq=lambda x: [x[1] - M.exp(x[0]), x[2] - M.exp(x[1])])
_add(35, lambda x: 9 - 8 * x[0] - 6 * x[1] - 4 * x[2] + 2 * x[0] ** 2 + 2 * x[1] ** 2 + x[2] ** 2
     + 2 * x[0] * x[1] + 2 * x[0] * x[2], [0.5] * 3, 1 / 9, [(0, N)] * 3,
     ineq=lambda x: [3 - x[0] - x[1] - 2 * x[2]])
_add(36, lambda x: -x[0] * x[1] * x[2], [10] * 3, -3300.0, [(0, 20), (0, 11), (0, 42)],
     ineq=lambda x: [72 - x[0] - 2 * x[1] - 2 * x[2]])
_add(37, lambda x: -x[0] * x[1] * x[2], [10] * 3, -3456.0, [(0, 42)] * 3,
     ineq=lambda x: [72 - x[0] - 2 * x[1] - 2 * x[2], x[0] + 2 * x[1] + 2 * x[2]])
_add(38, lambda x: 100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2 + 90 * (x[3] - x[2] ** 2) ** 2
     + (1 - x[2]) ** 2 + 10.1 * ((x[1] - 1) ** 2 + (x[3] - 1) ** 2) + 19.8 * (x[1] - 1) * (x[3] - 1),
     [-3, -1, -3, -1], 0.0, [(-10, 10)] * 4)
_add(39, lambda x: -x[0], [2] * 4, -1.0,
     eq=lambda x: [x[1] - x[0] ** 3 - x[2] ** 2, x[0] ** 2 - x[1] - x[3] ** 2])
_add(40, lambda x: -x[0] * x[1] * x[2] * x[3], [0.8] * 4, -0.25,
     eq=lambda x: [x[0] ** 3 + x[1] ** 2 - 1, x[0] ** 2 * x[3] - x[2], x[3] ** 2 - x[1]])
_add(41, lambda x: 2 - x[0] * x[1] * x[2], [2] * 4, 52 / 27, [(0, 1), (0, 1), (0, 1), (0, 2)],
     eq=lambda x: [x[0] + 2 * x[1] + 2 * x[2] - x[3]])
_add(42, lambda x: (x[0] - 1) ** 2 + (x[1] - 2) ** 2 + (x[2] - 3) ** 2 + (x[3] - 4) ** 2, [1] * 4,
     28 - 10 * SQ2, eq=lambda x: [x[0] - 2, x[2] ** 2 + x[3] ** 2 - 2])
_add(43, lambda x: x[0] ** 2 + x[1] ** 2 + 2 * x[2] ** 2 + x[3] ** 2 - 5 * x[0] - 5 * x[1] - 21 * x[2] + 7 * x[3],
     [0] * 4, -44.0,
     ineq=lambda x: [8 - x[0] ** 2 - x[1] ** 2 - x[2] ** 2 - x[3] ** 2 - x[0] + x[1] - x[2] + x[3],
                     10 - x[0] ** 2 - 2 * x[1] ** 2 - x[2] ** 2 - 2 * x[3] ** 2 + x[0] + x[3],
                     5 - 2 * x[0] ** 2 - x[1] ** 2 - x[2] ** 2 - 2 * x[0] + x[1] + x[3]])
_add(44, lambda x: x[0] - x[1] - x[2] - x[0] * x[2] + x[0] * x[3] + x[1] * x[2] - x[1] * x[3], [0] * 4, -15.0,
     [(0, N)] * 4,
     ineq=lambda x: [8 - x[0] - 2 * x[1], 12 - 4 * x[0] - x[1], 12 - 3 * x[0] - 4 * x[1],
                     8 - 2 * x[2] - x[3], 8 - x[2] - 2 * x[3], 5 - x[2] - x[3]])
_add(45, lambda x: 2 - x[0] * x[1] * x[2] * x[3] * x[4] / 120, [2] * 5, 1.0, [(0, i) for i in range(1, 6)])
_add(46, lambda x: (x[0] - x[1]) ** 2 + (x[2] - 1) ** 2 + (x[3] - 1) ** 4 + (x[4] - 1) ** 6,
     [SQ2 / 2, 1.75, 0.5, 2, 2], 0.0,
     eq=lambda x: [x[0] ** 2 * x[3] + M.sin(x[3] - x[4]) - 1, x[1] + x[2] ** 4 * x[3] ** 2 - 2])
_add(47, lambda x: (x[0] - x[1]) ** 2 + (x[1] - x[2]) ** 3 + (x[2] - x[3]) ** 4 + (x[3] - x[4]) ** 4,
     [2, SQ2, -1, 2 - SQ2, 0.5], 0.0,
     eq=lambda x: [x[0] + x[1] ** 2 + x[2] ** 3 - 3, x[1] - x[2] ** 2 + x[3] - 1, x[0] * x[4] - 1])
_add(48, lambda x: (x[0] - 1) ** 2 + (x[1] - x[2]) ** 2 + (x[3] - x[4]) ** 2, [3, 5, -3, 2, -2], 0.0,
     eq=lambda x: [x[0] + x[1] + x[2] + x[3] + x[4] - 5, x[2] - 2 * (x[3] + x[4]) + 3])
_add(49, lambda x: (x[0] - x[1]) ** 2 + (x[2] - 1) ** 2 + (x[3] - 1) ** 4 + (x[4] - 1) ** 6,
     [10, 7, 2, -3, 0.8], 0.0,
     eq=lambda x: [x[0] + x[1] + x[2] + 4 * x[3] - 7, x[2] + 5 * x[4] - 6])
_add(50, lambda x: (x[0] - x[1]) ** 2 + (x[1] - x[2]) ** 2 + (x[2] - x[3]) ** 4 + (x[3] - x[4]) ** 2,
     [35, -31, 11, 5, -5], 0.0,
     eq=lambda x: [x[0] + 2 * x[1] + 3 * x[2] - 6, x[1] + 2 * x[2] + 3 * x[3] - 6, x[2] + 2 * x[3] + 3 * x[4] - 6])
_add(51, lambda x: (x[0] - x[1]) ** 2 + (x[1] + x[2] - 2) ** 2 + (x[3] - 1) ** 2 + (x[4] - 1) ** 2,
     [2.5, 0.5, 2, -1, 0.5], 0.0,
     eq=lambda x: [x[0] + 3 * x[1] - 4, x[2] + x[3] - 2 * x[4], x[1] - x[4]])
_add(52, lambda x: (4 * x[0] - x[1]) ** 2 + (x[1] + x[2] - 2) ** 2 + (x[3] - 1) ** 2 + (x[4] - 1) ** 2,
     [2] * 5, 1859 / 349,
     eq=lambda x: [x[0] + 3 * x[1], x[2] + x[3] - 2 * x[4], x[1] - x[4]])
_add(53, lambda x: (x[0] - x[1]) ** 2 + (x[1] + x[2] - 2) ** 2 + (x[3] - 1) ** 2 + (x[4] - 1) ** 2,
     [2] * 5, 176 / 43, [(-10, 10)] * 5,
     eq=lambda x: [x[0] + 3 * x[1], x[2] + x[3] - 2 * x[4], x[1] - x[4]])
_add(55, lambda x: x[0] + 2 * x[1] + 4 * x[4] + M.exp(x[0] * x[3]), [1, 2, 0, 0, 0, 2], 19 / 3,
     [(0, 1), (0, N), (0, N), (0, 1), (0, N), (0, N)],
     eq=lambda x: [x[0] + 2 * x[1] + 5 * x[4] - 6, x[0] + x[1] + x[2] - 3, x[3] + x[4] + x[5] - 2,
                   x[0] + x[3] - 1, x[1] + x[4] - 2, x[2] + x[5] - 2])
_A56 = math.asin(math.sqrt(1 / 4.2))
_B56 = math.asin(math.sqrt(5 / 7.2))
_add(56, lambda x: -x[0] * x[1] * x[2], [1, 1, 1, _A56, _A56, _A56, _B56], -3.456,
     eq=lambda x: [x[0] - 4.2 * M.sin(x[3]) ** 2, x[1] - 4.2 * M.sin(x[4]) ** 2, x[2] - 4.2 * M.sin(x[5]) ** 2,
                   x[0] + 2 * x[1] + 2 * x[2] - 7.2 * M.sin(x[6]) ** 2])
_A57 = [8] * 2 + [10] * 4 + [12] * 4 + [14] * 3 + [16] * 3 + [18] * 2 + [20] * 3 + [22] * 3 + [24] * 3 \
    + [26] * 3 + [28] * 2 + [30] * 3 + [32] * 2 + [34] + [36] * 2 + [38] * 2 + [40] + [42]
_B57 = [0.49, 0.49, 0.48, 0.47, 0.48, 0.47, 0.46, 0.46, 0.45, 0.43, 0.45, 0.43, 0.43, 0.44, 0.43, 0.43,
        0.46, 0.45, 0.42, 0.42, 0.43, 0.41, 0.41, 0.40, 0.42, 0.40, 0.40, 0.41, 0.40, 0.41, 0.41, 0.40,
        0.40, 0.40, 0.38, 0.41, 0.40, 0.40, 0.41, 0.38, 0.40, 0.40, 0.39, 0.39]


def _hs57(x):
    return sum((b - x[0] - (0.49 - x[0]) * M.exp(-x[1] * (a - 8))) ** 2 for a, b in zip(_A57, _B57))


_add(57, _hs57, [0.42, 5], 0.02845966972, [(0.4, N), (-4, N)],
     ineq=lambda x: [0.49 * x[1] - x[0] * x[1] - 0.09])


def _hs59(x):
    x1, x2 = x[0], x[1]
    return (-75.196 + 3.8112 * x1 + 0.0020567 * x1 ** 3 - 1.0345e-5 * x1 ** 4 + 6.8306 * x2
            - 0.030234 * x1 * x2 + 1.28134e-3 * x2 * x1 ** 2 + 2.266e-7 * x1 ** 4 * x2
            - 0.25645 * x2 ** 2 + 0.0034604 * x2 ** 3 - 1.3514e-5 * x2 ** 4 + 28.106 / (x2 + 1)
            + 5.2375e-6 * x1 ** 2 * x2 ** 2 + 6.3e-8 * x1 ** 3 * x2 ** 2 - 7e-10 * x1 ** 3 * x2 ** 3
            - 3.405e-4 * x1 * x2 ** 2 + 1.6638e-6 * x1 * x2 ** 3 + 2.8673 * M.exp(0.0005 * x1 * x2)
            - 3.5256e-5 * x1 ** 3 * x2 - 0.12694 * x1 ** 2)


# the published optimum of these coefficients at the published x* (13.5501, 51.6602)
_add(59, _hs59, [90, 10], -7.802789469, [(0, 75), (0, 65)],
     ineq=lambda x: [x[0] * x[1] - 700, x[1] - x[0] ** 2 / 125, (x[1] - 50) ** 2 - 5 * (x[0] - 55)])
_add(60, lambda x: (x[0] - 1) ** 2 + (x[0] - x[1]) ** 2 + (x[1] - x[2]) ** 4, [2] * 3, 0.03256820025,
     [(-10, 10)] * 3, eq=lambda x: [x[0] * (1 + x[1] ** 2) + x[2] ** 4 - 4 - 3 * SQ2])
_add(61, lambda x: 4 * x[0] ** 2 + 2 * x[1] ** 2 + 2 * x[2] ** 2 - 33 * x[0] + 16 * x[1] - 24 * x[2], [0] * 3,
     -143.6461422, eq=lambda x: [3 * x[0] - 2 * x[1] ** 2 - 7, 4 * x[0] - x[2] ** 2 - 11])


def _hs62(x):
    b3 = x[2] + 0.03
    b2 = b3 + x[1]
    b1 = b2 + x[0]
    return -32.174 * (255 * M.log(b1 / (b2 + 0.09 * x[0])) + 280 * M.log(b2 / (b3 + 0.07 * x[1]))
                      + 290 * M.log(b3 / (0.03 + 0.13 * x[2])))


_add(62, _hs62, [0.7, 0.2, 0.1], -26272.51448, [(0, 1)] * 3, eq=lambda x: [x[0] + x[1] + x[2] - 1])
_add(63, lambda x: 1000 - x[0] ** 2 - 2 * x[1] ** 2 - x[2] ** 2 - x[0] * x[1] - x[0] * x[2], [2] * 3,
     961.7151721, [(0, N)] * 3,
     eq=lambda x: [8 * x[0] + 14 * x[1] + 7 * x[2] - 56, x[0] ** 2 + x[1] ** 2 + x[2] ** 2 - 25])
_add(64, lambda x: 5 * x[0] + 50000 / x[0] + 20 * x[1] + 72000 / x[1] + 10 * x[2] + 144000 / x[2], [1] * 3,
     6299.842428, [(1e-5, N)] * 3, ineq=lambda x: [1 - 4 / x[0] - 32 / x[1] - 120 / x[2]])
_add(65, lambda x: (x[0] - x[1]) ** 2 + (x[0] + x[1] - 10) ** 2 / 9 + (x[2] - 5) ** 2, [-5, 5, 0], 0.9535288567,
     [(-4.5, 4.5), (-4.5, 4.5), (-5, 5)], ineq=lambda x: [48 - x[0] ** 2 - x[1] ** 2 - x[2] ** 2])
_add(66, lambda x: 0.2 * x[2] - 0.8 * x[0], [0, 1.05, 2.9], 0.5181632741, [(0, 100), (0, 100), (0, 10)],
     ineq=lambda x: [x[1] - M.exp(x[0]), x[2] - M.exp(x[1])])


def _phi(t):
    return 0.5 * (1 + M.erf(t / SQ2))


def _hs68_69(a, b, d, n):
    def fun(x):
        return (a * n - (b * (M.exp(x[0]) - 1) - x[2]) * x[3] / (M.exp(x[0]) - 1 + x[3])) / x[0]

    def eq(x):
        return [x[2] - 2 * _phi(-x[1]), x[3] - _phi(-x[1] + d * math.sqrt(n)) - _phi(-x[1] - d * math.sqrt(n))]

    return fun, eq


_f68, _e68 = _hs68_69(1e-4, 1.0, 1.0, 24)
_add(68, _f68, [1] * 4, -0.920425026, [(1e-4, 100), (0, 100), (0, 2), (0, 2)], eq=_e68)
_f69, _e69 = _hs68_69(0.1, 1000.0, 1.0, 4)
_add(69, _f69, [1] * 4, -956.7128867, [(1e-4, 100), (0, 100), (0, 2), (0, 2)], eq=_e69)
_add(71, lambda x: x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2], [1, 5, 5, 1], 17.0140173, [(1, 5)] * 4,
     eq=lambda x: [x[0] ** 2 + x[1] ** 2 + x[2] ** 2 + x[3] ** 2 - 40],
     ineq=lambda x: [x[0] * x[1] * x[2] * x[3] - 25])
_add(72, lambda x: 1 + x[0] + x[1] + x[2] + x[3], [1] * 4, 727.67937, [(0.001, (4 - i) * 1e5) for i in range(4)],
     ineq=lambda x: [0.0401 - 4 / x[0] - 2.25 / x[1] - 1 / x[2] - 0.25 / x[3],
                     0.010085 - 0.16 / x[0] - 0.36 / x[1] - 0.64 / x[2] - 0.64 / x[3]])
_add(73, lambda x: 24.55 * x[0] + 26.75 * x[1] + 39 * x[2] + 40.5 * x[3], [1] * 4, 29.894378, [(0, N)] * 4,
     eq=lambda x: [x[0] + x[1] + x[2] + x[3] - 1],
     ineq=lambda x: [2.3 * x[0] + 5.6 * x[1] + 11.1 * x[2] + 1.3 * x[3] - 5,
                     12 * x[0] + 11.9 * x[1] + 41.8 * x[2] + 52.1 * x[3] - 21
                     - 1.645 * M.sqrt(0.28 * x[0] ** 2 + 0.19 * x[1] ** 2 + 20.5 * x[2] ** 2 + 0.62 * x[3] ** 2)])


def _hs74_75(a):
    def eq(x):
        return [1000 * M.sin(-x[2] - 0.25) + 1000 * M.sin(-x[3] - 0.25) + 894.8 - x[0],
                1000 * M.sin(x[2] - 0.25) + 1000 * M.sin(x[2] - x[3] - 0.25) + 894.8 - x[1],
                1000 * M.sin(x[3] - 0.25) + 1000 * M.sin(x[3] - x[2] - 0.25) + 1294.8]

    def ineq(x):
        return [x[3] - x[2] + a, x[2] - x[3] + a]

    return eq, ineq


def _cost74(x):
    return 3 * x[0] + 1e-6 * x[0] ** 3 + 2 * x[1] + 2e-6 / 3 * x[1] ** 3


_e74, _i74 = _hs74_75(0.55)
_add(74, _cost74, [0] * 4, 5126.4981, [(0, 1200), (0, 1200), (-0.55, 0.55), (-0.55, 0.55)], eq=_e74, ineq=_i74)
_e75, _i75 = _hs74_75(0.48)
_add(75, _cost74, [0] * 4, 5174.4129, [(0, 1200), (0, 1200), (-0.48, 0.48), (-0.48, 0.48)], eq=_e75, ineq=_i75)
_add(76, lambda x: x[0] ** 2 + 0.5 * x[1] ** 2 + x[2] ** 2 + 0.5 * x[3] ** 2 - x[0] * x[2] + x[2] * x[3]
     - x[0] - 3 * x[1] + x[2] - x[3], [0.5] * 4, -4.681818182, [(0, N)] * 4,
     ineq=lambda x: [5 - x[0] - 2 * x[1] - x[2] - x[3], 4 - 3 * x[0] - x[1] - 2 * x[2] + x[3],
                     x[1] + 4 * x[2] - 1.5])
_add(77, lambda x: (x[0] - 1) ** 2 + (x[0] - x[1]) ** 2 + (x[2] - 1) ** 2 + (x[3] - 1) ** 4 + (x[4] - 1) ** 6,
     [2] * 5, 0.2415051288,
     eq=lambda x: [x[0] ** 2 * x[3] + M.sin(x[3] - x[4]) - 2 * SQ2, x[1] + x[2] ** 4 * x[3] ** 2 - 8 - SQ2])


def _eq78(x):
    return [x[0] ** 2 + x[1] ** 2 + x[2] ** 2 + x[3] ** 2 + x[4] ** 2 - 10, x[1] * x[2] - 5 * x[3] * x[4],
            x[0] ** 3 + x[1] ** 3 + 1]


def _prod5(x):
    return x[0] * x[1] * x[2] * x[3] * x[4]


_add(78, _prod5, [-2, 1.5, 2, -1, -1], -2.919700, eq=_eq78)
_add(79, lambda x: (x[0] - 1) ** 2 + (x[0] - x[1]) ** 2 + (x[1] - x[2]) ** 2 + (x[2] - x[3]) ** 4
     + (x[3] - x[4]) ** 4, [2] * 5, 0.0787768209,
     eq=lambda x: [x[0] + x[1] ** 2 + x[2] ** 3 - 2 - 3 * SQ2, x[1] - x[2] ** 2 + x[3] + 2 - 2 * SQ2,
                   x[0] * x[4] - 2])
_B80 = [(-2.3, 2.3)] * 2 + [(-3.2, 3.2)] * 3
_add(80, lambda x: M.exp(_prod5(x)), [-2, 2, 2, -1, -1], 0.0539498478, _B80, eq=_eq78)
_add(81, lambda x: M.exp(_prod5(x)) - 0.5 * (x[0] ** 3 + x[1] ** 3 + 1) ** 2, [-2, 2, 2, -1, -1], 0.0539498478,
     _B80, eq=_eq78)


def _ineq83(x):
    g1 = 85.334407 + 0.0056858 * x[1] * x[4] + 0.0006262 * x[0] * x[3] - 0.0022053 * x[2] * x[4]
    g2 = 80.51249 + 0.0071317 * x[1] * x[4] + 0.0029955 * x[0] * x[1] + 0.0021813 * x[2] ** 2
    g3 = 9.300961 + 0.0047026 * x[2] * x[4] + 0.0012547 * x[0] * x[2] + 0.0019085 * x[2] * x[3]
    return [g1, 92 - g1, g2 - 90, 110 - g2, g3 - 20, 25 - g3]


_add(83, lambda x: 5.3578547 * x[2] ** 2 + 0.8356891 * x[0] * x[4] + 37.293239 * x[0] - 40792.141,
     [78, 33, 27, 27, 27], -30665.53867, [(78, 102), (33, 45), (27, 45), (27, 45), (27, 45)], ineq=_ineq83)

_A86 = [[-16, 2, 0, 1, 0], [0, -2, 0, 4, 2], [-3.5, 0, 2, 0, 0], [0, -2, 0, -4, -1], [0, -9, -2, 1, -2.8],
        [2, 0, -4, 0, 0], [-1, -1, -1, -1, -1], [-1, -2, -3, -2, -1], [1, 2, 3, 4, 5], [1, 1, 1, 1, 1]]
_B86 = [-40, -2, -0.25, -4, -4, -1, -40, -60, 5, 1]
_C86 = [[30, -20, -10, 32, -10], [-20, 39, -6, -31, 32], [-10, -6, 10, -6, -10], [32, -31, -6, 39, -20],
        [-10, 32, -10, -20, 30]]
_D86 = [4, 8, 10, 6, 2]
_E86 = [-15, -27, -36, -18, -12]


def _hs86(x):
    return (sum(_E86[j] * x[j] for j in range(5))
            + sum(_C86[i][j] * x[i] * x[j] for i in range(5) for j in range(5))
            + sum(_D86[j] * x[j] ** 3 for j in range(5)))


_add(86, _hs86, [0, 0, 0, 0, 1], -32.34867897, [(0, N)] * 5,
     ineq=lambda x: [sum(_A86[i][j] * x[j] for j in range(5)) - _B86[i] for i in range(10)])


def _hs93(x):
    s1 = x[0] + x[1] + x[2]
    s2 = x[0] + 1.57 * x[1] + x[3]
    return (0.0204 * x[0] * x[3] * s1 + 0.0187 * x[1] * x[2] * s2 + 0.0607 * x[0] * x[3] * x[4] ** 2 * s1
            + 0.0437 * x[1] * x[2] * x[5] ** 2 * s2)


_add(93, _hs93, [5.54, 4.4, 12.02, 11.82, 0.702, 0.852], 135.075961, [(0, N)] * 6,
     ineq=lambda x: [0.001 * x[0] * x[1] * x[2] * x[3] * x[4] * x[5] - 2.07,
                     1 - 0.00062 * x[0] * x[3] * x[4] ** 2 * (x[0] + x[1] + x[2])
                     - 0.00058 * x[1] * x[2] * x[5] ** 2 * (x[0] + 1.57 * x[1] + x[3])])


def _hs95_98(b, fstar, number):
    def ineq(x):
        return [17.1 * x[0] + 38.2 * x[1] + 204.2 * x[2] + 212.3 * x[3] + 623.4 * x[4] + 1495.5 * x[5]
                - 169 * x[0] * x[2] - 3580 * x[2] * x[4] - 3810 * x[3] * x[4] - 18500 * x[3] * x[5]
                - 24300 * x[4] * x[5] - b[0],
                17.9 * x[0] + 36.8 * x[1] + 113.9 * x[2] + 169.7 * x[3] + 337.8 * x[4] + 1385.2 * x[5]
                - 139 * x[0] * x[2] - 2450 * x[3] * x[4] - 16600 * x[3] * x[5] - 17200 * x[4] * x[5] - b[1],
                -273 * x[1] - 70 * x[3] - 819 * x[4] + 26000 * x[3] * x[4] - b[2],
                159.9 * x[0] - 311 * x[1] + 587 * x[3] + 391 * x[4] + 2198 * x[5] - 14000 * x[0] * x[5] - b[3]]

    _add(number, lambda x: 4.3 * x[0] + 31.8 * x[1] + 63.3 * x[2] + 15.8 * x[3] + 68.5 * x[4] + 4.7 * x[5],
         [0] * 6, fstar, [(0, 0.31), (0, 0.046), (0, 0.068), (0, 0.042), (0, 0.028), (0, 0.0134)], ineq=ineq)


_hs95_98([4.97, -1.88, -29.08, -78.02], 0.015619514, 95)
_hs95_98([4.97, -1.88, -69.08, -118.02], 0.015619514, 96)
_hs95_98([32.97, 25.12, -29.08, -78.02], 3.135809, 97)
# looser than HS097 (b3, b4 lower), so its optimum is no higher; 4.0712 is a local minimum
_hs95_98([32.97, 25.12, -124.08, -173.02], 3.135809, 98)
_add(100, lambda x: (x[0] - 10) ** 2 + 5 * (x[1] - 12) ** 2 + x[2] ** 4 + 3 * (x[3] - 11) ** 2 + 10 * x[4] ** 6
     + 7 * x[5] ** 2 + x[6] ** 4 - 4 * x[5] * x[6] - 10 * x[5] - 8 * x[6], [1, 2, 0, 4, 0, 1, 1], 680.6300573,
     ineq=lambda x: [127 - 2 * x[0] ** 2 - 3 * x[1] ** 4 - x[2] - 4 * x[3] ** 2 - 5 * x[4],
                     282 - 7 * x[0] - 3 * x[1] - 10 * x[2] ** 2 - x[3] + x[4],
                     196 - 23 * x[0] - x[1] ** 2 - 6 * x[5] ** 2 + 8 * x[6],
                     -4 * x[0] ** 2 - x[1] ** 2 + 3 * x[0] * x[1] - 2 * x[2] ** 2 - 5 * x[5] + 11 * x[6]])


def _f104(x):
    return 0.4 * (x[0] / x[6]) ** 0.67 + 0.4 * (x[1] / x[7]) ** 0.67 + 10 - x[0] - x[1]


_add(104, _f104, [6, 3, 0.4, 0.2, 6, 6, 1, 0.5], 3.9511634, [(0.1, 10)] * 8,
     ineq=lambda x: [1 - 0.0588 * x[4] * x[6] - 0.1 * x[0], 1 - 0.0588 * x[5] * x[7] - 0.1 * x[0] - 0.1 * x[1],
                     1 - 4 * x[2] / x[4] - 2 / (x[2] ** 0.71 * x[4]) - 0.0588 * x[6] / x[2] ** 1.3,
                     1 - 4 * x[3] / x[5] - 2 / (x[3] ** 0.71 * x[5]) - 0.0588 * x[7] / x[3] ** 1.3,
                     _f104(x) - 1, 4.2 - _f104(x)])
_add(106, lambda x: x[0] + x[1] + x[2], [5000, 5000, 5000, 200, 350, 150, 225, 425], 7049.2480205,
     [(100, 10000), (1000, 10000), (1000, 10000)] + [(10, 1000)] * 5,
     ineq=lambda x: [1 - 0.0025 * (x[3] + x[5]), 1 - 0.0025 * (x[4] + x[6] - x[3]), 1 - 0.01 * (x[7] - x[4]),
                     x[0] * x[5] - 833.33252 * x[3] - 100 * x[0] + 83333.333,
                     x[1] * x[6] - 1250 * x[4] - x[1] * x[3] + 1250 * x[3],
                     x[2] * x[7] - 1250000 - x[2] * x[4] + 2500 * x[4]])
_add(108, lambda x: -0.5 * (x[0] * x[3] - x[1] * x[2] + x[2] * x[8] - x[4] * x[8] + x[4] * x[7] - x[5] * x[6]),
     [1] * 9, -0.8660254038, [(N, N)] * 8 + [(0, N)],
     ineq=lambda x: [1 - x[2] ** 2 - x[3] ** 2, 1 - x[4] ** 2 - x[5] ** 2, 1 - (x[0] - x[4]) ** 2 - (x[1] - x[5]) ** 2,
                     1 - (x[0] - x[6]) ** 2 - (x[1] - x[7]) ** 2, 1 - (x[2] - x[4]) ** 2 - (x[3] - x[5]) ** 2,
                     1 - (x[2] - x[6]) ** 2 - (x[3] - x[7]) ** 2, x[2] * x[8], x[4] * x[7] - x[5] * x[6],
                     1 - x[8] ** 2, 1 - x[0] ** 2 - (x[1] - x[8]) ** 2, x[0] * x[3] - x[1] * x[2], -x[4] * x[8],
                     1 - x[6] ** 2 - (x[7] - x[8]) ** 2])


def _hs110(x):
    p = 1.0
    for j in range(10):
        p = p * x[j]
    return sum(M.log(x[j] - 2) ** 2 + M.log(10 - x[j]) ** 2 for j in range(10)) - p ** 0.2


_add(110, _hs110, [9] * 10, -45.77846971, [(2.001, 9.999)] * 10)
_C111 = [-6.089, -17.164, -34.054, -5.914, -24.721, -14.986, -24.1, -10.708, -26.662, -22.179]


def _hs111(x):
    e = [M.exp(x[j]) for j in range(10)]
    s = sum(e)
    return sum(e[j] * (_C111[j] + x[j] - M.log(s)) for j in range(10))


_add(111, _hs111, [-2.3] * 10, -47.76109026, [(-100, 100)] * 10,
     eq=lambda x: [M.exp(x[0]) + 2 * M.exp(x[1]) + 2 * M.exp(x[2]) + M.exp(x[5]) + M.exp(x[9]) - 2,
                   M.exp(x[3]) + 2 * M.exp(x[4]) + M.exp(x[5]) + M.exp(x[6]) - 1,
                   M.exp(x[2]) + M.exp(x[6]) + M.exp(x[7]) + 2 * M.exp(x[8]) + M.exp(x[9]) - 1])


def _hs112(x):
    s = sum(x[k] for k in range(10))
    return sum(x[j] * (_C111[j] + M.log(x[j] / s)) for j in range(10))


_add(112, _hs112, [0.1] * 10, -47.76109026, [(1e-6, N)] * 10,
     eq=lambda x: [x[0] + 2 * x[1] + 2 * x[2] + x[5] + x[9] - 2, x[3] + 2 * x[4] + x[5] + x[6] - 1,
                   x[2] + x[6] + x[7] + 2 * x[8] + x[9] - 1])
_add(113, lambda x: x[0] ** 2 + x[1] ** 2 + x[0] * x[1] - 14 * x[0] - 16 * x[1] + (x[2] - 10) ** 2
     + 4 * (x[3] - 5) ** 2 + (x[4] - 3) ** 2 + 2 * (x[5] - 1) ** 2 + 5 * x[6] ** 2 + 7 * (x[7] - 11) ** 2
     + 2 * (x[8] - 10) ** 2 + (x[9] - 7) ** 2 + 45, [2, 3, 5, 5, 1, 2, 7, 3, 6, 10], 24.3062091,
     ineq=lambda x: [105 - 4 * x[0] - 5 * x[1] + 3 * x[6] - 9 * x[7], -10 * x[0] + 8 * x[1] + 17 * x[6] - 2 * x[7],
                     8 * x[0] - 2 * x[1] - 5 * x[8] + 2 * x[9] + 12,
                     -3 * (x[0] - 2) ** 2 - 4 * (x[1] - 3) ** 2 - 2 * x[2] ** 2 + 7 * x[3] + 120,
                     -5 * x[0] ** 2 - 8 * x[1] - (x[2] - 6) ** 2 + 2 * x[3] + 40,
                     -0.5 * (x[0] - 8) ** 2 - 2 * (x[1] - 4) ** 2 - 3 * x[4] ** 2 + x[5] + 30,
                     -x[0] ** 2 - 2 * (x[1] - 2) ** 2 + 2 * x[0] * x[1] - 14 * x[4] + 6 * x[5],
                     3 * x[0] - 6 * x[1] - 12 * (x[8] - 8) ** 2 + 7 * x[9]])


def _ineq114(x):
    a, b = 0.99, 0.9
    g1 = 35.82 - 0.222 * x[9] - b * x[8]
    g2 = -133 + 3 * x[6] - a * x[9]
    g5 = 1.12 * x[0] + 0.13167 * x[0] * x[7] - 0.00667 * x[0] * x[7] ** 2 - a * x[3]
    g6 = 57.425 + 1.098 * x[7] - 0.038 * x[7] ** 2 + 0.325 * x[5] - a * x[6]
    return [g1, g2, -g1 + x[8] * (1 / b - b), -g2 + (1 / a - a) * x[9], g5, g6, -g5 + (1 / a - a) * x[3],
            -g6 + (1 / a - a) * x[6]]


_add(114, lambda x: 5.04 * x[0] + 0.035 * x[1] + 10 * x[2] + 3.36 * x[4] - 0.063 * x[3] * x[6],
     [1745, 12000, 110, 3048, 1974, 89.2, 92.8, 8, 3.6, 145], -1768.80696,
     [(1e-5, 2000), (1e-5, 16000), (1e-5, 120), (1e-5, 5000), (1e-5, 2000), (85, 93), (90, 95), (3, 12),
      (1.2, 4), (145, 162)],
     eq=lambda x: [1.22 * x[3] - x[0] - x[4], 98000 * x[2] / (x[3] * x[8] + 1000 * x[2]) - x[5],
                   (x[1] + x[4]) / x[0] - x[7]],
     ineq=_ineq114)


def _ineq116(x):
    a, b, c, d, e, f = 0.002, 1.262626, 1.231059, 0.03475, 0.975, 0.00975
    return [x[2] - x[1], x[1] - x[0], 1 - a * x[6] + a * x[7], x[10] + x[11] + x[12] - 50,
            x[12] - b * x[9] + c * x[2] * x[9], x[4] - d * x[1] - e * x[1] * x[4] + f * x[1] ** 2,
            x[5] - d * x[2] - e * x[2] * x[5] + f * x[2] ** 2, x[3] - d * x[0] - e * x[0] * x[3] + f * x[0] ** 2,
            x[11] - b * x[8] + c * x[1] * x[8], x[10] - b * x[7] + c * x[0] * x[7],
            x[4] * x[6] - x[0] * x[7] - x[3] * x[6] + x[3] * x[7],
            1 - a * (x[1] * x[8] + x[4] * x[7] - x[0] * x[7] - x[5] * x[8]) - x[4] - x[5],
            x[1] * x[8] - x[2] * x[9] - x[5] * x[8] - 500 * x[1] + 500 * x[5] + x[1] * x[9],
            x[1] - 0.9 - a * (x[1] * x[9] - x[2] * x[9]), 250 - x[10] - x[11] - x[12]]


_add(116, lambda x: x[10] + x[11] + x[12], [0.5, 0.8, 0.9, 0.1, 0.14, 0.5, 489, 80, 650, 450, 150, 150, 150],
     97.5884089,
     [(0.1, 1), (0.1, 1), (0.1, 1), (1e-4, 0.1), (0.1, 0.9), (0.1, 0.9), (0.1, 1000), (0.1, 1000), (500, 1000),
      (0.1, 500), (1, 150), (1e-4, 150), (1e-4, 150)], ineq=_ineq116)


def _hs117(x):
    return (-sum(_B86[j] * x[j] for j in range(10))
            + sum(_C86[k][j] * x[10 + k] * x[10 + j] for k in range(5) for j in range(5))
            + 2 * sum(_D86[j] * x[10 + j] ** 3 for j in range(5)))


_add(117, _hs117, [0.001] * 6 + [60] + [0.001] * 8, 32.34867897, [(0, N)] * 15,
     ineq=lambda x: [2 * sum(_C86[k][j] * x[10 + k] for k in range(5)) + 3 * _D86[j] * x[10 + j] ** 2 + _E86[j]
                     - sum(_A86[k][j] * x[k] for k in range(10)) for j in range(5)])


def _ineq118(x):
    out = []
    for j in range(1, 5):
        for k, width in ((0, 13), (1, 14), (2, 13)):
            v = x[3 * j + k] - x[3 * j - 3 + k] + 7
            out += [v, width - v]
    out += [x[0] + x[1] + x[2] - 60, x[3] + x[4] + x[5] - 50, x[6] + x[7] + x[8] - 70,
            x[9] + x[10] + x[11] - 85, x[12] + x[13] + x[14] - 100]
    return out


_add(118, lambda x: sum(2.3 * x[3 * k] + 1e-4 * x[3 * k] ** 2 + 1.7 * x[3 * k + 1] + 1e-4 * x[3 * k + 1] ** 2
                        + 2.2 * x[3 * k + 2] + 1.5e-4 * x[3 * k + 2] ** 2 for k in range(5)),
     [20, 55, 15, 20, 60, 20, 20, 60, 20, 20, 60, 20, 20, 60, 20], 664.8204500,
     [(8, 21), (43, 57), (3, 16)] + [(0, 90), (0, 120), (0, 60)] * 4, ineq=_ineq118)


def names() -> Sequence[str]:
    return sorted(PROBLEMS)


#: A result reaches the optimum when its objective is at most this relative
#: distance above `fstar` (relative to max(1, |fstar|)) ...
F_TOL = 1e-5
#: ... and no constraint or bound is violated by more than this.
VIOLATION_TOL = 1e-6


def violation(p: Problem, x) -> float:
    """The largest violation of the constraints and bounds of `p` at `x`."""
    worst = 0.0
    if p.eq is not None:
        worst = max([worst] + [abs(v) for v in p.eq(x)])
    if p.ineq is not None:
        worst = max([worst] + [-v for v in p.ineq(x)])
    for v, (lo, hi) in zip(x, p.bounds or []):
        if lo is not None:
            worst = max(worst, lo - v)
        if hi is not None:
            worst = max(worst, v - hi)
    return worst


def reached(p: Problem, x, f: float) -> bool:
    """Whether `(x, f)` reaches the published optimum of `p` (feasible, objective at most F_TOL above)."""
    if f is None or not math.isfinite(f):
        return False
    try:
        feasible = violation(p, x) <= VIOLATION_TOL
        f_at_x = p.fun(x)
    except (ValueError, OverflowError, ZeroDivisionError):
        return False
    # a feasible point below the published optimum counts (HS002's published
    # point is a local minimum; a lower one exists)
    close = f - p.fstar <= F_TOL * max(1.0, abs(p.fstar)) and abs(f_at_x - f) <= F_TOL * max(1.0, abs(f))
    return feasible and close

"""Hock–Schittkowski test problems in SciPy form, coded independently of the Rust set.

Source: W. Hock, K. Schittkowski, "Test Examples for Nonlinear Programming
Codes", Lecture Notes in Economics and Mathematical Systems 187, Springer 1981.
Each entry: objective, gradient, constraints ('ineq' means g(x) >= 0), bounds,
standard start x0, published optimum f* and x*.
"""

import math

import numpy as np

INF = None


def _p(fun, jac, x0, fstar, xstar, constraints=(), bounds=None):
    return dict(fun=fun, jac=jac, x0=np.array(x0, float), fstar=fstar, xstar=np.array(xstar, float),
                constraints=list(constraints), bounds=bounds)


PROBLEMS = {
    "hs006": _p(
        lambda x: (1 - x[0]) ** 2,
        lambda x: np.array([-2 * (1 - x[0]), 0.0]),
        [-1.2, 1.0], 0.0, [1.0, 1.0],
        [dict(type="eq", fun=lambda x: 10 * (x[1] - x[0] ** 2), jac=lambda x: np.array([[-20 * x[0], 10.0]]))],
    ),
    "hs007": _p(
        lambda x: math.log(1 + x[0] ** 2) - x[1],
        lambda x: np.array([2 * x[0] / (1 + x[0] ** 2), -1.0]),
        [2.0, 2.0], -math.sqrt(3), [0.0, math.sqrt(3)],
        [dict(type="eq", fun=lambda x: (1 + x[0] ** 2) ** 2 + x[1] ** 2 - 4,
              jac=lambda x: np.array([[4 * x[0] * (1 + x[0] ** 2), 2 * x[1]]]))],
    ),
    "hs014": _p(
        lambda x: (x[0] - 2) ** 2 + (x[1] - 1) ** 2,
        lambda x: np.array([2 * (x[0] - 2), 2 * (x[1] - 1)]),
        [2.0, 2.0], 9 - 2.875 * math.sqrt(7), [0.5 * (math.sqrt(7) - 1), 0.25 * (math.sqrt(7) + 1)],
        [dict(type="ineq", fun=lambda x: -0.25 * x[0] ** 2 - x[1] ** 2 + 1,
              jac=lambda x: np.array([[-0.5 * x[0], -2 * x[1]]])),
         dict(type="eq", fun=lambda x: x[0] - 2 * x[1] + 1, jac=lambda x: np.array([[1.0, -2.0]]))],
    ),
    "hs021": _p(
        lambda x: 0.01 * x[0] ** 2 + x[1] ** 2 - 100,
        lambda x: np.array([0.02 * x[0], 2 * x[1]]),
        [-1.0, -1.0], -99.96, [2.0, 0.0],
        [dict(type="ineq", fun=lambda x: 10 * x[0] - x[1] - 10, jac=lambda x: np.array([[10.0, -1.0]]))],
        [(2, 50), (-50, 50)],
    ),
    "hs028": _p(
        lambda x: (x[0] + x[1]) ** 2 + (x[1] + x[2]) ** 2,
        lambda x: np.array([2 * (x[0] + x[1]), 2 * (x[0] + x[1]) + 2 * (x[1] + x[2]), 2 * (x[1] + x[2])]),
        [-4.0, 1.0, 1.0], 0.0, [0.5, -0.5, 0.5],
        [dict(type="eq", fun=lambda x: x[0] + 2 * x[1] + 3 * x[2] - 1, jac=lambda x: np.array([[1.0, 2.0, 3.0]]))],
    ),
    "hs035": _p(
        lambda x: 9 - 8 * x[0] - 6 * x[1] - 4 * x[2] + 2 * x[0] ** 2 + 2 * x[1] ** 2 + x[2] ** 2
        + 2 * x[0] * x[1] + 2 * x[0] * x[2],
        lambda x: np.array([-8 + 4 * x[0] + 2 * x[1] + 2 * x[2], -6 + 4 * x[1] + 2 * x[0], -4 + 2 * x[2] + 2 * x[0]]),
        [0.5, 0.5, 0.5], 1.0 / 9.0, [4 / 3, 7 / 9, 4 / 9],
        [dict(type="ineq", fun=lambda x: 3 - x[0] - x[1] - 2 * x[2], jac=lambda x: np.array([[-1.0, -1.0, -2.0]]))],
        [(0, INF)] * 3,
    ),
    "hs040": _p(
        lambda x: -x[0] * x[1] * x[2] * x[3],
        lambda x: -np.array([x[1] * x[2] * x[3], x[0] * x[2] * x[3], x[0] * x[1] * x[3], x[0] * x[1] * x[2]]),
        [0.8] * 4, -0.25, [2 ** (-1 / 3), 2 ** (-1 / 2), 2 ** (-11 / 12), 2 ** (-1 / 4)],
        [dict(type="eq", fun=lambda x: np.array([x[0] ** 3 + x[1] ** 2 - 1, x[0] ** 2 * x[3] - x[2], x[3] ** 2 - x[1]]),
              jac=lambda x: np.array([[3 * x[0] ** 2, 2 * x[1], 0, 0], [2 * x[0] * x[3], 0, -1, x[0] ** 2],
                                      [0, -1, 0, 2 * x[3]]], float))],
    ),
    "hs044": _p(
        lambda x: x[0] - x[1] - x[2] - x[0] * x[2] + x[0] * x[3] + x[1] * x[2] - x[1] * x[3],
        lambda x: np.array([1 - x[2] + x[3], -1 + x[2] - x[3], -1 - x[0] + x[1], x[0] - x[1]]),
        [0.0] * 4, -15.0, [0.0, 3.0, 0.0, 4.0],
        [dict(type="ineq",
              fun=lambda x: np.array([8 - x[0] - 2 * x[1], 12 - 4 * x[0] - x[1], 12 - 3 * x[0] - 4 * x[1],
                                      8 - 2 * x[2] - x[3], 8 - x[2] - 2 * x[3], 5 - x[2] - x[3]]),
              jac=lambda x: -np.array([[1, 2, 0, 0], [4, 1, 0, 0], [3, 4, 0, 0], [0, 0, 2, 1], [0, 0, 1, 2],
                                       [0, 0, 1, 1]], float))],
        [(0, INF)] * 4,
    ),
    "hs071": _p(
        lambda x: x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
        lambda x: np.array([x[3] * (2 * x[0] + x[1] + x[2]), x[0] * x[3], x[0] * x[3] + 1, x[0] * (x[0] + x[1] + x[2])]),
        [1.0, 5.0, 5.0, 1.0], 17.0140172891, [1.0, 4.74299963, 3.82114998, 1.37940829],
        [dict(type="ineq", fun=lambda x: x[0] * x[1] * x[2] * x[3] - 25,
              jac=lambda x: np.array([[x[1] * x[2] * x[3], x[0] * x[2] * x[3], x[0] * x[1] * x[3], x[0] * x[1] * x[2]]])),
         dict(type="eq", fun=lambda x: np.sum(x**2) - 40, jac=lambda x: 2 * x.reshape(1, 4))],
        [(1, 5)] * 4,
    ),
    "hs076": _p(
        lambda x: x[0] ** 2 + 0.5 * x[1] ** 2 + x[2] ** 2 + 0.5 * x[3] ** 2 - x[0] * x[2] + x[2] * x[3]
        - x[0] - 3 * x[1] + x[2] - x[3],
        lambda x: np.array([2 * x[0] - x[2] - 1, x[1] - 3, 2 * x[2] - x[0] + x[3] + 1, x[3] + x[2] - 1]),
        [0.5] * 4, -4.681818181818, [0.2727273, 2.090909, 0.0, 0.5454545],
        [dict(type="ineq",
              fun=lambda x: np.array([5 - x[0] - 2 * x[1] - x[2] - x[3], 4 - 3 * x[0] - x[1] - 2 * x[2] + x[3],
                                      x[1] + 4 * x[2] - 1.5]),
              jac=lambda x: np.array([[-1, -2, -1, -1], [-3, -1, -2, 1], [0, 1, 4, 0]], float))],
        [(0, INF)] * 4,
    ),
}

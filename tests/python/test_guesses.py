"""Typed guesses (vmc.guesses): the same solves as the names and dicts they stand for,
bad values named by their field, pickle round trips."""

import json
import math
import pickle

import numpy as np
import pytest

import vmc
from test_errors import _rejected, breakwell, breakwell_solution  # noqa: F401 (the fixtures)


def _same_solve(a, b):
    assert a.status == b.status and a.cost == b.cost
    assert a.stats["iterations"] == b.stats["iterations"]
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.controls, b.controls)


@pytest.fixture(scope="module")
def robot():
    return vmc.scenarios.robot(case=1)


@pytest.fixture(scope="module")
def robot_solution(robot):
    sol = vmc.solve(robot, vmc.Baseline(), nodes=15)
    assert sol.success
    return sol


def test_route_and_straight_line_are_the_names(robot):
    default = vmc.solve(robot, vmc.Baseline(), nodes=15)
    _same_solve(vmc.solve(robot, vmc.Baseline(), nodes=15, guess=vmc.Route()), default)
    _same_solve(vmc.solve(robot, vmc.Baseline(), nodes=15, guess="route"), default)
    line = vmc.solve(robot, vmc.Baseline(), nodes=15, guess="straight_line")
    _same_solve(vmc.solve(robot, vmc.Baseline(), nodes=15, guess=vmc.StraightLine()), line)
    assert (vmc.Route().spec(), vmc.StraightLine().spec()) == ("route", "straight_line")


def test_a_route_rank_starts_from_that_route(breakwell):
    problem = vmc.scenarios.robot(case=3)
    assert vmc.Route(rank=0).spec() == "route" and vmc.Route(rank=2).spec() == {"route_rank": 2}
    _same_solve(vmc.solve(problem, vmc.Bvmc(), nodes=15, guess=vmc.Route(rank=0)),
                vmc.solve(problem, vmc.Bvmc(), nodes=15))
    second = vmc.solve(problem, vmc.Bvmc(), nodes=15, guess=vmc.Route(rank=1))
    _same_solve(second, vmc.solve(problem, vmc.Bvmc(), nodes=15, guess={"route_rank": 1}))
    # another route, another start: not the default's path
    first = vmc.solve(problem, vmc.Bvmc(), nodes=15)
    assert not np.allclose(second.positions, first.positions, atol=1e-3)
    # Breakwell's double integrator is not planar: one route, the straight line
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=8, guess=vmc.Route(rank=1)), "guess.route_rank")
    for bad in (-1, 1.5, True, "1"):
        _rejected(lambda: vmc.Route(rank=bad), "guess.rank")


def test_waypoints_give_the_solve_of_their_dict(robot, robot_solution):
    # a waypoint on the converged path: the solve from it converges too
    points = robot_solution.positions[[5, 9]]
    typed = vmc.solve(robot, vmc.Baseline(), nodes=15, guess=vmc.Waypoints(points))
    assert typed.success
    _same_solve(typed, vmc.solve(robot, vmc.Baseline(), nodes=15, guess={"waypoints": points.tolist()}))
    _same_solve(typed, vmc.solve(robot, vmc.Baseline(), nodes=15, guess={"path": points.tolist()}))
    polyline = vmc.solve(robot, vmc.Baseline(), nodes=15, guess=vmc.Polyline(points))
    _same_solve(polyline, vmc.solve(robot, vmc.Baseline(), nodes=15, guess={"polyline": points.tolist()}))
    # the two forms are different guesses (corners rounded and timed, or not)
    assert vmc.Waypoints(points).spec() == {"waypoints": points.tolist()}
    assert vmc.Polyline(points).spec() == {"polyline": points.tolist()}


def test_trajectory_and_warm_start_give_the_solves_of_their_dicts(breakwell, breakwell_solution):
    coarse = breakwell_solution  # 10 nodes
    assert coarse.success
    traj = vmc.Trajectory(coarse.times, coarse.states, coarse.controls)
    untyped = {"trajectory": {"times": coarse.times.tolist(), "states": coarse.states.tolist(),
                              "controls": coarse.controls.tolist()}}
    assert traj.spec() == untyped
    _same_solve(vmc.solve(breakwell, vmc.Baseline(), nodes=12, guess=traj),
                vmc.solve(breakwell, vmc.Baseline(), nodes=12, guess=untyped))
    warm = vmc.solve(breakwell, vmc.Baseline(), nodes=12, guess=vmc.WarmStart(coarse))
    _same_solve(warm, vmc.solve(breakwell, vmc.Baseline(), nodes=12,
                                guess={"solution": json.loads(coarse.to_json())}))
    # from the solution at its own node count the SQP starts at its optimum and stays there
    again = vmc.solve(breakwell, vmc.Baseline(), nodes=10, guess=vmc.WarmStart(coarse))
    assert again.success and again.cost == pytest.approx(coarse.cost, rel=1e-9)


def test_solve_many_takes_typed_guesses_one_or_one_per_problem(robot, robot_solution):
    points = robot_solution.positions[[7]]
    problems = [robot, robot]
    typed = vmc.solve_many(problems, vmc.Baseline(), 15, guess=[vmc.Waypoints(points), vmc.StraightLine()],
                           workers=1, progress=False)
    untyped = vmc.solve_many(problems, vmc.Baseline(), 15, guess=[{"waypoints": points.tolist()}, "straight_line"],
                             workers=1, progress=False)
    for a, b in zip(typed, untyped):
        _same_solve(a, b)
    one = vmc.solve_many(problems, vmc.Baseline(), 15, guess=vmc.Waypoints(points), workers=1, progress=False)
    for a in one:
        _same_solve(a, typed[0])


def test_bad_values_name_their_field():
    exc = _rejected(lambda: vmc.Waypoints([(1.0, 2.0), (3.0, 4.0), (5.0, math.nan)]), "guess.points[2][1]")
    assert exc.expected == "finite"
    _rejected(lambda: vmc.Waypoints([(1.0, 2.0), (3.0, 4.0), (5.0,)]), "guess.points[2]")
    _rejected(lambda: vmc.Polyline([(1.0, 2.0), "ab"]), "guess.points[1]")
    _rejected(lambda: vmc.Polyline([()]), "guess.points[0]")
    _rejected(lambda: vmc.Waypoints([(1.0, True)]), "guess.points[0][1]")
    _rejected(lambda: vmc.Waypoints(7), "guess.points")
    _rejected(lambda: vmc.Trajectory([0.0], [[0.0]], [[0.0]]), "guess.times")
    _rejected(lambda: vmc.Trajectory([0.0, 1.0, 1.0], [[0.0]] * 3, [[0.0]] * 3), "guess.times[2]")
    _rejected(lambda: vmc.Trajectory([0.0, math.inf], [[0.0]] * 2, [[0.0]] * 2), "guess.times[1]")
    _rejected(lambda: vmc.Trajectory([0.0, 1.0], [[0.0]] * 3, [[0.0]] * 2), "guess.states")
    _rejected(lambda: vmc.Trajectory([0.0, 1.0], [[0.0], [0.0]], [[0.0], [0.0, 1.0]]), "guess.controls[1]")
    _rejected(lambda: vmc.WarmStart({"times": []}), "guess.solution")


def test_a_guess_of_no_known_form_names_the_argument(breakwell):
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=8, guess=3), "guess")
    problems = [breakwell, breakwell]
    _rejected(lambda: vmc.solve_many(problems, vmc.Baseline(), 8, guess=3, progress=False), "guess")
    _rejected(lambda: vmc.solve_many(problems, vmc.Baseline(), 8, guess=[vmc.Route(), 3], progress=False),
              "guess[1]")
    # a non-finite number in a dict guess names the guess, not the problem
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=8, guess={"polyline": [[math.nan]]}), "guess")
    # what depends on the problem is the core's check: a 3-D waypoint of a planar problem
    _rejected(lambda: vmc.solve(vmc.scenarios.robot(1), vmc.Baseline(), nodes=8,
                                guess=vmc.Waypoints([(1.0, 2.0, 3.0)])), "guess.waypoints[0]")


def test_a_sweep_given_as_a_dict_takes_a_typed_guess():
    import vmc.sweep

    config = {"scenario": {"generator": "breakwell", "l": 1 / 9},
              "solve": {"methods": ["baseline"], "nodes": [8], "guess": vmc.StraightLine()}}
    typed = vmc.sweep.run(config, progress=False)
    config["solve"]["guess"] = "straight_line"
    assert [r["cost"] for r in vmc.sweep.run(config, progress=False)] == [r["cost"] for r in typed]
    config["solve"]["guess"] = 3
    _rejected(lambda: vmc.sweep.run(config, progress=False), "solve.guess")


def test_typed_guesses_pickle(breakwell_solution):
    guesses = [vmc.Route(), vmc.Route(rank=3), vmc.StraightLine(), vmc.Waypoints([(1.0, 2.0), (3.0, 4.0)]), vmc.Polyline([(0.1,)]),
               vmc.Trajectory([0.0, 0.5, 1.0], np.zeros((3, 2)), np.ones((3, 1)))]
    for g in guesses:
        back = pickle.loads(pickle.dumps(g))
        assert back == g and type(back) is type(g) and back.spec() == g.spec()
        assert hash(back) == hash(g)
    warm = vmc.WarmStart(breakwell_solution)
    back = pickle.loads(pickle.dumps(warm))
    assert isinstance(back, vmc.WarmStart) and back.spec() == warm.spec()
    # values are kept as given, as floats, and cannot be changed afterwards
    w = vmc.Waypoints(np.array([[1, 2]]))
    assert w.points == ((1.0, 2.0),) and isinstance(w.points[0][0], float)
    with pytest.raises(AttributeError):
        w.points = ()  # type: ignore[misc]


def test_distributed_solve_many_takes_typed_guesses(breakwell):
    distributed = pytest.importorskip("distributed")
    import vmc.distributed

    problems = [breakwell, breakwell]
    guesses = [vmc.StraightLine(), vmc.Polyline([(0.05,)])]
    local = vmc.solve_many(problems, vmc.Baseline(), 8, guess=["straight_line", {"polyline": [[0.05]]}],
                           progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as cluster, distributed.Client(cluster) as client:
        remote = vmc.distributed.solve_many(problems, vmc.Baseline(), 8, guess=guesses, client=client,
                                            chunk_size=1, progress=False)
    for a, b in zip(local, remote):
        _same_solve(a, b)

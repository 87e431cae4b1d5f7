"""vmc.solve_many: the single solves, in order, each item isolated; pickling; random fields."""

import io
import math
import pickle

import numpy as np
import pytest

import vmc


def _same(a: vmc.Solution, b: vmc.Solution) -> None:
    assert a.status == b.status
    assert math.copysign(1.0, a.cost) == math.copysign(1.0, b.cost)
    assert np.float64(a.cost).tobytes() == np.float64(b.cost).tobytes()
    assert np.float64(a.tf).tobytes() == np.float64(b.tf).tobytes()
    assert a.stats["iterations"] == b.stats["iterations"]
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.controls, b.controls)


@pytest.fixture(scope="module")
def fields():
    return [vmc.scenarios.random_field(seed) for seed in range(6)]


def test_solve_many_is_the_single_solves_in_order(fields):
    method = vmc.Bvmc(reference=vmc.scenarios.ROBOT_BVMC_REFERENCE)
    batch = vmc.solve_many(fields, method, 12, workers=2)
    assert len(batch) == len(fields)
    for problem, got in zip(fields, batch):
        assert isinstance(got, vmc.Solution) and got.problem is problem
        _same(got, vmc.solve(problem, method, 12))


def test_methods_and_nodes_per_item_and_one_worker():
    problems = [vmc.scenarios.breakwell(0.1), vmc.scenarios.robot(1), vmc.scenarios.breakwell(0.2)]
    methods = [vmc.Baseline(), vmc.Vmc(reference=(130.0, -120.0)), vmc.Bvmc()]
    nodes = [15, 10, 12]
    two = vmc.solve_many(problems, methods, nodes, workers=2)
    one = vmc.solve_many(problems, methods, nodes, workers=1)
    for p, m, k, a, b in zip(problems, methods, nodes, two, one):
        single = vmc.solve(p, m, k)
        _same(a, single)
        _same(b, single)
        assert a.method == single.method and len(a.times) == k


def test_a_failing_item_does_not_stop_the_others():
    problems = [vmc.scenarios.breakwell(l) for l in (0.1, 0.2, 0.3)]
    out = vmc.solve_many(problems, vmc.Baseline(), [12, 1, 12], workers=2)
    assert isinstance(out[0], vmc.Solution) and out[0].success
    assert isinstance(out[1], vmc.InvalidInputError) and isinstance(out[1], ValueError)
    assert "nodes" in str(out[1])
    assert isinstance(out[2], vmc.Solution) and out[2].success
    with pytest.raises(vmc.InvalidInputError, match="nodes"):
        vmc.solve_many(problems, vmc.Baseline(), [12, 1, 12], errors="raise")


def test_a_callback_exception_comes_back_on_its_item():
    problems = [vmc.scenarios.breakwell(l) for l in (0.1, 0.2, 0.3, 0.4)]
    seen = []

    def callback(index, solution):
        seen.append(index)
        if index == 2:
            raise KeyError("item two")

    out = vmc.solve_many(problems, vmc.Baseline(), 10, workers=2, callback=callback)
    assert sorted(seen) == [0, 1, 2, 3]
    assert isinstance(out[2], KeyError) and out[2].solution.success
    assert all(isinstance(out[i], vmc.Solution) and out[i].success for i in (0, 1, 3))


def test_no_progress_bar_off_a_terminal(capsys):
    problems = [vmc.scenarios.breakwell(0.1)] * 3
    vmc.solve_many(problems, vmc.Baseline(), 10, progress=True)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("kwargs, field", [
    (dict(problems=[vmc.scenarios.breakwell(0.1), "robot"]), "problems[1]"),
    (dict(nodes=[10, 12, 14]), "nodes"),
    (dict(nodes=[10, 0]), "nodes[1]"),
    (dict(workers=0), "workers"),
    (dict(method=[vmc.Baseline()] * 3), "method"),
    (dict(method=vmc.Bvmc(gauge="sideways")), "gauge"),
    (dict(errors="ignore"), "errors"),
    (dict(multistart=-1), "multistart"),
])
def test_bad_arguments_name_the_field(kwargs, field):
    args = dict(problems=[vmc.scenarios.breakwell(0.1)] * 2, method=vmc.Baseline(), nodes=10)
    args.update(kwargs)
    with pytest.raises(vmc.InvalidInputError, match=field.replace("[", r"\[")):
        vmc.solve_many(args.pop("problems"), args.pop("method"), args.pop("nodes"), **args)


def test_empty_batch():
    assert vmc.solve_many([], vmc.Baseline(), 10) == []


# ------------------------------------------------------------------ pickling


def test_problems_pickle_to_the_same_problem():
    custom = vmc.Problem(vmc.DoubleIntegrator(2), tf_guess=2.0, tf_bounds=(0.5, None),
                         initial_position=[0, 0], initial_velocity=[0, 0], final_position=[1, 1 / 3],
                         state_bounds=[(None, None), (-1, 2), (None, 0.5), (-math.inf, math.inf)],
                         obstacles=[vmc.Circle((0.5, 0.2), 0.1, buffer=0.01),
                                    vmc.Polygon([(0.7, 0.7), (0.8, 0.7), (0.8, 0.8)])],
                         vehicle_radius=0.02)
    for p in [vmc.scenarios.robot(3), vmc.scenarios.snell(), vmc.scenarios.breakwell(1 / 9), custom,
              vmc.scenarios.random_field(7)]:
        q = pickle.loads(pickle.dumps(p))
        assert isinstance(q, vmc.Problem) and q.to_dict() == p.to_dict()
        assert vmc.Problem.from_dict(p.to_dict()).to_dict() == p.to_dict()
        r = pickle.loads(pickle.dumps(p._inner))
        assert r.to_json() == p._inner.to_json()


def test_methods_pickle():
    for m in [vmc.Baseline(), vmc.Vmc(reference=(1.0, 2.0), optimize_reference=True),
              vmc.Bvmc(degree=4, control_points=5, gauge="basis"), vmc.Sequential(max_iterations=3)]:
        assert pickle.loads(pickle.dumps(m)) == m


def test_solutions_pickle_to_the_bit_and_resolve_the_same():
    problem = vmc.scenarios.robot(1)
    sol = vmc.solve(problem, vmc.Bvmc(reference=vmc.scenarios.ROBOT_BVMC_REFERENCE), 10, multistart=1)
    back = pickle.loads(pickle.dumps(sol))
    _same(back, sol)
    assert back.to_json() == sol.to_json()
    assert back.attempts == sol.attempts and back.stats == sol.stats
    np.testing.assert_array_equal(back.control_points, sol.control_points)
    _same(vmc.solve(back.problem, vmc.Baseline(), 10), vmc.solve(problem, vmc.Baseline(), 10))


# ------------------------------------------------------------- random fields


def test_random_fields_are_seeded_blocked_and_clear():
    a, b = vmc.scenarios.random_field(3), vmc.scenarios.random_field(3)
    assert a.to_dict() == b.to_dict()
    assert a.to_dict() != vmc.scenarios.random_field(4).to_dict()
    for seed in range(20):
        p = vmc.scenarios.random_field(seed, obstacles=6, radius=(0.4, 1.2), corridor=0.25)
        circles = [(np.array(o["center"]), o["radius"]) for o in p.obstacles]
        assert len(circles) == 6
        line = np.linspace([1.0, 1.0], [9.0, 9.0], 400)
        assert any((np.linalg.norm(line - c, axis=1) < r).any() for c, r in circles)
        start, waypoint, goal = map(np.array, vmc.scenarios.random_field_corridor(
            seed, obstacles=6, radius=(0.4, 1.2), corridor=0.25))
        path = np.vstack([np.linspace(start, waypoint, 200), np.linspace(waypoint, goal, 200)])
        for c, r in circles:
            assert (np.linalg.norm(path - c, axis=1) >= r + 0.25 - 1e-9).all()


@pytest.mark.parametrize("kwargs, field", [
    (dict(obstacles=0), "obstacles"), (dict(radius=(1.0, 0.5)), "radius"),
    (dict(corridor=-1.0), "corridor"), (dict(radius=(0.5, float("nan"))), "random_field"),
    (dict(seed=-1), "seed"),
])
def test_random_field_rejects_bad_settings(kwargs, field):
    seed = kwargs.pop("seed", 0)
    with pytest.raises(vmc.InvalidInputError, match=field):
        vmc.scenarios.random_field(seed, **kwargs)


def test_unconverged_and_sequential_solutions_pickle():
    problem = vmc.scenarios.random_field(1)
    stopped = vmc.solve(problem, vmc.Baseline(), 10, options={"sqp": {"max_iter": 2}})
    assert not stopped.success
    sequential = vmc.solve(problem, vmc.Sequential(vmc=vmc.Vmc(reference=(130.0, -120.0)), max_iterations=1), 10)
    for sol in (stopped, sequential):
        back = pickle.loads(pickle.dumps(sol))
        assert back.to_json() == sol.to_json() and back.status == sol.status


def test_the_gil_is_released_while_the_batch_solves(fields):
    import threading

    method = vmc.Bvmc(reference=vmc.scenarios.ROBOT_BVMC_REFERENCE)
    done = threading.Event()
    out = []

    def work():
        out.extend(vmc.solve_many(fields * 2, method, 15, workers=1))
        done.set()

    ticks = 0
    worker = threading.Thread(target=work)
    worker.start()
    while not done.is_set():
        ticks += 1
        done.wait(0.001)
    worker.join()
    assert len(out) == 2 * len(fields) and ticks > 10

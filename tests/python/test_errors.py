"""Every core error variant that Python can reach, as the exception Python sees.

Each test builds one bad input from Python and pins the exception type and its
``field`` (and ``expected`` / ``got`` where the core knows them).

Variants no Python input reaches, and why:

- ``ProblemError::NonFinite``, ``ModelError::NonFinite``, ``GeometryError::NonFinite``,
  ``CollocationError::NonFiniteNode``: every number of a problem or a solution
  crosses as JSON, which has no NaN or infinity; Python rejects them before the
  core (``field == "problem"``).
- ``ProblemError::ModelSize``: the built-in models check their own sizes first
  (``DoubleIntegrator.dim`` in 1..=3 is ``ModelError::OutOfRange``); only a
  custom Rust model can be too large.
- ``CollocationError::LengthMismatch`` and ``DerivativeOrder``,
  ``BSplineError::LengthMismatch``: the bound functions size the buffers
  themselves; interpolant derivatives and control vectors are not bound.
- ``SolutionError::Geometry``: the dense check's geometry errors need
  non-finite or mismatched positions, which neither a solve nor JSON produces
  (the transcriptions skip the check of a non-finite iterate; were it to fail
  there, it would be ``SolverError``, as it is about the solver's values).
- ``LemmaError::TooFewNodes`` (and ``SplineLemmaError::Pcp`` of it): the
  transcriptions check the same minimum first (``TranscribeError::TooFewNodes``).
- ``LemmaError::Singular``: a singular boundary-condition system at an iterate,
  a numerical failure (mapped to ``SolverError``) with no input that reliably
  causes it.
- ``BatchError::Panicked`` (a panic is a bug), ``BatchError::Cancelled``
  (Ctrl-C raises ``KeyboardInterrupt`` for the whole call, not per item),
  ``BatchSetupError::Pool`` (the system refusing threads): map to ``SolverError``.
- ``EvalError``: a callback's exception is re-raised unchanged, and
  ``Unsupported`` is handled inside the SQP.
- ``McError``: the motion-camouflage inversion is not bound.
"""

import json
import pickle

import numpy as np
import pytest

import vmc
from vmc import _vmc

U = dict(initial_position=[0.0, 0.0], final_position=[9.0, 9.0], tf_guess=10.0)


def _rejected(call, field, expected=None, got=None):
    """Runs ``call``, expects an InvalidInputError naming ``field``, returns it."""
    with pytest.raises(vmc.InvalidInputError) as info:
        call()
    exc = info.value
    assert exc.field == field
    if expected is not None:
        assert exc.expected == expected
    if got is not None:
        if isinstance(got, float) and np.isnan(got):
            assert isinstance(exc.got, float) and np.isnan(exc.got)
        else:
            assert exc.got == got
    assert exc.reason and exc.reason in str(exc)
    return exc


@pytest.fixture(scope="module")
def breakwell():
    return vmc.scenarios.breakwell(1 / 9)


@pytest.fixture(scope="module")
def breakwell_solution(breakwell):
    return vmc.solve(breakwell, vmc.Baseline(), nodes=10)


@pytest.fixture(scope="module")
def rest_to_rest():
    """A 2-D double integrator with prescribed end velocities (the lemmas' case)."""
    return vmc.Problem(vmc.DoubleIntegrator(2), tf=1.0, cost="control_effort", cost_weights=[1.0, 1.0],
                       initial_position=[0.0, 0.0], initial_velocity=[0.0, 0.0],
                       final_position=[1.0, 1.0], final_velocity=[0.0, 0.0])


def test_invalid_input_error_is_a_value_error_with_attributes():
    assert issubclass(vmc.InvalidInputError, ValueError)
    assert issubclass(vmc.SolverError, RuntimeError)
    plain = vmc.InvalidInputError("from Python")
    assert (plain.field, plain.expected, plain.got, plain.reason) == (None, None, None, None)
    assert (vmc.SolverError("x").solution, vmc.SolverError("x").status) == (None, None)
    with pytest.raises(ValueError, match="initial.position"):
        vmc.Problem(vmc.DoubleIntegrator(1), initial_position=[0.0, 0.0], final_position=[1.0], tf=1.0)


def test_the_attributes_survive_pickling():
    """Errors cross to worker processes (vmc.distributed) as pickles."""
    exc = _rejected(lambda: vmc.bspline_knots(3, 2), "n_control", expected=(4, None), got=2)
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is vmc.InvalidInputError and str(back) == str(exc)
    assert (back.field, back.expected, back.got, back.reason) == (exc.field, exc.expected, exc.got, exc.reason)


# CollocationError


def test_collocation_degree_out_of_range():
    exc = _rejected(lambda: vmc.lgl(0), "n", got=0)
    assert exc.expected[0] == 1 and exc.expected[1] >= 100


def test_collocation_invalid_interval():
    _rejected(lambda: vmc.lgl(4, interval=(1.0, 0.0)), "interval", expected="finite with t0 < tf", got=(1.0, 0.0))


def test_collocation_no_nodes(breakwell_solution):
    data = json.loads(breakwell_solution.to_json())
    data.update(times=[], states=[], controls=[], positions=[], velocities=[])
    empty = _vmc.solution_from_json(json.dumps(data))
    _rejected(lambda: empty.sample([0.5]), "solution.times", expected=(1, None), got=0)


def test_collocation_duplicate_nodes(breakwell_solution):
    data = json.loads(breakwell_solution.to_json())
    data["times"][1] = data["times"][0]
    repeated = _vmc.solution_from_json(json.dumps(data))
    _rejected(lambda: repeated.sample([0.5]), "solution.times[1]", got=data["times"][0])


def test_collocation_non_finite_point(breakwell_solution):
    _rejected(lambda: breakwell_solution.sample([0.5, float("nan")]), "times", expected="finite", got=float("nan"))


def test_a_solution_read_back_has_one_row_per_node(breakwell_solution):
    """The binding's own check: ragged node arrays would make the core panic."""
    data = json.loads(breakwell_solution.to_json())
    data["states"][3] = [0.0]
    _rejected(lambda: _vmc.solution_from_json(json.dumps(data)), "solution.states[3]", expected=2, got=1)
    data = json.loads(breakwell_solution.to_json())
    data["controls"] = data["controls"][:3]
    _rejected(lambda: _vmc.solution_from_json(json.dumps(data)), "solution.controls", expected=10, got=3)


# BSplineError


def test_bspline_degree_too_high():
    exc = _rejected(lambda: vmc.bspline_knots(100, 200), "degree", got=100)
    assert exc.expected[0] == 0 and exc.expected[1] < 100


def test_bspline_too_few_control_points():
    _rejected(lambda: vmc.bspline_knots(3, 2), "n_control", expected=(4, None), got=2)


def test_bspline_invalid_interval():
    _rejected(lambda: vmc.bspline_knots(3, 5, interval=(1.0, 0.0)), "interval", got=(1.0, 0.0))


def test_bspline_time_out_of_range():
    _rejected(lambda: vmc.bspline_basis(3, 5, [0.5, 2.0]), "t", expected=(0.0, 1.0), got=2.0)


# GeometryError (as the problem sees it: inside the obstacle that has it)


def test_geometry_out_of_range():
    _rejected(lambda: vmc.Problem(vmc.Unicycle(), obstacles=[vmc.Circle((5.0, 5.0), -1.0)], **U),
              "obstacles[0].radius", expected="non-negative", got=-1.0)
    _rejected(lambda: vmc.Problem(vmc.Unicycle(), vehicle_radius=-1.0, **U), "vehicle_radius", got=-1.0)


def test_geometry_too_few_vertices():
    _rejected(lambda: vmc.Problem(vmc.Unicycle(), obstacles=[vmc.Polygon([(1, 1), (2, 2)])], **U),
              "obstacles[0].vertices", expected=(3, None), got=2)


def test_geometry_non_convex():
    dent = vmc.Polygon([(0, 0), (4, 0), (1, 1), (0, 4)])
    _rejected(lambda: vmc.Problem(vmc.Unicycle(), obstacles=[dent], **U), "obstacles[0].vertices[2]",
              expected="convex")


def test_geometry_degenerate():
    repeated = vmc.Polygon([(0, 0), (4, 0), (4, 0), (0, 4)])
    _rejected(lambda: vmc.Problem(vmc.Unicycle(), obstacles=[repeated], **U), "obstacles[0].vertices[1]")


def _with_moving_disc(disc):
    data = vmc.Problem(vmc.Unicycle(), **U).to_dict()
    data["moving_obstacles"] = [disc]
    return lambda: vmc.Problem.from_dict(data)


def test_geometry_too_few_samples():
    _rejected(_with_moving_disc({"times": [], "points": [], "radius": 1.0}), "moving_obstacles[0].times",
              expected=(1, None), got=0)


def test_geometry_length_mismatch():
    _rejected(_with_moving_disc({"times": [0.0, 1.0], "points": [[20.0, 20.0]], "radius": 1.0}),
              "moving_obstacles[0].points", expected=2, got=1)


# ModelError, ProblemError


def test_model_out_of_range():
    _rejected(lambda: vmc.Problem(vmc.Boat(speed=-1.0), **U), "model.speed", expected="positive", got=-1.0)
    _rejected(lambda: vmc.Problem(vmc.DoubleIntegrator(4), initial_position=[0.0] * 4, final_position=[1.0] * 4),
              "model.dim", got=4.0)


def test_model_empty_bound():
    _rejected(lambda: vmc.Problem(vmc.Unicycle(), state_bounds=[(1.0, 0.0), (None, None), (None, None)], **U),
              "state_bounds[0]", expected="lower <= upper", got=(1.0, 0.0))


def test_problem_empty_bound():
    _rejected(lambda: vmc.Problem(vmc.Unicycle(), tf_bounds=(2.0, 1.0), **U), "final_time", got=(2.0, 1.0))


def test_problem_dimension():
    _rejected(lambda: vmc.Problem(vmc.DoubleIntegrator(1), initial_position=[0.0, 0.0], final_position=[1.0],
                                  tf=1.0), "initial.position", expected=1, got=2)


def test_problem_inside_obstacle():
    exc = _rejected(lambda: vmc.Problem(vmc.Unicycle(), obstacles=[vmc.Circle((0.0, 0.0), 1.0)], **U),
                    "initial.position")
    assert exc.reason == "lies inside obstacles[0]"


def test_problem_invalid():
    _rejected(lambda: vmc.scenarios.breakwell(-1.0), "initial.position[0]")


# TranscribeError and the errors it wraps (SolutionError, SettingsError, the lemmas)


def test_transcribe_too_few_nodes(breakwell):
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=2), "nodes", expected=(4, None), got=2)


def test_transcribe_guess(breakwell):
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=10, guess={"waypoints": [[0.0, 1.0, 2.0]]}),
              "guess.waypoints[0]")


def test_transcribe_collocation(breakwell):
    exc = _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=100_000), "nodes", got=100_000)
    assert exc.expected[0] == 2 and exc.expected[1] < 100_000


def test_solution_tolerance(breakwell):
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=10, options={"check_tolerance": {"obstacle": -1.0}}),
              "check_tolerance.obstacle", expected="non-negative", got=-1.0)


def test_solution_too_few_samples(breakwell):
    exc = _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=10, options={"dense_samples": 1}),
                    "dense_samples", got=1)
    assert exc.expected[0] > 1 and exc.expected[1] is None


def test_settings_invalid(breakwell):
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=10, options={"sqp": {"tol": -1.0}}), "sqp.tol")
    _rejected(lambda: vmc.minimize(lambda x: x[0] ** 2, [1.0], options={"tol": -1.0}), "tol")


def test_transcribe_unsupported(breakwell_solution):
    _rejected(lambda: vmc.certify(breakwell_solution, vmc.CertifySettings(active_tol=-1.0)), "certify.active_tol")
    _rejected(lambda: vmc.solve(vmc.scenarios.robot(1), vmc.Bvmc(degree=0), nodes=10), "degree")


def test_lemma_degenerate(rest_to_rest):
    """The reference point on the prey's start: no component determines the PCPs (Remark 3.3)."""
    _rejected(lambda: vmc.solve(rest_to_rest, vmc.Vmc(reference=(0.0, 0.0)), nodes=8), "reference_point")


def test_spline_lemma_pcp(rest_to_rest):
    _rejected(lambda: vmc.solve(rest_to_rest, vmc.Bvmc(reference=(0.0, 0.0)), nodes=10), "reference_point")


def test_spline_lemma_too_few_control_points(rest_to_rest):
    _rejected(lambda: vmc.solve(rest_to_rest, vmc.Bvmc(degree=2, control_points=3), nodes=10), "control_points",
              expected=(4, None), got=3)


# BatchError


def test_batch_item_transcribe_error_carries_its_field(breakwell):
    ok, bad = vmc.solve_many([breakwell, breakwell], vmc.Baseline(), nodes=[10, 2])
    assert ok.success
    assert isinstance(bad, vmc.InvalidInputError) and bad.field == "nodes" and bad.got == 2
    _rejected(lambda: _vmc.solve_many([breakwell._inner] * 2, ['{"method": "baseline"}'] * 3, [10]), "methods",
              got=3)


# The binding's own validation


def test_the_bindings_own_checks_name_their_field(breakwell):
    _rejected(lambda: vmc.scenarios.robot(4), "case", expected=(1, 3), got=4)
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=0), "nodes", expected=(1, None))
    _rejected(lambda: _vmc._minimize(lambda x: x[0] ** 2, [1.0], lb=[1.0, 2.0]), "lb", expected=1, got=2)
    _rejected(lambda: vmc.minimize(lambda x: x[0] ** 2, [1.0, 2.0], jac=lambda x: [1.0]), "jac", expected=2, got=1)
    _rejected(lambda: vmc.minimize(lambda x: x[0] ** 2, [1.0], options={"hessian": "newton"}), "hessian",
              got="newton")
    _rejected(lambda: vmc.Problem.from_dict({"model": {"model": "unicycle"}, "colour": 1}), "colour")
    _rejected(lambda: vmc.solve(breakwell, vmc.Baseline(), nodes=10, options={"step_bound": False}), "options")


# raise_on_failure


def test_raise_on_failure_attaches_the_best_iterate(breakwell):
    few = {"sqp": {"max_iter": 1}}
    quiet = vmc.solve(breakwell, vmc.Baseline(), nodes=10, options=few)
    assert quiet.status == vmc.Status.MAX_ITERATIONS and not quiet.success
    with pytest.raises(vmc.SolverError) as info:
        vmc.solve(breakwell, vmc.Baseline(), nodes=10, options=few, raise_on_failure=True)
    exc = info.value
    assert isinstance(exc.solution, vmc.Solution) and exc.solution.problem is breakwell
    assert exc.status == vmc.Status.MAX_ITERATIONS == exc.solution.status
    assert str(exc).startswith("MaxIterations") and quiet.message in str(exc)
    np.testing.assert_array_equal(exc.solution.states, quiet.states)
    solved = vmc.solve(breakwell, vmc.Baseline(), nodes=10, raise_on_failure=True)
    assert solved.success


def test_raise_on_failure_counts_a_violation_between_nodes_as_a_failure():
    problem, method = vmc.scenarios.robot(case=2), vmc.Vmc(reference=(150.0, -160.0), straight_line_prey=True)
    with pytest.raises(vmc.SolverError) as info:
        vmc.solve(problem, method, nodes=25, raise_on_failure=True, options={"clearance_rounds": 0})
    assert info.value.status == vmc.Status.VIOLATED_BETWEEN_NODES
    assert info.value.solution.converged_at_nodes

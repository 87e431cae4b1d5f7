"""Problems, vmc.solve, solutions, plots and the command line from Python."""

import json
import math
import threading

import numpy as np
import pytest

import vmc
import vmc.cli
import vmc.plot


def test_breakwell_baseline_reaches_the_analytic_optimum():
    sol = vmc.solve(vmc.scenarios.breakwell(1 / 9), vmc.Baseline(), nodes=25)
    assert sol.status == vmc.Status.SOLVED and sol.success
    assert sol.cost == pytest.approx(vmc.scenarios.breakwell_optimum(1 / 9), rel=1e-3)
    assert vmc.scenarios.breakwell_optimum(1 / 9) == pytest.approx(4.0)
    assert sol.times.shape == (25,) and sol.states.shape == (25, 2) and sol.controls.shape == (25, 1)
    assert sol.state_names[0] == "x" and sol.tf == pytest.approx(1.0)
    assert sol.dimensions["parameters"] > 0


def test_rest_to_rest_double_integrator_from_the_python_api():
    """min ½∫u² with x'' = u from rest at 0 to rest at 1 in unit time: u = 6 − 12t, J = 6."""
    problem = vmc.Problem(vmc.DoubleIntegrator(1), tf=1.0, cost="control_effort", cost_weights=[1.0],
                          initial_position=[0.0], initial_velocity=[0.0],
                          final_position=[1.0], final_velocity=[0.0])
    sol = vmc.solve(problem, vmc.Baseline(), nodes=12)
    assert sol.success
    assert sol.cost == pytest.approx(6.0, rel=1e-8)
    np.testing.assert_allclose(sol.controls[:, 0], 6.0 - 12.0 * sol.times, atol=1e-6)


def test_sample_reproduces_the_nodes_and_json_round_trips():
    sol = vmc.solve(vmc.scenarios.breakwell(1 / 3), vmc.Baseline(), nodes=15)
    states, controls = sol.sample(sol.times)
    np.testing.assert_allclose(states, sol.states, atol=1e-12)
    np.testing.assert_allclose(controls, sol.controls, atol=1e-12)
    data = json.loads(sol.to_json())
    assert data["cost"] == pytest.approx(sol.cost) and data["status"] == "Solved"
    assert "Solution(method='baseline'" in repr(sol)


def test_dense_check_sees_the_state_bound_between_nodes():
    sol = vmc.solve(vmc.scenarios.breakwell(1 / 9), vmc.Baseline(), nodes=25)
    t = np.linspace(0.0, 1.0, 2001)
    states, _ = sol.sample(t)
    worst = states[:, 0].max() - 1 / 9
    bounds = sol.check["bounds"]
    reported = max((b["amount"] for b in bounds), default=0.0)
    assert reported == pytest.approx(max(worst, 0.0), rel=0.05, abs=1e-9)


def test_robot_scenario_problem_description():
    problem = vmc.scenarios.robot(3)
    assert len(problem.obstacles) == 4
    assert {o["shape"] for o in problem.obstacles} == {"circle"}
    assert "unicycle" in repr(problem)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(initial_position=[math.nan, 0.0], final_position=[1.0, 1.0]), "finite"),
        (dict(initial_position=[0.0, 0.0, 0.0], final_position=[1.0, 1.0]), "initial.position"),
        (dict(initial_position=[0.0, 0.0], final_position=[1.0, 1.0],
              obstacles=[vmc.Circle((5.0, 5.0), -1.0)]), r"obstacles\[0\]"),
        (dict(initial_position=[5.0, 5.0], final_position=[9.0, 9.0],
              obstacles=[vmc.Circle((5.0, 5.0), 1.0)]), "inside obstacles"),
        (dict(initial_position=[0.0, 0.0], final_position=[1.0, 1.0], control_bounds=[(1.0, 0.0), (0, 1)]),
         "control_bounds"),
    ],
)
def test_bad_problems_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        vmc.Problem(vmc.Unicycle(), tf_guess=10.0, **kwargs)


def test_bad_nodes_and_cases_are_value_errors():
    with pytest.raises(ValueError, match="nodes"):
        vmc.solve(vmc.scenarios.breakwell(), vmc.Baseline(), nodes=0)
    with pytest.raises(ValueError, match="nodes"):
        vmc.solve(vmc.scenarios.breakwell(), vmc.Baseline(), nodes=2)
    with pytest.raises(ValueError, match="case"):
        vmc.scenarios.robot(4)


def test_misspelt_options_are_value_errors():
    bw = vmc.scenarios.breakwell()
    # a setting at the wrong level, and a misspelt one, are named
    with pytest.raises(ValueError, match="step_bound"):
        vmc.solve(bw, vmc.Baseline(), nodes=10, options={"step_bound": False})
    with pytest.raises(ValueError, match="max_iterations"):
        vmc.solve(bw, vmc.Baseline(), nodes=10, options={"sqp": {"max_iterations": 5}})
    ok = vmc.solve(bw, vmc.Baseline(), nodes=10, options={"sqp": {"step_bound": False}})
    assert ok.success


def test_solves_run_in_threads():
    results = []

    def work():
        results.append(vmc.solve(vmc.scenarios.breakwell(1 / 3), vmc.Baseline(), nodes=15).cost)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 3 and all(c == pytest.approx(2.0, rel=1e-6) for c in results)


def test_plot_returns_a_figure_with_the_trajectory_and_histories():
    import matplotlib

    matplotlib.use("Agg")
    problem = vmc.Problem(vmc.Unicycle(), tf_guess=150.0, initial_position=[1.0, 1.0], final_position=[9.0, 9.0],
                          control_bounds=[(-0.1, 0.1), (-2.35, 2.35)],
                          obstacles=[vmc.Polygon([(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)], buffer=0.2)])
    sol = vmc.solve(problem, vmc.Baseline(), nodes=12, multistart=4)
    fig = vmc.plot.plot(sol)
    assert len(fig.axes) == 1 + 5  # the path, then 3 states and 2 controls
    fig = vmc.plot.time_histories(vmc.solve(vmc.scenarios.breakwell(), vmc.Baseline(), nodes=10))
    assert len(fig.axes) == 3


def test_command_line_summary_json_and_plot(tmp_path, capsys):
    png = tmp_path / "bw.png"
    assert vmc.cli.main(["solve", "breakwell", "--nodes", "20", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "status      Solved" in out and "cost" in out
    assert png.stat().st_size > 10_000
    assert vmc.cli.main(["solve", "breakwell", "--nodes", "20", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "Solved"
    assert vmc.cli.main(["solve", "breakwell", "--nodes", "1"]) == 2


def test_vmc_agrees_with_the_baseline_on_breakwell():
    """One position state: the VMC subspace is the full space (Sec. 3.4), the
    same NLP as the baseline in other coordinates, so the two agree to the
    SQP's tolerance (6.9e-13 measured in the Rust test)."""
    problem = vmc.scenarios.breakwell(1 / 9)
    exact = {"sqp": {"hessian": "Exact"}}
    ours = vmc.solve(problem, vmc.Vmc(), nodes=25, options=exact)
    base = vmc.solve(problem, vmc.Baseline(), nodes=25)
    assert ours.success and base.success
    assert ours.cost == pytest.approx(base.cost, rel=1e-8)
    assert ours.cost == pytest.approx(4.0, rel=1e-3)
    assert ours.pcps.shape == (25,) and ours.prey.shape == (25, 1)
    assert base.pcps is None


def test_vmc_robot_case_1_with_the_dissertation_reference_point():
    sol = vmc.solve(vmc.scenarios.robot(1), vmc.Vmc(reference=(130.0, -120.0)), nodes=25, multistart=4)
    assert sol.success
    # no better than our baseline on the same problem minus its discretization error (its change
    # from 25 to 50 nodes), and within Table 8.2's VMC index 121.02
    own = vmc.solve(vmc.scenarios.robot(1), vmc.Baseline(), nodes=25, multistart=4)
    fine = vmc.solve(vmc.scenarios.robot(1), vmc.Baseline(), nodes=50, multistart=4)
    assert own.success and fine.success
    assert own.tf - abs(own.tf - fine.tf) <= sol.tf <= 121.0189
    np.testing.assert_allclose(sol.reference_point, [130.0, -120.0])
    # Eq. 2.1 holds at the nodes
    ref = sol.reference_point
    np.testing.assert_allclose(sol.positions, ref + sol.pcps[:, None] * (sol.prey - ref), atol=1e-9)


def test_vmc_rejects_an_optimized_reference_without_a_start():
    with pytest.raises(ValueError, match="reference"):
        vmc.solve(vmc.scenarios.robot(1), vmc.Vmc(optimize_reference=True), nodes=10)


def test_status_names_match_the_core():
    assert {s.value for s in vmc.Status} == set(vmc._vmc.STATUS_NAMES)


def test_a_stored_solution_without_its_sqp_status_is_unsolved_not_converged():
    """``Unsolved`` is the core's default status: a solution file that does not record
    the SQP's status reads back as such, not as a success nor as ``InvalidProblem``."""
    assert "Unsolved" in vmc._vmc.STATUS_NAMES and vmc.Status.UNSOLVED == "Unsolved"
    problem = vmc.scenarios.breakwell(1 / 9)
    sol = vmc.solve(problem, vmc.Baseline(), nodes=10)
    assert sol.success and sol.stats.sqp_status == vmc.Status.SOLVED
    data = json.loads(sol.to_json())
    del data["stats"]["sqp_status"]
    stored = vmc.Solution(vmc._vmc.solution_from_json(json.dumps(data)), problem)
    assert stored.stats.sqp_status == vmc.Status.UNSOLVED
    assert not stored.converged_at_nodes


def test_a_path_through_an_obstacle_between_nodes_is_not_a_success():
    """Polynomial VMC on robot Case 2 from the straight line converges at the nodes
    on a path through C2 between them: ``ViolatedBetweenNodes``, not a success."""
    problem = vmc.scenarios.robot(case=2)
    method = vmc.Vmc(reference=(150.0, -160.0))  # Sec. 8.2, Case 2
    nodal = {"clearance_rounds": 0}  # no obstacle rows between the nodes: the status is the subject
    sol = vmc.solve(problem, method, nodes=25, guess="straight_line", options=nodal)
    assert sol.status == vmc.Status.VIOLATED_BETWEEN_NODES and not sol.success
    assert sol.stats["sqp_status"] == "Solved"
    assert "obstacle" in sol.message and sol.max_penetration > 1.0
    off = {"check_tolerance": {"obstacle": 1e9, "bound": 1e9}}  # the tests off
    same = vmc.solve(problem, method, nodes=25, guess="straight_line", options=off)
    assert same.status == vmc.Status.SOLVED and same.cost == sol.cost
    with pytest.raises(vmc.InvalidInputError, match="check_tolerance.obstacle"):
        vmc.solve(problem, method, nodes=25, options={"check_tolerance": {"obstacle": -1.0}})


def test_the_default_guess_is_the_best_route_around_the_obstacles():
    """Without a guess every method starts from the shortest route around the
    obstacles: on robot Case 2 the baseline, which from the straight line through
    the obstacle centres stops ``LocallyInfeasible`` at once, reaches the best
    known minimum (t_f 121.26 s at 25 nodes, the tables' and the multistart's).
    The obstacle rows predicted along the route's arcs only add constraints
    between the nodes: the default is at or just above that nodal minimum,
    which the solve without them reaches."""
    problem = vmc.scenarios.robot(case=2)
    stuck = vmc.solve(problem, vmc.Baseline(), nodes=25, guess="straight_line")
    assert not stuck.success
    nodal = vmc.solve(problem, vmc.Baseline(), nodes=25, options={"predict_clearance": False})
    assert nodal.status == vmc.Status.SOLVED
    assert nodal.tf == pytest.approx(121.2607, rel=1e-5)
    sol = vmc.solve(problem, vmc.Baseline(), nodes=25)
    assert sol.status == vmc.Status.SOLVED
    assert nodal.tf - 1e-9 <= sol.tf <= nodal.tf * (1 + 5e-4)
    assert sol.max_penetration < 0.01 * 2.0
    # and the 16 best routes find nothing better
    best = vmc.solve(problem, vmc.Baseline(), nodes=25, multistart=16)
    assert best.tf == pytest.approx(sol.tf, rel=1e-6)


def test_free_prey_solves_snells_river_where_the_straight_line_prey_cannot():
    """In the strong current the straight-line prey leaves more equality rows than
    variables, named in the status; a free prey (six displacements) solves it
    within 1 % of the baseline at the same nodes."""
    problem = vmc.scenarios.snell()
    reference = vmc.scenarios.SNELL_REFERENCE
    base = vmc.solve(problem, vmc.Baseline(), nodes=20)
    assert base.success
    line = vmc.solve(problem, vmc.Vmc(reference=reference), nodes=20)
    assert line.status == "LocallyInfeasible" and "over-determined" in line.message, line.message
    free = vmc.solve(problem, vmc.Vmc(reference=reference, prey_modes=6), nodes=20)
    assert free.success, free.message
    assert abs(free.tf - base.tf) <= 0.01 * base.tf
    assert free.max_penetration < 1e-6


@pytest.mark.parametrize("kwargs", [dict(prey_modes=0), dict(prey_modes=True), dict(prey_modes=2.5),
                                    dict(prey_modes=2, prey_coefficients=[[0.0], [0.0]])])
def test_free_prey_rejects_bad_modes(kwargs):
    with pytest.raises(vmc.InvalidInputError) as exc:
        vmc.Vmc(**kwargs).spec()
    assert exc.value.field == "prey_modes"


def test_a_users_waypoints_are_a_route_and_a_warm_start_keeps_the_obstacle_rows():
    """``{'waypoints': ...}`` goes through the default route's smoothing and
    timing: BVMC on robot Case 3 from points along the default's path reaches
    the default's minimum. A warm start from that
    solution brings its obstacle rows between the nodes: without clearance
    rounds it is still ``Solved``, on the same path."""
    problem = vmc.scenarios.robot(case=3)
    route = vmc.solve(problem, vmc.Bvmc(), nodes=25)
    assert route.status == vmc.Status.SOLVED
    assert route.stats["clearance_rows"] > 0
    # a user's few waypoints along that route
    corners = [[float(v) for v in p] for p in route.positions[4:24:5]]
    theirs = vmc.solve(problem, vmc.Bvmc(), nodes=25, guess={"waypoints": corners})
    assert theirs.status == vmc.Status.SOLVED
    assert theirs.tf == pytest.approx(route.tf, rel=1e-4)
    # (the iteration bound against the default is the Rust test's, from the
    # best route's corners; these are points along the solved path)
    warm = vmc.solve(problem, vmc.Bvmc(), nodes=25,
                     guess={"solution": json.loads(route.to_json())},
                     options={"clearance_rounds": 0})
    assert warm.status == vmc.Status.SOLVED
    assert warm.stats["clearance"] == route.stats["clearance"]
    assert warm.tf == pytest.approx(route.tf, rel=1e-6)


def test_vmcs_prey_follows_the_route_by_default():
    # robot Case 2 at 25 nodes: the straight-line prey fixes the pace along the line and the
    # detours cost about 10 % more than our baseline; the prey on the route gets within 1 %
    problem = vmc.scenarios.robot(2)
    base = vmc.solve(problem, vmc.Baseline(), nodes=25)
    on_route = vmc.solve(problem, vmc.Vmc(), nodes=25)
    straight = vmc.solve(problem, vmc.Vmc(straight_line_prey=True), nodes=25)
    assert base.success and on_route.success and straight.success
    assert vmc.Vmc().spec()["prey"] == {"prey": "guess"}
    # (VMC's nodal problem is not the baseline's: they differ by the discretization, ~1e-4 here)
    assert 0.999 * base.tf <= on_route.tf <= 1.01 * base.tf
    assert straight.tf > 1.05 * base.tf

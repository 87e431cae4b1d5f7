"""Sequential VMC (Algorithm 4.1) and the full-space check (Lemma 3.7) from Python."""

import json

import numpy as np
import pytest

import vmc
import vmc.cli
import vmc.plot


@pytest.fixture(scope="module")
def robot_sequential():
    # every run up to the limit (no stop on small gains), so that the history has six rows
    method = vmc.Sequential(vmc=vmc.Vmc(reference=(130.0, -120.0)), max_iterations=5, improvement_tol=0.0)
    return vmc.solve(vmc.scenarios.robot(1), method, nodes=10, multistart=4)


def test_sequential_runs_never_get_worse(robot_sequential):
    sol = robot_sequential
    assert sol.converged_at_nodes and sol.method == "sequential"
    h = sol.history
    assert isinstance(h, vmc.SequentialHistory)
    assert len(h) == 6 and h.stop == "iteration_limit"
    assert list(h.iteration) == list(range(6))
    assert np.all(np.diff(h.tf) <= 0.0) and h.tf[-1] < h.tf[0]
    assert h.tf[-1] == pytest.approx(sol.tf, rel=1e-12)
    for column in (h.cost, h.nlp_time, h.derivative_time, h.lp_time, h.xi, h.residual):
        assert column.shape == (6,) and np.all(np.isfinite(column))
    assert h.xi[0] == 0.0 and np.all(h.xi[1:] > 0.0)
    assert np.all(h.lp_z[:-1] < 0.0) and np.isnan(h.lp_z[-1])
    assert h.total_time >= h.nlp_time.sum()
    assert "stop: iteration_limit" in h.table()


def test_sequential_solution_is_a_vmc_trajectory(robot_sequential):
    sol = robot_sequential
    ref = sol.reference_point
    assert sol.pcps.shape == (10,) and sol.prey.shape == (10, 2)
    np.testing.assert_allclose(sol.positions, ref + sol.pcps[:, None] * (sol.prey - ref), atol=1e-9)
    # the prey moved off the straight line from (1, 1) to (9, 9)
    assert np.max(np.abs(sol.prey[:, 0] - sol.prey[:, 1])) > 1e-3
    assert json.loads(sol.to_json())["extras"]["kind"] == "sequential"


def test_certify_breakwell_robot_and_baseline():
    bw = vmc.scenarios.breakwell(1 / 9)
    v = vmc.solve(bw, vmc.Vmc(), nodes=25, options={"sqp": {"hessian": "Exact"}})
    c = vmc.certify(v)
    assert isinstance(c, vmc.Certificate)
    assert c.optimal and c.verdict == "optimal" and c.residual_nnls < 1e-3
    assert c.active and all(a["kind"] == "state_upper" for a in c.active)
    assert c.settings == vmc.CertifySettings()
    robot = vmc.scenarios.robot(2)
    worse = vmc.solve(robot, vmc.Vmc(reference=(150.0, -160.0)), nodes=10, multistart=4)
    c = vmc.certify(worse)
    assert not c.optimal and c.residual_nnls > 1e-2
    # certify checks the nodal NLP: no obstacle rows between the nodes, whose multipliers it would miss
    nodal = {"clearance_rounds": 0}
    base = vmc.solve(robot, vmc.Baseline(), nodes=10, guess={"solution": json.loads(worse.to_json())}, options=nodal)
    assert base.converged_at_nodes and base.tf < worse.tf
    c = vmc.certify(base, vmc.CertifySettings(stationarity_tol=1e-6))
    assert c.optimal and c.settings.stationarity_tol == 1e-6
    with pytest.raises(ValueError, match="active_tol"):
        vmc.certify(base, vmc.CertifySettings(active_tol=-1.0))


@pytest.mark.parametrize("kwargs, match", [
    ({"xi_min": 0.0}, "xi_min"),
    ({"step": -0.1}, "step"),
    ({"warm_hessian": "newton"}, "warm_hessian"),
    ({"max_iterations": -1}, "max_iterations"),
])
def test_bad_sequential_settings_are_value_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        vmc.solve(vmc.scenarios.breakwell(), vmc.Sequential(**kwargs), nodes=10)


def test_history_plot_and_command_line(robot_sequential, capsys):
    import matplotlib

    matplotlib.use("Agg")
    fig = vmc.plot.history(robot_sequential)
    assert len(fig.axes) == 2
    assert len(fig.axes[0].lines[0].get_xdata()) == len(robot_sequential.history)
    with pytest.raises(ValueError, match="sequential"):
        vmc.plot.history(vmc.solve(vmc.scenarios.breakwell(), vmc.Baseline(), nodes=8))
    # on the nodal NLP (no rows between the nodes) 10 nodes cut into C1
    # between them: exit status 3
    assert vmc.cli.main(["solve", "robot", "--case", "1", "--method", "sequential", "--nodes", "10",
                         "--iterations", "3", "--clearance-rounds", "0"]) == 3
    out = capsys.readouterr().out
    assert "method      sequential" in out and "3 iterations" in out and "stop: iteration_limit" in out
    assert vmc.cli.main(["solve", "robot", "--method", "sequential", "--iterations", "-1"]) == 2

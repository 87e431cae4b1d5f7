"""B-spline augmented VMC (Ch. 5) and Snell's river (Sec. 8.1) from Python and the command line."""

import json

import numpy as np
import pytest

import vmc
import vmc.cli
import vmc.plot


def _snell_bvmc(**kwargs):
    degree, control_points = vmc.scenarios.SNELL_BVMC
    return vmc.Bvmc(degree=degree, control_points=control_points, reference=vmc.scenarios.SNELL_REFERENCE, **kwargs)


def test_snell_bvmc_within_one_percent_of_the_baseline():
    problem = vmc.scenarios.snell()
    guess = vmc.scenarios.snell_guess()
    base = vmc.solve(problem, vmc.Baseline(), nodes=15, guess=guess)
    ours = vmc.solve(problem, _snell_bvmc(), nodes=15, guess=guess)
    assert base.success and ours.success
    # Table 8.1: baseline 6.329424 at 15 nodes, BVMC within about 1 %
    assert base.tf == pytest.approx(6.329424, rel=5e-3)
    assert ours.tf == pytest.approx(base.tf, rel=1e-2)
    assert ours.method == "bvmc" and ours.degree == 4
    assert ours.control_points.shape == (5, 2) and ours.knots.shape == (10,)
    np.testing.assert_allclose(ours.reference_point, vmc.scenarios.SNELL_REFERENCE)
    # Eq. 2.1 at the nodes, with the prey evaluated independently from the knots and control points
    prey = ours.prey_curve(ours.times)
    np.testing.assert_allclose(prey, ours.prey, atol=1e-9)
    ref = ours.reference_point
    np.testing.assert_allclose(ours.positions, ref + ours.pcps[:, None] * (prey - ref), atol=1e-9)
    # the prey starts at the start and ends on the moving target
    np.testing.assert_allclose(prey[0], [-3.86, 1.86], atol=1e-12)
    np.testing.assert_allclose(prey[-1], [0.11 * ours.tf, 0.07 * ours.tf], atol=1e-12)
    # the speed through the water is V = 1 at every node (Eq. 7.34)
    x, y = ours.positions.T
    vx, vy = ours.velocities.T
    np.testing.assert_allclose((vx + y) ** 2 + vy ** 2, 1.0, atol=1e-6)
    # Table 5.1: 13 free PCPs, 3 interior control points x 2, t_f; Eq. 7.34 at 15 nodes and one gauge row
    assert (ours.dimensions["parameters"], ours.dimensions["equalities"]) == (20, 16)


def test_printed_target_sign():
    problem = vmc.scenarios.snell(printed_sign=True)
    sol = vmc.solve(problem, vmc.Baseline(), nodes=20, guess=vmc.scenarios.snell_guess(), multistart=1)
    assert sol.success
    assert sol.tf == pytest.approx(5.01, rel=5e-3)  # SCENARIOS.md


def test_robot_case_3_bvmc_beats_polynomial_vmc():
    problem = vmc.scenarios.robot(3)
    ours = vmc.solve(problem, vmc.Bvmc(degree=3, control_points=4, reference=(130.0, -120.0)), nodes=20,
                     multistart=4)
    theirs = vmc.solve(problem, vmc.Vmc(reference=(100.0, -100.0)), nodes=20, multistart=4)
    assert ours.converged_at_nodes and theirs.converged_at_nodes
    assert ours.tf <= 1.001 * theirs.tf  # Remark 5.6
    assert ours.sides == ["left"] * 4  # north-west of every obstacle (SCENARIOS.md)
    assert ours.check["nodes"]["worst"] is None or ours.check["nodes"]["worst"]["depth"] < 1e-6
    assert ours.extras["gauge_rows"] == 1 and ours.dimensions["equalities"] == 2


@pytest.mark.parametrize(
    "method, match",
    [
        (vmc.Bvmc(gauge="full"), "gauge"),
        (vmc.Bvmc(degree=0), "degree"),
        (vmc.Bvmc(degree=3, control_points=3), "control_points"),
        (vmc.Bvmc(optimize_reference=True), "reference"),
        (vmc.Bvmc(reference=(1.0, 2.0, 3.0)), "reference"),
    ],
)
def test_bad_bvmc_settings_are_value_errors(method, match):
    with pytest.raises(ValueError, match=match):
        vmc.solve(vmc.scenarios.robot(1), method, nodes=10)


def test_plot_shows_the_b_spline_prey_and_its_control_points():
    import matplotlib

    matplotlib.use("Agg")
    sol = vmc.solve(vmc.scenarios.snell(), _snell_bvmc(), nodes=12, guess=vmc.scenarios.snell_guess())
    fig = vmc.plot.trajectory(sol)
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert "prey (B-spline, degree 4)" in labels and "prey control points" in labels
    curve = next(line for line in fig.axes[0].get_lines() if line.get_label().startswith("prey (B-spline"))
    xs, ys = curve.get_data()
    assert len(xs) == 400
    np.testing.assert_allclose([xs[0], ys[0]], sol.control_points[0], atol=1e-12)


def test_command_line_bvmc(tmp_path, capsys):
    png = tmp_path / "snell.png"
    assert vmc.cli.main(["solve", "snell", "--method", "bvmc", "--nodes", "15", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "method      bvmc" in out and "status      Solved" in out
    assert png.stat().st_size > 10_000
    # 15 nodes cut into the obstacles between them: exit status 3, ViolatedBetweenNodes
    cut = ["solve", "robot", "--case", "3", "--method", "bvmc", "--nodes", "15", "--json", "--clearance-rounds", "0"]
    assert vmc.cli.main(cut) == 3
    data = json.loads(capsys.readouterr().out)
    assert data["method"] == "bvmc" and data["status"] == "ViolatedBetweenNodes"
    assert data["stats"]["clearance_rows"] == 0
    # by default the solve adds obstacle rows at the cuts and clears them
    assert vmc.cli.main(cut[:-2]) == 0
    cleared = json.loads(capsys.readouterr().out)
    assert cleared["status"] == "Solved" and cleared["stats"]["clearance_rows"] > 0
    assert cleared["tf"] >= data["tf"] - 1e-9
    assert data["extras"]["kind"] == "bvmc" and data["extras"]["reference"] == [130.0, -120.0]
    assert vmc.cli.main(["solve", "snell", "--method", "bvmc", "--degree", "0"]) == 2

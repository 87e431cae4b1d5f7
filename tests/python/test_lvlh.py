"""The LVLH simulation, Monte Carlo and MC rendezvous from Python (the
project's own scenario): the arrays, the detector's verdicts, consistency
on observable quantities, the rendezvous bounds, the plot, the CLI and bad
input."""

import numpy as np
import pytest

import vmc
import vmc.lvlh
from vmc import cli


def test_a_run_has_its_arrays_and_the_non_mc_truth_is_detected():
    mc = vmc.lvlh.simulate("mc", seed=2)
    k = len(mc.times)
    assert mc.truth.shape == (k, 6) and mc.estimate.shape == (k, 10) and mc.position_error.shape == (k, 3)
    assert mc.verdicts[:9] == ["Undecided"] * 9
    # the MC truth stays on the cross-track axis
    assert np.all(mc.truth[:, :2] == 0.0)
    non = vmc.lvlh.simulate("non_mc", seed=2)
    assert non.first_detection is not None and non.first_detection < non.times[-1]
    assert np.mean(non.nis) > 3 * np.mean(mc.nis)
    # seeded: the same seed gives the same run
    again = vmc.lvlh.simulate("mc", seed=2)
    assert np.array_equal(again.nis, mc.nis)


def test_monte_carlo_reports_detection_false_alarms_and_consistency():
    s = vmc.lvlh.monte_carlo(seeds=16, first_seed=5)
    assert s.seeds == 16
    assert s.detection_rate >= 0.9
    assert s.false_alarm_rate <= 0.05
    lo, hi = s.bounds
    assert lo < 3.0 < hi
    assert s.nis_inside >= 0.85 and abs(s.nis_grand_mean - 3.0) < 0.4
    # the position NEES: not overconfident on average over the run
    assert s.nees_grand_mean < hi
    assert s.nis_mean.shape == s.times.shape == s.nees_mean.shape


def test_the_rendezvous_is_bounded_below_by_the_gramian():
    vmc_plan = vmc.lvlh.rendezvous(method="vmc", nodes=14)
    base = vmc.lvlh.rendezvous(method="baseline", nodes=24)
    assert vmc_plan.status == "Solved" and base.status == "Solved"
    assert vmc_plan.cost >= base.cost * (1 - 1e-6)
    assert base.cost > vmc_plan.gramian_cost
    # the VMC path is on the line from the reference through the shadowee
    a = vmc_plan.states[:, :3] - vmc_plan.r_ref
    b = vmc_plan.shadowee - vmc_plan.r_ref
    assert np.allclose(np.cross(a, b), 0.0, atol=1e-12)
    assert vmc_plan.nu[0] == pytest.approx(0.0, abs=1e-9) and vmc_plan.nu[-1] == pytest.approx(1.0, abs=1e-9)


def test_plot_and_cli(tmp_path, capsys):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    runs = [vmc.lvlh.simulate("mc", seed=0), vmc.lvlh.simulate("non_mc", seed=0)]
    fig = vmc.lvlh.plot(runs, str(tmp_path / "lvlh.png"))
    assert len(fig.axes) == 4 and (tmp_path / "lvlh.png").stat().st_size > 0
    assert cli.main(["lvlh", "simulate", "--plot", str(tmp_path / "sim.png")]) == 0
    assert cli.main(["lvlh", "montecarlo", "--seeds", "8", "--plot", str(tmp_path / "mc.png")]) == 0
    out = capsys.readouterr().out
    assert "project's own" in out and "detection" in out and (tmp_path / "mc.png").exists()


def test_bad_input_is_named(capsys):
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.simulate("sideways", seed=0)
    assert e.value.field == "truth"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.simulate("mc", config=vmc.lvlh.Config(sigma=-1.0))
    assert e.value.field == "sigma"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.monte_carlo(seeds=0)
    assert e.value.field == "seeds"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.rendezvous(t_f=-1.0)
    assert e.value.field == "t_f"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.rendezvous(method="vmc", nodes=3)
    assert e.value.field == "nodes"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.rendezvous(r_ref=(0.5, -1.0, 0.3))
    assert e.value.field == "r_ref"
    assert cli.main(["lvlh", "montecarlo", "--seeds", "0"]) == 2
    assert "seeds" in capsys.readouterr().err


def test_an_optimized_reference_point_lowers_the_energy():
    """Inside a box around the shadowee's start the reference point has an
    interior optimum (the Rust tests check its stationarity): far below the
    fixed reference's cost, still above the Gramian bound of its own end
    states, and the path on the line of sight from the new reference."""
    box = [(-2.0, 3.5), (-3.5, 2.5), (-2.0, 2.5)]
    fixed = vmc.lvlh.rendezvous(method="vmc")
    for method in ("vmc", "bvmc"):
        free = vmc.lvlh.rendezvous(method=method, reference_bounds=box)
        assert free.status == "Solved"
        assert np.all(np.abs(free.r_ref - fixed.r_ref) > 0.1)
        assert free.cost < 0.5 * fixed.cost and free.cost > free.gramian_cost
        a = free.states[:, :3] - free.r_ref
        b = free.shadowee - free.r_ref
        assert np.allclose(np.cross(a, b), 0.0, atol=1e-12)
        np.testing.assert_allclose(free.states[0, :3], free.r_ref, atol=1e-12)


def test_reference_bounds_are_checked():
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.rendezvous(reference_bounds=[(0.0, 5.0)] * 2)
    assert e.value.field == "reference_bounds"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.rendezvous(reference_bounds=[(0.0, 5.0), (0.0, 5.0), (2.0, 3.0)])
    assert e.value.field == "reference_bounds[2]"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.rendezvous(reference_bounds=[(0.0, 5.0), (0.0, 5.0), (3.0, 2.0)])
    assert e.value.field == "reference_bounds[2]"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.lvlh.rendezvous(method="baseline", nodes=2, reference_bounds=[(0.0, 5.0)] * 3)
    assert e.value.field == "nodes"


def test_the_baseline_optimizes_the_reference_point_too():
    """The full-space baseline in the same box: its optimum is no worse than
    VMC's and BVMC's (the full space holds their subspaces) and above the
    Gramian bound of its own end states; its path starts at its reference
    and keeps the line of sight from it."""
    box = [(-2.0, 3.5), (-3.5, 2.5), (-2.0, 2.5)]
    base = vmc.lvlh.rendezvous(method="baseline", nodes=24, reference_bounds=box)
    assert base.status == "Solved" and base.method.startswith("Baseline")
    assert base.gramian_cost < base.cost
    for method in ("vmc", "bvmc"):
        free = vmc.lvlh.rendezvous(method=method, reference_bounds=box)
        assert base.cost <= free.cost * (1.0 + 1e-6)
    # the rows hold to 1e-9 of the solve's length unit, |r_p(0) - r_ref| = 4.08 km
    unit = np.linalg.norm(np.array([0.5, -1.0, 0.3]) - np.array([3.0, 2.0, 1.5]))
    a = base.states[:, :3] - base.r_ref
    b = base.shadowee - base.r_ref
    assert np.all(np.linalg.norm(np.cross(a, b), axis=1) < 1e-9 * unit * np.linalg.norm(b, axis=1))
    np.testing.assert_allclose(base.states[0, :3], base.r_ref, rtol=0.0, atol=1e-9 * unit)

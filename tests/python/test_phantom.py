"""The phantom track of Sec. 8.3 from Python: the solve, its arrays, the
lines of sight, the centralized warm start, the plot, the CLI and bad input."""

import numpy as np
import pytest

import vmc
import vmc.phantom
from vmc import cli


def test_decentralized_ecavs_stay_on_their_lines_of_sight():
    sol = vmc.phantom.solve(ecavs=(1, 2), approach="decentralized", nodes=8)
    assert sol.success, sol.message
    assert sol.best_degrees in [c["degrees"] for c in sol.candidates]
    assert len(sol.ecavs) == 2
    assert sol.cost == pytest.approx(sum(e["cost"] for e in sol.ecavs), rel=1e-12)
    pt = sol.phantom["positions"]
    for n, e in zip((1, 2), sol.ecavs):
        assert e["positions"].shape == (8, 3) and e["states"].shape == (8, 6) and e["controls"].shape == (8, 3)
        a = e["positions"] - vmc.phantom.RADARS[n - 1]
        b = pt - vmc.phantom.RADARS[n - 1]
        cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        assert np.allclose(cos, 1.0, atol=1e-9)


def test_centralized_is_no_worse_and_plots(tmp_path):
    sol = vmc.phantom.solve(ecavs=(1,), approach="centralized", nodes=6)
    assert sol.cost <= sol.decentralized_cost * (1 + 1e-9)
    assert sol.phantom["positions"].shape == (6, 3)
    path = tmp_path / "phantom.png"
    sol.plot(str(path))
    assert path.stat().st_size > 0


def test_cli_solves_the_phantom(capsys, tmp_path):
    png = tmp_path / "p.png"
    assert cli.main(["solve", "phantom", "--ecavs", "1", "--nodes", "6", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "index J" in out and "ECAV 1" in out and png.exists()
    assert cli.main(["solve", "phantom", "--method", "vmc"]) == 2


def test_bad_input_names_the_field():
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.phantom.solve(ecavs=(5,))
    assert e.value.field == "ecavs"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.phantom.solve(ecavs=(1,), approach="both")
    assert e.value.field == "approach"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.phantom.solve(ecavs=(1,), nodes=6, candidates=[(0, 1, 1)])
    assert e.value.field == "candidates[0]"

"""The scenario constants Python exports come from the core and reach the solvers unchanged."""

import json

import numpy as np
import pytest

import vmc
import vmc.cli
import vmc.lvlh
from vmc import scenarios


def test_robot_constants_are_the_dissertations_sec_8_2():
    # Sec. 8.2: polynomial VMC's reference point per case, BVMC's for every case and its prey
    assert scenarios.ROBOT_VMC_REFERENCE == {1: (130.0, -120.0), 2: (150.0, -160.0), 3: (100.0, -100.0)}
    assert scenarios.ROBOT_BVMC_REFERENCE == (130.0, -120.0)
    assert scenarios.ROBOT_BVMC == (3, 4)


def test_the_cli_solves_with_the_cases_reference_points(capsys):
    for case in (1, 2, 3):
        vmc.cli.main(["solve", "robot", "--case", str(case), "--method", "vmc", "--nodes", "10", "--json"])
        extras = json.loads(capsys.readouterr().out)["extras"]
        assert extras["kind"] == "vmc"
        assert tuple(extras["reference"]) == scenarios.ROBOT_VMC_REFERENCE[case]


def test_the_rendezvous_defaults_are_the_scenarios():
    run = vmc.lvlh.rendezvous(nodes=8)
    assert run.status == "Solved"
    # the shadower starts at the reference point, the shadowee at its state, and it ends at t_f
    np.testing.assert_allclose(run.states[0, :3], scenarios.RENDEZVOUS_REFERENCE, atol=1e-9)
    np.testing.assert_allclose(run.shadowee[0, :3], scenarios.RENDEZVOUS_SHADOWEE[:3], atol=1e-12)
    assert run.times[-1] == pytest.approx(scenarios.RENDEZVOUS_TF)
    assert scenarios.RENDEZVOUS_NU_DOT == (2e-4, 0.0)

"""Mesh refinement from Python: ``vmc.solve(..., refine=...)`` and the mesh history."""

import pytest

import vmc


def test_refine_clears_breakwell_and_reports_every_pass():
    problem = vmc.scenarios.breakwell(1.0 / 9.0)
    plain = vmc.solve(problem, vmc.Baseline(), 15, guess="straight_line")
    sol = vmc.solve(problem, vmc.Baseline(), 15, guess="straight_line", refine=True)
    assert sol.success, sol.message
    passes = sol.refinement
    assert len(passes) >= 2 and plain.refinement == []
    assert passes[0]["violation"] > 1.0 and passes[-1]["violation"] <= 1.0
    assert passes[0]["mesh"]["degrees"] == [14]
    assert sum(d + 1 for d in passes[-1]["mesh"]["degrees"]) == len(sol.times)
    assert sum(sol.intervals) == len(sol.times)
    # the analytic optimum is 4 / (9 l) = 4
    assert abs(sol.cost - 4.0) < 0.1 * abs(plain.cost - 4.0)
    # settings as a dict: no pass allowed, the first mesh still violated
    none = vmc.solve(problem, vmc.Baseline(), 15, guess="straight_line",
                     refine={"max_passes": 0})
    assert len(none.refinement) == 1 and "max_passes" in none.message


def test_refine_rejects_bad_settings_by_field():
    problem = vmc.scenarios.breakwell(1.0 / 9.0)
    with pytest.raises(vmc.InvalidInputError) as info:
        vmc.solve(problem, vmc.Baseline(), 15, refine={"tolerance": -1.0})
    assert info.value.field == "refine.tolerance"
    with pytest.raises(vmc.InvalidInputError) as info:
        vmc.solve(problem, vmc.Baseline(), 15, refine="yes")
    assert info.value.field == "refine"
    with pytest.raises(vmc.InvalidInputError):
        vmc.solve(problem, vmc.Baseline(), 15, refine={"max_pases": 3})

"""Fleets from Python: the baseline against the vehicles' analytic optima,
VMC against the baseline with an active separation, and named errors."""

import pytest

import vmc

T = 3.0


def vehicle(start, goal, reference):
    problem = vmc.Problem(vmc.DoubleIntegrator(2), tf=T, cost="control_effort", cost_weights=[1.0, 1.0],
                          initial_position=start, initial_velocity=[0.0, 0.0],
                          final_position=goal, final_velocity=[0.0, 0.0])
    return vmc.Vehicle(problem, reference)


def alone(start, goal):
    """``min ∫ ½|u|² dt`` from rest to rest over a distance L: ``6 L² / T³``."""
    l2 = sum((a - b) ** 2 for a, b in zip(start, goal))
    return 6.0 * l2 / T ** 3


def test_a_free_fleet_costs_the_sum_of_its_vehicles_optima():
    ends = [([0.0, 0.0], [4.0, 0.0]), ([2.3, -2.0], [1.9, 2.0])]
    fleet = [vehicle(*ends[0], [2.0, -10.0]), vehicle(*ends[1], [-10.0, 0.0])]
    exact = sum(alone(*e) for e in ends)
    for method, tol in [(vmc.Baseline(), 1e-10), (vmc.Vmc(), 1e-8)]:
        sol = vmc.solve_fleet(fleet, method, nodes=16)
        assert sol.success, sol.message
        assert sol.status == vmc.Status.SOLVED
        assert abs(sol.cost - exact) < tol * exact
        assert len(sol.vehicles) == 2
        assert abs(sum(v.cost for v in sol.vehicles) - sol.cost) < 1e-12 * exact
        assert sol.vehicles[0].states.shape == (16, 4)


def test_a_separation_binds_and_vmc_agrees_with_the_baseline():
    fleet = [vehicle([0.0, 0.0], [4.0, 0.0], [2.0, -10.0]), vehicle([0.3, 1.2], [4.3, -1.2], [-10.0, 0.0])]
    base = vmc.solve_fleet(fleet, vmc.Baseline(), nodes=16, separations=[(0, 1, 1.0)])
    sol = vmc.solve_fleet(fleet, vmc.Vmc(), nodes=16, separations=[(0, 1, 1.0)])
    for s in (base, sol):
        assert s.success, s.message
        check = s.separations[0]
        assert check["separation"]["vehicles"] == [0, 1]
        assert abs(check["at_nodes"] - 1.0) < 1e-6
        assert check["between_nodes"] > 0.99
        assert max(check["multipliers"]) > 0.1
    assert abs(sol.cost - base.cost) < 1e-3 * base.cost


def test_bad_fleets_name_the_field():
    a = vehicle([0.0, 0.0], [4.0, 0.0], [2.0, -10.0])
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.solve_fleet([a], vmc.Vmc())
    assert e.value.field == "vehicles"
    robot = vmc.Vehicle(vmc.Problem(vmc.Unicycle(), tf_guess=10.0, initial_position=[0.0, 0.0],
                                    final_position=[1.0, 1.0]), [5.0, -5.0])
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.solve_fleet([a, robot], vmc.Vmc())
    assert e.value.field == "vehicles[1].problem.model"
    b = vehicle([0.0, 2.0], [4.0, 2.0], [0.0])
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.solve_fleet([a, b], vmc.Vmc())
    assert e.value.field == "vehicles[1].reference"
    b = vehicle([0.0, 2.0], [4.0, 2.0], [-10.0, 0.0])
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.solve_fleet([a, b], vmc.Vmc(), separations=[(0, 1, -1.0)])
    assert e.value.field == "separations[0].distance"
    with pytest.raises(vmc.InvalidInputError) as e:
        vmc.solve_fleet([a, b], vmc.Vmc(reference=[0.0, 0.0]))
    assert e.value.field == "method.reference"

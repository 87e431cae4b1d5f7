"""Two planar double integrators that must keep 1 apart (tests/fleet.rs):
each method's status, cost, SQP iterations and median wall time over 21 solves.

    python benches/fleet.py
"""

import statistics
import time

import vmc

T = 3.0


def vehicle(start, goal, reference):
    problem = vmc.Problem(vmc.DoubleIntegrator(2), tf=T, cost="control_effort", cost_weights=[1.0, 1.0],
                          initial_position=start, initial_velocity=[0.0, 0.0],
                          final_position=goal, final_velocity=[0.0, 0.0])
    return vmc.Vehicle(problem, reference)


def main() -> None:
    fleet = [vehicle([0.0, 0.0], [4.0, 0.0], [2.0, -10.0]), vehicle([0.3, 1.2], [4.3, -1.2], [-10.0, 0.0])]
    print("| method | status | cost | SQP iterations | median wall (ms) |")
    print("|---|---|---|---|---|")
    for name, method in [("baseline", vmc.Baseline()), ("vmc", vmc.Vmc()), ("bvmc 3/8", vmc.Bvmc(3, 8))]:
        times = []
        for _ in range(21):
            start = time.perf_counter()
            sol = vmc.solve_fleet(fleet, method, nodes=16, separations=[(0, 1, 1.0)])
            times.append(time.perf_counter() - start)
        its = sol.vehicles[0].stats["iterations"]
        print(f"| {name} | {sol.status.value} | {sol.cost:.6f} | {its} | {1e3 * statistics.median(times):.1f} |")


if __name__ == "__main__":
    main()

"""
The minimum-time robot, Cases 1–3
=================================

A unicycle robot, :math:`|v| \\le 0.1` m/s and :math:`|\\omega| \\le 135°/s`,
goes from [1, 1] (heading 45°) to [9, 9] in minimum time among one, three or
four circular obstacles (Sec. 8.2, Tables 8.2–8.4). Each case is solved by
the LGL baseline, polynomial VMC with the dissertation's reference point
([130, -120], [150, -160], [100, -100]) and BVMC (degree 3, 4 control points,
reference point [130, -120], fixed), each from the default guess: the
shortest route around the obstacles (:doc:`/concepts/guesses`).

The status column matters here: a minimum-time path hugs the obstacles, and
where the path between two nodes cuts into one by more than 1 % of its
depth the status is ``ViolatedBetweenNodes`` (:doc:`/concepts/statuses`).
"""

import matplotlib.pyplot as plt

import vmc

VMC_REFERENCE = {1: (130.0, -120.0), 2: (150.0, -160.0), 3: (100.0, -100.0)}  # Sec. 8.2
# Tables 8.2-8.4: index t_f (s) at 10, 15, 20, 25 nodes for the baseline,
# polynomial VMC and BVMC with the fixed reference point.
TABLES = {
    1: {"baseline": (120.8123, 120.2759, 120.3392, 120.3258), "vmc": (122.4358, 121.9288, 121.1358, 121.0189),
        "bvmc": (122.0063, 121.5847, 120.9073, 120.8038)},
    2: {"baseline": (121.9482, 121.9222, 122.0689, 121.8265), "vmc": (124.9275, 124.6273, 125.1759, 125.9641),
        "bvmc": (123.1414, 122.7489, 123.0498, 123.0612)},
    3: {"baseline": (121.9482, 121.9222, 122.0691, 121.8265), "vmc": (128.9249, 125.4656, 125.9822, 125.9872),
        "bvmc": (125.747, 124.1551, 124.0675, 124.5689)},
}
NODES = (10, 15, 20, 25)


def methods(case):
    return {"baseline": vmc.Baseline(), "vmc": vmc.Vmc(reference=VMC_REFERENCE[case]),
            "bvmc": vmc.Bvmc(degree=3, control_points=4, reference=vmc.scenarios.ROBOT_BVMC_REFERENCE)}


def run(case):
    problem = vmc.scenarios.robot(case)
    print(f"Case {case}: t_f in s, ours (dissertation), status, solve time")
    last = {}
    for name, method in methods(case).items():
        for k, nodes in enumerate(NODES):
            sol = vmc.solve(problem, method, nodes=nodes)
            paper = TABLES[case][name][k]
            print(f"  {name:8s} {nodes:2d} nodes  {sol.tf:9.4f} ({paper:9.4f})  {sol.status.value:20s} "
                  f"{1e3 * sol.stats['wall_time']:6.1f} ms")
            last[name] = sol
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.5))
    for ax, sol in zip(axes, last.values()):
        vmc.plot.trajectory(sol, ax)
        ax.set_title(f"{sol.method}, 25 nodes: {sol.status.value}, t_f = {sol.tf:.2f}", fontsize="medium")
    fig.tight_layout()


# %%
# Case 1: one obstacle, C1
# ------------------------
run(1)

# %%
# Case 2: three obstacles, C2, C3, C4
# -----------------------------------
run(2)

# %%
# Case 3: four obstacles, C2, C3, C4, C5
# --------------------------------------
run(3)

"""
Snell's river
=============

A boat at 1 m/s in the shear current :math:`u = -y`, :math:`v = 0` starts at
[-3.86, 1.86] m and meets a moving target in minimum time, keeping out of the
disc :math:`(x - 1.5)^2 + (y - 1.7)^2 \\le 1` (Sec. 8.1, Table 8.1). The
target is :math:`[0.11\\,t_f, 0.07\\,t_f]`: the sign printed in Sec. 8.1
reproduces nothing in Table 8.1, this one reproduces its 6.32–6.34 s
(``vmc.scenarios.snell(printed_sign=True)`` keeps the printed one).

At the start the current is faster than the boat, so the straight line
toward the target has no feasible timing; the solves start from the loop
south of the start (:func:`vmc.scenarios.snell_guess`). BVMC uses the
dissertation's prey, degree 4 with 5 control points, and its reference point
[-0.5, -6] m, fixed.
"""

import matplotlib.pyplot as plt

import vmc

problem = vmc.scenarios.snell()
guess = vmc.scenarios.snell_guess()
degree, control_points = vmc.scenarios.SNELL_BVMC
bvmc = vmc.Bvmc(degree=degree, control_points=control_points, reference=vmc.scenarios.SNELL_REFERENCE)

# Table 8.1: minimum time (s) of the baseline and of BVMC with the fixed reference point.
TABLE_8_1 = {10: (6.344486, 6.374644), 15: (6.329424, 6.370314), 20: (6.324757, 6.370426),
             25: (6.325828, 6.373432)}

print("nodes  baseline t_f (Table 8.1)      BVMC t_f (Table 8.1)        BVMC vs our baseline")
solutions = {}
for nodes, (paper_base, paper_bvmc) in TABLE_8_1.items():
    base = vmc.solve(problem, vmc.Baseline(), nodes=nodes, guess=guess)
    sol = vmc.solve(problem, bvmc, nodes=nodes, guess=guess)
    solutions[nodes] = (base, sol)
    print(f"{nodes:5d}  {base.tf:.6f} {base.status.value:8s} ({paper_base:.6f})   "
          f"{sol.tf:.6f} {sol.status.value:8s} ({paper_bvmc:.6f})   {100 * (sol.tf / base.tf - 1):+.2f} %")

# %%
# The 25-node paths: the baseline, and BVMC with its prey (the B-spline) and
# the prey's control points.
base, sol = solutions[25]
fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
vmc.plot.trajectory(base, axes[0])
vmc.plot.trajectory(sol, axes[1])
fig.tight_layout()

"""
Breakwell's problem
===================

Minimize :math:`J = \\tfrac12\\int_0^1 u^2\\,dt` with :math:`\\ddot x = u`,
:math:`x(0) = 0`, :math:`\\dot x(0) = 1`, :math:`x(1) = 0`,
:math:`\\dot x(1) = -1` and the state constraint :math:`x(t) \\le l`
(Bryson and Ho; named in the dissertation's abstract, which prints no table
for it). For :math:`l \\le 1/6` the optimum is :math:`J^* = 4/(9l)`, with a
boundary arc on :math:`[3l, 1 - 3l]`; for :math:`l = 1/9`, :math:`J^* = 4`.

With one position state the VMC subspace is the full space (Sec. 3.4), so
the baseline, VMC and BVMC reach the same optimum; the LGL interpolant
approaches :math:`J^*` from below as the nodes increase, because the
constraint holds at the nodes only.
"""

import matplotlib.pyplot as plt
import numpy as np

import vmc

l = 1.0 / 9.0
problem = vmc.scenarios.breakwell(l)
exact = vmc.scenarios.breakwell_optimum(l)
print(f"analytic optimum J* = {exact:.6f}")
print("nodes  method     status      J           J / J* - 1")
solutions = {}
for nodes in (10, 15, 20, 25):
    for method in (vmc.Baseline(), vmc.Vmc(), vmc.Bvmc()):
        sol = vmc.solve(problem, method, nodes=nodes)
        solutions[(nodes, sol.method)] = sol
        print(f"{nodes:5d}  {sol.method:9s}  {sol.status.value:10s}  {sol.cost:.6f}  {sol.cost / exact - 1:+.2e}")

# %%
# The baseline at 25 nodes against the analytic solution: on the boundary
# arc ``x = l`` and ``u = 0``; before it
# :math:`x = l\,(1 - (1 - t/3l)^3)`, :math:`u = -\tfrac{2}{3l}(1 - t/3l)`,
# mirrored after it.


def analytic(t):
    s = np.minimum(t, 1.0 - t)  # the solution is symmetric about t = 1/2
    arc = s >= 3.0 * l
    x = np.where(arc, l, l * (1.0 - (1.0 - s / (3.0 * l)) ** 3))
    u = np.where(arc, 0.0, -2.0 / (3.0 * l) * (1.0 - s / (3.0 * l)))
    return x, u


sol = solutions[(25, "baseline")]
t = np.linspace(0.0, 1.0, 400)
x_exact, u_exact = analytic(t)
states, controls = sol.sample(t)
fig, (ax_x, ax_u) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
ax_x.plot(t, x_exact, "k-", lw=2.5, alpha=0.3, label="analytic")
ax_x.plot(t, states[:, 0], "C0-", label="baseline, 25 nodes (interpolant)")
ax_x.plot(sol.times, sol.states[:, 0], "C0o", ms=3.5, label="nodes")
ax_x.axhline(l, color="C3", ls="--", lw=0.8, label="x = l")
ax_x.set_ylabel("x")
ax_x.legend(fontsize="small")
ax_u.plot(t, u_exact, "k-", lw=2.5, alpha=0.3)
ax_u.plot(t, controls[:, 0], "C0-")
ax_u.plot(sol.times, sol.controls[:, 0], "C0o", ms=3.5)
ax_u.set_ylabel("u")
ax_u.set_xlabel("t")
ax_x.set_title(f"Breakwell, l = 1/9: J = {sol.cost:.6f} (J* = {exact:g})")
fig.tight_layout()

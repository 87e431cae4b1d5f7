"""
B-spline augmented VMC
======================

BVMC (Ch. 5) makes the prey a clamped B-spline whose control points are
optimized together with the path control parameters (PCPs), so the subspace
bends with the obstacles where polynomial VMC's straight-line prey cannot.
This example takes robot Case 3 (four obstacles, Table 8.4) at 25 nodes with
the dissertation's settings (degree 3, 4 control points, reference point
[130, -120]), fixed and optimized, draws the prey and its control points,
and checks it against the full-space problem (Lemma 3.7,
:func:`vmc.certify`), next to a problem where VMC is full-space optimal.
"""

import matplotlib.pyplot as plt

import vmc

problem = vmc.scenarios.robot(3)
reference = vmc.scenarios.ROBOT_BVMC_REFERENCE
base = vmc.solve(problem, vmc.Baseline(), nodes=25)
fixed = vmc.solve(problem, vmc.Bvmc(degree=3, control_points=4, reference=reference), nodes=25)
free = vmc.solve(problem, vmc.Bvmc(degree=3, control_points=4, reference=reference, optimize_reference=True),
                 nodes=25, guess=vmc.WarmStart(fixed), options={"sqp": {"max_iter": 1000}})

# Table 8.4, 25 nodes: baseline 121.8265 s, BVMC fixed 124.5689 s, optimized 123.213 s.
print("              ours      status                dissertation (Table 8.4, 25 nodes)")
for name, sol, paper in (("baseline", base, 121.8265), ("BVMC fixed", fixed, 124.5689),
                         ("BVMC free", free, 123.2130)):
    print(f"{name:12s} {sol.tf:9.4f}  {sol.status.value:20s}  {paper:9.4f}")
print("BVMC fixed vs our baseline:", f"{100 * (fixed.tf / base.tf - 1):+.2f} %")
print("optimized reference point:", free.reference_point.round(2))
print("prey control points:\n", fixed.control_points.round(3))
print("NLP size, baseline:", base.dimensions)
print("NLP size, BVMC:    ", fixed.dimensions)

# %%
# The Lemma 3.7 check (:func:`vmc.certify`) evaluates the baseline's NLP at a
# solution's states, controls and t_f. ``'optimal'`` means the point is also
# a full-space optimum at this node count; ``'infeasible'`` means it is not
# a point of the baseline's NLP: here the BVMC path meets the dynamics
# through the model's flat map, but its nodal states do not satisfy the LGL
# defects of the baseline to the check's tolerance (``defect_violation``).
# On Breakwell, with one position state, VMC's subspace is the full space.
cert = vmc.certify(fixed)
print(f"robot Case 3, BVMC: {cert.verdict}; defect violation {cert.defect_violation:.3g}, "
      f"stationarity residual (NNLS) {cert.residual_nnls:.3g}, {len(cert.active)} active constraints")
breakwell = vmc.solve(vmc.scenarios.breakwell(), vmc.Vmc(), nodes=25)
cert = vmc.certify(breakwell)
print(f"Breakwell, VMC:     {cert.verdict}; defect violation {cert.defect_violation:.3g}, "
      f"stationarity residual (NNLS) {cert.residual_nnls:.3g}")

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
vmc.plot.trajectory(fixed, axes[0], title=f"BVMC, fixed reference: t_f = {fixed.tf:.3f}")
vmc.plot.trajectory(free, axes[1], title=f"BVMC, optimized reference: t_f = {free.tf:.3f}")
fig.tight_layout()

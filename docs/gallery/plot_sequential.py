"""
Sequential VMC's history
========================

Sequential VMC (Ch. 4, Algorithm 4.1) starts from a polynomial VMC run, then
repeats: partial derivatives of the optimum with respect to the prey, a
direction-finding LP (P5), a feasibility line search (P6) and a warm-started
VMC run in the moved subspace. No run is worse than the one before.

The dissertation reports three runs per case (Tables 8.5–8.7); here each case
runs the same three at 25 nodes (the first VMC solve and two more), with the
dissertation's reference points and its straight-line prey (the default
prey follows the guess, which leaves sequential VMC less to gain), and
Case 3 then runs ten more for :func:`vmc.plot.history`.
"""

import vmc

VMC_REFERENCE = vmc.scenarios.ROBOT_VMC_REFERENCE  # Sec. 8.2
# Tables 8.5-8.7, 25 nodes: t_f (s) of the 1st, 2nd and 3rd VMC runs.
TABLES = {1: (121.0189, 120.9588, 120.9458), 2: (125.9641, 125.8638, 125.7633),
          3: (125.9872, 125.9609, 125.9273)}

for case, paper in TABLES.items():
    first = vmc.Vmc(reference=VMC_REFERENCE[case], straight_line_prey=True)
    method = vmc.Sequential(vmc=first, max_iterations=2)
    sol = vmc.solve(vmc.scenarios.robot(case), method, nodes=25)
    h = sol.history
    print(f"Case {case}: {sol.status.value}, {len(h)} runs, stop: {h.stop}, {1e3 * h.total_time:.0f} ms")
    print("  runs 1-3, ours:           " + "  ".join(f"{tf:.4f}" for tf in h.tf[:3]))
    print(f"  runs 1-3, dissertation:   {paper[0]:.4f}  {paper[1]:.4f}  {paper[2]:.4f}")

# %%
# Case 3 run by run, ten runs after the first (times in ms; the LP is P5,
# "rejected" counts steps whose runs came out worse and were not taken).
method = vmc.Sequential(vmc=vmc.Vmc(reference=VMC_REFERENCE[3], straight_line_prey=True),
                        max_iterations=10)
longer = vmc.solve(vmc.scenarios.robot(3), method, nodes=25)
print(longer.status.value)
print(longer.history.table())

# %%
fig = vmc.plot.history(longer)

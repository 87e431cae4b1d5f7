"""
A first solve
=============

The minimum-time robot among four obstacles (Sec. 8.2, Case 3), solved by
the LGL baseline on 25 collocation points, then read, checked and plotted.
This is the example of :doc:`/getting-started`.
"""

import vmc

problem = vmc.scenarios.robot(case=3)
sol = vmc.solve(problem, vmc.Baseline(), nodes=25)
print(sol)

# %%
# The status comes first. ``Solved`` means the SQP met its tolerances at the
# nodes *and* the dense check found the path clear between them;
# ``ViolatedBetweenNodes`` means it converged at the nodes but the path cuts
# into an obstacle between two of them by more than 1 % of the obstacle's
# depth, and ``success`` is false (:doc:`/concepts/statuses`). This minimum
# hugs the obstacles, and at 25 nodes its first solve cuts them between the
# nodes; the solve then added obstacle rows at the cuts and solved again
# (``stats["clearance_rows"]`` counts them), so the path is clear.
print("status   ", sol.status.value, "| success:", sol.success,
      "| converged at the nodes:", sol.converged_at_nodes)
print("message  ", sol.message)
print("t_f      ", round(sol.tf, 4), "s")
print("sides    ", sol.sides)
print("deepest penetration between nodes:", round(sol.max_penetration, 4),
      f"(of {sol.check['samples']} dense samples)")

# %%
# Arrays at the nodes are numpy arrays; ``sample`` interpolates anywhere.
print("times", sol.times.shape, "states", sol.states.shape, "controls", sol.controls.shape)
print("state names  ", sol.state_names, "control names", sol.control_names)
states, controls = sol.sample([0.0, 60.0, sol.tf])
print("state at t = 60 s:", states[1].round(3))
print("NLP size:", sol.dimensions)
print("SQP iterations:", sol.stats["iterations"], "| obstacle rows between the nodes:", sol.stats["clearance_rows"])

# %%
# Without those rows (``clearance_rounds = 0``) the first solve is what comes
# back; more nodes bring the chords between the nodes closer to the
# obstacles' boundaries, so its cuts shrink: here on 40 nodes.
cut = vmc.solve(problem, vmc.Baseline(), nodes=25, options={"clearance_rounds": 0})
print(cut.status.value, round(cut.tf, 4), "s, deepest penetration", round(cut.max_penetration, 4))
finer = vmc.solve(problem, vmc.Baseline(), nodes=40, options={"clearance_rounds": 0})
print(finer.status.value, round(finer.tf, 4), "s, deepest penetration", round(finer.max_penetration, 4))

# %%
# ``vmc.plot.plot`` draws the path with the obstacles and every state and
# control against time.
fig = vmc.plot.plot(finer)

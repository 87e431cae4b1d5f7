"""
The phantom track (Sec. 8.3)
============================

Electronic combat air vehicles (ECAVs) fly on the lines from their radars to
one phantom, so that the radars see an aircraft that is not there; the cost
is :math:`J = \\sum_i \\int T_i^2\\,dt`. Decentralized VMC (the dissertation's
two loops) fits each of six polynomial phantoms to the soft end speeds, then
solves every ECAV alone in its PCPs, in parallel.

The dissertation prints neither the mission time nor the phantom's shape, so
its indices (Table 8.10) cannot be reproduced; with the straight phantom at
145 m/s our single-ECAV optima match an independent CasADi + IPOPT run
(``tests/phantom.rs``), printed below beside it.
"""

import vmc.phantom

# ECAV 1 against the straight phantom: ours and the independent run
print("points  J (ours)      J (IPOPT, 3 figures)")
for nodes, ipopt in ((6, 7.29e7), (8, 8.14e6), (10, 8.64e5)):
    sol = vmc.phantom.solve(ecavs=(1,), nodes=nodes, candidates=[(1, 1, 1)])
    print(f"{nodes:6d}  {sol.cost:.4e}    {ipopt:.2e}")

# %%
# All four ECAVs, every candidate, at 10 points (Table 8.10's layout: the
# dissertation's decentralized index for this row is 1 552 859).

sol = vmc.phantom.solve(ecavs=(1, 2, 3, 4), approach="decentralized", nodes=10)
print(sol)
for c in sol.candidates:
    if c["rejected"]:
        state = "rejected: " + c["rejected"]
    elif c.get("lost"):
        state = "lost: " + c["lost"]  # an ECAV failed, or it could not beat a better candidate
    else:
        state = f"J = {c['cost']:.4e}"
    print(f"  phantom degrees {c['degrees']}: end speeds {c['end_speeds'][0]:.1f}/{c['end_speeds'][1]:.1f} m/s, {state}")
fig = sol.plot()

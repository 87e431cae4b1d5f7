"""
Is the shadower flying motion camouflage? (LVLH, Ch. 7)
=======================================================

The shadowee, at the origin of the LVLH frame of a circular orbit, runs the
extended Kalman filter of Sec. 7.4 on noisy positions of the shadower and a
windowed chi-square test on the normalized innovations. **This scenario is
the project's own**: the dissertation gives no LVLH numbers (orbit, states,
noise levels or detection rule).

Two truths start at the same point 3 km cross-track: the exact free-flying
motion camouflage of Lemma 7.1(1), and the minimum-energy (Gramian) transfer
from the same start, pushed sideways, to the same arrival. Only observable
quantities are judged: the NIS and the observable position
:math:`(1 - \\nu) r_{ref}` (:math:`\\nu` and :math:`\\|r_{ref}\\|` cannot be
estimated separately here).
"""

import matplotlib.pyplot as plt

import vmc.lvlh

runs = [vmc.lvlh.simulate("mc", seed=1), vmc.lvlh.simulate("non_mc", seed=1)]
for run in runs:
    print(f"{run.truth_kind:7s} mean NIS {run.nis.mean():8.3f}   first NotMc verdict: {run.first_detection}")
vmc.lvlh.plot(runs)
plt.show()

# %%
# A Monte Carlo over 50 seeds (in parallel in the core): detection and
# false-alarm rates, and the run-averaged NIS and position NEES against their
# 95% chi-square bounds.

s = vmc.lvlh.monte_carlo(seeds=50)
print(f"detection rate {s.detection_rate:.2f}, false alarms {s.false_alarm_rate:.4f} per decision")
print(f"NIS mean {s.nis_grand_mean:.3f}, position NEES mean {s.nees_grand_mean:.3f} (3 if consistent)")

# %%
# The energy-optimal MC rendezvous toward a moving shadowee (also our own
# scenario), by polynomial VMC, against the unconstrained CW minimum that no
# MC path can beat.

plan = vmc.lvlh.rendezvous(method="vmc", nodes=16)
print(f"MC rendezvous J = {plan.cost:.4e} km^2/s^3, Gramian minimum {plan.gramian_cost:.4e}")

# %%
# With the reference point free in a box around the shadowee's start, VMC
# chooses it together with the PCP. The shadower starts at the reference
# (:math:`\nu(0) = 0`), so the choice is also where it starts: the energy
# falls by almost two orders of magnitude, and the Gramian bound between the
# new end states still lies below it. The full-space baseline takes the same
# box (``method="baseline"``: the reference joins its states and controls as
# variables) and lands within 1e-5 km of VMC's point at the same cost, so
# VMC's polynomial PCP gives nothing away here.

free = vmc.lvlh.rendezvous(method="vmc", nodes=16, reference_bounds=[(-2.0, 3.5), (-3.5, 2.5), (-2.0, 2.5)])
print(f"reference {plan.r_ref} -> {free.r_ref.round(4)} km: J = {free.cost:.4e} km^2/s^3, "
      f"Gramian minimum {free.gramian_cost:.4e}")

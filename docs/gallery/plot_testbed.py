"""
The replanning testbed (Sec. 8.4, Table 8.13)
=============================================

The camera-to-robot loop of the dissertation's hardware demonstration, run
with the simulated camera and robots: two differential-drive robots cross the
arena among five obstacles, two of which appear at ``t = 4 s``; both robots
stop, replan from where they are with BVMC, and go on.

The run is the ``vmc-testbed`` binary (``cargo run --release -p vmc-testbed --
run --case 1 --out DIR``); this example runs it, reads its ``report.json`` and
``events.jsonl``, and draws the planned and driven paths. The dissertation's
Table 8.13 is printed beside ours: the performance index is each section's
planned final time; its CPU times (MATLAB, seconds) against ours
(milliseconds).
"""

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.patches import Circle, Rectangle

# %%
# Run Case 1
# ----------
# The binary is the one ``VMC_TESTBED`` names, else the workspace's newest
# build, else one on ``PATH``.


def testbed_binary() -> str:
    if os.environ.get("VMC_TESTBED"):
        return os.environ["VMC_TESTBED"]
    root = Path.cwd()
    while not (root / "Cargo.toml").exists() and root != root.parent:
        root = root.parent
    target = Path(os.environ.get("CARGO_TARGET_DIR", root / "target"))
    built = [p for p in (target / "release" / "vmc-testbed", target / "debug" / "vmc-testbed") if p.exists()]
    if built:
        return str(max(built, key=lambda p: p.stat().st_mtime))
    found = shutil.which("vmc-testbed")
    if found is None:
        raise SystemExit("vmc-testbed not found: build it with `cargo build --release -p vmc-testbed`")
    return found


out = Path(tempfile.mkdtemp(prefix="vmc-testbed-"))
run = subprocess.run([testbed_binary(), "run", "--case", "1", "--out", str(out)],
                     capture_output=True, text=True, check=False)
report = json.loads((out / "report.json").read_text())
events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
print(report["outcome"]["outcome"], f"({report['sim_time']:.1f} s simulated), exit status {run.returncode}")

# %%
# Table 8.13 beside ours
# ----------------------

DISSERTATION = {  # Table 8.13: CPU (s), tries, performance index (s), sections S1 and S2
    "Robot 1": ((2.31, 6.10), (3, 2), (11.58, 8.64)),
    "Robot 2": ((6.39, 2.98), (2, 1), (9.81, 6.26)),
}
print(f"{'':8} {'sec':4} {'CPU diss. (s)':>13} {'ours (ms)':>10} {'tries':>9} {'index diss.':>11} {'ours (s)':>9}")
for s in report["sections"]:
    cpu, tries, index = DISSERTATION[s["name"]]
    k = s["section"] - 1
    if k < 2:
        print(f"{s['name']:8} S{s['section']:<3} {cpu[k]:13.2f} {1e3 * s['cpu_time']:10.1f} "
              f"{tries[k]:>4} / {s['tries']:<2} {index[k]:11.2f} {s['planned_time']:9.2f}")
safety = report["safety"]
print(f"closest obstacle {safety['min_obstacle_distance']:.1f} cm (buffer {safety['buffer']:.1f}), "
      f"closest robots {safety['min_robot_distance']:.1f} cm; "
      f"{safety['buffer_violations']} buffer and {safety['separation_violations']} separation violations")

# %%
# The paths
# ---------
# Planned sections dotted (S1) and dashed (S2), driven paths (the camera's detections) solid,
# each obstacle's buffer shaded with the time it appears.

fig, ax = plt.subplots(figsize=(9, 5.6))
arena = report["arena"]
ax.add_patch(Rectangle((0, 0), arena["width"], arena["height"], fill=False, color="0.3"))
for (centre, radius), appears in zip(report["obstacles"], report["obstacle_times"]):
    ax.add_patch(Circle(centre, radius, color="0.35"))
    ax.add_patch(Circle(centre, radius + report["buffer"], color="0.6", alpha=0.25, lw=0))
    ax.annotate(f"t = {appears:g} s", centre, textcoords="offset points", xytext=(0, radius + 14),
                ha="center", fontsize=7)
driven = {i: [] for i in range(len(report["robots"]))}
for e in events:
    if e["event"] == "detection":
        for i, pose in enumerate(e["robots"]):
            if pose is not None:
                driven[i].append((pose["x"], pose["y"]))
for i, robot in enumerate(report["robots"]):
    color = [c / 255 for c in report["colors"][i]]
    xs, ys = zip(*driven[i])
    ax.plot(xs, ys, color=color, lw=2, label=f"{robot['name']} driven")
    for s in (s for s in report["sections"] if s["robot"] == i):
        px, py = zip(*s["path"])
        style = ":" if s["section"] == 1 else "--"
        ax.plot(px, py, style, color=color, lw=1.2, label=f"{robot['name']} plan S{s['section']}")
        ax.plot(*s["start_position"], "o", color=color, ms=5)
ax.set_xlim(-5, arena["width"] + 5)
ax.set_ylim(-5, arena["height"] + 5)
ax.set_aspect("equal")
ax.set_xlabel("x (cm)")
ax.set_ylabel("y (cm)")
ax.set_title("Case 1: plans and driven paths, replanned at each new obstacle")
ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
fig.tight_layout()
plt.show()
shutil.rmtree(out, ignore_errors=True)

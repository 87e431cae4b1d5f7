"""The LGL baseline transcription in CasADi + IPOPT next to vmc's baseline, VMC and BVMC, in one process.

Run from the repository root after `pip install .`:

    pip install casadi            # bench-only dependency
    python benches/compare_casadi.py [--repeat 10] [--nodes 10 15 20 25]
                                     [--problems breakwell robot1 robot2 robot3 snell]

For each problem (Breakwell l = 1/9, robot Cases 1-3, Snell's river) and node
count, CasADi gets the transcription of `crates/vmc-core/src/transcribe/baseline.rs`
(Sec. 3.4), written out here from the problem's own description
(`Problem.to_dict()`): node-major variables [x_0, u_0, ..., x_N, u_N, t_f] at the
N + 1 LGL points of `vmc.lgl`, defects D x - (t_f - t0)/2 f(x, u, t) = 0,
boundary conditions as equalities (positions, the moving target
x_N = p + w t_f, velocities as f(x_N, u_N) = v, a heading state fixed), state,
control and t_f bounds as variable bounds, obstacles in the squared form
(R + margin)^2 - |r - c|^2 <= 0 at every node, cost Phi + (t_f - t0)/2 sum w_k L.

Same initial point for both baselines: vmc's multistart (straight line and
geometric detours, or the problem's own guess for Snell) picks the guess (the
cheapest feasible attempt; of attempts within 1e-6 relative of it, the one
with the fewest SQP plus Clarabel iterations), vmc
turns it into the NLP's starting point (read back from a solve with zero SQP
iterations) and that point is handed to IPOPT as x0. IPOPT uses MUMPS and its
exact Hessian (CasADi's automatic differentiation), tolerance 1e-8; vmc's
methods use their default settings. Polynomial VMC (the dissertation's
reference point per robot case; automatic for Breakwell, whose single
position state makes VMC full-space) and BVMC (degree 3 with 4 control points
and the reference fixed at [130, -120] for the robot, degree 4 with 5 at
[-0.5, -6] for Snell) are timed the same way: a multistart picks the guess,
then single solves from it. Times are medians of complete solves (problem
construction excluded; vmc's include its dense collision check of the result).

"sides" is the homotopy class: the side (L/R, looking from start to goal) of
each obstacle at the path's closest node, for IPOPT's and vmc's baseline. The
two baseline objectives should agree within 1e-4 relative when both converged
with the same sides; the table says when not.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import vmc

try:
    import casadi as ca
except ImportError as exc:  # pragma: no cover - bench-only dependency
    raise SystemExit("compare_casadi.py needs casadi: pip install casadi") from exc

AGREE = 1e-4  # relative agreement required of the two baselines in the same homotopy class
TIE = 1e-6  # multistart attempts this close (relative) in cost found the same minimum
ROBOT_VMC_REFERENCE = vmc.scenarios.ROBOT_VMC_REFERENCE  # Sec. 8.2


def bound(v, default):
    return default if v is None else float(v)


def boat_dynamics(model, x, u):
    """Eq. 7.33 with the current of the model's description."""
    c = model["current"]
    if c["kind"] == "shear":
        cu, cv = -c["speed"] / c["depth"] * x[1], 0.0
    elif c["kind"] == "uniform":
        cu, cv = c["velocity"]
    else:
        (a, b) = c["a"], c["b"]
        cu = a[0][0] * x[0] + a[0][1] * x[1] + b[0]
        cv = a[1][0] * x[0] + a[1][1] * x[1] + b[1]
    return [model["speed"] * ca.cos(u[0]) + cu, model["speed"] * ca.sin(u[0]) + cv]


def model_of(d):
    """(n_x, n_u, dynamics(x, u) -> list, heading state index or None) of a problem description."""
    m = d["model"]
    if "gear" in m:  # unicycle: x, y, theta; v, omega
        return 3, 2, lambda x, u: [u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1]], 2
    if "dim" in m:  # double integrator: positions then velocities
        n = m["dim"]
        return 2 * n, n, lambda x, u: [x[n + i] for i in range(n)] + [u[i] for i in range(n)], None
    if "speed" in m and "current" in m:  # boat: x, y; theta
        return 2, 1, lambda x, u: boat_dynamics(m, x, u), None
    raise SystemExit(f"compare_casadi.py: no CasADi model for {m}")


class CasadiBaseline:
    """The LGL baseline transcription of a `vmc.Problem` (baseline.rs) as a CasADi NLP for IPOPT."""

    def __init__(self, problem: vmc.Problem, nodes: int):
        d = problem.to_dict()
        n_x, n_u, f, heading = model_of(d)
        n_z = n_x + n_u
        free = "free" in d["final_time"]
        t0 = float(d["t0"])
        tau, wts, dmat = vmc.lgl(nodes - 1)
        z = ca.SX.sym("z", nodes * n_z + int(free))
        tf = z[-1] if free else float(d["final_time"]["fixed"])
        h = (tf - t0) / 2
        xs = [z[k * n_z:k * n_z + n_x] for k in range(nodes)]
        us = [z[k * n_z + n_x:(k + 1) * n_z] for k in range(nodes)]
        times = [t0 + (tau[k] + 1) * h for k in range(nodes)]
        fs = [ca.vertcat(*f(xs[k], us[k])) for k in range(nodes)]

        cost = 0
        for term in d["cost"]["mayer"]:
            if term["term"] != "final_time":
                raise SystemExit(f"compare_casadi.py: Mayer term {term} not written out here")
            cost += tf - t0
        for term in d["cost"]["lagrange"]:
            if term["term"] != "control_effort":
                raise SystemExit(f"compare_casadi.py: Lagrange term {term} not written out here")
            w = term["weights"]
            cost += h * sum(wts[k] * sum(0.5 * w[i] * us[k][i] ** 2 for i in range(n_u)) for k in range(nodes))

        g, lbg, ubg = [], [], []

        def eq(e):
            g.append(e)
            lbg.append(0.0)
            ubg.append(0.0)

        for k in range(nodes):  # defects
            for i in range(n_x):
                eq(sum(dmat[k, j] * xs[j][i] for j in range(nodes) if dmat[k, j] != 0.0) - h * fs[k][i])
        # Boundary conditions in baseline.rs's order: per end, position, velocity, heading.
        for k, end in ((0, d["initial"]), (nodes - 1, d["final"])):
            if end["position"] is not None:
                for i, p in enumerate(end["position"]):
                    drift = 0.0 if end["drift"] is None else end["drift"][i]
                    target = p + drift * tf if free else p + drift * float(d["final_time"]["fixed"])
                    eq(xs[k][i] - target)
            if end["velocity"] is not None:
                for i, v in enumerate(end["velocity"]):
                    eq(fs[k][i] - v)
            if end["heading"] is not None:
                if heading is None:
                    raise SystemExit("compare_casadi.py: heading without a heading state not written out here")
                eq(xs[k][heading] - end["heading"])
        obs = d["obstacles"]
        self.obstacles = []
        for o in obs["obstacles"]:
            # vmc writes circles squared by default (options' obstacle_form), as here
            if o["shape"] != "circle":
                raise SystemExit(f"compare_casadi.py: obstacle {o} not written out here")
            (cx, cy), r = o["center"], o["radius"] + o.get("buffer", 0.0) + obs.get("vehicle_radius", 0.0)
            self.obstacles.append((cx, cy))
            for k in range(nodes):
                g.append(r * r - (xs[k][0] - cx) ** 2 - (xs[k][1] - cy) ** 2)
                lbg.append(-ca.inf)
                ubg.append(0.0)

        lbx, ubx = [], []
        for _ in range(nodes):
            for b in d["state_bounds"] + d["control_bounds"]:
                lbx.append(bound(b["lower"], -ca.inf))
                ubx.append(bound(b["upper"], ca.inf))
        if free:
            lbx.append(bound(d["final_time"]["free"]["lower"], -ca.inf))
            ubx.append(bound(d["final_time"]["free"]["upper"], ca.inf))
        self.lbx, self.ubx, self.lbg, self.ubg = lbx, ubx, lbg, ubg
        self.nodes, self.n_z, self.free = nodes, n_z, free
        self.tf_fixed = None if free else float(d["final_time"]["fixed"])
        self.start = d["initial"]["position"]
        final = d["final"]
        self.goal = lambda t: [p + (0.0 if final["drift"] is None else final["drift"][i]) * t
                               for i, p in enumerate(final["position"])]
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-8,
                "ipopt.max_iter": 3000}
        self.solver = ca.nlpsol("baseline", "ipopt", {"x": z, "f": cost, "g": ca.vertcat(*g)}, opts)

    def x0(self, start: vmc.Solution):
        """The NLP point of vmc's starting iterate (states and controls at the nodes, t_f)."""
        z = np.hstack((start.states, start.controls)).ravel()
        return np.concatenate((z, [start.tf])) if self.free else z

    def solve(self, x0):
        sol = self.solver(x0=x0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        st = self.solver.stats()
        z = np.asarray(sol["x"]).ravel()
        pos = z[:self.nodes * self.n_z].reshape(self.nodes, self.n_z)[:, :2]
        tf = z[-1] if self.free else self.tf_fixed
        return st["success"], float(sol["f"]), st["iter_count"], pos, tf


def sides(positions, obstacles, start, goal):
    """L/R per obstacle: the sign of (goal - start) x (closest node - center), as vmc's PassSide."""
    if not obstacles:
        return "-"
    out = ""
    d = np.subtract(goal, start)
    for c in obstacles:
        e = positions[np.argmin(np.linalg.norm(positions - c, axis=1))] - c
        cross = d[0] * e[1] - d[1] * e[0]
        out += "L" if cross > 0 else "R"
    return out


def median(fn, repeat):
    out, times = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def winning_guess(problem, method, nodes, guess, multistart):
    """The guess of the best feasible attempt of a multistart solve (or `guess` itself)."""
    if multistart == 0:
        return guess
    best = vmc.solve(problem, method, nodes, guess=guess, multistart=multistart)
    feasible = [a for a in best.attempts or [] if a["feasible"]]
    if not feasible:
        return guess
    # Attempts within TIE of the best reached the same minimum: take the one that got there
    # with the least work (a multistart attempt may include a restart that a single solve does
    # not make): the fewest SQP plus Clarabel iterations (elastic QPs), as vmc's multistart ranks them.
    best_cost = min(a["cost"] for a in feasible)
    same = [a for a in feasible if a["cost"] <= best_cost + TIE * max(1.0, abs(best_cost))]
    g = min(same, key=lambda a: a["iterations"] + a.get("qp_iterations", 0))["guess"]
    return g if isinstance(g, dict) else guess


def timed(problem, method, nodes, guess, multistart, repeat):
    """(solution, median time) of single solves of `method` from its multistart's winning guess."""
    if method is None:
        return None, None
    try:
        g = winning_guess(problem, method, nodes, guess, multistart)
        return median(lambda: vmc.solve(problem, method, nodes, guess=g), repeat)
    except (ValueError, RuntimeError) as exc:  # a method the package does not offer for this problem
        print(f"<!-- {method} on {nodes} nodes: {exc} -->")
        return None, None


def problems():
    """name -> (problem, own guess, multistart, VMC method, BVMC method)."""
    out = {"breakwell": (vmc.scenarios.breakwell(1 / 9), None, 0, vmc.Vmc(),
                         vmc.Bvmc(degree=3, control_points=4))}
    deg, ncp = vmc.scenarios.ROBOT_BVMC
    for c in (1, 2, 3):
        out[f"robot{c}"] = (vmc.scenarios.robot(c), None, 4, vmc.Vmc(reference=ROBOT_VMC_REFERENCE[c]),
                            vmc.Bvmc(degree=deg, control_points=ncp, reference=vmc.scenarios.ROBOT_BVMC_REFERENCE))
    deg, ncp = vmc.scenarios.SNELL_BVMC
    # Snell: the straight line has no feasible time parameterization (the current at the start
    # outruns the boat); every method starts from the loop south of the start. VMC's straight-line
    # prey with PCPs cannot follow that loop, so polynomial VMC is not run there (Sec. 8.1 uses BVMC).
    out["snell"] = (vmc.scenarios.snell(), vmc.scenarios.snell_guess(), 0, None,
                    vmc.Bvmc(degree=deg, control_points=ncp, reference=vmc.scenarios.SNELL_REFERENCE))
    return out


def fmt_t(t):
    return "–" if t is None else f"{t * 1e3:.2f}"


def main():
    all_problems = problems()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--nodes", type=int, nargs="+", default=[10, 15, 20, 25])
    ap.add_argument("--problems", nargs="+", default=list(all_problems), choices=list(all_problems))
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}; "
          f"python {platform.python_version()}, vmc {vmc.__version__}, numpy {np.__version__}, "
          f"casadi {ca.__version__} (IPOPT, MUMPS)")
    print(f"median of {args.repeat} solves; nodes = LGL points N + 1; times in ms; "
          "ratio = CasADi+IPOPT time / ours\n")
    print("| problem | nodes | J IPOPT | J base | rel. diff | sides IPOPT / base | J VMC | J BVMC "
          "| it IPOPT / base / VMC / BVMC | t IPOPT | t base | t VMC | t BVMC "
          "| ratio base | ratio VMC | ratio BVMC |")
    print("|" + "---|" * 16)
    notes = []
    for name in args.problems:
        problem, guess, multistart, vmc_method, bvmc_method = all_problems[name]
        for nodes in args.nodes:
            g = winning_guess(problem, vmc.Baseline(), nodes, guess, multistart)
            # vmc's starting iterate for that guess: the point IPOPT starts from too.
            start = vmc.solve(problem, vmc.Baseline(), nodes, guess=g, options={"sqp": {"max_iter": 0}})
            ours, t_ours = median(lambda: vmc.solve(problem, vmc.Baseline(), nodes, guess=g), args.repeat)
            cas = CasadiBaseline(problem, nodes)
            x0 = cas.x0(start)
            (ok, f_cas, it_cas, pos_cas, tf_cas), t_cas = median(lambda: cas.solve(x0), args.repeat)
            s_cas = sides(pos_cas, cas.obstacles, cas.start, cas.goal(tf_cas))
            s_ours = sides(ours.positions, cas.obstacles, cas.start, cas.goal(ours.tf))
            v, t_v = timed(problem, vmc_method, nodes, guess, multistart, args.repeat)
            b, t_b = timed(problem, bvmc_method, nodes, guess, multistart, args.repeat)

            diff = abs(f_cas - ours.cost) / max(1.0, abs(f_cas))
            flag = ""
            if not ok:
                flag = " (IPOPT not converged)"
            elif not ours.success:
                flag = f" (vmc {ours.status})"
            elif s_cas != s_ours:
                flag = " (other sides)"
            elif diff > AGREE:
                flag = " (**disagree**)"
            if flag:
                notes.append(f"{name} {nodes}:{flag} J IPOPT {f_cas:.6f}, vmc {ours.cost:.6f}")

            def j(sol):
                if sol is None:
                    return "–"
                return f"{sol.cost:.6f}" + ("" if sol.success else f" ({sol.status})")

            def ratio(t):
                return "–" if t is None else f"{t_cas / t:.2f}"

            its = " / ".join(str(x) for x in (it_cas, ours.stats["iterations"],
                                               v.stats["iterations"] if v else "–",
                                               b.stats["iterations"] if b else "–"))
            print(f"| {name} | {nodes} | {f_cas:.6f} | {ours.cost:.6f} | {diff:.1e}{flag} | {s_cas} / {s_ours} "
                  f"| {j(v)} | {j(b)} | {its} | {fmt_t(t_cas)} | {fmt_t(t_ours)} | {fmt_t(t_v)} | {fmt_t(t_b)} "
                  f"| {ratio(t_ours)} | {ratio(t_v)} | {ratio(t_b)} |", flush=True)
    if notes:
        print("\nbaselines not compared within 1e-4 (not both converged, other homotopy class, or disagreeing):")
        for n in notes:
            print(f"- {n}")
    else:
        print(f"\nall baseline pairs converged in the same homotopy class and agree within {AGREE:g} relative")


if __name__ == "__main__":
    main()

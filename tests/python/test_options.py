"""Typed options and statistics: the same solves as the dicts, the core's names and defaults."""

import dataclasses
import json
import math
import pickle

import pytest

import vmc
from vmc.options import options_json


def _fields(cls):
    return {f.name for f in dataclasses.fields(cls)}


def test_the_typed_options_have_the_cores_fields_and_defaults():
    core = json.loads(vmc._vmc.default_solve_options())
    assert _fields(vmc.SolveOptions) == set(core) - {"refine"}  # refine is solve's own argument
    assert _fields(vmc.SqpSettings) == set(core["sqp"])
    assert _fields(vmc.CheckTolerance) == set(core["check_tolerance"])
    d = vmc.SolveOptions.defaults()
    assert d.clearance_rounds == core["clearance_rounds"]
    assert d.sqp.max_iter == core["sqp"]["max_iter"]
    assert d.sqp.max_time == math.inf and core["sqp"]["max_time"] is None
    assert d.sqp.hessian == "auto" and core["sqp"]["hessian"] == "auto"
    assert d.check_tolerance.obstacle == core["check_tolerance"]["obstacle"]


def test_every_default_given_explicitly_is_the_default_solve():
    problem = vmc.scenarios.robot(1)
    plain = vmc.solve(problem, vmc.Bvmc(), nodes=15)
    explicit = vmc.solve(problem, vmc.Bvmc(), nodes=15, options=vmc.SolveOptions.defaults())
    assert explicit.status == plain.status
    assert explicit.cost == pytest.approx(plain.cost, rel=1e-12)
    assert explicit.stats.iterations == plain.stats.iterations


def test_typed_and_dict_options_give_the_same_solve():
    problem = vmc.scenarios.breakwell()
    typed = vmc.SolveOptions(sqp=vmc.SqpSettings(hessian="exact", max_iter=50), dense_samples=2000)
    as_dict = {"sqp": {"hessian": "Exact", "max_iter": 50}, "dense_samples": 2000}
    a = vmc.solve(problem, vmc.Vmc(), nodes=15, options=typed)
    b = vmc.solve(problem, vmc.Vmc(), nodes=15, options=as_dict)
    assert a.stats.hessian == b.stats.hessian == "exact"
    assert a.cost == b.cost and a.stats.iterations == b.stats.iterations
    assert a.check["samples"] == b.check["samples"] == 2000


def test_hessian_names_are_snake_case_and_the_old_ones_still_work():
    problem = vmc.scenarios.breakwell()
    for name in ("bfgs", "Bfgs"):
        sol = vmc.solve(problem, vmc.Vmc(), nodes=15, options={"sqp": {"hessian": name}})
        assert sol.stats.hessian == "bfgs"
    with pytest.raises(vmc.InvalidInputError) as err:
        vmc.SolveOptions(sqp=vmc.SqpSettings(hessian="newton")).to_dict()
    assert err.value.field == "options.sqp.hessian"
    with pytest.raises(vmc.InvalidInputError) as err:
        vmc.solve(problem, vmc.Vmc(), nodes=15, options={"obstacle_form": "round"})
    assert err.value.field == "options.obstacle_form"


def test_no_limit_is_json_null_and_an_unknown_field_is_named():
    assert json.loads(options_json({"multistart_tail": None})) == {"multistart_tail": None}
    assert json.loads(options_json(vmc.SolveOptions(multistart_tail=math.inf))) == {"multistart_tail": None}
    assert json.loads(options_json({"sqp": {"max_time": math.inf, "tol": None}})) == {"sqp": {"max_time": None}}
    with pytest.raises(vmc.InvalidInputError) as err:
        vmc.solve(vmc.scenarios.breakwell(), vmc.Vmc(), nodes=15, options={"sqp": {"max_iters": 5}})
    assert "max_iters" in str(err.value)
    with pytest.raises(vmc.InvalidInputError) as err:
        vmc.solve(vmc.scenarios.breakwell(), vmc.Vmc(), nodes=15, options=[("sqp", {})])
    assert err.value.field == "options"


def test_a_limit_in_the_typed_options_holds():
    sol = vmc.solve(vmc.scenarios.robot(3), vmc.Baseline(), nodes=25,
                    options=vmc.SolveOptions(sqp=vmc.SqpSettings(max_iter=2), clearance_rounds=0))
    assert sol.status == vmc.Status.MAX_ITERATIONS
    assert sol.stats.iterations == 2


def test_typed_options_pickle_and_reach_a_batch():
    opts = vmc.SolveOptions(sqp=vmc.SqpSettings(max_iter=60), check_tolerance=vmc.CheckTolerance(obstacle=0.02))
    assert pickle.loads(pickle.dumps(opts)) == opts
    problems = [vmc.scenarios.breakwell(l) for l in (0.1, 0.2)]
    many = vmc.solve_many(problems, vmc.Vmc(), nodes=15, options=opts, workers=1, progress=False)
    one = [vmc.solve(p, vmc.Vmc(), nodes=15, options=opts.to_dict()) for p in problems]
    assert [s.cost for s in many] == [s.cost for s in one]


def test_stats_are_typed_and_still_a_mapping():
    sol = vmc.solve(vmc.scenarios.breakwell(), vmc.Vmc(), nodes=15)
    st = sol.stats
    assert isinstance(st, vmc.SolveStats)
    assert st.iterations == st["iterations"] > 0
    assert st.sqp_status == vmc.Status.SOLVED == st["sqp_status"]
    assert st.evals.objective == st["evals"]["objective"] >= st.iterations
    t = st.timings
    assert t.total >= t.evaluation >= 0 and t.total >= t.qp >= 0
    assert st.kkt.feasibility_unscaled == st["kkt"]["feasibility_unscaled"]
    assert st.get("clearance_rows") == st.clearance_rows == 0
    assert dict(st) == st.to_dict() and set(st) >= {"iterations", "wall_time", "kkt"}
    assert st == json.loads(sol._inner.to_json())["stats"]


def test_a_batch_takes_the_guesses_solve_takes():
    problems = [vmc.scenarios.robot(1), vmc.scenarios.robot(2)]
    many = vmc.solve_many(problems, vmc.Bvmc(), nodes=15, guess="straight_line", workers=1, progress=False)
    one = [vmc.solve(p, vmc.Bvmc(), nodes=15, guess="straight_line") for p in problems]
    assert [s.cost for s in many] == [s.cost for s in one]
    mixed = vmc.solve_many(problems, vmc.Bvmc(), nodes=15, guess=["route", None], workers=1, progress=False)
    assert [s.cost for s in mixed] == [vmc.solve(p, vmc.Bvmc(), nodes=15).cost for p in problems]

"""Problems from dicts and files, `vmc solve FILE` and `vmc sweep FILE`."""

import csv
import json

import pytest

import vmc
import vmc.cli
import vmc.sweep

ROBOT_TOML = """
# The robot of Sec. 8.2, Case 1, written out.
model = { model = "unicycle" }
final_time = { free = { guess = 120.0, lower = 0.0 } }
initial = { position = [1.0, 1.0], heading = 0.7853981633974483 }
final = { position = [9.0, 9.0] }
control_bounds = [ { lower = -0.1, upper = 0.1 }, [-2.356194490192345, 2.356194490192345] ]
state_bounds = [ { lower = -inf, upper = inf }, {}, {} ]

[obstacles]
obstacles = [ { shape = "circle", center = [5.0, 5.0], radius = 2.0 } ]
"""


def test_to_dict_round_trips_and_a_written_problem_solves_like_the_scenario(tmp_path):
    robot = vmc.scenarios.robot(1)
    path = tmp_path / "robot.toml"
    path.write_text(ROBOT_TOML)
    mine = vmc.Problem.from_file(path)
    a = vmc.solve(mine, vmc.Baseline(), 10)
    b = vmc.solve(robot, vmc.Baseline(), 10)
    assert a.status == b.status and a.cost == b.cost
    as_json = tmp_path / "robot.json"
    as_json.write_text(json.dumps(robot.to_dict()))
    assert vmc.Problem.from_file(as_json).to_dict() == robot.to_dict()
    assert mine.to_dict()["model"] == {"model": "unicycle", "gear": "forward"}


@pytest.mark.parametrize("change, field", [
    (lambda d: d.update(colour="red"), "colour"),
    (lambda d: d.pop("model"), "model"),
    (lambda d: d["model"].update(model="submarine"), "model"),
    (lambda d: d["initial"].update(headng=1.0), "initial"),
    (lambda d: d["initial"].update(position=[1.0]), "initial.position"),
    (lambda d: d.update(control_bounds=[[1.0, -1.0], [0, 1]]), "control_bounds[0]"),
    (lambda d: d.update(state_bounds=[{"lower": "low"}, {}, {}]), "state_bounds[0]"),
    (lambda d: d["obstacles"]["obstacles"].append({"shape": "circle", "center": [0, 0], "radius": -1}),
     "obstacles[1]"),
    (lambda d: d["obstacles"]["obstacles"].append({"shape": "circle", "center": [1, 1], "radius": 0.5}),
     "initial.position"),
    (lambda d: d.update(final_time={"sometimes": 3}), "final_time"),
])
def test_bad_fields_are_named(change, field):
    d = vmc.scenarios.robot(1).to_dict()
    change(d)
    with pytest.raises(vmc.InvalidInputError, match=field.replace("[", r"\[").replace(".", r"\.")):
        vmc.Problem.from_dict(d)


def test_unreadable_files_are_invalid_input(tmp_path):
    with pytest.raises(vmc.InvalidInputError, match="toml or .json"):
        vmc.Problem.from_file(tmp_path / "p.yaml")
    (tmp_path / "p.toml").write_text("model = ")
    with pytest.raises(vmc.InvalidInputError, match="p.toml"):
        vmc.Problem.from_file(tmp_path / "p.toml")
    with pytest.raises(vmc.InvalidInputError, match="missing.json"):
        vmc.Problem.from_file(tmp_path / "missing.json")


def test_cli_solves_a_problem_file(tmp_path, capsys):
    path = tmp_path / "robot.toml"
    path.write_text(ROBOT_TOML)
    # 10 nodes converge but cut into the obstacle between them: exit status 3
    cut = ["solve", str(path), "--method", "baseline", "--nodes", "10", "--multistart", "0", "--clearance-rounds", "0"]
    assert vmc.cli.main(cut) == 3
    assert "ViolatedBetweenNodes (converged at the nodes (Solved)" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"model": {"model": "unicycle"}, "initial": {"speed": 1}}))
    assert vmc.cli.main(["solve", str(bad)]) == 2
    assert "initial" in capsys.readouterr().err


SWEEP = """
[scenario]
generator = "random_field"
seeds = { start = 0, count = 2 }
corridor = 0.3

[scenario.sweep]
obstacles = [2, 4]

[solve]
methods = ["baseline", { method = "bvmc", reference = [130.0, -120.0] }]
nodes = [10]

[output]
table = "out.csv"
"""


def test_cli_sweep_writes_a_table(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP)
    code = vmc.cli.main(["sweep", str(path), "--figures", str(tmp_path / "figs")])
    assert code in (0, 1)
    with open(tmp_path / "out.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 2 * 2
    assert {r["method"] for r in rows} == {"baseline", "bvmc"}
    assert {(r["obstacles"], r["seed"]) for r in rows} == {(o, s) for o in "24" for s in "01"}
    assert all(r["status"] for r in rows) and (tmp_path / "figs" / "sweep.png").exists()
    first = vmc.solve(vmc.scenarios.random_field(0, obstacles=2), vmc.Baseline(), 10)
    assert float(rows[0]["cost"]) == first.cost
    assert "8 solves" in capsys.readouterr().out


def test_a_sweep_takes_the_guess_and_the_options_solve_takes(tmp_path):
    text = SWEEP.replace("nodes = [10]", "nodes = [10]\nguess = \"straight_line\"\n"
                         "[solve.options]\nclearance_rounds = 0\nsqp = { max_iter = 40 }")
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    vmc.cli.main(["sweep", str(path)])
    with open(tmp_path / "out.csv") as f:
        rows = list(csv.DictReader(f))
    opts = vmc.SolveOptions(sqp=vmc.SqpSettings(max_iter=40), clearance_rounds=0)
    for r in rows:
        if r["method"] == "baseline":
            problem = vmc.scenarios.random_field(int(r["seed"]), obstacles=int(r["obstacles"]), corridor=0.3)
            sol = vmc.solve(problem, vmc.Baseline(), 10, guess="straight_line", options=opts)
            assert r["status"] == sol.status.value and int(r["iterations"]) == sol.stats.iterations <= 40


@pytest.mark.parametrize("text, field", [
    ("[scenario]\ngenerator = 'maze'\n", "scenario.generator"),
    ("[scenario]\ngenerator = 'random_field'\n", "scenario.seeds"),
    ("[scenario]\ngenerator = 'robot'\n[solve]\nmethods = ['simplex']\n", r"solve.methods\[0\]"),
    ("[scenario]\ngenerator = 'robot'\n[solve]\nnode = [3]\n", "solve.node"),
    ("[scenario]\ngenerator = 'robot'\ncolour = 1\n", "scenario"),
    ("[scenario]\ngenerator = 'robot'\n[solve]\nguess = 3\n", "solve.guess"),
    ("[scenario]\ngenerator = 'robot'\n[solve]\noptions = 3\n", "solve.options"),
    ("[scenario]\ngenerator = 'robot'\n[solve.options]\nclearance_round = 3\n", "clearance_round"),
])
def test_bad_sweep_files_name_the_field(tmp_path, capsys, text, field):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    assert vmc.cli.main(["sweep", str(path)]) == 2
    assert field.replace("\\", "") in capsys.readouterr().err

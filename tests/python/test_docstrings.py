"""The examples in the public docstrings run and print what they say.

The compiled functions' docstrings come from the Rust doc comments of
``crates/vmc-py``; the stubs repeat them for editors, so both are checked to
agree here as well.
"""

import doctest
import re
from pathlib import Path

import pytest

import vmc
import vmc.guesses
import vmc.lvlh
import vmc.optimize
import vmc.options
import vmc.stats

STUBS = Path(__file__).resolve().parents[2] / "python" / "vmc" / "_vmc.pyi"

DOCUMENTED = [vmc.lgl, vmc.bspline_knots, vmc.bspline_basis, vmc.minimize]


def _examples(obj):
    finder = doctest.DocTestFinder(recurse=False)
    return [t for t in finder.find(obj, obj.__name__, globs={}) if t.examples]


@pytest.mark.parametrize("obj", DOCUMENTED + [vmc.options, vmc.stats, vmc.guesses], ids=lambda o: o.__name__)
def test_docstring_examples_run(obj):
    tests = _examples(obj)
    assert tests, f"{obj.__name__} has no example"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    assert runner.failures == 0, f"{runner.failures} failing example(s) in {obj.__name__}"


CLASSES = [vmc.DoubleIntegrator, vmc.Unicycle, vmc.Boat, vmc.Shear, vmc.Uniform, vmc.Circle, vmc.Polygon,
           vmc.Capsule, vmc.Vmc, vmc.Bvmc, vmc.Sequential, vmc.CertifySettings, vmc.SequentialHistory,
           vmc.Certificate, vmc.Vehicle, vmc.optimize.OptimizeResult, vmc.SolveOptions, vmc.SqpSettings,
           vmc.CheckTolerance, vmc.SolveStats, vmc.Waypoints, vmc.Polyline, vmc.Trajectory, vmc.WarmStart]


@pytest.mark.parametrize("obj", DOCUMENTED + CLASSES + [vmc.lvlh.simulate, vmc.lvlh.monte_carlo,
                                                        vmc.lvlh.rendezvous, vmc.lvlh.plot],
                         ids=lambda o: o.__name__)
def test_docstrings_have_numpy_sections(obj):
    doc = obj.__doc__ or ""
    sections = re.findall(r"^\s*(Parameters|Returns|Attributes)\n\s*-{3,}$", doc, flags=re.M)
    assert sections, f"{obj.__name__}: no numpy-style Parameters/Returns/Attributes section"


@pytest.mark.parametrize("name", ["lgl", "bspline_knots", "bspline_basis"])
def test_stubs_repeat_the_compiled_docstrings(name):
    text = STUBS.read_text(encoding="utf-8")
    match = re.search(rf"def {name}\(.*?\"\"\"(.*?)\"\"\"", text, flags=re.S)
    assert match, f"{name} has no docstring in the stubs"
    stub = [line.strip() for line in match.group(1).strip().splitlines()]
    compiled = [line.strip() for line in (getattr(vmc, name).__doc__ or "").strip().splitlines()]
    assert stub == compiled

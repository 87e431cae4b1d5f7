"""Sphinx configuration of the vmc documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html``
(``scripts/docs`` also builds the Rust API with ``cargo doc``).
"""

from __future__ import annotations

import ast
import os
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import matplotlib

matplotlib.use("Agg")

import vmc  # noqa: E402  (the installed package: the gallery and the API reference need it built)

ROOT = Path(__file__).resolve().parent.parent

project = "vmc"
author = "the vmc authors"
copyright = "the vmc authors"
release = vmc.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.intersphinx",
    "sphinx_gallery.gen_gallery",
]

root_doc = "index"
exclude_patterns = ["_build", "README.md", "gallery", "auto_gallery/*.ipynb",
                    "auto_gallery/*.py", "auto_gallery/*.zip", "auto_gallery/*.md5",
                    "auto_gallery/*.codeobj.json"]
templates_path: List[str] = []
html_theme = "furo"
html_title = f"vmc {release}"
html_static_path: List[str] = []

# The Rust API, built by ``cargo doc`` into target/doc and copied under rust/
# by scripts/docs; the pages link there with :rust:`path`.
rust_doc_root = "rust/"

# numpy-style docstrings (napoleon); no Google style in this package.
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
# Attributes sections as fields, not objects: Solution and FleetSolution share names.
napoleon_use_ivar = True
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"undoc-members": False, "show-inheritance": False}

intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable", None),
}
# The test command builds offline as well: no inventories are fetched there.
if os.environ.get("VMC_DOCS_OFFLINE", "1") == "1":
    intersphinx_mapping = {}

sphinx_gallery_conf = {
    "examples_dirs": "gallery",
    "gallery_dirs": "auto_gallery",
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "show_memory": False,
    "plot_gallery": "True",
}

# ---------------------------------------------------------------- the stubs
#
# The compiled module's own docstrings are one line each; the hand-written
# stubs (python/vmc/_vmc.pyi, checked by mypy.stubtest) hold the full text and
# the signatures. Objects of vmc._vmc are documented from the stubs.


def _stub_entries() -> Dict[str, Tuple[Optional[str], Optional[str]]]:
    """Docstring and signature of every function and class of ``_vmc.pyi``."""
    path = Path(vmc.__file__).with_name("_vmc.pyi")
    if not path.exists():
        path = ROOT / "python" / "vmc" / "_vmc.pyi"
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: Dict[str, Tuple[Optional[str], Optional[str]]] = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            args = ast.unparse(node.args)
            ret = f" -> {ast.unparse(node.returns)}" if node.returns is not None else ""
            out[node.name] = (ast.get_docstring(node), f"({args}){ret}")
        elif isinstance(node, ast.ClassDef):
            out[node.name] = (ast.get_docstring(node), None)
    return out


_STUBS = _stub_entries()


def _from_stub(obj: Any) -> Optional[Tuple[Optional[str], Optional[str]]]:
    name = getattr(obj, "__name__", None)
    if name is None or name not in _STUBS:
        return None
    if getattr(vmc._vmc, name, None) is not obj:
        return None
    return _STUBS[name]


def _docstring(app: Any, what: str, name: str, obj: Any, options: Any, lines: List[str]) -> None:
    entry = _from_stub(obj)
    if entry is None or not entry[0]:
        return
    lines[:] = entry[0].splitlines()


def _signature(app: Any, what: str, name: str, obj: Any, options: Any, signature: Optional[str],
               return_annotation: Optional[str]) -> Optional[Tuple[Optional[str], Optional[str]]]:
    entry = _from_stub(obj)
    if entry is None or entry[1] is None:
        return None
    args, _, ret = entry[1].partition(" -> ")
    return args, (ret or None)


def setup(app: Any) -> Dict[str, Any]:
    app.connect("autodoc-process-docstring", _docstring)
    app.connect("autodoc-process-signature", _signature)
    return {"parallel_read_safe": True}

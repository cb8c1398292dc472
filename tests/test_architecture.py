"""The shape of the tree (docs/architecture.md): no import circle among the project's modules."""
from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tool():
    spec = importlib.util.spec_from_file_location("import_cycles", ROOT / "tools" / "import_cycles.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_no_import_circle():
    assert _tool().import_circles(ROOT) == []


def test_the_circle_finder_finds_a_circle(tmp_path):
    pkg = tmp_path / "hops_graph"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import x\n")
    (pkg / "b.py").write_text("def x():\n    from .a import y\n")
    (pkg / "c.py").write_text("from . import a\n")
    (tmp_path / "factors").mkdir()
    assert _tool().import_circles(tmp_path) == [["hops_graph.a", "hops_graph.b"]]

"""hops_graph.bench.variants: the shared logic of tools/bench_outliers.py and bench_robustness.py."""
from __future__ import annotations

import json

import pytest

from hops_graph.bench.variants import (ROBUSTNESS_MEASURES, VARIANTS, outlier_summary, outlier_table,
                                       robustness_table, run_tasks, variant_folder, write_outputs)

ROWS = [{"capture": "a", "solver": "graph", "head_ate_m_clean": 0.02, "head_ate_m_outliers": 0.03,
         "head_ate_ratio": 1.5},
        {"capture": "b", "solver": "graph", "head_ate_m_clean": 0.04, "head_ate_m_outliers": 0.04,
         "head_ate_ratio": 1.0}]


def _add(a, b):
    return a + b


def test_run_tasks_keeps_order():
    assert run_tasks(_add, [(1, 2), (3, 4), (5, 6)], jobs=1) == [3, 7, 11]


def test_outlier_summary_and_table():
    s = outlier_summary(ROWS, ["graph"])
    assert s["graph"]["mean_head_ate_m_clean"] == (0.02 + 0.04) / 2
    assert s["graph"]["mean_ratio"] == ((0.03 + 0.04) / 2) / ((0.02 + 0.04) / 2)
    assert s["graph"]["worst_ratio"] == 1.5
    lines = outlier_table(ROWS, s, "tiny", 0.3, 1, "o.json")
    assert lines[0] == "# Head ATE with 30 % of the camera localizations replaced by outliers"
    assert lines[6] == "| a | graph | 0.0200 | 0.0300 | 1.500 |"
    assert lines[-1].startswith("| **mean** | graph | 0.0300 | 0.0350 | 1.167 (worst 1.500)")


def test_robustness_table_and_folders(tmp_path):
    rows = [{"scenario": "open-door", "seed": 3, "variant": v, "solver": s, "runtime_s": 1.0,
             **dict(zip(ROBUSTNESS_MEASURES, (0.1234, 5.678, 1.0)))} for v in VARIANTS for s in ("hops", "graph")]
    lines = robustness_table(rows, ["open-door"], ("hops", "graph"), 3, "r.json")
    assert lines[4] == "| scenario | variant | hops | graph |"
    assert lines[6] == "| open-door | default | 0.123 / 5.68 / 1.00 | 0.123 / 5.68 / 1.00 |"
    assert len(lines) == 6 + len(VARIANTS)
    assert variant_folder(tmp_path, "open-door", 3, "camera 10 Hz, offset +-1 s").name == \
        "open-door-s3-camera_10_Hz,_offset_pm1_s"
    assert variant_folder(tmp_path, "x", 0, "outliers 20 %").name == "x-s0-outliers_20_pc"
    out = write_outputs(tmp_path / "sub" / "r.json", {"rows": rows}, lines)
    assert json.loads(out.read_text())["rows"] == rows
    assert (tmp_path / "sub" / "r.md").read_text() == "\n".join(lines) + "\n"


def test_write_outputs_refuses_what_it_did_not_write(tmp_path):
    from hops_graph.bench.variants import check_outputs, machine
    from hops_graph.outputs import OutputError

    doc = {**machine(), "rows": []}
    out = write_outputs(tmp_path / "b.json", doc, ["# t"])
    write_outputs(out, {**doc, "rows": [1]}, ["# t2"])             # ours: replaced
    assert json.loads(out.read_text())["rows"] == [1] and (tmp_path / "b.md").read_text() == "# t2\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json", "b.md"]   # no temporary left
    (tmp_path / "user.json").write_text('{"mine": 1}')
    (tmp_path / "dir.json").mkdir()
    (tmp_path / "lone.md").write_text("notes")
    for bad, why in (("user.json", "not a benchmark JSON"), ("dir.json", "folder"), ("lone.json", "without its JSON"),
                     ("b.txt", "give a .json path")):
        with pytest.raises(OutputError, match=why):
            check_outputs(tmp_path / bad)
    assert (tmp_path / "user.json").read_text() == '{"mine": 1}' and (tmp_path / "lone.md").read_text() == "notes"

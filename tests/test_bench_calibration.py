"""The calibration benchmark (hops_graph.bench.calibration, calibration_report, tools/bench_calibration.py)."""
from __future__ import annotations

import json
import sys
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hops_graph.bench import calibration as cb
from hops_graph.bench.calibration_report import calibration_table, summarize
from hops_graph.core.geometry import make_pose


def test_specs_are_seeded_and_plant_the_drawn_values():
    a, b = cb.calibration_specs(6, seed=3), cb.calibration_specs(6, seed=3)
    assert [c.spec for c in a] == [c.spec for c in b]
    assert [c.spec for c in a] != [c.spec for c in cb.calibration_specs(6, seed=4)]
    for c in a:
        p, cfg = c.planted, c.spec.sim_config()
        assert 10.0 <= c.duration_s <= 60.0 and -1.0 <= p["time_offset_s"] <= 1.0
        assert cfg.sensors.camera.time_offset_s == pytest.approx(p["time_offset_s"], abs=1e-6)
        assert cfg.sensors.camera.time_offset_jitter_s == 0.0 and cfg.sensors.camera.mount_jitter_m == 0.0
        assert np.linalg.norm(cfg.sensors.camera.mount_translation_m) <= 0.15 + 1e-6
        assert 0.0 <= cfg.sensors.camera.outlier_rate <= 0.4
        assert (c.spec.scenario == "long-walk") == (c.duration_s > cb.LONG_ABOVE_S)
        if c.spec.scenario == "long-walk":
            assert cfg.scenario.long_walk_duration_s >= c.duration_s


def test_errors_on_the_observable_components_only():
    X_true = make_pose(np.eye(3), np.array([0.1, 0.0, 0.05]))
    dR = Rotation.from_rotvec(np.deg2rad([2.0, 0.0, 0.5])).as_matrix()   # 2 deg about x, 0.5 about z
    X_est = make_pose(dR @ X_true[:3, :3], X_true[:3, 3] + [0.05, 0.0, 0.01])
    e = cb.calib_errors(X_est, X_true, np.eye(3), np.array([False, True, True]))
    assert e["rot_err_deg"] == pytest.approx(np.hypot(2.0, 0.5), rel=1e-6)
    assert e["rot_err_obs_deg"] == pytest.approx(0.5, rel=1e-6)
    assert e["trans_err_m"] == pytest.approx(np.hypot(0.05, 0.01)) and e["trans_err_obs_m"] == pytest.approx(0.01)
    assert cb.calib_errors(X_est, X_true, np.eye(3), np.zeros(3, bool))["rot_err_obs_deg"] is None


@pytest.fixture(scope="module")
def short_case_rows(tmp_path_factory):
    """One short drag-chair case cut to 12 s, simulated into a temporary cache and measured."""
    case = next(c for c in cb.calibration_specs(4, seed=0) if c.spec.scenario != "long-walk")
    case = replace(case, duration_s=12.0)
    cache = tmp_path_factory.mktemp("calib-cache")
    return case, cache, cb.run_case(case, str(cache))


def test_a_cut_capture_is_registered_by_both_methods(short_case_rows):
    case, cache, row = short_case_rows
    assert row["duration_s"] == pytest.approx(12.0, abs=0.05)
    assert "paper_error" not in row and "motion_error" not in row
    for m in ("paper", "motion"):
        assert abs(row[f"{m}_offset_err_s"] - (row[f"{m}_offset_s"] - row["true_offset_s"])) < 1e-12
        assert row[f"{m}_offset_err_frames"] == pytest.approx(30.0 * row[f"{m}_offset_err_s"], rel=1e-3)
        assert np.isfinite(row[f"{m}_rot_err_deg"]) and np.isfinite(row[f"{m}_trans_err_m"])
    assert row["true_offset_s"] == pytest.approx(case.planted["time_offset_s"], abs=1e-6)
    summary = summarize([row])
    assert summary["n_captures"] == 1 and set(summary["methods"]) == {"paper", "motion"}
    head = {"command": "x", "machine": "m", "date": "d", "motion_source": "s", "ranges": cb.RANGES}
    lines = calibration_table([row], summary, head)
    assert any(line.startswith(f"| {row['capture']} |") for line in lines)
    json.dumps({"summary": summary, "rows": [row]})   # the JSON the tool writes


def test_crop_keeps_both_streams_on_the_same_interval(short_case_rows):
    from hops_graph.core.capture import read_capture

    case, cache, _ = short_case_rows
    cap = read_capture(cache / case.spec.name)
    cut = cb.crop_capture(cap, 3.0, 5.0)
    assert cut.body.t[0] >= 3.0 and cut.body.t[-1] <= 8.0 and cut.body.t[-1] - cut.body.t[0] > 4.9
    assert cut.camera.t.min() >= cut.body.t[0] and cut.camera.t.max() <= cut.body.t[-1]
    assert cut.gt.calib is cap.gt.calib and cut.gt.body.n_frames == cut.body.n_frames


def test_the_tool_writes_json_and_markdown(tmp_path, monkeypatch, short_case_rows):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("bench_calibration", Path(__file__).parents[1] / "tools" / "bench_calibration.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    captured = {}
    monkeypatch.setattr(cb, "calibration_specs", lambda n, seed: [short_case_rows[0]])
    monkeypatch.setattr("hops_graph.bench.variants.run_tasks",
                        lambda fn, tasks, jobs: captured.setdefault("rows", [short_case_rows[2]]))
    out = tmp_path / "calibration.json"
    monkeypatch.setattr(sys, "argv", ["bench_calibration.py", "--out", str(out), "--captures", "1", "--jobs", "1"])
    assert tool.main() == 0
    doc = json.loads(out.read_text())
    assert doc["rows"][0]["capture"] == short_case_rows[0].spec.name and "summary" in doc
    assert out.with_suffix(".md").read_text().startswith("# Calibration")


def test_capture_count_is_checked():
    from hops_graph.errors import ConfigError

    with pytest.raises(ConfigError, match="1 to 10000 captures"):
        cb.calibration_specs(0)

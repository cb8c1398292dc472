"""The typed statistics and measures of a result (issue 11): SolveStats, Metrics, capture_path."""
from __future__ import annotations

import json

import numpy as np
import pytest

from hops_graph.evaluation.types import Metrics
from hops_graph.stats import Calibration, RegistrationInfo, SolveStats

GRAPH_STATS = {
    "keyframes": 3, "variables": 9, "camera_factors": 2,
    "registration": {"estimated": ["T_world_imu", "T_head_camera"]},
    "error_before": {"imu": 1.0, "camera": 2.5}, "error_after": {"imu": 0.5, "camera": 0.25},
    "stages": [{"kernel": "huber", "iterations": 4, "error_before": 3.5, "error_after": 0.75,
                "converged": True, "time_s": 0.1}],
    "iterations": 4,
    "calibration": {"camera_time_offset_s": 0.125, "camera_time_offset_registration_s": 0.25,
                    "T_head_camera": np.eye(4).tolist(), "T_world_imu": np.eye(4).tolist(),
                    "head_camera_change_m": 0.01, "head_camera_change_deg": 0.5, "world_imu_change_m": 0.02},
    "camera_inlier_share": None, "hand_offset_max_m": 0.02, "wall_time_s": 1.5,
}
HOPS_STATS = {"variant": "hops", "registration": {"estimated": ["T_world_imu"], "camera_time_offset_s": 0.3},
              "head_control_points": 12, "relocation_offsets_m": [0.03], "ftr_calls": 5, "ftr_capped": 0}


@pytest.mark.parametrize("d", [GRAPH_STATS, HOPS_STATS, {}])
def test_stats_round_trip(d):
    s = SolveStats.from_dict(d)
    assert s.to_dict() == d
    assert json.loads(json.dumps(s.to_dict())) == d
    assert SolveStats.from_dict(s.to_dict()) == s


def test_stats_fields_and_mapping_view():
    s = SolveStats.from_dict(GRAPH_STATS)
    assert s.iterations == 4 and s.wall_time_s == 1.5 and s.variant is None
    assert isinstance(s.registration, RegistrationInfo) and s.registration.estimated == ("T_world_imu", "T_head_camera")
    assert isinstance(s.calibration, Calibration) and np.array_equal(s.calibration.T_head_camera, np.eye(4))
    assert s.extra["keyframes"] == 3 and "iterations" not in s.extra
    assert s["iterations"] == 4 and s.get("lag_s") is None and s["calibration"]["camera_time_offset_s"] == 0.125
    with pytest.raises(TypeError):
        s["iterations"] = 5  # read-only view
    assert "iterations: 4" in s.format() and "time offset 0.125 s" in str(s)
    h = SolveStats.from_dict(HOPS_STATS)
    assert h.variant == "hops" and h.registration.camera_time_offset_s == 0.3 and h.iterations is None


def test_stats_wall_time_is_set_once():
    s = SolveStats()
    assert s.with_wall_time(2.0).wall_time_s == 2.0
    assert SolveStats(wall_time_s=1.0).with_wall_time(2.0).wall_time_s == 1.0


def test_stats_null_field_kept_in_extra():
    d = {"iterations": None, "keyframes": 2}
    s = SolveStats.from_dict(d)
    assert s.iterations is None and s.to_dict() == d


def test_stats_field_and_extra_clash():
    with pytest.raises(ValueError):
        SolveStats(iterations=2, extra={"iterations": 3})


METRICS = {"overall": {"head_ate_m": 0.025, "root_ate_m": None, "e_obj_cm": 1.5},
           "objects": {"chair": {"e_obj_cm": 1.5, "contact_gap_cm": 2.0}},
           "interactions": [{"object": "chair", "hands": "both", "start": 1.0, "end": 2.0}],
           "runtime": {"stages": {"solve": 1.0}, "runtime_s": 1.0, "fps": 100.0},
           "info": {"n_frames": 100}, "reasons": {"overall.root_ate_m": "no truth"}, "config": {"seed": 0}}


def test_metrics_round_trip_and_view():
    m = Metrics.from_dict(METRICS)
    assert m.to_dict() == METRICS and list(m.to_dict()) == list(METRICS)
    assert m == METRICS and m == Metrics.from_dict(m.to_dict())
    assert m.head_ate_m == 0.025 and m.root_ate_m is None and m.reason("overall.root_ate_m") == "no truth"
    assert m.objects["chair"]["contact_gap_cm"] == 2.0 and m.runtime_s == 1.0
    assert m["overall"]["e_obj_cm"] == 1.5 and dict(m).keys() == METRICS.keys()
    assert m.format() == "metrics: head_ate_m=0.025 e_obj_cm=1.500"
    assert str(m) == m.format()
    assert m.row(("head_ate_m", "root_ate_m"), 8) == "   0.025        -"
    m.to_dict()["overall"]["head_ate_m"] = 9.0  # a copy
    assert m.head_ate_m == 0.025
    assert not Metrics() and Metrics.from_dict({"x": 1}).extra == {"x": 1}


def test_result_wraps_dicts_and_capture_path(tmp_path):
    from hops_graph.core.capture import BodyStream
    from hops_graph.result import SolveResult, read_result, write_result

    body = BodyStream(np.arange(3) / 10.0, ("root", "head"), np.array([-1, 0]), np.array([[0, 0, 0], [0, 0, 0.5]]),
                      np.zeros((3, 2, 3)), np.zeros((3, 3)))
    res = SolveResult("x", "cap", body, {"root": "root", "head": "head", "left_hand": "head", "right_hand": "head"},
                      {}, stats=dict(HOPS_STATS), metrics=dict(METRICS), capture_path=str(tmp_path / "cap"))
    assert isinstance(res.stats, SolveStats) and isinstance(res.metrics, Metrics)
    new = res.evolve(capture_path=None)
    assert new is not res and res.capture_path == tmp_path / "cap" and new.capture_path is None
    out = write_result(res, tmp_path / "out")
    st = json.loads((out / "stats.json").read_text())
    assert st["stats"] == {**HOPS_STATS, "capture_path": str(tmp_path / "cap")}
    assert json.loads((out / "metrics.json").read_text()) == METRICS
    back = read_result(out)
    assert back.capture_path == tmp_path / "cap" and "capture_path" not in back.stats
    assert back.stats == res.stats and back.metrics == res.metrics


@pytest.mark.parametrize("odd", [
    {"iterations": "9"}, {"iterations": True}, {"wall_time_s": "1"}, {"variant": 3},
    {"registration": {"estimated": "abc"}}, {"registration": {"estimated": [], "camera_time_offset_s": None}},
    {"registration": [1, 2]}, {"registration": {"other": 1}},
    {"calibration": {"T_head_camera": [[1]]}}, {"calibration": dict(GRAPH_STATS["calibration"], T_world_imu="x")},
    {"error_before": [1, 2]}, {"iterations": 1e400},
])
def test_stats_odd_values_kept_as_they_are(odd):
    """A hand-edited stats.json reads back and writes the same JSON (odd values stay in extra)."""
    s = SolveStats.from_dict(odd)
    assert s.to_dict() == odd and set(s.extra) == set(odd)

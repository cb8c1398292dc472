"""The helpers that the sim/io split shared between places that checked the same thing twice."""
from __future__ import annotations

import json

import pytest

from hops_graph.errors import CaptureError
from hops_graph.io.bvh_parse import split_lines
from hops_graph.io.ireplica import read_ireplica_motion, read_ireplica_object
from hops_graph.sim.config import CameraConfig, ObjectLocConfig


@pytest.mark.parametrize("make, message", [
    (lambda: CameraConfig(outlier_min_m=2.0, outlier_max_m=1.5),
     "CameraConfig.outlier_max_m (1.5) must be >= outlier_min_m (2.0)"),
    (lambda: CameraConfig(blank_min_s=1.0, blank_max_s=0.5),
     "CameraConfig.blank_max_s (0.5) must be >= blank_min_s (1.0)"),
    (lambda: ObjectLocConfig(outlier_min_m=1.0, outlier_max_m=0.5),
     "ObjectLocConfig.outlier_max_m (0.5) must be >= outlier_min_m (1.0)"),
])
def test_range_order_messages(make, message):
    with pytest.raises(ValueError) as e:
        make()
    assert str(e.value) == message


def test_ireplica_entries_name_the_missing_key(tmp_path):
    obj = tmp_path / "obj.json"
    obj.write_text(json.dumps({"locations": [{"time": 0.0, "position": [0, 0, 0]}]}))
    with pytest.raises(CaptureError, match=r"locations\[0\]\.quaternion.*required key is missing"):
        read_ireplica_object(obj)
    obj.write_text(json.dumps({"locations": [3]}))
    with pytest.raises(CaptureError, match="must be an object with time, position and quaternion"):
        read_ireplica_object(obj)
    mot = tmp_path / "motion.json"
    mot.write_text(json.dumps([{"time": 0.0, "pose": [0.0] * 72}]))
    with pytest.raises(CaptureError, match=r"\[0\]\.translation.*required key is missing"):
        read_ireplica_motion(mot)
    mot.write_text(json.dumps(["x"]))
    with pytest.raises(CaptureError, match="must be an object with time, pose and translation"):
        read_ireplica_motion(mot)


def test_bvh_lines_split_on_any_newline():
    assert split_lines("a\r\nb\rc\nd") == ["a", "b", "c", "d"]

"""The numbers of the capture summary on the tiny capture (see ``tests/conftest.py``)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import (BODY_FRAMES, CAMERA_FRAMES, CAMERA_LOW_FRAMES, CAMERA_NAN_FRAMES, CAMERA_T0,
                      GT_POINT_FRAMES, OBJECT_LOCALIZATIONS, OBJECT_NAME, make_tiny_capture)
from hops_graph.core.capture import ContactInterval, Hinge, read_capture
from hops_graph.core.summary import MAX_LISTED, format_summary, summarize_capture


@pytest.fixture
def summary(tiny_capture):
    return summarize_capture(read_capture(tiny_capture))


def test_streams(summary, tiny_capture):
    s = summary
    assert (s.name, s.format, s.format_version) == ("tiny-drag-box", "hops-sequence", 1)
    assert s.path == str(tiny_capture)
    assert s.body_frames == BODY_FRAMES and s.n_joints == 4
    assert s.body_duration_s == pytest.approx(2.0)
    assert s.body_rate_hz == pytest.approx(60.0)
    assert s.camera_frames == CAMERA_FRAMES
    assert s.camera_duration_s == pytest.approx((CAMERA_FRAMES - 1) / 30.0)
    assert s.camera_rate_hz == pytest.approx(30.0)
    assert s.camera_start_s == pytest.approx(CAMERA_T0)


def test_gate_counts(summary):
    assert summary.confidence_gate == 0.5
    assert summary.camera_localized == CAMERA_FRAMES - len(CAMERA_NAN_FRAMES) == 57
    assert summary.camera_gated == CAMERA_FRAMES - len(CAMERA_NAN_FRAMES) - len(CAMERA_LOW_FRAMES) == 54


def test_gate_is_inclusive():
    cap = make_tiny_capture(gt=False)
    cap.camera.confidence[CAMERA_LOW_FRAMES[0]] = 0.5
    assert summarize_capture(cap).camera_gated == 55
    assert summarize_capture(cap, gate=0.9).camera_gated == 0


def test_objects(summary):
    (o,) = summary.objects
    assert (o.name, o.motion) == (OBJECT_NAME, "drag")
    assert (o.n_localizations, o.n_localized, o.n_gated) == (OBJECT_LOCALIZATIONS, 11, 10)
    assert (o.model_vertices, o.model_faces) == (8, 12)
    assert o.hinge_point is None and o.hinge_axis is None


def test_hinge_is_reported():
    cap = make_tiny_capture(gt=False)
    obj = cap.objects[OBJECT_NAME]
    obj.motion, obj.hinge = "hinge", Hinge(np.array([2.0, 0.5, 0.0]), np.array([0.0, 0.0, 1.0]))
    s = summarize_capture(cap)
    assert s.objects[0].hinge_point == (2.0, 0.5, 0.0) and s.objects[0].hinge_axis == (0.0, 0.0, 1.0)
    assert "hinge through (2.00, 0.50, 0.00) m, axis (0.00, 0.00, 1.00)" in format_summary(s)


def test_contacts(summary):
    (c,) = summary.contacts
    assert (c.object, c.hands, c.start_s, c.end_s) == (OBJECT_NAME, "both", 0.5, 1.5)
    assert c.duration_s == pytest.approx(1.0)
    assert summary.contact_duration_s == pytest.approx(1.0)


def test_calib_gt_scene(summary):
    assert summary.calib_keys == ("T_head_camera", "T_world_imu", "camera_time_offset")
    assert summary.camera_time_offset == pytest.approx(-CAMERA_T0)
    assert summary.has_gt and summary.gt_objects == (OBJECT_NAME,)
    assert summary.has_gt_points and summary.gt_point_frames == len(GT_POINT_FRAMES)
    assert summary.scene_points == 50


def test_without_optional_parts():
    s = summarize_capture(make_tiny_capture(scene=False, calib=False, gt=False))
    assert s.calib_keys == () and s.camera_time_offset is None
    assert not s.has_gt and not s.has_gt_points and s.gt_point_frames == 0
    assert s.scene_points == 0 and s.path is None
    text = format_summary(s)
    assert "gt       none" in text and "scene    none" in text
    assert "to estimate: T_head_camera, T_world_imu, camera_time_offset" in text


def test_text(summary):
    text = format_summary(summary)
    lines = text.splitlines()
    assert len(lines) <= 30
    assert lines[0].startswith("capture  tiny-drag-box  (hops-sequence v1)")
    assert "121 frames, 2.00 s at 60.0 Hz, 4 joints" in text
    assert "57 localized (95%), 54 pass the 0.5 gate (90%)" in text
    assert "12 localizations, 11 localized, 10 pass the gate; model 8 vertices, 12 faces" in text
    assert "0.500 ..    1.500 s  (1.000 s)" in text
    assert "camera_time_offset=-10 s" in text
    assert "scene    50 points" in text
    assert "point clouds for 2 frames" in text


def test_text_stays_on_one_screen():
    cap = make_tiny_capture(gt=False)
    box = cap.objects[OBJECT_NAME]
    cap.objects = {f"box{i:02d}": box for i in range(20)}
    cap.contacts = [ContactInterval(f"box{i:02d}", 0.5, 1.5, "left") for i in range(20)]
    text = format_summary(summarize_capture(cap))
    assert len(text.splitlines()) <= 30
    assert f"... and {20 - MAX_LISTED} more objects" in text
    assert f"... and {20 - MAX_LISTED} more intervals" in text


def test_single_frame_rate_is_none():
    cap = make_tiny_capture(gt=False)
    cap.camera.t, cap.camera.T_world_camera, cap.camera.confidence = (
        cap.camera.t[:1], cap.camera.T_world_camera[:1], cap.camera.confidence[:1])
    s = summarize_capture(cap)
    assert s.camera_rate_hz is None and s.camera_duration_s == 0.0
    assert "at - " in format_summary(s)


def test_clock_overlap_with_the_calibrated_offset(summary):
    # camera 10.0 .. 11.967 s, offset -10 s: 0 .. 1.967 s on the body clock, body 0 .. 2 s
    assert summary.offset_known and summary.clock_offset_s == -10.0
    assert summary.overlap_s == pytest.approx((CAMERA_FRAMES - 1) / 30.0)
    assert summary.overlap_share == pytest.approx((CAMERA_FRAMES - 1) / 30.0 / 2.0)
    assert not summary.clocks_disjoint
    text = format_summary(summary)
    assert "clocks   camera and body overlap 1.97 s (98% of the body's 2.00 s; offset -10 s)" in text
    assert "WARNING" not in text
    box = summary.objects[0]
    assert box.first_s == pytest.approx(CAMERA_T0) and box.inside_body_share == 1.0
    assert "seen 10.00..11.83 s, 100% within the body span" in text


def test_disjoint_clocks_warn_in_the_summary_and_the_log(caplog):
    """An imported Aria capture: the camera clock starts at 149.2 s, the body covers 0 to 2 s."""
    cap = make_tiny_capture(gt=False, calib=False)
    cap.camera.t = cap.camera.t - CAMERA_T0 + 149.2
    with caplog.at_level("WARNING", logger="hops_graph.core.summary"):
        s = summarize_capture(cap)
    assert s.clocks_disjoint and s.overlap_s == 0.0 and not s.offset_known
    text = format_summary(s)
    assert "clocks   camera and body overlap 0.00 s (0% of the body's 2.00 s; offset unknown, taken as 0)" in text
    warn = [ln for ln in text.splitlines() if ln.startswith("WARNING")]
    assert len(warn) == 1 and "149.2 to 151.167 s" in warn[0] and "do not overlap" in warn[0]
    assert "camera_time_offset in calib.json" in warn[0]
    assert any(r.levelname == "WARNING" and "do not overlap" in r.getMessage() for r in caplog.records)
    assert "0% within the body span" in text


def test_no_clock_line_without_a_camera():
    cap = make_tiny_capture(gt=False)
    cap.camera.t, cap.camera.T_world_camera, cap.camera.confidence = np.zeros(0), np.zeros((0, 4, 4)), np.zeros(0)
    text = format_summary(summarize_capture(cap))
    assert "clocks" not in text and "WARNING" not in text

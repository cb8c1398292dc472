"""The capture format: round trips, the atomic writer, and one test per fault the reader rejects.

Each fault test damages one file of a fresh copy of the tiny capture (``tests/conftest.py``) and
checks that :func:`read_capture` raises a :class:`CaptureError` naming that file, the key and the
first bad frame.
"""
from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hops_graph.outputs import OutputError

import builders as B
from builders import load_npz, rewrite_npz
from conftest import (BODY_FRAMES, CAMERA_NAN_FRAMES, GT_POINT_FRAMES, OBJECT_NAME,
                      make_tiny_capture, make_tiny_gt_points)
from hops_graph.core.capture import (CONFIDENCE_GATE, Hinge, ObjectModel, read_capture, write_capture)
from hops_graph.errors import CaptureError

BOX = f"objects/{OBJECT_NAME}"


# ----------------------------------------------------------------------------- helpers
def edit_json(path: Path, fn) -> None:
    B.edit_json(path, fn, indent=2)


def expect_fault(folder: Path, file: str, key: str | None = None, frame: int | None = None,
                 match: str | None = None, **read_kw) -> CaptureError:
    """read_capture(folder) must fail naming ``file`` (relative), ``key`` and ``frame``."""
    with pytest.raises(CaptureError) as info:
        read_capture(folder, **read_kw)
    e = info.value
    msg = str(e)
    assert Path(e.file) == folder / file, msg
    assert str(folder / file) in msg
    assert e.key == key, msg
    assert e.frame == frame, msg
    if key is not None:
        assert f"key '{key}'" in msg
    if frame is not None:
        assert f"frame {frame}" in msg
    if match is not None:
        assert match in msg, msg
    assert "\n" not in msg
    return e


def assert_same_body(a, b) -> None:
    assert a.joint_names == b.joint_names
    for k in ("t", "parents", "offsets", "local_rotvec", "root_translation"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)


def assert_same_capture(a, b) -> None:
    assert (a.meta.name, a.meta.format, a.meta.version, a.meta.body_roles, a.meta.extra) == \
           (b.meta.name, b.meta.format, b.meta.version, b.meta.body_roles, b.meta.extra)
    assert_same_body(a.body, b.body)
    for k in ("t", "T_world_camera", "confidence"):
        np.testing.assert_array_equal(getattr(a.camera, k), getattr(b.camera, k), err_msg=k)
    assert a.contacts == b.contacts
    assert a.objects.keys() == b.objects.keys()
    for name, oa in a.objects.items():
        ob = b.objects[name]
        assert (oa.motion, oa.model_file) == (ob.motion, ob.model_file)
        np.testing.assert_array_equal(oa.model.vertices, ob.model.vertices)
        if oa.model.faces is None:
            assert ob.model.faces is None
        else:
            np.testing.assert_array_equal(oa.model.faces, ob.model.faces)
        for k in ("t", "T_world_object", "confidence"):
            np.testing.assert_array_equal(getattr(oa.localizations, k), getattr(ob.localizations, k))
        if oa.hinge is None:
            assert ob.hinge is None
        else:
            np.testing.assert_array_equal(oa.hinge.point, ob.hinge.point)
            np.testing.assert_array_equal(oa.hinge.axis, ob.hinge.axis)
    if a.scene_points is None:
        assert b.scene_points is None
    else:
        np.testing.assert_array_equal(a.scene_points, b.scene_points)
    for k in ("T_head_camera", "T_world_imu", "camera_time_offset"):
        va, vb = getattr(a.calib, k), getattr(b.calib, k)
        assert (va is None) == (vb is None), k
        if va is not None:
            np.testing.assert_array_equal(va, vb, err_msg=k)
    assert (a.gt is None) == (b.gt is None)
    if a.gt is not None:
        assert_same_body(a.gt.body, b.gt.body)
        assert a.gt.objects.keys() == b.gt.objects.keys()
        for name, (t, T) in a.gt.objects.items():
            np.testing.assert_array_equal(t, b.gt.objects[name][0])
            np.testing.assert_array_equal(T, b.gt.objects[name][1])
        for k in ("T_head_camera", "T_world_imu", "camera_time_offset"):
            np.testing.assert_array_equal(getattr(a.gt.calib, k), getattr(b.gt.calib, k), err_msg=k)


# ----------------------------------------------------------------------------- round trips
def test_round_trip_keeps_every_array(tmp_path):
    cap = make_tiny_capture()
    points = make_tiny_gt_points()
    out = write_capture(cap, tmp_path / "cap", gt_points=points)
    back = read_capture(out)
    assert back.path == out
    assert_same_capture(cap, back)
    assert back.gt.point_frames == GT_POINT_FRAMES
    for i, pts in points.items():
        np.testing.assert_array_equal(back.gt.frame_points(i), pts)


def test_round_trip_without_optional_parts(tmp_path):
    cap = make_tiny_capture(scene=False, calib=False, gt=False)
    out = write_capture(cap, tmp_path / "cap")
    for optional in ("scene.ply", "calib.json", "gt"):
        assert not (out / optional).exists()
    back = read_capture(out)
    assert back.scene_points is None and back.gt is None and back.calib.is_empty()
    assert_same_capture(cap, back)


def test_round_trip_of_a_read_capture_keeps_gt_points(tmp_path, tiny_capture):
    cap = read_capture(tiny_capture)
    back = read_capture(write_capture(cap, tmp_path / "again"))
    assert_same_capture(cap, back)
    assert back.gt.point_frames == GT_POINT_FRAMES
    np.testing.assert_array_equal(back.gt.frame_points(60), cap.gt.frame_points(60))


def test_round_trip_hinge_point_cloud_model_and_extras(tmp_path):
    cap = make_tiny_capture(gt=False)
    obj = cap.objects[OBJECT_NAME]
    obj.motion = "hinge"
    obj.hinge = Hinge(np.array([2.0, 0.5, 0.0]), np.array([0.0, 0.0, 1.0]))
    obj.model = ObjectModel(np.random.default_rng(3).uniform(-0.2, 0.2, (30, 3)))
    cap.meta.extra = {"recorded_with": "tiny rig", "subject": 3}
    back = read_capture(write_capture(cap, tmp_path / "cap"))
    assert_same_capture(cap, back)
    assert back.objects[OBJECT_NAME].model.faces is None


def test_load_gt_false_skips_gt(tiny_capture):
    assert read_capture(tiny_capture, load_gt=False).gt is None
    (tiny_capture / "gt" / "body.npz").unlink()
    assert read_capture(tiny_capture, load_gt=False).gt is None


# ----------------------------------------------------------------------------- atomic writer
def _siblings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_writer_refuses_to_overwrite_without_flag(tmp_path):
    out = write_capture(make_tiny_capture(), tmp_path / "cap")
    before = (out / "meta.json").read_text()
    renamed = make_tiny_capture()
    renamed.meta.name = "renamed"
    with pytest.raises(OutputError, match="pass --force"):
        write_capture(renamed, out)
    assert (out / "meta.json").read_text() == before
    write_capture(renamed, out, overwrite=True)
    assert read_capture(out).meta.name == "renamed"
    assert _siblings(tmp_path) == ["cap"]


def test_writer_leaves_nothing_behind_when_validation_fails(tmp_path):
    cap = make_tiny_capture()
    cap.body.local_rotvec[17, 2, 0] = np.nan
    with pytest.raises(CaptureError) as info:
        write_capture(cap, tmp_path / "cap")
    e = info.value
    assert e.file == str(tmp_path / "cap" / "body.npz") and e.key == "local_rotvec" and e.frame == 17
    assert e.detail.startswith("not written, the capture would be invalid: ")
    assert _siblings(tmp_path) == []


def test_writer_leaves_nothing_behind_when_writing_fails(tmp_path):
    cap = make_tiny_capture()
    cap.meta.extra = {"not_json": object()}
    with pytest.raises(TypeError):
        write_capture(cap, tmp_path / "cap")
    assert _siblings(tmp_path) == []


def test_failed_overwrite_keeps_the_old_capture(tmp_path):
    out = write_capture(make_tiny_capture(), tmp_path / "cap")
    bad = make_tiny_capture()
    bad.contacts[0] = replace(bad.contacts[0], hands="feet")
    with pytest.raises(CaptureError, match="hands"):
        write_capture(bad, out, overwrite=True)
    assert read_capture(out).contacts[0].hands == "both"
    assert _siblings(tmp_path) == ["cap"]


def test_writer_rejects_object_names_that_are_not_folder_names(tmp_path):
    cap = make_tiny_capture(gt=False)
    cap.objects = {"../evil": cap.objects[OBJECT_NAME]}
    with pytest.raises(CaptureError, match="plain folder name"):
        write_capture(cap, tmp_path / "cap")
    assert _siblings(tmp_path) == []


# ----------------------------------------------------------------------------- faults: files
@pytest.mark.parametrize("file", ["meta.json", "body.npz", "contacts.json",
                                  f"{BOX}/object.json", f"{BOX}/localizations.npz", f"{BOX}/model.ply"])
def test_missing_required_file(tiny_capture, file):
    (tiny_capture / file).unlink()
    expect_fault(tiny_capture, file, match="missing")


@pytest.mark.slow
def test_capture_without_camera_is_valid_and_solvers_say_what_they_need(tiny_capture, tmp_path):
    import subprocess
    import sys

    (tiny_capture / "camera.npz").unlink()
    cap = read_capture(tiny_capture)
    assert len(cap.camera.t) == 0 and cap.camera.gated().sum() == 0
    write_capture(cap, tmp_path / "copy")
    assert not (tmp_path / "copy" / "camera.npz").exists()
    r = subprocess.run([sys.executable, "-m", "hops_graph.cli", "validate", str(tiny_capture)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and "camera   none" in r.stdout
    for solver in ("hops", "graph"):
        r = subprocess.run([sys.executable, "-m", "hops_graph.cli", "run", str(tiny_capture), "--solver", solver,
                            "--out", str(tmp_path / solver)], capture_output=True, text=True)
        assert r.returncode == 2 and "camera.npz" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_model_file_named_in_object_json_is_missing(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json", lambda d: d.update(model="chair.obj"))
    expect_fault(tiny_capture, f"{BOX}/chair.obj", match="missing")


def test_not_a_capture_folder(tmp_path):
    with pytest.raises(CaptureError, match="not a capture folder"):
        read_capture(tmp_path / "nowhere")


# ----------------------------------------------------------------------------- faults: arrays
def test_missing_key(tiny_capture):
    rewrite_npz(tiny_capture / "body.npz", local_rotvec=None)
    expect_fault(tiny_capture, "body.npz", key="local_rotvec", match="missing")


def test_wrong_shape(tiny_capture):
    tr = load_npz(tiny_capture / "body.npz")["root_translation"]
    rewrite_npz(tiny_capture / "body.npz", root_translation=tr[:-1])
    expect_fault(tiny_capture, "body.npz", key="root_translation", match=f"({BODY_FRAMES},3)")


def test_wrong_shape_of_poses(tiny_capture):
    T = load_npz(tiny_capture / "camera.npz")["T_world_camera"]
    rewrite_npz(tiny_capture / "camera.npz", T_world_camera=T[:, :3, :])
    expect_fault(tiny_capture, "camera.npz", key="T_world_camera", match="shape")


def test_wrong_dtype_strings_where_floats_are_needed(tiny_capture):
    c = load_npz(tiny_capture / "camera.npz")["confidence"]
    rewrite_npz(tiny_capture / "camera.npz", confidence=c.astype(str))
    expect_fault(tiny_capture, "camera.npz", key="confidence", match="float")


def test_wrong_dtype_float_parents(tiny_capture):
    p = load_npz(tiny_capture / "body.npz")["parents"]
    rewrite_npz(tiny_capture / "body.npz", parents=p.astype(np.float64))
    expect_fault(tiny_capture, "body.npz", key="parents", match="integer")


def test_nan_in_body_arrays(tiny_capture):
    rv = load_npz(tiny_capture / "body.npz")["local_rotvec"]
    rv[17, 1, 2] = np.nan
    rv[30, 0, 0] = np.nan
    rewrite_npz(tiny_capture / "body.npz", local_rotvec=rv)
    expect_fault(tiny_capture, "body.npz", key="local_rotvec", frame=17, match="NaN")


def test_nan_in_body_offsets_names_the_joint_not_a_frame(tiny_capture):
    off = load_npz(tiny_capture / "body.npz")["offsets"]
    off[2, 1] = np.nan
    rewrite_npz(tiny_capture / "body.npz", offsets=off)
    expect_fault(tiny_capture, "body.npz", key="offsets", match="row 2")


def test_partly_nan_pose_block(tiny_capture):
    T = load_npz(tiny_capture / "camera.npz")["T_world_camera"]
    T[12, 0, 3] = np.nan
    rewrite_npz(tiny_capture / "camera.npz", T_world_camera=T)
    expect_fault(tiny_capture, "camera.npz", key="T_world_camera", frame=12, match="partly NaN")


def test_infinite_pose_block_is_not_a_failure_row(tiny_capture):
    T = load_npz(tiny_capture / BOX / "localizations.npz")["T_world_object"]
    T[2] = np.inf
    rewrite_npz(tiny_capture / BOX / "localizations.npz", T_world_object=T)
    expect_fault(tiny_capture, f"{BOX}/localizations.npz", key="T_world_object", frame=2)


def test_unsorted_time_stamps(tiny_capture):
    t = load_npz(tiny_capture / "camera.npz")["t"]
    t[[30, 31]] = t[[31, 30]]
    rewrite_npz(tiny_capture / "camera.npz", t=t)
    expect_fault(tiny_capture, "camera.npz", key="t", frame=31, match="strictly increasing")


def test_repeated_time_stamps(tiny_capture):
    t = load_npz(tiny_capture / "body.npz")["t"]
    t[50] = t[49]
    rewrite_npz(tiny_capture / "body.npz", t=t)
    expect_fault(tiny_capture, "body.npz", key="t", frame=50, match="strictly increasing")


def test_parent_not_before_child(tiny_capture):
    rewrite_npz(tiny_capture / "body.npz", parents=np.array([-1, 0, 2, 0]))
    expect_fault(tiny_capture, "body.npz", key="parents", match="joint 2 ('left_wrist') has parent 2")


def test_second_root(tiny_capture):
    rewrite_npz(tiny_capture / "body.npz", parents=np.array([-1, 0, 0, -1]))
    expect_fault(tiny_capture, "body.npz", key="parents", match="joint 3")


def test_repeated_joint_name(tiny_capture):
    rewrite_npz(tiny_capture / "body.npz", joint_names=np.array(["pelvis", "head", "head", "right_wrist"]))
    expect_fault(tiny_capture, "body.npz", key="joint_names", match="'head' repeats")


def test_non_orthonormal_rotation_block(tiny_capture):
    T = load_npz(tiny_capture / BOX / "localizations.npz")["T_world_object"]
    T[3, :3, :3] *= 1.01
    rewrite_npz(tiny_capture / BOX / "localizations.npz", T_world_object=T)
    expect_fault(tiny_capture, f"{BOX}/localizations.npz", key="T_world_object", frame=3,
                 match="orthonormal")


def test_reflection_is_not_a_rotation(tiny_capture):
    T = load_npz(tiny_capture / "camera.npz")["T_world_camera"]
    T[4, :3, 0] *= -1.0
    rewrite_npz(tiny_capture / "camera.npz", T_world_camera=T)
    expect_fault(tiny_capture, "camera.npz", key="T_world_camera", frame=4, match="det")


def test_bad_last_row(tiny_capture):
    T = load_npz(tiny_capture / "camera.npz")["T_world_camera"]
    T[25, 3, 2] = 0.1
    rewrite_npz(tiny_capture / "camera.npz", T_world_camera=T)
    expect_fault(tiny_capture, "camera.npz", key="T_world_camera", frame=25, match="[0 0 0 1]")


def test_confidence_out_of_range(tiny_capture):
    c = load_npz(tiny_capture / "camera.npz")["confidence"]
    c[14] = 1.2
    rewrite_npz(tiny_capture / "camera.npz", confidence=c)
    expect_fault(tiny_capture, "camera.npz", key="confidence", frame=14, match="[0, 1]")


def test_confidence_nonzero_where_the_pose_is_nan(tiny_capture):
    c = load_npz(tiny_capture / "camera.npz")["confidence"]
    c[CAMERA_NAN_FRAMES[0]] = CONFIDENCE_GATE
    rewrite_npz(tiny_capture / "camera.npz", confidence=c)
    expect_fault(tiny_capture, "camera.npz", key="confidence", frame=CAMERA_NAN_FRAMES[0],
                 match="must be 0")


def test_object_array_that_needs_pickle(tiny_capture):
    names = np.array(["pelvis", "head", "left_wrist", "right_wrist"], dtype=object)
    rewrite_npz(tiny_capture / "body.npz", joint_names=names)
    expect_fault(tiny_capture, "body.npz", key="joint_names", match="pickle")


def test_file_that_is_not_an_npz(tiny_capture):
    (tiny_capture / "camera.npz").write_text("t,confidence\n0.0,1.0\n")
    expect_fault(tiny_capture, "camera.npz", match="not an .npz")


# ----------------------------------------------------------------------------- faults: meta.json
def test_unknown_format_name(tiny_capture):
    edit_json(tiny_capture / "meta.json", lambda d: d.update(format="hops-seq"))
    expect_fault(tiny_capture, "meta.json", key="format", match="'hops-seq'")


def test_unknown_version(tiny_capture):
    edit_json(tiny_capture / "meta.json", lambda d: d.update(version=2))
    expect_fault(tiny_capture, "meta.json", key="version", match="unknown version 2")


def test_body_role_naming_a_missing_joint(tiny_capture):
    edit_json(tiny_capture / "meta.json", lambda d: d["body_roles"].update(head="skull"))
    expect_fault(tiny_capture, "meta.json", key="body_roles.head", match="'skull'")


def test_body_role_missing(tiny_capture):
    edit_json(tiny_capture / "meta.json", lambda d: d["body_roles"].pop("right_hand"))
    expect_fault(tiny_capture, "meta.json", key="body_roles.right_hand", match="missing")


# ----------------------------------------------------------------------------- faults: contacts
def _edit_interval(folder: Path, **changes) -> None:
    edit_json(folder / "contacts.json", lambda d: d["intervals"][0].update(changes))


def test_contact_outside_the_recording(tiny_capture):
    _edit_interval(tiny_capture, end=2.5)
    expect_fault(tiny_capture, "contacts.json", key="intervals[0]", match="outside the recording")


def test_overlapping_intervals_of_one_object(tiny_capture):
    edit_json(tiny_capture / "contacts.json", lambda d: d["intervals"].append(
        {"object": OBJECT_NAME, "start": 1.2, "end": 1.8, "hands": "left"}))
    expect_fault(tiny_capture, "contacts.json", key="intervals[1]", match="overlap")


def test_touching_intervals_are_fine(tiny_capture):
    edit_json(tiny_capture / "contacts.json", lambda d: d["intervals"].append(
        {"object": OBJECT_NAME, "start": 1.5, "end": 1.8, "hands": "left"}))
    assert len(read_capture(tiny_capture).contacts) == 2


def test_unknown_hands(tiny_capture):
    _edit_interval(tiny_capture, hands="feet")
    expect_fault(tiny_capture, "contacts.json", key="intervals[0].hands", match="'feet'")


def test_start_not_before_end(tiny_capture):
    _edit_interval(tiny_capture, start=1.5, end=1.5)
    expect_fault(tiny_capture, "contacts.json", key="intervals[0]", match="before end")


def test_contact_naming_an_unknown_object(tiny_capture):
    _edit_interval(tiny_capture, object="chair")
    expect_fault(tiny_capture, "contacts.json", key="intervals[0].object", match="'chair'")


def test_contact_time_that_is_not_a_number(tiny_capture):
    _edit_interval(tiny_capture, start="0.5")
    expect_fault(tiny_capture, "contacts.json", key="intervals[0].start", match="finite time")


# ----------------------------------------------------------------------------- faults: object.json
def test_hinge_missing(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json", lambda d: d.update(motion="hinge"))
    expect_fault(tiny_capture, f"{BOX}/object.json", key="hinge", match="missing")


def test_hinge_zero_axis(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json",
              lambda d: d.update(motion="hinge", hinge={"point": [2, 0.5, 0], "axis": [0, 0, 0]}))
    expect_fault(tiny_capture, f"{BOX}/object.json", key="hinge.axis", match="zero")


def test_hinge_axis_not_numbers(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json",
              lambda d: d.update(motion="hinge", hinge={"point": [2, 0.5, 0], "axis": ["z", 0, 1]}))
    expect_fault(tiny_capture, f"{BOX}/object.json", key="hinge.axis", match="3 finite numbers")


def test_hinge_axis_is_normalized(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json",
              lambda d: d.update(motion="hinge", hinge={"point": [2, 0.5, 0], "axis": [0, 0, 2]}))
    np.testing.assert_allclose(read_capture(tiny_capture).objects[OBJECT_NAME].hinge.axis, [0, 0, 1])


def test_unknown_motion(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json", lambda d: d.update(motion="roll"))
    expect_fault(tiny_capture, f"{BOX}/object.json", key="motion", match="'roll'")


def test_model_outside_the_object_folder(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json", lambda d: d.update(model="../../scene.ply"))
    expect_fault(tiny_capture, f"{BOX}/object.json", key="model", match="inside")


# ----------------------------------------------------------------------------- faults: JSON, calib
def test_invalid_json_names_the_line(tiny_capture):
    (tiny_capture / "contacts.json").write_text(
        '{"intervals": [\n  {"object": "box", "start": 0.5, "end": 1.5, "hands": "both"},\n  oops\n]}\n')
    expect_fault(tiny_capture, "contacts.json", match="line 3")


def test_json_that_is_not_an_object(tiny_capture):
    (tiny_capture / "meta.json").write_text("[1, 2]")
    expect_fault(tiny_capture, "meta.json", match="JSON object")


def test_calib_rotation_not_orthonormal(tiny_capture):
    def skew(d):
        d["T_head_camera"][0][1] += 0.01
    edit_json(tiny_capture / "calib.json", skew)
    expect_fault(tiny_capture, "calib.json", key="T_head_camera", match="orthonormal")


def test_calib_time_offset_not_a_number(tiny_capture):
    edit_json(tiny_capture / "calib.json", lambda d: d.update(camera_time_offset="-10"))
    expect_fault(tiny_capture, "calib.json", key="camera_time_offset", match="finite number")


def test_calib_keys_may_be_absent(tiny_capture):
    edit_json(tiny_capture / "calib.json", lambda d: d.pop("T_world_imu"))
    cal = read_capture(tiny_capture).calib
    assert cal.T_world_imu is None and cal.T_head_camera is not None


# ----------------------------------------------------------------------------- faults: gt/
def test_gt_missing_body(tiny_capture):
    (tiny_capture / "gt" / "body.npz").unlink()
    expect_fault(tiny_capture, "gt/body.npz", match="missing")


def test_gt_nan_in_body(tiny_capture):
    tr = load_npz(tiny_capture / "gt" / "body.npz")["root_translation"]
    tr[40, 2] = np.nan
    rewrite_npz(tiny_capture / "gt" / "body.npz", root_translation=tr)
    expect_fault(tiny_capture, "gt/body.npz", key="root_translation", frame=40)


def test_gt_object_array_that_needs_pickle(tiny_capture):
    f = tiny_capture / "gt" / "objects" / f"{OBJECT_NAME}.npz"
    rewrite_npz(f, T_world_object=np.array([None] * BODY_FRAMES, dtype=object))
    expect_fault(tiny_capture, f"gt/objects/{OBJECT_NAME}.npz", key="T_world_object", match="pickle")


def test_gt_object_not_on_every_body_frame(tiny_capture):
    f = tiny_capture / "gt" / "objects" / f"{OBJECT_NAME}.npz"
    d = load_npz(f)
    rewrite_npz(f, t=d["t"][:-1], T_world_object=d["T_world_object"][:-1])
    expect_fault(tiny_capture, f"gt/objects/{OBJECT_NAME}.npz", key="t", match="every body frame")


def test_gt_object_times_off_the_body_clock(tiny_capture):
    f = tiny_capture / "gt" / "objects" / f"{OBJECT_NAME}.npz"
    t = load_npz(f)["t"]
    t[70:] += 0.001
    rewrite_npz(f, t=t)
    expect_fault(tiny_capture, f"gt/objects/{OBJECT_NAME}.npz", key="t", frame=70, match="body clock")


def test_gt_object_nan_pose(tiny_capture):
    f = tiny_capture / "gt" / "objects" / f"{OBJECT_NAME}.npz"
    T = load_npz(f)["T_world_object"]
    T[9] = np.nan
    rewrite_npz(f, T_world_object=T)
    expect_fault(tiny_capture, f"gt/objects/{OBJECT_NAME}.npz", key="T_world_object", frame=9)


def test_gt_object_unknown(tiny_capture):
    g = tiny_capture / "gt" / "objects"
    (g / f"{OBJECT_NAME}.npz").rename(g / "chair.npz")
    expect_fault(tiny_capture, "gt/objects/chair.npz", match="'chair'")


def test_gt_invalid_calib_json(tiny_capture):
    (tiny_capture / "gt" / "calib.json").write_text('{"camera_time_offset": -10.0,\n}')
    expect_fault(tiny_capture, "gt/calib.json", match="line 2")


def test_gt_points_object_array(tiny_capture):
    np.save(tiny_capture / "gt" / "points" / "frame_60.npy", np.array([None, 1], dtype=object),
            allow_pickle=True)
    expect_fault(tiny_capture, "gt/points/frame_60.npy", frame=60, match="pickle")


def test_gt_points_wrong_shape(tiny_capture):
    np.save(tiny_capture / "gt" / "points" / "frame_0.npy", np.zeros((10, 2)))
    expect_fault(tiny_capture, "gt/points/frame_0.npy", frame=0, match="(P,3)")


def test_gt_points_beyond_the_recording(tiny_capture):
    np.save(tiny_capture / "gt" / "points" / f"frame_{BODY_FRAMES}.npy", np.zeros((10, 3)))
    expect_fault(tiny_capture, f"gt/points/frame_{BODY_FRAMES}.npy", frame=BODY_FRAMES,
                 match=f"{BODY_FRAMES} frames")


def test_gt_points_badly_named(tiny_capture):
    np.save(tiny_capture / "gt" / "points" / "cloud_3.npy", np.zeros((10, 3)))
    expect_fault(tiny_capture, "gt/points/cloud_3.npy", match="frame_<body frame index>.npy")


def test_gt_frame_points_of_a_frame_without_cloud(tiny_capture):
    gt = read_capture(tiny_capture).gt
    with pytest.raises(CaptureError) as info:
        gt.frame_points(5)
    assert info.value.frame == 5


# ----------------------------------------------------------------------------- the docs
def test_docs_example_writes_a_valid_capture(tmp_path):
    doc = (Path(__file__).resolve().parents[1] / "docs" / "format.md").read_text()
    section = doc.split("## Writing a capture from Python", 1)[1]
    code = section.split("```python", 1)[1].split("```", 1)[0]
    exec(compile(code, "docs/format.md", "exec"), {"out_dir": tmp_path})
    cap = read_capture(tmp_path / "my-first-capture")
    assert cap.meta.name == "my-first-capture" and cap.camera.gated().sum() == 59


# ----------------------------------------------------------------------------- the CLI
def _validate(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hops_graph.cli", "validate", str(folder)],
                          capture_output=True, text=True, timeout=120)


def test_cli_validate_good_capture(tiny_capture):
    r = _validate(tiny_capture)
    assert r.returncode == 0, r.stderr
    assert "tiny-drag-box" in r.stdout
    assert "54 pass the 0.5 gate" in r.stdout
    assert "Traceback" not in r.stdout + r.stderr


def test_cli_validate_broken_capture(tiny_capture):
    c = load_npz(tiny_capture / "camera.npz")["confidence"]
    c[14] = 1.2
    rewrite_npz(tiny_capture / "camera.npz", confidence=c)
    r = _validate(tiny_capture)
    assert r.returncode != 0
    assert "Traceback" not in r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "camera.npz" in lines[0] and "key 'confidence'" in lines[0] and "frame 14" in lines[0]
    assert r.stdout == ""


def test_cli_validate_missing_folder(tmp_path):
    r = _validate(tmp_path / "nowhere")
    assert r.returncode != 0
    assert "Traceback" not in r.stdout + r.stderr
    assert "nowhere" in r.stderr

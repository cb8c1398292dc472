"""Exporters (TUM, BVH, PLY, iReplica JSON) and the BVH writer, read back and compared.

Two results are used: a hand-built one on the tiny capture (hinged box mesh, a point-cloud
object, random body rotations, one undefined object pose) in the demo layout
(``demo/capture`` next to ``demo/res``), and a real solver result (``hps-vol`` on the simulated
drag-chair capture). Tolerances: 1e-9 where the file keeps float64 (BVH, JSON); TUM keeps
9 decimals (``write_tum``), so positions/times are compared to 1e-9 and rotation matrices to
5e-9; PLY vertices are float32, compared to 1e-6 m.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from conftest import OBJECT_NAME, make_tiny_capture
from hops_graph.io.bvh import Y_UP_TO_Z_UP, read_bvh
from hops_graph.core.capture import (BodyStream, Hinge, ObjectLocalizations, ObjectModel, SceneObject,
                                read_capture, write_capture)
from hops_graph.outputs import OutputError
from hops_graph.errors import CaptureError, ConfigError, HopsError
from hops_graph.core.geometry import make_pose, rot_z, rotvec_to_matrix, transform_points, tum_to_pose
from hops_graph.io import exporters
from hops_graph.io.bvh_writer import euler_zxy, write_bvh
from hops_graph.core.kinematics import forward_kinematics
from hops_graph.result import SolveResult, read_result, write_result

CMU_DIR = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real" / "cmu_mocap"
NAN_FRAME = 7
HINGE_POINT = np.array([1.5, 0.5, 0.0])
CLOUD = "lamp"


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> Path:
    """``demo/capture`` (tiny capture: hinged box mesh + point-cloud lamp) and ``demo/res``."""
    root = tmp_path_factory.mktemp("demo")
    cap = make_tiny_capture(gt=False)
    box = cap.objects[OBJECT_NAME]
    box.motion, box.hinge = "hinge", Hinge(HINGE_POINT.copy(), np.array([0.0, 0.0, 1.0]))
    rng = np.random.default_rng(3)
    loc = box.localizations
    cap.objects[CLOUD] = SceneObject(CLOUD, "free", ObjectModel(rng.uniform(-0.2, 0.2, (30, 3))),
                                     ObjectLocalizations(loc.t, loc.T_world_object, loc.confidence))
    write_capture(cap, root / "capture")

    b = cap.body
    n = b.n_frames
    rv = Rotation.random(n * b.n_joints, random_state=4).as_rotvec().reshape(n, b.n_joints, 3)
    rv *= (np.pi / 2) / np.pi  # up to 90 degrees per joint
    body = BodyStream(b.t, b.joint_names, b.parents, b.offsets, rv, b.root_translation)
    T_box = make_pose(rot_z(0.7 * b.t), HINGE_POINT + np.column_stack([0.01 * b.t, 0 * b.t, 0 * b.t]))
    T_box[NAN_FRAME] = np.nan
    T_lamp = make_pose(Rotation.from_rotvec(rng.normal(size=(n, 3))).as_matrix(),
                       rng.uniform(0, 3, (n, 3)))
    res = SolveResult("hand", cap.meta.name, body, dict(cap.meta.body_roles),
                      {OBJECT_NAME: T_box, CLOUD: T_lamp})
    write_result(res, root / "res")
    return root


@pytest.fixture(scope="module")
def chair(drag_chair, tmp_path_factory) -> Path:
    """A real solver result (hps-vol) on the simulated drag-chair capture."""
    from hops_graph.pipeline import run_to_folder

    out = tmp_path_factory.mktemp("chair") / "res"
    run_to_folder(drag_chair, "hps-vol", out)
    return out


def _by_name(body: BodyStream, names) -> list[int]:
    return [body.joint_names.index(n) for n in names]


def _assert_same_motion(a: BodyStream, b: BodyStream, tol: float = 1e-9) -> None:
    """Same joints (by name), same FK positions and local rotation matrices to ``tol``."""
    assert sorted(a.joint_names) == sorted(b.joint_names)
    idx = _by_name(b, a.joint_names)
    xa, _ = forward_kinematics(a.parents, a.offsets, a.local_rotvec, a.root_translation)
    xb, _ = forward_kinematics(b.parents, b.offsets, b.local_rotvec, b.root_translation)
    np.testing.assert_allclose(xb[:, idx], xa, rtol=0, atol=tol)
    np.testing.assert_allclose(rotvec_to_matrix(b.local_rotvec)[:, idx],
                               rotvec_to_matrix(a.local_rotvec), rtol=0, atol=tol)
    np.testing.assert_allclose(b.root_translation, a.root_translation, rtol=0, atol=tol)
    parent_names = [a.joint_names[p] if p >= 0 else None for p in a.parents]
    assert [b.joint_names[p] if p >= 0 else None for p in b.parents[idx]] == parent_names


# ----------------------------------------------------------------------------- BVH writer
def _random_body(n: int = 40, seed: int = 0) -> BodyStream:
    """A 9-joint skeleton whose index order is not depth-first, random rotations up to 90 deg,
    and near-gimbal joints (file-frame Xrotation of exactly and almost +-90 deg)."""
    names = ("hips", "left_leg", "spine", "left_foot", "chest", "head", "left_wrist", "right_wrist",
             "right_leg")
    parents = np.array([-1, 0, 0, 1, 2, 4, 4, 4, 0])
    rng = np.random.default_rng(seed)
    offsets = rng.uniform(-0.3, 0.3, (9, 3))
    offsets[0] = 0.0
    rv = Rotation.random(n * 9, random_state=seed).as_rotvec().reshape(n, 9, 3) / 2  # <= 90 deg
    C = Y_UP_TO_Z_UP
    for j, b in ((2, 90.0), (4, -90.0), (5, 90.0 - 1e-7), (6, -90.0 + 1e-9), (7, 89.9999)):
        ang = np.column_stack([rng.uniform(-170, 170, n), np.full(n, b), rng.uniform(-170, 170, n)])
        R_file = Rotation.from_euler("ZXY", ang, degrees=True).as_matrix()
        rv[:, j] = Rotation.from_matrix(C @ R_file @ C.T).as_rotvec()
    t = np.arange(n) / 60.0
    root = rng.uniform(-2, 2, (n, 3))
    return BodyStream(t, names, parents, offsets, rv, root)


def test_euler_zxy_matches_scipy_composition_at_and_near_gimbal_lock():
    rng = np.random.default_rng(1)
    mats = [Rotation.random(2000, random_state=2).as_matrix()]
    for b in (90.0, -90.0, 90.0 - 1e-7, -90.0 + 1e-12, 89.999):
        ang = np.column_stack([rng.uniform(-180, 180, 50), np.full(50, b), rng.uniform(-180, 180, 50)])
        mats.append(Rotation.from_euler("ZXY", ang, degrees=True).as_matrix())
    R = np.concatenate(mats)
    e = euler_zxy(R)
    np.testing.assert_allclose(Rotation.from_euler("ZXY", e).as_matrix(), R, rtol=0, atol=1e-14)
    assert np.all(np.abs(e[:, 1]) <= np.pi / 2 + 1e-15)


@pytest.mark.parametrize("up,scale", [("y", 1.0), ("y", 100.0), ("z", 1.0)])
def test_write_bvh_read_bvh_round_trip(tmp_path, up, scale):
    body = _random_body()
    path = write_bvh(tmp_path / "a.bvh", body, up=up, scale=scale)
    back = read_bvh(path, scale=1.0 / scale, up=up)
    _assert_same_motion(body, back.body)
    assert back.frame_time == pytest.approx(1 / 60.0, abs=1e-15)
    np.testing.assert_allclose(back.body.t, body.t, rtol=0, atol=1e-12)
    idx = _by_name(back.body, body.joint_names)
    np.testing.assert_allclose(back.body.offsets[idx][1:], body.offsets[1:], rtol=0, atol=1e-12)


def test_write_bvh_layout(tmp_path):
    body = _random_body(n=5)
    text = write_bvh(tmp_path / "a.bvh", body).read_text()
    lines = [ln.strip() for ln in text.splitlines()]
    assert lines[0] == "HIERARCHY" and lines[1] == "ROOT hips"
    assert lines.count("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation") == 1
    assert lines.count("CHANNELS 3 Zrotation Xrotation Yrotation") == 8
    leaves = set(range(9)) - set(body.parents[1:].tolist())
    assert lines.count("End Site") == len(leaves) == 5
    assert "Frames: 5" in lines and "Frame Time: 0.016666666666666666" in lines
    assert text.count("{") == text.count("}")
    assert [ln.split()[1] for ln in lines if ln.startswith(("ROOT", "JOINT"))] == \
        ["hips", "left_leg", "left_foot", "spine", "chest", "head", "left_wrist", "right_wrist",
         "right_leg"]  # depth-first, children in index order
    assert not list(tmp_path.glob(".*"))  # no temporary left behind


def test_write_bvh_rejects_bad_options(tmp_path):
    with pytest.raises(ConfigError):
        write_bvh(tmp_path / "a.bvh", _random_body(n=3), up="x")
    with pytest.raises(ConfigError):
        write_bvh(tmp_path / "a.bvh", _random_body(n=3), scale=0.0)
    assert not list(tmp_path.iterdir())


def test_cmu_bvh_read_write_read(tmp_path):
    files = sorted(CMU_DIR.glob("*.bvh"), key=lambda p: p.stat().st_size) if CMU_DIR.is_dir() else []
    if not files:
        pytest.skip(f"no CMU BVH files in {CMU_DIR}")
    first = read_bvh(files[0])  # unit chosen automatically (the CMU unit)
    path = write_bvh(tmp_path / "cmu.bvh", first.body, up="y", scale=1.0 / first.scale)
    again = read_bvh(path, scale=first.scale, up="y")
    assert again.body.joint_names == first.body.joint_names  # CMU files are depth-first already
    _assert_same_motion(first.body, again.body)
    assert again.frame_time == pytest.approx(first.frame_time, rel=1e-12)
    assert again.roles == first.roles


# ----------------------------------------------------------------------------- export: tum
def test_export_tum(demo, tmp_path):
    res = read_result(demo / "res")
    files = exporters.export_result(demo / "res", "tum", tmp_path / "out")
    assert sorted(p.name for p in files) == ["head.tum", "object_box.tum", f"object_{CLOUD}.tum",
                                             "root.tum"]
    expected = {"head.tum": res.T_world_head, "root.tum": res.T_world_root,
                "object_box.tum": res.objects[OBJECT_NAME], f"object_{CLOUD}.tum": res.objects[CLOUD]}
    for p in files:
        t, T = tum_to_pose(np.loadtxt(p, ndmin=2))
        ref = expected[p.name]
        keep = np.isfinite(ref).all(axis=(1, 2))
        assert len(t) == keep.sum() == res.body.n_frames - (p.name == "object_box.tum")
        np.testing.assert_allclose(t, res.t[keep], rtol=0, atol=1e-9)
        np.testing.assert_allclose(T[:, :3, 3], ref[keep, :3, 3], rtol=0, atol=1e-9)
        np.testing.assert_allclose(T[:, :3, :3], ref[keep, :3, :3], rtol=0, atol=5e-9)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(["export.json", *(p.name for p in files)])


def test_export_tum_frames_selects_rows(demo, tmp_path):
    res = read_result(demo / "res")
    (f,) = [p for p in exporters.export_result(demo / "res", "tum", tmp_path, frames=[30, 3, 30])
            if p.name == "head.tum"]
    t, T = tum_to_pose(np.loadtxt(f, ndmin=2))
    np.testing.assert_allclose(t, res.t[[3, 30]], atol=1e-9)
    np.testing.assert_allclose(T[:, :3, 3], res.T_world_head[[3, 30], :3, 3], atol=1e-9)


# ----------------------------------------------------------------------------- export: bvh
def test_export_bvh_of_a_solver_result(chair, tmp_path):
    res = read_result(chair)
    (f,) = exporters.export_result(chair, "bvh", tmp_path)
    assert f.name == "body.bvh"
    back = read_bvh(f, scale=1.0, up="y")
    _assert_same_motion(res.body, back.body)
    idx = _by_name(back.body, res.body.joint_names)
    x, _ = forward_kinematics(back.body.parents, back.body.offsets, back.body.local_rotvec,
                              back.body.root_translation)
    np.testing.assert_allclose(x[:, idx], res.joint_positions, rtol=0, atol=1e-9)
    assert back.frame_time == pytest.approx(float(np.median(np.diff(res.t))), rel=1e-12)


def test_export_bvh_rejects_frames(demo, tmp_path):
    with pytest.raises(ConfigError, match="bvh"):
        exporters.export_result(demo / "res", "bvh", tmp_path / "o", frames=[0])
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- export: ply
def test_export_ply(demo, tmp_path):
    res = read_result(demo / "res")
    files = exporters.export_result(demo / "res", "ply", tmp_path, frames=[60, 0, NAN_FRAME],
                                    capture=demo / "capture")
    names = {p.name for p in files}
    assert names == {f"object_box_frame{i}.ply" for i in (0, 60)} \
        | {f"object_{CLOUD}_frame{i}.ply" for i in (0, NAN_FRAME, 60)} \
        | {f"body_frame{i}.ply" for i in (0, NAN_FRAME, 60)} \
        | {f"body_frame{i}_bones.ply" for i in (0, NAN_FRAME, 60)}
    cap = read_capture(demo / "capture")
    for i in (0, 60):
        m = trimesh.load(tmp_path / f"object_box_frame{i}.ply", process=False)
        model = cap.objects[OBJECT_NAME].model
        np.testing.assert_allclose(m.vertices, transform_points(res.objects[OBJECT_NAME][i], model.vertices),
                                   rtol=0, atol=1e-6)
        np.testing.assert_array_equal(m.faces, model.faces)
    for i in (0, NAN_FRAME, 60):
        pc = trimesh.load(tmp_path / f"object_{CLOUD}_frame{i}.ply", process=False)
        assert isinstance(pc, trimesh.PointCloud)
        np.testing.assert_allclose(pc.vertices, transform_points(res.objects[CLOUD][i],
                                                                 cap.objects[CLOUD].model.vertices),
                                   rtol=0, atol=1e-6)
        joints = trimesh.load(tmp_path / f"body_frame{i}.ply", process=False)
        np.testing.assert_allclose(joints.vertices, res.joint_positions[i], rtol=0, atol=1e-6)
        bones = trimesh.load(tmp_path / f"body_frame{i}_bones.ply", process=False)
        assert len(bones.faces) == 12 * (res.body.n_joints - 1)
        lo, hi = res.joint_positions[i].min(0), res.joint_positions[i].max(0)
        assert np.all(bones.vertices >= lo - 0.02) and np.all(bones.vertices <= hi + 0.02)


def test_export_ply_finds_the_capture_next_to_the_result(demo, tmp_path):
    files = exporters.export_result(demo / "res", "ply", tmp_path)  # demo/capture is found
    frames = sorted({int(p.stem.split("frame")[1].split("_")[0]) for p in files})
    # first, last, and the frames nearest the tiny capture's contact (0.5 .. 1.5 s at 60 Hz)
    assert frames == [0, 30, 90, 120]


def test_export_ply_default_frames_include_contacts(chair, drag_chair, tmp_path):
    res = read_result(chair)
    cap = read_capture(drag_chair, load_gt=False)
    files = exporters.export_result(chair, "ply", tmp_path, capture=drag_chair)
    expect = {0, res.body.n_frames - 1}
    for c in cap.contacts:
        expect |= {int(np.argmin(np.abs(res.t - c.start))), int(np.argmin(np.abs(res.t - c.end)))}
    assert {p.name for p in files if p.name.startswith("object_chair")} == \
        {f"object_chair_frame{i}.ply" for i in expect}
    i = max(expect)
    m = trimesh.load(tmp_path / f"object_chair_frame{i}.ply", process=False)
    np.testing.assert_allclose(m.vertices, transform_points(res.objects["chair"][i],
                                                            cap.objects["chair"].model.vertices),
                               rtol=0, atol=1e-6)


def test_export_ply_without_a_capture_is_a_clear_error(demo, tmp_path):
    lone = tmp_path / "lone" / "res"
    shutil.copytree(demo / "res", lone)
    with pytest.raises(CaptureError, match="pass --capture CAPTURE") as e:
        exporters.export_result(lone, "ply", tmp_path / "out")
    assert e.value.key == "capture" and e.value.file.endswith("stats.json")
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- export: ireplica
def _check_ireplica(doc: dict, t: np.ndarray, T: np.ndarray) -> None:
    keep = np.isfinite(T).all(axis=(1, 2))
    locs = doc["locations"]
    assert len(locs) == keep.sum()
    np.testing.assert_allclose(doc["center"], T[keep][0, :3, 3], rtol=0, atol=1e-12)
    np.testing.assert_allclose([e["time"] for e in locs], t[keep], rtol=0, atol=1e-12)
    p = np.array([e["position"] for e in locs])
    np.testing.assert_allclose(p, T[keep, :3, 3], rtol=0, atol=1e-9)
    q = np.array([e["quaternion"] for e in locs])  # w, x, y, z
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    q_ref = Rotation.from_matrix(T[keep, :3, :3]).as_quat()[:, [3, 0, 1, 2]]
    sign = np.sign(np.sum(q * q_ref, axis=1))[:, None]  # sign-insensitive
    np.testing.assert_allclose(q, sign * q_ref, rtol=0, atol=1e-9)
    R = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
    np.testing.assert_allclose(R, T[keep, :3, :3], rtol=0, atol=1e-9)


def test_export_ireplica(demo, tmp_path):
    res = read_result(demo / "res")
    files = exporters.export_result(demo / "res", "ireplica", tmp_path, capture=demo / "capture")
    assert sorted(p.name for p in files) == ["object_box.json", f"object_{CLOUD}.json"]
    box = json.loads((tmp_path / "object_box.json").read_text())
    _check_ireplica(box, res.t, res.objects[OBJECT_NAME])
    np.testing.assert_allclose(box["hinge"], HINGE_POINT, atol=1e-12)
    np.testing.assert_allclose(box["hinge_axis"], [0, 0, 1], atol=1e-12)
    lamp = json.loads((tmp_path / f"object_{CLOUD}.json").read_text())
    _check_ireplica(lamp, res.t, res.objects[CLOUD])
    assert "hinge" not in lamp


def test_export_ireplica_of_a_solver_result(chair, tmp_path):
    res = read_result(chair)
    files = exporters.export_result(chair, "ireplica", tmp_path)  # no capture: no hinge needed
    assert sorted(p.name for p in files) == ["motion.json", "object_chair.json"]
    doc = json.loads((tmp_path / "object_chair.json").read_text())
    motion = json.loads((tmp_path / "motion.json").read_text())
    assert len(motion) == res.body.n_frames and len(motion[0]["pose"]) == 72
    assert len(doc["locations"]) == res.body.n_frames
    _check_ireplica(doc, res.t, res.objects["chair"])


# ----------------------------------------------------------------------------- errors, atomicity
def test_bad_requests_raise_one_clear_error(demo, tmp_path):
    n = read_result(demo / "res").body.n_frames
    with pytest.raises(CaptureError, match="no such result folder"):
        exporters.export_result(tmp_path / "nope", "tum", tmp_path / "o")
    with pytest.raises(ConfigError, match="unknown export format 'obj'.*tum, bvh, ply, ireplica"):
        exporters.export_result(demo / "res", "obj", tmp_path / "o")
    for bad in (-1, n):
        with pytest.raises(CaptureError, match="outside the recording") as e:
            exporters.export_result(demo / "res", "ply", tmp_path / "o", frames=[0, bad])
        assert e.value.frame == bad and e.value.key == "frames"
    with pytest.raises(ConfigError):
        exporters.export_result(demo / "res", "tum", tmp_path / "o", frames=[1.5])
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        exporters.export_result(demo / "res", "tum", tmp_path / "file")
    assert not (tmp_path / "o").exists()
    assert issubclass(CaptureError, HopsError) and issubclass(ConfigError, HopsError)
    assert exporters.FORMATS == ("tum", "bvh", "ply", "ireplica")


def test_existing_output_needs_force_and_must_be_ours(demo, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "root.tum").write_text("keep me\n")
    with pytest.raises(OutputError, match="give a new folder") as e:
        exporters.export_result(demo / "res", "tum", out)
    assert "--force" not in str(e.value)  # not ours: --force would not help either
    with pytest.raises(OutputError, match="not replaced even with --force"):
        exporters.export_result(demo / "res", "tum", out, overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == ["root.tum"]  # nothing else, no temporaries
    assert (out / "root.tum").read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
    mine = tmp_path / "mine"
    files = exporters.export_result(demo / "res", "tum", mine)
    with pytest.raises(OutputError, match="pass --force"):
        exporters.export_result(demo / "res", "tum", mine)
    again = exporters.export_result(demo / "res", "tum", mine, overwrite=True)
    assert [p.name for p in again] == [p.name for p in files]
    assert sorted(p.name for p in mine.iterdir()) == sorted(["export.json", *(p.name for p in files)])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "o"]  # no temporaries left


def test_failure_midway_leaves_nothing(demo, tmp_path, monkeypatch):
    calls = []

    def boom(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("disk full")
        return trimesh.PointCloud(np.zeros((2, 3)))

    monkeypatch.setattr(exporters, "_bone_mesh", boom)
    out = tmp_path / "o"
    out.mkdir()
    with pytest.raises(RuntimeError, match="disk full"):
        exporters.export_result(demo / "res", "ply", out, frames=[0, 1], capture=demo / "capture")
    assert list(out.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # the staging folder is gone

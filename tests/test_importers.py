"""Importers (hops_graph.io.importers) and the restricted pickle loader (hops_graph.io.safe_pickle).

Small seeded files are written to ``tmp_path``; the real files in ``../shared/data/real/`` are
used where that format exists there, and those tests skip with a reason when they are absent.
"""
from __future__ import annotations

import gzip
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import builders as B
from hops_graph.core.capture import read_capture
from hops_graph.errors import CaptureError, ConfigError, HopsError
from hops_graph.io import importers as imp
from hops_graph.io.safe_pickle import load_pickle
from hops_graph.core.skeleton import SMPL_JOINT_NAMES, default_skeleton

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real"
ARIA = REAL / "aria_mps_sample"
TUM_FILE = REAL / "tum_fr2_desk" / "fr2_desk_groundtruth.txt"
CMU_BVH = REAL / "cmu_mocap" / "35_01.bvh"

#: The four-joint skeleton (the Head with an End Site), 3 frames at 20 Hz (the root
#: moves 1 cm along x and turns 10 deg about z a frame).
BVH_TEXT = B.bvh_text(B.hands_skeleton(head_end="0 20 0"), 0.05, ["0 95 0 0 0 0 0 0 0 0 0 0 0 0 0",
                                                                  "1 95 0 10 0 0 0 0 0 0 0 0 0 0 0",
                                                                  "2 95 0 20 0 0 0 0 0 0 0 0 0 0 0"])


def _smpl(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.normal(0, 0.3, (n, 72)), rng.normal(0, 0.5, (n, 3))


def _write_pickle(path: Path, obj, protocol: int = pickle.HIGHEST_PROTOCOL) -> Path:
    with open(path, "wb") as f:
        pickle.dump(obj, f, protocol=protocol)
    return path


def _bvh(tmp_path: Path) -> Path:
    p = tmp_path / "clip.bvh"
    p.write_text(BVH_TEXT)
    return p


def _amass(tmp_path: Path, n: int = 20, width: int = 156, seed: int = 1) -> Path:
    rng = np.random.default_rng(seed)
    p = tmp_path / "motion_poses.npz"
    np.savez(p, poses=rng.normal(0, 0.3, (n, width)), trans=rng.normal(0, 0.5, (n, 3)),
             mocap_framerate=np.array(120.0), betas=np.zeros(16))
    return p


def _assert_body_roundtrip(report, body_expected=None):
    cap = read_capture(report.path)
    if body_expected is not None:
        np.testing.assert_allclose(cap.body.local_rotvec, body_expected.local_rotvec, atol=1e-9, rtol=0)
        np.testing.assert_allclose(cap.body.root_translation, body_expected.root_translation, atol=1e-9, rtol=0)
        np.testing.assert_allclose(cap.body.t, body_expected.t, atol=1e-9, rtol=0)
    return cap


# ----------------------------------------------------------------------------- safe pickle
@pytest.mark.parametrize("protocol", [2, 4, 5])
def test_load_pickle_numpy_dict(tmp_path, protocol):
    rng = np.random.default_rng(0)
    data = {"poses": rng.normal(size=(5, 72)), "transes": rng.normal(size=(5, 3)).astype(np.float32),
            "n": np.int64(5), "names": ["a", "b"], "meta": (1, 2.5, None, True)}
    got = load_pickle(_write_pickle(tmp_path / "x.pkl", data, protocol))
    np.testing.assert_array_equal(got["poses"], data["poses"])
    assert got["transes"].dtype == np.float32 and got["n"] == 5 and got["names"] == ["a", "b"]
    assert got["meta"] == (1, 2.5, None, True)


class _Evil:
    def __init__(self, cmd):
        self.cmd = cmd

    def __reduce__(self):
        return (os.system, (self.cmd,))


class _EvilEval:
    def __init__(self, code):
        self.code = code

    def __reduce__(self):
        import builtins

        return (builtins.eval, (self.code,))


def test_load_pickle_refuses_os_system_without_running_it(tmp_path):
    marker = tmp_path / "pwned"
    p = _write_pickle(tmp_path / "evil.pkl", {"poses": np.zeros(3), "x": _Evil(f"touch {marker}")})
    with pytest.raises(CaptureError) as e:
        load_pickle(p)
    assert not marker.exists()
    msg = str(e.value)
    assert "evil.pkl" in msg and "system" in msg and "only numpy arrays" in msg


def test_load_pickle_refuses_eval_without_running_it(tmp_path):
    marker = tmp_path / "pwned2"
    code = f"open({str(marker)!r}, 'w').write('x')"
    p = _write_pickle(tmp_path / "evil2.pkl", [_EvilEval(code)], protocol=2)
    with pytest.raises(CaptureError, match=r"refuses to load .__builtin\w*\.eval"):
        load_pickle(p)
    assert not marker.exists()


def test_load_pickle_bad_files(tmp_path):
    (tmp_path / "junk.pkl").write_bytes(b"not a pickle at all")
    with pytest.raises(CaptureError, match="junk.pkl.*not a readable pickle"):
        load_pickle(tmp_path / "junk.pkl")
    with pytest.raises(CaptureError, match="no such"):
        load_pickle(tmp_path / "absent.pkl")


# ----------------------------------------------------------------------------- SMPL axes
def test_smpl_t_pose_is_our_rest_pose():
    n = 3
    m = imp.SmplMotion(np.arange(n) / 30.0, np.zeros((n, 72)), np.zeros((n, 3)))
    b = imp.smpl_to_body(m, up="y", height_m=1.8)
    np.testing.assert_allclose(b.local_rotvec, 0.0, atol=1e-12)
    assert b.joint_names == SMPL_JOINT_NAMES
    np.testing.assert_allclose(b.offsets, default_skeleton(1.8).offsets)


def test_rotation_about_smpl_up_becomes_rotation_about_z():
    p = np.zeros((1, 72))
    p[0, 0:3] = (0.0, 0.7, 0.0)       # root about SMPL's y (up)
    p[0, 3 * 16:3 * 17] = (0.0, -0.4, 0.0)  # left shoulder about SMPL's y
    m = imp.SmplMotion(np.zeros(1), p, np.array([[1.0, 2.0, 3.0]]))
    b = imp.smpl_to_body(m, up="y")
    np.testing.assert_allclose(b.local_rotvec[0, 0], (0, 0, 0.7), atol=1e-12)
    np.testing.assert_allclose(b.local_rotvec[0, 16], (0, 0, -0.4), atol=1e-12)
    # y-up world: SMPL (x, y, z) -> ours (z, x, y)
    np.testing.assert_allclose(b.root_translation[0], (3.0, 1.0, 2.0), atol=1e-12)
    # a rotation about SMPL's x (the body's left) becomes one about our y (also the body's left)
    p2 = np.zeros((1, 72))
    p2[0, 3 * 4:3 * 5] = (0.5, 0.0, 0.0)  # left knee
    b2 = imp.smpl_to_body(imp.SmplMotion(np.zeros(1), p2, np.zeros((1, 3))), up="z")
    np.testing.assert_allclose(b2.local_rotvec[0, 4], (0, 0.5, 0), atol=1e-12)


def test_z_up_world_amass_standing_root_stays_upright():
    p = np.zeros((1, 72))
    p[0, :3] = (np.pi / 2, 0, 0)  # AMASS: a standing body has root orientation Rx(90 deg)
    b = imp.smpl_to_body(imp.SmplMotion(np.zeros(1), p, np.array([[1.0, 2.0, 0.9]])), up="z")
    R = Rotation.from_rotvec(b.local_rotvec[0, 0]).as_matrix()
    np.testing.assert_allclose(R[:, 2], (0, 0, 1), atol=1e-12)   # our up stays up
    np.testing.assert_allclose(b.root_translation[0], (1.0, 2.0, 0.9))


# ----------------------------------------------------------------------------- HPS
def _hps_sources(tmp_path: Path, n: int = 12):
    poses, trans = _smpl(n)
    pk = _write_pickle(tmp_path / "SUB4_MPI_Etage6_working_standing.pkl", {"poses": poses, "transes": trans})
    cam = {str(i): None if i in (2, 5) else
           {"position": [0.1 * i, 1.0, 1.6], "quaternion": [1.0, 0.0, 0.0, 0.0] if i else [0.0, 0.0, 0.0, 1.0]}
           for i in range(0, 8)}
    js = tmp_path / "SUB4_camera.json"
    js.write_text(json.dumps(cam, indent=1))
    rng = np.random.default_rng(3)
    pts = rng.uniform(-2, 2, (50, 3))
    xyz = tmp_path / "scene.xyz"
    np.savetxt(xyz, pts)
    return pk, js, xyz, poses, trans, pts


def test_read_hps_motion_and_camera(tmp_path):
    pk, js, _, poses, trans, _ = _hps_sources(tmp_path)
    m = imp.read_hps_motion(pk, rate_hz=30.0)
    assert m.poses.shape == (12, 72) and m.trans.shape == (12, 3)
    np.testing.assert_allclose(m.t[:3], (0, 1 / 30, 2 / 30))
    np.testing.assert_array_equal(m.poses, poses)
    t, T, c = imp.read_hps_camera(js, rate_hz=30.0)
    assert T.shape == (8, 4, 4)
    np.testing.assert_allclose(t, np.arange(8) / 30.0)
    assert np.isnan(T[2]).all() and c[2] == 0 and c[3] == 1
    np.testing.assert_allclose(T[0, :3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)  # (w,x,y,z) = (0,0,0,1): 180 deg about z
    np.testing.assert_allclose(T[4, :3, 3], (0.4, 1.0, 1.6))


def test_read_hps_malformed(tmp_path):
    bad = _write_pickle(tmp_path / "bad.pkl", {"poses": np.zeros((4, 72))})
    with pytest.raises(CaptureError) as e:
        imp.read_hps_motion(bad)
    assert "bad.pkl" in str(e.value) and e.value.key == "transes"
    bad2 = _write_pickle(tmp_path / "bad2.pkl", {"poses": np.zeros((4, 70)), "transes": np.zeros((4, 3))})
    with pytest.raises(CaptureError, match="bad2.pkl.*key 'poses'.*(N,72)"):
        imp.read_hps_motion(bad2)
    js = tmp_path / "cam.json"
    js.write_text('{"0": {"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]},\n "1": {"position": [0, 0]}}')
    with pytest.raises(CaptureError) as e:
        imp.read_hps_camera(js)
    assert "cam.json" in str(e.value) and e.value.key in ("1.position", "1.quaternion")
    js.write_text('{"0": {"position": [0, 0, 0], "quaternion": [2, 0, 0, 0]}}')
    with pytest.raises(CaptureError, match="key '0.quaternion'.*not a unit quaternion"):
        imp.read_hps_camera(js)
    js.write_text('{"0": null,\n"1": nul}')
    with pytest.raises(CaptureError, match="cam.json.*line 2"):
        imp.read_hps_camera(js)


def test_import_hps_full_and_roundtrip(tmp_path):
    pk, js, xyz, poses, trans, pts = _hps_sources(tmp_path)
    rep = imp.import_capture("hps", [pk, js, xyz], tmp_path / "cap", name="hps-test")
    assert rep.kind == "hps" and set(rep.streams) == {"body", "camera", "scene", "clocks"}
    assert "share the HPS recording's clock" in rep.streams["clocks"] and rep.camera_clock_shift_s == 0.0
    assert not any("camera" in m for m in rep.missing)
    expected = imp.smpl_to_body(imp.read_hps_motion(pk), up="y")
    cap = _assert_body_roundtrip(rep, expected)
    assert cap.meta.name == "hps-test" and cap.body.n_joints == 24
    assert (rep.path / "camera.npz").exists() and len(cap.camera.t) == 8
    assert np.isnan(cap.camera.T_world_camera[5]).all() and cap.camera.confidence[5] == 0
    np.testing.assert_allclose(cap.scene_points, pts, atol=1e-9)


def test_import_hps_without_camera_writes_no_camera_npz(tmp_path):
    pk, *_ = _hps_sources(tmp_path)
    rep = imp.import_capture("hps", [pk], tmp_path / "cap")
    assert not (rep.path / "camera.npz").exists()
    assert any("camera.npz not written" in m for m in rep.missing)
    assert any("scene.ply" in m for m in rep.missing)
    cap = read_capture(rep.path)
    assert len(cap.camera.t) == 0 and cap.scene_points is None
    with pytest.raises(HopsError, match="pass --force"):
        imp.import_capture("hps", [pk], tmp_path / "cap")
    imp.import_capture("hps", [pk], tmp_path / "cap", overwrite=True, rate_hz=60.0)
    np.testing.assert_allclose(read_capture(tmp_path / "cap").body.t[1], 1 / 60)


def test_import_hps_refuses_evil_pickle(tmp_path):
    marker = tmp_path / "pwned"
    p = _write_pickle(tmp_path / "evil.pkl", {"poses": _Evil(f"touch {marker}")})
    with pytest.raises(CaptureError, match="evil.pkl"):
        imp.import_capture("hps", [p], tmp_path / "cap")
    assert not marker.exists() and not (tmp_path / "cap").exists()


# ----------------------------------------------------------------------------- TUM
def _tum_text(n: int = 10) -> str:
    lines = ["# ground truth trajectory", "# timestamp tx ty tz qx qy qz qw"]
    for i in range(n):
        q = Rotation.from_rotvec([0, 0, 0.1 * i]).as_quat()
        lines.append(f"{100.0 + 0.1 * i:.4f} {i * 0.5:.4f} 1.0 2.0 " + " ".join(f"{x:.9f}" for x in q))
    return "\n".join(lines) + "\n"


def test_read_tum_good(tmp_path):
    p = tmp_path / "traj.txt"
    p.write_text(_tum_text())
    t, T = imp.read_tum(p)
    assert t.shape == (10,) and T.shape == (10, 4, 4)
    np.testing.assert_allclose(t[3], 100.3)
    np.testing.assert_allclose(T[4, :3, 3], (2.0, 1.0, 2.0))
    np.testing.assert_allclose(T[4, :3, :3], Rotation.from_rotvec([0, 0, 0.4]).as_matrix(), atol=1e-8)


@pytest.mark.parametrize("edit, pattern", [
    (lambda ls: ls.__setitem__(4, ls[4] + " 7"), r"line 5: expected 8 columns"),
    (lambda ls: ls.__setitem__(5, ls[5].replace("1.0", "one", 1)), r"line 6: 'one' is not a number"),
    (lambda ls: ls.__setitem__(6, " ".join(ls[6].split()[:4] + ["0.5", "0.5", "0.5", "0.9"])),
     r"line 7: quaternion .* not a unit quaternion"),
    (lambda ls: ls.__setitem__(7, "50.0 " + " ".join(ls[7].split()[1:])), r"line 8: times must increase"),
])
def test_read_tum_malformed(tmp_path, edit, pattern):
    lines = _tum_text().splitlines()
    edit(lines)
    p = tmp_path / "bad_traj.txt"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(CaptureError, match=r"bad_traj\.txt: " + pattern):
        imp.read_tum(p)


@pytest.mark.skipif(not TUM_FILE.exists(), reason=f"real TUM file absent: {TUM_FILE}")
def test_read_tum_real_fr2_desk():
    t, T = imp.read_tum(TUM_FILE)
    assert len(t) > 1000 and (np.diff(t) > 0).all()
    np.testing.assert_allclose(t[0], 1311868163.8697)
    np.testing.assert_allclose(T[0, :3, 3], (-0.1357, -1.4217, 1.4764))


def test_import_tum_with_amass_body(tmp_path):
    p = tmp_path / "traj.txt"
    p.write_text(_tum_text())
    body = _amass(tmp_path)
    rep = imp.import_capture("tum", [p], tmp_path / "cap", body=body, camera_time_offset_s=-100.0)
    cap = _assert_body_roundtrip(rep, imp.smpl_to_body(imp.read_amass(body), up="z"))
    t, T = imp.read_tum(p)
    np.testing.assert_allclose(cap.camera.T_world_camera, T, atol=1e-9)
    np.testing.assert_allclose(cap.camera.confidence, 1.0)
    # the clocks are aligned: the camera (TUM times from 100 s) is shifted onto the body (from 0 s),
    # and the given offset (on the raw times) is written minus the shift
    assert rep.camera_clock_shift_s == -100.0 and cap.camera.t[0] == cap.body.t[0] == 0.0
    assert cap.calib.camera_time_offset == 0.0
    assert cap.meta.extra["imported_from"]["camera_clock_shift_s"] == -100.0
    raw = imp.import_capture("tum", [p], tmp_path / "raw", body=body, camera_time_offset_s=-100.0,
                             align_clocks=False)
    cap = read_capture(raw.path)
    assert raw.camera_clock_shift_s == 0.0 and cap.camera.t[0] == 100.0
    assert cap.calib.camera_time_offset == -100.0


def test_import_tum_needs_body(tmp_path):
    p = tmp_path / "traj.txt"
    p.write_text(_tum_text())
    with pytest.raises(CaptureError, match="a TUM trajectory holds no body motion: give the IMU motion with --body FILE"):
        imp.import_capture("tum", [p], tmp_path / "cap")


# ----------------------------------------------------------------------------- AMASS
@pytest.mark.parametrize("width", [66, 72, 156])
def test_read_amass_widths(tmp_path, width):
    p = _amass(tmp_path, width=width)
    m = imp.read_amass(p)
    raw = np.load(p)["poses"]
    assert m.poses.shape == (20, 72) and m.trans.shape == (20, 3)
    np.testing.assert_allclose(m.t[1], 1 / 120)
    np.testing.assert_array_equal(m.poses[:, :66], raw[:, :66])
    if width == 72:
        np.testing.assert_array_equal(m.poses, raw)
    else:
        np.testing.assert_array_equal(m.poses[:, 66:], 0.0)


def test_read_amass_malformed(tmp_path):
    p = tmp_path / "a.npz"
    np.savez(p, poses=np.zeros((5, 72)), mocap_framerate=60.0)
    with pytest.raises(CaptureError) as e:
        imp.read_amass(p)
    assert "a.npz" in str(e.value) and e.value.key == "trans"
    np.savez(p, poses=np.zeros((5, 30)), trans=np.zeros((5, 3)), mocap_framerate=60.0)
    with pytest.raises(CaptureError, match="key 'poses'.*shape"):
        imp.read_amass(p)
    np.savez(p, poses=np.zeros((5, 72)), trans=np.zeros((4, 3)), mocap_framerate=60.0)
    with pytest.raises(CaptureError, match="key 'trans'"):
        imp.read_amass(p)
    np.savez(p, poses=np.zeros((5, 72)), trans=np.zeros((5, 3)))
    with pytest.raises(CaptureError, match="key 'mocap_framerate'"):
        imp.read_amass(p)
    (tmp_path / "b.npz").write_bytes(b"garbage")
    with pytest.raises(CaptureError, match="b.npz.*not an .npz archive"):
        imp.read_amass(tmp_path / "b.npz")


def test_import_amass_roundtrip(tmp_path):
    p = _amass(tmp_path, width=72)
    rep = imp.import_capture("amass", [p], tmp_path / "cap", height_m=1.6)
    cap = _assert_body_roundtrip(rep, imp.smpl_to_body(imp.read_amass(p), up="z", height_m=1.6))
    assert cap.meta.body_roles["head"] == "head" and not (rep.path / "camera.npz").exists()
    assert any("camera.npz" in m for m in rep.missing)


# ----------------------------------------------------------------------------- BVH
def test_import_bvh_small(tmp_path):
    rep = imp.import_capture("bvh", [_bvh(tmp_path)], tmp_path / "cap", scale=0.01)
    cap = read_capture(rep.path)
    assert cap.body.joint_names == ("Hips", "Head", "LeftHand", "RightHand")
    assert cap.meta.body_roles == {"root": "Hips", "head": "Head", "left_hand": "LeftHand",
                                   "right_hand": "RightHand"}
    np.testing.assert_allclose(cap.body.t, (0, 0.05, 0.1))
    # y-up file: (x, y, z) cm -> ours (z, x, y) m
    np.testing.assert_allclose(cap.body.root_translation[2], (0.0, 0.02, 0.95), atol=1e-9)
    # Zrotation 20 deg about the file's z (forward) is a rotation about our x (forward)
    np.testing.assert_allclose(cap.body.local_rotvec[2, 0], (np.radians(20), 0, 0), atol=1e-9)


def test_import_bvh_malformed(tmp_path):
    p = tmp_path / "broken.bvh"
    p.write_text(BVH_TEXT.replace("1 95 0 10 0 0", "1 95 zero 10 0 0"))
    with pytest.raises(CaptureError, match=r"broken\.bvh.*line"):
        imp.import_capture("bvh", [p], tmp_path / "cap")
    assert not (tmp_path / "cap").exists()


@pytest.mark.skipif(not CMU_BVH.exists(), reason=f"real CMU BVH absent: {CMU_BVH}")
def test_import_bvh_real_cmu(tmp_path):
    rep = imp.import_capture("bvh", [CMU_BVH], tmp_path / "cap")
    cap = read_capture(rep.path)
    assert cap.body.n_frames > 100 and cap.body.n_joints > 20


# ----------------------------------------------------------------------------- Aria
def _aria_csv(path: Path, n: int = 200, rate_hz: float = 1000.0, bad_line: int | None = None) -> None:
    header = ("graph_uid,tracking_timestamp_us,utc_timestamp_ns,tx_world_device,ty_world_device,"
              "tz_world_device,qx_world_device,qy_world_device,qz_world_device,qw_world_device,quality_score")
    rows = [header]
    for i in range(n):
        q = Rotation.from_rotvec([0, 0, 0.001 * i]).as_quat()
        tx = "oops" if bad_line is not None and i + 2 == bad_line else f"{0.001 * i:.6f}"
        rows.append(f"g,{int(5_000_000 + i * 1e6 / rate_hz)},0,{tx},0.5,1.6," + ",".join(f"{x:.9f}" for x in q) + ",0.5")
    path.write_text("\n".join(rows) + "\n")


def _aria_points(path: Path, n: int = 30) -> np.ndarray:
    rng = np.random.default_rng(5)
    pts = rng.uniform(-3, 3, (n, 3))
    with gzip.open(path, "wt") as f:
        f.write("uid,graph_uid,px_world,py_world,pz_world,inv_dist_std,dist_std\n")
        for i, p in enumerate(pts):
            f.write(f"{i},g,{p[0]:.9f},{p[1]:.9f},{p[2]:.9f},0.01,{0.01 * (i % 5):.3f}\n")
    return pts


def test_read_aria_trajectory_and_points(tmp_path):
    _aria_csv(tmp_path / "closed_loop_trajectory.csv")
    t, T = imp.read_aria_trajectory(tmp_path / "closed_loop_trajectory.csv")
    assert T.shape == (200, 4, 4)
    np.testing.assert_allclose(t[:2], (5.0, 5.001))
    np.testing.assert_allclose(T[100, :3, 3], (0.1, 0.5, 1.6))
    pts = _aria_points(tmp_path / "global_points.csv.gz")
    np.testing.assert_allclose(imp.read_aria_points(tmp_path / "global_points.csv.gz"), pts, atol=1e-9)
    assert len(imp.read_aria_points(tmp_path / "global_points.csv.gz", max_dist_std_m=0.015)) == 12


def test_read_aria_malformed(tmp_path):
    p = tmp_path / "closed_loop_trajectory.csv"
    _aria_csv(p, bad_line=7)
    with pytest.raises(CaptureError, match=r"closed_loop_trajectory\.csv.*line 7.*tx_world_device"):
        imp.read_aria_trajectory(p)
    p.write_text("tracking_timestamp_us,tx_world_device\n1,2\n")
    with pytest.raises(CaptureError, match=r"line 1: the header lacks column"):
        imp.read_aria_trajectory(p)


def test_import_aria_synthetic(tmp_path):
    mps = tmp_path / "mps"
    mps.mkdir()
    _aria_csv(mps / "closed_loop_trajectory.csv", n=1000)
    pts = _aria_points(mps / "global_points.csv.gz")
    rep = imp.import_capture("aria", [mps], tmp_path / "cap", body=_bvh(tmp_path), scale=0.01)
    cap = read_capture(rep.path)
    assert abs(len(cap.camera.t) - 30) <= 1            # 1 s at 1 kHz subsampled to 30 Hz
    assert np.allclose(np.diff(cap.camera.t), 1 / 30, atol=2e-3)  # 1 ms samples
    np.testing.assert_allclose(cap.scene_points, pts, atol=1e-9)
    with pytest.raises(CaptureError, match="Aria MPS outputs hold no body motion: give the IMU motion with --body FILE"):
        imp.import_capture("aria", [mps], tmp_path / "cap2")


@pytest.mark.skipif(not (ARIA / "closed_loop_trajectory.csv").exists(), reason=f"real Aria sample absent: {ARIA}")
def test_import_aria_real(tmp_path):
    t, T = imp.read_aria_trajectory(ARIA / "closed_loop_trajectory.csv")
    assert len(t) > 10000
    np.testing.assert_allclose(t[0], 149.202610)
    np.testing.assert_allclose(T[0, :3, 3], (0.000292, -0.006405, 0.000467))
    to, _ = imp.read_aria_trajectory(ARIA / "open_loop_trajectory.csv")
    assert len(to) == len(t)
    rep = imp.import_capture("aria", [ARIA], tmp_path / "cap", body=_bvh(tmp_path), scale=0.01,
                             max_dist_std_m=0.05)
    cap = read_capture(rep.path)
    span = t[-1] - t[0]
    assert abs(len(cap.camera.t) - span * 30) < 3
    assert len(cap.scene_points) > 1000 and "scene" in rep.streams


# ----------------------------------------------------------------------------- iReplica
def _ireplica(tmp_path: Path, hinge=None):
    obj = {"center": [1.0, 0.5, 2.0],
           "locations": [{"time": 0.1 * i, "position": [1.0 + 0.1 * i, 0.5, 2.0],
                          "quaternion": [float(np.cos(0.05 * i)), 0.0, float(np.sin(0.05 * i)), 0.0]}
                         for i in range(6)]}
    if hinge is not None:
        obj["hinge"] = hinge
    op = tmp_path / "door.json"
    op.write_text(json.dumps(obj))
    poses, trans = _smpl(8, seed=2)
    motion = [{"time": 0.05 * i, "pose": poses[i].tolist(), "shape": [0.0] * 10,
               "translation": trans[i].tolist()} for i in range(8)]
    mp = tmp_path / "motion.json"
    mp.write_text(json.dumps(motion))
    import trimesh

    model = tmp_path / "door_model.ply"
    trimesh.creation.box((0.8, 0.05, 2.0)).export(model)
    return op, mp, model


def test_read_ireplica(tmp_path):
    op, mp, _ = _ireplica(tmp_path, hinge=[0.6, 0.0, 2.0])
    a = imp.read_ireplica_object(op)
    assert a.T.shape == (6, 4, 4) and a.hinge_axis is None
    np.testing.assert_allclose(a.hinge_point, (0.6, 0.0, 2.0))
    np.testing.assert_allclose(a.T[2, :3, :3], Rotation.from_rotvec([0, 0.2, 0]).as_matrix(), atol=1e-12)
    m = imp.read_ireplica_motion(mp)
    assert m.poses.shape == (8, 72) and m.shape.shape == (10,)
    np.testing.assert_allclose(m.t[-1], 0.35)


def test_read_ireplica_malformed(tmp_path):
    p = tmp_path / "obj.json"
    p.write_text(json.dumps({"center": [0, 0, 0]}))
    with pytest.raises(CaptureError) as e:
        imp.read_ireplica_object(p)
    assert "obj.json" in str(e.value) and e.value.key == "locations"
    p.write_text(json.dumps({"locations": [{"time": 0, "position": [0, 0, 0], "quaternion": [0, 0, 0, 0]}]}))
    with pytest.raises(CaptureError, match=r"key 'locations\[0\].quaternion'"):
        imp.read_ireplica_object(p)
    m = tmp_path / "mot.json"
    m.write_text(json.dumps([{"time": 0, "pose": [0] * 71, "translation": [0, 0, 0]}]))
    with pytest.raises(CaptureError, match=r"mot\.json: key '\[0\]\.pose': must be a list of 72 numbers"):
        imp.read_ireplica_motion(m)


def test_import_ireplica_hinge_object(tmp_path):
    op, mp, model = _ireplica(tmp_path, hinge=[0.6, 0.0, 2.0])
    rep = imp.import_capture("ireplica", [op, mp], tmp_path / "cap", model=model)
    cap = _assert_body_roundtrip(rep, imp.smpl_to_body(imp.read_ireplica_motion(mp), up="y"))
    door = cap.objects["door"]
    assert door.motion == "hinge" and len(door.localizations.t) == 6
    np.testing.assert_allclose(door.hinge.axis, (0, 0, 1))
    np.testing.assert_allclose(door.hinge.point, (2.0, 0.6, 0.0))  # y-up (x, y, z) -> (z, x, y)
    a = imp.read_ireplica_object(op)
    np.testing.assert_allclose(door.localizations.T_world_object[3, :3, 3], imp.SMPL_TO_OURS @ a.T[3, :3, 3], atol=1e-9)
    assert len(door.model.faces) == 12
    assert not any(m.startswith("no objects") for m in rep.missing)


def test_import_ireplica_drag_and_missing_model(tmp_path):
    op, mp, model = _ireplica(tmp_path)
    with pytest.raises(CaptureError, match="needs a model: give --model FILE .* or --opt model.door=FILE per object"):
        imp.import_capture("ireplica", [op, mp], tmp_path / "cap")
    rep = imp.import_capture("ireplica", [op, mp], tmp_path / "cap", model=model, object_name="chair",
                             motion="free")
    assert read_capture(rep.path).objects["chair"].motion == "free"


# ----------------------------------------------------------------------------- options
def test_unknown_kind_and_option(tmp_path):
    with pytest.raises(ConfigError, match="unknown import kind"):
        imp.import_capture("xsens", [tmp_path], tmp_path / "cap")
    with pytest.raises(ConfigError, match="takes no option"):
        imp.import_capture("bvh", [_bvh(tmp_path)], tmp_path / "cap", camera_rate_hz=30)
    assert imp.KINDS == ("hps", "ireplica", "aria", "tum", "bvh", "amass")

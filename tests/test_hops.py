"""The HOPS reference pipeline: its small steps, the paper's ordering on a simulated capture, and
clear errors on captures it cannot solve."""
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from hops_graph.core.capture import BodyStream, read_capture
from hops_graph.errors import SolverError
from hops_graph.core.geometry import make_pose, rot_z, yaw_of
from hops_graph.reference.hops import (HopsConfig, apply_xy_correction, arm_chain_joints, body_in_world,
                             interpolate_poses_linear, project_on_hinge_circle,
                             relocate_hands, solve_reference)
from hops_graph.core.intervals import interval_frames
from hops_graph.core.kinematics import body_fk
from hops_graph.pipeline import solve
from hops_graph.core.skeleton import default_skeleton


def _body(n=50):
    sk = default_skeleton()
    rv = np.zeros((n, sk.n_joints, 3))
    rv[:, 0, 2] = np.linspace(0, 0.5, n)
    tr = np.column_stack([np.linspace(0, 2, n), np.zeros(n), np.full(n, 0.95)])
    return BodyStream(np.arange(n) / 60.0, sk.joint_names, sk.parents, sk.offsets, rv, tr)


def test_body_in_world_moves_every_joint_rigidly():
    b = _body()
    T = make_pose(rot_z(1.0), [3.0, -2.0, 0.0])
    x0, _ = body_fk(b)
    x1, _ = body_fk(body_in_world(b, T))
    assert np.allclose(x1, x0 @ T[:3, :3].T + T[:3, 3], atol=1e-9)


def test_xy_correction_applies_shift_and_heading_change():
    b = _body()
    old = b.root_translation[:, :2]
    new = old @ rot_z(0.3)[:2, :2].T + [1.0, 0.5]
    out = apply_xy_correction(b, old, new)
    assert np.allclose(out.root_translation[:, :2], b.root_translation[:, :2] + new - old)
    from hops_graph.core.geometry import rotvec_to_matrix
    dyaw = yaw_of(rotvec_to_matrix(out.local_rotvec[:, 0])) - yaw_of(rotvec_to_matrix(b.local_rotvec[:, 0]))
    assert np.allclose(dyaw, 0.3, atol=1e-9)
    assert np.allclose(out.local_rotvec[:, 1:], b.local_rotvec[:, 1:])


def test_relocation_brings_hands_onto_the_object():
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.2, 0.2, 4000), rng.uniform(-0.3, 0.3, 4000), rng.uniform(0.8, 1.0, 4000)])
    hands = np.array([[0.35, -0.1, 0.9], [0.35, 0.1, 0.9]])
    off = relocate_hands(hands, pts, iterations=300, k_nearest=20)
    assert off[2] == 0.0 and off[0] < -0.1  # XY only, towards the object
    d = np.linalg.norm(pts[None] - (hands + off)[:, None], axis=2).min(axis=1)
    assert d.max() < 0.02


def test_small_geometric_steps():
    Ta, Tb = make_pose(np.eye(3), [0, 0, 0]), make_pose(rot_z(np.pi / 2), [2, 0, 0])
    T = interpolate_poses_linear(Ta, Tb, 5)
    assert np.allclose(T[0], Ta) and np.allclose(T[-1], Tb)
    assert np.allclose(T[2, :3, 3], [1, 0, 0]) and np.isclose(yaw_of(T[2, :3, :3]), np.pi / 4)
    p = project_on_hinge_circle(np.array([[3.0, 0, 1.0], [0.0, 0.5, 0.2]]), np.zeros(3), np.array([0, 0, 1.0]), 1.0)
    assert np.allclose(np.linalg.norm(p[:, :2], axis=1), 1.0) and np.allclose(p[:, 2], [1.0, 0.2])
    from hops_graph.core.capture import ContactInterval
    t = np.arange(100) / 10.0
    assert interval_frames(t, ContactInterval("o", 1.05, 2.0, "both")) == (11, 20)
    sk = default_skeleton()
    names = {sk.joint_names[i] for i in arm_chain_joints(sk.parents, [20, 21])}
    assert names == {"pelvis", "left_collar", "right_collar", "left_shoulder", "right_shoulder", "left_elbow",
                     "right_elbow", "left_wrist", "right_wrist", "left_hand", "right_hand"}


@pytest.fixture(scope="module")
def solved(drag_chair):
    cap = read_capture(drag_chair)
    return {name: solve(cap, name).metrics for name in ("hps", "hps-vol", "hops")}


@pytest.mark.slow
def test_paper_ordering_on_a_simulated_drag(solved):
    m = {k: v["overall"] for k, v in solved.items()}
    assert m["hops"]["contact_gap_cm"] < m["hps-vol"]["contact_gap_cm"]
    assert m["hops"]["e_obj_cm"] < m["hps-vol"]["e_obj_cm"] < m["hps"]["e_obj_cm"]
    assert m["hops"]["head_ate_m"] < 0.15
    # the hinge/floor constraints of the object model hold in the tracked motion
    assert m["hops"]["constraint_violation_mm"] < 5.0


def test_no_gated_localization_is_a_clear_error(drag_chair, tmp_path):
    cap = read_capture(drag_chair)
    cap.camera.confidence[:] = np.minimum(cap.camera.confidence, 0.3)
    with pytest.raises(SolverError, match=r"camera.npz: no camera localization has confidence >= 0.5"):
        solve_reference(cap, HopsConfig(), "hops")


def test_interval_without_anchor_before_is_a_clear_error(drag_chair, tmp_path):
    bad = tmp_path / "cap"
    shutil.copytree(drag_chair, bad)
    loc = dict(np.load(bad / "objects/chair/localizations.npz"))
    contacts = json.loads((bad / "contacts.json").read_text())
    start = contacts["intervals"][0]["start"]
    early = loc["t"] < start + 1.0  # generously: the camera clock is close to the body clock
    loc["T_world_object"][early] = np.nan
    loc["confidence"][early] = 0.0
    np.savez(bad / "objects/chair/localizations.npz", **loc)
    r = subprocess.run([sys.executable, "-m", "hops_graph.cli", "run", str(bad), "--solver", "hops",
                        "--out", str(tmp_path / "res")], capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    assert "has no object anchor before it" in r.stderr and "interval 0" in r.stderr
    assert not (tmp_path / "res").exists()


def test_run_writes_the_result_folder_and_evaluate_agrees(drag_chair, tmp_path):
    from hops_graph.pipeline import evaluate_folder, run_to_folder

    out = tmp_path / "res"
    res = run_to_folder(drag_chair, "hps-vol", out, sets=["anchors.eps_m=0.12"])
    for f in ("trajectory.npz", "head.tum", "root.tum", "object_chair.tum", "config.toml", "stats.json",
              "metrics.json"):
        assert (out / f).exists(), f
    z = np.load(out / "trajectory.npz")
    n = read_capture(drag_chair).body.n_frames
    assert z["T_world_head"].shape == (n, 4, 4) and z["object.chair.T_world_object"].shape == (n, 4, 4)
    assert z["joint_positions"].shape[:2] == (n, 24)
    assert "eps_m = 0.12" in (out / "config.toml").read_text()
    tum = np.loadtxt(out / "head.tum")
    assert tum.shape == (n, 8) and np.allclose(tum[:, 1:4], z["T_world_head"][:, :3, 3], atol=1e-8)
    before = json.loads((out / "metrics.json").read_text())["overall"]
    again = evaluate_folder(out, drag_chair, overwrite=True)["overall"]
    for k in ("head_ate_m", "e_obj_cm", "contact_gap_cm", "mpjpe_cm"):
        assert again[k] == pytest.approx(before[k], rel=1e-6, abs=1e-9)
    # the saved config reproduces the run
    res2 = run_to_folder(drag_chair, "hps-vol", tmp_path / "res2", config_file=out / "config.toml")
    assert res2.metrics["overall"]["e_obj_cm"] == pytest.approx(res.metrics["overall"]["e_obj_cm"], rel=1e-9)

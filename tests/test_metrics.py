"""The measures: zero at the truth, known numbers for known offsets, nulls with reasons."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from hops_graph.core.capture import (BodyStream, CameraStream, Capture, ContactInterval, GroundTruth,
                                Calibration, Hinge, Meta, ObjectLocalizations, ObjectModel,
                                SceneObject)
from hops_graph.errors import SolverError
from hops_graph.core.geometry import make_pose, rot_z, transform_points
from hops_graph.core.kinematics import forward_kinematics
from hops_graph.evaluation.metrics import (MetricsConfig, drag_violation, evaluate, frame_stride,
                                hinge_violation, mean_jerk, object_chamfer, one_sided_chamfer,
                                position_rmse)
from hops_graph.result import SolveResult

RATE = 60.0
N = 121  # t = 0 .. 2 s
ROLES = {"root": "pelvis", "head": "head", "left_hand": "left_wrist", "right_hand": "right_wrist"}
NAMES = ("pelvis", "head", "left_wrist", "right_wrist")
OFFSETS = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.6], [0.3, 0.25, 0.35], [0.3, -0.25, 0.35]])
T_ROOT_CHAIR = make_pose(np.eye(3), [0.6, 0.0, -0.5])  # the chair held in front of the pelvis
CONTACT = (0.5, 1.5)  # body frames 30 .. 90
HINGE = Hinge(np.array([3.0, 2.0, 0.0]), np.array([0.0, 0.0, 1.0]))


def _corners(hx, hy, hz):
    s = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    return s * [hx, hy, hz]


def _body(t, root_translation, yaw):
    rv = np.zeros((len(t), 4, 3))
    rv[:, 0, 2] = yaw
    return BodyStream(t, NAMES, np.array([-1, 0, 0, 0]), OFFSETS.copy(), rv, root_translation)


def _door_pose(alpha):
    R = rot_z(alpha)
    return make_pose(R, HINGE.point + R @ np.array([0.45, 0.0, 1.0]))


def make_case(gt=True, contacts=True):
    """A 4-joint body walking and turning; a chair dragged rigidly in both hands during
    0.5 .. 1.5 s (so the true hands are fixed in the chair's frame); a door on a z hinge turning
    by 0.5 rad/s with no contact. Returns the capture and a result equal to the truth."""
    t = np.arange(N) / RATE
    tr = np.column_stack([0.5 * t + 0.1 * t ** 2, 0.2 * t, np.full(N, 0.9)])
    yaw = 0.2 * t
    body = _body(t, tr, yaw)
    T_world_root = make_pose(rot_z(yaw), tr)
    k = np.clip(np.arange(N), 30, 90)
    T_chair = T_world_root[k] @ T_ROOT_CHAIR
    T_door = _door_pose(0.5 * t)
    empty = ObjectLocalizations(np.zeros(0), np.zeros((0, 4, 4)), np.zeros(0))
    objects = {
        "chair": SceneObject("chair", "drag", ObjectModel(_corners(0.25, 0.25, 0.25)), empty),
        "door": SceneObject("door", "hinge", ObjectModel(_corners(0.45, 0.025, 1.0)), empty, HINGE),
    }
    cam = CameraStream(t[::2], np.tile(np.eye(4), (len(t[::2]), 1, 1)), np.ones(len(t[::2])))
    truth = GroundTruth(body, {"chair": (t, T_chair), "door": (t, T_door)}, Calibration()) if gt else None
    cons = [ContactInterval("chair", *CONTACT, "both")] if contacts else []
    cap = Capture(Meta("synthetic", dict(ROLES)), body, cam, cons, objects, gt=truth)
    res = SolveResult("truth", "synthetic", body, dict(ROLES),
                      {"chair": T_chair.copy(), "door": T_door.copy()},
                      stage_times={"front": 0.5, "solve": 1.5})
    return cap, res


def with_body(res, **changes):
    return replace(res, body=replace(res.body, **changes))


def check_json_and_reasons(rep):
    """The report is strict JSON, and every null has a reason under its dotted path."""
    json.dumps(rep, allow_nan=False)
    missing = []

    def walk(x, path):
        if isinstance(x, dict):
            for k, v in x.items():
                if path.split(".")[0] in ("reasons", "config", "info"):
                    continue
                walk(v, f"{path}.{k}" if path else k)
        elif isinstance(x, list):
            for i, v in enumerate(x):
                walk(v, f"{path}[{i}]")
        elif x is None and path not in rep["reasons"]:
            missing.append(path)
    walk({k: v for k, v in rep.items() if k not in ("reasons", "config", "info")}, "")
    assert not missing, f"nulls without a reason: {missing}"


ERRORS = ("head_ate_m", "root_ate_m", "mpjpe_cm", "e_body_cm", "e_obj_cm", "e_obj_contact_cm",
          "obj_end_pos_cm", "obj_end_rot_deg", "contact_gap_cm", "contact_gap_max_cm",
          "constraint_violation_mm", "constraint_violation_max_mm", "constraint_violation_deg",
          "constraint_violation_max_deg")


def test_truth_scores_zero_everywhere():
    cap, res = make_case()
    rep = evaluate(res, cap)
    check_json_and_reasons(rep)
    for key in ERRORS:
        assert rep["overall"][key] == pytest.approx(0.0, abs=1e-9), key
    for name in ("chair", "door"):
        o = rep["objects"][name]
        assert o["e_obj_cm"] == pytest.approx(0.0, abs=1e-9)
        assert o["constraint_violation_max_mm"] == pytest.approx(0.0, abs=1e-9)
    assert rep["info"]["objects"]["chair"]["e_obj_reference"] == "gt_model"
    for o in rep["objects"].values():  # measures only: numbers or null
        assert all(v is None or isinstance(v, float) for v in o.values())
    assert rep["objects"]["door"]["contact_gap_cm"] is None
    assert "objects.door.contact_gap_cm" in rep["reasons"]
    assert rep["objects"]["door"]["e_obj_contact_cm"] is None  # the door is never touched
    (it,) = rep["interactions"]
    assert it["object"] == "chair" and it["end_frame"] == 90
    assert it["contact_gap_cm"] == pytest.approx(0.0, abs=1e-9)
    assert rep["overall"]["jitter_ratio"] == pytest.approx(1.0)
    assert rep["runtime"] == {"stages": {"front": 0.5, "solve": 1.5}, "runtime_s": 2.0, "fps": N / 2.0}
    assert rep["info"]["contact_reference"] == "gt"


def test_whole_result_shifted_by_10cm():
    cap, res = make_case()
    d = np.array([0.1, 0.0, 0.0])
    shift = make_pose(np.eye(3), d)
    res = with_body(res, root_translation=res.body.root_translation + d)
    res.objects = {k: shift @ T for k, T in res.objects.items()}
    rep = evaluate(res, cap)
    check_json_and_reasons(rep)
    o = rep["overall"]
    assert o["head_ate_m"] == pytest.approx(0.10) and o["root_ate_m"] == pytest.approx(0.10)
    assert o["mpjpe_cm"] == pytest.approx(10.0)
    assert 0.0 < o["e_body_cm"] <= 10.0 + 1e-9
    # the cube's corners are 50 cm apart: each shifted corner's nearest true point is itself
    assert rep["objects"]["chair"]["e_obj_cm"] == pytest.approx(10.0)
    assert rep["objects"]["chair"]["e_obj_contact_cm"] == pytest.approx(10.0)
    assert o["obj_end_pos_cm"] == pytest.approx(10.0) and o["obj_end_rot_deg"] == pytest.approx(0.0, abs=1e-6)
    # hand and chair moved together: still in contact
    assert o["contact_gap_cm"] == pytest.approx(0.0, abs=1e-9)
    # a shifted door turns about a shifted axis: the hinge point leaves the true axis by
    # |d| 2 sin(alpha / 2)
    alpha = 0.5 * cap.body.t
    expect = 100.0 * 2.0 * np.abs(np.sin(alpha / 2.0))
    door = rep["objects"]["door"]
    assert door["constraint_violation_mm"] == pytest.approx(expect.mean())
    assert door["constraint_violation_max_mm"] == pytest.approx(expect.max())
    assert door["constraint_violation_deg"] == pytest.approx(0.0, abs=1e-6)
    assert rep["objects"]["chair"]["constraint_violation_max_mm"] == pytest.approx(0.0, abs=1e-9)


def test_object_rotated_and_offset():
    cap, res = make_case()
    theta = np.deg2rad(10.0)
    res.objects["chair"] = res.objects["chair"] @ make_pose(rot_z(theta), np.zeros(3))
    rep = evaluate(res, cap)
    # every corner is 0.3536 m from the z axis of the chair frame: it moves 2 r sin(theta / 2)
    r = np.hypot(0.25, 0.25)
    assert rep["objects"]["chair"]["e_obj_cm"] == pytest.approx(100 * 2 * r * np.sin(theta / 2))
    it = rep["interactions"][0]
    assert it["obj_end_rot_deg"] == pytest.approx(10.0)
    assert it["obj_end_pos_cm"] == pytest.approx(0.0, abs=1e-9)
    assert rep["objects"]["chair"]["constraint_violation_max_deg"] == pytest.approx(0.0, abs=1e-6)

    cap, res = make_case()
    res.objects["chair"] = make_pose(np.eye(3), [0.03, 0.04, 0.0]) @ res.objects["chair"]
    rep = evaluate(res, cap)
    assert rep["interactions"][0]["obj_end_pos_cm"] == pytest.approx(5.0)
    assert rep["objects"]["chair"]["obj_end_pos_cm"] == pytest.approx(5.0)
    assert rep["objects"]["chair"]["e_obj_cm"] == pytest.approx(5.0)
    # the true hands stay where they were: the gap is the offset, at every contact frame
    assert rep["interactions"][0]["contact_gap_cm"] == pytest.approx(5.0)
    assert rep["overall"]["contact_gap_max_cm"] == pytest.approx(5.0)


def test_hinge_point_moved_5mm():
    cap, res = make_case()
    T = res.objects["door"].copy()
    T[1:, 0, 3] += 0.005  # every frame but the first (which defines the hinge in the door frame)
    res.objects["door"] = T
    door = evaluate(res, cap)["objects"]["door"]
    assert door["constraint_violation_max_mm"] == pytest.approx(5.0)
    assert door["constraint_violation_mm"] == pytest.approx(5.0 * (N - 1) / N)
    assert door["constraint_violation_max_deg"] == pytest.approx(0.0, abs=1e-6)


def test_dragged_object_lifted_1cm_and_tilted():
    cap, res = make_case()
    T = res.objects["chair"].copy()
    T[60:, 2, 3] += 0.01
    res.objects["chair"] = T
    rep = evaluate(res, cap)
    chair = rep["objects"]["chair"]
    assert chair["constraint_violation_max_mm"] == pytest.approx(10.0)
    assert chair["constraint_violation_mm"] == pytest.approx(10.0 * (N - 60) / N)
    assert chair["constraint_violation_max_deg"] == pytest.approx(0.0, abs=1e-6)
    assert rep["overall"]["constraint_violation_max_mm"] == pytest.approx(10.0)

    cap, res = make_case()
    T = res.objects["chair"].copy()
    Rx = np.array([[1, 0, 0], [0, np.cos(0.05), -np.sin(0.05)], [0, np.sin(0.05), np.cos(0.05)]])
    T[60:, :3, :3] = Rx @ T[60:, :3, :3]  # a 0.05 rad roll about world x, no height change
    res.objects["chair"] = T
    chair = evaluate(res, cap)["objects"]["chair"]
    assert chair["constraint_violation_max_deg"] == pytest.approx(np.rad2deg(0.05))
    assert chair["constraint_violation_max_mm"] == pytest.approx(0.0, abs=1e-9)


def test_jitter_of_cubic_paths():
    t = np.arange(N) / RATE
    zero = np.zeros(N)
    cap, _ = make_case()
    gt_body = _body(t, np.column_stack([0.2 * t ** 3, zero, np.full(N, 0.9)]), zero)
    cap.gt = replace(cap.gt, body=gt_body)
    est_body = _body(t, np.column_stack([0.5 * t ** 3, 0.1 * t, np.full(N, 0.9)]), zero)
    res = SolveResult("cubic", "synthetic", est_body, dict(ROLES), {k: v[1] for k, v in cap.gt.objects.items()})
    o = evaluate(res, cap)["overall"]
    # no rotations: root and hands share the path; the third derivative of c t^3 is 6 c
    assert o["jitter_gt"] == pytest.approx(6 * 0.2, rel=1e-6)
    assert o["jitter"] == pytest.approx(6 * 0.5, rel=1e-6)
    assert o["jitter_ratio"] == pytest.approx(2.5, rel=1e-6)
    assert mean_jerk(np.column_stack([t ** 2, t, zero]), 1 / RATE) == pytest.approx(0.0, abs=1e-6)


def test_mismatched_frames_and_missing_objects_raise():
    cap, res = make_case()
    short = replace(res, body=res.body.slice(0, N - 1))
    with pytest.raises(SolverError, match=f"{N - 1} body frames.*has {N}"):
        evaluate(short, cap)
    late = with_body(res, t=res.body.t + 0.01)
    with pytest.raises(SolverError, match="body clock differs.*frame 0"):
        evaluate(late, cap)
    _, res = make_case()
    del res.objects["door"]
    with pytest.raises(SolverError, match="no poses of object 'door'"):
        evaluate(res, cap)
    _, res = make_case()
    res.objects["door"] = res.objects["door"][:-1]
    with pytest.raises(SolverError, match="'door' poses have shape"):
        evaluate(res, cap)


def test_ate_agrees_with_direct_numpy_rmse_and_evo():
    cap, res = make_case()
    rng = np.random.default_rng(7)
    res = with_body(res, root_translation=res.body.root_translation + rng.normal(0, 0.05, (N, 3)),
                    local_rotvec=res.body.local_rotvec + rng.normal(0, 0.05, (N, 4, 3)))
    rep = evaluate(res, cap)
    x_est, _ = forward_kinematics(res.body.parents, res.body.offsets, res.body.local_rotvec,
                                  res.body.root_translation)
    x_gt, _ = forward_kinematics(cap.gt.body.parents, cap.gt.body.offsets, cap.gt.body.local_rotvec,
                                 cap.gt.body.root_translation)
    head = np.sqrt(np.mean(np.sum((x_est[:, 1] - x_gt[:, 1]) ** 2, axis=1)))
    assert rep["overall"]["head_ate_m"] == pytest.approx(head, rel=1e-12)
    assert rep["overall"]["mpjpe_cm"] == pytest.approx(100 * np.linalg.norm(x_est - x_gt, axis=2).mean())
    assert position_rmse(x_est[:, 0], x_gt[:, 0]) == pytest.approx(rep["overall"]["root_ate_m"])

    evo_traj = pytest.importorskip("evo.core.trajectory")
    evo_metrics = pytest.importorskip("evo.core.metrics")
    ref = evo_traj.PoseTrajectory3D(poses_se3=list(make_pose(np.eye(3), x_gt[:, 1])), timestamps=cap.body.t)
    est = evo_traj.PoseTrajectory3D(poses_se3=list(make_pose(np.eye(3), x_est[:, 1])), timestamps=cap.body.t)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    assert rep["overall"]["head_ate_m"] == pytest.approx(ape.get_statistic(evo_metrics.StatisticsType.rmse))


def test_without_ground_truth_reports_nulls_and_estimate_contact():
    cap, res = make_case(gt=False)
    # the estimated hands slide 2 cm / s along x of the chair frame during contact
    slide = np.zeros(N)
    slide[30:91] = 0.02 * (np.arange(61) / RATE)
    T_slide = make_pose(np.eye(3), np.column_stack([slide, 0 * slide, 0 * slide]))
    res.objects["chair"] = res.objects["chair"] @ T_slide
    rep = evaluate(res, cap)
    check_json_and_reasons(rep)
    for key in ("head_ate_m", "mpjpe_cm", "e_body_cm", "e_obj_cm", "obj_end_pos_cm", "jitter_gt",
                "jitter_ratio"):
        assert rep["overall"][key] is None and "gt/" in rep["reasons"][f"overall.{key}"]
    assert rep["info"]["objects"]["chair"]["contact_reference"] == "estimate"
    # the contact point is the mean: the gap is |slide - mean(slide)|
    s = slide[30:91]
    assert rep["overall"]["contact_gap_cm"] == pytest.approx(100 * np.abs(s - s.mean()).mean())
    assert rep["overall"]["jitter"] is not None
    assert rep["overall"]["constraint_violation_mm"] == pytest.approx(0.0, abs=1e-9)


def test_no_contacts_and_no_runtime_give_reasons():
    cap, res = make_case(contacts=False)
    res.stage_times = {}
    rep = evaluate(res, cap)
    check_json_and_reasons(rep)
    assert rep["overall"]["contact_gap_cm"] is None
    assert "no contact intervals" in rep["reasons"]["overall.contact_gap_cm"]
    assert rep["overall"]["obj_end_pos_cm"] is None and rep["interactions"] == []
    assert rep["runtime"]["fps"] is None and "runtime.fps" in rep["reasons"]


def test_gt_point_clouds_replace_the_model_when_present(tmp_path):
    cap, res = make_case()
    T_chair = cap.gt.objects["chair"][1]
    far = np.array([[10.0, 10.0, 0.0], [-10.0, 5.0, 0.0]])  # scene points, far from the chair
    for i in (0, 45, 60, 120):
        chair_points = transform_points(T_chair[i], _corners(0.25, 0.25, 0.25))
        np.save(tmp_path / f"frame_{i}.npy", np.vstack([chair_points, far]))
    cap.gt.points_dir = tmp_path
    rep = evaluate(res, cap)
    check_json_and_reasons(rep)
    chair, chair_info = rep["objects"]["chair"], rep["info"]["objects"]["chair"]
    assert chair_info["e_obj_reference"] == "gt_points" and chair_info["e_obj_frames"] == 4
    assert chair["e_obj_cm"] == pytest.approx(0.0, abs=1e-9)
    assert chair_info["e_obj_contact_frames"] == 2  # frames 45 and 60 lie in 30 .. 90
    assert rep["objects"]["door"]["e_obj_cm"] is None  # no cloud shows the door
    assert "holds points within" in rep["reasons"]["objects.door.e_obj_cm"]
    res.objects["chair"] = make_pose(np.eye(3), [0.0, 0.02, 0.0]) @ res.objects["chair"]
    assert evaluate(res, cap)["objects"]["chair"]["e_obj_cm"] == pytest.approx(2.0)
    # configured off: the model again
    rep = evaluate(res, cap, MetricsConfig(use_gt_points=False))
    assert rep["info"]["objects"]["door"]["e_obj_reference"] == "gt_model"
    assert rep["objects"]["door"]["e_obj_cm"] == pytest.approx(0.0, abs=1e-9)


def test_joint_names_that_differ_use_the_common_ones():
    cap, res = make_case()
    d = np.zeros((N, 3))
    d[:, 0] = 0.1
    res = with_body(res, joint_names=("pelvis", "head", "left_wrist", "r_wrist"))
    res.roles = dict(ROLES, right_hand="r_wrist")
    rep = evaluate(res, cap)
    assert rep["overall"]["mpjpe_cm"] == pytest.approx(0.0, abs=1e-9)
    assert "3 joints common by name" in rep["info"]["mpjpe_joints"]


def test_pure_functions_and_stride():
    assert frame_stride(36000, 2000) == 18 and frame_stride(100, 2000) == 1 and frame_stride(100, 10, 3) == 3
    cap, res = make_case()
    rep = evaluate(res, cap, MetricsConfig(max_frames=10))
    assert rep["config"]["frame_stride_used"] == 13 and rep["info"]["chamfer_frame_stride"] == 13
    a = np.array([[[0.0, 0, 0], [1.0, 0, 0]]])
    b = np.array([[[0.0, 0, 0.3], [5.0, 0, 0]]])
    assert one_sided_chamfer(a, b)[0] == pytest.approx((0.3 + np.hypot(1.0, 0.3)) / 2)
    from scipy.spatial import cKDTree
    p = _corners(1.0, 1.0, 1.0)
    T = make_pose(np.eye(3), [0.0, 0.0, 0.1])[None]
    assert object_chamfer(p, T, np.eye(4)[None], cKDTree(p))[0] == pytest.approx(0.1)
    dz, tilt = drag_violation(make_pose(np.eye(3), np.array([[0, 0, 0.0], [1.0, 2.0, 0.004]])))
    assert dz[1] == pytest.approx(0.004) and tilt[1] == pytest.approx(0.0)
    dist, _ = hinge_violation(_door_pose(np.array([0.0, 0.7])), HINGE)
    assert np.allclose(dist, 0.0, atol=1e-12)


def test_object_without_truth_is_null_with_reason_and_falls_back():
    cap, res = make_case()
    del cap.gt.objects["chair"]
    rep = evaluate(res, cap)
    check_json_and_reasons(rep)
    assert rep["objects"]["chair"]["e_obj_cm"] is None
    assert "no poses of object 'chair'" in rep["reasons"]["objects.chair.e_obj_cm"]
    assert rep["info"]["objects"]["chair"]["contact_reference"] == "estimate"
    assert rep["objects"]["chair"]["contact_gap_cm"] == pytest.approx(0.0, abs=1e-9)
    assert rep["overall"]["e_obj_cm"] == pytest.approx(0.0, abs=1e-9)  # the door alone
    assert rep["info"]["e_obj_cm_objects"] == ["door"]


def test_result_folder_round_trip_scores_the_same(tmp_path):
    from hops_graph.result import read_result, write_result

    cap, res = make_case()
    res.objects["chair"] = make_pose(np.eye(3), [0.03, 0.04, 0.0]) @ res.objects["chair"]
    res.metrics = evaluate(res, cap)
    write_result(res, tmp_path / "out")
    back = read_result(tmp_path / "out")
    assert back.metrics == res.metrics  # metrics.json holds the report as it is
    assert evaluate(back, cap) == res.metrics


def test_interactions_follow_the_order_of_contacts():
    cap, res = make_case()
    cap.contacts = [ContactInterval("door", 0.1, 0.3, "right"), cap.contacts[0],
                    ContactInterval("ghost", 0.2, 0.4, "left")]
    rep = evaluate(res, cap)
    check_json_and_reasons(rep)
    assert [it["object"] for it in rep["interactions"]] == ["door", "chair", "ghost"]
    door = rep["interactions"][0]
    assert door["end_frame"] == 18 and door["obj_end_pos_cm"] == pytest.approx(0.0, abs=1e-9)
    # the true right hand is not fixed to the door: even the truth shows the hand's spread
    # about its mean contact point
    assert door["contact_gap_cm"] > 0.0
    assert rep["interactions"][1]["contact_gap_cm"] == pytest.approx(0.0, abs=1e-9)
    assert rep["interactions"][2]["contact_gap_cm"] is None
    assert "no object 'ghost'" in rep["reasons"]["interactions[2].contact_gap_cm"]

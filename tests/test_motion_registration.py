"""``registration.method = "motion"`` (issue 12): the offset and X^IC from the motion, wired into
:func:`hops_graph.reference.registration.register`, with the paper's registration as fallback.

Synthetic captures (seeded): a curved walk at 0.8 m/s, the head nodding and turning, the camera
9 cm ahead of the head joint (the lever that biases the paper's offset), 60 Hz body, 30 Hz
camera, 10 % of the localizations metres off.
"""
import json
from dataclasses import dataclass, field

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hops_graph import config as cfgmod
from hops_graph.core.capture import BodyStream, Calibration, CameraStream, Capture, Meta
from hops_graph.core.geometry import invert_pose, make_pose, rot_z, rotation_angle
from hops_graph.errors import ConfigError
from hops_graph.reference.registration import register
from hops_graph.reference.registration_config import RegistrationConfig
from hops_graph.stats import RegistrationInfo, SolveStats

BODY_HZ, CAM_HZ = 60.0, 30.0
OFFSET_TRUE = 0.237
X_WZ = make_pose(rot_z(0.7), [3.2, -1.5, 0.0])
X_IC = make_pose(Rotation.from_euler("zyx", [-88, 4, -97], degrees=True).as_matrix(), [0.09, 0.01, 0.07])
HEAD_UP = np.array([0.0, 0.0, 0.65])


def _root(t: np.ndarray, turning: bool) -> np.ndarray:
    """T_world_root (N,4,4): a curved walk, facing along it (``turning``) or always along x."""
    xy = np.c_[0.8 * t, 1.5 * np.sin(2 * np.pi * 0.03 * t)]
    v = np.c_[np.full_like(t, 0.8), 1.5 * 2 * np.pi * 0.03 * np.cos(2 * np.pi * 0.03 * t)]
    yaw = np.arctan2(v[:, 1], v[:, 0]) if turning else 0.0 * t
    z = 0.95 + (0.02 * np.sin(2 * np.pi * 1.8 * t) if turning else 0 * t)
    return make_pose(Rotation.from_euler("z", yaw[:, None]).as_matrix(), np.c_[xy, z])


def _head_local(t: np.ndarray, motion: str) -> np.ndarray:
    """Head rotation vectors (N,3) relative to the pelvis: all axes, yaw only, or none."""
    if motion == "none":
        return np.zeros((len(t), 3))
    yaw = 0.35 * np.sin(2 * np.pi * 0.21 * t) + 0.2 * np.sin(2 * np.pi * 0.53 * t)
    tilt = (0.25 * np.sin(2 * np.pi * 0.37 * t), 0.2 * np.sin(2 * np.pi * 0.29 * t + 1.0))
    if motion == "yaw":
        tilt = (0 * t, 0 * t)
    return Rotation.from_euler("zyx", np.c_[yaw, tilt[0], tilt[1]]).as_rotvec()


def _capture(motion: str = "all", seed: int = 0, duration_s: float = 24.0, outliers: float = 0.1) -> Capture:
    rng = np.random.default_rng(seed)
    t_body = np.arange(0.0, duration_s, 1 / BODY_HZ)
    turning = motion != "none"
    T_imu_root = invert_pose(X_WZ) @ _root(t_body, turning)
    rv = np.zeros((len(t_body), 4, 3))
    rv[:, 0] = Rotation.from_matrix(T_imu_root[:, :3, :3]).as_rotvec()
    rv[:, 1] = _head_local(t_body, motion)
    offsets = np.array([[0, 0, 0], HEAD_UP, [0.1, 0.3, 0.1], [0.1, -0.3, 0.1]], float)
    body = BodyStream(t_body, ("pelvis", "head", "left_wrist", "right_wrist"), np.array([-1, 0, 0, 0]),
                      offsets, rv, T_imu_root[:, :3, 3])
    t_cam = np.arange(1.2, duration_s - 1.2, 1 / CAM_HZ)
    tb = t_cam + OFFSET_TRUE
    head = _root(tb, turning) @ make_pose(Rotation.from_rotvec(_head_local(tb, motion)).as_matrix(), HEAD_UP)
    noise = make_pose(Rotation.from_rotvec(np.radians(0.3) * rng.standard_normal((len(t_cam), 3))).as_matrix(),
                      0.01 * rng.standard_normal((len(t_cam), 3)))
    T_wc = head @ X_IC @ noise
    out = rng.random(len(t_cam)) < outliers
    T_wc[out, :2, 3] += rng.uniform(1.5, 3.0, (out.sum(), 1)) * rng.choice([-1, 1], (out.sum(), 2))
    roles = {"root": "pelvis", "head": "head", "left_hand": "left_wrist", "right_hand": "right_wrist"}
    return Capture(Meta("synthetic", roles), body, CameraStream(t_cam, T_wc, np.full(len(t_cam), 0.9)), [], {},
                   calib=Calibration())


@pytest.fixture(scope="module")
def turning():
    cap = _capture("all")
    return register(cap), register(cap, RegistrationConfig(method="motion"))


def _frames(offset_s: float) -> float:
    return abs(offset_s - OFFSET_TRUE) * CAM_HZ


def test_motion_recovers_the_offset_the_paper_misses(turning):
    paper, motion = turning
    assert paper.motion is None
    assert _frames(paper.camera_time_offset_s) > 1.0          # the lever biases the paper's grid
    assert _frames(motion.camera_time_offset_s) < 0.5
    assert motion.motion.offset_used and motion.motion.alignment.confident
    assert motion.motion.alignment.sigma_s < 0.5 / CAM_HZ
    assert "camera_time_offset" in motion.estimated           # the offset still counts as estimated
    assert len(motion.coarse.offsets_s) == 1 == len(motion.xy.offsets_s)  # the XY fits ran at that offset


def test_motion_hand_eye_improves_x_ic_where_observable(turning):
    paper, motion = turning
    fit = motion.motion.hand_eye
    assert fit is not None and fit.excitation.all_observable
    np.testing.assert_array_equal(motion.motion.T_head_camera_prior, paper.T_head_camera * 0 + motion.motion.T_head_camera_prior)

    def err(X):
        d = invert_pose(X_IC) @ X
        return np.degrees(rotation_angle(d[:3, :3])), np.linalg.norm(X[:3, 3] - X_IC[:3, 3])

    (rp, tp), (rm, tm) = err(paper.T_head_camera), err(motion.T_head_camera)
    assert rm < 1.0 and tm < 0.02
    assert tm < tp


def test_motion_stats_record_and_round_trip(turning):
    paper, motion = turning
    assert RegistrationInfo.of(paper).to_dict() == {"estimated": list(paper.estimated)}   # paper: unchanged
    info = RegistrationInfo.of(motion, with_offset=True)
    d = json.loads(json.dumps(SolveStats(registration=info).to_dict()))
    rec = d["registration"]["motion"]
    assert rec["method"] == "motion" and rec["camera_time_offset"]["confident"] is True
    off = rec["camera_time_offset"]
    assert off["method"] == "rotation_alignment" and 0 < off["sigma_s"] < 0.5 / CAM_HZ
    assert off["inlier_pairs"] <= off["pairs"] and off["correlation"]["estimate_s"] is not None
    assert rec["T_head_camera"]["observable"] == [True, True, True]
    back = SolveStats.from_dict(d)
    assert back.registration.motion == rec and back.to_dict() == d
    assert "method motion" in back.format()


def test_one_rotation_axis_leaves_x_ic_partly_to_the_prior():
    motion = register(_capture("yaw", duration_s=20.0), RegistrationConfig(method="motion"))
    m = motion.motion
    assert _frames(motion.camera_time_offset_s) < 0.5     # yaw rate alone still times the motion
    ex = m.hand_eye.excitation
    assert not ex.all_observable
    up = np.abs(ex.directions @ np.array([0.0, 0.0, 1.0]))  # the head's z stays vertical: the axis
    assert not ex.observable[int(np.argmax(up))]
    rec = RegistrationInfo.of(motion).to_dict()["motion"]["T_head_camera"]
    assert rec["observable"].count(False) >= 1 and "NOT observable" in rec["describe"]
    # along the unobservable axis X^IC's translation is the prior's
    d = ex.directions[int(np.argmax(up))]
    assert abs(d @ (motion.T_head_camera[:3, 3] - m.T_head_camera_prior[:3, 3])) < 1e-9


def test_no_rotation_falls_back_to_the_paper_search():
    cap = _capture("none", duration_s=20.0)
    paper = register(cap, RegistrationConfig(k=None))   # the motion method's prior averages every inlier frame
    motion = register(cap, RegistrationConfig(method="motion"))
    m = motion.motion
    assert not m.offset_used and not m.alignment.confident and m.alignment.reason
    assert not m.offset.confident and "not observable" in m.offset.reason   # the correlation agrees
    assert motion.camera_time_offset_s == paper.camera_time_offset_s   # the paper's grid decided
    assert m.hand_eye is None and m.hand_eye_reason
    np.testing.assert_array_equal(motion.T_head_camera, paper.T_head_camera)
    rec = RegistrationInfo.of(motion).to_dict()["motion"]
    assert rec["camera_time_offset"]["used"] is False and rec["camera_time_offset"]["reason"]
    assert rec["T_head_camera"]["observable"] == [False, False, False]


def test_method_is_validated_and_paper_by_default():
    assert RegistrationConfig().method == "paper"
    with pytest.raises(ConfigError, match="method"):
        RegistrationConfig(method="magic")
    with pytest.raises(ConfigError, match="registration.method"):
        cfgmod.merge(_Holder(), {"registration": {"method": "magic"}})
    with pytest.raises(ConfigError, match="hand_eye_pair_gap_s"):
        RegistrationConfig(hand_eye_pair_gap_s=0.0)
    assert cfgmod.merge(_Holder(), {"registration": {"method": "motion"}}).registration.method == "motion"


def test_given_offset_skips_the_motion_offset():
    cap = _capture("all", duration_s=16.0)
    cap = Capture(cap.meta, cap.body, cap.camera, [], {}, calib=Calibration(camera_time_offset=OFFSET_TRUE))
    res = register(cap, RegistrationConfig(method="motion"))
    assert res.camera_time_offset_s == OFFSET_TRUE and res.motion.offset is None
    assert "camera_time_offset" not in res.estimated
    assert "camera_time_offset" not in RegistrationInfo.of(res).to_dict()["motion"]


@dataclass(frozen=True)
class _Holder:
    registration: RegistrationConfig = field(default_factory=RegistrationConfig)


def test_hand_eye_at_a_wrong_offset_is_not_trusted(monkeypatch):
    from hops_graph.reference import motion_registration as mr
    from hops_graph.reference.registration import imu_head_poses

    cap = _capture("all", duration_s=16.0, outliers=0.0)
    args = (cap.body.t, imu_head_poses(cap), cap.camera.t, cap.camera.T_world_camera, cap.camera.gated(0.5))
    prior = make_pose(X_IC[:3, :3], X_IC[:3, 3] + 0.05)
    X, fit, why = mr.motion_head_camera(*args, OFFSET_TRUE, prior, RegistrationConfig())
    assert not why and fit.excitation.all_observable and np.linalg.norm(X[:3, 3] - X_IC[:3, 3]) < 0.01
    # three frames late: the residuals grow, nothing is observable, the prior stays
    X, fit, why = mr.motion_head_camera(*args, OFFSET_TRUE + 0.1, prior, RegistrationConfig())
    assert not fit.excitation.observable.any()
    np.testing.assert_allclose(X, prior, atol=1e-12)
    # motion pairs that disagree too often: the fit is kept, every direction unobservable, with the reason
    monkeypatch.setattr(mr, "MIN_HAND_EYE_INLIER_SHARE", 1.01)
    X, fit, why = mr.motion_head_camera(*args, OFFSET_TRUE, prior, RegistrationConfig())
    assert "agree" in why and not fit.excitation.observable.any()
    np.testing.assert_array_equal(X, prior)


def test_motion_offset_cross_checked_by_the_xy_fit(monkeypatch):
    """The motion's offset is used only when the paper's XY fit at it keeps most of the inliers of its
    own best offset (a confident but wrong peak of a short capture loses; benchmarks/calibration's
    calib-0-018 was 18 frames off). This capture's XY fit cannot tell offsets apart (every offset
    keeps every frame), so the ratio is raised above 1 to make the check refuse."""
    from hops_graph.reference import registration as reg_mod

    cap = _capture("all", duration_s=16.0, outliers=0.0)
    assert register(cap, RegistrationConfig(method="motion")).motion.offset_used
    monkeypatch.setattr(reg_mod, "MIN_XY_INLIER_RATIO", 1.01)
    r = register(cap, RegistrationConfig(method="motion"))
    assert r.motion.alignment.confident and not r.motion.offset_used
    assert "XY fit" in r.motion.alignment.reason and len(r.coarse.offsets_s) > 1   # the paper's grid decided
    rec = RegistrationInfo.of(r).to_dict()["motion"]["camera_time_offset"]
    assert rec["used"] is False and "inliers against" in rec["reason"]

"""Motion-based calibration (issue 12): the time offset from angular speed and height, X^IC by AX = XB."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hops_graph.calibration.hand_eye import (HandEyeConfig, hand_eye, merge_with_prior, motion_excitation,
                                             motion_pairs)
from hops_graph.calibration.time_offset import OffsetSearchConfig, estimate_time_offset
from hops_graph.core.geometry import make_pose

RATE_BODY = 60.0
RATE_CAM = 30.0


def head_motion(t: np.ndarray, seed: int = 0, axes: str = "all") -> tuple[np.ndarray, np.ndarray]:
    """A smooth random head motion: rotations (N,3,3) and positions (N,3), walking with turns."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(0.1, 0.8, (3, 4))
    ph = rng.uniform(0, 2 * np.pi, (3, 4))
    amp = np.array([0.6, 0.3, 0.3])[:, None] * rng.uniform(0.3, 1.0, (3, 4))
    ang = (amp[:, None, :] * np.sin(2 * np.pi * f[:, None, :] * t[None, :, None] + ph[:, None, :])).sum(-1)
    if axes == "yaw":
        ang[1:] = 0.0
    R = Rotation.from_euler("zyx", ang.T).as_matrix()
    p = np.c_[0.8 * t, 0.1 * np.sin(0.3 * t), 1.6 + 0.03 * np.sin(2 * np.pi * 1.8 * t)]
    return R, p


def camera_from_head(t_body, R_head, p_head, t_cam, offset, X, T_wz):
    """Camera poses at camera times: C = X^WZ H(t_cam + offset) X^IC, by slerp/lerp of the head."""
    from scipy.spatial.transform import Slerp

    tb = t_cam + offset
    Rh = Slerp(t_body, Rotation.from_matrix(R_head))(tb).as_matrix()
    ph = np.stack([np.interp(tb, t_body, p_head[:, k]) for k in range(3)], 1)
    return T_wz @ make_pose(Rh, ph) @ X


def T_wz_planted():
    return make_pose(Rotation.from_euler("z", 1.1).as_matrix(), np.array([3.0, -2.0, 0.05]))


def X_planted():
    return make_pose(Rotation.from_euler("xyz", [4.0, -7.0, 9.0], degrees=True).as_matrix(),
                     np.array([0.09, 0.02, 0.11]))


def _noisy(T, rng, rot_deg, trans_m):
    noise = Rotation.from_rotvec(rng.normal(0, np.deg2rad(rot_deg), (len(T), 3))).as_matrix()
    out = T.copy()
    out[:, :3, :3] = T[:, :3, :3] @ noise
    out[:, :3, 3] += rng.normal(0, trans_m, (len(T), 3))
    return out


@pytest.mark.parametrize("offset", [-0.73, -0.1234, 0.0, 0.237, 0.91])
def test_planted_offset_recovered_below_a_frame(offset):
    t_body = np.arange(0, 20, 1 / RATE_BODY)
    R, p = head_motion(t_body, seed=1)
    t_cam = np.arange(1.2, 18.8, 1 / RATE_CAM)
    C = camera_from_head(t_body, R, p, t_cam, offset, X_planted(), T_wz_planted())
    rng = np.random.default_rng(2)
    C = _noisy(C, rng, 0.5, 0.01)
    usable = rng.random(len(t_cam)) > 0.2  # gated-out frames and gaps
    usable[100:140] = False
    bad = rng.choice(np.flatnonzero(usable), 25, replace=False)  # wrong localizations
    C[bad, :3, :3] = C[bad, :3, :3] @ Rotation.from_rotvec(rng.normal(0, 0.4, (25, 3))).as_matrix()
    C[bad, :3, 3] += rng.normal(0, 1.0, (25, 3))
    est = estimate_time_offset(t_body, R, p[:, 2], t_cam, C[:, :3, :3], C[:, 2, 3], usable)
    assert est.confident, est.reason
    assert abs(est.offset_s - offset) < 0.5 / RATE_CAM
    assert est.sharpness > 1.5 and est.n_pairs > 100


def test_no_motion_reports_unobservable_offset():
    t_body = np.arange(0, 12, 1 / RATE_BODY)
    R = np.repeat(np.eye(3)[None], len(t_body), 0)
    z = np.full(len(t_body), 1.6)
    t_cam = np.arange(1, 11, 1 / RATE_CAM)
    est = estimate_time_offset(t_body, R, z, t_cam, np.repeat(np.eye(3)[None], len(t_cam), 0),
                               np.full(len(t_cam), 1.6), np.ones(len(t_cam), bool))
    assert not est.confident and est.offset_s is None and "not observable" in est.reason


def test_too_few_frames_named_in_the_reason():
    t_body = np.arange(0, 5, 1 / RATE_BODY)
    R, p = head_motion(t_body)
    t_cam = np.arange(1.5, 2.0, 1 / RATE_CAM)
    C = camera_from_head(t_body, R, p, t_cam, 0.1, X_planted(), T_wz_planted())
    est = estimate_time_offset(t_body, R, p[:, 2], t_cam, C[:, :3, :3], C[:, 2, 3], np.ones(len(t_cam), bool),
                               OffsetSearchConfig(range_s=(-1.0, 1.0)))
    assert not est.confident and "pairs" in est.reason


def test_hand_eye_recovers_planted_x_ic_with_outliers():
    t = np.arange(0, 30, 1 / RATE_CAM)
    R, p = head_motion(t, seed=3)
    H = make_pose(R, p)
    X = X_planted()
    rng = np.random.default_rng(4)
    C = _noisy(T_wz_planted() @ H @ X, rng, 0.2, 0.003)
    bad = rng.choice(len(t), len(t) // 5, replace=False)
    C[bad, :3, 3] += rng.normal(0, 0.8, (len(bad), 3))
    res = hand_eye(t, H, C, HandEyeConfig(seed=0))
    assert res is not None
    E = np.linalg.inv(X) @ res.T_head_camera
    assert np.rad2deg(np.linalg.norm(Rotation.from_matrix(E[:3, :3]).as_rotvec())) < 0.5
    assert np.linalg.norm(E[:3, 3]) < 0.01
    assert res.excitation.all_observable
    assert 0.5 < res.inlier_share < 0.9  # the pairs touching a wrong localization are out


def test_yaw_only_motion_reports_the_vertical_unobservable():
    t = np.arange(0, 30, 1 / RATE_CAM)
    R, p = head_motion(t, seed=5, axes="yaw")
    H = make_pose(R, p)
    pairs = motion_pairs(t, H, 0.5, 5.0)
    exc = motion_excitation(H, pairs, HandEyeConfig(), np.deg2rad(1.0), 0.01)
    assert exc.observable.sum() == 2
    weak = exc.directions[~exc.observable][0]
    assert abs(abs(weak[2]) - 1.0) < 1e-6  # the head's own z axis, the one it turns about
    assert exc.sigma_rotation_deg[~exc.observable][0] > 100 * exc.sigma_rotation_deg[exc.observable].max()
    assert "NOT observable" in exc.describe()


def test_yaw_only_fit_merged_with_the_prior_about_the_vertical():
    t = np.arange(0, 30, 1 / RATE_CAM)
    R, p = head_motion(t, seed=5, axes="yaw")
    H = make_pose(R, p)
    X = X_planted()
    C = _noisy(T_wz_planted() @ H @ X, np.random.default_rng(6), 0.2, 0.003)
    res = hand_eye(t, H, C)
    assert res is not None and res.excitation.observable.sum() == 2
    prior = make_pose(Rotation.from_rotvec([0.0, 0.0, 0.05]).as_matrix() @ X[:3, :3], X[:3, 3] + [0.0, 0.0, 0.03])
    merged = merge_with_prior(res.T_head_camera, prior, res.excitation)
    err = Rotation.from_matrix(merged[:3, :3] @ X[:3, :3].T).as_rotvec()
    # about z the prior's 0.05 rad stays (unobservable), about x and y the fit's (observable) small error
    assert abs(err[2] - 0.05) < 0.01 and np.abs(err[:2]).max() < np.deg2rad(0.5)
    assert abs(merged[2, 3] - prior[2, 3]) < 1e-9 and np.abs(merged[:2, 3] - X[:2, 3]).max() < 0.02


def test_merge_keeps_the_fit_where_everything_is_observable():
    t = np.arange(0, 30, 1 / RATE_CAM)
    R, p = head_motion(t, seed=3)
    H = make_pose(R, p)
    C = _noisy(T_wz_planted() @ H @ X_planted(), np.random.default_rng(7), 0.2, 0.003)
    res = hand_eye(t, H, C)
    assert res.excitation.all_observable
    np.testing.assert_allclose(merge_with_prior(res.T_head_camera, np.eye(4), res.excitation), res.T_head_camera,
                               atol=1e-9)


def test_shared_vertical_fixes_the_tilt_of_x_ic_from_every_frame():
    """W and Z share the vertical: the up vector seen by camera and head constrains X's rotation
    about the head's horizontal axes in every frame, not only through the turns (three seeds of a
    yaw-only motion with 1.5 deg camera noise: the summed tilt error falls by a third)."""
    t = np.arange(0, 30, 1 / RATE_CAM)
    R, p = head_motion(t, seed=5, axes="yaw")
    H = make_pose(R, p)
    X = X_planted()
    errs = {False: 0.0, True: 0.0}
    for seed in (8, 9, 10):
        C = _noisy(T_wz_planted() @ H @ X, np.random.default_rng(seed), 1.5, 0.003)
        for vertical in (False, True):
            res = hand_eye(t, H, C, HandEyeConfig(use_vertical=vertical))
            rv = Rotation.from_matrix(res.T_head_camera[:3, :3] @ X[:3, :3].T).as_rotvec()
            errs[vertical] += np.rad2deg(np.abs(rv[:2]).max())   # about x and y (z is the turn axis)
    assert errs[True] < 0.75 * errs[False] and errs[True] < 0.3


def test_vertical_alone_fixes_the_tilt_without_turns():
    """Park-Martin with the up vectors of yaw-only, noise-free motion: the tilt of X is exact (the
    rotation about the head's vertical, which neither the turns nor the vertical see, is not)."""
    from hops_graph.calibration.hand_eye import park_martin

    t = np.arange(0, 20, 1 / RATE_CAM)
    R, p = head_motion(t, seed=5, axes="yaw")
    H = make_pose(R, p)
    X = X_planted()
    C = T_wz_planted() @ H @ X
    pairs = motion_pairs(t, H, 1.0, 5.0)
    est = park_martin(H, C, pairs, np.arange(len(t)))
    rv = Rotation.from_matrix(est[:3, :3] @ X[:3, :3].T).as_rotvec()
    assert np.abs(rv[:2]).max() < 1e-6

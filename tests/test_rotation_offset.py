"""The time offset by rotation alignment (issue 12, :mod:`hops_graph.calibration.rotation_offset`):
planted offsets and mounting rotations recovered from synthetic rotation sequences, wrong
localizations ignored, and motions that cannot tell the offset reported as such."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hops_graph.calibration.rotation_offset import RotationAlignmentConfig, align_rotations
from hops_graph.core.geometry import rotation_angle

from test_calibration_motion import RATE_BODY, RATE_CAM, X_planted, T_wz_planted, _noisy, camera_from_head, head_motion

FRAME = 1.0 / RATE_CAM


def _case(offset: float, seed: int = 1, axes: str = "all", duration: float = 20.0, rot_deg: float = 1.0,
          outliers: float = 0.0, smooth_imu_deg: float = 0.0):
    """Head rotations at 60 Hz and camera rotations at 30 Hz offset by ``offset`` s, with white
    camera noise, wrong localizations (any rotation) and a smooth IMU error (0.3 s time scale)."""
    rng = np.random.default_rng(seed)
    t_body = np.arange(0, duration, 1 / RATE_BODY)
    R, p = head_motion(t_body, seed=seed, axes=axes)
    t_cam = np.arange(1.2, duration - 1.2, 1 / RATE_CAM)
    T = _noisy(camera_from_head(t_body, R, p, t_cam, offset, X_planted(), T_wz_planted()), rng, rot_deg, 0.0)
    bad = rng.random(len(t_cam)) < outliers
    T[bad, :3, :3] = Rotation.random(int(bad.sum()), random_state=seed).as_matrix()
    if smooth_imu_deg > 0:
        k = np.exp(-0.5 * (np.arange(-60, 61) / (0.3 * RATE_BODY)) ** 2)
        w = np.stack([np.convolve(rng.standard_normal(len(t_body)), k, "same") for _ in range(3)], 1)
        w *= np.deg2rad(smooth_imu_deg) / w.std()
        R = R @ Rotation.from_rotvec(w).as_matrix()
    return t_body, R, t_cam, T[:, :3, :3], np.ones(len(t_cam), bool)


@pytest.mark.parametrize("offset", [-0.83, -0.1234, 0.0, 0.237, 0.71])
def test_planted_offset_and_mounting_rotation_recovered(offset):
    t_body, R, t_cam, Rc, us = _case(offset)
    a = align_rotations(t_body, R, t_cam, Rc, us)
    assert a.confident and not a.reason
    assert abs(a.offset_s - offset) < 0.1 * FRAME
    assert np.rad2deg(rotation_angle(a.R_head_camera @ X_planted()[:3, :3].T)) < 0.5
    assert 0 < a.sigma_s < 0.25 * FRAME and a.frame_s == pytest.approx(FRAME)
    assert abs(a.offset_s - offset) < 5 * a.sigma_s + 1e-3


def test_wrong_localizations_do_not_pull_the_offset():
    t_body, R, t_cam, Rc, us = _case(0.4, seed=3, outliers=0.35)
    a = align_rotations(t_body, R, t_cam, Rc, us)
    assert a.confident and abs(a.offset_s - 0.4) < 0.2 * FRAME
    assert a.n_inlier_pairs < 0.6 * a.n_pairs          # about (1 - 0.35)^2 of the pairs have two good frames


def test_smooth_imu_error_widens_the_sigma_but_the_offset_holds():
    clean = align_rotations(*_case(-0.3, seed=4))
    noisy = align_rotations(*_case(-0.3, seed=4, smooth_imu_deg=2.0, rot_deg=2.0))
    assert noisy.sigma_s > clean.sigma_s
    assert abs(noisy.offset_s + 0.3) < 0.5 * FRAME


def test_no_rotation_is_not_confident():
    t_body = np.arange(0, 20, 1 / RATE_BODY)
    t_cam = np.arange(1.2, 18.8, 1 / RATE_CAM)
    rng = np.random.default_rng(0)
    R = np.repeat(np.eye(3)[None], len(t_body), 0)
    Rc = Rotation.from_rotvec(rng.normal(0, np.deg2rad(0.5), (len(t_cam), 3))).as_matrix()
    a = align_rotations(t_body, R, t_cam, Rc, np.ones(len(t_cam), bool))
    assert not a.confident and a.reason


def test_too_few_pairs_say_so():
    t_body, R, t_cam, Rc, us = _case(0.1)
    us = np.zeros(len(t_cam), bool)
    us[:20] = True
    a = align_rotations(t_body, R, t_cam, Rc, us)
    assert a.offset_s is None and not a.confident and "pairs" in a.reason


def test_offset_outside_the_range_is_at_the_edge():
    t_body, R, t_cam, Rc, us = _case(0.8, duration=24.0)
    a = align_rotations(t_body, R, t_cam, Rc, us, RotationAlignmentConfig(range_s=(-0.5, 0.5)))
    assert not a.confident and "edge" in a.reason

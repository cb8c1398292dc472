"""Step 2 (supp. 7.2): XY registration X^WZ with the time-offset grid search, and X^IC.

Synthetic data throughout (seeded): a smooth random curved walk (a sum of slow sinusoids, so the
truth can be sampled at any time), 60 Hz body, 30 Hz camera, 30 % of the localizations metres off.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hops_graph import config as cfgmod
from hops_graph.reference import registration as reg
from hops_graph.reference.camera_mount import estimate_head_camera, select_closest_frames
from hops_graph.reference.ransac_xy import fit_rigid_2d, ransac_rigid_2d
from hops_graph.reference.registration_config import PRESETS
from hops_graph.reference.time_offset import offset_grid, register_imu_to_world
from hops_graph.core.capture import BodyStream, Calibration, CameraStream, Capture, Meta
from hops_graph.errors import ConfigError, SolverError
from hops_graph.core.geometry import (chordal_mean_rotation, interpolate_poses, invert_pose, make_pose, rot_z,
                                      rotation_angle)

BODY_HZ, CAM_HZ = 60.0, 30.0
YAW_TRUE, T_TRUE = 0.7, np.array([3.2, -1.5, 0.0])
X_WZ_TRUE = make_pose(rot_z(YAW_TRUE), T_TRUE)
# camera 9 cm in front of the head joint, 7 cm above, looking forward (OpenCV: z forward, y down)
X_IC_TRUE = make_pose(Rotation.from_euler("zyx", [-90, 0, -95], degrees=True).as_matrix()
                      @ np.eye(3), [0.09, 0.01, 0.07])


class Walk:
    """A smooth random curved walk in W: XY a sum of slow sinusoids, heading along the velocity."""

    def __init__(self, seed: int, n: int = 6, amp: float = 3.0):
        rng = np.random.default_rng(seed)
        self.f = rng.uniform(0.01, 0.08, (2, n))
        self.a = amp * rng.uniform(0.5, 1.0, (2, n)) / np.arange(1, n + 1)
        self.ph = rng.uniform(0, 2 * np.pi, (2, n))

    def xy(self, t):
        t = np.asarray(t, float)[..., None]
        return np.stack([(self.a[i] * np.sin(2 * np.pi * self.f[i] * t + self.ph[i])).sum(-1)
                         for i in range(2)], -1)

    def vel(self, t):
        t = np.asarray(t, float)[..., None]
        return np.stack([(self.a[i] * 2 * np.pi * self.f[i] * np.cos(2 * np.pi * self.f[i] * t + self.ph[i])).sum(-1)
                         for i in range(2)], -1)

    def root_pose(self, t):
        """T_world_root (N,4,4): pelvis at 0.95 m, facing along the velocity, swaying a little."""
        t = np.asarray(t, float)
        v = self.vel(t)
        yaw = np.arctan2(v[:, 1], v[:, 0]) + 0.15 * np.sin(2 * np.pi * 0.3 * t)
        R = Rotation.from_euler("zyx", np.column_stack([yaw, 0.05 * np.sin(2 * np.pi * 0.9 * t),
                                                        0.03 * np.cos(2 * np.pi * 0.9 * t)])).as_matrix()
        return make_pose(R, np.column_stack([self.xy(t), 0.95 + 0.02 * np.sin(2 * np.pi * 1.8 * t)]))

    @staticmethod
    def head_local_rotvec(t):
        """The head's rotation relative to the pelvis: nodding and turning (N,3) rad."""
        t = np.asarray(t, float)
        return Rotation.from_euler("zyx", np.column_stack([0.3 * np.sin(2 * np.pi * 0.21 * t),
                                                           0.25 * np.sin(2 * np.pi * 0.13 * t), 0 * t])).as_rotvec()


HEAD_OFFSET = np.array([0.0, 0.0, 0.65])


def _xy_problem(seed, duration_s=60.0, offset_s=0.3417, outlier_frac=0.3, sigma_m=0.03):
    """IMU head XY in Z (60 Hz) and camera XY in W (30 Hz) with outliers; returns a dict."""
    w = Walk(seed)
    rng = np.random.default_rng(seed + 100)
    t_body = np.arange(0.0, duration_s, 1 / BODY_HZ)
    p_world = w.xy(t_body)
    p_imu = (p_world - T_TRUE[:2]) @ rot_z(YAW_TRUE)[:2, :2]          # R^T (p - t)
    t_cam = np.arange(0.0, duration_s - 1.5, 1 / CAM_HZ) + 0.01
    cam = w.xy(t_cam + offset_s) + sigma_m * rng.standard_normal((len(t_cam), 2))
    out = rng.random(len(t_cam)) < outlier_frac
    ang = rng.uniform(0, 2 * np.pi, out.sum())
    r = rng.uniform(1.5, 5.0, out.sum())
    cam[out] += np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    return dict(t_body=t_body, p_imu=p_imu, p_world=p_world, t_cam=t_cam, cam=cam, out=out,
                offset=offset_s)


def _capture(seed=0, duration_s=40.0, offset_s=0.2, outlier_frac=0.3, sigma_m=0.02,
             sigma_rot_deg=0.5, calib=None, confidence=0.9, X_wz=X_WZ_TRUE):
    """A capture-like input: a 4-joint body in Z (60 Hz) and head-camera localizations in W."""
    w = Walk(seed)
    rng = np.random.default_rng(seed + 200)
    t_body = np.arange(0.0, duration_s, 1 / BODY_HZ)
    names = ("pelvis", "head", "left_wrist", "right_wrist")
    parents = np.array([-1, 0, 0, 0])
    offsets = np.array([[0, 0, 0], HEAD_OFFSET, [0.1, 0.3, 0.1], [0.1, -0.3, 0.1]], float)
    T_imu_root = invert_pose(X_wz) @ w.root_pose(t_body)
    rv = np.zeros((len(t_body), 4, 3))
    rv[:, 0] = Rotation.from_matrix(T_imu_root[:, :3, :3]).as_rotvec()
    rv[:, 1] = Walk.head_local_rotvec(t_body)
    body = BodyStream(t_body, names, parents, offsets, rv, T_imu_root[:, :3, 3])
    t_cam = np.arange(0.5, duration_s - 1.5, 1 / CAM_HZ)
    tb = t_cam + offset_s
    T_world_head = w.root_pose(tb) @ make_pose(Rotation.from_rotvec(Walk.head_local_rotvec(tb)).as_matrix(),
                                               HEAD_OFFSET)
    T_wc = T_world_head @ X_IC_TRUE
    noise = make_pose(Rotation.from_rotvec(np.radians(sigma_rot_deg) * rng.standard_normal((len(t_cam), 3))).as_matrix(),
                      sigma_m * rng.standard_normal((len(t_cam), 3)))
    T_wc = T_wc @ noise
    out = rng.random(len(t_cam)) < outlier_frac
    ang = rng.uniform(0, 2 * np.pi, out.sum())
    T_wc[out, 0, 3] += 3.0 * np.cos(ang)
    T_wc[out, 1, 3] += 3.0 * np.sin(ang)
    conf = np.full(len(t_cam), float(confidence))
    cap = Capture(Meta("synthetic", {"root": "pelvis", "head": "head", "left_hand": "left_wrist",
                                     "right_hand": "right_wrist"}),
                  body, CameraStream(t_cam, T_wc, conf), [], {}, calib=calib or Calibration())
    return cap, T_world_head


def _pose_errors(T_est, T_true):
    """Rotation error (deg) and translation error (m)."""
    d = invert_pose(T_true) @ T_est
    return float(np.degrees(rotation_angle(d[:3, :3]))), float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]))


# ----------------------------------------------------------------------------- fit_rigid_2d
def test_fit_rigid_2d_exact_on_noiseless_data():
    rng = np.random.default_rng(1)
    src = rng.uniform(-5, 5, (50, 2))
    yaw, t = -2.4, np.array([10.0, -3.0])
    dst = src @ rot_z(yaw)[:2, :2].T + t
    m = fit_rigid_2d(src, dst)
    assert abs(m.yaw - yaw) < 1e-12 and np.allclose(m.translation, t, atol=1e-12)
    assert np.allclose(m.apply(src), dst, atol=1e-12)
    # zero weights ignore corrupted pairs exactly
    bad = dst.copy()
    bad[:10] += 7.0
    w = np.r_[np.zeros(10), np.ones(40)]
    m = fit_rigid_2d(src, bad, w)
    assert abs(m.yaw - yaw) < 1e-12 and np.allclose(m.translation, t, atol=1e-12)
    assert np.allclose(m.as_pose(0.25), make_pose(rot_z(yaw), [10.0, -3.0, 0.25]), atol=1e-12)


def test_fit_rigid_2d_returns_the_best_proper_rotation_for_mirrored_data():
    rng = np.random.default_rng(2)
    src = rng.normal(size=(30, 2))
    dst = src * np.array([1.0, -1.0])                      # a reflection: no rotation fits exactly
    m = fit_rigid_2d(src, dst)
    assert np.isclose(np.linalg.det(m.rotation), 1.0)

    def cost(yaw):                                            # (G,) for yaws (G,)
        R = rot_z(np.atleast_1d(yaw))[:, :2, :2]
        c = src - src.mean(0)
        return ((np.einsum("gij,kj->gki", R, c) - (dst - dst.mean(0))) ** 2).sum(axis=(1, 2))

    grid = np.linspace(-np.pi, np.pi, 20001)
    assert cost(m.yaw)[0] <= cost(grid).min() + 1e-9


def test_fit_rigid_2d_degenerate_input_raises():
    with pytest.raises(SolverError, match="at least 2"):
        fit_rigid_2d(np.zeros((1, 2)), np.zeros((1, 2)))
    with pytest.raises(SolverError, match="one place"):
        fit_rigid_2d(np.ones((5, 2)), np.ones((5, 2)))


# ----------------------------------------------------------------------------- RANSAC
def test_ransac_recovers_planted_transform_with_30_percent_outliers():
    rng = np.random.default_rng(3)
    src = rng.uniform(-6, 6, (800, 2))
    dst = src @ rot_z(YAW_TRUE)[:2, :2].T + T_TRUE[:2] + 0.02 * rng.standard_normal((800, 2))
    out = rng.random(800) < 0.3
    dst[out] += rng.uniform(2, 6, (out.sum(), 1)) * np.array([[np.cos(1.0), np.sin(1.0)]])
    r = ransac_rigid_2d(src, dst, threshold_m=0.2, iterations=64, seed=5, min_inliers=10)
    assert abs(np.degrees(r.yaw - YAW_TRUE)) < 0.5
    assert np.linalg.norm(r.translation - T_TRUE[:2]) < 0.02
    assert not r.inliers[out].any() and r.inliers[~out].mean() > 0.999
    assert 0.015 < r.rms_m < 0.04
    again = ransac_rigid_2d(src, dst, threshold_m=0.2, iterations=64, seed=5, min_inliers=10)
    assert again.yaw == r.yaw and np.array_equal(again.inliers, r.inliers)


def test_ransac_too_few_inliers_raises():
    rng = np.random.default_rng(4)
    with pytest.raises(SolverError, match="inliers"):
        ransac_rigid_2d(rng.normal(size=(30, 2)) * 5, rng.normal(size=(30, 2)) * 5,
                            threshold_m=0.01, min_inliers=20)


# ----------------------------------------------------------------------------- offset search
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_register_imu_to_world_recovers_transform_and_time_offset(seed):
    p = _xy_problem(seed)
    offsets = offset_grid((-1.0, 1.0), 1 / BODY_HZ)
    r = register_imu_to_world(p["t_body"], p["p_imu"], p["t_cam"], p["cam"],
                                  np.ones(len(p["t_cam"]), bool), offsets, threshold_m=0.3, seed=seed)
    assert abs(r.time_offset_s - p["offset"]) <= 1 / BODY_HZ
    assert abs(np.degrees(r.yaw - YAW_TRUE)) < 0.5
    assert np.linalg.norm(r.translation_xy - T_TRUE[:2]) < 0.02
    assert np.allclose(r.T_world_imu[:3, :3], rot_z(r.yaw)) and r.T_world_imu[2, 3] == 0.0
    assert not r.inliers[p["out"]].any()
    assert r.inliers[~p["out"] & r.used].all()
    assert r.offset_inliers.shape == offsets.shape and r.offset_inliers[r.best_index] == r.n_inliers
    # the inlier count is flat near the truth on a slow walk; the RMS tie-break has one clear dip
    assert r.n_inliers == r.offset_inliers.max()
    far = np.abs(offsets - p["offset"]) > 0.3
    assert (r.offset_rms_m[far] > 1.5 * r.rms_m).all()


def test_offset_search_on_a_long_grid():
    """A few hundred offsets x a few thousand localizations finds the offset exactly (its speed,
    about 0.6 s unloaded, is a benchmark's business: tools/, not a timed unit test)."""
    w = Walk(5)
    t_body = np.arange(0.0, 110.0, 1 / BODY_HZ)
    t_cam = np.arange(3.0, 103.0, 1 / CAM_HZ)
    cam = w.xy(t_cam + 0.2) + 0.03 * np.random.default_rng(0).standard_normal((len(t_cam), 2))
    offsets = offset_grid((-2.5, 2.5), 1 / BODY_HZ)
    assert len(offsets) == 301 and len(t_cam) == 3000
    r = register_imu_to_world(t_body, w.xy(t_body), t_cam, cam, np.ones(len(t_cam), bool), offsets)
    assert abs(r.time_offset_s - 0.2) < 1e-9


def _drift(t, seed, total_m):
    """IMU position drift: a doubly integrated random process, |drift(T)| = total_m."""
    rng = np.random.default_rng(seed + 7)
    dt = t[1] - t[0]
    bias = np.cumsum(rng.standard_normal((len(t), 2)), axis=0) * np.sqrt(dt) + 3 * rng.standard_normal(2)
    d = np.cumsum(bias, axis=0) * dt
    return d * total_m / np.linalg.norm(d[-1])


def test_window_beats_global_fit_under_drift():
    """2 m of drift over 5 minutes: the first-60-s window keeps the offset and the start sharp."""
    seed, duration = 1, 300.0
    w = Walk(seed, amp=4.0)
    rng = np.random.default_rng(seed + 100)
    t_body = np.arange(0.0, duration, 1 / BODY_HZ)
    p_world = w.xy(t_body)
    p_imu = (p_world + _drift(t_body, seed, 2.0) - T_TRUE[:2]) @ rot_z(YAW_TRUE)[:2, :2]
    t_cam = np.arange(0.0, duration - 1.5, 1 / CAM_HZ) + 0.01
    cam = w.xy(t_cam + 0.3417) + 0.03 * rng.standard_normal((len(t_cam), 2))
    offsets = offset_grid((-1.0, 1.0), 1 / BODY_HZ)
    results = {}
    for window in (60.0, None):
        r = register_imu_to_world(t_body, p_imu, t_cam, cam, np.ones(len(t_cam), bool), offsets,
                                      threshold_m=0.3, window_s=window)
        est = p_imu @ r.T_world_imu[:2, :2].T + r.T_world_imu[:2, 3]
        err = np.linalg.norm(est - p_world, axis=1)
        results[window] = (abs(r.time_offset_s - 0.3417), np.sqrt((err[t_body < 60] ** 2).mean()))
    assert results[60.0][0] <= 1.5 / BODY_HZ
    assert results[60.0][1] < 0.1 and results[60.0][1] < 0.5 * results[None][1]


def test_offset_grid_holds_zero_and_the_ends():
    g = offset_grid((-1.0, 1.0), 1 / 60)
    assert len(g) == 121 and np.isclose(g[0], -1.0) and np.isclose(g[-1], 1.0) and 0.0 in g
    g = offset_grid((0.31, 0.5), 0.05)
    assert np.allclose(g, [0.31, 0.36, 0.41, 0.46])


def test_too_few_localizations_on_the_body_clock_raises():
    p = _xy_problem(0, duration_s=10.0)
    with pytest.raises(SolverError, match="registration needs at least 10"):
        register_imu_to_world(p["t_body"], p["p_imu"], p["t_cam"], p["cam"],
                                  np.ones(len(p["t_cam"]), bool), [-20.0, 20.0])


# ----------------------------------------------------------------------------- rotations, X^IC
@pytest.mark.parametrize("seed", range(5))
def test_chordal_mean_matches_scipy_mean_on_tight_clusters(seed):
    rng = np.random.default_rng(seed)
    centre = Rotation.random(random_state=seed)
    Rs = centre * Rotation.from_rotvec(0.01 * rng.standard_normal((40, 3)))
    mine = chordal_mean_rotation(Rs.as_matrix())
    theirs = Rs.mean().as_matrix()
    assert rotation_angle(mine.T @ theirs) < 1e-6
    w = rng.uniform(0.1, 2.0, 40)
    mine = chordal_mean_rotation(Rs.as_matrix(), w)
    assert rotation_angle(mine.T @ Rs.mean(weights=w).as_matrix()) < 1e-6
    assert np.isclose(np.linalg.det(mine), 1.0) and np.allclose(mine.T @ mine, np.eye(3), atol=1e-12)


def test_chordal_mean_exact_cases():
    R = Rotation.from_rotvec([0.3, -1.2, 2.0])
    a = Rotation.from_rotvec([0.0, 0.0, 0.4])
    pair = np.stack([(R * a).as_matrix(), (R * a.inv()).as_matrix()])
    assert np.allclose(chordal_mean_rotation(pair), R.as_matrix(), atol=1e-12)
    assert np.allclose(chordal_mean_rotation(R.as_matrix()[None]), R.as_matrix(), atol=1e-12)


def _head_camera_problem(seed, n=3000, sigma_m=0.01, sigma_rot_deg=1.0):
    rng = np.random.default_rng(seed)
    w = Walk(seed)
    t = np.arange(n) / CAM_HZ
    T_world_head = w.root_pose(t) @ make_pose(Rotation.from_rotvec(Walk.head_local_rotvec(t)).as_matrix(), HEAD_OFFSET)
    noise = make_pose(Rotation.from_rotvec(np.radians(sigma_rot_deg) * rng.standard_normal((n, 3))).as_matrix(),
                      sigma_m * rng.standard_normal((n, 3)))
    T_wc = T_world_head @ X_IC_TRUE @ noise
    ok = rng.random(n) > 0.1
    T_wc[~ok] = np.nan
    return T_world_head, T_wc, ok


def test_estimate_head_camera_from_noisy_data():
    T_world_head, T_wc, ok = _head_camera_problem(0)
    # the paper's rule, K = 5 closest frames: rotation unbiased, lever arm shortened by the selection
    X5 = estimate_head_camera(T_world_head, T_wc, ok, k=5)
    rot5, tr5 = _pose_errors(X5, X_IC_TRUE)
    assert rot5 < 1.5 and tr5 < 0.05
    assert np.linalg.norm(X5[:3, 3]) < np.linalg.norm(X_IC_TRUE[:3, 3])
    sel = select_closest_frames(T_world_head, T_wc, ok, k=5)
    d = np.linalg.norm(T_wc[:, :3, 3] - T_world_head[:, :3, 3], axis=1)
    assert ok[sel].all() and np.allclose(np.sort(d[ok])[:5], d[sel])
    # every frame (k=None): unbiased
    Xall = estimate_head_camera(T_world_head, T_wc, ok, k=None)
    rot, tr = _pose_errors(Xall, X_IC_TRUE)
    assert rot < 0.1 and tr < 0.002
    # noiseless: exact from any frame
    T_exact = T_world_head @ X_IC_TRUE
    X = estimate_head_camera(T_world_head, T_exact, np.ones(len(T_exact), bool), k=5)
    assert np.allclose(X, X_IC_TRUE, atol=1e-9)


def test_interpolate_poses_hits_samples_and_is_nan_outside():
    T_world_head, _, _ = _head_camera_problem(1, n=50)
    t = np.arange(50) / CAM_HZ
    P = interpolate_poses(t, T_world_head, np.r_[t[[3, 10]], -1.0, 99.0], outside="nan")
    assert np.allclose(P[:2], T_world_head[[3, 10]], atol=1e-12)
    assert np.isnan(P[2:]).all()


# ----------------------------------------------------------------------------- register()
@pytest.mark.parametrize("seed", [0, 1, 3])
def test_register_capture_recovers_all_three(seed):
    """The "accurate" preset (lever-arm time sync, X^IC over every inlier frame)."""
    cap, _ = _capture(seed=seed, offset_s=0.2)
    res = reg.register(cap, PRESETS["accurate"])
    assert res.estimated == ("T_world_imu", "T_head_camera", "camera_time_offset")
    assert abs(res.camera_time_offset_s - 0.2) <= 1 / BODY_HZ
    rot, tr = _pose_errors(res.T_world_imu, X_WZ_TRUE)
    assert rot < 0.5 and tr < 0.02
    rot, tr = _pose_errors(res.T_head_camera, X_IC_TRUE)
    assert rot < 0.2 and tr < 0.005
    assert res.coarse is not None and res.lever_arm_sync is not None
    assert res.lever_arm_sync.offset_std_s < 1 / BODY_HZ
    assert res.xy.n_inliers > 0.6 * res.gated.sum()
    assert isinstance(res.calibration(), Calibration)


def test_paper_flow_offset_is_biased_by_the_lever_arm():
    """Supp. 7.2 as written: the camera, 9 cm ahead of the head joint, makes the head look late
    by about lever / speed (0.1 m at 0.8 m/s); X^IC from the K=5 closest frames then loses most
    of the lever arm. X^WZ itself stays close. This pins the measured behaviour of the reference."""
    cap, _ = _capture(seed=0, offset_s=0.2)
    res = reg.register(cap)                                   # the "paper" defaults
    bias = res.camera_time_offset_s - 0.2
    assert 2 / BODY_HZ <= bias <= 0.2
    rot, tr = _pose_errors(res.T_world_imu, X_WZ_TRUE)
    assert rot < 0.5 and tr < 0.03
    assert len(res.head_camera_frames) == 5 and res.lever_arm_sync is None
    assert np.linalg.norm(res.T_head_camera[:3, 3]) < 0.5 * np.linalg.norm(X_IC_TRUE[:3, 3])


def test_register_without_gated_localization_raises():
    cap, _ = _capture(confidence=0.3)
    with pytest.raises(SolverError, match=r"no camera localization has confidence >= 0\.5 in "
                                          r"camera\.npz; registration needs at least 10"):
        reg.register(cap)
    cap.camera.confidence[:5] = 0.7
    with pytest.raises(SolverError, match="only 5 camera localizations"):
        reg.register(cap)


def test_register_uses_given_calibration_as_is():
    X_wz = X_WZ_TRUE @ make_pose(rot_z(0.01), [0.03, -0.02, 0.05])   # deliberately not the truth
    X_ic = X_IC_TRUE @ make_pose(rot_z(0.02), [0.01, 0.0, 0.0])
    cap, _ = _capture(calib=Calibration(X_ic.copy(), X_wz.copy(), 0.25), offset_s=0.2)
    res = reg.register(cap)
    assert res.estimated == ()
    assert np.array_equal(res.T_world_imu, X_wz) and np.array_equal(res.T_head_camera, X_ic)
    assert res.camera_time_offset_s == 0.25 and res.head_camera_frames is None
    # X^IC and the offset given: X^WZ estimated against head positions, given values untouched
    cap, _ = _capture(calib=Calibration(X_IC_TRUE.copy(), None, 0.2), offset_s=0.2)
    res = reg.register(cap, reg.RegistrationConfig(z_mode="median"))
    assert res.estimated == ("T_world_imu",)
    assert np.array_equal(res.T_head_camera, X_IC_TRUE) and res.camera_time_offset_s == 0.2
    rot, tr = _pose_errors(res.T_world_imu, X_WZ_TRUE)
    assert rot < 0.5 and tr < 0.02
    assert abs(res.T_world_imu[2, 3]) < 0.01
    # a floor-height difference between Z and W: "median" finds it when X^IC is known
    X_high = X_WZ_TRUE @ make_pose(np.eye(3), [0.0, 0.0, 0.3])
    cap, _ = _capture(calib=Calibration(X_IC_TRUE.copy(), None, 0.2), offset_s=0.2, X_wz=X_high)
    res = reg.register(cap, reg.RegistrationConfig(z_mode="median"))
    assert abs(res.T_world_imu[2, 3] - 0.3) < 0.01
    # X^WZ given: the offset is searched with it fixed, X^IC estimated
    cap, _ = _capture(calib=Calibration(None, X_WZ_TRUE.copy(), None), offset_s=0.2)
    res = reg.register(cap, PRESETS["accurate"])
    assert res.estimated == ("T_head_camera", "camera_time_offset")
    assert np.array_equal(res.T_world_imu, X_WZ_TRUE)
    assert abs(res.camera_time_offset_s - 0.2) <= 1 / BODY_HZ


def test_config_checks_and_resolves_through_the_config_module():
    with pytest.raises(ConfigError, match="threshold_m"):
        reg.RegistrationConfig(threshold_m=0.0)
    with pytest.raises(ConfigError, match="offset_range_s"):
        reg.RegistrationConfig(offset_range_s=(1.0, -1.0))
    cfg = cfgmod.resolve(reg.RegistrationConfig(), None,
                         ["window_s=none", "offset_range_s=-2,2", "score=msac", "k=none"])
    assert cfg.window_s is None and cfg.offset_range_s == (-2.0, 2.0) and cfg.score == "msac" and cfg.k is None

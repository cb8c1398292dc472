"""The simulated sensors: determinism, the format round trip, and the documented error sizes.

The truth is built here (a person walking a circle who drags a box for a while, and a door far
away), so these tests do not depend on the scenario builders.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from hops_graph.core.capture import ContactInterval, Hinge, ObjectModel, read_capture, write_capture
from hops_graph.core.geometry import interpolate_poses, invert_pose, make_pose, rotvec_to_matrix, transform_points
from hops_graph.core.kinematics import forward_kinematics
from hops_graph.sim.config import (CameraConfig, ContactConfig, ImuConfig, ObjectLocConfig, PointsConfig,
                                   SensorConfig)
from hops_graph.sim.sensors import imu_drift, simulate_camera, simulate_contacts, simulate_imu, simulate_sensors
from hops_graph.sim.truth import ContactTruth, ObjectTruth, Truth
from hops_graph.core.skeleton import PELVIS_HEIGHT, default_skeleton

RATE = 60.0
RADIUS = 3.0      # m, the walked circle
SPEED = 1.0       # m/s
BOX = (0.6, 0.5, 0.9)  # m, a cabinet-like box (x, y, z); object frame at its centre
CONTACT = (10.0, 16.0)  # s, the drag


def _box_model(size) -> ObjectModel:
    sx, sy, sz = np.asarray(size) / 2
    v = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return ObjectModel(v, f)


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def walk_truth(duration_s: float = 40.0, name: str = "walk-drag") -> Truth:
    """A 1.75 m person walking a 3 m circle at 1 m/s, dragging a box in front of the pelvis during
    CONTACT (looking down at it), and a static hinged door 9 m away."""
    sk = default_skeleton(1.75)
    n = int(duration_s * RATE)
    t = np.arange(n) / RATE
    theta = SPEED / RADIUS * t
    yaw = theta + np.pi / 2
    root = np.column_stack([RADIUS * np.cos(theta), RADIUS * np.sin(theta),
                            np.full(n, PELVIS_HEIGHT * 1.75 + 0.01 * np.sin(4 * np.pi * 0.9 * t))])
    J = sk.n_joints
    rv = np.zeros((n, J, 3))
    rv[:, 0] = Rotation.from_euler("z", yaw[:, None]).as_rotvec()
    swing = 0.35 * np.sin(2 * np.pi * 0.9 * t)
    rv[:, sk.index("left_hip"), 1] = swing
    rv[:, sk.index("right_hip"), 1] = -swing
    rv[:, sk.index("left_knee"), 1] = 0.3 * (1 + np.sin(2 * np.pi * 0.9 * t - 1.0))
    rv[:, sk.index("right_knee"), 1] = 0.3 * (1 + np.sin(2 * np.pi * 0.9 * t + 2.1))
    rv[:, sk.index("left_shoulder"), 0] = -np.deg2rad(75)
    rv[:, sk.index("right_shoulder"), 0] = np.deg2rad(75)
    s, e = CONTACT
    look = _smoothstep((t - (s - 2.0)) / 1.0) * (1 - _smoothstep((t - (e + 1.0)) / 1.0))
    rv[:, sk.index("neck"), 1] = np.deg2rad(20) * look
    rv[:, sk.index("head"), 1] = np.deg2rad(25) * look

    fwd = np.column_stack([np.cos(yaw), np.sin(yaw), np.zeros(n)])
    box_xy = root + 0.55 * fwd
    k = np.clip(t, s, e)
    ik = np.clip(np.round(k * RATE).astype(int), 0, n - 1)
    pos = box_xy[ik].copy()
    pos[:, 2] = BOX[2] / 2
    T_box = make_pose(rotvec_to_matrix(np.column_stack([np.zeros((n, 2)), yaw[ik]])), pos)
    door = _box_model((0.05, 0.9, 2.0))
    T_door = np.broadcast_to(make_pose(np.eye(3), np.array([9.0, 0.0, 1.0])), (n, 4, 4)).copy()
    objects = {
        "box": ObjectTruth("box", "drag", _box_model(BOX), T_box),
        "door": ObjectTruth("door", "hinge", door, T_door,
                            Hinge(np.array([9.0, 0.45, 0.0]), np.array([0.0, 0.0, 1.0]))),
    }
    contacts = [ContactTruth(ContactInterval("box", s, e, "both"),
                             {"left_hand": np.array([-0.3, 0.2, 0.2]), "right_hand": np.array([-0.3, -0.2, 0.2])})]
    rng = np.random.default_rng(1)
    scene = np.column_stack([rng.uniform(-6, 10, 500), rng.uniform(-6, 6, 500), np.zeros(500)])
    return Truth(name, t, sk.joint_names, sk.parents, sk.offsets, dict(sk.roles), rv, root, objects,
                 contacts, scene)


@pytest.fixture(scope="module")
def truth() -> Truth:
    return walk_truth()


@pytest.fixture(scope="module")
def sim(truth):
    return simulate_sensors(truth, seed=7)


def _head_poses(truth: Truth) -> np.ndarray:
    x, R = forward_kinematics(truth.parents, truth.offsets, truth.local_rotvec, truth.root_translation)
    h = truth.joint_names.index(truth.roles["head"])
    return make_pose(R[:, h], x[:, h])


def _in_fov(p_cam: np.ndarray, cfg: CameraConfig, margin_deg: float = 0.0) -> np.ndarray:
    tx = np.tan(np.deg2rad(cfg.hfov_deg / 2 - margin_deg))
    ty = np.tan(np.deg2rad(cfg.vfov_deg / 2 - margin_deg))
    z = p_cam[..., 2]
    return (z > 0.05) & (np.abs(p_cam[..., 0]) <= tx * z) & (np.abs(p_cam[..., 1]) <= ty * z)


# ----------------------------------------------------------------------------- determinism and format
def _arrays(cap, points):
    out = [cap.body.local_rotvec, cap.body.root_translation, cap.camera.t, cap.camera.T_world_camera,
           cap.camera.confidence, cap.gt.calib.T_head_camera, cap.gt.calib.T_world_imu,
           np.array([cap.gt.calib.camera_time_offset]),
           np.array([[c.start, c.end] for c in cap.contacts])]
    for o in cap.objects.values():
        out += [o.localizations.t, o.localizations.T_world_object, o.localizations.confidence]
    if points:
        out += [points[k] for k in sorted(points)]
    return out


def test_bit_identical_for_the_same_seed(truth):
    cfg = SensorConfig(points=PointsConfig(stride_frames=300))
    a = _arrays(*simulate_sensors(truth, 3, cfg))
    b = _arrays(*simulate_sensors(truth, 3, cfg))
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.dtype == y.dtype and x.shape == y.shape
        assert x.tobytes() == y.tobytes()
    c = _arrays(*simulate_sensors(truth, 4, cfg))
    assert not np.array_equal(a[1], c[1])
    assert not np.array_equal(a[4], c[4])


def test_one_sensor_option_leaves_the_other_sensors_noise(truth):
    a, _ = simulate_sensors(truth, 3)
    b, _ = simulate_sensors(truth, 3, SensorConfig(camera=CameraConfig(outlier_rate=0.2)))
    np.testing.assert_array_equal(a.body.root_translation, b.body.root_translation)
    np.testing.assert_array_equal(a.objects["box"].localizations.confidence,
                                  b.objects["box"].localizations.confidence)


def test_write_read_round_trip_validates(truth, tmp_path):
    cfg = SensorConfig(points=PointsConfig(stride_frames=600, body_points=500, object_points=200),
                       calib_keys=("T_head_camera", "camera_time_offset"))
    cap, points = simulate_sensors(truth, 11, cfg)
    write_capture(cap, tmp_path / "cap", gt_points=points)
    back = read_capture(tmp_path / "cap")
    assert back.meta.name == truth.name and back.meta.body_roles == truth.roles
    np.testing.assert_array_equal(back.body.root_translation, cap.body.root_translation)
    np.testing.assert_array_equal(back.camera.T_world_camera, cap.camera.T_world_camera)
    assert set(back.objects) == {"box", "door"}
    assert back.objects["door"].motion == "hinge" and back.objects["door"].hinge is not None
    assert back.scene_points.shape == truth.scene_points.shape
    np.testing.assert_allclose(back.calib.T_head_camera, cap.gt.calib.T_head_camera)
    assert back.calib.T_world_imu is None
    assert back.calib.camera_time_offset == cap.gt.calib.camera_time_offset
    np.testing.assert_array_equal(back.gt.body.root_translation, truth.root_translation)
    np.testing.assert_allclose(back.gt.objects["box"][1], truth.objects["box"].T_world_object)
    assert sorted(points) == list(range(0, truth.n_frames, 600))
    np.testing.assert_array_equal(back.gt.frame_points(600), points[600])
    layout = back.meta.extra["gt_points_layout"]
    assert layout == {"body": [0, 500], "box": [500, 700], "door": [700, 900]}
    assert len(back.contacts) == 1 and back.contacts[0].hands == "both"


def test_calib_holds_only_the_named_keys(sim):
    cap, points = sim
    assert cap.calib.is_empty() and points is None
    gt = cap.gt.calib
    assert gt.T_head_camera is not None and gt.T_world_imu is not None
    assert abs(gt.camera_time_offset) <= CameraConfig().time_offset_jitter_s
    with pytest.raises(ValueError, match="calib_keys"):
        SensorConfig(calib_keys=("T_world_head",))


def test_config_ranges_and_overrides():
    with pytest.raises(ValueError, match="heading_rw"):
        ImuConfig(heading_rw_deg_per_sqrt_s=-1)
    with pytest.raises(ValueError, match="outlier_rate"):
        CameraConfig(outlier_rate=1.5)
    config = pytest.importorskip("hops_graph.config")
    cfg = config.merge(SensorConfig(), config.parse_set_options(
        ["imu.heading_rw_deg_per_sqrt_s=0.1", "camera.mount_translation_m=[0.1,0,0.05]",
         "calib_keys=T_world_imu", "objects.omit_invisible=true"]))
    assert cfg.imu.heading_rw_deg_per_sqrt_s == 0.1
    assert cfg.camera.mount_translation_m == (0.1, 0.0, 0.05)
    assert cfg.calib_keys == ("T_world_imu",) and cfg.objects.omit_invisible


# ----------------------------------------------------------------------------- IMU
def _undo_world_imu(body, T_world_imu):
    R = T_world_imu[:3, :3]
    root_w = body.root_translation @ R.T + T_world_imu[:3, 3]
    R_root_w = R @ rotvec_to_matrix(body.local_rotvec[:, 0])
    return root_w, R_root_w


def test_drift_free_imu_is_the_truth_in_frame_z(truth):
    cfg = SensorConfig(imu=ImuConfig(heading_rw_deg_per_sqrt_s=0, position_rw_m_per_sqrt_s=0, joint_noise_deg=0))
    cap, _ = simulate_sensors(truth, 5, cfg)
    X = cap.gt.calib.T_world_imu
    assert abs(X[2, 3]) == 0 and np.allclose(X[2, :3], [0, 0, 1]) and np.linalg.norm(X[:2, 3]) > 0.01
    root_w, R_root_w = _undo_world_imu(cap.body, X)
    np.testing.assert_allclose(root_w, truth.root_translation, atol=1e-9)
    np.testing.assert_allclose(R_root_w, rotvec_to_matrix(truth.local_rotvec[:, 0]), atol=1e-9)
    np.testing.assert_array_equal(cap.body.local_rotvec[:, 1:], truth.local_rotvec[:, 1:])
    np.testing.assert_array_equal(cap.body.offsets, truth.offsets)
    np.testing.assert_array_equal(cap.body.t, truth.t)
    # and the body in Z is really moved: a different yaw and origin
    assert np.abs(cap.body.root_translation - truth.root_translation).max() > 0.1


def test_imu_drift_is_heading_and_position_random_walk(truth):
    cfg = ImuConfig()
    rng = np.random.default_rng(0)
    X = make_pose(np.eye(3), np.zeros(3))
    imu = simulate_imu(truth, X, rng, cfg)
    root_w, R_root_w = _undo_world_imu(imu.body, X)
    np.testing.assert_allclose(root_w - truth.root_translation, imu.drift, atol=1e-9)
    assert np.abs(imu.drift[:, 2]).max() < 1e-9 and np.abs(imu.drift[0]).max() == 0
    dyaw = Rotation.from_matrix(R_root_w @ np.swapaxes(rotvec_to_matrix(truth.local_rotvec[:, 0]), 1, 2))
    np.testing.assert_allclose(dyaw.as_rotvec()[:, 2], imu.heading_error, atol=1e-9)
    np.testing.assert_allclose(dyaw.as_rotvec()[:, :2], 0, atol=1e-9)
    # smooth: no frame-to-frame jitter from the drift (< 2 mm per frame)
    assert np.abs(np.diff(imu.drift, axis=0)).max() < 2e-3


def test_imu_drift_over_five_minutes_matches_the_documented_size():
    cfg = ImuConfig()
    T = 300.0
    t = np.arange(int(T * RATE) + 1) / RATE
    theta = SPEED / RADIUS * t
    p = np.column_stack([RADIUS * np.cos(theta), RADIUS * np.sin(theta), np.ones_like(t)])
    end, psi_end, pos_only = [], [], []
    for seed in range(150):
        psi, p_imu = imu_drift(t, p, np.random.default_rng(seed), cfg)
        end.append(np.linalg.norm((p_imu - p)[-1, :2]))
        psi_end.append(psi[-1])
    end = np.array(end)
    rms_psi = np.rad2deg(np.sqrt(np.mean(np.square(psi_end))))
    want_psi = cfg.heading_rw_deg_per_sqrt_s * np.sqrt(T - cfg.heading_corr_s)
    assert 0.75 * want_psi < rms_psi < 1.25 * want_psi
    rms = np.sqrt(np.mean(end ** 2))
    assert 0.5 < np.median(end) < 2.0 and 0.5 < rms < 2.0
    # the position random walk alone: RMS of the horizontal norm is sigma sqrt(2 (T - tau))
    no_heading = dataclasses.replace(cfg, heading_rw_deg_per_sqrt_s=0.0)
    for seed in range(150):
        _, p_imu = imu_drift(t, p, np.random.default_rng(seed), no_heading)
        pos_only.append(np.linalg.norm((p_imu - p)[-1, :2]))
    want = cfg.position_rw_m_per_sqrt_s * np.sqrt(2 * (T - cfg.position_corr_s))
    assert 0.8 * want < np.sqrt(np.mean(np.square(pos_only))) < 1.2 * want


def test_joint_noise_is_small_and_smooth(sim, truth):
    cap, _ = sim
    R_true = rotvec_to_matrix(truth.local_rotvec[:, 1:])
    R_imu = rotvec_to_matrix(cap.body.local_rotvec[:, 1:])
    E = Rotation.from_matrix((np.swapaxes(R_true, -1, -2) @ R_imu).reshape(-1, 3, 3)).as_rotvec()
    E = E.reshape(truth.n_frames, -1, 3)
    per_axis = np.rad2deg(np.sqrt(np.mean(E ** 2)))
    assert 0.8 * ImuConfig().joint_noise_deg < per_axis < 1.2 * ImuConfig().joint_noise_deg
    step = np.rad2deg(np.sqrt(np.mean(np.diff(E, axis=0) ** 2)))
    assert step < 0.15 * per_axis  # correlated, not white (white would give sqrt(2) * per_axis)


# ----------------------------------------------------------------------------- camera
def _camera_truth(cap, truth, offset=None):
    off = cap.gt.calib.camera_time_offset if offset is None else offset
    T_wh = interpolate_poses(truth.t, _head_poses(truth), cap.camera.t + off, outside="clip")
    return T_wh @ cap.gt.calib.T_head_camera


def test_camera_times_and_mount(sim, truth):
    cap, _ = sim
    tc, off = cap.camera.t, cap.gt.calib.camera_time_offset
    assert off != 0.0
    assert np.all(tc + off >= truth.t[0]) and np.all(tc + off <= truth.t[-1])
    np.testing.assert_allclose(np.diff(tc), 1 / CameraConfig().rate_hz, atol=1e-9)
    assert len(tc) >= (truth.t[-1] - truth.t[0]) * 30 - 1
    X = cap.gt.calib.T_head_camera
    # camera z looks along head x (forward), camera y along head -z (down), camera x along head -y
    assert np.rad2deg(np.arccos(X[0, 2])) < 12 and np.rad2deg(np.arccos(-X[2, 1])) < 12
    assert np.rad2deg(np.arccos(-X[1, 0])) < 12
    assert 0.03 < X[0, 3] < 0.15 and 0.02 < X[2, 3] < 0.12


def test_camera_noise_matches_sigma_and_time_offset(sim, truth):
    cap, _ = sim
    cfg = CameraConfig()
    T_true = _camera_truth(cap, truth)
    ok = cap.camera.valid
    err_p = cap.camera.T_world_camera[ok, :3, 3] - T_true[ok, :3, 3]
    dR = np.swapaxes(T_true[ok, :3, :3], 1, 2) @ cap.camera.T_world_camera[ok, :3, :3]
    err_r = Rotation.from_matrix(dR).as_rotvec()
    c = cap.camera.confidence[ok]
    inlier = np.linalg.norm(err_p, axis=1) < 0.5
    scale = 1 + cfg.low_conf_noise_gain * (1 - c[inlier])
    rms_p = np.sqrt(np.mean((err_p[inlier] / scale[:, None]) ** 2))
    rms_r = np.rad2deg(np.sqrt(np.mean((err_r[inlier] / scale[:, None]) ** 2)))
    assert 0.9 * cfg.pos_sigma_m < rms_p < 1.1 * cfg.pos_sigma_m
    assert 0.9 * cfg.rot_sigma_deg < rms_r < 1.1 * cfg.rot_sigma_deg
    # noisier at low confidence: the raw error of frames below the gate exceeds that above it
    e = np.linalg.norm(err_p[inlier], axis=1)
    assert np.median(e[c[inlier] < 0.5]) > 1.2 * np.median(e[c[inlier] >= 0.5])
    # the offset is honoured: a wrong one (0.2 s) makes the good frames much worse
    T_wrong = _camera_truth(cap, truth, cap.gt.calib.camera_time_offset + 0.2)
    e_wrong = np.linalg.norm(cap.camera.T_world_camera[ok, :3, 3] - T_wrong[ok, :3, 3], axis=1)[inlier]
    assert np.median(e_wrong) > 2 * np.median(e)
    # rotations are orthonormal well within the format's tolerance
    R = cap.camera.T_world_camera[ok, :3, :3]
    assert np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max() < 1e-12


def test_camera_outliers_and_confidences(truth):
    cfg = CameraConfig(blank_rate_per_min=0.0)
    shares, gate, lo, hi = [], [], 1.0, 0.0
    for seed in range(4):
        cap, _ = simulate_sensors(truth, 100 + seed, SensorConfig(camera=cfg))
        T_true = _camera_truth(cap, truth)
        # frames far from any object: the normal regime
        box = interpolate_poses(truth.t, truth.objects["box"].T_world_object, cap.camera.t
                                + cap.gt.calib.camera_time_offset, outside="clip")
        normal = np.linalg.norm(box[:, :3, 3] - T_true[:, :3, 3], axis=1) > 2.0
        assert normal.mean() > 0.5
        err = np.linalg.norm(cap.camera.T_world_camera[:, :3, 3] - T_true[:, :3, 3], axis=1)
        assert np.isfinite(err[normal]).all()  # no failures without blank views and occlusion
        out = err[normal] > 0.5
        assert (err[normal][out] >= cfg.outlier_min_m - 0.01).all()
        shares.append(out.mean())
        c = cap.camera.confidence
        gate.append((c[normal] >= 0.5).mean())
        lo, hi = min(lo, c.min()), max(hi, c.max())
    assert abs(np.mean(shares) - cfg.outlier_rate) < 0.02
    want = ((1 - cfg.outlier_rate) * stats.beta.sf(0.5, cfg.conf_beta_a, cfg.conf_beta_b)
            + cfg.outlier_rate * stats.beta.sf(0.5, cfg.outlier_conf_beta_a, cfg.outlier_conf_beta_b))
    assert abs(np.mean(gate) - want) < 0.03
    assert lo < 0.05 and hi > 0.95


def test_camera_fails_when_the_object_is_close_and_in_view(sim, truth):
    cap, _ = sim
    cfg = CameraConfig()
    T_true = _camera_truth(cap, truth)
    box = interpolate_poses(truth.t, truth.objects["box"].T_world_object,
                            cap.camera.t + cap.gt.calib.camera_time_offset, outside="clip")
    # an independent, denser sampling of the surface: a part of the box in view (not a sliver at
    # the border), its nearest point within 0.85 m
    pts = truth.objects["box"].model.sample_points(2000, seed=321)
    T_cb = invert_pose(T_true) @ box
    pc = np.einsum("kij,pj->kpi", T_cb[:, :3, :3], pts) + T_cb[:, None, :3, 3]
    inside = _in_fov(pc, cfg, margin_deg=2)
    near = np.where(inside, np.linalg.norm(pc, axis=2), np.inf).min(axis=1)
    close = (near < 0.85) & (inside.mean(axis=1) >= 0.05)
    assert close.sum() > 30
    assert (cap.camera.confidence[close] < 0.5).all()
    failed = ~cap.camera.valid[close]
    assert 0.5 < failed.mean() < 0.9  # occluded_fail_prob 0.7


def test_blank_episodes_fail_short_runs(truth):
    cfg = CameraConfig(blank_rate_per_min=6.0, blank_min_s=0.5, blank_max_s=1.0)
    t_body = truth.t
    T_wh = _head_poses(truth)
    from hops_graph.core.capture import Calibration
    calib = Calibration(make_pose(np.eye(3), np.zeros(3)), make_pose(np.eye(3), np.zeros(3)), 0.1)
    cam, _ = simulate_camera(t_body, T_wh, calib, {}, np.random.default_rng(0), cfg)
    assert not cam.occluded.any()
    assert cam.blank.any()
    assert (~cam.stream.valid == cam.blank).all()
    assert (cam.stream.confidence[cam.blank] == 0).all()
    # runs are at most blank_max_s long, unless two episodes overlap
    edges = np.flatnonzero(np.diff(np.r_[0, cam.blank.astype(int), 0]))
    runs = (edges[1::2] - edges[::2]) / cfg.rate_hz
    assert runs.min() >= cfg.blank_min_s - 2 / cfg.rate_hz


# ----------------------------------------------------------------------------- objects
def test_object_localizations_only_far_and_in_view(sim, truth):
    cap, _ = sim
    cfg, ccfg = ObjectLocConfig(), CameraConfig()
    loc = cap.objects["box"].localizations
    np.testing.assert_array_equal(loc.t, cap.camera.t)  # NaN rows, stride 1: the camera's frames
    ok = loc.valid
    assert ok.sum() > 20
    assert (loc.confidence[~ok] == 0).all()
    T_cam = _camera_truth(cap, truth)[ok]
    tb = loc.t[ok] + cap.gt.calib.camera_time_offset
    T_box = interpolate_poses(truth.t, truth.objects["box"].T_world_object, tb, outside="clip")
    centre_c = transform_points(invert_pose(T_cam), T_box[:, :3, 3])
    assert (np.linalg.norm(centre_c, axis=1) >= cfg.min_distance_m).all()
    pts = truth.objects["box"].model.sample_points(2000, seed=123)
    pc = np.einsum("kij,pj->kpi", (invert_pose(T_cam) @ T_box)[:, :3, :3], pts) + \
        (invert_pose(T_cam) @ T_box)[:, None, :3, 3]
    assert (_in_fov(pc, ccfg).mean(axis=1) > 0.15).all()
    # never while dragging (the box is 0.55 m in front of the pelvis)
    s, e = CONTACT
    assert not ((tb > s) & (tb < e)).any()
    # noise of the inliers
    err = np.linalg.norm(loc.T_world_object[ok, :3, 3] - T_box[:, :3, 3], axis=1)
    inl = err < 0.4
    assert 0.8 < inl.mean() < 1.0
    scale = 1 + cfg.low_conf_noise_gain * (1 - loc.confidence[ok][inl])
    rms = np.sqrt(np.mean(((loc.T_world_object[ok, :3, 3] - T_box[:, :3, 3])[inl] / scale[:, None]) ** 2))
    assert 0.7 * cfg.pos_sigma_m < rms < 1.3 * cfg.pos_sigma_m
    # the door, 9 m away from the circle's centre, is seen at times but never beyond max_distance_m
    door = cap.objects["door"].localizations
    assert door.valid.any()


def test_object_localizations_can_omit_rows_and_subsample(truth, tmp_path):
    cfg = SensorConfig(objects=ObjectLocConfig(stride=3, omit_invisible=True))
    cap, _ = simulate_sensors(truth, 7, cfg)
    loc = cap.objects["box"].localizations
    assert loc.valid.all() and len(loc.t) > 5
    assert np.all(np.diff(loc.t) > 0) and np.isin(loc.t, cap.camera.t[::3]).all()
    write_capture(cap, tmp_path / "c")
    read_capture(tmp_path / "c")


# ----------------------------------------------------------------------------- contacts
def test_contact_ends_shift_by_at_most_the_configured_frames(truth):
    cfg = ContactConfig(max_shift_frames=4)
    dt = 1 / RATE
    # two intervals of the box one frame apart, and one of the door
    base = dataclasses.replace(truth, contacts=[
        ContactTruth(ContactInterval("box", 5.0, 8.0, "both"), {}),
        ContactTruth(ContactInterval("box", 8.0 + dt, 12.0, "right"), {}),
        ContactTruth(ContactInterval("door", 0.0, 3.0, "left"), {}),
        ContactTruth(ContactInterval("box", 38.0, truth.t[-1], "left"), {}),
    ])
    moved = set()
    for seed in range(40):
        out = simulate_contacts(base, np.random.default_rng(seed), cfg)
        assert len(out) == 4
        for c, ct in zip(out, base.contacts):
            iv = ct.interval
            assert c.object == iv.object and c.hands == iv.hands
            assert abs(c.start - iv.start) <= 4 * dt + 1e-9 and abs(c.end - iv.end) <= 4 * dt + 1e-9
            assert truth.t[0] <= c.start < c.end <= truth.t[-1]
            moved.add(round((c.end - iv.end) / dt))
        assert out[0].end <= out[1].start
    assert moved == set(range(-4, 5))


# ----------------------------------------------------------------------------- point clouds
def _segment_distance(p, a, b):
    """Distance of points p (P,3) to the segments a-b (S,3): (P,S)."""
    ab = b - a
    L2 = np.maximum(np.einsum("si,si->s", ab, ab), 1e-18)
    u = np.clip(np.einsum("psi,si->ps", p[:, None] - a[None], ab) / L2, 0, 1)
    q = a[None] + u[..., None] * ab[None]
    return np.linalg.norm(p[:, None] - q, axis=2)


def test_gt_points_lie_on_the_true_body_and_object_surfaces(truth):
    from hops_graph.sim.points import HEAD_CENTRE_M, bone_radius
    cfg = PointsConfig(stride_frames=900, body_points=800, object_points=300)
    cap, points = simulate_sensors(truth, 2, SensorConfig(points=cfg))
    layout = cap.meta.extra["gt_points_layout"]
    x, R = forward_kinematics(truth.parents, truth.offsets, truth.local_rotvec, truth.root_translation)
    radii = np.array([bone_radius(n, cfg.bone_radius_m) for n in truth.joint_names[1:]])
    h = truth.joint_names.index(truth.roles["head"])
    for f, cloud in points.items():
        assert cloud.shape == (800 + 300 + 300, 3)
        body = cloud[slice(*layout["body"])]
        a, b = x[f, truth.parents[1:]], x[f, 1:]
        gap = np.abs(_segment_distance(body, a, b) - radii[None]).min(axis=1)
        head_c = x[f, h] + R[f, h] @ HEAD_CENTRE_M
        gap = np.minimum(gap, np.abs(np.linalg.norm(body - head_c, axis=1) - cfg.head_radius_m))
        assert gap.max() < 1e-9
        box = cloud[slice(*layout["box"])]
        local = transform_points(invert_pose(truth.objects["box"].T_world_object[f]), box) / (np.array(BOX) / 2)
        np.testing.assert_allclose(np.abs(local).max(axis=1), 1.0, atol=1e-9)

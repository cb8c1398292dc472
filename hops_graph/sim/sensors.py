"""The sensor half of the simulator: what the IMU suit, the head camera and the labels report.

:func:`simulate_sensors` turns a :class:`~hops_graph.sim.truth.Truth` (in the scene frame W, on
the body clock) into a complete :class:`~hops_graph.core.capture.Capture` with ``gt/``:

- ``body.npz``: the truth in the IMU frame Z, ``x_Z = (X^WZ)^-1 x_W`` with X^WZ = T_world_imu a
  random yaw and XY offset, after a physical drift (heading and position random walks, see
  :class:`~hops_graph.sim.config.ImuConfig`) and smooth joint-angle noise;
- ``camera.npz``: at ``rate_hz`` on the camera clock, ``t_body = t_camera + camera_time_offset``,
  the pose ``T_world_camera = T_world_head @ T_head_camera`` (the paper's C_t = H_t X^IC) of the
  truth interpolated at ``t_body``, with noise that grows as the confidence drops, outliers, and
  failures when a moving object fills the view or the view is blank;
- ``objects/<name>/localizations.npz``: the object's true pose at the camera frames where it is
  in view and far enough, with noise and outliers (NaN rows elsewhere);
- ``contacts.json``: the true intervals with their ends shifted by a few body frames.

The lower-level functions (:func:`draw_calibration`, :func:`imu_drift`, :func:`simulate_imu`,
:func:`object_views`, :func:`simulate_camera`, :func:`simulate_object_localizations`,
:func:`simulate_contacts`) return the per-frame labels (outlier, occluded, ...) too, for tests
and diagnostics. Every random draw comes from a stream of its own, spawned from the seed with
:class:`numpy.random.SeedSequence`, so the result is bit-identical for the same inputs and one
sensor's options never change another sensor's noise.
"""
from __future__ import annotations

import copy
import logging
from dataclasses import dataclass

import numpy as np

from ..core.geometry import interpolate_poses as geometry_interpolate
from scipy.signal import lfilter
from scipy.spatial.transform import Rotation

from ..core.capture import (BodyStream, Calibration, CameraStream, Capture, ContactInterval, GroundTruth, Meta,
                       ObjectLocalizations, SceneObject)
from ..core.geometry import invert_pose, make_pose, matrix_to_rotvec, rot_z, rotvec_to_matrix
from ..core.kinematics import body_fk
from .config import CameraConfig, ContactConfig, ImuConfig, ObjectLocConfig, SensorConfig
from .points import gt_point_clouds
from .truth import ObjectTruth, Truth

log = logging.getLogger(__name__)

#: Independent random streams, one per sensor, in the order they are spawned from the seed.
STREAMS: tuple[str, ...] = ("calib", "imu", "camera", "objects", "contacts", "points")

#: Rotation of the camera in the head joint's frame before the tilt: camera z (forward) -> head x,
#: camera x (right) -> head -y, camera y (down) -> head -z. Columns are the camera axes in the head frame.
R_HEAD_CAMERA_NOMINAL = np.array([[0.0, 0.0, 1.0],
                                  [-1.0, 0.0, 0.0],
                                  [0.0, -1.0, 0.0]])

_CHUNK = 4096  # camera frames per chunk in the visibility test (bounds memory on long captures)


# ----------------------------------------------------------------------------- helpers
def _streams(seed: int) -> dict[str, np.random.SeedSequence]:
    children = np.random.SeedSequence(int(seed)).spawn(len(STREAMS))
    return dict(zip(STREAMS, children))


def ou_process(rng: np.random.Generator, n: int, dt: float, sigma: float, tau: float,
               shape: tuple[int, ...] = ()) -> np.ndarray:
    """``n`` samples (n, *shape) of a stationary Ornstein-Uhlenbeck process, spacing ``dt`` s.

    ``sigma`` is the stationary standard deviation and ``tau`` s the correlation time:
    ``x_k = a x_{k-1} + sigma sqrt(1 - a^2) w_k`` with ``a = exp(-dt / tau)``. The white draws are
    taken even when ``sigma`` is 0, so the stream's use does not depend on the value.
    """
    w = rng.standard_normal((n,) + tuple(shape))
    if n == 0 or sigma == 0.0:
        return np.zeros_like(w)
    a = float(np.exp(-dt / tau))
    x0 = sigma * w[0]
    out = np.empty_like(w)
    out[0] = x0
    if n > 1:
        out[1:], _ = lfilter([sigma * np.sqrt(1.0 - a * a)], [1.0, -a], w[1:], axis=0, zi=(a * x0)[None])
    return out


def smooth_noise(rng: np.random.Generator, n: int, dt: float, sigma: float, tau: float,
                 shape: tuple[int, ...] = ()) -> np.ndarray:
    """``n`` samples (n, *shape) of smooth stationary noise: white noise through two first-order
    lags of time constant ``tau`` s (a critically damped second-order process), scaled to the
    stationary standard deviation ``sigma``.

    Unlike an OU process its frame-to-frame steps shrink like ``dt / tau`` rather than
    ``sqrt(dt / tau)``, so it adds no jitter. A burn-in of ``10 tau`` is drawn and dropped; the
    draws are taken even when ``sigma`` is 0.
    """
    burn = int(np.ceil(10.0 * tau / dt))
    w = rng.standard_normal((n + burn,) + tuple(shape))
    if n == 0 or sigma == 0.0:
        return np.zeros((n,) + tuple(shape))
    a = float(np.exp(-dt / tau))
    gain = sigma * np.sqrt((1.0 - a * a) ** 3 / (1.0 + a * a))  # sum of (k+1)^2 a^(2k) = (1+a^2)/(1-a^2)^3
    y = lfilter([gain], [1.0, -2.0 * a, a * a], w, axis=0)
    return y[burn:]


def interpolate_poses(t: np.ndarray, T: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Poses (N,4,4) at times ``t`` resampled at ``tq`` (inside [t[0], t[-1]]): positions linearly,
    rotations by slerp."""
    return geometry_interpolate(t, T, tq, outside="clip")


def _random_unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def _median_dt(t: np.ndarray, fallback: float) -> float:
    return float(np.median(np.diff(t))) if len(t) > 1 else fallback


# ----------------------------------------------------------------------------- calibration
def draw_calibration(rng: np.random.Generator, imu: ImuConfig, camera: CameraConfig) -> Calibration:
    """The true X^IC = T_head_camera, X^WZ = T_world_imu and camera_time_offset of one capture.

    X^IC: ``mount_translation_m`` plus jitter, rotation ``Ry(pitch down) @ R_HEAD_CAMERA_NOMINAL``
    times a random jitter rotation. X^WZ: yaw uniform in +-``world_yaw_max_deg``, XY offset uniform
    in +-``world_offset_max_m``, no z offset. Offset: ``time_offset_s`` + uniform jitter.
    """
    jitter_rv = np.deg2rad(camera.mount_jitter_deg) * rng.standard_normal(3)
    jitter_t = camera.mount_jitter_m * rng.standard_normal(3)
    tilt = Rotation.from_rotvec([0.0, np.deg2rad(camera.mount_pitch_down_deg), 0.0])
    R_hc = (tilt * Rotation.from_rotvec(jitter_rv) * Rotation.from_matrix(R_HEAD_CAMERA_NOMINAL)).as_matrix()
    T_head_camera = make_pose(R_hc, np.asarray(camera.mount_translation_m, np.float64) + jitter_t)

    yaw = np.deg2rad(imu.world_yaw_max_deg) * rng.uniform(-1.0, 1.0)
    xy = imu.world_offset_max_m * rng.uniform(-1.0, 1.0, size=2)
    T_world_imu = make_pose(rot_z(yaw), np.array([xy[0], xy[1], 0.0]))

    offset = camera.time_offset_s + camera.time_offset_jitter_s * rng.uniform(-1.0, 1.0)
    return Calibration(T_head_camera=T_head_camera, T_world_imu=T_world_imu, camera_time_offset=float(offset))


# ----------------------------------------------------------------------------- IMU
@dataclass
class ImuSim:
    """The simulated IMU stream and its errors.

    ``body`` in frame Z; ``heading_error`` (N,) rad, the yaw error psi of the root; ``drift`` (N,3)
    m, the drifted root minus the true root, in W (z is always 0).
    """

    body: BodyStream
    heading_error: np.ndarray
    drift: np.ndarray


def imu_drift(t: np.ndarray, root_translation: np.ndarray, rng: np.random.Generator,
              cfg: ImuConfig) -> tuple[np.ndarray, np.ndarray]:
    """Heading error psi (N,) rad and drifted root path (N,3) m in W of a body-worn IMU suit.

    ``p_imu[k] = p[0] + sum_{i<k} Rz(psi_i) (p[i+1] - p[i]) + e_xy[k]``: the true displacements
    rotated by the accumulated heading error, plus an XY position random walk ``e_xy``. Both
    psi and e_xy start at 0 and are integrals of OU processes (see :class:`ImuConfig`).
    """
    t = np.asarray(t, np.float64)
    p = np.asarray(root_translation, np.float64)
    n = len(t)
    dt_k = np.diff(t)
    dt = _median_dt(t, 1.0 / 60.0)
    rate = ou_process(rng, n, dt, np.deg2rad(cfg.heading_rw_deg_per_sqrt_s) / np.sqrt(2.0 * cfg.heading_corr_s),
                      cfg.heading_corr_s)
    vel = ou_process(rng, n, dt, cfg.position_rw_m_per_sqrt_s / np.sqrt(2.0 * cfg.position_corr_s),
                     cfg.position_corr_s, (2,))
    psi = np.concatenate([[0.0], np.cumsum(rate[:-1] * dt_k)])
    e_xy = np.vstack([np.zeros((1, 2)), np.cumsum(vel[:-1] * dt_k[:, None], axis=0)])
    d = np.diff(p, axis=0)
    c, s = np.cos(psi[:-1]), np.sin(psi[:-1])
    p_imu = p.copy()
    p_imu[1:, 0] = p[0, 0] + np.cumsum(c * d[:, 0] - s * d[:, 1])
    p_imu[1:, 1] = p[0, 1] + np.cumsum(s * d[:, 0] + c * d[:, 1])
    p_imu[:, :2] += e_xy
    return psi, p_imu


def simulate_imu(truth: Truth, T_world_imu: np.ndarray, rng: np.random.Generator, cfg: ImuConfig) -> ImuSim:
    """The IMU motion capture of ``truth``: drifted, with joint-angle noise, expressed in frame Z.

    The root gets the drifted path and the yaw error, ``R_Z_root = R_WZ^T Rz(psi) R_W_root``,
    ``p_Z = R_WZ^T (p_imu - t_WZ)``; every other joint's local rotation is multiplied on the right
    by a smooth rotation-vector error of ``joint_noise_deg`` per axis (:func:`smooth_noise`). The skeleton and the
    clock are the truth's.
    """
    t = np.asarray(truth.t, np.float64)
    n, J = truth.local_rotvec.shape[:2]
    psi, p_imu = imu_drift(t, truth.root_translation, rng, cfg)
    noise = smooth_noise(rng, n, _median_dt(t, 1.0 / 60.0), np.deg2rad(cfg.joint_noise_deg),
                         cfg.joint_noise_corr_s, (J - 1, 3))
    R_wz, t_wz = T_world_imu[:3, :3], T_world_imu[:3, 3]
    R_root = rot_z(psi) @ rotvec_to_matrix(truth.local_rotvec[:, 0])
    rv = np.array(truth.local_rotvec, dtype=np.float64, copy=True)
    rv[:, 0] = matrix_to_rotvec(R_wz.T @ R_root)
    if cfg.joint_noise_deg > 0 and J > 1:
        local = Rotation.from_rotvec(rv[:, 1:].reshape(-1, 3)) * Rotation.from_rotvec(noise.reshape(-1, 3))
        rv[:, 1:] = local.as_rotvec().reshape(n, J - 1, 3)
    root_z = (p_imu - t_wz) @ R_wz  # rows: R_wz^T (p - t)
    body = BodyStream(t.copy(), tuple(truth.joint_names), np.asarray(truth.parents, np.int64).copy(),
                      np.asarray(truth.offsets, np.float64).copy(), rv, root_z)
    drift = p_imu - truth.root_translation
    return ImuSim(body, psi, drift)


# ----------------------------------------------------------------------------- visibility
@dataclass
class ObjectView:
    """One object as the (true) head camera sees it, at each camera frame.

    ``T_world_object`` (M,4,4) the true pose at the frame's body time; ``nearest_m`` (M,) the
    distance from the camera centre to the nearest surface sample inside the field of view
    (inf when none is); ``visible_fraction`` (M,) the share of the samples inside it.
    """

    T_world_object: np.ndarray
    nearest_m: np.ndarray
    visible_fraction: np.ndarray


def object_views(objects: dict[str, ObjectTruth], t_body: np.ndarray, t_cam_body: np.ndarray,
                 T_world_camera: np.ndarray, camera: CameraConfig, n_points: int) -> dict[str, ObjectView]:
    """Where each object lies in the true camera's view, at camera frames with body times ``t_cam_body``.

    A surface sample is in view when it is in front of the camera (z > 0.05 m) and within the half
    field of view ``hfov_deg / 2`` in x and ``vfov_deg / 2`` in y (OpenCV axes).
    """
    tx = np.tan(np.deg2rad(camera.hfov_deg) / 2.0)
    ty = np.tan(np.deg2rad(camera.vfov_deg) / 2.0)
    T_camera_world = invert_pose(T_world_camera)
    out = {}
    for name, obj in objects.items():
        T_wo = interpolate_poses(t_body, obj.T_world_object, t_cam_body)
        pts = obj.model.sample_points(n_points, seed=0)
        m = len(t_cam_body)
        nearest = np.full(m, np.inf)
        frac = np.zeros(m)
        for a in range(0, m, _CHUNK):
            T_co = T_camera_world[a:a + _CHUNK] @ T_wo[a:a + _CHUNK]
            pc = pts @ np.swapaxes(T_co[:, :3, :3], 1, 2) + T_co[:, None, :3, 3]  # (m,P,3)
            z = pc[..., 2]
            inside = (z > 0.05) & (np.abs(pc[..., 0]) <= tx * z) & (np.abs(pc[..., 1]) <= ty * z)
            dist = np.where(inside, np.sqrt(np.einsum("mpi,mpi->mp", pc, pc)), np.inf)
            nearest[a:a + _CHUNK] = dist.min(axis=1)
            frac[a:a + _CHUNK] = inside.mean(axis=1)
        out[name] = ObjectView(T_wo, nearest, frac)
    return out


# ----------------------------------------------------------------------------- localization noise
def _localize(rng: np.random.Generator, T_true: np.ndarray, fail: np.ndarray, outlier_rate: np.ndarray,
              low: np.ndarray, low_max_conf: float, cfg: CameraConfig | ObjectLocConfig
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noisy localizations of true poses (M,4,4): poses (NaN where ``fail``), confidences, outlier mask.

    A frame that does not fail is an outlier with probability ``outlier_rate`` (per frame). Its
    confidence is Beta(conf_beta_a, conf_beta_b) (good) or Beta(outlier_conf_beta_a, _b)
    (outlier), replaced by a uniform draw in [0, ``low_max_conf``] where ``low``. A good frame's
    error has per-axis sigmas ``pos_sigma_m`` and ``rot_sigma_deg`` times
    ``1 + low_conf_noise_gain (1 - c)``, the rotation error applied in the local frame
    (``R = R_true exp([n]x)``); an outlier is ``outlier_min_m``..``outlier_max_m`` off in a random
    direction and rotated by up to ``outlier_rot_max_deg`` about a random axis.
    """
    m = len(T_true)
    # every draw is made for every frame, so the stream's use does not depend on the masks
    u_out = rng.random(m)
    c_good = rng.beta(cfg.conf_beta_a, cfg.conf_beta_b, m)
    c_out = rng.beta(cfg.outlier_conf_beta_a, cfg.outlier_conf_beta_b, m)
    c_low = low_max_conf * rng.random(m)
    n_pos = rng.standard_normal((m, 3))
    n_rot = rng.standard_normal((m, 3))
    out_dir = _random_unit(rng, m)
    out_mag = rng.uniform(cfg.outlier_min_m, cfg.outlier_max_m, m)
    out_axis = _random_unit(rng, m)
    out_ang = np.deg2rad(cfg.outlier_rot_max_deg) * rng.random(m)

    outlier = ~fail & (u_out < outlier_rate)
    conf = np.where(outlier, c_out, c_good)
    conf = np.where(low, c_low, conf)
    scale = 1.0 + cfg.low_conf_noise_gain * (1.0 - conf)
    dp = np.where(outlier[:, None], out_dir * out_mag[:, None], cfg.pos_sigma_m * scale[:, None] * n_pos)
    drv = np.where(outlier[:, None], out_axis * out_ang[:, None],
                   np.deg2rad(cfg.rot_sigma_deg) * scale[:, None] * n_rot)
    R = (Rotation.from_matrix(T_true[:, :3, :3]) * Rotation.from_rotvec(drv)).as_matrix()
    T = make_pose(R, T_true[:, :3, 3] + dp)
    T[fail] = np.nan
    conf = np.where(fail, 0.0, np.clip(conf, 0.0, 1.0))
    return T, conf, outlier


# ----------------------------------------------------------------------------- camera
@dataclass
class CameraSim:
    """The simulated camera stream and its per-frame labels (all (M,)).

    ``t_body`` the body-clock time of each frame (``stream.t + offset``); ``T_world_camera_true``
    (M,4,4); ``blank`` (view blank), ``occluded`` (an object within ``close_m`` and in view),
    ``failed`` (NaN pose), ``outlier``.
    """

    stream: CameraStream
    t_body: np.ndarray
    T_world_camera_true: np.ndarray
    blank: np.ndarray
    occluded: np.ndarray
    failed: np.ndarray
    outlier: np.ndarray


def camera_times(t_body: np.ndarray, offset: float, rng: np.random.Generator,
                 cfg: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """Camera clock ``t_cam`` (M,) at ``rate_hz`` and its body times ``t_cam + offset``, all inside
    [t_body[0], t_body[-1]]; the first frame falls a random fraction of a period after the start."""
    t0, t1 = float(t_body[0]), float(t_body[-1])
    period = 1.0 / cfg.rate_hz
    phase = rng.uniform(0.0, min(period, t1 - t0)) if t1 > t0 else 0.0
    m = int(np.floor((t1 - t0 - phase) / period)) + 1
    t_cam = (t0 + phase + period * np.arange(m)) - offset
    tb = t_cam + offset
    keep = (tb >= t0) & (tb <= t1)
    return t_cam[keep], tb[keep]


def _blank_mask(t: np.ndarray, rng: np.random.Generator, cfg: CameraConfig) -> np.ndarray:
    duration_min = (t[-1] - t[0]) / 60.0
    k = rng.poisson(cfg.blank_rate_per_min * duration_min)
    start = rng.uniform(t[0], t[-1], k)
    length = rng.uniform(cfg.blank_min_s, cfg.blank_max_s, k)
    count = np.zeros(len(t) + 1, np.int64)
    np.add.at(count, np.searchsorted(t, start, side="left"), 1)
    np.add.at(count, np.searchsorted(t, start + length, side="left"), -1)
    return np.cumsum(count[:-1]) > 0


def simulate_camera(t_body: np.ndarray, T_world_head: np.ndarray, calib: Calibration,
                    objects: dict[str, ObjectTruth], rng: np.random.Generator, cfg: CameraConfig,
                    n_visibility_points: int = 256) -> tuple[CameraSim, dict[str, ObjectView]]:
    """Head-camera localizations: ``T_world_camera = T_world_head(t_cam + offset) @ T_head_camera``,
    with noise, outliers, blank episodes and occlusion by close objects (see :class:`CameraConfig`).

    ``T_world_head`` (N,4,4) is the true head joint at the body times ``t_body``; ``calib`` holds
    the true T_head_camera and camera_time_offset. Also returns the :class:`ObjectView` of every
    object (:func:`object_views`), which the object localizations reuse.
    """
    t_cam, tb = camera_times(t_body, calib.camera_time_offset, rng, cfg)
    T_wc_true = interpolate_poses(t_body, T_world_head, tb) @ calib.T_head_camera
    views = object_views(objects, t_body, tb, T_wc_true, cfg, n_visibility_points)
    m = len(t_cam)
    occluded = np.zeros(m, bool)
    for v in views.values():
        occluded |= v.nearest_m < cfg.close_m
    # the episodes draw a random number of values: from a stream of their own
    blank = _blank_mask(t_cam, np.random.default_rng(rng.integers(0, 2**63)), cfg)
    u_fail = rng.random(m)
    failed = blank | (occluded & (u_fail < cfg.occluded_fail_prob))
    rate = np.where(occluded, cfg.occluded_outlier_rate, cfg.outlier_rate)
    low = occluded & ~failed
    T, conf, outlier = _localize(rng, T_wc_true, failed, rate, low, cfg.occluded_max_conf, cfg)
    sim = CameraSim(CameraStream(t_cam, T, conf), tb, T_wc_true, blank, occluded, failed, outlier)
    return sim, views


# ----------------------------------------------------------------------------- objects
@dataclass
class ObjectLocSim:
    """One object's simulated localizations and labels, at the camera frames ``camera_index`` (K,).

    ``localizable`` (in view, in range, view not blank, detected), ``outlier``, and the true poses
    ``T_world_object_true`` (K,4,4), before any rows are omitted from ``localizations``.
    """

    localizations: ObjectLocalizations
    camera_index: np.ndarray
    T_world_object_true: np.ndarray
    localizable: np.ndarray
    outlier: np.ndarray


def simulate_object_localizations(camera: CameraSim, view: ObjectView, rng: np.random.Generator,
                                  cfg: ObjectLocConfig) -> ObjectLocSim:
    """Visual localizations of one object at every ``stride``-th camera frame (see :class:`ObjectLocConfig`)."""
    idx = np.arange(0, len(camera.stream.t), cfg.stride)
    k = len(idx)
    near = view.nearest_m[idx]
    in_view = (view.visible_fraction[idx] >= cfg.min_visible_fraction) & np.isfinite(near)
    detected = rng.random(k) < cfg.detect_prob
    ok = in_view & (near >= cfg.min_distance_m) & (near <= cfg.max_distance_m) & ~camera.blank[idx] & detected
    T_true = view.T_world_object[idx]
    T, conf, outlier = _localize(rng, T_true, ~ok, np.full(k, cfg.outlier_rate), np.zeros(k, bool), 0.0, cfg)
    t = camera.stream.t[idx]
    if cfg.omit_invisible:
        keep = ok.copy()
        if not keep.any():
            keep[0] = True  # the format needs at least one row: keep one NaN row
        t, T, conf = t[keep], T[keep], conf[keep]
    return ObjectLocSim(ObjectLocalizations(t, T, conf), idx, T_true, ok, outlier)


# ----------------------------------------------------------------------------- contacts
def simulate_contacts(truth: Truth, rng: np.random.Generator, cfg: ContactConfig) -> list[ContactInterval]:
    """The true contact intervals with each end moved by an integer number of body frames in
    [-max_shift_frames, max_shift_frames], clipped to the recording; an interval of an object
    starts no earlier than the end of that object's previous one, and an interval shorter than
    the shifts keeps at least one frame. Order as in ``truth.contacts``."""
    t = np.asarray(truth.t, np.float64)
    dt = _median_dt(t, 1.0 / 60.0)
    s = cfg.max_shift_frames
    shift = rng.integers(-s, s + 1, size=(len(truth.contacts), 2))
    t0, t1 = float(t[0]), float(t[-1])
    out: list[ContactInterval | None] = [None] * len(truth.contacts)
    last_end: dict[str, float] = {}
    order = sorted(range(len(truth.contacts)), key=lambda i: truth.contacts[i].interval.start)
    for i in order:
        iv = truth.contacts[i].interval
        start = float(np.clip(iv.start + shift[i, 0] * dt, t0, t1))
        end = float(np.clip(iv.end + shift[i, 1] * dt, t0, t1))
        start = max(start, last_end.get(iv.object, -np.inf))
        if not end > start:
            end = min(start + dt, t1)
        if not end > start:
            log.warning("contact %d of '%s' ([%.3f, %.3f] s) vanished after the shift and clipping: dropped",
                        i, iv.object, iv.start, iv.end)
            continue
        last_end[iv.object] = end
        out[i] = ContactInterval(iv.object, start, end, iv.hands)
    return [c for c in out if c is not None]


# ----------------------------------------------------------------------------- all sensors
def _check_truth(truth: Truth) -> None:
    n = truth.n_frames
    J = len(truth.joint_names)
    t = np.asarray(truth.t)
    if n < 2 or not np.all(np.diff(t) > 0):
        raise ValueError(f"truth '{truth.name}': t must hold >= 2 strictly increasing times (got {n})")
    if truth.local_rotvec.shape != (n, J, 3) or truth.root_translation.shape != (n, 3):
        raise ValueError(f"truth '{truth.name}': local_rotvec {truth.local_rotvec.shape} and root_translation "
                         f"{truth.root_translation.shape} must be ({n},{J},3) and ({n},3)")
    for role in ("root", "head", "left_hand", "right_hand"):
        if truth.roles.get(role) not in truth.joint_names:
            raise ValueError(f"truth '{truth.name}': role '{role}' names no joint ({truth.roles.get(role)!r})")
    for name, obj in truth.objects.items():
        if obj.T_world_object.shape != (n, 4, 4):
            raise ValueError(f"truth '{truth.name}': object '{name}' T_world_object has shape "
                             f"{obj.T_world_object.shape}, expected ({n},4,4)")
    for i, c in enumerate(truth.contacts):
        if c.interval.object not in truth.objects:
            raise ValueError(f"truth '{truth.name}': contact {i} names object '{c.interval.object}', "
                             f"which is not among its objects ({', '.join(truth.objects) or 'none'})")


def simulate_sensors(truth: Truth, seed: int, config: SensorConfig | None = None
                     ) -> tuple[Capture, dict[int, np.ndarray] | None]:
    """Simulate every sensor over ``truth``; returns the capture (with ``gt``) and the optional
    ground-truth point clouds (body-frame index -> (P,3)) for ``write_capture(..., gt_points=...)``.

    Deterministic: the same truth, seed and config give bit-identical outputs.
    """
    cfg = config or SensorConfig()
    _check_truth(truth)
    ss = _streams(seed)
    rng = {k: np.random.default_rng(v) for k, v in ss.items() if k != "objects"}
    t = np.asarray(truth.t, np.float64)

    calib = draw_calibration(rng["calib"], cfg.imu, cfg.camera)
    imu = simulate_imu(truth, calib.T_world_imu, rng["imu"], cfg.imu)

    x_w, R_w = body_fk(truth)
    head = truth.joint_names.index(truth.roles["head"])
    T_world_head = make_pose(R_w[:, head], x_w[:, head])

    cam, views = simulate_camera(t, T_world_head, calib, truth.objects, rng["camera"], cfg.camera,
                                 cfg.objects.n_visibility_points)

    objects: dict[str, SceneObject] = {}
    obj_seeds = ss["objects"].spawn(len(truth.objects))
    n_loc = {}
    for (name, obj), s in zip(truth.objects.items(), obj_seeds):
        loc = simulate_object_localizations(cam, views[name], np.random.default_rng(s), cfg.objects)
        objects[name] = SceneObject(name, obj.motion, obj.model, loc.localizations, obj.hinge)
        n_loc[name] = int(loc.localizable.sum())

    contacts = simulate_contacts(truth, rng["contacts"], cfg.contacts)

    extra = {}
    points = None
    if cfg.points.stride_frames > 0:
        points, layout = gt_point_clouds(truth, x_w, R_w, rng["points"], cfg.points)
        extra["gt_points_layout"] = layout

    gt = GroundTruth(
        body=BodyStream(t.copy(), tuple(truth.joint_names), np.asarray(truth.parents, np.int64).copy(),
                        np.asarray(truth.offsets, np.float64).copy(),
                        np.asarray(truth.local_rotvec, np.float64).copy(),
                        np.asarray(truth.root_translation, np.float64).copy()),
        objects={name: (t.copy(), np.asarray(obj.T_world_object, np.float64).copy())
                 for name, obj in truth.objects.items()},
        calib=calib)
    shown = Calibration(**{k: copy.deepcopy(getattr(calib, k)) for k in cfg.calib_keys})
    capture = Capture(meta=Meta(name=truth.name, body_roles=dict(truth.roles), extra=extra),
                      body=imu.body, camera=cam.stream, contacts=contacts, objects=objects,
                      scene_points=truth.scene_points, calib=shown, gt=gt)

    gated = cam.stream.gated().mean()
    log.info("sensors of '%s' (seed %d): IMU drift at the end %.2f m, heading %.1f deg; camera %d frames, "
             "%.0f%% gated, %.0f%% failed, %.0f%% occluded, %.0f%% outliers; object localizations %s; "
             "%d contacts", truth.name, seed, float(np.linalg.norm(imu.drift[-1])),
             float(np.rad2deg(imu.heading_error[-1])), len(cam.stream.t), 100 * gated, 100 * cam.failed.mean(),
             100 * cam.occluded.mean(), 100 * cam.outlier.mean(), n_loc, len(contacts))
    return capture, points

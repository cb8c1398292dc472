"""The simulated head camera and object localizations: where each object lies in the true
camera's view (:func:`object_views`), the camera's localizations with blank episodes, occlusion,
failures and outliers (:func:`simulate_camera`), and each object's localizations
(:func:`simulate_object_localizations`); see :class:`~hops_graph.sim.config.CameraConfig` and
:class:`~hops_graph.sim.config.ObjectLocConfig`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.capture import Calibration, CameraStream, ObjectLocalizations
from ..core.geometry import interpolate_poses, invert_pose
from .config import CameraConfig, ObjectLocConfig
from .noise import localize
from .truth import ObjectTruth

_CHUNK = 4096  # camera frames per chunk in the visibility test (bounds memory on long captures)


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
        T_wo = interpolate_poses(t_body, obj.T_world_object, t_cam_body, outside="clip")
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
    T_wc_true = interpolate_poses(t_body, T_world_head, tb, outside="clip") @ calib.T_head_camera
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
    T, conf, outlier = localize(rng, T_wc_true, failed, rate, low, cfg.occluded_max_conf, cfg)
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
    T, conf, outlier = localize(rng, T_true, ~ok, np.full(k, cfg.outlier_rate), np.zeros(k, bool), 0.0, cfg)
    t = camera.stream.t[idx]
    if cfg.omit_invisible:
        keep = ok.copy()
        if not keep.any():
            keep[0] = True  # the format needs at least one row: keep one NaN row
        t, T, conf = t[keep], T[keep], conf[keep]
    return ObjectLocSim(ObjectLocalizations(t, T, conf), idx, T_true, ok, outlier)


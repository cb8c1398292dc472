"""Ground-truth point clouds, as a depth-camera rig around the scene would record them.

The body surface is approximated by one capsule per bone (the segment from a joint to its child,
in the parent joint's frame, so the samples stay fixed on the body as it moves) and a sphere for
the head; objects are sampled from their models (:meth:`ObjectModel.sample_points`) and moved by
their true poses. The samples are drawn once per capture, then every selected frame is the same
points moved by forward kinematics, plus optional depth noise.
"""
from __future__ import annotations

import logging

import numpy as np

from ..core.geometry import transform_points
from .config import PointsConfig
from .truth import Truth

log = logging.getLogger(__name__)

#: Capsule radius (m) of the bone that ends at a joint whose name contains the key (SMPL names),
#: checked in this order; other bones use ``PointsConfig.bone_radius_m``.
BONE_RADIUS_M: tuple[tuple[str, float], ...] = (
    ("hip", 0.08), ("knee", 0.07), ("ankle", 0.05), ("foot", 0.045), ("spine", 0.12), ("neck", 0.06),
    ("collar", 0.06), ("head", 0.055), ("shoulder", 0.055), ("elbow", 0.045), ("wrist", 0.035),
    ("hand", 0.03),
)
#: Centre of the head sphere in the head joint's frame (x forward, z up), m.
HEAD_CENTRE_M = np.array([0.02, 0.0, 0.07])


def bone_radius(joint_name: str, default: float) -> float:
    """Capsule radius (m) of the bone ending at ``joint_name`` (see :data:`BONE_RADIUS_M`)."""
    for key, r in BONE_RADIUS_M:
        if key in joint_name:
            return r
    return default


def _split(n: int, weights: np.ndarray) -> np.ndarray:
    """``n`` split into integers proportional to ``weights`` (largest remainders), summing to ``n``."""
    w = np.asarray(weights, np.float64)
    if n == 0 or w.sum() <= 0:
        return np.zeros(len(w), np.int64)
    exact = n * w / w.sum()
    k = np.floor(exact).astype(np.int64)
    rest = n - int(k.sum())
    k[np.argsort(-(exact - k), kind="stable")[:rest]] += 1
    return k


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-12)


def _capsule_points(rng: np.random.Generator, n: int, b: np.ndarray, r: float) -> np.ndarray:
    """``n`` points uniform on the surface of the capsule of radius ``r`` around segment 0 -> ``b``."""
    length = float(np.linalg.norm(b))
    side_area, cap_area = 2 * np.pi * r * length, 4 * np.pi * r * r
    on_side = rng.random(n) < side_area / (side_area + cap_area)
    s = rng.random(n)
    phi = 2 * np.pi * rng.random(n)
    v = _unit(rng, n)
    if length > 1e-9:
        axis = b / length
        e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        side = s[:, None] * b + r * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
        # caps: a hemisphere around each end, facing away from the segment
        away = (v @ axis) > 0
        cap = np.where(away[:, None], b, 0.0) + r * v
        return np.where(on_side[:, None], side, cap)
    return r * v


def body_surface_samples(truth: Truth, rng: np.random.Generator, cfg: PointsConfig
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Body surface samples: the joint each point is attached to (P,) and its position in that
    joint's frame (P,3) m; ``cfg.body_points`` in all, spread over the capsules by area."""
    offsets = np.asarray(truth.offsets, np.float64)
    parents = np.asarray(truth.parents)
    head = truth.joint_names.index(truth.roles["head"])
    parts = []  # (attached joint, segment end in its frame, radius, centre)
    for j in range(1, len(truth.joint_names)):
        parts.append((int(parents[j]), offsets[j], bone_radius(truth.joint_names[j], cfg.bone_radius_m),
                      np.zeros(3)))
    parts.append((head, np.zeros(3), cfg.head_radius_m, HEAD_CENTRE_M))
    area = np.array([2 * np.pi * r * np.linalg.norm(b) + 4 * np.pi * r * r for _, b, r, _ in parts])
    counts = _split(cfg.body_points, area)
    joint, local = [], []
    for (j, b, r, c), k in zip(parts, counts):
        if k:
            joint.append(np.full(k, j))
            local.append(c + _capsule_points(rng, int(k), b, r))
    if not joint:
        return np.zeros(0, np.int64), np.zeros((0, 3))
    return np.concatenate(joint), np.vstack(local)


def gt_point_clouds(truth: Truth, x_world: np.ndarray, R_world: np.ndarray, rng: np.random.Generator,
                    cfg: PointsConfig) -> tuple[dict[int, np.ndarray] | None, dict[str, list[int]]]:
    """Point clouds of the body and every object at body frames 0, stride, 2 stride, ...

    ``x_world`` (N,J,3) and ``R_world`` (N,J,3,3) are the truth's joint positions and orientations
    in W. Returns the clouds (frame index -> (P,3) m, body points first, then each object's in the
    order of ``truth.objects``) and their layout ``{"body": [0, Pb], name: [start, stop], ...}``;
    ``(None, {})`` when ``stride_frames`` is 0.
    """
    if cfg.stride_frames <= 0:
        return None, {}
    frames = np.arange(0, truth.n_frames, cfg.stride_frames)
    joint, local = body_surface_samples(truth, rng, cfg)
    layout = {"body": [0, len(joint)]}
    obj_pts = {}
    start = len(joint)
    for i, (name, obj) in enumerate(truth.objects.items()):
        obj_pts[name] = obj.model.sample_points(cfg.object_points, seed=int(rng.integers(0, 2**31)))
        layout[name] = [start, start + len(obj_pts[name])]
        start += len(obj_pts[name])
    out = {}
    for f in frames:
        body = np.einsum("pij,pj->pi", R_world[f, joint], local) + x_world[f, joint]
        clouds = [body] + [transform_points(obj.T_world_object[f], obj_pts[name])
                           for name, obj in truth.objects.items()]
        cloud = np.vstack(clouds)
        if cfg.noise_sigma_m > 0:
            cloud = cloud + cfg.noise_sigma_m * rng.standard_normal(cloud.shape)
        out[int(f)] = cloud
    log.debug("ground-truth point clouds: %d frames of %d points", len(out), start)
    return out, layout

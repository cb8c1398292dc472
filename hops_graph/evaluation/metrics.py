"""The measures every solver reports (``method.md``, "Measures every solver reports").

One function, :func:`evaluate`, scores any :class:`~hops_graph.result.SolveResult` against the
ground truth of its :class:`~hops_graph.core.capture.Capture` with the same code for every solver; the
small pure functions below compute one measure each, so they can be tested on their own.

Rules shared by every measure:

- No alignment anywhere: registration (X^WZ, X^IC, the time offset) is part of the problem, so
  the estimate is compared in the scene frame W, on the body clock, as it is.
- The result must hold the capture's body frames (same count, same times) and a pose of every
  object at every one of them (``format.md``); otherwise :class:`SolverError`.
- Every value of the report is a finite number or ``None``; each ``None`` has an entry in
  ``report["reasons"]`` keyed by its dotted path (``"objects.door.e_obj_cm"``).

Definitions (units in the key names; ``jitter`` in m/s^3):

- ``head_ate_m``, ``root_ate_m``: RMSE over all frames of the head / root role joint position.
- ``mpjpe_cm``: mean over frames and joints of the joint position error; joints are matched by
  name (all of them when both skeletons agree, else the common ones, said in ``info``).
- ``e_body_cm`` (the paper's E_body, here on joints): per frame, the mean over estimated joints of
  the distance to the nearest true joint; mean over the evaluated frames.
- ``e_obj_cm`` (E_obj): per frame, the mean over the object model's sampled points, carried by the
  estimated pose, of the distance to the nearest true point; mean over the evaluated frames (all
  frames, strided) and, for ``e_obj_contact_cm``, over the object's contact frames only (strided
  on their own). The true points are a denser sample of the same model (plus the model points, so
  the truth scores exactly 0) at the true pose: the estimated points are expressed in the true
  object frame, ``inv(T_gt) T_est p``, and queried in one KD-tree per object built in that frame.
  With ``gt/points`` present and :attr:`MetricsConfig.use_gt_points`, the true points are instead
  the cloud points within :attr:`MetricsConfig.gt_points_radius_m` of the true object, on the
  frames that have a cloud (the paper's variant: at the truth it still counts the model's unseen
  side, so it is not zero). Overall: the mean over objects that have a value.
- ``obj_end_pos_cm``, ``obj_end_rot_deg``: error of the object frame's origin and the angle of
  R_gt^T R_est at the last body frame of each interaction; per object the mean over its
  interactions, overall the mean over all interactions.
- ``contact_gap_cm``: ``||hand_est(t) - T_est_object(t) p_object_contact||`` over the frames of
  each contact interval and each contacting hand, where ``p_object_contact`` is the mean over the
  interval of ``inv(T_gt_object) hand_gt`` (without truth: the same from the estimate, which
  measures sliding only; ``info`` says which). Per object and overall: the mean over all
  (hand, frame) samples; ``contact_gap_max_cm`` their largest.
- ``constraint_violation_mm`` / ``_deg`` (mean over frames; ``_max_`` the largest), on the
  estimate alone: hinge: distance of the hinge point (fixed in the object frame of the first
  estimated pose) from the hinge axis line, and the tilt of the carried axis; drag: height change
  of the object origin against the first frame, and the roll/pitch change (the angle by which the
  world z axis is tilted by R_t R_0^T); static: translation and rotation change against the first
  frame; free objects have no constraint. Overall: the mean over constrained objects of the means,
  the largest of the maxima.
- ``jitter``: mean over frames of ``||third difference / dt^3||`` (dt the median body step) of the
  root and both hand positions, averaged over the three; ``jitter_gt`` the same for the truth,
  ``jitter_ratio`` their quotient (1 is as smooth as the truth).
- ``runtime_s``: the sum of ``result.stage_times``; ``fps`` the body frames per second of it
  (section ``runtime``, with the time of each stage).
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..core.capture import Capture, Hinge
from ..errors import CaptureError, ConfigError, SolverError
from ..core.geometry import invert_pose, rotation_angle, transform_points
from ..core.kinematics import body_fk
from ..result import SolveResult

log = logging.getLogger(__name__)

HAND_ROLES = ("left_hand", "right_hand")
JITTER_ROLES = ("root", "left_hand", "right_hand")
#: Query points per KD-tree call (bounds the memory of the Chamfer measures).
_CHUNK_POINTS = 400_000


@dataclass(frozen=True)
class MetricsConfig:
    """How the measures are sampled. Defaults evaluate a 36k-frame capture in a few seconds.

    ``n_model_points``: points sampled on each object model (area-weighted on a mesh, a subset of a
    point cloud) and carried by the estimated pose for E_obj, count; ``n_reference_points``: points
    sampled on the true model for its KD-tree (the model points are added, so the truth scores 0;
    denser than the model points, so the distance approaches the distance to the surface), count;
    ``seed``: seed of both samplings; ``max_frames``: the per-frame
    Chamfer measures (E_obj, E_body) evaluate at most this many frames per measure, evenly strided
    (count); ``frame_stride``: an explicit stride in body frames instead (None: from
    ``max_frames``); ``use_gt_points``: score E_obj against ``gt/points`` clouds when the capture
    has them; ``gt_points_radius_m``: cloud points within this distance (m) of the true object
    count as the object's; ``time_tolerance_s``: largest allowed difference (s) between the
    result's and the capture's body clock.
    """

    n_model_points: int = 500
    n_reference_points: int = 10000
    seed: int = 0
    max_frames: int = 2000
    frame_stride: int | None = None
    use_gt_points: bool = True
    gt_points_radius_m: float = 0.05
    time_tolerance_s: float = 1e-6

    def __post_init__(self):
        if self.n_model_points < 1:
            raise ConfigError(f"metrics.n_model_points must be >= 1, got {self.n_model_points}")
        if self.n_reference_points < 1:
            raise ConfigError(f"metrics.n_reference_points must be >= 1, got {self.n_reference_points}")
        if self.max_frames < 1:
            raise ConfigError(f"metrics.max_frames must be >= 1, got {self.max_frames}")
        if self.frame_stride is not None and self.frame_stride < 1:
            raise ConfigError(f"metrics.frame_stride must be >= 1 or None, got {self.frame_stride}")
        if not self.gt_points_radius_m > 0:
            raise ConfigError(f"metrics.gt_points_radius_m must be > 0 m, got {self.gt_points_radius_m}")
        if not self.time_tolerance_s >= 0:
            raise ConfigError(f"metrics.time_tolerance_s must be >= 0 s, got {self.time_tolerance_s}")


# ----------------------------------------------------------------------------- pure measures
def frame_stride(n_frames: int, max_frames: int, stride: int | None = None) -> int:
    """The stride that evaluates at most ``max_frames`` of ``n_frames`` (or ``stride`` if given)."""
    if stride is not None:
        return int(stride)
    return max(1, math.ceil(n_frames / max_frames))


def position_rmse(p_est: np.ndarray, p_gt: np.ndarray) -> float:
    """RMSE (m) of positions (N,3) against (N,3): the absolute trajectory error, no alignment."""
    return float(np.sqrt(np.mean(np.sum((p_est - p_gt) ** 2, axis=-1))))


def mean_joint_error(x_est: np.ndarray, x_gt: np.ndarray) -> float:
    """Mean over frames and joints of ``||x_est - x_gt||`` (m), for (N,J,3) each."""
    return float(np.mean(np.linalg.norm(x_est - x_gt, axis=-1)))


def one_sided_chamfer(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Per frame, the mean over ``src`` points (F,A,3) of the distance to the nearest ``dst``
    point (F,B,3), brute force (for small sets such as joints); returns (F,) m."""
    out = np.empty(src.shape[0])
    step = max(1, _CHUNK_POINTS // max(1, src.shape[1] * dst.shape[1]))
    for i in range(0, src.shape[0], step):
        d = np.linalg.norm(src[i:i + step, :, None, :] - dst[i:i + step, None, :, :], axis=-1)
        out[i:i + step] = d.min(axis=2).mean(axis=1)
    return out


def object_chamfer(p_object: np.ndarray, T_world_est: np.ndarray, T_world_gt: np.ndarray,
                   tree_object: cKDTree) -> np.ndarray:
    """E_obj per frame (F,) m: the model points ``p_object`` (M,3, object frame) carried by the
    estimated poses (F,4,4), expressed in the true object frame ``inv(T_gt) T_est``, against a
    KD-tree of the true object's points in its own frame (so the tree is built once)."""
    D = invert_pose(T_world_gt) @ T_world_est
    out = np.empty(D.shape[0])
    step = max(1, _CHUNK_POINTS // len(p_object))
    for i in range(0, D.shape[0], step):
        Di = D[i:i + step]
        q = p_object[None] @ np.swapaxes(Di[:, :3, :3], 1, 2) + Di[:, None, :3, 3]
        d, _ = tree_object.query(q.reshape(-1, 3), workers=-1)
        out[i:i + step] = d.reshape(q.shape[:2]).mean(axis=1)
    return out


def pose_error(T_est: np.ndarray, T_gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error (m) of the frame origin and rotation angle (rad) of R_gt^T R_est, (...)."""
    pos = np.linalg.norm(T_est[..., :3, 3] - T_gt[..., :3, 3], axis=-1)
    rot = rotation_angle(np.swapaxes(T_gt[..., :3, :3], -1, -2) @ T_est[..., :3, :3])
    return pos, rot


def contact_point_in_object(T_world_object: np.ndarray, p_world_hand: np.ndarray) -> np.ndarray:
    """``p_object_contact`` (3,) m: the mean over frames of ``inv(T_world_object) p_world_hand``
    for poses (F,4,4) and hand positions (F,3)."""
    return transform_points(invert_pose(T_world_object), p_world_hand).mean(axis=0)


def contact_gaps(p_world_hand: np.ndarray, T_world_object: np.ndarray,
                 p_object_contact: np.ndarray) -> np.ndarray:
    """``||hand - T_world_object p_object_contact||`` per frame (F,) m."""
    return np.linalg.norm(p_world_hand - transform_points(T_world_object, p_object_contact), axis=-1)


def hinge_violation(T_world_object: np.ndarray, hinge: Hinge) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: distance (m) of the carried hinge point from the hinge axis line, and tilt (rad)
    of the carried axis. The hinge point and axis are fixed in the object frame of the first pose."""
    a = np.asarray(hinge.axis, np.float64)
    a = a / np.linalg.norm(a)
    h = np.asarray(hinge.point, np.float64)
    T0_inv = invert_pose(T_world_object[0])
    v = transform_points(T_world_object, transform_points(T0_inv, h)) - h
    dist = np.linalg.norm(v - (v @ a)[:, None] * a, axis=-1)
    a_t = T_world_object[:, :3, :3] @ (T0_inv[:3, :3] @ a)
    tilt = np.arccos(np.clip(a_t @ a, -1.0, 1.0))
    return dist, tilt


def drag_violation(T_world_object: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: height change (m, signed) of the object origin against the first frame, and the
    roll/pitch change (rad): the tilt of world z by R_t R_0^T (zero for a pure yaw)."""
    dz = T_world_object[:, 2, 3] - T_world_object[0, 2, 3]
    c = T_world_object[:, 2, :3] @ T_world_object[0, 2, :3]  # (R_t R_0^T)[2, 2]
    return dz, np.arccos(np.clip(c, -1.0, 1.0))


def static_violation(T_world_object: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: translation (m) and rotation (rad) change against the first frame."""
    return pose_error(T_world_object, T_world_object[:1])


def mean_jerk(p: np.ndarray, dt: float) -> float:
    """Mean over frames of ``||third difference of p / dt^3||`` (m/s^3) for positions (N,3), N>=4."""
    return float(np.mean(np.linalg.norm(np.diff(p, n=3, axis=0), axis=-1)) / dt ** 3)


# ----------------------------------------------------------------------------- the report
class _Report:
    """Collects values; a None (or non-finite) value gets a reason under its dotted path."""

    def __init__(self):
        self.reasons: dict[str, str] = {}

    def put(self, d: dict, key: str, value, path: str, reason: str | None = None) -> None:
        if value is not None and not isinstance(value, (int, str, bool)):
            value = float(value)
            if not math.isfinite(value):
                reason, value = f"not finite ({reason or 'numerical failure'})", None
        d[key] = value
        if value is None:
            self.reasons[path] = reason or "not available"


def _mean(values: list) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def _check_result(result: SolveResult, capture: Capture, tol: float) -> None:
    n, m = capture.body.n_frames, result.body.n_frames
    if m != n:
        raise SolverError(f"result of solver '{result.solver}' has {m} body frames, the capture "
                          f"'{capture.meta.name}' has {n}: every solver must return every body frame")
    dt = np.abs(np.asarray(result.t, np.float64) - capture.body.t)
    if not dt.max() <= tol:
        k = int(np.argmax(dt > tol)) if np.isfinite(dt).all() else int(np.argmax(~np.isfinite(dt)))
        raise SolverError(f"result of solver '{result.solver}': body clock differs from the capture's "
                          f"at frame {k} ({result.t[k]!r} s vs {capture.body.t[k]!r} s, tolerance {tol:g} s)")
    for role in JITTER_ROLES + ("head",):
        if role not in result.roles:
            raise SolverError(f"result of solver '{result.solver}' names no joint for role '{role}'")
        if result.roles[role] not in result.body.joint_names:
            raise SolverError(f"result of solver '{result.solver}': role '{role}' names joint "
                              f"'{result.roles[role]}', which its body does not have")
    for name in capture.objects:
        if name not in result.objects:
            raise SolverError(f"result of solver '{result.solver}' has no poses of object '{name}' "
                              f"(a pose at every body frame is required)")
        T = np.asarray(result.objects[name])
        if T.shape != (n, 4, 4):
            raise SolverError(f"result of solver '{result.solver}': object '{name}' poses have shape "
                              f"{T.shape}, expected ({n}, 4, 4)")
        bad = ~np.isfinite(T).all(axis=(1, 2))
        if bad.any():
            raise SolverError(f"result of solver '{result.solver}': object '{name}' pose is not finite "
                              f"at frame {int(np.argmax(bad))}")
    x = result.joint_positions
    bad = ~np.isfinite(x).all(axis=(1, 2))
    if bad.any():
        raise SolverError(f"result of solver '{result.solver}': body is not finite at frame "
                          f"{int(np.argmax(bad))}")


def _check_gt(capture: Capture) -> None:
    gt, n = capture.gt, capture.body.n_frames
    if gt.body.n_frames != n or np.abs(gt.body.t - capture.body.t).max() > 1e-6:
        raise CaptureError("gt/body.npz", f"must hold the {n} frames of body.npz on the same clock "
                                          f"(has {gt.body.n_frames})", key="t")
    for role, joint in capture.meta.body_roles.items():
        if joint not in gt.body.joint_names:
            raise CaptureError("gt/body.npz", f"has no joint '{joint}' (role '{role}' of meta.json)",
                               key="joint_names")
    for name, (t, T) in gt.objects.items():
        if T.shape != (n, 4, 4):
            raise CaptureError(f"gt/objects/{name}.npz", f"must hold a pose at each of the {n} body "
                                                         f"frames, has shape {T.shape}", key="T_world_object")


def _interval_frames(t: np.ndarray, start: float, end: float) -> np.ndarray:
    return np.flatnonzero((t >= start - 1e-9) & (t <= end + 1e-9))


def _cloud_frames(points_dir: Path | None) -> np.ndarray:
    """Body-frame indices of the ``gt/points/frame_<index>.npy`` files, sorted."""
    if points_dir is None or not Path(points_dir).is_dir():
        return np.zeros(0, np.int64)
    idx = []
    for f in Path(points_dir).glob("frame_*.npy"):
        try:
            idx.append(int(f.stem[len("frame_"):]))
        except ValueError:
            continue
    return np.array(sorted(idx), np.int64)


def _cloud_chamfer(capture: Capture, frames: np.ndarray, p_object: np.ndarray, T_est: np.ndarray,
                   T_gt: np.ndarray, tree_object: cKDTree, radius: float) -> np.ndarray:
    """E_obj per frame (F,) m against the gt cloud points within ``radius`` of the true object
    (found with the model's KD-tree in the object frame); NaN where the cloud holds none."""
    out = np.full(len(frames), np.nan)
    for k, i in enumerate(frames):
        cloud = capture.gt.frame_points(int(i))
        T_object_world = invert_pose(T_gt[i])
        local = transform_points(T_object_world, cloud[np.isfinite(cloud).all(axis=1)])
        near, _ = tree_object.query(local, distance_upper_bound=radius)
        mine = local[np.isfinite(near)]
        if len(mine):
            q = transform_points(T_object_world @ T_est[i], p_object)
            out[k] = cKDTree(mine).query(q, workers=-1)[0].mean()
    return out


@dataclass
class _Context:
    """What every step of :func:`evaluate` reads: the clock, the frames, positions and config."""

    capture: Capture
    result: SolveResult
    cfg: MetricsConfig
    rep: _Report
    info: dict
    frames: np.ndarray             # strided body frames of the per-frame Chamfer measures
    x_est: np.ndarray              # (N,J,3) m, W
    role_est: dict[str, np.ndarray]
    x_gt: np.ndarray | None = None
    role_gt: dict[str, np.ndarray] | None = None

    @property
    def t(self) -> np.ndarray:
        return self.capture.body.t

    @property
    def gt(self):
        return self.capture.gt

    def strided(self, idx: np.ndarray) -> np.ndarray:
        return idx[::frame_stride(len(idx), self.cfg.max_frames, self.cfg.frame_stride)]


_NO_GT = "the capture has no gt/ (ground truth)"


def _body_measures(c: _Context, overall: dict) -> None:
    """head_ate_m, root_ate_m, mpjpe_cm, e_body_cm."""
    rep = c.rep
    if c.gt is None:
        for key in ("head_ate_m", "root_ate_m", "mpjpe_cm", "e_body_cm"):
            rep.put(overall, key, None, f"overall.{key}", _NO_GT)
        return
    for key, role in (("head_ate_m", "head"), ("root_ate_m", "root")):
        rep.put(overall, key, position_rmse(c.role_est[role], c.role_gt[role]), f"overall.{key}")
    names_e, names_g = c.result.body.joint_names, c.gt.body.joint_names
    common = [n for n in names_e if n in names_g]
    if tuple(names_e) == tuple(names_g):
        c.info["mpjpe_joints"] = f"all {len(common)} joints"
    else:
        c.info["mpjpe_joints"] = (f"{len(common)} joints common by name (result has {len(names_e)}, "
                                  f"truth {len(names_g)}): {', '.join(common)}")
        log.warning("mpjpe over the %d joints common by name only", len(common))
    if common:
        ie = [names_e.index(n) for n in common]
        ig = [names_g.index(n) for n in common]
        rep.put(overall, "mpjpe_cm", 100.0 * mean_joint_error(c.x_est[:, ie], c.x_gt[:, ig]),
                "overall.mpjpe_cm")
    else:
        rep.put(overall, "mpjpe_cm", None, "overall.mpjpe_cm", "result and truth share no joint name")
    rep.put(overall, "e_body_cm", 100.0 * one_sided_chamfer(c.x_est[c.frames], c.x_gt[c.frames]).mean(),
            "overall.e_body_cm")
    c.info["e_body_points"] = "joints"


def _e_obj(c: _Context, name: str, T_est: np.ndarray, T_gt: np.ndarray, contact_idx: np.ndarray,
           cloud_frames: np.ndarray, o: dict, oi: dict) -> None:
    """e_obj_cm over the strided frames and e_obj_contact_cm over the contact frames, in one pass."""
    obj, cfg, path = c.capture.objects[name], c.cfg, f"objects.{name}"
    p_obj = obj.model.sample_points(cfg.n_model_points, seed=cfg.seed)
    tree = cKDTree(np.vstack([p_obj, obj.model.sample_points(cfg.n_reference_points, seed=cfg.seed + 1)]))
    if len(cloud_frames):
        oi["e_obj_reference"] = "gt_points"
        sets = {"e_obj_cm": c.strided(cloud_frames),
                "e_obj_contact_cm": c.strided(np.intersect1d(cloud_frames, contact_idx))}
        both = np.union1d(*sets.values())
        d = _cloud_chamfer(c.capture, both, p_obj, T_est, T_gt, tree, cfg.gt_points_radius_m)
    else:
        oi["e_obj_reference"] = "gt_model"
        sets = {"e_obj_cm": c.frames, "e_obj_contact_cm": c.strided(contact_idx)}
        both = np.union1d(*sets.values())
        d = object_chamfer(p_obj, T_est[both], T_gt[both], tree)
    for key, idx in sets.items():
        di = d[np.searchsorted(both, idx)]
        ok = np.isfinite(di)
        oi[key.replace("_cm", "_frames")] = int(ok.sum())
        if len(idx) == 0:  # only the contact set can be empty
            why = (f"object '{name}' has no contact frames" if len(contact_idx) == 0 else
                   f"no gt point cloud falls in the contact frames of '{name}'")
        else:  # only clouds can miss the object
            why = (f"none of the {len(idx)} gt point clouds holds points within "
                   f"{cfg.gt_points_radius_m} m of the true '{name}'")
        c.rep.put(o, key, 100.0 * di[ok].mean() if ok.any() else None, f"{path}.{key}", why)


def _interactions(c: _Context, name: str, T_est: np.ndarray, T_gt: np.ndarray | None, why_gt: str,
                  out: list) -> tuple[list, list, list]:
    """Per contact interval of ``name``: end pose error and contact gap, into ``out`` at the
    interval's index in ``capture.contacts``. Returns the end position
    errors (cm), end rotation errors (deg) and the gap samples (m) of every hand and frame."""
    rep, end_pos, end_rot, gaps = c.rep, [], [], []
    for i, iv in enumerate(c.capture.contacts):
        if iv.object != name:
            continue
        it = out[i] = {"object": name, "hands": iv.hands, "start": float(iv.start), "end": float(iv.end)}
        ipath = f"interactions[{i}]"
        idx = _interval_frames(c.t, iv.start, iv.end)
        if not len(idx):
            for key in ("end_frame", "obj_end_pos_cm", "obj_end_rot_deg", "contact_gap_cm"):
                rep.put(it, key, None, f"{ipath}.{key}", "the interval holds no body frame")
            continue
        it["end_frame"] = int(idx[-1])
        if T_gt is None:
            rep.put(it, "obj_end_pos_cm", None, f"{ipath}.obj_end_pos_cm", why_gt)
            rep.put(it, "obj_end_rot_deg", None, f"{ipath}.obj_end_rot_deg", why_gt)
        else:
            pos, rot = pose_error(T_est[idx[-1]], T_gt[idx[-1]])
            end_pos.append(100.0 * float(pos))
            end_rot.append(float(np.rad2deg(rot)))
            rep.put(it, "obj_end_pos_cm", end_pos[-1], f"{ipath}.obj_end_pos_cm")
            rep.put(it, "obj_end_rot_deg", end_rot[-1], f"{ipath}.obj_end_rot_deg")
        g = []
        for role in iv.hand_roles:
            if T_gt is not None:  # where the true hand held the object
                p_object_contact = contact_point_in_object(T_gt[idx], c.role_gt[role][idx])
            else:  # internal consistency: where the estimated hand held it on average
                p_object_contact = contact_point_in_object(T_est[idx], c.role_est[role][idx])
            g.append(contact_gaps(c.role_est[role][idx], T_est[idx], p_object_contact))
        gaps.append(np.concatenate(g))
        rep.put(it, "contact_gap_cm", 100.0 * gaps[-1].mean(), f"{ipath}.contact_gap_cm")
    return end_pos, end_rot, gaps


def _constraint(c: _Context, name: str, T_est: np.ndarray, o: dict, oi: dict) -> None:
    """constraint_violation_{mm,deg} (mean) and _max_ of the object's motion class."""
    obj, path = c.capture.objects[name], f"objects.{name}"
    if obj.motion == "hinge" and obj.hinge is not None:
        kind, (lin, ang) = "hinge: hinge point off its axis, axis tilt", hinge_violation(T_est, obj.hinge)
    elif obj.motion == "drag":
        kind, (lin, ang) = "drag: height change, roll/pitch change", drag_violation(T_est)
    elif obj.motion == "static":
        kind, (lin, ang) = "static: translation and rotation change", static_violation(T_est)
    else:
        kind = lin = ang = None
    oi["constraint"] = kind or f"{obj.motion}: none"
    why = f"a '{obj.motion}' object has no motion constraint"
    lin_mm = 1000.0 * np.abs(lin) if kind else None
    ang_deg = np.rad2deg(ang) if kind else None
    for key, v in (("constraint_violation_mm", lin_mm), ("constraint_violation_deg", ang_deg)):
        c.rep.put(o, key, v.mean() if kind else None, f"{path}.{key}", why)
        mkey = key.replace("violation_", "violation_max_")
        c.rep.put(o, mkey, v.max() if kind else None, f"{path}.{mkey}", why)


def _object_measures(c: _Context, overall: dict) -> tuple[dict, list]:
    """Per object: E_obj, end pose errors, contact gaps, constraints; then their overall values."""
    gt, rep, N = c.gt, c.rep, len(c.t)
    objects, interactions = {}, [None] * len(c.capture.contacts)  # in the order of contacts.json
    use_clouds = gt is not None and c.cfg.use_gt_points
    cloud_frames = _cloud_frames(gt.points_dir) if use_clouds else np.zeros(0, np.int64)
    cloud_frames = cloud_frames[cloud_frames < N]
    end_pos_all, end_rot_all, gaps_all = [], [], []
    for name, obj in c.capture.objects.items():
        o, path = {}, f"objects.{name}"
        T_est = np.asarray(c.result.objects[name], np.float64)
        T_gt = gt.objects[name][1] if (gt is not None and name in gt.objects) else None
        why_gt = _NO_GT if gt is None else f"gt/ has no poses of object '{name}'"
        mine = [iv for iv in c.capture.contacts if iv.object == name]
        contact_idx = (np.unique(np.concatenate([_interval_frames(c.t, iv.start, iv.end) for iv in mine]))
                       if mine else np.zeros(0, np.int64))
        oi = c.info["objects"][name] = {"motion": obj.motion, "n_interactions": len(mine)}

        if T_gt is None:
            rep.put(o, "e_obj_cm", None, f"{path}.e_obj_cm", why_gt)
            rep.put(o, "e_obj_contact_cm", None, f"{path}.e_obj_contact_cm", why_gt)
        else:
            _e_obj(c, name, T_est, T_gt, contact_idx, cloud_frames, o, oi)

        end_pos, end_rot, gaps = _interactions(c, name, T_est, T_gt, why_gt, interactions)
        none_why = f"object '{name}' has no contact intervals"
        why_end = (why_gt if T_gt is None else "no interval holds a body frame") if mine else none_why
        rep.put(o, "obj_end_pos_cm", _mean(end_pos), f"{path}.obj_end_pos_cm", why_end)
        rep.put(o, "obj_end_rot_deg", _mean(end_rot), f"{path}.obj_end_rot_deg", why_end)
        g = 100.0 * np.concatenate(gaps) if gaps else None
        rep.put(o, "contact_gap_cm", g.mean() if gaps else None, f"{path}.contact_gap_cm", none_why)
        rep.put(o, "contact_gap_max_cm", g.max() if gaps else None, f"{path}.contact_gap_max_cm", none_why)
        oi["contact_reference"] = "gt" if T_gt is not None else "estimate"
        end_pos_all += end_pos
        end_rot_all += end_rot
        gaps_all += gaps

        _constraint(c, name, T_est, o, oi)
        objects[name] = o

    for i, iv in enumerate(c.capture.contacts):
        if interactions[i] is None:  # an interval of an object the capture does not hold
            it = interactions[i] = {"object": iv.object, "hands": iv.hands, "start": float(iv.start),
                                    "end": float(iv.end)}
            for key in ("end_frame", "obj_end_pos_cm", "obj_end_rot_deg", "contact_gap_cm"):
                rep.put(it, key, None, f"interactions[{i}].{key}", f"the capture has no object '{iv.object}'")
    vals = [o["e_obj_cm"] for o in objects.values()]
    no_obj = "the capture has no objects"
    rep.put(overall, "e_obj_cm", _mean(vals), "overall.e_obj_cm",
            no_obj if not objects else _NO_GT if gt is None else "no object has an E_obj value")
    rep.put(overall, "e_obj_contact_cm", _mean([o["e_obj_contact_cm"] for o in objects.values()]),
            "overall.e_obj_contact_cm",
            no_obj if not objects else _NO_GT if gt is None else "no object has an E_obj value in contact frames")
    if any(v is None for v in vals) and any(v is not None for v in vals):
        c.info["e_obj_cm_objects"] = [n for n, o in objects.items() if o["e_obj_cm"] is not None]
    why_end = ("the capture has no contact intervals" if not c.capture.contacts else
               _NO_GT if gt is None else "no contact interval has ground truth of its object")
    rep.put(overall, "obj_end_pos_cm", _mean(end_pos_all), "overall.obj_end_pos_cm", why_end)
    rep.put(overall, "obj_end_rot_deg", _mean(end_rot_all), "overall.obj_end_rot_deg", why_end)
    g = 100.0 * np.concatenate(gaps_all) if gaps_all else None
    why = "the capture has no contact intervals"
    rep.put(overall, "contact_gap_cm", g.mean() if gaps_all else None, "overall.contact_gap_cm", why)
    rep.put(overall, "contact_gap_max_cm", g.max() if gaps_all else None, "overall.contact_gap_max_cm", why)
    c.info["contact_reference"] = "gt" if gt is not None else "estimate (no gt/: measures sliding only)"
    why_c = "no object has a motion constraint (drag, hinge or static)"
    for key in ("constraint_violation_mm", "constraint_violation_deg"):
        rep.put(overall, key, _mean([o[key] for o in objects.values()]), f"overall.{key}", why_c)
        mkey = key.replace("violation_", "violation_max_")
        maxima = [o[mkey] for o in objects.values() if o[mkey] is not None]
        rep.put(overall, mkey, max(maxima) if maxima else None, f"overall.{mkey}", why_c)
    return objects, interactions


def _jitter(c: _Context, overall: dict) -> None:
    """jitter, jitter_gt (m/s^3) and jitter_ratio of root and hand positions."""
    N, rep = len(c.t), c.rep
    if N < 4:
        for key in ("jitter", "jitter_gt", "jitter_ratio"):
            rep.put(overall, key, None, f"overall.{key}",
                    f"jerk needs at least 4 frames, the capture has {N}")
        return
    dt = float(np.median(np.diff(c.t)))
    jit = float(np.mean([mean_jerk(c.role_est[r], dt) for r in JITTER_ROLES]))
    rep.put(overall, "jitter", jit, "overall.jitter")
    jit_gt = float(np.mean([mean_jerk(c.role_gt[r], dt) for r in JITTER_ROLES])) if c.gt else None
    rep.put(overall, "jitter_gt", jit_gt, "overall.jitter_gt", _NO_GT)
    rep.put(overall, "jitter_ratio", jit / jit_gt if (jit_gt is not None and jit_gt > 0) else None,
            "overall.jitter_ratio", _NO_GT if jit_gt is None else "the truth has zero jerk")


def _runtime(c: _Context) -> dict:
    """runtime_s (sum of the stage times), fps (body frames per second of it), stages."""
    res, N = c.result, len(c.t)
    runtime = {"stages": {str(k): float(v) for k, v in res.stage_times.items()}}
    rt = res.runtime_s
    c.rep.put(runtime, "runtime_s", rt if res.stage_times else None, "runtime.runtime_s",
              "the result records no stage times")
    c.rep.put(runtime, "fps", N / rt if rt > 0 else None, "runtime.fps",
              "the result records no stage times" if not res.stage_times else "the run time is zero")
    return runtime


def evaluate(result: SolveResult, capture: Capture, config: MetricsConfig | None = None) -> dict:
    """Every measure of ``method.md`` for ``result`` on ``capture`` (see the module docstring).

    Returns a JSON-ready dict: ``overall`` {measure: value}, ``objects`` {name: {measure: value}},
    ``interactions`` (one entry per contact interval: object, hands, start, end, end_frame,
    obj_end_pos_cm, obj_end_rot_deg, contact_gap_cm), ``runtime`` {runtime_s, fps, stages},
    ``info`` (which joints, references, constraints and frames were used), ``reasons`` {dotted
    path of a null: why} and ``config``. Raises :class:`SolverError` when the result does not hold
    the capture's body frames or every object's poses, :class:`CaptureError` when ``gt/`` does not.
    """
    cfg = config or MetricsConfig()
    t0 = time.perf_counter()
    _check_result(result, capture, cfg.time_tolerance_s)
    gt = capture.gt
    if gt is not None:
        _check_gt(capture)
    N = capture.body.n_frames
    stride = frame_stride(N, cfg.max_frames, cfg.frame_stride)
    info = {"n_frames": N, "solver": result.solver, "ground_truth": gt is not None,
            "chamfer_frame_stride": stride, "objects": {}}
    roles = ("root", "head") + HAND_ROLES
    x_est = result.joint_positions
    c = _Context(capture, result, cfg, _Report(), info, np.arange(0, N, stride), x_est,
                 {r: x_est[:, result.body.joint_index(result.roles[r])] for r in roles})
    if gt is not None:
        c.x_gt = body_fk(gt.body)[0]
        c.role_gt = {r: c.x_gt[:, gt.body.joint_index(capture.meta.body_roles[r])] for r in roles}

    overall: dict = {}
    _body_measures(c, overall)
    objects, interactions = _object_measures(c, overall)
    _jitter(c, overall)
    runtime = _runtime(c)

    extra = [n for n in result.objects if n not in capture.objects]
    if extra:
        info["ignored_result_objects"] = extra
    conf = asdict(cfg)
    conf["frame_stride_used"] = stride
    log.info("evaluated %s on %s (%d frames, %d objects) in %.2f s", result.solver, capture.meta.name,
             N, len(objects), time.perf_counter() - t0)
    return {"overall": overall, "objects": objects, "interactions": interactions, "runtime": runtime,
            "info": info, "reasons": c.rep.reasons, "config": conf}

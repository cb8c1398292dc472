"""The small pure steps of the HOPS reference pipeline (:mod:`~hops_graph.reference.hops`): the
body mapped to the world, the head's camera control points, the XY correction of step 5, the
contact relocation and its spread with F_tr, the hps-vol interpolation, the hinge projection and
the joints F_theta may bend."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation, Slerp

from ..core.capture import BodyStream, Capture
from ..core.geometry import make_pose, matrix_to_rotvec, nearest_index, rot_z, rotvec_to_matrix
from .registration import RegistrationResult
from .tape import TapeConfig, run_tape


def body_in_world(body: BodyStream, T_world_imu: np.ndarray) -> BodyStream:
    """The IMU body mapped by X^WZ: root rotation and translation expressed in W."""
    R_root = T_world_imu[:3, :3] @ rotvec_to_matrix(body.local_rotvec[:, 0])
    rv = body.local_rotvec.copy()
    rv[:, 0] = matrix_to_rotvec(R_root)
    tr = body.root_translation @ T_world_imu[:3, :3].T + T_world_imu[:3, 3]
    return BodyStream(body.t, body.joint_names, body.parents, body.offsets, rv, tr)


def camera_head_controls(capture: Capture, reg: RegistrationResult, gate: float) -> np.ndarray:
    """Control points (N,2) for the head's XY path: the head position implied by each gated camera
    localization (T_world_camera @ inv(X^IC)), at the nearest body frame; NaN rows elsewhere."""
    cam = capture.camera
    t_body = capture.body.t
    ok = cam.gated(gate)
    ctrl = np.full((len(t_body), 2), np.nan)
    if not ok.any():
        return ctrl
    T_head = cam.T_world_camera[ok] @ np.linalg.inv(reg.T_head_camera)
    tb = cam.t[ok] + reg.camera_time_offset_s
    inside = (tb >= t_body[0]) & (tb <= t_body[-1])
    ctrl[nearest_index(t_body, tb[inside])] = T_head[inside, :2, 3]
    return ctrl


def apply_xy_correction(body: BodyStream, old_xy: np.ndarray, new_xy: np.ndarray) -> BodyStream:
    """Step 5: shift the root by the XY change of a bent path and turn it about z by the change of
    the path's heading, frame by frame (Δγ_i = r̂_i - r_i, Δα_i = angle(v̂_i, v_i))."""
    d = new_xy - old_xy
    v = np.diff(old_xy, axis=0)
    vh = np.diff(new_xy, axis=0)
    ang = np.arctan2(v[:, 0] * vh[:, 1] - v[:, 1] * vh[:, 0], (v * vh).sum(axis=1))
    dalpha = np.concatenate([ang[:1], ang]) if len(ang) else np.zeros(len(old_xy))
    rv = body.local_rotvec.copy()
    rv[:, 0] = matrix_to_rotvec(rot_z(dalpha) @ rotvec_to_matrix(rv[:, 0]))
    tr = body.root_translation.copy()
    tr[:, :2] += d
    return replace(body, local_rotvec=rv, root_translation=tr)


def relocate_hands(hands: np.ndarray, object_points: np.ndarray, iterations: int = 300,
                   k_nearest: int = 20, xy_only: bool = True) -> np.ndarray:
    """r_offset (3,): the shift that brings the hands (H,3) onto the object: ``iterations`` times,
    move them by the mean offset to their ``k_nearest`` object points (sec. 4.2)."""
    tree = cKDTree(object_points)
    k = min(k_nearest, len(object_points))
    offset = np.zeros(3)
    for _ in range(iterations):
        _, idx = tree.query(hands + offset, k=k)
        idx = np.asarray(idx).reshape(len(hands), -1)
        step = (object_points[idx].mean(axis=1) - (hands + offset)).mean(axis=0)
        if xy_only:
            step[2] = 0.0
        offset += step
        if np.linalg.norm(step) < 1e-7:
            break
    return offset


def spread_offset(path_xy: np.ndarray, s: int, e: int, offset_xy: np.ndarray, window: int,
                  tape: TapeConfig, record: list | None = None) -> np.ndarray:
    """The XY path with the frames of an interaction [s, e] moved by ``offset_xy``, the change
    spread with F_tr from one control point over ``window`` frames before s (a tape fixed at
    frame s - window, control point at s) and, mirrored, after e. Frames farther away keep their
    place; the windows' tapes are anchored at their far end (``first-point``)."""
    out = path_xy.copy()
    n = len(path_xy)
    win_tape = replace(tape, anchor="first-point")
    a = max(0, s - window)
    if s - a >= 2:
        ctrl = np.full((s - a + 1, 2), np.nan)
        ctrl[-1] = path_xy[s] + offset_xy
        out[a:s + 1] = _bend(path_xy[a:s + 1], ctrl, win_tape, record, "relocation.tape")
    else:
        out[a:s + 1] += offset_xy
    reached = out[s] - path_xy[s]
    out[s:e + 1] = path_xy[s:e + 1] + reached
    b = min(n - 1, e + window)
    if b - e >= 2:
        seg = path_xy[e:b + 1][::-1]
        ctrl = np.full((len(seg), 2), np.nan)
        ctrl[-1] = path_xy[e] + reached
        out[e:b + 1] = _bend(seg, ctrl, win_tape, record, "relocation.tape")[::-1]
    else:
        out[e:b + 1] = path_xy[e:b + 1] + reached
    return out


def interpolate_poses_linear(T_a: np.ndarray, T_b: np.ndarray, n: int) -> np.ndarray:
    """n poses (n,4,4) from T_a to T_b: linear in position, spherical (slerp) in rotation."""
    s = np.linspace(0.0, 1.0, n)
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([T_a[:3, :3], T_b[:3, :3]])))
    R = slerp(s).as_matrix()
    p = (1 - s)[:, None] * T_a[:3, 3] + s[:, None] * T_b[:3, 3]
    return make_pose(R, p)


def project_on_hinge_circle(points: np.ndarray, point: np.ndarray, axis: np.ndarray, radius: float) -> np.ndarray:
    """Points (K,3) moved radially (about the hinge axis) onto the circle of ``radius``."""
    axis = axis / np.linalg.norm(axis)
    rel = points - point
    along = rel @ axis
    radial = rel - np.outer(along, axis)
    norm = np.linalg.norm(radial, axis=1, keepdims=True)
    radial = np.where(norm > 1e-9, radial / np.maximum(norm, 1e-12) * radius, radial)
    return point + np.outer(along, axis) + radial


def _bend(points_xy: np.ndarray, control: np.ndarray, tape: TapeConfig, record: list | None = None,
          setting: str = "") -> np.ndarray:
    """F_tr with a tape's settings; ``record`` collects (``setting``, :class:`BendResult`) so that
    the solve reports the calls that stopped at their iteration cap once (:func:`_report_bends`)."""
    r = run_tape(points_xy, control, tape)
    if record is not None:
        record.append((setting, r))
    return r.path



def arm_chain_joints(parents: np.ndarray, hand_joints: list[int]) -> np.ndarray:
    """The joints F_theta may bend (supp. 7: hands, arms, shoulders, pelvis) for any skeleton: each
    hand joint, its children, and its ancestors up to (not including) the first joint where the
    tree branches (the chest), plus the root."""
    parents = np.asarray(parents)
    n_children = np.bincount(parents[parents >= 0], minlength=len(parents))
    out = {0}
    for h in hand_joints:
        out.update(np.flatnonzero(parents == h).tolist())
        out.add(int(h))
        j = int(parents[h])
        while j > 0 and n_children[j] <= 1:
            out.add(j)
            j = int(parents[j])
    return np.array(sorted(out), dtype=np.int64)


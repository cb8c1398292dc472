"""Ground truth driven by a recorded BVH clip (e.g. the CMU database's "pull a heavy object").

The body of the truth is the clip's own skeleton and motion (:func:`hops_graph.io.bvh.read_bvh`),
resampled to the configured rate (slerp of the joint rotations, linear root translation; a first
frame that is the reference T-pose is dropped). A contact interval is chosen in the clip (where
both hands are close together in front of the body, 0.25-1.3 m high, and moving; or
``ScenarioConfig.bvh_contact_s``), and a floor-bound crate with a pull handle is made to follow
the hands over it: the handle bar's position from the hands' midpoint, the yaw from the
left-right hand vector, both smoothed, held still for the first and last 0.3 s of the contact and
never moving outside it; the crate body sits behind the bar, clear of the legs (the crate's
design is :mod:`.bvh_crate`). When the hands
hold nothing (a walk), the crate is pushed like a cart ahead of the smoothed root path instead,
from 40 % of the clip to its end. Where the contact points would be out of reach, the interval
is shortened to the part that is in reach (or a ConfigError says so). The clip is rotated and
translated in XY to the place of the living room where its path and the crate's sweep keep the
most clearance. Finally both arms are corrected by IK
(:func:`~hops_graph.core.arm_ik.correct_arm_ik`, which keeps the recorded elbow swivel) so that
the wrists sit exactly on the crate's contact points, blending in and out over 0.4 s.

So that the head camera sees the resting crate from afar (>= 1.5 m) before and after the contact,
the clip gets a walk-in and a walk-out (:func:`walk_in_out`): its playback is time-warped to
start and end at rest (:func:`warp_times`, slow motion over the first and last ``RAMP_S`` s), and
the person first stands a few metres back along the head's view of the clip's first frame and
glides up to the clip's start, and after it backs away against the head's view of its last frame
and stands looking at the crate. The walks hold the clip's first/last pose and translate the root
(a gait-free glide: the feet slide, but the pose is continuous with the clip and the root meets it
at rest); the longest walk distance of ``WALK_DISTANCES_M`` that fits the room is used. The clip
itself (and so the contact) keeps the clip's own skeleton and motion.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.spatial.transform import Rotation, Slerp

from ..core.arm_ik import arms_onto_object
from ..core.capture import ContactInterval
from ..core.geometry import make_pose, matrix_to_rotvec, rot_z, rotvec_to_matrix, yaw_of
from ..core.kinematics import forward_kinematics_matrices
from ..errors import ConfigError
from ..io.bvh import read_bvh
from ..limits import MAX_SIM_DURATION_S
from .bvh_crate import CRATE_DEPTH, choose_contact, design_crate, target_reach
from .motion import ease, smootherstep, smootherstep_integral
from .clearance import ClearanceMap
from .scene import default_flat, room_points
from .truth import ContactTruth, ObjectTruth, Truth, check_contacts

log = logging.getLogger(__name__)

#: Hands blend from the recorded motion onto the contact points over this long, s.
BLEND_S = 0.4
#: The clip's playback speeds up from rest / slows down to rest over this long at its ends, s.
RAMP_S = 1.0
#: Walk-in and walk-out: the glided distances tried (longest first), m, and their cruise speed, m/s.
WALK_DISTANCES_M = (3.2, 2.8, 2.4, 2.0, 1.6)
WALK_SPEED_MPS = 0.9
#: Standing still before the walk-in, between the clip and the walk-out, and at the very end, s.
STAND_BEFORE_S, PAUSE_AFTER_S, STAND_END_S = 0.5, 0.4, 1.2


def warp_times(duration: float, rate_hz: float, ramp_s: float = RAMP_S) -> np.ndarray:
    """Clip times (from 0) to play at each output frame (``rate_hz``) so that playback starts and
    ends at rest: the playback rate rises from 0 to 1 over the first ``ramp_s`` s (smootherstep)
    and falls back to 0 over the last ``ramp_s``; each ramp plays ``ramp_s / 2`` s of the clip.
    The last output frame plays the clip's last frame exactly."""
    W = float(min(ramp_s, duration))
    total = duration + W
    n = int(np.floor(total * rate_hz + 1e-9)) + 1
    tau = np.arange(n) / rate_hz
    tau = tau * (total / tau[-1]) if n > 1 else tau  # end exactly at the clip's end
    up = W * (smootherstep_integral(tau / W) if W > 0 else np.zeros(n))
    down = duration - W * (smootherstep_integral((total - tau) / W) if W > 0 else np.zeros(n))
    mid = 0.5 * W + (tau - W)
    return np.clip(np.where(tau < W, up, np.where(tau > total - W, down, mid)), 0.0, duration)


def resample_clip(t: np.ndarray, rotvec: np.ndarray, root: np.ndarray, rate_hz: float,
                  tq: np.ndarray | None = None):
    """Joint rotations (slerp) and root translation (linear) at ``rate_hz`` from time ``t[0]``
    (or at the clip times ``tq`` from 0, e.g. :func:`warp_times`; the output clock stays
    ``k / rate_hz``)."""
    if tq is not None:
        tn = np.clip(np.asarray(tq, np.float64) + t[0], t[0], t[-1])
        J = rotvec.shape[1]
        out = np.empty((len(tn), J, 3))
        for j in range(J):
            out[:, j] = Slerp(t, Rotation.from_rotvec(rotvec[:, j]))(tn).as_rotvec()
        tr = np.column_stack([np.interp(tn, t, root[:, i]) for i in range(3)])
        return np.arange(len(tn)) / rate_hz, out, tr
    tn = np.arange(0.0, t[-1] - t[0] + 1e-9, 1.0 / rate_hz) + t[0]
    J = rotvec.shape[1]
    out = np.empty((len(tn), J, 3))
    for j in range(J):
        out[:, j] = Slerp(t, Rotation.from_rotvec(rotvec[:, j]))(tn).as_rotvec()
    tr = np.column_stack([np.interp(tn, t, root[:, i]) for i in range(3)])
    return tn - t[0], out, tr


def _place(room, root_xy: np.ndarray, outline_xy: np.ndarray, rng: np.random.Generator, warn: bool = True):
    """Yaw (rad) and translation (2,) that put the clip where it keeps the most clearance."""
    cm = ClearanceMap(room)
    pts_r = root_xy[:: max(1, len(root_xy) // 150)]
    pts_o = outline_xy[:: max(1, len(outline_xy) // 400)]
    c = np.concatenate([pts_r, pts_o]).mean(axis=0)
    sx, sy = room.size
    x_hi = room.partition_x if room.partition_x is not None else sx
    gx, gy = np.meshgrid(np.arange(0.8, x_hi - 0.8, 0.2), np.arange(0.8, sy - 0.8, 0.2), indexing="ij")
    g = np.column_stack([gx.ravel(), gy.ravel()])
    best = []
    for psi in np.deg2rad(np.arange(0.0, 360.0, 15.0)):
        Rm = rot_z(psi)[:2, :2]
        pr = (pts_r - c) @ Rm.T
        po = (pts_o - c) @ Rm.T
        cr = cm.clearance(g[:, None, :] + pr[None]).min(axis=1) - 0.3
        co = cm.clearance(g[:, None, :] + po[None]).min(axis=1) - 0.05
        score = np.minimum(cr, co)
        for i in np.argsort(-score)[:3]:
            best.append((float(score[i]), float(psi), g[i] - Rm @ c))
    top = max(s for s, _, _ in best)
    good = [b for b in best if b[0] >= top - 0.03]
    score, psi, tr = good[int(rng.integers(len(good)))]
    if score < 0 and warn:
        log.warning("the BVH clip does not fit the room with clearance (short by %.2f m)", -score)
    return psi, tr, score



def _glide(p0: np.ndarray, p1: np.ndarray, speed: float, rate_hz: float) -> np.ndarray:
    """Planar root positions (n,2) from ``p0`` (included) towards ``p1`` (excluded): an eased
    straight glide (zero velocity at both ends, ``speed`` m/s at cruise)."""
    d = float(np.linalg.norm(p1 - p0))
    ramp = 0.3
    n = max(2, int(round(d / (speed * (1.0 - ramp)) * rate_hz)))
    s = ease(np.arange(n) / n, ramp)
    return p0 + s[:, None] * (p1 - p0)


def _horizontal(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    v = np.asarray(v[:2], np.float64)
    nv = float(np.linalg.norm(v))
    return v / nv if nv > 1e-6 else np.asarray(fallback, np.float64)


def walk_in_out(rv: np.ndarray, root: np.ndarray, u_in: np.ndarray, u_out: np.ndarray, dist_m: float,
                rate_hz: float) -> tuple[np.ndarray, np.ndarray, int, int]:
    """The clip with a walk-in before and a walk-out after it: joint rotations (N,J,3), root
    translation (N,3), and the numbers of frames before and after the clip.

    The walk-in stands ``STAND_BEFORE_S`` at ``dist_m`` behind the clip's first root position
    (against the unit planar direction ``u_in``) and glides up to it; the walk-out pauses
    ``PAUSE_AFTER_S``, glides ``dist_m`` along ``u_out`` and stands ``STAND_END_S``. The body
    holds the clip's first (last) pose throughout, and the root keeps its height: a gait-free
    translation (the feet slide), whose pose is continuous with the clip by construction and whose
    root velocity is too, since the glide and the time-warped clip (:func:`warp_times`) both meet
    at rest."""
    s0, s1 = root[0, :2], root[-1, :2]
    p_in = s0 - dist_m * np.asarray(u_in, np.float64)
    p_out = s1 + dist_m * np.asarray(u_out, np.float64)
    xy_in = np.concatenate([np.repeat(p_in[None], int(round(STAND_BEFORE_S * rate_hz)), axis=0),
                            _glide(p_in, s0, WALK_SPEED_MPS, rate_hz)])
    xy_out = np.concatenate([np.repeat(s1[None], int(round(PAUSE_AFTER_S * rate_hz)), axis=0),
                             _glide(p_out, s1, WALK_SPEED_MPS, rate_hz)[::-1][:-1],
                             np.repeat(p_out[None], int(round(STAND_END_S * rate_hz)) + 1, axis=0)])
    a, b = len(xy_in), len(xy_out)
    root_in = np.column_stack([xy_in, np.full(a, root[0, 2])])
    root_out = np.column_stack([xy_out, np.full(b, root[-1, 2])])
    rv_all = np.concatenate([np.repeat(rv[:1], a, axis=0), rv, np.repeat(rv[-1:], b, axis=0)])
    return rv_all, np.concatenate([root_in, root, root_out]), a, b



def build_bvh_truth(path: str | Path, scenario: str, seed: int, cfg) -> Truth:
    """The truth of a BVH clip with a dragged crate following its hands (see the module docstring).
    ``scenario`` only names the result; the interaction is always a two-handed drag."""
    motion = read_bvh(path)
    body = motion.body
    rate = cfg.rate_hz
    t, rv, root = _clip_at_rate(path, body, rate)
    n_clip = len(t)
    parents, offsets, names = body.parents, body.offsets, body.joint_names
    roles = dict(motion.roles)
    il, ir = names.index(roles["left_hand"]), names.index(roles["right_hand"])
    x, Rw = forward_kinematics_matrices(parents, offsets, rotvec_to_matrix(rv), root)
    mode, k0, k1, how, q, spec, contacts = _contact_and_crate(path, cfg, t, x, Rw, parents, offsets, il, ir)
    u_in, u_out = _walk_directions(Rw, names.index(roles["head"]))

    # placement in the room (with the longest walks that fit)
    rng = np.random.default_rng(seed)
    story_rng, scene_rng = rng.spawn(2)
    room = default_flat()
    (rv, root, n_in, n_out), (psi, tr, score), walk_m = _place_with_walks(room, rv, root, u_in, u_out, spec, q,
                                                                           k0, k1, rate, story_rng)
    if score < 0:
        log.warning("the BVH clip does not fit the room with clearance (short by %.2f m)", -score)
    k0, k1 = k0 + n_in, k1 + n_in
    q = np.concatenate([np.repeat(q[:1], n_in, axis=0), q, np.repeat(q[-1:], n_out, axis=0)])
    t = np.arange(len(root)) / rate
    R, root, x, Rw, T_obj = _into_room(rv, root, q, psi, tr, parents, offsets, k0, k1)
    wrists = {role: names.index(roles[role]) for role in ("left_hand", "right_hand")}
    rv, reach = _arms_onto_crate(parents, offsets, x, Rw, R, wrists, T_obj, contacts, k0, k1, rate)

    interval = ContactInterval("crate", float(t[k0]), float(t[k1]), "both")
    obj = ObjectTruth("crate", "drag", spec.model(), T_obj)
    truth = Truth(name=f"bvh-{Path(path).stem}", t=t, joint_names=tuple(names), parents=np.asarray(parents).copy(),
                  offsets=np.asarray(offsets, np.float64).copy(), roles=roles, local_rotvec=rv,
                  root_translation=root, objects={"crate": obj},
                  contacts=[ContactTruth(interval, {r: p.copy() for r, p in contacts.items()})],
                  scene_points=room_points(room, cfg.scene_point_spacing_m, scene_rng))
    truth.extra = {
        "scenario": scenario, "seed": int(seed), "generator": "bvh", "source": str(path),
        "contact_choice": how, "object_follows": mode, "placement_yaw_deg": float(np.rad2deg(psi)),
        "placement_clearance_m": float(score), "max_reach_ratio": reach,
        "walk_in_out_m": float(walk_m),
        "segments": [{"kind": "walk-in", "start": 0.0, "end": float(t[n_in])},
                     {"kind": "clip", "start": float(t[n_in]), "end": float(t[n_in + n_clip - 1])},
                     {"kind": "walk-out", "start": float(t[n_in + n_clip - 1]), "end": float(t[-1])},
                     {"kind": "contact", "start": float(t[k0]), "end": float(t[k1])}],
        "interactions": [{"object": "crate", "kind": "pull", "hands": "both", "frames": [int(k0), int(k1)],
                          "start": float(t[k0]), "end": float(t[k1])}],
        "room": room.to_dict(),
    }
    if scenario not in ("drag-chair", "push-table"):
        log.warning("scenario '%s' with a BVH clip: the clip drives a two-handed drag of a crate", scenario)
    check_contacts(truth, tol_m=0.01)
    log.info("BVH truth from %s: %.1f s, contact %.2f-%.2f s (%s), crate %.2f x %.2f x %.2f m",
             path, t[-1], t[k0], t[k1], how, CRATE_DEPTH, spec.parts[0].size[1], spec.parts[0].size[2])
    return truth


def _clip_at_rate(path, body, rate: float):
    """The clip's times (from 0), joint rotation vectors and root translation at ``rate`` Hz,
    time-warped to start and end at rest (:func:`warp_times`); a first frame that is a reference
    T-pose (more than 20 deg from the next on some joint) is dropped. Raises ConfigError for a clip
    shorter than 2 s or longer than MAX_SIM_DURATION_S."""
    rv, root, t_src = body.local_rotvec, body.root_translation, body.t
    if body.n_frames > 2:  # a reference T-pose in frame 0 (CMU): drop it
        d = Rotation.from_rotvec(rv[0]).inv() * Rotation.from_rotvec(rv[1])
        if np.max(d.magnitude()) > np.deg2rad(20.0):
            rv, root, t_src = rv[1:], root[1:], t_src[1:]
    if t_src[-1] - t_src[0] < 2.0:
        raise ConfigError(f"{path}: the clip is {t_src[-1] - t_src[0]:.2f} s long; at least 2 s are needed")
    if t_src[-1] - t_src[0] > MAX_SIM_DURATION_S:
        raise ConfigError(f"{path}: the clip is {t_src[-1] - t_src[0]:.0f} s long; the simulator takes at most "
                          f"{MAX_SIM_DURATION_S:g} s (hops_graph.limits.MAX_SIM_DURATION_S)")
    return resample_clip(t_src, rv, root, rate, warp_times(float(t_src[-1] - t_src[0]), rate))


def _contact_and_crate(path, cfg, t, x, Rw, parents, offsets, il: int, ir: int):
    """The contact frames and the crate: ``(mode, k0, k1, how, q, spec, contacts)``. The contact is
    ``cfg.bvh_contact_s`` or :func:`~.bvh_crate.choose_contact`'s (then the middle half of the clip,
    pushing, as a second plan); where the contact points are out of reach the interval shrinks to
    its longest stretch in reach (up to 3 designs a plan). Raises ConfigError when none is in reach."""
    rate = cfg.rate_hz
    n = len(t)
    if cfg.bvh_contact_s is not None:
        a, b = (int(round(v * rate)) for v in cfg.bvh_contact_s)
        if not 0 <= a < b <= n - 1 or (b - a) / rate < 1.5:
            raise ConfigError(f"bvh_contact_s {cfg.bvh_contact_s} must lie within the clip (0-{t[-1]:.2f} s) "
                              "and span at least 1.5 s")
        k0, k1, how = a, b, "config"
    else:
        k0, k1, how = choose_contact(t, x, Rw[:, 0], il, ir, rate)
    plans = [(k0, k1, how, None)]
    if how != "middle":
        plans.append((n // 4, (3 * n) // 4, "middle", "body"))
    for k0, k1, how, mode in plans:
        for attempt in range(3):
            mode, k0, k1, q, spec, contacts = design_crate(x, Rw, parents, offsets, il, ir, k0, k1, how, rate, mode)
            reach = target_reach(x, q, contacts, parents, offsets, il, ir, k0, k1)
            if reach.max() <= 0.999:
                break
            # keep the longest stretch where the crate is within reach, and design it again
            lab, nlab = ndimage.label(reach <= 0.98)
            if nlab == 0:
                break
            sizes = ndimage.sum(np.ones_like(reach), lab, index=np.arange(1, nlab + 1))
            idx = np.flatnonzero(lab == int(np.argmax(sizes)) + 1)
            if (idx[-1] - idx[0]) / rate < 1.5:
                break
            k0, k1, how = k0 + int(idx[0]), k0 + int(idx[-1]), how + "+reach"
        if reach.max() <= 0.999:
            break
    if reach.max() > 0.999:
        raise ConfigError(f"{path}: no part of the clip lets both hands hold a floor-bound object (the contact "
                          f"points lie up to {reach.max():.2f} arm lengths from the shoulders); set "
                          "ScenarioConfig.bvh_contact_s to a part where the hands are low and in front of the body")
    return mode, k0, k1, how, q, spec, contacts


def _walk_directions(Rw: np.ndarray, ih: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit planar directions of the walk-in and the walk-out: along the head's view at the clip's
    first frame, towards the clip's start (so the resting crate comes into view from afar), and
    backing away from the clip's last position against the head's view at its last frame (so it
    stays in view)."""
    fwd0 = _horizontal(Rw[0, 0][:, 0], [1.0, 0.0])
    u_in = _horizontal(Rw[0, ih][:, 0], fwd0)
    u_out = -_horizontal(Rw[-1, ih][:, 0], _horizontal(Rw[-1, 0][:, 0], fwd0))
    return u_in, u_out


def _place_with_walks(room, rv, root, u_in, u_out, spec, q, k0: int, k1: int, rate: float, rng):
    """The clip with the longest walk-in and walk-out of WALK_DISTANCES_M that fits the room, and
    its placement: ``(walk_in_out(...), _place(...), distance m)``; the first distance whose
    placement keeps clearance, else the best one (a longer walk wins only by 0.1 m or more)."""
    outline = spec.outline()
    ow = []
    for k in range(k0, k1 + 1, max(1, (k1 - k0) // 30)):
        c, s = np.cos(q[k, 2]), np.sin(q[k, 2])
        ow.append(outline @ np.array([[c, s], [-s, c]]) + q[k, :2])
    ow = np.concatenate(ow)
    best = None
    for dist in WALK_DISTANCES_M:
        ext = walk_in_out(rv, root, u_in, u_out, dist, rate)
        placed = _place(room, ext[1][:, :2], ow, rng, warn=False)
        if best is None or placed[2] > best[1][2] + 0.1:
            best = (ext, placed, dist)
        if placed[2] >= 0.0:
            best = (ext, placed, dist)
            break
    return best


def _into_room(rv, root, q, psi: float, tr, parents, offsets, k0: int, k1: int):
    """The body and the crate turned by ``psi`` about z and shifted by ``tr`` (2,) in XY: local
    rotations R (N,J,3,3), root (N,3), forward kinematics (x, Rw), and the crate's poses
    T_obj (N,4,4), held at their contact-end values outside k0..k1."""
    n = len(root)
    R = rotvec_to_matrix(rv)
    P = rot_z(psi)
    root = root @ P.T
    root[:, :2] += tr
    R[:, 0] = P @ R[:, 0]
    x, Rw = forward_kinematics_matrices(parents, offsets, R, root)
    qxy = q[:, :2] @ P[:2, :2].T + tr
    T_obj = make_pose(rot_z(q[:, 2] + psi), np.column_stack([qxy, np.zeros(n)]))
    T_obj[: k0 + 1] = T_obj[k0].copy()
    T_obj[k1:] = T_obj[k1].copy()
    return R, root, x, Rw, T_obj


def _arms_onto_crate(parents, offsets, x, Rw, R, wrists, T_obj, contacts, k0: int, k1: int, rate: float):
    """Both arms onto the crate's contact points (in place on ``R``), blending in and out over
    BLEND_S: the rotation vectors (N,J,3) and each arm's largest reach ratio during the contact."""
    n = len(R)
    nb = int(round(BLEND_S * rate))
    k = np.arange(n)
    w = np.where(k < k0, smootherstep(1.0 - (k0 - k) / nb), np.where(k > k1, smootherstep(1.0 - (k - k1) / nb), 1.0))
    heading = yaw_of(Rw[:, 0])
    rr = arms_onto_object(parents, offsets, x, Rw, R, wrists, T_obj, contacts, w, heading)
    inside = (k >= k0) & (k <= k1)
    reach = {role: float(r[inside].max()) for role, r in rr.items()}
    return matrix_to_rotvec(R), reach

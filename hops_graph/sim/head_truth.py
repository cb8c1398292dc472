"""Truth driven by a real recorded head (or hand-held camera) trajectory.

``simulate --truth aria:PATH`` or ``--truth tum:PATH``: the head of the true body follows a real
trajectory (Project Aria machine-perception ``closed_loop_trajectory.csv``; a TUM trajectory file
``timestamp tx ty tz qx qy qz qw``), with a body fitted under it, an object on the path that the
person pushes for a while, and the scene from the recording's points where it has them (Aria's
``global_points.csv.gz``) or a plain floor and walls around the path (TUM). The sensors are then
simulated from this truth as usual (:func:`hops_graph.sim.sensors.simulate_sensors`).

How the body is fitted (the recording holds only the head):

1. the trajectory is resampled to ``ScenarioConfig.rate_hz`` (positions linearly, rotations by
   slerp), centred on the origin in XY and lifted so that its median height is
   :data:`HEAD_HEIGHT_M` (the recording's own world origin is arbitrary: Aria's is the first
   device pose), its height variations kept within +-:data:`HEIGHT_SPAN_M`;
2. the body walks on the head's XY path (the carrier a few cm behind the head), facing along
   the smoothed direction of travel (held while standing), with the simulator's gait, and looks
   ahead; for a TUM trajectory, whose camera frame is the standard optical one (z forward, y
   down), the head's orientation is the recording's; for Aria (device frame not tied to the
   wearer's face here) the head looks ahead as the simulator's bodies do;
3. the whole body is shifted, frame by frame, so that forward kinematics puts the head joint
   exactly on the recorded position: the head truth *is* the recording;
4. a cart (0.5 x 0.6 x 0.95 m, floor-bound, ``drag``) stands on the path where the walk is
   fastest over ``push_s`` seconds; the person pushes it with both hands over that stretch
   (the cart moves rigidly with the carrier's heading frame, the arms reach its handle by IK) and
   leaves it there.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from scipy import ndimage

from ..core.capture import ContactInterval
from ..errors import CaptureError, ConfigError
from ..limits import MAX_SIM_DURATION_S
from ..core.geometry import interpolate_poses, make_pose, matrix_to_rotvec, rot_z, rotvec_to_matrix
from ..core.arm_ik import arms_onto_object
from ..core.kinematics import forward_kinematics_matrices
from ..core.skeleton import default_skeleton
from .motion import LABEL, Channels, smootherstep, synthesize_body
from .scenarios import MAX_SIM_FRAMES
from .scene import Box, ObjectSpec
from .truth import ContactTruth, ObjectTruth, Truth

log = logging.getLogger(__name__)

HEAD_HEIGHT_M = 1.62
HEIGHT_SPAN_M = 0.15
CARRIER_BEHIND_M = 0.06
PUSH_S = 3.0
BLEND_S = 0.6
#: the cart: handle 0.35 m ahead of the carrier, at 0.95 m; origin at the footprint centre
CART_DEPTH, CART_WIDTH, CART_HEIGHT = 0.5, 0.6, 0.95
CART_AHEAD_M = 0.35 + CART_DEPTH / 2
#: head axes in the optical camera frame (x right, y down, z forward): forward z, left -x, up -y
OPTICAL_TO_HEAD = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
KINDS = ("aria", "tum")
#: Most points of the plain room put around a TUM path (floor and walls at the scene spacing).
MAX_ROOM_POINTS = 5_000_000
#: Shortest usable recording, s: the push (PUSH_S) 2 s away from both ends.
MIN_TRUTH_S = PUSH_S + 4.0


def cart_spec() -> ObjectSpec:
    """A cart pushed at the top of its -x face by both hands, 0.44 m apart."""
    parts = (Box("body", (0.0, 0.0, CART_HEIGHT / 2), (CART_DEPTH, CART_WIDTH, CART_HEIGHT)),)
    contacts = {"left_hand": np.array([-CART_DEPTH / 2 - 0.02, 0.22, CART_HEIGHT + 0.01]),
                "right_hand": np.array([-CART_DEPTH / 2 - 0.02, -0.22, CART_HEIGHT + 0.01])}
    return ObjectSpec("cart", parts, contacts, look_at=(0.0, 0.0, CART_HEIGHT))


# ----------------------------------------------------------------------------- readers
def read_aria_trajectory(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Times (s), poses T_world_device (N,4,4) of an Aria closed loop (a file, or the MPS folder
    holding ``closed_loop_trajectory.csv``), and the scene points of ``global_points.csv.gz``
    beside it (P,3) or None (the importers' readers, :mod:`hops_graph.io.importers`)."""
    from ..io.importers import read_aria_points
    from ..io.importers import read_aria_trajectory as read_csv

    path = Path(path)
    f = path / "closed_loop_trajectory.csv" if path.is_dir() else path
    t, T = read_csv(f)
    g = f.parent / "global_points.csv.gz"
    return t, T, (read_aria_points(g) if g.is_file() else None)


def read_tum_trajectory(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and poses (N,4,4) of a TUM trajectory file (:func:`hops_graph.io.importers.read_tum`)."""
    from ..io.importers import read_tum

    return read_tum(path)


def parse_truth_spec(spec: str) -> tuple[str, Path]:
    """``"aria:PATH"`` or ``"tum:PATH"`` -> (kind, path)."""
    kind, sep, path = spec.partition(":")
    if not sep or kind not in KINDS or not path:
        raise ConfigError(f"--truth must be aria:PATH or tum:PATH, got {spec!r}")
    return kind, Path(path)


# ----------------------------------------------------------------------------- the truth
def _headings(xy: np.ndarray, rate: float, fallback: float) -> np.ndarray:
    """Direction of travel (N,) rad, smoothed over 1 s, held where the walk is slower than 0.15 m/s."""
    v = ndimage.gaussian_filter1d(np.gradient(xy, 1.0 / rate, axis=0), 0.5 * rate, axis=0, mode="nearest")
    speed = np.linalg.norm(v, axis=1)
    moving = speed > 0.15
    ang = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    if not moving.any():
        return np.full(len(xy), fallback)
    idx = np.flatnonzero(moving)
    held = np.interp(np.arange(len(xy)), idx, ang[idx])
    return ndimage.gaussian_filter1d(held, 0.5 * rate, mode="nearest")


def _push_window(xy: np.ndarray, rate: float, push_s: float) -> tuple[int, int]:
    """The stretch of ``push_s`` seconds with the longest travel, away from the ends."""
    n = len(xy)
    w = int(round(push_s * rate))
    margin = int(round(2.0 * rate))
    if n < w + 2 * margin + 2:
        raise ConfigError(f"the trajectory is {n / rate:.1f} s long; a pushed object needs at least "
                          f"{push_s + 4.0:.1f} s")
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    c = np.concatenate([[0.0], np.cumsum(step)])
    starts = np.arange(margin, n - margin - w)
    k0 = int(starts[np.argmax(c[starts + w] - c[starts])])
    return k0, k0 + w


def build_head_truth(spec: str, seed: int, cfg) -> Truth:
    """The truth of a real head trajectory (``aria:PATH`` or ``tum:PATH``; see the module docstring)."""
    kind, path, src, t_src, T_src, pts = _read_head(spec, float(cfg.rate_hz))
    rate = float(cfg.rate_hz)
    t = np.arange(0.0, t_src[-1] - t_src[0], 1.0 / rate)
    T_head = interpolate_poses(t_src - t_src[0], T_src, t, outside="clip")
    n = len(t)
    # normalize: centred in XY, median height HEAD_HEIGHT_M
    c_xy = 0.5 * (T_head[:, :2, 3].min(axis=0) + T_head[:, :2, 3].max(axis=0))
    z_med = float(np.median(T_head[:, 2, 3]))
    shift = np.array([-c_xy[0], -c_xy[1], HEAD_HEIGHT_M - z_med])
    T_head[:, :3, 3] += shift
    T_head[:, 2, 3] = HEAD_HEIGHT_M + np.clip(T_head[:, 2, 3] - HEAD_HEIGHT_M, -HEIGHT_SPAN_M, HEIGHT_SPAN_M)
    head_p = T_head[:, :3, 3]

    skel = default_skeleton()
    heading = _headings(head_p[:, :2], rate, 0.0)
    fwd = np.column_stack([np.cos(heading), np.sin(heading)])
    carrier = head_p[:, :2] - CARRIER_BEHIND_M * fwd
    k0, k1 = _push_window(carrier, rate, PUSH_S)

    # the cart: moves rigidly with the carrier's heading frame during the push, rests otherwise
    spec_obj = cart_spec()
    T_carrier = make_pose(rot_z(heading), np.column_stack([carrier, np.zeros(n)]))
    rel = make_pose(np.eye(3), np.array([CART_AHEAD_M, 0.0, 0.0]))
    T_obj = T_carrier @ rel
    T_obj[:k0] = T_obj[k0]
    T_obj[k1 + 1:] = T_obj[k1]
    rv, root, x, contacts = _fit_body(skel, kind, carrier, heading, T_head, T_obj, spec_obj.contacts, k0, k1, rate)

    if pts is not None and len(pts):
        scene = pts + shift
    else:
        scene = _plain_room(head_p[:, :2], np.random.default_rng(seed), cfg.scene_point_spacing_m, src)
    interval = ContactInterval("cart", float(t[k0]), float(t[k1]), "both")
    obj = ObjectTruth("cart", "drag", spec_obj.model(), T_obj)
    truth = Truth(name=f"{kind}-{Path(path).stem if Path(path).is_file() else Path(path).name}", t=t,
                  joint_names=tuple(skel.joint_names), parents=np.asarray(skel.parents).copy(),
                  offsets=np.asarray(skel.offsets, np.float64).copy(), roles=dict(skel.roles), local_rotvec=rv,
                  root_translation=root, objects={"cart": obj},
                  contacts=[ContactTruth(interval, contacts)], scene_points=scene)
    ih = skel.joint_names.index("head")
    truth.extra = {"generator": f"head-truth:{kind}", "source": str(path), "seed": int(seed),
                   "head_shift_m": shift.tolist(), "push_frames": [int(k0), int(k1)],
                   "head_error_max_m": float(np.abs(x[:, ih] - head_p).max()),
                   "interactions": [{"object": "cart", "kind": "push", "hands": "both", "frames": [int(k0), int(k1)],
                                     "start": float(t[k0]), "end": float(t[k1])}]}
    log.info("head truth from %s (%s): %.1f s, push %.2f-%.2f s", path, kind, t[-1], t[k0], t[k1])
    return truth


def _read_head(spec: str, rate: float):
    """The recording of ``spec``: ``(kind, path, source file, times (N,) s, poses (N,4,4), scene
    points (P,3) or None)``. Raises CaptureError for a missing file or a recording that is too
    short (MIN_TRUTH_S), too long (MAX_SIM_DURATION_S) or too many frames at ``rate`` (MAX_SIM_FRAMES)."""
    kind, path = parse_truth_spec(spec)
    if not path.exists():
        raise CaptureError(path, f"no such {'Aria MPS folder or trajectory' if kind == 'aria' else 'TUM trajectory'} "
                                 f"file (--truth {kind}:PATH)")
    pts = None
    if kind == "aria":
        t_src, T_src, pts = read_aria_trajectory(path)
        src = path / "closed_loop_trajectory.csv" if path.is_dir() else path
    else:
        t_src, T_src = read_tum_trajectory(path)
        src = path
    span = float(t_src[-1] - t_src[0])
    if len(t_src) < 2 or span < MIN_TRUTH_S + 2.0 / rate:
        raise CaptureError(src, f"holds {len(t_src)} pose{'s' if len(t_src) != 1 else ''} over {span:.3g} s; "
                                f"--truth needs a trajectory of at least {MIN_TRUTH_S:g} s (the cart is pushed "
                                f"for {PUSH_S:g} s, 2 s away from both ends)")
    if span > MAX_SIM_DURATION_S:
        raise CaptureError(src, f"spans {span:.6g} s, more than the simulator's limit of {MAX_SIM_DURATION_S:g} s "
                                "(hops_graph.limits.MAX_SIM_DURATION_S)")
    if span * rate > MAX_SIM_FRAMES:
        raise CaptureError(src, f"spans {span:.6g} s, {span * rate:.6g} body frames at scenario.rate_hz "
                                f"{rate:g} Hz, more than the limit of {MAX_SIM_FRAMES} (hops_graph.sim.scenarios.MAX_SIM_FRAMES)")
    return kind, path, src, t_src, T_src, pts


def _fit_body(skel, kind: str, carrier, heading, T_head, T_obj, contacts_obj: dict, k0: int, k1: int, rate: float):
    """A body walking on ``carrier`` (N,2) facing ``heading`` (N,), its head joint exactly on the
    recorded head (for TUM with the recorded orientation, split between neck and head), both hands
    on the cart's contact points over the push k0..k1 (blending over BLEND_S): rotation vectors
    (N,J,3), root (N,3), joint positions (N,J,3) and the contact points (object frame)."""
    ix = {name: i for i, name in enumerate(skel.joint_names)}
    head_p = T_head[:, :3, 3]
    n = len(carrier)
    ch = Channels.new(carrier, heading, LABEL["walk"])
    nb = int(round(BLEND_S * rate))
    k = np.arange(n)
    w = np.where(k < k0, smootherstep(np.clip(1.0 - (k0 - k) / nb, 0, 1)),
                 np.where(k > k1, smootherstep(np.clip(1.0 - (k - k1) / nb, 0, 1)), 1.0))
    for j, role in enumerate(("left_hand", "right_hand")):
        p_obj = contacts_obj[role]
        ch.hand_target[:, j] = T_obj[:, :3, :3] @ p_obj + T_obj[:, :3, 3]
        ch.hand_w[:, j] = w
    motion = synthesize_body(skel, ch, rate)
    R = rotvec_to_matrix(motion.local_rotvec)
    root = motion.root_translation.copy()
    x, Rw = forward_kinematics_matrices(skel.parents, skel.offsets, R, root)
    if kind == "tum":  # the recorded head orientation, split between neck and head
        R_des = T_head[:, :3, :3] @ OPTICAL_TO_HEAD
        R_nh = np.swapaxes(Rw[:, ix["spine3"]], -1, -2) @ R_des
        half = rotvec_to_matrix(0.5 * matrix_to_rotvec(R_nh))
        R[:, ix["neck"]] = half
        R[:, ix["head"]] = half
        x, Rw = forward_kinematics_matrices(skel.parents, skel.offsets, R, root)
    # the head joint exactly on the recording
    root += head_p - x[:, ix["head"]]
    x, Rw = forward_kinematics_matrices(skel.parents, skel.offsets, R, root)
    # the arms onto the handle again (the shift moved the shoulders)
    wrists = {role: ix[skel.roles[role]] for role in ("left_hand", "right_hand")}
    arms_onto_object(skel.parents, skel.offsets, x, Rw, R, wrists, T_obj, contacts_obj, w, heading)
    contacts = {role: contacts_obj[role].copy() for role in wrists}
    rv = matrix_to_rotvec(R)
    x, _ = forward_kinematics_matrices(skel.parents, skel.offsets, R, root)
    return rv, root, x, contacts


def _plain_room(xy: np.ndarray, rng: np.random.Generator, spacing: float, file: Path | str = "") -> np.ndarray:
    """A floor and four 2.5 m walls 1.5 m outside the path's bounding box, as points (at most
    :data:`MAX_ROOM_POINTS`, checked before they are made)."""
    lo, hi = xy.min(axis=0) - 1.5, xy.max(axis=0) + 1.5
    s = max(spacing, 0.05)
    size = hi - lo
    n = (size[0] / s + 1) * (size[1] / s + 1) + 2 * (size[0] + size[1]) / s * (2.5 / s + 1)
    if not n <= MAX_ROOM_POINTS:
        raise CaptureError(file, f"the path spans {size[0]:.4g} x {size[1]:.4g} m: a room around it would need "
                                 f"{n:.3g} scene points, more than the limit of {MAX_ROOM_POINTS:.3g} "
                                 "(hops_graph.sim.head_truth.MAX_ROOM_POINTS; raise scenario.scene_point_spacing_m)")
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], s), np.arange(lo[1], hi[1], s))
    floor = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    walls = []
    zs = np.arange(0.0, 2.5, s)
    for x0 in (lo[0], hi[0]):
        yy, zz = np.meshgrid(np.arange(lo[1], hi[1], s), zs)
        walls.append(np.column_stack([np.full(yy.size, x0), yy.ravel(), zz.ravel()]))
    for y0 in (lo[1], hi[1]):
        xx, zz = np.meshgrid(np.arange(lo[0], hi[0], s), zs)
        walls.append(np.column_stack([xx.ravel(), np.full(xx.size, y0), zz.ravel()]))
    pts = np.concatenate([floor] + walls)
    return pts + rng.normal(scale=0.005, size=pts.shape)

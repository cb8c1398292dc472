"""Designed interactions of the procedural scenarios: the object first, the body placed around it.

An interaction (:class:`Interaction`) is laid out in phases (reach, hold, move, hold, release;
:func:`phases`); its object follows a smooth pose curve (:func:`rigid_drag` rides it rigidly with
the carrier on an :func:`arc`), the carrier stands where the shoulders reach the contact points
(:func:`standoff`), and :func:`assemble` turns both into channels whose wrist targets sit on the
object's contact points. The story (:mod:`.story`) places these on its timeline.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.capture import Hinge
from ..core.geometry import make_pose, rot_z, transform_points, yaw_of
from ..core.skeleton import Skeleton
from ..errors import ConfigError
from .motion import HANDS, LABEL, Channels, ease, posture_shoulders, smootherstep
from .scenario_config import ScenarioConfig
from .scene import ObjectSpec


@dataclass
class SimObject:
    name: str
    spec: ObjectSpec
    motion: str
    pose: np.ndarray
    hinge: Hinge | None = None

    def look_point(self, T=None) -> np.ndarray:
        return transform_points(self.pose if T is None else T, np.asarray(self.spec.look_at, np.float64))


@dataclass
class Interaction:
    """One designed interaction: its frames (channels), the object's poses over them (n,4,4), the
    contact frames ``k0..k1`` (inclusive), the hands and ``p_object_contact``."""

    object: str
    kind: str
    hands: str
    channels: Channels
    poses: np.ndarray
    k0: int
    k1: int
    p_object_contact: dict
    start: tuple[np.ndarray, float]
    end: tuple[np.ndarray, float]

    def reversed(self, kind: str) -> "Interaction":
        n = len(self.channels)
        return Interaction(self.object, kind, self.hands, self.channels.flipped(), self.poses[::-1].copy(),
                            n - 1 - self.k1, n - 1 - self.k0, self.p_object_contact, self.end, self.start)


def hands_of(roles) -> str:
    roles = set(roles)
    return "both" if roles == set(HANDS) else ("left" if roles == {"left_hand"} else "right")


def arm_length(skel: Skeleton) -> float:
    o = skel.offsets
    return float(np.linalg.norm(o[skel.index("left_elbow")]) + np.linalg.norm(o[skel.index("left_wrist")]))


def standoff(skel: Skeleton, contacts: dict, y_c: float, lean: float, ratio: float,
              min_dx: float = 0.15, scenario: str = "") -> tuple[float, float]:
    """Carrier x (in the frame of ``contacts``, carrier facing +x at lateral ``y_c``) and crouch (m)
    so that each shoulder is ``ratio`` arm lengths from its contact point, with the contact at
    least ``min_dx`` ahead of the shoulder. Raises ConfigError when no crouch up to 0.25 m works."""
    L = arm_length(skel)
    for crouch in np.arange(0.0, 0.2501, 0.01):
        S = posture_shoulders(skel, lean, float(crouch))
        xs = []
        for role, p in contacts.items():
            s = S[HANDS.index(role)]
            rem = (ratio * L) ** 2 - (p[1] - (y_c + s[1])) ** 2 - (p[2] - s[2]) ** 2
            if rem < min_dx ** 2:
                break
            xs.append(p[0] - s[0] - np.sqrt(rem))
        else:
            return float(np.mean(xs)), float(crouch)
    raise ConfigError(f"scenario '{scenario}': a body with {L:.2f} m arms cannot reach the contact points "
                      f"{[np.round(p, 3).tolist() for p in contacts.values()]} at {ratio:.2f} arm lengths even "
                      "crouching 0.25 m (try another --set scenario.body_height_m=... or scenario.arm_reach_ratio=...)")


def phases(cfg: ScenarioConfig, n_move: int):
    """Frame layout of an interaction: reach, hold, move, hold, release. Returns u (n,) (0 before
    the move, k/n_move during it, 1 after), the contact weight w (n,) and labels (n,)."""
    r = cfg.rate_hz
    n_r, n_h, n_x = round(0.9 * r), round(0.35 * r), round(0.8 * r)
    n_move = max(int(n_move), 2)
    u = np.concatenate([np.zeros(n_r + n_h), np.arange(n_move) / n_move, np.ones(n_h + n_x)])
    w = np.concatenate([smootherstep(np.arange(n_r) / n_r), np.ones(n_h + n_move + n_h),
                        1.0 - smootherstep((np.arange(n_x) + 1) / n_x)])
    lab = np.concatenate([np.full(n_r, LABEL["reach"]), np.full(n_h + n_move + n_h, LABEL["contact"]),
                          np.full(n_x, LABEL["release"])]).astype(np.int8)
    return u, w, lab, n_r, n_r + n_h + n_move + n_h - 1


def assemble(cfg, obj: SimObject, kind: str, contacts: dict, n_move: int, carrier_fn, pose_fn,
              lean: float, crouch: float) -> Interaction:
    """Channels and object poses of an interaction from ``carrier_fn(s) -> (xy, heading)`` and
    ``pose_fn(s) -> T (.,4,4)`` over the progress s = ease(u)."""
    u, w, lab, k0, k1 = phases(cfg, n_move)
    s = ease(u, 0.3)
    xy, heading = carrier_fn(s)
    T0 = obj.pose.copy()
    T1 = pose_fn(np.array([1.0]))[0]
    poses = pose_fn(s)
    poses[u == 0.0] = T0
    poses[u == 1.0] = T1
    ch = Channels.new(xy, heading, lab)
    ch.lean = lean * w
    ch.crouch = crouch * w
    pts = []
    for role, p in contacts.items():
        k = HANDS.index(role)
        tgt = transform_points(poses, p)
        ch.hand_w[:, k] = w
        ch.hand_target[:, k] = tgt
        pts.append(tgt)
    ch.gaze = np.mean(pts, axis=0)
    x0, h0 = carrier_fn(np.array([0.0]))
    x1, h1 = carrier_fn(np.array([1.0]))
    return Interaction(obj.name, kind, hands_of(contacts), ch, poses, k0, k1, dict(contacts),
                        (x0[0], float(h0[0])), (x1[0], float(h1[0])))


def arc(yaw0: float, turn: float, length: float, direction: float, n: int = 2001):
    """A planar carrier curve: heading yaw0 + turn g(s) with g(s) = s - sin(2 pi s) / (2 pi)
    (curvature zero at both ends), moving ``direction`` (+1 forward, -1 backward) for ``length`` m.
    Returns the s grid, offsets from the start (n,2) and headings (n,)."""
    s = np.linspace(0.0, 1.0, n)
    psi = yaw0 + turn * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
    step = direction * length * np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    off = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * (step[1:] + step[:-1]) * np.diff(s)[:, None], axis=0)])
    return s, off, psi


def rigid_drag(cfg, obj: SimObject, kind: str, contacts: dict, carrier_obj: np.ndarray, turn: float,
                length: float, direction: float, lean: float, crouch: float) -> Interaction:
    """The object rides rigidly with the carrier, which sits at ``carrier_obj`` (2,) in the object
    frame facing the object's +x and walks ``direction`` along an arc of ``length`` and ``turn``."""
    T0 = obj.pose
    yaw0 = float(yaw_of(T0[:3, :3]))
    R0 = rot_z(yaw0)[:2, :2]
    p0 = T0[:2, 3] + R0 @ carrier_obj
    sg, off, psi = arc(yaw0, turn, length, direction)
    z0 = float(T0[2, 3])

    def carrier_fn(s):
        xy = np.column_stack([np.interp(s, sg, off[:, 0]), np.interp(s, sg, off[:, 1])]) + p0
        return xy, np.interp(s, sg, psi)

    def pose_fn(s):
        xy, h = carrier_fn(s)
        c, si = np.cos(h), np.sin(h)
        o = xy - np.column_stack([c * carrier_obj[0] - si * carrier_obj[1], si * carrier_obj[0] + c * carrier_obj[1]])
        return make_pose(rot_z(h), np.column_stack([o, np.full(len(h), z0)]))

    peak = cfg.drag_speed_mps
    n_move = int(round(length / (peak * 0.7) * cfg.rate_hz))
    return assemble(cfg, obj, kind, contacts, n_move, carrier_fn, pose_fn, lean, crouch)


"""Procedural human motion on the default skeleton: smooth paths, gait, gaze and arm IK.

A motion is first described by per-frame *channels* (:class:`Channels`): where the body's
carrier point is (the pelvis without gait bob and sway) and where it faces, how far the torso
leans and the knees crouch, what the eyes look at, and where each wrist must be. The channels of
stands, turns, walks (:func:`walk_channels` on a :class:`Path2D`, with :func:`walk_timing`) and
interactions are concatenated, then :func:`synthesize_body` turns them into joint rotations:

- gait: step frequency ``1 + 0.8 v`` Hz, hip swing ``A = asin(step / (2 leg))``, swing-phase knee
  flexion, flat feet, pelvis bob ``leg (1 - cos(A sin phi))`` (a few cm at step frequency),
  lateral sway and pelvic rotation with thorax counter-rotation; the phase runs backwards when the
  body walks backwards and keeps stepping when it turns in place;
- gaze: the neck and head turn to look at a point (or ahead, a little down), low-pass filtered;
- arms: :func:`~hops_graph.core.arm_ik.two_bone_ik`, an analytic shoulder-elbow-wrist IK with
  an elbow pole behind, out and below the shoulder, drives each wrist to a blend of its free swing target and its contact
  target, so that forward kinematics puts a holding wrist exactly on its contact point.

Everything is vectorized over frames.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.interpolate import CubicSpline

from ..core.arm_ik import arm_chain, two_bone_ik
from ..core.geometry import matrix_to_rotvec, rot_z, rotvec_to_matrix
from ..core.kinematics import forward_kinematics_matrices
from ..core.skeleton import Skeleton

log = logging.getLogger(__name__)

#: Per-frame activity labels (``Channels.label`` holds indices into this tuple).
LABELS: tuple[str, ...] = ("stand", "walk", "accelerate", "decelerate", "curve", "turn", "reach",
                           "contact", "release")
LABEL = {name: i for i, name in enumerate(LABELS)}
HANDS = ("left_hand", "right_hand")

#: Hip swing amplitude (rad) of a normal walk, the reference for the other gait amplitudes.
A_REF = 0.35
#: Pitch (rad, down positive) of the gaze when nothing in particular is looked at.
LOOK_AHEAD_PITCH = 0.22
#: Distance from shoulder to a free-swinging wrist, as a fraction of the arm's length.
SWING_REACH = 0.95
#: How far (m) a reaching wrist rises above the straight line between its free and contact targets.
REACH_LIFT = 0.05


# ----------------------------------------------------------------------------- profiles
def smootherstep(x: np.ndarray) -> np.ndarray:
    """``6x^5 - 15x^4 + 10x^3`` on [0, 1] (clipped): zero velocity and acceleration at both ends."""
    x = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


def smootherstep_integral(x: np.ndarray) -> np.ndarray:
    """Integral of :func:`smootherstep` from 0 to ``x`` (clipped to [0, 1]): ``x^6 - 3x^5 + 2.5x^4``."""
    x = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    return x ** 4 * (x * (x - 3.0) + 2.5)


def ease(u: np.ndarray, ramp: float = 0.3) -> np.ndarray:
    """A progress profile s(u) on [0, 1] whose rate rises smoothly over the first ``ramp`` of u,
    stays constant, and falls smoothly over the last ``ramp`` (0 < ramp <= 0.5)."""
    u = np.clip(np.asarray(u, np.float64), 0.0, 1.0)
    r = float(ramp)
    area = 1.0 - r
    up = r * smootherstep_integral(u / r)
    mid = 0.5 * r + (u - r)
    down = 0.5 * r + (1.0 - 2.0 * r) + (0.5 * r - r * smootherstep_integral((1.0 - u) / r))
    s = np.where(u < r, up, np.where(u <= 1.0 - r, mid, down)) / area
    return np.clip(s, 0.0, 1.0)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    return np.angle(np.exp(1j * np.asarray(a, np.float64)))


# ----------------------------------------------------------------------------- paths
class Path2D:
    """A smooth planar curve through waypoints (C2 cubic spline over chord length), evaluated by
    arc length ``s`` (m). ``start_dir``/``end_dir`` (unit 2-vectors) clamp the end tangents;
    segments longer than ``densify_m`` get intermediate waypoints so the curve hugs the polyline."""

    def __init__(self, waypoints: np.ndarray, start_dir=None, end_dir=None, densify_m: float = 1.0):
        w = np.asarray(waypoints, np.float64)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(w, axis=0), axis=1) > 1e-6])
        w = w[keep]
        if len(w) < 2:
            raise ValueError("a path needs two distinct waypoints")
        pts = [w[0]]
        for a, b in zip(w[:-1], w[1:]):
            k = max(1, int(np.ceil(np.linalg.norm(b - a) / densify_m)))
            for i in range(1, k + 1):
                pts.append(a + (b - a) * i / k)
        self.waypoints = np.asarray(pts)
        u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1))])
        bc0 = (1, np.asarray(start_dir, np.float64)) if start_dir is not None else (2, np.zeros(2))
        bc1 = (1, np.asarray(end_dir, np.float64)) if end_dir is not None else (2, np.zeros(2))
        if len(self.waypoints) == 2 and start_dir is None and end_dir is None:
            bc0 = bc1 = (1, (self.waypoints[1] - self.waypoints[0]) / u[-1])
        self.spline = CubicSpline(u, self.waypoints, bc_type=(bc0, bc1))
        n = max(16, int(np.ceil(u[-1] / 0.005)))
        self._u = np.linspace(0.0, u[-1], n + 1)
        p = self.spline(self._u)
        self._s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        self.length = float(self._s[-1])

    def _uof(self, s):
        return np.interp(np.asarray(s, np.float64), self._s, self._u)

    def point(self, s) -> np.ndarray:
        return self.spline(self._uof(s))

    def tangent(self, s) -> np.ndarray:
        d = self.spline(self._uof(s), 1)
        return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)

    def heading(self, s) -> np.ndarray:
        d = self.tangent(s)
        return np.arctan2(d[..., 1], d[..., 0])

    def curvature(self, s) -> np.ndarray:
        """Signed curvature (1/m, positive turning left)."""
        u = self._uof(s)
        d1, d2 = self.spline(u, 1), self.spline(u, 2)
        cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        return cross / np.maximum(np.linalg.norm(d1, axis=-1), 1e-9) ** 3


@dataclass
class WalkTiming:
    """Arc length ``s`` (n,) m and speed ``v`` (n,) m/s at each frame of a walk, and its labels."""

    s: np.ndarray
    v: np.ndarray
    label: np.ndarray


def walk_timing(path: Path2D, v_cruise: float, rate_hz: float, accel: float = 0.8, decel: float = 0.45,
                a_lat: float = 1.6, ds: float = 0.01) -> WalkTiming:
    """Speed along ``path`` from rest to rest: the cruise speed ``v_cruise`` (m/s), at most
    ``sqrt(a_lat / curvature)`` in bends (``a_lat`` m/s^2, curvature taken 0.4 m ahead and behind),
    speeding up at ``accel`` and slowing down at ``decel`` (m/s^2). Frames are ``1/rate_hz`` apart;
    the walk's duration is rounded to whole frames (the speed scales by less than 1/(2n))."""
    L = path.length
    n_s = max(3, int(np.ceil(L / ds)) + 1)
    s = np.linspace(0.0, L, n_s)
    h = s[1] - s[0]
    k = ndimage.maximum_filter1d(np.abs(path.curvature(s)), size=2 * int(0.4 / h) + 1, mode="nearest")
    v_curve = np.sqrt(a_lat / np.maximum(k, 1e-9))
    w_acc, w_dec = 2 * accel * s, 2 * decel * (L - s)
    w = np.minimum(np.minimum(v_cruise, v_curve) ** 2, np.minimum(w_acc, w_dec))
    i = np.arange(n_s)
    ca, cd = 2 * accel * h, 2 * decel * h
    w = np.minimum.accumulate(w - ca * i) + ca * i                     # speed-up limit
    w = (np.minimum.accumulate((w - cd * i[::-1])[::-1]) + cd * i)[::-1]  # slow-down limit
    v = np.sqrt(np.maximum(w, 0.0))
    dt = 2.0 * h / np.maximum(v[:-1] + v[1:], 1e-9)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    T = float(t[-1])
    n = max(1, int(round(T * rate_hz)))
    tau = np.arange(n) * (T / n)
    sk = np.interp(tau, t, s)
    vk = np.interp(sk, s, v)
    # label each frame by what limits its speed: cruise, the start, the stop, or a bend
    cruise = vk >= max(0.97 * v_cruise, 0.8)
    lab = np.full(n, LABEL["curve"], np.int8)
    lab[cruise] = LABEL["walk"]
    start_lim = np.interp(sk, s, np.sqrt(w_acc)) <= vk * 1.05
    stop_lim = np.interp(sk, s, np.sqrt(w_dec)) <= vk * 1.05
    first_cruise = int(np.argmax(cruise)) if cruise.any() else n // 2
    last_cruise = n - 1 - int(np.argmax(cruise[::-1])) if cruise.any() else n // 2
    k_ = np.arange(n)
    lab[~cruise & (k_ < first_cruise) & (start_lim | (k_ < n // 2))] = LABEL["accelerate"]
    lab[~cruise & (k_ > last_cruise) & (stop_lim | (k_ >= n // 2))] = LABEL["decelerate"]
    return WalkTiming(sk, vk, lab)


# ----------------------------------------------------------------------------- channels
@dataclass
class Channels:
    """Per-frame description of a motion (n frames), in W.

    ``xy`` (n,2) m: the carrier point (pelvis without bob and sway); ``heading`` (n,) rad: the
    direction the body faces (its +x) about +z; ``lean`` (n,) rad: forward torso lean; ``crouch``
    (n,) m: pelvis lowering by knee bend; ``gaze`` (n,3) m: point looked at (NaN: look ahead);
    ``hand_w`` (n,2): weight of the ``left_hand``/``right_hand`` wrist target against the free arm
    swing (1 = on target); ``hand_target`` (n,2,3) m; ``label`` (n,) indices into :data:`LABELS`.
    """

    xy: np.ndarray
    heading: np.ndarray
    lean: np.ndarray
    crouch: np.ndarray
    gaze: np.ndarray
    hand_w: np.ndarray
    hand_target: np.ndarray
    label: np.ndarray

    def __len__(self) -> int:
        return int(self.heading.shape[0])

    @classmethod
    def new(cls, xy: np.ndarray, heading: np.ndarray, label: int | np.ndarray, gaze=None) -> "Channels":
        n = len(heading)
        g = np.full((n, 3), np.nan) if gaze is None else np.broadcast_to(np.asarray(gaze, np.float64), (n, 3)).copy()
        lab = np.broadcast_to(np.asarray(label, np.int8), (n,)).copy()
        return cls(np.asarray(xy, np.float64).reshape(n, 2), np.asarray(heading, np.float64).copy(),
                   np.zeros(n), np.zeros(n), g, np.zeros((n, 2)), np.full((n, 2, 3), np.nan), lab)

    @classmethod
    def hold(cls, n: int, xy, heading: float, label: str = "stand", gaze=None) -> "Channels":
        """Standing still for ``n`` frames."""
        return cls.new(np.tile(np.asarray(xy, np.float64)[:2], (n, 1)), np.full(n, float(heading)),
                       LABEL[label], gaze)

    @classmethod
    def turn(cls, n: int, xy, heading0: float, heading1: float, gaze=None) -> "Channels":
        """Turning in place (stepping) from ``heading0`` to ``heading1`` (shortest way) in ``n`` frames."""
        d = float(wrap_angle(heading1 - heading0))
        h = heading0 + d * smootherstep(np.arange(n) / n)
        return cls.new(np.tile(np.asarray(xy, np.float64)[:2], (n, 1)), h, LABEL["turn"], gaze)

    @staticmethod
    def concat(chunks: list["Channels"]) -> "Channels":
        names = ("xy", "heading", "lean", "crouch", "gaze", "hand_w", "hand_target", "label")
        return Channels(*[np.concatenate([getattr(c, k) for c in chunks], axis=0) for k in names])

    def flipped(self) -> "Channels":
        """The same frames in reverse order (the motion played backwards)."""
        names = ("xy", "heading", "lean", "crouch", "gaze", "hand_w", "hand_target", "label")
        return Channels(*[getattr(self, k)[::-1].copy() for k in names])


def walk_channels(path: Path2D, timing: WalkTiming, gaze=None) -> Channels:
    """Walking forward along ``path`` with ``timing``; ``gaze`` (n,3) or None."""
    return Channels.new(path.point(timing.s), path.heading(timing.s), timing.label, gaze)


# ----------------------------------------------------------------------------- rotations
def _rot(axis: int, angle: np.ndarray) -> np.ndarray:
    a = np.asarray(angle, np.float64)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


# ----------------------------------------------------------------------------- body synthesis
@dataclass
class BodyMotion:
    """Joint rotations (N,J,3) rad and root translation (N,3) m of a synthesized body, and the
    wrist reach ``reach`` (N,2) = shoulder-target distance / arm length for left and right."""

    local_rotvec: np.ndarray
    root_translation: np.ndarray
    reach: np.ndarray


@dataclass(frozen=True)
class _Rig:
    skel: Skeleton
    idx: dict
    pelvis_h: float
    leg: float

    @classmethod
    def of(cls, skel: Skeleton) -> "_Rig":
        idx = {n: skel.index(n) for n in skel.joint_names}
        o = skel.offsets
        pelvis_h = -float(o[idx["left_hip"], 2] + o[idx["left_knee"], 2] + o[idx["left_ankle"], 2]
                          + o[idx["left_foot"], 2])
        leg = -float(o[idx["left_knee"], 2] + o[idx["left_ankle"], 2])
        return cls(skel, idx, pelvis_h, leg)


def _torso_and_legs(rig: _Rig, heading, lean, crouch, phi, A, xy):
    """Local rotations (N,J,3,3) (arms, neck, head at rest) and root translation (N,3)."""
    N = heading.shape[0]
    ix = rig.idx
    R = np.broadcast_to(np.eye(3), (N, rig.skel.n_joints, 3, 3)).copy()
    Ar = np.minimum(A / A_REF, 1.3)
    sphi = np.sin(phi)
    R[:, 0] = rot_z(heading - 0.2 * A * sphi)
    theta_c = np.arccos(np.clip(1.0 - crouch / rig.leg, -1.0, 1.0))
    for side, ph in (("left", phi), ("right", phi + np.pi)):
        hip = A * np.sin(ph) + theta_c
        knee = 1.05 * Ar * np.maximum(0.0, np.cos(ph + 0.5)) ** 2 + 0.08 * Ar + 2.0 * theta_c
        R[:, ix[f"{side}_hip"]] = _rot(1, -hip)
        R[:, ix[f"{side}_knee"]] = _rot(1, knee)
        R[:, ix[f"{side}_ankle"]] = _rot(1, hip - knee)
    R[:, ix["spine1"]] = _rot(1, 0.4 * lean)
    R[:, ix["spine2"]] = rot_z(0.35 * A * sphi) @ _rot(1, 0.3 * lean)
    R[:, ix["spine3"]] = _rot(1, 0.3 * lean)
    bob = 0.85 * rig.leg * (1.0 - np.cos(A * sphi))
    sway = -0.02 * Ar * np.cos(phi)
    lat = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
    root = np.column_stack([xy + sway[:, None] * lat, rig.pelvis_h - crouch - bob])
    return R, root


def posture_shoulders(skel: Skeleton, lean: float, crouch: float) -> np.ndarray:
    """Shoulder joint positions (2,3) m [left, right] of a body standing still with its carrier at
    the origin facing +x, the torso leaning ``lean`` rad and the pelvis lowered ``crouch`` m."""
    rig = _Rig.of(skel)
    z = np.zeros(1)
    R, root = _torso_and_legs(rig, z, np.array([lean]), np.array([crouch]), z, z, np.zeros((1, 2)))
    x, _ = forward_kinematics_matrices(skel.parents, skel.offsets, R, root)
    return x[0, [rig.idx["left_shoulder"], rig.idx["right_shoulder"]]]


def gait_phase(xy: np.ndarray, heading: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stride phase (N,) rad, stepping speed (N,) m/s and forward speed (N,) m/s of a carrier path."""
    dt = 1.0 / rate_hz
    if len(heading) < 2:
        z = np.zeros(len(heading))
        return z, z, z
    vel = np.gradient(xy, dt, axis=0)
    w = np.gradient(np.unwrap(heading), dt)
    fwd = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    lat = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
    vf = np.einsum("ni,ni->n", vel, fwd)
    vl = np.einsum("ni,ni->n", vel, lat)
    vg = np.sqrt(vf ** 2 + vl ** 2 + (0.35 * w) ** 2)
    sgn = np.tanh((vf + 0.5 * np.abs(vl) + 0.35 * np.abs(w)) / 0.05)
    f_step = 1.0 + 0.8 * np.minimum(vg, 1.6)
    phi = 2.0 * np.pi * np.cumsum(sgn * 0.5 * f_step) * dt
    return phi - phi[0], vg, vf


def synthesize_body(skel: Skeleton, ch: Channels, rate_hz: float) -> BodyMotion:
    """Joint rotations and root translation of the default skeleton following ``ch``.

    The wrist of each arm goes to ``(1 - w) * swing + w * target`` (plus a small lift while
    reaching), where ``swing`` hangs the arm ``SWING_REACH`` of its length from the shoulder and
    swings it opposite to the legs; where ``w = 1`` forward kinematics puts the wrist exactly on
    the target if it is within reach (see ``BodyMotion.reach``).
    """
    rig = _Rig.of(skel)
    ix = rig.idx
    N = len(ch)
    off = skel.offsets
    phi, vg, _ = gait_phase(ch.xy, ch.heading, rate_hz)
    f_step = 1.0 + 0.8 * np.minimum(vg, 1.6)
    A = np.arcsin(np.clip(vg / f_step / (2.0 * rig.leg), 0.0, 0.55))
    R, root = _torso_and_legs(rig, ch.heading, ch.lean, ch.crouch, phi, A, ch.xy)
    x, Rw = forward_kinematics_matrices(skel.parents, skel.offsets, R, root)

    # gaze: neck and head
    eye = x[:, ix["neck"]] + np.array([0.0, 0.0, 1.0]) * float(np.linalg.norm(off[ix["head"]]) + 0.07)
    d = ch.gaze - eye
    has = np.isfinite(d).all(axis=1)
    yaw_rel = np.zeros(N)
    pitch = np.full(N, LOOK_AHEAD_PITCH)
    if has.any():
        dh = np.hypot(d[has, 0], d[has, 1])
        yaw_rel[has] = np.clip(wrap_angle(np.arctan2(d[has, 1], d[has, 0]) - ch.heading[has]), -1.1, 1.1)
        pitch[has] = np.clip(np.arctan2(-d[has, 2], np.maximum(dh, 1e-3)), -0.3, 1.0)
    sigma = 0.25 * rate_hz
    yaw_rel = ndimage.gaussian_filter1d(yaw_rel, sigma, mode="nearest")
    pitch = ndimage.gaussian_filter1d(pitch, sigma, mode="nearest")
    R_des = rot_z(ch.heading + yaw_rel) @ _rot(1, pitch)
    R_nh = np.swapaxes(Rw[:, ix["spine3"]], -1, -2) @ R_des
    half = rotvec_to_matrix(0.5 * matrix_to_rotvec(R_nh))
    R[:, ix["neck"]] = half
    R[:, ix["head"]] = half

    # arms
    reach = np.zeros((N, 2))
    Rh = rot_z(ch.heading)
    for k, (side, sgn) in enumerate((("left", 1.0), ("right", -1.0))):
        chain = arm_chain(skel.parents, skel.offsets, ix[f"{side}_wrist"])
        S = x[:, chain.shoulder]
        psi = 0.06 - sgn * 0.9 * A * np.sin(phi)
        d = np.column_stack([np.sin(psi), np.full(N, sgn * 0.14), -np.cos(psi)])
        d_loc = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
        swing = S + SWING_REACH * chain.length * np.einsum("nij,nj->ni", Rh, d_loc)
        w = ch.hand_w[:, k]
        tgt = ch.hand_target[:, k]
        tgt = np.where(np.isfinite(tgt), tgt, swing)
        P = swing + w[:, None] * (tgt - swing)
        P[:, 2] += 4.0 * w * (1.0 - w) * REACH_LIFT
        pole = np.einsum("nij,j->ni", Rh, np.array([-0.4, sgn * 0.55, -0.75]))
        R_sh, R_el, reach[:, k] = two_bone_ik(S, Rw[:, chain.parent], P, pole, chain)
        R[:, chain.shoulder] = R_sh
        R[:, chain.elbow] = R_el
    rv = matrix_to_rotvec(R)
    return BodyMotion(rv, root, reach)

"""Scenario builders: the ground truth of a simulated capture (:class:`~hops_graph.sim.truth.Truth`).

A person of the default skeleton walks about the furnished flat of :func:`.scene.default_flat`,
approaches an object, interacts with it, and walks away to where the object is in view again:

- ``drag-chair``: both hands on the chair's backrest; the person walks backwards and pulls the
  chair along a curve, turning it by ``chair_turn_deg`` (motion ``drag``);
- ``push-table``: the right hand on the table top; the table is pushed 0.9-1.3 m along the
  floor, turning a few degrees (``drag``);
- ``open-door``: the right hand on the lever; the door (``hinge`` about the vertical axis of its
  hinge point on the floor) is pushed open by ``door_open_deg`` while the person steps into the
  doorway, who then walks through into the bedroom and looks back at it;
- ``two-objects``: the chair, then the door, in one capture;
- ``long-walk``: at least ``long_walk_duration_s`` of walks through both rooms with the chair,
  the table and the door moved again and again (pulled and pushed back, opened and closed).

Each interaction is designed object first: the object's trajectory during contact is a smooth
curve (or a door angle profile), the person's carrier is placed rigidly relative to the object
(behind the chair, at the table's edge) or to the moving handle, and the arms are solved by IK
so that the wrists sit exactly on the object's contact points. Objects do not move at all
outside their contact intervals. With ``motion_bvh`` the body is a real clip instead
(:mod:`.bvh_motion`). The same scenario, seed and config give bit-identical arrays.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.capture import ContactInterval, Hinge
from ..errors import ConfigError
from ..limits import MAX_SIM_DURATION_S
from ..core.geometry import make_pose, rot_z, transform_points, yaw_of
from ..core.skeleton import default_skeleton, Skeleton
from .motion import (HANDS, LABEL, LABELS, Channels, Path2D, ease, posture_shoulders, smootherstep,
                     synthesize_body, walk_channels, walk_timing, wrap_angle)
from .scene import (Box, ClearanceMap, ObjectSpec, Room, chair_spec, default_flat, door_spec, room_points,
                    table_spec)
from .bvh_motion import build_bvh_truth
from .truth import ContactTruth, ObjectTruth, Truth, check_contacts, contact_errors  # noqa: F401 (their home is .truth)

log = logging.getLogger(__name__)

SCENARIOS: tuple[str, ...] = ("drag-chair", "push-table", "open-door", "two-objects", "long-walk")
DEFAULT_SCENARIO = "drag-chair"

#: Most body frames of one simulated truth (long_walk_duration_s x rate_hz, or a --truth
#: trajectory's duration x rate_hz): 3600 s at 138 Hz; the truth and sensors hold a few kB a frame.
MAX_SIM_FRAMES = 500_000

#: Hard clearance (m) that every walked path keeps from walls, furniture and resting objects.
PATH_CLEARANCE_M = 0.25


@dataclass(frozen=True)
class ScenarioConfig:
    """How the true motion of a scenario is made. Units are in each field's docstring."""

    body_height_m: float = 1.75
    """Stature of the default skeleton, m, in [1.5, 2.0]."""
    walk_speed_mps: float = 1.1
    """Cruise walking speed, m/s, in [0.8, 1.5]; each walk varies it by up to 4 % (kept in range)."""
    rate_hz: float = 60.0
    """Body frame rate, Hz."""
    long_walk_duration_s: float = 600.0
    """``long-walk``: walks and interactions continue until at least this long, s (>= 30)."""
    stand_start_s: float = 1.0
    """Standing still at the start, s."""
    stand_end_s: float = 2.0
    """Standing still at the end, s."""
    look_back_s: float = 1.5
    """After each interaction, standing this long looking at the object from 2-3.5 m, s."""
    drag_speed_mps: float = 0.45
    """Peak speed of a dragged chair or table, m/s."""
    door_speed_dps: float = 30.0
    """Mean opening speed of a door, deg/s."""
    chair_turn_deg: tuple[float, float] = (55.0, 80.0)
    """Range of the chair's turn during a drag (drawn per drag, either sign), deg; min >= 45."""
    door_open_deg: tuple[float, float] = (65.0, 85.0)
    """Range of the door's opening angle (drawn per opening), deg, within [60, 90]."""
    arm_reach_ratio: float = 0.86
    """Shoulder-to-contact distance while holding, as a fraction of the arm's length (< 1)."""
    object_jitter_m: float = 0.12
    """Random shift of each object's initial position, m (uniform per axis in [-this, this])."""
    scene_point_spacing_m: float = 0.08
    """Mean spacing of the scene scan's points, m (one point per this^2 of surface)."""
    bvh_contact_s: tuple[float, float] | None = None
    """With ``motion_bvh``: the contact interval in the clip's time, s; None chooses it from the
    hands (close together in front of the body and moving) or the middle half of the clip."""

    def __post_init__(self):
        def need(ok, msg):
            if not ok:
                raise ValueError(f"ScenarioConfig.{msg}")
        need(1.5 <= self.body_height_m <= 2.0, f"body_height_m must lie in [1.5, 2.0] m, got {self.body_height_m!r}")
        need(0.8 <= self.walk_speed_mps <= 1.5, f"walk_speed_mps must lie in [0.8, 1.5] m/s, got {self.walk_speed_mps!r}")
        need(10.0 <= self.rate_hz <= 1000.0, f"rate_hz must lie in [10, 1000] Hz, got {self.rate_hz!r}")
        need(30.0 <= self.long_walk_duration_s <= MAX_SIM_DURATION_S,
             f"long_walk_duration_s must lie in [30, {MAX_SIM_DURATION_S:g}] s (hops_graph.limits.MAX_SIM_DURATION_S), "
             f"got {self.long_walk_duration_s:g}")
        for k in ("stand_start_s", "stand_end_s", "look_back_s"):
            need(0.0 <= getattr(self, k) <= MAX_SIM_DURATION_S,
                 f"{k} must lie in [0, {MAX_SIM_DURATION_S:g}] s, got {getattr(self, k):g}")
        need(0.1 <= self.drag_speed_mps <= 1.0, f"drag_speed_mps must lie in [0.1, 1.0] m/s, got {self.drag_speed_mps!r}")
        need(5.0 <= self.door_speed_dps <= 120.0, f"door_speed_dps must lie in [5, 120] deg/s, got {self.door_speed_dps!r}")
        a, b = self.chair_turn_deg
        need(45.0 <= a <= b <= 120.0, f"chair_turn_deg must satisfy 45 <= min <= max <= 120 deg, got {self.chair_turn_deg!r}")
        a, b = self.door_open_deg
        need(60.0 <= a <= b <= 90.0, f"door_open_deg must satisfy 60 <= min <= max <= 90 deg, got {self.door_open_deg!r}")
        need(0.6 <= self.arm_reach_ratio <= 0.97, f"arm_reach_ratio must lie in [0.6, 0.97], got {self.arm_reach_ratio!r}")
        need(0.0 <= self.object_jitter_m <= 0.3, f"object_jitter_m must lie in [0, 0.3] m, got {self.object_jitter_m!r}")
        need(0.02 <= self.scene_point_spacing_m <= 0.5,
             f"scene_point_spacing_m must lie in [0.02, 0.5] m, got {self.scene_point_spacing_m!r}")
        if self.bvh_contact_s is not None:
            a, b = self.bvh_contact_s
            need(0.0 <= a < b <= MAX_SIM_DURATION_S,
                 f"bvh_contact_s must be (start, end) with 0 <= start < end <= {MAX_SIM_DURATION_S:g} s, "
                 f"got {self.bvh_contact_s!r}")


# ----------------------------------------------------------------------------- objects and interactions
@dataclass
class _Object:
    name: str
    spec: ObjectSpec
    motion: str
    pose: np.ndarray
    hinge: Hinge | None = None

    def look_point(self, T=None) -> np.ndarray:
        return transform_points(self.pose if T is None else T, np.asarray(self.spec.look_at, np.float64))


@dataclass
class _Interaction:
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

    def reversed(self, kind: str) -> "_Interaction":
        n = len(self.channels)
        return _Interaction(self.object, kind, self.hands, self.channels.flipped(), self.poses[::-1].copy(),
                            n - 1 - self.k1, n - 1 - self.k0, self.p_object_contact, self.end, self.start)


def _hands_of(roles) -> str:
    roles = set(roles)
    return "both" if roles == set(HANDS) else ("left" if roles == {"left_hand"} else "right")


def _arm_length(skel: Skeleton) -> float:
    o = skel.offsets
    return float(np.linalg.norm(o[skel.index("left_elbow")]) + np.linalg.norm(o[skel.index("left_wrist")]))


def _standoff(skel: Skeleton, contacts: dict, y_c: float, lean: float, ratio: float,
              min_dx: float = 0.15, scenario: str = "") -> tuple[float, float]:
    """Carrier x (in the frame of ``contacts``, carrier facing +x at lateral ``y_c``) and crouch (m)
    so that each shoulder is ``ratio`` arm lengths from its contact point, with the contact at
    least ``min_dx`` ahead of the shoulder. Raises ConfigError when no crouch up to 0.25 m works."""
    L = _arm_length(skel)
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


def _phases(cfg: ScenarioConfig, n_move: int):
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


def _assemble(cfg, obj: _Object, kind: str, contacts: dict, n_move: int, carrier_fn, pose_fn,
              lean: float, crouch: float) -> _Interaction:
    """Channels and object poses of an interaction from ``carrier_fn(s) -> (xy, heading)`` and
    ``pose_fn(s) -> T (.,4,4)`` over the progress s = ease(u)."""
    u, w, lab, k0, k1 = _phases(cfg, n_move)
    n = len(u)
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
    return _Interaction(obj.name, kind, _hands_of(contacts), ch, poses, k0, k1, dict(contacts),
                        (x0[0], float(h0[0])), (x1[0], float(h1[0])))


def _arc(yaw0: float, turn: float, length: float, direction: float, n: int = 2001):
    """A planar carrier curve: heading yaw0 + turn g(s) with g(s) = s - sin(2 pi s) / (2 pi)
    (curvature zero at both ends), moving ``direction`` (+1 forward, -1 backward) for ``length`` m.
    Returns the s grid, offsets from the start (n,2) and headings (n,)."""
    s = np.linspace(0.0, 1.0, n)
    psi = yaw0 + turn * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
    step = direction * length * np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    off = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * (step[1:] + step[:-1]) * np.diff(s)[:, None], axis=0)])
    return s, off, psi


def _rigid_drag(cfg, obj: _Object, kind: str, contacts: dict, carrier_obj: np.ndarray, turn: float,
                length: float, direction: float, lean: float, crouch: float) -> _Interaction:
    """The object rides rigidly with the carrier, which sits at ``carrier_obj`` (2,) in the object
    frame facing the object's +x and walks ``direction`` along an arc of ``length`` and ``turn``."""
    T0 = obj.pose
    yaw0 = float(yaw_of(T0[:3, :3]))
    R0 = rot_z(yaw0)[:2, :2]
    p0 = T0[:2, 3] + R0 @ carrier_obj
    sg, off, psi = _arc(yaw0, turn, length, direction)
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
    return _assemble(cfg, obj, kind, contacts, n_move, carrier_fn, pose_fn, lean, crouch)


# ----------------------------------------------------------------------------- the story
class _Story:
    """Builds a timeline of channels, object poses and contacts, keeping the current state."""

    def __init__(self, name: str, cfg: ScenarioConfig, rng: np.random.Generator, room: Room,
                 objects: dict[str, _Object], start_xy, start_heading: float):
        self.name = name
        self.cfg = cfg
        self.rng = rng
        self.room = room
        self.skel = default_skeleton(cfg.body_height_m)
        self.objects = objects
        self.chunks: list[Channels] = []
        self.obj_chunks: dict[str, list] = {k: [] for k in objects}
        self.contacts: list[tuple[int, int, _Interaction]] = []
        self.interactions: list[dict] = []
        self.n = 0
        self.xy = np.asarray(start_xy, np.float64)
        self.heading = float(start_heading)
        self.forward: dict[str, _Interaction] = {}

    @property
    def seconds(self) -> float:
        return self.n / self.cfg.rate_hz

    def frames(self, seconds: float) -> int:
        return max(1, int(round(seconds * self.cfg.rate_hz)))

    # -- bookkeeping
    def _append(self, ch: Channels, end_xy, end_heading: float, poses: dict | None = None) -> None:
        n = len(ch)
        if n == 0:
            return
        self.chunks.append(ch)
        for name, obj in self.objects.items():
            if poses and name in poses:
                self.obj_chunks[name].append(poses[name])
                obj.pose = poses[name][-1].copy()
            else:
                self.obj_chunks[name].append((obj.pose.copy(), n))
        self.n += n
        self.xy = np.asarray(end_xy, np.float64).copy()
        self.heading = float(end_heading)

    def cmap(self, exclude: str | None = None) -> ClearanceMap:
        extra: tuple[Box, ...] = ()
        for name, obj in self.objects.items():
            if name != exclude:
                extra += obj.spec.footprint(obj.pose)
        return ClearanceMap(self.room, extra)

    # -- primitive motions
    def stand(self, seconds: float, gaze=None) -> None:
        if seconds > 0:
            self._append(Channels.hold(self.frames(seconds), self.xy, self.heading, "stand", gaze),
                         self.xy, self.heading)

    def turn_to(self, heading: float, gaze=None, min_angle: float = 0.05) -> None:
        d = float(wrap_angle(heading - self.heading))
        if abs(d) < min_angle:
            return
        n = self.frames(0.5 + 1.5 * abs(d) / np.pi)
        self._append(Channels.turn(n, self.xy, self.heading, self.heading + d, gaze), self.xy, self.heading + d)

    def _speed(self) -> float:
        v = self.cfg.walk_speed_mps * (1.0 + self.rng.uniform(-0.04, 0.04))
        return float(np.clip(v, 0.8, 1.5))

    def _path(self, cm: ClearanceMap, waypoints: np.ndarray, end_dir=None) -> Path2D:
        """A smooth path through ``waypoints`` starting along the current heading (after a turn to
        the first leg if needed), checked against ``cm`` (falls back to the dense grid path)."""
        d0 = waypoints[1] - waypoints[0]
        for k in range(2, len(waypoints)):
            if np.linalg.norm(d0) >= 0.4:
                break
            d0 = waypoints[k] - waypoints[0]
        h0 = float(np.arctan2(d0[1], d0[0]))
        if abs(wrap_angle(h0 - self.heading)) > 0.3:
            self.turn_to(h0)
        else:
            h0 = self.heading
        start_dir = np.array([np.cos(h0), np.sin(h0)])
        path = Path2D(waypoints, start_dir=start_dir, end_dir=end_dir)
        if self._path_ok(cm, path):
            return path
        dense = Path2D(waypoints, start_dir=start_dir, end_dir=end_dir, densify_m=0.35)
        if not self._path_ok(cm, dense):
            log.warning("%s: path from %s to %s comes closer than %.2f m to an obstacle", self.name,
                        np.round(waypoints[0], 2).tolist(), np.round(waypoints[-1], 2).tolist(), PATH_CLEARANCE_M)
        return dense

    @staticmethod
    def _path_ok(cm: ClearanceMap, path: Path2D) -> bool:
        s = np.linspace(0.0, path.length, max(3, int(path.length / 0.05)))
        p = path.point(s)
        c = cm.clearance(p)
        ends = np.minimum(s, path.length - s) < 0.6
        return bool(np.all(c[~ends] >= PATH_CLEARANCE_M - 0.02)) and bool(np.all(c[ends] >= 0.08))

    def walk_to(self, goal, heading: float | None = None, look: np.ndarray | None = None,
                look_last_s: float = 4.0) -> None:
        """Walk from the current pose to ``goal`` (2,), arriving along ``heading`` when given
        (straight for the last 0.6-1.5 m, or turning in place at the goal), looking at ``look``
        (3,) over the last ``look_last_s`` seconds."""
        cm = self.cmap()
        goal = np.asarray(goal, np.float64)[:2]
        pre = None
        if heading is not None:
            dv = np.array([np.cos(heading), np.sin(heading)])
            for back in (1.5, 1.0, 0.6):
                q = goal - back * dv
                if cm.clearance(q) >= 0.35 and cm.segment_clearance(q, goal - 0.3 * dv) >= PATH_CLEARANCE_M:
                    pre = q
                    break
        if np.linalg.norm(goal - self.xy) < 0.05:
            if heading is not None:
                self.turn_to(heading)
            return
        wps = cm.plan(self.xy, pre if pre is not None else goal, hard_m=PATH_CLEARANCE_M)
        if pre is not None:
            wps = np.vstack([wps, goal[None]])
        self._walk_waypoints(cm, wps, end_dir=dv if pre is not None else None, look=look, look_last_s=look_last_s)
        if heading is not None and pre is None:
            self.turn_to(heading, gaze=look)

    def _walk_waypoints(self, cm: ClearanceMap, wps: np.ndarray, end_dir=None, look=None,
                        look_last_s: float = 4.0) -> None:
        """Walk through ``wps``; where the route turns back by more than 110 degrees, stop there and
        turn in place (a spline through such a corner would spin on the spot)."""
        pieces, cur = [], [wps[0]]
        for i in range(1, len(wps) - 1):
            cur.append(wps[i])
            a, b = wps[i] - wps[i - 1], wps[i + 1] - wps[i]
            cos = float(np.dot(a, b) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))
            if cos < np.cos(np.deg2rad(110.0)):
                pieces.append(np.asarray(cur))
                cur = [wps[i]]
        cur.append(wps[-1])
        pieces.append(np.asarray(cur))
        for i, piece in enumerate(pieces):
            last = i == len(pieces) - 1
            if np.linalg.norm(np.diff(piece, axis=0), axis=1).sum() < 1e-3:
                continue
            path = self._path(cm, piece, end_dir=end_dir if last else None)
            timing = walk_timing(path, self._speed(), self.cfg.rate_hz)
            gaze = None
            if look is not None and last:
                n = len(timing.s)
                gaze = np.full((n, 3), np.nan)
                gaze[max(0, n - self.frames(look_last_s)):] = look
            self._append(walk_channels(path, timing, gaze), piece[-1], float(path.heading(path.length)))

    def tour(self, n_goals: int) -> None:
        """Walk through ``n_goals`` random free places (2.5 m or more apart, preferably ahead),
        stopping only where the route turns back on itself."""
        cm = self.cmap()
        reach = cm.reachable(self.xy, PATH_CLEARANCE_M)
        free = cm.centres[reach & (cm.dist >= 0.7)]
        if len(free) == 0:
            return
        cur, h = self.xy.copy(), self.heading
        wps = [cur[None]]
        for _ in range(n_goals):
            d = free - cur
            dist = np.linalg.norm(d, axis=1)
            cand = dist >= 2.5
            if not cand.any():
                break
            ang = np.arctan2(d[:, 1], d[:, 0]) - h
            wgt = np.where(cand, np.exp(1.5 * np.cos(ang)), 0.0)
            g = free[self.rng.choice(len(free), p=wgt / wgt.sum())]
            leg = cm.plan(cur, g, hard_m=PATH_CLEARANCE_M)
            wps.append(leg[1:])
            if len(leg) >= 2:
                dd = leg[-1] - leg[-2]
                h = float(np.arctan2(dd[1], dd[0]))
            cur = g
        w = np.concatenate(wps)
        if len(w) < 2:
            return
        self._walk_waypoints(cm, w)

    def interact(self, inter: _Interaction) -> None:
        """Walk to the interaction's start pose (looking at the object), then perform it."""
        obj = self.objects[inter.object]
        xy0, h0 = inter.start
        self.walk_to(xy0, h0, look=obj.look_point())
        k = self.n
        self._append(inter.channels, *inter.end, poses={inter.object: inter.poses})
        self.contacts.append((k + inter.k0, k + inter.k1, inter))
        self.interactions.append({"object": inter.object, "kind": inter.kind, "hands": inter.hands,
                                  "frames": [k + inter.k0, k + inter.k1]})

    def look_back(self, name: str, side: int | None = None) -> None:
        """Walk to a free place 2-3.5 m from object ``name`` with a clear line of sight (on room
        ``side`` when given), turn to face it and look at it for ``look_back_s``."""
        obj = self.objects[name]
        target = obj.look_point()
        cm = self.cmap()
        reach = cm.reachable(self.xy, PATH_CLEARANCE_M)
        cand = cm.centres[reach & (cm.dist >= 0.6)][::3]
        d = np.linalg.norm(cand - target[:2], axis=1)
        ok = (d >= 2.0) & (d <= 3.5) & (np.linalg.norm(cand - self.xy, axis=1) >= 1.0)
        if side is not None:
            ok &= self.room.side_of(cand) == side
        cand = cand[ok]
        cand = cand[[self._line_of_sight(c, target) for c in cand]] if len(cand) else cand
        if len(cand) == 0:
            log.warning("%s: no place to look back at '%s' from", self.name, name)
            return
        goal = cand[self.rng.integers(len(cand))]
        self.walk_to(goal)
        dv = target[:2] - self.xy
        self.turn_to(float(np.arctan2(dv[1], dv[0])), gaze=target)
        self.stand(self.cfg.look_back_s, gaze=target)

    def _line_of_sight(self, a: np.ndarray, target: np.ndarray) -> bool:
        """No tall box (top above 1.3 m, bottom below 1.5 m) between ``a`` and ``target`` in XY."""
        b = target[:2]
        n = max(2, int(np.linalg.norm(b - a) / 0.1))
        s = np.linspace(0.0, 1.0, n)[:, None]
        p = a + s * (b - a)
        p = p[np.linalg.norm(p - b, axis=1) > 0.6]
        return not any(box.contains_xy(p).any() for box in self._tall)

    @property
    def _tall(self) -> tuple[Box, ...]:
        return tuple(b for b in self.room.walls + self.room.furniture if b.top > 1.3 and b.bottom < 1.5)

    # -- interactions
    def _clear_sweep(self, inter: _Interaction, min_carrier: float = 0.3) -> bool:
        """The carrier and the object's outline keep clear of everything else during the move."""
        cm = self.cmap(exclude=inter.object)
        ch = inter.channels
        if cm.clearance(ch.xy).min() < min_carrier:
            return False
        spec = self.objects[inter.object].spec
        outline = spec.outline()
        for T in inter.poses[:: max(1, len(inter.poses) // 40)]:
            q = transform_points(T, np.column_stack([outline, np.zeros(len(outline))]))[:, :2]
            if cm.clearance(q).min() < 0.05:
                return False
        return True

    def design_drag(self, name: str, kind: str) -> _Interaction:
        """A new chair pull (walking backwards) or table push (forwards) from the object's current pose."""
        obj = self.objects[name]
        spec = obj.spec
        cfg = self.cfg
        if spec.kind == "chair":
            lean, y_c, direction = 0.35, 0.0, -1.0
        else:
            lean, y_c, direction = 0.7, None, 1.0
        if y_c is None:  # one hand: its shoulder 3 cm outside the contact point
            role, p = next(iter(spec.contacts.items()))
            s = posture_shoulders(self.skel, lean, 0.0)[HANDS.index(role)]
            y_c = float(p[1] - s[1] + (0.03 if s[1] < 0 else -0.03))
        ratio = cfg.arm_reach_ratio if spec.kind == "chair" else max(cfg.arm_reach_ratio, 0.9)
        x_c, crouch = _standoff(self.skel, spec.contacts, y_c, lean, ratio, scenario=self.name)
        carrier_obj = np.array([x_c, y_c])
        best = None
        for attempt in range(40):
            if spec.kind == "chair":
                turn = np.deg2rad(self.rng.uniform(*cfg.chair_turn_deg)) * self.rng.choice([-1.0, 1.0])
                length = self.rng.uniform(1.5, 2.1)
            else:
                turn = np.deg2rad(self.rng.uniform(3.0, 8.0)) * self.rng.choice([-1.0, 1.0])
                length = self.rng.uniform(0.9, 1.3)
            inter = _rigid_drag(cfg, obj, kind, spec.contacts, carrier_obj, turn, length, direction, lean, crouch)
            if self._clear_sweep(inter):
                return inter
            best = best or inter
        log.warning("%s: no collision-free drag of '%s' found; using a colliding one", self.name, name)
        return best

    def design_door(self, name: str) -> _Interaction:
        """Pushing the door open with the right hand on the lever, stepping into the doorway."""
        obj = self.objects[name]
        cfg = self.cfg
        p = obj.spec.contacts["right_hand"]
        hinge = obj.pose[:3, 3].copy()
        yaw_c = float(yaw_of(obj.pose[:3, :3]))
        lean = 0.1
        ratio = max(cfg.arm_reach_ratio, 0.9)
        L = _arm_length(self.skel)
        best, best_score = None, -np.inf
        for attempt in range(12):
            theta = np.deg2rad(self.rng.uniform(*cfg.door_open_deg))
            b0 = -0.20
            b1 = [-0.18, -0.12, -0.24, -0.06][attempt % 4]
            turn = theta * [0.7, 0.55, 0.85][(attempt // 4) % 3]
            for crouch in np.arange(0.0, 0.2501, 0.01):
                S = posture_shoulders(self.skel, lean, float(crouch))[1]
                rem = (ratio * L) ** 2 - (p[2] - S[2]) ** 2 - max(abs(b0 - S[1]), abs(b1 - S[1])) ** 2
                if rem >= 0.2 ** 2:
                    break
            else:
                raise ConfigError(f"scenario '{self.name}': the door lever at {p[2]:.2f} m is out of reach")

            def handle_offset(s, b0=b0, b1=b1, crouch=crouch):
                S = posture_shoulders(self.skel, lean, float(crouch))[1]
                b = b0 + (b1 - b0) * s
                a = S[0] + np.sqrt((ratio * L) ** 2 - (b - S[1]) ** 2 - (p[2] - S[2]) ** 2)
                return np.column_stack([a, b])

            def pose_fn(s, theta=theta):
                return make_pose(rot_z(yaw_c + theta * s), np.broadcast_to(hinge, (len(s), 3)))

            def carrier_fn(s, theta=theta, turn=turn, handle_offset=handle_offset):
                h = (yaw_c + np.pi / 2) + turn * s
                hx = transform_points(pose_fn(s), p)[:, :2]
                o = handle_offset(s)
                c, si = np.cos(h), np.sin(h)
                return hx - np.column_stack([c * o[:, 0] - si * o[:, 1], si * o[:, 0] + c * o[:, 1]]), h

            n_move = int(round(np.rad2deg(theta) / cfg.door_speed_dps * cfg.rate_hz))
            inter = _assemble(cfg, obj, "open", obj.spec.contacts, n_move, carrier_fn, pose_fn, lean, crouch)
            score = self._door_score(inter, obj.spec)
            if score >= 0.0:
                return inter
            if score > best_score:
                best, best_score = inter, score
        log.warning("%s: door opening comes %.2f m too close to the door or walls", self.name, -best_score)
        return best

    def _door_score(self, inter: _Interaction, spec: ObjectSpec) -> float:
        """Smallest margin (m) of the carrier against walls (0.22 m) and the door leaf (0.22 m)."""
        cm = self.cmap(exclude=inter.object)
        xy = inter.channels.xy
        m_wall = float(cm.clearance(xy).min()) - 0.22
        leaf = next(b for b in spec.parts if b.name == "leaf")
        x0, x1 = leaf.center[0] - leaf.size[0] / 2, leaf.center[0] + leaf.size[0] / 2
        # distance from the carrier to the leaf segment, in the door frame
        loc = transform_points(np.linalg.inv(inter.poses), np.column_stack([xy, np.zeros(len(xy))]))
        dx = np.clip(loc[:, 0], x0, x1) - loc[:, 0]
        d = np.hypot(dx, loc[:, 1]) - leaf.size[1] / 2
        return min(m_wall, float(d.min()) - 0.22)

    # -- episodes
    def drag_episode(self, name: str, side: int | None = None) -> None:
        """Pull the chair (or push the table) to a new place, or back where the last drag began."""
        if name in self.forward:
            inter = self.forward.pop(name).reversed("push" if self.objects[name].spec.kind == "chair" else "pull")
        else:
            kind = "pull" if self.objects[name].spec.kind == "chair" else "push"
            inter = self.design_drag(name, kind)
            self.forward[name] = inter
        self.interact(inter)
        self.look_back(name, side)

    def door_episode(self, name: str) -> None:
        """Open the door and walk through (looking back from the bedroom), or close it again."""
        if name in self.forward:
            inter = self.forward.pop(name).reversed("close")
            self.interact(inter)
            self.look_back(name, side=0)
        else:
            inter = self.design_door(name)
            self.forward[name] = inter
            self.interact(inter)
            self.look_back(name, side=1)

    # -- the truth
    def truth(self, seed: int, scene_rng: np.random.Generator) -> Truth:
        cfg = self.cfg
        ch = Channels.concat(self.chunks)
        N = len(ch)
        t = np.arange(N) / cfg.rate_hz
        body = synthesize_body(self.skel, ch, cfg.rate_hz)
        objects = {}
        for name, obj in self.objects.items():
            T = np.concatenate([c if isinstance(c, np.ndarray) else np.broadcast_to(c[0], (c[1], 4, 4))
                                for c in self.obj_chunks[name]], axis=0)
            objects[name] = ObjectTruth(name, obj.motion, obj.spec.model(), np.ascontiguousarray(T), obj.hinge)
        contacts = []
        for k0, k1, inter in self.contacts:
            iv = ContactInterval(inter.object, float(t[k0]), float(t[k1]), inter.hands)
            contacts.append(ContactTruth(iv, {r: np.asarray(p, np.float64).copy() for r, p in inter.p_object_contact.items()}))
        truth = Truth(name=self.name, t=t, joint_names=self.skel.joint_names, parents=self.skel.parents.copy(),
                      offsets=self.skel.offsets.copy(), roles=dict(self.skel.roles), local_rotvec=body.local_rotvec,
                      root_translation=body.root_translation, objects=objects, contacts=contacts,
                      scene_points=room_points(self.room, cfg.scene_point_spacing_m, scene_rng))
        truth.extra = {
            "scenario": self.name, "seed": int(seed), "generator": "procedural",
            "body_height_m": cfg.body_height_m, "walk_speed_mps": cfg.walk_speed_mps,
            "segments": label_segments(ch.label, t),
            "interactions": [dict(d, start=float(t[d["frames"][0]]), end=float(t[d["frames"][1]]))
                             for d in self.interactions],
            "room": self.room.to_dict(),
        }
        check_contacts(truth)
        return truth


def label_segments(label: np.ndarray, t: np.ndarray) -> list[dict]:
    """Runs of equal labels as ``{"kind", "start", "end"}`` (s, first and last frame of the run)."""
    if len(label) == 0:
        return []
    cut = np.flatnonzero(np.diff(label)) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut - 1, [len(label) - 1]])
    return [{"kind": LABELS[int(label[a])], "start": float(t[a]), "end": float(t[b])} for a, b in zip(starts, ends)]


# ----------------------------------------------------------------------------- scenarios
def _initial_objects(names: tuple[str, ...], room: Room, cfg: ScenarioConfig, rng: np.random.Generator) -> dict:
    out = {}
    j = cfg.object_jitter_m
    for name in names:
        if name == "chair":
            xy = np.array([3.3, 4.3]) + rng.uniform(-j, j, 2)
            yaw = np.deg2rad(rng.uniform(-8.0, 8.0))
            out[name] = _Object(name, chair_spec(), "drag", make_pose(rot_z(yaw), [xy[0], xy[1], 0.0]))
        elif name == "table":
            xy = np.array([2.8, 1.75]) + rng.uniform(-j, j, 2) * np.array([1.0, 0.5])
            yaw = np.pi + np.deg2rad(rng.uniform(-5.0, 5.0))
            out[name] = _Object(name, table_spec(), "drag", make_pose(rot_z(yaw), [xy[0], xy[1], 0.0]))
        elif name == "door":
            y0, y1 = room.doorway
            spec = door_spec(width_m=(y1 - y0) - 0.04)
            hinge = room.hinge_point()
            out[name] = _Object(name, spec, "hinge", make_pose(rot_z(-np.pi / 2), hinge),
                                Hinge(hinge.copy(), np.array([0.0, 0.0, 1.0])))
    return out


_START = {"drag-chair": (5.2, 2.3), "push-table": (1.2, 3.4), "open-door": (1.3, 3.6),
          "two-objects": (5.4, 1.6), "long-walk": (5.0, 4.6)}
_OBJECTS = {"drag-chair": ("chair",), "push-table": ("table",), "open-door": ("door",),
            "two-objects": ("chair", "door"), "long-walk": ("chair", "table", "door")}


def build_truth(scenario: str, seed: int, config: ScenarioConfig | None = None,
                motion_bvh: str | Path | None = None) -> Truth:
    """The ground truth of ``scenario`` with ``seed`` (see the module docstring); with
    ``motion_bvh`` the body is that BVH clip's skeleton and motion (:mod:`.bvh_motion`)."""
    if scenario not in SCENARIOS:
        raise ConfigError(f"unknown scenario '{scenario}' (known: {', '.join(SCENARIOS)})")
    cfg = config or ScenarioConfig()
    if scenario == "long-walk" and cfg.long_walk_duration_s * cfg.rate_hz > MAX_SIM_FRAMES:
        raise ConfigError(f"config keys 'scenario.long_walk_duration_s' ({cfg.long_walk_duration_s:g} s) and "
                          f"'scenario.rate_hz' ({cfg.rate_hz:g} Hz) make {cfg.long_walk_duration_s * cfg.rate_hz:.6g} "
                          f"body frames, more than the limit of {MAX_SIM_FRAMES} (hops_graph.sim.scenarios.MAX_SIM_FRAMES)")
    if motion_bvh is not None:
        return build_bvh_truth(motion_bvh, scenario, seed, cfg)
    root = np.random.default_rng(seed)
    story_rng, scene_rng = root.spawn(2)
    room = default_flat()
    objects = _initial_objects(_OBJECTS[scenario], room, cfg, story_rng)
    start = np.asarray(_START[scenario]) + story_rng.uniform(-0.2, 0.2, 2)
    story = _Story(scenario, cfg, story_rng, room, objects, start, float(story_rng.uniform(-np.pi, np.pi)))
    story.stand(cfg.stand_start_s)
    if scenario in ("drag-chair", "push-table"):
        story.drag_episode(_OBJECTS[scenario][0])
    elif scenario == "open-door":
        story.door_episode("door")
    elif scenario == "two-objects":
        story.drag_episode("chair")
        story.door_episode("door")
    else:
        cycle = ("chair", "table", "door")
        i = 0
        while story.seconds < cfg.long_walk_duration_s:
            story.tour(int(story.rng.integers(2, 5)))
            if story.seconds >= cfg.long_walk_duration_s:
                break
            name = cycle[i % len(cycle)]
            i += 1
            if name == "door":
                story.door_episode(name)
            else:
                story.drag_episode(name)
        # leave every object visible once more and stop
    story.stand(cfg.stand_end_s)
    truth = story.truth(seed, scene_rng)
    log.info("built truth '%s' (seed %d): %.1f s, %d frames, %d contacts", scenario, seed,
             truth.t[-1], truth.n_frames, len(truth.contacts))
    return truth

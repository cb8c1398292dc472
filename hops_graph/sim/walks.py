"""The timeline of a procedural scenario and the person's walks on it (:class:`Walker`).

The walker keeps the current state (carrier position and heading, the object poses) and appends
chunks of channels: standing, turning in place, walking a smooth path planned on the clearance
map (:class:`~hops_graph.sim.clearance.ClearanceMap`) that keeps :data:`PATH_CLEARANCE_M` from
everything, random tours, and walking to a place from which to look back at an object. The
interactions and the truth are added by :class:`~hops_graph.sim.story.Story`.
"""
from __future__ import annotations

import logging

import numpy as np

from ..core.skeleton import default_skeleton
from .interactions import SimObject
from .motion import Channels, Path2D, walk_channels, walk_timing, wrap_angle
from .scenario_config import ScenarioConfig
from .clearance import ClearanceMap
from .scene import Box, Room

log = logging.getLogger(__name__)

#: Hard clearance (m) that every walked path keeps from walls, furniture and resting objects.
PATH_CLEARANCE_M = 0.25


class Walker:
    """Builds a timeline of channels and object poses, keeping the current state."""

    def __init__(self, name: str, cfg: ScenarioConfig, rng: np.random.Generator, room: Room,
                 objects: dict[str, SimObject], start_xy, start_heading: float):
        self.name = name
        self.cfg = cfg
        self.rng = rng
        self.room = room
        self.skel = default_skeleton(cfg.body_height_m)
        self.objects = objects
        self.chunks: list[Channels] = []
        self.obj_chunks: dict[str, list] = {k: [] for k in objects}
        self.n = 0
        self.xy = np.asarray(start_xy, np.float64)
        self.heading = float(start_heading)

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


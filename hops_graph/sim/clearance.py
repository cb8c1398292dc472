"""The floor's clearance in the simulated room and paths on it (:class:`ClearanceMap`).

A floor grid holds the distance to the nearest obstacle (the room's walls and furniture, and
boxes such as the objects at their current poses); a shortest-path planner on it keeps a hard
clearance from obstacles and prefers a soft one.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .scene import Box, Room


class ClearanceMap:
    """Distance (m) from each point of the floor to the nearest obstacle, on a ``cell_m`` grid.

    Obstacles are the room's walls and furniture plus ``extra`` boxes (e.g. objects at their
    current poses); outside the room counts as obstacle. :meth:`plan` finds a shortest path that
    keeps ``hard_m`` from obstacles and prefers ``soft_m``.
    """

    def __init__(self, room: Room, extra: tuple[Box, ...] = (), cell_m: float = 0.05):
        self.room = room
        self.cell = cell_m
        sx, sy = room.size
        pad = 0.25
        self.x0, self.y0 = -pad, -pad
        self.nx = int(np.ceil((sx + 2 * pad) / cell_m))
        self.ny = int(np.ceil((sy + 2 * pad) / cell_m))
        gx = self.x0 + (np.arange(self.nx) + 0.5) * cell_m
        gy = self.y0 + (np.arange(self.ny) + 0.5) * cell_m
        X, Y = np.meshgrid(gx, gy, indexing="ij")
        self.centres = np.stack([X, Y], axis=-1)
        occ = (X < 0) | (X > sx) | (Y < 0) | (Y > sy)
        for b in room.obstacles() + tuple(extra):  # grown by half a cell: thin boxes still hit cells
            occ |= b.contains_xy(self.centres, margin=0.5 * cell_m)
        self.occupied = occ
        # distance from a free cell centre to the nearest occupied cell, less half a cell
        self.dist = np.maximum(ndimage.distance_transform_edt(~occ) * cell_m - 0.5 * cell_m, 0.0)

    # -- queries
    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Clearance (m) at points (...,2), bilinear between cell centres."""
        xy = np.asarray(xy, np.float64)
        flat = xy.reshape(-1, 2)
        i = (flat[:, 0] - self.x0) / self.cell - 0.5
        j = (flat[:, 1] - self.y0) / self.cell - 0.5
        c = ndimage.map_coordinates(self.dist, [i, j], order=1, mode="constant", cval=0.0)
        return c.reshape(xy.shape[:-1])

    def segment_clearance(self, a: np.ndarray, b: np.ndarray, step_m: float = 0.05) -> float:
        """Smallest clearance along the segment a -> b (m)."""
        n = max(2, int(np.ceil(np.linalg.norm(np.asarray(b) - a) / step_m)) + 1)
        s = np.linspace(0.0, 1.0, n)[:, None]
        return float(self.clearance(a + s * (np.asarray(b) - a)).min())

    def _index(self, xy) -> tuple[int, int]:
        i = int(np.clip(np.floor((xy[0] - self.x0) / self.cell), 0, self.nx - 1))
        j = int(np.clip(np.floor((xy[1] - self.y0) / self.cell), 0, self.ny - 1))
        return i, j

    def free_points(self, min_clearance_m: float, stride: int = 4) -> np.ndarray:
        """Cell centres (K,2) with at least ``min_clearance_m`` clearance, every ``stride``-th cell."""
        d = self.dist[::stride, ::stride]
        c = self.centres[::stride, ::stride]
        return c[d >= min_clearance_m]

    # -- planning
    def _graph(self, allowed: np.ndarray, hard: float, soft: float):
        nx, ny = self.nx, self.ny
        cost = 1.0 + 6.0 * np.clip((soft - self.dist) / max(soft - hard, 1e-6), 0.0, 1.0) ** 2
        idx = np.arange(nx * ny).reshape(nx, ny)
        rows, cols, w = [], [], []
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            a = (slice(max(0, -di), nx - max(0, di)), slice(max(0, -dj), ny - max(0, dj)))
            b = (slice(a[0].start + di, a[0].stop + di), slice(a[1].start + dj, a[1].stop + dj))
            ok = allowed[a] & allowed[b]
            length = self.cell * np.hypot(di, dj)
            ww = length * 0.5 * (cost[a] + cost[b])
            rows.append(idx[a][ok])
            cols.append(idx[b][ok])
            w.append(ww[ok])
        r, c, ww = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
        n = nx * ny
        return coo_matrix((ww, (r, c)), shape=(n, n)).tocsr()

    def reachable(self, start: np.ndarray, hard_m: float = 0.25) -> np.ndarray:
        """Mask over :attr:`centres` of the cells connected to ``start`` through cells with at
        least ``hard_m`` clearance (4-connected)."""
        allowed = self._allowed(start, None, hard_m)
        lab, _ = ndimage.label(allowed)
        i, j = self._index(start)
        return lab == lab[i, j] if lab[i, j] else np.zeros_like(allowed)

    def _allowed(self, start, goal, hard):
        allowed = self.dist >= hard
        for p in (start, goal):  # let a start or goal that sits close to an obstacle connect
            if p is None:
                continue
            near = np.linalg.norm(self.centres - np.asarray(p)[:2], axis=-1) < 0.6
            allowed |= near & (self.dist >= 0.08)
        return allowed

    def plan(self, start: np.ndarray, goal: np.ndarray, hard_m: float = 0.25, soft_m: float = 0.7) -> np.ndarray:
        """Waypoints (K,2) from ``start`` to ``goal`` (both included): a shortest path on the grid
        weighted against low clearance, then shortened where straight lines keep the clearance
        of the cells they replace (or ``0.45`` m). Raises ``ValueError`` when there is no path."""
        start = np.asarray(start, np.float64)[:2]
        goal = np.asarray(goal, np.float64)[:2]
        allowed = self._allowed(start, goal, hard_m)
        g = self._graph(allowed, hard_m, soft_m)
        si, sj = self._index(start)
        gi, gj = self._index(goal)
        s, e = si * self.ny + sj, gi * self.ny + gj
        _, pred = dijkstra(g, directed=False, indices=s, return_predecessors=True)
        if e != s and pred[e] < 0:
            raise ValueError(f"no path from {start.round(2).tolist()} to {goal.round(2).tolist()} "
                             f"in room '{self.room.name}' with {hard_m} m clearance")
        cells = [e]
        while cells[-1] != s:
            cells.append(int(pred[cells[-1]]))
        cells = cells[::-1]
        raw = self.centres.reshape(-1, 2)[cells]
        raw = np.concatenate([start[None], raw[1:-1], goal[None]]) if len(raw) >= 2 else np.stack([start, goal])
        return self.shortcut(raw)

    def shortcut(self, raw: np.ndarray, want_m: float = 0.45) -> np.ndarray:
        """Drop waypoints of ``raw`` (K,2) where the straight segment keeps at least the smaller
        of ``want_m`` and the clearance of the replaced cells."""
        clr = self.clearance(raw)
        out = [0]
        i = 0
        n = len(raw)
        while i < n - 1:
            j = i + 1
            best = j
            while j < n:
                need = min(want_m, float(clr[i:j + 1].min())) - 0.02
                if self.segment_clearance(raw[i], raw[j]) >= need:
                    best = j
                    j += 2 if j + 2 < n else 1
                else:
                    break
            out.append(best)
            i = best
        return raw[out]

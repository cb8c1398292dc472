"""The simulated room: walls, floor and furniture as boxes, its scan as points, and the objects.

Everything here is static geometry in the scene frame W (z up, metres, the floor at z = 0):

- :class:`Box`, :class:`Room` and :func:`default_flat`: a furnished two-room flat of 10 x 7 m
  (a living room and, behind a partition wall with a 1 m doorway, a bedroom);
- :func:`room_points`: the pre-scanned scene as points (floor, walls, furniture), without the
  objects that move;
- :class:`ObjectSpec` and :func:`chair_spec`, :func:`table_spec`, :func:`door_spec`,
  :func:`crate_spec`: the movable objects as :class:`~hops_graph.core.capture.ObjectModel` meshes
  built from trimesh boxes, with the points where hands hold them (``p_object_contact``);
- the clearance of the floor and paths on it are :mod:`.clearance` (:class:`~.clearance.ClearanceMap`).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import trimesh

from ..core.capture import ObjectModel
from ..core.geometry import sample_triangles, make_pose, rot_z, transform_points

log = logging.getLogger(__name__)

#: Boxes whose bottom is above this height (m) do not block walking (e.g. the door lintel).
WALK_BLOCK_HEIGHT = 1.9


# ----------------------------------------------------------------------------- boxes and rooms
@dataclass(frozen=True)
class Box:
    """An oriented box: ``center`` (m, in its parent frame), full ``size`` (m) along its own x, y,
    z, and ``yaw`` (rad) about +z."""

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def pose(self) -> np.ndarray:
        """T_parent_box (4,4)."""
        return make_pose(rot_z(self.yaw), np.asarray(self.center, np.float64))

    def mesh(self) -> trimesh.Trimesh:
        return trimesh.creation.box(extents=np.asarray(self.size, np.float64), transform=self.pose())

    def moved(self, T: np.ndarray, name: str | None = None) -> "Box":
        """This box carried by a yaw-only pose ``T`` (4,4) of its parent frame."""
        c = transform_points(T, np.asarray(self.center, np.float64))
        yaw = float(np.arctan2(T[1, 0], T[0, 0])) + self.yaw
        return Box(name or self.name, tuple(float(v) for v in c), self.size, yaw)

    @property
    def bottom(self) -> float:
        return float(self.center[2] - self.size[2] / 2)

    @property
    def top(self) -> float:
        return float(self.center[2] + self.size[2] / 2)

    def contains_xy(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which points (...,2) fall inside the box's footprint grown by ``margin`` (m)."""
        d = np.asarray(xy, np.float64) - np.asarray(self.center[:2])
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        lx = c * d[..., 0] + s * d[..., 1]
        ly = -s * d[..., 0] + c * d[..., 1]
        return (np.abs(lx) <= self.size[0] / 2 + margin) & (np.abs(ly) <= self.size[1] / 2 + margin)

    def to_list(self) -> list:
        """``[name, cx, cy, cz, sx, sy, sz, yaw]`` (JSON-friendly)."""
        return [self.name, *map(float, self.center), *map(float, self.size), float(self.yaw)]


@dataclass(frozen=True)
class Room:
    """A rectangular room of interior ``size`` (m, the interior is [0, sx] x [0, sy]) with walls
    ``wall_height`` (m) high and ``wall_thickness`` (m) thick, an optional partition wall across
    x = ``partition_x`` (m) with a doorway spanning y in ``doorway`` (m) and ``door_height`` (m)
    high, and furniture boxes (in W, standing on the floor)."""

    name: str
    size: tuple[float, float]
    furniture: tuple[Box, ...] = ()
    wall_height: float = 2.6
    wall_thickness: float = 0.1
    partition_x: float | None = None
    doorway: tuple[float, float] | None = None
    door_height: float = 2.05

    @property
    def walls(self) -> tuple[Box, ...]:
        """Outer walls (outside the interior), the partition pieces and the lintel over the doorway."""
        sx, sy = self.size
        h, w = self.wall_height, self.wall_thickness
        out = [Box("wall_south", (sx / 2, -w / 2, h / 2), (sx + 2 * w, w, h)),
               Box("wall_north", (sx / 2, sy + w / 2, h / 2), (sx + 2 * w, w, h)),
               Box("wall_west", (-w / 2, sy / 2, h / 2), (w, sy, h)),
               Box("wall_east", (sx + w / 2, sy / 2, h / 2), (w, sy, h))]
        if self.partition_x is not None:
            px = self.partition_x
            y0, y1 = self.doorway if self.doorway is not None else (sy, sy)
            if y0 > 0:
                out.append(Box("partition_a", (px, y0 / 2, h / 2), (w, y0, h)))
            if y1 < sy:
                out.append(Box("partition_b", (px, (y1 + sy) / 2, h / 2), (w, sy - y1, h)))
            if self.doorway is not None:
                lh = h - self.door_height
                out.append(Box("lintel", (px, (y0 + y1) / 2, self.door_height + lh / 2), (w, y1 - y0, lh)))
        return tuple(out)

    def obstacles(self) -> tuple[Box, ...]:
        """Every box that blocks walking: walls below :data:`WALK_BLOCK_HEIGHT` and the furniture."""
        return tuple(b for b in self.walls + self.furniture if b.bottom < WALK_BLOCK_HEIGHT)

    def side_of(self, xy: np.ndarray) -> np.ndarray:
        """0 for points in front of the partition (x below it), 1 behind it (all 0 without one)."""
        xy = np.asarray(xy, np.float64)
        if self.partition_x is None:
            return np.zeros(xy.shape[:-1], np.int64)
        return (xy[..., 0] > self.partition_x).astype(np.int64)

    def hinge_point(self) -> np.ndarray:
        """Where a door in the doorway is hinged (the doorway's high-y jamb, on the floor), W m."""
        if self.doorway is None or self.partition_x is None:
            raise ValueError(f"room '{self.name}' has no doorway")
        return np.array([self.partition_x, self.doorway[1], 0.0])

    def to_dict(self) -> dict:
        """A JSON-friendly description (for ``Truth.extra``)."""
        return {"name": self.name, "size": [float(v) for v in self.size],
                "wall_height": self.wall_height, "partition_x": self.partition_x,
                "doorway": None if self.doorway is None else [float(v) for v in self.doorway],
                "boxes": [b.to_list() for b in self.walls + self.furniture]}


def default_flat() -> Room:
    """The flat of every built-in scenario: 10 x 7 m, living room (x < 6.5 m) and bedroom behind a
    partition with a 1 m doorway at y in [2, 3] m; furniture kept to the walls."""
    f = (
        Box("sofa_seat", (1.6, 6.45, 0.22), (2.2, 0.9, 0.44)),
        Box("sofa_back", (1.6, 6.82, 0.45), (2.2, 0.16, 0.9)),
        Box("bookshelf", (0.2, 5.0, 0.95), (0.36, 1.4, 1.9)),
        Box("sideboard", (4.6, 0.25, 0.45), (1.6, 0.46, 0.9)),
        Box("cabinet", (6.05, 6.6, 0.75), (0.6, 0.6, 1.5)),
        Box("tv_stand", (0.2, 1.2, 0.3), (0.4, 1.0, 0.6)),
        Box("bed", (8.9, 5.9, 0.28), (1.6, 2.0, 0.56)),
        Box("headboard", (8.9, 6.93, 0.55), (1.6, 0.1, 1.1)),
        Box("desk", (9.65, 2.0, 0.375), (0.6, 1.2, 0.75)),
        Box("wardrobe", (7.3, 6.65, 1.0), (1.2, 0.6, 2.0)),
        Box("nightstand", (7.85, 6.7, 0.25), (0.4, 0.4, 0.5)),
    )
    return Room("flat", (10.0, 7.0), f, partition_x=6.5, doorway=(2.0, 3.0))


# ----------------------------------------------------------------------------- points
def _sample_mesh(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` area-weighted uniform samples on a mesh, drawn from ``rng``."""
    return sample_triangles(np.asarray(mesh.triangles), n, rng)


def room_points(room: Room, spacing_m: float, rng: np.random.Generator) -> np.ndarray:
    """The room's scan (P,3) in W: floor, the faces of the walls that face the interior, and the
    furniture, about one point per ``spacing_m``^2 of surface (random, from ``rng``)."""
    sx, sy = room.size
    density = 1.0 / spacing_m ** 2
    n_floor = int(round(sx * sy * density))
    floor = np.column_stack([rng.random(n_floor) * sx, rng.random(n_floor) * sy, np.zeros(n_floor)])
    boxes = room.walls + room.furniture
    keep = np.ones(n_floor, bool)
    for b in room.furniture:  # the floor under furniture is not seen
        keep &= ~b.contains_xy(floor[:, :2])
    parts = [floor[keep]]
    eps = 1e-3
    for b in boxes:
        m = b.mesh()
        p = _sample_mesh(m, int(round(m.area * density)), rng)
        inside = ((p[:, 0] > -eps) & (p[:, 0] < sx + eps) & (p[:, 1] > -eps) & (p[:, 1] < sy + eps)
                  & (p[:, 2] > eps) & (p[:, 2] <= room.wall_height + eps))
        parts.append(p[inside])
    pts = np.concatenate(parts, axis=0)
    log.debug("room '%s': %d scene points at %.3f m spacing", room.name, len(pts), spacing_m)
    return pts


# ----------------------------------------------------------------------------- objects
@dataclass(frozen=True)
class ObjectSpec:
    """A movable object: ``kind``; ``parts`` (boxes in the object frame: origin on the floor at the
    footprint centre, or on the hinge axis for a door; z up); ``contacts`` maps a hand role to the
    wrist's point in the object frame (m) while holding it; ``look_at`` a point (object frame, m)
    that the person looks at."""

    kind: str
    parts: tuple[Box, ...]
    contacts: dict = field(default_factory=dict)
    look_at: tuple[float, float, float] = (0.0, 0.0, 0.5)

    def model(self) -> ObjectModel:
        """The object's mesh (one box per part, concatenated) in the object frame."""
        mesh = trimesh.util.concatenate([p.mesh() for p in self.parts])
        return ObjectModel(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64))

    def footprint(self, T_world_object: np.ndarray) -> tuple[Box, ...]:
        """The parts that block walking, as boxes in W for a yaw-only pose."""
        return tuple(p.moved(T_world_object, f"{self.kind}.{p.name}") for p in self.parts
                     if p.bottom < WALK_BLOCK_HEIGHT)

    def outline(self, n_per_edge: int = 6) -> np.ndarray:
        """Points (K,2) around the footprint of every part, in the object frame (m)."""
        out = []
        s = np.linspace(-0.5, 0.5, n_per_edge)
        for p in self.parts:
            hx, hy = p.size[0], p.size[1]
            loc = np.concatenate([np.column_stack([s * hx, np.full_like(s, hy / 2)]),
                                  np.column_stack([s * hx, np.full_like(s, -hy / 2)]),
                                  np.column_stack([np.full_like(s, hx / 2), s * hy]),
                                  np.column_stack([np.full_like(s, -hx / 2), s * hy])])
            c, si = np.cos(p.yaw), np.sin(p.yaw)
            out.append(loc @ np.array([[c, si], [-si, c]]) + np.asarray(p.center[:2]))
        return np.concatenate(out)


def chair_spec() -> ObjectSpec:
    """A chair facing +x: seat 0.46 m square at 0.47 m, four legs, a backrest at x = -0.21 m whose
    top edge (0.97 m) both hands hold, 1.5 cm above it and 0.32 m apart."""
    legs = tuple(Box(f"leg{i}", (sx * 0.2, sy * 0.2, 0.215), (0.04, 0.04, 0.43))
                 for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))))
    parts = legs + (Box("seat", (0.0, 0.0, 0.45), (0.46, 0.46, 0.04)),
                    Box("backrest", (-0.21, 0.0, 0.72), (0.04, 0.44, 0.5)))
    contacts = {"left_hand": np.array([-0.21, 0.16, 0.985]), "right_hand": np.array([-0.21, -0.16, 0.985])}
    return ObjectSpec("chair", parts, contacts, look_at=(0.0, 0.0, 0.6))


def table_spec() -> ObjectSpec:
    """A table 1.2 x 0.8 m with its top at 0.76 m; the right hand pushes it from its -x edge, the
    wrist 6 cm in from the edge and 1.5 cm above the top."""
    legs = tuple(Box(f"leg{i}", (sx * 0.55, sy * 0.35, 0.36), (0.05, 0.05, 0.72))
                 for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))))
    parts = legs + (Box("top", (0.0, 0.0, 0.74), (1.2, 0.8, 0.04)),)
    contacts = {"right_hand": np.array([-0.54, -0.12, 0.775])}
    return ObjectSpec("table", parts, contacts, look_at=(0.0, 0.0, 0.6))


def door_spec(width_m: float = 0.96) -> ObjectSpec:
    """A door leaf ``width_m`` wide, 4 cm thick and 2.02 m high whose hinge axis is the object's
    z axis (origin on the floor at the hinge); the leaf runs along +x, lever handles on both faces
    at 1.0 m height and 8 cm from the free edge. The right hand holds the lever on the -y face."""
    hx = width_m - 0.08
    parts = (Box("leaf", (0.01 + width_m / 2, 0.0, 1.02), (width_m, 0.04, 2.02)),
             Box("lever_a", (hx, -0.06, 1.0), (0.12, 0.025, 0.025)),
             Box("lever_b", (hx, 0.06, 1.0), (0.12, 0.025, 0.025)),
             Box("neck_a", (hx + 0.05, -0.035, 1.0), (0.02, 0.03, 0.02)),
             Box("neck_b", (hx + 0.05, 0.035, 1.0), (0.02, 0.03, 0.02)))
    contacts = {"right_hand": np.array([hx, -0.085, 1.0])}
    return ObjectSpec("door", parts, contacts, look_at=(0.5 * width_m, 0.0, 1.1))


def crate_spec(width_m: float, depth_m: float, height_m: float, handle_z_m: float | None = None,
               handle_gap_m: float = 0.0, handle_span_m: float | None = None) -> ObjectSpec:
    """A crate ``depth_m`` (x) by ``width_m`` (y) by ``height_m`` (z) standing on the floor, its
    origin at the centre of its footprint; optionally a pull handle: a bar ``handle_span_m`` long
    (along y) at height ``handle_z_m``, ``handle_gap_m`` behind the crate's -x face, on two rails
    and posts. Contacts are set by the caller."""
    parts = [Box("body", (0.0, 0.0, height_m / 2), (depth_m, width_m, height_m))]
    if handle_z_m is not None:
        span = handle_span_m if handle_span_m is not None else width_m
        xb = -depth_m / 2 - handle_gap_m
        zb = handle_z_m
        parts.append(Box("handle", (xb, 0.0, zb), (0.03, span, 0.03)))
        for sy in (1.0, -1.0):
            y = sy * (span / 2 - 0.015)
            if handle_gap_m > 0.0:
                parts.append(Box(f"rail{int(sy)}", (xb + handle_gap_m / 2, y, zb), (handle_gap_m, 0.03, 0.03)))
            lo, hi = sorted((zb, height_m))
            if hi - lo > 0.02:
                parts.append(Box(f"post{int(sy)}", (-depth_m / 2 + 0.015, y, (lo + hi) / 2), (0.03, 0.03, hi - lo)))
    return ObjectSpec("crate", tuple(parts), {}, look_at=(0.0, 0.0, height_m / 2))

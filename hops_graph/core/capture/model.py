"""The capture format's typed data model: one dataclass per part of a capture folder.

See ``docs/format.md`` for the files each class stands for; units are in the docstrings.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ... import FORMAT_NAME
from ...errors import CaptureError
from .files import _ROOT, _load_points_npy

Hands = Literal["left", "right", "both"]
Motion = Literal["drag", "hinge", "free", "static"]
HANDS: tuple[str, ...] = ("left", "right", "both")
MOTIONS: tuple[str, ...] = ("drag", "hinge", "free", "static")
ROLES: tuple[str, ...] = ("root", "head", "left_hand", "right_hand")
CALIB_KEYS: tuple[str, ...] = ("T_head_camera", "T_world_imu", "camera_time_offset")
#: The match-confidence gate of the method (camera localizations at or above it are trusted).
CONFIDENCE_GATE = 0.5


@dataclass
class BodyStream:
    """IMU motion capture (or truth) of a skeleton: ``body.npz``.

    ``t`` (N,) s strictly increasing; ``joint_names`` (J,); ``parents`` (J,) with -1 for the
    root only and ``parents[j] < j``; ``offsets`` (J,3) m, rest offset of each joint in its
    parent's frame; ``local_rotvec`` (N,J,3) rad, axis-angle of each joint relative to its
    parent (the root's relative to the stream's world frame); ``root_translation`` (N,3) m.
    """

    t: np.ndarray
    joint_names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    local_rotvec: np.ndarray
    root_translation: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def joint_index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"no joint named '{name}' (joints: {', '.join(self.joint_names)})") from None

    def slice(self, start: int, stop: int) -> "BodyStream":
        """Frames ``start:stop`` as a new stream (the skeleton is shared)."""
        return BodyStream(self.t[start:stop], self.joint_names, self.parents, self.offsets,
                          self.local_rotvec[start:stop], self.root_translation[start:stop])


@dataclass
class CameraStream:
    """Head-camera localizations in the scene frame W: ``camera.npz``.

    ``t`` (M,) s on the camera clock; ``T_world_camera`` (M,4,4), a NaN block where the
    localization failed; ``confidence`` (M,) in [0, 1] (0 where it failed).
    """

    t: np.ndarray
    T_world_camera: np.ndarray
    confidence: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """Frames that hold a localization (not NaN)."""
        return np.isfinite(self.T_world_camera).all(axis=(1, 2))

    def gated(self, gate: float = CONFIDENCE_GATE) -> np.ndarray:
        """Frames that hold a localization with confidence >= ``gate``."""
        return self.valid & (self.confidence >= gate)


def empty_camera() -> CameraStream:
    """The camera stream of a capture without ``camera.npz``: no frame."""
    return CameraStream(np.zeros(0), np.zeros((0, 4, 4)), np.zeros(0))


@dataclass
class ObjectLocalizations:
    """Visual localizations of one object in W: ``objects/<name>/localizations.npz``."""

    t: np.ndarray
    T_world_object: np.ndarray
    confidence: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return np.isfinite(self.T_world_object).all(axis=(1, 2))


@dataclass
class Hinge:
    """A hinge axis in W: a point on it (m) and a unit direction."""

    point: np.ndarray
    axis: np.ndarray


@dataclass
class ObjectModel:
    """An object's mesh (``faces`` set) or point cloud (``faces`` None), in the object frame, m."""

    vertices: np.ndarray
    faces: np.ndarray | None = None

    def sample_points(self, n: int, seed: int = 0) -> np.ndarray:
        """``n`` points on the surface (area-weighted), or a subset of a point cloud; seeded."""
        rng = np.random.default_rng(seed)
        if self.faces is None or len(self.faces) == 0:
            idx = rng.choice(len(self.vertices), size=min(n, len(self.vertices)), replace=False)
            return self.vertices[np.sort(idx)]
        from ..geometry import sample_triangles

        return sample_triangles(self.vertices[self.faces], n, rng)


@dataclass
class SceneObject:
    """One object of the capture: ``objects/<name>/``."""

    name: str
    motion: str
    model: ObjectModel
    localizations: ObjectLocalizations
    hinge: Hinge | None = None
    model_file: str = "model.ply"


@dataclass
class ContactInterval:
    """A span of the body clock (s) in which ``hands`` touch ``object``."""

    object: str
    start: float
    end: float
    hands: str

    @property
    def hand_roles(self) -> tuple[str, ...]:
        return {"left": ("left_hand",), "right": ("right_hand",),
                "both": ("left_hand", "right_hand")}[self.hands]


@dataclass
class Calibration:
    """``calib.json``: any field may be None, and the solver then estimates it.

    ``T_head_camera`` (4,4) camera -> head joint (X^IC); ``T_world_imu`` (4,4) frame Z -> W
    (X^WZ); ``camera_time_offset`` s, with ``t_body = t_camera + camera_time_offset``.
    """

    T_head_camera: np.ndarray | None = None
    T_world_imu: np.ndarray | None = None
    camera_time_offset: float | None = None

    def is_empty(self) -> bool:
        return self.T_head_camera is None and self.T_world_imu is None and self.camera_time_offset is None


@dataclass
class GroundTruth:
    """``gt/``: never read by a solver. ``objects`` maps a name to (t (N,), T_world_object (N,4,4)).

    ``points_dir`` is ``gt/points/`` when present and ``point_frames`` the sorted body-frame
    indices that have a point cloud there (headers checked on read, data loaded on demand).
    """

    body: BodyStream
    objects: dict[str, tuple[np.ndarray, np.ndarray]]
    calib: Calibration
    points_dir: Path | None = None
    point_frames: tuple[int, ...] = ()

    def frame_points(self, index: int) -> np.ndarray:
        """The ground-truth point cloud of body frame ``index`` (P,3), from ``gt/points/``."""
        if self.points_dir is None:
            raise CaptureError("gt/points", "this capture has no ground-truth point clouds")
        path = self.points_dir / f"frame_{index}.npy"
        if not os.path.lexists(path):
            raise CaptureError(path, "no point cloud for this frame", frame=index)
        token = _ROOT.set(Path(os.path.realpath(self.points_dir.parent.parent)))
        try:
            pts = _load_points_npy(path, index)
        finally:
            _ROOT.reset(token)
        return np.asarray(pts, dtype=np.float64)


@dataclass
class Meta:
    """``meta.json``: format name and version, sequence name, joint roles, free-form extras."""

    name: str
    body_roles: dict[str, str]
    format: str = FORMAT_NAME
    version: int = 1
    extra: dict = field(default_factory=dict)


@dataclass
class Capture:
    """One capture sequence in memory; see ``docs/format.md``."""

    meta: Meta
    body: BodyStream
    camera: CameraStream
    contacts: list[ContactInterval]
    objects: dict[str, SceneObject]
    scene_points: np.ndarray | None = None
    calib: Calibration = field(default_factory=Calibration)
    gt: GroundTruth | None = None
    path: Path | None = None

    def role_index(self, role: str) -> int:
        """Joint index of a body role (``root``, ``head``, ``left_hand``, ``right_hand``)."""
        return self.body.joint_index(self.meta.body_roles[role])

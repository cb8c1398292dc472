"""The capture format, version 1: typed data model, validating reader and atomic writer.

A capture is one folder (``docs/format.md`` is the reference). :func:`read_capture` loads and
validates it; every fault raises :class:`~hops_graph.errors.CaptureError` naming the file, the
key and the first bad frame. :func:`write_capture` writes into a temporary sibling folder,
reads it back with :func:`read_capture` and only then renames it into place, so a failed or
invalid write never leaves a half-written capture.
"""
from __future__ import annotations

import json
import logging
import os
import re
import shutil
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from . import FORMAT_NAME, FORMAT_VERSIONS
from .errors import CaptureError

log = logging.getLogger(__name__)

Hands = Literal["left", "right", "both"]
Motion = Literal["drag", "hinge", "free", "static"]
HANDS: tuple[str, ...] = ("left", "right", "both")
MOTIONS: tuple[str, ...] = ("drag", "hinge", "free", "static")
ROLES: tuple[str, ...] = ("root", "head", "left_hand", "right_hand")
CALIB_KEYS: tuple[str, ...] = ("T_head_camera", "T_world_imu", "camera_time_offset")
#: Slack (s) when comparing a contact interval with the body recording, and gt times with body times.
TIME_TOLERANCE = 1e-6

#: Largest allowed |R^T R - I| entry of a rotation block, and |last row - [0 0 0 1]| entry.
POSE_TOLERANCE = 1e-5
#: The match-confidence gate of the method (camera localizations at or above it are trusted).
CONFIDENCE_GATE = 0.5


# ----------------------------------------------------------------------------- data model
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
        from .geometry import sample_triangles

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
        if not path.exists():
            raise CaptureError(path, "no point cloud for this frame", frame=index)
        pts = _load_points_npy(path, index)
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


# ----------------------------------------------------------------------------- validation
def _fail(file, message, key=None, frame=None):
    raise CaptureError(file, message, key=key, frame=frame)


def _first_bad(mask: np.ndarray) -> int:
    """Index along axis 0 of the first True entry of ``mask`` (any over trailing axes)."""
    m = mask.reshape(mask.shape[0], -1).any(axis=1) if mask.ndim > 1 else mask
    return int(np.argmax(m))


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` archive, loaded without pickle; faults name the key."""
    if not path.exists():
        _fail(path, "required file is missing")
    if not path.is_file():
        _fail(path, "must be a file, found a folder")
    if not zipfile.is_zipfile(path):
        _fail(path, "is not an .npz archive (write it with numpy.savez)")
    out: dict[str, np.ndarray] = {}
    try:
        with np.load(path, allow_pickle=False) as z:
            for k in z.files:
                try:
                    out[k] = z[k]
                except ValueError as e:  # object arrays need pickle: refuse them
                    _fail(path, f"holds an object array, which cannot be read without pickle "
                                f"(store numbers as float/int arrays and text as numpy unicode): {e}", key=k)
    except CaptureError:
        raise
    except Exception as e:  # zip errors, truncated files
        _fail(path, f"is not a readable .npz file: {e}")
    return out


def _load_json(path: Path) -> dict:
    if not path.exists():
        _fail(path, "required file is missing")
    if not path.is_file():
        _fail(path, "must be a file, found a folder")
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except json.JSONDecodeError as e:
        _fail(path, f"is not valid JSON (line {e.lineno}, column {e.colno}): {e.msg}")
    except UnicodeDecodeError as e:
        _fail(path, f"is not UTF-8 text: {e}")
    if not isinstance(data, dict):
        _fail(path, "must hold a JSON object at the top level")
    return data


def _require(data: dict, key: str, file: Path):
    if key not in data:
        _fail(file, "required key is missing", key=key)
    return data[key]


def _check_array(data: dict, key: str, file: Path, shape: tuple, kind: str = "f",
                 finite: bool = True, dims: str | None = None, per_frame: bool = True) -> np.ndarray:
    """Check presence, dtype kind ('f' float, 'i' int, 'U' str) and shape (None = any length).

    ``dims`` names the expected shape in the message (e.g. ``"(N,J,3)"``). Non-finite values are
    reported with the first bad index along axis 0 as the frame when ``per_frame``, else in the
    message (for per-joint arrays such as ``offsets``).
    """
    a = _require(data, key, file)
    if kind == "f" and a.dtype.kind not in "fiu":
        _fail(file, f"must be a float array, got dtype {a.dtype}", key=key)
    if kind == "i" and a.dtype.kind not in "iu":
        _fail(file, f"must be an integer array, got dtype {a.dtype}", key=key)
    if kind == "U" and a.dtype.kind not in "US":
        _fail(file, f"must be a string array, got dtype {a.dtype}", key=key)
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        want = "(" + ",".join("?" if s is None else str(s) for s in shape)
        want += ",)" if len(shape) == 1 else ")"
        if dims and any(s is not None for s in shape):
            want = f"{dims} = {want}"
        elif dims:
            want = dims
        _fail(file, f"has shape {a.shape}, expected {want}", key=key)
    if kind == "U" and a.dtype.kind == "S":
        try:
            a = np.char.decode(a, "utf-8")
        except UnicodeDecodeError as e:
            _fail(file, f"holds bytes that are not UTF-8 text: {e}", key=key)
    if kind == "f":
        a = a.astype(np.float64, copy=False)
        if finite and not np.isfinite(a).all():
            i = _first_bad(~np.isfinite(a))
            if per_frame:
                _fail(file, "holds NaN or infinite values", key=key, frame=i)
            _fail(file, f"holds NaN or infinite values (first at row {i})", key=key)
    return a


def _check_times(t: np.ndarray, file: Path, key: str = "t") -> None:
    if t.shape[0] == 0:
        _fail(file, "is empty: at least one frame is required", key=key)
    if not np.isfinite(t).all():
        _fail(file, "holds NaN or infinite times", key=key, frame=_first_bad(~np.isfinite(t)))
    d = np.diff(t)
    if (d <= 0).any():
        k = int(np.argmax(d <= 0)) + 1
        _fail(file, f"times must be strictly increasing ({t[k - 1]!r} then {t[k]!r})", key=key, frame=k)


def _check_poses(T: np.ndarray, file: Path, key: str, allow_nan_rows: bool) -> np.ndarray:
    """Validate (M,4,4) poses; returns the mask of frames that hold a pose."""
    finite = np.isfinite(T)
    full = finite.all(axis=(1, 2))
    if allow_nan_rows:
        none = np.isnan(T).all(axis=(1, 2))
        partial = ~full & ~none
        if partial.any():
            _fail(file, "a failed estimate must be an all-NaN 4x4 block; this block is partly NaN "
                        "or holds infinite values", key=key, frame=_first_bad(partial))
    elif not full.all():
        _fail(file, "holds NaN or infinite values", key=key, frame=_first_bad(~full))
    P = T[full]
    idx = np.flatnonzero(full)
    if len(P):
        last = np.abs(P[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1)
        if (last > POSE_TOLERANCE).any():
            _fail(file, "last row of a pose must be [0 0 0 1]", key=key,
                  frame=int(idx[np.argmax(last > POSE_TOLERANCE)]))
        R = P[:, :3, :3]
        err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
        det = np.linalg.det(R)
        bad = (err > POSE_TOLERANCE) | (det <= 0)
        if bad.any():
            k = int(np.argmax(bad))
            _fail(file, f"rotation block is not orthonormal with det +1 (|R^T R - I| = {err[k]:.2e}, "
                        f"det = {det[k]:.4f}, tolerance {POSE_TOLERANCE:g})", key=key, frame=int(idx[k]))
    return full


def _check_confidence(c: np.ndarray, valid: np.ndarray, file: Path) -> None:
    if not np.isfinite(c).all():
        _fail(file, "holds NaN or infinite values", key="confidence", frame=_first_bad(~np.isfinite(c)))
    bad = (c < 0) | (c > 1)
    if bad.any():
        _fail(file, f"must lie in [0, 1], got {c[_first_bad(bad)]!r}", key="confidence", frame=_first_bad(bad))
    bad = ~valid & (c != 0)
    if bad.any():
        _fail(file, "must be 0 where the localization failed (NaN pose)", key="confidence",
              frame=_first_bad(bad))


def _parse_body(data: dict, file: Path) -> BodyStream:
    t = _check_array(data, "t", file, (None,), dims="(N,)")
    _check_times(t, file)
    n = t.shape[0]
    names = _check_array(data, "joint_names", file, (None,), kind="U", dims="(J,)")
    J = names.shape[0]
    if J == 0:
        _fail(file, "must name at least one joint", key="joint_names")
    names_t = tuple(str(s) for s in names)
    if len(set(names_t)) != J:
        dup = next(s for s in names_t if names_t.count(s) > 1)
        _fail(file, f"joint names must be unique ('{dup}' repeats)", key="joint_names")
    parents = _check_array(data, "parents", file, (J,), kind="i", dims="(J,)").astype(np.int64)
    if parents[0] != -1:
        _fail(file, "joint 0 must be the root (parent -1)", key="parents")
    bad = (parents >= np.arange(J)) | (parents < -1)
    bad[0] = False
    if bad.any():
        j = _first_bad(bad)
        _fail(file, f"parents[j] < j must hold, joint {j} ('{names_t[j]}') has parent {parents[j]}", key="parents")
    if (parents[1:] == -1).any():
        j = int(np.argmax(parents[1:] == -1)) + 1
        _fail(file, f"only joint 0 may have parent -1, joint {j} ('{names_t[j]}') has it too", key="parents")
    offsets = _check_array(data, "offsets", file, (J, 3), dims="(J,3)", per_frame=False)
    if np.abs(offsets[0]).max() > POSE_TOLERANCE:
        log.warning("%s: offsets[0] of the root is %s, not zeros; forward kinematics ignores it "
                    "(put the root's position into root_translation)", file, offsets[0].tolist())
    rv = _check_array(data, "local_rotvec", file, (n, J, 3), dims="(N,J,3)")
    tr = _check_array(data, "root_translation", file, (n, 3), dims="(N,3)")
    return BodyStream(t, names_t, parents, offsets, rv, tr)


def _body_to_npz(b: BodyStream) -> dict[str, np.ndarray]:
    return {"t": np.asarray(b.t, np.float64), "joint_names": np.array(b.joint_names, dtype=str),
            "parents": np.asarray(b.parents, np.int64), "offsets": np.asarray(b.offsets, np.float64),
            "local_rotvec": np.asarray(b.local_rotvec, np.float64),
            "root_translation": np.asarray(b.root_translation, np.float64)}


def _parse_pose_stream(data: dict, file: Path, key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = _check_array(data, "t", file, (None,), dims="(N,)")
    _check_times(t, file)
    m = t.shape[0]
    T = _check_array(data, key, file, (m, 4, 4), finite=False, dims="(len(t),4,4)")
    valid = _check_poses(T, file, key, allow_nan_rows=True)
    c = _check_array(data, "confidence", file, (m,), finite=False, dims="(len(t),)")
    _check_confidence(c, valid, file)
    return t, T, c


def _parse_matrix(value, file: Path, key: str) -> np.ndarray:
    try:
        T = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        _fail(file, "must be a 4x4 list of numbers", key=key)
    if T.shape != (4, 4):
        _fail(file, f"must be 4x4, got shape {T.shape}", key=key)
    try:
        _check_poses(T[None], file, key, allow_nan_rows=False)
    except CaptureError as e:  # a single matrix: no frame to name
        raise CaptureError(file, e.detail, key=key) from None
    return T


def _parse_calib(path: Path) -> Calibration:
    if not path.exists():
        return Calibration()
    d = _load_json(path)
    unknown = sorted(set(d) - set(CALIB_KEYS))
    if unknown:
        log.warning("%s: ignoring unknown keys %s (known: %s)", path, ", ".join(unknown),
                    ", ".join(CALIB_KEYS))
    c = Calibration()
    if d.get("T_head_camera") is not None:
        c.T_head_camera = _parse_matrix(d["T_head_camera"], path, "T_head_camera")
    if d.get("T_world_imu") is not None:
        c.T_world_imu = _parse_matrix(d["T_world_imu"], path, "T_world_imu")
    if d.get("camera_time_offset") is not None:
        v = d["camera_time_offset"]
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not np.isfinite(v):
            _fail(path, f"must be a finite number of seconds, got {v!r}", key="camera_time_offset")
        c.camera_time_offset = float(v)
    return c


def _calib_to_json(c: Calibration) -> dict:
    d = {}
    if c.T_head_camera is not None:
        d["T_head_camera"] = np.asarray(c.T_head_camera).tolist()
    if c.T_world_imu is not None:
        d["T_world_imu"] = np.asarray(c.T_world_imu).tolist()
    if c.camera_time_offset is not None:
        d["camera_time_offset"] = float(c.camera_time_offset)
    return d


def _parse_meta(path: Path) -> Meta:
    d = _load_json(path)
    fmt = _require(d, "format", path)
    if fmt != FORMAT_NAME:
        _fail(path, f"unknown format '{fmt}', expected '{FORMAT_NAME}'", key="format")
    ver = _require(d, "version", path)
    if ver not in FORMAT_VERSIONS or isinstance(ver, bool):
        known = ", ".join(str(v) for v in FORMAT_VERSIONS)
        _fail(path, f"unknown version {ver!r}: this reader knows version {known}", key="version")
    name = d.get("name", path.parent.name)
    roles = _require(d, "body_roles", path)
    if not isinstance(roles, dict):
        _fail(path, "must map role names to joint names", key="body_roles")
    for r in ROLES:
        if r not in roles:
            _fail(path, f"role '{r}' is missing (roles needed: {', '.join(ROLES)})", key=f"body_roles.{r}")
        if not isinstance(roles[r], str):
            _fail(path, f"must be a joint name, got {roles[r]!r}", key=f"body_roles.{r}")
    extra = {k: v for k, v in d.items() if k not in ("format", "version", "name", "body_roles")}
    return Meta(name=str(name), body_roles=dict(roles), format=fmt, version=int(ver), extra=extra)


def _parse_contacts(path: Path, objects: dict[str, SceneObject], t_body: np.ndarray) -> list[ContactInterval]:
    d = _load_json(path)
    items = _require(d, "intervals", path)
    if not isinstance(items, list):
        _fail(path, "must be a list of intervals", key="intervals")
    out = []
    for i, it in enumerate(items):
        key = f"intervals[{i}]"
        if not isinstance(it, dict):
            _fail(path, "must be an object with object, start, end, hands", key=key)
        for k in ("object", "start", "end", "hands"):
            if k not in it:
                _fail(path, "required key is missing", key=f"{key}.{k}")
        if not isinstance(it["object"], str) or it["object"] not in objects:
            _fail(path, f"names object '{it['object']}', which has no objects/{it['object']}/ folder",
                  key=f"{key}.object")
        for k in ("start", "end"):
            v = it[k]
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not np.isfinite(v):
                _fail(path, f"must be a finite time in seconds, got {v!r}", key=f"{key}.{k}")
        if not isinstance(it["hands"], str) or it["hands"] not in HANDS:
            _fail(path, f"must be one of {', '.join(HANDS)}, got {it['hands']!r}", key=f"{key}.hands")
        s, e = float(it["start"]), float(it["end"])
        if not s < e:
            _fail(path, f"start ({s}) must be before end ({e})", key=key)
        if s < t_body[0] - TIME_TOLERANCE or e > t_body[-1] + TIME_TOLERANCE:
            _fail(path, f"interval [{s}, {e}] s lies outside the recording "
                        f"[{t_body[0]}, {t_body[-1]}] s of body.npz", key=key)
        out.append(ContactInterval(str(it["object"]), s, e, str(it["hands"])))
    for name in objects:
        mine = sorted((i for i, c in enumerate(out) if c.object == name), key=lambda i: (out[i].start, i))
        for i, j in zip(mine, mine[1:]):
            a, b = out[i], out[j]
            if b.start < a.end:
                _fail(path, f"intervals of object '{name}' overlap (intervals[{i}] [{a.start}, {a.end}] and "
                            f"intervals[{j}] [{b.start}, {b.end}])", key=f"intervals[{max(i, j)}]")
    return out


def _read_model(path: Path) -> ObjectModel:
    if not path.exists():
        _fail(path, "object model file is missing")
    import trimesh  # heavy: imported on use

    try:
        geom = trimesh.load(path, process=False, force=None)
    except Exception as e:
        _fail(path, f"cannot be read as a mesh or point cloud: {e}")
    if isinstance(geom, trimesh.Scene):
        geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
    v = np.asarray(geom.vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[0] == 0 or not np.isfinite(v).all():
        _fail(path, "must hold at least one finite vertex")
    faces = np.asarray(geom.faces, dtype=np.int64) if getattr(geom, "faces", None) is not None and len(geom.faces) else None
    return ObjectModel(v, faces)


def _write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray | None = None) -> None:
    """Binary little-endian PLY with float64 vertices (lossless) and int32 triangle faces."""
    v = np.ascontiguousarray(vertices, dtype="<f8")
    header = ["ply", "format binary_little_endian 1.0", "comment written by hops-graph",
              f"element vertex {len(v)}", "property double x", "property double y", "property double z"]
    if faces is not None:
        header += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    header.append("end_header")
    data = [("\n".join(header) + "\n").encode("ascii"), v.tobytes()]
    if faces is not None:
        f = np.asarray(faces)
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces must be triangles (F,3), got shape {f.shape}")
        rec = np.empty(len(f), dtype=[("n", "u1"), ("i", "<i4", (3,))])
        rec["n"] = 3
        rec["i"] = f
        data.append(rec.tobytes())
    path.write_bytes(b"".join(data))


def _write_model(path: Path, model: ObjectModel) -> None:
    """Write a mesh or point cloud in the format its file name says (lossless binary PLY for ``.ply``)."""
    if path.suffix.lower() == ".ply":
        _write_ply(path, model.vertices, model.faces)
        return
    import trimesh

    if model.faces is not None:
        geom = trimesh.Trimesh(model.vertices, model.faces, process=False)
    else:
        geom = trimesh.PointCloud(model.vertices)
    geom.export(path, file_type=path.suffix.lower().lstrip("."))


def read_points_file(path: Path) -> np.ndarray:
    """Points (P,3) of a PLY/PCD/XYZ file via Open3D (the vertices for a mesh)."""
    import open3d as o3d

    path = Path(path)
    if not path.exists():
        _fail(path, "file is missing")
    pc = o3d.io.read_point_cloud(str(path))
    pts = np.asarray(pc.points, dtype=np.float64)
    if len(pts) == 0:
        mesh = o3d.io.read_triangle_mesh(str(path))
        pts = np.asarray(mesh.vertices, dtype=np.float64)
    if len(pts) == 0:
        _fail(path, "holds no points (or is not a point-cloud file Open3D reads)")
    finite = np.isfinite(pts).all(axis=1)
    if not finite.any():
        _fail(path, "holds no finite points")
    return pts[finite]


def _write_points_file(path: Path, pts: np.ndarray) -> None:
    _write_ply(path, np.asarray(pts, np.float64))


def _parse_object(folder: Path) -> SceneObject:
    name = folder.name
    jpath = folder / "object.json"
    d = _load_json(jpath)
    motion = _require(d, "motion", jpath)
    if motion not in MOTIONS:
        _fail(jpath, f"must be one of {', '.join(MOTIONS)}, got {motion!r}", key="motion")
    hinge = None
    if motion == "hinge":
        h = _require(d, "hinge", jpath)
        if not isinstance(h, dict):
            _fail(jpath, "must be an object with point and axis", key="hinge")
        vec = {}
        for k in ("point", "axis"):
            if k not in h:
                _fail(jpath, "required key is missing", key=f"hinge.{k}")
            v = h[k]
            ok = (isinstance(v, list) and len(v) == 3
                  and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v))
            if not ok or not np.isfinite(np.asarray(v, np.float64)).all():
                _fail(jpath, f"must be a list of 3 finite numbers, got {v!r}", key=f"hinge.{k}")
            vec[k] = np.asarray(v, np.float64)
        norm = np.linalg.norm(vec["axis"])
        if norm < 1e-9:
            _fail(jpath, "hinge axis must not be zero", key="hinge.axis")
        hinge = Hinge(vec["point"], vec["axis"] / norm)
    elif "hinge" in d:
        log.warning("%s: ignoring 'hinge', which only applies to motion 'hinge' (motion is '%s')",
                    jpath, motion)
    model_file = d.get("model", "model.ply")
    if not isinstance(model_file, str) or not model_file:
        _fail(jpath, f"must be a file name, got {model_file!r}", key="model")
    if Path(model_file).is_absolute() or ".." in Path(model_file).parts:
        _fail(jpath, f"must be a file inside objects/{name}/, got {model_file!r}", key="model")
    model = _read_model(folder / model_file)
    lpath = folder / "localizations.npz"
    t, T, c = _parse_pose_stream(_load_npz(lpath), lpath, "T_world_object")
    return SceneObject(name, motion, model, ObjectLocalizations(t, T, c), hinge, model_file)


_POINTS_NAME = re.compile(r"frame_(\d+)\.npy")


def _load_points_npy(path: Path, index: int, mmap: bool = False) -> np.ndarray:
    """A ``gt/points/frame_<index>.npy`` array, checked to be float (P,3), without pickle."""
    try:
        a = np.load(path, allow_pickle=False, mmap_mode="r" if mmap else None)
    except ValueError as e:
        _fail(path, f"cannot be read without pickle (object arrays are not allowed) or is not an .npy "
                    f"array: {e}", frame=index)
    except Exception as e:
        _fail(path, f"is not a readable .npy file: {e}", frame=index)
    if not isinstance(a, np.ndarray) or a.dtype.kind not in "fiu" or a.ndim != 2 or a.shape[1] != 3:
        what = f"dtype {a.dtype}, shape {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
        _fail(path, f"must be a float array of shape (P,3), got {what}", frame=index)
    return a


def _parse_gt_points(pdir: Path, n_frames: int) -> tuple[int, ...]:
    frames = []
    for f in sorted(pdir.iterdir()):
        if f.suffix != ".npy":
            continue
        m = _POINTS_NAME.fullmatch(f.name)
        if m is None:
            _fail(f, "point-cloud files must be named frame_<body frame index>.npy")
        idx = int(m.group(1))
        if idx >= n_frames:
            _fail(f, f"names body frame {idx}, but body.npz has {n_frames} frames", frame=idx)
        _load_points_npy(f, idx, mmap=True)
        frames.append(idx)
    return tuple(sorted(frames))


def _parse_gt(folder: Path, body: BodyStream, object_names) -> GroundTruth:
    bpath = folder / "body.npz"
    gbody = _parse_body(_load_npz(bpath), bpath)
    objects = {}
    odir = folder / "objects"
    if odir.is_dir():
        for f in sorted(odir.glob("*.npz")):
            if f.stem not in object_names:
                _fail(f, f"is the truth of object '{f.stem}', which has no objects/{f.stem}/ folder")
            d = _load_npz(f)
            t = _check_array(d, "t", f, (None,), dims="(N,)")
            _check_times(t, f)
            if t.shape != body.t.shape:
                _fail(f, f"must hold every body frame: {t.shape[0]} times, body.npz has {body.n_frames}",
                      key="t")
            off = np.abs(t - body.t) > TIME_TOLERANCE
            if off.any():
                k = _first_bad(off)
                _fail(f, f"must be the body clock: {t[k]!r} s where body.npz has {body.t[k]!r} s",
                      key="t", frame=k)
            T = _check_array(d, "T_world_object", f, (t.shape[0], 4, 4), dims="(N,4,4)")
            _check_poses(T, f, "T_world_object", allow_nan_rows=False)
            objects[f.stem] = (t, T)
    cpath = folder / "calib.json"
    calib = _parse_calib(cpath)
    pdir = folder / "points"
    if pdir.is_dir():
        return GroundTruth(gbody, objects, calib, pdir, _parse_gt_points(pdir, body.n_frames))
    return GroundTruth(gbody, objects, calib, None, ())


def read_capture(path: str | Path, load_gt: bool = True) -> Capture:
    """Load and validate a capture folder; raises :class:`CaptureError` on the first fault."""
    root = Path(path)
    if not root.is_dir():
        _fail(root, "is not a capture folder (no such directory)")
    meta = _parse_meta(root / "meta.json")
    bpath = root / "body.npz"
    body = _parse_body(_load_npz(bpath), bpath)
    for role, joint in meta.body_roles.items():
        if joint not in body.joint_names:
            _fail(root / "meta.json", f"names joint '{joint}', which body.npz does not have",
                  key=f"body_roles.{role}")
    cpath = root / "camera.npz"
    if cpath.exists():
        t, T, c = _parse_pose_stream(_load_npz(cpath), cpath, "T_world_camera")
        camera = CameraStream(t, T, c)
    else:  # a capture without head-camera localizations (an import of IMU data alone)
        camera = empty_camera()
    objects = {}
    odir = root / "objects"
    if odir.is_dir():
        for folder in sorted(p for p in odir.iterdir() if p.is_dir() and not p.name.startswith(".")):
            objects[folder.name] = _parse_object(folder)
    contacts = _parse_contacts(root / "contacts.json", objects, body.t)
    scene = read_points_file(root / "scene.ply") if (root / "scene.ply").exists() else None
    calib = _parse_calib(root / "calib.json")
    gt = _parse_gt(root / "gt", body, objects) if load_gt and (root / "gt").is_dir() else None
    log.debug("read capture %s: %d body frames, %d camera frames, %d objects",
              root, body.n_frames, len(camera.t), len(objects))
    return Capture(meta, body, camera, contacts, objects, scene, calib, gt, root)


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serializable")


def _write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(data, indent=2, allow_nan=False, default=_json_default) + "\n",
                    encoding="utf-8")


def _check_folder_name(name: str, what: str) -> None:
    if not isinstance(name, str) or not name or name.startswith(".") or Path(name).name != name:
        raise CaptureError(what, f"object name {name!r} must be a plain folder name "
                                 "(no slashes, not empty, not starting with '.')")


def write_capture(cap: Capture, path: str | Path, overwrite: bool = False,
                  gt_points: dict[int, np.ndarray] | None = None, validate: bool = True) -> Path:
    """Write ``cap`` as a capture folder at ``path``, atomically (temporary folder, then rename).

    ``gt_points`` optionally maps body-frame indices to ground-truth point clouds (P,3) that are
    written to ``gt/points/frame_<index>.npy``. With ``validate`` (the default) the written
    folder is read back with :func:`read_capture` before it is moved into place, so a capture
    that breaks the format raises :class:`CaptureError` (naming the file as it would be under
    ``path``) and nothing is left behind. An existing ``path`` is only replaced with
    ``overwrite=True``, and then only once the new folder is complete.
    """
    dest = Path(path)
    if dest.exists() and not overwrite:
        raise CaptureError(dest, "already exists (pass overwrite=True, or --force on the CLI)")
    for name, obj in cap.objects.items():
        _check_folder_name(name, "objects/")
        mf = Path(obj.model_file)
        if not obj.model_file or mf.is_absolute() or ".." in mf.parts:
            raise CaptureError(f"objects/{name}/object.json", f"must be a file inside objects/{name}/, "
                                                              f"got {obj.model_file!r}", key="model")
    dest.parent.mkdir(parents=True, exist_ok=True)
    tag = uuid.uuid4().hex[:8]
    tmp = dest.parent / f".{dest.name}.writing-{tag}"
    old = dest.parent / f".{dest.name}.replaced-{tag}"
    tmp.mkdir()  # plain mkdir: the folder gets the user's usual permissions (mkdtemp's are 0700)
    try:
        _write_tree(cap, tmp, gt_points)
        if validate:
            try:
                read_capture(tmp)
            except CaptureError as e:
                raise CaptureError(str(e.file).replace(str(tmp), str(dest)), e.detail,
                                   key=e.key, frame=e.frame) from None
        if dest.exists() or dest.is_symlink():
            os.replace(dest, old)
            try:
                os.replace(tmp, dest)
            except BaseException:
                os.replace(old, dest)
                raise
            if old.is_dir() and not old.is_symlink():
                shutil.rmtree(old, ignore_errors=True)
            else:
                old.unlink(missing_ok=True)
        else:
            os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    cap.path = dest
    log.debug("wrote capture %s", dest)
    return dest


def _write_tree(cap: Capture, tmp: Path, gt_points: dict[int, np.ndarray] | None) -> None:
    meta = {"format": cap.meta.format, "version": cap.meta.version, "name": cap.meta.name,
            "body_roles": cap.meta.body_roles}
    meta.update({k: v for k, v in cap.meta.extra.items() if k not in meta})
    _write_json(tmp / "meta.json", meta)
    np.savez(tmp / "body.npz", **_body_to_npz(cap.body))
    if len(cap.camera.t):
        np.savez(tmp / "camera.npz", t=np.asarray(cap.camera.t, np.float64),
                 T_world_camera=np.asarray(cap.camera.T_world_camera, np.float64),
                 confidence=np.asarray(cap.camera.confidence, np.float64))
    contacts = {"intervals": [{"object": c.object, "start": float(c.start), "end": float(c.end),
                               "hands": c.hands} for c in cap.contacts]}
    _write_json(tmp / "contacts.json", contacts)
    for name, obj in cap.objects.items():
        od = tmp / "objects" / name
        od.mkdir(parents=True)
        oj = {"motion": obj.motion, "model": obj.model_file}
        if obj.hinge is not None:
            oj["hinge"] = {"point": np.asarray(obj.hinge.point, np.float64).tolist(),
                           "axis": np.asarray(obj.hinge.axis, np.float64).tolist()}
        _write_json(od / "object.json", oj)
        (od / obj.model_file).parent.mkdir(parents=True, exist_ok=True)
        _write_model(od / obj.model_file, obj.model)
        loc = obj.localizations
        np.savez(od / "localizations.npz", t=np.asarray(loc.t, np.float64),
                 T_world_object=np.asarray(loc.T_world_object, np.float64),
                 confidence=np.asarray(loc.confidence, np.float64))
    if cap.scene_points is not None:
        _write_points_file(tmp / "scene.ply", cap.scene_points)
    if not cap.calib.is_empty():
        _write_json(tmp / "calib.json", _calib_to_json(cap.calib))
    if cap.gt is not None:
        gd = tmp / "gt"
        (gd / "objects").mkdir(parents=True)
        np.savez(gd / "body.npz", **_body_to_npz(cap.gt.body))
        for name, (t, T) in cap.gt.objects.items():
            _check_folder_name(name, "gt/objects/")
            np.savez(gd / "objects" / f"{name}.npz", t=np.asarray(t, np.float64),
                     T_world_object=np.asarray(T, np.float64))
        _write_json(gd / "calib.json", _calib_to_json(cap.gt.calib))
        if gt_points:
            (gd / "points").mkdir()
            for idx, pts in sorted(gt_points.items()):
                np.save(gd / "points" / f"frame_{int(idx)}.npy", np.asarray(pts, np.float64))
        elif gt_points is None and cap.gt.points_dir is not None and cap.gt.point_frames:
            # a capture that was read: carry its point clouds over
            (gd / "points").mkdir()
            for idx in cap.gt.point_frames:
                shutil.copyfile(cap.gt.points_dir / f"frame_{idx}.npy", gd / "points" / f"frame_{idx}.npy")

"""The capture format, version 1: typed data model, validating reader and atomic writer.

A capture is one folder (``docs/format.md`` is the reference). :func:`read_capture` loads and
validates it; every fault raises :class:`~hops_graph.errors.CaptureError` naming the file, the
key and the first bad frame. :func:`write_capture` writes into a temporary sibling folder,
reads it back with :func:`read_capture` and only then renames it into place, so a failed or
invalid write never leaves a half-written capture.
"""
from __future__ import annotations

import contextvars
import json
import logging
import os
import re
import shutil
import stat
import unicodedata
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from .. import FORMAT_NAME, FORMAT_VERSIONS, limits
from ..errors import CaptureError
from .safe_io import load_npz, npy_header, read_json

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


# ----------------------------------------------------------------------------- validation
def _fail(file, message, key=None, frame=None):
    raise CaptureError(file, message, key=key, frame=frame)


def _first_bad(mask: np.ndarray) -> int:
    """Index along axis 0 of the first True entry of ``mask`` (any over trailing axes)."""
    m = mask.reshape(mask.shape[0], -1).any(axis=1) if mask.ndim > 1 else mask
    return int(np.argmax(m))


#: The capture folder being read (set by :func:`read_capture`): every file it opens must resolve
#: inside it (a symlink leading outside the capture is refused).
_ROOT: contextvars.ContextVar[Path | None] = contextvars.ContextVar("hops_capture_root", default=None)
#: Longest ``.ply`` header read before the data starts, bytes.
MAX_PLY_HEADER_BYTES = 64 * 1024
#: Characters that are not safe in a file name on some system (besides control characters).
UNSAFE_NAME_CHARS = '/\\:*?"<>|'


def _short(v, n: int = 60) -> str:
    """A repr of ``v`` for a message: numbers with :g, long reprs cut to ``n`` characters."""
    if isinstance(v, (float, np.floating)) and not isinstance(v, bool):
        return f"{float(v):g}"
    if isinstance(v, np.integer):
        return str(int(v))
    r = repr(v)
    return r if len(r) <= n else r[:n - 3] + "..."


def _file_kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _inside_root(path: Path, what: str = "file") -> None:
    """Refuse ``path`` when it resolves outside the capture being read (a symlink out of it)."""
    root = _ROOT.get()
    if root is None:
        return
    try:
        real = Path(os.path.realpath(path))
    except (OSError, ValueError, RuntimeError) as e:
        _fail(path, f"cannot be resolved: {e}")
    if real != root and root not in real.parents:
        _fail(path, f"is a symlink leading outside the capture (to {real}); copy the {what} into the "
                    "capture folder instead")


def _check_file(path: Path) -> os.stat_result:
    """``path`` must exist, resolve inside the capture and be a regular file (never opened
    otherwise: a FIFO or ``/dev/zero`` would block or never end). Returns its stat."""
    try:
        st = os.stat(path)  # follows symlinks
    except FileNotFoundError:
        if os.path.islink(path):
            _fail(path, f"is a symlink to {os.readlink(path)}, which does not exist")
        _fail(path, "required file is missing")
    except (OSError, ValueError) as e:
        _fail(path, f"cannot be read: {getattr(e, 'strerror', None) or e}")
    if not stat.S_ISREG(st.st_mode):
        kind = _file_kind(st.st_mode)
        if kind == "a folder":
            _fail(path, "must be a file, found a folder")
        link = f" (a symlink to {os.path.realpath(path)})" if os.path.islink(path) else ""
        _fail(path, f"is {kind}{link}, not a regular file")
    _inside_root(path)
    return st


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` archive, loaded without pickle and checked against
    :mod:`hops_graph.limits` before it is decompressed (:func:`hops_graph.core.safe_io.load_npz`)."""
    _check_file(path)
    return load_npz(path)


def _load_json(path: Path) -> dict:
    st = _check_file(path)
    if st.st_size > limits.MAX_JSON_BYTES:
        _fail(path, f"is {st.st_size} bytes, more than the limit of {limits.MAX_JSON_BYTES} bytes for a JSON "
                    "file (hops_graph.limits.MAX_JSON_BYTES)")
    data = read_json(path)
    if not isinstance(data, dict):
        _fail(path, "must hold a JSON object at the top level")
    return data


def _number(v) -> float | None:
    """``v`` as a finite float when it is a JSON number (not a bool), else None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        x = float(v)
    except (OverflowError, ValueError):
        return None
    return x if np.isfinite(x) else None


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
        why = " (complex values are refused: store the real part)" if a.dtype.kind == "c" else ""
        _fail(file, f"must be a float array, got dtype {a.dtype}{why}", key=key)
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


def _check_times(t: np.ndarray, file: Path, key: str = "t", rate: bool = True) -> None:
    """Times: at least one, finite, within ``limits.MAX_ABS_TIME_S``, strictly increasing by at
    least ``limits.MIN_TIME_STEP_S``, spanning at most ``limits.MAX_DURATION_S`` and
    ``limits.MAX_FRAMES`` frames; with ``rate`` (a sensor stream, not the sparse localizations of an
    object) the median rate within ``limits.MIN_RATE_HZ`` .. ``limits.MAX_RATE_HZ``."""
    n = t.shape[0]
    if n == 0:
        _fail(file, "is empty: at least one frame is required", key=key)
    if n > limits.MAX_FRAMES:
        _fail(file, f"holds {n} frames, more than the limit of {limits.MAX_FRAMES:.3g} "
                    "(hops_graph.limits.MAX_FRAMES)", key=key)
    if not np.isfinite(t).all():
        _fail(file, "holds NaN or infinite times", key=key, frame=_first_bad(~np.isfinite(t)))
    big = np.abs(t) > limits.MAX_ABS_TIME_S
    if big.any():
        k = _first_bad(big)
        _fail(file, f"time {t[k]:g} s is beyond the limit of +-{limits.MAX_ABS_TIME_S:g} s "
                    "(hops_graph.limits.MAX_ABS_TIME_S)", key=key, frame=k)
    d = np.diff(t)
    if (d <= 0).any():
        k = int(np.argmax(d <= 0)) + 1
        _fail(file, f"times must be strictly increasing ({t[k - 1]:.9g} s then {t[k]:.9g} s)", key=key, frame=k)
    small = d < limits.MIN_TIME_STEP_S
    if small.any():
        k = int(np.argmax(small)) + 1
        _fail(file, f"step of {d[k - 1]:g} s from the previous frame is below the limit of "
                    f"{limits.MIN_TIME_STEP_S:g} s (hops_graph.limits.MIN_TIME_STEP_S)", key=key, frame=k)
    duration = float(t[-1] - t[0])
    if duration > limits.MAX_DURATION_S:
        _fail(file, f"spans {duration:g} s ({t[0]:g} to {t[-1]:g} s), more than the limit of "
                    f"{limits.MAX_DURATION_S:g} s (hops_graph.limits.MAX_DURATION_S)", key=key)
    if rate and n > 1:
        r = 1.0 / float(np.median(d))
        if not limits.MIN_RATE_HZ <= r <= limits.MAX_RATE_HZ:
            _fail(file, f"median rate {r:g} Hz is outside {limits.MIN_RATE_HZ:g} to {limits.MAX_RATE_HZ:g} Hz "
                        "(hops_graph.limits.MIN_RATE_HZ, MAX_RATE_HZ)", key=key)


def _check_positions(P: np.ndarray, file: Path, key: str, what: str = "position",
                     per_frame: bool = True) -> None:
    """Refuse coordinates beyond ``limits.MAX_POSITION_M`` (NaN rows are left to other checks);
    ``P`` has the points along its last axis of 3, frames along axis 0."""
    with np.errstate(invalid="ignore"):
        big = np.abs(P) > limits.MAX_POSITION_M
    if big.any():
        k = _first_bad(big) if P.ndim > 1 else 0
        v = float(np.abs(P[k][np.isfinite(P[k])]).max()) if P.ndim > 1 else float(np.abs(P).max())
        msg = (f"{what} coordinate of {v:g} m is beyond the limit of +-{limits.MAX_POSITION_M:g} m "
               "(hops_graph.limits.MAX_POSITION_M)")
        if per_frame and P.ndim > 1:
            _fail(file, msg, key=key, frame=k)
        _fail(file, msg + (f" (row {k})" if P.ndim > 1 else ""), key=key)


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
        with np.errstate(invalid="ignore"):
            big = (np.abs(P[:, :3, 3]) > limits.MAX_POSITION_M).any(axis=1)
        if big.any():
            k = int(np.argmax(big))
            _fail(file, f"translation coordinate of {np.abs(P[k, :3, 3]).max():g} m is beyond the limit of "
                        f"+-{limits.MAX_POSITION_M:g} m (hops_graph.limits.MAX_POSITION_M)", key=key,
                  frame=int(idx[k]))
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
        _fail(file, f"must lie in [0, 1], got {c[_first_bad(bad)]:g}", key="confidence", frame=_first_bad(bad))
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
        seen: set[str] = set()
        dup = next(s for s in names_t if s in seen or seen.add(s))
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
    _check_positions(offsets, file, "offsets", "offset", per_frame=False)
    if np.abs(offsets[0]).max() > POSE_TOLERANCE:
        log.warning("%s: offsets[0] of the root is %s, not zeros; forward kinematics ignores it "
                    "(put the root's position into root_translation)", file, offsets[0].tolist())
    rv = _check_array(data, "local_rotvec", file, (n, J, 3), dims="(N,J,3)")
    tr = _check_array(data, "root_translation", file, (n, 3), dims="(N,3)")
    _check_positions(tr, file, "root_translation")
    return BodyStream(t, names_t, parents, offsets, rv, tr)


def _body_to_npz(b: BodyStream) -> dict[str, np.ndarray]:
    return {"t": np.asarray(b.t, np.float64), "joint_names": np.array(b.joint_names, dtype=str),
            "parents": np.asarray(b.parents, np.int64), "offsets": np.asarray(b.offsets, np.float64),
            "local_rotvec": np.asarray(b.local_rotvec, np.float64),
            "root_translation": np.asarray(b.root_translation, np.float64)}


def _parse_pose_stream(data: dict, file: Path, key: str,
                       rate: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = _check_array(data, "t", file, (None,), dims="(N,)")
    _check_times(t, file, rate=rate)
    m = t.shape[0]
    T = _check_array(data, key, file, (m, 4, 4), finite=False, dims="(len(t),4,4)")
    valid = _check_poses(T, file, key, allow_nan_rows=True)
    c = _check_array(data, "confidence", file, (m,), finite=False, dims="(len(t),)")
    _check_confidence(c, valid, file)
    return t, T, c


def _parse_matrix(value, file: Path, key: str) -> np.ndarray:
    try:
        T = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError, RecursionError):
        _fail(file, "must be a 4x4 list of numbers", key=key)
    if T.shape != (4, 4):
        _fail(file, f"must be 4x4, got shape {T.shape}", key=key)
    try:
        _check_poses(T[None], file, key, allow_nan_rows=False)
    except CaptureError as e:  # a single matrix: no frame to name
        raise CaptureError(file, e.detail, key=key) from None
    return T


def _parse_calib(path: Path) -> Calibration:
    if not os.path.lexists(path):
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
        x = _number(v)
        if x is None:
            _fail(path, f"must be a finite number of seconds, got {_short(v)}", key="camera_time_offset")
        if abs(x) > limits.MAX_ABS_TIME_S:
            _fail(path, f"offset {x:g} s is beyond the limit of +-{limits.MAX_ABS_TIME_S:g} s "
                        "(hops_graph.limits.MAX_ABS_TIME_S)", key="camera_time_offset")
        c.camera_time_offset = x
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


def check_name(name, file, key: str | None = None, what: str = "name") -> str:
    """``name`` as a string that is safe in file names: at most ``limits.MAX_NAME_CHARS``
    characters, no control characters, none of ``/ \\ : * ? " < > |``; else CaptureError."""
    if not isinstance(name, str):
        _fail(file, f"{what} must be a string, got {type(name).__name__} {_short(name)}", key=key)
    if not name.strip():
        _fail(file, f"{what} must not be empty", key=key)
    if len(name) > limits.MAX_NAME_CHARS:
        _fail(file, f"{what} '{name[:40]}...' has {len(name)} characters, more than the limit of "
                    f"{limits.MAX_NAME_CHARS} (hops_graph.limits.MAX_NAME_CHARS): file names made from it "
                    "would be too long", key=key)
    bad = [c for c in name if c in UNSAFE_NAME_CHARS or unicodedata.category(c) in ("Cc", "Cs")]
    if bad:
        _fail(file, f"{what} {_short(name)} holds {_short(bad[0])}, which is not safe in a file name "
                    f"(control characters and {' '.join(UNSAFE_NAME_CHARS)} are refused)", key=key)
    return name


def _parse_meta(path: Path) -> Meta:
    d = _load_json(path)
    fmt = _require(d, "format", path)
    if fmt != FORMAT_NAME:
        _fail(path, f"unknown format {_short(fmt)}, expected '{FORMAT_NAME}'", key="format")
    ver = _require(d, "version", path)
    known = ", ".join(str(v) for v in FORMAT_VERSIONS)
    if type(ver) is not int:
        _fail(path, f"must be the integer {known}, got {type(ver).__name__} {_short(ver)}", key="version")
    if ver not in FORMAT_VERSIONS:
        _fail(path, f"unknown version {ver}: this reader knows version {known}", key="version")
    if "name" in d:
        name = check_name(d["name"], path, key="name", what="sequence name")
    else:
        name = check_name(path.parent.name, path, key="name",
                          what="sequence name (the folder's name, as meta.json has no 'name' to use instead)")
    roles = _require(d, "body_roles", path)
    if not isinstance(roles, dict):
        _fail(path, "must map role names to joint names", key="body_roles")
    for r in ROLES:
        if r not in roles:
            _fail(path, f"role '{r}' is missing (roles needed: {', '.join(ROLES)})", key=f"body_roles.{r}")
    for r, j in roles.items():
        if not isinstance(j, str):
            _fail(path, f"must be a joint name, got {_short(j)}", key=f"body_roles.{r}")
    extra = {k: v for k, v in d.items() if k not in ("format", "version", "name", "body_roles")}
    return Meta(name=name, body_roles=dict(roles), format=fmt, version=ver, extra=extra)


_HAND_ROLES = {"left": ("left_hand",), "right": ("right_hand",), "both": ("left_hand", "right_hand")}


def _parse_contacts(path: Path, objects: dict[str, SceneObject], t_body: np.ndarray) -> list[ContactInterval]:
    """``contacts.json``; each interval must span at least one body frame step, a hand may not be
    in two intervals at once, and there are at most N/2 intervals for N body frames."""
    d = _load_json(path)
    items = _require(d, "intervals", path)
    if not isinstance(items, list):
        _fail(path, "must be a list of intervals", key="intervals")
    n = len(t_body)
    if len(items) > n // 2:
        _fail(path, f"holds {len(items)} intervals, more than the {n // 2} that {n} body frames allow "
                    "(each interval spans at least one body frame step)", key="intervals")
    dt = float(np.median(np.diff(t_body))) if n > 1 else None
    out = []
    for i, it in enumerate(items):
        key = f"intervals[{i}]"
        if not isinstance(it, dict):
            _fail(path, "must be an object with object, start, end, hands", key=key)
        for k in ("object", "start", "end", "hands"):
            if k not in it:
                _fail(path, "required key is missing", key=f"{key}.{k}")
        if not isinstance(it["object"], str) or it["object"] not in objects:
            o = it["object"] if isinstance(it["object"], str) else _short(it["object"])
            _fail(path, f"names object '{str(o)[:60]}', which has no objects/{str(o)[:60]}/ folder",
                  key=f"{key}.object")
        se = []
        for k in ("start", "end"):
            x = _number(it[k])
            if x is None:
                _fail(path, f"must be a finite time in seconds, got {_short(it[k])}", key=f"{key}.{k}")
            se.append(x)
        if not isinstance(it["hands"], str) or it["hands"] not in HANDS:
            _fail(path, f"must be one of {', '.join(HANDS)}, got {_short(it['hands'])}", key=f"{key}.hands")
        s, e = se
        if not s < e:
            _fail(path, f"start ({s:g} s) must be before end ({e:g} s)", key=key)
        if s < t_body[0] - TIME_TOLERANCE or e > t_body[-1] + TIME_TOLERANCE:
            _fail(path, f"interval [{s:g}, {e:g}] s lies outside the recording "
                        f"[{t_body[0]:g}, {t_body[-1]:g}] s of body.npz", key=key)
        if dt is None:
            _fail(path, f"interval [{s:g}, {e:g}] s cannot span a body frame step: body.npz has a single frame",
                  key=key)
        if e - s < dt * (1.0 - 1e-6):
            _fail(path, f"interval [{s:.9g}, {e:.9g}] s lasts {e - s:g} s, shorter than one body frame step "
                        f"({dt:g} s): an interval must span at least one step", key=key)
        out.append(ContactInterval(it["object"], s, e, it["hands"]))
    for name in objects:
        mine = sorted((i for i, c in enumerate(out) if c.object == name), key=lambda i: (out[i].start, i))
        for i, j in zip(mine, mine[1:]):
            a, b = out[i], out[j]
            if b.start < a.end:
                _fail(path, f"intervals of object '{name}' overlap (intervals[{i}] [{a.start:g}, {a.end:g}] s and "
                            f"intervals[{j}] [{b.start:g}, {b.end:g}] s)", key=f"intervals[{max(i, j)}]")
    for role in ("left_hand", "right_hand"):
        mine = sorted((i for i, c in enumerate(out) if role in _HAND_ROLES[c.hands]),
                      key=lambda i: (out[i].start, i))
        for i, j in zip(mine, mine[1:]):
            a, b = out[i], out[j]
            if b.start < a.end:
                _fail(path, f"the {role.replace('_', ' ')} touches two objects at once: intervals[{i}] "
                            f"('{a.object}', [{a.start:g}, {a.end:g}] s) and intervals[{j}] ('{b.object}', "
                            f"[{b.start:g}, {b.end:g}] s) overlap", key=f"intervals[{max(i, j)}]")
    return out


#: Model file formats read (single-file formats: no archive is unpacked, no other file followed).
MODEL_SUFFIXES = (".ply", ".obj", ".stl", ".off")
_PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
              "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}


def _check_ply_header(path: Path, size: int) -> None:
    """Refuse a PLY whose header declares more elements than ``limits.MAX_ARRAY_ELEMENTS`` or more
    data than the file holds, before a reader allocates it (files that are not PLY pass)."""
    try:
        with open(path, "rb") as f:
            head = f.read(MAX_PLY_HEADER_BYTES)
    except OSError as e:
        _fail(path, f"cannot be read: {e.strerror or e}")
    if not head.startswith(b"ply"):
        if path.suffix.lower() == ".ply":
            _fail(path, "is not a PLY file (it does not start with 'ply')")
        return
    end = head.find(b"end_header")
    if end < 0:
        _fail(path, f"PLY header has no end_header within its first {MAX_PLY_HEADER_BYTES} bytes")
    binary = False
    total = 0
    min_bytes = 0
    count = 0
    for line in head[:end].decode("ascii", "replace").splitlines():
        w = line.split()
        if not w:
            continue
        if w[0] == "format" and len(w) > 1:
            binary = w[1].startswith("binary")
        elif w[0] == "element":
            try:
                count = int(w[2])
            except (IndexError, ValueError):
                _fail(path, f"PLY header line {_short(line)} does not give an element count")
            if count < 0:
                _fail(path, f"PLY header declares a negative element count: {_short(line)}")
        elif w[0] == "property":
            total += count
            if len(w) >= 3 and w[1] == "list":
                min_bytes += count * _PLY_SIZES.get(w[2], 1)
            else:
                min_bytes += count * (_PLY_SIZES.get(w[1], 1) if binary else 1)
        if total > limits.MAX_ARRAY_ELEMENTS:
            _fail(path, f"PLY header declares more than {limits.MAX_ARRAY_ELEMENTS:.3g} values, the limit "
                        "(hops_graph.limits.MAX_ARRAY_ELEMENTS)")
    if min_bytes > size - end:
        _fail(path, f"is truncated: its PLY header declares at least {min_bytes} bytes of data, the file "
                    f"holds {max(0, size - end)}")


def _read_model(path: Path) -> ObjectModel:
    if not os.path.lexists(path):
        _fail(path, "object model file is missing")
    if path.suffix.lower() not in MODEL_SUFFIXES:
        _fail(path, f"model file must be one of {', '.join(MODEL_SUFFIXES)}, got '{path.suffix or path.name}'")
    st = _check_file(path)
    _check_ply_header(path, st.st_size)
    import trimesh  # heavy: imported on use

    try:
        geom = trimesh.load(path, process=False, force=None)
        if isinstance(geom, trimesh.Scene):
            geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
        v = np.asarray(geom.vertices, dtype=np.float64)
        faces = getattr(geom, "faces", None)
        faces = np.asarray(faces, dtype=np.int64) if faces is not None and len(faces) else None
    except Exception as e:  # noqa: BLE001 (trimesh raises many kinds on broken files)
        _fail(path, f"cannot be read as a mesh or point cloud: {str(e)[:200]}")
    if v.ndim != 2 or v.shape[0] == 0 or v.shape[1] != 3 or not np.isfinite(v).all():
        _fail(path, "must hold at least one finite vertex")
    _check_positions(v, path, None, "vertex", per_frame=False)
    if faces is not None and (faces.ndim != 2 or faces.shape[1] != 3 or faces.min() < 0
                              or faces.max() >= len(v)):
        _fail(path, f"faces must be triangles indexing the {len(v)} vertices")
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
    path = Path(path)
    if not os.path.lexists(path):
        _fail(path, "file is missing")
    st = _check_file(path)
    _check_ply_header(path, st.st_size)
    import open3d as o3d

    try:
        pc = o3d.io.read_point_cloud(str(path))
        pts = np.asarray(pc.points, dtype=np.float64)
        if len(pts) == 0:
            mesh = o3d.io.read_triangle_mesh(str(path))
            pts = np.asarray(mesh.vertices, dtype=np.float64)
    except Exception as e:  # noqa: BLE001
        _fail(path, f"cannot be read as a point cloud: {str(e)[:200]}")
    if len(pts) == 0:
        _fail(path, "holds no points (or is not a point-cloud file Open3D reads)")
    finite = np.isfinite(pts).all(axis=1)
    if not finite.any():
        _fail(path, "holds no finite points")
    pts = pts[finite]
    _check_positions(pts, path, None, "point", per_frame=False)
    return pts


def _write_points_file(path: Path, pts: np.ndarray) -> None:
    _write_ply(path, np.asarray(pts, np.float64))


def _parse_object(folder: Path) -> SceneObject:
    name = check_name(folder.name, folder, what="object name (the folder's name)")
    _inside_root(folder, "object folder")
    jpath = folder / "object.json"
    d = _load_json(jpath)
    motion = _require(d, "motion", jpath)
    if not isinstance(motion, str) or motion not in MOTIONS:
        _fail(jpath, f"must be one of {', '.join(MOTIONS)}, got {_short(motion)}", key="motion")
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
            xs = [_number(x) for x in v] if isinstance(v, list) and len(v) == 3 else None
            if xs is None or any(x is None for x in xs):
                _fail(jpath, f"must be a list of 3 finite numbers, got {_short(v)}", key=f"hinge.{k}")
            vec[k] = np.asarray(xs, np.float64)
        _check_positions(vec["point"], jpath, "hinge.point", "hinge point", per_frame=False)
        norm = np.linalg.norm(vec["axis"])
        if norm < 1e-9:
            _fail(jpath, "hinge axis must not be zero", key="hinge.axis")
        hinge = Hinge(vec["point"], vec["axis"] / norm)
    elif "hinge" in d:
        log.warning("%s: ignoring 'hinge', which only applies to motion 'hinge' (motion is '%s')",
                    jpath, motion)
    model_file = d.get("model", "model.ply")
    if not isinstance(model_file, str) or not model_file:
        _fail(jpath, f"must be a file name, got {_short(model_file)}", key="model")
    if len(model_file) > 255 or any(unicodedata.category(c) in ("Cc", "Cs") for c in model_file):
        _fail(jpath, f"must be a plain file name, got {_short(model_file)}", key="model")
    if Path(model_file).is_absolute() or ".." in Path(model_file).parts:
        _fail(jpath, f"must be a file inside objects/{name}/, got {model_file!r}", key="model")
    model = _read_model(folder / model_file)
    lpath = folder / "localizations.npz"
    t, T, c = _parse_pose_stream(_load_npz(lpath), lpath, "T_world_object", rate=False)
    return SceneObject(name, motion, model, ObjectLocalizations(t, T, c), hinge, model_file)


_POINTS_NAME = re.compile(r"frame_(\d+)\.npy")


def _load_points_npy(path: Path, index: int, mmap: bool = False) -> np.ndarray:
    """A ``gt/points/frame_<index>.npy`` array, checked to be float (P,3), without pickle (the
    header is checked against ``limits`` and the file's size before anything is loaded)."""
    st = _check_file(path)
    try:
        with open(path, "rb") as f:
            npy_header(f, st.st_size, path, None, frame=index)
    except OSError as e:
        _fail(path, f"cannot be read: {e.strerror or e}", frame=index)
    try:
        a = np.load(path, allow_pickle=False, mmap_mode="r" if mmap else None)
    except ValueError as e:
        _fail(path, f"cannot be read without pickle (object arrays are not allowed) or is not an .npy "
                    f"array: {e}", frame=index)
    except Exception as e:  # noqa: BLE001
        _fail(path, f"is not a readable .npy file: {e}", frame=index)
    if not isinstance(a, np.ndarray) or a.dtype.kind not in "fiu" or a.ndim != 2 or a.shape[1] != 3:
        what = f"dtype {a.dtype}, shape {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
        _fail(path, f"must be a float array of shape (P,3), got {what}", frame=index)
    if not mmap:
        _check_positions(np.asarray(a, np.float64), path, None, "point", per_frame=False)
    return a


def _parse_gt_points(pdir: Path, n_frames: int) -> tuple[int, ...]:
    frames = []
    _inside_root(pdir, "folder")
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
        _inside_root(odir, "folder")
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
                _fail(f, f"must be the body clock: {t[k]:.9g} s where body.npz has {body.t[k]:.9g} s",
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
    """Load and validate a capture folder; raises :class:`CaptureError` on the first fault.

    Every file it opens must be a regular file inside the folder (a symlink leading outside the
    capture, a FIFO or a device is refused before it is opened), and every size, range and rate
    must lie within :mod:`hops_graph.limits`."""
    root = Path(path)
    try:
        is_dir = root.is_dir()
    except (OSError, ValueError):
        is_dir = False
    if not is_dir:
        _fail(root, "is not a capture folder (no such directory)")
    token = _ROOT.set(Path(os.path.realpath(root)))
    try:
        return _read_capture(root, load_gt)
    except CaptureError:
        raise
    except RecursionError:
        _fail(root, "holds data nested too deeply to read")
    except (ValueError, TypeError, IndexError, KeyError, AttributeError, OverflowError, OSError,
            zipfile.BadZipFile, MemoryError) as e:  # a safety net: every fault above has its own message
        log.debug("unexpected fault reading %s", root, exc_info=True)
        _fail(root, f"cannot be read ({type(e).__name__}: {str(e)[:200]})")
    finally:
        _ROOT.reset(token)


def _read_capture(root: Path, load_gt: bool) -> Capture:
    meta = _parse_meta(root / "meta.json")
    bpath = root / "body.npz"
    body = _parse_body(_load_npz(bpath), bpath)
    for role, joint in meta.body_roles.items():
        if joint not in body.joint_names:
            _fail(root / "meta.json", f"names joint '{joint[:60]}', which body.npz does not have",
                  key=f"body_roles.{role}")
    cpath = root / "camera.npz"
    if os.path.lexists(cpath):
        t, T, c = _parse_pose_stream(_load_npz(cpath), cpath, "T_world_camera")
        camera = CameraStream(t, T, c)
    else:  # a capture without head-camera localizations (an import of IMU data alone)
        camera = empty_camera()
    objects = {}
    odir = root / "objects"
    if odir.is_dir():
        _inside_root(odir, "folder")
        for folder in sorted(p for p in odir.iterdir() if p.is_dir() and not p.name.startswith(".")):
            objects[folder.name] = _parse_object(folder)
    contacts = _parse_contacts(root / "contacts.json", objects, body.t)
    scene = read_points_file(root / "scene.ply") if os.path.lexists(root / "scene.ply") else None
    calib = _parse_calib(root / "calib.json")
    gt = None
    if load_gt and (root / "gt").is_dir():
        _inside_root(root / "gt", "folder")
        gt = _parse_gt(root / "gt", body, objects)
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
                  gt_points: dict[int, np.ndarray] | None = None, validate: bool = True,
                  inputs=()) -> Path:
    """Write ``cap`` as a capture folder at ``path``, atomically (staging folder, then swap).

    ``gt_points`` optionally maps body-frame indices to ground-truth point clouds (P,3) that are
    written to ``gt/points/frame_<index>.npy``. With ``validate`` (the default) the written
    folder is read back with :func:`read_capture` before it is moved into place, so a capture
    that breaks the format raises :class:`CaptureError` (naming the file as it would be under
    ``path``) and nothing is left behind. An existing non-empty ``path`` is replaced only with
    ``overwrite`` and only when it is a capture folder of ours; never the capture's own source
    (``cap.path``), one of ``inputs``, or a folder holding them
    (:func:`hops_graph.outputs.claim_output`, which raises
    :class:`~hops_graph.outputs.OutputError`).
    """
    from ..outputs import claim_output, staged_dir

    ins = [*inputs, *([cap.path] if getattr(cap, "path", None) else [])]
    dest = claim_output(path, "capture", force=overwrite, inputs=ins)
    for name, obj in cap.objects.items():
        _check_folder_name(name, "objects/")
        mf = Path(obj.model_file)
        if not obj.model_file or mf.is_absolute() or ".." in mf.parts:
            raise CaptureError(f"objects/{name}/object.json", f"must be a file inside objects/{name}/, "
                                                              f"got '{obj.model_file}'", key="model")
    with staged_dir(dest) as tmp:
        _write_tree(cap, tmp, gt_points)
        if validate:
            try:
                read_capture(tmp)
            except CaptureError as e:
                raise CaptureError(str(e.file).replace(str(tmp), str(dest)), e.detail,
                                   key=e.key, frame=e.frame) from None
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

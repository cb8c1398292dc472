"""Importers: recordings in other formats -> a capture folder (``docs/format.md``).

:func:`import_capture` assembles a capture from the source files of one *kind*
(:data:`KINDS`) and writes it with :func:`~hops_graph.capture.write_capture` (validated, atomic).
Each format has a pure reader (``read_*``) returning numpy arrays or small dataclasses, usable
and testable on its own. Every reader refuses malformed input with one
:class:`~hops_graph.errors.CaptureError` naming the file and the line (text/CSV) or key (JSON,
npz, pickle).

Kinds and their sources (the extension tells files apart):

- ``hps``: HPS dataset. An IMU motion pickle (``.pkl``/``.pickle``: ``poses`` (N,72) SMPL
  axis-angle, ``transes`` (N,3) m, at ``rate_hz``), optionally camera localizations as JSON
  (``{frame_index: {"position": [x,y,z], "quaternion": [w,x,y,z]} | null}`` at
  ``camera_rate_hz``; a ``null`` frame is a NaN pose with confidence 0, a present one has
  confidence 1 because HPS stores no match score) and a scene point cloud (``.ply``/``.pcd``/``.xyz``).
- ``tum``: a TUM trajectory (``timestamp tx ty tz qx qy qz qw``) as the head-camera stream
  (confidence 1); the body comes from ``body=PATH``.
- ``amass``: an AMASS ``.npz`` (``poses``, ``trans``, ``mocap_framerate``), z-up world.
- ``bvh``: a BVH file (:func:`hops_graph.bvh.read_bvh`, its own skeleton and roles).
- ``aria``: Project Aria MPS outputs (a folder or files): ``closed_loop_trajectory.csv`` becomes
  the head-camera stream (subsampled to ``camera_rate_hz``), ``global_points.csv.gz`` the scene;
  ``open_loop_trajectory.csv`` is used for the camera only when there is no closed loop (its
  odometry frame drifts). The body comes from ``body=PATH``. The *device* pose is written as
  ``T_world_camera`` (the device-to-camera extrinsics are not applied; the solver's head-camera
  calibration absorbs them), with confidence 1. The Aria world is gravity-aligned, z up.
- ``ireplica``: object anchor JSON files (``{"center", "hinge"?, "locations": [{"time",
  "position", "quaternion" (w,x,y,z)}]}``) become objects, a motion JSON list
  (``[{"time", "pose" (72), "shape", "translation"}]``) the body on the built-in skeleton.

SMPL poses (``hps``, ``amass``, ``ireplica``) are put on the built-in skeleton
(:func:`hops_graph.skeleton.default_skeleton`, SMPL's joint order, rest frame x forward, y left,
z up) by :func:`smpl_to_body`. SMPL's own axes are x left, y up, z forward, so every local
rotation becomes ``B R B^T`` with :data:`SMPL_TO_OURS` (``x_smpl -> y``, ``y_smpl -> z``,
``z_smpl -> x``). The root rotation and the translation also go through the world conversion:
a y-up SMPL world (``up="y"``, HPS and iReplica) is turned z up by the same ``B``; a z-up world
(``up="z"``, AMASS) is kept. SMPL's shape-dependent rest position of the pelvis is not known
without the SMPL model files, so ``root_translation`` is the SMPL translation itself (the
pelvis is off from it by a constant of a few cm).
"""
from __future__ import annotations

import csv
import gzip
import io
import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from ..bvh import Y_UP_TO_Z_UP, read_bvh
from ..capture import (BodyStream, Calibration, CameraStream, Capture, Hinge, Meta, MOTIONS,
                       ObjectLocalizations, ObjectModel, SceneObject, empty_camera,
                       read_points_file, write_capture)
from ..errors import CaptureError, ConfigError
from ..geometry import make_pose
from ..skeleton import DEFAULT_ROLES, default_skeleton
from .safe_pickle import load_pickle

log = logging.getLogger(__name__)

KINDS: tuple[str, ...] = ("hps", "ireplica", "aria", "tum", "bvh", "amass")

#: Change of basis from SMPL's body axes (x left, y up, z forward) to ours (x forward, y left,
#: z up): ``v_ours = SMPL_TO_OURS @ v_smpl``. The same matrix turns a y-up world z up.
SMPL_TO_OURS: np.ndarray = Y_UP_TO_Z_UP.copy()
#: Largest accepted | |q| - 1 | of a stored quaternion (files round to a few decimals).
QUAT_NORM_TOLERANCE = 1e-2
#: Default rates, Hz.
HPS_RATE_HZ = 30.0
CAMERA_RATE_HZ = 30.0
#: Body height used for the built-in skeleton of SMPL sources, m.
DEFAULT_HEIGHT_M = 1.75
POINT_EXTENSIONS = (".ply", ".pcd", ".xyz", ".pts", ".xyzn", ".xyzrgb")
PICKLE_EXTENSIONS = (".pkl", ".pickle")

NO_CAMERA = "no head-camera localizations: camera.npz not written; `run` needs them"
NO_SCENE = "no scene point cloud: scene.ply not written (optional; the scene is then unknown)"
NO_OBJECTS = "no objects: objects/ not written (the capture has no objects to track)"
NO_CONTACTS = "no contact intervals: contacts.json written empty (solvers then use no contacts)"


# ----------------------------------------------------------------------------- results
@dataclass
class ImportReport:
    """What :func:`import_capture` wrote: ``path`` (the capture folder), ``kind``, ``streams``
    (stream name -> short description of what was imported) and ``missing`` (one line per
    stream the sources lack, saying which file was not written and what needs it)."""

    path: Path
    kind: str
    streams: dict[str, str] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)


@dataclass
class SmplMotion:
    """An SMPL motion: ``t`` (N,) s, ``poses`` (N,72) axis-angle rad (24 joints in SMPL's order,
    SMPL axes), ``trans`` (N,3) m in the source world, ``shape`` (betas) or None."""

    t: np.ndarray
    poses: np.ndarray
    trans: np.ndarray
    shape: np.ndarray | None = None


@dataclass
class AnchorObject:
    """An iReplica object anchor file: ``center`` (3,) m, ``hinge_point``/``hinge_axis`` (3,) or
    None, ``t`` (K,) s and ``T`` (K,4,4) object poses in the file's world."""

    center: np.ndarray | None
    hinge_point: np.ndarray | None
    hinge_axis: np.ndarray | None
    t: np.ndarray
    T: np.ndarray


# ----------------------------------------------------------------------------- helpers
def _fail(file: str | Path, message: str, key: str | None = None, frame: int | None = None) -> NoReturn:
    raise CaptureError(file, message, key=key, frame=frame)


def _require_file(path: Path, what: str) -> None:
    if not path.exists():
        _fail(path, f"no such {what} file")
    if not path.is_file():
        _fail(path, f"must be a {what} file, found a folder")


def _read_json(path: Path, what: str) -> Any:
    _require_file(path, what)
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except json.JSONDecodeError as e:
        _fail(path, f"line {e.lineno}: is not valid JSON (column {e.colno}): {e.msg}")
    except UnicodeDecodeError as e:
        _fail(path, f"is not UTF-8 text: {e}")


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _numbers(value: Any, n: int | None, file: Path, key: str) -> np.ndarray:
    """A JSON list of ``n`` finite numbers (any length if None) as float64."""
    if not isinstance(value, list) or (n is not None and len(value) != n) \
            or not all(_is_number(x) for x in value):
        want = f"{n} numbers" if n is not None else "numbers"
        got = f"a list of {len(value)} items" if isinstance(value, list) else type(value).__name__
        _fail(file, f"must be a list of {want}, got {got}", key=key)
    a = np.asarray(value, dtype=np.float64)
    if not np.isfinite(a).all():
        _fail(file, "holds NaN or infinite values", key=key)
    return a


def _number(value: Any, file: Path, key: str) -> float:
    if not _is_number(value) or not math.isfinite(value):
        _fail(file, f"must be a finite number, got {value!r}", key=key)
    return float(value)


def _unit_quat(q: np.ndarray, file: Path, where: dict[str, Any]) -> np.ndarray:
    """Normalize a quaternion, refusing one whose norm is off 1 by more than the tolerance."""
    norm = float(np.linalg.norm(q))
    if not abs(norm - 1.0) <= QUAT_NORM_TOLERANCE:
        _fail(file, f"{where.pop('prefix', '')}quaternion {q.tolist()} is not a unit quaternion "
                    f"(norm {norm:.6g})", **where)
    return q / norm


def _check_increasing(t: np.ndarray, file: Path, describe) -> None:
    """Refuse times that do not strictly increase; ``describe(k)`` -> (message prefix, CaptureError
    keyword arguments) naming sample k."""
    d = np.diff(t)
    if (d <= 0).any():
        k = int(np.argmax(d <= 0)) + 1
        msg, kw = describe(k)
        _fail(file, f"{msg}times must be strictly increasing ({float(t[k - 1])!r} then {float(t[k])!r})", **kw)


def _drop_repeats(t: np.ndarray, file: Path, describe) -> np.ndarray:
    """Indices keeping the first of each run of equal time stamps (files that round their times
    repeat some); times that go back are refused as by :func:`_check_increasing`."""
    d = np.diff(t)
    if (d < 0).any():
        k = int(np.argmax(d < 0)) + 1
        msg, kw = describe(k)
        _fail(file, f"{msg}times must increase ({float(t[k - 1])!r} then {float(t[k])!r})", **kw)
    keep = np.concatenate([[True], d > 0])
    if not keep.all():
        log.warning("%s: dropped %d samples that repeat the previous time stamp", file, int((~keep).sum()))
    return np.flatnonzero(keep)


def _world(up: str) -> np.ndarray:
    """Rotation taking a source world with ``up`` ("y" or "z") to the format's z-up world."""
    if up == "y":
        return SMPL_TO_OURS.copy()
    if up == "z":
        return np.eye(3)
    raise ConfigError(f"up must be 'y' or 'z', got {up!r}")


def _world4(up: str) -> np.ndarray:
    return make_pose(_world(up), np.zeros(3))


def _float_option(options: dict, name: str, default: float | None, positive: bool = True) -> float | None:
    v = options.get(name, default)
    if v is None:
        return None
    if not _is_number(v) or not math.isfinite(v) or (positive and v <= 0):
        raise ConfigError(f"option {name} must be a {'positive ' if positive else ''}finite number, got {v!r}")
    return float(v)


# ----------------------------------------------------------------------------- SMPL -> body
def smpl_to_body(motion: SmplMotion, up: str = "y", height_m: float = DEFAULT_HEIGHT_M) -> BodyStream:
    """Put an SMPL motion on the built-in skeleton (see the module docstring for the axes).

    ``up``: the source world's up axis, "y" (HPS, iReplica) or "z" (AMASS); ``height_m``: body
    height of the built-in skeleton, m. Local rotations become ``B R B^T``, the root's
    ``W R B^T`` and the translation ``W trans`` (``B`` = :data:`SMPL_TO_OURS`, ``W`` the world
    conversion).
    """
    W = _world(up)
    B = SMPL_TO_OURS
    skel = default_skeleton(height_m)
    n = motion.poses.shape[0]
    R = Rotation.from_rotvec(motion.poses.reshape(-1, 3)).as_matrix().reshape(n, 24, 3, 3)
    out = np.einsum("ik,njkl,ml->njim", B, R, B)          # B R B^T, per frame and joint
    out[:, 0] = np.einsum("ik,nkl,ml->nim", W, R[:, 0], B)  # root: W R B^T
    rv = Rotation.from_matrix(out.reshape(-1, 3, 3)).as_rotvec().reshape(n, 24, 3)
    tr = motion.trans @ W.T
    return BodyStream(np.asarray(motion.t, np.float64), skel.joint_names, skel.parents.copy(),
                      skel.offsets.copy(), rv, tr)


def _smpl_arrays(file: Path, poses: Any, trans: Any, pose_key: str, trans_key: str,
                 allow_body_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """Check SMPL pose (N,72) and translation (N,3) arrays; (N,66) is padded with zero hands."""
    try:
        p = np.asarray(poses, dtype=np.float64)
    except (TypeError, ValueError) as e:
        _fail(file, f"must be a numeric array: {e}", key=pose_key)
    try:
        tr = np.asarray(trans, dtype=np.float64)
    except (TypeError, ValueError) as e:
        _fail(file, f"must be a numeric array: {e}", key=trans_key)
    if p.ndim != 2 or p.shape[0] == 0:
        _fail(file, f"has shape {p.shape}, expected (N,72)", key=pose_key)
    if p.shape[1] != 72:
        if not allow_body_only or p.shape[1] < 66:
            want = "(N,72)" if not allow_body_only else "(N,72), (N,66) or wider (SMPL-H/X)"
            _fail(file, f"has shape {p.shape}, expected {want}", key=pose_key)
        # 66 = 22 SMPL body joints; SMPL-H (156) and SMPL-X (165) continue with hand/face joints
        # after joint 21, so only the 22 body joints are SMPL's: the two SMPL hands stay zero.
        p = np.concatenate([p[:, :66], np.zeros((p.shape[0], 6))], axis=1)
    if tr.shape != (p.shape[0], 3):
        _fail(file, f"has shape {tr.shape}, expected (N,3) with N = {p.shape[0]} ({pose_key})", key=trans_key)
    for a, k in ((p, pose_key), (tr, trans_key)):
        bad = ~np.isfinite(a).reshape(a.shape[0], -1).all(axis=1)
        if bad.any():
            _fail(file, "holds NaN or infinite values", key=k, frame=int(np.argmax(bad)))
    return p, tr


# ----------------------------------------------------------------------------- readers
def read_hps_motion(path: str | Path, rate_hz: float = HPS_RATE_HZ) -> SmplMotion:
    """HPS IMU motion pickle: a dict with ``poses`` (N,72) rad and ``transes`` (N,3) m, at
    ``rate_hz`` Hz (times ``k / rate_hz`` s). Loaded with the restricted unpickler."""
    path = Path(path)
    data = load_pickle(path)
    if not isinstance(data, dict):
        _fail(path, f"must hold a dict with 'poses' and 'transes', got {type(data).__name__}")
    for k in ("poses", "transes"):
        if k not in data:
            _fail(path, "required key is missing", key=k)
    p, tr = _smpl_arrays(path, data["poses"], data["transes"], "poses", "transes", allow_body_only=False)
    return SmplMotion(np.arange(p.shape[0]) / rate_hz, p, tr, None)


def read_hps_camera(path: str | Path, rate_hz: float = CAMERA_RATE_HZ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """HPS camera localizations JSON -> ``(t (M,) s, T_world_camera (M,4,4), confidence (M,))``.

    Keys are frame indices (times ``index / rate_hz`` s); a ``null`` value is a failed
    localization (NaN block, confidence 0), a ``{"position": [x,y,z] m, "quaternion": [w,x,y,z]}``
    one has confidence 1 (HPS stores no score).
    """
    path = Path(path)
    data = _read_json(path, "camera localization JSON")
    if not isinstance(data, dict) or not data:
        _fail(path, "must hold a non-empty JSON object {frame_index: {position, quaternion} | null}")
    frames: list[tuple[int, str]] = []
    for k in data:
        try:
            idx = int(k)
        except ValueError:
            _fail(path, f"frame keys must be integer frame indices, got {k!r}", key=k)
        if idx < 0:
            _fail(path, "frame index must not be negative", key=k)
        frames.append((idx, k))
    frames.sort()
    idxs = [i for i, _ in frames]
    if len(set(idxs)) != len(idxs):
        dup = next(i for i in idxs if idxs.count(i) > 1)
        _fail(path, f"frame index {dup} appears twice")
    m = len(frames)
    T = np.full((m, 4, 4), np.nan)
    conf = np.zeros(m)
    for row, (idx, k) in enumerate(frames):
        v = data[k]
        if v is None:
            continue
        if not isinstance(v, dict):
            _fail(path, f"must be null or an object with position and quaternion, got {type(v).__name__}", key=k)
        for sub in ("position", "quaternion"):
            if sub not in v:
                _fail(path, "required key is missing", key=f"{k}.{sub}")
        pos = _numbers(v["position"], 3, path, f"{k}.position")
        q = _unit_quat(_numbers(v["quaternion"], 4, path, f"{k}.quaternion"), path, {"key": f"{k}.quaternion"})
        T[row] = make_pose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), pos)
        conf[row] = 1.0
    return np.asarray(idxs, np.float64) / rate_hz, T, conf


def read_tum(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """TUM trajectory ``timestamp tx ty tz qx qy qz qw`` (s, m, unit quaternion) -> ``(t (K,), T (K,4,4))``.

    Lines starting with ``#`` and blank lines are skipped. A line repeating the previous time
    stamp (files round their times) is dropped with a logged warning. Wrong column counts,
    non-numbers, non-unit quaternions and times that go back are refused naming the line.
    """
    path = Path(path)
    _require_file(path, "TUM trajectory")
    rows: list[list[float]] = []
    lines: list[int] = []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        _fail(path, f"is not UTF-8 text: {e}")
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.replace(",", " ").split()
        if len(parts) != 8:
            _fail(path, f"line {n}: expected 8 columns 'timestamp tx ty tz qx qy qz qw', got {len(parts)}")
        try:
            vals = [float(x) for x in parts]
        except ValueError:
            bad = next(x for x in parts if not _parses(x))
            _fail(path, f"line {n}: {bad!r} is not a number")
        if not all(math.isfinite(x) for x in vals):
            _fail(path, f"line {n}: holds NaN or infinite values")
        q = np.asarray(vals[4:8])
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
            _fail(path, f"line {n}: quaternion {q.tolist()} is not a unit quaternion (norm {norm:.6g})")
        vals[4:8] = (q / norm).tolist()
        rows.append(vals)
        lines.append(n)
    if not rows:
        _fail(path, "holds no poses")
    a = np.asarray(rows)
    t = a[:, 0]
    keep = _drop_repeats(t, path, lambda k: (f"line {lines[k]}: ", {}))
    a = a[keep]
    return a[:, 0].copy(), make_pose(Rotation.from_quat(a[:, 4:8]).as_matrix(), a[:, 1:4])


def _parses(x: str) -> bool:
    try:
        float(x)
        return True
    except ValueError:
        return False


def read_amass(path: str | Path, rate_hz: float | None = None) -> SmplMotion:
    """AMASS ``.npz``: ``poses`` (N,72) SMPL, or (N,66) / (N,156) SMPL-H / (N,165) SMPL-X whose
    first 22 joints are SMPL's (the two SMPL hand joints are then zero), ``trans`` (N,3) m,
    ``mocap_framerate`` (or ``mocap_frame_rate``) Hz unless ``rate_hz`` is given; ``betas`` kept."""
    path = Path(path)
    _require_file(path, "AMASS .npz")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {}
            for k in z.files:
                try:
                    data[k] = z[k]
                except ValueError as e:
                    if k in ("poses", "trans", "mocap_framerate", "mocap_frame_rate", "betas"):
                        _fail(path, f"holds an object array (needs pickle, refused): {e}", key=k)
    except CaptureError:
        raise
    except Exception as e:
        _fail(path, f"is not a readable .npz archive: {e}")
    for k in ("poses", "trans"):
        if k not in data:
            _fail(path, "required key is missing", key=k)
    p, tr = _smpl_arrays(path, data["poses"], data["trans"], "poses", "trans", allow_body_only=True)
    if rate_hz is None:
        key = "mocap_framerate" if "mocap_framerate" in data else "mocap_frame_rate"
        if key not in data:
            _fail(path, "required key is missing (or pass rate_hz)", key="mocap_framerate")
        r = np.asarray(data[key])
        if r.size != 1 or r.dtype.kind not in "fiu" or not np.isfinite(r).all() or float(r.reshape(-1)[0]) <= 0:
            _fail(path, f"must be one positive frame rate in Hz, got {r!r}", key=key)
        rate_hz = float(r.reshape(-1)[0])
    betas = data.get("betas")
    betas = np.asarray(betas, np.float64) if betas is not None and betas.dtype.kind in "fiu" else None
    return SmplMotion(np.arange(p.shape[0]) / rate_hz, p, tr, betas)


def _open_text(path: Path):
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8", newline="")
    return open(path, encoding="utf-8", newline="")


def _read_csv_columns(path: Path, columns: Sequence[str], what: str) -> tuple[np.ndarray, list[int]]:
    """Float columns (R, len(columns)) of a CSV with a header, and each row's line number."""
    _require_file(path, what)
    rows: list[list[float]] = []
    line_nums: list[int] = []
    try:
        with _open_text(path) as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                _fail(path, "line 1: is empty, expected a CSV header")
            header = [h.strip() for h in header]
            missing = [c for c in columns if c not in header]
            if missing:
                _fail(path, f"line 1: the header lacks column(s) {', '.join(missing)}", key=missing[0])
            idx = [header.index(c) for c in columns]
            for row in reader:
                n = reader.line_num
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) != len(header):
                    _fail(path, f"line {n}: has {len(row)} fields, the header has {len(header)}")
                try:
                    vals = [float(row[i]) for i in idx]
                except ValueError:
                    j = next(i for i in idx if not _parses(row[i]))
                    _fail(path, f"line {n}: column {header[j]} holds {row[j]!r}, not a number", key=header[j])
                if not all(math.isfinite(v) for v in vals):
                    _fail(path, f"line {n}: holds NaN or infinite values")
                rows.append(vals)
                line_nums.append(n)
    except CaptureError:
        raise
    except (OSError, EOFError, UnicodeDecodeError, csv.Error) as e:
        _fail(path, f"is not a readable CSV file: {e}")
    if not rows:
        _fail(path, "holds no data rows")
    return np.asarray(rows), line_nums


def read_aria_trajectory(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Aria MPS ``closed_loop_trajectory.csv`` (``*_world_device``) or ``open_loop_trajectory.csv``
    (``*_odometry_device``) -> ``(t (K,) s from tracking_timestamp_us, T (K,4,4) device poses)``.
    Rows repeating the previous time stamp are dropped; times that go back are refused."""
    path = Path(path)
    _require_file(path, "Aria trajectory CSV")
    with _open_text(path) as f:
        header = f.readline()
    frame = "odometry" if "tx_odometry_device" in header else "world"
    cols = ["tracking_timestamp_us"] + [f"{a}_{frame}_device" for a in
                                        ("tx", "ty", "tz", "qx", "qy", "qz", "qw")]
    a, lines = _read_csv_columns(path, cols, "Aria trajectory CSV")
    t = a[:, 0] * 1e-6
    keep = _drop_repeats(t, path, lambda k: (f"line {lines[k]}: ", {"key": "tracking_timestamp_us"}))
    a, t, lines = a[keep], t[keep], [lines[i] for i in keep]
    q = a[:, 4:8]
    norm = np.linalg.norm(q, axis=1)
    bad = np.abs(norm - 1.0) > QUAT_NORM_TOLERANCE
    if bad.any():
        k = int(np.argmax(bad))
        _fail(path, f"line {lines[k]}: quaternion {q[k].tolist()} is not a unit quaternion (norm {norm[k]:.6g})")
    return t, make_pose(Rotation.from_quat(q / norm[:, None]).as_matrix(), a[:, 1:4])


def read_aria_points(path: str | Path, max_dist_std_m: float | None = None) -> np.ndarray:
    """Aria MPS ``global_points.csv.gz`` (or ``semidense_points.csv.gz``) -> points (P,3) m in the
    world frame (``px_world py_world pz_world``). With ``max_dist_std_m`` only points whose
    ``dist_std`` (m) is at most that are kept."""
    path = Path(path)
    cols = ["px_world", "py_world", "pz_world"] + (["dist_std"] if max_dist_std_m is not None else [])
    a, _ = _read_csv_columns(path, cols, "Aria points CSV")
    if max_dist_std_m is not None:
        a = a[a[:, 3] <= max_dist_std_m]
        if not len(a):
            _fail(path, f"no point has dist_std <= {max_dist_std_m} m", key="dist_std")
    return a[:, :3].copy()


def read_points(path: str | Path, max_dist_std_m: float | None = None) -> np.ndarray:
    """A scene point cloud (P,3) m: Aria ``.csv``/``.csv.gz`` points, else a PLY/PCD/XYZ file
    read by :func:`hops_graph.capture.read_points_file` (a mesh contributes its vertices)."""
    path = Path(path)
    if path.name.endswith(".csv") or path.name.endswith(".csv.gz"):
        return read_aria_points(path, max_dist_std_m)
    _require_file(path, "point cloud")
    try:
        return read_points_file(path)
    except CaptureError:
        raise
    except Exception as e:
        _fail(path, f"cannot be read as a point cloud: {e}")


def read_model(path: str | Path) -> ObjectModel:
    """An object model (mesh or point cloud, m, object frame): trimesh for meshes, Open3D for
    ``.pcd``/``.xyz`` point files."""
    path = Path(path)
    _require_file(path, "object model")
    if path.suffix.lower() in (".pcd", ".xyz", ".pts", ".xyzn", ".xyzrgb"):
        return ObjectModel(read_points(path), None)
    import trimesh

    try:
        geom = trimesh.load(path, process=False)
    except Exception as e:
        _fail(path, f"cannot be read as a mesh or point cloud: {e}")
    if isinstance(geom, trimesh.Scene):
        geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
    v = np.asarray(getattr(geom, "vertices", np.zeros((0, 3))), np.float64)
    if v.ndim != 2 or v.shape[0] == 0 or not np.isfinite(v).all():
        _fail(path, "must hold at least one finite vertex")
    faces = getattr(geom, "faces", None)
    faces = np.asarray(faces, np.int64) if faces is not None and len(faces) else None
    return ObjectModel(v, faces)


def read_ireplica_object(path: str | Path) -> AnchorObject:
    """iReplica object anchor JSON -> :class:`AnchorObject` (poses in the file's world).

    ``center`` (3 numbers, optional); ``hinge`` (optional): 3 numbers are a point on the hinge
    axis, whose direction is then the world's vertical; 6 numbers are a point and a direction;
    ``locations``: a non-empty list of ``{"time" s, "position" [x,y,z] m, "quaternion" [w,x,y,z]}``
    with strictly increasing times.
    """
    path = Path(path)
    d = _read_json(path, "iReplica object JSON")
    if not isinstance(d, dict):
        _fail(path, "must hold a JSON object with 'locations'")
    center = _numbers(d["center"], 3, path, "center") if d.get("center") is not None else None
    hp = ha = None
    if d.get("hinge") is not None:
        h = d["hinge"]
        n = len(h) if isinstance(h, list) else None
        if n not in (3, 6):
            _fail(path, "must be 3 numbers (a point on the axis) or 6 (point and axis direction)", key="hinge")
        h = _numbers(h, n, path, "hinge")
        hp = h[:3]
        if n == 6:
            ha = h[3:]
            if np.linalg.norm(ha) < 1e-9:
                _fail(path, "hinge axis direction must not be zero", key="hinge")
            ha = ha / np.linalg.norm(ha)
    if "locations" not in d:
        _fail(path, "required key is missing", key="locations")
    locs = d["locations"]
    if not isinstance(locs, list) or not locs:
        _fail(path, "must be a non-empty list of {time, position, quaternion}", key="locations")
    t = np.zeros(len(locs))
    T = np.zeros((len(locs), 4, 4))
    for i, e in enumerate(locs):
        if not isinstance(e, dict):
            _fail(path, "must be an object with time, position and quaternion", key=f"locations[{i}]")
        for sub in ("time", "position", "quaternion"):
            if sub not in e:
                _fail(path, "required key is missing", key=f"locations[{i}].{sub}")
        t[i] = _number(e["time"], path, f"locations[{i}].time")
        pos = _numbers(e["position"], 3, path, f"locations[{i}].position")
        q = _unit_quat(_numbers(e["quaternion"], 4, path, f"locations[{i}].quaternion"), path,
                       {"key": f"locations[{i}].quaternion"})
        T[i] = make_pose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), pos)
    _check_increasing(t, path, lambda k: ("", {"key": f"locations[{k}].time"}))
    return AnchorObject(center, hp, ha, t, T)


def read_ireplica_motion(path: str | Path) -> SmplMotion:
    """iReplica motion JSON: a list of ``{"time" s, "pose" (72 SMPL axis-angle, rad), "shape"
    (betas, optional), "translation" (3, m)}`` with strictly increasing times."""
    path = Path(path)
    d = _read_json(path, "iReplica motion JSON")
    if not isinstance(d, list) or not d:
        _fail(path, "must hold a non-empty JSON list of {time, pose, shape, translation}")
    n = len(d)
    t, poses, trans = np.zeros(n), np.zeros((n, 72)), np.zeros((n, 3))
    shape = None
    for i, e in enumerate(d):
        if not isinstance(e, dict):
            _fail(path, "must be an object with time, pose and translation", key=f"[{i}]")
        for sub in ("time", "pose", "translation"):
            if sub not in e:
                _fail(path, "required key is missing", key=f"[{i}].{sub}")
        t[i] = _number(e["time"], path, f"[{i}].time")
        poses[i] = _numbers(e["pose"], 72, path, f"[{i}].pose")
        trans[i] = _numbers(e["translation"], 3, path, f"[{i}].translation")
        if i == 0 and e.get("shape") is not None:
            shape = _numbers(e["shape"], None, path, f"[{i}].shape")
    _check_increasing(t, path, lambda k: ("", {"key": f"[{k}].time"}))
    return SmplMotion(t, poses, trans, shape)


def read_body_file(path: str | Path, *, up: str | None = None, height_m: float = DEFAULT_HEIGHT_M,
                   rate_hz: float | None = None, scale: float | None = None) -> tuple[BodyStream, dict[str, str], str]:
    """A body motion from a ``.bvh``, AMASS ``.npz``, HPS pickle or iReplica motion ``.json``
    -> ``(body, roles, description)``. ``up`` defaults to the format's custom (BVH, HPS and
    iReplica y, AMASS z); ``rate_hz`` overrides the file's rate (HPS: default 30 Hz);
    ``scale`` is BVH metres per file unit (None: automatic)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".bvh":
        m = read_bvh(path, scale=scale, up=up or "y")
        b = m.body
        return b, dict(m.roles), f"BVH {path.name}: {b.n_frames} frames, {b.n_joints} joints, " \
                                 f"{1.0 / m.frame_time:.4g} Hz, scale {m.scale:.4g} m/unit"
    if ext == ".npz":
        motion, what, up = read_amass(path, rate_hz), "AMASS", up or "z"
    elif ext in PICKLE_EXTENSIONS:
        motion, what, up = read_hps_motion(path, rate_hz or HPS_RATE_HZ), "HPS", up or "y"
    elif ext == ".json":
        motion, what, up = read_ireplica_motion(path), "iReplica", up or "y"
    else:
        _fail(path, "is not a body motion file this importer reads (.bvh, AMASS .npz, HPS .pkl, "
                    "iReplica motion .json)")
    b = smpl_to_body(motion, up=up, height_m=height_m)
    span = b.t[-1] - b.t[0]
    return b, dict(DEFAULT_ROLES), (f"{what} SMPL {path.name}: {b.n_frames} frames over {span:.3g} s on "
                                    f"the built-in 24-joint skeleton ({height_m:g} m), {up}-up source")


# ----------------------------------------------------------------------------- assembly
_COMMON = {"name", "camera_time_offset_s"}
_OPTIONS: dict[str, set[str]] = {
    "hps": _COMMON | {"rate_hz", "camera_rate_hz", "up", "scene_up", "height_m"},
    "tum": _COMMON | {"body", "up", "rate_hz", "height_m", "scale"},
    "amass": _COMMON | {"rate_hz", "up", "height_m"},
    "bvh": _COMMON | {"up", "scale"},
    "aria": _COMMON | {"body", "up", "rate_hz", "height_m", "scale", "camera_rate_hz", "max_dist_std_m"},
    "ireplica": _COMMON | {"up", "height_m", "model", "object_name", "motion"},
}


def _subsample(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """Indices of the samples nearest to a ``rate_hz`` grid starting at ``t[0]`` (unique, sorted)."""
    grid = np.arange(t[0], t[-1] + 0.5 / rate_hz, 1.0 / rate_hz)
    i = np.clip(np.searchsorted(t, grid), 1, len(t) - 1)
    i = np.where(np.abs(t[i - 1] - grid) <= np.abs(t[i] - grid), i - 1, i)
    return np.unique(i)


def _by_extension(sources: Sequence[Path], exts: Sequence[str]) -> list[Path]:
    return [s for s in sources if any(s.name.lower().endswith(e) for e in exts)]


def _body_option(kind: str, options: dict, sources: Sequence[Path]):
    body = options.get("body")
    if body is None:
        what = {"tum": "a TUM trajectory", "aria": "Aria MPS outputs"}[kind]
        raise CaptureError(sources[0] if sources else kind,
                           f"{what} hold no body motion: pass body=PATH (a .bvh file or an AMASS .npz; "
                           f"on the CLI --body PATH) to supply the IMU motion")
    return read_body_file(body, up=options.get("up"), height_m=options.get("height_m", DEFAULT_HEIGHT_M),
                          rate_hz=_float_option(options, "rate_hz", None), scale=options.get("scale"))


def import_capture(kind: str, sources: list[str | Path], out: str | Path, *, overwrite: bool = False,
                   **options: Any) -> ImportReport:
    """Assemble a capture folder at ``out`` from ``sources`` of format ``kind`` (:data:`KINDS`).

    Options (keyword arguments; unknown ones raise ``ValueError``):

    - ``name`` (all): sequence name in ``meta.json`` (default: the folder name of ``out``);
    - ``camera_time_offset_s`` (all): known ``t_body - t_camera``, s, written to ``calib.json``;
    - ``rate_hz``: body rate, Hz (``hps`` default 30; ``amass`` overrides ``mocap_framerate``);
    - ``camera_rate_hz``: ``hps`` camera rate (default 30 Hz); ``aria`` subsampling rate (default 30 Hz);
    - ``up``: the body source's world up axis, "y" or "z" (default: the format's custom: BVH, HPS,
      iReplica y; AMASS z);
    - ``scene_up`` (``hps``): up axis of the camera localizations' and scene's frame (default "z");
    - ``height_m``: body height of the built-in skeleton for SMPL sources, m (default 1.75);
    - ``body`` (``tum``, ``aria``, required): body motion file, ``.bvh`` or AMASS ``.npz`` (HPS
      ``.pkl`` and iReplica ``.json`` are read too); ``scale``: BVH metres per file unit;
    - ``max_dist_std_m`` (``aria``): keep only scene points with ``dist_std`` at most this, m;
    - ``model`` (``ireplica``, required with objects): object model file (mesh or points), or a
      dict object name -> file; ``object_name``: name of the object (default: the anchor file's
      stem; one file only); ``motion``: motion kind of an object without hinge (default "drag").

    ``sources`` are files (an ``aria`` source may be the MPS folder). Existing ``out`` is only
    replaced with ``overwrite=True``. Raises :class:`CaptureError` for malformed sources or an
    invalid result (nothing is written then). Returns an :class:`ImportReport`.
    """
    if kind not in KINDS:
        raise ConfigError(f"unknown import kind {kind!r}; choose one of {', '.join(KINDS)}")
    unknown = sorted(set(options) - _OPTIONS[kind])
    if unknown:
        raise ConfigError(f"import kind {kind!r} takes no option(s) {', '.join(unknown)}; "
                         f"its options: {', '.join(sorted(_OPTIONS[kind]))}")
    srcs = [Path(s) for s in sources]
    if not srcs:
        raise CaptureError(str(out), f"no source files given for import kind {kind!r}")
    out = Path(out)
    streams: dict[str, str] = {}
    missing: list[str] = []
    camera = empty_camera()
    scene: np.ndarray | None = None
    objects: dict[str, SceneObject] = {}

    if kind == "hps":
        pk = _by_extension(srcs, PICKLE_EXTENSIONS)
        js = _by_extension(srcs, (".json",))
        pts = _by_extension(srcs, POINT_EXTENSIONS)
        other = [s for s in srcs if s not in pk + js + pts]
        if other:
            _fail(other[0], "is not an HPS source (a .pkl motion, a .json camera file or a "
                            f"{'/'.join(POINT_EXTENSIONS)} point cloud)")
        if len(pk) != 1:
            raise CaptureError(srcs[0], f"an HPS import needs exactly one motion pickle (.pkl), got {len(pk)}")
        if len(js) > 1 or len(pts) > 1:
            raise CaptureError(srcs[0], "an HPS import takes at most one camera .json and one point cloud")
        body, roles, streams["body"] = read_body_file(
            pk[0], up=options.get("up", "y"), height_m=options.get("height_m", DEFAULT_HEIGHT_M),
            rate_hz=_float_option(options, "rate_hz", HPS_RATE_HZ))
        W4 = _world4(options.get("scene_up", "z"))
        if js:
            t, T, c = read_hps_camera(js[0], _float_option(options, "camera_rate_hz", CAMERA_RATE_HZ))
            camera = CameraStream(t, np.einsum("ij,njk->nik", W4, T), c)
            streams["camera"] = f"HPS {js[0].name}: {len(t)} frames, {int((c > 0).sum())} localized (confidence 1)"
        if pts:
            scene = read_points(pts[0]) @ W4[:3, :3].T
            streams["scene"] = f"{pts[0].name}: {len(scene)} points"
    elif kind in ("amass", "bvh"):
        if len(srcs) != 1:
            raise CaptureError(srcs[0], f"a {kind} import takes exactly one source file, got {len(srcs)}")
        want = ".npz" if kind == "amass" else ".bvh"
        if srcs[0].suffix.lower() != want:
            _fail(srcs[0], f"is not a {want} file (import kind {kind!r})")
        body, roles, streams["body"] = read_body_file(
            srcs[0], up=options.get("up"), height_m=options.get("height_m", DEFAULT_HEIGHT_M),
            rate_hz=_float_option(options, "rate_hz", None), scale=options.get("scale"))
    elif kind == "tum":
        if len(srcs) != 1:
            raise CaptureError(srcs[0], f"a tum import takes exactly one trajectory file, got {len(srcs)}")
        t, T = read_tum(srcs[0])
        body, roles, streams["body"] = _body_option(kind, options, srcs)
        camera = CameraStream(t, T, np.ones(len(t)))
        streams["camera"] = f"TUM {srcs[0].name}: {len(t)} poses over {t[-1] - t[0]:.3g} s (confidence 1)"
    elif kind == "aria":
        files: list[Path] = []
        for s in srcs:
            if not s.exists():
                _fail(s, "no such Aria MPS file or folder")
            files.extend(sorted(p for p in s.iterdir() if p.is_file()) if s.is_dir() else [s])
        names = {p.name: p for p in files}
        closed = names.get("closed_loop_trajectory.csv")
        opened = names.get("open_loop_trajectory.csv")
        pts = names.get("global_points.csv.gz") or names.get("semidense_points.csv.gz") \
            or names.get("global_points.csv")
        if closed is None and opened is None and pts is None:
            raise CaptureError(srcs[0], "holds no Aria MPS output (closed_loop_trajectory.csv, "
                                        "open_loop_trajectory.csv, global_points.csv.gz)")
        body, roles, streams["body"] = _body_option(kind, options, srcs)
        traj = closed or opened
        if traj is not None:
            t, T = read_aria_trajectory(traj)
            rate = _float_option(options, "camera_rate_hz", CAMERA_RATE_HZ)
            keep = _subsample(t, rate)
            camera = CameraStream(t[keep], T[keep], np.ones(len(keep)))
            streams["camera"] = (f"Aria {traj.name}: {len(keep)} device poses of {len(t)} "
                                 f"(subsampled to {rate:g} Hz, confidence 1)")
            if traj is opened:
                log.warning("%s: no closed-loop trajectory; the open-loop (odometry) one drifts", traj)
        if pts is not None:
            scene = read_aria_points(pts, _float_option(options, "max_dist_std_m", None))
            streams["scene"] = f"Aria {pts.name}: {len(scene)} points"
    else:  # ireplica
        js = _by_extension(srcs, (".json",))
        if len(js) != len(srcs):
            _fail(next(s for s in srcs if s not in js), "is not an iReplica .json file")
        motion_files, object_files = [], []
        for s in js:
            data = _read_json(s, "iReplica JSON")
            (motion_files if isinstance(data, list) else object_files).append(s)
        if len(motion_files) != 1:
            raise CaptureError(srcs[0], "an iReplica import needs exactly one motion file (a JSON list "
                                        f"of {{time, pose, shape, translation}}), got {len(motion_files)}")
        body, roles, streams["body"] = read_body_file(
            motion_files[0], up=options.get("up", "y"), height_m=options.get("height_m", DEFAULT_HEIGHT_M))
        objects = _ireplica_objects(object_files, options, streams)
    if kind != "ireplica" or not objects:
        missing.append(NO_OBJECTS)
    if not len(camera.t):
        missing.append(NO_CAMERA)
    if scene is None:
        missing.append(NO_SCENE)
    missing.append(NO_CONTACTS)

    offset = _float_option(options, "camera_time_offset_s", None, positive=False)
    meta = Meta(options.get("name") or out.name, dict(roles),
                extra={"imported_from": {"kind": kind, "sources": [s.name for s in srcs]}})
    cap = Capture(meta, body, camera, [], objects, scene, Calibration(camera_time_offset=offset))
    path = write_capture(cap, out, overwrite=overwrite)
    for m in missing:
        log.info("%s: %s", path, m)
    log.info("imported %s capture %s: %s", kind, path, "; ".join(streams.values()))
    return ImportReport(path, kind, streams, missing)


def _ireplica_objects(files: list[Path], options: dict, streams: dict[str, str]) -> dict[str, SceneObject]:
    """Scene objects from iReplica anchor files (see :func:`read_ireplica_object`)."""
    if not files:
        return {}
    up = options.get("up", "y")
    W4 = _world4(up)
    name_opt = options.get("object_name")
    if name_opt is not None and len(files) > 1:
        raise ConfigError("object_name names one object, but several anchor files were given")
    model_opt = options.get("model")
    motion_opt = options.get("motion", "drag")
    if motion_opt not in MOTIONS:
        raise ConfigError(f"motion must be one of {', '.join(MOTIONS)}, got {motion_opt!r}")
    out: dict[str, SceneObject] = {}
    for f in files:
        a = read_ireplica_object(f)
        name = name_opt or f.stem
        if isinstance(model_opt, dict):
            model_path = model_opt.get(name)
        else:
            model_path = model_opt
        if model_path is None:
            raise CaptureError(f, f"object '{name}' needs a model: pass model=PATH (a mesh or point "
                                  "cloud in the object frame, m; a dict name -> PATH for several objects)")
        model = read_model(model_path)
        T = np.einsum("ij,njk->nik", W4, a.T)
        hinge = None
        motion = motion_opt
        if a.hinge_point is not None:
            motion = "hinge"
            axis = a.hinge_axis @ _world(up).T if a.hinge_axis is not None else np.array([0.0, 0.0, 1.0])
            hinge = Hinge(a.hinge_point @ _world(up).T, axis)
        loc = ObjectLocalizations(a.t, T, np.ones(len(a.t)))
        out[name] = SceneObject(name, motion, model, loc, hinge, "model.ply")
        streams[f"objects/{name}"] = (f"iReplica {f.name}: {len(a.t)} poses (confidence 1), motion {motion}, "
                                      f"model {Path(model_path).name}")
    return out

"""Importers: recordings in other formats -> a capture folder (``docs/format.md``).

:func:`import_capture` assembles a capture from the source files of one *kind*
(:data:`KINDS`) and writes it with :func:`~hops_graph.core.capture.write_capture` (validated, atomic).
Each format has a pure reader (``read_*``) returning numpy arrays or small dataclasses, usable
and testable on its own. Every reader refuses malformed input (random bytes, truncation, wrong
types or shapes, NaN, values outside the physical ranges of :mod:`hops_graph.limits`) with one
:class:`~hops_graph.errors.CaptureError` naming the file and the line (text/CSV) or key (JSON,
npz, pickle), and never another exception. Sizes are checked before anything is allocated:
JSON files are at most :data:`~hops_graph.limits.MAX_JSON_BYTES` and nested at most
:data:`~hops_graph.limits.MAX_NESTING_DEPTH` deep, gzip CSVs are decompressed as a stream that
stops past :data:`~hops_graph.limits.MAX_DECOMPRESSED_BYTES` or a compression ratio of
:data:`~hops_graph.limits.MAX_COMPRESSION_RATIO` (once past
:data:`~hops_graph.limits.BOMB_RATIO_FROM_BYTES`), npz members are checked from their headers,
pickles by :mod:`hops_graph.io.safe_pickle`.

Kinds and their sources (the extension tells files apart):

- ``hps``: HPS dataset. An IMU motion pickle (``.pkl``/``.pickle``: ``poses`` (N,72) SMPL
  axis-angle, ``transes`` (N,3) m, at ``rate_hz``), optionally camera localizations as JSON
  (``{frame_index: {"position": [x,y,z], "quaternion": [w,x,y,z]} | null}`` at
  ``camera_rate_hz``; a ``null`` frame is a NaN pose with confidence 0, a present one has
  confidence 1 because HPS stores no match score) and a scene point cloud (``.ply``/``.pcd``/``.xyz``).
- ``tum``: a TUM trajectory (``timestamp tx ty tz qx qy qz qw``) as the head-camera stream
  (confidence 1); the body comes from ``body=PATH`` (CLI ``--body FILE``).
- ``amass``: an AMASS ``.npz`` (``poses``, ``trans``, ``mocap_framerate``), z-up world.
- ``bvh``: a BVH file (:func:`hops_graph.io.bvh.read_bvh`, its own skeleton and roles).
- ``aria``: Project Aria MPS outputs (a folder or files): ``closed_loop_trajectory.csv`` becomes
  the head-camera stream (subsampled to ``camera_rate_hz``), ``global_points.csv.gz`` the scene;
  ``open_loop_trajectory.csv`` is used for the camera only when there is no closed loop (its
  odometry frame drifts). The body comes from ``body=PATH`` (CLI ``--body FILE``). The *device*
  pose is written as ``T_world_camera`` (the device-to-camera extrinsics are not applied; the
  solver's head-camera calibration absorbs them), with confidence 1. The Aria world is
  gravity-aligned, z up.
- ``ireplica``: object anchor JSON files (``{"center", "hinge"?, "locations": [{"time",
  "position", "quaternion" (w,x,y,z)}]}``) become objects, a motion JSON list
  (``[{"time", "pose" (72), "shape", "translation"}]``) the body on the built-in skeleton.

Clocks. The format puts the body on the IMU clock and the camera (and object localizations) on
the camera clock, related by ``calib.json``'s ``camera_time_offset``; solvers estimate a small
offset, not one of 1.3e9 s. So :func:`import_capture` aligns the clocks where the sources do
not share one:

- ``tum`` and ``aria``: the camera comes from the trajectory file, the body from another
  recording (``--body``), on unrelated clocks (UNIX time or the Aria device clock against a
  motion file starting at 0 s). By default the camera stream is shifted so that its first
  sample coincides with the body's first sample (``align_clocks=true``; CLI
  ``--opt align_clocks=false`` keeps the raw times). A given ``camera_time_offset_s`` is
  understood on the raw times and written as ``offset - shift``.
- ``hps``: the IMU motion and the camera localizations are frame indices of the same recording,
  both from 0 s: one clock, nothing shifted. ``ireplica``: body and object times are those of
  one recording: nothing shifted. ``bvh``, ``amass``: a body only.

The applied shift (s) is recorded in ``meta.json`` (``imported_from.camera_clock_shift_s``,
with ``imported_from.clock_rule``) and in the report's ``clocks`` line; when the body and
camera durations differ by more than 10 % a warning is logged and added to the report.

SMPL poses (``hps``, ``amass``, ``ireplica``) are put on the built-in skeleton
(:func:`hops_graph.core.skeleton.default_skeleton`, SMPL's joint order, rest frame x forward, y left,
z up) by :func:`smpl_to_body`. SMPL's own axes are x left, y up, z forward, so every local
rotation becomes ``B R B^T`` with :data:`SMPL_TO_OURS` (``x_smpl -> y``, ``y_smpl -> z``,
``z_smpl -> x``). The root rotation and the translation also go through the world conversion:
a y-up SMPL world (``up="y"``, HPS and iReplica) is turned z up by the same ``B``; a z-up world
(``up="z"``, AMASS) is kept. SMPL's shape-dependent rest position of the pelvis is not known
without the SMPL model files, so ``root_translation`` is the SMPL translation itself (the
pelvis is off from it by a constant of a few cm).
"""
from __future__ import annotations

import array
import csv
import functools
import gzip
import io
import logging
import math
import struct
import tokenize
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, NoReturn, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from .. import limits
from .bvh import Y_UP_TO_Z_UP, read_bvh
from ..core.capture import (ROLES, BodyStream, Calibration, CameraStream, Capture, Hinge, Meta, MOTIONS,
                       ObjectLocalizations, ObjectModel, SceneObject, empty_camera,
                       read_points_file, write_capture)
from ..errors import CaptureError, ConfigError, HopsError
from ..core.safe_io import load_npz, read_json
from ..core.geometry import make_pose
from ..core.skeleton import DEFAULT_ROLES, default_skeleton
from .safe_pickle import check_structure, load_pickle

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
#: Body height used for the built-in skeleton of SMPL sources, m, and the accepted range.
DEFAULT_HEIGHT_M = 1.75
HEIGHT_RANGE_M = (0.5, 2.5)
#: Accepted BVH scale, metres per file unit (1e-3: millimetres; 1: metres).
SCALE_RANGE = (1e-6, 1e3)
#: Largest magnitude of an SMPL axis-angle rotation vector, rad (real ones are below 2 pi; a few
#: turns of slack for unwrapped angles).
MAX_ROTVEC_RAD = 1e3
#: Largest uncompressed text file (TUM trajectory, CSV), bytes.
MAX_TEXT_BYTES = limits.MAX_DECOMPRESSED_BYTES
#: Relative difference of the body and camera durations above which the import warns.
DURATION_MISMATCH = 0.10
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
    (stream name -> short description of what was imported; ``clocks`` says how the clocks
    were aligned), ``missing`` (one line per stream the sources lack, saying which file was not
    written and what needs it), ``warnings`` (one line each, also logged) and
    ``camera_clock_shift_s`` (s added to the camera and object times, 0 when none)."""

    path: Path
    kind: str
    streams: dict[str, str] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    camera_clock_shift_s: float = 0.0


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


def _show(value: Any, width: int = 40) -> str:
    """A short one-line rendering of a value for messages (numbers with :g, no numpy reprs)."""
    if isinstance(value, (float, np.floating)):
        text = f"{float(value):g}"
    elif isinstance(value, (bool, np.bool_)):
        text = str(bool(value)).lower()
    elif isinstance(value, (int, np.integer)):
        text = str(int(value)) if abs(int(value)) < 10**15 else f"{float(value):g}"
    elif isinstance(value, str):
        text = repr(value)
    elif isinstance(value, (list, tuple)):
        text = f"a list of {len(value)} items"
    elif isinstance(value, dict):
        text = f"an object of {len(value)} keys"
    elif isinstance(value, np.ndarray):
        text = f"an array of shape {tuple(value.shape)}"
    elif value is None:
        text = "null"
    else:
        text = type(value).__name__
    text = " ".join(text.split())
    return text if len(text) <= width else text[:width - 3] + "..."


def _a(what: str) -> str:
    """``what`` with its indefinite article."""
    return f"{'an' if what[:1].lower() in 'aeiou' else 'a'} {what}"


def _describe(e: BaseException) -> str:
    """``message`` of an unexpected exception on one line, at most 160 characters."""
    msg = " ".join(str(e).split()) or type(e).__name__
    return msg if len(msg) <= 160 else msg[:157] + "..."


#: Exceptions a malformed file can raise inside a parser; :func:`_robust` turns them into a
#: CaptureError naming the file.
_PARSE_ERRORS = (ValueError, TypeError, KeyError, IndexError, AttributeError, UnicodeDecodeError,
                 EOFError, zlib.error, struct.error, OverflowError, zipfile.BadZipFile,
                 np.linalg.LinAlgError, csv.Error, RecursionError, MemoryError, SyntaxError, tokenize.TokenError)


def _robust(what: str) -> Callable:
    """Decorator of a reader ``f(path, ...)``: any unexpected parse error becomes one
    CaptureError naming the file (HopsErrors pass through)."""
    def deco(f):
        @functools.wraps(f)
        def wrapper(path, *args, **kwargs):
            try:
                return f(path, *args, **kwargs)
            except HopsError:
                raise
            except MemoryError:
                raise CaptureError(path, f"is too large to read as {_a(what)} in memory") from None
            except RecursionError:
                raise CaptureError(path, f"is nested too deeply to read as {_a(what)}") from None
            except _PARSE_ERRORS as e:
                log.debug("%s: %s", path, e, exc_info=True)
                raise CaptureError(path, f"is not a readable {what}: {_describe(e)}") from None
        return wrapper
    return deco


def _require_file(path: Path, what: str) -> None:
    if not path.exists():
        _fail(path, f"no such {what} file")
    if path.is_dir():
        _fail(path, f"must be a {what} file, found a folder")
    if not path.is_file():
        _fail(path, f"must be a regular {what} file (not a device, FIFO or socket)")


def _file_size(path: Path, limit: int, what: str) -> int:
    size = path.stat().st_size
    if size > limit:
        _fail(path, f"is {size / 1024**2:.4g} MiB, more than the limit of {limit / 1024**2:g} MiB for {what}")
    return size


def _read_json(path: Path, what: str) -> Any:
    """A JSON file, at most MAX_JSON_BYTES and MAX_NESTING_DEPTH deep, as Python data."""
    _require_file(path, what)
    _file_size(path, limits.MAX_JSON_BYTES, "a JSON file (hops_graph.limits.MAX_JSON_BYTES)")
    data = read_json(path)
    check_structure(data, path)
    return data


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _to_float(x: Any) -> float | None:
    """A JSON number as float, None if it is not a number (or too large for a float)."""
    if not _is_number(x):
        return None
    try:
        return float(x)
    except OverflowError:
        return math.inf


def _numbers(value: Any, n: int | None, file: Path, key: str, limit: float | None = None,
             unit: str = "") -> np.ndarray:
    """A JSON list of ``n`` finite numbers (any length if None) as float64, each at most
    ``limit`` in magnitude when given."""
    vals = [_to_float(x) for x in value] if isinstance(value, list) else None
    if vals is None or (n is not None and len(vals) != n) or any(v is None for v in vals):
        want = f"{n} numbers" if n is not None else "numbers"
        if not isinstance(value, list):
            got = _show(value)
        elif n is not None and len(value) != n:
            got = f"a list of {len(value)} items"
        else:
            got = f"a list holding {_show(next(x for x in value if not _is_number(x)))}"
        _fail(file, f"must be a list of {want}, got {got}", key=key)
    a = np.asarray(vals, dtype=np.float64)
    if not np.isfinite(a).all():
        _fail(file, "holds NaN or infinite values", key=key)
    if limit is not None and len(a) and np.abs(a).max() > limit:
        _fail(file, f"holds {_show(a[np.argmax(np.abs(a))])} {unit}, beyond the limit of +-{limit:g} {unit}"
                    .replace("  ", " "), key=key)
    return a


def _position(value: Any, file: Path, key: str) -> np.ndarray:
    return _numbers(value, 3, file, key, limits.MAX_POSITION_M, "m (hops_graph.limits.MAX_POSITION_M)")


def _number(value: Any, file: Path, key: str) -> float:
    v = _to_float(value)
    if v is None or not math.isfinite(v):
        _fail(file, f"must be a finite number, got {_show(value)}", key=key)
    return v


def _time(value: Any, file: Path, key: str) -> float:
    v = _number(value, file, key)
    if abs(v) > limits.MAX_ABS_TIME_S:
        _fail(file, f"time {v:g} s is beyond +-{limits.MAX_ABS_TIME_S:g} s (hops_graph.limits.MAX_ABS_TIME_S)",
              key=key)
    return v


def _unit_quat(q: np.ndarray, file: Path, where: dict[str, Any]) -> np.ndarray:
    """Normalize a quaternion, refusing one whose norm is off 1 by more than the tolerance."""
    norm = float(np.linalg.norm(q))
    if not abs(norm - 1.0) <= QUAT_NORM_TOLERANCE:
        _fail(file, f"{where.pop('prefix', '')}quaternion [{', '.join(f'{x:g}' for x in q)}] is not a unit "
                    f"quaternion (norm {norm:.6g})", **where)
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


def _check_span(t: np.ndarray, file: Path, what: str) -> None:
    """Refuse a stream longer than MAX_DURATION_S."""
    if len(t) and float(t[-1] - t[0]) > limits.MAX_DURATION_S:
        _fail(file, f"{what} spans {float(t[-1] - t[0]):.6g} s, more than the limit of "
                    f"{limits.MAX_DURATION_S:g} s (hops_graph.limits.MAX_DURATION_S)")


def _world(up: str) -> np.ndarray:
    """Rotation taking a source world with ``up`` ("y" or "z") to the format's z-up world."""
    if up == "y":
        return SMPL_TO_OURS.copy()
    if up == "z":
        return np.eye(3)
    raise ConfigError(f"--up must be y or z, got {_show(up)}")


def _world4(up: str) -> np.ndarray:
    return make_pose(_world(up), np.zeros(3))


# ----------------------------------------------------------------------------- options
#: The CLI flag of each option that has one; the others are given as ``--opt KEY=VALUE``.
OPTION_FLAGS: dict[str, str] = {"rate_hz": "--rate-hz", "camera_rate_hz": "--camera-rate-hz", "up": "--up",
                                "body": "--body", "model": "--model", "name": "--name"}


def _flag(name: str) -> str:
    return OPTION_FLAGS.get(name, f"--opt {name}")


def _bad_option(name: str, expected: str, value: Any) -> NoReturn:
    raise ConfigError(f"{_flag(name)}: expected {expected}, got {_show(value)}")


def _opt_number(name: str, v: Any, lo: float, hi: float, unit: str, lo_open: bool = False) -> float:
    expected = f"a number {'above' if lo_open else 'from'} {lo:g} {'up to' if lo_open else 'to'} {hi:g} {unit}"
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            _bad_option(name, expected, v)
    if not _is_number(v):
        _bad_option(name, expected, v)
    x = _to_float(v)
    if not math.isfinite(x) or not ((lo < x) if lo_open else (lo <= x)) or not x <= hi:
        _bad_option(name, expected, v)
    return x


def _opt_rate(name: str, v: Any) -> float:
    if isinstance(v, bool) or not (_is_number(v) or isinstance(v, str)):
        _bad_option(name, f"a rate in Hz from {limits.MIN_RATE_HZ:g} to {limits.MAX_RATE_HZ:g}", v)
    return limits.check_rate(v, _flag(name))


def _opt_text(name: str, v: Any, what: str) -> str:
    if isinstance(v, Path):
        v = str(v)
    if isinstance(v, int) and not isinstance(v, bool):
        v = str(v)  # `--opt name=123` arrives as a number
    if not isinstance(v, str) or not v.strip():
        _bad_option(name, what, v)
    return v


def _opt_name(name: str, v: Any) -> str:
    """An object name given as an option: a plain folder name of at most MAX_NAME_CHARS."""
    v = _opt_text(name, v, "an object name")
    if len(v) > limits.MAX_NAME_CHARS:
        raise ConfigError(f"--opt {name}: the name has {len(v)} characters, more than the limit of "
                          f"{limits.MAX_NAME_CHARS} (hops_graph.limits.MAX_NAME_CHARS)")
    if v.startswith(".") or any(c in v for c in '/\\:*?"<>|') or not v.isprintable():
        raise ConfigError(f"--opt {name}: '{v[:40]}' is not a plain folder name (no '/', '\\', ':', "
                          "'*', '?', quotes, '<', '>', '|', control characters or a leading '.')")
    return v


def _opt_up(name: str, v: Any) -> str:
    if not isinstance(v, str) or v.lower() not in ("y", "z"):
        _bad_option(name, "y or z (the up axis of the source's world)", v)
    return v.lower()


def _opt_bool(name: str, v: Any) -> bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, int) and v in (0, 1):
        return bool(v)
    if isinstance(v, str) and v.lower() in ("true", "false", "yes", "no", "on", "off"):
        return v.lower() in ("true", "yes", "on")
    _bad_option(name, "true or false", v)


def _opt_motion(name: str, v: Any) -> str:
    if not isinstance(v, str) or v not in MOTIONS:
        _bad_option(name, f"one of {', '.join(MOTIONS)}", v)
    return v


def _opt_model(name: str, v: Any) -> str | dict[str, str]:
    if isinstance(v, dict):
        if not v:
            _bad_option(name, "a model file, or object name -> model file", v)
        return {str(k): _opt_text(f"model.{k}", p, "a model file (mesh or point cloud)") for k, p in v.items()}
    return _opt_text(name, v, "a model file (mesh or point cloud)")


_OPTION_PARSERS: dict[str, Callable[[str, Any], Any]] = {
    "name": lambda n, v: _opt_text(n, v, "a capture name"),
    "camera_time_offset_s": lambda n, v: _opt_number(n, v, -limits.MAX_ABS_TIME_S, limits.MAX_ABS_TIME_S, "s"),
    "rate_hz": _opt_rate,
    "camera_rate_hz": _opt_rate,
    "up": _opt_up,
    "scene_up": _opt_up,
    "height_m": lambda n, v: _opt_number(n, v, *HEIGHT_RANGE_M, "m (the body's height)"),
    "scale": lambda n, v: _opt_number(n, v, *SCALE_RANGE, "m per file unit"),
    "max_dist_std_m": lambda n, v: _opt_number(n, v, 0.0, limits.MAX_POSITION_M, "m", lo_open=True),
    "body": lambda n, v: _opt_text(n, v, "a body motion file (.bvh, AMASS .npz, HPS .pkl, iReplica .json)"),
    "model": _opt_model,
    "object_name": lambda n, v: _opt_name(n, v),
    "motion": _opt_motion,
    "align_clocks": _opt_bool,
}

_COMMON = {"name", "camera_time_offset_s"}
#: The options of each kind (``role.ROLE`` / ``model.NAME`` stand for one option per role / object).
_OPTIONS: dict[str, set[str]] = {
    "hps": _COMMON | {"rate_hz", "camera_rate_hz", "up", "scene_up", "height_m"},
    "tum": _COMMON | {"body", "up", "rate_hz", "height_m", "scale", "align_clocks", "role.ROLE"},
    "amass": _COMMON | {"rate_hz", "up", "height_m"},
    "bvh": _COMMON | {"up", "scale", "role.ROLE"},
    "aria": _COMMON | {"body", "up", "rate_hz", "height_m", "scale", "camera_rate_hz", "max_dist_std_m",
                       "align_clocks", "role.ROLE"},
    "ireplica": _COMMON | {"up", "height_m", "model", "model.NAME", "object_name", "motion"},
}


def _known_options(kind: str) -> str:
    order = ["name", "body", "rate_hz", "camera_rate_hz", "up", "model"]
    keys = sorted(_OPTIONS[kind], key=lambda k: (order.index(k) if k in order else len(order), k))
    return ", ".join(OPTION_FLAGS.get(k, f"--opt {k}=...") if k in OPTION_FLAGS else f"--opt {k}=..."
                     for k in keys)


def check_options(kind: str, options: dict[str, Any]) -> dict[str, Any]:
    """The options of an import of ``kind``, type- and range-checked and normalized, before any
    file is read: ``model.NAME=FILE`` entries become a ``model`` dict, ``role.ROLE=JOINT``
    entries a ``roles`` dict. Raises :class:`ConfigError` naming the option as it is given on the
    CLI (``--rate-hz``, ``--opt scale``) and what is expected; an unknown option lists the known ones."""
    allowed = _OPTIONS[kind]
    out: dict[str, Any] = {}
    models: dict[str, str] = {}
    roles: dict[str, str] = {}
    unknown = []
    for key, value in options.items():
        key = str(key)
        head, dot, rest = key.partition(".")
        if dot and head == "model" and "model.NAME" in allowed and rest:
            models[rest] = _opt_text(key, value, "a model file (mesh or point cloud)")
        elif dot and head == "role" and "role.ROLE" in allowed and rest:
            if rest not in ROLES:
                raise ConfigError(f"--opt {key}: unknown role {rest!r} (roles: {', '.join(ROLES)})")
            roles[rest] = _opt_text(key, value, "a joint name of the BVH file")
        elif key in allowed and key in _OPTION_PARSERS:
            if value is not None:
                out[key] = _OPTION_PARSERS[key](key, value)
        else:
            unknown.append(key)
    if unknown:
        shown = ", ".join(_flag(k) for k in sorted(unknown))
        raise ConfigError(f"import kind '{kind}' takes no option {shown}; its options: {_known_options(kind)}")
    if models:
        base = out.get("model")
        if isinstance(base, str):
            raise ConfigError("--model FILE gives one model to every object; give either it or "
                              "--opt model.NAME=FILE per object, not both")
        out["model"] = {**(base or {}), **models}
    if roles:
        out["roles"] = roles
    return out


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


def _as_float_array(file: Path, value: Any, key: str) -> np.ndarray:
    """``value`` as a float64 array; refuses complex, object, text and ragged data naming the key."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "fiu":
            what = {"c": "complex", "O": "object", "U": "text", "S": "bytes", "b": "boolean"}.get(
                value.dtype.kind, str(value.dtype))
            _fail(file, f"must be a real numeric array, got a {what} array", key=key)
        return value.astype(np.float64, copy=False)
    if not isinstance(value, (list, tuple)):
        _fail(file, f"must be a numeric array, got {_show(value)}", key=key)
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        _fail(file, "must be a numeric array (a list of equally long lists of real numbers)", key=key)
    return a


def _smpl_arrays(file: Path, poses: Any, trans: Any, pose_key: str, trans_key: str,
                 allow_body_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """Check SMPL pose (N,72) and translation (N,3) arrays; (N,66) is padded with zero hands.
    Refuses non-finite values, rotation vectors beyond MAX_ROTVEC_RAD and translations beyond
    MAX_POSITION_M naming the key and the first bad frame."""
    p = _as_float_array(file, poses, pose_key)
    tr = _as_float_array(file, trans, trans_key)
    if p.ndim != 2 or p.shape[0] == 0:
        _fail(file, f"has shape {tuple(p.shape)}, expected (N,72)", key=pose_key)
    if p.shape[0] > limits.MAX_FRAMES:
        _fail(file, f"has {p.shape[0]} frames, more than the limit of {limits.MAX_FRAMES} "
                    "(hops_graph.limits.MAX_FRAMES)", key=pose_key)
    if p.shape[1] != 72:
        if not allow_body_only or p.shape[1] < 66:
            want = "(N,72)" if not allow_body_only else "(N,72), (N,66) or wider (SMPL-H/X)"
            _fail(file, f"has shape {tuple(p.shape)}, expected {want}", key=pose_key)
        # 66 = 22 SMPL body joints; SMPL-H (156) and SMPL-X (165) continue with hand/face joints
        # after joint 21, so only the 22 body joints are SMPL's: the two SMPL hands stay zero.
        p = np.concatenate([p[:, :66], np.zeros((p.shape[0], 6))], axis=1)
    if tr.shape != (p.shape[0], 3):
        _fail(file, f"has shape {tuple(tr.shape)}, expected (N,3) with N = {p.shape[0]} ({pose_key})",
              key=trans_key)
    for a, k in ((p, pose_key), (tr, trans_key)):
        bad = ~np.isfinite(a).reshape(a.shape[0], -1).all(axis=1)
        if bad.any():
            _fail(file, "holds NaN or infinite values", key=k, frame=int(np.argmax(bad)))
    angle = np.abs(p).max(axis=1)
    if (angle > MAX_ROTVEC_RAD).any():
        f = int(np.argmax(angle > MAX_ROTVEC_RAD))
        _fail(file, f"holds an axis-angle component of {angle[f]:.3g} rad, beyond the limit of "
                    f"+-{MAX_ROTVEC_RAD:g} rad", key=pose_key, frame=f)
    far = np.abs(tr).max(axis=1)
    if (far > limits.MAX_POSITION_M).any():
        f = int(np.argmax(far > limits.MAX_POSITION_M))
        _fail(file, f"holds a translation of {far[f]:.3g} m, beyond the limit of +-{limits.MAX_POSITION_M:g} m "
                    "(hops_graph.limits.MAX_POSITION_M)", key=trans_key, frame=f)
    return p, tr


def _frame_times(file: Path, n: int, rate_hz: float, key: str | None = None) -> np.ndarray:
    """``k / rate_hz`` for k < n, refusing a duration beyond MAX_DURATION_S."""
    if n / rate_hz > limits.MAX_DURATION_S:
        _fail(file, f"{n} frames at {rate_hz:g} Hz last {n / rate_hz:.6g} s, more than the limit of "
                    f"{limits.MAX_DURATION_S:g} s (hops_graph.limits.MAX_DURATION_S)", key=key)
    return np.arange(n) / rate_hz


# ----------------------------------------------------------------------------- bounded input
class _BoundedGzip(io.RawIOBase):
    """A gzip file decompressed as a stream that stops (CaptureError) past MAX_DECOMPRESSED_BYTES,
    or past MAX_COMPRESSION_RATIO times the compressed bytes read so far once the output is past
    BOMB_RATIO_FROM_BYTES (a decompression bomb), before the rest is decompressed."""

    def __init__(self, path: Path):
        self.path = path
        self._raw = open(path, "rb")
        self._gz = gzip.GzipFile(fileobj=self._raw, mode="rb")
        self.out = 0

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        data = self._gz.read(len(b))
        n = len(data)
        b[:n] = data
        self.out += n
        if self.out > limits.MAX_DECOMPRESSED_BYTES:
            _fail(self.path, f"decompresses to more than {limits.MAX_DECOMPRESSED_BYTES / 1024**3:g} GiB "
                             "(hops_graph.limits.MAX_DECOMPRESSED_BYTES)")
        if self.out > limits.BOMB_RATIO_FROM_BYTES:
            used = max(self._raw.tell(), 1)
            if self.out > limits.MAX_COMPRESSION_RATIO * used:
                _fail(self.path, f"decompresses {used / 1024:.4g} KiB into more than {self.out / 1024**2:.4g} MiB, "
                                 f"a ratio above {limits.MAX_COMPRESSION_RATIO} to 1: refused as a decompression "
                                 "bomb (hops_graph.limits.MAX_COMPRESSION_RATIO)")
        return n

    def close(self) -> None:
        if not self.closed:
            try:
                self._gz.close()
            finally:
                self._raw.close()
        super().close()


def _check_gzip(path: Path) -> int:
    """Decompress a gzip file once without keeping the output, refusing it as :class:`_BoundedGzip`
    does; returns the decompressed size. A bomb is refused after at most BOMB_RATIO_FROM_BYTES
    (or MAX_DECOMPRESSED_BYTES) of output, in a fraction of a second, before any row is parsed."""
    stream = _BoundedGzip(path)
    try:
        buf = bytearray(1 << 20)
        while stream.readinto(buf):
            pass
        return stream.out
    finally:
        stream.close()


def _open_text(path: Path):
    """A text stream of a (possibly gzip) file, bounded as :class:`_BoundedGzip` or by MAX_TEXT_BYTES.
    A gzip file is checked whole by :func:`_check_gzip` first."""
    if path.suffix.lower() == ".gz":
        _check_gzip(path)
        return io.TextIOWrapper(io.BufferedReader(_BoundedGzip(path), 1 << 20), encoding="utf-8", newline="")
    _file_size(path, MAX_TEXT_BYTES, "a text file (hops_graph.limits.MAX_DECOMPRESSED_BYTES)")
    return open(path, encoding="utf-8", newline="")


def _text_error(path: Path, e: BaseException, what: str) -> NoReturn:
    if isinstance(e, UnicodeDecodeError):
        _fail(path, f"is not UTF-8 text, so not {_a(what)}")
    if isinstance(e, (gzip.BadGzipFile, zlib.error, EOFError)):
        why = "it does not start with the gzip signature" if isinstance(e, gzip.BadGzipFile) else \
            "its compressed data is damaged or cut short"
        _fail(path, f"is not a readable gzip file ({why}), so not {_a(what)}")
    if isinstance(e, OSError):
        _fail(path, f"cannot be read: {e.strerror or _describe(e)}")
    _fail(path, f"is not a readable {what}: {_describe(e)}")


# ----------------------------------------------------------------------------- readers
@_robust("HPS motion pickle")
def read_hps_motion(path: str | Path, rate_hz: float = HPS_RATE_HZ) -> SmplMotion:
    """HPS IMU motion pickle: a dict with ``poses`` (N,72) rad and ``transes`` (N,3) m, at
    ``rate_hz`` Hz (times ``k / rate_hz`` s). Loaded with the restricted, bounded unpickler."""
    path = Path(path)
    rate_hz = limits.check_rate(rate_hz, "--rate-hz")
    data = load_pickle(path)
    if not isinstance(data, dict):
        _fail(path, f"must hold a dict with 'poses' and 'transes', got {_show(data)}")
    for k in ("poses", "transes"):
        if k not in data:
            _fail(path, "required key is missing", key=k)
    p, tr = _smpl_arrays(path, data["poses"], data["transes"], "poses", "transes", allow_body_only=False)
    return SmplMotion(_frame_times(path, p.shape[0], rate_hz, "poses"), p, tr, None)


@_robust("HPS camera JSON")
def read_hps_camera(path: str | Path, rate_hz: float = CAMERA_RATE_HZ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """HPS camera localizations JSON -> ``(t (M,) s, T_world_camera (M,4,4), confidence (M,))``.

    Keys are frame indices (times ``index / rate_hz`` s); a ``null`` value is a failed
    localization (NaN block, confidence 0), a ``{"position": [x,y,z] m, "quaternion": [w,x,y,z]}``
    one has confidence 1 (HPS stores no score).
    """
    path = Path(path)
    rate_hz = limits.check_rate(rate_hz, "--camera-rate-hz")
    data = _read_json(path, "camera localization JSON")
    if not isinstance(data, dict) or not data:
        _fail(path, "must hold a non-empty JSON object {frame_index: {position, quaternion} | null}")
    frames: list[tuple[int, str]] = []
    for k in data:
        s = k.strip()
        if not (s.isdigit() or (s[:1] == "-" and s[1:].isdigit())) or len(s) > 12:
            _fail(path, f"frame keys must be integer frame indices, got {_show(k)}", key=k[:40])
        idx = int(s)
        if idx < 0:
            _fail(path, "frame index must not be negative", key=k)
        if idx > limits.MAX_FRAMES:
            _fail(path, f"frame index {idx} is beyond the limit of {limits.MAX_FRAMES} "
                        "(hops_graph.limits.MAX_FRAMES)", key=k)
        frames.append((idx, k))
    frames.sort()
    idxs = [i for i, _ in frames]
    dup = next((a for a, b in zip(idxs, idxs[1:]) if a == b), None)
    if dup is not None:
        _fail(path, f"frame index {dup} appears twice")
    if idxs[-1] / rate_hz > limits.MAX_DURATION_S:
        _fail(path, f"frame index {idxs[-1]} at {rate_hz:g} Hz is {idxs[-1] / rate_hz:.6g} s, beyond the limit of "
                    f"{limits.MAX_DURATION_S:g} s (hops_graph.limits.MAX_DURATION_S)", key=frames[-1][1])
    t = np.asarray(idxs, np.float64) / rate_hz
    m = len(frames)
    T = np.full((m, 4, 4), np.nan)
    conf = np.zeros(m)
    for row, (idx, k) in enumerate(frames):
        v = data[k]
        if v is None:
            continue
        if not isinstance(v, dict):
            _fail(path, f"must be null or an object with position and quaternion, got {_show(v)}", key=k)
        for sub in ("position", "quaternion"):
            if sub not in v:
                _fail(path, "required key is missing", key=f"{k}.{sub}")
        pos = _position(v["position"], path, f"{k}.position")
        q = _unit_quat(_numbers(v["quaternion"], 4, path, f"{k}.quaternion"), path, {"key": f"{k}.quaternion"})
        T[row] = make_pose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), pos)
        conf[row] = 1.0
    return t, T, conf


@_robust("TUM trajectory")
def read_tum(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """TUM trajectory ``timestamp tx ty tz qx qy qz qw`` (s, m, unit quaternion) -> ``(t (K,), T (K,4,4))``.

    Lines starting with ``#`` and blank lines are skipped. A line repeating the previous time
    stamp (files round their times) is dropped with a logged warning. Wrong column counts,
    non-numbers, non-unit quaternions, times that go back, times beyond MAX_ABS_TIME_S and
    positions beyond MAX_POSITION_M are refused naming the line.
    """
    path = Path(path)
    _require_file(path, "TUM trajectory")
    rows = array.array("d")
    lines = array.array("q")
    try:
        with _open_text(path) as f:
            for n, line in enumerate(f, start=1):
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
                    _fail(path, f"line {n}: {_show(bad)} is not a number")
                if not all(math.isfinite(x) for x in vals):
                    _fail(path, f"line {n}: holds NaN or infinite values")
                if abs(vals[0]) > limits.MAX_ABS_TIME_S:
                    _fail(path, f"line {n}: time {vals[0]:g} s is beyond +-{limits.MAX_ABS_TIME_S:g} s "
                                "(hops_graph.limits.MAX_ABS_TIME_S)")
                if max(abs(x) for x in vals[1:4]) > limits.MAX_POSITION_M:
                    _fail(path, f"line {n}: position ({', '.join(f'{x:g}' for x in vals[1:4])}) m is beyond "
                                f"+-{limits.MAX_POSITION_M:g} m (hops_graph.limits.MAX_POSITION_M)")
                q = vals[4:8]
                norm = math.sqrt(sum(x * x for x in q))
                if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
                    _fail(path, f"line {n}: quaternion [{', '.join(f'{x:g}' for x in q)}] is not a unit "
                                f"quaternion (norm {norm:.6g})")
                vals[4:8] = [x / norm for x in q]
                rows.extend(vals)
                lines.append(n)
                if len(lines) > limits.MAX_FRAMES:
                    _fail(path, f"line {n}: more than {limits.MAX_FRAMES} poses (hops_graph.limits.MAX_FRAMES)")
    except CaptureError:
        raise
    except (OSError, UnicodeDecodeError, EOFError, zlib.error) as e:
        _text_error(path, e, "TUM trajectory")
    if not lines:
        _fail(path, "holds no poses")
    a = np.frombuffer(rows, dtype=np.float64).reshape(-1, 8)
    t = a[:, 0]
    keep = _drop_repeats(t, path, lambda k: (f"line {lines[k]}: ", {}))
    a = a[keep]
    _check_span(a[:, 0], path, "the trajectory")
    return a[:, 0].copy(), make_pose(Rotation.from_quat(a[:, 4:8]).as_matrix(), a[:, 1:4])


def _parses(x: str) -> bool:
    try:
        float(x)
        return True
    except ValueError:
        return False


_NPZ_KEYS = ("poses", "trans", "mocap_framerate", "mocap_frame_rate", "betas")


def _read_npz(path: Path, keys: Sequence[str]) -> dict[str, np.ndarray]:
    """The members ``keys`` (those present) of an ``.npz`` archive, each checked from its zip and
    ``.npy`` headers before it is decompressed (:func:`hops_graph.core.safe_io.load_npz`)."""
    return load_npz(path, keys)


@_robust("AMASS .npz")
def read_amass(path: str | Path, rate_hz: float | None = None) -> SmplMotion:
    """AMASS ``.npz``: ``poses`` (N,72) SMPL, or (N,66) / (N,156) SMPL-H / (N,165) SMPL-X whose
    first 22 joints are SMPL's (the two SMPL hand joints are then zero), ``trans`` (N,3) m,
    ``mocap_framerate`` (or ``mocap_frame_rate``) Hz unless ``rate_hz`` is given; ``betas`` kept."""
    path = Path(path)
    _require_file(path, "AMASS .npz")
    if rate_hz is not None:
        rate_hz = limits.check_rate(rate_hz, "--rate-hz")
    data = _read_npz(path, _NPZ_KEYS)
    for k in ("poses", "trans"):
        if k not in data:
            _fail(path, "required key is missing", key=k)
    p, tr = _smpl_arrays(path, data["poses"], data["trans"], "poses", "trans", allow_body_only=True)
    if rate_hz is None:
        key = "mocap_framerate" if "mocap_framerate" in data else "mocap_frame_rate"
        if key not in data:
            _fail(path, "required key is missing (or give the rate with --rate-hz)", key="mocap_framerate")
        r = np.asarray(data[key])
        if r.size != 1 or r.dtype.kind not in "fiu" or not np.isfinite(r).all():
            _fail(path, f"must be one frame rate in Hz, got {_show(r if r.size != 1 else r.reshape(-1)[0])}", key=key)
        rate_hz = float(r.reshape(-1)[0])
        if not limits.MIN_RATE_HZ <= rate_hz <= limits.MAX_RATE_HZ:
            _fail(path, f"frame rate {rate_hz:g} Hz is outside {limits.MIN_RATE_HZ:g} to {limits.MAX_RATE_HZ:g} Hz",
                  key=key)
    betas = data.get("betas")
    betas = np.asarray(betas, np.float64).reshape(-1) if betas is not None and betas.dtype.kind in "fiu" else None
    if betas is not None and not np.isfinite(betas).all():
        betas = None
    return SmplMotion(_frame_times(path, p.shape[0], rate_hz, "poses"), p, tr, betas)


def _read_csv_columns(path: Path, columns: Sequence[str] | Callable[[list[str]], list[str]],
                      what: str) -> tuple[np.ndarray, np.ndarray]:
    """Float columns (R, len(columns)) of a CSV with a header, and each row's line number (R,).
    ``columns`` may be a function of the header. A gzip file is decompressed as a bounded stream;
    rows are stored as packed doubles (8 bytes a value)."""
    _require_file(path, what)
    vals_all = array.array("d")
    line_nums = array.array("q")
    try:
        with _open_text(path) as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                _fail(path, "line 1: is empty, expected a CSV header")
            header = [h.strip() for h in header]
            cols = list(columns(header) if callable(columns) else columns)
            missing = [c for c in cols if c not in header]
            if missing:
                _fail(path, f"line 1: the header lacks column(s) {', '.join(missing)}", key=missing[0])
            idx = [header.index(c) for c in cols]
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
                    _fail(path, f"line {n}: column {header[j]} holds {_show(row[j])}, not a number", key=header[j])
                if not all(math.isfinite(v) for v in vals):
                    _fail(path, f"line {n}: holds NaN or infinite values")
                vals_all.extend(vals)
                line_nums.append(n)
                if len(vals_all) > limits.MAX_ARRAY_ELEMENTS:
                    limits.check_elements(len(vals_all), path)
    except CaptureError:
        raise
    except (OSError, EOFError, UnicodeDecodeError, csv.Error, zlib.error) as e:
        _text_error(path, e, what)
    if not line_nums:
        _fail(path, "holds no data rows")
    return (np.frombuffer(vals_all, dtype=np.float64).reshape(-1, len(cols)).copy(),
            np.frombuffer(line_nums, dtype=np.int64).copy())


def _aria_columns(header: list[str]) -> list[str]:
    frame = "odometry" if "tx_odometry_device" in header else "world"
    return ["tracking_timestamp_us"] + [f"{a}_{frame}_device" for a in ("tx", "ty", "tz", "qx", "qy", "qz", "qw")]


def _check_positions(path: Path, p: np.ndarray, lines: np.ndarray) -> None:
    far = np.abs(p).max(axis=1) > limits.MAX_POSITION_M
    if far.any():
        k = int(np.argmax(far))
        _fail(path, f"line {lines[k]}: position ({', '.join(f'{x:g}' for x in p[k])}) m is beyond "
                    f"+-{limits.MAX_POSITION_M:g} m (hops_graph.limits.MAX_POSITION_M)")


@_robust("Aria trajectory CSV")
def read_aria_trajectory(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Aria MPS ``closed_loop_trajectory.csv`` (``*_world_device``) or ``open_loop_trajectory.csv``
    (``*_odometry_device``) -> ``(t (K,) s from tracking_timestamp_us, T (K,4,4) device poses)``.
    Rows repeating the previous time stamp are dropped; times that go back are refused."""
    path = Path(path)
    a, lines = _read_csv_columns(path, _aria_columns, "Aria trajectory CSV")
    t = a[:, 0] * 1e-6
    far = np.abs(t) > limits.MAX_ABS_TIME_S
    if far.any():
        k = int(np.argmax(far))
        _fail(path, f"line {lines[k]}: time {t[k]:g} s is beyond +-{limits.MAX_ABS_TIME_S:g} s "
                    "(hops_graph.limits.MAX_ABS_TIME_S)", key="tracking_timestamp_us")
    keep = _drop_repeats(t, path, lambda k: (f"line {lines[k]}: ", {"key": "tracking_timestamp_us"}))
    a, t, lines = a[keep], t[keep], lines[keep]
    _check_positions(path, a[:, 1:4], lines)
    _check_span(t, path, "the trajectory")
    q = a[:, 4:8]
    norm = np.linalg.norm(q, axis=1)
    bad = np.abs(norm - 1.0) > QUAT_NORM_TOLERANCE
    if bad.any():
        k = int(np.argmax(bad))
        _fail(path, f"line {lines[k]}: quaternion [{', '.join(f'{x:g}' for x in q[k])}] is not a unit quaternion "
                    f"(norm {norm[k]:.6g})")
    return t, make_pose(Rotation.from_quat(q / norm[:, None]).as_matrix(), a[:, 1:4])


@_robust("Aria points CSV")
def read_aria_points(path: str | Path, max_dist_std_m: float | None = None) -> np.ndarray:
    """Aria MPS ``global_points.csv.gz`` (or ``semidense_points.csv.gz``) -> points (P,3) m in the
    world frame (``px_world py_world pz_world``). With ``max_dist_std_m`` only points whose
    ``dist_std`` (m) is at most that are kept."""
    path = Path(path)
    cols = ["px_world", "py_world", "pz_world"] + (["dist_std"] if max_dist_std_m is not None else [])
    a, lines = _read_csv_columns(path, cols, "Aria points CSV")
    _check_positions(path, a[:, :3], lines)
    if max_dist_std_m is not None:
        a = a[a[:, 3] <= max_dist_std_m]
        if not len(a):
            _fail(path, f"no point has dist_std <= {max_dist_std_m:g} m (--opt max_dist_std_m)", key="dist_std")
    return a[:, :3].copy()


@_robust("point cloud")
def read_points(path: str | Path, max_dist_std_m: float | None = None) -> np.ndarray:
    """A scene point cloud (P,3) m: Aria ``.csv``/``.csv.gz`` points, else a PLY/PCD/XYZ file
    read by :func:`hops_graph.core.capture.read_points_file` (a mesh contributes its vertices)."""
    path = Path(path)
    if path.name.lower().endswith(".csv") or path.name.lower().endswith(".csv.gz"):
        return read_aria_points(path, max_dist_std_m)
    _require_file(path, "point cloud")
    _file_size(path, MAX_TEXT_BYTES, "a point cloud (hops_graph.limits.MAX_DECOMPRESSED_BYTES)")
    try:
        pts = read_points_file(path)
    except CaptureError:
        raise
    except Exception as e:
        _fail(path, f"cannot be read as a point cloud: {_describe(e)}")
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or not np.isfinite(pts).all():
        _fail(path, "must hold finite 3D points")
    if len(pts) and np.abs(pts).max() > limits.MAX_POSITION_M:
        _fail(path, f"holds a point beyond +-{limits.MAX_POSITION_M:g} m (hops_graph.limits.MAX_POSITION_M)")
    return pts


@_robust("object model")
def read_model(path: str | Path) -> ObjectModel:
    """An object model (mesh or point cloud, m, object frame): trimesh for meshes, Open3D for
    ``.pcd``/``.xyz`` point files."""
    path = Path(path)
    _require_file(path, "object model")
    if path.suffix.lower() in (".pcd", ".xyz", ".pts", ".xyzn", ".xyzrgb"):
        return ObjectModel(read_points(path), None)
    _file_size(path, MAX_TEXT_BYTES, "an object model (hops_graph.limits.MAX_DECOMPRESSED_BYTES)")
    import trimesh

    try:
        geom = trimesh.load(path, process=False)
        if isinstance(geom, trimesh.Scene):
            geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
        v = np.asarray(getattr(geom, "vertices", np.zeros((0, 3))), np.float64)
        faces = getattr(geom, "faces", None)
        faces = np.asarray(faces, np.int64) if faces is not None and len(faces) else None
    except Exception as e:
        _fail(path, f"cannot be read as a mesh or point cloud: {_describe(e)}")
    if v.ndim != 2 or v.shape[0] == 0 or v.shape[1] != 3 or not np.isfinite(v).all():
        _fail(path, "must hold at least one finite vertex")
    if np.abs(v).max() > limits.MAX_POSITION_M:
        _fail(path, f"holds a vertex beyond +-{limits.MAX_POSITION_M:g} m (hops_graph.limits.MAX_POSITION_M)")
    return ObjectModel(v, faces)


@_robust("iReplica object JSON")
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
        _fail(path, f"must hold a JSON object with 'locations', got {_show(d)}")
    center = _position(d["center"], path, "center") if d.get("center") is not None else None
    hp = ha = None
    if d.get("hinge") is not None:
        h = d["hinge"]
        n = len(h) if isinstance(h, list) else None
        if n not in (3, 6):
            _fail(path, "must be 3 numbers (a point on the axis) or 6 (point and axis direction)", key="hinge")
        h = _numbers(h, n, path, "hinge", limits.MAX_POSITION_M, "m (hops_graph.limits.MAX_POSITION_M)")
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
        t[i] = _time(e["time"], path, f"locations[{i}].time")
        pos = _position(e["position"], path, f"locations[{i}].position")
        q = _unit_quat(_numbers(e["quaternion"], 4, path, f"locations[{i}].quaternion"), path,
                       {"key": f"locations[{i}].quaternion"})
        T[i] = make_pose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), pos)
    _check_increasing(t, path, lambda k: ("", {"key": f"locations[{k}].time"}))
    _check_span(t, path, "locations")
    return AnchorObject(center, hp, ha, t, T)


@_robust("iReplica motion JSON")
def read_ireplica_motion(path: str | Path) -> SmplMotion:
    """iReplica motion JSON: a list of ``{"time" s, "pose" (72 SMPL axis-angle, rad), "shape"
    (betas, optional), "translation" (3, m)}`` with strictly increasing times."""
    path = Path(path)
    d = _read_json(path, "iReplica motion JSON")
    if not isinstance(d, list) or not d:
        _fail(path, "must hold a non-empty JSON list of {time, pose, shape, translation}")
    n = len(d)
    if n > limits.MAX_FRAMES:
        _fail(path, f"holds {n} frames, more than the limit of {limits.MAX_FRAMES} (hops_graph.limits.MAX_FRAMES)")
    t, poses, trans = np.zeros(n), np.zeros((n, 72)), np.zeros((n, 3))
    shape = None
    for i, e in enumerate(d):
        if not isinstance(e, dict):
            _fail(path, "must be an object with time, pose and translation", key=f"[{i}]")
        for sub in ("time", "pose", "translation"):
            if sub not in e:
                _fail(path, "required key is missing", key=f"[{i}].{sub}")
        t[i] = _time(e["time"], path, f"[{i}].time")
        poses[i] = _numbers(e["pose"], 72, path, f"[{i}].pose")
        trans[i] = _numbers(e["translation"], 3, path, f"[{i}].translation")
        if i == 0 and e.get("shape") is not None:
            shape = _numbers(e["shape"], None, path, f"[{i}].shape")
    _check_increasing(t, path, lambda k: ("", {"key": f"[{k}].time"}))
    _check_span(t, path, "the motion")
    poses, trans = _smpl_arrays(path, poses, trans, "pose", "translation", allow_body_only=False)
    return SmplMotion(t, poses, trans, shape)


def read_body_file(path: str | Path, *, up: str | None = None, height_m: float = DEFAULT_HEIGHT_M,
                   rate_hz: float | None = None, scale: float | None = None,
                   roles: dict[str, str] | None = None) -> tuple[BodyStream, dict[str, str], str]:
    """A body motion from a ``.bvh``, AMASS ``.npz``, HPS pickle or iReplica motion ``.json``
    -> ``(body, roles, description)``. ``up`` defaults to the format's custom (BVH, HPS and
    iReplica y, AMASS z); ``rate_hz`` overrides the file's rate (HPS: default 30 Hz);
    ``scale`` is BVH metres per file unit (None: automatic); ``roles`` names BVH joints for
    roles (CLI ``--opt role.head=JOINT``)."""
    path = Path(path)
    ext = path.suffix.lower()
    if roles and ext != ".bvh":
        raise ConfigError(f"--opt role.{next(iter(roles))}: roles can be named for a BVH body only; "
                          f"{path.name} is put on the built-in SMPL skeleton")
    if ext == ".bvh":
        m = read_bvh(path, scale=scale, up=up or "y", roles=roles)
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
#: How each kind's clocks are related (recorded in meta.json as imported_from.clock_rule).
CLOCK_RULES: dict[str, str] = {
    "tum": "separate clocks: camera shifted so that its first sample is the body's first",
    "aria": "separate clocks: camera shifted so that its first sample is the body's first",
    "hps": "one clock: IMU and camera frame indices of the same recording, both from 0 s; nothing shifted",
    "ireplica": "one clock: body and object times of the same recording; nothing shifted",
    "bvh": "body only; nothing shifted",
    "amass": "body only; nothing shifted",
}
_SEPARATE_CLOCKS = ("tum", "aria")


def _subsample(t: np.ndarray, rate_hz: float, file: Path | None = None) -> np.ndarray:
    """Indices of the samples nearest to a ``rate_hz`` grid starting at ``t[0]`` (unique, sorted)."""
    n = int((t[-1] - t[0]) * rate_hz) + 2
    if n > limits.MAX_FRAMES:
        raise CaptureError(file or "camera", f"{t[-1] - t[0]:.6g} s at {rate_hz:g} Hz (--camera-rate-hz) would be "
                                             f"{n} frames, more than the limit of {limits.MAX_FRAMES} "
                                             "(hops_graph.limits.MAX_FRAMES)")
    grid = np.arange(t[0], t[-1] + 0.5 / rate_hz, 1.0 / rate_hz)
    i = np.clip(np.searchsorted(t, grid), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(grid), int)
    if len(t) > 1:
        i = np.where(np.abs(t[i - 1] - grid) <= np.abs(t[i] - grid), i - 1, i)
    return np.unique(i)


def _by_extension(sources: Sequence[Path], exts: Sequence[str]) -> list[Path]:
    return [s for s in sources if any(s.name.lower().endswith(e) for e in exts)]


def _body_option(kind: str, opts: dict, sources: Sequence[Path]):
    body = opts.get("body")
    if body is None:
        what = {"tum": "a TUM trajectory holds", "aria": "Aria MPS outputs hold"}[kind]
        raise CaptureError(sources[0] if sources else kind,
                           f"{what} no body motion: give the IMU motion with --body FILE (a .bvh, an "
                           "AMASS .npz, an HPS .pkl or an iReplica motion .json)")
    return read_body_file(body, up=opts.get("up"), height_m=opts.get("height_m", DEFAULT_HEIGHT_M),
                          rate_hz=opts.get("rate_hz"), scale=opts.get("scale"), roles=opts.get("roles"))


def _span(t: np.ndarray) -> float:
    return float(t[-1] - t[0]) if len(t) else 0.0


def import_capture(kind: str, sources: list[str | Path], out: str | Path, *, overwrite: bool = False,
                   **options: Any) -> ImportReport:
    """Assemble a capture folder at ``out`` from ``sources`` of format ``kind`` (:data:`KINDS`).

    Options (keyword arguments, checked before any file is read by :func:`check_options`;
    on the CLI the flag in brackets, else ``--opt KEY=VALUE``; unknown ones raise ConfigError):

    - ``name`` (all; ``--name``): sequence name in ``meta.json`` (default: the folder name of ``out``);
    - ``camera_time_offset_s`` (all): known ``t_body - t_camera`` on the sources' raw times, s,
      written to ``calib.json`` (minus the clock shift when the clocks are aligned);
    - ``rate_hz`` (``--rate-hz``): body rate, Hz (``hps`` default 30; ``amass`` overrides
      ``mocap_framerate``), within 1 Hz to 10 kHz;
    - ``camera_rate_hz`` (``--camera-rate-hz``): ``hps`` camera rate (default 30 Hz); ``aria``
      subsampling rate (default 30 Hz);
    - ``up`` (``--up``): the body source's world up axis, "y" or "z" (default: the format's
      custom: BVH, HPS, iReplica y; AMASS z);
    - ``scene_up`` (``hps``): up axis of the camera localizations' and scene's frame (default "z");
    - ``height_m``: body height of the built-in skeleton for SMPL sources, m, 0.5 to 2.5 (default 1.75);
    - ``body`` (``tum``, ``aria``, required; ``--body``): body motion file, ``.bvh`` or AMASS
      ``.npz`` (HPS ``.pkl`` and iReplica ``.json`` are read too); ``scale``: BVH metres per file
      unit; ``role.ROLE`` (BVH bodies): the joint for a role (``--opt role.head=Head``);
    - ``align_clocks`` (``tum``, ``aria``; default true): shift the camera stream so that its first
      sample is the body's first (see the module docstring, "Clocks");
    - ``max_dist_std_m`` (``aria``): keep only scene points with ``dist_std`` at most this, m;
    - ``model`` (``ireplica``, required with objects): object model file (mesh or points,
      ``--model FILE``) for every object, or a dict object name -> file (``--opt model.NAME=FILE``
      per object); ``object_name``: name of the object (default: the anchor file's stem; one file
      only); ``motion``: motion kind of an object without hinge (default "drag").

    ``sources`` are files (an ``aria`` source may be the MPS folder). An existing ``out`` is only
    replaced with ``overwrite=True`` (CLI ``--force``). Raises :class:`CaptureError` for malformed
    sources or an invalid result (nothing is written then). Returns an :class:`ImportReport`.
    """
    if kind not in KINDS:
        raise ConfigError(f"unknown import kind {_show(kind)}; choose one of {', '.join(KINDS)}")
    opts = check_options(kind, options)
    srcs = [Path(s) for s in sources]
    if not srcs:
        raise CaptureError(str(out), f"no source files given for import kind '{kind}'")
    out = Path(out)
    streams: dict[str, str] = {}
    missing: list[str] = []
    warnings: list[str] = []
    camera = empty_camera()
    scene: np.ndarray | None = None
    objects: dict[str, SceneObject] = {}
    height = opts.get("height_m", DEFAULT_HEIGHT_M)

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
            pk[0], up=opts.get("up", "y"), height_m=height, rate_hz=opts.get("rate_hz", HPS_RATE_HZ))
        W4 = _world4(opts.get("scene_up", "z"))
        if js:
            t, T, c = read_hps_camera(js[0], opts.get("camera_rate_hz", CAMERA_RATE_HZ))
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
            _fail(srcs[0], f"is not a {want} file (import kind '{kind}')")
        body, roles, streams["body"] = read_body_file(
            srcs[0], up=opts.get("up"), height_m=height, rate_hz=opts.get("rate_hz"), scale=opts.get("scale"),
            roles=opts.get("roles"))
    elif kind == "tum":
        if len(srcs) != 1:
            raise CaptureError(srcs[0], f"a tum import takes exactly one trajectory file, got {len(srcs)}")
        t, T = read_tum(srcs[0])
        body, roles, streams["body"] = _body_option(kind, opts, srcs)
        camera = CameraStream(t, T, np.ones(len(t)))
        streams["camera"] = f"TUM {srcs[0].name}: {len(t)} poses over {_span(t):.3g} s (confidence 1)"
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
        body, roles, streams["body"] = _body_option(kind, opts, srcs)
        traj = closed or opened
        if traj is not None:
            t, T = read_aria_trajectory(traj)
            rate = opts.get("camera_rate_hz", CAMERA_RATE_HZ)
            keep = _subsample(t, rate, traj)
            camera = CameraStream(t[keep], T[keep], np.ones(len(keep)))
            streams["camera"] = (f"Aria {traj.name}: {len(keep)} device poses of {len(t)} "
                                 f"(subsampled to {rate:g} Hz, confidence 1)")
            if traj is opened:
                log.warning("%s: no closed-loop trajectory; the open-loop (odometry) one drifts", traj)
        if pts is not None:
            scene = read_aria_points(pts, opts.get("max_dist_std_m"))
            streams["scene"] = f"Aria {pts.name}: {len(scene)} points"
    else:  # ireplica
        js = _by_extension(srcs, (".json",))
        if len(js) != len(srcs):
            _fail(next(s for s in srcs if s not in js), "is not an iReplica .json file")
        motion_files, object_files = [], []
        for s in js:
            data = _read_json(s, "iReplica JSON")
            (motion_files if isinstance(data, list) else object_files).append(s)
            del data
        if len(motion_files) != 1:
            raise CaptureError(srcs[0], "an iReplica import needs exactly one motion file (a JSON list "
                                        f"of {{time, pose, shape, translation}}), got {len(motion_files)}")
        body, roles, streams["body"] = read_body_file(motion_files[0], up=opts.get("up", "y"), height_m=height)
        objects = _ireplica_objects(object_files, opts, streams)
    if kind != "ireplica" or not objects:
        missing.append(NO_OBJECTS)
    if not len(camera.t):
        missing.append(NO_CAMERA)
    if scene is None:
        missing.append(NO_SCENE)
    missing.append(NO_CONTACTS)

    # clocks (module docstring, "Clocks")
    shift = 0.0
    b0, b1 = float(body.t[0]), float(body.t[-1])
    if kind in _SEPARATE_CLOCKS and len(camera.t):
        c0, c1 = float(camera.t[0]), float(camera.t[-1])
        if opts.get("align_clocks", True):
            shift = b0 - c0
            camera = CameraStream(camera.t + shift, camera.T_world_camera, camera.confidence)
            objects = {n: _shift_object(o, shift) for n, o in objects.items()}
            streams["clocks"] = (f"camera times shifted by {shift:+.10g} s so that its first sample ({c0:.10g} s) "
                                 f"is the body's first ({b0:.10g} s): the {kind} camera and the --body file have "
                                 "separate clocks (--opt align_clocks=false keeps the raw times)")
        else:
            streams["clocks"] = (f"raw times kept (--opt align_clocks=false): camera {c0:.10g} to {c1:.10g} s, "
                                 f"body {b0:.10g} to {b1:.10g} s")
            if c0 > b1 or c1 < b0:
                w = ("the camera and body clocks do not overlap: solvers cannot relate them unless "
                     "camera_time_offset (--opt camera_time_offset_s) says how; import without "
                     "--opt align_clocks=false to align them")
                log.warning("%s: %s", out, w)
                warnings.append(w)
    elif kind == "hps" and len(camera.t):
        streams["clocks"] = "body and camera share the HPS recording's clock (frame index / rate, both from 0 s): nothing shifted"
    elif kind == "ireplica" and objects:
        streams["clocks"] = "body and objects share the iReplica recording's clock: nothing shifted"
    if len(camera.t) > 1:
        db, dc = b1 - b0, _span(camera.t)
        if abs(db - dc) > DURATION_MISMATCH * max(db, dc):
            w = (f"the body lasts {db:.4g} s and the camera {dc:.4g} s, a difference of more than "
                 f"{DURATION_MISMATCH:.0%}: check that the body and camera sources are the same recording")
            log.warning("%s: %s", out, w)
            warnings.append(w)

    offset = opts.get("camera_time_offset_s")
    if offset is not None:
        offset = offset - shift
    extra = {"imported_from": {"kind": kind, "sources": [s.name for s in srcs],
                               "camera_clock_shift_s": shift, "clock_rule": CLOCK_RULES[kind]
                               if kind not in _SEPARATE_CLOCKS or opts.get("align_clocks", True)
                               else "separate clocks: raw times kept (align_clocks=false)"}}
    meta = Meta(opts.get("name") or out.name, dict(roles), extra=extra)
    cap = Capture(meta, body, camera, [], objects, scene, Calibration(camera_time_offset=offset))
    path = write_capture(cap, out, overwrite=overwrite)
    for m in missing:
        log.info("%s: %s", path, m)
    log.info("imported %s capture %s: %s", kind, path, "; ".join(streams.values()))
    return ImportReport(path, kind, streams, missing, warnings, shift)


def _shift_object(o: SceneObject, shift: float) -> SceneObject:
    loc = o.localizations
    if loc is None or not shift:
        return o
    import dataclasses

    return dataclasses.replace(o, localizations=ObjectLocalizations(loc.t + shift, loc.T_world_object,
                                                                    loc.confidence))


def _ireplica_objects(files: list[Path], opts: dict, streams: dict[str, str]) -> dict[str, SceneObject]:
    """Scene objects from iReplica anchor files (see :func:`read_ireplica_object`)."""
    if not files:
        return {}
    up = opts.get("up", "y")
    W4 = _world4(up)
    name_opt = opts.get("object_name")
    if name_opt is not None and len(files) > 1:
        raise ConfigError("--opt object_name names one object, but several anchor files were given "
                          "(each object is then named by its file's stem)")
    model_opt = opts.get("model")
    motion_opt = opts.get("motion", "drag")
    out: dict[str, SceneObject] = {}
    for f in files:
        a = read_ireplica_object(f)
        name = name_opt or f.stem
        if isinstance(model_opt, dict):
            model_path = model_opt.get(name)
        else:
            model_path = model_opt
        if model_path is None:
            raise CaptureError(f, f"object '{name}' needs a model: give --model FILE (a mesh or point cloud "
                                  f"in the object frame, m), or --opt model.{name}=FILE per object when there "
                                  "are several")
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

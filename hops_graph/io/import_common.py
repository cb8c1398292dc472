"""What the importers share (:mod:`hops_graph.io.importers`): the :class:`ImportReport`, the
defaults and tolerances, one-line messages, the :func:`_robust` reader decorator, bounded JSON and
file checks, and the physical range checks of numbers, positions, times and quaternions
(:mod:`hops_graph.limits`). Every check raises one :class:`~hops_graph.errors.CaptureError`
naming the file and the line or key."""
from __future__ import annotations

import csv
import functools
import logging
import math
import struct
import tokenize
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, NoReturn

import numpy as np

from .. import limits
from ..core.geometry import make_pose
from ..core.safe_io import read_json
from ..errors import CaptureError, ConfigError, HopsError, one_line
from .bvh import Y_UP_TO_Z_UP
from .safe_pickle import check_structure

#: One logger for every importer module (their messages read ``hops_graph.io.importers: ...``).
log = logging.getLogger("hops_graph.io.importers")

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
        text = repr(str(value))  # str(): numpy's np.str_ would show as np.str_('...')
    elif isinstance(value, (bytes, bytearray)):
        text = f"{len(value)} bytes"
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


_describe = one_line  # an unexpected exception's message on one line, at most 160 characters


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



def _parses(x: str) -> bool:
    try:
        float(x)
        return True
    except ValueError:
        return False


def _frame_times(file: Path, n: int, rate_hz: float, key: str | None = None) -> np.ndarray:
    """``k / rate_hz`` for k < n, refusing a duration beyond MAX_DURATION_S."""
    if n / rate_hz > limits.MAX_DURATION_S:
        _fail(file, f"{n} frames at {rate_hz:g} Hz last {n / rate_hz:.6g} s, more than the limit of "
                    f"{limits.MAX_DURATION_S:g} s (hops_graph.limits.MAX_DURATION_S)", key=key)
    return np.arange(n) / rate_hz



def _span(t: np.ndarray) -> float:
    return float(t[-1] - t[0]) if len(t) else 0.0

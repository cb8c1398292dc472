"""Validation helpers of the capture reader: arrays, times, positions, poses, confidences, names.

Each check raises :class:`~hops_graph.errors.CaptureError` naming the file, the key and the first
bad frame; every size and range is looked up in :mod:`hops_graph.limits` at call time.
"""
from __future__ import annotations

import unicodedata
from pathlib import Path

import numpy as np

from ... import limits
from ...errors import CaptureError

#: Slack (s) when comparing a contact interval with the body recording, and gt times with body times.
TIME_TOLERANCE = 1e-6

#: Largest allowed |R^T R - I| entry of a rotation block, and |last row - [0 0 0 1]| entry.
POSE_TOLERANCE = 1e-5
#: Characters that are not safe in a file name on some system (besides control characters).
UNSAFE_NAME_CHARS = '/\\:*?"<>|'


def _fail(file, message, key=None, frame=None):
    raise CaptureError(file, message, key=key, frame=frame)


def _first_bad(mask: np.ndarray) -> int:
    """Index along axis 0 of the first True entry of ``mask`` (any over trailing axes)."""
    m = mask.reshape(mask.shape[0], -1).any(axis=1) if mask.ndim > 1 else mask
    return int(np.argmax(m))



def _short(v, n: int = 60) -> str:
    """A repr of ``v`` for a message: numbers with :g, long reprs cut to ``n`` characters."""
    if isinstance(v, (float, np.floating)) and not isinstance(v, bool):
        return f"{float(v):g}"
    if isinstance(v, np.integer):
        return str(int(v))
    r = repr(v)
    return r if len(r) <= n else r[:n - 3] + "..."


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

"""Opening the files of a capture safely: inside the capture folder, regular files only, bounded.

:data:`_ROOT` is the capture folder being read; every file opened must resolve inside it.
"""
from __future__ import annotations

import contextvars
import os
import stat
from pathlib import Path

import numpy as np

from ... import limits
from ..safe_io import load_npz, npy_header, read_json
from .checks import _check_positions, _fail

#: The capture folder being read (set by :func:`read_capture`): every file it opens must resolve
#: inside it (a symlink leading outside the capture is refused).
_ROOT: contextvars.ContextVar[Path | None] = contextvars.ContextVar("hops_capture_root", default=None)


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

"""Bounded readers of the two container formats every input uses: ``.npz`` archives and JSON.

Shared by the capture reader (:mod:`hops_graph.core.capture`) and the importers
(:mod:`hops_graph.io.importers`); the callers check that the path is a regular file they may
read. Everything is checked against :mod:`hops_graph.limits` before it is allocated, and every
fault is one :class:`~hops_graph.errors.CaptureError` naming the file and the key.
"""
from __future__ import annotations

import json
import math
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .. import limits
from ..errors import CaptureError, one_line

#: Most members in one ``.npz`` archive (the format's largest has a few dozen).
MAX_NPZ_MEMBERS = 256


def _fail(file, message: str, key: str | None = None, frame: int | None = None) -> NoReturn:
    raise CaptureError(file, message, key=key, frame=frame)


_short = one_line


# ----------------------------------------------------------------------------- .npy / .npz
def npy_header(fp, member_size: int, file: Path, key: str | None, frame: int | None = None):
    """Read and check a ``.npy`` header from ``fp``: (shape, dtype, fortran order), refusing
    object arrays, more than ``limits.MAX_ARRAY_ELEMENTS`` elements and data larger than the
    ``member_size`` bytes the file or zip member holds, before anything is allocated."""
    try:
        version = np.lib.format.read_magic(fp)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(fp)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(fp)
        else:
            raise ValueError(f"unsupported .npy version {version[0]}.{version[1]}")
        offset = fp.tell()
    except Exception as e:  # noqa: BLE001 (bad magic, header text parsed by numpy with ast/tokenize)
        if key is not None and frame is None:
            _fail(file, f"member is not a .npy array (numpy.savez writes one per key): {_short(e)}", key=key)
        _fail(file, f"is not a readable .npy array: {_short(e)}", key=key, frame=frame)
    if dtype.hasobject:
        _fail(file, "holds an object array, which cannot be read without pickle (store numbers as "
                    "float/int arrays and text as numpy unicode)", key=key, frame=frame)
    n = math.prod(int(d) for d in shape)
    if n > limits.MAX_ARRAY_ELEMENTS:
        _fail(file, f"declares {n:.3g} elements (shape {tuple(int(d) for d in shape)}), more than the limit "
                    f"of {limits.MAX_ARRAY_ELEMENTS:.3g} (hops_graph.limits.MAX_ARRAY_ELEMENTS)", key=key,
              frame=frame)
    if offset + n * dtype.itemsize > member_size:
        _fail(file, f"is truncated: its header declares shape {tuple(int(d) for d in shape)} of {dtype} "
                    f"({n * dtype.itemsize} bytes) but only {max(0, member_size - offset)} bytes follow",
              key=key, frame=frame)
    return shape, dtype, fortran


def load_npz(path: Path, keys: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` archive (only ``keys``, those present, when given), without pickle.

    The zip's declared sizes and each member's ``.npy`` header are checked against
    :mod:`hops_graph.limits` before a member is decompressed: decompression bombs, members stored
    raw, object arrays and headers that declare more data than the member holds are refused."""
    path = Path(path)
    try:
        file_size = path.stat().st_size
        zf = zipfile.ZipFile(path)
    except OSError as e:
        _fail(path, f"cannot be read: {e.strerror or _short(e)}")
    except Exception:  # noqa: BLE001 (BadZipFile, truncated directory, bad offsets)
        _fail(path, "is not an .npz archive (a zip of .npy arrays, written by numpy.savez)")
    out: dict[str, np.ndarray] = {}
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_NPZ_MEMBERS:
            _fail(path, f"holds {len(infos)} members, more than the limit of {MAX_NPZ_MEMBERS} "
                        "(hops_graph.core.safe_io.MAX_NPZ_MEMBERS)")
        wanted = None if keys is None else set(keys)
        total = 0
        for info in infos:
            name = info.filename
            key = name[:-4] if name.endswith(".npy") else name
            if wanted is not None and key not in wanted:
                continue
            if key in out:
                _fail(path, "is stored twice in the archive", key=key)
            size, csize = int(info.file_size), int(info.compress_size)
            total += size
            if size > limits.MAX_DECOMPRESSED_BYTES or total > limits.MAX_DECOMPRESSED_BYTES:
                _fail(path, f"declares {max(size, total)} bytes once decompressed, more than the limit of "
                            f"{limits.MAX_DECOMPRESSED_BYTES} bytes (hops_graph.limits.MAX_DECOMPRESSED_BYTES)",
                      key=key)
            if size > limits.BOMB_RATIO_FROM_BYTES and size > limits.MAX_COMPRESSION_RATIO * max(csize, 1):
                _fail(path, f"decompresses {size / max(csize, 1):.0f}x ({csize} to {size} bytes), more than the "
                            f"limit of {limits.MAX_COMPRESSION_RATIO}x (hops_graph.limits.MAX_COMPRESSION_RATIO): "
                            "a decompression bomb, not numpy.savez output", key=key)
            if csize > file_size:
                _fail(path, f"is truncated: member of {csize} bytes in a file of {file_size} bytes", key=key)
            if info.is_dir() or not name.endswith(".npy"):
                _fail(path, f"member '{name[:60]}' is stored as raw bytes, not as a .npy array (write the "
                            "archive with numpy.savez)", key=key)
            try:
                with zf.open(info) as f:
                    npy_header(f, size, path, key)
                with zf.open(info) as f:
                    out[key] = np.lib.format.read_array(f, allow_pickle=False)
            except CaptureError:
                raise
            except Exception as e:  # noqa: BLE001 (CRC errors, truncated data, bad compression)
                _fail(path, f"is not a readable .npz file: {_short(e)}", key=key)
    return out


# ----------------------------------------------------------------------------- JSON
def depth_ok(data: Any, limit: int) -> bool:
    """True when ``data`` nests lists/dicts at most ``limit`` deep (iterative: no recursion)."""
    stack = [(data, 1)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, (dict, list)):
            if d > limit:
                return False
            stack.extend((x, d + 1) for x in (v.values() if isinstance(v, dict) else v))
    return True


def read_json(path: Path) -> Any:
    """A JSON file as Python data: at most ``limits.MAX_JSON_BYTES``, UTF-8, nested at most
    ``limits.MAX_NESTING_DEPTH`` deep (the caller has checked that ``path`` is a regular file)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            raw = f.read(limits.MAX_JSON_BYTES + 1)
    except OSError as e:
        _fail(path, f"cannot be read: {e.strerror or _short(e)}")
    if len(raw) > limits.MAX_JSON_BYTES:
        _fail(path, f"is more than the limit of {limits.MAX_JSON_BYTES} bytes for a JSON file "
                    "(hops_graph.limits.MAX_JSON_BYTES)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        _fail(path, f"is not UTF-8 text (byte {e.start}): not a JSON file")
    deep = (f"is nested deeper than {limits.MAX_NESTING_DEPTH} levels of lists/objects "
            "(hops_graph.limits.MAX_NESTING_DEPTH)")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        _fail(path, f"line {e.lineno}: is not valid JSON (column {e.colno}): {e.msg}")
    except RecursionError:
        _fail(path, deep)
    except MemoryError:
        _fail(path, "is too large to parse as JSON in memory")
    except ValueError as e:  # e.g. an integer of more than 4300 digits
        _fail(path, f"is not valid JSON: {_short(e)}")
    if not depth_ok(data, limits.MAX_NESTING_DEPTH):
        _fail(path, deep)
    return data

"""Bounded text input for the importers: gzip streams that stop at a decompression bomb,
size-checked text files, and a CSV column reader that names the line of a bad value."""
from __future__ import annotations

import array
import csv
import gzip
import io
import math
import zlib
from pathlib import Path
from typing import Callable, NoReturn, Sequence

import numpy as np

from .. import limits
from ..errors import CaptureError
from .import_common import MAX_TEXT_BYTES, _a, _describe, _fail, _file_size, _parses, _require_file, _show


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

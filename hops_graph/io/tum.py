"""TUM trajectory reader (:func:`read_tum`): ``timestamp tx ty tz qx qy qz qw`` lines."""
from __future__ import annotations

import array
import math
import zlib
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import limits
from ..core.geometry import make_pose
from ..errors import CaptureError
from .bounded_text import _open_text, _text_error
from .import_common import (QUAT_NORM_TOLERANCE, _check_span, _drop_repeats, _fail, _parses, _require_file,
                            _robust, _show)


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

"""Scene point clouds (:func:`read_points`) and object models (:func:`read_model`) given to an
import, bounded and range-checked."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import limits
from ..core.capture import ObjectModel, read_points_file
from ..core.capture.points import read_model_file
from ..errors import CaptureError
from .aria import read_aria_points
from .import_common import MAX_TEXT_BYTES, _describe, _fail, _file_size, _require_file, _robust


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
    """An object model (mesh or point cloud, m, object frame): Open3D for ``.pcd``/``.xyz`` point
    files (:func:`read_points`), else the capture format's model reader
    :func:`hops_graph.core.capture.points.read_model_file` (trimesh) in any format trimesh reads."""
    path = Path(path)
    _require_file(path, "object model")
    if path.suffix.lower() in (".pcd", ".xyz", ".pts", ".xyzn", ".xyzrgb"):
        return ObjectModel(read_points(path), None)
    _file_size(path, MAX_TEXT_BYTES, "an object model (hops_graph.limits.MAX_DECOMPRESSED_BYTES)")
    return read_model_file(path, suffixes=None)


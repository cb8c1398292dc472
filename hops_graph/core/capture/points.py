"""Point clouds and object models: PLY header checks, model and point-cloud reading and writing."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ... import limits
from .checks import _check_positions, _fail, _short
from .files import _check_file
from .model import ObjectModel

#: Longest ``.ply`` header read before the data starts, bytes.
MAX_PLY_HEADER_BYTES = 64 * 1024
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


def read_model_file(path: Path, suffixes: tuple[str, ...] | None = MODEL_SUFFIXES) -> ObjectModel:
    """An object model (mesh or point cloud, m, object frame) read by trimesh: the one model reader,
    for a capture's ``model`` file and for the importers (:func:`hops_graph.io.points.read_model`).

    The file must exist, be a regular file (inside the capture being read, if any), have one of
    ``suffixes`` (None: any format trimesh reads) and a sane PLY header; it must hold at least one
    finite vertex within ``limits.MAX_POSITION_M`` and faces, if any, must be triangles indexing
    the vertices. Raises :class:`~hops_graph.errors.CaptureError` naming the file otherwise.
    """
    path = Path(path)
    if not os.path.lexists(path):
        _fail(path, "object model file is missing")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        _fail(path, f"model file must be one of {', '.join(suffixes)}, got '{path.suffix or path.name}'")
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


_read_model = read_model_file  # the capture parser's name (core/capture/parse.py)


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

"""BVH writer: a :class:`~hops_graph.core.capture.BodyStream` as a Biovision Hierarchy file.

:func:`write_bvh` is the inverse of :func:`hops_graph.io.bvh.read_bvh` (read the file back with
``read_bvh(path, scale=1 / scale, up=up)`` to get the same motion). The file opens in Blender
(its BVH importer expects y up, the default here) and in game engines.

Conventions of the written file:

- **Hierarchy.** ``ROOT`` / ``JOINT`` blocks in depth-first order (children in joint-index
  order). This is our joint order whenever it already is depth-first; otherwise the joints are
  reordered in the file (joint names are kept, so match joints by name). Every leaf joint gets
  an ``End Site`` (see :func:`_end_site_offset`).
- **Offsets.** ``OFFSET`` lines are the bone offsets in file units (``scale`` file units per
  metre). The root's ``OFFSET`` is ``0 0 0``; its position is entirely in the position channels.
- **Channels.** The root has 6 channels ``Xposition Yposition Zposition Zrotation Xrotation
  Yrotation``; every other joint has 3, ``Zrotation Xrotation Yrotation``. The rotation
  channels are intrinsic Euler angles in degrees in the listed order: ``R = Rz(a) @ Rx(b) @
  Ry(c)`` (scipy's ``Rotation.from_euler("ZXY", [a, b, c], degrees=True)``), with ``b`` in
  [-90, 90] degrees and ``a``, ``c`` in (-180, 180].
- **Axes.** ``up="y"`` writes y-up files: a vector ``v`` of our z-up world becomes ``C.T @ v``
  and a rotation ``R`` becomes ``C.T @ R @ C``, with ``C`` = :data:`hops_graph.io.bvh.Y_UP_TO_Z_UP`
  (the exact inverse of the reader's conversion). ``up="z"`` keeps our axes.
- **Time.** ``Frame Time`` is the median of ``diff(t)`` (s); BVH frames are evenly spaced, so
  uneven body times are logged as a warning.
- **Numbers** are written as Python's shortest round-trip ``repr`` of the float64 values, so
  reading the file back gives the very same numbers.
"""
from __future__ import annotations

import logging
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from .bvh import Y_UP_TO_Z_UP
from ..core.capture import BodyStream
from ..errors import ConfigError
from ..core.geometry import rotvec_to_matrix

log = logging.getLogger(__name__)

#: Channel order of the root (positions first, then rotations).
ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
#: Channel order of every other joint.
JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")
#: Frame time (s) used when the stream has a single frame.
SINGLE_FRAME_TIME = 1.0 / 30.0
#: End Site length (m) of a leaf joint whose own offset is zero.
DEFAULT_END_SITE_M = 0.1


def euler_zxy(R: np.ndarray) -> np.ndarray:
    """Intrinsic Z-X-Y Euler angles (..., 3) rad of rotations (..., 3, 3): ``R = Rz(a) Rx(b) Ry(c)``.

    Unlike scipy's ``as_euler``, this stays exact (to float64 rounding of the recomposed matrix)
    right up to and at the gimbal lock ``b = +-90 deg``: ``b`` comes from the matrix, ``a`` from
    its second column, and ``c`` from the residual ``Rx(b).T Rz(a).T R``, so whatever error
    ``a`` carries near the lock is absorbed by ``c``.
    """
    R = np.asarray(R, dtype=np.float64)
    # R = Rz(a) Rx(b) Ry(c): column 1 is (-sa cb, ca cb, sb), row 2 is (-cb sc, sb, cb cc).
    b = np.arctan2(R[..., 2, 1], np.hypot(R[..., 0, 1], R[..., 1, 1]))
    a = np.arctan2(-R[..., 0, 1], R[..., 1, 1])
    ca, sa = np.cos(a), np.sin(a)
    # The residual M = Rx(b).T @ Rz(a).T @ R is Ry(c): M[0,0] = cos c, M[0,2] = sin c.
    # Row 0 of Rx(b).T @ Rz(a).T is (ca, sa, 0).
    m00 = ca * R[..., 0, 0] + sa * R[..., 1, 0]
    m02 = ca * R[..., 0, 2] + sa * R[..., 1, 2]
    c = np.arctan2(m02, m00)
    return np.stack([a, b, c], axis=-1)


def _depth_first(parents: np.ndarray) -> list[int]:
    """Joint indices in depth-first order from the root, children in index order."""
    children: dict[int, list[int]] = {}
    for j, p in enumerate(parents):
        children.setdefault(int(p), []).append(j)
    order: list[int] = []
    stack = [0]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children.get(j, [])))
    return order


def _end_site_offset(offset_file: np.ndarray, up_axis: int, scale: float) -> np.ndarray:
    """End Site of a leaf joint (file units): half the leaf's own bone offset, continuing the bone
    in its direction, or :data:`DEFAULT_END_SITE_M` along the up axis if that offset is zero."""
    if np.linalg.norm(offset_file) > 0:
        return 0.5 * offset_file
    e = np.zeros(3)
    e[up_axis] = DEFAULT_END_SITE_M * scale
    return e


def _safe_names(names: tuple[str, ...]) -> list[str]:
    """Joint names as BVH tokens: whitespace and braces become ``_`` (logged), kept unique."""
    out: list[str] = []
    for n in names:
        s = re.sub(r"[\s{}]", "_", n) or "joint"
        if s != n:
            log.warning("joint name %r is written as %r (BVH names cannot hold spaces or braces)", n, s)
        base, k = s, 1
        while s in out:
            k += 1
            s = f"{base}_{k}"
        out.append(s)
    return out


def _fmt(v) -> str:
    """Numbers as their shortest round-trip text, space-separated."""
    return " ".join(repr(float(x)) for x in v)


def write_bvh(path: str | Path, body: BodyStream, up: str = "y", scale: float = 1.0,
              frame_time: float | None = None) -> Path:
    """Write ``body`` (metres, radians, our z-up world) as the BVH file ``path``; returns it.

    ``up``: ``"y"`` (default, Blender's convention; converted by the inverse of
    :data:`~hops_graph.io.bvh.Y_UP_TO_Z_UP`) or ``"z"`` (our axes kept). ``scale``: file units per
    metre (1 for metres, 100 for centimetres). ``frame_time``: seconds per frame; None takes the
    median of ``diff(body.t)``. The file is written to a temporary name in the same folder and
    renamed, so a failure leaves no partial file. See the module docstring for the layout.
    Raises :class:`~hops_graph.errors.ConfigError` on a bad ``up``, ``scale`` or ``frame_time``.
    """
    path = Path(path)
    up = up.lower() if isinstance(up, str) else up
    if up not in ("y", "z"):
        raise ConfigError(f"BVH up axis must be 'y' or 'z', got {up!r}")
    if not (isinstance(scale, (int, float, np.floating)) and np.isfinite(scale) and scale > 0):
        raise ConfigError(f"BVH scale must be a positive number of file units per metre, got {scale!r}")
    N, J = body.n_frames, body.n_joints
    if N == 0:
        raise ConfigError("cannot write a BVH of a body stream without frames")
    frame_time = _frame_time(np.asarray(body.t, dtype=np.float64), frame_time, path)

    # Our z-up quantities in file axes: v_file = C.T v, R_file = C.T R C (C = I for up="z").
    C = Y_UP_TO_Z_UP if up == "y" else np.eye(3)
    up_axis = 1 if up == "y" else 2
    offsets = np.asarray(body.offsets, np.float64) @ C * scale  # rows: (C.T @ o).T = o.T @ C
    root = np.asarray(body.root_translation, np.float64) @ C * scale
    R = C.T @ rotvec_to_matrix(body.local_rotvec) @ C  # (N,J,3,3)
    angles = np.degrees(euler_zxy(R))  # (N,J,3) in channel order Z, X, Y

    parents = np.asarray(body.parents)
    order = _depth_first(parents)
    lines = _hierarchy_lines(parents, order, _safe_names(tuple(body.joint_names)), offsets, up_axis, scale)
    lines.append("MOTION")
    lines.append(f"Frames: {N}")
    lines.append(f"Frame Time: {float(frame_time)!r}")
    cols = np.concatenate([root[:, None, :], angles[:, order, :]], axis=1).reshape(N, -1)
    lines.extend(" ".join(map(repr, r)) for r in cols.tolist())
    _write_atomic(path, "\n".join(lines) + "\n")
    log.debug("wrote %s: %d joints, %d frames at %.4g s, up %s, %g units/m", path, J, N,
              frame_time, up, scale)
    return path


def _frame_time(t: np.ndarray, frame_time: float | None, path: Path) -> float:
    """``frame_time``, or the median of ``diff(t)`` (:data:`SINGLE_FRAME_TIME` for one frame),
    with a warning when the frames are not evenly spaced (within 1 %). Raises ConfigError when
    it is not a positive number of seconds."""
    if frame_time is None:
        if len(t) > 1:
            dt = np.diff(t)
            frame_time = float(np.median(dt))
            if np.abs(dt - frame_time).max() > 0.01 * frame_time:
                log.warning("%s: body frames are not evenly spaced (diff(t) %.6g..%.6g s); the BVH "
                            "uses the median frame time %.6g s", path, dt.min(), dt.max(), frame_time)
        else:
            frame_time = SINGLE_FRAME_TIME
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise ConfigError(f"BVH frame time must be a positive number of seconds, got {frame_time!r}")
    return frame_time


def _hierarchy_lines(parents: np.ndarray, order: list[int], names: list[str], offsets: np.ndarray,
                     up_axis: int, scale: float) -> list[str]:
    """The ``HIERARCHY`` block's lines: the joints in depth-first ``order`` with their offsets
    (file units) and channels, an End Site under every leaf."""
    J = len(parents)
    has_child = np.zeros(J, dtype=bool)
    has_child[parents[parents >= 0]] = True
    lines = ["HIERARCHY"]
    depth = {0: 0}
    open_depths: list[int] = []  # depths of joints whose block is still open, innermost last
    for j in order:
        d = 0 if j == 0 else depth[int(parents[j])] + 1
        depth[j] = d
        while open_depths and open_depths[-1] >= d:
            lines.append("  " * open_depths.pop() + "}")
        ind = "  " * d
        if j == 0:
            lines.append(f"ROOT {names[j]}")
            lines.append("{")
            lines.append(f"{ind}  OFFSET 0 0 0")
            lines.append(f"{ind}  CHANNELS 6 {' '.join(ROOT_CHANNELS)}")
        else:
            lines.append(f"{ind}JOINT {names[j]}")
            lines.append(f"{ind}{{")
            lines.append(f"{ind}  OFFSET {_fmt(offsets[j])}")
            lines.append(f"{ind}  CHANNELS 3 {' '.join(JOINT_CHANNELS)}")
        if not has_child[j]:
            end = _end_site_offset(offsets[j] if j else np.zeros(3), up_axis, scale)
            lines.append(f"{ind}  End Site")
            lines.append(f"{ind}  {{")
            lines.append(f"{ind}    OFFSET {_fmt(end)}")
            lines.append(f"{ind}  }}")
        open_depths.append(d)
    while open_depths:
        lines.append("  " * open_depths.pop() + "}")
    return lines


def _write_atomic(path: Path, text: str) -> None:
    """``text`` to ``path`` through a temporary file in the same folder, renamed into place (a
    failure leaves no partial file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise

"""BVH reader: a Biovision Hierarchy file as the format's body stream (``body.npz`` keys).

:func:`read_bvh` parses the ``HIERARCHY`` (``ROOT`` / ``JOINT`` / ``End Site``, ``OFFSET``,
``CHANNELS`` in any order and count) and the ``MOTION`` block (``Frames``, ``Frame Time``, one
line of numbers per frame) and returns a :class:`BvhMotion` whose ``body`` is a
:class:`~hops_graph.core.capture.BodyStream` in the format's conventions (metres, seconds, radians,
z up). Every fault raises :class:`~hops_graph.errors.CaptureError` naming the file and the line.

Conventions:

- **Joints.** ``ROOT`` and ``JOINT`` entries in depth-first (file) order, so ``parents[j] < j``;
  ``End Site`` entries are not joints. Offsets are the ``OFFSET`` lines; the root's offset is
  folded into ``root_translation`` (the format's root offset is zero).
- **Rotations.** A joint's rotation channels, in the order they are listed, are intrinsic
  rotations in degrees: ``R = R_c1(a1) @ R_c2(a2) @ R_c3(a3)`` (``Zrotation Yrotation Xrotation``
  is scipy's ``from_euler("ZYX", ...)``). Any number of rotation channels is accepted.
- **Positions.** The root's position channels (any order, any subset) give the root position in
  the parent (world) frame, added to the root's ``OFFSET``. Position channels of other joints
  are parsed but their variation is ignored (the format has fixed bone offsets): a warning is
  logged and the joint's ``OFFSET`` is used.
- **Axes.** ``up="y"`` (the BVH custom) maps a file vector ``(x, y, z)`` to ``(z, x, y)`` in
  ours, by the proper rotation :data:`Y_UP_TO_Z_UP`: offsets and translations become ``C @ v``
  and every local rotation ``C @ R @ C.T``. A body that faces +z in the file then faces +x, as
  the default skeleton does. ``up="z"`` keeps the file's axes.
- **Units.** See :func:`choose_scale`. An explicit ``scale`` (metres per file unit) overrides.
- **Time.** ``t = arange(N) * frame_time``.
- **Roles.** See :func:`find_roles`.

The text is parsed by :mod:`.bvh_parse`; the roles are guessed by :mod:`.bvh_roles`.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.capture import BodyStream
from ..core.kinematics import forward_kinematics_matrices
from ..errors import CaptureError, ConfigError
from .bvh_parse import BvhHierarchy, BvhJoint, locate_motion, parse_frames, parse_hierarchy, split_lines
from .bvh_roles import find_roles

log = logging.getLogger(__name__)

#: The proper rotation taking y-up file axes to the format's z-up axes: ours = C @ bvh, i.e.
#: ours_x = bvh_z, ours_y = bvh_x, ours_z = bvh_y.
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0],
                         [1.0, 0.0, 0.0],
                         [0.0, 1.0, 0.0]])

#: Candidate units, metres per file unit: metre, centimetre, inch, and the CMU database's unit.
SCALE_CANDIDATES: dict[str, float] = {"m": 1.0, "cm": 0.01, "inch": 0.0254, "cmu": 0.0564}
#: Plausible body height range (m) used by the automatic unit choice, and its preferred value.
PLAUSIBLE_HEIGHT = (1.2, 2.2)
TYPICAL_HEIGHT = 1.7
#: Stature as a multiple of the vertical extent of the skeleton (the head allowance). Without
#: End Sites the extent runs from the lowest joint (toe or ankle, 0.0-0.04 H) to the top joint
#: (the head joint, 0.80-0.90 H depending on the rig); with End Sites it includes them (the
#: head's End Site sits between the head joint and the crown).
HEAD_ALLOWANCE = 1.12
HEAD_ALLOWANCE_WITH_END_SITES = 1.06

_AXES = "XYZ"
#: Largest BVH file read, bytes (an hour of a 60-joint clip at 120 Hz is about 600 MB).
MAX_BVH_BYTES = 1024**3


@dataclass
class BvhMotion:
    """A BVH clip read into the format's conventions.

    ``body``: the motion as a body stream (m, s, rad, z up); ``roles``: joint name for each of
    ``root``, ``head``, ``left_hand``, ``right_hand``; ``frame_time``: s per frame, as in the
    file; ``source``: the file read; ``scale``: metres per file unit that was applied.
    """

    body: BodyStream
    roles: dict[str, str]
    frame_time: float
    source: Path
    scale: float



# ----------------------------------------------------------------------------- motion
def _local_rotations(joints: list[BvhJoint], values: np.ndarray) -> np.ndarray:
    """Local rotation matrices (N,J,3,3) in file axes from the rotation channels."""
    N, J = values.shape[0], len(joints)
    R = np.broadcast_to(np.eye(3), (N, J, 3, 3)).copy()
    for j, joint in enumerate(joints):
        rot = [(axis, col) for kind, axis, col in joint.channels if kind == "rot"]
        if not rot:
            continue
        seq = "".join(_AXES[a] for a, _ in rot)
        angles = values[:, [c for _, c in rot]]
        if len(seq) <= 3 and all(seq[i] != seq[i + 1] for i in range(len(seq) - 1)):
            R[:, j] = Rotation.from_euler(seq, angles, degrees=True).as_matrix()
        else:  # more than 3 channels, or the same axis twice in a row: compose one by one
            acc = Rotation.identity(N)
            for k, axis in enumerate(seq):
                acc = acc * Rotation.from_euler(axis, angles[:, k], degrees=True)
            R[:, j] = acc.as_matrix()
    return R


def _root_position(joint: BvhJoint, values: np.ndarray) -> np.ndarray:
    pos = np.broadcast_to(joint.offset, (values.shape[0], 3)).copy()
    for kind, axis, col in joint.channels:
        if kind == "pos":
            pos[:, axis] += values[:, col]
    return pos


def _vertical_extent(points: np.ndarray, up_axis: int) -> np.ndarray:
    """Max minus min of the up coordinate over the points (..., P, 3) -> (...)."""
    z = points[..., up_axis]
    return z.max(axis=-1) - z.min(axis=-1)


def choose_scale(heights_units: list[float], path: Path | str = "") -> float:
    """Metres per file unit chosen among :data:`SCALE_CANDIDATES` from body-height estimates.

    The rule: take the estimates in order (rest pose first, then the median standing height
    over the frames); for the first estimate for which some candidate gives a height inside
    :data:`PLAUSIBLE_HEIGHT` (1.2-2.2 m), return the candidate inside the range closest (in
    ratio) to :data:`TYPICAL_HEIGHT`. If no estimate works, return the candidate whose height
    is closest in ratio to :data:`TYPICAL_HEIGHT` and log a warning.
    """
    lo, hi = PLAUSIBLE_HEIGHT
    good = [h for h in heights_units if np.isfinite(h) and h > 0]
    if not good:
        log.warning("%s: the skeleton has no vertical extent; assuming metres", path)
        return 1.0
    for h in good:
        inside = [s for s in SCALE_CANDIDATES.values() if lo <= h * s <= hi]
        if inside:
            return min(inside, key=lambda s: abs(np.log(h * s / TYPICAL_HEIGHT)))
    h = good[0]
    s = min(SCALE_CANDIDATES.values(), key=lambda s: abs(np.log(h * s / TYPICAL_HEIGHT)))
    log.warning("%s: no unit makes the body height plausible (%s-%s m); using %g m per unit "
                "(height %.2f m); give the unit with --opt scale=METRES_PER_UNIT", path, lo, hi, s, h * s)
    return s


def _height_estimates(h: BvhHierarchy, R_local: np.ndarray, root_pos: np.ndarray,
                      up_axis: int) -> list[float]:
    """Body height estimates in file units: rest pose, then the median over the frames."""
    parents = np.array([j.parent for j in h.joints])
    offsets = np.array([j.offset for j in h.joints])
    offsets[0] = 0.0
    allowance = HEAD_ALLOWANCE_WITH_END_SITES if h.end_sites else HEAD_ALLOWANCE

    def with_end_sites(x, Rw):
        if not h.end_sites:
            return x
        ends = [x[..., p, :] + np.einsum("...ij,j->...i", Rw[..., p, :, :], off)
                for p, off in h.end_sites]
        return np.concatenate([x, np.stack(ends, axis=-2)], axis=-2)

    J = len(h.joints)
    x0, R0 = forward_kinematics_matrices(parents, offsets, np.broadcast_to(np.eye(3), (J, 3, 3)),
                                         np.zeros(3))
    estimates = [float(_vertical_extent(with_end_sites(x0, R0), up_axis)) * allowance]
    step = max(1, R_local.shape[0] // 200)  # a subsample is enough for a median
    x, Rw = forward_kinematics_matrices(parents, offsets, R_local[::step], root_pos[::step])
    estimates.append(float(np.median(_vertical_extent(with_end_sites(x, Rw), up_axis))) * allowance)
    return estimates


# ----------------------------------------------------------------------------- reader
def read_bvh(path: str | Path, scale: float | None = None, up: str = "y",
             roles: dict[str, str] | None = None) -> BvhMotion:
    """Read a BVH file as a body stream in metres, seconds, radians, z up.

    ``scale``: metres per file unit; None chooses it automatically (:func:`choose_scale`).
    ``up``: the file's up axis, ``"y"`` (converted to z up by :data:`Y_UP_TO_Z_UP`) or ``"z"``
    (kept). ``roles``: optional joint names overriding the role guess (:func:`find_roles`).
    Raises :class:`CaptureError` naming the file and line on any fault.
    """
    path = Path(path)
    up = up.lower() if isinstance(up, str) else up
    if up not in ("y", "z"):
        raise ConfigError(f"--up: expected y or z, got {str(up)[:40]!r}")
    if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float, np.number))
                              or not (np.isfinite(scale) and scale > 0)):
        raise ConfigError(f"--opt scale: expected a positive number of metres per file unit, got "
                          f"{str(scale)[:40]!r}")
    if not path.is_file():
        raise CaptureError(path, "no such BVH file" if not path.exists() else
                           "is not a file but a folder" if path.is_dir() else "is not a regular file")
    try:
        size = path.stat().st_size
        if size > MAX_BVH_BYTES:
            raise CaptureError(path, f"is {size / 1024**2:.4g} MiB, more than the limit of "
                                     f"{MAX_BVH_BYTES / 1024**2:g} MiB for a BVH file (hops_graph.io.bvh.MAX_BVH_BYTES)")
        raw = path.read_bytes()
    except OSError as e:
        raise CaptureError(path, f"cannot be read: {e.strerror or e}") from None
    try:
        return _read_bvh_text(path, raw, scale, up, roles)
    except (CaptureError, ConfigError):
        raise
    except MemoryError:
        raise CaptureError(path, "is too large to read as a BVH file in memory") from None
    except (ValueError, TypeError, IndexError, KeyError, OverflowError, ArithmeticError, RecursionError,
            np.linalg.LinAlgError) as e:  # anything a malformed file could still trigger
        msg = " ".join(str(e).split())[:160] or type(e).__name__
        raise CaptureError(path, f"is not a readable BVH file: {msg}") from None


def _read_bvh_text(path: Path, raw: bytes, scale: float | None, up: str,
                   roles: dict[str, str] | None) -> BvhMotion:
    text = raw.decode("utf-8", errors="replace")
    lines = split_lines(text)

    motion_k, n, dt, first, frames_line = locate_motion(lines, path)
    h = parse_hierarchy(lines[:motion_k], path, motion_k + 1)
    if h.n_channels == 0:
        raise CaptureError(path, f"line {h.joints[0].line}: the HIERARCHY declares no CHANNELS, "
                                 "so there is no motion to read")
    values = parse_frames(lines, first, n, h.n_channels, path, frames_line)

    joints = h.joints
    moving = [j.name for j in joints[1:] if any(k == "pos" for k, _, _ in j.channels)]
    if moving:
        log.warning("%s: position channels of %d non-root joint(s) (%s) are ignored: the format "
                    "has fixed bone offsets, the OFFSET lines are used", path, len(moving),
                    ", ".join(moving[:5]) + (", ..." if len(moving) > 5 else ""))

    R_local = _local_rotations(joints, values)
    root_pos = _root_position(joints[0], values)
    up_axis = 1 if up == "y" else 2
    if scale is None:
        scale = choose_scale(_height_estimates(h, R_local, root_pos, up_axis), path)
        log.info("%s: %g m per file unit chosen automatically", path, scale)
    scale = float(scale)

    offsets = np.array([j.offset for j in joints]) * scale
    offsets[0] = 0.0
    root_pos = root_pos * scale
    if up == "y":
        C = Y_UP_TO_Z_UP
        offsets = offsets @ C.T
        root_pos = root_pos @ C.T
        R_local = C @ R_local @ C.T
    N, J = R_local.shape[:2]
    rotvec = Rotation.from_matrix(R_local.reshape(-1, 3, 3)).as_rotvec().reshape(N, J, 3)

    names = tuple(j.name for j in joints)
    parents = np.array([j.parent for j in joints], dtype=np.int64)
    body = BodyStream(t=np.arange(N) * dt, joint_names=names, parents=parents, offsets=offsets,
                      local_rotvec=rotvec, root_translation=root_pos)
    picked = find_roles(names, parents, path, roles)
    log.debug("read %s: %d joints, %d frames at %.4g s, scale %g m/unit, roles %s",
              path, J, N, dt, scale, picked)
    return BvhMotion(body=body, roles=picked, frame_time=dt, source=path, scale=scale)


"""SMPL motions (HPS, AMASS, iReplica): the :class:`SmplMotion` the readers return, the checks of
their pose and translation arrays, and :func:`smpl_to_body`, which puts them on the built-in
skeleton (axes: :mod:`hops_graph.io.importers`)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from .. import limits
from ..core.capture import BodyStream
from ..core.skeleton import default_skeleton
from .import_common import DEFAULT_HEIGHT_M, SMPL_TO_OURS, _fail, _show, _world

#: Largest magnitude of an SMPL axis-angle rotation vector, rad (real ones are below 2 pi; a few
#: turns of slack for unwrapped angles).
MAX_ROTVEC_RAD = 1e3


@dataclass
class SmplMotion:
    """An SMPL motion: ``t`` (N,) s, ``poses`` (N,72) axis-angle rad (24 joints in SMPL's order,
    SMPL axes), ``trans`` (N,3) m in the source world, ``shape`` (betas) or None."""

    t: np.ndarray
    poses: np.ndarray
    trans: np.ndarray
    shape: np.ndarray | None = None



def smpl_to_body(motion: SmplMotion, up: str = "y", height_m: float = DEFAULT_HEIGHT_M) -> BodyStream:
    """Put an SMPL motion on the built-in skeleton (see the module docstring for the axes).

    ``up``: the source world's up axis, "y" (HPS, iReplica) or "z" (AMASS); ``height_m``: body
    height of the built-in skeleton, m. Local rotations become ``B R B^T``, the root's
    ``W R B^T`` and the translation ``W trans`` (``B`` = :data:`SMPL_TO_OURS`, ``W`` the world
    conversion).
    """
    W = _world(up)
    B = SMPL_TO_OURS
    skel = default_skeleton(height_m)
    n = motion.poses.shape[0]
    R = Rotation.from_rotvec(motion.poses.reshape(-1, 3)).as_matrix().reshape(n, 24, 3, 3)
    out = np.einsum("ik,njkl,ml->njim", B, R, B)          # B R B^T, per frame and joint
    out[:, 0] = np.einsum("ik,nkl,ml->nim", W, R[:, 0], B)  # root: W R B^T
    rv = Rotation.from_matrix(out.reshape(-1, 3, 3)).as_rotvec().reshape(n, 24, 3)
    tr = motion.trans @ W.T
    return BodyStream(np.asarray(motion.t, np.float64), skel.joint_names, skel.parents.copy(),
                      skel.offsets.copy(), rv, tr)


def _as_float_array(file: Path, value: Any, key: str) -> np.ndarray:
    """``value`` as a float64 array; refuses complex, object, text and ragged data naming the key."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "fiu":
            what = {"c": "complex", "O": "object", "U": "text", "S": "bytes", "b": "boolean"}.get(
                value.dtype.kind, str(value.dtype))
            _fail(file, f"must be a real numeric array, got a {what} array", key=key)
        return value.astype(np.float64, copy=False)
    if not isinstance(value, (list, tuple)):
        _fail(file, f"must be a numeric array, got {_show(value)}", key=key)
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        _fail(file, "must be a numeric array (a list of equally long lists of real numbers)", key=key)
    return a


def _smpl_arrays(file: Path, poses: Any, trans: Any, pose_key: str, trans_key: str,
                 allow_body_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """Check SMPL pose (N,72) and translation (N,3) arrays; (N,66) is padded with zero hands.
    Refuses non-finite values, rotation vectors beyond MAX_ROTVEC_RAD and translations beyond
    MAX_POSITION_M naming the key and the first bad frame."""
    p = _as_float_array(file, poses, pose_key)
    tr = _as_float_array(file, trans, trans_key)
    if p.ndim != 2 or p.shape[0] == 0:
        _fail(file, f"has shape {tuple(p.shape)}, expected (N,72)", key=pose_key)
    if p.shape[0] > limits.MAX_FRAMES:
        _fail(file, f"has {p.shape[0]} frames, more than the limit of {limits.MAX_FRAMES} "
                    "(hops_graph.limits.MAX_FRAMES)", key=pose_key)
    if p.shape[1] != 72:
        if not allow_body_only or p.shape[1] < 66:
            want = "(N,72)" if not allow_body_only else "(N,72), (N,66) or wider (SMPL-H/X)"
            _fail(file, f"has shape {tuple(p.shape)}, expected {want}", key=pose_key)
        # 66 = 22 SMPL body joints; SMPL-H (156) and SMPL-X (165) continue with hand/face joints
        # after joint 21, so only the 22 body joints are SMPL's: the two SMPL hands stay zero.
        p = np.concatenate([p[:, :66], np.zeros((p.shape[0], 6))], axis=1)
    if tr.shape != (p.shape[0], 3):
        _fail(file, f"has shape {tuple(tr.shape)}, expected (N,3) with N = {p.shape[0]} ({pose_key})",
              key=trans_key)
    for a, k in ((p, pose_key), (tr, trans_key)):
        bad = ~np.isfinite(a).reshape(a.shape[0], -1).all(axis=1)
        if bad.any():
            _fail(file, "holds NaN or infinite values", key=k, frame=int(np.argmax(bad)))
    angle = np.abs(p).max(axis=1)
    if (angle > MAX_ROTVEC_RAD).any():
        f = int(np.argmax(angle > MAX_ROTVEC_RAD))
        _fail(file, f"holds an axis-angle component of {angle[f]:.3g} rad, beyond the limit of "
                    f"+-{MAX_ROTVEC_RAD:g} rad", key=pose_key, frame=f)
    far = np.abs(tr).max(axis=1)
    if (far > limits.MAX_POSITION_M).any():
        f = int(np.argmax(far > limits.MAX_POSITION_M))
        _fail(file, f"holds a translation of {far[f]:.3g} m, beyond the limit of +-{limits.MAX_POSITION_M:g} m "
                    "(hops_graph.limits.MAX_POSITION_M)", key=trans_key, frame=f)
    return p, tr


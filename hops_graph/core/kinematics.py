"""Forward kinematics for any skeleton of the format, vectorized over frames.

For joint j with parent p: ``R_world_j = R_world_p @ R_local_j`` and
``x_world_j = x_world_p + R_world_p @ offset_j``; the root's rotation is relative to the
stream's world frame and its position is ``root_translation``. Joints are visited in index order,
which ``parents[j] < j`` makes a valid topological order.
"""
from __future__ import annotations

import numpy as np

from .geometry import make_pose, rotvec_to_matrix


def forward_kinematics(parents: np.ndarray, offsets: np.ndarray, local_rotvec: np.ndarray,
                       root_translation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World joint positions (N,J,3) m and orientations (N,J,3,3).

    ``parents`` (J,), ``offsets`` (J,3) m in the parent's frame, ``local_rotvec`` (N,J,3) rad,
    ``root_translation`` (N,3) m. A single frame may be passed without the leading axis.
    """
    return forward_kinematics_matrices(parents, offsets, rotvec_to_matrix(local_rotvec), root_translation)


def forward_kinematics_matrices(parents: np.ndarray, offsets: np.ndarray, R_local: np.ndarray,
                                root_translation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """As :func:`forward_kinematics`, with local rotations given as matrices (N,J,3,3)."""
    R_local = np.asarray(R_local, dtype=np.float64)
    tr = np.asarray(root_translation, dtype=np.float64)
    single = R_local.ndim == 3
    if single:
        R_local, tr = R_local[None], tr[None]
    return _fk_from_matrices(np.asarray(parents), np.asarray(offsets, np.float64), R_local, tr, single)


def _fk_from_matrices(parents, offsets, R_local, tr, single):
    N, J = R_local.shape[:2]
    if parents.shape != (J,) or parents[0] != -1 or (parents[1:] >= np.arange(1, J)).any() \
            or (parents[1:] < 0).any():
        raise ValueError("parents must have one entry per joint, -1 for joint 0 only, and parents[j] < j")
    R_world = np.empty((N, J, 3, 3))
    x_world = np.empty((N, J, 3))
    R_world[:, 0] = R_local[:, 0]
    x_world[:, 0] = tr
    for j in range(1, J):
        p = parents[j]
        R_world[:, j] = R_world[:, p] @ R_local[:, j]
        x_world[:, j] = x_world[:, p] + R_world[:, p] @ offsets[j]
    if single:
        return x_world[0], R_world[0]
    return x_world, R_world


def joint_poses(parents, offsets, local_rotvec, root_translation) -> np.ndarray:
    """World poses T_world_joint (N,J,4,4) of every joint."""
    x, R = forward_kinematics(parents, offsets, local_rotvec, root_translation)
    return make_pose(R, x)


def body_fk(body) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics of a :class:`~hops_graph.core.capture.BodyStream` (or of anything with its
    ``parents``, ``offsets``, ``local_rotvec`` and ``root_translation``, e.g. the simulator's
    :class:`~hops_graph.sim.truth.Truth`): world joint positions (N,J,3) m and rotations (N,J,3,3)."""
    return forward_kinematics(body.parents, body.offsets, body.local_rotvec, body.root_translation)

"""Floor family: a dragged object keeps its height, roll and pitch.

Keys: the resting pose ``S`` before the interaction and the pose ``O`` at a contact keyframe
(Pose3, W). Residual: the height change and the change of world up seen in the object frame,

    r = [z_O - z_S,  R_O^T e_z - R_S^T e_z]

(m, and dimensionless; 4 rows of rank 3: heading and horizontal position stay free).
"""
from __future__ import annotations

import numpy as np

from ._custom import custom_factor
from ._lie import skew

_EZ = np.array([0.0, 0.0, 1.0])


def floor_residual(S, O, *, jac: bool = True):
    """Residual (4,) and Jacobians w.r.t. S (4x6) and O (4x6) (None when ``jac`` is false). S, O:
    gtsam.Pose3."""
    R_S, p_S = S.rotation().matrix(), np.asarray(S.translation())
    R_O, p_O = O.rotation().matrix(), np.asarray(O.translation())
    g_S, g_O = R_S.T @ _EZ, R_O.T @ _EZ
    r = np.concatenate([[p_O[2] - p_S[2]], g_O - g_S])
    if not jac:
        return r, None
    J_S = np.zeros((4, 6))
    J_S[0, 3:] = -R_S[2, :]
    J_S[1:, :3] = -skew(g_S)
    J_O = np.zeros((4, 6))
    J_O[0, 3:] = R_O[2, :]
    J_O[1:, :3] = skew(g_O)
    return r, [J_S, J_O]


def floor_factor(key_rest: int, key_object: int, noise):
    return custom_factor(noise, [key_rest, key_object], ("pose", "pose"), floor_residual)

"""Contact family: during a contact, the hand stays at a point fixed in the object frame.

Keys: the root pose ``R`` (Pose3, W), the object pose ``O`` (Pose3, W), the contact point ``c``
(Point3, object frame, one per interval and hand) and the hand offset ``d`` (Point3, root frame,
one per contact keyframe and hand). The hand is where the IMU's forward kinematics puts it in the
root frame, ``h`` (m), moved by the offset (the arm correction):

    r = R (h + d) - O c      (m, W)

The hand-offset family (:mod:`factors.hand`) bounds ``d`` and keeps it smooth.
"""
from __future__ import annotations

import numpy as np

from ._custom import custom_factor
from ._lie import skew


def contact_residual(R, O, c: np.ndarray, d: np.ndarray, h: np.ndarray, *, jac: bool = True):
    """Residual (3,) and Jacobians w.r.t. R (3x6), O (3x6), c (3x3), d (3x3) (None when ``jac`` is
    false). R, O: gtsam.Pose3; ``h`` (3,) the hand in the root frame, m."""
    R_R, p_R = R.rotation().matrix(), np.asarray(R.translation())
    R_O, p_O = O.rotation().matrix(), np.asarray(O.translation())
    hd = h + d
    r = R_R @ hd + p_R - R_O @ c - p_O
    if not jac:
        return r, None
    J_R = np.hstack([-R_R @ skew(hd), R_R])
    J_O = np.hstack([R_O @ skew(c), -R_O])
    return r, [J_R, J_O, -R_O, R_R]


def contact_factor(key_root: int, key_object: int, key_point: int, key_offset: int, hand_in_root: np.ndarray, noise):
    h = np.asarray(hand_in_root, np.float64).copy()

    def residual(R, O, c, d, *, jac=True):
        return contact_residual(R, O, c, d, h, jac=jac)

    return custom_factor(noise, [key_root, key_object, key_point, key_offset], ("pose", "pose", "point", "point"),
                         residual)

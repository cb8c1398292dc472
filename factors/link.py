"""Root-head link family: the head pose follows the root by the IMU's forward kinematics.

``T_head = T_root M`` with ``M = T_root^-1 T_head`` of the IMU body (spine and neck angles of the
suit, which do not drift). GTSAM's C++ ``BetweenFactorPose3``; the sigmas (rad, m) absorb the
joint-angle noise along the spine-neck chain.
"""
from __future__ import annotations

import numpy as np

from .noise import diagonal


def root_head_factor(key_root: int, key_head: int, T_root: np.ndarray, T_head: np.ndarray, sigmas: np.ndarray):
    import gtsam

    return gtsam.BetweenFactorPose3(key_root, key_head, gtsam.Pose3(np.linalg.solve(T_root, T_head)),
                                    diagonal(sigmas))

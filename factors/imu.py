"""IMU relative-motion family: consecutive root poses follow the IMU's relative motion.

The IMU suit's root pose drifts (heading and position random walks), but over a short step its
relative motion ``T_Z(i)^-1 T_Z(j)`` is accurate. The factor is GTSAM's C++ ``BetweenFactorPose3``
(residual ``Log(M^-1 T_i^-1 T_j)`` in the local frame of T_j, analytic Jacobians in GTSAM) with
a noise that grows with the time step: ``sigma = floor + rate * sqrt(dt)`` per component, the
rates in units per sqrt(second) (a random walk). The root frame is upright (z up), so the
rotation x/y components are tilt and z is the heading; translation x/y horizontal, z vertical.

The same module holds the world tie: ``T_root(k) = X^WZ T_Z(k)`` (a between factor from the
X^WZ variable to a root pose, measurement the IMU root pose), whose sigmas say how far the
drifting IMU may wander from one rigid registration (loose in heading and horizontal position,
tight in tilt and height, which an IMU suit holds from gravity and the floor).
"""
from __future__ import annotations

import numpy as np

from .noise import diagonal


def step_sigmas(dt: float, rate_rot: np.ndarray, rate_pos: np.ndarray,
                floor_rot: np.ndarray, floor_pos: np.ndarray) -> np.ndarray:
    """Sigmas (6,) of one step of ``dt`` seconds: ``floor + rate * sqrt(dt)``, rotation first."""
    s = np.sqrt(max(float(dt), 0.0))
    return np.concatenate([np.asarray(floor_rot) + np.asarray(rate_rot) * s,
                           np.asarray(floor_pos) + np.asarray(rate_pos) * s])


def imu_between_factor(key_i: int, key_j: int, T_i: np.ndarray, T_j: np.ndarray, sigmas: np.ndarray):
    """The IMU says ``T_i^-1 T_j`` (4x4 IMU poses of the two frames, any common frame)."""
    import gtsam

    M = np.linalg.solve(T_i, T_j)
    return gtsam.BetweenFactorPose3(key_i, key_j, gtsam.Pose3(M), diagonal(sigmas))


def world_tie_factor(key_world: int, key_root: int, T_imu_root: np.ndarray, sigmas: np.ndarray):
    """``T_root = X^WZ T_imu_root``: between the X^WZ variable and a root pose."""
    import gtsam

    return gtsam.BetweenFactorPose3(key_world, key_root, gtsam.Pose3(T_imu_root), diagonal(sigmas))

"""Prior family: a variable held near a known value (calibration and gauge priors, control points).

- :func:`pose_prior`: a Pose3 near ``T`` (GTSAM's C++ ``PriorFactorPose3``, residual
  ``Log(T^-1 X)`` in the local frame, sigmas rotation first, rad then m): the calibration priors
  on X^WZ and X^IC, the weak gauge priors of the object poses, the plane of the path graph;
- :func:`vector_prior`: a vector near ``value`` (``PriorFactorVector``): the camera-IMU time
  offset (s);
- :func:`point_prior`: a Point3 near ``value`` with one isotropic sigma (``PriorFactorPoint3``,
  m): the weak gauge prior of a contact point;
- :func:`position_prior`: a point fixed in a pose's frame lands on a target (custom factor),

      r = R o + p - q      (m, the frame of the target)

  with ``o`` the point in the pose's frame and ``q`` the target: a control point of the path graph.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ._custom import custom_factor
from ._lie import skew
from .noise import diagonal


def pose_prior(key: int, T: np.ndarray, sigmas: Sequence[float]):
    """``X = T`` (4x4) with diagonal ``sigmas`` (6,: rad, rad, rad, m, m, m)."""
    import gtsam

    return gtsam.PriorFactorPose3(key, gtsam.Pose3(T), diagonal(sigmas))


def vector_prior(key: int, value: np.ndarray, sigmas: Sequence[float]):
    """``x = value`` with diagonal ``sigmas`` (the value's units)."""
    import gtsam

    return gtsam.PriorFactorVector(key, value, diagonal(sigmas))


def point_prior(key: int, value: np.ndarray, sigma_m: float):
    """``x = value`` (3,) with one isotropic sigma (m)."""
    import gtsam

    return gtsam.PriorFactorPoint3(key, value, gtsam.noiseModel.Isotropic.Sigma(3, sigma_m))


def position_residual(P, offset: np.ndarray, target: np.ndarray, *, jac: bool = True):
    R, pos = P.rotation().matrix(), P.translation()
    r = R @ offset + pos - target
    if not jac:
        return r, None
    return r, [np.hstack([-R @ skew(offset), R])]


def position_prior(key: int, offset: np.ndarray, target: np.ndarray, noise):
    """``T * offset = target`` (a point fixed in the pose's frame lands on the target, both (3,), m)."""

    def residual(P, *, jac=True):
        return position_residual(P, offset, target, jac=jac)

    return custom_factor(noise, [key], ("pose",), residual)

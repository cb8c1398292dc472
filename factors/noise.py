"""Noise models shared by the factor families: diagonal sigmas, optionally wrapped in a robust
kernel (GTSAM's m-estimators, applied to the whitened residual)."""
from __future__ import annotations

from typing import Literal, Sequence

import numpy as np

Kernel = Literal["none", "huber", "cauchy"]
KERNELS: tuple[str, ...] = ("none", "huber", "cauchy")


def diagonal(sigmas: Sequence[float]):
    import gtsam

    s = np.asarray(sigmas, np.float64)
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"noise sigmas must be finite and positive, got {s.tolist()}")
    return gtsam.noiseModel.Diagonal.Sigmas(s)


def robust(base, kernel: Kernel, width: float):
    """``base`` wrapped in a Huber or Cauchy kernel of ``width`` (in sigmas); ``none`` returns it."""
    import gtsam

    if kernel == "none":
        return base
    if width <= 0:
        raise ValueError(f"robust kernel width must be positive, got {width}")
    if kernel == "huber":
        m = gtsam.noiseModel.mEstimator.Huber.Create(width)
    elif kernel == "cauchy":
        m = gtsam.noiseModel.mEstimator.Cauchy.Create(width)
    else:
        raise ValueError(f"unknown robust kernel {kernel!r} (known: {', '.join(KERNELS)})")
    return gtsam.noiseModel.Robust.Create(m, base)


def pose_sigmas(rot_rad: float | Sequence[float], pos_m: float | Sequence[float]) -> np.ndarray:
    """Pose3 sigmas in GTSAM's order (rotation x, y, z in rad, then translation x, y, z in m)."""
    r = np.broadcast_to(np.asarray(rot_rad, np.float64), (3,))
    p = np.broadcast_to(np.asarray(pos_m, np.float64), (3,))
    return np.concatenate([r, p])

"""Hand-offset family: a bounded, smooth correction of where the arms put the hands.

The contact factor moves the hand by an offset ``d`` (Point3, root frame, m) per contact keyframe.
This family bounds it (a prior of zero with sigma ``bound_m``) and keeps it smooth (a between
factor of zero between consecutive keyframes with sigma ``smooth_m``): the arm may bend a few
centimetres to close the contact gap, not jump. GTSAM's C++ Point3 prior and between factors.
The solver turns the offsets into shoulder and elbow angles by two-bone IK.
"""
from __future__ import annotations

import numpy as np


def offset_prior(key: int, bound_m: float):
    import gtsam

    return gtsam.PriorFactorPoint3(key, np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, bound_m))


def offset_smooth(key_a: int, key_b: int, smooth_m: float):
    import gtsam

    return gtsam.BetweenFactorPoint3(key_a, key_b, np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, smooth_m))

"""Object families: anchors from the object's visual localizations, and static rest spans.

Static: an object at rest between two interactions is one shared Pose3 variable for the whole
span (so it cannot move outside contacts); a ``static`` object is one variable for the whole
capture. During a contact its pose is a variable per keyframe, kept smooth by a weak between
factor of identity (the object's motion per keyframe, rad and m).

Anchors: each gated localization of the object within a rest span is a prior on that span's
variable with a robust kernel (``robust``), or the span's localizations are clustered first
(DBSCAN, largest cluster averaged, as HOPS does) and the mean is one prior whose sigmas shrink
with the square root of the cluster size (``cluster``). GTSAM's C++ ``PriorFactorPose3`` and
``BetweenFactorPose3`` (residuals in the local frame, analytic Jacobians in GTSAM).
"""
from __future__ import annotations

import numpy as np

from .noise import diagonal


def anchor_factor(key: int, T_world_object: np.ndarray, noise):
    import gtsam

    return gtsam.PriorFactorPose3(key, gtsam.Pose3(T_world_object), noise)


def object_step_factor(key_a: int, key_b: int, sigmas: np.ndarray):
    import gtsam

    return gtsam.BetweenFactorPose3(key_a, key_b, gtsam.Pose3(), diagonal(sigmas))

"""Wrap a pure residual function as a ``gtsam.CustomFactor``.

``residual(*variables, jac=True) -> (r, [J_1, ..., J_k])`` receives the factor's variables
(Pose3 objects or numpy vectors, in key order) and returns the residual and one Jacobian per key
in local coordinates, or None for the Jacobians when called with ``jac=False`` (as GTSAM does
for an error evaluation). Every family's pure residual has the same shape,
``(r, J) = f(*variables, *parameters, jac=...)`` (``jac`` keyword-only, default true). GTSAM 4.3
crashes if any ``H[i]`` is left unset, so every one is filled.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np


def read(values, key: int, kind: str):
    if kind == "pose":
        return values.atPose3(key)
    if kind == "point":
        return np.asarray(values.atPoint3(key), np.float64)
    return np.asarray(values.atVector(key), np.float64)


def custom_factor(noise, keys: Sequence[int], kinds: Sequence[str], residual: Callable):
    import gtsam

    keys = [int(k) for k in keys]
    kinds = tuple(kinds)

    def error(this, values, H):
        args = [read(values, k, kind) for k, kind in zip(keys, kinds)]
        r, J = residual(*args, jac=H is not None)
        if H is not None:
            for i, Ji in enumerate(J):
                H[i] = np.asarray(Ji, np.float64)
        return np.asarray(r, np.float64)

    return gtsam.CustomFactor(noise, keys, error)

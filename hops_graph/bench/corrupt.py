"""Corrupt a capture's camera localizations, independently of how the capture was made.

:func:`replace_with_outliers` replaces a share of the localized camera frames by wrong
localizations (a wrong place recognized): each chosen pose is moved ``min_m``..``max_m`` metres in
a uniformly random horizontal direction and turned by up to ``max_rot_deg`` about a random axis,
and it **keeps its confidence**, so the gate cannot tell it from the others. Seeded.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.capture import Capture


def replace_with_outliers(capture: Capture, share: float, seed: int = 0, min_m: float = 1.0,
                          max_m: float = 5.0, max_rot_deg: float = 30.0) -> Capture:
    """A copy of ``capture`` with ``share`` of its localized camera frames replaced by outliers."""
    if not 0.0 <= share <= 1.0:
        raise ValueError(f"share must be in [0, 1], got {share}")
    rng = np.random.default_rng(seed)
    cam = capture.camera
    T = cam.T_world_camera.copy()
    valid = np.flatnonzero(cam.valid)
    pick = np.sort(rng.choice(valid, size=int(round(share * len(valid))), replace=False))
    ang = rng.uniform(0.0, 2.0 * np.pi, len(pick))
    dist = rng.uniform(min_m, max_m, len(pick))
    T[pick, 0, 3] += dist * np.cos(ang)
    T[pick, 1, 3] += dist * np.sin(ang)
    axis = rng.normal(size=(len(pick), 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    rot = Rotation.from_rotvec(axis * np.radians(rng.uniform(0.0, max_rot_deg, len(pick)))[:, None]).as_matrix()
    T[pick, :3, :3] = rot @ T[pick, :3, :3]
    return replace(capture, camera=replace(cam, T_world_camera=T))

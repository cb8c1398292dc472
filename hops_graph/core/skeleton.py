"""The built-in default skeleton: SMPL's 24-joint tree with anthropometric bone lengths.

Joint names and the parent order are SMPL's. Bone lengths are *not* taken from the SMPL model
files: they are fractions of body height from the segment-length proportions tabulated by
Drillis and Contini and reproduced in D. A. Winter, *Biomechanics and Motor Control of Human
Movement* (4th ed., 2009, fig. 4.1): hip (greater trochanter) 0.530 H, knee 0.285 H, ankle 0.039 H,
shoulder 0.818 H, chest 0.720 H, chin 0.870 H, upper arm 0.186 H, forearm 0.146 H, hand 0.108 H,
shoulder width 0.259 H, foot length 0.152 H.

Rest pose (T-pose) frame: z up, x forward (the body faces +x), y to the body's left. The root
(pelvis) sits at the origin; a BVH skeleton read by :mod:`hops_graph.io.bvh` is turned into the
same axes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SMPL_JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
)
SMPL_PARENTS: tuple[int, ...] = (
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21,
)
DEFAULT_ROLES: dict[str, str] = {
    "root": "pelvis", "head": "head", "left_hand": "left_wrist", "right_hand": "right_wrist",
}

#: Height of the pelvis (root) joint above the floor in the rest pose, as a fraction of H.
PELVIS_HEIGHT = 0.545

# Offsets of each joint from its parent, as fractions of body height H, in the rest frame
# (x forward, y left, z up). Left side given; the right side mirrors y.
_OFFSETS_H = {
    "pelvis": (0.0, 0.0, 0.0),
    "left_hip": (0.0, 0.050, -0.015),       # hip joint centres 0.10 H apart, at 0.530 H
    "spine1": (-0.010, 0.0, 0.050),
    "left_knee": (0.0, 0.0, -0.245),        # thigh 0.245 H: knee at 0.285 H
    "spine2": (0.0, 0.0, 0.070),
    "left_ankle": (0.0, 0.0, -0.246),       # shank 0.246 H: ankle at 0.039 H
    "spine3": (0.010, 0.0, 0.055),          # chest at 0.720 H
    "left_foot": (0.100, 0.0, -0.039),      # ball of the foot on the floor
    "neck": (0.0, 0.0, 0.110),              # base of the neck at 0.830 H
    "left_collar": (0.0, 0.040, 0.085),
    "head": (0.010, 0.0, 0.075),            # head joint at 0.905 H, between chin and eyes
    "left_shoulder": (0.0, 0.0895, 0.013),  # shoulder joints 0.259 H apart, at 0.818 H
    "left_elbow": (0.0, 0.186, 0.0),        # upper arm 0.186 H
    "left_wrist": (0.0, 0.146, 0.0),        # forearm 0.146 H
    "left_hand": (0.0, 0.054, 0.0),         # centre of the palm, half of the hand's 0.108 H
}


@dataclass(frozen=True)
class Skeleton:
    """A joint tree: names, parents (``parents[j] < j``), rest offsets (J,3) m, and role names."""

    joint_names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    roles: dict

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def index(self, name: str) -> int:
        return self.joint_names.index(name)

    def role_index(self, role: str) -> int:
        return self.joint_names.index(self.roles[role])


def default_skeleton(height_m: float = 1.75) -> Skeleton:
    """SMPL's 24-joint tree scaled to a body of ``height_m`` metres (rest pose: T-pose)."""
    if not np.isfinite(height_m) or not 0.5 <= height_m <= 2.5:
        raise ValueError(f"body height must lie in [0.5, 2.5] m, got {height_m!r}")
    offs = np.zeros((len(SMPL_JOINT_NAMES), 3))
    for j, name in enumerate(SMPL_JOINT_NAMES):
        if name.startswith("right_"):
            x, y, z = _OFFSETS_H["left_" + name[len("right_"):]]
            offs[j] = (x, -y, z)
        else:
            offs[j] = _OFFSETS_H[name]
    return Skeleton(SMPL_JOINT_NAMES, np.array(SMPL_PARENTS, dtype=np.int64), offs * height_m,
                    dict(DEFAULT_ROLES))

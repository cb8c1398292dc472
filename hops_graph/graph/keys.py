"""GTSAM keys of the factor graph: the one home of every symbol letter and its meaning.

A variable's key is ``gtsam.symbol(letter, index)``; the letters are

- ``r`` k: the root pose (Pose3, W) at keyframe k;  ``h`` k: the head pose (Pose3, W) at keyframe k;
- ``W``: X^WZ (IMU world -> scene, Pose3);  ``C``: X^IC (head -> camera, Pose3);
- ``t``: the camera-IMU time offset (Vector1, s, ``t_body = t_camera + offset``);
- ``s`` n: an object's resting pose (Pose3, W), one per rest span;
  ``o`` n: an object's pose (Pose3, W) at a keyframe inside an interaction;
- ``c`` n: a contact point (Point3, object frame) per contact interval and hand;
- ``d`` n: a hand offset (Point3, root frame) per contact keyframe and hand.

The problem builder (:mod:`hops_graph.graph.problem`), the window (:mod:`hops_graph.graph.window`),
the path graph (:mod:`hops_graph.graph.path`) and the failure messages
(:mod:`hops_graph.graph.batch`) make and read keys through this module only.
"""
from __future__ import annotations

import numpy as np

ROOT, HEAD, WORLD, HEAD_CAMERA, OFFSET = "r", "h", "W", "C", "t"
REST, OBJECT, CONTACT_POINT, HAND_OFFSET = "s", "o", "c", "d"

#: letter -> (value type, what the variable is; ``{i}`` the symbol's index)
MEANING: dict[str, tuple[str, str]] = {
    ROOT: ("pose", "the root pose at keyframe {i}"),
    HEAD: ("pose", "the head pose at keyframe {i}"),
    REST: ("pose", "an object's resting pose (rest span {i})"),
    OBJECT: ("pose", "an object's pose {i} inside an interaction"),
    CONTACT_POINT: ("point", "contact point {i}"),
    HAND_OFFSET: ("point", "hand offset {i}"),
    WORLD: ("pose", "X^WZ (IMU world to scene)"),
    HEAD_CAMERA: ("pose", "X^IC (head to camera)"),
    OFFSET: ("vector", "the camera-IMU time offset"),
}


def symbol(c: str, i: int) -> int:
    """The key of variable ``c`` ``i`` (``gtsam.symbol``)."""
    import gtsam

    return int(gtsam.symbol(c, int(i)))


def letter(key: int) -> str:
    """The symbol letter of ``key``."""
    import gtsam

    return chr(gtsam.Symbol(int(key)).chr())


def kind(key: int) -> str:
    """The value type of ``key``'s variable: ``pose``, ``point`` or ``vector``."""
    return MEANING.get(letter(key), ("pose", ""))[0]


def describe(c: str, i: int) -> str:
    """What variable ``c`` ``i`` is, in words (for error messages)."""
    return MEANING[c][1].format(i=i) if c in MEANING else f"variable {c}{i}"


def read(values, key: int):
    """The value of ``key`` in ``values`` (gtsam.Values): a Pose3, or a float64 array for a point or
    vector variable."""
    k = kind(key)
    if k == "point":
        return np.asarray(values.atPoint3(key), np.float64)
    if k == "vector":
        return np.asarray(values.atVector(key), np.float64)
    return values.atPose3(key)

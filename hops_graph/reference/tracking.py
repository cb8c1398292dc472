"""Tracking an unseen object from the hands (HOPS sec. 4.2, "Tracking objects without seeing them").

While the person touches the object, the camera rarely sees it; its motion is inferred from the
contacting hands and the object's degrees of freedom:

- dragged with two hands: the object translates with the right hand and turns by the change of
  heading of the left-to-right hand vector in XY. We turn it about the right hand, so the right
  hand's contact point stays fixed on the object (the paper sets Δt^O = Δh^R);
- dragged with one hand: it translates with that hand in XY, its rotation is unchanged;
- on a hinge: it turns about the hinge axis by the change of angle of the hand-to-hinge vector
  (projected on the plane normal to the axis).

Every function takes the object's pose at the first frame ``T_start`` (4,4) and hand positions
(N,3) in W, and returns ``T_world_object`` (N,4,4) with ``T[0] == T_start``. Dragged objects keep
their height, roll and pitch exactly.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.geometry import make_pose, rot_z


def _unwrap_heading(v_xy: np.ndarray) -> np.ndarray:
    """Heading of XY vectors (N,2), unwrapped so consecutive values differ by less than pi."""
    return np.unwrap(np.arctan2(v_xy[:, 1], v_xy[:, 0]))


def track_drag_two_hands(T_start: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Object poses (N,4,4) for a drag with both hands (left, right: (N,3) hand positions in W)."""
    left = np.asarray(left, np.float64)
    right = np.asarray(right, np.float64)
    heading = _unwrap_heading(right[:, :2] - left[:, :2])
    dyaw = heading - heading[0]
    Rz = rot_z(dyaw)
    R = Rz @ T_start[:3, :3]
    # turn about the right hand: o_i = h_i + Rz_i (o_0 - h_0), in XY; z stays
    rel = T_start[:3, 3] - right[0]
    o = right + np.einsum("nij,j->ni", Rz, rel)
    o[:, 2] = T_start[2, 3]
    return make_pose(R, o)


def track_drag_one_hand(T_start: np.ndarray, hand: np.ndarray) -> np.ndarray:
    """Object poses (N,4,4) for a drag with one hand: XY translation of the hand, no rotation."""
    hand = np.asarray(hand, np.float64)
    o = np.repeat(T_start[None, :3, 3], len(hand), axis=0)
    o[:, :2] += hand[:, :2] - hand[0, :2]
    return make_pose(np.repeat(T_start[None, :3, :3], len(hand), axis=0), o)


def hinge_angles(hand: np.ndarray, point: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Angle (N,) rad of the hand-to-hinge vector about ``axis``, unwrapped, relative to frame 0."""
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    v = np.asarray(hand, np.float64) - np.asarray(point, np.float64)
    v = v - np.outer(v @ axis, axis)
    # an orthonormal basis (e1, e2) of the plane normal to the axis
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    a = np.unwrap(np.arctan2(v @ e2, v @ e1))
    return a - a[0]


def hinge_poses(T_start: np.ndarray, point: np.ndarray, axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Poses (N,4,4) of an object turned by ``angles`` (N,) rad about the hinge line through ``point``."""
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    point = np.asarray(point, np.float64)
    Ra = Rotation.from_rotvec(np.outer(angles, axis)).as_matrix()
    R = Ra @ T_start[:3, :3]
    o = point + np.einsum("nij,j->ni", Ra, T_start[:3, 3] - point)
    return make_pose(R, o)


def track_hinge(T_start: np.ndarray, hand: np.ndarray, point: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Object poses (N,4,4) of a hinged object following one hand."""
    return hinge_poses(T_start, point, axis, hinge_angles(hand, point, axis))


def track_object(motion: str, T_start: np.ndarray, hands: dict[str, np.ndarray],
                 hinge_point: np.ndarray | None = None, hinge_axis: np.ndarray | None = None) -> np.ndarray:
    """Dispatch on the object's motion type and the contacting hands.

    ``hands`` maps ``left_hand``/``right_hand`` to (N,3) positions of the hands in contact.
    ``free`` objects are carried: they follow the rigid motion of the hands as a drag does, but
    keep their height change too (two hands: turn about z only; this is the method's model).
    ``static`` objects do not move.
    """
    n = len(next(iter(hands.values())))
    if motion == "static":
        return np.repeat(T_start[None], n, axis=0)
    if motion == "hinge":
        hand = hands.get("right_hand", hands.get("left_hand"))
        if len(hands) == 2:
            hand = 0.5 * (hands["left_hand"] + hands["right_hand"])
        return track_hinge(T_start, hand, hinge_point, hinge_axis)
    if len(hands) == 2:
        T = track_drag_two_hands(T_start, hands["left_hand"], hands["right_hand"])
        ref = hands["right_hand"]
    else:
        ref = next(iter(hands.values()))
        T = track_drag_one_hand(T_start, ref)
    if motion == "free":
        T[:, 2, 3] = T_start[2, 3] + ref[:, 2] - ref[0, 2]
    return T

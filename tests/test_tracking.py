"""Object tracking from the hands: planted motions are recovered."""
import numpy as np

from hops_graph.core.geometry import make_pose, rot_z, transform_points, yaw_of
from hops_graph.reference.tracking import (hinge_angles, track_drag_one_hand, track_drag_two_hands,
                                 track_hinge, track_object)


def test_hinge_recovers_planted_door_angles():
    rng = np.random.default_rng(0)
    point, axis = np.array([2.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    planted = np.deg2rad(np.concatenate([np.linspace(0, 80, 200), np.linspace(80, 75, 50)]))
    radius = 0.8
    start = np.deg2rad(30.0)
    hand = np.column_stack([point[0] + radius * np.cos(start + planted),
                            point[1] + radius * np.sin(start + planted),
                            np.full(len(planted), 1.0)])
    hand += rng.normal(scale=0.002, size=hand.shape)  # a 2 mm jitter of the hand
    est = hinge_angles(hand, point, axis)
    assert np.abs(np.rad2deg(est - planted)).max() < 1.0
    T0 = make_pose(rot_z(start), point + [radius * np.cos(start), radius * np.sin(start), 0.0])
    T = track_hinge(T0, hand, point, axis)
    # the hinge point stays on the axis and the door turns by the planted angle
    p_obj = transform_points(np.linalg.inv(T0), point)
    assert np.allclose(transform_points(T, p_obj), point, atol=1e-9)
    assert np.abs(np.rad2deg(np.unwrap(yaw_of(T[:, :3, :3])) - start - planted)).max() < 1.0


def test_two_hand_drag_keeps_contacts_and_floor():
    n = 120
    yaw = np.linspace(0, np.deg2rad(60), n)
    centre = np.column_stack([np.linspace(0, 2, n), np.sin(np.linspace(0, 2, n)), np.zeros(n)])
    T_true = make_pose(rot_z(yaw), centre)
    c_left, c_right = np.array([-0.3, 0.25, 0.9]), np.array([-0.3, -0.25, 0.9])
    left = transform_points(T_true, c_left)
    right = transform_points(T_true, c_right)
    T = track_drag_two_hands(T_true[0], left, right)
    assert np.allclose(T, T_true, atol=1e-9)
    assert np.allclose(T[:, 2, 3], 0.0) and np.allclose(T[:, 2, :3], [0, 0, 1])


def test_one_hand_drag_translates_only():
    hand = np.column_stack([np.linspace(0, 1, 50), np.linspace(0, 0.5, 50), np.linspace(1, 1.1, 50)])
    T0 = make_pose(rot_z(0.3), [1.0, 2.0, 0.0])
    T = track_drag_one_hand(T0, hand)
    assert np.allclose(T[:, :3, :3], T0[:3, :3])
    assert np.allclose(T[-1, :3, 3], [2.0, 2.5, 0.0])


def test_dispatch_static_and_free():
    hand = np.column_stack([np.linspace(0, 1, 10), np.zeros(10), np.linspace(1, 1.5, 10)])
    T0 = np.eye(4)
    assert np.allclose(track_object("static", T0, {"left_hand": hand}), np.eye(4))
    T = track_object("free", T0, {"left_hand": hand})
    assert np.isclose(T[-1, 2, 3], 0.5) and np.isclose(T[-1, 0, 3], 1.0)

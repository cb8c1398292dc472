"""Forward kinematics against poses worked out by hand."""
from __future__ import annotations

import numpy as np
import pytest

from hops_graph.core.capture import BodyStream
from hops_graph.core.kinematics import (body_fk, forward_kinematics, forward_kinematics_matrices,
                                   joint_poses)

Q = np.pi / 2  # 90 degrees

# Hand-written rotations (columns are the images of the x, y, z axes).
RX90 = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
RZ90 = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
RZ180 = np.array([[-1.0, 0, 0], [0, -1, 0], [0, 0, 1]])
I3 = np.eye(3)

CHAIN_PARENTS = np.array([-1, 0, 1])
CHAIN_OFFSETS = np.array([[0.0, 0, 0], [1, 0, 0], [1, 0, 0]])


def test_chain_yaw_at_root_and_middle():
    # Root yawed 90 deg about z at (1, 2, 3); the middle joint yawed another 90 deg.
    rv = np.array([[0, 0, Q], [0, 0, Q], [0, 0, 0]])
    x, R = forward_kinematics(CHAIN_PARENTS, CHAIN_OFFSETS, rv, np.array([1.0, 2, 3]))
    # root at (1,2,3); x1 = x0 + Rz90 (1,0,0) = (1,3,3); x2 = x1 + Rz180 (1,0,0) = (0,3,3)
    np.testing.assert_allclose(x, [[1, 2, 3], [1, 3, 3], [0, 3, 3]], atol=1e-12)
    np.testing.assert_allclose(R[0], RZ90, atol=1e-12)
    np.testing.assert_allclose(R[1], RZ180, atol=1e-12)
    np.testing.assert_allclose(R[2], RZ180, atol=1e-12)


def test_chain_roll_at_root_then_yaw():
    # Root rolled 90 deg about x, middle joint yawed 90 deg about its own z.
    offsets = np.array([[0.0, 0, 0], [0, 1, 0], [1, 0, 0]])
    rv = np.array([[Q, 0, 0], [0, 0, Q], [0, 0, 0]])
    x, R = forward_kinematics(CHAIN_PARENTS, offsets, rv, np.zeros(3))
    # x1 = Rx90 (0,1,0) = (0,0,1); R1 = Rx90 Rz90 = [[0,-1,0],[0,0,-1],[1,0,0]];
    # x2 = x1 + R1 (1,0,0) = (0,0,1) + (0,0,1)
    R1 = np.array([[0.0, -1, 0], [0, 0, -1], [1, 0, 0]])
    np.testing.assert_allclose(x, [[0, 0, 0], [0, 0, 1], [0, 0, 2]], atol=1e-12)
    np.testing.assert_allclose(R[0], RX90, atol=1e-12)
    np.testing.assert_allclose(R[1], R1, atol=1e-12)
    np.testing.assert_allclose(R[2], R1, atol=1e-12)


def test_identity_pose_sums_offsets():
    parents = np.array([-1, 0, 1, 2])
    offsets = np.array([[0.0, 0, 0], [0.1, 0.2, 0.3], [0, 0, 1], [-1, 0, 0]])
    x, R = forward_kinematics(parents, offsets, np.zeros((4, 3)), np.array([5.0, 0, 0]))
    np.testing.assert_allclose(x, [[5, 0, 0], [5.1, 0.2, 0.3], [5.1, 0.2, 1.3], [4.1, 0.2, 1.3]],
                               atol=1e-12)
    np.testing.assert_allclose(R, np.broadcast_to(I3, (4, 3, 3)), atol=1e-12)


def test_branching_tree():
    # pelvis -> {left (0,1,0) -> left_tip (1,0,0), right (0,-1,0), up (0,0,1)}
    parents = np.array([-1, 0, 1, 0, 0])
    offsets = np.array([[0.0, 0, 0], [0, 1, 0], [1, 0, 0], [0, -1, 0], [0, 0, 1]])
    # root yawed 180 deg; the left joint yawed 90 deg; the others at rest
    rv = np.array([[0, 0, np.pi], [0, 0, Q], [0, 0, 0], [0, 0, 0], [0, 0, 0]])
    x, R = forward_kinematics(parents, offsets, rv, np.array([0.0, 0, 1]))
    # left = (0,0,1) + Rz180 (0,1,0) = (0,-1,1); R_left = Rz180 Rz90 = Rz270
    # left_tip = left + Rz270 (1,0,0) = (0,-1,1) + (0,-1,0) = (0,-2,1)
    # right = (0,0,1) + Rz180 (0,-1,0) = (0,1,1); up = (0,0,2)
    np.testing.assert_allclose(x, [[0, 0, 1], [0, -1, 1], [0, -2, 1], [0, 1, 1], [0, 0, 2]],
                               atol=1e-12)
    RZ270 = np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(R[1], RZ270, atol=1e-12)
    np.testing.assert_allclose(R[2], RZ270, atol=1e-12)
    np.testing.assert_allclose(R[3], RZ180, atol=1e-12)
    np.testing.assert_allclose(R[4], RZ180, atol=1e-12)


def _random_motion(n=7, seed=3):
    rng = np.random.default_rng(seed)
    parents = np.array([-1, 0, 1, 1, 0, 4])
    offsets = rng.normal(size=(6, 3))
    offsets[0] = 0
    rv = rng.normal(scale=0.8, size=(n, 6, 3))
    tr = rng.normal(size=(n, 3))
    return parents, offsets, rv, tr


def test_vectorized_equals_per_frame():
    parents, offsets, rv, tr = _random_motion()
    x, R = forward_kinematics(parents, offsets, rv, tr)
    assert x.shape == (7, 6, 3) and R.shape == (7, 6, 3, 3)
    for i in range(7):
        xi, Ri = forward_kinematics(parents, offsets, rv[i], tr[i])
        assert xi.shape == (6, 3) and Ri.shape == (6, 3, 3)
        np.testing.assert_allclose(x[i], xi, atol=1e-12)
        np.testing.assert_allclose(R[i], Ri, atol=1e-12)


def test_bone_lengths_preserved_and_rotations_orthonormal():
    parents, offsets, rv, tr = _random_motion()
    x, R = forward_kinematics(parents, offsets, rv, tr)
    for j in range(1, 6):
        np.testing.assert_allclose(np.linalg.norm(x[:, j] - x[:, parents[j]], axis=-1),
                                   np.linalg.norm(offsets[j]), rtol=1e-12)
    np.testing.assert_allclose(np.einsum("njik,njil->njkl", R, R),
                               np.broadcast_to(I3, R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


def test_single_frame_without_leading_axis():
    rv = np.array([[0, 0, Q], [0, 0, Q], [0, 0, 0]])
    x1, R1 = forward_kinematics(CHAIN_PARENTS, CHAIN_OFFSETS, rv, np.array([1.0, 2, 3]))
    xn, Rn = forward_kinematics(CHAIN_PARENTS, CHAIN_OFFSETS, rv[None], np.array([[1.0, 2, 3]]))
    assert x1.shape == (3, 3) and R1.shape == (3, 3, 3)
    assert xn.shape == (1, 3, 3) and Rn.shape == (1, 3, 3, 3)
    np.testing.assert_allclose(x1, xn[0])
    np.testing.assert_allclose(R1, Rn[0])


def test_matrix_form_agrees_with_rotvec_form():
    parents, offsets, rv, tr = _random_motion()
    from scipy.spatial.transform import Rotation

    Rl = Rotation.from_rotvec(rv.reshape(-1, 3)).as_matrix().reshape(rv.shape[:2] + (3, 3))
    x, R = forward_kinematics(parents, offsets, rv, tr)
    xm, Rm = forward_kinematics_matrices(parents, offsets, Rl, tr)
    np.testing.assert_allclose(x, xm, atol=1e-12)
    np.testing.assert_allclose(R, Rm, atol=1e-12)


def test_joint_poses():
    parents, offsets, rv, tr = _random_motion()
    T = joint_poses(parents, offsets, rv, tr)
    x, R = forward_kinematics(parents, offsets, rv, tr)
    assert T.shape == (7, 6, 4, 4)
    np.testing.assert_allclose(T[..., :3, :3], R)
    np.testing.assert_allclose(T[..., :3, 3], x)
    np.testing.assert_array_equal(T[..., 3, :], np.broadcast_to([0.0, 0, 0, 1], (7, 6, 4)))
    # hand-checked single frame
    T1 = joint_poses(CHAIN_PARENTS, CHAIN_OFFSETS, np.array([[0, 0, Q], [0, 0, Q], [0, 0, 0]]),
                     np.array([1.0, 2, 3]))
    want = np.eye(4)
    want[:3, :3] = RZ180
    want[:3, 3] = [0, 3, 3]
    np.testing.assert_allclose(T1[2], want, atol=1e-12)


def test_body_fk_matches_forward_kinematics():
    parents, offsets, rv, tr = _random_motion()
    names = tuple(f"j{k}" for k in range(6))
    body = BodyStream(np.arange(7) / 60.0, names, parents, offsets, rv, tr)
    x, R = body_fk(body)
    xr, Rr = forward_kinematics(parents, offsets, rv, tr)
    np.testing.assert_array_equal(x, xr)
    np.testing.assert_array_equal(R, Rr)
    np.testing.assert_allclose(x[:, 0], tr)


@pytest.mark.parametrize("angle", [0.3, -1.2, 2.9])
def test_root_rotation_moves_children_rigidly(angle):
    # rotating the root about z by `angle` rotates every child position about the root
    parents, offsets, rv, tr = _random_motion(n=1)
    rv = rv[0]
    rv[0] = 0.0
    x0, _ = forward_kinematics(parents, offsets, rv, np.zeros(3))
    rv2 = rv.copy()
    rv2[0] = [0, 0, angle]
    x1, _ = forward_kinematics(parents, offsets, rv2, np.zeros(3))
    c, s = np.cos(angle), np.sin(angle)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(x1, x0 @ Rz.T, atol=1e-12)

"""The default SMPL-24 skeleton: names, tree, proportions of the documented table."""
from __future__ import annotations

import numpy as np
import pytest

from hops_graph.core.kinematics import forward_kinematics
from hops_graph.core.skeleton import DEFAULT_ROLES, PELVIS_HEIGHT, default_skeleton

# SMPL's joint order and kinematic tree, written out independently of the module.
SMPL_NAMES = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
]
SMPL_TREE = {
    "left_hip": "pelvis", "right_hip": "pelvis", "spine1": "pelvis",
    "left_knee": "left_hip", "right_knee": "right_hip", "spine2": "spine1",
    "left_ankle": "left_knee", "right_ankle": "right_knee", "spine3": "spine2",
    "left_foot": "left_ankle", "right_foot": "right_ankle", "neck": "spine3",
    "left_collar": "spine3", "right_collar": "spine3", "head": "neck",
    "left_shoulder": "left_collar", "right_shoulder": "right_collar",
    "left_elbow": "left_shoulder", "right_elbow": "right_shoulder",
    "left_wrist": "left_elbow", "right_wrist": "right_elbow",
    "left_hand": "left_wrist", "right_hand": "right_wrist",
}

# Heights above the floor as fractions of H (Winter / Drillis-Contini, as the module documents).
DOCUMENTED_HEIGHTS = {
    "pelvis": PELVIS_HEIGHT, "left_hip": 0.530, "left_knee": 0.285, "left_ankle": 0.039,
    "left_foot": 0.0, "spine3": 0.720, "neck": 0.830, "head": 0.905, "left_shoulder": 0.818,
    "left_elbow": 0.818, "left_wrist": 0.818, "left_hand": 0.818,
}
TOL_H = 0.005  # tolerance, as a fraction of H


def _rest_positions(sk, height):
    """Rest-pose (T-pose) joint positions with the root at PELVIS_HEIGHT * H above the floor."""
    x, _ = forward_kinematics(sk.parents, sk.offsets, np.zeros((sk.n_joints, 3)),
                              np.array([0.0, 0.0, PELVIS_HEIGHT * height]))
    return x


def test_names_and_parents_are_smpl():
    sk = default_skeleton()
    assert list(sk.joint_names) == SMPL_NAMES
    assert sk.n_joints == 24
    assert sk.parents[0] == -1
    for j, name in enumerate(SMPL_NAMES[1:], start=1):
        assert SMPL_NAMES[sk.parents[j]] == SMPL_TREE[name], name
    assert sk.parents.dtype.kind == "i"


def test_parents_precede_children():
    sk = default_skeleton()
    assert all(sk.parents[j] < j for j in range(sk.n_joints))
    assert (sk.parents[1:] >= 0).all()


def test_roles_name_existing_joints():
    sk = default_skeleton()
    assert set(sk.roles) == {"root", "head", "left_hand", "right_hand"}
    assert sk.roles == DEFAULT_ROLES
    assert sk.role_index("root") == 0
    assert sk.joint_names[sk.role_index("head")] == "head"
    assert sk.index("left_wrist") == 20


def test_root_offset_is_zero():
    np.testing.assert_array_equal(default_skeleton().offsets[0], 0.0)


@pytest.mark.parametrize("h1,h2", [(1.2, 2.4), (0.8, 1.6), (1.75, 1.75)])
def test_scales_linearly_with_height(h1, h2):
    a, b = default_skeleton(h1), default_skeleton(h2)
    np.testing.assert_allclose(b.offsets, a.offsets * (h2 / h1), rtol=1e-12, atol=1e-15)


def test_left_right_mirror():
    sk = default_skeleton(1.8)
    for j, name in enumerate(sk.joint_names):
        if name.startswith("left_"):
            r = sk.index("right_" + name[len("left_"):])
            np.testing.assert_allclose(sk.offsets[r], sk.offsets[j] * [1, -1, 1])
            assert SMPL_NAMES[sk.parents[r]] == SMPL_NAMES[sk.parents[j]].replace("left_", "right_")
    x = _rest_positions(sk, 1.8)
    for name in ("left_hip", "left_shoulder", "left_wrist", "left_foot"):
        assert x[sk.index(name), 1] > 0  # the body's left is +y
        np.testing.assert_allclose(x[sk.index(name.replace("left_", "right_"))],
                                   x[sk.index(name)] * [1, -1, 1], atol=1e-12)
    # the midline stays on y = 0
    for name in ("pelvis", "spine1", "spine2", "spine3", "neck", "head"):
        assert abs(x[sk.index(name), 1]) < 1e-12


@pytest.mark.parametrize("height", [1.5, 1.75, 1.95])
def test_rest_heights_match_documented_fractions(height):
    sk = default_skeleton(height)
    x = _rest_positions(sk, height)
    for name, frac in DOCUMENTED_HEIGHTS.items():
        got = x[sk.index(name), 2] / height
        assert abs(got - frac) < TOL_H, f"{name}: {got:.4f} H, documented {frac} H"
        if name.startswith("left_"):
            got_r = x[sk.index(name.replace("left_", "right_")), 2] / height
            assert abs(got_r - frac) < TOL_H


def test_feet_on_the_floor_and_head_on_top():
    h = 1.75
    sk = default_skeleton(h)
    x = _rest_positions(sk, h)
    assert abs(x[:, 2].min()) < 1e-9
    for name in ("left_foot", "right_foot"):
        assert abs(x[sk.index(name), 2]) < 1e-9
    assert np.argmax(x[:, 2]) == sk.index("head")
    # feet point forward (+x) from the ankles: the body faces +x
    for side in ("left", "right"):
        assert x[sk.index(f"{side}_foot"), 0] > x[sk.index(f"{side}_ankle"), 0] + 0.05 * h


def test_widths_and_arm_span():
    h = 1.70
    sk = default_skeleton(h)
    x = _rest_positions(sk, h)
    d = lambda a, b: np.linalg.norm(x[sk.index(a)] - x[sk.index(b)])  # noqa: E731
    assert abs(d("left_shoulder", "right_shoulder") / h - 0.259) < TOL_H
    assert abs(d("left_hip", "right_hip") / h - 0.10) < TOL_H
    assert abs(d("left_shoulder", "left_elbow") / h - 0.186) < 1e-9
    assert abs(d("left_elbow", "left_wrist") / h - 0.146) < 1e-9
    # palm centre to palm centre in the T-pose: a bit under the fingertip span (about H)
    span = d("left_hand", "right_hand") / h
    assert 0.9 < span < 1.1
    # arms horizontal in the T-pose
    assert abs(x[sk.index("left_hand"), 2] - x[sk.index("left_shoulder"), 2]) < 1e-12


@pytest.mark.parametrize("bad", [0.0, 0.4, 2.6, -1.75, float("nan"), float("inf")])
def test_invalid_height_raises(bad):
    with pytest.raises(ValueError, match="height"):
        default_skeleton(bad)


@pytest.mark.parametrize("ok", [0.5, 2.5])
def test_height_bounds_are_inclusive(ok):
    assert default_skeleton(ok).n_joints == 24

"""core/geometry helpers that other layers share: nearest sample, chordal mean rotation."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from hops_graph.core.geometry import chordal_mean_rotation, nearest_index


def test_nearest_index_matches_a_kd_tree_and_breaks_ties_to_the_later_sample():
    rng = np.random.default_rng(0)
    grid = np.sort(rng.uniform(0.0, 10.0, 200))
    q = rng.uniform(-1.0, 11.0, 1000)
    _, ref = cKDTree(grid[:, None]).query(q[:, None])
    np.testing.assert_array_equal(nearest_index(grid, q), ref)
    g = np.array([0.0, 1.0, 2.0])
    np.testing.assert_array_equal(nearest_index(g, np.array([0.5, 1.5, -3.0, 7.0])), [1, 2, 0, 2])
    assert nearest_index(g, np.array([[0.4, 1.6]])).shape == (1, 2)


def test_chordal_mean_of_one_rotation_and_of_a_symmetric_pair():
    R = Rotation.from_rotvec([0.1, -0.4, 0.3]).as_matrix()
    np.testing.assert_allclose(chordal_mean_rotation(R[None]), R, atol=1e-12)
    a = Rotation.from_rotvec([0.0, 0.0, 0.3]).as_matrix()
    b = Rotation.from_rotvec([0.0, 0.0, -0.3]).as_matrix()
    np.testing.assert_allclose(chordal_mean_rotation(np.stack([a, b])), np.eye(3), atol=1e-12)

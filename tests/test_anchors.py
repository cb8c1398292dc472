"""Object anchors: DBSCAN keeps the largest cluster, groups follow the contact intervals."""
import numpy as np
from scipy.spatial.transform import Rotation

from hops_graph.reference.anchors import AnchorConfig, cluster_mean_pose, object_anchors
from hops_graph.core.capture import ContactInterval, ObjectLocalizations
from hops_graph.core.geometry import make_pose, rotation_angle


def _noisy(T, n, rng, sigma_m=0.02, sigma_rad=0.01):
    R = Rotation.from_rotvec(rng.normal(scale=sigma_rad, size=(n, 3))).as_matrix() @ T[:3, :3]
    return make_pose(R, T[:3, 3] + rng.normal(scale=sigma_m, size=(n, 3)))


def test_dbscan_drops_planted_outliers():
    rng = np.random.default_rng(1)
    T = make_pose(Rotation.from_euler("z", 40, degrees=True).as_matrix(), [2.0, 1.0, 0.0])
    good = _noisy(T, 40, rng)
    bad = make_pose(Rotation.random(12, random_state=3).as_matrix(), rng.uniform(-5, 5, size=(12, 3)))
    poses = np.concatenate([good, bad])[rng.permutation(52)]
    mean, keep = cluster_mean_pose(poses, eps_m=0.1, min_samples=3)
    assert keep.sum() == 40
    assert np.linalg.norm(mean[:3, 3] - T[:3, 3]) < 0.01
    assert np.rad2deg(rotation_angle(mean[:3, :3].T @ T[:3, :3])) < 0.5
    # the plain mean would have been dragged off by the outliers
    assert np.linalg.norm(poses[:, :3, 3].mean(axis=0) - T[:3, 3]) > 0.1


def test_groups_around_intervals_and_empty_groups():
    rng = np.random.default_rng(2)
    A = make_pose(np.eye(3), [1.0, 0.0, 0.0])
    B = make_pose(Rotation.from_euler("z", 60, degrees=True).as_matrix(), [2.0, 1.0, 0.0])
    t = np.arange(0, 30, 1 / 30)
    T = np.full((len(t), 4, 4), np.nan)
    conf = np.zeros(len(t))
    before, after = t < 9.0, t > 21.0
    T[before] = _noisy(A, before.sum(), rng)
    T[after] = _noisy(B, after.sum(), rng)
    conf[before | after] = 0.9
    loc = ObjectLocalizations(t, T, conf)
    c1 = ContactInterval("box", 10.2, 20.0, "both")
    # the body clock runs 0.2 s ahead of the camera clock
    anchors = object_anchors(loc, [c1], time_offset_s=0.2, config=AnchorConfig())
    assert len(anchors) == 2
    assert np.linalg.norm(anchors[0].T_world_object[:3, 3] - A[:3, 3]) < 0.01
    assert np.linalg.norm(anchors[1].T_world_object[:3, 3] - B[:3, 3]) < 0.01
    assert anchors[0].span == (-np.inf, 10.2) and anchors[1].span == (20.0, np.inf)
    # a second interaction with nothing seen in between gives an empty middle group
    c2 = ContactInterval("box", 20.5, 20.9, "both")
    anchors = object_anchors(loc, [c2, c1], time_offset_s=0.2)
    assert anchors[1] is None and anchors[0] is not None and anchors[2] is not None

"""The Python-driven Levenberg-Marquardt loop: known optima, agreement with GTSAM's own LM, and
custom factors."""
import gtsam
import numpy as np
import pytest

from hops_graph.graph.lm import LMConfig, levenberg_marquardt


def test_priors_and_between_give_one_third_and_five_thirds():
    # priors at 0 and 2 with a between of 1 (equal sigmas): the optimum is 1/3 and 5/3
    g = gtsam.NonlinearFactorGraph()
    n = gtsam.noiseModel.Isotropic.Sigma(3, 1.0)
    g.add(gtsam.PriorFactorPoint3(1, gtsam.Point3(0, 0, 0), n))
    g.add(gtsam.PriorFactorPoint3(2, gtsam.Point3(2, 0, 0), n))
    g.add(gtsam.BetweenFactorPoint3(1, 2, gtsam.Point3(1, 0, 0), n))
    v = gtsam.Values()
    v.insert(1, gtsam.Point3(5, -3, 1))
    v.insert(2, gtsam.Point3(-4, 2, 0))
    r = levenberg_marquardt(g, v)
    assert np.allclose(r.values.atPoint3(1), [1 / 3, 0, 0], atol=1e-6)
    assert np.allclose(r.values.atPoint3(2), [5 / 3, 0, 0], atol=1e-6)
    assert r.converged and r.error_after < r.error_before
    assert np.allclose(v.atPoint3(1), [5, -3, 1])  # the input is left unchanged


def test_matches_gtsam_lm_on_a_pose_chain_with_a_custom_factor():
    rng = np.random.default_rng(0)
    g = gtsam.NonlinearFactorGraph()
    noise = gtsam.noiseModel.Diagonal.Sigmas(np.full(6, 0.1))
    g.add(gtsam.PriorFactorPose3(0, gtsam.Pose3(), noise))
    truth = [gtsam.Pose3()]
    for i in range(1, 30):
        step = gtsam.Pose3(gtsam.Rot3.Rz(0.1), gtsam.Point3(0.5, 0, 0))
        truth.append(truth[-1].compose(step))
        g.add(gtsam.BetweenFactorPose3(i - 1, i, step, noise))

    # a custom factor: a GPS-like prior on the translation of the last pose
    target = truth[-1].translation() + np.array([0.3, -0.2, 0.0])

    def gps(this, values, H):
        p = values.atPose3(this.keys()[0])
        if H is not None:
            H[0] = np.hstack([np.zeros((3, 3)), p.rotation().matrix()])
        return p.translation() - target

    g.add(gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(3, 0.05), [29], gps))
    v = gtsam.Values()
    for i, T in enumerate(truth):
        v.insert(i, T.retract(rng.normal(scale=0.05, size=6)))
    ours = levenberg_marquardt(g, v, LMConfig(relative_error_tol=1e-10, absolute_error_tol=1e-12))
    ref = gtsam.LevenbergMarquardtOptimizer(g, v, gtsam.LevenbergMarquardtParams()).optimize()
    assert ours.error_after == pytest.approx(g.error(ref), rel=1e-4, abs=1e-9)
    for i in range(30):
        assert np.allclose(ours.values.atPose3(i).translation(), ref.atPose3(i).translation(), atol=1e-4)

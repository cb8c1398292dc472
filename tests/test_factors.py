"""Every factor family: analytic Jacobians against central differences, zero error at the truth,
and a tiny problem with a known optimum."""
from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors import camera, contact, curvature, floor, hand, hinge, imu, link, objects, priors
from factors._lie import so3_exp, so3_jr_inv, so3_log, yaw_and_gradient
from factors.noise import robust
from hops_graph.graph.lm import levenberg_marquardt

RNG_SEED = 7


def rand_pose(rng, scale=1.0):
    return gtsam.Pose3(gtsam.Rot3.Expmap(rng.normal(size=3)), rng.normal(scale=scale, size=3))


def perturb(x, d):
    if isinstance(x, gtsam.Pose3):
        return x.retract(d)
    return x + d


def dim(x):
    return 6 if isinstance(x, gtsam.Pose3) else len(x)


def numeric_jacobians(fn, args, eps=1e-6):
    out = []
    for i, a in enumerate(args):
        cols = []
        for j in range(dim(a)):
            d = np.zeros(dim(a))
            d[j] = eps
            hi = list(args)
            lo = list(args)
            hi[i] = perturb(a, d)
            lo[i] = perturb(a, -d)
            cols.append((fn(*hi, jac=False)[0] - fn(*lo, jac=False)[0]) / (2 * eps))
        out.append(np.stack(cols, axis=1))
    return out


def check_jacobians(fn, args, tol=1e-6):
    """``fn`` has the one residual signature of :mod:`factors`: ``(r, J) = fn(*variables, jac=...)``,
    the same ``r`` either way and ``J`` None without ``jac``."""
    r, J = fn(*args, jac=True)
    r0, J0 = fn(*args, jac=False)
    assert J0 is None
    np.testing.assert_array_equal(r0, r)
    Jn = numeric_jacobians(fn, args)
    assert len(J) == len(args)
    for Ja, Jb in zip(J, Jn):
        assert np.asarray(Ja).shape == Jb.shape
        np.testing.assert_allclose(Ja, Jb, atol=tol, rtol=1e-5)
    return r


# ----------------------------------------------------------------------------- helpers
def test_lie_helpers_against_scipy():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(RNG_SEED)
    for _ in range(20):
        w = rng.normal(size=3)
        w *= rng.uniform(0, 3.0) / np.linalg.norm(w)
        R = so3_exp(w)
        np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-12)
        np.testing.assert_allclose(so3_log(R), w, atol=1e-9)
        d = rng.normal(scale=1e-6, size=3)
        np.testing.assert_allclose(so3_log(R @ so3_exp(d)), w + so3_jr_inv(w) @ d, atol=1e-11)
    # near pi
    w = np.array([0.0, 0.0, np.pi - 1e-7])
    np.testing.assert_allclose(np.abs(so3_log(so3_exp(w))), np.abs(w), atol=1e-6)


def test_yaw_gradient():
    rng = np.random.default_rng(RNG_SEED)
    R = so3_exp(rng.normal(size=3))
    psi, g = yaw_and_gradient(R)
    for j in range(3):
        d = np.zeros(3)
        d[j] = 1e-6
        num = (yaw_and_gradient(R @ so3_exp(d))[0] - yaw_and_gradient(R @ so3_exp(-d))[0]) / 2e-6
        assert abs(num - g[j]) < 1e-7


# ----------------------------------------------------------------------------- camera
def camera_case(rng):
    H, C, D0 = rand_pose(rng), rand_pose(rng, 0.1), rand_pose(rng, 0.05)
    xi = rng.normal(size=6)
    tau0 = 0.12
    tau = np.array([0.15])
    Z = H.compose(D0.compose(gtsam.Pose3.Expmap(xi * (tau[0] - tau0)))).compose(C)
    return H, C, tau, Z, D0, xi, tau0


def test_camera_jacobians_and_zero_at_truth():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(5):
        H, C, tau, Z, D0, xi, tau0 = camera_case(rng)
        r, _ = camera.camera_residual(H, C, tau, Z, D0, xi, tau0)
        assert np.abs(r).max() < 1e-12
        Zoff = Z.compose(rand_pose(rng, 0.3))
        fn = lambda H, C, tau, jac: camera.camera_residual(H, C, tau, Zoff, D0, xi, tau0, jac=jac)  # noqa: E731
        check_jacobians(fn, [H, C, tau])


def test_camera_factor_linearizes_to_the_residual_jacobians():
    rng = np.random.default_rng(RNG_SEED)
    H, C, tau, Z, D0, xi, tau0 = camera_case(rng)
    Z = Z.compose(rand_pose(rng, 0.1))
    f = camera.camera_factor(0, 1, 2, Z.matrix(), D0.matrix(), xi, tau0, gtsam.noiseModel.Unit.Create(6))
    v = gtsam.Values()
    v.insert(0, H)
    v.insert(1, C)
    v.insert(2, tau)
    lin = f.linearize(v)
    A, b = lin.jacobian()
    r, J = camera.camera_residual(H, C, tau, Z, D0, xi, tau0)
    np.testing.assert_allclose(A, np.hstack(J), atol=1e-12)
    np.testing.assert_allclose(b, -r, atol=1e-12)


def test_camera_tiny_problem_recovers_head_camera_and_offset():
    """A head path with known motion, localizations made with a known X^IC and time offset: the
    graph of camera factors (with the head poses fixed by priors) recovers both."""
    rng = np.random.default_rng(RNG_SEED)
    C_true = gtsam.Pose3(gtsam.Rot3.Expmap([0.1, -0.2, 0.05]), [0.09, 0.01, 0.07])
    tau_true, tau0 = 0.10, 0.0
    g = gtsam.NonlinearFactorGraph()
    v = gtsam.Values()
    for i in range(30):
        H = rand_pose(rng)
        xi = rng.normal(size=6)
        D0 = gtsam.Pose3()
        Z = H.compose(gtsam.Pose3.Expmap(xi * (tau_true - tau0))).compose(C_true)
        g.add(camera.camera_factor(10 + i, 1, 2, Z.matrix(), D0.matrix(), xi, tau0,
                                   gtsam.noiseModel.Isotropic.Sigma(6, 0.01)))
        g.add(gtsam.PriorFactorPose3(10 + i, H, gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
        v.insert(10 + i, H)
    v.insert(1, gtsam.Pose3())
    v.insert(2, np.array([tau0]))
    res = levenberg_marquardt(g, v)
    assert res.values.atPose3(1).equals(C_true, 1e-6)
    assert abs(res.values.atVector(2)[0] - tau_true) < 1e-6


def test_camera_robust_kernel_ignores_an_outlier():
    rng = np.random.default_rng(RNG_SEED)
    H_true = rand_pose(rng)
    C = gtsam.Pose3()
    g = gtsam.NonlinearFactorGraph()
    base = gtsam.noiseModel.Isotropic.Sigma(6, 0.05)
    for k in range(8):
        Z = H_true.compose(C) if k else H_true.compose(C).compose(gtsam.Pose3(gtsam.Rot3(), [3.0, 0, 0]))
        g.add(camera.camera_factor(0, 1, 2, Z.matrix(), np.eye(4), np.zeros(6), 0.0, robust(base, "cauchy", 2.0)))
    g.add(gtsam.PriorFactorPose3(1, C, gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
    g.add(gtsam.PriorFactorVector(2, np.zeros(1), gtsam.noiseModel.Isotropic.Sigma(1, 1e-6)))
    v = gtsam.Values()
    v.insert(0, H_true.compose(gtsam.Pose3(gtsam.Rot3(), [0.1, 0.0, 0.0])))
    v.insert(1, C)
    v.insert(2, np.zeros(1))
    out = levenberg_marquardt(g, v).values.atPose3(0)
    assert np.linalg.norm(out.translation() - H_true.translation()) < 0.01


# ----------------------------------------------------------------------------- curvature
def test_curvature_jacobians_zero_at_truth_and_rigid_motion_invariance():
    rng = np.random.default_rng(RNG_SEED)
    P = [rand_pose(rng) for _ in range(3)]
    p_imu = np.stack([np.asarray(p.translation()) for p in P])
    psi1 = yaw_and_gradient(P[1].rotation().matrix())[0]
    r, _ = curvature.curvature_residual(*P, (p_imu[2] - 2 * p_imu[1] + p_imu[0])[:2], psi1)
    assert np.abs(r).max() < 1e-12
    # a rigid yaw + shift of the whole path keeps zero
    M = gtsam.Pose3(gtsam.Rot3.Rz(0.7), [1.0, -2.0, 0.3])
    Q = [M.compose(p) for p in P]
    r, _ = curvature.curvature_residual(*Q, (p_imu[2] - 2 * p_imu[1] + p_imu[0])[:2], psi1)
    assert np.abs(r).max() < 1e-12
    a = rng.normal(size=2)
    fn = lambda A, B, C, jac: curvature.curvature_residual(A, B, C, a, 0.3, jac=jac)  # noqa: E731
    check_jacobians(fn, P)


def test_curvature_tiny_problem_bends_nothing_it_need_not():
    """Three poses on an IMU arc, the ends pinned to a rotated copy: the middle goes where the
    rotated arc puts it (the known optimum, zero error)."""
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.2, 0.0], [2.0, 0.0, 0.0]])
    yaw = 0.0
    M = gtsam.Pose3(gtsam.Rot3.Rz(0.5), [0.3, 0.1, 0.0])
    g = gtsam.NonlinearFactorGraph()
    v = gtsam.Values()
    truth = [M.compose(gtsam.Pose3(gtsam.Rot3.Rz(yaw), p)) for p in pts]
    g.add(curvature.curvature_factor(0, 1, 2, pts, yaw, gtsam.noiseModel.Isotropic.Sigma(2, 0.01)))
    tight = gtsam.noiseModel.Isotropic.Sigma(6, 1e-4)
    g.add(gtsam.PriorFactorPose3(0, truth[0], tight))
    g.add(gtsam.PriorFactorPose3(2, truth[2], tight))
    g.add(gtsam.PriorFactorPose3(1, gtsam.Pose3(truth[1].rotation(), [0, 0, 0]),
                                 gtsam.noiseModel.Diagonal.Sigmas([1e-4] * 3 + [1e3] * 3)))
    for i, t in enumerate(truth):
        v.insert(i, t.compose(gtsam.Pose3(gtsam.Rot3(), [0.2, -0.1, 0.0])) if i == 1 else t)
    out = levenberg_marquardt(g, v).values
    np.testing.assert_allclose(out.atPose3(1).translation()[:2], truth[1].translation()[:2], atol=1e-4)


# ----------------------------------------------------------------------------- contact
def test_contact_jacobians_zero_at_truth_and_tiny_problem():
    rng = np.random.default_rng(RNG_SEED)
    R, O = rand_pose(rng), rand_pose(rng)
    h, d = rng.normal(size=3), rng.normal(scale=0.05, size=3)
    c = O.transformTo(R.transformFrom(h + d))
    r, _ = contact.contact_residual(R, O, c, d, h)
    assert np.abs(r).max() < 1e-12
    fn = lambda R, O, c, d, jac: contact.contact_residual(R, O, c, d, h, jac=jac)  # noqa: E731
    check_jacobians(fn, [R, O, c + 0.1, d])
    # known optimum: root and object fixed, offsets bounded: the contact point is the hand
    g = gtsam.NonlinearFactorGraph()
    v = gtsam.Values()
    g.add(gtsam.PriorFactorPose3(0, R, gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
    g.add(gtsam.PriorFactorPose3(1, O, gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
    g.add(contact.contact_factor(0, 1, 2, 3, h, gtsam.noiseModel.Isotropic.Sigma(3, 0.01)))
    g.add(hand.offset_prior(3, 0.05))
    for k, x in ((0, R), (1, O)):
        v.insert(k, x)
    v.insert(2, np.zeros(3))
    v.insert(3, np.zeros(3))
    out = levenberg_marquardt(g, v).values
    np.testing.assert_allclose(out.atPoint3(2), O.transformTo(R.transformFrom(h)), atol=1e-6)
    np.testing.assert_allclose(out.atPoint3(3), 0.0, atol=1e-6)


def test_hand_offset_trades_against_the_object():
    """A hand 4 cm from a contact point that is fixed: the offset closes part of the gap, in the
    ratio of the two sigmas (least squares: d = gap * s_b^2 / (s_b^2 + s_c^2))."""
    R, O = gtsam.Pose3(), gtsam.Pose3()
    h = np.array([0.5, 0.0, 1.0])
    c = h + np.array([0.04, 0.0, 0.0])
    g = gtsam.NonlinearFactorGraph()
    tight = gtsam.noiseModel.Isotropic.Sigma(6, 1e-8)
    g.add(gtsam.PriorFactorPose3(0, R, tight))
    g.add(gtsam.PriorFactorPose3(1, O, tight))
    g.add(gtsam.PriorFactorPoint3(2, c, gtsam.noiseModel.Isotropic.Sigma(3, 1e-8)))
    g.add(contact.contact_factor(0, 1, 2, 3, h, gtsam.noiseModel.Isotropic.Sigma(3, 0.01)))
    g.add(hand.offset_prior(3, 0.03))
    v = gtsam.Values()
    v.insert(0, R)
    v.insert(1, O)
    v.insert(2, c)
    v.insert(3, np.zeros(3))
    d = levenberg_marquardt(g, v).values.atPoint3(3)
    np.testing.assert_allclose(d, [0.04 * 0.03 ** 2 / (0.03 ** 2 + 0.01 ** 2), 0, 0], atol=1e-6)


# ----------------------------------------------------------------------------- hinge, floor
def hinge_truth(rng, angle):
    p_h = rng.normal(size=3)
    a = rng.normal(size=3)
    a /= np.linalg.norm(a)
    S = rand_pose(rng)
    Rh = gtsam.Rot3.Expmap(a * angle)
    M = gtsam.Pose3(Rh, p_h - Rh.matrix() @ p_h)  # rotation about the axis through p_h
    return S, M.compose(S), p_h, a


def test_hinge_jacobians_zero_at_truth_and_tiny_problem():
    rng = np.random.default_rng(RNG_SEED)
    S, O, p_h, a = hinge_truth(rng, 0.8)
    r, _ = hinge.hinge_residual(S, O, p_h, a)
    assert np.abs(r).max() < 1e-12
    fn = lambda S, O, jac: hinge.hinge_residual(S, O, p_h, a, jac=jac)  # noqa: E731
    check_jacobians(fn, [S, O.compose(rand_pose(rng, 0.1))])
    # known optimum: a pose off the hinge, pulled by a weak prior: it lands on the hinge circle
    g = gtsam.NonlinearFactorGraph()
    g.add(gtsam.PriorFactorPose3(0, S, gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
    g.add(hinge.hinge_factor(0, 1, p_h, a, gtsam.noiseModel.Isotropic.Sigma(6, 1e-4)))
    g.add(gtsam.PriorFactorPose3(1, O.compose(gtsam.Pose3(gtsam.Rot3(), [0.0, 0.0, 0.0])),
                                 gtsam.noiseModel.Isotropic.Sigma(6, 1.0)))
    v = gtsam.Values()
    v.insert(0, S)
    v.insert(1, O.compose(rand_pose(rng, 0.05)))
    out = levenberg_marquardt(g, v).values
    assert np.abs(hinge.hinge_residual(S, out.atPose3(1), p_h, a)[0]).max() < 1e-6
    assert out.atPose3(1).equals(O, 1e-4)


def test_floor_jacobians_zero_at_truth_and_tiny_problem():
    rng = np.random.default_rng(RNG_SEED)
    S = rand_pose(rng)
    O = gtsam.Pose3(gtsam.Rot3.Rz(0.6), [0.5, -0.3, 0.0]).compose(S)  # world yaw + horizontal shift
    r, _ = floor.floor_residual(S, O)
    assert np.abs(r).max() < 1e-12
    check_jacobians(floor.floor_residual, [S, O.compose(rand_pose(rng, 0.2))])
    # known optimum: a tilted, lifted target for O: the floor keeps O's height and tilt at S's
    g = gtsam.NonlinearFactorGraph()
    g.add(gtsam.PriorFactorPose3(0, S, gtsam.noiseModel.Isotropic.Sigma(6, 1e-4)))
    g.add(floor.floor_factor(0, 1, gtsam.noiseModel.Isotropic.Sigma(4, 1e-4)))
    g.add(gtsam.PriorFactorPose3(1, O, gtsam.noiseModel.Isotropic.Sigma(6, 1.0)))
    v = gtsam.Values()
    v.insert(0, S)
    v.insert(1, O.compose(gtsam.Pose3(gtsam.Rot3.Expmap([0.1, 0.05, 0.0]), [0.0, 0.0, 0.1])))
    out = levenberg_marquardt(g, v).values
    assert out.atPose3(1).equals(O, 1e-4)


# ----------------------------------------------------------------------------- C++-backed families
def linearized_matches_numeric(f, v):
    """A factor's linearized (whitened) Jacobian against central differences of its whitened error."""
    lin = f.linearize(v)
    A, b = lin.jacobian()
    keys = list(f.keys())
    cols = []
    for k in keys:
        x = v.atPose3(k) if dim_key(v, k) == 6 else None
        n = 6 if x is not None else len(v.atVector(k)) if _is_vec(v, k) else 3
        for j in range(n):
            d = np.zeros(n)
            d[j] = 1e-6
            hi, lo = gtsam.Values(v), gtsam.Values(v)
            hi.update(k, _perturbed(v, k, d))
            lo.update(k, _perturbed(v, k, -d))
            cols.append((_whitened(f, hi) - _whitened(f, lo)) / 2e-6)
    np.testing.assert_allclose(A, np.stack(cols, axis=1), atol=1e-5)


def _is_vec(v, k):
    try:
        v.atVector(k)
        return True
    except RuntimeError:
        return False


def dim_key(v, k):
    try:
        v.atPose3(k)
        return 6
    except RuntimeError:
        return 3


def _perturbed(v, k, d):
    if dim_key(v, k) == 6:
        return v.atPose3(k).retract(d)
    return np.asarray(v.atPoint3(k)) + d


def _whitened(f, v):
    return f.whitenedError(v) if hasattr(f, "whitenedError") else f.unwhitenedError(v)


def test_cpp_families_zero_at_truth_and_consistent_jacobians():
    rng = np.random.default_rng(RNG_SEED)
    Ti, Tj = rand_pose(rng).matrix(), rand_pose(rng).matrix()
    sig = imu.step_sigmas(0.1, [0.01] * 3, [0.02] * 3, [1e-3] * 3, [1e-3] * 3)
    assert sig.shape == (6,) and np.all(sig > 0)
    np.testing.assert_allclose(sig[0], 1e-3 + 0.01 * np.sqrt(0.1))
    W = rand_pose(rng)
    facs = [
        (imu.imu_between_factor(0, 1, Ti, Tj, sig), {0: W.compose(gtsam.Pose3(Ti)), 1: W.compose(gtsam.Pose3(Tj))}),
        (imu.world_tie_factor(0, 1, Ti, sig), {0: W, 1: W.compose(gtsam.Pose3(Ti))}),
        (link.root_head_factor(0, 1, Ti, Tj, sig), {0: W.compose(gtsam.Pose3(Ti)), 1: W.compose(gtsam.Pose3(Tj))}),
        (objects.object_step_factor(0, 1, sig), {0: W, 1: W}),
    ]
    for f, vals in facs:
        v = gtsam.Values()
        for k, x in vals.items():
            v.insert(k, x)
        assert f.error(v) < 1e-18
        v.update(1, v.atPose3(1).compose(rand_pose(rng, 0.1)))
        linearized_matches_numeric(f, v)
    f = objects.anchor_factor(0, Ti, robust(gtsam.noiseModel.Isotropic.Sigma(6, 0.05), "huber", 1.345))
    v = gtsam.Values()
    v.insert(0, gtsam.Pose3(Ti))
    assert f.error(v) < 1e-18
    f = hand.offset_smooth(0, 1, 0.01)
    v = gtsam.Values()
    v.insert(0, np.ones(3))
    v.insert(1, np.ones(3))
    assert f.error(v) < 1e-18


def test_imu_chain_tiny_problem_spreads_a_closure_by_the_sigmas():
    """Two IMU steps with sigmas 1 and 3 between fixed end poses that disagree with them by 0.1 m:
    the middle pose takes 1/10 and 9/10 of the correction (variances 1 and 9)."""
    T0 = np.eye(4)
    T1 = np.eye(4)
    T1[0, 3] = 1.0
    T2 = np.eye(4)
    T2[0, 3] = 2.0
    g = gtsam.NonlinearFactorGraph()
    g.add(imu.imu_between_factor(0, 1, T0, T1, np.array([1e-3] * 3 + [0.01] * 3)))
    g.add(imu.imu_between_factor(1, 2, T1, T2, np.array([1e-3] * 3 + [0.03] * 3)))
    tight = gtsam.noiseModel.Isotropic.Sigma(6, 1e-7)
    end = np.eye(4)
    end[0, 3] = 2.1
    g.add(gtsam.PriorFactorPose3(0, gtsam.Pose3(T0), tight))
    g.add(gtsam.PriorFactorPose3(2, gtsam.Pose3(end), tight))
    v = gtsam.Values()
    for k, T in enumerate((T0, T1, T2)):
        v.insert(k, gtsam.Pose3(T))
    out = levenberg_marquardt(g, v).values
    assert abs(out.atPose3(1).translation()[0] - 1.01) < 1e-6


def test_noise_helpers_refuse_bad_values():
    from factors.noise import diagonal

    with pytest.raises(ValueError):
        diagonal([0.1, 0.0])
    with pytest.raises(ValueError):
        robust(gtsam.noiseModel.Isotropic.Sigma(3, 1.0), "tukey", 1.0)


# ----------------------------------------------------------------------------- priors
def test_position_prior_jacobians_zero_at_truth_and_tiny_problem():
    rng = np.random.default_rng(RNG_SEED)
    P = rand_pose(rng)
    offset = rng.normal(size=3)
    target = np.asarray(P.transformFrom(offset))
    r, _ = priors.position_residual(P, offset, target)
    assert np.abs(r).max() < 1e-12
    fn = lambda P, jac: priors.position_residual(P, offset, target + 0.1, jac=jac)  # noqa: E731
    check_jacobians(fn, [P])
    # known optimum: a pose with a tight rotation prior, pulled to the target by its point
    g = gtsam.NonlinearFactorGraph()
    g.add(priors.position_prior(0, offset, target, gtsam.noiseModel.Isotropic.Sigma(3, 1e-3)))
    g.add(gtsam.PriorFactorPose3(0, gtsam.Pose3(P.rotation(), np.zeros(3)),
                                 gtsam.noiseModel.Diagonal.Sigmas([1e-4] * 3 + [1e3] * 3)))
    v = gtsam.Values()
    v.insert(0, P.compose(gtsam.Pose3(gtsam.Rot3(), [0.3, -0.2, 0.1])))
    out = levenberg_marquardt(g, v).values.atPose3(0)
    assert out.equals(P, 1e-4)


def test_prior_families_are_the_cpp_priors():
    """The calibration and gauge priors are GTSAM's C++ priors: zero at their value, the same
    error as the raw factor elsewhere."""
    rng = np.random.default_rng(RNG_SEED)
    T = rand_pose(rng)
    v = gtsam.Values()
    v.insert(0, T.compose(rand_pose(rng, 0.1)))
    v.insert(1, np.array([0.3]))
    v.insert(2, rng.normal(size=3))
    sig = [0.1, 0.2, 0.3, 1.0, 2.0, 3.0]
    pairs = [(priors.pose_prior(0, T.matrix(), sig),
              gtsam.PriorFactorPose3(0, T, gtsam.noiseModel.Diagonal.Sigmas(sig))),
             (priors.vector_prior(1, np.array([0.1]), [0.05]),
              gtsam.PriorFactorVector(1, np.array([0.1]), gtsam.noiseModel.Diagonal.Sigmas([0.05]))),
             (priors.point_prior(2, np.zeros(3), 100.0),
              gtsam.PriorFactorPoint3(2, np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, 100.0)))]
    for ours, raw in pairs:
        assert ours.error(v) == raw.error(v) > 0
    at = gtsam.Values()
    at.insert(0, T)
    assert priors.pose_prior(0, T.matrix(), sig).error(at) < 1e-20

"""Tests of the bending energies F_tr (eq. 1-2) and F_theta (eq. 3-4): known answers, gradients,
the torch Adam rule, the regression of the authors' port, and an independent LP certificate of the
converged L1 optimum."""
from __future__ import annotations

import logging

import numpy as np
import pytest
from scipy import sparse
from scipy.optimize import linprog

from hops_graph.reference.bending import (BendResult, HOPS_JOINT_GROUPS, PoseBendConfig, _PoseProblem,
                                _Tape, _loss_grad_exact, _tape_config, adam_torch,
                                bend_pose, bend_trajectory, bend_trajectory_result,
                                select_joints, spread_stats, tape_loss)
from hops_graph.errors import ConfigError
from hops_graph.core.kinematics import forward_kinematics
from hops_graph.core.skeleton import default_skeleton


def straight_walk(n, start=(0.0, 0.0), length=4.0):
    x = np.linspace(0.0, length, n)
    return np.stack([x + start[0], np.full(n, float(start[1]))], axis=1)


def one_control(P, frame, offset):
    C = np.full_like(P, np.nan)
    C[frame] = P[frame] + np.asarray(offset)
    return C


def seglen(P, anchor="origin"):
    Q = np.vstack([np.zeros((1, 2)), P]) if anchor == "origin" else P
    return np.linalg.norm(np.diff(Q, axis=0), axis=1)


# ------------------------------------------------------------------------------------------
# F_tr: known answers
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["authors", "converged"])
@pytest.mark.parametrize("anchor", ["origin", "first-point"])
@pytest.mark.parametrize("penalty", ["l1", "l2"])
def test_segment_lengths_are_kept(mode, anchor, penalty):
    P = straight_walk(401, start=(1.0, 1.0))
    C = one_control(P, 300, (0.0, 0.4))
    Q = bend_trajectory(P, C, mode, anchor=anchor, penalty=penalty, lam=1e2)
    assert Q.shape == P.shape
    assert np.abs(seglen(Q, anchor) - seglen(P, anchor)).max() < 1e-9
    if anchor == "first-point":
        assert np.array_equal(Q[0], P[0])


def test_converged_l2_reaches_point_and_spreads():
    # The requirement, met by the L2 (elastic rod) penalty; see the module docstring.
    # The walk does not pass through the anchor (the world origin), so the point is reachable.
    P = straight_walk(1001, start=(1.0, 1.0))
    C = one_control(P, 750, (0.0, 0.4))
    r = bend_trajectory_result(P, C, "converged", penalty="l2")
    assert r.converged
    assert np.linalg.norm(r.path[750] - C[750]) < 1e-3
    assert np.abs(seglen(r.path) - seglen(P)).max() < 1e-9
    sp = r.spread
    assert sp.peak_share < 0.25          # no entry carries a quarter of the change
    assert sp.participation > 20.0       # at least 20 entries carry it effectively
    # first-point anchor, a target within reach of the tape (distance <= arc length)
    P = straight_walk(1001)
    C = one_control(P, 750, (-0.03, 0.4))
    r = bend_trajectory_result(P, C, "converged", penalty="l2", anchor="first-point")
    assert np.linalg.norm(r.path[750] - C[750]) < 1e-3
    assert r.spread.peak_share < 0.05 and r.spread.participation > 200


def test_converged_l1_reaches_point_when_cheap_enough():
    P = straight_walk(1001, start=(1.0, 1.0))
    C = one_control(P, 750, (-0.03, 0.4))
    r = bend_trajectory_result(P, C, "converged")       # l1, origin, lam 1e3
    assert r.converged
    assert np.linalg.norm(r.path[750] - C[750]) < 1e-3
    assert np.abs(seglen(r.path) - seglen(P)).max() < 1e-9


def test_converged_l1_optimum_is_concentrated():
    # Documented property of the L1 energy: the change sits in one or two entries.
    for start, anchor, off in [((1.0, 1.0), "origin", (-0.03, 0.4)),
                               ((1.0, 1.0), "origin", (0.0, 0.4)),
                               ((0.0, 0.0), "first-point", (-0.03, 0.4))]:
        P = straight_walk(1001, start=start)
        C = one_control(P, 750, off)
        r = bend_trajectory_result(P, C, "converged", anchor=anchor)
        assert r.spread.peak_share > 0.9, (start, anchor, r.spread)
        assert r.spread.participation < 1.2


def test_converged_l1_rigid_below_exact_penalty_threshold():
    # lam / M = 9.9 > the largest lever arm (3 m): the optimum is not to bend at all.
    P = straight_walk(101)
    C = one_control(P, 75, (0.0, 0.4))
    r = bend_trajectory_result(P, C, "converged")
    # exactly 0 at the optimum; the last stage's 1e-7 rad heading smoothing leaves microns
    assert np.abs(r.path - P).max() < 1e-5
    assert np.abs(r.curvature_change).max() < 1e-5


def _slp_l1(P, frame, target, lam, anchor, iters=80, n_dir=256):
    """Independent sequential-LP solve of the L1 tape energy with one control point: linearised
    positions, polygonal norm, trust region. Returns the best energy found."""
    tape = _Tape(P, anchor)
    M = tape.k0.shape[0]
    mu = lam / M
    ang = np.linspace(0, 2 * np.pi, n_dir, endpoint=False)
    Wd = np.stack([np.cos(ang), np.sin(ang)], axis=1)

    def energy(k):
        x = tape.pos(k)
        return np.linalg.norm(x[frame] - target) + mu * np.abs(k - tape.k0).sum()

    k = tape.k0.copy()
    E, rho = energy(k), 0.05
    for _ in range(iters):
        e = tape._segments(k)
        x = tape.pos(None, e)
        Q = np.vstack([tape.base[None], tape.base + np.cumsum(e, axis=0)])[:M]
        act = np.arange(M) <= frame - tape.off
        lever = x[frame][None] - Q
        J = np.stack([-lever[:, 1], lever[:, 0]]) * act[None]
        dk = k - tape.k0
        WJ = Wd @ J
        A1 = sparse.hstack([sparse.csr_matrix(-np.ones((n_dir, 1))), sparse.csr_matrix(WJ),
                            sparse.csr_matrix(-WJ)])
        b1 = -Wd @ (x[frame] - target) + WJ @ dk
        I = sparse.identity(M)
        z = sparse.csr_matrix((M, 1))
        A2 = sparse.vstack([sparse.hstack([z, I, -I]), sparse.hstack([z, -I, I])])
        b2 = np.concatenate([rho + dk, rho - dk])
        res = linprog(np.concatenate([[1.0], mu * np.ones(2 * M)]),
                      A_ub=sparse.vstack([A1, A2]).tocsr(), b_ub=np.concatenate([b1, b2]),
                      bounds=[(0, None)] * (2 * M + 1), method="highs")
        kn = tape.k0 + res.x[1:M + 1] - res.x[M + 1:]
        En = energy(kn)
        if En < E:
            k, E, rho = kn, En, min(2 * rho, 0.5)
        else:
            rho *= 0.3
        if rho < 1e-10:
            break
    return E


@pytest.mark.parametrize("start,anchor,off", [((1.0, 1.0), "origin", (-0.03, 0.4)),
                                              ((0.0, 0.0), "first-point", (-0.03, 0.4))])
def test_converged_l1_matches_lp_certificate(start, anchor, off):
    P = straight_walk(301, start=start)
    C = one_control(P, 225, off)
    lam = 1e2
    r = bend_trajectory_result(P, C, "converged", anchor=anchor, lam=lam)
    E_lp = _slp_l1(P, 225, C[225], lam, anchor)
    # The L1 landscape has one local minimum per kink location, nearly equal in energy; the
    # continuation lands in one of them. Measured: exact on the origin case, 1.6 % above the LP
    # optimum on the first-point one (a kink at entry 9 instead of a rotation at entry 0).
    assert r.final_loss <= E_lp * 1.02 + 1e-6
    assert r.final_loss == pytest.approx(tape_loss(r.path, P, C, lam=lam, anchor=anchor),
                                         abs=1e-9)


def test_converged_beats_authors_on_the_same_energy():
    rng = np.random.default_rng(3)
    t = np.arange(3000) / 60.0
    P = np.stack([np.cumsum(0.02 * np.cos(0.3 * t)), np.cumsum(0.02 * np.sin(0.3 * t))], 1) + 2.0
    C = np.full_like(P, np.nan)
    idx = rng.choice(len(P), 30, replace=False)
    C[idx] = P[idx] + rng.normal(0, 0.2, (30, 2))
    ra = bend_trajectory_result(P, C, "authors")
    rc = bend_trajectory_result(P, C, "converged")
    assert rc.converged
    assert rc.final_loss < ra.final_loss
    assert rc.final_loss < rc.initial_loss


# ------------------------------------------------------------------------------------------
# F_tr: the authors' port
# ------------------------------------------------------------------------------------------
def test_authors_straight_walk_regression():
    # method.md: 4 m walk, one control point 40 cm to the side, lam 1e3: moves ~1 mm, loss
    # 0.400 -> ~0.409. Our port on 100 points, control at frame 75 (3 m):
    P = straight_walk(100)
    C = one_control(P, 75, (0.0, 0.4))
    r = bend_trajectory_result(P, C)
    assert r.initial_loss == pytest.approx(0.4, abs=1e-12)
    assert r.final_loss == pytest.approx(0.408957, abs=2e-6)
    move = np.linalg.norm(r.path - P, axis=1).max()
    assert 0.5e-3 < move < 1.2e-3
    assert len(r.loss_history) == 1001 and r.iterations == 1000 and not r.converged
    # frames after the control point are moved rigidly only (their curvature never changes)
    assert np.all(r.curvature_change[76:] == 0.0)


def test_authors_gradient_matches_finite_differences():
    rng = np.random.default_rng(0)
    P = np.cumsum(rng.normal(0, 0.05, (40, 2)), axis=0) + [1.0, -2.0]
    C = np.full_like(P, np.nan)
    C[[5, 20, 39]] = P[[5, 20, 39]] + rng.normal(0, 0.3, (3, 2))
    for anchor in ("origin", "first-point"):
        for penalty in ("l1", "l2"):
            cfg = _tape_config("authors", {"anchor": anchor, "penalty": penalty, "lam": 3.0})
            Pv, idx, tgt = P, np.array([5, 20, 39]), C[[5, 20, 39]]
            tape = _Tape(Pv, anchor)
            k = tape.k0 + rng.normal(0, 1e-2, tape.k0.shape)     # away from the |.| kinks
            _, g, _ = _loss_grad_exact(tape, k, idx, tgt, cfg)
            h = 1e-6
            gn = np.array([(_loss_grad_exact(tape, k + h * e, idx, tgt, cfg)[0]
                            - _loss_grad_exact(tape, k - h * e, idx, tgt, cfg)[0]) / (2 * h)
                           for e in np.eye(len(k))])
            assert np.abs(g - gn).max() < 1e-7


def test_adam_first_two_steps_by_hand():
    P = np.array([[1.0, 0.0], [2.0, 0.5], [3.0, 0.5]])
    C = np.full_like(P, np.nan)
    C[2] = [2.5, 1.5]
    lam, lr = 0.5, 1e-2
    cfg = _tape_config("authors", {"lam": lam})
    tape = _Tape(P, "origin")

    def loss(k):
        x = tape.pos(k)
        return np.linalg.norm(x[2] - C[2]) + lam * np.mean(np.abs(k - tape.k0))

    def fd(k, h=1e-7):
        return np.array([(loss(k + h * e) - loss(k - h * e)) / (2 * h) for e in np.eye(3)])

    k0 = tape.k0
    # step 1: |k - k0| = 0, sign(0) = 0: only the distance term; m^ = g, v^ = g^2
    g1 = fd(k0)
    k1 = k0 - lr * g1 / (np.abs(g1) + 1e-8)
    # step 2 (FD is valid: every entry now sits 1e-2 away from its kink)
    g2 = fd(k1) + 0.0
    m = 0.9 * (0.1 * g1) + 0.1 * g2
    v = 0.999 * (0.001 * g1 ** 2) + 0.001 * g2 ** 2
    k2 = k1 - lr / (1 - 0.9 ** 2) * m / (np.sqrt(v) / np.sqrt(1 - 0.999 ** 2) + 1e-8)
    k_port, hist = adam_torch(k0, lambda kk: _loss_grad_exact(tape, kk, np.array([2]),
                                                               C[[2]], cfg), 2, lr)
    assert np.abs(k_port - k2).max() < 1e-9
    assert hist[0] == pytest.approx(loss(k0)) and hist[2] == pytest.approx(loss(k2))


def test_norm_gradient_at_zero_distance_is_zero():
    # torch's norm backward masks x / ||x|| to 0 at a zero norm: a control point already met
    # gives no gradient, so nothing moves (and nothing becomes NaN).
    P = straight_walk(20, start=(1.0, 0.5))
    C = one_control(P, 10, (0.0, 0.0))
    r = bend_trajectory_result(P, C, lam=1e3)
    assert np.all(np.isfinite(r.path))
    assert np.array_equal(r.curvature_change, np.zeros(20))
    assert np.abs(r.path - P).max() < 1e-12


def test_lambda_alias_and_config_echo():
    P = straight_walk(50)
    C = one_control(P, 40, (0.0, 0.1))
    r = bend_trajectory_result(P, C, **{"lambda": 5.0, "iterations": 3})
    assert r.config.lam == 5.0 and r.iterations == 3 and len(r.loss_history) == 4
    assert r.summary()["config"]["lam"] == 5.0


# ------------------------------------------------------------------------------------------
# F_tr: inputs
# ------------------------------------------------------------------------------------------
def test_no_control_points_returns_input(caplog):
    P = straight_walk(30)
    C = np.full_like(P, np.nan)
    with caplog.at_level(logging.WARNING, logger="hops_graph.reference.tape"):
        for mode in ("authors", "converged"):
            Q = bend_trajectory(P, C, mode)
            assert np.array_equal(Q, P) and Q is not P
    assert "no control points" in caplog.text


@pytest.mark.parametrize("points,control,match", [
    (np.zeros((5, 3)), np.zeros((5, 3)), r"points must have shape \(N, 2\)"),
    (np.zeros((5, 2)), np.zeros((4, 2)), "control must have the shape of points"),
    (np.array([[0, 0], [np.nan, 1.0]]), np.zeros((2, 2)), "points must be finite; frame 1"),
    (np.zeros((3, 2)), np.array([[0, 0], [np.nan, 1.0], [np.nan, np.nan]]),
     "control frame 1 is half NaN"),
    (np.zeros((2, 2)), np.array([[0, np.inf], [np.nan, np.nan]]), "control frame 0 is infinite"),
])
def test_bad_arrays_raise_clear_errors(points, control, match):
    with pytest.raises(ValueError, match=match):
        bend_trajectory(points, control)


def test_bad_config_raises_config_error():
    P = straight_walk(10)
    C = one_control(P, 5, (0, 0.1))
    with pytest.raises(ConfigError, match="unknown bending mode 'fast'.*authors.*converged"):
        bend_trajectory(P, C, "fast")
    with pytest.raises(ConfigError, match=r"unknown F_tr parameter\(s\) \['rigidity'\].*lam"):
        bend_trajectory(P, C, rigidity=3.0)
    with pytest.raises(ConfigError, match="anchor must be one of"):
        bend_trajectory(P, C, anchor="start")
    with pytest.raises(ConfigError, match="penalty must be one of"):
        bend_trajectory(P, C, "converged", penalty="huber")
    with pytest.raises(ConfigError, match="lr must be a finite number > 0"):
        bend_trajectory(P, C, lr=-1.0)
    with pytest.raises(ConfigError, match="iterations must be a non-negative integer"):
        bend_trajectory(P, C, iterations=2.5)


def test_spread_stats():
    assert spread_stats(np.array([0.0, 0.3, 0.0])).peak_share == 1.0
    s = spread_stats(np.full(10, 0.01))
    assert s.peak_share == pytest.approx(0.1) and s.participation == pytest.approx(10.0)
    assert spread_stats(np.zeros(4)).participation == 0.0


# ------------------------------------------------------------------------------------------
# F_theta
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def body():
    sk = default_skeleton()
    rng = np.random.default_rng(1)
    N = 80
    rv = 0.15 * rng.standard_normal((N, sk.n_joints, 3))
    tr = np.stack([np.linspace(0, 2, N), np.zeros(N), np.full(N, 0.95)], axis=1)
    return sk, rv, tr


def test_select_joints(body):
    sk = body[0]
    ids = select_joints(sk)
    names = {sk.joint_names[i] for i in ids}
    assert names == {n for g in HOPS_JOINT_GROUPS.values() for n in g}
    assert list(select_joints(sk, names=["left_elbow"], roles=["root", "right_hand"])) == \
        sorted([sk.index("left_elbow"), 0, sk.index("right_wrist")])
    assert list(select_joints(sk.joint_names, groups=["arms"])) == \
        sorted([sk.index("left_elbow"), sk.index("right_elbow")])
    with pytest.raises(ConfigError, match="unknown joint group"):
        select_joints(sk, groups=["legs"])
    with pytest.raises(ConfigError, match="not in the skeleton"):
        select_joints(sk, names=["tail"])
    with pytest.raises(ConfigError, match="unknown role"):
        select_joints(sk, roles=["nose"])


def test_pose_gradient_matches_finite_differences(body):
    sk, rv, tr = body
    free = select_joints(sk)
    frames = np.array([30, 36])
    cj = np.array([sk.index("right_wrist"), sk.index("left_hand")])
    x, _ = forward_kinematics(sk.parents, sk.offsets, rv, tr)
    tg = x[frames, cj, :2] + [[0.1, 0.05], [-0.05, 0.08]]
    prob = _PoseProblem(rv, tr, sk.parents, sk.offsets, free, cj, tg, frames,
                        PoseBendConfig(window_frames=4))
    z = 1e-2 * np.random.default_rng(2).standard_normal(prob.n)
    for delta in (0.0, 1e-3):
        _, g, _ = prob.loss_grad(z, delta)
        h = 1e-6
        gn = np.array([(prob.loss_grad(z + h * e, delta)[0] - prob.loss_grad(z - h * e, delta)[0])
                       / (2 * h) for e in np.eye(prob.n)])
        assert np.abs(g - gn).max() < 1e-7


@pytest.mark.parametrize("optimize_root", [True, False])
def test_bend_pose_converged_reaches_target_locally(body, optimize_root):
    sk, rv, tr = body
    free = select_joints(sk)
    rw = sk.index("right_wrist")
    x, _ = forward_kinematics(sk.parents, sk.offsets, rv, tr)
    frames = np.array([40])
    tg = x[40, rw, :2][None] + [[0.08, -0.06]]
    w = 6
    r = bend_pose(rv, tr, sk.parents, sk.offsets, [rw], tg, frames, free_joints=free,
                  mode="converged", window=w, optimize_root=optimize_root)
    assert r.converged
    assert r.window == (40 - w, 40 + w + 1)
    xn, _ = forward_kinematics(sk.parents, sk.offsets, r.local_rotvec, r.root_translation)
    assert np.linalg.norm(xn[40, rw, :2] - tg[0]) < 1e-3
    assert r.control_distance[0] < 1e-3
    outside = np.r_[0:40 - w, 40 + w + 1:len(rv)]
    assert np.array_equal(r.local_rotvec[outside], rv[outside])
    assert np.array_equal(r.root_translation[outside], tr[outside])
    fixed = np.setdiff1d(np.arange(sk.n_joints), free)
    assert np.array_equal(r.local_rotvec[:, fixed], rv[:, fixed])
    assert np.array_equal(r.root_translation[:, 2], tr[:, 2])
    if not optimize_root:
        assert np.array_equal(r.root_translation, tr)
    # smooth in time: the change ramps in and out instead of jumping at the control frame
    dth = np.linalg.norm((r.local_rotvec - rv).reshape(len(rv), -1), axis=1)
    assert dth[40 - w] < dth[40] and dth[40 + w] < dth[40]


def test_bend_pose_authors_mode_moves_towards_target(body):
    sk, rv, tr = body
    lw = sk.index("left_wrist")
    x, _ = forward_kinematics(sk.parents, sk.offsets, rv, tr)
    tg = x[20, lw, :2][None] + [[0.05, 0.05]]
    r = bend_pose(rv, tr, sk.parents, sk.offsets, [lw], tg, [20], free_joints=select_joints(sk),
                  window=5)
    assert r.final_loss < r.initial_loss
    assert r.control_distance[0] < 0.2 * np.hypot(0.05, 0.05)
    assert len(r.loss_history) == 1001 and not r.converged


def test_bend_pose_bad_inputs(body):
    sk, rv, tr = body
    free = select_joints(sk)
    with pytest.raises(ConfigError, match="unknown F_theta parameter"):
        bend_pose(rv, tr, sk.parents, sk.offsets, [20], [[0, 0]], [5], free_joints=free, w=3)
    with pytest.raises(ConfigError, match="unknown bending mode"):
        bend_pose(rv, tr, sk.parents, sk.offsets, [20], [[0, 0]], [5], free_joints=free,
                  mode="exact")
    with pytest.raises(ValueError, match="frames must lie in"):
        bend_pose(rv, tr, sk.parents, sk.offsets, [20], [[0, 0]], [500], free_joints=free)
    with pytest.raises(ValueError, match="one entry per control point"):
        bend_pose(rv, tr, sk.parents, sk.offsets, [20, 21], [[0, 0]], [5], free_joints=free)
    with pytest.raises(ValueError, match="root_translation must have shape"):
        bend_pose(rv, tr[:-1], sk.parents, sk.offsets, [20], [[0, 0]], [5], free_joints=free)

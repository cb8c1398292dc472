"""The factor-graph solvers (``graph``, ``graph-window``) on simulated captures: better than the
reference where the issue asks, calibration refined, statistics and covariances reported, the
sliding window emitting each frame once after its lag, clear errors on bad input."""
from __future__ import annotations

import subprocess
import sys
import tomllib
from dataclasses import replace

import gtsam
import numpy as np
import pytest

from hops_graph.bench.corrupt import replace_with_outliers
from hops_graph.core.capture import read_capture
from hops_graph.config import resolve
from hops_graph.errors import SolverError
from hops_graph.graph.batch import solve_graph
from hops_graph.graph.config import GraphConfig
from hops_graph.graph.camera import camera_factors
from hops_graph.graph.problem import build_problem, keyframes, merge_episodes
from hops_graph.graph.smoother import FixedLagSmoother
from hops_graph.graph.window import ObjectEstimate, stream
from hops_graph.graph.lm import LMConfig, levenberg_marquardt
from hops_graph.pipeline import solve
from hops_graph.reference.registration import register

KEYS = ("head_ate_m", "e_obj_cm", "contact_gap_cm", "mpjpe_cm")


@pytest.fixture(scope="module")
def solved(drag_chair):
    cap = read_capture(drag_chair)
    out = {name: solve(cap, name) for name in ("hops", "graph", "graph-window")}
    return cap, out


@pytest.mark.slow
def test_graph_beats_the_reference_on_a_drag(solved):
    _, res = solved
    g, h = res["graph"].metrics["overall"], res["hops"].metrics["overall"]
    for key in KEYS:
        assert g[key] < h[key], (key, g[key], h[key])
    assert g["head_ate_m"] < 0.04 and g["contact_gap_cm"] < 4.0
    assert g["constraint_violation_mm"] < 1.0  # the floor factor holds the dragged chair


def test_window_comes_within_20_percent_of_the_batch(solved):
    _, res = solved
    g, w = res["graph"].metrics["overall"], res["graph-window"].metrics["overall"]
    for key in ("head_ate_m", "e_obj_cm", "contact_gap_cm"):
        assert w[key] <= 1.2 * g[key], (key, w[key], g[key])
    st = res["graph-window"].stats
    assert {"camera", "imu", "contact"} <= set(st["error_after"])
    assert sum(st["error_after"].values()) < sum(st["error_before"].values())
    assert st["warmup_s"] is not None and st["iterations"] > 0


def test_calibration_is_refined_towards_the_truth(solved):
    cap, res = solved
    cal = res["graph"].stats["calibration"]
    gt = cap.gt.calib
    reg_err = abs(cal["camera_time_offset_registration_s"] - gt.camera_time_offset)
    err = abs(cal["camera_time_offset_s"] - gt.camera_time_offset)
    # the graph's registration (method="motion") may have it within a fraction of a frame already:
    # then the graph keeps it there, else it moves it closer
    assert err < 0.02 and (err < reg_err or err < 0.25 / 30.0), (err, reg_err)
    C = np.array(cal["T_head_camera"])
    assert np.linalg.norm(C[:3, 3] - gt.T_head_camera[:3, 3]) < 0.03


def test_stats_report_every_family_before_and_after(solved):
    _, res = solved
    st = res["graph"].stats
    for fam in ("imu", "world", "link", "camera", "curvature", "contact", "hand", "floor", "anchor",
                "calibration"):
        assert fam in st["error_before"] and fam in st["error_after"], fam
    assert sum(st["error_after"].values()) < sum(st["error_before"].values())
    assert st["iterations"] >= 2 and [s["kernel"] for s in st["stages"]] == ["huber", "cauchy"]
    assert 0.5 < st["camera_inlier_share"] <= 1.0
    assert set(res["graph"].stage_times) >= {"registration", "build", "solve", "assemble"}


def test_hinge_holds_on_a_door(open_door):
    res = solve(read_capture(open_door), "graph")
    m = res.metrics["overall"]
    assert m["constraint_violation_mm"] < 1.0
    assert m["e_obj_cm"] < 2.0 and m["head_ate_m"] < 0.05


def test_marginal_covariance_of_the_object(drag_chair):
    cap = read_capture(drag_chair)
    res = solve_graph(cap, replace(GraphConfig(), covariance=True))
    cov = res.object_covariance["chair"]
    assert cov.shape == (cap.body.n_frames, 6, 6)
    assert np.allclose(cov, np.swapaxes(cov, 1, 2))
    assert np.linalg.eigvalsh(cov).min() > 0
    c = cap.contacts[0]
    inside = (cap.body.t > c.start + 1.0) & (cap.body.t < c.end - 1.0)
    before = cap.body.t < c.start - 1.0
    pos_var = np.trace(cov[:, 3:, 3:], axis1=1, axis2=2)
    # unseen while dragged: less sure than while resting in view
    assert pos_var[inside].mean() > 2.0 * pos_var[before].mean()


def test_thirty_percent_outliers_barely_move_the_head(drag_chair):
    cap = read_capture(drag_chair)
    clean = solve(cap, "graph").metrics["overall"]["head_ate_m"]
    bad = replace_with_outliers(cap, 0.3, seed=1)
    assert np.linalg.norm(bad.camera.T_world_camera[:, :3, 3] - cap.camera.T_world_camera[:, :3, 3], axis=1)[
        cap.camera.valid].__ge__(1.0).mean() == pytest.approx(0.3, abs=0.01)
    worse = solve(bad, "graph").metrics["overall"]["head_ate_m"]
    assert worse < 1.2 * clean, (clean, worse)


@pytest.mark.slow
def test_window_emits_every_keyframe_once_in_order_after_the_lag(drag_chair):
    cap = read_capture(drag_chair)
    cfg = GraphConfig()
    reg = register(cap, cfg.registration)
    p = build_problem(cap, cfg, reg)
    cams = camera_factors(p, reg.camera_time_offset_s, cfg.camera.kernel)
    seen, data_time = [], []
    factors = p.factors + cams
    objs = {name: [] for name in p.object_keys}
    for est in stream(p, factors, cfg):
        if isinstance(est, ObjectEstimate):
            objs[est.name].append(est.k)
        else:
            seen.append(est.k)
    assert seen == list(range(len(p.kf)))
    for ks in objs.values():
        assert ks == list(range(len(p.kf)))


@pytest.mark.slow
def test_window_latency_is_the_lag(drag_chair):
    """A keyframe is emitted only after data at least ``lag_s`` newer has arrived, and, after the
    warm-up and away from the interaction (held until the object is seen again), no later than
    ``lag_s + update_s``."""
    cap = read_capture(drag_chair)
    # a short warm-up and no hold after the interaction, so that most frames are "normal"
    cfg = resolve(GraphConfig(), None, ["window.warmup_min_s=3", "window.warmup_offset_sigma_s=1",
                                        "window.warmup_head_camera_sigma_m=1", "window.interaction_max_lag_s=0"])
    reg = register(cap, cfg.registration)
    p = build_problem(cap, cfg, reg)
    import hops_graph.graph.window as gw

    added = []
    orig = gw.FixedLagSmoother.add

    def spy(self, factors, values, t):
        added.append(t)
        return orig(self, factors, values, t)

    gw.FixedLagSmoother.add = spy
    stats = {}
    try:
        late, kt = [], []
        for est in stream(p, p.factors, cfg, stats):
            if not isinstance(est, ObjectEstimate):
                late.append(added[-1] - est.t)
                kt.append(est.t)
    finally:
        gw.FixedLagSmoother.add = orig
    late, kt = np.array(late), np.array(kt)
    wc = cfg.window
    assert stats["warmup_s"] is not None and stats["warmup_s"] >= wc.warmup_min_s
    end = p.kt[-1] - wc.lag_s - wc.update_s - 0.2
    c = cap.contacts[0]
    normal = (kt > p.kt[0] + stats["warmup_s"]) & (kt < end) & ((kt < c.start) | (kt > c.end))
    assert late[kt < end].min() >= wc.lag_s - 1e-9
    assert normal.sum() > 20
    assert late[normal].max() <= wc.lag_s + wc.update_s + 0.2


def test_fixed_lag_smoother_matches_the_batch_on_a_linear_chain():
    """Translation-only Pose3 chain with priors: marginalization is exact, so the window's final
    estimate of its newest poses equals the batch solution (the known optimum)."""
    rng = np.random.default_rng(3)
    n, lag = 60, 1.0
    between = gtsam.noiseModel.Diagonal.Sigmas([1e-3] * 3 + [0.05] * 3)
    prior = gtsam.noiseModel.Diagonal.Sigmas([1e-3] * 3 + [0.1] * 3)
    key = [int(gtsam.symbol("r", i)) for i in range(n)]
    factors, values, times = [], {}, []
    for i in range(n):
        z = np.array([0.1 * i, 0.0, 0.0]) + rng.normal(scale=0.1, size=3)
        factors.append((gtsam.PriorFactorPose3(key[i], gtsam.Pose3(gtsam.Rot3(), z), prior), 0.1 * i))
        if i:
            step = np.array([0.1, 0.0, 0.0]) + rng.normal(scale=0.05, size=3)
            factors.append((gtsam.BetweenFactorPose3(key[i - 1], key[i], gtsam.Pose3(gtsam.Rot3(), step), between),
                            0.1 * i))
        values[key[i]] = gtsam.Pose3()
    batch_g = gtsam.NonlinearFactorGraph()
    batch_v = gtsam.Values()
    for f, _ in factors:
        batch_g.add(f)
    for k, v in values.items():
        batch_v.insert(k, v)
    batch = levenberg_marquardt(batch_g, batch_v, LMConfig(relative_error_tol=1e-12, absolute_error_tol=1e-14)).values
    last_use = {}
    for f, t in factors:
        for k in f.keys():
            last_use[int(k)] = max(last_use.get(int(k), -1.0), t)
    sm = FixedLagSmoother(lag, LMConfig(relative_error_tol=1e-12, absolute_error_tol=1e-14), last_use)
    for i in range(n):
        t = 0.1 * i
        sm.add([f for f, ft in factors if abs(ft - t) < 1e-9], {key[i]: values[key[i]]}, t)
        sm.update(t)
    sm.flush()
    assert len(sm.final) > 30  # the window did marginalize
    last = sm.values.atPose3(key[-1]).translation()
    np.testing.assert_allclose(last, batch.atPose3(key[-1]).translation(), atol=1e-6)


def test_keyframes_hold_contact_ends_and_the_last_frame():
    t = np.arange(0, 601) / 60.0
    kf = keyframes(t, 10.0, [13, 377])
    assert kf[0] == 0 and kf[-1] == 600 and 13 in kf and 377 in kf
    assert np.all(np.diff(kf) <= 6)


def test_overlapping_contacts_form_one_episode(drag_chair):
    cap = read_capture(drag_chair)
    c = cap.contacts[0]
    from hops_graph.core.capture import ContactInterval

    cap2 = replace(cap, contacts=[ContactInterval(c.object, c.start, c.end - 1.0, "left"),
                                  ContactInterval(c.object, c.start + 0.5, c.end, "right")])
    eps = merge_episodes(cap2)["chair"]
    assert len(eps) == 1 and eps[0].intervals == [0, 1]


def test_no_gated_camera_is_a_clear_error(drag_chair, tmp_path):
    cap = read_capture(drag_chair)
    cap.camera.confidence[:] = np.minimum(cap.camera.confidence, 0.3)
    with pytest.raises(SolverError, match=r"camera.npz: no camera localization has confidence >= 0.5"):
        solve_graph(cap, GraphConfig())


@pytest.mark.slow
def test_cli_run_saves_the_resolved_config_and_refuses_a_bad_key(drag_chair, tmp_path):
    out = tmp_path / "res"
    r = subprocess.run([sys.executable, "-m", "hops_graph.cli", "run", str(drag_chair), "--solver", "graph",
                        "--out", str(out), "--set", "camera.kernel=huber", "--set", "imu.heading_deg_per_sqrt_s=0.4"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    cfg = tomllib.loads((out / "config.toml").read_text())
    assert cfg["camera"]["kernel"] == "huber" and cfg["imu"]["heading_deg_per_sqrt_s"] == 0.4
    r = subprocess.run([sys.executable, "-m", "hops_graph.cli", "run", str(drag_chair), "--solver", "graph",
                        "--out", str(tmp_path / "bad"), "--set", "camera.kernel=tukey"], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "camera.kernel" in r.stderr
    assert not (tmp_path / "bad").exists()


def test_config_types_are_checked():
    cfg = resolve(GraphConfig(), None, ["window.lag_s=3", "objects.anchor_mode=cluster"])
    assert cfg.window.lag_s == 3.0 and cfg.objects.anchor_mode == "cluster"


def test_cluster_anchor_mode_solves(drag_chair):
    cap = read_capture(drag_chair)
    m = solve(cap, "graph", resolve(GraphConfig(), None, ["objects.anchor_mode=cluster"])).metrics["overall"]
    assert m["e_obj_cm"] < 1.5

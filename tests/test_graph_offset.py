"""The time offset's exact model (``camera.offset_model = "reattach"``, hops_graph.graph.offset):
the first-order camera factor is wrong far from its attachment and exact once re-attached; on a
tiny problem with a known optimum (a nodding, turning head, localizations five camera frames off)
re-attachment recovers the offset where the first-order model stops short; the loop stops when
the offset settles or at its cap; the batch solver reports the re-attachments only when asked."""
from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors import camera as f_camera
from hops_graph.config import resolve
from hops_graph.core.capture import read_capture
from hops_graph.core.geometry import interpolate_poses, make_pose, nearest_index, rotvec_to_matrix
from hops_graph.graph.batch import solve_graph
from hops_graph.graph.camera import body_twist
from hops_graph.graph.config import GraphConfig
from hops_graph.graph.lm import levenberg_marquardt
from hops_graph.graph.offset import camera_frame_s, settle

FRAME_S = 1.0 / 30.0
TAU_TRUE = 0.12
C_TRUE = gtsam.Pose3(gtsam.Rot3.Expmap([0.05, -0.1, 0.02]), [0.08, 0.0, 0.06])
KEY_C, KEY_TAU, KEY_H0 = 1, 2, 100


def head_track():
    """A head sampled at 60 Hz for 4 s that nods (0.3 rad at 1.5 Hz), turns (0.5 rad at 0.4 Hz) and
    bobs while it walks: far from a constant twist over a few camera frames."""
    t = np.arange(0.0, 4.0 + 1e-9, 1.0 / 60.0)
    rv = np.column_stack([0.3 * np.sin(2 * np.pi * 1.5 * t), 0.1 * np.sin(2 * np.pi * 0.7 * t),
                          0.5 * np.sin(2 * np.pi * 0.4 * t)])
    p = np.column_stack([0.8 * t, 0.2 * np.sin(2 * np.pi * 0.5 * t), 1.6 + 0.03 * np.sin(2 * np.pi * 2 * t)])
    return t, make_pose(rotvec_to_matrix(rv), p)


class Tiny:
    """Head keyframes at 10 Hz fixed by tight priors, X^IC known, the offset free (loose prior
    around the start); camera localizations at 30 Hz made at the true offset."""

    def __init__(self, tau_start: float):
        self.t, self.T = head_track()
        self.kf = np.arange(0, len(self.t), 6)
        self.tc = np.arange(0.5, 3.3, FRAME_S)
        self.Z = interpolate_poses(self.t, self.T, self.tc + TAU_TRUE) @ C_TRUE.matrix()
        self.fixed = []
        for k, f in enumerate(self.kf):
            self.fixed.append(gtsam.PriorFactorPose3(KEY_H0 + k, gtsam.Pose3(self.T[f]),
                                                     gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
        self.fixed.append(gtsam.PriorFactorPose3(KEY_C, C_TRUE, gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
        self.fixed.append(gtsam.PriorFactorVector(KEY_TAU, np.array([tau_start]),
                                                  gtsam.noiseModel.Isotropic.Sigma(1, 10.0)))
        self.values = gtsam.Values()
        for k, f in enumerate(self.kf):
            self.values.insert(KEY_H0 + k, gtsam.Pose3(self.T[f]))
        self.values.insert(KEY_C, C_TRUE)
        self.values.insert(KEY_TAU, np.array([tau_start]))

    def attach(self, tau: float) -> list:
        tb = self.tc + tau
        k = nearest_index(self.t[self.kf], tb)
        D0 = np.linalg.solve(self.T[self.kf[k]], interpolate_poses(self.t, self.T, tb))
        xi = body_twist(self.t, self.T, tb)
        noise = gtsam.noiseModel.Isotropic.Sigma(6, 0.01)
        return [f_camera.camera_factor(KEY_H0 + int(k[j]), KEY_C, KEY_TAU, self.Z[j], D0[j], xi[j], tau, noise)
                for j in range(len(tb))]

    def solve(self, cams: list, values):
        g = gtsam.NonlinearFactorGraph()
        for f in self.fixed + cams:
            g.add(f)
        return levenberg_marquardt(g, values)


def test_first_order_factor_is_wrong_far_from_its_attachment_and_exact_once_reattached():
    tiny = Tiny(TAU_TRUE)
    v = tiny.values
    v.update(KEY_TAU, np.array([TAU_TRUE]))
    far = tiny.attach(TAU_TRUE + 5 * FRAME_S)
    err_far = max(np.abs(f.unwhitenedError(v)).max() for f in far)
    err_at = max(np.abs(f.unwhitenedError(v)).max() for f in tiny.attach(TAU_TRUE))
    assert err_far > 1e-3          # the first-order term does not reach five frames back
    assert err_at < 1e-3           # attached at the truth: zero up to the twist's sampling


def test_reattachment_recovers_an_offset_five_frames_off():
    tau_start = TAU_TRUE + 5 * FRAME_S
    tiny = Tiny(tau_start)
    first = tiny.solve(tiny.attach(tau_start), tiny.values)
    tau_first = float(first.values.atVector(KEY_TAU)[0])
    res, cams, records = settle(tiny.attach, tiny.solve, first, tau_start, KEY_TAU, 0.25 * FRAME_S, 4, "cauchy")
    tau = float(res.values.atVector(KEY_TAU)[0])
    assert records and cams is not None
    assert abs(tau - TAU_TRUE) < 0.05 * FRAME_S, (tau, TAU_TRUE)
    assert abs(tau - TAU_TRUE) < abs(tau_first - TAU_TRUE), (tau, tau_first)
    assert records[0]["attached_s"] == tau_start and records[0]["reattached_s"] == tau_first
    for a, b in zip(records, records[1:]):
        assert b["attached_s"] == a["reattached_s"] and b["reattached_s"] == a["after_s"]
    moved = [abs(r["reattached_s"] - r["attached_s"]) for r in records]
    assert moved[-1] > 0.25 * FRAME_S and len(records) <= 4


def test_settle_stops_when_settled_and_at_its_cap():
    tau_start = TAU_TRUE + 5 * FRAME_S
    tiny = Tiny(tau_start)
    first = tiny.solve(tiny.attach(tau_start), tiny.values)
    res, cams, records = settle(tiny.attach, tiny.solve, first, tau_start, KEY_TAU, 0.25 * FRAME_S, 1)
    assert len(records) == 1 and cams is not None
    tau_first = float(first.values.atVector(KEY_TAU)[0])
    res, cams, records = settle(tiny.attach, tiny.solve, first, tau_first, KEY_TAU, 0.25 * FRAME_S, 4)
    assert records == [] and cams is None and res is first
    res, cams, records = settle(tiny.attach, tiny.solve, first, tau_start, KEY_TAU, 0.25 * FRAME_S, 0)
    assert records == [] and res is first


def test_camera_frame_period():
    assert camera_frame_s(np.arange(10) / 30.0) == pytest.approx(1 / 30.0)
    assert camera_frame_s(np.array([1.0, np.nan, 1.1, 1.2])) == pytest.approx(0.1)
    assert camera_frame_s(np.array([5.0])) == pytest.approx(1 / 30.0)


def test_offset_model_config():
    assert GraphConfig().camera.offset_model == "first_order"
    cfg = resolve(GraphConfig(), None, ["camera.offset_model=reattach", "camera.offset_reattach_frames=0.5"])
    assert cfg.camera.offset_model == "reattach" and cfg.camera.offset_reattach_frames == 0.5
    with pytest.raises(Exception):
        resolve(GraphConfig(), None, ["camera.offset_model=exact"])


def test_batch_reports_reattachments_only_when_asked(drag_chair):
    cap = read_capture(drag_chair)
    cfg = resolve(GraphConfig(), None, ["camera.offset_model=reattach", "camera.offset_reattach_frames=0.01"])
    res = solve_graph(cap, cfg)
    recs = res.stats.extra["offset_reattachments"]
    assert isinstance(recs, list) and len(recs) <= 2 * cfg.camera.offset_reattach_max
    for r in recs:
        assert r["stage"] in ("huber", "cauchy") and np.isfinite(r["after_s"])
    assert abs(res.stats.calibration.camera_time_offset_s - recs[-1]["after_s"]) < 1e-12 if recs else True


def test_reattach_settings_are_validated():
    from hops_graph.errors import ConfigError
    from hops_graph.graph.config import CameraConfig

    with pytest.raises(ConfigError, match="offset_reattach_frames"):
        CameraConfig(offset_reattach_frames=0.0)
    with pytest.raises(ConfigError, match="offset_reattach_max"):
        CameraConfig(offset_reattach_max=-1)

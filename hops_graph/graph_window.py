"""The sliding-window factor-graph solver (``graph-window``): the same graph, streamed.

The variables and factors of :func:`hops_graph.graph_problem.build_problem`, each stamped with
a body time, are fed keyframe by keyframe into ``gtsam.IncrementalFixedLagSmoother`` (ISAM2 over
the last ``window.lag_s`` seconds; its cost per step is flat in the capture's length). Long-lived
variables (X^WZ, X^IC, the time offset, an object's resting pose, a contact point) stay in the
window as long as new factors reach them: every key of a new factor is re-stamped with the step's
time. A keyframe's estimate is emitted the step before any of its variables would be
marginalized, and never revised afterwards: what :func:`stream` yields is what a live consumer
would get ``lag_s`` seconds after the fact. New variables start from the previous estimate
carried by the IMU's relative motion (causal); the initial guess of an object's first resting
pose is the DBSCAN mean of that rest span's localizations (the only non-causal input, a guess
the anchors then refine).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from .capture import Capture
from .errors import SolverError
from .graph import assemble, calibration_stats, check_inputs
from .graph_config import GraphConfig
from .graph_problem import Problem, build_problem, camera_factors
from .registration import register
from .result import SolveResult
from .solvers import Solver

log = logging.getLogger(__name__)


@dataclass
class KeyframeEstimate:
    """What the window emits for keyframe ``k`` (body frame ``frame``, time ``t`` s): the root
    pose (4,4) in W, each object's pose (4,4) and each (interval, hand)'s offset (3,) m."""

    k: int
    frame: int
    t: float
    root: np.ndarray
    objects: dict[str, np.ndarray]
    offsets: dict[tuple[int, str], np.ndarray]


class _Window:
    def __init__(self, p: Problem, factors, cfg: GraphConfig):
        import gtsam

        self.p = p
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(cfg.window.relinearize_threshold)
        params.relinearizeSkip = max(1, cfg.window.relinearize_skip)
        self.lag = float(cfg.window.lag_s)
        self.smoother = gtsam.IncrementalFixedLagSmoother(self.lag, params)
        order = np.argsort([f.time for f in factors], kind="stable")
        self.factors = [factors[i] for i in order]
        self.ftimes = np.array([f.time for f in self.factors])
        self.last_ts: dict[int, float] = {}
        self.inserted: set[int] = set()
        self.step_times: list[float] = []
        # the keys of each keyframe whose marginalization ends its estimate
        K = len(p.kf)
        self.kf_keys: list[list[int]] = [[int(p.root_keys[k])] for k in range(K)]
        for keys in p.object_keys.values():
            for k in range(K):
                if int(keys[k]) in p.variables and p.variables[int(keys[k])].key >= 0:
                    self.kf_keys[k].append(int(keys[k]))
        for keys in p.offset_keys.values():
            for k in np.flatnonzero(keys >= 0):
                self.kf_keys[k].append(int(keys[k]))
        # keys used again later than the window reaches stay in it until their last use
        last_use: dict[int, float] = {}
        for f in self.factors:
            for key in f.factor.keys():
                last_use[int(key)] = max(last_use.get(int(key), -np.inf), f.time)
        self.last_use = last_use
        self.long_lived: set[int] = set()

    # causal initial values --------------------------------------------------------------
    def _estimate(self, key: int, kind: str = "pose"):
        if kind == "pose":
            return self.smoother.calculateEstimatePose3(key)
        if kind == "point":
            return np.asarray(self.smoother.calculateEstimatePoint3(key))
        return np.asarray(self.smoother.calculateEstimateVector(key))

    def _initial(self, key: int, k: int):
        import gtsam

        p = self.p
        var = p.variables[key]
        sym = gtsam.Symbol(key)
        c = chr(sym.chr())
        if c == "r" and k > 0 and int(p.root_keys[k - 1]) in self.inserted:
            prev = self._estimate(int(p.root_keys[k - 1]))
            return prev.compose(gtsam.Pose3(np.linalg.solve(p.Tz_root[p.kf[k - 1]], p.Tz_root[p.kf[k]])))
        if c == "h":
            kk = int(np.searchsorted(p.head_keys, key)) if False else int(sym.index())
            root_key = int(p.root_keys[kk])
            root = self._cache.get(root_key) or (self._estimate(root_key) if root_key in self.inserted else None)
            if root is not None:
                return root.compose(gtsam.Pose3(np.linalg.solve(p.Tz_root[p.kf[kk]], p.Tz_head[p.kf[kk]])))
        if c in ("o", "s") and k > 0:
            for keys in p.object_keys.values():
                if keys[k] == key and int(keys[k - 1]) in self.inserted and keys[k - 1] != key:
                    return self._estimate(int(keys[k - 1]))
        return var.value

    def step(self, k: int, t_lo: float, t_hi: float) -> None:
        import gtsam

        p = self.p
        lo = int(np.searchsorted(self.ftimes, t_lo, side="right")) if np.isfinite(t_lo) else 0
        hi = int(np.searchsorted(self.ftimes, t_hi, side="right"))
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        stamps: dict[int, float] = {}
        self._cache: dict[int, object] = {}
        new_keys = []
        for f in self.factors[lo:hi]:
            for key in f.factor.keys():
                key = int(key)
                if key not in self.inserted and key not in self._cache:
                    new_keys.append(key)
                    self._cache[key] = None
                stamps[key] = t_hi
            graph.add(f.factor)
        # roots first, so heads and contact points start from them
        new_keys.sort(key=lambda q: {"r": 0, "h": 1}.get(chr(gtsam.Symbol(q).chr()), 2))
        for key in new_keys:
            v = self._initial(key, k)
            if chr(gtsam.Symbol(key).chr()) == "c":
                v = self._contact_point(key, k, values)
            self._cache[key] = v
            values.insert(key, v)
        self.long_lived.update(q for q in stamps if self.last_use.get(q, -np.inf) > t_hi + self.lag * 0.5)
        for q in list(self.long_lived):
            if self.last_use[q] < t_hi:
                self.long_lived.discard(q)
            else:
                stamps[q] = t_hi
        t0 = time.perf_counter()
        self.smoother.update(graph, values, stamps)
        self.step_times.append(time.perf_counter() - t0)
        self.inserted.update(new_keys)
        self.last_ts.update(stamps)

    def _contact_point(self, key: int, k: int, values):
        """A contact point starts where the hand is, in the object's frame, at its first keyframe."""
        p = self.p
        for f in self.factors:
            if f.family == "contact" and int(f.factor.keys()[2]) == key:
                kr, ko = int(f.factor.keys()[0]), int(f.factor.keys()[1])
                R = values.atPose3(kr) if values.exists(kr) else self._estimate(kr)
                O = values.atPose3(ko) if values.exists(ko) else self._estimate(ko)
                T0 = p.variables[kr].value
                c0 = p.variables[key].value
                # the builder's guess, moved from its initial root/object to the current ones
                hand_w = T0.transformFrom(p.variables[ko].value.transformTo(c0)) if False else None
                h = p.variables[kr].value.transformTo(p.variables[ko].value.transformFrom(c0))
                return np.asarray(O.transformTo(R.transformFrom(h)), np.float64)
        return p.variables[key].value

    def emit(self, k: int) -> KeyframeEstimate:
        p = self.p
        root = self._estimate(int(p.root_keys[k])).matrix()
        objs = {name: self._estimate(int(keys[k])).matrix() for name, keys in p.object_keys.items()}
        offs = {ik: (np.asarray(self._estimate(int(keys[k]), "point")) if keys[k] >= 0 else np.zeros(3))
                for ik, keys in p.offset_keys.items()}
        return KeyframeEstimate(k, int(p.kf[k]), float(p.kt[k]), root, objs, offs)


def stream(p: Problem, factors, cfg: GraphConfig) -> Iterator[KeyframeEstimate]:
    """Feed the problem keyframe by keyframe; yield each keyframe's estimate once, the step before
    it leaves the window (and the rest at the end)."""
    w = _Window(p, factors, cfg)
    K = len(p.kf)
    emitted = 0
    t_prev = -np.inf
    for k in range(K):
        w.step(k, t_prev, float(p.kt[k]))
        t_prev = float(p.kt[k])
        thr = (float(p.kt[k + 1]) if k + 1 < K else np.inf) - w.lag
        while emitted <= k and min(w.last_ts.get(q, np.inf) for q in w.kf_keys[emitted]) <= thr + 1e-9:
            yield w.emit(emitted)
            emitted += 1
    while emitted < K:
        yield w.emit(emitted)
        emitted += 1
    stream.last_window = w  # for statistics of the last run


def solve_window(capture: Capture, cfg: GraphConfig) -> SolveResult:
    check_inputs(capture, cfg)
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    reg = register(capture, cfg.registration)
    t1 = time.perf_counter()
    times["registration"] = t1 - t0
    p = build_problem(capture, cfg, reg)
    cams = camera_factors(p, float(reg.camera_time_offset_s), cfg.camera.kernel)
    if not cams:
        raise SolverError(f"{capture.path or capture.meta.name}/camera.npz: no gated camera localization falls "
                          f"inside the body recording at the registered time offset")
    t2 = time.perf_counter()
    times["build"] = t2 - t1
    K = len(p.kf)
    root_kf = np.zeros((K, 4, 4))
    obj_kf = {name: np.zeros((K, 4, 4)) for name in p.object_keys}
    offs = {ik: np.zeros((K, 3)) for ik in p.offset_keys}
    for est in stream(p, p.factors + cams, cfg):
        root_kf[est.k] = est.root
        for name, T in est.objects.items():
            obj_kf[name][est.k] = T
        for ik, d in est.offsets.items():
            offs[ik][est.k] = d
    w = stream.last_window
    t3 = time.perf_counter()
    times["solve"] = t3 - t2
    final = w.smoother.calculateEstimate()
    duration = float(capture.body.t[-1] - capture.body.t[0])
    st = np.array(w.step_times)
    stats = {"keyframes": K, "variables": len(p.variables), "camera_factors": len(cams),
             "lag_s": cfg.window.lag_s, "steps": len(st), "step_ms_mean": float(1e3 * st.mean()),
             "step_ms_max": float(1e3 * st.max()), "realtime_factor": duration / max(times["solve"], 1e-9),
             "calibration": calibration_stats(p, final) if final.exists(p.key_offset) else None,
             "registration": {"estimated": list(reg.estimated)}}
    C = final.atPose3(p.key_head_camera).matrix() if final.exists(p.key_head_camera) else reg.T_head_camera
    out = assemble(p, "graph-window", root_kf, obj_kf, offs, C, stats, times)
    times["assemble"] = time.perf_counter() - t3
    return out


WINDOW_SOLVER = Solver("graph-window", GraphConfig, solve_window,
                       "the factor graph over a sliding window (ISAM2 fixed-lag smoother), streamable")

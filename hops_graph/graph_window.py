"""The sliding-window factor-graph solver (``graph-window``): the same graph, streamed.

The variables and factors of :func:`hops_graph.graph_problem.build_problem`, each stamped with
a body time, are fed in time order into :class:`FixedLagSmoother`: every ``window.update_s``
seconds of data the window (the last ``window.lag_s`` seconds, plus the long-lived variables:
X^WZ, X^IC, the time offset, an object's resting pose and a contact point while factors still
reach them) is solved by the Python-driven Levenberg-Marquardt of :mod:`hops_graph.lm`, then the
variables older than the lag are marginalized: the factors on them are linearized at the
current estimate, the variables eliminated, and what remains on the separator stays in the
window as ``gtsam.LinearContainerFactor`` (first-estimate Jacobians). The cost per update
depends on the window only, so the whole run is linear in the capture's length.

This is the equivalent of ``gtsam.IncrementalFixedLagSmoother`` that the issue allows: the
4.3.0 wheel's smoother stops on this graph with "Asking to remove variables from the variable
index that are not unused" when it marginalizes keyframes near a contact (the marginalization
bugs fixed upstream after 4.3.0, borglab/gtsam pull requests 1890, 2474 and 2749).

A keyframe's estimate is emitted when its root pose is marginalized and never revised: what
:func:`stream` yields is what a live consumer would get ``lag_s`` to ``lag_s + update_s``
seconds after the fact. New variables start from the current estimate carried by the IMU's
relative motion (causal); the initial guess of an object's first resting pose is the DBSCAN
mean of that rest span's localizations (the only non-causal input, a guess the anchors refine).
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
from .lm import LMConfig, levenberg_marquardt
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


class FixedLagSmoother:
    """A fixed-lag smoother over GTSAM factors: Levenberg-Marquardt on the window, marginalization
    into linear container factors. ``last_use``: for each key, the time of the last factor that
    will reach it (a key is kept, however old, until then)."""

    def __init__(self, lag_s: float, lm: LMConfig, last_use: dict[int, float]):
        import gtsam

        self.lag = float(lag_s)
        self.lm = lm
        self.last_use = last_use
        self.values = gtsam.Values()
        self.factors: dict[int, object] = {}
        self.key_factors: dict[int, set[int]] = {}
        self.stamp: dict[int, float] = {}
        self.final: dict[int, object] = {}
        self._next = 0
        self.update_times: list[float] = []
        self.iterations = 0

    def _add_factor(self, f) -> None:
        fid = self._next
        self._next += 1
        self.factors[fid] = f
        for key in f.keys():
            self.key_factors.setdefault(int(key), set()).add(fid)

    def add(self, factors, values: dict[int, object], t: float) -> None:
        for key, v in values.items():
            self.values.insert(key, v)
        for f in factors:
            self._add_factor(f)
            for key in f.keys():
                self.stamp[int(key)] = t

    def estimate(self, key: int):
        return self.final[key] if key in self.final else _read(self.values, key)

    def update(self, t: float) -> list[int]:
        """Solve the window, then marginalize what is older than ``t - lag`` and no longer
        reached; returns the marginalized keys."""
        import gtsam

        t0 = time.perf_counter()
        graph = gtsam.NonlinearFactorGraph()
        for f in self.factors.values():
            graph.add(f)
        res = levenberg_marquardt(graph, self.values, self.lm)
        self.values = res.values
        self.iterations += res.iterations
        old = [k for k, ts in self.stamp.items() if ts < t - self.lag and self.last_use.get(k, -np.inf) < t]
        if old:
            self._marginalize(old)
        self.update_times.append(time.perf_counter() - t0)
        return old

    def flush(self) -> None:
        import gtsam

        graph = gtsam.NonlinearFactorGraph()
        for f in self.factors.values():
            graph.add(f)
        self.values = levenberg_marquardt(graph, self.values, self.lm).values

    def _marginalize(self, keys: list[int]) -> None:
        import gtsam

        ids = set().union(*(self.key_factors.get(k, set()) for k in keys))
        sub = gtsam.NonlinearFactorGraph()
        for i in ids:
            sub.add(self.factors[i])
        for k in keys:
            self.final[k] = _read(self.values, k)
        if ids:
            lin = sub.linearize(self.values)
            order = gtsam.Ordering()
            for k in keys:
                if k in self.key_factors:
                    order.push_back(k)
            _, rest = lin.eliminatePartialSequential(order)
        for i in ids:
            for key in self.factors[i].keys():
                self.key_factors[int(key)].discard(i)
            del self.factors[i]
        for k in keys:
            self.values.erase(k)
            self.stamp.pop(k, None)
            self.key_factors.pop(k, None)
        if ids:
            for j in range(rest.size()):
                f = rest.at(j)
                if f is None or len(f.keys()) == 0:
                    continue
                lp = gtsam.Values()
                for key in f.keys():
                    lp.insert(int(key), _read(self.values, int(key)))
                self._add_factor(gtsam.LinearContainerFactor(f, lp))


def _read(values, key: int):
    import gtsam

    c = chr(gtsam.Symbol(key).chr())
    if c in ("c", "d"):
        return np.asarray(values.atPoint3(key), np.float64)
    if c == "t":
        return np.asarray(values.atVector(key), np.float64)
    return values.atPose3(key)


class _Initializer:
    """Causal initial values for the variables a stream step introduces."""

    def __init__(self, p: Problem, smoother: FixedLagSmoother, factors):
        self.p = p
        self.s = smoother
        self.contact_of = {}
        for f in factors:
            if f.family == "contact":
                keys = [int(k) for k in f.factor.keys()]
                self.contact_of.setdefault(keys[2], keys)
        self.kindex = {}
        for k in range(len(p.kf)):
            self.kindex[int(p.root_keys[k])] = k
            self.kindex[int(p.head_keys[k])] = k

    def _known(self, key: int, new: dict):
        if key in new:
            return new[key]
        if key in self.s.final or self.s.values.exists(key):
            return self.s.estimate(key)
        return None

    def value(self, key: int, new: dict):
        import gtsam

        p = self.p
        c = chr(gtsam.Symbol(key).chr())
        var = p.variables[key].value
        if c == "r":
            k = self.kindex[key]
            prev = self._known(int(p.root_keys[k - 1]), new) if k > 0 else None
            if prev is not None:
                return prev.compose(gtsam.Pose3(np.linalg.solve(p.Tz_root[p.kf[k - 1]], p.Tz_root[p.kf[k]])))
        elif c == "h":
            k = self.kindex[key]
            root = self._known(int(p.root_keys[k]), new)
            if root is not None:
                return root.compose(gtsam.Pose3(np.linalg.solve(p.Tz_root[p.kf[k]], p.Tz_head[p.kf[k]])))
        elif c in ("o", "s"):
            for keys in p.object_keys.values():
                idx = np.flatnonzero(keys == key)
                if len(idx) and idx[0] > 0 and keys[idx[0] - 1] != key:
                    prev = self._known(int(keys[idx[0] - 1]), new)
                    if prev is not None:
                        return prev
        elif c == "c" and key in self.contact_of:
            kr, ko = self.contact_of[key][:2]
            R, O = self._known(kr, new), self._known(ko, new)
            if R is not None and O is not None:
                h = p.variables[kr].value.transformTo(p.variables[ko].value.transformFrom(var))
                return np.asarray(O.transformTo(R.transformFrom(h)), np.float64)
        return var


def stream(p: Problem, factors, cfg: GraphConfig, stats: dict | None = None) -> Iterator[KeyframeEstimate]:
    """Feed the problem in time order; yield each keyframe's estimate once, when it leaves the
    window (the rest at the end). ``stats``, when given, receives the run's figures."""
    import gtsam

    wc = cfg.window
    order = np.argsort([f.time for f in factors], kind="stable")
    factors = [factors[i] for i in order]
    ftimes = np.array([f.time for f in factors])
    last_use: dict[int, float] = {}
    for f in factors:
        for key in f.factor.keys():
            last_use[int(key)] = max(last_use.get(int(key), -np.inf), f.time)
    sm = FixedLagSmoother(wc.lag_s, replace_lm(cfg.lm, wc.iterations), last_use)
    init = _Initializer(p, sm, factors)
    K = len(p.kf)
    root_k = {int(p.root_keys[k]): k for k in range(K)}
    emitted = np.zeros(K, bool)
    known: set[int] = set()
    lo = 0
    next_update = float(p.kt[0]) + wc.update_s

    def emit(k: int) -> KeyframeEstimate:
        objs = {name: sm.estimate(int(keys[k])).matrix() for name, keys in p.object_keys.items()}
        offs = {ik: (np.asarray(sm.estimate(int(keys[k]))) if keys[k] >= 0 else np.zeros(3))
                for ik, keys in p.offset_keys.items()}
        emitted[k] = True
        return KeyframeEstimate(k, int(p.kf[k]), float(p.kt[k]), sm.estimate(int(p.root_keys[k])).matrix(),
                                objs, offs)

    for k in range(K):
        t = float(p.kt[k])
        hi = int(np.searchsorted(ftimes, t, side="right"))
        new: dict[int, object] = {}
        batch = factors[lo:hi]
        lo = hi
        fresh = sorted({int(q) for f in batch for q in f.factor.keys()} - known,
                       key=lambda q: {"r": 0, "h": 1}.get(chr(gtsam.Symbol(q).chr()), 2))
        for q in fresh:
            new[q] = init.value(q, new)
        known.update(fresh)
        sm.add([f.factor for f in batch], new, t)
        if t >= next_update or k == K - 1:
            next_update = t + wc.update_s
            for q in sm.update(t) if k < K - 1 else []:
                if q in root_k:
                    yield emit(root_k[q])
    sm.flush()
    for k in np.flatnonzero(~emitted):
        yield emit(int(k))
    if stats is not None:
        ut = np.array(sm.update_times) if sm.update_times else np.zeros(1)
        stats.update({"updates": len(sm.update_times), "update_ms_mean": float(1e3 * ut.mean()),
                      "update_ms_max": float(1e3 * ut.max()), "iterations": sm.iterations,
                      "window_factors_end": len(sm.factors)})
        stats["_smoother"] = sm


def replace_lm(lm: LMConfig, iterations: int) -> LMConfig:
    from dataclasses import replace

    return replace(lm, max_iterations=iterations)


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
    run: dict = {}
    for est in stream(p, p.factors + cams, cfg, run):
        root_kf[est.k] = est.root
        for name, T in est.objects.items():
            obj_kf[name][est.k] = T
        for ik, d in est.offsets.items():
            offs[ik][est.k] = d
    sm = run.pop("_smoother")
    t3 = time.perf_counter()
    times["solve"] = t3 - t2
    duration = float(capture.body.t[-1] - capture.body.t[0])
    stats = {"keyframes": K, "variables": len(p.variables), "camera_factors": len(cams),
             "lag_s": cfg.window.lag_s, "update_s": cfg.window.update_s,
             "realtime_factor": duration / max(times["solve"], 1e-9),
             "registration": {"estimated": list(reg.estimated)}, **run}
    import gtsam

    final = gtsam.Values(sm.values)
    for key in (p.key_offset, p.key_head_camera, p.key_world):
        if not final.exists(key):
            final.insert(key, sm.estimate(key))
    stats["calibration"] = calibration_stats(p, final)
    out = assemble(p, "graph-window", root_kf, obj_kf, offs, final.atPose3(p.key_head_camera).matrix(), stats, times)
    times["assemble"] = time.perf_counter() - t3
    return out


WINDOW_SOLVER = Solver("graph-window", GraphConfig, solve_window,
                       "the factor graph over a sliding window (fixed-lag smoother), streamable")

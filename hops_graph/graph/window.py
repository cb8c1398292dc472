"""The sliding-window factor-graph solver (``graph-window``): the same graph, streamed.

The variables and factors of :func:`hops_graph.graph.problem.build_problem`, each stamped with
a body time, are fed in time order into :class:`FixedLagSmoother`: every ``window.update_s``
seconds of data the window (the last ``window.lag_s`` seconds, plus the long-lived variables:
X^WZ, X^IC, the time offset, an object's resting pose and a contact point while factors still
reach them) is solved by the Python-driven Levenberg-Marquardt of :mod:`hops_graph.graph.lm`, then the
variables older than the lag are marginalized: the factors on them are linearized at the
current estimate, the variables eliminated, and what remains on the separator stays in the
window as ``gtsam.LinearContainerFactor`` (first-estimate Jacobians). The cost per update
depends on the window only, so the whole run is linear in the capture's length.

This is the equivalent of ``gtsam.IncrementalFixedLagSmoother`` that the issue allows: the
4.3.0 wheel's smoother stops on this graph with "Asking to remove variables from the variable
index that are not unused" when it marginalizes keyframes near a contact (the marginalization
bugs fixed upstream after 4.3.0, borglab/gtsam pull requests 1890, 2474 and 2749).

A keyframe's body estimate is emitted once its own variables are marginalized and never revised;
an object's pose once the variable that holds it is (a resting object's pose once for its whole
rest span, when that span has closed and left the window):
what :func:`stream` yields is what a live consumer would get ``lag_s`` to ``lag_s + update_s``
seconds after the fact; the first estimates wait until the camera-IMU time offset and X^IC's
translation are known (marginal sigmas below ``warmup_offset_sigma_s`` and
``warmup_head_camera_sigma_m``: on a straight walk a camera offset, a time shift and a shifted
head look alike, a turn tells them apart), between ``warmup_min_s`` and ``warmup_max_s``
of data, with one solve to convergence at the end of the warm-up; and the frames of an interaction wait
until the object has been seen at rest after it (``WindowConfig``). New variables start from the current estimate carried by the IMU's
relative motion (causal); the initial guess of an object's first resting pose is the DBSCAN
mean of that rest span's localizations (the only non-causal input, a guess the anchors refine).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from ..core.capture import Capture
from .batch import assemble, calibration_stats, family_errors, family_graphs, prepare, solver_stage
from .config import GraphConfig
from .keys import CONTACT_POINT, HEAD, OBJECT, REST, ROOT, letter
from .keys import read as read_key
from .camera import camera_factors, gated_inside
from .problem import Problem
from .lm import LMConfig
from .smoother import FixedLagSmoother
from ..result import SolveResult
from ..stats import RegistrationInfo, SolveStats
from ..solvers import Solver

log = logging.getLogger(__name__)


@dataclass
class KeyframeEstimate:
    """The body at keyframe ``k`` (body frame ``frame``, time ``t`` s): the root pose (4,4) in W
    and each (interval, hand)'s offset (3,) m (zero outside contacts)."""

    k: int
    frame: int
    t: float
    root: np.ndarray
    offsets: dict[tuple[int, str], np.ndarray]


@dataclass
class ObjectEstimate:
    """Object ``name``'s pose (4,4) in W at keyframe ``k``. A resting object is one variable for
    its whole rest span, so its pose is emitted when that span's variable leaves the window (the
    rest span's frames all at once, none revised later); inside an interaction, per keyframe."""

    name: str
    k: int
    frame: int
    t: float
    T_world_object: np.ndarray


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
        c = letter(key)
        var = p.variables[key].value
        if c == ROOT:
            k = self.kindex[key]
            prev = self._known(int(p.root_keys[k - 1]), new) if k > 0 else None
            if prev is not None:
                return prev.compose(gtsam.Pose3(np.linalg.solve(p.Tz_root[p.kf[k - 1]], p.Tz_root[p.kf[k]])))
        elif c == HEAD:
            k = self.kindex[key]
            root = self._known(int(p.root_keys[k]), new)
            if root is not None:
                return root.compose(gtsam.Pose3(np.linalg.solve(p.Tz_root[p.kf[k]], p.Tz_head[p.kf[k]])))
        elif c in (OBJECT, REST):
            for keys in p.object_keys.values():
                idx = np.flatnonzero(keys == key)
                if len(idx) and idx[0] > 0 and keys[idx[0] - 1] != key:
                    prev = self._known(int(keys[idx[0] - 1]), new)
                    if prev is not None:
                        return prev
        elif c == CONTACT_POINT and key in self.contact_of:
            kr, ko = self.contact_of[key][:2]
            R, O = self._known(kr, new), self._known(ko, new)
            if R is not None and O is not None:
                h = p.variables[kr].value.transformTo(p.variables[ko].value.transformFrom(var))
                return np.asarray(O.transformTo(R.transformFrom(h)), np.float64)
        return var


class WindowStream:
    """One run of the window over ``p``: iterate it (once) for the estimates, in the order of
    :func:`stream`. During and after the iteration ``smoother`` is the run's
    :class:`FixedLagSmoother` (the final window and each marginalized variable's value); after it
    ``stats`` holds the run's figures (updates, update times in ms, LM iterations, factors left in
    the window, the warm-up's length in s and its marginal sigmas)."""

    def __init__(self, p: Problem, factors, cfg: GraphConfig):
        self.p, self.factors, self.cfg = p, factors, cfg
        self.smoother: FixedLagSmoother | None = None
        self.stats: dict = {}

    def __iter__(self) -> Iterator[KeyframeEstimate | ObjectEstimate]:
        return _run(self)


def stream(p: Problem, factors, cfg: GraphConfig,
           stats: dict | None = None) -> Iterator[KeyframeEstimate | ObjectEstimate]:
    """Feed the problem in time order; yield each keyframe's body estimate and each object pose
    once, when its variables leave the window (the rest at the end), in keyframe order for the
    body and for each object. ``stats``, when given, receives the run's figures
    (:attr:`WindowStream.stats`; use :class:`WindowStream` to keep the smoother as well).

    ``factors`` are the problem's factors without the camera's: a camera localization enters the
    window when its time (camera clock plus the current estimate of the time offset) is reached,
    attached to its keyframe at that estimate; at the end of the warm-up the localizations in the
    window are attached again at the calibrated offset."""
    run = WindowStream(p, factors, cfg)
    yield from run
    if stats is not None:
        stats.update(run.stats)


def _run(run: WindowStream) -> Iterator[KeyframeEstimate | ObjectEstimate]:
    """The body of :func:`stream` (one long loop: the warm-up, the camera's arrival by the current
    time offset and the emission are steps of the same time walk, kept together to read in order)."""
    p, factors, cfg = run.p, run.factors, run.cfg
    wc = cfg.window
    cam = p.capture.camera
    cam_order = np.flatnonzero(cam.gated(cfg.camera.gate))
    cam_order = cam_order[np.argsort(cam.t[cam_order], kind="stable")]
    cam_ptr = 0
    cam_ids: dict[int, int] = {}  # camera frame -> factor id in the window
    order = np.argsort([f.time for f in factors], kind="stable")
    factors = [factors[i] for i in order]
    ftimes = np.array([f.time for f in factors])
    last_use: dict[int, float] = {}
    for f in factors:
        for key in f.factor.keys():
            last_use[int(key)] = max(last_use.get(int(key), -np.inf), f.time)
    for key in (p.key_head_camera, p.key_offset):
        last_use[key] = np.inf
    _hold_interactions(p, factors, last_use, wc)
    sm = run.smoother = FixedLagSmoother(wc.lag_s, replace_lm(cfg.lm, wc.iterations), last_use)
    init = _Initializer(p, sm, factors)
    K = len(p.kf)
    own = _own_keys(p)
    emitted = np.zeros(K, bool)
    nxt = 0
    warmed = False
    warm_at = warm_sigma = None
    known: set[int] = set()
    lo = 0
    next_update = float(p.kt[0]) + wc.update_s

    def emit(k: int) -> KeyframeEstimate:
        offs = {ik: (np.asarray(sm.estimate(int(keys[k]))) if keys[k] >= 0 else np.zeros(3))
                for ik, keys in p.offset_keys.items()}
        emitted[k] = True
        return KeyframeEstimate(k, int(p.kf[k]), float(p.kt[k]), sm.estimate(int(p.root_keys[k])).matrix(), offs)

    obj_next = {name: 0 for name in p.object_keys}

    def guarded(stage: str, fn, *args, **kw):
        """``fn`` with GTSAM failures turned into a SolverError naming the stage (logged at DEBUG)."""
        with solver_stage("graph-window", stage, p, level=logging.DEBUG):
            return fn(*args, **kw)

    t_span = max(float(p.kt[-1] - p.kt[0]), 1e-9)
    next_report = 0.1
    t_wall = time.perf_counter()
    log.info("graph-window: streaming %d keyframes over %.1f s, a window of %g s updated every %g s", K, t_span,
             wc.lag_s, wc.update_s)

    def objects_ready(final_only: bool = True):
        for name, keys in p.object_keys.items():
            while obj_next[name] < K and (not final_only or int(keys[obj_next[name]]) in sm.final):
                k = obj_next[name]
                obj_next[name] += 1
                yield ObjectEstimate(name, k, int(p.kf[k]), float(p.kt[k]), sm.estimate(int(keys[k])).matrix())

    def tau_now() -> float:
        return float(sm.estimate(p.key_offset)[0]) if p.key_offset in known else float(p.reg.camera_time_offset_s)

    def feed(batch, t):
        new: dict[int, object] = {}
        fresh = sorted({int(q) for f in batch for q in f.factor.keys()} - known,
                       key=lambda q: {ROOT: 0, HEAD: 1}.get(letter(q), 2))
        for q in fresh:
            new[q] = init.value(q, new)
        known.update(fresh)
        ids = sm.add([f.factor for f in batch], new, t)
        for f, i in zip(batch, ids):
            if f.family == "camera":
                cam_ids[f.frame] = i

    for k in range(K):
        t = float(p.kt[k])
        hi = int(np.searchsorted(ftimes, t, side="right"))
        batch = factors[lo:hi]
        lo = hi
        feed(batch, t)
        tau = tau_now()
        end = cam_ptr
        while end < len(cam_order) and cam.t[cam_order[end]] + tau <= t:
            end += 1
        if end > cam_ptr:
            feed(camera_factors(p, tau, cfg.camera.kernel, frames=cam_order[cam_ptr:end]), t)
            cam_ptr = end
        if t >= next_update or k == K - 1:
            next_update = t + wc.update_s
            if k < K - 1:
                if (t - float(p.kt[0])) / t_span >= next_report:
                    log.info("graph-window: %.0f%% (t=%.1f s of %.1f s), %d updates, %d LM iterations, %.1f s",
                             100 * (t - float(p.kt[0])) / t_span, t - float(p.kt[0]), t_span,
                             len(sm.update_times), sm.iterations, time.perf_counter() - t_wall)
                    next_report = np.floor((t - float(p.kt[0])) / t_span * 10 + 1) / 10
                if not warmed:
                    guarded(f"window update at t={t:.2f} s (warm-up)", sm.update, t, marginalize=False)
                    elapsed = t - float(p.kt[0])
                    if elapsed >= wc.warmup_min_s:
                        cov = sm.covariances([p.key_offset, p.key_head_camera])
                        sigma = (float(np.sqrt(cov[0][0, 0])), float(np.sqrt(np.linalg.eigvalsh(cov[1][3:, 3:]).max()))) \
                            if cov is not None else (np.inf, np.inf)
                        if (sigma[0] <= wc.warmup_offset_sigma_s and sigma[1] <= wc.warmup_head_camera_sigma_m) \
                                or elapsed >= wc.warmup_max_s:
                            log.info("graph-window: calibrated after %.1f s (time offset sigma %.4f s, X^IC "
                                     "translation sigma %.4f m)", elapsed, *sigma)
                            # the localizations so far again at the calibrated offset, one solve to
                            # convergence, then the stream
                            frames = np.array(sorted(cam_ids))
                            sm.remove([cam_ids.pop(int(j)) for j in frames])
                            feed(camera_factors(p, tau_now(), cfg.camera.kernel, frames=frames), t)
                            guarded(f"calibration solve at the end of the warm-up (t={t:.2f} s)", sm.update, t,
                                    lm=cfg.lm)
                            warmed = True
                            warm_at, warm_sigma = elapsed, sigma
                else:
                    guarded(f"window update at t={t:.2f} s", sm.update, t)
                while nxt < K and all(q in sm.final for q in own[nxt]):
                    yield emit(nxt)
                    nxt += 1
                yield from objects_ready()
    guarded(f"final window solve (t={float(p.kt[-1]):.2f} s)", sm.flush)
    log.info("graph-window: 100%% (t=%.1f s of %.1f s), %d updates, %d LM iterations, %.1f s", t_span, t_span,
             len(sm.update_times), sm.iterations, time.perf_counter() - t_wall)
    for k in np.flatnonzero(~emitted):
        yield emit(int(k))
    yield from objects_ready(final_only=False)
    ut = np.array(sm.update_times) if sm.update_times else np.zeros(1)
    run.stats = {"updates": len(sm.update_times), "update_ms_mean": float(1e3 * ut.mean()),
                 "update_ms_max": float(1e3 * ut.max()), "iterations": sm.iterations,
                 "window_factors_end": len(sm.factors), "warmup_s": warm_at, "warmup_sigmas": warm_sigma}


def _own_keys(p: Problem) -> list[list[int]]:
    """Per keyframe, the body's variables that belong to it alone (root, head, hand offsets): its
    body estimate is emitted once all of them have left the window."""
    own = [[int(p.root_keys[k]), int(p.head_keys[k])] for k in range(len(p.kf))]
    for keys in p.offset_keys.values():
        for k in np.flatnonzero(keys >= 0):
            own[k].append(int(keys[k]))
    return own


def _hold_interactions(p: Problem, factors, last_use: dict[int, float], wc) -> None:
    """Keep the keyframes of an interaction in the window until the object has been seen at rest
    after it (its first anchor plus ``anchor_wait_s``), at most ``interaction_max_lag_s`` after
    the interaction's end: while the object is unseen only that anchor can tell where it went."""
    anchor_times: dict[int, list[float]] = {}
    for f in factors:
        if f.family == "anchor":
            anchor_times.setdefault(int(f.factor.keys()[0]), []).append(f.time)
    t = p.capture.body.t
    for name, eps in p.episodes.items():
        keys = p.object_keys[name]
        for ep in eps:
            t_end = float(t[ep.e])
            k_end = int(np.searchsorted(p.kf, ep.e))
            after = [x for x in anchor_times.get(int(keys[k_end]), []) if x >= t_end]
            if not after:
                continue
            hold = min(min(after) + wc.anchor_wait_s, t_end + wc.interaction_max_lag_s)
            inside = np.flatnonzero((p.kf >= ep.s) & (p.kf <= ep.e))
            held = {int(p.root_keys[k]) for k in inside} | {int(p.head_keys[k]) for k in inside}
            held |= {int(keys[k]) for k in inside if keys[k] != keys[k_end] and keys[k] != keys[inside[0]]}
            for ik, dk in p.offset_keys.items():
                held |= {int(dk[k]) for k in inside if dk[k] >= 0}
            for q in held:
                if q in last_use:
                    last_use[q] = max(last_use[q], hold)


def replace_lm(lm: LMConfig, iterations: int) -> LMConfig:
    from dataclasses import replace

    return replace(lm, max_iterations=iterations)


def solve_window(capture: Capture, cfg: GraphConfig) -> SolveResult:
    if cfg.covariance:
        log.warning("graph-window: covariance=true is computed by the batch solver only (--solver graph); "
                    "the window's result has no object covariance")
    p, times = prepare(capture, cfg, "graph-window")
    reg = p.reg
    n_cams = len(gated_inside(p, float(reg.camera_time_offset_s))[0])
    t2 = time.perf_counter()
    K = len(p.kf)
    root_kf = np.zeros((K, 4, 4))
    obj_kf = {name: np.zeros((K, 4, 4)) for name in p.object_keys}
    offs = {ik: np.zeros((K, 3)) for ik in p.offset_keys}
    run = WindowStream(p, p.factors, cfg)
    for est in run:
        if isinstance(est, ObjectEstimate):
            obj_kf[est.name][est.k] = est.T_world_object
            continue
        root_kf[est.k] = est.root
        for ik, d in est.offsets.items():
            offs[ik][est.k] = d
    sm = run.smoother
    t3 = time.perf_counter()
    times["solve"] = t3 - t2
    duration = float(capture.body.t[-1] - capture.body.t[0])
    figures = dict(run.stats)
    iterations = figures.pop("iterations")
    extra = {"keyframes": K, "variables": len(p.variables), "camera_factors": n_cams,
             "lag_s": cfg.window.lag_s, "update_s": cfg.window.update_s,
             "realtime_factor": duration / max(times["solve"], 1e-9), **figures}
    import gtsam

    final = gtsam.Values(sm.values)
    for key in (p.key_offset, p.key_head_camera, p.key_world):
        if not final.exists(key):
            final.insert(key, sm.estimate(key))
    calibration = calibration_stats(p, final)
    # error per family before (the initial values) and after (each variable's value when it left
    # the window, or at the end), over the whole problem, camera localizations at the final offset
    every = gtsam.Values()
    for key, v in sm.final.items():
        every.insert(key, v)
    for key in sm.values.keys():
        if not every.exists(key):
            every.insert(key, read_key(sm.values, int(key)))
    errors = {}
    if every.size() == len(p.variables):
        fams = family_graphs(p.factors + camera_factors(p, float(final.atVector(p.key_offset)[0]), cfg.camera.kernel))
        errors = {"error_before": family_errors(fams, p.values()), "error_after": family_errors(fams, every)}
    stats = SolveStats(registration=RegistrationInfo(tuple(reg.estimated)), iterations=int(iterations),
                       calibration=calibration, extra=extra, **errors)
    out = assemble(p, "graph-window", root_kf, obj_kf, offs, final.atPose3(p.key_head_camera).matrix(), stats, times)
    times["assemble"] = time.perf_counter() - t3
    return out


WINDOW_SOLVER = Solver("graph-window", GraphConfig, solve_window,
                       "the factor graph over a sliding window (fixed-lag smoother), streamable")

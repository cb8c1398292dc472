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
from .keys import HEAD, ROOT, letter
from .keys import read as read_key
from .camera import camera_factors, gated_inside
from .problem import Problem
from .lm import LMConfig
from .smoother import FixedLagSmoother
from .window_setup import Initializer, last_use, own_keys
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
    """The body of :func:`stream`: the time walk of :class:`_Walk`, its figures into ``run.stats``."""
    walk = _Walk(run)
    yield from walk.walk()
    run.stats = walk.figures()


class _Walk:
    """One walk over the keyframes in time order (the state of :func:`stream`): each keyframe's
    factors and the camera localizations its time reaches (by the current time offset) are fed,
    every ``update_s`` the window is updated (during the warm-up without marginalizing, until the
    calibration is known, :meth:`_warm_up`), and what has left the window is emitted."""

    def __init__(self, run: WindowStream):
        p, factors, cfg = run.p, run.factors, run.cfg
        self.p, self.cfg, self.wc = p, cfg, cfg.window
        cam = self.cam = p.capture.camera
        cam_order = np.flatnonzero(cam.gated(cfg.camera.gate))
        self.cam_order = cam_order[np.argsort(cam.t[cam_order], kind="stable")]
        self.cam_ptr = 0
        self.cam_ids: dict[int, int] = {}  # camera frame -> factor id in the window
        order = np.argsort([f.time for f in factors], kind="stable")
        self.factors = [factors[i] for i in order]
        self.ftimes = np.array([f.time for f in self.factors])
        self.sm = run.smoother = FixedLagSmoother(self.wc.lag_s, replace_lm(cfg.lm, self.wc.iterations),
                                                  last_use(p, self.factors, self.wc))
        self.init = Initializer(p, self.sm, self.factors)
        self.K = len(p.kf)
        self.own = own_keys(p)
        self.emitted = np.zeros(self.K, bool)
        self.nxt = 0
        self.warmed = False
        self.warm_at = self.warm_sigma = None
        self.known: set[int] = set()
        self.lo = 0
        self.next_update = float(p.kt[0]) + self.wc.update_s
        self.obj_next = {name: 0 for name in p.object_keys}
        self.t_span = max(float(p.kt[-1] - p.kt[0]), 1e-9)
        self.next_report = 0.1
        self.t_wall = time.perf_counter()
        log.info("graph-window: streaming %d keyframes over %.1f s, a window of %g s updated every %g s",
                 self.K, self.t_span, self.wc.lag_s, self.wc.update_s)

    def emit(self, k: int) -> KeyframeEstimate:
        p, sm = self.p, self.sm
        offs = {ik: (np.asarray(sm.estimate(int(keys[k]))) if keys[k] >= 0 else np.zeros(3))
                for ik, keys in p.offset_keys.items()}
        self.emitted[k] = True
        return KeyframeEstimate(k, int(p.kf[k]), float(p.kt[k]), sm.estimate(int(p.root_keys[k])).matrix(), offs)

    def guarded(self, stage: str, fn, *args, **kw):
        """``fn`` with GTSAM failures turned into a SolverError naming the stage (logged at DEBUG)."""
        with solver_stage("graph-window", stage, self.p, level=logging.DEBUG):
            return fn(*args, **kw)

    def objects_ready(self, final_only: bool = True) -> Iterator[ObjectEstimate]:
        p, K = self.p, self.K
        for name, keys in p.object_keys.items():
            while self.obj_next[name] < K and (not final_only or int(keys[self.obj_next[name]]) in self.sm.final):
                k = self.obj_next[name]
                self.obj_next[name] += 1
                yield ObjectEstimate(name, k, int(p.kf[k]), float(p.kt[k]), self.sm.estimate(int(keys[k])).matrix())

    def tau_now(self) -> float:
        p = self.p
        return float(self.sm.estimate(p.key_offset)[0]) if p.key_offset in self.known \
            else float(p.reg.camera_time_offset_s)

    def feed(self, batch, t: float) -> None:
        new: dict[int, object] = {}
        fresh = sorted({int(q) for f in batch for q in f.factor.keys()} - self.known,
                       key=lambda q: {ROOT: 0, HEAD: 1}.get(letter(q), 2))
        for q in fresh:
            new[q] = self.init.value(q, new)
        self.known.update(fresh)
        ids = self.sm.add([f.factor for f in batch], new, t)
        for f, i in zip(batch, ids):
            if f.family == "camera":
                self.cam_ids[f.frame] = i

    def _feed_until(self, t: float) -> None:
        """The factors up to ``t``, then the localizations whose time plus the offset reached it."""
        hi = int(np.searchsorted(self.ftimes, t, side="right"))
        batch = self.factors[self.lo:hi]
        self.lo = hi
        self.feed(batch, t)
        tau = self.tau_now()
        cam, order = self.cam, self.cam_order
        end = self.cam_ptr
        while end < len(order) and cam.t[order[end]] + tau <= t:
            end += 1
        if end > self.cam_ptr:
            self.feed(camera_factors(self.p, tau, self.cfg.camera.kernel, frames=order[self.cam_ptr:end]), t)
            self.cam_ptr = end

    def _report(self, t: float) -> None:
        done = (t - float(self.p.kt[0])) / self.t_span
        if done >= self.next_report:
            log.info("graph-window: %.0f%% (t=%.1f s of %.1f s), %d updates, %d LM iterations, %.1f s",
                     100 * done, t - float(self.p.kt[0]), self.t_span,
                     len(self.sm.update_times), self.sm.iterations, time.perf_counter() - self.t_wall)
            self.next_report = np.floor(done * 10 + 1) / 10

    def _warm_up(self, t: float) -> None:
        """A warm-up update (nothing marginalized); once the time offset and X^IC's translation
        are known (or the warm-up is at its longest), the localizations so far again at the
        calibrated offset and one solve to convergence, then the stream."""
        p, sm, wc = self.p, self.sm, self.wc
        self.guarded(f"window update at t={t:.2f} s (warm-up)", sm.update, t, marginalize=False)
        elapsed = t - float(p.kt[0])
        if elapsed < wc.warmup_min_s:
            return
        cov = sm.covariances([p.key_offset, p.key_head_camera])
        sigma = (float(np.sqrt(cov[0][0, 0])), float(np.sqrt(np.linalg.eigvalsh(cov[1][3:, 3:]).max()))) \
            if cov is not None else (np.inf, np.inf)
        if (sigma[0] <= wc.warmup_offset_sigma_s and sigma[1] <= wc.warmup_head_camera_sigma_m) \
                or elapsed >= wc.warmup_max_s:
            log.info("graph-window: calibrated after %.1f s (time offset sigma %.4f s, X^IC "
                     "translation sigma %.4f m)", elapsed, *sigma)
            frames = np.array(sorted(self.cam_ids))
            sm.remove([self.cam_ids.pop(int(j)) for j in frames])
            self.feed(camera_factors(p, self.tau_now(), self.cfg.camera.kernel, frames=frames), t)
            self.guarded(f"calibration solve at the end of the warm-up (t={t:.2f} s)", sm.update, t,
                         lm=self.cfg.lm)
            self.warmed = True
            self.warm_at, self.warm_sigma = elapsed, sigma

    def _update(self, t: float) -> Iterator[KeyframeEstimate | ObjectEstimate]:
        """One window update at ``t``, then every estimate that has left the window."""
        self._report(t)
        if not self.warmed:
            self._warm_up(t)
        else:
            self.guarded(f"window update at t={t:.2f} s", self.sm.update, t)
        while self.nxt < self.K and all(q in self.sm.final for q in self.own[self.nxt]):
            yield self.emit(self.nxt)
            self.nxt += 1
        yield from self.objects_ready()

    def walk(self) -> Iterator[KeyframeEstimate | ObjectEstimate]:
        p, K, sm = self.p, self.K, self.sm
        for k in range(K):
            t = float(p.kt[k])
            self._feed_until(t)
            if t >= self.next_update or k == K - 1:
                self.next_update = t + self.wc.update_s
                if k < K - 1:
                    yield from self._update(t)
        self.guarded(f"final window solve (t={float(p.kt[-1]):.2f} s)", sm.flush)
        log.info("graph-window: 100%% (t=%.1f s of %.1f s), %d updates, %d LM iterations, %.1f s", self.t_span,
                 self.t_span, len(sm.update_times), sm.iterations, time.perf_counter() - self.t_wall)
        for k in np.flatnonzero(~self.emitted):
            yield self.emit(int(k))
        yield from self.objects_ready(final_only=False)

    def figures(self) -> dict:
        """Updates, update times (ms), LM iterations, factors left, the warm-up's length and sigmas."""
        sm = self.sm
        ut = np.array(sm.update_times) if sm.update_times else np.zeros(1)
        return {"updates": len(sm.update_times), "update_ms_mean": float(1e3 * ut.mean()),
                "update_ms_max": float(1e3 * ut.max()), "iterations": sm.iterations,
                "window_factors_end": len(sm.factors), "warmup_s": self.warm_at, "warmup_sigmas": self.warm_sigma}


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
    stats = SolveStats(registration=RegistrationInfo.of(reg), iterations=int(iterations),
                       calibration=calibration, extra=extra, **errors)
    out = assemble(p, "graph-window", root_kf, obj_kf, offs, final.atPose3(p.key_head_camera).matrix(), stats, times)
    times["assemble"] = time.perf_counter() - t3
    return out


WINDOW_SOLVER = Solver("graph-window", GraphConfig, solve_window,
                       "the factor graph over a sliding window (fixed-lag smoother), streamable")

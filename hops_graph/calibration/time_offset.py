"""The camera-IMU time offset from signals that do not depend on the unknown frames (issue 12).

The head camera and the IMU head are one rigid body, so two of their signals agree whatever
X^IC (camera -> head) and X^WZ (IMU frame Z -> scene W, a yaw and a translation) are:

- the **angular speed** ``|omega|``: the angle of ``R(t)^T R(t + b)`` over a baseline ``b`` is the
  same for the camera and the head (a fixed rotation on either side conjugates the relative
  rotation, which keeps its angle);
- the **vertical velocity** ``dz/dt``: W and Z share the vertical (X^WZ turns about it), and the
  camera's height follows the head's up to the lever arm of X^IC turning with the head (small
  against the walking bob over a short baseline).

For every candidate offset ``tau`` (``t_body = t_camera + tau``) the head's signals are sampled at
the camera's pair times shifted by ``tau`` (head rotations by slerp, heights linearly: the exact
model at any shift, not a first-order one) and compared with the camera's over pairs of frames at
several baselines (a short one follows fast turns, a long one lifts slow turns and posture changes
above the localizations' noise). The score of a signal at a baseline is the rank (Spearman)
correlation of the camera's values with the head's: wrong localizations and the positive bias that
noise gives an angle do not move it. The score of the offset is the mean over the (signal,
baseline) components that the motion excites, weighted by their number of pairs. A coarse grid
over the whole range, then a fine grid around the coarse peak, then a parabola through the fine
peak's neighbours gives the offset below a frame.

Confidence: the peak against the second peak (the best local maximum outside the main lobe),
both above the scores' median: ``sharpness = (s1 - median) / (s2 - median)``. Flat curves (no
rotation and no vertical motion, a periodic walk without turns that gives peaks a step apart, too
few pairs, a peak at the edge of the range) are reported as not confident with the reason; the
caller then keeps the paper's search (:mod:`hops_graph.reference.time_offset`).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..core.geometry import relative_angle

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class OffsetSearchConfig:
    """Settings of :func:`estimate_time_offset` (units in the names).

    ``range_s`` the plausible offsets ``t_body - t_camera``; ``coarse_step_s`` / ``fine_step_s``
    the two grids; ``baselines_s`` the times between the two frames of a motion sample (pairs whose
    frames are further apart than ``max_baseline_factor`` times it, across a gap, are not formed);
    ``min_pairs`` fewer usable pairs is not enough; ``min_angular_speed_std_rad_s`` and
    ``min_vertical_speed_std_m_s`` the spread of the head's signal below which the motion does not
    excite it; ``min_sharpness`` and ``min_contrast`` the peak tests; ``max_pairs`` pairs kept
    (evenly) on long captures, bounding the cost.
    """

    range_s: tuple[float, float] = (-1.0, 1.0)
    coarse_step_s: float = 1.0 / 30.0
    fine_step_s: float = 1.0 / 480.0
    baselines_s: tuple[float, ...] = (0.1, 0.3, 1.0)
    max_baseline_factor: float = 1.5
    min_pairs: int = 20
    min_angular_speed_std_rad_s: float = 0.05
    min_vertical_speed_std_m_s: float = 0.01
    min_sharpness: float = 1.5
    min_contrast: float = 0.1
    max_pairs: int = 6000
    signals: tuple[str, ...] = ("angular_speed", "vertical_velocity")


@dataclass(frozen=True)
class OffsetEstimate:
    """What :func:`estimate_time_offset` found.

    ``offset_s`` the refined peak (``t_body = t_camera + offset_s``), None when no signal was
    usable; ``confident`` whether the peak is sharp enough to use (``reason`` says why not);
    ``score`` the peak's score (1 is a perfect match), ``second_score`` the second peak's,
    ``median_score`` the median over the coarse grid, ``sharpness`` their ratio (module
    docstring); ``offsets_s`` / ``scores`` the coarse curve; ``signals`` the components used
    (``signal@baseline``) with their weights (pairs); ``n_pairs`` the camera pairs of the first
    signal over all baselines.
    """

    offset_s: float | None
    confident: bool
    reason: str
    score: float = float("nan")
    second_score: float = float("nan")
    median_score: float = float("nan")
    sharpness: float = float("nan")
    offsets_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    scores: np.ndarray = field(default_factory=lambda: np.zeros(0))
    signals: dict[str, float] = field(default_factory=dict)
    n_pairs: int = 0


def camera_pairs(t: np.ndarray, usable: np.ndarray, baseline_s: float, max_factor: float) -> np.ndarray:
    """Index pairs (P,2) of usable camera frames: each usable frame with the first usable frame at
    least ``baseline_s`` later, when that one is at most ``max_factor * baseline_s`` later."""
    idx = np.flatnonzero(usable)
    if len(idx) < 2:
        return np.zeros((0, 2), np.int64)
    tu = t[idx]
    k = np.searchsorted(tu, tu + baseline_s - 1e-9, side="left")
    ok = k < len(idx)
    i, j = np.arange(len(idx))[ok], k[ok]
    ok = (tu[j] - tu[i]) <= max_factor * baseline_s
    return np.c_[idx[i[ok]], idx[j[ok]]]


class _HeadSampler:
    """The IMU head's rotation (slerp) and height (linear) at any body time inside the recording."""

    def __init__(self, t_body: np.ndarray, R_head: np.ndarray, z_head: np.ndarray):
        self.t = np.asarray(t_body, np.float64)
        self.slerp = Slerp(self.t, Rotation.from_matrix(R_head))
        self.z = np.asarray(z_head, np.float64)

    def signals(self, ta: np.ndarray, tb: np.ndarray) -> dict[str, np.ndarray]:
        Ra, Rb = self.slerp(ta).as_matrix(), self.slerp(tb).as_matrix()
        dt = tb - ta
        return {"angular_speed": relative_angle(Ra, Rb) / dt,
                "vertical_velocity": (np.interp(tb, self.t, self.z) - np.interp(ta, self.t, self.z)) / dt}


def _ranks(x: np.ndarray) -> np.ndarray:
    """Ranks (0..n-1, ties broken by order) standardized to zero mean and unit norm."""
    r = np.empty(len(x))
    r[np.argsort(x, kind="stable")] = np.arange(len(x))
    r -= r.mean()
    return r / max(np.linalg.norm(r), 1e-12)


@dataclass(frozen=True)
class _Component:
    """One (signal, baseline) comparison: the camera pairs' times and the camera's ranks."""

    signal: str
    baseline_s: float
    ta: np.ndarray
    tb: np.ndarray
    cam_ranks: np.ndarray

    @property
    def weight(self) -> float:
        return float(len(self.ta))


@dataclass(frozen=True)
class _Problem:
    components: tuple[_Component, ...]
    head: _HeadSampler

    def score(self, tau: float) -> float:
        total, acc, cache = 0.0, 0.0, {}
        for c in self.components:
            if c.baseline_s not in cache:
                cache[c.baseline_s] = self.head.signals(c.ta + tau, c.tb + tau)
            acc += c.weight * float(c.cam_ranks @ _ranks(cache[c.baseline_s][c.signal]))
            total += c.weight
        return acc / total

    @property
    def n_pairs(self) -> int:
        return int(sum(len(c.ta) for c in self.components if c.signal == self.components[0].signal))


def _pairs_inside(t_body, t_cam, usable, baseline_s, cfg: OffsetSearchConfig) -> np.ndarray:
    """Camera pairs at ``baseline_s`` whose both times are inside the body recording at every offset
    of the range, thinned evenly to ``max_pairs``."""
    pairs = camera_pairs(t_cam, usable, baseline_s, cfg.max_baseline_factor)
    lo, hi = cfg.range_s
    pairs = pairs[(t_cam[pairs[:, 0]] + lo >= t_body[0]) & (t_cam[pairs[:, 1]] + hi <= t_body[-1])]
    if len(pairs) > cfg.max_pairs:
        pairs = pairs[np.linspace(0, len(pairs) - 1, cfg.max_pairs).round().astype(int)]
    return pairs


def _problem(t_body, R_head, z_head, t_cam, R_cam, z_cam, usable, cfg: OffsetSearchConfig) -> _Problem | str:
    """The components every candidate offset is scored on, or the reason there are none."""
    head = _HeadSampler(t_body, R_head, z_head)
    floors = {"angular_speed": cfg.min_angular_speed_std_rad_s, "vertical_velocity": cfg.min_vertical_speed_std_m_s}
    mid = 0.5 * (cfg.range_s[0] + cfg.range_s[1])
    comps, most = [], 0
    for b in cfg.baselines_s:
        pairs = _pairs_inside(t_body, t_cam, usable, b, cfg)
        most = max(most, len(pairs))
        if len(pairs) < cfg.min_pairs:
            continue
        i, j = pairs[:, 0], pairs[:, 1]
        dt = t_cam[j] - t_cam[i]
        cam = {"angular_speed": relative_angle(R_cam[i], R_cam[j]) / dt, "vertical_velocity": (z_cam[j] - z_cam[i]) / dt}
        h0 = head.signals(t_cam[i] + mid, t_cam[j] + mid)
        comps += [_Component(sig, b, t_cam[i], t_cam[j], _ranks(cam[sig]))
                  for sig in cfg.signals if np.std(h0[sig]) >= floors[sig]]
    if most < cfg.min_pairs:
        return (f"{most} camera frame pairs inside the body recording for every offset in "
                f"{cfg.range_s} s at the baselines {cfg.baselines_s} s (need {cfg.min_pairs})")
    if not comps:
        return ("the motion excites neither signal (head angular speed and vertical velocity "
                "spread below their floors): the offset is not observable from this motion")
    return _Problem(tuple(comps), head)


def _local_maxima(s: np.ndarray) -> np.ndarray:
    left = np.r_[-np.inf, s[:-1]]
    right = np.r_[s[1:], -np.inf]
    return np.flatnonzero((s >= left) & (s > right))


def _main_lobe(s: np.ndarray, k: int) -> tuple[int, int]:
    """The run of grid points around the peak ``k`` where the curve falls monotonically."""
    a = k
    while a > 0 and s[a - 1] <= s[a]:
        a -= 1
    b = k
    while b < len(s) - 1 and s[b + 1] <= s[b]:
        b += 1
    return a, b


def _parabola_peak(x: np.ndarray, y: np.ndarray) -> float:
    """Vertex of the parabola through three equally spaced points (the middle one the highest)."""
    d = y[0] - 2.0 * y[1] + y[2]
    if d >= 0:
        return float(x[1])
    return float(x[1] + 0.5 * (x[1] - x[0]) * (y[0] - y[2]) / d)


def _refine(p: _Problem, tau: float, cfg: OffsetSearchConfig) -> tuple[float, float]:
    """The fine grid around a coarse peak, then a parabola: (offset s, score)."""
    lo, hi = cfg.range_s
    fine = np.arange(tau - cfg.coarse_step_s, tau + cfg.coarse_step_s + 1e-12, cfg.fine_step_s)
    fine = fine[(fine >= lo - 1e-12) & (fine <= hi + 1e-12)]
    sf = np.array([p.score(x) for x in fine])
    k = int(np.argmax(sf))
    if 0 < k < len(fine) - 1:
        best = _parabola_peak(fine[k - 1:k + 2], sf[k - 1:k + 2])
        return best, p.score(best)
    return float(fine[k]), float(sf[k])


def estimate_time_offset(t_body: np.ndarray, R_head: np.ndarray, z_head: np.ndarray,
                         t_cam: np.ndarray, R_cam: np.ndarray, z_cam: np.ndarray, usable: np.ndarray,
                         config: OffsetSearchConfig | None = None) -> OffsetEstimate:
    """The offset ``t_body - t_camera`` (s) that best aligns the camera's motion with the head's.

    ``t_body`` (N,) s sorted, ``R_head`` (N,3,3) and ``z_head`` (N,) m: the IMU head's rotation and
    height in frame Z; ``t_cam`` (M,) s sorted, ``R_cam`` (M,3,3) and ``z_cam`` (M,) m: the camera's
    localizations in W; ``usable`` (M,) bool the frames to trust (gated, finite). See the module
    docstring for the method and the confidence.
    """
    cfg = config or OffsetSearchConfig()
    p = _problem(np.asarray(t_body, float), R_head, z_head, np.asarray(t_cam, float), R_cam, z_cam,
                 np.asarray(usable, bool), cfg)
    if isinstance(p, str):
        return OffsetEstimate(None, False, p)
    lo, hi = cfg.range_s
    grid = np.arange(lo, hi + 1e-12, cfg.coarse_step_s)
    s = np.array([p.score(x) for x in grid])
    med = float(np.median(s))
    peaks = sorted(_local_maxima(s), key=lambda k: -s[k])
    k1 = peaks[0]
    a, b = _main_lobe(s, k1)
    others = [k for k in peaks if k < a or k > b]
    s2 = float(s[others[0]]) if others else med
    best, s1 = _refine(p, float(grid[k1]), cfg)
    sharp = (s1 - med) / (s2 - med) if s2 > med else float("inf")
    reason = ""
    if k1 in (0, len(grid) - 1):
        reason = f"the best offset lies at the edge of the searched range {cfg.range_s} s"
    elif s1 - med < cfg.min_contrast:
        reason = f"flat: the peak's score {s1:.3f} is within {cfg.min_contrast} of the median {med:.3f}"
    elif sharp < cfg.min_sharpness:
        reason = (f"ambiguous: a second peak at {grid[others[0]]:+.3f} s scores {s2:.3f} against "
                  f"{s1:.3f} (sharpness {sharp:.2f} < {cfg.min_sharpness})")
    used = {f"{c.signal}@{c.baseline_s:g}s": c.weight for c in p.components}
    log.debug("time offset %.4f s (score %.3f, second %.3f, median %.3f, components %s)%s",
              best, s1, s2, med, used, f": {reason}" if reason else "")
    return OffsetEstimate(best, not reason, reason, s1, s2, med, sharp, grid, s, used, p.n_pairs)

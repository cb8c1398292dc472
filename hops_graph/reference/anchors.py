"""Object anchors from the object's visual localizations (HOPS sec. 4.2).

The object is localized only before and after the interactions. The localizations of one object
are split into K+1 groups around its K contact intervals (before the first, between consecutive
ones, after the last); in each group DBSCAN (scikit-learn) clusters the translations, the largest
cluster is kept and averaged (translations by their mean, rotations by the chordal L2 mean).
Each group gives one anchor: the object's resting pose in that span.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..core.capture import ContactInterval, ObjectLocalizations
from ..core.geometry import chordal_mean_rotation, make_pose

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AnchorConfig:
    """Settings of the anchor step.

    ``gate``: minimum localization confidence, in [0, 1]; ``eps_m``: DBSCAN neighbourhood radius
    on translations, m; ``min_samples``: DBSCAN core-point count (localizations);
    ``margin_s``: localizations closer than this to a contact interval (s, body clock) are left
    out, since the object may already be moving.
    """

    gate: float = 0.5
    eps_m: float = 0.10
    min_samples: int = 3
    margin_s: float = 0.0


@dataclass
class Anchor:
    """A resting pose of an object: ``T_world_object`` (4,4), the span it holds for (body clock,
    s; ``-inf``/``inf`` at the ends), and how many localizations it averages (``n_used`` of
    ``n_group``)."""

    T_world_object: np.ndarray
    span: tuple[float, float]
    n_used: int
    n_group: int


def cluster_mean_pose(T: np.ndarray, eps_m: float, min_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean pose (4,4) of the largest DBSCAN cluster of poses (K,4,4) by translation; and its mask.

    With fewer than ``min_samples`` poses, or when DBSCAN finds no cluster, all poses are used.
    """
    from sklearn.cluster import DBSCAN

    keep = np.ones(len(T), bool)
    if len(T) >= min_samples:
        labels = DBSCAN(eps=eps_m, min_samples=min_samples).fit_predict(T[:, :3, 3])
        good = labels[labels >= 0]
        if len(good):
            biggest = np.bincount(good).argmax()
            keep = labels == biggest
    R = chordal_mean_rotation(T[keep, :3, :3])
    return make_pose(R, T[keep, :3, 3].mean(axis=0)), keep


def object_anchors(loc: ObjectLocalizations, intervals: list[ContactInterval], time_offset_s: float,
                   config: AnchorConfig | None = None) -> list[Anchor | None]:
    """K+1 anchors (None where a group has no usable localization) for the K sorted ``intervals``.

    ``time_offset_s`` maps the camera clock of ``loc.t`` to the body clock.
    """
    cfg = config or AnchorConfig()
    intervals = sorted(intervals, key=lambda c: c.start)
    t_body = loc.t + time_offset_s
    ok = loc.valid & (loc.confidence >= cfg.gate)
    edges = [-np.inf] + [x for c in intervals for x in (c.start, c.end)] + [np.inf]
    out: list[Anchor | None] = []
    for k in range(len(intervals) + 1):
        lo, hi = edges[2 * k], edges[2 * k + 1]
        sel = ok & (t_body > lo + cfg.margin_s) & (t_body < hi - cfg.margin_s)
        n = int(sel.sum())
        if n == 0:
            out.append(None)
            continue
        T, keep = cluster_mean_pose(loc.T_world_object[sel], cfg.eps_m, cfg.min_samples)
        out.append(Anchor(T, (float(lo), float(hi)), int(keep.sum()), n))
        log.debug("anchor %d: %d of %d localizations kept", k, keep.sum(), n)
    return out

"""The bookkeeping every step of :func:`~hops_graph.evaluation.metrics.evaluate` shares: the
report that records a reason for every null (:class:`_Report`), the context the steps read
(:class:`_Context`: capture, result, config, strided frames, joint and role positions) and the
role names the measures use."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.capture import Capture
from ..result import SolveResult
from .config import MetricsConfig
from .measures import frame_stride

HAND_ROLES = ("left_hand", "right_hand")
JITTER_ROLES = ("root", "left_hand", "right_hand")
_NO_GT = "the capture has no gt/ (ground truth)"


class _Report:
    """Collects values; a None (or non-finite) value gets a reason under its dotted path."""

    def __init__(self):
        self.reasons: dict[str, str] = {}

    def put(self, d: dict, key: str, value, path: str, reason: str | None = None) -> None:
        if value is not None and not isinstance(value, (int, str, bool)):
            value = float(value)
            if not math.isfinite(value):
                reason, value = f"not finite ({reason or 'numerical failure'})", None
        d[key] = value
        if value is None:
            self.reasons[path] = reason or "not available"


def _mean(values: list) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


@dataclass
class _Context:
    """What every step of :func:`~hops_graph.evaluation.metrics.evaluate` reads: the clock, the frames, positions and config."""

    capture: Capture
    result: SolveResult
    cfg: MetricsConfig
    rep: _Report
    info: dict
    frames: np.ndarray             # strided body frames of the per-frame Chamfer measures
    x_est: np.ndarray              # (N,J,3) m, W
    role_est: dict[str, np.ndarray]
    x_gt: np.ndarray | None = None
    role_gt: dict[str, np.ndarray] | None = None

    @property
    def t(self) -> np.ndarray:
        return self.capture.body.t

    @property
    def gt(self):
        return self.capture.gt

    def strided(self, idx: np.ndarray) -> np.ndarray:
        return idx[::frame_stride(len(idx), self.cfg.max_frames, self.cfg.frame_stride)]

"""What the two bending energies share (F_tr in :mod:`~hops_graph.reference.tape`, F_theta in
:mod:`~hops_graph.reference.pose_bend`; see ``docs/bending.md``): the mode, anchor and penalty
names, the checks of their settings, the smoothing continuation of the converged modes, and the
loss history of a result."""
from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ..errors import ConfigError

Mode = Literal["authors", "converged"]
Anchor = Literal["origin", "first-point"]
Penalty = Literal["l1", "l2"]

MODES = ("authors", "converged")
ANCHORS = ("origin", "first-point")
PENALTIES = ("l1", "l2")


def check_mode(mode) -> None:
    if mode not in MODES:
        raise ConfigError(f"unknown bending mode {mode!r}; allowed: {MODES}")


def check_positive(name, value, allow_zero=False):
    try:
        ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    except TypeError:
        ok = False
    if not ok:
        rule = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be a finite number {rule}, got {value!r}")


def check_count(name, value, allow_none=False):
    """A non-negative integer (``None`` too when ``allow_none``: the mode's default)."""
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        extra = " or none" if allow_none else ""
        raise ConfigError(f"{name} must be a non-negative integer{extra}, got {value!r}")


def check_smoothing(opts) -> None:
    """Adam's ``eps`` and the continuation's ``tol``, ``delta_start``, ``delta_end`` (fields
    shared by ``TapeOptions`` and ``PoseBendOptions``): finite and > 0."""
    for name in ("eps", "tol", "delta_start", "delta_end"):
        check_positive(name, getattr(opts, name))


def continuation(d0, d1, e0, e1):
    """The smoothing stages ``[(delta, eps), ...]``: from (d0, e0), divided by 10 per stage, down
    to (d1, e1)."""
    out = []
    d, e = d0, e0
    while True:
        out.append((max(d, d1), max(e, e1)))
        if d <= d1 * (1 + 1e-9) and e <= e1 * (1 + 1e-9):
            return out
        d, e = d / 10.0, e / 10.0


class LossHistory:
    """Loss at the start and at the end of a bending run, from its ``loss_history``."""

    loss_history: np.ndarray

    @property
    def initial_loss(self) -> float:
        return float(self.loss_history[0])

    @property
    def final_loss(self) -> float:
        return float(self.loss_history[-1])

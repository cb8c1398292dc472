"""The settings of F_theta (eq. 3-4): :class:`PoseBendConfig` (the one definition, for the
pipeline's ``pose`` section and :func:`~hops_graph.reference.pose_bend.bend_pose`) and
:class:`PoseBendOptions` (the optimisers' own), and how the keywords of ``bend_pose`` map onto
them. Both are importable from :mod:`hops_graph.reference.pose_bend` as well.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ConfigError
from .bend_common import Mode, check_count, check_mode, check_positive, check_smoothing


@dataclass(frozen=True)
class PoseBendConfig:
    """F_theta settings (eq. 3-4), the one definition for the pipeline's ``pose`` section and
    :func:`~hops_graph.reference.pose_bend.bend_pose`.

    ``mode``: ``authors`` (Adam budget) or ``converged``; ``window_frames``: the paper's w, extra
    body frames optimised on each side of the control frames (supp. 7); ``lam``: weight of the
    pose and translation bending energies, m per rad (E_theta) and m per m (root); the L1 of the
    distances is an exact penalty, so a joint moves only while its lever arm / K exceeds ~2 lam;
    ``lr``: Adam step (rad or m); ``iterations``: Adam steps (authors) or the L-BFGS cap
    (converged), None for the mode's default (1000 and 5000); ``control_stride``: the pipeline's,
    every how many body frames of an interaction a hand target is a control point (1 = every
    frame; not used by :func:`~hops_graph.reference.pose_bend.bend_pose`). The defaults of lam, lr,
    iterations and window are this project's (the paper and method.md give none for F_theta). The
    optimisers' own settings are :class:`PoseBendOptions`.
    """

    mode: Mode = "authors"
    window_frames: int = 15
    lam: float = 1e-2
    lr: float = 1e-3
    iterations: int | None = None
    control_stride: int = 2

    def __post_init__(self):
        self.validate()

    def validate(self) -> "PoseBendConfig":
        check_mode(self.mode)
        check_positive("lam", self.lam, allow_zero=True)
        check_positive("lr", self.lr)
        check_count("window_frames", self.window_frames)
        check_count("iterations", self.iterations, allow_none=True)
        if isinstance(self.control_stride, bool) or not isinstance(self.control_stride, (int, np.integer)):
            raise ConfigError(f"control_stride must be an integer, got {self.control_stride!r}")
        return self

    def resolved(self) -> "PoseBendConfig":
        """This config with ``iterations`` set (the mode's default when None)."""
        if self.iterations is not None:
            return self
        return replace(self, iterations=5000 if self.mode == "converged" else 1000)


@dataclass(frozen=True)
class PoseBendOptions:
    """The optimisers' settings of F_theta, which the pipeline leaves at their defaults.
    ``optimize_root``: also move the root XY translation. ``betas``, ``eps``: Adam's (authors
    mode). ``tol``: converged mode's L-BFGS tolerance. ``delta_start``, ``delta_end``: converged
    mode's smoothing of every norm (continuation, /10 per stage)."""

    optimize_root: bool = True
    betas: tuple[float, float] = (0.9, 0.999)
    eps: float = 1e-8
    tol: float = 1e-12
    delta_start: float = 1e-2
    delta_end: float = 1e-7

    def validate(self) -> "PoseBendOptions":
        check_smoothing(self)
        return self


_OPTION_PARAMS = tuple(PoseBendOptions.__dataclass_fields__)
#: The keywords of :func:`~hops_graph.reference.pose_bend.bend_pose` (besides ``mode``); ``window`` is ``window_frames``.
_POSE_PARAMS = ("lam", "window", "lr", "iterations") + _OPTION_PARAMS


def _pose_settings(mode: str, params: dict) -> tuple[PoseBendConfig, PoseBendOptions]:
    check_mode(mode)
    params = dict(params)
    if "lambda" in params:
        params["lam"] = params.pop("lambda")
    unknown = sorted(set(params) - set(_POSE_PARAMS))
    if unknown:
        raise ConfigError(f"unknown F_theta parameter(s) {unknown}; allowed: {list(_POSE_PARAMS)}")
    if "window" in params:
        params["window_frames"] = params.pop("window")
    opts = PoseBendOptions(**{k: params.pop(k) for k in _OPTION_PARAMS if k in params}).validate()
    return PoseBendConfig(mode=mode, **params).resolved(), opts

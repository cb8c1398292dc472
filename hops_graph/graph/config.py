"""Typed configuration of the factor-graph solvers (``graph`` and ``graph-window``).

Every sigma is a standard deviation with its unit in the field name (``_m`` metres, ``_deg``
degrees, ``_s`` seconds, ``_per_sqrt_s`` a random walk's rate: the sigma after one second; over a
step of dt seconds it is ``rate * sqrt(dt)``). Robust kernel widths are in sigmas of the whitened
residual. Override with ``--config FILE`` (TOML, same nesting) and ``--set section.key=value``;
the resolved values are saved with every result (``config.toml``).

The defaults describe the sensors physically (an IMU suit, a localizing head camera), not the
simulator: rates are an IMU suit's drift, the camera sigmas a visual localization's accuracy, and
the robust kernels leave metre-sized wrong localizations no pull.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from factors.noise import Kernel

from ..reference.anchors import AnchorConfig
from ..reference.registration_config import RegistrationConfig
from .lm import LMConfig

OffsetModel = Literal["first_order", "reattach"]


@dataclass(frozen=True)
class ImuConfig:
    """IMU relative motion between consecutive root keyframes (``factors.imu``): per component
    ``sigma = floor + rate * sqrt(dt)``. Root frame: x/y rotation is tilt, z heading; x/y
    translation horizontal, z vertical."""

    heading_deg_per_sqrt_s: float = 0.3
    tilt_deg_per_sqrt_s: float = 0.2
    horizontal_m_per_sqrt_s: float = 0.02
    vertical_m_per_sqrt_s: float = 0.01
    floor_deg: float = 0.05
    floor_m: float = 0.002

    def step_sigma_rates(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The arguments of :func:`factors.imu.step_sigmas` in the root frame's axis order (tilt,
        tilt, heading; horizontal, horizontal, vertical): rotation rates (3,) rad/sqrt(s), position
        rates (3,) m/sqrt(s), rotation floors (3,) rad, position floors (3,) m."""
        deg = np.pi / 180.0
        rate_rot = np.array([self.tilt_deg_per_sqrt_s, self.tilt_deg_per_sqrt_s, self.heading_deg_per_sqrt_s]) * deg
        rate_pos = np.array([self.horizontal_m_per_sqrt_s, self.horizontal_m_per_sqrt_s, self.vertical_m_per_sqrt_s])
        return rate_rot, rate_pos, np.full(3, self.floor_deg * deg), np.full(3, self.floor_m)


@dataclass(frozen=True)
class WorldConfig:
    """X^WZ as a variable (initialized from the registration). ``prior_*``: how far the graph may
    move it from the registration (tight in tilt: both frames are gravity-aligned by definition, so
    X^WZ is a yaw and a shift, and a tilt of 1 degree would lift points 3 m away by 5 cm; tight in
    height: both frames have the floor at z = 0, the IMU
    suit from its feet and the scene by the format's convention, so a camera mounted above the
    head joint must show up in X^IC, not as a lifted body); ``tie_*``: how far the drifting IMU root may be from
    ``X^WZ T_Z`` (tight in tilt and height, free in heading and horizontal position), one tie
    every ``tie_every_s`` seconds."""

    prior_tilt_deg: float = 0.05
    prior_heading_deg: float = 10.0
    prior_horizontal_m: float = 2.0
    prior_vertical_m: float = 0.01
    tie_every_s: float = 1.0
    tie_tilt_deg: float = 3.0
    tie_heading_deg: float = 45.0
    tie_horizontal_m: float = 5.0
    tie_vertical_m: float = 0.05


@dataclass(frozen=True)
class LinkConfig:
    """Root-head link from the IMU's forward kinematics (``factors.link``)."""

    rot_deg: float = 1.5
    pos_m: float = 0.015


@dataclass(frozen=True)
class CameraConfig:
    """Camera priors on the head (``factors.camera``).

    ``gate``: localizations with confidence >= gate become factors, [0, 1]; ``rot_deg``,
    ``pos_m``: sigma per axis of a localization at confidence 1 (divided by the confidence when
    ``scale_with_confidence``); ``kernel`` and ``kernel_width``: the robust kernel (in sigmas);
    ``warm_start``: solve with Huber first when the kernel is Cauchy (Cauchy is not convex and
    wants a start near the answer); ``warm_start_per_keyframe``: localizations per keyframe in
    that first stage (the most confident; 0 = all: the first stage only has to get near);
    ``head_camera_rot_deg``, ``head_camera_pos_m``: prior on X^IC
    around the registration's value; ``time_offset_s``: prior sigma of the camera-IMU time offset
    around the registration's value (0 keeps it fixed); ``max_per_keyframe``: use at most this
    many localizations per keyframe (0 = all).

    The time offset's model in the batch solve (:mod:`hops_graph.graph.offset`):
    ``offset_model`` ``"first_order"`` attaches the localizations at the registration's offset
    and again, once, at the warm start's (the factors' first-order term covers the rest);
    ``"reattach"`` also re-attaches them after a stage whenever the offset has moved more than
    ``offset_reattach_frames`` camera frames from the value they were attached at, and solves
    the stage again, at most ``offset_reattach_max`` times per stage."""

    gate: float = 0.5
    rot_deg: float = 1.5
    pos_m: float = 0.05
    scale_with_confidence: bool = True
    kernel: Kernel = "cauchy"
    kernel_width: float = 2.0
    warm_start: bool = True
    warm_start_per_keyframe: int = 1
    head_camera_rot_deg: float = 5.0
    head_camera_pos_m: float = 0.1
    time_offset_s: float = 0.5
    max_per_keyframe: int = 0
    offset_model: OffsetModel = "first_order"
    offset_reattach_frames: float = 0.25
    offset_reattach_max: int = 4

    def __post_init__(self):
        from ..errors import ConfigError

        for name in ("pos_m", "rot_deg", "kernel_width"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0 < v < float("inf")):
                raise ConfigError(f"camera config '{name}' = {v!r}: must be a finite number > 0")
        if not self.offset_reattach_frames > 0:
            raise ConfigError(f"camera config 'offset_reattach_frames' = {self.offset_reattach_frames!r}: "
                              "must be > 0 camera frames")
        if self.offset_reattach_max < 0:
            raise ConfigError(f"camera config 'offset_reattach_max' = {self.offset_reattach_max!r}: must be >= 0")


@dataclass(frozen=True)
class CurvatureConfig:
    """Tape-like curvature preservation of the XY root path over three consecutive keyframes
    (``factors.curvature``): sigma of the second difference, m. ``enabled`` false drops it."""

    enabled: bool = True
    sigma_m: float = 0.005


@dataclass(frozen=True)
class ContactConfig:
    """Contacts and the arm correction (``factors.contact``, ``factors.hand``).

    ``sigma_m``: how far a contacting hand may be from its contact point; ``hand_bound_m``: sigma
    of the hand offset (the arm correction's size); ``hand_smooth_m``: sigma of its change per
    keyframe; ``blend_s``: outside a contact the correction fades out over this long."""

    sigma_m: float = 0.01
    hand_bound_m: float = 0.05
    hand_smooth_m: float = 0.01
    blend_s: float = 0.3


@dataclass(frozen=True)
class ObjectConfig:
    """Objects (``factors.objects``, ``factors.hinge``, ``factors.floor``).

    ``anchor_mode``: ``robust`` (every gated localization of a rest span is a robust prior) or
    ``cluster`` (DBSCAN first, the cluster mean one prior with sigmas / sqrt(cluster size));
    ``anchors``: gate, DBSCAN and margin settings (also used to initialize); ``anchor_rot_deg``,
    ``anchor_pos_m``: sigma per localization; ``anchor_kernel``, ``anchor_kernel_width``;
    ``step_rot_deg``, ``step_pos_m``: sigma of the object's motion per keyframe during a contact
    (weak smoothing); ``hinge_sigma_m``: hinge point and axis residual sigma (m, and unitless for
    the axis); ``floor_sigma_m``: floor residual sigma (height m, up-vector unitless)."""

    anchor_mode: Literal["robust", "cluster"] = "robust"
    anchors: AnchorConfig = field(default_factory=AnchorConfig)
    anchor_rot_deg: float = 3.0
    anchor_pos_m: float = 0.05
    anchor_kernel: Kernel = "cauchy"
    anchor_kernel_width: float = 2.0
    step_rot_deg: float = 15.0
    step_pos_m: float = 0.2
    hinge_sigma_m: float = 0.002
    floor_sigma_m: float = 0.002


@dataclass(frozen=True)
class WindowConfig:
    """``graph-window``: ``lag_s`` seconds of keyframes stay in the fixed-lag smoother; every
    ``update_s`` seconds of data the window is solved (at most ``iterations`` Levenberg-Marquardt
    iterations) and what is older than the lag is marginalized and emitted. Latency of an
    estimate: between ``lag_s`` and ``lag_s + update_s``, except for the frames of an
    interaction, which wait until the object has been seen at rest after it (its first
    localization plus ``anchor_wait_s``), at most ``interaction_max_lag_s`` after the
    interaction ends: while the object is unseen only that sighting tells where it went.
    Warm-up: nothing leaves the window until the camera-IMU time offset and X^IC's translation
    are known, their marginal sigmas at most ``warmup_offset_sigma_s`` (s) and
    ``warmup_head_camera_sigma_m`` (m, largest axis; on a straight walk a camera offset, a time
    shift and a shifted head look alike, a turn tells them apart), after at least ``warmup_min_s``
    and at most ``warmup_max_s`` seconds of data; one solve to convergence ends the warm-up. The
    first frames therefore wait longer than ``lag_s`` (``stats.warmup_s`` says how long)."""

    lag_s: float = 5.0
    update_s: float = 2.0
    iterations: int = 5
    anchor_wait_s: float = 1.0
    interaction_max_lag_s: float = 30.0
    warmup_min_s: float = 10.0
    warmup_max_s: float = 20.0
    warmup_offset_sigma_s: float = 0.01
    warmup_head_camera_sigma_m: float = 0.025


@dataclass(frozen=True)
class GraphConfig:
    """Every setting of the factor-graph solvers. ``keyframe_hz``: keyframes per second (the
    result is reported at every body frame); ``lm``: the Levenberg-Marquardt settings of each
    stage (relative decrease tolerance 1e-4: the last 1e-5 moves nothing by a millimetre);
    ``covariance``: compute the marginal covariance of
    every object pose (``result.object_covariance``). ``registration``: the motion-based
    calibration by default (``method="motion"``, issue 12; the reference solvers keep the paper's):
    on the standard suite it brings the registration's offset from 3.7 to 0.13 frames off (median)
    and the graph's mean head ATE from 0.0309 to 0.0300 m, better by a third on bvh-81_07 and
    worse only on tum-fr2desk, where the true offset itself makes the graph worse (0.027 -> 0.036 m)."""

    registration: RegistrationConfig = field(default_factory=lambda: RegistrationConfig(method="motion"))
    keyframe_hz: float = 10.0
    imu: ImuConfig = field(default_factory=ImuConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    link: LinkConfig = field(default_factory=LinkConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    curvature: CurvatureConfig = field(default_factory=CurvatureConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    objects: ObjectConfig = field(default_factory=ObjectConfig)
    lm: LMConfig = field(default_factory=lambda: LMConfig(max_iterations=50, relative_error_tol=1e-4))
    window: WindowConfig = field(default_factory=WindowConfig)
    covariance: bool = False
    seed: int = 0

"""Configuration of the simulated sensors: one frozen dataclass per sensor, grouped by :class:`SensorConfig`.

Every field states its unit and meaning. The sections are plain (numbers, booleans, tuples of
numbers or strings), so :func:`hops_graph.config.resolve` sets them from a TOML file or from
``key=value`` pairs with dotted names (``imu.heading_rw_deg_per_sqrt_s=0.1``). Range checks raise
:class:`ValueError` naming the field.

Noise conventions used throughout: a position sigma is the standard deviation *per axis* of an
isotropic Gaussian (the RMS of the error's norm is ``sqrt(3)`` times it, ``sqrt(2)`` in XY); a
rotation sigma is the per-axis standard deviation of a rotation-vector perturbation (the RMS
rotation angle is ``sqrt(3)`` times it).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..limits import MAX_SIM_DURATION_S, MIN_RATE_HZ

#: Largest simulated camera rate, Hz (the body's rate is at most 1000 Hz too).
MAX_SIM_CAMERA_RATE_HZ = 1000.0
#: Largest number of surface samples per object for the visibility tests (memory grows as
#: camera frames x samples).
MAX_VISIBILITY_POINTS = 4096
#: Largest number of points on the body or on one object per ground-truth cloud.
MAX_CLOUD_POINTS = 1_000_000
#: Largest blank-episode rate, per minute.
MAX_BLANK_RATE_PER_MIN = 600.0
#: Largest shift of a contact interval's ends, body frames.
MAX_SHIFT_FRAMES = 10_000
#: Largest object-localization stride, camera frames.
MAX_STRIDE = 1_000_000

#: Calibration keys that :attr:`SensorConfig.calib_keys` may name (those of ``calib.json``).
CALIB_KEYS: tuple[str, ...] = ("T_head_camera", "T_world_imu", "camera_time_offset")


def _check(cfg, nonneg: tuple[str, ...] = (), positive: tuple[str, ...] = (),
           unit: tuple[str, ...] = (), at_most: dict[str, float] | None = None) -> None:
    """Raise ValueError for the first field outside its range (>= 0, > 0, or within [0, 1]; and
    ``abs(value) <= at_most[field]``). Messages name the field as ``Class.field``
    (:func:`hops_graph.config.merge` turns that into the dotted config key)."""
    name = type(cfg).__name__
    for k, hi in (at_most or {}).items():
        v = getattr(cfg, k)
        if not abs(v) <= hi:
            bound = f"at least {-hi:g}" if v < 0 else f"at most {hi:g}"
            raise ValueError(f"{name}.{k} must be {bound}, got {v:g}")
    for k in nonneg:
        v = getattr(cfg, k)
        if not v >= 0:
            raise ValueError(f"{name}.{k} must be >= 0, got {v!r}")
    for k in positive:
        v = getattr(cfg, k)
        if not v > 0:
            raise ValueError(f"{name}.{k} must be > 0, got {v!r}")
    for k in unit:
        v = getattr(cfg, k)
        if not 0 <= v <= 1:
            raise ValueError(f"{name}.{k} must lie in [0, 1], got {v!r}")


def _check_order(cfg, lo: str, hi: str) -> None:
    """Raise ValueError unless field ``hi`` >= field ``lo`` (the two ends of a uniform range)."""
    if getattr(cfg, hi) < getattr(cfg, lo):
        raise ValueError(f"{type(cfg).__name__}.{hi} ({getattr(cfg, hi)}) must be >= {lo} ({getattr(cfg, lo)})")


@dataclass(frozen=True)
class ImuConfig:
    """IMU motion capture (``body.npz``): frame Z, drift and joint-angle noise.

    Drift model: the heading error psi(t) is the integral of a heading-rate error that is an
    Ornstein-Uhlenbeck (OU) process of correlation time ``heading_corr_s``; the XY position error
    is the integral of an OU velocity error of correlation time ``position_corr_s``. Over times
    much longer than the correlation time both are random walks with the densities below, and
    below it they are smooth (no frame-to-frame jitter). The IMU root path is
    ``p_Z(t_k) = p(t_0) + sum_i Rz(psi_i) (p(t_{i+1}) - p(t_i)) + e_xy(t_k)`` and the root
    orientation gets the same yaw error ``Rz(psi)``; both are then expressed in frame Z.

    Expected drift with the defaults over T = 300 s: heading error RMS
    ``0.25 deg/sqrt(s) * sqrt(300 s) = 4.3 deg``; position random-walk part per axis
    ``0.035 m/sqrt(s) * sqrt(300 s) = 0.61 m`` (horizontal norm RMS 0.86 m, median 0.71 m),
    plus the heading part, which grows with the distance from the start (about 0.35 m at 5 m
    for a 4 deg error). Measured over 300 seeds, horizontal drift after 5 minutes of walking a
    3 m circle at 1 m/s: median 0.79 m, RMS 0.94 m, 10-90 % range 0.34-1.37 m; walking 37.5 m
    away and back instead, the heading part dominates: median 2.4 m.
    """

    heading_rw_deg_per_sqrt_s: float = 0.25
    """Heading random-walk density, deg/sqrt(s): std of the yaw error after T s is this * sqrt(T)."""
    heading_corr_s: float = 5.0
    """Correlation time of the heading-rate error, s (smoothness of the yaw drift)."""
    position_rw_m_per_sqrt_s: float = 0.035
    """XY position random-walk density, m/sqrt(s), per axis: std after T s is this * sqrt(T)."""
    position_corr_s: float = 5.0
    """Correlation time of the XY velocity error, s (smoothness of the position drift)."""
    joint_noise_deg: float = 1.0
    """Stationary std of the per-axis joint-angle error of every non-root joint, deg."""
    joint_noise_corr_s: float = 0.3
    """Time constant of the joint-angle error, s (white noise through two first-order lags per
    joint and axis: smooth, no frame-to-frame jitter)."""
    world_yaw_max_deg: float = 180.0
    """Yaw of X^WZ = T_world_imu, drawn uniformly in [-this, this] deg (180: any angle)."""
    world_offset_max_m: float = 3.0
    """XY offset of X^WZ, each axis drawn uniformly in [-this, this] m (z offset is always 0)."""

    def __post_init__(self):
        _check(self, nonneg=("heading_rw_deg_per_sqrt_s", "position_rw_m_per_sqrt_s", "joint_noise_deg",
                             "world_yaw_max_deg", "world_offset_max_m"),
               positive=("heading_corr_s", "position_corr_s", "joint_noise_corr_s"),
               at_most={k: MAX_SIM_DURATION_S for k in ("heading_corr_s", "position_corr_s", "joint_noise_corr_s")})


@dataclass(frozen=True)
class CameraConfig:
    """Head-camera localizations (``camera.npz``), their clock, and the camera's mounting X^IC.

    Confidence model: a good frame draws its confidence c from Beta(``conf_beta_a``,
    ``conf_beta_b``); its pose error is Gaussian with sigmas ``pos_sigma_m`` and
    ``rot_sigma_deg`` times ``1 + low_conf_noise_gain * (1 - c)`` (noisier at low confidence).
    An outlier (share ``outlier_rate``) is off by ``outlier_min_m``..``outlier_max_m`` in a random
    direction and up to ``outlier_rot_max_deg``, with a confidence from
    Beta(``outlier_conf_beta_a``, ``outlier_conf_beta_b``) (some above the 0.5 gate). A frame is
    *occluded* when a moving object is within ``close_m`` of the camera and inside its field of
    view: it fails (NaN pose, confidence 0) with probability ``occluded_fail_prob``, else it
    gets a confidence uniform in [0, ``occluded_max_conf``] and is an outlier with probability
    ``occluded_outlier_rate``. Blank episodes (Poisson, ``blank_rate_per_min``) fail every frame.
    """

    rate_hz: float = 30.0
    """Camera frame rate, Hz (the paper's iPhone 12 records at 30 fps)."""
    time_offset_s: float = 0.0
    """Fixed part of the true camera_time_offset, s (t_body = t_camera + offset)."""
    time_offset_jitter_s: float = 0.4
    """Random part of the true offset, drawn uniformly in [-this, this] s per seed."""
    mount_translation_m: tuple[float, float, float] = (0.09, 0.0, 0.07)
    """Camera centre in the head joint's frame (x forward, y left, z up), m: a few cm forward and up."""
    mount_pitch_down_deg: float = 5.0
    """Downward tilt of the optical axis about the head's y axis, deg."""
    mount_jitter_deg: float = 2.0
    """Per-seed random mounting rotation, per-axis std, deg (the true X^IC differs per seed)."""
    mount_jitter_m: float = 0.01
    """Per-seed random mounting translation, per-axis std, m."""
    hfov_deg: float = 64.0
    """Horizontal field of view (camera x), deg."""
    vfov_deg: float = 50.0
    """Vertical field of view (camera y), deg."""
    pos_sigma_m: float = 0.03
    """Per-axis position noise of a good localization at confidence 1, m."""
    rot_sigma_deg: float = 0.6
    """Per-axis rotation noise of a good localization at confidence 1, deg (RMS angle ~1 deg)."""
    low_conf_noise_gain: float = 2.0
    """Noise grows as 1 + gain * (1 - confidence): 2x at confidence 0.5 with the default."""
    conf_beta_a: float = 5.0
    """Beta distribution a of a good frame's confidence (with b = 2: mean 0.71, 89% >= 0.5)."""
    conf_beta_b: float = 2.0
    """Beta distribution b of a good frame's confidence."""
    outlier_rate: float = 0.05
    """Share of (not occluded, not blank) frames that are outliers."""
    outlier_min_m: float = 1.0
    """Smallest position error of an outlier, m."""
    outlier_max_m: float = 5.0
    """Largest position error of an outlier, m (uniform between min and max)."""
    outlier_rot_max_deg: float = 90.0
    """Largest rotation error of an outlier, deg (uniform angle, random axis)."""
    outlier_conf_beta_a: float = 2.0
    """Beta a of an outlier's confidence (with b = 3: mean 0.4, 31% >= 0.5)."""
    outlier_conf_beta_b: float = 3.0
    """Beta b of an outlier's confidence."""
    close_m: float = 1.0
    """An object nearer than this (its nearest visible surface point) and in view occludes the frame, m."""
    occluded_fail_prob: float = 0.7
    """Probability that an occluded frame fails (NaN, confidence 0)."""
    occluded_max_conf: float = 0.45
    """An occluded frame that does not fail has a confidence uniform in [0, this] (below the gate)."""
    occluded_outlier_rate: float = 0.3
    """Share of the non-failed occluded frames that are outliers."""
    blank_rate_per_min: float = 1.0
    """Mean number of blank-view episodes per minute (Poisson)."""
    blank_min_s: float = 0.2
    """Shortest blank episode, s."""
    blank_max_s: float = 1.5
    """Longest blank episode, s (uniform between min and max)."""

    def __post_init__(self):
        _check(self, nonneg=("time_offset_jitter_s", "mount_jitter_deg", "mount_jitter_m", "pos_sigma_m",
                             "rot_sigma_deg", "low_conf_noise_gain", "outlier_min_m", "outlier_rot_max_deg",
                             "close_m", "blank_rate_per_min", "blank_min_s"),
               positive=("rate_hz", "hfov_deg", "vfov_deg", "conf_beta_a", "conf_beta_b",
                         "outlier_conf_beta_a", "outlier_conf_beta_b"),
               unit=("outlier_rate", "occluded_fail_prob", "occluded_max_conf", "occluded_outlier_rate"),
               at_most={**{k: MAX_SIM_DURATION_S for k in ("time_offset_s", "time_offset_jitter_s", "blank_min_s",
                                                           "blank_max_s")},
                        "blank_rate_per_min": MAX_BLANK_RATE_PER_MIN})
        if not MIN_RATE_HZ <= self.rate_hz <= MAX_SIM_CAMERA_RATE_HZ:
            raise ValueError(f"CameraConfig.rate_hz must lie in [{MIN_RATE_HZ:g}, {MAX_SIM_CAMERA_RATE_HZ:g}] Hz, "
                             f"got {self.rate_hz:g}")
        _check_order(self, "outlier_min_m", "outlier_max_m")
        _check_order(self, "blank_min_s", "blank_max_s")
        if not (self.hfov_deg < 180 and self.vfov_deg < 180):
            raise ValueError("CameraConfig.hfov_deg and vfov_deg must be below 180 deg")
        if len(self.mount_translation_m) != 3:
            raise ValueError("CameraConfig.mount_translation_m must hold 3 numbers (x, y, z in m)")


@dataclass(frozen=True)
class ObjectLocConfig:
    """Visual object localizations (``objects/<name>/localizations.npz``), on the camera clock.

    An object is localizable in a camera frame when at least ``min_visible_fraction`` of its
    surface samples lie in the field of view, its nearest visible sample is at least
    ``min_distance_m`` and at most ``max_distance_m`` away, the view is not blank, and a draw
    with probability ``detect_prob`` succeeds. Elsewhere the row is NaN with confidence 0 (or
    omitted with ``omit_invisible``). Noise, outliers and confidences follow the camera's model.
    """

    stride: int = 1
    """Localize the objects at every ``stride``-th camera frame (1: every frame)."""
    min_distance_m: float = 1.5
    """Nearest visible surface point must be at least this far from the camera, m."""
    max_distance_m: float = 8.0
    """... and at most this far (keypoints too small beyond), m."""
    min_visible_fraction: float = 0.25
    """Share of the object's surface samples that must project into the field of view."""
    detect_prob: float = 0.9
    """Probability that a localizable frame yields a localization."""
    omit_invisible: bool = False
    """Omit the rows without a localization instead of writing NaN rows."""
    pos_sigma_m: float = 0.03
    """Per-axis position noise at confidence 1, m."""
    rot_sigma_deg: float = 1.5
    """Per-axis rotation noise at confidence 1, deg."""
    low_conf_noise_gain: float = 2.0
    """Noise grows as 1 + gain * (1 - confidence)."""
    conf_beta_a: float = 4.0
    """Beta a of a good localization's confidence."""
    conf_beta_b: float = 2.0
    """Beta b of a good localization's confidence."""
    outlier_rate: float = 0.05
    """Share of the localizations that are outliers."""
    outlier_min_m: float = 0.5
    """Smallest position error of an outlier, m."""
    outlier_max_m: float = 3.0
    """Largest position error of an outlier, m."""
    outlier_rot_max_deg: float = 90.0
    """Largest rotation error of an outlier, deg."""
    outlier_conf_beta_a: float = 2.0
    """Beta a of an outlier's confidence."""
    outlier_conf_beta_b: float = 3.0
    """Beta b of an outlier's confidence."""
    n_visibility_points: int = 256
    """Surface samples per object used for the visibility and distance tests (also the camera's)."""

    def __post_init__(self):
        _check(self, nonneg=("min_distance_m", "pos_sigma_m", "rot_sigma_deg", "low_conf_noise_gain",
                             "outlier_min_m", "outlier_rot_max_deg"),
               positive=("stride", "max_distance_m", "conf_beta_a", "conf_beta_b", "outlier_conf_beta_a",
                         "outlier_conf_beta_b", "n_visibility_points"),
               unit=("min_visible_fraction", "detect_prob", "outlier_rate"),
               at_most={"stride": MAX_STRIDE, "n_visibility_points": MAX_VISIBILITY_POINTS})
        _check_order(self, "outlier_min_m", "outlier_max_m")


@dataclass(frozen=True)
class ContactConfig:
    """Contact labels (``contacts.json``) from the true intervals."""

    max_shift_frames: int = 3
    """Each end of an interval moves by a whole number of body frames drawn uniformly in
    [-this, this]; the result is clipped to the recording and to its neighbours (no overlap)."""

    def __post_init__(self):
        _check(self, nonneg=("max_shift_frames",), at_most={"max_shift_frames": MAX_SHIFT_FRAMES})


@dataclass(frozen=True)
class PointsConfig:
    """Ground-truth point clouds (``gt/points/frame_<index>.npy``), as a depth rig would record them.

    The body surface is a set of capsules around the bones (radius by bone, from the joint names
    of the SMPL tree, ``bone_radius_m`` for others) and a sphere for the head; objects are
    sampled from their models. Each cloud holds the body's points, then each object's, in the
    order of ``Truth.objects`` (the layout is recorded in ``meta.json`` as ``gt_points_layout``).
    """

    stride_frames: int = 0
    """Write a cloud every this many body frames (0: no clouds)."""
    body_points: int = 2000
    """Points on the body surface per cloud."""
    object_points: int = 1000
    """Points on each object's surface per cloud."""
    bone_radius_m: float = 0.05
    """Capsule radius of a bone whose joint name is not in the built-in table, m."""
    head_radius_m: float = 0.10
    """Radius of the head sphere, m."""
    noise_sigma_m: float = 0.0
    """Per-axis Gaussian depth noise added to every point, m."""

    def __post_init__(self):
        _check(self, nonneg=("stride_frames", "body_points", "object_points", "bone_radius_m", "head_radius_m",
                             "noise_sigma_m"),
               at_most={"body_points": MAX_CLOUD_POINTS, "object_points": MAX_CLOUD_POINTS})


@dataclass(frozen=True)
class SensorConfig:
    """All sensor models of the simulator, and which true calibration to reveal in ``calib.json``."""

    imu: ImuConfig = field(default_factory=ImuConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    objects: ObjectLocConfig = field(default_factory=ObjectLocConfig)
    contacts: ContactConfig = field(default_factory=ContactConfig)
    points: PointsConfig = field(default_factory=PointsConfig)
    calib_keys: tuple[str, ...] = ()
    """Calibration keys written with their true values into the capture's ``calib.json``
    (any of ``T_head_camera``, ``T_world_imu``, ``camera_time_offset``); the solver estimates the rest."""

    def __post_init__(self):
        bad = [k for k in self.calib_keys if k not in CALIB_KEYS]
        if bad:
            raise ValueError(f"SensorConfig.calib_keys: unknown key(s) {', '.join(map(repr, bad))} "
                             f"(known: {', '.join(CALIB_KEYS)})")


__all__ = ["CALIB_KEYS", "ImuConfig", "CameraConfig", "ObjectLocConfig", "ContactConfig", "PointsConfig",
           "SensorConfig"]

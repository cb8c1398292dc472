"""Step 2 of the HOPS pipeline (supp. 7.2): register the IMU frame Z to the scene W, and calibrate
the head camera against the head joint.

Notation (the paper's, frames spelled out):

- ``X^WZ = T_world_imu`` maps the IMU motion-capture frame Z into the scene W. Both frames are
  gravity-aligned, so X^WZ is a yaw about z plus a translation. The paper aligns in XY only; the
  z translation is 0 by default (``z_mode="zero"``), or the median height difference
  (``z_mode="median"``, see :class:`RegistrationConfig`).
- ``X^IC = T_head_camera`` maps camera coordinates into the head joint's frame, so that the head
  camera predicted by the IMU is ``H^W_t = X^WZ H^Z_t X^IC`` (supp. 7.1, Step 2).
- Clocks: ``t_body = t_camera + camera_time_offset``.

The blocks, each a pure function over arrays, each in its own module (import them from there):

1. :func:`fit_rigid_2d` -- weighted least-squares 2D rotation + translation (Kabsch without
   scale, proper rotations only; closed form in 2D). :mod:`~hops_graph.reference.ransac_xy`.
2. :func:`ransac_rigid_2d` -- RANSAC over minimal 2-point samples, all hypotheses scored at once
   (one small matrix product), then refit on the inliers until the inlier set is stable.
   :mod:`~hops_graph.reference.ransac_xy`.
3. :func:`register_imu_to_world` -- the paper's grid search over the camera-IMU time offset: one
   RANSAC per candidate offset, the offsets ranked by inlier count, then inlier RMS.
   :mod:`~hops_graph.reference.time_offset`.
4. :func:`chordal_mean_rotation` -- the chordal L2 mean of rotations (Hartley et al., "Rotation
   averaging", the paper's ref. [18]): the SVD projection of the mean matrix onto SO(3).
   :mod:`~hops_graph.core.geometry`.
5. :func:`estimate_head_camera` -- X^IC from the K=5 frames where the registered IMU head and the
   camera agree best in position: ``X_k = (X^WZ H^Z_k)^-1 C~_k``, rotations averaged with the
   chordal mean, translations with the arithmetic mean. :mod:`~hops_graph.reference.camera_mount`.
6. :func:`sync_time_offset_and_lever_arm` -- optional (not in the paper), see below.
   :mod:`~hops_graph.reference.lever_arm_sync`.
7. :func:`register` (this module) -- the step on a :class:`~hops_graph.core.capture.Capture`:
   calibration from ``calib.json`` where given, the rest estimated, in the order below. Its
   settings: :class:`RegistrationConfig` and ``PRESETS``
   (:mod:`~hops_graph.reference.registration_config`).

The order problem. X^IC is needed to turn camera positions into head positions for the XY
alignment, and X^WZ is needed to estimate X^IC. :func:`register` resolves it as the paper would:

A. align the camera XY positions directly to the IMU head XY positions (the camera sits a few cm
   from the head joint; that lever arm rotates with the head, so over a curved walk it averages
   out of the fit and only widens the residuals, which the RANSAC threshold must allow for);
B. estimate X^IC with that X^WZ and time offset;
C. (``refine=True``) map the camera poses to head poses with X^IC (``C~_t (X^IC)^-1``) and run
   the XY registration once more, on a local offset grid around the offset of A;
D. re-estimate X^IC with the refined X^WZ.
When ``calib.json`` gives X^IC, step A already aligns head positions and B-D are skipped.

A weakness of that order, measured in the tests: people look where they walk, so a camera ahead
of the head joint looks like the head a little later, and step A's offset comes out late by
about lever / speed (5-9 body frames for a 9 cm lever at 0.8 m/s). X^IC estimated at that offset
absorbs the error (the K=5 closest frames also favour frames whose noise shortens the lever), and
step C stays there. ``sync_lever_arm=True`` (not in the paper) adds, after A, a joint least
squares for the offset and the lever arm (:func:`sync_time_offset_and_lever_arm`); the preset
``PRESETS["accurate"]`` turns it on with X^IC averaged over every inlier frame. The defaults
(``PRESETS["paper"]``) keep the paper's rules so that the reference stays the paper's.

``method="motion"`` (issue 12, not in the paper; :mod:`~hops_graph.reference.motion_registration`):
before A, the offset from the camera's and the head's angular speed and vertical velocity; when
confident, A-D run at that one offset (as when ``calib.json`` gives it, but it stays estimated),
else on the paper's grid. B and D average X^IC over every inlier frame (``k`` is the paper's
rule only): the K closest frames shorten the lever arm (above), and where the motion leaves X^IC's
translation unobservable that bias would stay. After D, X^IC by hand-eye calibration where the
motion makes it observable (B-D's elsewhere), and (E) X^WZ refit on the head positions it gives.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.capture import Calibration, Capture
from ..core.geometry import interpolate_poses, make_pose
from ..core.kinematics import body_fk
from ..errors import SolverError
from .camera_mount import head_from_camera, mean_head_camera, select_closest_frames
from .lever_arm_sync import LeverArmSync, sync_time_offset_and_lever_arm
from .motion_registration import MotionCalibration, motion_head_camera, motion_time_offset
from .registration_config import RegistrationConfig
from .time_offset import Registration, body_frame_step, offset_grid, register_imu_to_world

__all__ = ["RegistrationConfig", "RegistrationResult", "imu_head_poses", "register"]

log = logging.getLogger(__name__)


_KEYS = ("T_world_imu", "T_head_camera", "camera_time_offset")


@dataclass(frozen=True)
class RegistrationResult:
    """Outcome of :func:`register`.

    ``T_world_imu`` (4,4) X^WZ, ``T_head_camera`` (4,4) X^IC, ``camera_time_offset_s`` with
    ``t_body = t_camera + offset``; ``estimated`` names which of the three were estimated (the
    others came from ``calib.json`` unchanged); ``gated`` (M,) the camera frames that passed the
    gate; ``xy`` the final XY registration (its score table and inliers; scored with the given
    X^WZ if ``calib.json`` holds one); ``coarse`` the step-A registration when a refinement
    followed; ``head_camera_frames`` the camera frame indices whose per-frame X^IC were averaged
    (None if X^IC was given); ``runtime_s`` wall time of the step; ``lever_arm_sync`` the last
    round of the lever-arm time sync (``sync_lever_arm=True`` only); ``motion`` what the motion
    method found and could not tell (``method="motion"`` only, else None).
    """

    T_world_imu: np.ndarray
    T_head_camera: np.ndarray
    camera_time_offset_s: float
    estimated: tuple[str, ...]
    gated: np.ndarray
    xy: Registration
    coarse: Registration | None = None
    head_camera_frames: np.ndarray | None = None
    runtime_s: float = 0.0
    config: RegistrationConfig = field(default_factory=RegistrationConfig)
    lever_arm_sync: LeverArmSync | None = None
    motion: MotionCalibration | None = None

    def calibration(self) -> Calibration:
        """The three values as a :class:`~hops_graph.core.capture.Calibration` (for ``calib.json``)."""
        return Calibration(self.T_head_camera.copy(), self.T_world_imu.copy(),
                           float(self.camera_time_offset_s))


def imu_head_poses(capture: Capture) -> np.ndarray:
    """The IMU head joint's poses T_imu_head (N,4,4) in frame Z, by forward kinematics."""
    x, R = body_fk(capture.body)
    h = capture.role_index("head")
    return make_pose(R[:, h], x[:, h])


@dataclass(frozen=True)
class _Inputs:
    """What every stage of :func:`register` reads: the capture's streams on their clocks, the IMU
    head ``T_imu_head`` (N,4,4) in Z and its positions, the calibration values ``given`` by
    ``calib.json`` (None where not), the candidate offsets and the gated camera frames."""

    cfg: RegistrationConfig
    t_body: np.ndarray
    t_cam: np.ndarray
    T_imu_head: np.ndarray
    p_head: np.ndarray
    T_wc: np.ndarray
    gated: np.ndarray
    given: dict
    offsets: np.ndarray


def register(capture: Capture, config: RegistrationConfig | None = None) -> RegistrationResult:
    """Step 2 (supp. 7.1-7.2) on a capture: X^WZ, X^IC and the camera-IMU time offset.

    Values that ``capture.calib`` holds are used as they are; the others are estimated in the
    order A-D of the module docstring. Raises :class:`SolverError` when too few camera
    localizations pass the confidence gate.
    """
    cfg = config or RegistrationConfig()
    t0 = time.perf_counter()
    gated = _gated(capture, cfg)
    inp = _inputs(capture, cfg, gated)
    motion = None
    if cfg.method == "motion":
        inp, motion = _motion_offset_stage(inp)
    coarse = frames = sync = None
    if inp.given["T_head_camera"] is not None:
        # A with head positions straight away: C~_t (X^IC)^-1 is the head pose seen by the camera
        reg = _xy_stage(inp, head_from_camera(inp.T_wc, inp.given["T_head_camera"]), inp.offsets, True)
    else:
        reg, coarse, frames, sync, X_ic = _estimate_head_camera_stages(inp)   # A-D
        if motion is not None:
            reg, X_ic, motion = _motion_head_camera_stage(inp, reg, X_ic, motion)
    given = inp.given
    T_world_imu = (np.asarray(given["T_world_imu"], np.float64) if given["T_world_imu"] is not None
                   else reg.T_world_imu)
    offset = (float(given["camera_time_offset"]) if given["camera_time_offset"] is not None
              else reg.time_offset_s)
    if given["T_head_camera"] is not None:
        X_ic = np.asarray(given["T_head_camera"], np.float64)
    estimated = tuple(k for k in _KEYS if given[k] is None)
    dt = time.perf_counter() - t0
    log.info("registration: estimated %s, from calib.json %s; offset %.4f s, %d/%d gated "
             "localizations are inliers (rms %.4f m), %.3f s",
             ", ".join(estimated) or "nothing", ", ".join(k for k in _KEYS if k not in estimated) or "nothing",
             offset, reg.n_inliers, int(gated.sum()), reg.rms_m, dt)
    return RegistrationResult(T_world_imu, X_ic, offset, estimated, gated, reg, coarse, frames, dt, cfg,
                              sync, motion)


def _gated(capture: Capture, cfg: RegistrationConfig) -> np.ndarray:
    """The camera frames (M,) bool that pass the confidence gate; raises :class:`SolverError`
    when fewer than ``cfg.min_inliers`` do."""
    gated = capture.camera.gated(cfg.gate)
    n_gated = int(gated.sum())
    need = cfg.min_inliers
    if n_gated == 0:
        raise SolverError(f"no camera localization has confidence >= {cfg.gate:g} in camera.npz; "
                          f"registration needs at least {need}")
    if n_gated < need:
        raise SolverError(f"only {n_gated} camera localizations have confidence >= {cfg.gate:g} "
                          f"in camera.npz; registration needs at least {need}")
    return gated


def _inputs(capture: Capture, cfg: RegistrationConfig, gated: np.ndarray) -> _Inputs:
    """The :class:`_Inputs` of a capture: IMU head poses, ``calib.json`` values, offset grid."""
    T_imu_head = imu_head_poses(capture)
    t_body = capture.body.t
    given = {k: getattr(capture.calib, k) for k in _KEYS}
    if given["camera_time_offset"] is not None:
        offsets = np.array([float(given["camera_time_offset"])])
    else:
        step = cfg.offset_step_s if cfg.offset_step_s is not None else body_frame_step(t_body)
        offsets = offset_grid(cfg.offset_range_s, step)
    return _Inputs(cfg, t_body, capture.camera.t, T_imu_head, T_imu_head[:, :3, 3],
                   capture.camera.T_world_camera, gated, given, offsets)


def _estimate_head_camera_stages(inp: _Inputs):
    """Steps A-D of the module docstring when ``calib.json`` gives no X^IC; returns the final XY
    registration, the coarse one (or None), the X^IC frames, the lever-arm sync (or None), X^IC."""
    cfg, given = inp.cfg, inp.given
    coarse = sync = None
    reg = _xy_stage(inp, inp.T_wc[:, :3, 3], inp.offsets, False)             # A
    if cfg.sync_lever_arm and given["camera_time_offset"] is None:
        coarse = reg
        reg, sync = _lever_arm_stage(inp, reg)
    X_ic, frames = _head_camera_stage(inp, reg)                               # B
    if cfg.refine and (given["T_world_imu"] is None or given["camera_time_offset"] is None):
        coarse = reg if coarse is None else coarse
        if sync is not None:
            local = np.array([reg.time_offset_s])
        elif given["camera_time_offset"] is None:
            local = inp.offsets[np.abs(inp.offsets - reg.time_offset_s) <= cfg.refine_span_s + 1e-9]
        else:
            local = inp.offsets
        reg = _xy_stage(inp, head_from_camera(inp.T_wc, X_ic), local, True)  # C
        X_ic, frames = _head_camera_stage(inp, reg)                           # D
    return reg, coarse, frames, sync, X_ic


def _xy_stage(inp: _Inputs, scene_positions: np.ndarray, offs: np.ndarray, with_z: bool) -> Registration:
    """X^WZ and the offset (among ``offs``) aligning the IMU head to ``scene_positions`` (M,3) in W."""
    cfg, p_head = inp.cfg, inp.p_head
    return register_imu_to_world(
        inp.t_body, p_head[:, :2], inp.t_cam, scene_positions[:, :2], inp.gated, offs,
        threshold_m=cfg.threshold_m, iterations=cfg.iterations, seed=cfg.seed,
        min_inliers=cfg.min_inliers, min_pair_distance_m=cfg.min_pair_distance_m,
        window_s=cfg.window_s, score=cfg.score, head_z_imu=p_head[:, 2] if with_z else None,
        cam_z_world=scene_positions[:, 2] if with_z else None, z_mode=cfg.z_mode,
        T_world_imu_fixed=inp.given["T_world_imu"])


def _registered_head(inp: _Inputs, T_world_imu: np.ndarray, offset_s: float) -> np.ndarray:
    """The registered IMU head ``X^WZ H^Z`` (M,4,4) at the camera times ``t_cam + offset_s``."""
    return T_world_imu @ interpolate_poses(inp.t_body, inp.T_imu_head, inp.t_cam + offset_s,
                                           outside="nan")


def _head_camera_stage(inp: _Inputs, reg: Registration) -> tuple[np.ndarray, np.ndarray]:
    """X^IC (4,4) from the ``cfg.k`` closest inlier frames of ``reg`` (every inlier frame with
    ``method="motion"``), and those frames."""
    T_world_head = _registered_head(inp, reg.T_world_imu, reg.time_offset_s)
    k = None if inp.cfg.method == "motion" else inp.cfg.k
    frames = select_closest_frames(T_world_head, inp.T_wc, reg.inliers, k)
    return mean_head_camera(T_world_head[frames], inp.T_wc[frames]), frames


def _lever_arm_stage(inp: _Inputs, reg: Registration) -> tuple[Registration, LeverArmSync]:
    """Twice: the lever-arm time sync at fixed X^WZ, then X^WZ refit on the head positions it
    implies at the synced offset."""
    T_wc = inp.T_wc
    for _ in range(2):
        sync = sync_time_offset_and_lever_arm(inp.t_body, inp.T_imu_head, reg.T_world_imu, inp.t_cam,
                                              T_wc[:, :3, 3], reg.inliers, reg.time_offset_s)
        T_wh = _registered_head(inp, reg.T_world_imu, sync.time_offset_s)
        heads = T_wc[:, :3, 3] - np.einsum("mij,j->mi", T_wh[:, :3, :3], sync.p_head_camera)
        reg = _xy_stage(inp, heads, np.array([sync.time_offset_s]), True)
    return reg, sync


#: The motion's offset is used only when the paper's XY fit (step A) at that offset keeps at least
#: this share of the inliers it keeps at its own best offset: a cross-check by an independent
#: signal (the horizontal path) against a confident but wrong peak.
MIN_XY_INLIER_RATIO = 0.8


def _motion_offset_stage(inp: _Inputs) -> tuple[_Inputs, MotionCalibration]:
    """``method="motion"``, before A: the offset from the motion; when confident, the offset grid
    collapses to it (as when ``calib.json`` gives it, but it stays estimated)."""
    if inp.given["camera_time_offset"] is not None:
        return inp, MotionCalibration(None, False)
    align, corr = motion_time_offset(inp.t_body, inp.T_imu_head, inp.t_cam, inp.T_wc, inp.gated, inp.cfg)
    if not align.confident:
        return inp, MotionCalibration(corr, False, align)
    grid = _xy_stage(inp, inp.T_wc[:, :3, 3], inp.offsets, False)   # the paper's step A, as a check
    k = int(np.argmin(np.abs(grid.offsets_s - align.offset_s)))
    best = int(grid.offset_inliers.max())
    if grid.offset_inliers[k] < MIN_XY_INLIER_RATIO * best:
        why = (f"the XY fit at the motion's offset {align.offset_s:+.3f} s keeps {int(grid.offset_inliers[k])} "
               f"inliers against {best} at the paper's best {grid.time_offset_s:+.3f} s")
        log.info("motion registration: offset not used: %s", why)
        return inp, MotionCalibration(corr, False, replace(align, reason=why))
    return replace(inp, offsets=np.array([float(align.offset_s)])), MotionCalibration(corr, True, align)


def _motion_head_camera_stage(inp: _Inputs, reg: Registration, X_prior: np.ndarray, motion: MotionCalibration
                              ) -> tuple[Registration, np.ndarray, MotionCalibration]:
    """``method="motion"``, after D: X^IC by hand-eye where observable (the paper's elsewhere), on
    the gated frames less the XY fit's outliers, then X^WZ refit on the head positions that X^IC
    gives, at the offset found (E)."""
    trusted = inp.gated & ~(reg.used & ~reg.inliers)   # the XY fit's outliers (metres off) left out
    X_ic, fit, why = motion_head_camera(inp.t_body, inp.T_imu_head, inp.t_cam, inp.T_wc, trusted,
                                        reg.time_offset_s, X_prior, inp.cfg)
    if fit is not None and not why and inp.given["T_world_imu"] is None:
        reg = _xy_stage(inp, head_from_camera(inp.T_wc, X_ic), np.array([reg.time_offset_s]), True)  # E
    return reg, X_ic, replace(motion, hand_eye=fit, T_head_camera_prior=X_prior, hand_eye_reason=why)

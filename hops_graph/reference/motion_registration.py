"""``registration.method = "motion"`` (issue 12): the time offset and X^IC from the motion itself.

The paper's registration (:mod:`~hops_graph.reference.registration`) finds the camera-IMU time
offset by a grid search on XY positions, which on a straight walk cannot tell a time shift from a
camera mounted further forward, and X^IC from the K closest frames at that offset. The motion
method replaces the two estimates by ones that do not depend on the unknown frames, and says
when the data cannot tell:

1. **Time offset** (:func:`motion_time_offset`):
   :func:`hops_graph.calibration.rotation_offset.align_rotations` aligns the camera's relative
   rotations with the IMU head's over the configured offset range (the mounting rotation solved
   with it), with a jackknife sigma. When that sigma is small enough (the motion pins the offset),
   :func:`~hops_graph.reference.registration.register` runs the paper's XY fit at that single
   offset (the offset still counts as estimated); otherwise it runs the paper's grid search, and
   the reason is recorded. The angular-speed and vertical-velocity correlation
   (:func:`hops_graph.calibration.time_offset.estimate_time_offset`) is computed beside it and
   recorded as a cross-check; it does not decide (on the calibration benchmark its confident
   peaks were a frame or more off on a third of the captures, the alignment's on one in 40).
2. **X^IC** (:func:`motion_head_camera`): the paper's estimate (steps B-D) is the prior; the IMU
   head, slerped/lerped to ``t_camera + offset``, and the gated camera poses give a hand-eye fit
   (:func:`hops_graph.calibration.hand_eye.hand_eye`, ``X A = B X``), and
   :func:`~hops_graph.calibration.hand_eye.merge_with_prior` keeps the fit only in the directions
   the motion makes observable. No fit (too little rotation), or one whose motion pairs disagree
   too often (:data:`MIN_HAND_EYE_INLIER_SHARE`, the sign of an offset that is off): the prior
   stays.

What was found, and what the motion could not tell, is a :class:`MotionCalibration` on the
registration's result, and :meth:`MotionCalibration.to_stats` is its record in ``stats.json``.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..calibration.hand_eye import HandEyeConfig, HandEyeResult, hand_eye, merge_with_prior
from ..calibration.rotation_offset import RotationAlignment, RotationAlignmentConfig, align_rotations
from ..calibration.time_offset import OffsetEstimate, OffsetSearchConfig, estimate_time_offset
from ..core.geometry import make_pose
from .registration_config import RegistrationConfig

__all__ = ["MotionCalibration", "motion_head_camera", "motion_time_offset"]

log = logging.getLogger(__name__)

#: Below this share of inlier motion pairs the hand-eye fit is not used (every direction reported
#: unobservable). Measured on the standard suite's 17 captures up to 60 s: 0.92-0.99, except
#: open-door-s0 at 0.69, where the offset 0.9 camera frame off made the fit 9-12 cm wrong in the
#: directions it called observable (sigma 1.7 cm); at the true offset its share is 0.95.
MIN_HAND_EYE_INLIER_SHARE = 0.8


@dataclass(frozen=True)
class MotionCalibration:
    """What the motion method found (``registration.method = "motion"``).

    ``alignment`` the rotation alignment that decides the offset (None when ``calib.json`` gave
    the offset; its ``reason`` also says when the XY cross-check refused a confident offset);
    ``offset`` the correlation estimate recorded beside it (None likewise);
    ``offset_used`` whether the XY fit ran at the alignment's offset (else the paper's grid search ran);
    ``hand_eye`` the hand-eye fit (None when X^IC came from ``calib.json`` or no fit held);
    ``T_head_camera_prior`` (4,4) the paper's X^IC the fit was merged into (None when given);
    ``hand_eye_reason`` why X^IC is the prior alone, "" when the fit was merged (a fit whose
    motion pairs disagree too often is kept with every direction marked unobservable).
    """

    offset: OffsetEstimate | None
    offset_used: bool
    alignment: RotationAlignment | None = None
    hand_eye: HandEyeResult | None = None
    T_head_camera_prior: np.ndarray | None = None
    hand_eye_reason: str = ""

    @property
    def observable(self) -> np.ndarray | None:
        """(3,) bool per direction of :attr:`HandEyeResult.excitation` (None without a fit)."""
        return None if self.hand_eye is None else self.hand_eye.excitation.observable.copy()

    def to_stats(self) -> dict:
        """The record in ``stats.json`` (``stats.registration.motion``): plain JSON values."""
        d: dict = {"method": "motion"}
        if self.alignment is not None:
            a, e = self.alignment, self.offset
            d["camera_time_offset"] = {
                "estimate_s": _finite(a.offset_s), "confident": bool(a.confident), "used": bool(self.offset_used),
                "sigma_s": _finite(a.sigma_s), "reason": a.reason, "method": "rotation_alignment",
                "residual_deg": _finite(a.residual_deg), "pairs": int(a.n_pairs), "inlier_pairs": int(a.n_inlier_pairs),
                "contrast": _finite(a.contrast)}
            if e is not None:
                d["camera_time_offset"]["correlation"] = {
                    "estimate_s": _finite(e.offset_s), "confident": bool(e.confident), "sharpness": _finite(e.sharpness),
                    "score": _finite(e.score), "reason": e.reason, "signals": {k: float(v) for k, v in e.signals.items()}}
        if self.hand_eye is not None:
            x = self.hand_eye.excitation
            d["T_head_camera"] = {
                "observable": [bool(v) for v in x.observable], "directions": np.round(x.directions, 6).tolist(),
                "excitation_rad": [float(v) for v in x.excitation_rad],
                "sigma_rotation_deg": [_finite(v) for v in x.sigma_rotation_deg],
                "sigma_translation_m": [_finite(v) for v in x.sigma_translation_m],
                "inlier_share": float(self.hand_eye.inlier_share), "describe": x.describe()}
            if self.hand_eye_reason:
                d["T_head_camera"]["reason"] = self.hand_eye_reason
        elif self.hand_eye_reason:
            d["T_head_camera"] = {"observable": [False, False, False], "reason": self.hand_eye_reason}
        return d


def _finite(x) -> float | None:
    return float(x) if x is not None and np.isfinite(x) else None


def _usable(T_wc: np.ndarray, gated: np.ndarray) -> np.ndarray:
    return gated & np.isfinite(T_wc.reshape(len(T_wc), -1)).all(axis=1)


def motion_time_offset(t_body: np.ndarray, T_imu_head: np.ndarray, t_cam: np.ndarray, T_wc: np.ndarray,
                       gated: np.ndarray, cfg: RegistrationConfig) -> tuple[RotationAlignment, OffsetEstimate]:
    """The offset ``t_body - t_camera`` (s) from the motion: the rotation alignment that decides
    (confident when its sigma is at most ``cfg.motion_offset_max_sigma_frames`` camera frames)
    and the angular-speed / vertical-velocity correlation recorded beside it (its confidence at
    ``cfg.motion_offset_min_sharpness``).

    ``T_imu_head`` (N,4,4) the IMU head in Z at ``t_body`` (N,) s; ``T_wc`` (M,4,4) the camera's
    localizations at ``t_cam`` (M,) s; ``gated`` (M,) the frames that passed the gate. Both search
    ``cfg.offset_range_s``.
    """
    usable = _usable(T_wc, gated)
    T = np.where(usable[:, None, None], T_wc, np.eye(4))
    rng = tuple(cfg.offset_range_s)
    align = align_rotations(t_body, T_imu_head[:, :3, :3], t_cam, T[:, :3, :3], usable,
                            RotationAlignmentConfig(range_s=rng, max_sigma_frames=cfg.motion_offset_max_sigma_frames))
    search = OffsetSearchConfig(range_s=rng, min_sharpness=cfg.motion_offset_min_sharpness)
    corr = estimate_time_offset(t_body, T_imu_head[:, :3, :3], T_imu_head[:, 2, 3], t_cam, T[:, :3, :3], T[:, 2, 3],
                                usable, search)
    if align.confident:
        log.info("motion registration: time offset %.4f s from the rotation alignment (sigma %.1f ms; the "
                 "correlation says %s)", align.offset_s, 1e3 * align.sigma_s,
                 f"{corr.offset_s:+.4f} s" if corr.offset_s is not None else "nothing")
    else:
        log.info("motion registration: time offset not pinned by the motion (%s); the paper's grid search decides",
                 align.reason)
    return align, corr


def head_at(t_body: np.ndarray, T_imu_head: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The IMU head (K,4,4) at body times ``t`` inside ``t_body``: rotations by slerp, positions
    linearly."""
    R = Slerp(t_body, Rotation.from_matrix(T_imu_head[:, :3, :3]))(t).as_matrix()
    p = np.stack([np.interp(t, t_body, T_imu_head[:, k, 3]) for k in range(3)], axis=1)
    return make_pose(R, p)


def motion_head_camera(t_body: np.ndarray, T_imu_head: np.ndarray, t_cam: np.ndarray, T_wc: np.ndarray,
                       gated: np.ndarray, offset_s: float, X_prior: np.ndarray, cfg: RegistrationConfig
                       ) -> tuple[np.ndarray, HandEyeResult | None, str]:
    """X^IC (4,4): the hand-eye fit in its observable directions, the prior ``X_prior`` (4,4) in
    the others; the fit (or None) and, without one, the reason. The head is taken at
    ``t_cam + offset_s`` for the gated camera frames inside the body recording."""
    tb = t_cam + offset_s
    use = _usable(T_wc, gated) & (tb >= t_body[0]) & (tb <= t_body[-1])
    if use.sum() < 3:
        return X_prior, None, f"{int(use.sum())} gated camera frames inside the body recording (need 3)"
    he_cfg = HandEyeConfig(pair_gap_s=cfg.hand_eye_pair_gap_s, max_sigma_rotation_deg=cfg.hand_eye_max_sigma_rotation_deg,
                           max_sigma_translation_m=cfg.hand_eye_max_sigma_translation_m, seed=cfg.seed)
    fit = hand_eye(tb[use], head_at(t_body, T_imu_head, tb[use]), T_wc[use], he_cfg)
    if fit is None:
        reason = (f"no hand-eye fit: fewer than 3 motion pairs {cfg.hand_eye_pair_gap_s:g} s apart turn by "
                  f"{he_cfg.min_pair_rotation_deg:g} deg or more, or no hypothesis held; X^IC is the paper's")
        log.info("motion registration: %s", reason)
        return X_prior, None, reason
    if fit.inlier_share < MIN_HAND_EYE_INLIER_SHARE:
        reason = (f"only {100 * fit.inlier_share:.0f} % of the hand-eye motion pairs agree (need "
                  f"{100 * MIN_HAND_EYE_INLIER_SHARE:.0f} %): the offset or the localizations do not fit one "
                  "X^IC; X^IC is the paper's")
        log.info("motion registration: %s", reason)
        none = replace(fit.excitation, observable=np.zeros(3, bool))
        return X_prior, replace(fit, excitation=none), reason
    X = merge_with_prior(fit.T_head_camera, X_prior, fit.excitation)
    log.info("motion registration: X^IC from the hand-eye fit where observable: %s", fit.excitation.describe())
    return X, fit, ""

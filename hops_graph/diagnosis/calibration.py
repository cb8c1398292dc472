"""The calibration variables (time offset, X^IC, X^WZ) with their marginal sigmas on the final
graph, and whether the capture's motion makes them observable.

A variable is called observable from the data when its marginal sigma is below
``OBSERVABLE_SHRINK`` (0.5) times its prior's sigma: the measurements, not the prior, hold it.
The motion registration's own record (``stats.json``: ``registration.motion``, present when
``registration.method = motion``) adds the offset's sigma from the rotation alignment and X^IC's
observable rotation directions; both are reported beside the graph's figures.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

OBSERVABLE_SHRINK = 0.5


@dataclass
class CalibrationDiagnosis:
    """Units: s, deg, m; tangent space of GTSAM's Pose3 (rotation first, in the pose's frame)."""

    time_offset_s: float
    time_offset_sigma_s: float
    time_offset_prior_sigma_s: float
    time_offset_sigma_frames: float
    time_offset_observable: bool
    head_camera_rot_sigma_deg: list[float]
    head_camera_pos_sigma_m: list[float]
    head_camera_rot_observable: list[bool]
    head_camera_pos_observable: list[bool]
    world_rot_sigma_deg: list[float]
    world_pos_sigma_m: list[float]
    registration_motion: dict | None = None
    truth_time_offset_error_s: float | None = None
    truth_head_camera_pos_error_m: float | None = None
    text: list[str] = field(default_factory=list)


def _pose_sigmas(cov: np.ndarray) -> tuple[list[float], list[float]]:
    s = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return [float(np.degrees(x)) for x in s[:3]], [float(x) for x in s[3:]]


def _motion_words(rec: dict | None) -> list[str]:
    if not isinstance(rec, dict):
        return ["registration.motion: no record (registration.method is not motion)"]
    out = []
    off = rec.get("camera_time_offset")
    if isinstance(off, dict) and off.get("sigma_s") is not None:
        out.append(f"motion registration: offset {float(off.get('estimate_s', np.nan)):.4f} s, sigma "
                   f"{1e3 * float(off['sigma_s']):.2g} ms, {'confident' if off.get('confident') else 'NOT confident'}")
    hc = rec.get("T_head_camera")
    if isinstance(hc, dict) and isinstance(hc.get("describe"), str):
        out.append(f"motion registration, X^IC: {hc['describe']}")
    return out


def calibration_diagnosis(p, values, marginals, motion_record: dict | None) -> CalibrationDiagnosis:
    """The calibration of the problem ``p`` at ``values`` with the ``marginals`` of the final graph."""
    cc = p.cfg.camera
    tau = float(values.atVector(p.key_offset)[0])
    s_tau = float(np.sqrt(max(float(marginals.marginalCovariance(p.key_offset)[0, 0]), 0.0)))
    cam_t = p.capture.camera.t
    frame_s = float(np.median(np.diff(cam_t))) if len(cam_t) > 1 else float("nan")
    hr, hp = _pose_sigmas(marginals.marginalCovariance(p.key_head_camera))
    wr, wp = _pose_sigmas(marginals.marginalCovariance(p.key_world))
    prior_tau = cc.time_offset_s if cc.time_offset_s > 0 else 1e-9
    d = CalibrationDiagnosis(
        time_offset_s=tau, time_offset_sigma_s=s_tau, time_offset_prior_sigma_s=float(prior_tau),
        time_offset_sigma_frames=s_tau / frame_s if frame_s > 0 else float("nan"),
        time_offset_observable=bool(s_tau < OBSERVABLE_SHRINK * prior_tau),
        head_camera_rot_sigma_deg=hr, head_camera_pos_sigma_m=hp,
        head_camera_rot_observable=[bool(s < OBSERVABLE_SHRINK * cc.head_camera_rot_deg) for s in hr],
        head_camera_pos_observable=[bool(s < OBSERVABLE_SHRINK * cc.head_camera_pos_m) for s in hp],
        world_rot_sigma_deg=wr, world_pos_sigma_m=wp,
        registration_motion=motion_record if isinstance(motion_record, dict) else None)
    _truth(d, p, values)
    d.text = _calibration_words(d)
    return d


def _truth(d: CalibrationDiagnosis, p, values) -> None:
    """The errors against ``gt/calib.json`` where the capture has it (estimate - truth)."""
    gt = p.capture.gt
    if gt is None or gt.calib is None:
        return
    if gt.calib.camera_time_offset is not None:
        d.truth_time_offset_error_s = d.time_offset_s - float(gt.calib.camera_time_offset)
    if gt.calib.T_head_camera is not None:
        C = values.atPose3(p.key_head_camera).matrix()
        d.truth_head_camera_pos_error_m = float(np.linalg.norm(C[:3, 3] - np.asarray(gt.calib.T_head_camera)[:3, 3]))


def _calibration_words(d: CalibrationDiagnosis) -> list[str]:
    obs = "observable" if d.time_offset_observable else "NOT observable (its prior holds it)"
    lines = [f"time offset {d.time_offset_s:.4f} s +- {1e3 * d.time_offset_sigma_s:.2g} ms "
             f"({d.time_offset_sigma_frames:.2g} camera frames; prior {1e3 * d.time_offset_prior_sigma_s:.3g} ms): "
             f"{obs}"]
    weak = [a for a, o in zip("xyz", d.head_camera_rot_observable) if not o]
    weak += [f"t{a}" for a, o in zip("xyz", d.head_camera_pos_observable) if not o]
    lines.append("X^IC sigmas rot " + "/".join(f"{s:.2g}" for s in d.head_camera_rot_sigma_deg) + " deg, pos "
                 + "/".join(f"{100 * s:.2g}" for s in d.head_camera_pos_sigma_m) + " cm: "
                 + ("observable on every axis" if not weak else f"held by its prior on {', '.join(weak)}"))
    lines.append("X^WZ sigmas rot " + "/".join(f"{s:.2g}" for s in d.world_rot_sigma_deg) + " deg, pos "
                 + "/".join(f"{100 * s:.2g}" for s in d.world_pos_sigma_m) + " cm")
    if d.truth_time_offset_error_s is not None:
        e = d.truth_time_offset_error_s
        k = abs(e) / max(d.time_offset_sigma_s, 1e-12)
        pos = 100 * (d.truth_head_camera_pos_error_m if d.truth_head_camera_pos_error_m is not None else np.nan)
        lines.append(f"against gt/: time offset off by {1e3 * e:.3g} ms ({k:.2g} sigma), X^IC position off by "
                     f"{pos:.3g} cm")
    return lines + _motion_words(d.registration_motion)

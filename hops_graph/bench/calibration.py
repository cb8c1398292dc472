"""The calibration benchmark of issue 12: the camera-IMU time offset and X^IC on simulated captures
with planted values, the paper's registration beside the motion-based one.

Captures (:func:`calibration_specs`): for capture ``i`` of a seeded draw, one simulator capture
(:class:`~hops_graph.bench.suite.CaptureSpec`, simulated once into a cache by
:func:`~hops_graph.bench.suite.ensure_capture`) with

- the time offset ``t_body - t_camera`` uniform in [-1, 1] s (``camera.time_offset_s``, jitter 0);
- X^IC's translation in a random direction, its norm uniform in [0, 15] cm
  (``camera.mount_translation_m``, jitter 0); its rotation off the nominal mounting by a pitch
  uniform in [-6, 6] deg and a per-axis jitter (the simulator's own draw) of std uniform in
  [0, 2] deg, about 10 deg at most (the realized angle, from ``gt/calib.json``, is in each row);
- the sensor ranges of issue 13's robustness suite: camera translation noise log-uniform in
  1-10 cm, rotation noise 0.3-3 deg, high-confidence outliers (confidences drawn like a good
  frame's, so they pass the gate as often) uniform in 0-40 %, IMU drift (heading and position
  random walks) log-uniform in 0.3-5 times the default, confidence calibration good to poor
  (``camera.low_conf_noise_gain`` uniform in [0, 2]); the camera rate stays 30 Hz;
- a duration uniform in 10-60 s: the simulator has no duration setting but ``long-walk``'s, so the
  capture is simulated whole (``long-walk`` made 5 s longer than the duration, at least 30 s, for
  durations above 25 s; one of the four interaction scenarios, 25-35 s long, below) and cut to
  the duration in memory (:func:`crop_capture`) at a random start; a scenario shorter than the
  duration keeps its whole length (the row says the duration measured).

Measurement (:func:`measure_capture`): registration only, no solve. The paper's
(``hops_graph.reference.registration.register`` at its defaults) and the motion-based one as
users get it (``registration.method="motion"``). Against the truth: the offset error (s and
camera frames); whether the motion excites the offset (the rotation alignment's confidence: its
jackknife sigma at most half a camera frame, with that sigma in frames); X^IC's rotation error (deg, the rotation vector of
``X_est X_true^-1``) and translation error (m, in the head frame), overall and projected on the
directions the hand-eye fit reports observable. The summary and the table are
:mod:`hops_graph.bench.calibration_report`.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.capture import CameraStream, Capture, GroundTruth
from .sensor_draw import RANGES, draw_planted, planted_overrides  # noqa: F401  (RANGES: the tool reads it here)
from .suite import CaptureSpec, ensure_capture

log = logging.getLogger(__name__)

#: The interaction scenarios used for the short captures (long-walk makes the long ones).
SHORT_SCENARIOS: tuple[str, ...] = ("drag-chair", "push-table", "open-door", "two-objects")
#: Durations above this are cut from a long-walk, s.
LONG_ABOVE_S = 25.0
@dataclass(frozen=True)
class CalibCase:
    """One benchmark capture: ``spec`` what to simulate, ``duration_s`` the length to cut,
    ``start_fraction`` where the cut starts within the room the capture leaves (0 first frame, 1
    last possible start), ``planted`` the drawn values (module docstring)."""

    spec: CaptureSpec
    duration_s: float
    start_fraction: float
    planted: dict


def calibration_specs(n: int = 40, seed: int = 0) -> list[CalibCase]:
    """The ``n`` benchmark captures of draw ``seed`` (module docstring); the same arguments give
    the same captures."""
    if not 1 <= n <= 10000:
        from ..errors import ConfigError

        raise ConfigError(f"the calibration benchmark takes 1 to 10000 captures, got {n}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, 12]))
    cases = []
    for i in range(n):
        p = draw_planted(rng)
        extra: tuple[str, ...] = ()
        if p["duration_s"] > LONG_ABOVE_S:
            scenario = "long-walk"
            extra = (f"scenario.long_walk_duration_s={max(30.0, np.ceil(p['duration_s']) + 5.0):g}",)
        else:
            scenario = SHORT_SCENARIOS[i % len(SHORT_SCENARIOS)]
        sim_seed = 1000 * seed + i
        spec = CaptureSpec(f"calib-{seed}-{i:03d}-{scenario}", scenario, sim_seed, None, planted_overrides(p) + extra)
        cases.append(CalibCase(spec, p["duration_s"], p["start_fraction"], p))
    return cases


def crop_capture(cap: Capture, start_s: float, duration_s: float) -> Capture:
    """The body frames within ``[start_s, start_s + duration_s]`` (body clock) and the camera
    frames within the same interval of the camera's clock, as two devices started and stopped
    together would record them; objects and contacts are dropped (the registration reads
    neither), the truth keeps its calibration and the cut body."""
    tb = cap.body.t
    a = int(np.searchsorted(tb, start_s, side="left"))
    b = int(np.searchsorted(tb, start_s + duration_s, side="right"))
    cam = cap.camera
    k = (cam.t >= tb[a]) & (cam.t <= tb[b - 1])
    camera = CameraStream(cam.t[k], cam.T_world_camera[k], cam.confidence[k])
    gt = None if cap.gt is None else GroundTruth(cap.gt.body.slice(a, b), {}, cap.gt.calib)
    return replace(cap, meta=replace(cap.meta, name=f"{cap.meta.name}-cut"), body=cap.body.slice(a, b),
                   camera=camera, contacts=[], objects={}, gt=gt, path=None)


def cut_case(cap: Capture, case: CalibCase) -> Capture:
    """``cap`` cut to the case's duration at its start fraction (the whole capture when shorter)."""
    t0, t1 = float(cap.body.t[0]), float(cap.body.t[-1])
    d = min(case.duration_s, t1 - t0)
    return crop_capture(cap, t0 + case.start_fraction * (t1 - t0 - d), d)


# ----------------------------------------------------------------------------- errors against the truth
def calib_errors(X_est: np.ndarray, X_true: np.ndarray, directions: np.ndarray | None,
                 observable: np.ndarray | None) -> dict:
    """X^IC's rotation error (deg, angle of ``X_est X_true^-1``) and translation error (m, head
    frame), overall and projected on the observable rows of ``directions`` (None where no
    direction is observable or nothing was reported)."""
    rv = Rotation.from_matrix(X_est[:3, :3] @ X_true[:3, :3].T).as_rotvec()
    te = X_est[:3, 3] - X_true[:3, 3]
    out = {"rot_err_deg": float(np.rad2deg(np.linalg.norm(rv))), "trans_err_m": float(np.linalg.norm(te)),
           "rot_err_obs_deg": None, "trans_err_obs_m": None}
    if directions is not None and observable is not None and np.any(observable):
        D = np.asarray(directions)[np.asarray(observable, bool)]
        out["rot_err_obs_deg"] = float(np.rad2deg(np.linalg.norm(D @ rv)))
        out["trans_err_obs_m"] = float(np.linalg.norm(D @ te))
    return out


def _nominal_deviation_deg(X_true: np.ndarray) -> float:
    from ..sim.sensors import R_HEAD_CAMERA_NOMINAL

    return float(np.rad2deg(Rotation.from_matrix(X_true[:3, :3] @ R_HEAD_CAMERA_NOMINAL.T).magnitude()))


# ----------------------------------------------------------------------------- the motion-based estimate
@dataclass(frozen=True)
class MotionEstimate:
    """What the motion-based calibration found on one capture: the offset it uses (s), whether
    the motion pins the offset (``excited``: the rotation alignment is confident), the alignment's
    sigma in camera frames and its reason, X^IC (4,4), the hand-eye directions (3,3) and
    observable mask (3,) (None when no fit), and ``source`` (``"registration.method"``)."""

    offset_s: float
    excited: bool
    sigma_frames: float
    reason: str
    T_head_camera: np.ndarray
    directions: np.ndarray | None
    observable: np.ndarray | None
    source: str


def _from_registration(cap: Capture) -> tuple[MotionEstimate, float]:
    """The motion-based calibration as users get it (``registration.method = "motion"``), with
    its run time (s); the offset's confidence and X^IC's observability from the result's
    ``motion`` record (:class:`~hops_graph.reference.motion_registration.MotionCalibration`)."""
    from ..reference.registration import register
    from ..reference.registration_config import RegistrationConfig

    t0 = time.perf_counter()
    res = register(cap, RegistrationConfig(method="motion"))
    dt = time.perf_counter() - t0
    off = getattr(res.motion, "alignment", None)
    fit = getattr(res.motion, "hand_eye", None)
    exc = None if fit is None else fit.excitation
    return MotionEstimate(
        float(res.camera_time_offset_s), bool(off is not None and off.confident),
        float(off.sigma_s / off.frame_s) if off is not None else float("nan"), off.reason if off is not None else "",
        res.T_head_camera, None if exc is None else exc.directions, None if exc is None else exc.observable,
        "registration.method"), dt


def _method_row(prefix: str, offset_s: float, X: np.ndarray, truth, rate_hz: float, D, obs, runtime_s: float) -> dict:
    err = offset_s - float(truth.camera_time_offset)
    e = calib_errors(X, np.asarray(truth.T_head_camera), D, obs)
    return {f"{prefix}_offset_s": offset_s, f"{prefix}_offset_err_s": err,
            f"{prefix}_offset_err_frames": err * rate_hz, f"{prefix}_runtime_s": runtime_s,
            **{f"{prefix}_{k}": v for k, v in e.items()}}


def _truth_row(case: CalibCase, cap: Capture, rate_hz: float) -> dict:
    truth = cap.gt.calib
    X = np.asarray(truth.T_head_camera)
    return {"capture": case.spec.name, "scenario": case.spec.scenario, "sim_seed": case.spec.seed,
            "duration_s": float(cap.body.t[-1] - cap.body.t[0]), "camera_rate_hz": rate_hz,
            "n_gated": int(cap.camera.gated().sum()), "true_offset_s": float(truth.camera_time_offset),
            "true_mount_translation_m": float(np.linalg.norm(X[:3, 3])),
            "true_mount_rotation_deg": _nominal_deviation_deg(X),
            **{k: case.planted[k] for k in ("pos_sigma_m", "rot_sigma_deg", "outlier_rate", "drift_factor",
                                            "low_conf_noise_gain")}}


def measure_capture(folder: str | Path, case: CalibCase) -> dict:
    """One row: the case's capture (read from ``folder``, cut) registered by the paper's method and
    by the motion-based one, against ``gt/calib.json`` (module docstring). A method that fails
    leaves its error message under ``<method>_error``."""
    from ..core.capture import read_capture
    from ..errors import HopsError
    from ..reference.registration import register
    from ..reference.registration_config import RegistrationConfig

    cap = cut_case(read_capture(folder), case)
    rate = 1.0 / float(np.median(np.diff(cap.camera.t)))
    row, truth = _truth_row(case, cap, rate), cap.gt.calib
    t0 = time.perf_counter()
    try:
        paper = register(cap, RegistrationConfig())
    except HopsError as e:
        return {**row, "paper_error": str(e), "motion_error": "no paper registration to fall back on"}
    t_paper = time.perf_counter() - t0
    try:
        me, t_motion = _from_registration(cap)
    except (HopsError, ValueError) as e:
        return {**row, **_method_row("paper", paper.camera_time_offset_s, paper.T_head_camera, truth, rate,
                                     None, None, t_paper), "motion_error": str(e)}
    row.update(excited=me.excited, offset_sigma_frames=me.sigma_frames, offset_reason=me.reason, motion_source=me.source,
               observable=None if me.observable is None else [bool(x) for x in me.observable],
               directions=None if me.directions is None else np.round(me.directions, 4).tolist())
    row.update(_method_row("paper", paper.camera_time_offset_s, paper.T_head_camera, truth, rate,
                           me.directions, me.observable, t_paper))
    row.update(_method_row("motion", me.offset_s, me.T_head_camera, truth, rate, me.directions, me.observable,
                           t_motion))
    return row


def run_case(case: CalibCase, cache: str) -> dict:
    """Simulate (once, into ``cache``) and measure one case: :func:`measure_capture`'s row."""
    return measure_capture(ensure_capture(case.spec, cache), case)

"""Settings of Step 2 (supp. 7.2): :class:`RegistrationConfig` and its named presets."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..core.capture import CONFIDENCE_GATE
from ..errors import ConfigError
from .time_offset import Score, ZMode

#: ``registration.method``: the paper's registration, or the motion-based calibration (issue 12).
Method = Literal["paper", "motion"]


@dataclass(frozen=True)
class RegistrationConfig:
    """Settings of Step 2 (supp. 7.2). Units in every name; the defaults and why are below.

    ``gate``: camera localizations with confidence >= gate (and a pose) are used, [0, 1]. 0.5 is
    the paper's gate.

    ``threshold_m``: RANSAC inlier radius in XY, m. 0.3 m: the residuals of step A hold the
    camera-head lever arm (about 0.1 m), the localization noise (a few cm) and the IMU drift
    within the fitted window; wrong localizations are metres off, so 0.3 m still separates them.

    ``iterations``: number of 2-point hypotheses per offset (the same samples for every offset,
    so that offsets are compared on equal terms). 128 finds an all-inlier pair with probability
    above 1 - 1e-15 at 50 % outliers, and above 0.99999 at 70 %.

    ``min_inliers``: fewest inliers a registration may rest on (and fewest gated localizations
    the step accepts).

    ``min_pair_distance_m``: a 2-point sample whose IMU points are closer than this is not a
    hypothesis (its yaw would be noise), m.

    ``offset_range_s``: (lowest, highest) candidate ``camera_time_offset``, s, with
    ``t_body = t_camera + offset``. ``offset_step_s``: grid step, s; None means one body frame
    (the median step of ``body.t``). The full grid is searched, no coarse-to-fine: measured
    0.2 s for 121 offsets x 1800 localizations and 0.6 s for 301 x 3000 (one core).

    ``window_s``: fit only the camera frames within the first ``window_s`` seconds (camera
    clock, from the first usable localization); None fits the whole recording, as the paper does.
    Default 60 s, because the IMU drifts (0.5-2 m over 5 minutes): over a long recording no single
    rigid X^WZ fits, RANSAC then keeps whichever stretch of the walk fits one transform, and the
    drift blurs the time-offset score. Near the start, where the drift has had least time to
    grow, X^WZ and the offset are sharp; Step 4 (bending) then corrects the drift that follows,
    whereas nothing downstream corrects a wrong time offset. Measured on 5-minute synthetic walks
    with 2 m of drift (6 seeds, threshold 0.3 m): time-offset error at most 1.5 body frames with
    the window against up to 13 globally; head XY error over the first minute 6 cm against
    37 cm. The price: before any bending, the error over the whole recording is larger with the
    window (RMS 0.96 m against 0.79 m), as a global fit spreads the drift both ways. With 0.5 m
    of drift both find the offset and the window still fits the first minute to 1.5 cm against
    17 cm. ``tests/test_registration.py::test_window_beats_global_fit_under_drift`` checks one.

    ``score``: how offsets are ranked. ``"count_then_rms"`` (the paper's RANSAC score with the
    RMS as tie-break): most inliers, then lowest inlier RMS. ``"msac"``: lowest truncated
    quadratic cost sum(min(r^2, threshold^2)), which weighs both at once and does not let one
    borderline point flip the choice.

    ``z_mode``: z translation of X^WZ. ``"zero"`` (the paper: XY alignment only; the estimated
    X^IC then absorbs any constant floor-height difference between Z and W). ``"median"``: the
    median over the inliers of (scene height - IMU height) of the head; it is only applied where
    the scene side is a head position (X^IC known, or the refinement C), because camera heights
    hold the camera's own height above the head joint. With X^IC estimated, a floor-height
    difference cannot be told apart from X^IC's z, so ``"median"`` mainly matters when
    ``calib.json`` gives X^IC.

    ``k``: number of closest frames whose per-frame X^IC are averaged (the paper's K=5); None
    averages over every inlier frame. Selecting the K frames where camera and head are *closest*
    favours frames whose noise pulls the camera towards the head, so with K=5 the estimated
    lever arm is shortened by about two to three times the localization noise (measured in the
    tests); None removes that bias at the cost of mixing in drift.

    ``refine``: run steps C and D (see the module docstring). ``refine_span_s``: half width of
    the offset grid searched again in step C, s. ``seed``: RANSAC samples.

    ``sync_lever_arm`` (not in the paper, off by default so that the reference stays the
    paper's): after step A, refine the time offset jointly with the camera lever arm
    (:func:`sync_time_offset_and_lever_arm`) and refit X^WZ at that offset; steps B-D then keep
    the offset. Without it, a camera ahead of the head joint biases the offset by about
    lever / walking speed (measured: 0.08 s with a 9 cm lever at 0.8 m/s; with it, under one
    body frame).

    ``method``: ``"paper"`` (default, the faithful reference) runs the steps above.
    ``"motion"`` (issue 12, :mod:`~hops_graph.reference.motion_registration`) first estimates the
    time offset by aligning the camera's relative rotations with the IMU head's
    (:mod:`hops_graph.calibration.rotation_offset`); when the motion pins it the XY registration
    runs at that one offset (still reported as estimated), otherwise the paper's grid search runs
    and the reason is logged and recorded. X^IC from steps B-D, averaged over every inlier frame
    whatever ``k`` says (measured on 10 standard captures: where the motion leaves X^IC's
    translation unobservable, K=5 leaves it 10-12 cm off, every inlier frame 2-11 cm; the hops
    head ATE 0.085 -> 0.073 m on average, the graph's unchanged), is then the prior of a hand-eye fit
    (:mod:`hops_graph.calibration.hand_eye`) that replaces it only in the directions the motion
    makes observable. Its settings (ignored by ``"paper"``):
    ``motion_offset_max_sigma_frames`` the largest jackknife sigma of the alignment's offset, in
    camera frames, that is trusted (default 0.5); ``motion_offset_min_sharpness`` the
    peak-to-second-peak ratio below which the angular-speed correlation recorded beside it
    (:mod:`hops_graph.calibration.time_offset`) is reported not confident (default 1.5); ``hand_eye_pair_gap_s`` the time
    between the two frames of a hand-eye motion pair, s (default 1 s: long enough to turn, short
    enough for the IMU's drift); ``hand_eye_max_sigma_rotation_deg`` /
    ``hand_eye_max_sigma_translation_m`` the largest predicted sigma of a component of X^IC that
    still counts as observable (default 1 deg / 0.02 m, the issue's accuracy targets).
    """

    gate: float = CONFIDENCE_GATE
    threshold_m: float = 0.3
    iterations: int = 128
    min_inliers: int = 10
    min_pair_distance_m: float = 0.5
    offset_range_s: tuple[float, float] = (-1.0, 1.0)
    offset_step_s: float | None = None
    window_s: float | None = 60.0
    score: Score = "count_then_rms"
    z_mode: ZMode = "zero"
    k: int | None = 5
    refine: bool = True
    refine_span_s: float = 0.1
    sync_lever_arm: bool = False
    seed: int = 0
    method: Method = "paper"
    motion_offset_min_sharpness: float = 1.5
    motion_offset_max_sigma_frames: float = 0.5
    hand_eye_pair_gap_s: float = 1.0
    hand_eye_max_sigma_rotation_deg: float = 1.0
    hand_eye_max_sigma_translation_m: float = 0.02

    def __post_init__(self):
        def bad(name, rule):
            raise ConfigError(f"registration config '{name}' = {getattr(self, name)!r}: {rule}")

        if not 0.0 <= self.gate <= 1.0:
            bad("gate", "must lie in [0, 1]")
        if not self.threshold_m > 0:
            bad("threshold_m", "must be > 0 m")
        if self.iterations < 1:
            bad("iterations", "must be >= 1")
        if self.min_inliers < 2:
            bad("min_inliers", "must be >= 2 (two points fix a 2D rigid transform)")
        if self.min_pair_distance_m < 0:
            bad("min_pair_distance_m", "must be >= 0 m")
        lo, hi = self.offset_range_s
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            bad("offset_range_s", "must be (lowest, highest) finite seconds with lowest <= highest")
        if self.offset_step_s is not None and not self.offset_step_s > 0:
            bad("offset_step_s", "must be > 0 s, or None for one body frame")
        if self.window_s is not None and not self.window_s > 0:
            bad("window_s", "must be > 0 s, or None for the whole recording")
        if self.score not in ("count_then_rms", "msac"):
            bad("score", "must be 'count_then_rms' or 'msac'")
        if self.z_mode not in ("zero", "median"):
            bad("z_mode", "must be 'zero' or 'median'")
        if self.k is not None and self.k < 1:
            bad("k", "must be >= 1, or None for every inlier frame")
        if self.refine_span_s < 0:
            bad("refine_span_s", "must be >= 0 s")
        if self.method not in ("paper", "motion"):
            bad("method", "must be 'paper' or 'motion'")
        if not 0.0 < self.motion_offset_max_sigma_frames <= 10.0:
            bad("motion_offset_max_sigma_frames", "must be in (0, 10] camera frames")
        if not self.motion_offset_min_sharpness >= 1.0:
            bad("motion_offset_min_sharpness", "must be >= 1 (the peak against the second peak)")
        if not self.hand_eye_pair_gap_s > 0:
            bad("hand_eye_pair_gap_s", "must be > 0 s")
        if not self.hand_eye_max_sigma_rotation_deg > 0:
            bad("hand_eye_max_sigma_rotation_deg", "must be > 0 deg")
        if not self.hand_eye_max_sigma_translation_m > 0:
            bad("hand_eye_max_sigma_translation_m", "must be > 0 m")


#: Named settings. ``"paper"``: the defaults, supp. 7.2 as written (K=5 closest frames, offset
#: from positions alone) plus the 60 s window. ``"accurate"``: the lever-arm time sync and X^IC
#: averaged over every inlier frame; on the synthetic captures of the tests it brings the time
#: offset from 5-9 body frames off to under one, and X^IC from about 10 cm off to under 3 mm.
PRESETS: dict[str, RegistrationConfig] = {
    "paper": RegistrationConfig(),
    "accurate": RegistrationConfig(sync_lever_arm=True, k=None),
}

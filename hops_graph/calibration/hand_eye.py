"""X^IC (camera -> head) by hand-eye calibration on relative motions, robust to wrong localizations.

With ``C_t = X^WZ H_t X^IC`` (``C`` the camera's pose in W, ``H`` the IMU head's in Z, the offset
already applied), the motion between two frames ``i, j`` satisfies ``X A = B X`` with
``A = C_i^-1 C_j`` (the camera's motion in its own frame), ``B = H_i^-1 H_j`` (the head's) and
``X = X^IC``: X^WZ drops out. This is the robot hand-eye problem with the head as the gripper,
frame Z as the robot base, W as the calibration target; OpenCV's ``calibrateHandEye`` solves it
(Tsai, Park, Horaud, Andreff, Daniilidis).

The IMU head drifts: its relative motion is good over seconds, not over the whole capture. So the
motion pairs are short (``pair_gap_s``), and OpenCV, which forms the motion between every two
poses it is given, only sees the frames of one short window at a time. Robustness: least median
of squares over hypotheses, each OpenCV's fit (``hypothesis_method``) on the frames of a random
window of ``window_s``, scored on every pair by the median of its normalized residual
``(B X)^-1 (X A)`` (rotation over the median rotation noise, translation likewise; no threshold to
tune to the sensor's noise); the pairs within ``inlier_factor`` robust sigmas of the best are the
inliers. The final fit is Park and Martin's closed form (rotation from the log-rotation axes of the
pairs, ``beta = R_X alpha``, solved with the SVD of ``sum alpha beta^T``; translation by least squares on
``(R_B - I) t_X = R_X t_A - t_B``) over the inlier pairs: OpenCV's Park on the same frames would
add the pairs across the whole capture, where the IMU has drifted.

The vertical (``use_vertical``): W and Z share it (X^WZ turns about it, and the IMU's drift is a
heading drift), so in every frame the up vector seen in the camera's frame, ``u_c = R_c^T e_z``,
and in the head's, ``u_h = R_h^T e_z``, satisfy ``u_h = R_X u_c`` whatever X^WZ's yaw. These
vectors join the pairs' in the rotation's SVD (frames whose vertical disagrees by more than
``inlier_factor`` robust sigmas left out): they fix X's rotation about the head's horizontal axes
from every frame, not only from the turns (measured on the calibration benchmark's 40 captures:
the RMS rotation error about the two well-excited directions 2.7 / 1.6 -> 1.0 / 0.9 deg).

Observability (:func:`motion_excitation`): a motion about the axis ``a`` (in the head frame) by the
angle ``theta`` tells nothing of X's rotation about ``a`` nor of its translation along ``a``. The
excitation matrix ``M = mean(theta^2 (I - a a^T))`` over the pairs has an eigenvalue per direction
``d``; its square root ``e_d`` (rad) is the motion's excitation there. With the fit's residual noise
(per axis, from the inlier pairs' RMS residuals ``s_rot``, ``s_t``) and ``N`` independent pairs,
the component's sigma is about ``s / (e_d sqrt(N))``. Localization errors are correlated in time
(drifting slowly, as visual localization does, and as the simulator makes them), so the pairs
count as independent only one per pair gap: ``N = min(pairs, span / pair_gap_s)``. The sigmas are then
raised to a delete-one-block jackknife's where it is larger (the fit without each of
``jackknife_blocks`` time blocks; the translation at the block's rotation in the directions the
motion fixes), which counts errors that vary over seconds. What no sigma from the data can see:
an error of the IMU's head orientation common to the whole capture is indistinguishable from a
different X^IC. On the simulator's captures the IMU head's tilt error, averaged over a capture,
is still 0.5-1 deg about each horizontal axis (measured against the truth): a floor under X^IC's
rotation for any fit on the IMU. A direction is observable when both sigmas are within ``max_sigma_rotation_deg``
and ``max_sigma_translation_m`` (and ``e_d`` above ``min_excitation_rad``); elsewhere a prior
should hold X: :func:`merge_with_prior` keeps the fit's observable components and the prior's
others.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from ..core.geometry import invert_pose, make_pose, relative_angle, rotation_angle

log = logging.getLogger(__name__)

#: OpenCV's hand-eye methods by name.
METHODS: dict[str, int] = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI, "park": cv2.CALIB_HAND_EYE_PARK, "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF, "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


@dataclass(frozen=True)
class HandEyeConfig:
    """Settings of :func:`hand_eye` (units in the names).

    ``hypothesis_method`` OpenCV's method for the hypotheses (:data:`METHODS`); ``pair_gap_s`` the
    time between the two frames of a motion pair; ``min_pair_rotation_deg`` pairs turning less
    carry little information and are skipped; ``window_s`` the span of a hypothesis' frames;
    ``window_frames`` how many frames of the window it uses; ``iterations`` hypotheses;
    ``inlier_factor`` robust sigmas; ``min_excitation_rad``, ``max_sigma_rotation_deg`` and
    ``max_sigma_translation_m`` the observability tests (module docstring); ``use_vertical``
    whether the vertical of every frame joins the rotation (module docstring); ``jackknife_blocks``
    the time blocks of the sigmas' jackknife; ``seed``.
    """

    hypothesis_method: str = "tsai"
    pair_gap_s: float = 1.0
    min_pair_rotation_deg: float = 5.0
    window_s: float = 4.0
    window_frames: int = 12
    iterations: int = 200
    inlier_factor: float = 2.5
    min_excitation_rad: float = 0.05
    max_sigma_rotation_deg: float = 1.0
    max_sigma_translation_m: float = 0.02
    use_vertical: bool = True
    jackknife_blocks: int = 10
    seed: int = 0


@dataclass(frozen=True)
class Excitation:
    """Per direction of the head frame (rows of ``directions``, (3,3)): the motion's excitation
    (rad), the sigmas of X^IC's rotation about it (deg) and translation along it (m), and whether
    both are observable (module docstring)."""

    directions: np.ndarray
    excitation_rad: np.ndarray
    sigma_rotation_deg: np.ndarray
    sigma_translation_m: np.ndarray
    observable: np.ndarray

    @property
    def all_observable(self) -> bool:
        return bool(self.observable.all())

    def describe(self) -> str:
        """One line per direction, for logs and the result's stats."""
        return "; ".join(
            f"{'observable' if ok else 'NOT observable'} about/along {np.round(d, 2).tolist()} (excitation "
            f"{e:.2f} rad, sigma {sr:.2f} deg / {100 * st:.1f} cm)"
            for d, e, sr, st, ok in zip(self.directions, self.excitation_rad, self.sigma_rotation_deg,
                                        self.sigma_translation_m, self.observable))


@dataclass(frozen=True)
class HandEyeResult:
    """``T_head_camera`` (4,4) the fit; ``pairs`` (P,2) frame indices of the motion pairs,
    ``inliers`` (P,) bool; ``rotation_residual_deg`` / ``translation_residual_m`` (P,) at the fit;
    ``excitation`` the observability."""

    T_head_camera: np.ndarray
    pairs: np.ndarray
    inliers: np.ndarray
    rotation_residual_deg: np.ndarray
    translation_residual_m: np.ndarray
    excitation: Excitation

    @property
    def inlier_share(self) -> float:
        return float(self.inliers.mean()) if len(self.inliers) else 0.0


def motion_pairs(t: np.ndarray, T_head: np.ndarray, gap_s: float, min_rotation_deg: float) -> np.ndarray:
    """Frame pairs (P,2): each frame with the first one at least ``gap_s`` later (at most twice
    that), kept when the head turns by at least ``min_rotation_deg`` between them."""
    t = np.asarray(t, float)
    k = np.searchsorted(t, t + gap_s - 1e-9, side="left")
    i = np.flatnonzero(k < len(t))
    j = k[i]
    keep = (t[j] - t[i]) <= 2.0 * gap_s
    i, j = i[keep], j[keep]
    ang = relative_angle(T_head[i, :3, :3], T_head[j, :3, :3])
    ok = ang >= np.deg2rad(min_rotation_deg)
    return np.c_[i[ok], j[ok]]


def pair_residuals(X: np.ndarray, T_head: np.ndarray, T_cam: np.ndarray, pairs: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (rad) and translation (m) residuals (P,) of ``(B X)^-1 (X A)`` per pair."""
    i, j = pairs[:, 0], pairs[:, 1]
    A = invert_pose(T_cam[i]) @ T_cam[j]
    B = invert_pose(T_head[i]) @ T_head[j]
    E = invert_pose(B @ X) @ (X @ A)
    return rotation_angle(E[:, :3, :3]), np.linalg.norm(E[:, :3, 3], axis=1)


def _solve(T_head: np.ndarray, T_cam: np.ndarray, frames: np.ndarray, method: str) -> np.ndarray | None:
    """OpenCV's hand-eye fit on ``frames``: head = gripper in base Z, W = target seen by the camera."""
    T_wc_inv = invert_pose(T_cam[frames])
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)  # it logs every degenerate draw
    try:
        R, t = cv2.calibrateHandEye(list(T_head[frames, :3, :3]), list(T_head[frames, :3, 3]),
                                    list(T_wc_inv[:, :3, :3]), list(T_wc_inv[:, :3, 3]), method=METHODS[method])
    except cv2.error:
        return None
    finally:
        cv2.utils.logging.setLogLevel(level)
    if not (np.isfinite(R).all() and np.isfinite(t).all()):
        return None
    return make_pose(R, np.asarray(t, float).reshape(3))


def motion_excitation(T_head: np.ndarray, pairs: np.ndarray, config: HandEyeConfig | None = None,
                      residual_rotation_rad: float = 0.0, residual_translation_m: float = 0.0,
                      independent: float | None = None) -> Excitation:
    """The excitation of the head's relative motions over ``pairs`` and the sigmas it gives the fit
    with the pairs' RMS residuals ``residual_*`` and ``independent`` pairs (default: all of them;
    module docstring)."""
    cfg = config or HandEyeConfig()
    i, j = pairs[:, 0], pairs[:, 1]
    rv = Rotation.from_matrix(np.swapaxes(T_head[i, :3, :3], 1, 2) @ T_head[j, :3, :3]).as_rotvec()
    theta = np.linalg.norm(rv, axis=1)
    a = rv / np.maximum(theta, 1e-12)[:, None]
    M = np.einsum("p,pij->ij", theta ** 2, np.eye(3)[None] - a[:, :, None] * a[:, None, :]) / max(len(pairs), 1)
    w, V = np.linalg.eigh(M)
    exc = np.sqrt(np.maximum(w, 0.0))
    n = len(pairs) if independent is None else min(len(pairs), independent)
    root_n = np.sqrt(max(n, 1.0)) * np.maximum(exc, 1e-12)
    s_rot = np.rad2deg(residual_rotation_rad / np.sqrt(3.0)) / root_n
    s_t = residual_translation_m / np.sqrt(3.0) / root_n
    ok = (exc >= cfg.min_excitation_rad) & (s_rot <= cfg.max_sigma_rotation_deg) & (s_t <= cfg.max_sigma_translation_m)
    return Excitation(V.T.copy(), exc, s_rot, s_t, ok)


def merge_with_prior(X_fit: np.ndarray, X_prior: np.ndarray, excitation: Excitation) -> np.ndarray:
    """X^IC with the fit's rotation and translation in the observable directions of the head frame
    and the prior's in the others."""
    D = excitation.directions
    keep = D.T @ np.diag(excitation.observable.astype(float)) @ D  # projector onto the observable span
    d_rot = Rotation.from_matrix(X_fit[:3, :3] @ X_prior[:3, :3].T).as_rotvec()
    R = Rotation.from_rotvec(keep @ d_rot).as_matrix() @ X_prior[:3, :3]
    t = X_prior[:3, 3] + keep @ (X_fit[:3, 3] - X_prior[:3, 3])
    return make_pose(R, t)


def park_martin(T_head: np.ndarray, T_cam: np.ndarray, pairs: np.ndarray, up_frames: np.ndarray | None = None
                ) -> np.ndarray:
    """Park and Martin's closed-form ``X`` from motion pairs (module docstring); with
    ``up_frames`` (indices) the vertical of those frames joins the rotation's vectors
    (:func:`up_vectors`)."""
    i, j = pairs[:, 0], pairs[:, 1]
    A = invert_pose(T_cam[i]) @ T_cam[j]
    B = invert_pose(T_head[i]) @ T_head[j]
    alpha = Rotation.from_matrix(A[:, :3, :3]).as_rotvec()
    beta = Rotation.from_matrix(B[:, :3, :3]).as_rotvec()
    if up_frames is not None and len(up_frames):
        u_cam, u_head = up_vectors(T_head, T_cam, up_frames)
        alpha, beta = np.r_[alpha, u_cam], np.r_[beta, u_head]
    U, _, Vt = np.linalg.svd(alpha.T @ beta)  # R_X turns the camera's axes onto the head's
    R = Vt.T @ np.diag([1.0, 1.0, np.linalg.det(Vt.T @ U.T)]) @ U.T
    return make_pose(R, _translation(A, B, R))


def _translation(A: np.ndarray, B: np.ndarray, R: np.ndarray) -> np.ndarray:
    """X's translation (3,) by least squares on ``(R_B - I) t_X = R_X t_A - t_B`` over the pairs'
    camera motions ``A`` and head motions ``B`` (P,4,4), at X's rotation ``R``."""
    lhs = (B[:, :3, :3] - np.eye(3)).reshape(-1, 3)
    rhs = (A[:, :3, 3] @ R.T - B[:, :3, 3]).reshape(-1)
    return np.linalg.lstsq(lhs, rhs, rcond=None)[0]


def up_vectors(T_head: np.ndarray, T_cam: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The vertical (W's and Z's shared +z) in the camera's frame and in the head's, (K,3) each, at
    ``frames``: ``u_head = R_X u_cam`` whatever X^WZ's yaw."""
    return T_cam[frames, 2, :3], T_head[frames, 2, :3]


def _up_inliers(X: np.ndarray, T_head: np.ndarray, T_cam: np.ndarray, frames: np.ndarray, factor: float) -> np.ndarray:
    """The ``frames`` whose vertical agrees with ``X`` within ``factor`` robust sigmas."""
    u_cam, u_head = up_vectors(T_head, T_cam, frames)
    ang = np.arccos(np.clip(np.einsum("ij,kj,ki->k", X[:3, :3], u_cam, u_head), -1.0, 1.0))
    return frames[ang <= factor * max(1.4826 * float(np.median(ang)), 1e-9)]


def _normalized(r: np.ndarray, d: np.ndarray) -> np.ndarray:
    return np.hypot(r / max(np.median(r), 1e-9), d / max(np.median(d), 1e-9))


def _lmeds(t, T_head, T_cam, pairs, cfg: HandEyeConfig, rng) -> np.ndarray | None:
    """The hypothesis (4,4) whose normalized pair residuals have the least median."""
    best, best_med = None, np.inf
    starts = t[pairs[:, 0]]
    for _ in range(cfg.iterations):
        t0 = starts[rng.integers(len(starts))]
        win = np.flatnonzero((t >= t0) & (t <= t0 + cfg.window_s))
        if len(win) < 3:
            continue
        frames = np.sort(rng.choice(win, min(cfg.window_frames, len(win)), replace=False))
        X = _solve(T_head, T_cam, frames, cfg.hypothesis_method)
        if X is None:
            continue
        r, d = pair_residuals(X, T_head, T_cam, pairs)
        med = float(np.median(np.hypot(r / np.deg2rad(1.0), d / 0.01)))  # 1 deg ~ 1 cm
        if med < best_med:
            best, best_med = X, med
    return best


def _inliers(X, T_head, T_cam, pairs, factor: float) -> np.ndarray:
    r, d = pair_residuals(X, T_head, T_cam, pairs)
    sr, sd = 1.4826 * np.median(r), 1.4826 * np.median(d)
    return (r <= factor * max(sr, 1e-9)) & (d <= factor * max(sd, 1e-9))


def hand_eye(t: np.ndarray, T_head: np.ndarray, T_cam: np.ndarray, config: HandEyeConfig | None = None
             ) -> HandEyeResult | None:
    """X^IC from the IMU head's poses ``T_head`` (K,4,4, frame Z) and the camera's ``T_cam``
    (K,4,4, W) at the same times ``t`` (K,) s (the camera frames to trust, the offset applied).
    None when fewer than three motion pairs turn enough or no fit holds."""
    cfg = config or HandEyeConfig()
    if cfg.hypothesis_method not in METHODS:
        raise ValueError(f"hand-eye method must be one of {sorted(METHODS)}, got {cfg.hypothesis_method!r}")
    pairs = motion_pairs(t, T_head, cfg.pair_gap_s, cfg.min_pair_rotation_deg)
    if len(pairs) < 3:
        log.info("hand-eye: %d motion pairs turn by %.1f deg or more (need 3)", len(pairs), cfg.min_pair_rotation_deg)
        return None
    X0 = _lmeds(np.asarray(t, float), T_head, T_cam, pairs, cfg, np.random.default_rng(cfg.seed))
    if X0 is None:
        return None
    inl = _inliers(X0, T_head, T_cam, pairs, cfg.inlier_factor)
    if inl.sum() < 3:
        return None
    up = np.arange(len(t)) if cfg.use_vertical else None
    X = park_martin(T_head, T_cam, pairs[inl], up)
    refit = _inliers(X, T_head, T_cam, pairs, cfg.inlier_factor)
    if refit.sum() >= 3:
        inl = refit
        up = None if up is None else _up_inliers(X, T_head, T_cam, up, cfg.inlier_factor)
        X = park_martin(T_head, T_cam, pairs[inl], up)
    r, d = pair_residuals(X, T_head, T_cam, pairs)
    span = float(t[pairs[inl, 1]].max() - t[pairs[inl, 0]].min())
    exc = motion_excitation(T_head, pairs[inl], cfg, float(np.sqrt(np.mean(r[inl] ** 2))),
                            float(np.sqrt(np.mean(d[inl] ** 2))), span / cfg.pair_gap_s)
    exc = _with_jackknife(exc, X, np.asarray(t, float), T_head, T_cam, pairs[inl], up, cfg)
    log.info("hand-eye: %d of %d motion pairs inliers%s; %s", int(inl.sum()), len(pairs),
             "" if up is None else f", the vertical of {len(up)} frames", exc.describe())
    return HandEyeResult(X, pairs, inl, np.rad2deg(r), d, exc)


def _with_jackknife(exc: Excitation, X: np.ndarray, t: np.ndarray, T_head, T_cam, pairs: np.ndarray,
                    up: np.ndarray | None, cfg: HandEyeConfig) -> Excitation:
    """``exc`` with each direction's sigmas raised to the delete-one-block jackknife's (the fit
    without each of ``cfg.jackknife_blocks`` time blocks of pairs and frames), which counts the
    errors correlated in time (the IMU's smooth joint-angle errors) that the residuals' model
    treats as independent; the observability tests redone on the raised sigmas."""
    edges = np.quantile(t[pairs[:, 0]], np.linspace(0.0, 1.0, cfg.jackknife_blocks + 1))
    block = np.clip(np.searchsorted(edges, t[pairs[:, 0]], side="right") - 1, 0, cfg.jackknife_blocks - 1)
    up_block = None if up is None else np.clip(np.searchsorted(edges, t[up], side="right") - 1, 0,
                                               cfg.jackknife_blocks - 1)
    D = exc.directions
    held = D.T @ np.diag((exc.sigma_rotation_deg <= cfg.max_sigma_rotation_deg).astype(float)) @ D
    i, j = pairs[:, 0], pairs[:, 1]
    A, B = invert_pose(T_cam[i]) @ T_cam[j], invert_pose(T_head[i]) @ T_head[j]
    rots, trans = [], []
    for b in range(cfg.jackknife_blocks):
        keep = block != b
        if keep.sum() < 3:
            continue
        Xb = park_martin(T_head, T_cam, pairs[keep], None if up is None else up[up_block != b])
        rv = Rotation.from_matrix(Xb[:3, :3] @ X[:3, :3].T).as_rotvec()
        rots.append(rv)
        # the translation at the block's rotation in the directions the motion fixes, the full fit's
        # in the others (a rotation the data leaves free would swing the translation with it)
        Rb = Rotation.from_rotvec(held @ rv).as_matrix() @ X[:3, :3]
        trans.append(_translation(A[keep], B[keep], Rb) - X[:3, 3])
    K = len(rots)
    if K < 3:
        return exc
    def spread(v):
        v = np.asarray(v) @ D.T
        return np.sqrt((K - 1) / K * np.sum((v - v.mean(axis=0)) ** 2, axis=0))
    s_rot = np.maximum(exc.sigma_rotation_deg, np.rad2deg(spread(rots)))
    s_t = np.maximum(exc.sigma_translation_m, spread(trans))
    ok = ((exc.excitation_rad >= cfg.min_excitation_rad) | (up is not None)) & (s_rot <= cfg.max_sigma_rotation_deg) \
        & (s_t <= cfg.max_sigma_translation_m)
    return Excitation(D, exc.excitation_rad, s_rot, s_t, ok)

"""The camera-IMU time offset by aligning the camera's relative rotations with the IMU head's (issue 12).

The head camera and the IMU head are one rigid body: over any two camera frames ``i, j`` the
camera's relative rotation ``Qc = Rc_i^T Rc_j`` (localizations in W) is the head's
``Qh = Rh(t_i + tau)^T Rh(t_j + tau)`` (IMU head in Z, at body times ``t_camera + tau``) seen
through the mounting rotation ``B`` of X^IC: ``Qc = B^T Qh B``. Neither X^WZ (it cancels in a
relative rotation) nor X^IC's translation enters, and B is solved with the offset: for every
candidate ``tau`` the rotation vectors of the pairs give B in closed form (Kabsch on
``log Qc -> log Qh``, the rotation part of Park and Martin's hand-eye solution) and the residual of
a pair is the angle of ``B Qc B^T Qh^T``. This uses the full 3D relative rotation, not only its
angle (the angular-speed correlation of :mod:`~hops_graph.calibration.time_offset` keeps only the
norm), so a head turn about any axis moves the residual at first order in the offset error.

The cost of an offset is the sum over pairs of the truncated squared residual ``min(r, c)^2``: a
wrong localization (either frame of a pair) costs ``c^2`` whatever the offset and does not pull
it. Pairs are formed at several baselines (default 0.5, 1 and 2 s: long enough that the head
turns differently at the two ends, short enough for the IMU's drift). A coarse grid over the
plausible range with a generous ``c`` finds the basin; then ``c`` is set to
``clip_sigmas`` times the robust scale of the residuals there and a fine grid with a parabola
through its lowest three points gives the offset below a frame (the head sampled by slerp at the
shifted times: the exact model at any shift).

Confidence (:attr:`RotationAlignment.confident`): the offset's standard deviation by a
delete-one-block jackknife over time blocks of pairs (the IMU's errors are smooth over tenths of
a second and the pairs share frames, so the pairs' residuals are not independent and a
curvature-based sigma would be several times too small); confident when that sigma is at most
``max_sigma_frames`` of a camera frame, the best local minimum of the coarse curve outside the
main basin costs at least ``min_contrast`` more (relative) than the best (a periodic motion,
for instance a straight walk without head turns, gives minima a stride apart), the minimum is not
at the edge of the range and at least ``min_inlier_pairs`` pairs are inliers.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.geometry import relative_angle
from .time_offset import _local_maxima, _main_lobe, _parabola_peak, camera_pairs

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RotationAlignmentConfig:
    """Settings of :func:`align_rotations` (units in the names).

    ``range_s`` the plausible offsets ``t_body - t_camera``; ``coarse_step_s`` / ``fine_step_s``
    the two grids (the fine one spans two coarse steps either side of the coarse minimum);
    ``baselines_s`` the times between the two frames of a pair (pairs further apart than
    ``max_baseline_factor`` times it, across a gap, are not formed); ``max_pairs`` pairs kept
    (evenly) on long captures, bounding the cost; ``coarse_clip_deg`` the truncation on the coarse
    grid; ``clip_sigmas`` the fine truncation in robust scales of the residuals (at least
    ``min_clip_deg``); ``irls_iterations`` solves of B per offset, each on the pairs inside the
    truncation of the previous one; the confidence tests ``max_sigma_frames`` (camera frames),
    ``min_contrast`` (relative cost of the second basin) and ``min_inlier_pairs``;
    ``jackknife_blocks`` the time blocks of the offset's sigma.
    """

    range_s: tuple[float, float] = (-1.0, 1.0)
    coarse_step_s: float = 1.0 / 60.0
    fine_step_s: float = 1.0 / 480.0
    baselines_s: tuple[float, ...] = (0.5, 1.0, 2.0)
    max_baseline_factor: float = 1.5
    max_pairs: int = 3000
    coarse_clip_deg: float = 15.0
    clip_sigmas: float = 3.0
    min_clip_deg: float = 1.0
    irls_iterations: int = 3
    max_sigma_frames: float = 1.0 / 6.0
    min_contrast: float = 0.05
    min_inlier_pairs: int = 50
    jackknife_blocks: int = 10


@dataclass(frozen=True)
class RotationAlignment:
    """What :func:`align_rotations` found.

    ``offset_s`` the offset ``t_body - t_camera`` (None without usable pairs); ``confident`` and
    ``reason`` (module docstring; "" when confident); ``sigma_s`` the offset's standard deviation
    (inflated as the module docstring says); ``frame_s`` the camera's median frame period;
    ``R_head_camera`` (3,3) the mounting rotation B at the offset; ``residual_deg`` the inliers'
    RMS residual; ``n_pairs`` / ``n_inlier_pairs``; ``contrast`` the second basin's relative extra
    cost; ``offsets_s`` / ``costs`` the coarse curve (mean truncated cost per pair).
    """

    offset_s: float | None
    confident: bool
    reason: str
    sigma_s: float = float("inf")
    frame_s: float = float("nan")
    R_head_camera: np.ndarray | None = None
    residual_deg: float = float("nan")
    n_pairs: int = 0
    n_inlier_pairs: int = 0
    contrast: float = float("nan")
    offsets_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    costs: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _kabsch(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The rotation B (3,3) minimizing ``sum w |B b - a|^2`` over vectors (P,3)."""
    U, _, Vt = np.linalg.svd((b * w[:, None]).T @ a)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    return Vt.T @ np.diag([1.0, 1.0, d]) @ U.T


class _HeadRotations:
    """The IMU head's rotation at any body time inside the recording, by slerp (the geodesic
    between the two neighbouring samples, ``R_k exp(f log(R_k^T R_k+1))``), on matrices: scipy's
    ``Slerp`` does the same through rotation products that cost most of the search."""

    def __init__(self, t_body: np.ndarray, R_head: np.ndarray):
        self.t = t_body
        self.R = R_head
        self.log_step = Rotation.from_matrix(np.swapaxes(R_head[:-1], 1, 2) @ R_head[1:]).as_rotvec()

    def __call__(self, t: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        f = (t - self.t[k]) / (self.t[k + 1] - self.t[k])
        return self.R[k] @ Rotation.from_rotvec(f[:, None] * self.log_step[k]).as_matrix()


class _Pairs:
    """The camera's relative rotations over the pairs, and the head's at any offset."""

    def __init__(self, t_body, R_head, t_cam, R_cam, usable, cfg: RotationAlignmentConfig):
        self.head = _HeadRotations(t_body, R_head)
        lo, hi = cfg.range_s
        P = []
        for b in cfg.baselines_s:
            p = camera_pairs(t_cam, usable, b, cfg.max_baseline_factor)
            P.append(p[(t_cam[p[:, 0]] + lo >= t_body[0]) & (t_cam[p[:, 1]] + hi <= t_body[-1])])
        P = np.concatenate(P) if P else np.zeros((0, 2), np.int64)
        if len(P) > cfg.max_pairs:
            P = P[np.linspace(0, len(P) - 1, cfg.max_pairs).round().astype(int)]
        self.ta, self.tb = t_cam[P[:, 0]], t_cam[P[:, 1]]
        self.Qc = np.swapaxes(R_cam[P[:, 0]], 1, 2) @ R_cam[P[:, 1]]
        self.log_c = Rotation.from_matrix(self.Qc).as_rotvec() if len(P) else np.zeros((0, 3))
        self.frames = len(np.unique(P)) if len(P) else 0

    def __len__(self) -> int:
        return len(self.ta)

    def residuals(self, tau: float, clip: float, iterations: int) -> tuple[np.ndarray, np.ndarray]:
        """Residual angles (P,) rad at offset ``tau`` and the B (3,3) solved on the pairs inside
        ``clip`` (IRLS with 0/1 weights)."""
        Qh = np.swapaxes(self.head(self.ta + tau), 1, 2) @ self.head(self.tb + tau)
        log_h = Rotation.from_matrix(Qh).as_rotvec()
        w = np.ones(len(Qh))
        for _ in range(max(1, iterations)):
            B = _kabsch(log_h, self.log_c, w)
            r = relative_angle(B @ self.Qc @ B.T, Qh)
            inside = r < clip
            if inside.sum() < 3:
                break
            w = inside.astype(float)
        return r, B

    def pair_costs(self, tau: float, clip: float, iterations: int) -> np.ndarray:
        """The truncated squared residuals (P,) at offset ``tau``."""
        r, _ = self.residuals(tau, clip, iterations)
        return np.minimum(r, clip) ** 2

    def cost(self, tau: float, clip: float, iterations: int) -> float:
        return float(np.sum(self.pair_costs(tau, clip, iterations)))


def _parabola_min(x: np.ndarray, y: np.ndarray, k: int) -> float:
    """Vertex of the parabola through the grid minimum ``k`` of ``y`` and its neighbours
    (``x[k]`` at the grid's edge): the correlation's peak refinement on ``-y``."""
    if 0 < k < len(x) - 1:
        return _parabola_peak(x[k - 1:k + 2], -y[k - 1:k + 2])
    return float(x[k])


def _second_basin(c: np.ndarray, k: int) -> float:
    """The lowest local minimum of the curve ``c`` outside the basin of its minimum ``k`` (the run
    where it rises monotonically from ``k``); ``inf`` when there is none."""
    a, b = _main_lobe(-c, k)
    mins = [i for i in _local_maxima(-c) if i < a or i > b]
    return float(min(c[i] for i in mins)) if mins else float("inf")


def align_rotations(t_body: np.ndarray, R_head: np.ndarray, t_cam: np.ndarray, R_cam: np.ndarray,
                    usable: np.ndarray, config: RotationAlignmentConfig | None = None) -> RotationAlignment:
    """The offset ``t_body - t_camera`` (s) and the mounting rotation that align the camera's
    relative rotations with the IMU head's (module docstring).

    ``t_body`` (N,) s sorted and ``R_head`` (N,3,3) the IMU head's rotations in Z; ``t_cam`` (M,)
    s sorted and ``R_cam`` (M,3,3) the camera's in W; ``usable`` (M,) bool the frames to use
    (gated, finite).
    """
    cfg = config or RotationAlignmentConfig()
    t_body, t_cam, usable = np.asarray(t_body, float), np.asarray(t_cam, float), np.asarray(usable, bool)
    frame_s = float(np.median(np.diff(t_cam))) if len(t_cam) > 1 else float("nan")
    pairs = _Pairs(t_body, np.asarray(R_head, float), t_cam, np.asarray(R_cam, float), usable, cfg)
    if len(pairs) < cfg.min_inlier_pairs:
        return RotationAlignment(None, False, f"{len(pairs)} camera frame pairs inside the body recording for every "
                                 f"offset in {cfg.range_s} s (need {cfg.min_inlier_pairs})", frame_s=frame_s,
                                 n_pairs=len(pairs))
    lo, hi = cfg.range_s
    grid = np.arange(lo, hi + 1e-12, cfg.coarse_step_s)
    clip = np.deg2rad(cfg.coarse_clip_deg)
    costs = np.array([pairs.cost(x, clip, cfg.irls_iterations) for x in grid]) / len(pairs)
    k = int(np.argmin(costs))
    contrast = _second_basin(costs, k) / max(costs[k], 1e-300) - 1.0
    tau, fine, C = float(grid[k]), np.zeros(0), np.zeros((0, len(pairs)))
    for _ in range(2):   # the truncation from the residuals at the current offset, then the fine grid
        r, _ = pairs.residuals(tau, clip, cfg.irls_iterations)
        inside = r[r < clip]
        if len(inside) >= 3:
            clip = max(cfg.clip_sigmas * 1.4826 * float(np.median(inside)), np.deg2rad(cfg.min_clip_deg))
        fine = np.arange(tau - 2 * cfg.coarse_step_s, tau + 2 * cfg.coarse_step_s + 1e-12, cfg.fine_step_s)
        fine = fine[(fine >= lo - 1e-12) & (fine <= hi + 1e-12)]
        C = np.stack([pairs.pair_costs(x, clip, cfg.irls_iterations) for x in fine])
        cf = C.sum(axis=1)
        tau = _parabola_min(fine, cf, int(np.argmin(cf)))
    sigma = _jackknife_sigma(fine, C, pairs.ta, cfg.jackknife_blocks)
    return _conclude(pairs, tau, sigma, clip, frame_s, grid, costs, k, contrast, cfg)


def _jackknife_sigma(fine: np.ndarray, C: np.ndarray, t_pair: np.ndarray, blocks: int) -> float:
    """The offset's standard deviation by the delete-one-block jackknife over ``blocks`` runs of
    consecutive pairs (by time): the minimum of the fine cost without each block, their spread
    scaled by ``(K - 1) / K``. Blocks of seconds keep the errors that are correlated in time (the
    IMU's smooth joint-angle errors, drift) inside one block, which a per-pair sigma would count as
    independent."""
    order = np.argsort(t_pair, kind="stable")
    parts = [p for p in np.array_split(order, blocks) if len(p)]
    if len(parts) < 3:
        return float("inf")
    total = C.sum(axis=1)
    est = np.array([_parabola_min(fine, c, int(np.argmin(c)))
                    for c in (total - C[:, p].sum(axis=1) for p in parts)])
    K = len(est)
    return float(np.sqrt((K - 1) / K * np.sum((est - est.mean()) ** 2)))


def _conclude(pairs: _Pairs, tau: float, sigma: float, clip: float, frame_s: float, grid, costs, k: int,
              contrast: float, cfg: RotationAlignmentConfig) -> RotationAlignment:
    """The mounting rotation and the confidence tests at the refined ``tau``."""
    r, B = pairs.residuals(tau, clip, cfg.irls_iterations)
    inside = r < clip
    n_in = int(inside.sum())
    rms = float(np.rad2deg(np.sqrt(np.mean(r[inside] ** 2)))) if n_in else float("nan")
    reason = ""
    if k in (0, len(grid) - 1):
        reason = f"the best offset lies at the edge of the searched range {cfg.range_s} s"
    elif n_in < cfg.min_inlier_pairs:
        reason = f"only {n_in} of {len(pairs)} camera frame pairs agree with the head's rotation (need {cfg.min_inlier_pairs})"
    elif contrast < cfg.min_contrast:
        reason = (f"ambiguous: a second minimum costs only {100 * contrast:.1f} % more than the best "
                  f"(need {100 * cfg.min_contrast:.0f} %)")
    elif not sigma <= cfg.max_sigma_frames * frame_s:
        reason = (f"the motion does not pin the offset: sigma {1e3 * sigma:.1f} ms = {sigma / frame_s:.2f} camera "
                  f"frames (need <= {cfg.max_sigma_frames:.2f})")
    log.debug("rotation alignment: offset %.4f s, sigma %.2f ms, %d/%d inlier pairs, rms %.2f deg%s",
              tau, 1e3 * sigma, n_in, len(pairs), rms, f": {reason}" if reason else "")
    return RotationAlignment(tau, not reason, reason, sigma, frame_s, B, rms, len(pairs), n_in, float(contrast),
                             grid, costs)

"""The simulator's noise models: time-correlated random processes (:func:`ou_process`,
:func:`smooth_noise`) and the error of a visual localization (:func:`localize`), shared by the
IMU (:mod:`hops_graph.sim.imu`), the camera and the object localizations
(:mod:`hops_graph.sim.camera`). Every draw comes from the generator passed in."""
from __future__ import annotations

import numpy as np
from scipy.signal import lfilter
from scipy.spatial.transform import Rotation

from ..core.geometry import make_pose
from .config import CameraConfig, ObjectLocConfig


def ou_process(rng: np.random.Generator, n: int, dt: float, sigma: float, tau: float,
               shape: tuple[int, ...] = ()) -> np.ndarray:
    """``n`` samples (n, *shape) of a stationary Ornstein-Uhlenbeck process, spacing ``dt`` s.

    ``sigma`` is the stationary standard deviation and ``tau`` s the correlation time:
    ``x_k = a x_{k-1} + sigma sqrt(1 - a^2) w_k`` with ``a = exp(-dt / tau)``. The white draws are
    taken even when ``sigma`` is 0, so the stream's use does not depend on the value.
    """
    w = rng.standard_normal((n,) + tuple(shape))
    if n == 0 or sigma == 0.0:
        return np.zeros_like(w)
    a = float(np.exp(-dt / tau))
    x0 = sigma * w[0]
    out = np.empty_like(w)
    out[0] = x0
    if n > 1:
        out[1:], _ = lfilter([sigma * np.sqrt(1.0 - a * a)], [1.0, -a], w[1:], axis=0, zi=(a * x0)[None])
    return out


def smooth_noise(rng: np.random.Generator, n: int, dt: float, sigma: float, tau: float,
                 shape: tuple[int, ...] = ()) -> np.ndarray:
    """``n`` samples (n, *shape) of smooth stationary noise: white noise through two first-order
    lags of time constant ``tau`` s (a critically damped second-order process), scaled to the
    stationary standard deviation ``sigma``.

    Unlike an OU process its frame-to-frame steps shrink like ``dt / tau`` rather than
    ``sqrt(dt / tau)``, so it adds no jitter. A burn-in of ``10 tau`` is drawn and dropped; the
    draws are taken even when ``sigma`` is 0.
    """
    burn = int(np.ceil(10.0 * tau / dt))
    w = rng.standard_normal((n + burn,) + tuple(shape))
    if n == 0 or sigma == 0.0:
        return np.zeros((n,) + tuple(shape))
    a = float(np.exp(-dt / tau))
    gain = sigma * np.sqrt((1.0 - a * a) ** 3 / (1.0 + a * a))  # sum of (k+1)^2 a^(2k) = (1+a^2)/(1-a^2)^3
    y = lfilter([gain], [1.0, -2.0 * a, a * a], w, axis=0)
    return y[burn:]

def random_unit(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` random unit vectors (n,3), uniform on the sphere."""
    v = rng.standard_normal((n, 3))
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def median_dt(t: np.ndarray, fallback: float) -> float:
    """The median step of the times ``t`` (s); ``fallback`` for fewer than two."""
    return float(np.median(np.diff(t))) if len(t) > 1 else fallback


def localize(rng: np.random.Generator, T_true: np.ndarray, fail: np.ndarray, outlier_rate: np.ndarray,
             low: np.ndarray, low_max_conf: float, cfg: CameraConfig | ObjectLocConfig
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noisy localizations of true poses (M,4,4): poses (NaN where ``fail``), confidences, outlier mask.

    A frame that does not fail is an outlier with probability ``outlier_rate`` (per frame). Its
    confidence is Beta(conf_beta_a, conf_beta_b) (good) or Beta(outlier_conf_beta_a, _b)
    (outlier), replaced by a uniform draw in [0, ``low_max_conf``] where ``low``. A good frame's
    error has per-axis sigmas ``pos_sigma_m`` and ``rot_sigma_deg`` times
    ``1 + low_conf_noise_gain (1 - c)``, the rotation error applied in the local frame
    (``R = R_true exp([n]x)``); an outlier is ``outlier_min_m``..``outlier_max_m`` off in a random
    direction and rotated by up to ``outlier_rot_max_deg`` about a random axis.
    """
    m = len(T_true)
    # every draw is made for every frame, so the stream's use does not depend on the masks
    u_out = rng.random(m)
    c_good = rng.beta(cfg.conf_beta_a, cfg.conf_beta_b, m)
    c_out = rng.beta(cfg.outlier_conf_beta_a, cfg.outlier_conf_beta_b, m)
    c_low = low_max_conf * rng.random(m)
    n_pos = rng.standard_normal((m, 3))
    n_rot = rng.standard_normal((m, 3))
    out_dir = random_unit(rng, m)
    out_mag = rng.uniform(cfg.outlier_min_m, cfg.outlier_max_m, m)
    out_axis = random_unit(rng, m)
    out_ang = np.deg2rad(cfg.outlier_rot_max_deg) * rng.random(m)

    outlier = ~fail & (u_out < outlier_rate)
    conf = np.where(outlier, c_out, c_good)
    conf = np.where(low, c_low, conf)
    scale = 1.0 + cfg.low_conf_noise_gain * (1.0 - conf)
    dp = np.where(outlier[:, None], out_dir * out_mag[:, None], cfg.pos_sigma_m * scale[:, None] * n_pos)
    drv = np.where(outlier[:, None], out_axis * out_ang[:, None],
                   np.deg2rad(cfg.rot_sigma_deg) * scale[:, None] * n_rot)
    R = (Rotation.from_matrix(T_true[:, :3, :3]) * Rotation.from_rotvec(drv)).as_matrix()
    T = make_pose(R, T_true[:, :3, 3] + dp)
    T[fail] = np.nan
    conf = np.where(fail, 0.0, np.clip(conf, 0.0, 1.0))
    return T, conf, outlier


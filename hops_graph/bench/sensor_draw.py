"""Sensor parameters drawn per capture over wide ranges, independently of the simulator's
defaults, and the simulator overrides that plant them: shared by the calibration benchmark
(:mod:`.calibration`, issue 12) and the ``robustness`` suite (:mod:`.suite`, issue 13).

The ranges (:data:`RANGES`): time offset ``t_body - t_camera`` uniform in [-1, 1] s; X^IC's
translation in a random direction, its norm uniform in [0, 15] cm; its rotation off the nominal
mounting by a pitch uniform in [-6, 6] deg and a per-axis jitter of std uniform in [0, 2] deg;
camera translation noise log-uniform in 1-10 cm, rotation noise 0.3-3 deg; high-confidence
outliers (confidences drawn like a good frame's) uniform in 0-40 %; IMU drift (heading and
position random walks) log-uniform in 0.3-5 times the default; confidence calibration good to
poor (``camera.low_conf_noise_gain`` uniform in [0, 2]); a duration uniform in 10-60 s and a start
fraction (used by the calibration benchmark's cut).
"""
from __future__ import annotations

import numpy as np

#: The drawn ranges (documented in the module docstring; written into the JSON).
RANGES: dict[str, tuple[float, float]] = {
    "duration_s": (10.0, 60.0), "time_offset_s": (-1.0, 1.0), "mount_translation_norm_m": (0.0, 0.15),
    "mount_pitch_deg": (-6.0, 6.0), "mount_jitter_deg": (0.0, 2.0), "pos_sigma_m": (0.01, 0.10),
    "rot_sigma_deg": (0.3, 3.0), "outlier_rate": (0.0, 0.4), "drift_factor": (0.3, 5.0),
    "low_conf_noise_gain": (0.0, 2.0),
}
#: The simulator's default drift densities (``imu.*``), scaled by the drift factor.
_DRIFT_DEFAULTS = {"heading_rw_deg_per_sqrt_s": 0.25, "position_rw_m_per_sqrt_s": 0.035}


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def draw_planted(rng: np.random.Generator) -> dict:
    """The planted values of one capture (:data:`RANGES`)."""
    u = rng.standard_normal(3)
    p = {"duration_s": rng.uniform(*RANGES["duration_s"]), "time_offset_s": rng.uniform(*RANGES["time_offset_s"]),
         "mount_translation_m": (u / np.linalg.norm(u) * rng.uniform(*RANGES["mount_translation_norm_m"])).tolist(),
         "mount_pitch_deg": rng.uniform(*RANGES["mount_pitch_deg"]),
         "mount_jitter_deg": rng.uniform(*RANGES["mount_jitter_deg"]),
         "pos_sigma_m": _log_uniform(rng, *RANGES["pos_sigma_m"]),
         "rot_sigma_deg": _log_uniform(rng, *RANGES["rot_sigma_deg"]),
         "outlier_rate": rng.uniform(*RANGES["outlier_rate"]),
         "drift_factor": _log_uniform(rng, *RANGES["drift_factor"]),
         "low_conf_noise_gain": rng.uniform(*RANGES["low_conf_noise_gain"]),
         "start_fraction": rng.uniform()}
    return {k: (round(v, 6) if isinstance(v, float) else [round(x, 6) for x in v]) for k, v in p.items()}


def planted_overrides(p: dict) -> tuple[str, ...]:
    """The simulator settings (``section.key=value``) that plant ``p``."""
    cam = "sensors.camera."
    t = ",".join(f"{x:.6f}" for x in p["mount_translation_m"])
    drift = tuple(f"sensors.imu.{k}={v * p['drift_factor']:.6g}" for k, v in _DRIFT_DEFAULTS.items())
    return (f"{cam}time_offset_s={p['time_offset_s']:.6f}", f"{cam}time_offset_jitter_s=0",
            f"{cam}mount_translation_m=[{t}]", f"{cam}mount_jitter_m=0",
            f"{cam}mount_pitch_down_deg={p['mount_pitch_deg']:.6f}", f"{cam}mount_jitter_deg={p['mount_jitter_deg']:.6f}",
            f"{cam}pos_sigma_m={p['pos_sigma_m']:.6f}", f"{cam}rot_sigma_deg={p['rot_sigma_deg']:.6f}",
            f"{cam}outlier_rate={p['outlier_rate']:.6f}", f"{cam}outlier_conf_beta_a=5", f"{cam}outlier_conf_beta_b=2",
            f"{cam}low_conf_noise_gain={p['low_conf_noise_gain']:.6f}", *drift,
            "scenario.scene_point_spacing_m=0.3")

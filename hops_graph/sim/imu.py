"""The simulated IMU suit: heading and position drift of the root (:func:`imu_drift`) and
smooth joint-angle noise, the body expressed in the IMU frame Z (:func:`simulate_imu`); see
:class:`~hops_graph.sim.config.ImuConfig`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.capture import BodyStream
from ..core.geometry import matrix_to_rotvec, rot_z, rotvec_to_matrix
from .config import ImuConfig
from .noise import median_dt, ou_process, smooth_noise
from .truth import Truth


@dataclass
class ImuSim:
    """The simulated IMU stream and its errors.

    ``body`` in frame Z; ``heading_error`` (N,) rad, the yaw error psi of the root; ``drift`` (N,3)
    m, the drifted root minus the true root, in W (z is always 0).
    """

    body: BodyStream
    heading_error: np.ndarray
    drift: np.ndarray


def imu_drift(t: np.ndarray, root_translation: np.ndarray, rng: np.random.Generator,
              cfg: ImuConfig) -> tuple[np.ndarray, np.ndarray]:
    """Heading error psi (N,) rad and drifted root path (N,3) m in W of a body-worn IMU suit.

    ``p_imu[k] = p[0] + sum_{i<k} Rz(psi_i) (p[i+1] - p[i]) + e_xy[k]``: the true displacements
    rotated by the accumulated heading error, plus an XY position random walk ``e_xy``. Both
    psi and e_xy start at 0 and are integrals of OU processes (see :class:`ImuConfig`).
    """
    t = np.asarray(t, np.float64)
    p = np.asarray(root_translation, np.float64)
    n = len(t)
    dt_k = np.diff(t)
    dt = median_dt(t, 1.0 / 60.0)
    rate = ou_process(rng, n, dt, np.deg2rad(cfg.heading_rw_deg_per_sqrt_s) / np.sqrt(2.0 * cfg.heading_corr_s),
                      cfg.heading_corr_s)
    vel = ou_process(rng, n, dt, cfg.position_rw_m_per_sqrt_s / np.sqrt(2.0 * cfg.position_corr_s),
                     cfg.position_corr_s, (2,))
    psi = np.concatenate([[0.0], np.cumsum(rate[:-1] * dt_k)])
    e_xy = np.vstack([np.zeros((1, 2)), np.cumsum(vel[:-1] * dt_k[:, None], axis=0)])
    d = np.diff(p, axis=0)
    c, s = np.cos(psi[:-1]), np.sin(psi[:-1])
    p_imu = p.copy()
    p_imu[1:, 0] = p[0, 0] + np.cumsum(c * d[:, 0] - s * d[:, 1])
    p_imu[1:, 1] = p[0, 1] + np.cumsum(s * d[:, 0] + c * d[:, 1])
    p_imu[:, :2] += e_xy
    return psi, p_imu


def simulate_imu(truth: Truth, T_world_imu: np.ndarray, rng: np.random.Generator, cfg: ImuConfig) -> ImuSim:
    """The IMU motion capture of ``truth``: drifted, with joint-angle noise, expressed in frame Z.

    The root gets the drifted path and the yaw error, ``R_Z_root = R_WZ^T Rz(psi) R_W_root``,
    ``p_Z = R_WZ^T (p_imu - t_WZ)``; every other joint's local rotation is multiplied on the right
    by a smooth rotation-vector error of ``joint_noise_deg`` per axis (:func:`smooth_noise`). The skeleton and the
    clock are the truth's.
    """
    t = np.asarray(truth.t, np.float64)
    n, J = truth.local_rotvec.shape[:2]
    psi, p_imu = imu_drift(t, truth.root_translation, rng, cfg)
    noise = smooth_noise(rng, n, median_dt(t, 1.0 / 60.0), np.deg2rad(cfg.joint_noise_deg),
                         cfg.joint_noise_corr_s, (J - 1, 3))
    R_wz, t_wz = T_world_imu[:3, :3], T_world_imu[:3, 3]
    R_root = rot_z(psi) @ rotvec_to_matrix(truth.local_rotvec[:, 0])
    rv = np.array(truth.local_rotvec, dtype=np.float64, copy=True)
    rv[:, 0] = matrix_to_rotvec(R_wz.T @ R_root)
    if cfg.joint_noise_deg > 0 and J > 1:
        local = Rotation.from_rotvec(rv[:, 1:].reshape(-1, 3)) * Rotation.from_rotvec(noise.reshape(-1, 3))
        rv[:, 1:] = local.as_rotvec().reshape(n, J - 1, 3)
    root_z = (p_imu - t_wz) @ R_wz  # rows: R_wz^T (p - t)
    body = BodyStream(t.copy(), tuple(truth.joint_names), np.asarray(truth.parents, np.int64).copy(),
                      np.asarray(truth.offsets, np.float64).copy(), rv, root_z)
    drift = p_imu - truth.root_translation
    return ImuSim(body, psi, drift)


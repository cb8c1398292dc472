"""Tape-like curvature preservation: the XY path keeps the IMU's turning (eq. 2 as least squares).

HOPS' flex tape (F_tr, eq. 1-2) lets the XY root path bend while penalizing changes of its
discrete curvature. As a residual over three consecutive root poses (keys R0, R1, R2):

    r = a - Rot2(psi1 - psi1_imu) a_imu,    a = p2 - 2 p1 + p0 (XY, m)

the path's second difference seen from the middle frame's heading must equal the IMU path's.
It is the curvature times the squared step length, so, unlike the turning angle itself, it stays
defined when the person stands still (both sides vanish). The whole path may still rotate and
shift; only its local shape is held. Residual in m (2,).
"""
from __future__ import annotations

import numpy as np

from ._custom import custom_factor
from ._lie import yaw_and_gradient


def curvature_residual(P0, P1, P2, a_imu: np.ndarray, psi_imu: float, *, jac: bool = True):
    p0, p1, p2 = P0.translation(), P1.translation(), P2.translation()
    R1 = P1.rotation().matrix()
    a = (p2 - 2.0 * p1 + p0)[:2]
    psi1 = float(np.arctan2(R1[1, 0], R1[0, 0]))
    d = psi1 - psi_imu
    c, s = np.cos(d), np.sin(d)
    ax, ay = float(a_imu[0]), float(a_imu[1])
    r = np.array([a[0] - (c * ax - s * ay), a[1] - (s * ax + c * ay)])
    if not jac:
        return r, None
    _, g1 = yaw_and_gradient(R1)
    dq = np.array([-s * ax - c * ay, c * ax - s * ay])   # d(Rot2(d) a_imu)/dd
    J0 = np.zeros((2, 6))
    J0[:, 3:] = P0.rotation().matrix()[:2, :]
    J1 = np.zeros((2, 6))
    J1[:, :3] = -dq[:, None] * g1[None, :]
    J1[:, 3:] = -2.0 * R1[:2, :]
    J2 = np.zeros((2, 6))
    J2[:, 3:] = P2.rotation().matrix()[:2, :]
    return r, [J0, J1, J2]


def curvature_factor(k0: int, k1: int, k2: int, p_imu: np.ndarray, psi1_imu: float, noise):
    """``p_imu`` (3,2 or 3,3): the IMU root positions of the three frames; ``psi1_imu`` the IMU
    root heading (rad) of the middle one, both in the same (any) frame."""
    p = np.asarray(p_imu, np.float64)
    a_imu = (p[2] - 2.0 * p[1] + p[0])[:2].copy()
    psi = float(psi1_imu)

    def residual(P0, P1, P2, *, jac=True):
        return curvature_residual(P0, P1, P2, a_imu, psi, jac=jac)

    return custom_factor(noise, [k0, k1, k2], ("pose", "pose", "pose"), residual)

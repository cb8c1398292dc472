"""Camera prior family: a head-camera localization is the head pose composed with X^IC.

Keys: head pose ``H`` (Pose3, W) of the keyframe the localization is attached to, the head-camera
transform ``C`` = X^IC (Pose3, shared by all localizations), and the camera-IMU time offset
``tau`` (Vector1, s, shared). The model of the camera pose at the localization's time is

    cam = H * D0 * Exp(xi * (tau - tau0)) * C

where ``D0`` is the IMU head's relative motion from the keyframe to the localization's time at
the offset ``tau0`` (from the IMU's forward kinematics) and ``xi`` the IMU head's body twist
there (rad/s, m/s): the first-order effect of a change of the time offset. The residual, in the
localization's camera frame ``Z``, is ``[Log(R_Z^T R_cam), R_Z^T (p_cam - p_Z)]`` (rad, m). Only
localizations with confidence at or above the gate are made into factors (the caller gates);
the noise is wrapped in a robust kernel against wrong localizations.
"""
from __future__ import annotations

import numpy as np

from ._custom import custom_factor
from ._lie import skew, so3_jr_inv, so3_log


def camera_residual(H, C, tau: np.ndarray, Z, D0, xi: np.ndarray, tau0: float):
    """Residual (6,) and Jacobians w.r.t. H (6x6), C (6x6), tau (6x1). H, C, Z, D0: gtsam.Pose3."""
    import gtsam

    s = float(tau[0]) - tau0
    D = D0.compose(gtsam.Pose3.Expmap(xi * s))
    cam = H.compose(D).compose(C)
    R_H, p_H = H.rotation().matrix(), np.asarray(H.translation())
    R_D, p_D = D.rotation().matrix(), np.asarray(D.translation())
    R_C, p_C = C.rotation().matrix(), np.asarray(C.translation())
    R_Z, p_Z = Z.rotation().matrix(), np.asarray(Z.translation())
    R_cam, p_cam = cam.rotation().matrix(), np.asarray(cam.translation())
    phi = so3_log(R_Z.T @ R_cam)
    r = np.concatenate([phi, R_Z.T @ (p_cam - p_Z)])
    Jinv = so3_jr_inv(phi)
    RZc = R_Z.T @ R_cam
    q = R_D @ p_C + p_D
    J_H = np.zeros((6, 6))
    J_H[:3, :3] = Jinv @ (R_D @ R_C).T
    J_H[3:, :3] = -R_Z.T @ R_H @ skew(q)
    J_H[3:, 3:] = R_Z.T @ R_H
    J_C = np.zeros((6, 6))
    J_C[:3, :3] = Jinv
    J_C[3:, 3:] = RZc
    w, v = xi[:3], xi[3:]
    eta_w = R_C.T @ w
    eta_v = R_C.T @ (v + np.cross(w, p_C))
    J_t = np.concatenate([Jinv @ eta_w, RZc @ eta_v]).reshape(6, 1)
    return r, [J_H, J_C, J_t]


def camera_factor(key_head: int, key_head_camera: int, key_offset: int, T_world_camera: np.ndarray,
                  D0: np.ndarray, xi: np.ndarray, tau0: float, noise):
    """One gated localization ``T_world_camera`` (4x4) attached to a head keyframe by ``D0`` (4x4)."""
    import gtsam

    Z, D0p = gtsam.Pose3(T_world_camera), gtsam.Pose3(D0)
    xi = np.asarray(xi, np.float64).copy()
    tau0 = float(tau0)

    def residual(H, C, tau):
        return camera_residual(H, C, tau, Z, D0p, xi, tau0)

    return custom_factor(noise, [key_head, key_head_camera, key_offset], ("pose", "pose", "vector"), residual)

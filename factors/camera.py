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
from ._lie import skew, so3_jr_inv


def camera_residual(H, C, tau: np.ndarray, Z, D0, xi: np.ndarray, tau0: float, *, jac: bool = True):
    """Residual (6,) and Jacobians w.r.t. H (6x6), C (6x6), tau (6x1) (None when ``jac`` is
    false). H, C, Z, D0: gtsam.Pose3; ``xi`` (6,) the twist, ``tau0`` the offset of D0, s."""
    import gtsam

    s = float(tau[0]) - tau0
    D = D0.compose(gtsam.Pose3.Expmap(xi * s)) if s != 0.0 else D0
    DC = D.compose(C)
    E = Z.between(H.compose(DC))          # Z^-1 cam: (R_Z^T R_cam, R_Z^T (p_cam - p_Z))
    RE = E.rotation()
    phi = gtsam.Rot3.Logmap(RE)
    r = np.concatenate([phi, E.translation()])
    if not jac:
        return r, None
    Jinv = so3_jr_inv(phi)
    R_E = RE.matrix()
    R_ZH = Z.rotation().matrix().T @ H.rotation().matrix()
    q = DC.translation()
    J_H = np.zeros((6, 6))
    J_H[:3, :3] = Jinv @ DC.rotation().matrix().T
    J_H[3:, :3] = -R_ZH @ skew(q)
    J_H[3:, 3:] = R_ZH
    J_C = np.zeros((6, 6))
    J_C[:3, :3] = Jinv
    J_C[3:, 3:] = R_E
    R_C = C.rotation().matrix()
    p_C = C.translation()
    w, v = xi[:3], xi[3:]
    wxp = np.array([w[1] * p_C[2] - w[2] * p_C[1], w[2] * p_C[0] - w[0] * p_C[2], w[0] * p_C[1] - w[1] * p_C[0]])
    J_t = np.concatenate([Jinv @ (w @ R_C), R_E @ ((v + wxp) @ R_C)]).reshape(6, 1)
    return r, [J_H, J_C, J_t]


def camera_factor(key_head: int, key_head_camera: int, key_offset: int, T_world_camera: np.ndarray,
                  D0: np.ndarray, xi: np.ndarray, tau0: float, noise):
    """One gated localization ``T_world_camera`` (4x4) attached to a head keyframe by ``D0`` (4x4)."""
    import gtsam

    Z, D0p = gtsam.Pose3(T_world_camera), gtsam.Pose3(D0)
    xi = np.asarray(xi, np.float64).copy()
    tau0 = float(tau0)

    def residual(H, C, tau, *, jac=True):
        return camera_residual(H, C, tau, Z, D0p, xi, tau0, jac=jac)

    return custom_factor(noise, [key_head, key_head_camera, key_offset], ("pose", "pose", "vector"), residual)

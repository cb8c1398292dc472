"""The energy of F_theta (eq. 4) on a window about the control frames, with its analytic
gradient: :class:`_PoseProblem`, which :func:`~hops_graph.reference.pose_bend.run_pose_bend`
minimises (its variables, the control term through forward kinematics, the bending energies of
the local rotations and of the root XY translation). The energy and its smoothing:
``docs/bending.md``.
"""
from __future__ import annotations

import numpy as np

from ..core.kinematics import forward_kinematics
from .pose_bend_config import PoseBendOptions


def _left_jacobian(phi: np.ndarray) -> np.ndarray:
    """Left Jacobian of SO(3) (...,3,3): exp([phi + d]) ~ exp([J_l(phi) d]) exp([phi])."""
    th2 = np.einsum("...i,...i->...", phi, phi)
    th = np.sqrt(th2)
    small = th < 1e-4
    ths = np.where(small, 1.0, th)
    c1 = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ths)) / ths ** 2)
    c2 = np.where(small, 1.0 / 6.0 - th2 / 120.0, (ths - np.sin(ths)) / ths ** 3)
    Kx = np.zeros(phi.shape + (3,))
    Kx[..., 0, 1], Kx[..., 0, 2] = -phi[..., 2], phi[..., 1]
    Kx[..., 1, 0], Kx[..., 1, 2] = phi[..., 2], -phi[..., 0]
    Kx[..., 2, 0], Kx[..., 2, 1] = -phi[..., 1], phi[..., 0]
    return np.eye(3) + c1[..., None, None] * Kx + c2[..., None, None] * (Kx @ Kx)


class _PoseProblem:
    """Eq. 4 on a window, with variables ``z = [dtheta (W,F,3), dgamma_xy (W,2)]`` (``dgamma`` only
    with ``opts.optimize_root``)."""

    def __init__(self, rv, tr, parents, offsets, free, cj, tgt, frames, cfg, opts=PoseBendOptions()):
        self.rv, self.tr = rv, tr
        self.optimize_root = opts.optimize_root
        self.parents, self.offsets = parents, offsets
        self.free, self.cfg = free, cfg
        N = rv.shape[0]
        self.start = max(0, int(frames.min()) - cfg.window_frames)
        self.stop = min(N, int(frames.max()) + cfg.window_frames + 1)
        W = self.stop - self.start
        self.W, self.F = W, free.shape[0]
        self.n_theta = W * self.F * 3
        self.n = self.n_theta + (W * 2 if self.optimize_root else 0)
        self.cj, self.tgt, self.frames = cj, tgt, frames
        self.wf = frames - self.start                     # window index of each control frame
        free_pos = -np.ones(rv.shape[1], dtype=np.int64)
        free_pos[free] = np.arange(self.F)
        # (control, ancestor) pairs whose rotation moves the control joint, ancestor free
        kk, aa = [], []
        for k, j in enumerate(cj):
            a = parents[j]
            while a >= 0:
                if free_pos[a] >= 0:
                    kk.append(k)
                    aa.append(a)
                a = parents[a]
        self.kk = np.array(kk, dtype=np.int64)
        self.aa = np.array(aa, dtype=np.int64)
        self.fa = free_pos[self.aa] if len(aa) else np.zeros(0, np.int64)
        self.pa = parents[self.aa] if len(aa) else np.zeros(0, np.int64)
        # differences that touch the window, in an extended window with 2 zero frames each side
        ext_frames = np.arange(self.start - 2, self.stop + 2)
        valid = (ext_frames >= 0) & (ext_frames < N)
        self.d1_ok = valid[1:] & valid[:-1]                # D between ext i and i+1
        self.d2_ok = valid[2:] & valid[1:-1] & valid[:-2]  # D2 centred at ext i+1

    def split(self, z):
        th = z[:self.n_theta].reshape(self.W, self.F, 3)
        gm = z[self.n_theta:].reshape(self.W, 2) if self.optimize_root else None
        return th, gm

    def apply(self, z):
        th, gm = self.split(z)
        rv = self.rv.copy()
        tr = self.tr.copy()
        rv[self.start:self.stop][:, self.free] += th
        if gm is not None:
            tr[self.start:self.stop, :2] += gm
        return rv, tr

    def loss_grad(self, z, delta=0.0):
        """Loss and gradient; ``delta`` > 0 smooths every norm, 0 is the autograd convention."""
        th, gm = self.split(z)
        g_th = np.zeros_like(th)
        # control term at the control frames only
        rv_c = self.rv[self.frames].copy()
        rv_c[:, self.free] += th[self.wf]
        tr_c = self.tr[self.frames].copy()
        if gm is not None:
            tr_c[:, :2] += gm[self.wf]
        x, R = forward_kinematics(self.parents, self.offsets, rv_c, tr_c)
        K = self.cj.shape[0]
        xk = x[np.arange(K), self.cj]
        r = xk[:, :2] - self.tgt
        d = np.sqrt(np.einsum("ij,ij->i", r, r) + delta * delta)
        D = float(np.mean(d))
        safe = np.where(d > 0, d, 1.0)
        gr = np.where((d > 0)[:, None], r / safe[:, None], 0.0) / K      # dD/dx_xy
        g3 = np.concatenate([gr, np.zeros((K, 1))], axis=1)
        if self.kk.size:
            kk, aa = self.kk, self.aa
            lever = xk[kk] - x[kk, aa]
            omega = np.cross(lever, g3[kk])                  # dD/d(world rotation vector)
            Rp = np.where((self.pa >= 0)[:, None, None], R[kk, np.maximum(self.pa, 0)], np.eye(3))
            Jl = _left_jacobian(rv_c[kk, aa])
            gvec = np.einsum("nji,nj->ni", Jl, np.einsum("nji,nj->ni", Rp, omega))
            np.add.at(g_th, (self.wf[kk], self.fa), gvec)
        g_gm = None
        if gm is not None:
            g_gm = np.zeros_like(gm)
            np.add.at(g_gm, self.wf, gr)
        # E_theta: sum_t ||D dtheta_t||
        lam = self.cfg.lam
        E, G1 = _sum_norm_diff(th.reshape(self.W, -1), self.d1_ok, 1, delta)
        g_th += lam * G1.reshape(th.shape)
        if gm is not None:
            E2, G2 = _sum_norm_diff(gm, self.d2_ok, 2, delta)
            g_gm += lam * G2
            E += E2
        loss = D + lam * E
        grad = g_th.ravel() if g_gm is None else np.concatenate([g_th.ravel(), g_gm.ravel()])
        return loss, grad, d


def _sum_norm_diff(v, ok, order, delta):
    """sum over valid rows of ||D^order v|| (v zero-padded by 2 rows each side) and its gradient.

    With ``delta`` = 0 the gradient at a zero difference is 0 (torch's norm convention); with
    ``delta`` > 0 each norm is ``sqrt(||.||^2 + delta^2) - delta``.
    """
    W = v.shape[0]
    ext = np.zeros((W + 4,) + v.shape[1:])
    ext[2:W + 2] = v
    if order == 1:
        Dv = ext[1:] - ext[:-1]
    else:
        Dv = ext[2:] - 2.0 * ext[1:-1] + ext[:-2]
    Dv = Dv * ok[:, None]
    n2 = np.einsum("ij,ij->i", Dv, Dv)
    if delta > 0:
        nrm = np.sqrt(n2 + delta * delta)
        E = float(np.sum(nrm - delta))
        U = Dv / nrm[:, None]
    else:
        nrm = np.sqrt(n2)
        E = float(np.sum(nrm))
        U = np.where((nrm > 0)[:, None], Dv / np.where(nrm > 0, nrm, 1.0)[:, None], 0.0)
    G = np.zeros_like(ext)
    if order == 1:
        G[1:] += U
        G[:-1] -= U
    else:
        G[2:] += U
        G[1:-1] -= 2.0 * U
        G[:-2] += U
    return E, G[2:W + 2]

"""The crate of a BVH-driven truth: where the clip's hands hold it, and how it follows them.

:func:`choose_contact` picks the contact frames in the clip (both hands close together in front of
the body, 0.25-1.3 m high, and moving); :func:`design_crate` makes a floor-bound crate with a pull
handle follow the hands over them (or be pushed like a cart ahead of the body when the hands hold
nothing), held still for :data:`HOLD_S` at each end of the contact and never moving outside it,
its body behind the handle bar and clear of the legs; :func:`target_reach` says how far the arms
must stretch to its contact points. Used by :mod:`.bvh_motion`.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..core.arm_ik import arm_chain
from ..core.geometry import make_pose, rot_z, transform_points, yaw_of
from .motion import smootherstep
from .scene import crate_spec

#: Crate depth along the pulling direction, m.
CRATE_DEPTH = 0.5
#: The object holds still for this long at each end of the contact, s.
HOLD_S = 0.3


def choose_contact(t: np.ndarray, x: np.ndarray, R_root: np.ndarray, il: int, ir: int,
                   rate_hz: float) -> tuple[int, int, str]:
    """Contact frames (first, last) where both hands are within 0.6 m of each other, their
    midpoint 0.1 m or more in front of the root and 0.25-1.3 m high, and it moves faster than
    0.15 m/s (longest such run, gaps below 0.5 s closed, widened by 0.3 s); else the middle half."""
    n = len(t)
    mid = 0.5 * (x[:, il] + x[:, ir])
    gap = np.linalg.norm(x[:, il] - x[:, ir], axis=1)
    fwd = R_root[:, :2, 0]
    fwd = fwd / np.maximum(np.linalg.norm(fwd, axis=1, keepdims=True), 1e-9)
    ahead = np.einsum("ni,ni->n", mid[:, :2] - x[:, 0, :2], fwd)
    sm = ndimage.gaussian_filter1d(mid[:, :2], 0.25 * rate_hz, axis=0, mode="nearest")
    speed = np.linalg.norm(np.gradient(sm, 1.0 / rate_hz, axis=0), axis=1)
    ok = (gap < 0.6) & (ahead > 0.1) & (mid[:, 2] > 0.25) & (mid[:, 2] < 1.3) & (speed > 0.15)
    ok = ndimage.binary_closing(ok, structure=np.ones(max(1, int(0.5 * rate_hz))))
    lab, k = ndimage.label(ok)
    margin = int(round(0.5 * rate_hz))
    if k:
        sizes = ndimage.sum(ok, lab, index=np.arange(1, k + 1))
        best = int(np.argmax(sizes)) + 1
        idx = np.flatnonzero(lab == best)
        pad = int(round(0.3 * rate_hz))
        a, b = max(idx[0] - pad, margin), min(idx[-1] + pad, n - 1 - margin)
        if (b - a) / rate_hz >= 1.5:
            return int(a), int(b), "hands"
    return n // 4, (3 * n) // 4, "middle"


def _follow(ref_xy: np.ndarray, ref_yaw: np.ndarray, offset: float, k0: int, k1: int, rate_hz: float,
            hold_s: tuple[float, float]) -> np.ndarray:
    """Planar crate poses (x, y, yaw) (N,3): ``offset`` m ahead of a reference trajectory over the
    contact k0..k1, held still for ``hold_s`` (start, end) s at its ends and easing in and out over
    0.5 s, exactly constant outside the contact."""
    n = len(ref_xy)
    q = np.column_stack([ref_xy + offset * np.column_stack([np.cos(ref_yaw), np.sin(ref_yaw)]), ref_yaw])
    a = k0 + int(round(hold_s[0] * rate_hz))
    b = k1 - int(round(hold_s[1] * rate_hz))
    r = max(1, min(int(round(0.5 * rate_hz)), (b - a) // 3))
    k = np.arange(n)
    w_in = smootherstep((k - a) / r)[:, None]
    w_out = smootherstep((b - k) / r)[:, None] if b < n - 1 else np.ones((n, 1))
    qa, qb = q[a].copy(), q[b].copy()
    out = q + (1.0 - w_in) * (qa - q) + (1.0 - w_out) * (qb - q)
    out[k <= a] = qa
    out[k >= b] = qb
    return out


def design_crate(x, Rw, parents, offsets, il, ir, k0, k1, how, rate, mode=None):
    """The crate (planar poses (N,3), spec, contacts) for contact frames k0..k1. ``mode`` "hands"
    follows the hands when they are close together in front of the body, "body" pushes a cart-like
    crate ahead of the body otherwise (then a "middle" contact runs from 40 % of the clip to its end)."""
    n = len(x)
    mid = 0.5 * (x[:, il] + x[:, ir])
    lr = x[:, il] - x[:, ir]
    sel = slice(k0, k1 + 1)
    if mode is None:
        fwd = Rw[:, 0, :2, 0]
        ahead = np.einsum("ni,ni->n", mid[:, :2] - x[:, 0, :2], fwd / np.linalg.norm(fwd, axis=1, keepdims=True))
        mode = "hands" if (np.linalg.norm(lr[sel], axis=1).mean() < 0.6 and ahead[sel].mean() > 0.1) else "body"
        if mode == "body" and how == "middle":
            k0, k1 = int(0.4 * n), n - 1
            sel = slice(k0, k1 + 1)
    chains = [arm_chain(parents, offsets, j) for j in (il, ir)]
    if mode == "hands":
        # follow the hands: midpoint and the left-right vector, smoothed
        width_h = float(np.linalg.norm(lr[sel], axis=1).mean())
        low = []  # the crate's top: the hands' mean height, raised where a stretched arm cannot reach
        for j, chain in zip((il, ir), chains):
            S = x[sel, chain.shoulder]
            horiz = np.linalg.norm(x[sel, j, :2] - S[:, :2], axis=1)
            low.append(S[:, 2] - np.sqrt(np.maximum((0.95 * chain.length) ** 2 - horiz ** 2, 0.0)))
        top = float(np.clip(max(mid[sel, 2].mean(), float(np.max(low)) + 0.02), 0.27, 1.12))
        ref_xy = ndimage.gaussian_filter1d(mid[:, :2], 0.2 * rate, axis=0, mode="nearest")
        ref_yaw = ndimage.gaussian_filter1d(np.unwrap(np.arctan2(-lr[:, 0], lr[:, 1])), 0.4 * rate, mode="nearest")
        q = _follow(ref_xy, ref_yaw, 0.0, k0, k1, rate, (HOLD_S, HOLD_S))
    else:
        # the hands do not hold anything: a cart-like crate pushed ahead of the body
        width_h = 0.8 * float(np.linalg.norm(x[0, chains[0].shoulder] - x[0, chains[1].shoulder]))
        L = min(c.length for c in chains)
        a = 0.3 * L / 0.58
        hs = float(np.median([np.median(x[sel, c.shoulder, 2]) for c in chains]))
        top = float(np.clip(hs - np.sqrt(max((0.82 * L) ** 2 - a ** 2, 0.0)), 0.27, 1.12))
        ref_xy = ndimage.gaussian_filter1d(x[:, 0, :2], 0.5 * rate, axis=0, mode="nearest")
        ref_yaw = ndimage.gaussian_filter1d(np.unwrap(yaw_of(Rw[:, 0])), 0.5 * rate, mode="nearest")
        q = _follow(ref_xy, ref_yaw, a, k0, k1, rate, (0.0, HOLD_S if k1 < n - 1 else 0.0))
    q, spec, contacts = _behind_bar(x, q, sel, parents, chains, width_h, top)
    return mode, k0, k1, q, spec, contacts


def _behind_bar(x, q, sel, parents, chains, width_h: float, top: float):
    """Keep the crate clear of the legs and trunk: a handle bar at the hands (height ``top``, the
    hands ``width_h`` apart), the crate behind it. Returns the planar poses (N,3) moved behind the
    bar, the crate's spec and its contact points (object frame)."""
    arm = _arm_joints(parents, chains)
    span = max(0.4, width_h + 0.1)
    box_h = float(np.clip(top - 0.12, 0.25, 0.8))
    c, s = np.cos(q[sel, 2]), np.sin(q[sel, 2])
    rel = x[sel][:, ~arm, :2] - q[sel, None, :2]
    fx = c[:, None] * rel[..., 0] + s[:, None] * rel[..., 1]
    fy = -s[:, None] * rel[..., 0] + c[:, None] * rel[..., 1]
    near = (np.abs(fy) < span / 2 + 0.15) & (x[sel][:, ~arm, 2] < box_h + 0.1)
    gap = float(np.clip((fx[near].max() if near.any() else 0.0) + 0.12, 0.05, 0.8))
    shift = gap + CRATE_DEPTH / 2
    q = q.copy()
    q[:, :2] += shift * np.column_stack([np.cos(q[:, 2]), np.sin(q[:, 2])])
    spec = crate_spec(width_m=span + 0.06, depth_m=CRATE_DEPTH, height_m=box_h, handle_z_m=top - 0.03,
                      handle_gap_m=gap, handle_span_m=span)
    contacts = {"left_hand": np.array([-shift, width_h / 2, top]),
                "right_hand": np.array([-shift, -width_h / 2, top])}
    return q, spec, contacts


def _arm_joints(parents, chains) -> np.ndarray:
    """Mask of the joints at or below either shoulder."""
    J = len(parents)
    arm = np.zeros(J, bool)
    for c in chains:
        arm[c.shoulder] = True
    for j in range(J):
        if parents[j] >= 0 and arm[parents[j]]:
            arm[j] = True
    return arm


def target_reach(x, q, contacts, parents, offsets, il, ir, k0, k1) -> np.ndarray:
    """Largest shoulder-to-contact distance over both arms / arm length, at frames k0..k1."""
    sel = slice(k0, k1 + 1)
    T = make_pose(rot_z(q[sel, 2]), np.column_stack([q[sel, :2], np.zeros(k1 + 1 - k0)]))
    out = np.zeros(k1 + 1 - k0)
    for role, j in (("left_hand", il), ("right_hand", ir)):
        chain = arm_chain(parents, offsets, j)
        d = np.linalg.norm(transform_points(T, contacts[role]) - x[sel, chain.shoulder], axis=1)
        out = np.maximum(out, d / chain.length)
    return out


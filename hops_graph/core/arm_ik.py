"""Two-bone arm IK on any skeleton (vectorized over frames), shared by the simulator (arms onto
objects) and the factor-graph solver (arms onto the corrected hand positions).

:func:`arm_chain` finds an arm (shoulder's parent, shoulder, elbow, wrist) in a joint tree;
:func:`two_bone_ik` places an arm from scratch with a pole direction; :func:`correct_arm_ik`
changes a given arm pose as little as possible so the wrist reaches a target.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import rotvec_to_matrix


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _shortest_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotations (...,3,3) taking unit vectors ``a`` to unit vectors ``b`` about ``a x b``."""
    a, b = np.broadcast_arrays(a, b)
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis, axis=-1)
    cos = np.einsum("...i,...i->...", a, b)
    ang = np.arctan2(sin, cos)
    rv = axis / np.maximum(sin, 1e-15)[..., None] * ang[..., None]
    return rotvec_to_matrix(rv)


@dataclass(frozen=True)
class ArmChain:
    """Joints of one arm: ``parent`` (the shoulder's parent, e.g. the collar), ``shoulder``,
    ``elbow``, ``wrist`` (the hand role); bone lengths ``L1`` (shoulder-elbow), ``L2``
    (elbow-wrist) m; rest bone directions ``b1`` (elbow offset in the shoulder frame) and ``b2``
    (wrist offset in the elbow frame); ``c1`` the local direction the forearm bends towards
    (forward, orthogonal to ``b1``)."""

    parent: int
    shoulder: int
    elbow: int
    wrist: int
    L1: float
    L2: float
    b1: np.ndarray
    b2: np.ndarray
    c1: np.ndarray

    @property
    def length(self) -> float:
        return self.L1 + self.L2


def arm_chain(parents: np.ndarray, offsets: np.ndarray, wrist: int,
              forward: np.ndarray = np.array([1.0, 0.0, 0.0])) -> ArmChain:
    """The chain that ends at joint ``wrist`` (its parent is the elbow, whose parent is the shoulder)."""
    elbow = int(parents[wrist])
    shoulder = int(parents[elbow])
    parent = int(parents[shoulder])
    if min(elbow, shoulder, parent) < 0:
        raise ValueError(f"joint {wrist} has no shoulder-elbow chain with a parent above it")
    o1, o2 = np.asarray(offsets[elbow], np.float64), np.asarray(offsets[wrist], np.float64)
    L1, L2 = float(np.linalg.norm(o1)), float(np.linalg.norm(o2))
    b1, b2 = o1 / L1, o2 / L2
    c1 = _unit(forward - np.dot(forward, b1) * b1)
    return ArmChain(parent, shoulder, elbow, wrist, L1, L2, b1, b2, c1)


def _shoulder_angle(L1: float, L2: float, d: np.ndarray):
    """For a two-bone chain of lengths L1, L2 and shoulder-to-target vectors d (N,3): the distance
    D, its direction t, D clamped to the reachable range, and the cosine and sine of the angle at
    the shoulder between t and the upper arm (law of cosines)."""
    D = np.linalg.norm(d, axis=-1)
    t = d / np.maximum(D, 1e-12)[:, None]
    Dc = np.clip(D, abs(L1 - L2) + 1e-6, (L1 + L2) * (1.0 - 1e-9))
    cos_a = np.clip((L1 ** 2 + Dc ** 2 - L2 ** 2) / (2.0 * L1 * Dc), -1.0, 1.0)
    return D, t, Dc, cos_a, np.sqrt(1.0 - cos_a ** 2)


def two_bone_ik(S: np.ndarray, R_parent: np.ndarray, target: np.ndarray, pole: np.ndarray,
                chain: ArmChain) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Analytic two-bone IK, vectorized over frames.

    ``S`` (N,3) shoulder positions and ``R_parent`` (N,3,3) world rotations of the shoulder's
    parent; ``target`` (N,3) wrist targets; ``pole`` (N,3) directions the elbow should point to.
    The shoulder-target distance D is clamped into the reachable range; the elbow is placed by
    the law of cosines in the plane of the target and the pole; the shoulder rotation maps the
    rest bone ``b1`` onto the upper arm and ``c1`` onto the bend direction, the elbow rotation is
    the shortest arc from ``b2`` onto the forearm. Returns the local rotations (N,3,3) of the
    shoulder and the elbow, and D / (L1 + L2) (N,) before clamping.
    """
    L1, L2 = chain.L1, chain.L2
    D, t, Dc, cos_a, sin_a = _shoulder_angle(L1, L2, target - S)
    n = pole - np.einsum("ni,ni->n", pole, t)[:, None] * t
    bad = np.linalg.norm(n, axis=-1) < 1e-6
    if bad.any():  # pole along the arm: any perpendicular will do
        alt = np.cross(t[bad], np.array([0.0, 0.0, 1.0]))
        alt[np.linalg.norm(alt, axis=-1) < 1e-6] = np.array([1.0, 0.0, 0.0])
        n[bad] = alt
    n = _unit(n)
    u = cos_a[:, None] * t + sin_a[:, None] * n          # upper arm direction
    x = sin_a[:, None] * t - cos_a[:, None] * n          # bend direction, orthogonal to u
    A = np.stack([u, x, np.cross(u, x)], axis=-1)
    B = np.stack([chain.b1, chain.c1, np.cross(chain.b1, chain.c1)], axis=-1)
    R_ws = A @ B.T
    R_sh = np.swapaxes(R_parent, -1, -2) @ R_ws
    E = S + L1 * u
    f = _unit(S + Dc[:, None] * t - E)
    f_loc = np.einsum("nji,nj->ni", R_ws, f)
    R_el = _shortest_arc(chain.b2, f_loc)
    return R_sh, R_el, D / (L1 + L2)


def correct_arm_ik(S: np.ndarray, R_parent: np.ndarray, R_sh: np.ndarray, R_el: np.ndarray,
                   elbow: np.ndarray, target: np.ndarray, chain: ArmChain,
                   fallback_pole: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two-bone IK that changes a given arm pose as little as possible (for recorded motion).

    ``S`` (N,3) shoulder positions, ``R_parent`` (N,3,3) world rotations of the shoulder's parent,
    ``R_sh``/``R_el`` (N,3,3) the original local rotations of shoulder and elbow, ``elbow`` (N,3)
    the original elbow positions (their side of the shoulder-target line is kept; where the
    original arm is straight ``fallback_pole`` (N,3) is used), ``target`` (N,3) the wrist targets.
    The upper arm and the forearm are each turned by the shortest arc onto their new directions,
    so a target at the original wrist gives back the original rotations. Returns the new local
    rotations of shoulder and elbow and the reach D / (L1 + L2) (N,).
    """
    L1, L2 = chain.L1, chain.L2
    D, t, Dc, cos_a, sin_a = _shoulder_angle(L1, L2, target - S)
    pole = elbow - S
    n = pole - np.einsum("ni,ni->n", pole, t)[:, None] * t
    weak = np.linalg.norm(n, axis=-1) < 1e-3 * L1
    if weak.any():
        fp = fallback_pole[weak]
        n[weak] = fp - np.einsum("ni,ni->n", fp, t[weak])[:, None] * t[weak]
    n = _unit(n)
    u_new = cos_a[:, None] * t + sin_a[:, None] * n
    E_new = S + L1 * u_new
    f_new = _unit(S + Dc[:, None] * t - E_new)
    R_ws = R_parent @ R_sh
    u_old = np.einsum("nij,j->ni", R_ws, chain.b1)
    R_ws_new = _shortest_arc(u_old, u_new) @ R_ws
    f_old = np.einsum("nij,njk,k->ni", R_ws_new, R_el, chain.b2)
    R_fore = _shortest_arc(f_old, f_new) @ R_ws_new @ R_el
    R_sh_new = np.swapaxes(R_parent, -1, -2) @ R_ws_new
    R_el_new = np.swapaxes(R_ws_new, -1, -2) @ R_fore
    return R_sh_new, R_el_new, D / (L1 + L2)


#: Elbow pole of a holding arm in the body's heading frame (behind, out to the side, down); the
#: lateral sign flips for the right arm.
HOLD_POLE = np.array([-0.4, 0.55, -0.75])


def arms_onto_object(parents: np.ndarray, offsets: np.ndarray, x: np.ndarray, Rw: np.ndarray, R: np.ndarray,
                     wrists: dict[str, int], T_obj: np.ndarray, contacts: dict[str, np.ndarray], w: np.ndarray,
                     heading: np.ndarray) -> dict[str, np.ndarray]:
    """Turn the shoulders and elbows (local rotations ``R`` (N,J,3,3), changed in place) so that
    each wrist ``wrists[role]`` moves by the weight ``w`` (N,) from where forward kinematics
    (``x``, ``Rw``) puts it towards the object point ``contacts[role]`` carried by ``T_obj``
    (N,4,4); frames with ``w = 0`` are untouched. Returns per role the reach ratio (D / arm
    length) at the frames with ``w > 0`` (NaN elsewhere)."""
    from .geometry import rot_z, transform_points

    act = w > 0
    reach = {}
    for role, j in wrists.items():
        sgn = 1.0 if role == "left_hand" else -1.0
        chain = arm_chain(parents, offsets, j)
        tgt = transform_points(T_obj, contacts[role])
        P_t = x[:, j] + w[:, None] * (tgt - x[:, j])
        pole = np.einsum("nij,j->ni", rot_z(heading), HOLD_POLE * np.array([1.0, sgn, 1.0]))
        R_sh, R_el, rr = correct_arm_ik(x[act, chain.shoulder], Rw[act, chain.parent], R[act, chain.shoulder],
                                        R[act, chain.elbow], x[act, chain.elbow], P_t[act], chain, pole[act])
        R[act, chain.shoulder] = R_sh
        R[act, chain.elbow] = R_el
        full = np.full(len(w), np.nan)
        full[act] = rr
        reach[role] = full
    return reach

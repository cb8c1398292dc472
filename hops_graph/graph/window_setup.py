"""What the window's time walk (:mod:`hops_graph.graph.window`) starts from: causal initial
values for the variables a step introduces (:class:`Initializer`), when each variable may leave
the window (:func:`last_use`, an interaction's keyframes held until the object is seen at rest
after it) and the variables each keyframe owns (:func:`own_keys`).
"""
from __future__ import annotations

import numpy as np

from .keys import CONTACT_POINT, HEAD, OBJECT, REST, ROOT, letter
from .problem import Problem
from .smoother import FixedLagSmoother


class Initializer:
    """Causal initial values for the variables a stream step introduces."""

    def __init__(self, p: Problem, smoother: FixedLagSmoother, factors):
        self.p = p
        self.s = smoother
        self.contact_of = {}
        for f in factors:
            if f.family == "contact":
                keys = [int(k) for k in f.factor.keys()]
                self.contact_of.setdefault(keys[2], keys)
        self.kindex = {}
        for k in range(len(p.kf)):
            self.kindex[int(p.root_keys[k])] = k
            self.kindex[int(p.head_keys[k])] = k

    def _known(self, key: int, new: dict):
        if key in new:
            return new[key]
        if key in self.s.final or self.s.values.exists(key):
            return self.s.estimate(key)
        return None

    def value(self, key: int, new: dict):
        import gtsam

        p = self.p
        c = letter(key)
        var = p.variables[key].value
        if c == ROOT:
            k = self.kindex[key]
            prev = self._known(int(p.root_keys[k - 1]), new) if k > 0 else None
            if prev is not None:
                return prev.compose(gtsam.Pose3(np.linalg.solve(p.Tz_root[p.kf[k - 1]], p.Tz_root[p.kf[k]])))
        elif c == HEAD:
            k = self.kindex[key]
            root = self._known(int(p.root_keys[k]), new)
            if root is not None:
                return root.compose(gtsam.Pose3(np.linalg.solve(p.Tz_root[p.kf[k]], p.Tz_head[p.kf[k]])))
        elif c in (OBJECT, REST):
            for keys in p.object_keys.values():
                idx = np.flatnonzero(keys == key)
                if len(idx) and idx[0] > 0 and keys[idx[0] - 1] != key:
                    prev = self._known(int(keys[idx[0] - 1]), new)
                    if prev is not None:
                        return prev
        elif c == CONTACT_POINT and key in self.contact_of:
            kr, ko = self.contact_of[key][:2]
            R, O = self._known(kr, new), self._known(ko, new)
            if R is not None and O is not None:
                h = p.variables[kr].value.transformTo(p.variables[ko].value.transformFrom(var))
                return np.asarray(O.transformTo(R.transformFrom(h)), np.float64)
        return var


def last_use(p: Problem, factors, wc) -> dict[int, float]:
    """Per variable, the time of the last factor that uses it (the calibration's never ends; an
    interaction's keyframes are held, :func:`hold_interactions`): when it may leave the window."""
    use: dict[int, float] = {}
    for f in factors:
        for key in f.factor.keys():
            use[int(key)] = max(use.get(int(key), -np.inf), f.time)
    for key in (p.key_head_camera, p.key_offset):
        use[key] = np.inf
    hold_interactions(p, factors, use, wc)
    return use


def own_keys(p: Problem) -> list[list[int]]:
    """Per keyframe, the body's variables that belong to it alone (root, head, hand offsets): its
    body estimate is emitted once all of them have left the window."""
    own = [[int(p.root_keys[k]), int(p.head_keys[k])] for k in range(len(p.kf))]
    for keys in p.offset_keys.values():
        for k in np.flatnonzero(keys >= 0):
            own[k].append(int(keys[k]))
    return own


def hold_interactions(p: Problem, factors, last_use: dict[int, float], wc) -> None:
    """Keep the keyframes of an interaction in the window until the object has been seen at rest
    after it (its first anchor plus ``anchor_wait_s``), at most ``interaction_max_lag_s`` after
    the interaction's end: while the object is unseen only that anchor can tell where it went."""
    anchor_times: dict[int, list[float]] = {}
    for f in factors:
        if f.family == "anchor":
            anchor_times.setdefault(int(f.factor.keys()[0]), []).append(f.time)
    t = p.capture.body.t
    for name, eps in p.episodes.items():
        keys = p.object_keys[name]
        for ep in eps:
            t_end = float(t[ep.e])
            k_end = int(np.searchsorted(p.kf, ep.e))
            after = [x for x in anchor_times.get(int(keys[k_end]), []) if x >= t_end]
            if not after:
                continue
            hold = min(min(after) + wc.anchor_wait_s, t_end + wc.interaction_max_lag_s)
            inside = np.flatnonzero((p.kf >= ep.s) & (p.kf <= ep.e))
            held = {int(p.root_keys[k]) for k in inside} | {int(p.head_keys[k]) for k in inside}
            held |= {int(keys[k]) for k in inside if keys[k] != keys[k_end] and keys[k] != keys[inside[0]]}
            for ik, dk in p.offset_keys.items():
                held |= {int(dk[k]) for k in inside if dk[k] >= 0}
            for q in held:
                if q in last_use:
                    last_use[q] = max(last_use[q], hold)

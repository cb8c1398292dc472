"""The factor graph of a capture: variables, factors by family, each stamped with a body time.

Pure preprocessing, shared by the batch solver (:mod:`hops_graph.graph.batch`) and the sliding window
(:mod:`hops_graph.graph.window`): :func:`build_problem` turns a capture and its registration into
a :class:`Problem`, a list of :class:`Variable` (key, initial value, time of the first factor on
it) and a list of :class:`Factor` (family, GTSAM factor, time of the latest keyframe it touches).
Sorted by time they form a stream; all at once they are the batch graph. The camera's factors
depend on the time offset's estimate and are made apart (:mod:`hops_graph.graph.camera`).

Variables: the keys of :mod:`hops_graph.graph.keys` (root and head poses per keyframe, X^WZ, X^IC,
the time offset, an object's resting pose per rest span (one for the whole capture if static) and
its pose per keyframe inside an interaction, contact points, hand offsets).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import gtsam  # noqa: F401  (loaded with the solver, not on its clock)
import numpy as np
import sklearn.cluster  # noqa: F401  (DBSCAN of the anchors: loaded with the solver, not on its clock)

from factors import contact as f_contact
from factors import curvature as f_curvature
from factors import floor as f_floor
from factors import hand as f_hand
from factors import hinge as f_hinge
from factors import imu as f_imu
from factors import link as f_link
from factors import objects as f_objects
from factors import priors as f_priors
from factors.noise import diagonal, pose_sigmas, robust

from ..reference.anchors import object_anchors
from ..core.capture import Capture, ContactInterval
from ..errors import SolverError
from ..core.geometry import make_pose
from .config import GraphConfig
from .keys import CONTACT_POINT, HAND_OFFSET, HEAD, HEAD_CAMERA, OBJECT, OFFSET, REST, ROOT, WORLD, symbol
from ..core.kinematics import body_fk
from ..reference.registration import RegistrationResult

log = logging.getLogger(__name__)

DEG = np.pi / 180.0
FAMILIES = ("imu", "world", "link", "camera", "curvature", "contact", "hand", "hinge", "floor",
            "object_step", "anchor", "calibration", "gauge")


@dataclass
class Variable:
    key: int
    value: object
    time: float = np.inf


@dataclass
class Factor:
    """``sigmas``: the base sigmas of a robust factor (to tell inliers from outliers); ``frame``:
    the camera frame of a camera factor."""

    family: str
    factor: object
    time: float
    sigmas: np.ndarray | None = None
    frame: int = -1


@dataclass
class Episode:
    """One interaction of an object: the union of its overlapping contact intervals, body frames
    ``s``..``e`` (inclusive), and the indices of those intervals in ``capture.contacts``."""

    object: str
    s: int
    e: int
    intervals: list[int]


@dataclass
class Problem:
    capture: Capture
    cfg: GraphConfig
    reg: RegistrationResult
    kf: np.ndarray                 # (K,) body frame of each keyframe
    kt: np.ndarray                 # (K,) body time of each keyframe, s
    Tz_root: np.ndarray            # (N,4,4) IMU root pose in Z
    Tz_head: np.ndarray            # (N,4,4) IMU head pose in Z
    x_z: np.ndarray                # (N,J,3) IMU joint positions in Z
    root_keys: np.ndarray
    head_keys: np.ndarray
    key_world: int
    key_head_camera: int
    key_offset: int
    object_keys: dict[str, np.ndarray]          # per keyframe, the key of the object's pose
    episodes: dict[str, list[Episode]]
    offset_keys: dict[tuple[int, str], np.ndarray]  # (interval, role) -> (K,) key or -1
    variables: dict[int, Variable] = field(default_factory=dict)
    factors: list[Factor] = field(default_factory=list)
    n_camera: int = 0

    def values(self):
        import gtsam

        v = gtsam.Values()
        for var in self.variables.values():
            v.insert(var.key, var.value)
        return v


# ----------------------------------------------------------------------------- pure helpers
def keyframes(t: np.ndarray, keyframe_hz: float, forced: list[int]) -> np.ndarray:
    """Body frames that carry variables: every ``1/keyframe_hz`` seconds, the last frame and the
    ``forced`` frames (contact starts and ends)."""
    n = len(t)
    rate = 1.0 / float(np.median(np.diff(t))) if n > 1 else 1.0
    stride = max(1, int(round(rate / keyframe_hz)))
    kf = np.union1d(np.arange(0, n, stride), np.asarray([n - 1] + list(forced), np.int64))
    return kf[(kf >= 0) & (kf < n)].astype(np.int64)


def imu_body_poses(capture: Capture) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """IMU forward kinematics in Z: joint positions (N,J,3), rotations (N,J,3,3), root and head
    poses (N,4,4)."""
    x, R = body_fk(capture.body)
    ir, ih = capture.role_index("root"), capture.role_index("head")
    return x, R, make_pose(R[:, ir], x[:, ir]), make_pose(R[:, ih], x[:, ih])


def merge_episodes(capture: Capture) -> dict[str, list[Episode]]:
    """Per object, its contact intervals merged where they overlap, in time order."""
    from ..core.intervals import interval_frames

    t = capture.body.t
    out: dict[str, list[Episode]] = {name: [] for name in capture.objects}
    order = sorted(range(len(capture.contacts)), key=lambda i: capture.contacts[i].start)
    for i in order:
        c = capture.contacts[i]
        if c.object not in out:
            raise SolverError(f"contacts.json: interval {i} names object '{c.object}', which the capture "
                              f"does not hold (objects: {', '.join(capture.objects) or 'none'})")
        s, e = interval_frames(t, c)
        eps = out[c.object]
        if eps and s <= eps[-1].e:
            eps[-1].e = max(eps[-1].e, e)
            eps[-1].intervals.append(i)
        else:
            eps.append(Episode(c.object, s, e, [i]))
    return out


def se3_interpolate(A: np.ndarray, B: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Poses (len(s),4,4) on the SE(3) geodesic from A to B (a rotation about a fixed axis stays one)."""
    import gtsam

    PA = gtsam.Pose3(A)
    xi = gtsam.Pose3.Logmap(PA.between(gtsam.Pose3(B)))
    return np.stack([PA.compose(gtsam.Pose3.Expmap(xi * float(si))).matrix() for si in s]) if len(s) else \
        np.zeros((0, 4, 4))


# ----------------------------------------------------------------------------- the builder
class _Builder:
    def __init__(self, problem: Problem):
        self.p = problem

    def var(self, key: int, value) -> int:
        self.p.variables[key] = Variable(key, value)
        return key

    def add(self, family: str, factor, time: float) -> None:
        self.p.factors.append(Factor(family, factor, float(time)))


def build_problem(capture: Capture, cfg: GraphConfig, reg: RegistrationResult) -> Problem:
    """Every variable and factor of the capture's graph, initialized from the registration."""
    import gtsam

    t = capture.body.t
    eps = merge_episodes(capture)
    forced = [f for lst in eps.values() for ep in lst for f in (ep.s, ep.e)]
    kf = keyframes(t, cfg.keyframe_hz, forced)
    kt = t[kf]
    K = len(kf)
    x_z, R_z, Tz_root, Tz_head = imu_body_poses(capture)
    W0 = reg.T_world_imu
    p = Problem(capture, cfg, reg, kf, kt, Tz_root, Tz_head, x_z,
                np.array([symbol(ROOT, k) for k in range(K)]), np.array([symbol(HEAD, k) for k in range(K)]),
                symbol(WORLD, 0), symbol(HEAD_CAMERA, 0), symbol(OFFSET, 0), {}, eps, {})
    b = _Builder(p)

    # --- body: root and head per keyframe, X^WZ, X^IC, time offset
    for k in range(K):
        f = kf[k]
        b.var(int(p.root_keys[k]), gtsam.Pose3(W0 @ Tz_root[f]))
        b.var(int(p.head_keys[k]), gtsam.Pose3(W0 @ Tz_head[f]))
    b.var(p.key_world, gtsam.Pose3(W0))
    b.var(p.key_head_camera, gtsam.Pose3(reg.T_head_camera))
    b.var(p.key_offset, np.array([float(reg.camera_time_offset_s)]))

    _calibration_priors(b, cfg, reg)
    _body_chain(b, cfg)
    _objects(b, capture, cfg, reg)
    _contacts(b, capture, cfg)
    _stamp_variables(p)
    return p


def _calibration_priors(b: _Builder, cfg: GraphConfig, reg: RegistrationResult) -> None:
    """The priors of X^WZ, X^IC and the time offset around the registration's values."""
    p, wc, cc = b.p, cfg.world, cfg.camera
    t0 = p.kt[0]
    b.add("calibration", f_priors.pose_prior(p.key_world, reg.T_world_imu, pose_sigmas(
        [wc.prior_tilt_deg * DEG, wc.prior_tilt_deg * DEG, wc.prior_heading_deg * DEG],
        [wc.prior_horizontal_m, wc.prior_horizontal_m, wc.prior_vertical_m])), t0)
    b.add("calibration", f_priors.pose_prior(p.key_head_camera, reg.T_head_camera,
                                             pose_sigmas(cc.head_camera_rot_deg * DEG, cc.head_camera_pos_m)), t0)
    b.add("calibration", f_priors.vector_prior(p.key_offset, np.array([float(reg.camera_time_offset_s)]),
                                               [cc.time_offset_s if cc.time_offset_s > 0 else 1e-9]), t0)


def _body_chain(b: _Builder, cfg: GraphConfig) -> None:
    """Per keyframe the root-head link, the IMU step from the previous root, a tie of the root to
    X^WZ every ``world.tie_every_s``; the curvature of three consecutive roots."""
    p, wc = b.p, cfg.world
    kf, kt, Tz_root, Tz_head, K = p.kf, p.kt, p.Tz_root, p.Tz_head, len(p.kf)
    rate_rot, rate_pos, floor_rot, floor_pos = cfg.imu.step_sigma_rates()
    link_sig = pose_sigmas(cfg.link.rot_deg * DEG, cfg.link.pos_m)
    tie_sig = pose_sigmas([wc.tie_tilt_deg * DEG, wc.tie_tilt_deg * DEG, wc.tie_heading_deg * DEG],
                          [wc.tie_horizontal_m, wc.tie_horizontal_m, wc.tie_vertical_m])
    next_tie = -np.inf
    for k in range(K):
        f = kf[k]
        b.add("link", f_link.root_head_factor(int(p.root_keys[k]), int(p.head_keys[k]), Tz_root[f], Tz_head[f],
                                              link_sig), kt[k])
        if k:
            sig = f_imu.step_sigmas(kt[k] - kt[k - 1], rate_rot, rate_pos, floor_rot, floor_pos)
            b.add("imu", f_imu.imu_between_factor(int(p.root_keys[k - 1]), int(p.root_keys[k]),
                                                  Tz_root[kf[k - 1]], Tz_root[f], sig), kt[k])
        if kt[k] >= next_tie:
            b.add("world", f_imu.world_tie_factor(p.key_world, int(p.root_keys[k]), Tz_root[f], tie_sig), kt[k])
            next_tie = kt[k] + wc.tie_every_s
    if cfg.curvature.enabled and K >= 3:
        noise = diagonal([cfg.curvature.sigma_m] * 2)
        psi = np.arctan2(Tz_root[kf, 1, 0], Tz_root[kf, 0, 0])
        for k in range(1, K - 1):
            b.add("curvature", f_curvature.curvature_factor(
                int(p.root_keys[k - 1]), int(p.root_keys[k]), int(p.root_keys[k + 1]),
                Tz_root[kf[k - 1:k + 2], :3, 3], float(psi[k]), noise), kt[k + 1])


def _objects(b: _Builder, capture: Capture, cfg: GraphConfig, reg: RegistrationResult) -> None:
    import gtsam

    p, oc = b.p, cfg.objects
    K = len(p.kf)
    n_rest = n_obj = 0
    step_sig = pose_sigmas(oc.step_rot_deg * DEG, oc.step_pos_m)
    gauge_sig = pose_sigmas(10.0, 100.0)
    for name, obj in capture.objects.items():
        eps = p.episodes[name]
        spans = [ContactInterval(name, float(capture.body.t[ep.s]), float(capture.body.t[ep.e]), "both") for ep in eps]
        anchors = object_anchors(obj.localizations, spans, reg.camera_time_offset_s, oc.anchors)
        if all(a is None for a in anchors):
            raise SolverError(f"objects/{name}/localizations.npz: no localization has confidence >= "
                              f"{oc.anchors.gate}; the object cannot be anchored in the scene")
        known = [i for i, a in enumerate(anchors) if a is not None]
        init = [anchors[min(known, key=lambda j: (abs(j - i), -j))].T_world_object for i in range(len(anchors))]
        static = obj.motion == "static"
        rest_keys = []
        for j in range(len(anchors)):
            if static and j:
                rest_keys.append(rest_keys[0])
                continue
            key = b.var(symbol(REST, n_rest), gtsam.Pose3(init[j]))
            n_rest += 1
            rest_keys.append(key)
            b.add("gauge", f_priors.pose_prior(key, init[j], gauge_sig), 0.0)
        keys = np.zeros(K, np.int64)
        frames = p.kf
        ends = np.array([ep.e for ep in eps], np.int64)
        for k, f in enumerate(frames):
            keys[k] = rest_keys[int(np.searchsorted(ends, f, side="right"))] if len(eps) else rest_keys[0]
        for j, ep in enumerate(eps):
            inside = np.flatnonzero((frames > ep.s) & (frames < ep.e))
            S_a, S_b = rest_keys[j], rest_keys[j + 1]
            if not static:
                fr = (p.kt[inside] - capture.body.t[ep.s]) / max(capture.body.t[ep.e] - capture.body.t[ep.s], 1e-9)
                T_init = se3_interpolate(init[j], init[j + 1] if anchors[j + 1] is not None else init[j], fr)
                for m, k in enumerate(inside):
                    keys[k] = b.var(symbol(OBJECT, n_obj), gtsam.Pose3(T_init[m]))
                    n_obj += 1
                    b.add("gauge", f_priors.pose_prior(int(keys[k]), T_init[m], gauge_sig), p.kt[k])
            chain = np.flatnonzero((frames >= ep.s) & (frames <= ep.e))
            for k0, k1 in zip(chain[:-1], chain[1:]):
                if keys[k0] != keys[k1]:
                    b.add("object_step", f_objects.object_step_factor(int(keys[k0]), int(keys[k1]), step_sig),
                          p.kt[k1])
            if static:
                continue
            targets = [(int(keys[k]), p.kt[k]) for k in inside] + [(S_b, p.kt[chain[-1]])]
            for key, tk in targets:
                if obj.motion == "hinge" and obj.hinge is not None:
                    b.add("hinge", f_hinge.hinge_factor(S_a, key, obj.hinge.point, obj.hinge.axis,
                                                        diagonal([oc.hinge_sigma_m] * 6)), tk)
                elif obj.motion in ("drag", "hinge"):
                    b.add("floor", f_floor.floor_factor(S_a, key, diagonal([oc.floor_sigma_m] * 4)), tk)
        p.object_keys[name] = keys
        _anchor_factors(b, name, obj, eps, rest_keys, anchors, cfg, reg)


def _anchor_factors(b: _Builder, name, obj, eps, rest_keys, anchors, cfg: GraphConfig, reg) -> None:
    p, oc = b.p, cfg.objects
    t_body = p.capture.body.t
    base = pose_sigmas(oc.anchor_rot_deg * DEG, oc.anchor_pos_m)
    if oc.anchor_mode == "cluster":
        for j, a in enumerate(anchors):
            if a is not None:
                n = max(1, a.n_used)
                tj = float(np.clip(a.span[0], t_body[0], t_body[-1])) if np.isfinite(a.span[0]) else t_body[0]
                noise = robust(diagonal(base / np.sqrt(n)), oc.anchor_kernel, oc.anchor_kernel_width)
                b.add("anchor", f_objects.anchor_factor(rest_keys[j], a.T_world_object, noise), tj)
        return
    loc = obj.localizations
    tb = loc.t + reg.camera_time_offset_s
    ok = loc.valid & (loc.confidence >= oc.anchors.gate)
    starts = np.array([t_body[ep.s] for ep in eps])
    ends = np.array([t_body[ep.e] for ep in eps])
    m = oc.anchors.margin_s
    for i in np.flatnonzero(ok):
        if len(eps) and np.any((tb[i] > starts - m) & (tb[i] < ends + m)):
            continue  # inside an interaction (or its margin): the object may be moving
        j = int(np.searchsorted(ends, tb[i], side="right")) if len(eps) else 0
        noise = robust(diagonal(base), oc.anchor_kernel, oc.anchor_kernel_width)
        b.add("anchor", f_objects.anchor_factor(rest_keys[j], loc.T_world_object[i], noise),
              float(np.clip(tb[i], t_body[0], t_body[-1])))


def _contacts(b: _Builder, capture: Capture, cfg: GraphConfig) -> None:
    p, cc = b.p, cfg.contact
    from ..core.intervals import interval_frames

    K = len(p.kf)
    n_c = n_d = 0
    noise = diagonal([cc.sigma_m] * 3)
    for i, c in enumerate(capture.contacts):
        s, e = interval_frames(capture.body.t, c)
        ks = np.flatnonzero((p.kf >= s) & (p.kf <= e))
        if len(ks) == 0:
            continue
        okeys = p.object_keys[c.object]
        for role in c.hand_roles:
            j = capture.role_index(role)
            h = np.einsum("nij,nj->ni", np.linalg.inv(p.Tz_root[p.kf[ks]]),
                          np.concatenate([p.x_z[p.kf[ks], j], np.ones((len(ks), 1))], axis=1))[:, :3]
            T_root0 = p.variables[int(p.root_keys[ks[0]])].value
            T_obj0 = p.variables[int(okeys[ks[0]])].value
            key_c = b.var(symbol(CONTACT_POINT, n_c), np.asarray(T_obj0.transformTo(T_root0.transformFrom(h[0])), np.float64))
            n_c += 1
            b.add("gauge", f_priors.point_prior(key_c, p.variables[key_c].value, 100.0), p.kt[ks[0]])
            dkeys = np.full(K, -1, np.int64)
            for m, k in enumerate(ks):
                dkeys[k] = b.var(symbol(HAND_OFFSET, n_d), np.zeros(3))
                n_d += 1
                b.add("hand", f_hand.offset_prior(int(dkeys[k]), cc.hand_bound_m), p.kt[k])
                if m:
                    b.add("hand", f_hand.offset_smooth(int(dkeys[ks[m - 1]]), int(dkeys[k]), cc.hand_smooth_m), p.kt[k])
                b.add("contact", f_contact.contact_factor(int(p.root_keys[k]), int(okeys[k]), key_c, int(dkeys[k]),
                                                          h[m], noise), p.kt[k])
            p.offset_keys[(i, role)] = dkeys


def _stamp_variables(p: Problem) -> None:
    """A variable's time: that of the first factor on it (when a stream must insert it)."""
    for f in p.factors:
        for key in f.factor.keys():
            v = p.variables.get(int(key))
            if v is not None and f.time < v.time:
                v.time = f.time
    for k, key in enumerate(p.head_keys):  # heads: at their keyframe (camera factors come later)
        p.variables[int(key)].time = min(p.variables[int(key)].time, float(p.kt[k]))
    for key in (p.key_world, p.key_head_camera, p.key_offset):
        p.variables[key].time = float(p.kt[0])

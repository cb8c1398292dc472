"""The factor-graph solver: human and object in one GTSAM graph, solved jointly (``graph``).

The whole capture is one graph (:mod:`hops_graph.graph.problem`): root and head poses at
keyframes, X^WZ, X^IC and the camera-IMU time offset, object poses (one per rest span, one per
keyframe inside an interaction), contact points and hand offsets; factors from
:mod:`factors`. It is initialized from the reference pipeline's registration and solved by the
Python-driven Levenberg-Marquardt of :mod:`hops_graph.graph.lm` (linear in the capture's length, where
GTSAM's own optimizer is quadratic with Python factors), in two stages when the camera kernel is
Cauchy: Huber first (convex, safe from the drifted start), then Cauchy from there, with the
camera localizations re-attached at the refined time offset.

The result is reported at every body frame (:func:`assemble`): each keyframe's root correction
``root_k T_Z(k)^-1`` is interpolated between keyframes and applied to the IMU root; the joint
angles are the IMU's, with the shoulders and elbows of contacting arms turned (two-bone IK) so
that the hands reach the corrected positions; object poses follow the SE(3) geodesic between
keyframes (a hinge rotation stays one).
"""
from __future__ import annotations

import logging
import re
import time
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from ..core.capture import BodyStream, Capture
from ..errors import HopsError, SolverError
from ..core.geometry import interpolate_poses, matrix_to_rotvec
from .config import GraphConfig
from .keys import describe, symbol
from .camera import camera_factors, gated_inside
from .problem import FAMILIES, Problem, build_problem, se3_interpolate
from ..core.kinematics import forward_kinematics
from .lm import levenberg_marquardt
from .offset import settle_stage
from ..reference.registration import register
from ..result import SolveResult
from ..stats import Calibration, RegistrationInfo, SolveStats
from ..solvers import Solver

log = logging.getLogger(__name__)


def check_inputs(capture: Capture, cfg: GraphConfig) -> None:
    from ..solvers import check_camera

    check_camera(capture, cfg.camera.gate, "the head cannot be placed in the scene")
    from ..core.arm_ik import arm_chain

    b = capture.body
    where = capture.path or capture.meta.name
    used = {r for c in capture.contacts for r in c.hand_roles}
    for role in sorted(used & set(capture.meta.body_roles)):
        wrist = capture.role_index(role)
        try:
            with np.errstate(all="ignore"):
                chain = arm_chain(b.parents, b.offsets, wrist)
            ok = chain.L1 > 1e-6 and chain.L2 > 1e-6
        except (ValueError, IndexError, ZeroDivisionError, FloatingPointError):
            ok = False
        if not ok:
            raise SolverError(f"{where}/body.npz: the {role.replace('_', ' ')} joint '{b.joint_names[wrist]}' "
                              "has no arm of two bones above it (wrist, elbow, shoulder and a joint above the "
                              "shoulder, bones longer than 0): the graph solvers turn the arms of contacting "
                              "hands by two-bone IK")
    for role in ("root", "head", "left_hand", "right_hand"):
        if role not in capture.meta.body_roles:
            raise SolverError(f"{capture.path or capture.meta.name}/meta.json: body_roles has no '{role}'")


def describe_failure(solver: str, stage: str, e: BaseException, p: Problem | None = None) -> SolverError:
    """A GTSAM (or numerical) exception during ``stage`` as one line: the stage, the variable GTSAM
    names with its time, and the likely cause."""
    text = " ".join(str(e).split())
    m = re.search(r"Symbol: ([A-Za-z])(\d+)", text)
    where, t = "", None
    if m:
        c, i = m.group(1), int(m.group(2))
        where = describe(c, i)
        if p is not None:
            var = p.variables.get(symbol(c, i))
            if var is not None and np.isfinite(var.time):
                t = float(var.time)
            elif c in "rh" and i < len(p.kt):
                t = float(p.kt[i])
        where += f" (t={t:.2f} s)" if t is not None else ""
    if "ndetermina" in text:  # GTSAM spells it Indeterminant and Indeterminate across versions
        near = f" near t={t:.2f} s" if t is not None else ""
        cause = (f"the linear system is indeterminate{' at ' + where if where else ''}: a variable without "
                 f"enough constraints; check the contact intervals (contacts.json) and the camera coverage"
                 f"{near}")
    elif where:
        cause = f"GTSAM failed at {where}: {text[:200]}"
    else:
        cause = f"{type(e).__name__}: {text[:200]}"
    return SolverError(f"{solver}: the {stage} failed: {cause}")


@contextmanager
def solver_stage(solver: str, stage: str, p: Problem | None = None, level: int = logging.INFO):
    """Log ``stage`` as it starts and ends; any GTSAM or numerical exception inside it becomes a
    :class:`SolverError` naming the stage and the likely cause (:func:`describe_failure`)."""
    log.log(level, "%s: %s ...", solver, stage)
    t0 = time.perf_counter()
    try:
        yield
    except HopsError:
        raise
    except (RuntimeError, ValueError, IndexError, ArithmeticError, np.linalg.LinAlgError) as e:
        log.debug("%s: %s failed", solver, stage, exc_info=True)
        raise describe_failure(solver, stage, e, p) from e
    log.log(level, "%s: %s done in %.2f s", solver, stage, time.perf_counter() - t0)


def family_graphs(factors) -> dict:
    import gtsam

    out = {}
    for f in factors:
        g = out.get(f.family)
        if g is None:
            g = out[f.family] = gtsam.NonlinearFactorGraph()
        g.add(f.factor)
    return out


def family_errors(graphs: dict, values) -> dict[str, float]:
    return {name: float(g.error(values)) for name, g in sorted(graphs.items(), key=lambda kv: FAMILIES.index(kv[0]))}


def whole_graph(factors):
    import gtsam

    g = gtsam.NonlinearFactorGraph()
    for f in factors:
        g.add(f.factor)
    return g


def keyframe_estimates(p: Problem, values) -> tuple[np.ndarray, dict, dict]:
    """Root poses (K,4,4), object poses per object (K,4,4) and hand offsets per (interval, hand)
    (K,3) at every keyframe, read from ``values``."""
    root = np.stack([values.atPose3(int(k)).matrix() for k in p.root_keys])
    objs = {}
    for name, keys in p.object_keys.items():
        cache = {}
        for key in np.unique(keys):
            cache[int(key)] = values.atPose3(int(key)).matrix()
        objs[name] = np.stack([cache[int(k)] for k in keys])
    offs = {}
    for ik, keys in p.offset_keys.items():
        d = np.zeros((len(keys), 3))
        for k in np.flatnonzero(keys >= 0):
            d[k] = values.atPoint3(int(keys[k]))
        offs[ik] = d
    return root, objs, offs


# ----------------------------------------------------------------------------- assembly
def _body_at_frames(p: Problem, root_kf: np.ndarray) -> BodyStream:
    t = p.capture.body.t
    G = root_kf @ np.linalg.inv(p.Tz_root[p.kf])
    Gt = interpolate_poses(p.kt, G, t, outside="clip")
    T_root = Gt @ p.Tz_root
    body = p.capture.body
    rv = body.local_rotvec.copy()
    rv[:, 0] = matrix_to_rotvec(T_root[:, :3, :3])
    return BodyStream(body.t, body.joint_names, body.parents, body.offsets, rv, T_root[:, :3, 3].copy())


def hand_offsets_at_frames(p: Problem, offsets: dict) -> dict[str, np.ndarray]:
    """Per hand role, the offset (N,3) in the root frame at every body frame: interpolated between
    the contact keyframes, faded in and out over ``contact.blend_s`` outside each interval."""
    from ..core.intervals import interval_frames

    t = p.capture.body.t
    N = len(t)
    dt = float(np.median(np.diff(t))) if N > 1 else 1.0
    w = max(1, int(round(p.cfg.contact.blend_s / dt)))
    out: dict[str, np.ndarray] = {}
    for (i, role), d_kf in offsets.items():
        keys = p.offset_keys[(i, role)]
        ks = np.flatnonzero(keys >= 0)
        if len(ks) == 0:
            continue
        s, e = interval_frames(t, p.capture.contacts[i])
        d = out.setdefault(role, np.zeros((N, 3)))
        frames = np.arange(s, e + 1)
        for ax in range(3):
            d[s:e + 1, ax] += np.interp(t[frames], p.kt[ks], d_kf[ks, ax])
        a = max(0, s - w)
        ramp = (np.arange(a, s) - (s - w)) / w
        d[a:s] += ramp[:, None] * d_kf[ks[0]]
        b = min(N - 1, e + w)
        ramp = 1.0 - (np.arange(e + 1, b + 1) - e) / w
        d[e + 1:b + 1] += ramp[:, None] * d_kf[ks[-1]]
    return out


def apply_arm_offsets(p: Problem, body_z_rotvec: np.ndarray, hand_offsets: dict[str, np.ndarray]) -> np.ndarray:
    """Local rotations (N,J,3) with the shoulder and elbow of each offset hand turned by two-bone
    IK so that the hand lands at its IMU position plus the offset (root frame); the rest of the
    pose, and every frame without an offset, unchanged."""
    from ..core.arm_ik import arm_chain, correct_arm_ik

    b = p.capture.body
    rv = body_z_rotvec.copy()
    for role, d in hand_offsets.items():
        frames = np.flatnonzero(np.linalg.norm(d, axis=1) > 1e-9)
        if len(frames) == 0:
            continue
        x, R = forward_kinematics(b.parents, b.offsets, rv[frames], b.root_translation[frames])
        wrist = p.capture.role_index(role)
        chain = arm_chain(b.parents, b.offsets, wrist)
        target = x[:, wrist] + np.einsum("nij,nj->ni", R[:, 0], d[frames])
        from ..core.geometry import rotvec_to_matrix

        R_loc = rotvec_to_matrix(rv[frames])
        fallback = -R[:, 0, :, 2]
        R_sh, R_el, _ = correct_arm_ik(x[:, chain.shoulder], R[:, chain.parent], R_loc[:, chain.shoulder],
                                       R_loc[:, chain.elbow], x[:, chain.elbow], target, chain, fallback)
        rv[frames, chain.shoulder] = matrix_to_rotvec(R_sh)
        rv[frames, chain.elbow] = matrix_to_rotvec(R_el)
    return rv


def objects_at_frames(p: Problem, obj_kf: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    t = p.capture.body.t
    out = {}
    for name, T in obj_kf.items():
        full = np.empty((len(t), 4, 4))
        for k in range(len(p.kf)):
            f0 = p.kf[k]
            f1 = p.kf[k + 1] if k + 1 < len(p.kf) else len(t)
            if k + 1 < len(p.kf) and not np.allclose(T[k], T[k + 1], atol=1e-12):
                s = (t[f0:f1] - t[f0]) / (t[f1] - t[f0])
                full[f0:f1] = se3_interpolate(T[k], T[k + 1], s)
            else:
                full[f0:f1] = T[k]
        out[name] = full
    return out


def assemble(p: Problem, solver: str, root_kf: np.ndarray, obj_kf: dict, offsets: dict,
             T_head_camera: np.ndarray, stats: SolveStats, stage_times: dict) -> SolveResult:
    body = _body_at_frames(p, root_kf)
    hand = hand_offsets_at_frames(p, offsets)
    if hand:
        # the IK runs in the IMU frame (same joint angles, the root as the IMU has it)
        rv_z = p.capture.body.local_rotvec.copy()
        new = apply_arm_offsets(p, rv_z, hand)
        rv = body.local_rotvec.copy()
        rv[:, 1:] = new[:, 1:]
        body = replace(body, local_rotvec=rv)
        stats = replace(stats, extra={**stats.extra, "hand_offset_max_m":
                                      float(max(np.linalg.norm(d, axis=1).max() for d in hand.values()))})
    return SolveResult(solver=solver, capture_name=p.capture.meta.name, body=body,
                       roles=dict(p.capture.meta.body_roles), objects=objects_at_frames(p, obj_kf),
                       stage_times=stage_times, stats=stats, T_head_camera=T_head_camera)


def calibration_stats(p: Problem, values) -> Calibration:
    """The refined calibration in ``values`` and how far it moved from the registration."""
    from ..core.geometry import rotation_angle

    C = values.atPose3(p.key_head_camera).matrix()
    W = values.atPose3(p.key_world).matrix()
    return Calibration(
        camera_time_offset_s=float(values.atVector(p.key_offset)[0]),
        camera_time_offset_registration_s=float(p.reg.camera_time_offset_s),
        T_head_camera=np.array(C, dtype=np.float64), T_world_imu=np.array(W, dtype=np.float64),
        head_camera_change_m=float(np.linalg.norm(C[:3, 3] - p.reg.T_head_camera[:3, 3])),
        head_camera_change_deg=float(np.degrees(rotation_angle(p.reg.T_head_camera[:3, :3].T @ C[:3, :3]))),
        world_imu_change_m=float(np.linalg.norm(W[:3, 3] - p.reg.T_world_imu[:3, 3])))


def object_covariances(p: Problem, graph, values) -> dict[str, np.ndarray]:
    """Marginal covariance (N,6,6) of every object pose at every body frame (that of the variable
    governing the frame's nearest keyframe; tangent space, rotation first)."""
    import gtsam

    marg = gtsam.Marginals(graph, values)
    t = p.capture.body.t
    nearest = np.clip(np.searchsorted(p.kt, t), 0, len(p.kt) - 1)
    prev = np.clip(nearest - 1, 0, len(p.kt) - 1)
    nearest = np.where(np.abs(p.kt[prev] - t) < np.abs(p.kt[nearest] - t), prev, nearest)
    out = {}
    for name, keys in p.object_keys.items():
        cache = {int(k): marg.marginalCovariance(int(k)) for k in np.unique(keys)}
        cov_kf = np.stack([cache[int(k)] for k in keys])
        out[name] = cov_kf[nearest]
    return out


def camera_inlier_share(factors, values, width: float) -> float | None:
    """Share of camera factors whose whitened residual norm is within the kernel width."""
    cams = [f for f in factors if f.family == "camera" and f.sigmas is not None]
    if not cams:
        return None
    inl = sum(float(np.linalg.norm(f.factor.unwhitenedError(values) / f.sigmas)) <= width for f in cams)
    return inl / len(cams)


def record_stage(stages: list[dict], res, kernel: str) -> None:
    """Append a kernel stage's record (``stats.extra["stages"]``) and log it."""
    stages.append({"kernel": kernel, "iterations": res.iterations, "error_before": res.error_before,
                   "error_after": res.error_after, "converged": res.converged, "time_s": res.time_s})
    log.info("graph: stage %d (%s) %d iterations, error %.4g -> %.4g in %.2f s", len(stages), kernel,
             res.iterations, res.error_before, res.error_after, res.time_s)


def prepare(capture: Capture, cfg: GraphConfig, solver: str = "graph") -> tuple[Problem, dict[str, float]]:
    """What both graph solvers start from: the inputs checked, the reference registration, the
    problem built; and the time of each step (s). Refuses a capture none of whose gated camera
    localizations falls inside the body recording."""
    check_inputs(capture, cfg)
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    with solver_stage(solver, "registration"):
        reg = register(capture, cfg.registration)
    t1 = time.perf_counter()
    times["registration"] = t1 - t0
    with solver_stage(solver, "graph building"):
        p = build_problem(capture, cfg, reg)
    if len(gated_inside(p, float(reg.camera_time_offset_s))[0]) == 0:
        raise SolverError(f"{capture.path or capture.meta.name}/camera.npz: no gated camera localization falls "
                          f"inside the body recording at the registered time offset")
    times["build"] = time.perf_counter() - t1
    return p, times


def solve_graph(capture: Capture, cfg: GraphConfig, keep: dict | None = None) -> SolveResult:
    """Build the capture's graph, solve it in batch, report every body frame; ``keep`` (a dict, if
    given) receives the final ``problem``, ``factors`` and ``values`` (``hops-graph diagnose``)."""
    p, times = prepare(capture, cfg)
    reg = p.reg
    t1 = time.perf_counter()
    cc = cfg.camera
    warm = cc.kernel == "cauchy" and cc.warm_start
    first_kernel = "huber" if warm else cc.kernel
    cams = camera_factors(p, float(reg.camera_time_offset_s), first_kernel,
                          cc.warm_start_per_keyframe if warm else None)
    values = p.values()
    t2 = time.perf_counter()
    times["build"] += t2 - t1
    extra: dict = {"keyframes": int(len(p.kf)), "variables": len(p.variables), "camera_factors": len(cams)}
    stages = []
    graph = whole_graph(p.factors + cams)
    log.info("graph: %d keyframes, %d variables, %d factors (%d camera)", len(p.kf), len(p.variables),
             graph.size(), len(cams))
    name = f"warm start ({first_kernel} stage)" if warm else f"{first_kernel} stage"
    with solver_stage("graph", name, p):
        res = levenberg_marquardt(graph, values, cfg.lm, label=f"graph {first_kernel}")
        res, cams, graph, moves = settle_stage(p, cfg, res, cams, graph, float(reg.camera_time_offset_s),
                                               first_kernel, cc.warm_start_per_keyframe if warm else None, whole_graph)
    record_stage(stages, res, first_kernel)
    final = p.factors + cams
    if first_kernel != cc.kernel:
        with solver_stage("graph", f"{cc.kernel} stage", p):
            tau = float(res.values.atVector(p.key_offset)[0])
            cams = camera_factors(p, tau, cc.kernel)
            graph = whole_graph(p.factors + cams)
            res = levenberg_marquardt(graph, res.values, cfg.lm, label=f"graph {cc.kernel}")
            res, cams, graph, more = settle_stage(p, cfg, res, cams, graph, tau, cc.kernel, None, whole_graph)
            final, moves = p.factors + cams, moves + more
        record_stage(stages, res, cc.kernel)
    t3 = time.perf_counter()
    times["solve"] = t3 - t2
    fams = family_graphs(final)
    extra["stages"] = stages
    if cc.offset_model != "first_order":
        extra["offset_reattachments"] = moves
    extra["camera_inlier_share"] = camera_inlier_share(final, res.values, cc.kernel_width)
    stats = SolveStats(registration=RegistrationInfo.of(reg),
                       iterations=int(sum(s["iterations"] for s in stages) + sum(m["iterations"] for m in moves)),
                       error_before=family_errors(fams, values), error_after=family_errors(fams, res.values),
                       calibration=calibration_stats(p, res.values), extra=extra)
    root_kf, obj_kf, offs = keyframe_estimates(p, res.values)
    C = res.values.atPose3(p.key_head_camera).matrix()
    out = assemble(p, "graph", root_kf, obj_kf, offs, C, stats, times)
    t4 = time.perf_counter()
    times["assemble"] = t4 - t3
    if cfg.covariance:
        with solver_stage("graph", "covariance", p):
            out.object_covariance = object_covariances(p, graph, res.values)
        times["covariance"] = time.perf_counter() - t4
    if keep is not None:
        keep.update(problem=p, factors=final, values=res.values)
    return out


GRAPH_SOLVER = Solver("graph", GraphConfig, solve_graph,
                      "one GTSAM factor graph over the whole capture, batch Levenberg-Marquardt")

"""The HOPS reference pipeline (Guzov, Sattler, Pons-Moll), step by step, and its two baselines.

The steps (paper sec. 4, supplementary 7; ``notes/method.md``):

1. registration (supp. 7.2): X^WZ by RANSAC with a time-offset grid search, X^IC by the chordal
   mean of the K=5 closest frames (:mod:`hops_graph.reference.registration`); calibration given in
   ``calib.json`` is used instead;
2. step 4: bend the head's XY path to the camera positions with confidence >= 0.5 (F_tr, eq. 5);
3. step 5: apply the XY shift and the yaw change of the bent path to the body, frame by frame;
4. sec. 4.2: object anchors from the object's localizations (DBSCAN, largest cluster averaged);
5. sec. 4.2: at each interaction start, relocate the body so the contacting hands touch the
   object (r_offset, spread with F_tr from one control point), then track the object from the
   hands (two-hand drag, one-hand drag, hinge);
6. sec. 4.3: c_e = O_e O_s^-1 c_s; bend the hand paths to {c_s, c_e} with F_tr, project them on
   the hinge circle for hinged objects, deform the pose with F_theta (arms, shoulders, pelvis, w
   extra frames on each side), and track the object from the refined hands.

Baselines of the paper: ``hps`` = steps 1-3 with every object resting at its first anchor;
``hps-vol`` = steps 1-4 with the object interpolated between its anchors during each interaction
(linear in position, spherical in rotation).

This module runs the steps; their settings are :mod:`~hops_graph.reference.config`, the small pure
steps :mod:`~hops_graph.reference.steps`, the bending energies :mod:`~hops_graph.reference.tape`
(F_tr) and :mod:`~hops_graph.reference.pose_bend` (F_theta).
"""
from __future__ import annotations

import logging
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from ..core.capture import BodyStream, Capture, ContactInterval
from ..core.intervals import interval_frames
from ..core.kinematics import body_fk as fk
from ..errors import SolverError
from ..result import SolveResult
from ..stats import RegistrationInfo, SolveStats
from ..solvers import Solver
from .anchors import Anchor, object_anchors
# the settings and the small steps live in .config and .steps
from .config import HopsConfig
from .pose_bend import PoseBendConfig, run_pose_bend
from .registration import RegistrationResult, register
from .steps import (_bend, apply_xy_correction, arm_chain_joints, body_in_world,
                    camera_head_controls, interpolate_poses_linear,
                    project_on_hinge_circle, relocate_hands, spread_offset)
from .tape import BendResult
from .tracking import track_object

log = logging.getLogger(__name__)

Variant = Literal["hops", "hps", "hps-vol"]


def _report_bends(variant: str, bends: list[tuple[str, BendResult]], stats: dict) -> None:
    """One line per solve for the F_tr calls (converged mode) that stopped at their iteration cap,
    with how far their last step still moved the path; counts into ``stats``."""
    capped = [(k, r) for k, r in bends if r.mode == "converged" and not r.converged]
    stats["ftr_calls"] = len(bends)
    stats["ftr_capped"] = len(capped)
    if not capped:
        return
    worst = max(r.last_step_m for _, r in capped)
    stats["ftr_capped_last_step_m"] = worst
    keys = sorted({k for k, _ in capped})
    caps = sorted({r.iterations for _, r in capped})
    level = logging.WARNING if worst > 0.01 else logging.INFO
    log.log(level, "%s: %d of %d F_tr calls (%s) stopped at their cap of %s steps before the convergence "
                   "test; their last step still moved the path by at most %.2g cm, so the result is close to "
                   "but not exactly the converged tape (more steps: --set %s.iterations=N)", variant,
            len(capped), len(bends), ", ".join(keys), "/".join(str(c) for c in caps), 100 * worst, keys[0])



# ----------------------------------------------------------------------------- the pipeline
@dataclass
class _State:
    body: BodyStream
    objects: dict[str, np.ndarray]
    stage_times: dict[str, float]
    extra: dict  # the reference solvers' SolveStats.extra (keys listed in hops_graph.stats)


def _timed(state: _State, name: str, t0: float) -> float:
    t1 = time.perf_counter()
    state.stage_times[name] = state.stage_times.get(name, 0.0) + (t1 - t0)
    return t1


def _check_inputs(capture: Capture, cfg: HopsConfig) -> None:
    from ..solvers import check_camera

    check_camera(capture, cfg.gate, "the head path cannot be registered or bent")


def _anchors_for(capture: Capture, reg: RegistrationResult, cfg: HopsConfig) -> dict[str, list[Anchor | None]]:
    out = {}
    for name, obj in capture.objects.items():
        mine = sorted((c for c in capture.contacts if c.object == name), key=lambda c: c.start)
        out[name] = object_anchors(obj.localizations, mine, reg.camera_time_offset_s, cfg.anchors)
        if all(a is None for a in out[name]):
            raise SolverError(f"objects/{name}/localizations.npz: no localization has confidence >= "
                              f"{cfg.anchors.gate}; the object cannot be anchored in the scene")
    return out


def _missing_anchor(capture: Capture, c: ContactInterval, i: int) -> SolverError:
    return SolverError(f"contacts.json: interval {i} (object '{c.object}', {c.start:.2f}-{c.end:.2f} s) "
                       f"has no object anchor before it: objects/{c.object}/localizations.npz holds no "
                       f"localization with enough confidence before the interaction starts")


@contextmanager
def _step(variant: str, name: str, level: int = logging.INFO):
    """Log a step of the pipeline as it starts and ends; a numerical failure inside it (a singular
    or non-finite linear system) becomes a :class:`SolverError` naming the step."""
    log.log(level, "%s: %s ...", variant, name)
    t0 = time.perf_counter()
    try:
        yield
    except np.linalg.LinAlgError as e:
        raise SolverError(f"{variant}: the {name} step failed: {e} (a singular or non-finite linear system; "
                          "check the capture's poses and calibration around this step)") from e
    except FloatingPointError as e:
        raise SolverError(f"{variant}: the {name} step failed: {e}") from e
    log.log(level, "%s: %s done in %.2f s", variant, name, time.perf_counter() - t0)


def solve_reference(capture: Capture, cfg: HopsConfig, variant: Variant = "hops") -> SolveResult:
    """Run the reference pipeline (``hops``) or one of its baselines (``hps``, ``hps-vol``)."""
    _check_inputs(capture, cfg)
    t0 = time.perf_counter()
    state = _State(capture.body, {}, {}, {})
    bends: list[tuple[str, BendResult]] = []

    with _step(variant, "registration"):
        reg = register(capture, cfg.registration)
        state.body = body_in_world(capture.body, reg.T_world_imu)
    t0 = _timed(state, "registration", t0)

    # steps 4-5: bend the head path to the gated camera positions, carry the change to the body
    with _step(variant, "head path bending (F_tr)"):
        x, _ = fk(state.body)
        head = x[:, capture.role_index("head")]
        control = camera_head_controls(capture, reg, cfg.gate)
        state.extra["head_control_points"] = int(np.isfinite(control[:, 0]).sum())
        log.info("%s: bending the head path to %d camera positions", variant, state.extra["head_control_points"])
        bent = _bend(head[:, :2], control, cfg.head_tape, bends, "head_tape")
        state.body = apply_xy_correction(state.body, head[:, :2], bent)
    t0 = _timed(state, "head_bending", t0)

    n = capture.body.n_frames
    with _step(variant, "object anchors"):
        anchors = _anchors_for(capture, reg, cfg)
        for name in capture.objects:
            first = next(a for a in anchors[name] if a is not None)
            start = anchors[name][0] if anchors[name][0] is not None else first
            state.objects[name] = np.repeat(start.T_world_object[None], n, axis=0)
    t0 = _timed(state, "anchors", t0)

    if variant == "hps":
        # the object never moves: it rests at its first anchor
        return _finish(capture, state, reg, variant, bends)
    _interactions(capture, state, cfg, anchors, variant, bends, t0)
    return _finish(capture, state, reg, variant, bends)


def _interactions(capture: Capture, state: _State, cfg: HopsConfig, anchors: dict[str, list[Anchor | None]],
                  variant: Variant, bends: list, t0: float) -> None:
    """Every interaction in time order: sec. 4.2-4.3 (``hops``) or the object interpolated between
    its anchors (``hps-vol``); a progress bar on a terminal, else one log line per interaction."""
    order = sorted(range(len(capture.contacts)), key=lambda i: capture.contacts[i].start)
    seen: dict[str, int] = {}
    from tqdm import tqdm

    bar = sys.stderr.isatty() and len(order) >= 3
    level = logging.DEBUG if bar else logging.INFO  # a bar on a terminal, else one line per interaction
    for j, i in enumerate(tqdm(order, desc=f"{variant}: interactions", unit="interaction", leave=False,
                               disable=not bar)):
        c = capture.contacts[i]
        k = seen.get(c.object, 0)
        seen[c.object] = k + 1
        before, after = anchors[c.object][k], anchors[c.object][k + 1]
        if before is None:
            raise _missing_anchor(capture, c, i)
        s, e = interval_frames(capture.body.t, c)
        T_obj = state.objects[c.object]
        name = (f"interaction {j + 1}/{len(order)} (contacts.json intervals[{i}], '{c.object}', "
                f"{c.start:.2f}-{c.end:.2f} s)")
        with _step(variant, name, level):
            if variant == "hps-vol":
                end = after.T_world_object if after is not None else before.T_world_object
                T_obj[s:e + 1] = interpolate_poses_linear(before.T_world_object, end, e - s + 1)
                T_obj[e + 1:] = end
                continue
            _interaction(capture, state, cfg, c, s, e, before, after, bends)
        t0 = _timed(state, "interactions", t0)


def _interaction(capture: Capture, state: _State, cfg: HopsConfig, c: ContactInterval, s: int, e: int,
                 before: Anchor, after: Anchor | None, bends: list | None = None) -> None:
    """Sec. 4.2-4.3 for one interaction: relocation, tracking from the hands, refinement."""
    obj = capture.objects[c.object]
    O_s = before.T_world_object
    roles = c.hand_roles
    hand_idx = [capture.role_index(r) for r in roles]
    rng_seed = cfg.seed + s

    # relocation: bring the contacting hands onto the object at the start, spread with F_tr
    pts_obj = obj.model.sample_points(cfg.relocation.model_points, seed=rng_seed)
    pts_w = pts_obj @ O_s[:3, :3].T + O_s[:3, 3]
    x, _ = fk(state.body)
    offset = relocate_hands(x[s, hand_idx], pts_w, cfg.relocation.iterations, cfg.relocation.k_nearest,
                            cfg.relocation.xy_only)
    root = state.body.root_translation[:, :2].copy()
    w = int(round(cfg.relocation.window_s / float(np.median(np.diff(capture.body.t)))))
    bent = spread_offset(root, s, e, offset[:2], w, cfg.relocation.tape, bends)
    state.body = apply_xy_correction(state.body, root, bent)
    if not cfg.relocation.xy_only and abs(offset[2]) > 0:
        tr = state.body.root_translation.copy()
        tr[:, 2] += offset[2]
        state.body = replace(state.body, root_translation=tr)
    state.extra.setdefault("relocation_offsets_m", []).append(float(np.linalg.norm(offset)))

    # tracking from the hands
    x, _ = fk(state.body)
    hands = {r: x[s:e + 1, j] for r, j in zip(roles, hand_idx)}
    hinge = obj.hinge
    T_track = track_object(obj.motion, O_s, hands, hinge.point if hinge else None, hinge.axis if hinge else None)

    if after is not None:
        # refinement: the hand paths bent to {c_s, c_e}, then the pose deformed to follow them
        O_e = after.T_world_object
        M = O_e @ np.linalg.inv(T_track[0])
        targets = {}
        for r in roles:
            h = hands[r]
            c_s = h[0]
            c_e = M[:3, :3] @ c_s + M[:3, 3]
            ctrl = np.full((len(h), 2), np.nan)
            ctrl[0], ctrl[-1] = c_s[:2], c_e[:2]
            hb = h.copy()
            hb[:, :2] = _bend(h[:, :2], ctrl, cfg.hand_tape, bends, "hand_tape")
            if hinge is not None:
                rel = c_s - hinge.point
                radius = float(np.linalg.norm(rel - (rel @ hinge.axis) * hinge.axis))
                hb = project_on_hinge_circle(hb, hinge.point, hinge.axis, radius)
            targets[r] = hb
        state.body = _deform_pose(capture, state.body, cfg.pose, s, e, roles, hand_idx, targets)
        T_track = track_object(obj.motion, O_s, targets, hinge.point if hinge else None,
                               hinge.axis if hinge else None)
        rest = O_e
    else:
        rest = T_track[-1]
    T_obj = state.objects[c.object]
    T_obj[s:e + 1] = T_track
    T_obj[e + 1:] = rest


def _deform_pose(capture: Capture, body: BodyStream, pcfg: PoseBendConfig, s: int, e: int,
                 roles: tuple[str, ...], hand_idx: list[int], targets: dict[str, np.ndarray]) -> BodyStream:
    """F_theta over frames [s - w, e + w]: the contacting hands reach the bent hand paths in XY."""
    stride = max(1, pcfg.control_stride)
    frames = np.arange(s, e + 1, stride)
    if frames[-1] != e:
        frames = np.append(frames, e)
    joint_rows, frame_rows, target_rows = [], [], []
    for r, j in zip(roles, hand_idx):
        joint_rows.append(np.full(len(frames), j))
        frame_rows.append(frames)
        target_rows.append(targets[r][frames - s, :2])
    all_hands = [capture.role_index("left_hand"), capture.role_index("right_hand")]
    free = arm_chain_joints(body.parents, all_hands)
    out = run_pose_bend(body.local_rotvec, body.root_translation, body.parents, body.offsets,
                        np.concatenate(joint_rows), np.concatenate(target_rows), np.concatenate(frame_rows),
                        free, pcfg)
    return replace(body, local_rotvec=out.local_rotvec, root_translation=out.root_translation)


def _finish(capture: Capture, state: _State, reg: RegistrationResult, variant: str,
            bends: list | None = None) -> SolveResult:
    _report_bends(variant, bends or [], state.extra)
    registration = RegistrationInfo.of(reg, with_offset=True)
    stats = SolveStats(variant=variant, registration=registration, extra=state.extra)
    return SolveResult(solver=variant, capture_name=capture.meta.name, body=state.body,
                       roles=dict(capture.meta.body_roles), objects=state.objects,
                       stage_times=state.stage_times, stats=stats,
                       T_head_camera=reg.T_head_camera)


def _solve_hops(capture: Capture, cfg: HopsConfig) -> SolveResult:
    return solve_reference(capture, cfg, "hops")


def _solve_hps(capture: Capture, cfg: HopsConfig) -> SolveResult:
    return solve_reference(capture, cfg, "hps")


def _solve_hps_vol(capture: Capture, cfg: HopsConfig) -> SolveResult:
    return solve_reference(capture, cfg, "hps-vol")


HOPS_SOLVER = Solver("hops", HopsConfig, _solve_hops, "the HOPS reference pipeline (bending solver)")
HPS_SOLVER = Solver("hps", HopsConfig, _solve_hps, "HPS (improved): steps 1-5, the object never moves")
HPS_VOL_SOLVER = Solver("hps-vol", HopsConfig, _solve_hps_vol,
                        "HPS + visual object localization: objects interpolated between anchors")

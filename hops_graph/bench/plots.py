"""Plots of one capture's solutions against the truth, written as PNG files (matplotlib, Agg).

:func:`plot_capture` takes one :class:`~hops_graph.result.SolveResult` or several by solver name
and writes, into ``out_dir``, files named ``<capture>_<what>.png``:

- ``paths``: top-down (XY) paths of the head, both hands and each object's origin, truth in black;
- ``position_error``: head and object-origin position error (m) over time;
- ``contact_gap``: ``||hand - T_world_object p_object_contact||`` (cm) over the frames of each
  contact interval, with ``p_object_contact`` where the true hand held the true object (the
  definition of ``contact_gap_cm`` in :mod:`hops_graph.metrics`, whose functions are reused);
- ``object_angle``: hinge objects: the rotation about the hinge axis relative to the first
  frame (the door angle, deg); other objects: yaw (deg).

The truth comes from ``capture.gt`` (plots that need it are left out, with a log line, when the
capture has none); positions from forward kinematics (:mod:`hops_graph.kinematics`). The
result must hold the capture's body frames, as :func:`hops_graph.metrics.evaluate` requires.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..capture import Capture
from ..geometry import matrix_to_rotvec, yaw_of
from ..kinematics import body_fk
from ..metrics import contact_gaps, contact_point_in_object
from ..result import SolveResult

log = logging.getLogger(__name__)

ROLES = ("head", "left_hand", "right_hand")
_TRUTH = dict(color="black", lw=1.6, label="truth")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _interval_frames(t: np.ndarray, start: float, end: float) -> np.ndarray:
    return np.flatnonzero((t >= start - 1e-9) & (t <= end + 1e-9))


def _object_angle(T: np.ndarray, axis: np.ndarray | None) -> np.ndarray:
    """Angle (deg) per frame: about ``axis`` relative to frame 0 (unwrapped), or the yaw."""
    if axis is None:
        return np.rad2deg(np.unwrap(yaw_of(T[:, :3, :3])))
    a = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    R_rel = T[:, :3, :3] @ T[0, :3, :3].T
    return np.rad2deg(matrix_to_rotvec(R_rel) @ a)


def _role_positions(x: np.ndarray, body, capture: Capture, roles: dict[str, str]) -> dict[str, np.ndarray]:
    return {r: x[:, body.joint_index(roles[r])] for r in ROLES if r in roles}


def plot_capture(result: SolveResult | dict[str, SolveResult], capture: Capture,
                 out_dir: str | Path) -> list[Path]:
    """Write the PNG plots of one capture (see the module docstring); returns their paths."""
    plt = _pyplot()
    results = {result.solver: result} if isinstance(result, SolveResult) else dict(result)
    if not results:
        raise ValueError("plot_capture needs at least one result")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = capture.meta.name
    t = capture.body.t
    n = capture.body.n_frames
    for s, r in results.items():
        if r.body.n_frames != n:
            raise ValueError(f"result of solver {s!r} holds {r.body.n_frames} body frames, "
                             f"capture {name!r} has {n}")
    gt = capture.gt
    roles = capture.meta.body_roles
    est_roles = {s: _role_positions(r.joint_positions, r.body, capture, r.roles or roles) for s, r in results.items()}
    gt_roles = _role_positions(body_fk(gt.body)[0], gt.body, capture, roles) if gt is not None else None
    gt_obj = {k: T for k, (_, T) in gt.objects.items()} if gt is not None else {}
    objects = sorted({k for r in results.values() for k in r.objects} | set(gt_obj))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    col = {s: colors[i % len(colors)] for i, s in enumerate(results)}
    written: list[Path] = []

    def save(fig, what):
        p = out / f"{name}_{what}.png"
        fig.tight_layout()
        fig.savefig(p, dpi=90)
        plt.close(fig)
        written.append(p)

    # --- top-down paths
    panels = [("role", r) for r in ROLES] + [("object", o) for o in objects]
    ncol = min(3, len(panels))
    nrow = -(-len(panels) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 4.0 * nrow), squeeze=False)
    for ax, (kind, key) in zip(axes.flat, panels):
        if kind == "role":
            if gt_roles is not None and key in gt_roles:
                ax.plot(gt_roles[key][:, 0], gt_roles[key][:, 1], **_TRUTH)
            for s, pr in est_roles.items():
                if key in pr:
                    ax.plot(pr[key][:, 0], pr[key][:, 1], color=col[s], lw=1.0, label=s)
        else:
            if key in gt_obj:
                ax.plot(gt_obj[key][:, 0, 3], gt_obj[key][:, 1, 3], **_TRUTH)
            for s, r in results.items():
                if key in r.objects:
                    ax.plot(r.objects[key][:, 0, 3], r.objects[key][:, 1, 3], color=col[s], lw=1.0, label=s)
        ax.set_title(f"{key} (XY)")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    save(fig, "paths")

    if gt is None:
        log.info("plot_capture %s: no gt/, only the paths are plotted", name)
        return written

    # --- position error over time
    err_panels = ["head"] + [o for o in objects if o in gt_obj]
    fig, axes = plt.subplots(len(err_panels), 1, figsize=(9, 2.4 * len(err_panels)), squeeze=False, sharex=True)
    for ax, key in zip(axes[:, 0], err_panels):
        for s, r in results.items():
            if key == "head":
                e = np.linalg.norm(est_roles[s]["head"] - gt_roles["head"], axis=1)
            elif key in r.objects:
                e = np.linalg.norm(r.objects[key][:, :3, 3] - gt_obj[key][:, :3, 3], axis=1)
            else:
                continue
            ax.plot(t, e, color=col[s], lw=1.0, label=s)
        ax.set_ylabel(f"{key} error (m)")
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    save(fig, "position_error")

    # --- contact gap during the contact intervals
    ivs = [iv for iv in capture.contacts if iv.object in gt_obj]
    if ivs:
        fig, ax = plt.subplots(figsize=(9, 3.2))
        labelled = set()
        for iv in ivs:
            idx = _interval_frames(t, iv.start, iv.end)
            if not len(idx):
                continue
            ax.axvspan(t[idx[0]], t[idx[-1]], color="0.9")
            for role in iv.hand_roles:
                p_contact = contact_point_in_object(gt_obj[iv.object][idx], gt_roles[role][idx])
                for s, r in results.items():
                    if iv.object not in r.objects:
                        continue
                    g = contact_gaps(est_roles[s][role][idx], r.objects[iv.object][idx], p_contact)
                    ax.plot(t[idx], 100.0 * g, color=col[s], lw=1.0, ls="-" if role == "right_hand" else "--",
                            label=None if (s, role) in labelled else f"{s} {role}")
                    labelled.add((s, role))
        ax.set_xlabel("time (s)")
        ax.set_ylabel("contact gap (cm)")
        ax.set_title(f"{name}: contact gap in the contact intervals")
        ax.legend(fontsize=7)
        save(fig, "contact_gap")
    else:
        log.info("plot_capture %s: no contact interval with a true object, no contact-gap plot", name)

    # --- door angle / object yaw
    ang_objects = [o for o in objects if o in gt_obj]
    if ang_objects:
        fig, axes = plt.subplots(len(ang_objects), 1, figsize=(9, 2.6 * len(ang_objects)), squeeze=False, sharex=True)
        for ax, key in zip(axes[:, 0], ang_objects):
            so = capture.objects.get(key)
            axis = so.hinge.axis if so is not None and so.hinge is not None else None
            ax.plot(t, _object_angle(gt_obj[key], axis), **_TRUTH)
            for s, r in results.items():
                if key in r.objects:
                    ax.plot(t, _object_angle(r.objects[key], axis), color=col[s], lw=1.0, label=s)
            ax.set_ylabel(f"{key} {'angle about hinge' if axis is not None else 'yaw'} (deg)")
            ax.legend(fontsize=7)
        axes[-1, 0].set_xlabel("time (s)")
        save(fig, "object_angle")
    return written

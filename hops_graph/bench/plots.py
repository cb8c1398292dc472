"""Plots of one capture's solutions against the truth, written as PNG files (matplotlib, Agg).

:func:`plot_capture` takes one :class:`~hops_graph.result.SolveResult` or several by solver name
and writes, into ``out_dir``, files named ``<capture>_<what>.png``:

- ``paths``: top-down (XY) paths of the head, both hands and each object's origin, truth in black;
- ``position_error``: head and object-origin position error (m) over time;
- ``contact_gap``: ``||hand - T_world_object p_object_contact||`` (cm) over the frames of each
  contact interval, with ``p_object_contact`` where the true hand held the true object (the
  definition of ``contact_gap_cm`` in :mod:`hops_graph.evaluation.metrics`, whose functions are reused);
- ``object_angle``: hinge objects: the rotation about the hinge axis relative to the first
  frame (the door angle, deg); other objects: yaw (deg).

The truth comes from ``capture.gt`` (plots that need it are left out, with a log line, when the
capture has none); positions from forward kinematics (:mod:`hops_graph.core.kinematics`). The
result must hold the capture's body frames, as :func:`hops_graph.evaluation.metrics.evaluate` requires.

Readability: every figure's title names the capture and the measure; each solver has its own
colour, dash pattern and marker (:func:`solver_styles`) and the solvers are drawn widest first,
so a path that lies exactly on another (or on the truth, drawn widest and underneath) still
shows; a path that never moves is drawn as one marker; the error and contact-gap axes are
logarithmic (plain tick labels), so a metre-scale error of one solver does not flatten the
centimetre-scale errors of the others.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.capture import Capture
from ..core.geometry import matrix_to_rotvec, yaw_of
from ..core.intervals import frames_in_interval
from ..core.kinematics import body_fk
from ..evaluation.metrics import contact_gaps, contact_point_in_object
from ..result import SolveResult

log = logging.getLogger(__name__)

ROLES = ("head", "left_hand", "right_hand")
_TRUTH = dict(color="0.55", lw=4.0, alpha=0.6, label="truth", zorder=1, solid_capstyle="round")
#: Per-solver line styles, in order: dash patterns and markers that tell overlapping lines apart.
_DASHES = ("-", (0, (6, 2)), (0, (3, 1.5, 1, 1.5)), (0, (1, 1.2)), (0, (8, 2, 1, 2, 1, 2)))
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
#: Floor of the logarithmic error axes (m, cm): smaller values are drawn at the floor.
ERROR_FLOOR_M = 1e-4
GAP_FLOOR_CM = 1e-2
#: A path whose extent is below this (m) is drawn as a single marker.
STILL_M = 1e-6


def solver_styles(names, n_points: int = 100) -> dict[str, dict]:
    """Plot keyword arguments per solver: colour, dash pattern, marker (staggered along the line)
    and a width decreasing with the draw order, so that identical lines stay visible."""
    import matplotlib.pyplot as plt

    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    names = list(names)
    k = len(names)
    every = max(1, n_points // 10)
    out = {}
    for i, s in enumerate(names):
        out[s] = dict(color=colors[i % len(colors)], ls=_DASHES[i % len(_DASHES)], marker=_MARKERS[i % len(_MARKERS)],
                      markevery=(int(i * every / max(k, 1)), every), ms=5.5 - 0.6 * min(i, 4),
                      lw=max(0.9, 2.6 - 0.45 * i), zorder=2 + i, label=s, mfc="none" if i % 2 else None)
    return out


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _object_angle(T: np.ndarray, axis: np.ndarray | None) -> np.ndarray:
    """Angle (deg) per frame: about ``axis`` relative to frame 0 (unwrapped), or the yaw."""
    if axis is None:
        return np.rad2deg(np.unwrap(yaw_of(T[:, :3, :3])))
    a = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    R_rel = T[:, :3, :3] @ T[0, :3, :3].T
    return np.rad2deg(matrix_to_rotvec(R_rel) @ a)


def _role_positions(x: np.ndarray, body, capture: Capture, roles: dict[str, str]) -> dict[str, np.ndarray]:
    return {r: x[:, body.joint_index(roles[r])] for r in ROLES if r in roles}


def _line(ax, x, y, style: dict) -> None:
    """One solver's line; a line that never moves is one marker (else it would be invisible)."""
    x, y = np.asarray(x), np.asarray(y)
    if len(x) and np.ptp(x) < STILL_M and np.ptp(y) < STILL_M:
        st = {k: v for k, v in style.items() if k not in ("ls", "lw", "markevery", "solid_capstyle")}
        st["label"] = f"{style['label']} (still)"
        ax.plot(x[:1], y[:1], ls="none", **{**st, "ms": st.get("ms", 5) + 3})
    else:
        ax.plot(x, y, **({k: v for k, v in style.items() if k != "marker"} if "markevery" not in style else style))


def _log_axis(ax, floor: float) -> None:
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    lo, hi = ax.get_ylim()
    ax.set_ylim(max(lo, floor * 0.8), hi)
    span = hi / max(lo, floor * 0.8)
    if span < 8:  # less than a decade: a few plain ticks, not one per 10^k
        from matplotlib.ticker import MaxNLocator

        ax.yaxis.set_major_locator(MaxNLocator(nbins=4))
    else:
        ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0,) if span > 1e4 else (1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="major", alpha=0.3)


@dataclass
class _Figures:
    """What the plots of one capture share: the results, the truth, the styles, where to save."""

    plt: object
    results: dict[str, SolveResult]
    capture: Capture
    out: Path
    title: str
    est_roles: dict
    gt_roles: dict | None
    gt_obj: dict
    objects: list[str]
    sty: dict[str, dict]
    written: list[Path] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.capture.meta.name

    def save(self, fig, what: str, suptitle: str) -> None:
        p = self.out / f"{self.name}_{what}.png"
        fig.suptitle(f"{self.title}: {suptitle}", fontsize=11)
        fig.tight_layout()
        fig.savefig(p, dpi=90)
        self.plt.close(fig)
        self.written.append(p)


def plot_capture(result: SolveResult | dict[str, SolveResult], capture: Capture,
                 out_dir: str | Path, label: str | None = None) -> list[Path]:
    """Write the PNG plots of one capture (see the module docstring); returns their paths.

    ``label`` names the capture in the titles (default its ``meta.name``; the bench passes its
    capture name, e.g. ``open-door-s0-short``)."""
    plt = _pyplot()
    results = {result.solver: result} if isinstance(result, SolveResult) else dict(result)
    if not results:
        raise ValueError("plot_capture needs at least one result")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = capture.meta.name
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
    f = _Figures(plt, results, capture, out, label or name, est_roles, gt_roles, gt_obj, objects,
                 solver_styles(results, n))
    _plot_paths(f)
    if gt is None:
        log.info("plot_capture %s: no gt/, only the paths are plotted", name)
        return f.written
    _plot_position_error(f)
    _plot_contact_gap(f)
    _plot_object_angle(f)
    return f.written


def _plot_paths(f: _Figures) -> None:
    """Top-down (XY) paths of the head, the hands and each object's origin."""
    panels = [("role", r) for r in ROLES] + [("object", o) for o in f.objects]
    ncol = min(3, len(panels))
    nrow = -(-len(panels) // ncol)
    fig, axes = f.plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 4.0 * nrow), squeeze=False)
    for ax, (kind, key) in zip(axes.flat, panels):
        if kind == "role":
            if f.gt_roles is not None and key in f.gt_roles:
                _line(ax, f.gt_roles[key][:, 0], f.gt_roles[key][:, 1], dict(_TRUTH, marker="o"))
            for s, pr in f.est_roles.items():
                if key in pr:
                    _line(ax, pr[key][:, 0], pr[key][:, 1], f.sty[s])
        else:
            if key in f.gt_obj:
                _line(ax, f.gt_obj[key][:, 0, 3], f.gt_obj[key][:, 1, 3], dict(_TRUTH, marker="o"))
            for s, r in f.results.items():
                if key in r.objects:
                    _line(ax, r.objects[key][:, 0, 3], r.objects[key][:, 1, 3], f.sty[s])
        ax.set_title(f"{key} {'origin ' if kind == 'object' else ''}path, top view", fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    f.save(fig, "paths", "top-down paths (XY, m), truth in grey")


def _plot_position_error(f: _Figures) -> None:
    """Head and object-origin position error over time (log scale)."""
    t = f.capture.body.t
    err_panels = ["head"] + [o for o in f.objects if o in f.gt_obj]
    fig, axes = f.plt.subplots(len(err_panels), 1, figsize=(9, 2.4 * len(err_panels)), squeeze=False, sharex=True)
    for ax, key in zip(axes[:, 0], err_panels):
        for s, r in f.results.items():
            if key == "head":
                e = np.linalg.norm(f.est_roles[s]["head"] - f.gt_roles["head"], axis=1)
            elif key in r.objects:
                e = np.linalg.norm(r.objects[key][:, :3, 3] - f.gt_obj[key][:, :3, 3], axis=1)
            else:
                continue
            ax.plot(t, np.maximum(e, ERROR_FLOOR_M), **f.sty[s])
        ax.set_ylabel(f"{key} error (m)")
        ax.set_title(f"{key} {'origin ' if key != 'head' else ''}position error", fontsize=10)
        _log_axis(ax, ERROR_FLOOR_M)
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    f.save(fig, "position_error", "position error against the truth (m, log scale)")


def _plot_contact_gap(f: _Figures) -> None:
    """The hand-object contact gap in the frames of each contact interval (log scale)."""
    t = f.capture.body.t
    ivs = [iv for iv in f.capture.contacts if iv.object in f.gt_obj]
    if not ivs:
        log.info("plot_capture %s: no contact interval with a true object, no contact-gap plot", f.name)
        return
    fig, ax = f.plt.subplots(figsize=(9, 3.2))
    labelled = set()
    for iv in ivs:
        idx = frames_in_interval(t, iv.start, iv.end)
        if not len(idx):
            continue
        ax.axvspan(t[idx[0]], t[idx[-1]], color="0.9")
        for role in iv.hand_roles:
            p_contact = contact_point_in_object(f.gt_obj[iv.object][idx], f.gt_roles[role][idx])
            for s, r in f.results.items():
                if iv.object not in r.objects:
                    continue
                g = contact_gaps(f.est_roles[s][role][idx], r.objects[iv.object][idx], p_contact)
                st = dict(f.sty[s], label=None if (s, role) in labelled else f"{s} {role}")
                if role != "right_hand":
                    st["mfc"] = "white"
                ax.plot(t[idx], np.maximum(100.0 * g, GAP_FLOOR_CM), **st)
                labelled.add((s, role))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("contact gap (cm)")
    _log_axis(ax, GAP_FLOOR_CM)
    ax.legend(fontsize=7)
    f.save(fig, "contact_gap", "hand-object contact gap in the contact intervals (cm, log scale)")


def _plot_object_angle(f: _Figures) -> None:
    """Each true object's angle about its hinge (deg), or its yaw."""
    t = f.capture.body.t
    ang_objects = [o for o in f.objects if o in f.gt_obj]
    if not ang_objects:
        return
    fig, axes = f.plt.subplots(len(ang_objects), 1, figsize=(9, 2.6 * len(ang_objects)), squeeze=False, sharex=True)
    for ax, key in zip(axes[:, 0], ang_objects):
        so = f.capture.objects.get(key)
        axis = so.hinge.axis if so is not None and so.hinge is not None else None
        ax.plot(t, _object_angle(f.gt_obj[key], axis), **_TRUTH)
        for s, r in f.results.items():
            if key in r.objects:
                ax.plot(t, _object_angle(r.objects[key], axis), **f.sty[s])
        what = "angle about the hinge" if axis is not None else "yaw"
        ax.set_ylabel(f"{key} {what} (deg)")
        ax.set_title(f"{key}: {what}", fontsize=10)
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    f.save(fig, "object_angle", "object angle (deg), truth in grey")

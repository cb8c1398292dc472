"""A one-screen summary of a capture: what ``hops-graph validate`` prints after a clean read.

:func:`summarize_capture` counts (returns a :class:`CaptureSummary`; it logs a warning when the
camera and body clocks do not overlap); :func:`format_summary` turns that into plain text of at
most about 30 lines. Times are on the clock of the stream they describe (body clock for the body
and contacts, camera clock for the camera and object localizations); the overlap of the clocks is
computed with ``calib.json``'s ``camera_time_offset`` (``t_body = t_camera + offset``), or with an
offset of 0 when it is unknown.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .capture import CALIB_KEYS, CONFIDENCE_GATE, Capture

log = logging.getLogger(__name__)

#: At most this many object rows and contact rows are listed; the rest are counted.
MAX_LISTED = 7


@dataclass(frozen=True)
class ObjectSummary:
    """One object: ``n_localizations`` rows, ``n_localized`` of them hold a pose (not NaN),
    ``n_gated`` hold a pose with confidence >= the gate. ``hinge_point`` (m) and ``hinge_axis``
    (unit) in W for a hinged object, else None."""

    name: str
    motion: str
    n_localizations: int
    n_localized: int
    n_gated: int
    model_vertices: int
    model_faces: int
    hinge_point: tuple[float, float, float] | None = None
    hinge_axis: tuple[float, float, float] | None = None
    #: First and last localization time (camera clock, s; NaN without one) and the share of the
    #: localizations that fall inside the body recording at the clock offset used (0..1).
    first_s: float = float("nan")
    last_s: float = float("nan")
    inside_body_share: float = 0.0


@dataclass(frozen=True)
class ContactSummary:
    """One contact interval, body clock, s."""

    object: str
    hands: str
    start_s: float
    end_s: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class CaptureSummary:
    """Counts of one capture. Durations in s (last minus first time stamp), rates in Hz (frames
    minus one over the duration; None for a single frame). ``camera_gated`` counts camera frames
    that hold a pose with confidence >= ``confidence_gate``; ``calib_keys`` the keys present in
    ``calib.json``; ``gt_point_frames`` the body frames with a ground-truth point cloud;
    ``scene_points`` the number of points of ``scene.ply`` (0 without one)."""

    name: str
    format: str
    format_version: int
    path: str | None
    body_frames: int
    body_duration_s: float
    body_rate_hz: float | None
    n_joints: int
    body_roles: dict[str, str]
    camera_frames: int
    camera_duration_s: float
    camera_rate_hz: float | None
    camera_start_s: float
    camera_localized: int
    camera_gated: int
    confidence_gate: float
    objects: tuple[ObjectSummary, ...]
    contacts: tuple[ContactSummary, ...]
    calib_keys: tuple[str, ...]
    camera_time_offset: float | None
    has_gt: bool
    gt_objects: tuple[str, ...]
    has_gt_points: bool
    gt_point_frames: int
    scene_points: int
    #: Body span (body clock, s), the clock offset used for the overlap (the calibrated one, or 0
    #: when ``offset_known`` is false) and the overlap of the camera's span, shifted onto the body
    #: clock, with the body's: seconds and share of the body's span (0 without a camera).
    body_start_s: float = 0.0
    clock_offset_s: float = 0.0
    offset_known: bool = False
    overlap_s: float = 0.0
    overlap_share: float = 0.0

    @property
    def clocks_disjoint(self) -> bool:
        """A camera that never overlaps the body recording (at the offset used)."""
        return self.camera_frames > 0 and not self.overlap_s > 0 and not (
            self.body_duration_s == 0 and self.overlap_share > 0)

    @property
    def contact_duration_s(self) -> float:
        """Total time in contact (s), summed over intervals."""
        return float(sum(c.duration_s for c in self.contacts))


def _span(t: np.ndarray) -> tuple[float, float | None]:
    n = len(t)
    duration = float(t[-1] - t[0]) if n else 0.0
    rate = (n - 1) / duration if n > 1 and duration > 0 else None
    return duration, rate


def _overlap(a0: float, a1: float, b0: float, b1: float) -> float:
    return max(0.0, min(a1, b1) - max(a0, b0))


def summarize_capture(cap: Capture, gate: float = CONFIDENCE_GATE) -> CaptureSummary:
    """Count what ``cap`` holds; ``gate`` is the confidence a localization needs to be trusted.
    Logs a warning when the camera's clock does not overlap the body's (at the known offset, or 0)."""
    body_dur, body_rate = _span(cap.body.t)
    cam_dur, cam_rate = _span(cap.camera.t)
    tb0, tb1 = float(cap.body.t[0]), float(cap.body.t[-1])
    known = cap.calib.camera_time_offset is not None
    off = float(cap.calib.camera_time_offset) if known else 0.0
    overlap = share = 0.0
    if len(cap.camera.t):
        c0, c1 = float(cap.camera.t[0]) + off, float(cap.camera.t[-1]) + off
        overlap = _overlap(c0, c1, tb0, tb1)
        if body_dur > 0:
            share = overlap / body_dur
        else:  # a single body frame: inside the camera's span or not
            share = 1.0 if c0 <= tb0 <= c1 else 0.0
    objects = []
    for name, obj in cap.objects.items():
        loc = obj.localizations
        valid = loc.valid
        h = obj.hinge
        tl = loc.t + off
        inside = float(((tl >= tb0) & (tl <= tb1)).mean()) if len(tl) else 0.0
        objects.append(ObjectSummary(
            name=name, motion=obj.motion, n_localizations=int(len(loc.t)),
            n_localized=int(valid.sum()), n_gated=int((valid & (loc.confidence >= gate)).sum()),
            model_vertices=int(len(obj.model.vertices)),
            model_faces=0 if obj.model.faces is None else int(len(obj.model.faces)),
            hinge_point=None if h is None else tuple(float(x) for x in h.point),
            hinge_axis=None if h is None else tuple(float(x) for x in h.axis),
            first_s=float(loc.t[0]) if len(loc.t) else float("nan"),
            last_s=float(loc.t[-1]) if len(loc.t) else float("nan"), inside_body_share=inside))
    contacts = tuple(ContactSummary(c.object, c.hands, float(c.start), float(c.end)) for c in cap.contacts)
    calib_keys = tuple(k for k in CALIB_KEYS if getattr(cap.calib, k) is not None)
    gt = cap.gt
    summary = CaptureSummary(
        name=cap.meta.name, format=cap.meta.format, format_version=int(cap.meta.version),
        path=None if cap.path is None else str(cap.path),
        body_frames=cap.body.n_frames, body_duration_s=body_dur, body_rate_hz=body_rate,
        n_joints=cap.body.n_joints, body_roles=dict(cap.meta.body_roles),
        camera_frames=int(len(cap.camera.t)), camera_duration_s=cam_dur, camera_rate_hz=cam_rate,
        camera_start_s=float(cap.camera.t[0]) if len(cap.camera.t) else float("nan"),
        camera_localized=int(cap.camera.valid.sum()), camera_gated=int(cap.camera.gated(gate).sum()),
        confidence_gate=float(gate), objects=tuple(objects), contacts=contacts,
        calib_keys=calib_keys, camera_time_offset=cap.calib.camera_time_offset,
        has_gt=gt is not None, gt_objects=tuple(gt.objects) if gt is not None else (),
        has_gt_points=gt is not None and len(gt.point_frames) > 0,
        gt_point_frames=len(gt.point_frames) if gt is not None else 0,
        scene_points=0 if cap.scene_points is None else int(len(cap.scene_points)),
        body_start_s=tb0, clock_offset_s=off, offset_known=known, overlap_s=overlap, overlap_share=share)
    if summary.clocks_disjoint:
        log.warning("%s", _disjoint_message(summary))
    return summary


def _disjoint_message(s: CaptureSummary) -> str:
    c0 = s.camera_start_s
    c1 = c0 + s.camera_duration_s
    b1 = s.body_start_s + s.body_duration_s
    how = (f"at camera_time_offset={s.clock_offset_s:g} s" if s.offset_known
           else "with the offset unknown (taken as 0)")
    return (f"the camera clock ({c0:g} to {c1:g} s) and the body clock ({s.body_start_s:g} to {b1:g} s) do "
            f"not overlap {how}: no solver can use the camera; align the clocks when importing or set "
            f"camera_time_offset in calib.json")


def _rate(r: float | None) -> str:
    return "-" if r is None else f"{r:.1f} Hz"


def _pct(k: int, n: int) -> str:
    return f"{100.0 * k / n:.0f}%" if n else "-"


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.2f}" for x in v) + ")"


def format_summary(s: CaptureSummary) -> str:
    """Plain text of at most about 30 lines (long object and contact lists are cut short)."""
    roles = ", ".join(f"{r}={j}" for r, j in s.body_roles.items())
    lines = [
        f"capture  {s.name}  ({s.format} v{s.format_version})" + (f"  {s.path}" if s.path else ""),
        f"body     {s.body_frames} frames, {s.body_duration_s:.2f} s at {_rate(s.body_rate_hz)}, "
        f"{s.n_joints} joints",
        f"         roles: {roles}",
    ]
    if s.camera_frames:
        lines += [
            f"camera   {s.camera_frames} frames, {s.camera_duration_s:.2f} s at {_rate(s.camera_rate_hz)} "
            f"(camera clock from {s.camera_start_s:.3f} s)",
            f"         {s.camera_localized} localized ({_pct(s.camera_localized, s.camera_frames)}), "
            f"{s.camera_gated} pass the {s.confidence_gate:g} gate ({_pct(s.camera_gated, s.camera_frames)})"]
        off = (f"offset {s.clock_offset_s:g} s" if s.offset_known else "offset unknown, taken as 0")
        lines.append(f"clocks   camera and body overlap {s.overlap_s:.2f} s ({100 * s.overlap_share:.0f}% of the "
                     f"body's {s.body_duration_s:.2f} s; {off})")
        if s.clocks_disjoint:
            lines.append(f"WARNING  {_disjoint_message(s)}")
    else:
        lines.append("camera   none (no camera.npz): solving needs head-camera localizations")
    lines.append(f"objects  {len(s.objects)}")
    for o in s.objects[:MAX_LISTED]:
        faces = f", {o.model_faces} faces" if o.model_faces else " (points)"
        model = f"{o.model_vertices} vertices{faces}"
        seen = (f"; seen {o.first_s:.2f}..{o.last_s:.2f} s, {100 * o.inside_body_share:.0f}% within the body span"
                if o.n_localizations else "")
        lines.append(f"  {o.name:<12} {o.motion:<6} {o.n_localizations} localizations, {o.n_localized} "
                     f"localized, {o.n_gated} pass the gate; model {model}{seen}")
        if o.hinge_point is not None:
            lines.append(f"  {'':<12} hinge through {_vec(o.hinge_point)} m, axis {_vec(o.hinge_axis)}")
    if len(s.objects) > MAX_LISTED:
        lines.append(f"  ... and {len(s.objects) - MAX_LISTED} more objects")
    n = len(s.contacts)
    lines.append(f"contacts {n} interval{'' if n == 1 else 's'}, {s.contact_duration_s:.2f} s in total")
    for c in s.contacts[:MAX_LISTED]:
        lines.append(f"  {c.object:<12} {c.hands:<5}  {c.start_s:8.3f} .. {c.end_s:8.3f} s  "
                     f"({c.duration_s:.3f} s)")
    if len(s.contacts) > MAX_LISTED:
        lines.append(f"  ... and {len(s.contacts) - MAX_LISTED} more intervals")
    missing = [k for k in CALIB_KEYS if k not in s.calib_keys]
    calib = ", ".join(s.calib_keys) if s.calib_keys else "none"
    if s.camera_time_offset is not None:
        calib = calib.replace("camera_time_offset", f"camera_time_offset={s.camera_time_offset:g} s")
    if missing:
        calib += f"  (to estimate: {', '.join(missing)})"
    lines.append(f"calib    {calib}")
    lines.append(f"scene    {s.scene_points} points" if s.scene_points else "scene    none")
    if s.has_gt:
        objs = ", ".join(s.gt_objects) if s.gt_objects else "no objects"
        pts = f"point clouds for {s.gt_point_frames} frames" if s.has_gt_points else "no point clouds"
        lines.append(f"gt       body, {objs}, calib; {pts}")
    else:
        lines.append("gt       none")
    return "\n".join(lines)

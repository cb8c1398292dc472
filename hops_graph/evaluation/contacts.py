"""The contact measures of :func:`~hops_graph.evaluation.metrics.evaluate`: per contact interval
the object's end pose error and the contact gap of each contacting hand (``interactions``), and
their summaries per object and overall (``obj_end_pos_cm``, ``obj_end_rot_deg``,
``contact_gap_cm``, ``contact_gap_max_cm``; definitions in :mod:`hops_graph.evaluation.metrics`)."""
from __future__ import annotations

import numpy as np

from ..core.intervals import frames_in_interval
from .context import _Context, _mean, _Report
from .measures import contact_gaps, contact_point_in_object, pose_error

_INTERACTION_KEYS = ("end_frame", "obj_end_pos_cm", "obj_end_rot_deg", "contact_gap_cm")


def _contact_frames(t: np.ndarray, intervals: list) -> np.ndarray:
    """The body frames (sorted, unique) that the contact ``intervals`` cover."""
    if not intervals:
        return np.zeros(0, np.int64)
    return np.unique(np.concatenate([frames_in_interval(t, iv.start, iv.end) for iv in intervals]))


def _interaction_entry(iv) -> dict:
    return {"object": iv.object, "hands": iv.hands, "start": float(iv.start), "end": float(iv.end)}


def _interactions(c: _Context, name: str, T_est: np.ndarray, T_gt: np.ndarray | None, why_gt: str,
                  out: list) -> tuple[list, list, list]:
    """Per contact interval of ``name``: end pose error and contact gap, into ``out`` at the
    interval's index in ``capture.contacts``. Returns the end position
    errors (cm), end rotation errors (deg) and the gap samples (m) of every hand and frame."""
    rep, end_pos, end_rot, gaps = c.rep, [], [], []
    for i, iv in enumerate(c.capture.contacts):
        if iv.object != name:
            continue
        it = out[i] = _interaction_entry(iv)
        ipath = f"interactions[{i}]"
        idx = frames_in_interval(c.t, iv.start, iv.end)
        if not len(idx):
            for key in _INTERACTION_KEYS:
                rep.put(it, key, None, f"{ipath}.{key}", "the interval holds no body frame")
            continue
        it["end_frame"] = int(idx[-1])
        if T_gt is None:
            rep.put(it, "obj_end_pos_cm", None, f"{ipath}.obj_end_pos_cm", why_gt)
            rep.put(it, "obj_end_rot_deg", None, f"{ipath}.obj_end_rot_deg", why_gt)
        else:
            pos, rot = pose_error(T_est[idx[-1]], T_gt[idx[-1]])
            end_pos.append(100.0 * float(pos))
            end_rot.append(float(np.rad2deg(rot)))
            rep.put(it, "obj_end_pos_cm", end_pos[-1], f"{ipath}.obj_end_pos_cm")
            rep.put(it, "obj_end_rot_deg", end_rot[-1], f"{ipath}.obj_end_rot_deg")
        g = []
        for role in iv.hand_roles:
            if T_gt is not None:  # where the true hand held the object
                p_object_contact = contact_point_in_object(T_gt[idx], c.role_gt[role][idx])
            else:  # internal consistency: where the estimated hand held it on average
                p_object_contact = contact_point_in_object(T_est[idx], c.role_est[role][idx])
            g.append(contact_gaps(c.role_est[role][idx], T_est[idx], p_object_contact))
        gaps.append(np.concatenate(g))
        rep.put(it, "contact_gap_cm", 100.0 * gaps[-1].mean(), f"{ipath}.contact_gap_cm")
    return end_pos, end_rot, gaps


def _orphan_interactions(c: _Context, interactions: list) -> None:
    """Null entries, with their reason, for the intervals of objects the capture does not hold."""
    for i, iv in enumerate(c.capture.contacts):
        if interactions[i] is None:  # an interval of an object the capture does not hold
            it = interactions[i] = _interaction_entry(iv)
            for key in _INTERACTION_KEYS:
                c.rep.put(it, key, None, f"interactions[{i}].{key}",
                          f"the capture has no object '{iv.object}'")


def _put_contact_summary(rep: _Report, d: dict, path: str, end_pos: list, end_rot: list, gaps: list,
                         why_end: str, why_gap: str) -> None:
    """Into ``d`` (at dotted ``path``): the means of the end pose errors, and the mean and largest
    gap (cm) over all gap samples, or nulls with ``why_end`` / ``why_gap``."""
    rep.put(d, "obj_end_pos_cm", _mean(end_pos), f"{path}.obj_end_pos_cm", why_end)
    rep.put(d, "obj_end_rot_deg", _mean(end_rot), f"{path}.obj_end_rot_deg", why_end)
    g = 100.0 * np.concatenate(gaps) if gaps else None
    rep.put(d, "contact_gap_cm", g.mean() if gaps else None, f"{path}.contact_gap_cm", why_gap)
    rep.put(d, "contact_gap_max_cm", g.max() if gaps else None, f"{path}.contact_gap_max_cm", why_gap)

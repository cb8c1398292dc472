"""Which body frames a contact interval covers: the one definition the solvers and the evaluator share.

A contact interval (:class:`~hops_graph.core.capture.ContactInterval`) has a start and an end time
in seconds on the body clock. Capture writers put those bounds on frame times, computed in floating
point (``13.600000000000001`` for the frame at ``13.6``), so a frame whose time lies within
:data:`INTERVAL_TOL_S` of a bound counts as inside. :func:`frames_in_interval` gives every covered
frame (possibly none); :func:`interval_frames` the first and last covered frame, clamped to one frame
when the interval falls between two frames or outside the recording (the solvers need a frame to
attach the interaction to; the evaluator reports such an interval as holding no frame).
"""
from __future__ import annotations

import numpy as np

#: A frame within this of an interval's bound counts as inside it (s): the rounding of bounds
#: written as frame times, far below any body rate's frame period.
INTERVAL_TOL_S = 1e-9


def frames_in_interval(t: np.ndarray, start: float, end: float, tol_s: float = INTERVAL_TOL_S) -> np.ndarray:
    """Indices (K,) of the frames of the sorted times ``t`` (s) inside ``[start, end]`` (s), bounds
    widened by ``tol_s``; empty when the interval holds no frame."""
    t = np.asarray(t, np.float64)
    s = int(np.searchsorted(t, start - tol_s, side="left"))
    e = int(np.searchsorted(t, end + tol_s, side="right"))
    return np.arange(s, max(e, s), dtype=np.int64)


def interval_frames(t: np.ndarray, interval, tol_s: float = INTERVAL_TOL_S) -> tuple[int, int]:
    """First and last frame (inclusive) of ``interval`` (anything with ``start`` and ``end`` in s)
    in the sorted times ``t``, as :func:`frames_in_interval` counts them; clamped into the
    recording, and to a single frame (the first after the start) when the interval holds none."""
    t = np.asarray(t, np.float64)
    s = int(np.searchsorted(t, interval.start - tol_s, side="left"))
    e = int(np.searchsorted(t, interval.end + tol_s, side="right")) - 1
    s = min(max(s, 0), len(t) - 1)
    e = min(max(e, s), len(t) - 1)
    return s, e

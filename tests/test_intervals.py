"""core.intervals: the one rule for the frames a contact interval covers (solvers and evaluator)."""
import numpy as np
import pytest

from hops_graph.core.capture import ContactInterval
from hops_graph.core.intervals import INTERVAL_TOL_S, frames_in_interval, interval_frames


def test_bounds_written_as_frame_times_include_their_frames():
    t = np.arange(2000) / 60.0
    start, end = 13.600000000000001, 20.3  # frame times as a writer computes them: 816/60 and 1218/60 rounded
    idx = frames_in_interval(t, start, end)
    assert idx[0] == 816 and idx[-1] == 1218
    assert interval_frames(t, ContactInterval("o", start, end, "both")) == (816, 1218)


@pytest.mark.parametrize("seed", range(5))
def test_same_frames_as_the_mask_definition(seed):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 10, 300))
    for _ in range(50):
        a, b = np.sort(rng.uniform(-1, 11, 2))
        if rng.random() < 0.3:  # bounds on a frame, off by rounding
            a = t[rng.integers(len(t))] + rng.uniform(-5e-10, 5e-10)
            b = max(a, t[rng.integers(len(t))] + rng.uniform(-5e-10, 5e-10))
        mask = np.flatnonzero((t >= a - INTERVAL_TOL_S) & (t <= b + INTERVAL_TOL_S))
        np.testing.assert_array_equal(frames_in_interval(t, a, b), mask)
        s, e = interval_frames(t, ContactInterval("o", a, b, "both"))
        if len(mask):
            assert (s, e) == (mask[0], mask[-1])
        else:  # clamped to one frame, inside the recording
            assert s == e and 0 <= s < len(t)


def test_interval_between_two_frames_or_outside():
    t = np.arange(10) / 10.0
    assert len(frames_in_interval(t, 0.31, 0.39)) == 0
    assert interval_frames(t, ContactInterval("o", 0.31, 0.39, "both")) == (4, 4)
    assert interval_frames(t, ContactInterval("o", 5.0, 6.0, "both")) == (9, 9)
    assert interval_frames(t, ContactInterval("o", -3.0, -2.0, "both")) == (0, 0)

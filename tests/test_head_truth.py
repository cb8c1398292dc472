"""Real-motion captures: the head truth is a real recorded trajectory (Aria, TUM), a body is
fitted under it, a cart is pushed on the path, and every solver runs on the result."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hops_graph.core.capture import read_capture
from hops_graph.errors import CaptureError, ConfigError
from hops_graph.core.kinematics import body_fk
from hops_graph.sim import simulate_to_folder
from hops_graph.sim.head_truth import build_head_truth, parse_truth_spec, read_tum_trajectory
from hops_graph.sim.scenarios import ScenarioConfig

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real"
ARIA = REAL / "aria_mps_sample"
TUM = REAL / "tum_fr2_desk" / "fr2_desk_groundtruth.txt"


def test_truth_spec_is_checked():
    assert parse_truth_spec("tum:/a/b.txt") == ("tum", Path("/a/b.txt"))
    for bad in ("x:/a", "tum", "aria:"):
        with pytest.raises(ConfigError, match="aria:PATH or tum:PATH"):
            parse_truth_spec(bad)


def test_tum_reader_names_the_bad_line(tmp_path):
    f = tmp_path / "t.txt"
    f.write_text("# c\n0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n")
    with pytest.raises(CaptureError, match="line 3"):
        read_tum_trajectory(f)


@pytest.mark.slow
@pytest.mark.skipif(not ARIA.is_dir(), reason=f"real data absent: {ARIA}")
def test_aria_head_truth_is_the_recording(tmp_path):
    tr = build_head_truth(f"aria:{ARIA}", 0, ScenarioConfig())
    assert tr.extra["head_error_max_m"] < 1e-9
    assert tr.scene_points.shape[0] > 10000  # the recording's own points
    cap_dir = tmp_path / "aria"
    simulate_to_folder(cap_dir, seed=0, head_truth=f"aria:{ARIA}")
    cap = read_capture(cap_dir)
    x, _ = body_fk(cap.gt.body)
    head = x[:, cap.role_index("head")]
    # the recorded path, shifted: the same shape (distances between frames) as the recording
    from hops_graph.sim.head_truth import read_aria_trajectory
    from hops_graph.core.geometry import interpolate_poses

    t_src, T_src, _ = read_aria_trajectory(ARIA)
    rec = interpolate_poses(t_src - t_src[0], T_src, cap.body.t, outside="clip")[:, :3, 3]
    d_rec = np.linalg.norm(rec[-1, :2] - rec[0, :2])
    assert abs(np.linalg.norm(head[-1, :2] - head[0, :2]) - d_rec) < 1e-6
    assert len(cap.contacts) == 1 and cap.objects["cart"].motion == "drag"


@pytest.mark.slow
@pytest.mark.skipif(not TUM.is_file(), reason=f"real data absent: {TUM}")
def test_tum_capture_runs_through_the_graph(tmp_path):
    from hops_graph.pipeline import solve

    cap_dir = tmp_path / "tum"
    simulate_to_folder(cap_dir, seed=0, head_truth=f"tum:{TUM}")
    cap = read_capture(cap_dir)
    x, R = body_fk(cap.gt.body)
    ih = cap.role_index("head")
    # the head's orientation is the recording's: its forward axis is the camera's optical axis
    t_src, T_src = read_tum_trajectory(TUM)
    from hops_graph.core.geometry import interpolate_poses

    T_rec = interpolate_poses(t_src - t_src[0], T_src, cap.body.t, outside="clip")
    cosang = np.einsum("ni,ni->n", R[:, ih, :, 0], T_rec[:, :3, 2])
    assert cosang.min() > 1 - 1e-9
    m = solve(cap, "graph").metrics["overall"]
    assert m["head_ate_m"] < 0.06 and m["e_obj_cm"] < 2.0

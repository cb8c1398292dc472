"""The ``robustness`` benchmark suite (issue 13): captures whose sensors are drawn per capture,
seeded, over wide ranges independent of the simulator's defaults."""
import pytest

from hops_graph.bench.suite import ROBUSTNESS_RATE_HZ, ROBUSTNESS_SIMULATED, ensure_capture, suite, suite_names


def test_specs_are_seeded_distinct_and_valid():
    a, b = suite("robustness"), suite("robustness")
    assert a == b and "robustness" in suite_names()
    assert len({s.name for s in a}) == len(a) >= ROBUSTNESS_SIMULATED
    recorded = [s for s in a if s.motion_bvh or s.head_truth]
    if not recorded:
        pytest.skip("../shared/data/real is absent: no BVH or real-motion captures")
    assert len(a) >= 30
    rates, noise, offsets = set(), set(), []
    for s in a:
        cfg = s.sim_config()                                   # every override is a valid setting
        cam = cfg.sensors.camera
        assert ROBUSTNESS_RATE_HZ[0] <= cam.rate_hz <= ROBUSTNESS_RATE_HZ[1]
        assert 0.01 <= cam.pos_sigma_m <= 0.10 and 0.3 <= cam.rot_sigma_deg <= 3.0 and 0 <= cam.outlier_rate <= 0.4
        assert -1.0 <= cam.time_offset_s <= 1.0 and cam.time_offset_jitter_s == 0
        rates.add(round(cam.rate_hz, 3))
        noise.add(round(cam.pos_sigma_m, 6))
        offsets.append(cam.time_offset_s)
    assert len(rates) == len(a) and len(noise) == len(a)      # drawn per capture
    assert min(offsets) < -0.5 and max(offsets) > 0.5
    walks = [s for s in a if s.scenario == "long-walk" and not s.motion_bvh and not s.head_truth]
    assert walks and all(s.sim_config().scenario.long_walk_duration_s == 60 for s in walks)


def test_a_capture_of_the_suite_simulates(tmp_path):
    from hops_graph.core.capture import read_capture

    spec = suite("robustness")[0]
    cap = read_capture(ensure_capture(spec, tmp_path))
    rate = 1.0 / float((cap.camera.t[1:] - cap.camera.t[:-1]).mean())
    assert rate == pytest.approx(spec.sim_config().sensors.camera.rate_hz, rel=0.05)
    assert cap.gt is not None and cap.gt.calib.camera_time_offset == pytest.approx(
        spec.sim_config().sensors.camera.time_offset_s)

"""Each helper defined once (issue 11): the model reader of the importers is the capture format's."""
from __future__ import annotations

import numpy as np
import pytest

from hops_graph.core.capture.points import read_model_file
from hops_graph.errors import CaptureError
from hops_graph.io.points import read_model


@pytest.mark.parametrize("suffix", [".ply", ".obj", ".stl", ".off"])
def test_importer_model_reader_is_the_capture_reader(tmp_path, suffix):
    import trimesh

    path = tmp_path / f"box{suffix}"
    trimesh.creation.box((0.8, 0.05, 2.0)).export(path)
    a, b = read_model(path), read_model_file(path)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    assert a.vertices.dtype == np.float64 and a.faces.dtype == np.int64


def test_importer_reads_any_trimesh_format_the_capture_refuses(tmp_path):
    import trimesh

    path = tmp_path / "box.glb"
    trimesh.creation.box((1.0, 1.0, 1.0)).export(path)
    assert len(read_model(path).vertices) == 8
    with pytest.raises(CaptureError, match="model file must be one of .ply, .obj, .stl, .off"):
        read_model_file(path)


def test_importer_refuses_a_ply_header_bomb(tmp_path):
    path = tmp_path / "bomb.ply"
    path.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 100000000\nproperty float x\nend_header\n1\n")
    with pytest.raises(CaptureError, match="is truncated"):
        read_model(path)


def test_body_fk_takes_any_stream_with_the_four_fields():
    from types import SimpleNamespace

    from hops_graph.core.kinematics import body_fk, forward_kinematics
    from hops_graph.core.skeleton import default_skeleton

    sk = default_skeleton()
    rng = np.random.default_rng(0)
    s = SimpleNamespace(parents=sk.parents, offsets=sk.offsets, local_rotvec=rng.normal(size=(4, sk.n_joints, 3)),
                        root_translation=rng.normal(size=(4, 3)))
    for a, b in zip(body_fk(s), forward_kinematics(s.parents, s.offsets, s.local_rotvec, s.root_translation)):
        np.testing.assert_array_equal(a, b)


def test_sensor_names_still_importable_from_sim_sensors():
    from hops_graph.sim import camera, imu, sensors

    assert sensors.simulate_imu is imu.simulate_imu and sensors.imu_drift is imu.imu_drift
    assert sensors.simulate_camera is camera.simulate_camera
    assert callable(sensors.simulate_sensors) and callable(sensors.simulate_contacts)

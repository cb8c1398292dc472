"""Round trips through the standard formats: a solver result exported and imported again keeps
its poses to 1e-9 (import, export, import)."""
from __future__ import annotations

import numpy as np
import pytest

from hops_graph.core.capture import read_capture
from hops_graph.io.exporters import export_result
from hops_graph.io.importers import import_capture
from hops_graph.core.kinematics import body_fk
from hops_graph.pipeline import run_to_folder
from hops_graph.result import read_result


@pytest.fixture(scope="module")
def result(drag_chair, tmp_path_factory):
    out = tmp_path_factory.mktemp("rt") / "res"
    run_to_folder(drag_chair, "hps-vol", out)
    return out


def _rot_close(A, B, tol=1e-9):
    np.testing.assert_allclose(A, B, atol=tol)


def test_bvh_and_tum_export_then_import(result, tmp_path):
    res = read_result(result)
    ex = tmp_path / "ex"
    export_result(result, "bvh", tmp_path / "ex-bvh")
    export_result(result, "tum", ex)
    cap_dir = tmp_path / "cap"
    rep = import_capture("tum", [ex / "head.tum"], cap_dir, body=str(tmp_path / "ex-bvh" / "body.bvh"))
    cap = read_capture(rep.path)
    # the head-camera stream is the exported head path, pose for pose
    np.testing.assert_allclose(cap.camera.t, res.t, atol=1e-9)
    np.testing.assert_allclose(cap.camera.T_world_camera, res.T_world_head, atol=1e-9)
    # the body: same joint positions by name (the BVH holds the joints depth first)
    x_res = res.joint_positions
    x_imp, _ = body_fk(cap.body)
    for j, name in enumerate(res.body.joint_names):
        np.testing.assert_allclose(x_imp[:, cap.body.joint_names.index(name)], x_res[:, j], atol=1e-9)
    # and a second round (import, export, import) changes nothing
    res2_dir = tmp_path / "ex2"
    from hops_graph.io.bvh_writer import write_bvh
    from hops_graph.io.bvh import read_bvh

    res2_dir.mkdir()
    write_bvh(res2_dir / "again.bvh", cap.body)
    again = read_bvh(res2_dir / "again.bvh", scale=1.0).body
    x2, _ = body_fk(again)
    for j, name in enumerate(cap.body.joint_names):
        np.testing.assert_allclose(x2[:, again.joint_names.index(name)], x_imp[:, j], atol=1e-9)


def test_ireplica_export_then_import(result, drag_chair, tmp_path):
    res = read_result(result)
    ex = tmp_path / "ex"
    export_result(result, "ireplica", ex, capture=drag_chair)
    model = tmp_path / "chair.ply"
    import trimesh

    m = read_capture(drag_chair).objects["chair"].model
    trimesh.Trimesh(m.vertices, m.faces, process=False).export(model)
    rep = import_capture("ireplica", [ex / "motion.json", ex / "object_chair.json"], tmp_path / "cap",
                         up="z", model=str(model), object_name="chair")
    cap = read_capture(rep.path)
    loc = cap.objects["chair"].localizations
    np.testing.assert_allclose(loc.t, res.t, atol=1e-9)
    _rot_close(loc.T_world_object[:, :3, :3], res.objects["chair"][:, :3, :3])
    np.testing.assert_allclose(loc.T_world_object[:, :3, 3], res.objects["chair"][:, :3, 3], atol=1e-9)
    # the body's pose (local rotations and root) survives the SMPL parameterization
    from hops_graph.core.geometry import rotvec_to_matrix

    _rot_close(rotvec_to_matrix(cap.body.local_rotvec), rotvec_to_matrix(res.body.local_rotvec))
    np.testing.assert_allclose(cap.body.root_translation, res.body.root_translation, atol=1e-9)


def test_cli_import_refuses_a_planted_pickle_and_export_writes(result, tmp_path):
    import pickle
    import subprocess
    import sys

    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            import os

            return (os.system, (f"touch {marker}",))

    bad = tmp_path / "imu.pkl"
    bad.write_bytes(pickle.dumps({"poses": Evil()}))
    r = subprocess.run([sys.executable, "-m", "hops_graph.cli", "import", "hps", str(bad), "--out",
                        str(tmp_path / "cap")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "system'" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not marker.exists() and not (tmp_path / "cap").exists()
    r = subprocess.run([sys.executable, "-m", "hops_graph.cli", "export", str(result), "--to", "bvh", "--out",
                        str(tmp_path / "ex")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "ex" / "body.bvh").is_file()
    r = subprocess.run([sys.executable, "-m", "hops_graph.cli", "export", str(result), "--to", "obj", "--out",
                        str(tmp_path / "ex2")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr

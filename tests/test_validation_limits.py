"""Issue 10: bounded, validated inputs. Each case damages a fresh copy of the tiny capture and
checks the one-line CaptureError (file, key, frame, the value and the limit), that no reader
raises anything else, and through the CLI that validate/run exit with code 2 and no traceback.
"""
from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import textwrap
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from builders import edit_json, load_npz, rewrite_npz
from conftest import BODY_FRAMES, OBJECT_NAME
from hops_graph import limits
from hops_graph.core.capture import read_capture
from hops_graph.cli import main
from hops_graph.errors import CaptureError

BOX = f"objects/{OBJECT_NAME}"


def fault(folder: Path, file: str | None = None, key=None, frame=None, match=(), **kw) -> str:
    with pytest.raises(CaptureError) as info:
        read_capture(folder, **kw)
    e = info.value
    msg = str(e)
    assert "\n" not in msg
    if file is not None:
        assert Path(e.file) == folder / file, msg
    assert e.key == key, msg
    assert e.frame == frame, msg
    for m in (match,) if isinstance(match, str) else match:
        assert m in msg, msg
    assert "np.float64" not in msg, msg
    return msg


def cli_exit_2(args, capsys) -> str:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def run_cli(*args, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hops_graph.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def npy_header(shape, descr="<f8") -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    return buf.getvalue()


# ----------------------------------------------------------------------------- 1. npz members
def test_raw_npz_member_is_named(tiny_capture, capsys):
    path = tiny_capture / "camera.npz"
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("notes.txt", b"hello")
    msg = fault(tiny_capture, "camera.npz", key="notes.txt", match=("stored as raw bytes", "numpy.savez"))
    assert "dtype" not in msg
    cli_exit_2(["validate", str(tiny_capture)], capsys)


def test_npz_header_with_too_many_elements(tiny_capture):
    path = tiny_capture / "body.npz"
    d = load_npz(path)
    with zipfile.ZipFile(path, "w") as zf:
        for k, v in d.items():
            if k == "root_translation":
                zf.writestr("root_translation.npy", npy_header((10**9, 3)) + b"\0" * 64)
            else:
                buf = io.BytesIO()
                np.save(buf, v)
                zf.writestr(f"{k}.npy", buf.getvalue())
    fault(tiny_capture, "body.npz", key="root_translation", match=("3e+09 elements", "MAX_ARRAY_ELEMENTS"))


def test_npz_header_declaring_more_data_than_it_holds(tiny_capture):
    path = tiny_capture / "camera.npz"
    d = load_npz(path)
    with zipfile.ZipFile(path, "w") as zf:
        for k, v in d.items():
            buf = io.BytesIO()
            np.save(buf, v)
            data = buf.getvalue()
            zf.writestr(f"{k}.npy", npy_header((10**6,)) + data[-16:] if k == "confidence" else data)
    fault(tiny_capture, "camera.npz", key="confidence", match="truncated")


def test_npz_declared_size_beyond_limit(tiny_capture, monkeypatch):
    monkeypatch.setattr(limits, "MAX_DECOMPRESSED_BYTES", 5000)
    fault(tiny_capture, "body.npz", key="local_rotvec", match=("once decompressed", "MAX_DECOMPRESSED_BYTES"))


BOMB_CHILD = textwrap.dedent("""
    import resource, sys
    from hops_graph.core.capture import _load_npz
    from hops_graph.errors import CaptureError
    from pathlib import Path
    vm = [int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith("VmSize")][0]
    resource.setrlimit(resource.RLIMIT_AS, (vm + (64 << 20), vm + (64 << 20)))
    try:
        _load_npz(Path(sys.argv[1]))
    except CaptureError as e:
        print("REFUSED", e)
""")


def test_npz_decompression_bomb_under_a_memory_limit(tmp_path):
    """128 MiB of zeros in a 130 KB member: refused from the zip's declared sizes, with the address
    space limited to 64 MiB above what the interpreter holds (loading it would need 128 MiB)."""
    n = 128 << 20
    path = tmp_path / "bomb.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as zf:
        with zf.open("t.npy", "w") as f:
            f.write(npy_header((n // 8,)))
            z = bytes(16 << 20)
            for _ in range(n // len(z)):
                f.write(z)
    assert path.stat().st_size < 1 << 20
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", BOMB_CHILD, str(path)], capture_output=True, text=True,
                       timeout=60, env=env)
    assert "REFUSED" in r.stdout and "MAX_COMPRESSION_RATIO" in r.stdout, (r.stdout, r.stderr)


def test_complex_poses_are_refused(tiny_capture):
    path = tiny_capture / "camera.npz"
    T = load_npz(path)["T_world_camera"].astype(np.complex128)
    rewrite_npz(path, T_world_camera=T)
    fault(tiny_capture, "camera.npz", key="T_world_camera", match="complex128")


# ----------------------------------------------------------------------------- 2. JSON
def test_deeply_nested_meta_json(tiny_capture, capsys):
    (tiny_capture / "meta.json").write_text('{"x": ' + "[" * 200_000 + "]" * 200_000 + "}")
    fault(tiny_capture, "meta.json", match=("nested deeper than 32", "MAX_NESTING_DEPTH"))
    cli_exit_2(["validate", str(tiny_capture)], capsys)


def test_json_nested_past_the_depth_limit(tiny_capture):
    edit_json(tiny_capture / "meta.json", lambda d: d.update(notes=json.loads("[" * 40 + "]" * 40)))
    fault(tiny_capture, "meta.json", match="MAX_NESTING_DEPTH")


def test_json_larger_than_the_limit(tiny_capture, monkeypatch):
    monkeypatch.setattr(limits, "MAX_JSON_BYTES", 50)
    fault(tiny_capture, "meta.json", match="MAX_JSON_BYTES")


def test_json_huge_integer(tiny_capture):
    edit_json(tiny_capture / "contacts.json", lambda d: d["intervals"][0].update(start=10**400))
    fault(tiny_capture, "contacts.json", key="intervals[0].start", match="finite time")


# ----------------------------------------------------------------------------- 3. FIFO, devices
def test_fifo_as_meta_json_does_not_block(tiny_capture):
    (tiny_capture / "meta.json").unlink()
    os.mkfifo(tiny_capture / "meta.json")
    fault(tiny_capture, "meta.json", match="is a FIFO (named pipe), not a regular file")
    r = run_cli("validate", str(tiny_capture), timeout=30)
    assert r.returncode == 2 and "FIFO" in r.stderr and "Traceback" not in r.stderr


def test_symlink_to_dev_zero_as_meta_json(tiny_capture):
    (tiny_capture / "meta.json").unlink()
    (tiny_capture / "meta.json").symlink_to("/dev/zero")
    fault(tiny_capture, "meta.json", match=("is a device", "not a regular file"))


def test_symlink_to_fifo_as_body_npz(tiny_capture, tmp_path):
    os.mkfifo(tmp_path / "pipe")
    (tiny_capture / "body.npz").unlink()
    (tiny_capture / "body.npz").symlink_to(tmp_path / "pipe")
    fault(tiny_capture, "body.npz", match="FIFO")


def test_folder_as_file_keeps_its_message(tiny_capture):
    (tiny_capture / "contacts.json").unlink()
    (tiny_capture / "contacts.json").mkdir()
    fault(tiny_capture, "contacts.json", match="found a folder")


# ----------------------------------------------------------------------------- 4. names
def test_long_object_name_is_refused_at_validation(tiny_capture, capsys):
    long = "o" * 250
    (tiny_capture / BOX).rename(tiny_capture / "objects" / long)
    edit_json(tiny_capture / "contacts.json", lambda d: d["intervals"][0].update(object=long))
    (tiny_capture / "gt" / "objects" / f"{OBJECT_NAME}.npz").unlink()
    fault(tiny_capture, f"objects/{long}", match=("250 characters", "MAX_NAME_CHARS"))
    cli_exit_2(["validate", str(tiny_capture)], capsys)


@pytest.mark.parametrize("name", ["a\x01b", "a:b", "tab\there"])
def test_unsafe_object_name(tiny_capture, name):
    (tiny_capture / BOX).rename(tiny_capture / "objects" / name)
    fault(tiny_capture, f"objects/{name}", match="not safe in a file name")


def test_long_sequence_name(tiny_capture):
    edit_json(tiny_capture / "meta.json", lambda d: d.update(name="n" * 101))
    fault(tiny_capture, "meta.json", key="name", match="101 characters")


# ----------------------------------------------------------------------------- 5. accepted though wrong
@pytest.mark.parametrize("ver, what", [(1.0, "float 1"), (True, "bool True"), ("1", "str '1'")])
def test_version_must_be_the_integer_1(tiny_capture, ver, what):
    edit_json(tiny_capture / "meta.json", lambda d: d.update(version=ver))
    fault(tiny_capture, "meta.json", key="version", match=("must be the integer 1", what))


def test_name_that_is_an_object(tiny_capture):
    edit_json(tiny_capture / "meta.json", lambda d: d.update(name={"a": 1}))
    fault(tiny_capture, "meta.json", key="name", match="must be a string, got dict")


def test_object_folder_symlink_leading_outside(tiny_capture, tmp_path):
    outside = tmp_path / "elsewhere"
    (tiny_capture / BOX).rename(outside)
    (tiny_capture / BOX).symlink_to(outside, target_is_directory=True)
    fault(tiny_capture, BOX, match="symlink leading outside the capture")


@pytest.mark.parametrize("file", [f"{BOX}/model.ply", "scene.ply", "gt/body.npz", "calib.json",
                                  f"{BOX}/localizations.npz"])
def test_file_symlink_leading_outside(tiny_capture, tmp_path, file):
    outside = tmp_path / Path(file).name
    (tiny_capture / file).rename(outside)
    (tiny_capture / file).symlink_to(outside)
    fault(tiny_capture, file, match="symlink leading outside the capture")


def test_symlink_inside_the_capture_is_fine(tiny_capture):
    (tiny_capture / "spare.ply").write_bytes((tiny_capture / "scene.ply").read_bytes())
    (tiny_capture / "scene.ply").unlink()
    (tiny_capture / "scene.ply").symlink_to(tiny_capture / "spare.ply")
    assert read_capture(tiny_capture).scene_points.shape == (50, 3)


def test_model_format_that_unpacks_archives_is_refused(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json", lambda d: d.update(model="model.zip"))
    (tiny_capture / BOX / "model.zip").write_bytes(b"PK")
    fault(tiny_capture, f"{BOX}/model.zip", match=".ply, .obj")


def test_ply_header_declaring_a_billion_vertices(tiny_capture):
    (tiny_capture / "scene.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty double x\n"
        b"property double y\nproperty double z\nend_header\n" + bytes(48))
    fault(tiny_capture, "scene.ply", match=("MAX_ARRAY_ELEMENTS",))


def test_ply_header_declaring_more_than_the_file_holds(tiny_capture):
    (tiny_capture / "scene.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty double x\n"
        b"property double y\nproperty double z\nend_header\n" + bytes(48))
    fault(tiny_capture, "scene.ply", match="truncated")


# ----------------------------------------------------------------------------- 6. physical ranges
def test_root_translation_1e30_refused_by_validate_and_run(tiny_capture, capsys, tmp_path):
    path = tiny_capture / "body.npz"
    tr = load_npz(path)["root_translation"]
    tr[7, 0] = 1e30
    rewrite_npz(path, root_translation=tr)
    fault(tiny_capture, "body.npz", key="root_translation", frame=7,
          match=("1e+30 m", "+-10000 m", "MAX_POSITION_M"))
    err = cli_exit_2(["validate", str(tiny_capture)], capsys)
    assert "1e+30" in err
    err = cli_exit_2(["run", str(tiny_capture), "--solver", "hps", "--out", str(tmp_path / "r")], capsys)
    assert "MAX_POSITION_M" in err and not (tmp_path / "r").exists()


@pytest.mark.parametrize("file, key, frame", [("camera.npz", "T_world_camera", 3),
                                              (f"{BOX}/localizations.npz", "T_world_object", 2)])
def test_pose_translation_beyond_range(tiny_capture, file, key, frame):
    path = tiny_capture / file
    T = load_npz(path)[key]
    T[frame, 1, 3] = -2e4
    rewrite_npz(path, **{key: T})
    fault(tiny_capture, file, key=key, frame=frame, match=("20000 m", "MAX_POSITION_M"))


def test_calib_translation_beyond_range(tiny_capture):
    def f(d):
        d["T_world_imu"][0][3] = 1e5
    edit_json(tiny_capture / "calib.json", f)
    fault(tiny_capture, "calib.json", key="T_world_imu", match="100000 m")


def test_scene_point_beyond_range(tiny_capture):
    from hops_graph.core.capture import _write_ply

    pts = np.zeros((5, 3))
    pts[3, 2] = 5e4
    _write_ply(tiny_capture / "scene.ply", pts)
    fault(tiny_capture, "scene.ply", match=("50000 m", "MAX_POSITION_M"))


def test_hinge_point_beyond_range(tiny_capture):
    edit_json(tiny_capture / BOX / "object.json",
              lambda d: d.update(motion="hinge", hinge={"point": [1e6, 0, 0], "axis": [0, 0, 1]}))
    fault(tiny_capture, f"{BOX}/object.json", key="hinge.point", match="1e+06 m")


@pytest.mark.parametrize("t0, step, match", [
    (0.0, 1e-320, "MIN_TIME_STEP_S"),
    (1e300, 1.0 / 60, "MAX_ABS_TIME_S"),
    (0.0, 1e-5, "MAX_RATE_HZ"),           # 100 kHz
    (0.0, 2.0, "MIN_RATE_HZ"),            # 0.5 Hz
])
def test_body_times_out_of_range(tiny_capture, t0, step, match):
    rewrite_npz(tiny_capture / "body.npz", t=t0 + step * np.arange(BODY_FRAMES))
    fault(tiny_capture, "body.npz", key="t", frame=1 if match == "MIN_TIME_STEP_S" else
          (0 if match == "MAX_ABS_TIME_S" else None), match=match)


def test_camera_rate_out_of_range(tiny_capture):
    path = tiny_capture / "camera.npz"
    t = load_npz(path)["t"]
    rewrite_npz(path, t=t[0] + 1e-5 * np.arange(len(t)))
    fault(tiny_capture, "camera.npz", key="t", match=("100000 Hz", "MAX_RATE_HZ"))


def test_duration_and_frames_limits(tiny_capture, monkeypatch):
    monkeypatch.setattr(limits, "MAX_DURATION_S", 1.0)
    fault(tiny_capture, "body.npz", key="t", match=("spans 2 s", "MAX_DURATION_S"))
    monkeypatch.setattr(limits, "MAX_DURATION_S", 86400.0)
    monkeypatch.setattr(limits, "MAX_FRAMES", 100)
    fault(tiny_capture, "body.npz", key="t", match=(f"{BODY_FRAMES} frames", "MAX_FRAMES"))


def test_times_in_messages_are_plain_numbers(tiny_capture):
    t = np.arange(BODY_FRAMES) / 60.0
    t[50] = t[49]
    rewrite_npz(tiny_capture / "body.npz", t=t)
    msg = fault(tiny_capture, "body.npz", key="t", frame=50, match="strictly increasing")
    assert "0.816666667 s then 0.816666667 s" in msg


# ----------------------------------------------------------------------------- 7. contacts
def test_many_contact_intervals_shorter_than_a_body_frame(tiny_capture, capsys):
    """2000 adjacent intervals of 1/3 body frame: refused by validate (they killed the graph)."""
    dt = 1 / 60
    iv = [{"object": OBJECT_NAME, "start": 0.1 + i * dt / 3, "end": 0.1 + (i + 1) * dt / 3, "hands": "both"}
          for i in range(2000)]
    (tiny_capture / "contacts.json").write_text(json.dumps({"intervals": iv}))
    fault(tiny_capture, "contacts.json", key="intervals", match=("2000 intervals", "60 that 121 body frames"))
    cli_exit_2(["validate", str(tiny_capture)], capsys)


def test_contact_interval_shorter_than_one_body_frame(tiny_capture):
    edit_json(tiny_capture / "contacts.json", lambda d: d["intervals"].append(
        {"object": OBJECT_NAME, "start": 1.6, "end": 1.61, "hands": "left"}))
    fault(tiny_capture, "contacts.json", key="intervals[1]",
          match=("[1.6, 1.61] s", "shorter than one body frame step (0.0166667 s)"))


def test_one_hand_on_two_objects_at_once(tiny_capture):
    import shutil

    shutil.copytree(tiny_capture / BOX, tiny_capture / "objects" / "crate")
    edit_json(tiny_capture / "contacts.json", lambda d: d["intervals"].append(
        {"object": "crate", "start": 1.0, "end": 1.8, "hands": "right"}))
    fault(tiny_capture, "contacts.json", key="intervals[1]",
          match=("right hand touches two objects at once", "intervals[0]", "[1, 1.8] s"))


def test_adjacent_intervals_of_one_hand_are_fine(tiny_capture):
    edit_json(tiny_capture / "contacts.json", lambda d: d["intervals"].append(
        {"object": OBJECT_NAME, "start": 1.5, "end": 1.9, "hands": "right"}))
    assert len(read_capture(tiny_capture).contacts) == 2


# ----------------------------------------------------------------------------- every reader
@pytest.mark.parametrize("file", ["meta.json", "body.npz", "camera.npz", "contacts.json", "calib.json",
                                  "scene.ply", f"{BOX}/object.json", f"{BOX}/localizations.npz",
                                  f"{BOX}/model.ply", "gt/body.npz", f"gt/objects/{OBJECT_NAME}.npz",
                                  "gt/calib.json", "gt/points/frame_60.npy"])
def test_random_bytes_and_truncations_give_capture_errors(tiny_capture, file):
    rng = np.random.default_rng(abs(hash(file)) % 2**32)
    path = tiny_capture / file
    good = path.read_bytes()
    cases = [rng.bytes(200), b"", good[: len(good) // 2], good[:7], good[:-1],
             bytes(b ^ 0x20 if i % 97 == 13 else b for i, b in enumerate(good))]
    for data in cases:
        path.write_bytes(data)
        try:
            cap = read_capture(tiny_capture)
            if cap.gt is not None:
                for i in cap.gt.point_frames:
                    cap.gt.frame_points(i)
        except CaptureError as e:
            assert "\n" not in str(e)
    path.write_bytes(good)
    read_capture(tiny_capture)


# ----------------------------------------------------------------------------- 8. solver failures
INDETERMINATE = ("\nIndeterminate linear system detected while working near variable\n7133701809754865669 "
                 "(Symbol: {sym}).\n\nThrown when a linear system is ill-posed.")


def _no_contacts(folder: Path) -> Path:
    (folder / "contacts.json").write_text('{"intervals": []}')
    return folder


def _drop_factors_on(monkeypatch, key: int) -> None:
    import hops_graph.graph.batch as g

    real = g.whole_graph
    monkeypatch.setattr(g, "whole_graph",
                        lambda factors: real([f for f in factors if key not in [int(k) for k in f.factor.keys()]]))


def test_gtsam_indeterminate_system_becomes_a_solver_error(tiny_capture, monkeypatch, capsys, tmp_path):
    """A real GTSAM failure: the root pose at keyframe 3 without any factor, LM without damping."""
    from hops_graph.errors import SolverError
    from hops_graph.graph.batch import solve_graph
    from hops_graph.graph.config import GraphConfig
    from hops_graph.graph.problem import symbol
    from hops_graph.graph.lm import LMConfig

    _no_contacts(tiny_capture)
    _drop_factors_on(monkeypatch, symbol("r", 3))
    cfg = GraphConfig(lm=LMConfig(lambda_initial=0.0))
    with pytest.raises(SolverError) as info:
        solve_graph(read_capture(tiny_capture), cfg)
    msg = str(info.value)
    assert msg.startswith("graph: the warm start (huber stage) failed: the linear system is indeterminate at the "
                          "root pose at keyframe 3 (t=0.30 s)"), msg
    assert "check the contact intervals (contacts.json) and the camera coverage near t=0.30 s" in msg
    assert "\n" not in msg
    err = cli_exit_2(["run", str(tiny_capture), "--solver", "graph", "--set", "lm.lambda_initial=0",
                      "--out", str(tmp_path / "r")], capsys)
    assert "indeterminate" in err and not (tmp_path / "r").exists()


def test_gtsam_failure_in_a_window_update(tiny_capture, monkeypatch):
    import hops_graph.graph.window as gw
    from hops_graph.errors import SolverError
    from hops_graph.graph.config import GraphConfig

    _no_contacts(tiny_capture)

    def broken(graph, values, config=None, label=None):
        raise RuntimeError(INDETERMINATE.format(sym="d0"))

    import hops_graph.graph.smoother as gs

    monkeypatch.setattr(gs, "levenberg_marquardt", broken)  # the smoother's LM: every window update
    cfg = GraphConfig()
    cfg = replace(cfg, window=replace(cfg.window, update_s=0.25))
    with pytest.raises(SolverError) as info:
        gw.solve_window(read_capture(tiny_capture), cfg)
    msg = str(info.value)
    assert msg.startswith("graph-window: the window update at t="), msg
    assert "hand offset 0" in msg and "contacts.json" in msg and "\n" not in msg


def test_other_gtsam_errors_name_the_stage(tiny_capture, monkeypatch):
    import hops_graph.graph.batch as g
    from hops_graph.errors import SolverError
    from hops_graph.graph.config import GraphConfig

    _no_contacts(tiny_capture)

    def broken(graph, values, config=None, label=None):
        raise RuntimeError("Attempting to retrieve value with key \"W0\", which does not exist")

    monkeypatch.setattr(g, "levenberg_marquardt", broken)
    with pytest.raises(SolverError, match=r"^graph: the warm start \(huber stage\) failed: RuntimeError: "
                                          r"Attempting to retrieve"):
        g.solve_graph(read_capture(tiny_capture), GraphConfig())


def test_linalg_error_in_the_reference_solver_names_the_step(tiny_capture, monkeypatch):
    import hops_graph.reference.hops as h
    from hops_graph.errors import SolverError

    def singular(*a, **k):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(h, "register", singular)
    with pytest.raises(SolverError, match=r"^hps: the registration step failed: Singular matrix"):
        h.solve_reference(read_capture(tiny_capture), h.HopsConfig(), "hps")


def test_graph_refuses_a_hand_without_an_arm_before_solving(tiny_capture):
    """The tiny skeleton's wrists hang off the pelvis: no shoulder-elbow chain for the IK."""
    from hops_graph.errors import SolverError
    from hops_graph.graph.batch import solve_graph
    from hops_graph.graph.config import GraphConfig

    with pytest.raises(SolverError, match="the left hand joint 'left_wrist' has no arm of two bones"):
        solve_graph(read_capture(tiny_capture), GraphConfig())


# ----------------------------------------------------------------------------- 9. no camera.npz
@pytest.mark.parametrize("solver", ["graph", "hps"])
def test_run_without_camera_npz_says_so(tiny_capture, capsys, tmp_path, solver):
    (tiny_capture / "camera.npz").unlink()
    err = cli_exit_2(["run", str(tiny_capture), "--solver", solver, "--out", str(tmp_path / "r")], capsys)
    assert "the capture has no camera.npz (IMU data imported alone); solving needs head-camera localizations" in err
    assert "confidence" not in err


def test_camera_without_gated_localization_keeps_its_message(tiny_capture):
    from hops_graph.errors import SolverError
    from hops_graph.reference.hops import HopsConfig, solve_reference

    cap = read_capture(tiny_capture)
    cap.camera.confidence[:] = np.minimum(cap.camera.confidence, 0.3)
    with pytest.raises(SolverError, match=r"camera.npz: no camera localization has confidence >= 0.5"):
        solve_reference(cap, HopsConfig(), "hps")


# ----------------------------------------------------------------------------- 11. progress
def test_graph_logs_stages_and_lm_iterations_at_info(tiny_capture, caplog):
    from hops_graph.graph.batch import solve_graph
    from hops_graph.graph.config import GraphConfig

    _no_contacts(tiny_capture)
    with caplog.at_level("INFO", logger="hops_graph"):
        solve_graph(read_capture(tiny_capture), GraphConfig())
    info = [r.getMessage() for r in caplog.records if r.levelname == "INFO"]
    for stage in ("registration", "graph building", "warm start (huber stage)", "cauchy stage"):
        assert f"graph: {stage} ..." in info
        assert any(m.startswith(f"graph: {stage} done in ") for m in info), stage
    lm = [m for m in info if "LM iteration" in m]
    assert lm and lm[0].startswith("graph huber: LM iteration 1: error ") and ", lambda " in lm[0]
    assert all(len(m) < 100 for m in lm)


def test_window_logs_progress_at_info(tiny_capture, caplog):
    from hops_graph.graph.config import GraphConfig
    from hops_graph.graph.window import solve_window

    _no_contacts(tiny_capture)
    cfg = GraphConfig()
    cfg = replace(cfg, window=replace(cfg.window, update_s=0.1))
    with caplog.at_level("INFO", logger="hops_graph"):
        solve_window(read_capture(tiny_capture), cfg)
    info = [r.getMessage() for r in caplog.records if r.levelname == "INFO"]
    assert any(m.startswith("graph-window: streaming 21 keyframes over 2.0 s") for m in info), info
    progress = [m for m in info if m.startswith("graph-window: ") and "% (t=" in m]
    assert 3 <= len(progress) <= 11 and progress[-1].startswith("graph-window: 100% (t=2.0 s of 2.0 s)"), progress


def test_reference_logs_one_line_per_step(tiny_capture, caplog):
    from hops_graph.reference.hops import HopsConfig, solve_reference

    with caplog.at_level("INFO", logger="hops_graph"):
        solve_reference(read_capture(tiny_capture), HopsConfig(), "hps")
    info = [r.getMessage() for r in caplog.records if r.levelname == "INFO"]
    for step in ("registration", "head path bending (F_tr)", "object anchors"):
        assert f"hps: {step} ..." in info
        assert any(m.startswith(f"hps: {step} done in ") for m in info), step


# ----------------------------------------------------------------------------- 12. F_tr cap
def test_ftr_cap_is_reported_once_per_solve(tiny_capture, caplog):
    from hops_graph.reference.hops import HopsConfig, solve_reference

    cfg = HopsConfig()
    cfg = replace(cfg, head_tape=replace(cfg.head_tape, iterations=2))
    with caplog.at_level("DEBUG", logger="hops_graph"):
        res = solve_reference(read_capture(tiny_capture), cfg, "hps")
    assert not [r for r in caplog.records if r.levelname == "WARNING" and "F_tr converged mode" in r.getMessage()]
    lines = [r.getMessage() for r in caplog.records if "F_tr calls" in r.getMessage()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("hps: 1 of 1 F_tr calls (head_tape) stopped at their cap of 2 steps")
    assert "their last step still moved the path by at most" in lines[0] and "--set head_tape.iterations=N" in lines[0]
    assert res.stats["ftr_capped"] == 1 and res.stats["ftr_capped_last_step_m"] > 0


def test_ftr_result_reports_its_last_step():
    from hops_graph.reference.bending import bend_trajectory_result

    t = np.linspace(0, 10, 200)
    P = np.column_stack([t, np.zeros_like(t)])
    C = np.full_like(P, np.nan)
    C[::20] = P[::20] + [0.0, 0.3]
    capped = bend_trajectory_result(P, C, "converged", lam=3.0, iterations=3)
    assert not capped.converged and capped.last_step_m > 0
    full = bend_trajectory_result(P, C, "converged", lam=3.0, iterations=5000)
    assert full.converged and full.last_step_m < capped.last_step_m

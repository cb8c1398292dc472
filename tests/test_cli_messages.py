"""Misuses found by the end-to-end check (tools/bad_inputs.py): one line in the CLI's words,
exit code 2, nothing written."""
from __future__ import annotations

import pytest

from hops_graph.cli import main
from test_importers import _aria_csv, _bvh, _ireplica


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if "error:" in x]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_demo_checks_the_seed_before_writing(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--seed", "-1", "--solvers", "hps", "--out", str(out)]) == 2
    assert "--seed" in _one_error_line(capsys) and not out.exists()


def test_solver_config_range_errors_name_the_key(tiny_capture, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", str(tiny_capture), "--solver", "hops", "--set", "head_tape.iterations=-5",
                 "--out", str(out)]) == 2
    assert "'head_tape.iterations'" in _one_error_line(capsys) and not out.exists()


def test_simulator_rate_error_prints_a_plain_number(tmp_path, capsys):
    assert main(["simulate", "--set", "sensors.camera.rate_hz=1e12", "--out", str(tmp_path / "s")]) == 2
    line = _one_error_line(capsys)
    assert "1e+12" in line and "1000000000000.0" not in line


def test_random_bytes_as_a_gzip_csv_name_the_file_without_a_bytes_repr(tmp_path, capsys):
    mps = tmp_path / "mps"
    mps.mkdir()
    _aria_csv(mps / "closed_loop_trajectory.csv", n=1000)
    (mps / "global_points.csv.gz").write_bytes(bytes(range(7, 250)) * 40)
    assert main(["import", "aria", str(mps), "--body", str(_bvh(tmp_path)), "--opt", "scale=0.01",
                 "--out", str(tmp_path / "cap")]) == 2
    line = _one_error_line(capsys)
    assert "global_points.csv.gz" in line and "gzip signature" in line and "b'" not in line


def test_a_long_object_name_option_is_refused_as_the_option(tmp_path, capsys):
    door, motion, model = _ireplica(tmp_path)
    out = tmp_path / "cap"
    assert main(["import", "ireplica", str(door), str(motion), "--model", str(model),
                 "--opt", "object_name=" + "o" * 250, "--out", str(out)]) == 2
    line = _one_error_line(capsys)
    assert "--opt object_name" in line and len(line) < 200 and not out.exists()


@pytest.mark.parametrize("name", ["a/b", ".hidden", "x:y"])
def test_an_unsafe_object_name_option_is_refused(tmp_path, capsys, name):
    door, motion, model = _ireplica(tmp_path)
    assert main(["import", "ireplica", str(door), str(motion), "--model", str(model),
                 "--opt", f"object_name={name}", "--out", str(tmp_path / "cap")]) == 2
    assert "--opt object_name" in _one_error_line(capsys)


def test_a_bad_key_in_a_config_file_names_the_file(tiny_capture, tmp_path, capsys):
    cfg = tmp_path / "mine.toml"
    cfg.write_text("hand_bound_m = 3\n")
    assert main(["run", str(tiny_capture), "--config", str(cfg), "--out", str(tmp_path / "r")]) == 2
    line = _one_error_line(capsys)
    assert "mine.toml" in line and "hand_bound_m" in line


def test_a_text_frame_rate_in_an_amass_file_is_shown_plainly(tmp_path):
    import numpy as np

    from hops_graph.errors import CaptureError
    from hops_graph.io import importers as imp

    p = tmp_path / "a.npz"
    np.savez(p, poses=np.zeros((5, 72)), trans=np.zeros((5, 3)), mocap_framerate=np.array("120"))
    with pytest.raises(CaptureError) as e:
        imp.read_amass(p)
    assert "'120'" in str(e.value) and "np.str_" not in str(e.value)

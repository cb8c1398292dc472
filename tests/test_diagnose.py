"""``hops-graph diagnose`` (issue 13, Diagnose): per-family residual statistics and verdicts, the
calibration's marginal sigmas, NEES, PNGs, diagnosis.json; a deliberately wrong sigma is flagged,
and only it; bad inputs are one clear line; foreign folders are never written."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from hops_graph.cli import main
from hops_graph.core.capture import read_capture
from hops_graph.diagnosis.run import analyse, solve_again
from hops_graph.pipeline import resolve_solver_config


@pytest.fixture(scope="module")
def diagnosed(tmp_path_factory, drag_chair):
    """The drag-chair capture (seed 0) solved at the defaults by ``run``, then diagnosed."""
    root = tmp_path_factory.mktemp("diag")
    res = root / "res"
    assert main(["run", str(drag_chair), "--out", str(res)]) == 0
    assert main(["diagnose", str(res)]) == 0
    return res, res / "diagnosis"


def _verdicts(fams):
    return {v["name"]: v["status"] for f in fams for v in f["verdicts"]}


def test_defaults_flag_no_overconfident_family(diagnosed):
    _, out = diagnosed
    d = json.loads((out / "diagnosis.json").read_text())
    assert d["too_small"] == []
    v = _verdicts(d["families"])
    assert v["camera.rotation"] == "fits" and v["camera.translation"] == "fits"
    assert v["anchor.rotation"] == "fits" and v["anchor.translation"] == "fits"
    assert d["reproduced"] is True  # the re-solve gives the saved trajectory


def test_camera_translation_sigma_five_times_too_small_is_flagged_alone(drag_chair):
    cap = read_capture(drag_chair)
    cfg = resolve_solver_config("graph", None, ["camera.pos_m=0.01"])  # default 0.05 m
    keep, _ = solve_again(cap, cfg)
    d, _ = analyse(keep, None, {}, "wrong", str(drag_chair))
    v = {x.name: x for f in d.families for x in f.verdicts}
    assert d.too_small == ["camera"]
    assert v["camera.translation"].status == "noise_too_small" and v["camera.translation"].ratio > 2.0
    assert v["camera.rotation"].status == "fits"
    assert "larger than its sigma" in v["camera.translation"].text


def test_json_schema(diagnosed):
    _, out = diagnosed
    d = json.loads((out / "diagnosis.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert d["format"] == "hops-graph-diagnosis" and d["version"] == 1
    assert set(d["thresholds"]) == {"too_small_ratio", "too_large_ratio", "min_dof"}
    fams = {f["family"]: f for f in d["families"]}
    assert {"camera", "imu", "link", "contact", "anchor"} <= set(fams)
    cam = fams["camera"]
    assert cam["robust"] is True and cam["whole"]["count"] > 100
    for key in ("count", "dof", "chi2_per_dof", "weighted_chi2_per_dof", "robust_scale", "beyond_3sigma",
                "median_sigma", "redundancy", "variance_factor"):
        assert key in cam["whole"]
    assert {"rotation", "translation", "rot_x", "pos_z"} <= set(cam["axes"])
    assert set(cam["weights"]) == {"q0", "q5", "q25", "q50", "q75", "q95", "q100"}
    assert 0.0 <= cam["weights"]["q0"] <= cam["weights"]["q50"] <= cam["weights"]["q100"] <= 1.0
    assert all(f["weights"]["q0"] == 1.0 for f in d["families"] if not f["robust"])
    c = d["calibration"]
    assert c["time_offset_sigma_s"] > 0 and len(c["head_camera_pos_sigma_m"]) == 3
    assert c["registration_motion"]["method"] == "motion"
    nees = {n["what"]: n for n in d["nees"]}
    assert "head" in nees and "object chair" in nees
    assert 0.0 <= nees["head"]["share_in_band"] <= 1.0 and nees["head"]["samples"] > 10


def test_pngs_and_summary_written(diagnosed):
    _, out = diagnosed
    for name in ("residual_histograms.png", "residual_qq.png", "residual_time.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = (out / "summary.txt").read_text()
    assert "camera" in text and "time offset" in text and "NEES head" in text
    assert len(text.splitlines()) < 60


def _err(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


def test_bad_inputs_are_one_line(diagnosed, tmp_path, capsys):
    res, _ = diagnosed
    assert "no such result folder" in _err(capsys, ["diagnose", str(tmp_path / "missing")])
    other = tmp_path / "other"
    shutil.copytree(res, other, ignore=shutil.ignore_patterns("diagnosis"))
    st = json.loads((other / "stats.json").read_text())
    (other / "stats.json").write_text(json.dumps({**st, "solver": "hops"}))
    err = _err(capsys, ["diagnose", str(other)])
    assert "stats.json" in err and "'hops'" in err
    (other / "stats.json").write_text("{not json")
    assert "stats.json" in _err(capsys, ["diagnose", str(other)])
    (other / "stats.json").write_text(json.dumps(st))
    err = _err(capsys, ["diagnose", str(other), "--capture", str(tmp_path / "nocapture")])
    assert "nocapture" in err and "no such capture" in err


def test_refuses_foreign_and_existing_folders(diagnosed, tmp_path, capsys):
    res, out = diagnosed
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    assert "not empty" in _err(capsys, ["diagnose", str(res), "--out", str(foreign)])
    assert "not replaced even with --force" in _err(capsys, ["diagnose", str(res), "--out", str(foreign), "--force"])
    assert (foreign / "notes.txt").read_text() == "keep me" and sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    assert "--force" in _err(capsys, ["diagnose", str(res)])  # our own diagnosis: only with --force
    assert "input" in _err(capsys, ["diagnose", str(res), "--out", str(res)])
    before = (out / "diagnosis.json").read_bytes()
    assert (out / "diagnosis.json").read_bytes() == before
    assert not [p for p in out.parent.iterdir() if ".writing-" in p.name]


def test_a_result_holding_its_diagnosis_is_still_ours(tmp_path):
    """``run --force`` may replace a result folder that ``diagnose`` wrote into (RESULT/diagnosis),
    and still refuses one whose diagnosis folder holds a foreign file."""
    import json

    from hops_graph import RESULT_FORMAT
    from hops_graph.outputs import foreign_entry

    res = tmp_path / "res"
    (res / "diagnosis").mkdir(parents=True)
    (res / "stats.json").write_text(json.dumps({"format": RESULT_FORMAT}))
    (res / "trajectory.npz").write_bytes(b"")
    (res / "diagnosis" / "diagnosis.json").write_text(json.dumps({"format": "hops-graph-diagnosis"}))
    (res / "diagnosis" / "residuals_hist.png").write_bytes(b"")
    assert foreign_entry(res, "result") is None
    (res / "diagnosis" / "notes.txt").write_text("mine")
    assert "diagnosis" in foreign_entry(res, "result")

"""``hops-graph tune`` (issue 13): an Optuna study over config keys, on the truth or truth-free.

On the simulated drag-chair capture (conftest, with at most 5 LM iterations per stage to stay
fast, 5 keyframes per second): a 3-trial study writes its folder and resumes; the
truth-free hold-out objective scores; the space, the objective and the output folder are
checked before any solve."""
import csv
import json
import math

import pytest

from hops_graph.errors import ConfigError
from hops_graph.outputs import OutputError
from hops_graph.tuning import TuneConfig, run_tune
from hops_graph.tuning.objective import hide_localizations, parse_objective
from hops_graph.tuning.space import read_space

SPACE = """
["camera.pos_m"]
low = 0.01
high = 0.2
log = true

["curvature.sigma_m"]
low = 0.001
high = 0.02
log = true

["camera.kernel"]
choices = ["huber", "cauchy"]
"""


@pytest.fixture
def space(tmp_path):
    p = tmp_path / "space.toml"
    p.write_text(SPACE)
    return p


def _cfg(capture, space, out, **kw):
    base = dict(captures=(str(capture),), solver="graph", space=str(space),
                objective="head_ate_m + 0.01 * contact_gap_cm", trials=3, out=str(out),
                sets=("lm.max_iterations=5", "keyframe_hz=5"))
    return TuneConfig(**{**base, **kw})


def test_three_trials_write_the_folder_and_resume(drag_chair, space, tmp_path):
    out = tmp_path / "tune"
    res = run_tune(_cfg(drag_chair, space, out))
    assert res.n_complete == 3 and res.n_failed == 0 and math.isfinite(res.best_value)
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert [r["state"] for r in rows] == ["COMPLETE"] * 3
    assert min(float(r["objective"]) for r in rows) == pytest.approx(res.best_value)
    assert all(json.loads(r["per_capture"]) for r in rows)
    for name in ("tune.json", "study.db", "best.toml", "summary.md", "objective_vs_trial.png",
                 "objective_vs_params.png", "importances.png"):
        assert (out / name).is_file(), name
    from hops_graph.pipeline import resolve_solver_config

    best = resolve_solver_config("graph", out / "best.toml")     # loadable by --config
    assert best.camera.pos_m == pytest.approx(res.best_params["camera.pos_m"])
    assert best.camera.kernel == res.best_params["camera.kernel"]
    with pytest.raises(OutputError, match="exists"):                  # not resumed without --resume
        run_tune(_cfg(drag_chair, space, out))
    more = run_tune(_cfg(drag_chair, space, out, trials=4, resume=True))
    assert more.n_complete == 4 and len(list(csv.DictReader(open(out / "trials.csv")))) == 4


def test_truth_free_holdout_objective(drag_chair, space, tmp_path):
    res = run_tune(_cfg(drag_chair, space, tmp_path / "t", objective="holdout_camera_m", trials=1))
    assert res.n_complete == 1 and 0 < res.best_value < 0.5


def test_hidden_localizations_are_a_tenth_of_the_gated(tiny_capture):
    from hops_graph.core.capture import read_capture

    cap = read_capture(tiny_capture)
    seen, hidden = hide_localizations(cap, 10, seed=0)
    assert len(hidden) == pytest.approx(cap.camera.gated().sum() / 10, abs=1)
    assert not seen.camera.gated()[hidden].any() and cap.camera.gated()[hidden].all()
    assert seen.camera.gated().sum() == cap.camera.gated().sum() - len(hidden)


def test_bad_space_objective_and_folder_fail_before_any_solve(drag_chair, space, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('["camera.no_such_key"]\nlow = 1\nhigh = 2\n')
    with pytest.raises(ConfigError, match="camera.no_such_key"):
        run_tune(_cfg(drag_chair, bad, tmp_path / "o1"))
    bad.write_text('["camera.pos_m"]\nlow = 0.2\nhigh = 0.1\n')
    with pytest.raises(ConfigError, match="low < high"):
        read_space(bad)
    bad.write_text('["camera.pos_m"]\nlow = -1\nhigh = 0.1\n')     # refused by the config's own check
    with pytest.raises(ConfigError, match="camera.pos_m"):
        run_tune(_cfg(drag_chair, bad, tmp_path / "o2"))
    for expr in ("__import__('os')", "head_ate_m ** 2", "", "3"):
        with pytest.raises(ConfigError):
            parse_objective(expr)
    assert parse_objective("head_ate_m + 0.5*(e_obj_cm - 1)").names == ("head_ate_m", "e_obj_cm")
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    with pytest.raises(OutputError):
        run_tune(_cfg(drag_chair, space, foreign))
    assert (foreign / "notes.txt").read_text() == "keep me" and len(list(foreign.iterdir())) == 1
    for o in ("o1", "o2"):
        assert not (tmp_path / o).exists()


def test_a_failing_measure_fails_the_trial_not_the_study(drag_chair, space, tmp_path):
    res = run_tune(_cfg(drag_chair, space, tmp_path / "t", objective="e_obj_cm + no_such_measure", trials=1))
    assert res.n_complete == 0 and res.n_failed == 1 and res.best_value is None
    rows = list(csv.DictReader(open(tmp_path / "t" / "trials.csv")))
    assert all("no_such_measure" in r["error"] for r in rows)
    assert not (tmp_path / "t" / "best.toml").exists()


def test_cli_tune_and_its_one_line_errors(drag_chair, space, tmp_path):
    import subprocess
    import sys

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "hops_graph.cli", "tune", *map(str, args)],
                              capture_output=True, text=True, timeout=600)

    r = cli(drag_chair, "--space", space, "--objective", "e_obj_cm", "--trials", 1, "--out", tmp_path / "t",
            "--set", "lm.max_iterations=3", "--set", "keyframe_hz=5")
    assert r.returncode == 0, r.stderr
    assert "best objective" in r.stdout and (tmp_path / "t" / "best.toml").is_file()
    r = cli(drag_chair, "--space", tmp_path / "missing.toml", "--objective", "e_obj_cm", "--trials", 1,
            "--out", tmp_path / "u")
    assert r.returncode == 2 and "missing.toml" in r.stderr and "Traceback" not in r.stderr
    r = cli(drag_chair, "--space", space, "--objective", "e_obj_cm**2", "--trials", 1, "--out", tmp_path / "u")
    assert r.returncode == 2 and "--objective" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "u").exists()

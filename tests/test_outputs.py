"""Nothing lost: every writer refuses what it did not create, and replaces what it did atomically.

Each data-loss case plants a sentinel file that must survive. The kill race is simulated by
killing a child process (SIGKILL) at the rename point; SIGTERM by signalling a running CLI.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hops_graph import outputs
from hops_graph.cli import main
from hops_graph.outputs import OutputError, claim_output, recover, staged_dir

SENTINEL = "user notes: do not delete\n"


def _plant(folder: Path, name: str = "notes.txt") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    f = folder / name
    f.write_text(SENTINEL)
    return f


def _siblings(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if outputs._SIBLING.match(p.name))


@pytest.fixture(scope="module")
def solved(tmp_path_factory, _tiny_capture_master):
    """A copy of the tiny capture and one hps result of it (module scope: solved once)."""
    root = tmp_path_factory.mktemp("solved")
    cap = root / "tiny"
    shutil.copytree(_tiny_capture_master, cap)
    assert main(["run", str(cap), "--solver", "hps", "--out", str(root / "res")]) == 0
    return cap, root / "res"


# ----------------------------------------------------------------------------- run
def test_run_refuses_the_capture_itself_and_its_parent(solved, tmp_path, capsys):
    cap, _ = solved
    before = sorted(p.name for p in cap.rglob("*"))
    assert main(["run", str(cap), "--solver", "hps", "--out", str(cap)]) == 2
    assert main(["run", str(cap), "--solver", "hps", "--out", str(cap), "--force"]) == 2
    assert main(["run", str(cap), "--solver", "hps", "--out", str(cap.parent), "--force"]) == 2
    err = capsys.readouterr().err
    assert "is the input" in err and "contains the input" in err and "Traceback" not in err
    assert sorted(p.name for p in cap.rglob("*")) == before


@pytest.mark.parametrize("out", [".", "", "/", "~", "..", str(Path.home())])
def test_run_refuses_protected_places(solved, tmp_path, monkeypatch, capsys, out):
    cap, _ = solved
    work = tmp_path / "work"
    sentinel = _plant(work)
    monkeypatch.chdir(work)
    assert main(["run", str(cap), "--solver", "hps", "--out", out, "--force"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error:" in err
    assert sentinel.read_text() == SENTINEL and sorted(p.name for p in work.iterdir()) == ["notes.txt"]


def test_rerun_keeps_a_users_notes_in_an_old_result(solved, tmp_path, capsys):
    cap, res = solved
    out = tmp_path / "res"
    shutil.copytree(res, out)
    note = _plant(out)
    assert main(["run", str(cap), "--solver", "hps", "--out", str(out)]) == 2
    assert main(["run", str(cap), "--solver", "hps", "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert "notes.txt" in err and "not replaced even with --force" in err
    assert note.read_text() == SENTINEL


def test_rerun_replaces_our_own_result_only_with_force(solved, tmp_path, capsys):
    cap, res = solved
    out = tmp_path / "res"
    shutil.copytree(res, out)
    (out / "stats.json").write_text((out / "stats.json").read_text().replace('"hps"', '"old"'))
    assert main(["run", str(cap), "--solver", "hps", "--out", str(out)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert json.loads((out / "stats.json").read_text())["solver"] == "old"
    assert main(["run", str(cap), "--solver", "hps", "--out", str(out), "--force"]) == 0
    assert json.loads((out / "stats.json").read_text())["solver"] == "hps"
    assert _siblings(tmp_path) == []


def test_force_never_replaces_a_capture_or_a_foreign_folder(solved, tmp_path):
    cap, _ = solved
    other = tmp_path / "other-capture"
    shutil.copytree(cap, other)
    with pytest.raises(OutputError, match="no hops-graph stats.json"):
        claim_output(other, "result", force=True)
    foreign = tmp_path / "photos"
    _plant(foreign, "img.jpg")
    for kind in ("result", "capture", "export", "demo"):
        with pytest.raises(OutputError, match="not replaced even with --force"):
            claim_output(foreign, kind, force=True)
    assert (foreign / "img.jpg").read_text() == SENTINEL
    f = tmp_path / "a-file"
    f.write_text(SENTINEL)
    with pytest.raises(OutputError, match="not a folder"):
        claim_output(f, "result", force=True)
    link = tmp_path / "link"
    link.symlink_to(foreign)
    with pytest.raises(OutputError, match="symbolic link"):
        claim_output(link, "result", force=True)


def test_empty_folder_is_written(solved, tmp_path):
    cap, _ = solved
    out = tmp_path / "empty"
    out.mkdir()
    assert main(["run", str(cap), "--solver", "hps", "--out", str(out)]) == 0
    assert (out / "stats.json").is_file()


def test_library_default_is_no_overwrite(solved, tmp_path):
    from hops_graph.result import read_result, write_result

    _, res = solved
    r = read_result(res)
    out = write_result(r, tmp_path / "r")
    with pytest.raises(OutputError):
        write_result(r, out)
    write_result(r, out, overwrite=True)


# ----------------------------------------------------------------------------- simulate, evaluate, demo
def test_simulate_force_replaces_only_a_capture(tmp_path, capsys):
    foreign = tmp_path / "mine"
    note = _plant(foreign)
    assert main(["simulate", "--out", str(foreign), "-q", "--force"]) == 2
    assert note.read_text() == SENTINEL
    assert "not replaced even with --force" in capsys.readouterr().err


def test_evaluate_refuses_to_replace_metrics_without_force(solved, tmp_path, capsys):
    cap, res = solved
    out = tmp_path / "res"
    shutil.copytree(res, out)
    before = (out / "metrics.json").read_text()
    assert main(["evaluate", str(out), "--capture", str(cap)]) == 2
    assert "pass --force" in capsys.readouterr().err
    assert (out / "metrics.json").read_text() == before
    assert main(["evaluate", str(out), "--capture", str(cap), "--force"]) == 0
    notes = tmp_path / "notes.json"
    notes.write_text('{"mine": 1}')
    assert main(["evaluate", str(out), "--capture", str(cap), "--out", str(notes), "--force"]) == 2
    assert notes.read_text() == '{"mine": 1}'


def test_evaluate_against_the_wrong_capture_names_the_capture(solved, drag_chair, capsys):
    _, res = solved
    assert main(["evaluate", str(res), "--capture", str(drag_chair), "--out", "/dev/null/x"]) == 2
    err = capsys.readouterr().err
    assert "is not the capture this result was solved on" in err and "--capture" in err


def test_demo_checks_solver_names_first_and_refuses_a_foreign_folder(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--solvers", "hps,nope"]) == 2
    assert "nope" in capsys.readouterr().err and not out.exists()
    note = _plant(out)
    assert main(["demo", "--out", str(out), "--solvers", "hps", "--force"]) == 2
    assert note.read_text() == SENTINEL and sorted(p.name for p in out.iterdir()) == ["notes.txt"]


# ----------------------------------------------------------------------------- atomic replace
def test_failure_inside_a_staged_write_leaves_the_old_folder(tmp_path):
    dest = tmp_path / "out"
    _plant(dest, "old.txt")
    with pytest.raises(RuntimeError, match="disk full"):
        with staged_dir(dest) as tmp:
            (tmp / "new.txt").write_text("new")
            raise RuntimeError("disk full")
    assert sorted(p.name for p in dest.iterdir()) == ["old.txt"] and _siblings(tmp_path) == []


def test_failed_rename_puts_the_old_folder_back(tmp_path, monkeypatch):
    dest = tmp_path / "out"
    _plant(dest, "old.txt")

    def fail(old, tmp):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs, "_before_swap", fail)
    with pytest.raises(OSError):
        with staged_dir(dest) as tmp:
            (tmp / "new.txt").write_text("new")
    assert (dest / "old.txt").read_text() == SENTINEL and _siblings(tmp_path) == []


_KILL_CHILD = r"""
import os, signal, sys
from hops_graph import outputs
from hops_graph.result import read_result, write_result
phase = sys.argv[3]
if phase == "swap":
    outputs._before_swap = lambda old, tmp: os.kill(os.getpid(), signal.SIGKILL)
else:
    import hops_graph.result as r
    real = r.write_tum
    def killing(*a, **k):
        real(*a, **k)
        os.kill(os.getpid(), signal.SIGKILL)
    r.write_tum = killing
write_result(read_result(sys.argv[1]), sys.argv[2], overwrite=True)
"""


@pytest.mark.parametrize("phase", ["swap", "writing"])
def test_sigkill_at_the_rename_point_loses_nothing(solved, tmp_path, phase):
    """A writer killed between moving the old result aside and renaming the new one in (or
    while writing) leaves siblings; the next write to the same place restores or cleans them."""
    _, res = solved
    out = tmp_path / "res"
    shutil.copytree(res, out)
    marker = _plant(out.parent, "keep-beside.txt")
    (out / "stats.json").write_text((out / "stats.json").read_text().replace('"hps"', '"old"'))
    p = subprocess.run([sys.executable, "-c", _KILL_CHILD, str(res), str(out), phase],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == -signal.SIGKILL, p.stderr
    assert _siblings(tmp_path)  # what the kill left
    if phase == "swap":
        assert not out.exists()  # moved aside, the new one never renamed in
    recover(out)  # what the next write does first
    assert json.loads((out / "stats.json").read_text())["solver"] == "old"
    assert _siblings(tmp_path) == [] and marker.read_text() == SENTINEL
    # and the next run replaces it normally
    from hops_graph.result import read_result, write_result

    write_result(read_result(res), out, overwrite=True)
    assert json.loads((out / "stats.json").read_text())["solver"] == "hps"


def test_a_live_writers_siblings_are_left_alone(tmp_path):
    dest = tmp_path / "out"
    live = tmp_path / f".out.writing-{os.getpid()}-0123abcd"
    live.mkdir()
    recover(dest)
    assert live.exists()


def test_sigterm_is_a_clean_interrupt(drag_chair, tmp_path):
    """SIGTERM during a solve: exit 130, one line, no result and no temporary left."""
    out = tmp_path / "res"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "hops_graph.cli", "run", str(drag_chair),
                             "--solver", "hops", "--out", str(out)], stderr=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env)
    first = proc.stderr.readline()  # the first progress line: the solve has started
    assert proc.poll() is None, first
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    err = first + err
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    assert not out.exists() and _siblings(tmp_path) == []


# ----------------------------------------------------------------------------- permissions
def test_outputs_get_the_umasks_permissions(solved, tmp_path):
    cap, res = solved
    old = os.umask(0o022)
    try:
        assert main(["run", str(cap), "--solver", "hps", "--out", str(tmp_path / "r")]) == 0
        assert main(["export", str(tmp_path / "r"), "--to", "tum", "--out", str(tmp_path / "e")]) == 0
    finally:
        os.umask(old)
    for folder in (tmp_path / "r", tmp_path / "e"):
        assert folder.stat().st_mode & 0o777 == 0o755
        for f in folder.iterdir():
            assert f.stat().st_mode & 0o777 == 0o644, f


def test_export_finds_the_capture_of_a_bench_result(solved, tmp_path, capsys):
    """A bench folder holds its captures: export of a bench result needs no --capture."""
    cap, res = solved
    bench = tmp_path / "bench"
    shutil.copytree(cap, bench / "captures" / "tiny-s0")
    shutil.copytree(res, bench / "results" / "tiny-s0" / "hps")
    stats = json.loads((bench / "results" / "tiny-s0" / "hps" / "stats.json").read_text())
    stats["stats"].pop("capture_path", None)
    (bench / "results" / "tiny-s0" / "hps" / "stats.json").write_text(json.dumps(stats))
    assert main(["export", str(bench / "results" / "tiny-s0" / "hps"), "--to", "ply",
                 "--out", str(tmp_path / "ply")]) == 0
    assert any(p.name.startswith("object_") for p in (tmp_path / "ply").iterdir())


def test_export_that_writes_nothing_fails_with_the_reason(solved, tmp_path, capsys):
    _, res = solved
    out = tmp_path / "r"
    shutil.copytree(res, out)
    import numpy as np

    z = dict(np.load(out / "trajectory.npz"))
    for k in [k for k in z if k.startswith("object.")]:
        z[k] = np.full_like(z[k], np.nan)
    np.savez(out / "trajectory.npz", **z)
    assert main(["export", str(out), "--to", "ireplica", "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "Traceback" not in err
    assert not (tmp_path / "e").exists()

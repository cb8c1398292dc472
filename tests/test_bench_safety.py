"""The bench never loses a user's files, checks its request before any work, routes ``--set``
overrides to the solvers that know them, and reports failed runs (issue 10).

One bench folder of the ``tiny`` suite with a solver that always fails is made once (it simulates
the one short capture into its ``captures/`` cache, a few seconds) and copied for each test.
"""
from __future__ import annotations

import json
import logging
import os
import shutil
from pathlib import Path

import pytest

from builders import FAIL_MESSAGE, FAILING, failing_solver_registered
from hops_graph import solvers
from hops_graph.bench.manifest import BENCH_ENTRIES, FORMAT, MANIFEST, is_bench_folder, write_manifest
from hops_graph.bench.routing import has_key, route_sets
from hops_graph.bench.runner import RunRecord, run_bench
from hops_graph.bench.suite import SPEC_FILE, ensure_capture, suite
from hops_graph.errors import ConfigError, HopsError
from hops_graph.outputs import OutputError


@pytest.fixture(scope="module", autouse=True)
def failing_registered():
    with failing_solver_registered() as name:
        yield name


@pytest.fixture(scope="module")
def bench_master(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bench-master") / "bench"
    res = run_bench("tiny", out, solvers=(FAILING,), command="pytest bench master")
    assert [r.status for r in res.records] == ["failed"]
    return out


@pytest.fixture
def bench_folder(tmp_path, bench_master) -> Path:
    dest = tmp_path / "bench"
    shutil.copytree(bench_master, dest)
    return dest


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# ----------------------------------------------------------------------------- the manifest
def test_a_bench_folder_has_its_manifest_first_and_only_bench_entries(bench_master):
    doc = json.loads((bench_master / MANIFEST).read_text())
    assert doc["format"] == FORMAT and doc["version"] == 1 and doc["command"] == "pytest bench master"
    assert doc["created"] and "results.csv" in doc["entries"] and "captures" in doc["entries"]
    assert {p.name for p in bench_master.iterdir()} <= {"manifest.json", "results.csv", "results.json",
                                                         "summary.md", "captures"}
    assert is_bench_folder(bench_master)


def test_is_bench_folder_rejects_foreign_or_incomplete_folders(tmp_path):
    d = tmp_path / "d"
    assert not is_bench_folder(d)                        # missing
    d.mkdir()
    assert not is_bench_folder(d)                        # empty: no manifest
    (d / "results.csv").write_text("x")
    assert not is_bench_folder(d)                        # bench files without our manifest
    write_manifest(d, "test")
    assert is_bench_folder(d)
    (d / ".summary.md.writing-123-0123abcd").write_text("")  # a killed writer's sibling is ours
    assert is_bench_folder(d)
    (d / "notes.txt").write_text("my notes")
    assert not is_bench_folder(d)                        # a foreign file makes it foreign
    (d / "notes.txt").unlink()
    (d / "plots").symlink_to(tmp_path)
    assert not is_bench_folder(d)                        # a link out of the folder is not ours
    (d / "plots").unlink()
    for bad in ({"format": "something-else", "version": 1}, {"format": FORMAT, "version": 2},
                {"format": FORMAT, "version": True}, [FORMAT]):
        (d / MANIFEST).write_text(json.dumps(bad))
        assert not is_bench_folder(d), bad
    (d / MANIFEST).write_text("[" * 100_000)             # deep nesting: refused, no RecursionError
    assert not is_bench_folder(d)
    assert set(BENCH_ENTRIES) >= {"results.csv", "results.json", "summary.md", "plots", "drift", "captures",
                                  "scaling.md", "scaling.png", MANIFEST}


# ----------------------------------------------------------------------------- refusals keep the files
def test_foreign_folder_survives_force(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "sentinel.txt").write_text("keep me")
    (out / "summary.md").write_text("my own summary")
    before = _tree(out)
    for force in (False, True):
        with pytest.raises(OutputError, match="give a new folder"):
            run_bench("tiny", out, solvers=(FAILING,), force=force)
        assert _tree(out) == before                      # nothing written, nothing removed


def test_bench_folder_with_a_users_file_is_not_replaced(bench_folder):
    (bench_folder / "notes.txt").write_text("keep me")
    before = _tree(bench_folder)
    with pytest.raises(OutputError, match="not replaced even with --force"):
        run_bench("tiny", bench_folder, solvers=(FAILING,), force=True)
    assert _tree(bench_folder) == before


def test_existing_bench_folder_needs_force(bench_folder):
    before = _tree(bench_folder)
    with pytest.raises(OutputError, match="pass --force to replace it"):
        run_bench("tiny", bench_folder, solvers=(FAILING,))
    assert _tree(bench_folder) == before


def test_force_replaces_a_bench_folder_and_keeps_its_capture_cache(bench_folder, caplog):
    spec = suite("tiny")[0]
    cached = bench_folder / "captures" / spec.name
    stamp = (cached / SPEC_FILE).stat().st_mtime_ns
    (bench_folder / "captures" / "leftover").write_text("not a cached capture")
    (bench_folder / "results").mkdir()
    (bench_folder / "results" / "old-run").mkdir()
    old_manifest = json.loads((bench_folder / MANIFEST).read_text())
    with caplog.at_level(logging.INFO):
        res = run_bench("tiny", bench_folder, solvers=(FAILING,), force=True, command="pytest again")
    assert not any("simulating" in r.getMessage() for r in caplog.records)   # the cache was reused
    assert (cached / SPEC_FILE).stat().st_mtime_ns == stamp
    assert not (bench_folder / "captures" / "leftover").exists()
    assert not (bench_folder / "results" / "old-run").exists()
    doc = json.loads((bench_folder / MANIFEST).read_text())
    assert doc["command"] == "pytest again" and doc["created"] >= old_manifest["created"]
    assert res.summary_path.read_text().count(FAIL_MESSAGE) >= 1
    assert is_bench_folder(bench_folder)


@pytest.mark.parametrize("where", ["cwd", "home", "root", "empty"])
def test_protected_outputs_are_refused(tmp_path, monkeypatch, where):
    work = tmp_path / "work"
    work.mkdir()
    (work / "sentinel.txt").write_text("keep me")
    monkeypatch.chdir(work)
    monkeypatch.setenv("HOME", str(work))
    out = {"cwd": ".", "home": str(work), "root": "/", "empty": ""}[where]
    with pytest.raises(HopsError):
        run_bench("tiny", out, solvers=(FAILING,), force=True)
    assert (work / "sentinel.txt").read_text() == "keep me"
    assert sorted(p.name for p in work.iterdir()) == ["sentinel.txt"]


def test_output_containing_the_cache_is_refused(tmp_path, bench_master):
    parent = tmp_path / "parent"
    shutil.copytree(bench_master / "captures", parent / "cache")
    with pytest.raises(OutputError, match="contains the input"):
        run_bench("tiny", parent, solvers=(FAILING,), cache_dir=parent / "cache", force=True)
    assert (parent / "cache").is_dir() and not (parent / MANIFEST).exists()


def test_the_cache_never_replaces_a_foreign_folder(tmp_path):
    spec = suite("tiny")[0]
    cache = tmp_path / "cache"
    (cache / spec.name).mkdir(parents=True)
    (cache / spec.name / "sentinel.txt").write_text("keep me")
    with pytest.raises(OutputError, match=r"is not a bench capture \(it has no \.bench-spec\.json\)"):
        ensure_capture(spec, cache)
    assert (cache / spec.name / "sentinel.txt").read_text() == "keep me"


# ----------------------------------------------------------------------------- checks before any work
@pytest.mark.parametrize("kwargs, match", [
    (dict(solvers=("hps", "nope")), r"--solvers: unknown solver\(s\) 'nope' \(known: hops, hps"),
    (dict(solvers=()), "--solvers: no solver given"),
    (dict(solvers=("hps", "hps")), "given more than once"),
    (dict(suite_name="huge"), r"unknown benchmark suite 'huge' \(known: tiny, quick, standard, robustness\)"),
    (dict(jobs=0), "--jobs must be an integer >= 1"),
    (dict(sets=("camera.kernel=huber",), solvers=("hps", "hops")), "no selected solver"),
    (dict(sets=("graph.camera.nope=1",), solvers=("graph",)), "solver graph has no config key 'camera.nope'"),
    (dict(sets=("seed=abc",), solvers=("hps",)), "--set for solver hps: config key 'seed'"),
    (dict(sets=("seed",), solvers=("hps",)), "--set expects KEY=VALUE"),
])
def test_bad_requests_fail_before_any_work(tmp_path, kwargs, match):
    kw = dict(suite_name="tiny", out_dir=tmp_path / "out", solvers=("hps",))
    kw.update(kwargs)
    with pytest.raises(ConfigError, match=match):
        run_bench(kw.pop("suite_name"), kw.pop("out_dir"), **kw)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- --set routing
def test_has_key_walks_the_config_sections():
    cfg = solvers.get_solver("graph").default_config()
    assert has_key(cfg, "camera") and has_key(cfg, "seed")
    assert not has_key(cfg, "nope") and not has_key(cfg, "seed.x") and not has_key(cfg, "camera.nope")
    sub = next(f for f in ("kernel", "sigma_m") if has_key(cfg, f"camera.{f}"))
    assert has_key(cfg, f"camera.{sub}")


def test_set_routing_by_prefix_and_by_key(caplog):
    graph_cfg = solvers.get_solver("graph").default_config()
    hops_cfg = solvers.get_solver("hops").default_config()
    gkey = next(k for k in ("camera.kernel", "lm.max_iterations") if has_key(graph_cfg, k))
    assert not has_key(hops_cfg, "camera")
    gval = getattr(getattr(graph_cfg, gkey.split(".")[0]), gkey.split(".")[1])
    with caplog.at_level(logging.INFO):
        routed = route_sets(("hps", "graph", "graph-window"), [
            f"{gkey}={gval}",                       # unprefixed: the graph solvers only
            f"graph.{gkey}={gval}",                 # prefixed: graph only
            "seed=3",                               # a key every solver has
            "hops.seed=5",                          # hops is not selected: skipped
        ])
    assert routed["hps"] == ("seed=3",)
    assert routed["graph"] == (f"{gkey}={gval}", f"{gkey}={gval}", "seed=3")
    assert routed["graph-window"] == (f"{gkey}={gval}", "seed=3")
    text = "\n".join(r.getMessage() for r in caplog.records)
    assert "skipped for hps (no such key)" in text and "solver hops is not in --solvers" in text


def test_set_key_of_unselected_solvers_names_them():
    with pytest.raises(ConfigError, match=r"only .*graph.* know it, and they are not in --solvers"):
        route_sets(("hps", "hops"), ["camera=1"])


# ----------------------------------------------------------------------------- failures and progress
def test_failures_are_listed_logged_and_kept_in_the_report(bench_folder, caplog):
    with caplog.at_level(logging.INFO, logger="hops_graph.bench"):
        res = run_bench("tiny", bench_folder, solvers=("hps-vol", FAILING), force=True)
    assert [(r.solver, r.status) for r in res.failures()] == [(FAILING, "failed")]
    assert FAIL_MESSAGE in res.failures()[0].message
    lines = [r.getMessage() for r in caplog.records if r.getMessage().startswith("bench: ")]
    cap = suite("tiny")[0].name
    assert any(line.startswith(f"bench: 1/2 hps-vol on {cap}: ok in ") for line in lines), lines
    assert f"bench: 2/2 {FAILING} on {cap}: FAILED: SolverError: {FAIL_MESSAGE}" in lines
    summary = res.summary_path.read_text()
    assert f"`{FAILING}` failed: SolverError: {FAIL_MESSAGE}" in summary
    doc = json.loads(res.json_path.read_text())
    assert [r["message"] for r in doc["runs"] if r["status"] == "failed"] == [f"SolverError: {FAIL_MESSAGE}"]


def test_plot_phase_logs_one_line_per_capture(bench_folder, caplog):
    from hops_graph.bench.outputs import plot_bench

    res = run_bench("tiny", bench_folder, solvers=(FAILING,), force=True)
    with caplog.at_level(logging.INFO, logger="hops_graph.bench"):
        plot_bench(res)
    assert any(r.getMessage().startswith("bench: plots 1/1 ") for r in caplog.records)


def test_drift_failures_are_listed(tmp_path, monkeypatch):
    import numpy as np

    from hops_graph.bench import drift

    root = tmp_path / "real"
    (root / "aria_mps_sample").mkdir(parents=True)
    t = np.arange(0, 3.0, 0.01)
    with open(root / "aria_mps_sample" / "closed_loop_trajectory.csv", "w") as f:
        f.write("tracking_timestamp_us,tx_world_device,ty_world_device,tz_world_device\n")
        for ti in t:
            f.write(f"{int(ti * 1e6)},{np.cos(ti):.6f},{np.sin(ti):.6f},1.6\n")
    (root / "tum_fr2_desk").mkdir()
    (root / "tum_fr2_desk" / "fr2_desk_groundtruth.txt").write_bytes(os.urandom(300))

    def boom(p, c):
        raise ValueError("no good")

    monkeypatch.setitem(drift.BENDING_METHODS, "boom", boom)
    monkeypatch.setitem(drift.BENDING_METHODS, "identity", lambda p, c: p)
    rows = drift.run_drift_cases(tmp_path / "out", methods=["identity", "boom"], data_root=root)
    assert [(r["dataset"], r["method"], r["status"]) for r in rows] == [
        ("aria_mps_sample", "identity", "ok"), ("aria_mps_sample", "boom", "failed"),
        ("tum_fr2_desk", "identity", "failed"), ("tum_fr2_desk", "boom", "failed")]
    assert len(rows.failures()) == 3 and rows.failures()[0]["message"] == "ValueError: no good"
    assert "fr2_desk_groundtruth.txt" in rows.failures()[1]["message"]
    with pytest.raises(ConfigError, match="unknown bending method"):
        drift.run_drift_cases(tmp_path / "out2", methods=["nope"], data_root=root)


@pytest.mark.slow
def test_scaling_failure_is_listed_and_reruns_reuse_the_captures(tmp_path, caplog):
    """`bench scaling --frames 100 --solvers graph`: its only run fails (too short to register)."""
    from hops_graph.bench.scaling import run_scaling

    out = tmp_path / "scaling"
    with caplog.at_level(logging.INFO, logger="hops_graph.bench"):
        res = run_scaling(out, solvers=("hps",), frames=(100,), repeats=1)
    assert len(res) == 1 and len(res.failures()) == 1 and res.failures()[0]["message"]
    lines = [r.getMessage() for r in caplog.records]
    assert any(line.startswith("scaling: 1/1 hps at 100 frames: FAILED: ") for line in lines), lines
    assert "SolverError" in res.failures()[0]["message"] and "hops_graph.errors" not in res.failures()[0]["message"]
    assert "## Failures (1)" in (out / "scaling.md").read_text()
    assert is_bench_folder(out)
    with pytest.raises(OutputError, match="pass --force"):
        run_scaling(out, solvers=("hps",), frames=(100,), repeats=1)
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="hops_graph.bench"):
        run_scaling(out, solvers=(FAILING,), frames=(100,), repeats=1, force=True)
    assert any("reusing the cached long-walk" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("kwargs, match", [
    (dict(frames=(1,)), "--frames: 1 is too short"),
    (dict(frames=("abc",)), "--frames: 'abc' is not a whole number"),
    (dict(frames=(10**7,)), "longer than the simulator's limit"),
    (dict(repeats=0), "--repeats must be a whole number from 1"),
    (dict(solvers=("nope",)), r"unknown solver\(s\) 'nope'"),
])
def test_scaling_checks_its_request_first(tmp_path, kwargs, match):
    from hops_graph.bench.scaling import run_scaling

    kw = dict(solvers=("hps",), frames=(100,), repeats=1)
    kw.update(kwargs)
    with pytest.raises(ConfigError, match=match):
        run_scaling(tmp_path / "out", **kw)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- summary and plots
def _record(solver, capture, cv, moved):
    rec = RunRecord(solver=solver, capture=capture, status="ok",
                    measures={"head_ate_m": 0.1, "constraint_violation_mm": cv, "runtime_s": 1.0, "fps": 100.0})
    rec.object_motion = (0.5, 80.0) if moved else (0.0, 0.0)
    rec.frames, rec.runtime_s = 100, 1.0
    return rec


def test_summary_ranks_constraints_only_among_solvers_that_move_the_object(tmp_path):
    from hops_graph.bench.report import still_solvers, summary_markdown, write_report
    from hops_graph.bench.runner import BenchResult

    specs = suite("tiny")
    recs = [_record("hps", specs[0].name, 1e-12, False), _record("graph", specs[0].name, 0.02, True),
            _record("hops", specs[0].name, 0.5, True)]
    assert still_solvers(recs) == {"hps"}
    res = BenchResult("tiny", tmp_path, ("hps", "graph", "hops"), specs, recs, [],
                      meta={"wall_time_s": 1.0, "jobs": 1, "call": "test", "sets": []})
    write_report(res, command="test")
    text = res.summary_path.read_text()
    assert "| `hps` | 1 | 0 | **0.1** | 1.000e-12 |" in text      # listed, not bold
    assert "| `graph` | 1 | 0 | **0.1** | **0.02** |" in text      # best among the movers
    assert "**1.000e-12**" not in text
    assert "`hps` never moved the object" in text
    # nobody moves (a capture without interaction): everyone is ranked, no note
    recs2 = [_record("hps", specs[0].name, 0.3, False), _record("graph", specs[0].name, 0.02, False)]
    assert still_solvers(recs2) == frozenset()
    res2 = BenchResult("tiny", tmp_path, ("hps", "graph"), specs, recs2, [],
                       meta={"wall_time_s": 1.0, "jobs": 1, "call": "test", "sets": []})
    meta = {"machine": {"hostname": "h", "cores": 2, "platform": "p", "python": "3"},
            "versions": {"hops_graph": "0", "gtsam": "0", "numpy": "0"}, "date": "d", "command": "c",
            "call": "x", "jobs": 1, "wall_time_s": 1.0}
    assert "never moved" not in summary_markdown(res2, meta)


def test_solver_styles_tell_identical_lines_apart():
    from hops_graph.bench.plots import solver_styles

    st = solver_styles(["hps", "hps-vol", "hops", "graph", "graph-window"], 600)
    for key in ("color", "ls", "marker", "zorder", "markevery"):
        assert len({repr(s[key]) for s in st.values()}) == 5, key
    widths = [s["lw"] for s in st.values()]
    assert widths == sorted(widths, reverse=True) and widths[0] > widths[-1]   # widest drawn first


def test_scaling_ticks_are_plain_numbers(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hops_graph.bench.scaling import _plain_log_axis, plot_scaling

    fig, ax = plt.subplots()
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.plot([600, 1000, 4000], [0.6, 6.0, 60.0])
    _plain_log_axis(ax.xaxis, [600, 1000, 4000])
    _plain_log_axis(ax.yaxis)
    fig.canvas.draw()
    xl = [t.get_text() for t in ax.get_xticklabels()]
    yl = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    plt.close(fig)
    assert xl == ["600", "1000", "4000"]
    assert yl and all("10^" not in s and "times" not in s and "$" not in s for s in yl), yl
    rows = [dict(solver=s, frames=n, runtime_s=n * k, peak_rss_mb=300.0) for s, k in (("a", 1e-3), ("b", 2e-3))
            for n in (600, 1000)]
    assert plot_scaling(rows, tmp_path / "s.png").stat().st_size > 5000

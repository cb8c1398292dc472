"""The benchmark instrument: suites, the capture cache, the runner and its report files.

One run of the ``tiny`` suite (one short open-door capture, about 650 frames) with ``hps-vol``,
``hops`` and a solver that always raises is shared by the tests below; a second run reuses its
cached capture in a pool of two spawned workers.
"""
from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import pytest

from builders import FAIL_MESSAGE, FAILING, failing_solver_registered
from hops_graph.bench.report import COLUMNS
from hops_graph.bench.runner import run_bench
from hops_graph.bench.suite import SPEC_FILE, CaptureSpec, ensure_capture, suite, suite_with_skips
from hops_graph.errors import ConfigError


@pytest.fixture(scope="module")
def failing_registered():
    with failing_solver_registered() as name:
        yield name


@pytest.fixture(scope="module")
def tiny_bench(tmp_path_factory, failing_registered):
    out = tmp_path_factory.mktemp("bench-tiny")
    res = run_bench("tiny", out, solvers=("hps-vol", FAILING, "hops"), cache_dir=out / "cache",
                    command="pytest tests/test_bench.py")
    return out, res


def _csv_rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


# ----------------------------------------------------------------------------- suites
def test_suites_hold_the_documented_captures(tmp_path):
    assert len(suite("tiny")) == 1 and suite("tiny")[0].scenario == "open-door"
    assert {s.scenario for s in suite("quick")} == {"drag-chair", "push-table", "open-door"}
    from hops_graph.sim import SCENARIOS

    # an empty folder: both clips and both real head recordings (looked up beside it) skipped
    specs, skipped = suite_with_skips("standard", bvh_dir=tmp_path / "cmu")
    assert [(s.scenario, s.seed) for s in specs] == [(sc, k) for sc in SCENARIOS for k in (0, 1, 2)]
    assert len(skipped) == 4 and all("absent" in s for s in skipped)
    (tmp_path / "cmu").mkdir()
    (tmp_path / "cmu" / "81_07.bvh").write_text("HIERARCHY\n")
    specs, skipped = suite_with_skips("standard", bvh_dir=tmp_path / "cmu")
    assert specs[-1].motion_bvh == str(tmp_path / "cmu" / "81_07.bvh") and len(skipped) == 3
    assert len({s.name for s in suite("standard")}) == len(suite("standard"))
    with pytest.raises(ConfigError, match="unknown benchmark suite 'nope'"):
        suite("nope")


def test_unknown_solver_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="unknown solver"):
        run_bench("tiny", tmp_path, solvers=("no-such-solver",))


def test_capture_cache_reuses_and_resimulates(tiny_bench):
    out, res = tiny_bench
    spec = res.captures[0]
    folder = ensure_capture(spec, out / "cache")
    stamp = (folder / SPEC_FILE).stat().st_mtime_ns
    assert ensure_capture(spec, out / "cache") == folder
    assert (folder / SPEC_FILE).stat().st_mtime_ns == stamp  # reused, not simulated again
    other = out / "cache-copy"
    shutil.copytree(folder, other / spec.name)
    changed = CaptureSpec(spec.name, spec.scenario, spec.seed, None,
                          spec.sim_overrides + ("sensors.camera.outlier_rate=0.1",))
    assert changed.digest() != spec.digest()
    again = ensure_capture(changed, other)  # same name, other spec: simulated again
    assert json.loads((again / SPEC_FILE).read_text())["digest"] == changed.digest()


# ----------------------------------------------------------------------------- the run and its files
def test_report_files_exist(tiny_bench):
    out, res = tiny_bench
    for name in ("results.csv", "results.json", "summary.md"):
        assert (out / name).is_file(), name
    assert res.summary_path == out / "summary.md"
    for s in ("hps-vol", "hops"):
        assert (out / "results" / res.captures[0].name / s / "trajectory.npz").is_file()
        assert (out / "results" / res.captures[0].name / s / "metrics.json").is_file()


def test_every_csv_value_is_finite_or_explained(tiny_bench):
    out, _ = tiny_bench
    rows = _csv_rows(out / "results.csv")
    assert rows and list(rows[0]) == list(COLUMNS)
    for r in rows:
        if r["status"] == "ok":
            assert math.isfinite(float(r["value"])), r
        else:
            assert r["status"] in ("failed", "null") and r["value"] == "" and r["message"], r
    measures = {r["measure"] for r in rows if r["solver"] == "hops" and r["status"] == "ok"}
    assert {"head_ate_m", "root_ate_m", "mpjpe_cm", "e_obj_cm", "contact_gap_cm", "runtime_s", "frames",
            "fps", "objects.door.e_obj_cm", "objects.door.contact_gap_cm"} <= measures
    doc = json.loads((out / "results.json").read_text())
    assert len(doc["rows"]) == len(rows)
    assert all(r["value"] is None or math.isfinite(r["value"]) for r in doc["rows"])
    assert doc["meta"]["versions"]["gtsam"] and doc["meta"]["machine"]["cores"]


def test_failing_solver_is_recorded_and_the_others_run(tiny_bench):
    out, res = tiny_bench
    status = {r.solver: r.status for r in res.records}
    assert status == {"hps-vol": "ok", FAILING: "failed", "hops": "ok"}
    rows = [r for r in _csv_rows(out / "results.csv") if r["solver"] == FAILING]
    assert rows and all(r["status"] == "failed" and r["value"] == "" and FAIL_MESSAGE in r["message"]
                        for r in rows)
    # a failed run gets a row for every measure the other solvers report on that capture
    assert {r["measure"] for r in rows} == {r["measure"] for r in _csv_rows(out / "results.csv")
                                            if r["solver"] == "hops"}


def test_summary_names_machine_solvers_and_failures(tiny_bench):
    out, _ = tiny_bench
    text = (out / "summary.md").read_text()
    for s in ("hps-vol", "hops", FAILING):
        assert f"`{s}`" in text
    for key in ("cores", "gtsam", "numpy", "Date:", "Command: `pytest tests/test_bench.py`", "## Per capture",
                "## Worst over", FAIL_MESSAGE):
        assert key in text, key
    assert "**" in text  # best values marked
    assert "nan" not in text.lower().replace("nanmean", "")


@pytest.mark.slow
def test_process_pool_installs_the_registry(tiny_bench, failing_registered):
    out, res = tiny_bench
    pooled = run_bench("tiny", out / "pool", solvers=("hps-vol", FAILING), jobs=2, cache_dir=out / "cache")
    assert [(r.solver, r.status) for r in pooled.records] == [("hps-vol", "ok"), (FAILING, "failed")]
    assert FAIL_MESSAGE in pooled.records[1].message
    first = next(r for r in res.records if r.solver == "hps-vol")
    assert pooled.records[0].measures["root_ate_m"] == pytest.approx(first.measures["root_ate_m"], abs=1e-12)

"""The bench extras: per-capture plots, drift cases on real motion, solver scaling, the notebook."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

REAL = Path(__file__).resolve().parents[1].parent / "shared/data/real"
NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "compare_solvers.ipynb"


@pytest.fixture(scope="module")
def door_solved(tmp_path_factory):
    from hops_graph.core.capture import read_capture
    from hops_graph.pipeline import solve
    from hops_graph.sim import simulate_to_folder

    folder = tmp_path_factory.mktemp("door") / "capture"
    simulate_to_folder(folder, "open-door", 0)
    cap = read_capture(folder)
    return cap, solve(cap, "hps-vol")


@pytest.mark.slow
def test_plot_capture_writes_nonempty_pngs(door_solved, tmp_path):
    from hops_graph.bench.plots import plot_capture

    cap, res = door_solved
    paths = plot_capture(res, cap, tmp_path / "plots")
    names = {p.name for p in paths}
    assert names == {f"{cap.meta.name}_{w}.png" for w in ("paths", "position_error", "contact_gap", "object_angle")}
    for p in paths:
        assert p.exists() and p.stat().st_size > 5000
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # several solvers overlaid; every figure names the capture and its measure
    import matplotlib.figure

    titles = []
    orig = matplotlib.figure.Figure.savefig

    def spy(fig, *a, **k):
        titles.append(fig._suptitle.get_text() if fig._suptitle else "")
        return orig(fig, *a, **k)

    matplotlib.figure.Figure.savefig = spy
    try:
        two = plot_capture({"a": res, "b": res}, cap, tmp_path / "two", label="door-capture-s0")
    finally:
        matplotlib.figure.Figure.savefig = orig
    assert len(two) == 4
    assert len(titles) == 4 and all(t.startswith("door-capture-s0: ") for t in titles), titles
    for word in ("paths", "position error", "contact gap", "angle"):
        assert any(word in t for t in titles), (word, titles)


def test_object_angle_is_hinge_rotation():
    from hops_graph.bench.plots import _object_angle
    from hops_graph.core.geometry import make_pose, rot_z

    ang = np.deg2rad(np.linspace(0.0, 80.0, 9))
    T = make_pose(rot_z(ang), np.zeros((9, 3)))
    np.testing.assert_allclose(_object_angle(T, np.array([0.0, 0.0, 1.0])), np.rad2deg(ang), atol=1e-9)
    np.testing.assert_allclose(_object_angle(T, None), np.rad2deg(ang), atol=1e-9)


@pytest.mark.skipif(not (REAL / "tum_fr2_desk/fr2_desk_groundtruth.txt").exists(),
                    reason=f"real data absent: {REAL / 'tum_fr2_desk'}")
@pytest.mark.slow
def test_drift_cases_tum(tmp_path):
    from hops_graph.bench.drift import run_drift_cases

    rows = run_drift_cases(tmp_path, methods=["ftr-authors", "ftr-converged"], seed=0, datasets=["tum_fr2_desk"])
    assert [r["method"] for r in rows] == ["ftr-authors", "ftr-converged"]
    for r in rows:
        assert r["status"] == "ok", r["message"]
        assert math.isfinite(r["ate_drift_m"]) and math.isfinite(r["ate_bent_m"])
        assert r["n_frames"] > 5000 and r["n_control"] > 1000 and r["n_outliers_gated_in"] > 0
    conv = rows[1]
    assert conv["ate_drift_m"] > 0.2                    # the drift is real
    assert conv["ate_bent_m"] < 0.5 * conv["ate_drift_m"]
    with open(tmp_path / "drift.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == 2
    assert "ftr-converged" in (tmp_path / "drift.md").read_text()


def test_drift_cases_skip_absent_data(tmp_path):
    from hops_graph.bench.drift import run_drift_cases

    rows = run_drift_cases(tmp_path, seed=0, data_root=tmp_path / "nowhere")
    assert rows and all(r["status"] == "skipped" and "absent" in r["message"] for r in rows)
    assert (tmp_path / "drift.csv").exists()


def test_drift_registry_accepts_a_new_method(tmp_path, monkeypatch):
    from hops_graph.bench import drift

    monkeypatch.setitem(drift.BENDING_METHODS, "identity", lambda p, c: p)
    if not (REAL / "aria_mps_sample/closed_loop_trajectory.csv").exists():
        pytest.skip(f"real data absent: {REAL / 'aria_mps_sample'}")
    rows = drift.run_drift_cases(tmp_path, methods=["identity"], datasets=["aria_mps_sample"])
    assert rows[0]["status"] == "ok"
    assert rows[0]["ate_bent_m"] == pytest.approx(rows[0]["ate_drift_m"])


@pytest.mark.slow
def test_scaling_small(tmp_path):
    from hops_graph.bench.scaling import run_scaling

    rows = run_scaling(tmp_path, solvers=("hps-vol",), frames=(600, 1200), repeats=1)
    assert [(r["solver"], r["frames"]) for r in rows] == [("hps-vol", 600), ("hps-vol", 1200)]
    for r in rows:
        assert r["status"] == "ok", r["message"]
        for k in ("runtime_s", "peak_rss_mb", "fps"):
            assert math.isfinite(r[k]) and r[k] > 0
    for f in ("scaling.csv", "scaling.md", "scaling.png"):
        assert (tmp_path / f).stat().st_size > 0
    with open(tmp_path / "scaling.csv", newline="") as f:
        assert [int(r["frames"]) for r in csv.DictReader(f)] == [600, 1200]


def _run_notebook(bench: Path, tmp_path: Path, monkeypatch, timeout: int):
    """Execute the notebook on the bench folder ``bench``; assert no cell failed; return the
    notebook, its code cells' outputs and their HTML joined."""
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("HOPS_BENCH_DIR", str(bench))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    return nb, outputs, "".join(o.get("data", {}).get("text/html", "") for o in outputs)


def test_notebook_executes_on_fake_bench(tmp_path, monkeypatch):
    bench = tmp_path / "bench"
    bench.mkdir()
    with open(bench / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["solver", "capture", "measure", "value", "status", "message"])
        for s, scale in (("hps", 2.0), ("hops", 1.0)):
            for c in ("drag-chair-0", "open-door-0"):
                for m, v in (("head_ate_m", 0.1), ("e_obj_cm", 5.0), ("contact_gap_cm", 3.0), ("runtime_s", 1.5)):
                    w.writerow([s, c, m, v * scale, "ok", ""])
        w.writerow(["hops", "open-door-0", "objects.door.e_obj_cm", 4.0, "ok", ""])
        w.writerow(["hps", "open-door-0", "obj_end_rot_deg", "", "null", "no interaction"])
        w.writerow(["hops", "broken-0", "head_ate_m", "", "failed", "SolverError: boom"])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (bench / "results" / "open-door-0" / "hops").mkdir(parents=True)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(bench / "results" / "open-door-0" / "hops" / "plot.png")
    plt.close(fig)

    nb, outputs, html = _run_notebook(bench, tmp_path, monkeypatch, timeout=120)
    assert "<td>hps</td><td>2</td><td>0</td>" in html        # a "null" row is not a failure
    assert "<td>hops</td><td>3</td><td>1</td>" in html       # captures, failed
    assert "objects.door" not in html
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 2     # the bar chart and the plot
    import base64
    import io

    from PIL import Image

    bar = next(o for o in nb.cells[3].outputs if "image/png" in o.get("data", {}))
    w, h = Image.open(io.BytesIO(base64.b64decode(bar["data"]["image/png"]))).size
    assert w / h < 3, (w, h)                                           # a grid, not a 2304x306 strip


@pytest.mark.slow
def test_notebook_executes_on_the_quick_suite(tmp_path, monkeypatch):
    """The issue's check: the notebook runs on a real `hops-graph bench --suite quick` output."""
    from hops_graph.bench.outputs import plot_bench
    from hops_graph.bench.runner import run_bench

    res = run_bench("quick", tmp_path / "bench")
    assert not res.failures(), [r.message for r in res.failures()]
    plot_bench(res)
    _, outputs, html = _run_notebook(tmp_path / "bench", tmp_path, monkeypatch, timeout=300)
    for solver in ("hps", "hps-vol", "hops"):
        assert f"<td>{solver}</td><td>3</td><td>0</td>" in html
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 2


@pytest.mark.skipif(not (REAL / "aria_mps_sample/closed_loop_trajectory.csv").exists()
                    or not (REAL / "tum_fr2_desk/fr2_desk_groundtruth.txt").exists(),
                    reason=f"real data absent: {REAL}")
@pytest.mark.slow
def test_graph_corrects_drift_on_real_head_paths(tmp_path):
    """The graph's path solver on the real Aria and TUM head paths (seeded drift and camera):
    better than the authors' F_tr run to convergence, and under 3 cm."""
    from hops_graph.bench.drift import run_drift_cases

    rows = run_drift_cases(tmp_path, methods=["ftr-converged", "graph"], seed=0)
    by = {(r["dataset"], r["method"]): r for r in rows}
    for ds in ("aria_mps_sample", "tum_fr2_desk"):
        g, f = by[(ds, "graph")], by[(ds, "ftr-converged")]
        assert g["status"] == "ok", g["message"]
        assert g["ate_bent_m"] < f["ate_bent_m"] and g["ate_bent_m"] < 0.03, (ds, g["ate_bent_m"], f["ate_bent_m"])


def test_graph_path_on_a_drifted_circle():
    from hops_graph.graph.path import bend_path_graph

    rng = np.random.default_rng(0)
    t = np.arange(0, 40.0, 1 / 60.0)
    truth = np.column_stack([3 * np.cos(0.2 * t), 3 * np.sin(0.2 * t)])
    yaw = np.cumsum(rng.normal(scale=0.002, size=len(t)))
    d = np.diff(truth, axis=0, prepend=truth[:1])
    c, s = np.cos(yaw), np.sin(yaw)
    drifted = np.cumsum(np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]]), axis=0) + truth[0]
    ctrl = np.full_like(truth, np.nan)
    ctrl[::2] = truth[::2] + rng.normal(scale=0.03, size=truth[::2].shape)
    ctrl[10::50] += 2.0  # outliers
    out = bend_path_graph(drifted, ctrl)
    err0 = np.sqrt(((drifted - truth) ** 2).sum(1).mean())
    err = np.sqrt(((out - truth) ** 2).sum(1).mean())
    assert err0 > 0.2 and err < 0.03, (err0, err)

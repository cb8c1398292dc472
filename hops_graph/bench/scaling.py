"""Run time and peak memory of each solver against capture length.

:func:`run_scaling` simulates **one** ``long-walk`` capture (seed ``seed``) just longer than the
longest requested length (``ScenarioConfig(long_walk_duration_s=max(frames) / 60 s + 5 s)``,
at least 30 s), then cuts its first ``n`` body frames for each length ``n``
(:func:`slice_capture`: body, truth, camera frames and object localizations up to the last body
time, contact intervals that end before it), so the shorter captures are prefixes of the longer
ones and differ only in length. Each cut capture is written to ``out_dir/captures/`` and every
run reads it in a fresh child process (``python -c`` via :mod:`subprocess`), which reports:

- ``runtime_s``: wall time of ``solver.solve(capture, default config)`` (perf_counter), without
  interpreter start, imports, reading the capture or evaluation;
- ``peak_rss_mb``: the child's peak resident set size, read in the child at its end from
  ``VmHWM`` of ``/proc/self/status`` (whole process: interpreter, imports, the capture and the
  solve). Not ``ru_maxrss``: on Linux a forked child inherits the parent's high-water mark and
  keeps it across ``exec``, so every child reported the parent's 700 MB (the simulation of the
  long walk), and the parent's ``RUSAGE_CHILDREN`` is the maximum over *all* children so far.
  ``ru_maxrss`` of the child (``RUSAGE_SELF``) is only the fallback where ``/proc`` is absent;
- ``solve_rss_increase_mb``: that peak minus the peak before the solve started, i.e. what the
  solve added on top of the loaded capture (0 when the solve stays below the earlier peak).

Each point is the median over ``repeats`` runs. Writes ``scaling.csv`` (one row per solver and
length), ``scaling.md`` (table) and ``scaling.png`` (log-log run time against frames, one line
per solver).
"""
from __future__ import annotations

import csv
import json
import logging
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..capture import CameraStream, Capture, GroundTruth, ObjectLocalizations

log = logging.getLogger(__name__)

RATE_HZ = 60.0
CSV_FIELDS = ("solver", "frames", "duration_s", "repeats", "status", "runtime_s", "runtime_min_s",
              "runtime_max_s", "fps", "peak_rss_mb", "solve_rss_increase_mb", "message")

_CHILD = """
import json, resource, sys, time
from hops_graph.capture import read_capture
from hops_graph.solvers import get_solver

def peak_kb():
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

cap = read_capture(sys.argv[1])
solver = get_solver(sys.argv[2])
cfg = solver.default_config()
before = peak_kb()
t0 = time.perf_counter()
solver.solve(cap, cfg)
dt = time.perf_counter() - t0
peak = peak_kb()
sys.stdout.write("\\nSCALING " + json.dumps({"runtime_s": dt, "peak_rss_kb": peak, "before_rss_kb": before}) + "\\n")
"""


def slice_capture(cap: Capture, n: int) -> Capture:
    """The first ``n`` body frames of ``cap`` with everything that falls inside them."""
    if not 1 <= n <= cap.body.n_frames:
        raise ValueError(f"cannot cut {n} frames from a capture of {cap.body.n_frames}")
    t_end = float(cap.body.t[n - 1])
    cam = cap.camera
    keep = cam.t <= t_end
    camera = CameraStream(cam.t[keep], cam.T_world_camera[keep], cam.confidence[keep])
    objects = {}
    for name, o in cap.objects.items():
        lo = o.localizations
        k = lo.t <= t_end
        objects[name] = replace(o, localizations=ObjectLocalizations(lo.t[k], lo.T_world_object[k], lo.confidence[k]))
    contacts = [c for c in cap.contacts if c.end <= t_end]
    gt = None
    if cap.gt is not None:
        gt = GroundTruth(cap.gt.body.slice(0, n), {k: (tt[:n], T[:n]) for k, (tt, T) in cap.gt.objects.items()},
                         cap.gt.calib)
    meta = replace(cap.meta, name=f"{cap.meta.name}-{n}")
    return replace(cap, meta=meta, body=cap.body.slice(0, n), camera=camera, objects=objects,
                   contacts=contacts, gt=gt, path=None)


def make_captures(out_dir: Path, frames: tuple[int, ...], seed: int = 0) -> dict[int, Path]:
    """Simulate one long walk and write its prefixes of ``frames`` body frames; returns the folders."""
    from ..capture import write_capture
    from ..sim import SimConfig, simulate
    from ..sim.scenarios import ScenarioConfig

    n_max = max(frames)
    duration = max(30.0, n_max / RATE_HZ + 5.0)
    cfg = SimConfig(scenario=ScenarioConfig(long_walk_duration_s=duration, rate_hz=RATE_HZ))
    sim = simulate("long-walk", seed, cfg)
    cap = sim.capture
    if cap.body.n_frames < n_max:
        raise RuntimeError(f"long-walk of {duration:.0f} s gave {cap.body.n_frames} frames, fewer than {n_max}")
    out_dir.mkdir(parents=True, exist_ok=True)
    folders = {}
    for n in sorted(set(frames)):
        folders[n] = out_dir / f"long-walk-{n}"
        write_capture(slice_capture(cap, n), folders[n], overwrite=True)
    log.info("scaling: long-walk of %d frames cut to %s", cap.body.n_frames, sorted(folders))
    return folders


def _run_child(capture: Path, solver: str, timeout_s: float | None) -> dict:
    p = subprocess.run([sys.executable, "-c", _CHILD, str(capture), solver], capture_output=True, text=True,
                       timeout=timeout_s)
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("SCALING "):
            return json.loads(line[len("SCALING "):])
    tail = (p.stderr or "").strip().splitlines()[-1:] or [f"exit code {p.returncode}"]
    raise RuntimeError(f"child process failed: {tail[0]}")


def run_scaling(out_dir: str | Path, solvers: tuple[str, ...] = ("hps", "hps-vol", "hops", "graph", "graph-window"),
                frames: tuple[int, ...] = (1000, 4000, 16000, 54000), repeats: int = 3, seed: int = 0,
                timeout_s: float | None = None) -> list[dict]:
    """Measure every (solver, length); write ``scaling.csv``, ``scaling.md``, ``scaling.png``.

    ``frames``: capture lengths in body frames at 60 Hz; ``repeats``: runs per point (median);
    ``timeout_s``: per child run (None: no limit). A failing or timed-out point gets
    ``status="failed"`` and its message; the others still run. Returns the rows (keys :data:`CSV_FIELDS`).
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    folders = make_captures(out / "captures", tuple(frames), seed)
    rows = []
    for solver in solvers:
        for n in frames:
            row = {"solver": solver, "frames": int(n), "duration_s": n / RATE_HZ, "repeats": repeats, "message": ""}
            runs = []
            try:
                for i in range(repeats):
                    runs.append(_run_child(folders[n], solver, timeout_s))
                    log.info("scaling %s %d frames run %d/%d: %.2f s, peak %.0f MB", solver, n, i + 1, repeats,
                             runs[-1]["runtime_s"], runs[-1]["peak_rss_kb"] / 1024)
            except (RuntimeError, subprocess.TimeoutExpired) as e:
                log.warning("scaling %s %d frames failed: %s", solver, n, e)
                row.update(status="failed", message=str(e).splitlines()[0])
            if runs and "status" not in row:
                rt = np.array([r["runtime_s"] for r in runs])
                peak = np.array([r["peak_rss_kb"] for r in runs]) / 1024.0
                inc = np.array([max(0, r["peak_rss_kb"] - r["before_rss_kb"]) for r in runs]) / 1024.0
                med = float(np.median(rt))
                row.update(status="ok", runtime_s=med, runtime_min_s=float(rt.min()), runtime_max_s=float(rt.max()),
                           fps=n / med if med > 0 else None, peak_rss_mb=float(np.median(peak)),
                           solve_rss_increase_mb=float(np.median(inc)))
            rows.append({k: row.get(k) for k in CSV_FIELDS})
    _write(out, rows)
    return rows


def _fmt(v, nd=2) -> str:
    if v is None:
        return ""
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def _write(out: Path, rows: list[dict]) -> None:
    with open(out / "scaling.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in CSV_FIELDS})
    lines = ["# Solver run time and memory against capture length", "",
             "long-walk prefixes at 60 Hz; median of the repeats; run time of the solve alone; peak RSS of "
             "the child process (VmHWM), and what the solve added on top of the loaded capture.", "",
             "| solver | frames | duration (s) | repeats | status | run time (s) | min-max (s) | frames/s "
             "| peak RSS (MB) | solve +RSS (MB) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mm = "" if r["runtime_min_s"] is None else f"{r['runtime_min_s']:.2f}-{r['runtime_max_s']:.2f}"
        lines.append(f"| {r['solver']} | {r['frames']} | {_fmt(r['duration_s'], 1)} | {r['repeats']} | {r['status']} "
                     f"| {_fmt(r['runtime_s'])} | {mm} | {_fmt(r['fps'], 0)} | {_fmt(r['peak_rss_mb'], 0)} "
                     f"| {_fmt(r['solve_rss_increase_mb'], 0)} |" + (f" {r['message']}" if r["message"] else ""))
    (out / "scaling.md").write_text("\n".join(lines) + "\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    for solver in dict.fromkeys(r["solver"] for r in rows):
        pts = [(r["frames"], r["runtime_s"]) for r in rows
               if r["solver"] == solver and r["runtime_s"] is not None and math.isfinite(r["runtime_s"]) and r["runtime_s"] > 0]
        if pts:
            x, y = zip(*pts)
            ax.plot(x, y, "o-", label=solver)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("body frames (60 Hz)")
    ax.set_ylabel("run time (s)")
    ax.set_title("solver run time against capture length")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=100)
    plt.close(fig)

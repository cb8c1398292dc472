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
length), ``scaling.md`` (table) and ``scaling.png`` (log-log run time and peak memory against
frames, one line per solver, ticks at the measured lengths). Returns a :class:`ScalingResult`
(the rows, a list of dicts) whose :meth:`~ScalingResult.failures` lists the failed points, so that
the CLI exits nonzero after writing the report.

The output folder is claimed like the bench's (:func:`~.manifest.claim_bench_folder`: refused when
not empty unless ``force``, and with ``force`` only when it is a bench folder; its manifest is
written first). The cut captures carry a spec digest (:data:`~.suite.SPEC_FILE`), so a rerun with
``force`` and the same lengths and seed reuses them instead of simulating the long walk again.
Every measured point is one INFO line (``scaling: 3/8 graph at 4000 frames: ok in 1.84 s (median
of 3), peak 412 MB``).
"""
from __future__ import annotations

import csv
import json
import logging
import math
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..core.capture import CameraStream, Capture, GroundTruth, ObjectLocalizations
from ..errors import ConfigError

log = logging.getLogger(__name__)

RATE_HZ = 60.0
#: Seconds of long walk simulated beyond the longest length, and the shortest walk simulated.
MARGIN_S = 5.0
MIN_WALK_S = 30.0
#: Most runs per point (each run is a fresh child process).
MAX_REPEATS = 100
CSV_FIELDS = ("solver", "frames", "duration_s", "repeats", "status", "runtime_s", "runtime_min_s",
              "runtime_max_s", "fps", "peak_rss_mb", "solve_rss_increase_mb", "message")

_CHILD = """
import json, resource, sys, time
from hops_graph.core.capture import read_capture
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


def _walk_duration(n_max: int) -> float:
    return max(MIN_WALK_S, n_max / RATE_HZ + MARGIN_S)


def _capture_digest(n: int, duration: float, seed: int) -> str:
    import hashlib

    key = {"kind": "scaling-long-walk", "frames": int(n), "duration_s": duration, "seed": int(seed),
           "rate_hz": RATE_HZ}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def make_captures(out_dir: Path, frames: tuple[int, ...], seed: int = 0) -> dict[int, Path]:
    """Simulate one long walk and write its prefixes of ``frames`` body frames; returns the folders.

    Folders already holding the same spec digest (same length, walk duration and seed) are
    reused; when all are, nothing is simulated.
    """
    from ..core.capture import write_capture
    from ..outputs import OutputError
    from ..sim import SimConfig, simulate
    from ..sim.scenarios import ScenarioConfig
    from .suite import SPEC_FILE, _cached_digest

    n_max = max(frames)
    duration = _walk_duration(n_max)
    folders = {n: out_dir / f"long-walk-{n}" for n in sorted(set(frames))}
    digests = {n: _capture_digest(n, duration, seed) for n in folders}
    todo = [n for n, f in folders.items() if not ((f / "meta.json").exists() and _cached_digest(f) == digests[n])]
    if not todo:
        log.info("scaling: reusing the cached long-walk prefixes %s in %s", sorted(folders), out_dir)
        return folders
    for n in todo:
        f = folders[n]
        if f.is_symlink() or (f.exists() and not (f / SPEC_FILE).is_file()):
            raise OutputError(f"{f} exists and is not a scaling capture (it has no {SPEC_FILE}); "
                              "give a new --out folder")
    log.info("scaling: simulating a long walk of %.0f s (seed %d) for %s frames; this takes a while", duration,
             seed, ", ".join(str(n) for n in todo))
    cfg = SimConfig(scenario=ScenarioConfig(long_walk_duration_s=duration, rate_hz=RATE_HZ))
    sim = simulate("long-walk", seed, cfg)
    cap = sim.capture
    if cap.body.n_frames < n_max:
        raise RuntimeError(f"long-walk of {duration:.0f} s gave {cap.body.n_frames} frames, fewer than {n_max}")
    out_dir.mkdir(parents=True, exist_ok=True)
    for n in todo:
        write_capture(slice_capture(cap, n), folders[n], overwrite=True)
        (folders[n] / SPEC_FILE).write_text(json.dumps({"digest": digests[n], "spec": {
            "kind": "scaling-long-walk", "frames": n, "duration_s": duration, "seed": seed}}, indent=2))
    log.info("scaling: long-walk of %d frames cut to %s", cap.body.n_frames, sorted(todo))
    return folders


def _run_child(capture: Path, solver: str, timeout_s: float | None) -> dict:
    p = subprocess.run([sys.executable, "-c", _CHILD, str(capture), solver], capture_output=True, text=True,
                       timeout=timeout_s)
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("SCALING "):
            return json.loads(line[len("SCALING "):])
    tail = (p.stderr or "").strip().splitlines()[-1:] or [f"exit code {p.returncode}"]
    msg = re.sub(r"^hops_graph\.errors\.", "", tail[0].strip())  # the class name as the CLI prints it
    raise RuntimeError(f"child process failed: {msg}")


class ScalingResult(list):
    """The rows of :func:`run_scaling` (a list of dicts, keys :data:`CSV_FIELDS`), with the files written."""

    out_dir: Path | None = None
    csv_path: Path | None = None
    md_path: Path | None = None
    png_path: Path | None = None

    def failures(self) -> list[dict]:
        """The (solver, length) points that failed, each with its ``message``."""
        return [r for r in self if r.get("status") != "ok"]


def check_frames(frames) -> tuple[int, ...]:
    """The capture lengths as distinct ints in [2, the simulator's limit]; ConfigError otherwise."""
    from ..limits import MAX_SIM_DURATION_S

    if isinstance(frames, (int, str)):
        frames = [frames]
    out: list[int] = []
    for f in frames:
        try:
            n = int(str(f).strip()) if not isinstance(f, int) or isinstance(f, bool) else f
        except ValueError:
            raise ConfigError(f"--frames: {str(f)[:40]!r} is not a whole number of body frames") from None
        if isinstance(f, bool) or n < 2:
            raise ConfigError(f"--frames: {n} is too short, give at least 2 body frames")
        if _walk_duration(n) > MAX_SIM_DURATION_S:
            raise ConfigError(f"--frames: {n} frames need a {_walk_duration(n):g} s walk at {RATE_HZ:g} Hz, longer "
                              f"than the simulator's limit of {MAX_SIM_DURATION_S:g} s "
                              f"(at most {int((MAX_SIM_DURATION_S - MARGIN_S) * RATE_HZ)} frames)")
        if n not in out:
            out.append(n)
    if not out:
        raise ConfigError("--frames: no capture length given")
    return tuple(out)


def run_scaling(out_dir: str | Path, solvers: tuple[str, ...] = ("hps", "hps-vol", "hops", "graph", "graph-window"),
                frames: tuple[int, ...] = (1000, 4000, 16000, 54000), repeats: int = 3, seed: int = 0,
                timeout_s: float | None = None, *, force: bool = False,
                command: str | None = None) -> ScalingResult:
    """Measure every (solver, length); write ``scaling.csv``, ``scaling.md``, ``scaling.png``.

    ``frames``: capture lengths in body frames at 60 Hz; ``repeats``: runs per point (median);
    ``timeout_s``: per child run (None: no limit); ``force``: replace an existing bench folder
    ``out_dir``; ``command``: the command line recorded in the manifest. Unknown solvers, bad
    lengths or repeats are a :class:`ConfigError`, an ``out_dir`` it must not write an
    :class:`~hops_graph.outputs.OutputError`, both before any work. A failing or timed-out point
    gets ``status="failed"`` and its message; the others still run. Returns the rows (keys
    :data:`CSV_FIELDS`) as a :class:`ScalingResult`; its :meth:`~ScalingResult.failures` lists
    the failed points.
    """
    from .manifest import claim_bench_folder
    from .report import process_command
    from .runner import check_solvers

    solvers = check_solvers(solvers)
    frames = check_frames(frames)
    _check_runs(repeats, timeout_s, out_dir)
    out = claim_bench_folder(out_dir, force=force, command=command or process_command())
    folders = make_captures(out / "captures", frames, seed)
    rows = ScalingResult()
    total = len(solvers) * len(frames)
    for solver in solvers:
        for n in frames:
            row = _measure(folders[n], solver, n, repeats, timeout_s)
            head = f"scaling: {len(rows) + 1}/{total} {solver} at {n} frames"
            if row["status"] == "ok":
                log.info("%s: ok in %.2f s (median of %d), peak %.0f MB", head, row["runtime_s"], repeats,
                         row["peak_rss_mb"])
            else:
                log.warning("%s: FAILED: %s", head, row["message"])
            rows.append({k: row.get(k) for k in CSV_FIELDS})
    _write(out, rows, seed)
    rows.out_dir = out
    rows.csv_path, rows.md_path, rows.png_path = out / "scaling.csv", out / "scaling.md", out / "scaling.png"
    n_fail = len(rows.failures())
    (log.warning if n_fail else log.info)("scaling: %d points, %d failed; wrote %s", len(rows), n_fail, rows.md_path)
    return rows


def _check_runs(repeats, timeout_s, out_dir) -> None:
    """ConfigError for repeats outside [1, MAX_REPEATS], a timeout that is not positive, an empty ``--out``."""
    if isinstance(repeats, bool) or not isinstance(repeats, int) or not 1 <= repeats <= MAX_REPEATS:
        raise ConfigError(f"--repeats must be a whole number from 1 to {MAX_REPEATS}, got {repeats!r}")
    if timeout_s is not None and not (isinstance(timeout_s, (int, float)) and timeout_s > 0):
        raise ConfigError(f"scaling timeout must be a positive number of seconds, got {timeout_s!r}")
    if not str(out_dir).strip():
        raise ConfigError("--out is empty: give the folder to write")


def _measure(capture: Path, solver: str, n: int, repeats: int, timeout_s: float | None) -> dict:
    """One point: ``repeats`` child runs of ``solver`` on the ``n``-frame capture, as a row with the
    medians (``status="ok"``) or the first failure's message (``status="failed"``)."""
    row = {"solver": solver, "frames": int(n), "duration_s": n / RATE_HZ, "repeats": repeats, "message": ""}
    runs = []
    try:
        for i in range(repeats):
            runs.append(_run_child(capture, solver, timeout_s))
            log.debug("scaling %s %d frames run %d/%d: %.2f s, peak %.0f MB", solver, n, i + 1, repeats,
                      runs[-1]["runtime_s"], runs[-1]["peak_rss_kb"] / 1024)
    except (RuntimeError, subprocess.TimeoutExpired, OSError, ValueError) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        if isinstance(e, subprocess.TimeoutExpired):
            msg = f"timed out after {timeout_s:g} s"
        return {**row, "status": "failed", "message": msg}
    rt = np.array([r["runtime_s"] for r in runs])
    peak = np.array([r["peak_rss_kb"] for r in runs]) / 1024.0
    inc = np.array([max(0, r["peak_rss_kb"] - r["before_rss_kb"]) for r in runs]) / 1024.0
    med = float(np.median(rt))
    row.update(status="ok", runtime_s=med, runtime_min_s=float(rt.min()), runtime_max_s=float(rt.max()),
               fps=n / med if med > 0 else None, peak_rss_mb=float(np.median(peak)),
               solve_rss_increase_mb=float(np.median(inc)))
    return row


def _fmt(v, nd=2) -> str:
    if v is None:
        return ""
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def _write(out: Path, rows: list[dict], seed: int = 0) -> None:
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
    fails = [r for r in rows if r["status"] != "ok"]
    if fails:
        lines += ["", f"## Failures ({len(fails)})", ""]
        lines += [f"- `{r['solver']}` at {r['frames']} frames: {r['message']}" for r in fails]
    (out / "scaling.md").write_text("\n".join(lines) + "\n")
    plot_scaling(rows, out / "scaling.png", seed)


def _plain_log_axis(axis, ticks=None) -> None:
    """Log axis with plain labels (``1000``, ``0.5``), not ``10^3`` or ``6x10^0``."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter, NullLocator

    if ticks is not None:
        axis.set_ticks(list(ticks))
        axis.set_minor_locator(NullLocator())  # no minor ticks between the measured lengths
    else:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def plot_scaling(rows: list[dict], path: Path, seed: int = 0) -> Path:
    """Run time and peak RSS against frames (log-log, ticks at the measured lengths) into ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plots import solver_styles

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    frames = sorted({int(r["frames"]) for r in rows})
    names = list(dict.fromkeys(r["solver"] for r in rows))
    styles = solver_styles(names, 1)  # widest first, own dash and marker: equal lines stay visible
    plotted = False
    for solver in names:
        for ax, key in zip(axes, ("runtime_s", "peak_rss_mb")):
            pts = [(r["frames"], r[key]) for r in rows if r["solver"] == solver and r[key] is not None
                   and math.isfinite(r[key]) and r[key] > 0]
            if pts:
                x, y = zip(*pts)
                ax.plot(x, y, **styles[solver])
                plotted = True
    for ax, (what, unit) in zip(axes, (("run time of the solve", "s"), ("peak RSS of the process", "MB"))):
        ax.set_xscale("log")
        ax.set_yscale("log")
        if frames:
            _plain_log_axis(ax.xaxis, frames)
        _plain_log_axis(ax.yaxis)
        ax.set_xlabel("body frames (60 Hz)")
        ax.set_ylabel(f"{what} ({unit})")
        ax.set_title(f"long-walk prefixes (seed {seed}): {what}", fontsize=10)
        ax.grid(True, which="major", alpha=0.3)
        if plotted and ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    if not plotted:
        axes[0].text(0.5, 0.5, "no point succeeded", ha="center", va="center", transform=axes[0].transAxes)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

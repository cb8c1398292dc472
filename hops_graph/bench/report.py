"""The benchmark's files: ``results.csv``, ``results.json`` (long format) and ``summary.md``.

Long format: one row per solver x capture x measure, columns ``solver, capture, measure, value,
status, message``. ``status`` is ``ok`` (``value`` a finite number), ``null`` (the measure has no
value on this run, ``message`` says why, e.g. no object on a BVH capture) or ``failed`` (the run
failed: ``value`` empty, ``message`` the error; the run gets a row for every measure that the
other runs on the same capture report). No non-finite number is ever written.

``summary.md`` starts with the machine, the package versions, the date and the command, then per
solver the mean and the worst over the captures where it succeeded of every overall measure and
of the run time (best value of each column in bold; the number of failures beside it), the
failures with their messages, and one table per capture. The constraint-violation columns
(:data:`MOTION_RANKED`) are ranked only among the solvers that move the object: a solver that
keeps the object still (``hps``) satisfies every motion constraint trivially; a note under each
table names the solvers left out.
"""
from __future__ import annotations

import csv
import datetime as _dt
import io
import json
import logging
import math
import os
import platform
import shlex
import socket
import sys
from pathlib import Path
from typing import Callable

from .records import BenchResult, RunRecord

log = logging.getLogger(__name__)

COLUMNS = ("solver", "capture", "measure", "value", "status", "message")
#: Measures listed after the overall ones (run time last).
RUN_MEASURES = ("runtime_s", "frames", "fps")
#: Columns of the per-capture tables (every measure is in results.csv).
CAPTURE_COLUMNS = ("head_ate_m", "root_ate_m", "mpjpe_cm", "e_obj_cm", "obj_end_pos_cm", "obj_end_rot_deg",
                   "contact_gap_cm", "constraint_violation_mm", "jitter_ratio", "runtime_s")
#: Measures where higher is better, where 1 is best, and where no solver is better (properties of the truth).
HIGHER_BETTER = frozenset({"fps"})
ONE_BEST = frozenset({"jitter_ratio"})
NOT_RANKED = frozenset({"jitter_gt", "frames"})
#: Measure-name prefixes ranked only among the solvers that move an object (see the docstring).
MOTION_RANKED: tuple[str, ...] = ("constraint_violation",)


def _motion_ranked(measure: str) -> bool:
    return measure.startswith(MOTION_RANKED)


# ----------------------------------------------------------------------------- long rows
def _measure_order(records: list["RunRecord"]) -> list[str]:
    seen: dict[str, None] = {}
    for r in records:
        for k in r.measures:
            seen.setdefault(k, None)
    return list(seen)


def long_rows(result: "BenchResult") -> list[dict]:
    """The long-format rows of every run (see the module docstring); ``value`` a float or None."""
    ok_all = [r for r in result.records if r.ok]
    rows = []
    for rec in result.records:
        if rec.ok:
            for k, v in rec.measures.items():
                if v is not None and math.isfinite(v):
                    rows.append(dict(solver=rec.solver, capture=rec.capture, measure=k, value=float(v),
                                     status="ok", message=""))
                else:
                    rows.append(dict(solver=rec.solver, capture=rec.capture, measure=k, value=None,
                                     status="null", message=rec.reasons.get(k) or "no value"))
            continue
        names = (_measure_order([r for r in ok_all if r.capture == rec.capture])
                 or [k for k in _measure_order(ok_all) if not k.startswith("objects.")]
                 or list(RUN_MEASURES))
        for k in names:
            rows.append(dict(solver=rec.solver, capture=rec.capture, measure=k, value=None, status="failed",
                             message=rec.message or "failed"))
    return rows


# ----------------------------------------------------------------------------- machine and versions
def _version(dist: str, module: str) -> str:
    try:
        from importlib.metadata import version

        return version(dist)
    except Exception:
        try:
            mod = __import__(module)
            return str(getattr(mod, "__version__", "unknown"))
        except Exception:
            return "not installed"


def machine_info() -> dict:
    return {"hostname": socket.gethostname(), "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version()}


def package_versions() -> dict:
    return {"hops_graph": _version("hops-graph", "hops_graph"), "gtsam": _version("gtsam", "gtsam"),
            "numpy": _version("numpy", "numpy")}


def process_command() -> str:
    """This process's command line: a console script as typed, else the interpreter's own argv."""
    argv = list(sys.argv)
    if argv and argv[0] and argv[0] != "-c" and not argv[0].endswith(".py") and argv[0] != "-m":
        return shlex.join([Path(argv[0]).name] + argv[1:])
    orig = list(getattr(sys, "orig_argv", []) or [sys.executable] + argv)
    return shlex.join([Path(orig[0]).name] + orig[1:])


# ----------------------------------------------------------------------------- statistics
def _better(measure: str) -> Callable[[float], float] | None:
    """A key that is smaller for a better value of ``measure`` (None: not ranked)."""
    if measure in NOT_RANKED:
        return None
    if measure in HIGHER_BETTER:
        return lambda v: -v
    if measure in ONE_BEST:
        return lambda v: abs(math.log(v)) if v > 0 else math.inf
    return lambda v: v


def _worst(measure: str, values: list[float]) -> float:
    key = _better(measure) or (lambda v: v)
    return max(values, key=key)


def solver_stats(result: "BenchResult", measures: list[str]) -> dict[str, dict]:
    """Per solver: ``n_ok``, ``n_failed``, ``mean`` and ``worst`` {measure: value or None} over its ok runs."""
    out = {}
    for s in result.solvers:
        mine = [r for r in result.records if r.solver == s]
        ok = [r for r in mine if r.ok]
        mean, worst, count = {}, {}, {}
        for m in measures:
            vals = [r.measures[m] for r in ok if r.measures.get(m) is not None]
            count[m] = len(vals)
            mean[m] = sum(vals) / len(vals) if vals else None
            worst[m] = _worst(m, vals) if vals else None
        out[s] = {"n_ok": len(ok), "n_failed": len(mine) - len(ok), "mean": mean, "worst": worst, "n": count}
    return out


def _fmt(v: float | None) -> str:
    if v is None:
        return "-"
    if v == 0 or 1e-3 <= abs(v) < 1e5:
        return f"{v:.4g}" if abs(v) < 1000 else f"{v:.1f}"
    return f"{v:.3e}"


def _bold_best(measure: str, cells: dict[str, float | None], still: frozenset[str] = frozenset()) -> dict[str, str]:
    """Formatted cells, the best one(s) in bold (ties by their printed value). On a
    :data:`MOTION_RANKED` measure the solvers in ``still`` (objects never moved) are not ranked."""
    text = {k: _fmt(v) for k, v in cells.items()}
    key = _better(measure)
    vals = {k: v for k, v in cells.items() if v is not None and not (_motion_ranked(measure) and k in still)}
    if key is None or len(vals) < 2:
        return text
    best = min(key(v) for v in vals.values())
    best_text = {_fmt(v) for v in vals.values() if key(v) == best}
    return {k: (f"**{t}**" if (k in vals and t in best_text) else t) for k, t in text.items()}


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(r) + " |" for r in rows])


def still_solvers(records) -> frozenset[str]:
    """Solvers none of whose ok runs in ``records`` moved an object, when some other solver did."""
    by: dict[str, list] = {}
    for r in records:
        if r.ok:
            by.setdefault(r.solver, []).append(getattr(r, "moves_object", None))
    movers = {s for s, v in by.items() if any(v)}
    if not movers:
        return frozenset()
    return frozenset(s for s, v in by.items() if s not in movers and any(x is False for x in v))


def _still_note(still: frozenset[str], measures) -> list[str]:
    cols = [m for m in measures if _motion_ranked(m)]
    if not still or not cols:
        return []
    names = ", ".join(f"`{s}`" for s in sorted(still))
    return ["", f"Not ranked on {', '.join(f'`{c}`' for c in cols)}: {names} never moved the object, which "
                "satisfies the constraints trivially; the best of those columns is marked among the solvers "
                "that move it."]


def _solver_table(result, stats, measures, which: str) -> list[str]:
    still = still_solvers(result.records)
    cols = {m: _bold_best(m, {s: stats[s][which][m] for s in result.solvers}, still) for m in measures}
    rows = []
    for s in result.solvers:
        st = stats[s]
        rows.append([f"`{s}`", str(st["n_ok"]), str(st["n_failed"])] + [cols[m][s] for m in measures])
    return _table(["solver", "ok", "failed"] + measures, rows) + _still_note(still, measures)


def summary_markdown(result: "BenchResult", meta: dict) -> str:
    ok_all = [r for r in result.records if r.ok]
    overall = [k for k in _measure_order(ok_all) if not k.startswith("objects.") and k not in RUN_MEASURES]
    measures = overall + ["runtime_s", "fps"]
    stats = solver_stats(result, measures)
    m, v = meta["machine"], meta["versions"]
    caps = ", ".join(f"`{c.name}`" for c in result.captures) or "none"
    lines = [
        f"# Benchmark `{result.suite}`", "",
        f"- Machine: {m['hostname']}, {m['cores']} cores, {m['platform']}, Python {m['python']}",
        f"- Packages: hops_graph {v['hops_graph']}, gtsam {v['gtsam']}, numpy {v['numpy']}",
        f"- Date: {meta['date']}",
        f"- Command: `{meta['command']}`",
        f"- Call: `{meta['call']}`",
        f"- Solvers: {', '.join(f'`{s}`' for s in result.solvers)}; {meta['jobs']} job(s); "
        f"wall time {meta['wall_time_s']:.1f} s",
        f"- Captures ({len(result.captures)}): {caps}",
    ]
    if meta.get("sets"):
        lines.append(f"- Solver overrides: {', '.join(f'`{s}`' for s in meta['sets'])}")
        for s, pairs in (meta.get("routed_sets") or {}).items():
            lines.append(f"  - `{s}`: " + (", ".join(f"`{p}`" for p in pairs) if pairs else "none (defaults)"))
    for s in result.skipped:
        lines.append(f"- Skipped: {s}")
    lines += ["", "Units are in the measure names (`_m`, `_cm`, `_mm`, `_deg`; `jitter` m/s^3, "
              "`runtime_s` the solver's wall time, `fps` body frames per second of it). Lower is better "
              "except `fps` (higher) and `jitter_ratio` (1 is as smooth as the truth); `jitter_gt` is a "
              "property of the truth. Best value of each column in bold (constraint violations only among the "
              "solvers that move the object). Every number per run, per "
              "object measures included, is in `results.csv`.", ""]
    lines += ["## Mean over the captures where each solver succeeded", ""]
    lines += _solver_table(result, stats, measures, "mean")
    lines += ["", "## Worst over the captures where each solver succeeded", ""]
    lines += _solver_table(result, stats, measures, "worst")
    fails = result.failures()
    lines += ["", f"## Failures ({len(fails)})", ""]
    lines += [f"- `{r.solver}` on `{r.capture}`: {' '.join(r.message.split())}" for r in fails] or ["None."]
    lines += ["", "## Per capture", ""]
    cols = [c for c in CAPTURE_COLUMNS if c in measures]
    for spec in result.captures:
        recs = [r for r in result.records if r.capture == spec.name]
        frames = next((r.frames for r in recs if r.frames), None)
        src = f"BVH `{Path(spec.motion_bvh).name}`" if spec.motion_bvh else f"`{spec.scenario}`"
        lines += [f"### `{spec.name}` ({src}, seed {spec.seed}"
                  + (f", {frames} frames" if frames else "") + ")", ""]
        still = still_solvers(recs)
        cells = {c: _bold_best(c, {r.solver: (r.measures.get(c) if r.ok else None) for r in recs}, still)
                 for c in cols}
        rows = [[f"`{r.solver}`", r.status] + [cells[c][r.solver] for c in cols] for r in recs]
        lines += _table(["solver", "status"] + cols, rows) + _still_note(still, cols) + [""]
        for r in recs:
            if not r.ok:
                lines += [f"- `{r.solver}` failed: {' '.join(r.message.split())}"]
        if any(not r.ok for r in recs):
            lines += [""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- files
def write_report(result: "BenchResult", command: str | None = None) -> Path:
    """Write results.csv, results.json and summary.md into ``result.out_dir``; returns summary.md's path."""
    out = Path(result.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta = {"suite": result.suite, "machine": machine_info(), "versions": package_versions(),
            "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            "command": command or process_command(), "solvers": list(result.solvers),
            "captures": [c.name for c in result.captures], "skipped": list(result.skipped), **result.meta}
    from ..outputs import write_file_atomic

    rows = long_rows(result)
    csv_path = out / "results.csv"
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=COLUMNS)
    w.writeheader()
    for r in rows:
        w.writerow({**r, "value": "" if r["value"] is None else repr(r["value"])})
    write_file_atomic(csv_path, buf.getvalue())
    runs = [{"solver": r.solver, "capture": r.capture, "status": r.status, "message": r.message,
             "runtime_s": r.runtime_s if r.runtime_s is None or math.isfinite(r.runtime_s) else None,
             "frames": r.frames, "fps": r.fps, "result_dir": r.result_dir,
             "moves_object": r.moves_object} for r in result.records]
    json_path = out / "results.json"
    write_file_atomic(json_path, json.dumps({"meta": meta, "rows": rows, "runs": runs}, indent=1, allow_nan=False))
    summary_path = out / "summary.md"
    write_file_atomic(summary_path, summary_markdown(result, meta) + "\n")
    result.meta = meta
    result.csv_path, result.json_path, result.summary_path = csv_path, json_path, summary_path
    log.info("wrote %s, %s and %s", csv_path, json_path, summary_path)
    return summary_path

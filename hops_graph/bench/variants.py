"""The solvers on altered captures: camera outliers (``tools/bench_outliers.py``) and sensor
variants unlike the simulator's defaults (``tools/bench_robustness.py``).

Both tools are thin scripts over this module: each (capture, solver) task runs in a process pool
(:func:`run_tasks`), each row holds the measures of :attr:`SolveResult.metrics
<hops_graph.result.SolveResult.metrics>` and the run time, and the rows are written as JSON with
the machine's name and a markdown table beside it (:func:`write_outputs`).

Outliers: every capture of a suite is solved as it is and with a share of its localized camera
frames replaced by outliers that keep their confidence
(:func:`hops_graph.bench.corrupt.replace_with_outliers`); the rows hold the head ATE (m) and
e_obj (cm) of both and the ratio of the head ATEs. Robustness: each scenario is simulated at one
seed under each of :data:`VARIANTS` (``key=value`` simulator settings) and solved with every
solver at its default config; the rows hold :data:`ROBUSTNESS_MEASURES`.
"""
from __future__ import annotations

import json
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Callable, Iterable

#: Sensor variants of the robustness table: name -> simulator settings (``key=value``).
VARIANTS: dict[str, tuple[str, ...]] = {
    "default": (),
    "drift x4": ("sensors.imu.heading_rw_deg_per_sqrt_s=1.0", "sensors.imu.position_rw_m_per_sqrt_s=0.14"),
    "camera noise x2.7": ("sensors.camera.pos_sigma_m=0.08", "sensors.camera.rot_sigma_deg=2.0"),
    "camera 10 Hz, offset +-1 s": ("sensors.camera.rate_hz=10", "sensors.camera.time_offset_jitter_s=1.0"),
    "outliers 20 %": ("sensors.camera.outlier_rate=0.2",),
}
#: The measures of a robustness row (head ATE m, e_obj cm, contact gap cm).
ROBUSTNESS_MEASURES = ("head_ate_m", "e_obj_cm", "contact_gap_cm")


# ----------------------------------------------------------------------------- shared
def run_tasks(fn: Callable, tasks: list[tuple], jobs: int) -> list:
    """``fn(*task)`` for every task, in a pool of ``jobs`` processes, in the tasks' order."""
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        return list(pool.map(fn, *zip(*tasks)))


def timed_solve(cap, solver: str, measures: Iterable[str]) -> tuple[dict, float]:
    """Solve ``cap`` (with gt/) with ``solver``: the overall ``measures`` and the run time (s)."""
    from ..pipeline import solve

    t0 = time.perf_counter()
    m = solve(cap, solver).metrics
    return {k: m.measure(k) for k in measures}, time.perf_counter() - t0


def machine() -> dict:
    """The machine's name and the Python version, the head of every JSON written here."""
    return {"machine": platform.node(), "python": platform.python_version()}


def _ours(path: Path) -> bool:
    """A JSON file this module wrote: an object holding :func:`machine`'s keys."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(doc, dict) and {"machine", "python"} <= doc.keys()


def check_outputs(out: str | Path) -> Path:
    """Refuse ``out`` (a ``.json``) and the ``.md`` beside it unless they are new or ours: no
    directory, no link, no file another tool wrote. Call it before the work, so that a refusal
    costs nothing; :func:`write_outputs` calls it again."""
    from ..outputs import OutputError

    out = Path(out)
    if out.suffix != ".json":
        raise OutputError(f"--out {out}: give a .json path (the markdown table is written beside it)")
    for p in (out, out.with_suffix(".md")):
        if p.is_symlink() or p.is_dir():
            raise OutputError(f"--out {out}: {p} is a {'link' if p.is_symlink() else 'folder'}; give a new file")
    if out.exists() and not _ours(out):
        raise OutputError(f"--out {out}: exists and is not a benchmark JSON of ours; give a new file")
    if out.with_suffix(".md").exists() and not out.exists():
        raise OutputError(f"--out {out}: {out.with_suffix('.md')} exists without its JSON; give a new file")
    return out


def write_outputs(out: str | Path, doc: dict, lines: list[str]) -> Path:
    """``doc`` as JSON at ``out`` and ``lines`` as markdown beside it (``.md``), each written under a
    temporary name and renamed into place; refused as :func:`check_outputs` says."""
    from ..outputs import write_file_atomic

    out = check_outputs(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_file_atomic(out.with_suffix(".md"), "\n".join(lines) + "\n")
    write_file_atomic(out, json.dumps(doc, indent=2))
    return out


def tool_main(main) -> int:
    """Run a benchmark tool's ``main``: a refused output or bad input is one line and exit code 2."""
    import sys

    from ..errors import HopsError, one_line

    try:
        return main()
    except HopsError as e:
        print(f"{Path(sys.argv[0]).name}: {one_line(e)}", file=sys.stderr)
        return 2


# ----------------------------------------------------------------------------- outliers
def outlier_row(folder: str, name: str, solver: str, share: float, seed: int) -> dict:
    """One capture with ``solver``, clean and with ``share`` of its localizations outliers."""
    from ..core.capture import read_capture
    from .corrupt import replace_with_outliers

    cap = read_capture(folder)
    row = {"capture": name, "solver": solver}
    for tag, c in (("clean", cap), ("outliers", replace_with_outliers(cap, share, seed=seed))):
        m, runtime = timed_solve(c, solver, ("head_ate_m", "e_obj_cm"))
        row[f"head_ate_m_{tag}"] = m["head_ate_m"]
        row[f"e_obj_cm_{tag}"] = m["e_obj_cm"]
        row[f"runtime_s_{tag}"] = runtime
    row["head_ate_ratio"] = row["head_ate_m_outliers"] / row["head_ate_m_clean"]
    return row


def outlier_summary(rows: list[dict], solvers: Iterable[str]) -> dict:
    """Per solver: the mean head ATE clean and with outliers, their ratio, the worst ratio."""
    summary = {}
    for solver in solvers:
        mine = [r for r in rows if r["solver"] == solver]
        clean = sum(r["head_ate_m_clean"] for r in mine) / len(mine)
        bad = sum(r["head_ate_m_outliers"] for r in mine) / len(mine)
        summary[solver] = {"mean_head_ate_m_clean": clean, "mean_head_ate_m_outliers": bad,
                           "mean_ratio": bad / clean, "worst_ratio": max(r["head_ate_ratio"] for r in mine)}
    return summary


def outlier_table(rows: list[dict], summary: dict, suite: str, share: float, seed: int, out: str) -> list[str]:
    """The markdown table of the outlier rows, then each solver's means."""
    lines = [f"# Head ATE with {100 * share:.0f} % of the camera localizations replaced by outliers",
             "", f"Suite `{suite}`, outlier seed {seed}; command: "
             f"`python tools/bench_outliers.py --out {out} --suite {suite} --share {share}`", "",
             "| capture | solver | head ATE clean (m) | head ATE outliers (m) | ratio |", "|---|---|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['capture']} | {r['solver']} | {r['head_ate_m_clean']:.4f} | "
                     f"{r['head_ate_m_outliers']:.4f} | {r['head_ate_ratio']:.3f} |")
    for solver, s in summary.items():
        lines.append(f"| **mean** | {solver} | {s['mean_head_ate_m_clean']:.4f} | "
                     f"{s['mean_head_ate_m_outliers']:.4f} | {s['mean_ratio']:.3f} (worst {s['worst_ratio']:.3f}) |")
    return lines


# ----------------------------------------------------------------------------- robustness
def variant_folder(cache: str | Path, scenario: str, seed: int, variant: str) -> Path:
    """The cache folder of one (scenario, seed, variant) capture."""
    tag = variant.replace(" ", "_").replace("%", "pc").replace("+-", "pm")
    return Path(cache) / f"{scenario}-s{seed}-{tag}"


def robustness_rows(scenario: str, seed: int, variant: str, solvers: tuple[str, ...], cache: str) -> list[dict]:
    """Simulate (once, into ``cache``) ``scenario`` under ``variant`` and solve it with each solver."""
    from .. import config as cfgmod
    from ..core.capture import read_capture
    from ..sim import SimConfig, simulate_to_folder

    folder = variant_folder(cache, scenario, seed, variant)
    if not (folder / "meta.json").exists():
        simulate_to_folder(folder, scenario, seed, cfgmod.resolve(SimConfig(), None, list(VARIANTS[variant])),
                           overwrite=True)
    cap = read_capture(folder)
    rows = []
    for s in solvers:
        m, runtime = timed_solve(cap, s, ROBUSTNESS_MEASURES)
        rows.append({"scenario": scenario, "seed": seed, "variant": variant, "solver": s,
                     "runtime_s": runtime, **m})
    return rows


def robustness_table(rows: list[dict], scenarios: list[str], solvers: tuple[str, ...], seed: int,
                     out: str) -> list[str]:
    """The markdown table: one row per (scenario, variant), one cell per solver."""
    lines = ["# Solvers under sensors unlike the simulator's defaults", "",
             f"Seed {seed}; command: `python tools/bench_robustness.py --out {out}`; "
             "head ATE m / e_obj cm / contact gap cm; every solver at its default config.", "",
             "| scenario | variant | " + " | ".join(solvers) + " |", "|---|---|" + "---|" * len(solvers)]
    for sc in scenarios:
        for v in VARIANTS:
            cells = []
            for s in solvers:
                r = next(x for x in rows if x["scenario"] == sc and x["variant"] == v and x["solver"] == s)
                cells.append(" / ".join(f"{r[k]:.3f}" if k == "head_ate_m" else f"{r[k]:.2f}"
                                        for k in ROBUSTNESS_MEASURES))
            lines.append(f"| {sc} | {v} | " + " | ".join(cells) + " |")
    return lines

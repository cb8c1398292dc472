"""Run every solver of a benchmark on every capture of a suite, and write the report.

:func:`run_bench` checks its request first (solver names, suite name, ``jobs``, the ``--set``
overrides, the output folder), then simulates the suite's captures once
(:func:`~.suite.ensure_capture`), solves each with each solver through
:func:`hops_graph.pipeline.solve` (the solver interface, the same measures for every solver),
writes each result folder under ``out_dir/results/<capture>/<solver>/`` and then ``results.csv``,
``results.json`` and ``summary.md`` (:mod:`.report`). A solver that raises is recorded as failed
with its message and the run goes on; :meth:`BenchResult.failures` lists those runs, so that the
CLI exits nonzero after the report is written. With ``jobs > 1`` the (capture, solver) pairs run
in a pool of spawned processes; the solver registry of the calling process (plug-ins and test
solvers included) is installed in every worker.

Output folder: ``out_dir`` is claimed through :func:`hops_graph.outputs.claim_output` with the
bench's ownership test (:func:`~.manifest.is_bench_folder`): an existing non-empty folder is
refused unless ``force``; with ``force`` only a bench folder (its ``manifest.json`` and nothing the
bench does not write) is replaced, keeping its validated ``captures/`` cache
(:func:`~.manifest.claim_bench_folder`). The manifest is written before anything else.

Config overrides (``sets``, the CLI's ``--set KEY=VALUE``), routed by :func:`~.routing.route_sets`:
``SOLVER.KEY=VALUE`` (``graph.camera.kernel=huber``) applies to that solver only; ``KEY=VALUE``
applies to every selected solver whose config has ``KEY`` and is skipped, with one info line, for
the others; a key no selected solver knows, or a value a solver refuses, is a
:class:`~hops_graph.errors.ConfigError` before anything runs.

Progress: one log line per finished run (``bench: 3/15 graph on drag-chair-s0: ok in 4.2 s``, or
``...: FAILED: <message>`` as a warning), at INFO when stderr is not a terminal; on a terminal a
progress bar is shown instead and the ok lines go to DEBUG.
"""
from __future__ import annotations

import logging
import math
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Iterable

from ..errors import ConfigError
from ..evaluation.types import Metrics
from .records import BenchResult, RunRecord
from .report import process_command, write_report
from .suite import CaptureSpec, ensure_capture, suite_with_skips

log = logging.getLogger(__name__)

DEFAULT_SOLVERS: tuple[str, ...] = ("hps", "hps-vol", "hops", "graph", "graph-window")
#: Per-object measures recorded besides every overall measure.
OBJECT_MEASURES: tuple[str, ...] = ("e_obj_cm", "contact_gap_cm")
# ----------------------------------------------------------------------------- one run
def _finite(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _put(rec: RunRecord, key: str, value, reason: str | None) -> None:
    v = value if (isinstance(value, int) and not isinstance(value, bool)) else _finite(value)
    rec.measures[key] = v
    if v is None:
        if value is not None and not isinstance(value, bool) and isinstance(value, (int, float)):
            reason = f"non-finite value {value!r}"
        rec.reasons[key] = reason or "no value"


def _fill_measures(rec: RunRecord, metrics: Metrics) -> None:
    for k, v in (metrics.overall or {}).items():
        if v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)):
            _put(rec, k, v, metrics.reason(f"overall.{k}"))
    for name, o in (metrics.objects or {}).items():
        for k in OBJECT_MEASURES:
            if k in o:
                _put(rec, f"objects.{name}.{k}", o[k], metrics.reason(f"objects.{name}.{k}"))


def object_motion(objects: dict) -> tuple[float, float] | None:
    """Largest translation (m) and rotation (deg) of any object trajectory from its first pose."""
    import numpy as np

    best = None
    for T in (objects or {}).values():
        T = np.asarray(T, np.float64)
        if T.ndim != 3 or T.shape[1:] != (4, 4) or not len(T):
            continue
        d = float(np.nanmax(np.linalg.norm(T[:, :3, 3] - T[0, :3, 3], axis=1)))
        R = np.einsum("ji,njk->nik", T[0, :3, :3], T[:, :3, :3])
        c = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
        a = float(np.degrees(np.nanmax(np.arccos(c))))
        best = (d, a) if best is None else (max(best[0], d), max(best[1], a))
    if best is None or not all(math.isfinite(v) for v in best):
        return None
    return best


def _failure_message(e: BaseException) -> str:
    msg = str(e).strip() or "(no message)"
    return f"{type(e).__name__}: {msg}"


def solve_one(capture, capture_name: str, solver: str, sets: Iterable[str] = (),
              result_dir: str | Path | None = None) -> RunRecord:
    """Solve one capture (a :class:`~hops_graph.core.capture.Capture` or its folder) with ``solver``.

    Never raises for a fault of the solver, the capture or the config: any exception becomes a
    ``failed`` record with its message. Writes the result folder ``result_dir`` when given.
    """
    from ..core.capture import Capture, read_capture
    from ..pipeline import resolve_solver_config, solve

    rec = RunRecord(solver=solver, capture=capture_name, status="failed")
    t0 = time.perf_counter()
    try:
        cap = capture if isinstance(capture, Capture) else read_capture(capture)
        rec.frames = int(cap.body.n_frames)
        cfg = resolve_solver_config(solver, None, list(sets))
        res = solve(cap, solver, cfg)
        wall = _finite(res.stats.wall_time_s) or (time.perf_counter() - t0)
        if res.metrics is None:
            raise ConfigError(f"capture {capture_name} has no gt/: nothing to benchmark against")
        _fill_measures(rec, res.metrics)
        rec.object_motion = object_motion(res.objects)
        rec.runtime_s = wall
        rec.fps = rec.frames / wall if wall > 0 else None
        _put(rec, "runtime_s", rec.runtime_s, None)
        _put(rec, "frames", rec.frames, None)
        _put(rec, "fps", rec.fps, "the run time is zero")
        if result_dir is not None:
            from ..result import write_result

            rec.result_dir = str(write_result(res, result_dir))
        rec.status = "ok"
    except Exception as e:  # recorded, and the benchmark goes on
        log.debug("%s on %s failed", solver, capture_name, exc_info=True)
        rec.status, rec.message = "failed", _failure_message(e)
        rec.measures, rec.reasons = {}, {}
        rec.runtime_s = time.perf_counter() - t0
    return rec


# ----------------------------------------------------------------------------- process pool
_WORKER_CAPTURE: dict = {}


def _init_worker(registry: dict) -> None:
    """Install the parent's solver registry (a spawned process starts from the built-in one)."""
    from .. import solvers

    for name, (module, attr) in registry.items():
        solvers.register(name, module, attr)


def _solve_task(folder: str, capture_name: str, solver: str, sets: tuple[str, ...],
                result_dir: str) -> RunRecord:
    from ..core.capture import read_capture

    try:
        if _WORKER_CAPTURE.get("folder") != folder:  # keep the last capture read: pairs come in order
            _WORKER_CAPTURE.clear()
            _WORKER_CAPTURE.update(folder=folder, capture=read_capture(folder))
        cap = _WORKER_CAPTURE["capture"]
    except Exception as e:
        return RunRecord(solver=solver, capture=capture_name, status="failed",
                         message=f"reading capture {folder}: {_failure_message(e)}")
    return solve_one(cap, capture_name, solver, sets, result_dir)


def _registry() -> dict:
    from .. import solvers

    # the solver module keeps its registry private; a copy is what a spawned worker needs
    return dict(getattr(solvers, "_REGISTRY", {}))


# ----------------------------------------------------------------------------- progress
class _Progress:
    """One log line per finished run; a tqdm bar as well when stderr is a terminal.

    Without a terminal (a log file, CI, a pipe) every finished run is an INFO line; with the bar
    the ok lines go to DEBUG (the bar shows them) and failures stay warnings.
    """

    def __init__(self, total: int, label: str):
        self.total, self.done, self.bar = total, 0, None
        if _stderr_is_terminal():
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, desc=label, unit="run", leave=False)
            except ImportError:  # pragma: no cover - tqdm is a dependency
                self.bar = None

    def update(self, rec: RunRecord) -> None:
        self.done += 1
        head = f"bench: {self.done}/{self.total} {rec.solver} on {rec.capture}"
        if rec.ok:
            log.log(logging.DEBUG if self.bar is not None else logging.INFO, "%s: ok in %.1f s (%d frames)",
                    head, rec.runtime_s or 0.0, rec.frames or 0)
        else:
            log.warning("%s: FAILED: %s", head, " ".join(rec.message.split()))
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix_str(f"{rec.solver} on {rec.capture}: {rec.status}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _stderr_is_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced or closed stderr
        return False


def _capture_failed(spec: CaptureSpec, solvers: tuple[str, ...], e: BaseException) -> list[RunRecord]:
    msg = f"simulating capture {spec.name}: {_failure_message(e)}"
    log.warning("%s", msg)
    return [RunRecord(solver=s, capture=spec.name, status="failed", message=msg) for s in solvers]


def _run_serial(specs, solvers, cache, results_dir, sets, progress) -> list[RunRecord]:
    from ..core.capture import read_capture

    records = []
    for spec in specs:
        try:
            cap = read_capture(ensure_capture(spec, cache))
        except Exception as e:
            for rec in _capture_failed(spec, solvers, e):
                records.append(rec)
                progress.update(rec)
            continue
        for s in solvers:
            rec = solve_one(cap, spec.name, s, sets.get(s, ()), results_dir / spec.name / s)
            records.append(rec)
            progress.update(rec)
    return records


def _run_pool(specs, solvers, cache, results_dir, sets, progress, jobs) -> list[RunRecord]:
    import multiprocessing

    done: dict[tuple[str, str], RunRecord] = {}
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                             initargs=(_registry(),)) as pool:
        pending: dict[Future, tuple] = {pool.submit(ensure_capture, spec, cache): ("sim", spec) for spec in specs}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                kind, spec, *rest = pending.pop(fut)
                if kind == "sim":
                    try:
                        folder = fut.result()
                    except Exception as e:
                        for rec in _capture_failed(spec, solvers, e):
                            done[(rec.capture, rec.solver)] = rec
                            progress.update(rec)
                        continue
                    for s in solvers:
                        f = pool.submit(_solve_task, str(folder), spec.name, s, tuple(sets.get(s, ())),
                                        str(results_dir / spec.name / s))
                        pending[f] = ("solve", spec, s)
                else:
                    s = rest[0]
                    try:
                        rec = fut.result()
                    except Exception as e:  # the worker itself died (e.g. out of memory)
                        rec = RunRecord(solver=s, capture=spec.name, status="failed",
                                        message=f"worker process: {_failure_message(e)}")
                    done[(spec.name, s)] = rec
                    progress.update(rec)
    return [done[(spec.name, s)] for spec in specs for s in solvers]


# ----------------------------------------------------------------------------- checks
def check_solvers(solvers: Iterable[str], what: str = "--solvers") -> tuple[str, ...]:
    """The solver names as a tuple; :class:`ConfigError` for none, an unknown one or a repeat."""
    from ..solvers import solver_names

    if isinstance(solvers, str):
        solvers = [x.strip() for x in solvers.split(",") if x.strip()]
    solvers = tuple(solvers)
    known = solver_names()
    if not solvers:
        raise ConfigError(f"{what}: no solver given (known: {', '.join(known)})")
    unknown = [s for s in solvers if s not in known]
    if unknown:
        raise ConfigError(f"{what}: unknown solver(s) {', '.join(map(repr, unknown))} (known: {', '.join(known)})")
    twice = sorted({s for s in solvers if solvers.count(s) > 1})
    if twice:
        raise ConfigError(f"{what}: solver(s) {', '.join(map(repr, twice))} given more than once")
    return solvers


def _inputs(out: Path, *folders) -> list[Path]:
    """The existing input folders that ``out`` must not be nor contain (its own ``captures/``
    cache excluded; a cache folder still to be made holds nothing to lose)."""
    own = (out / "captures").resolve()
    return [Path(f) for f in folders if f is not None and Path(f).exists() and Path(f).resolve() != own]


def _bvh_input(suite_name: str, bvh_dir) -> Path | None:
    if suite_name != "standard":
        return None
    from .suite import default_bvh_dir

    return Path(bvh_dir) if bvh_dir is not None else default_bvh_dir()


# ----------------------------------------------------------------------------- entry point
def run_bench(suite_name: str, out_dir: str | Path, solvers: Iterable[str] = DEFAULT_SOLVERS, jobs: int = 1,
              cache_dir: str | Path | None = None, sets: Iterable[str] = (), *,
              command: str | None = None, bvh_dir: str | Path | None = None, force: bool = False) -> BenchResult:
    """Run ``solvers`` on every capture of suite ``suite_name``; write the report into ``out_dir``.

    ``jobs`` worker processes (1: in this process); ``cache_dir`` holds the simulated captures
    (default ``out_dir/captures``); ``sets`` are solver config overrides (``KEY=VALUE`` or
    ``SOLVER.KEY=VALUE``), routed to the solvers whose config has the key (module docstring);
    ``command`` the command line to record in the manifest and the summary (default: this
    process's ``sys.argv``); ``bvh_dir`` where the ``standard`` suite looks for its CMU clips;
    ``force`` replaces an existing bench folder ``out_dir`` (keeping its capture cache).

    Before any work, raises :class:`ConfigError` for an unknown suite or solver name, ``jobs < 1``
    or an override no selected solver takes, and :class:`hops_graph.outputs.OutputError` for an
    ``out_dir`` it must not write. Faults of single runs are recorded, not raised: the returned
    :class:`BenchResult` lists them in :meth:`~BenchResult.failures` and its ``summary_path``
    names ``summary.md``.
    """
    from .manifest import claim_bench_folder
    from .routing import route_sets

    solvers = check_solvers(solvers)
    sets = tuple(sets)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f"--jobs must be an integer >= 1, got {jobs!r}")
    specs, skipped = suite_with_skips(suite_name, bvh_dir)
    routed = route_sets(solvers, sets)
    out = Path(out_dir) if str(out_dir).strip() else None
    if out is None:
        raise ConfigError("--out is empty: give the folder to write")
    command = command or process_command()
    claim_bench_folder(out, force=force, command=command,
                       inputs=_inputs(out, cache_dir, _bvh_input(suite_name, bvh_dir)))
    cache = Path(cache_dir) if cache_dir is not None else out / "captures"
    results_dir = out / "results"
    log.info("bench %s: %d captures x %d solvers (%s), %d job(s), captures cached in %s", suite_name,
             len(specs), len(solvers), ", ".join(solvers), jobs, cache)
    t0 = time.perf_counter()
    progress = _Progress(len(specs) * len(solvers), f"bench {suite_name}")
    try:
        if jobs == 1:
            records = _run_serial(specs, solvers, cache, results_dir, routed, progress)
        else:
            records = _run_pool(specs, solvers, cache, results_dir, routed, progress, jobs)
    finally:
        progress.close()
    wall = time.perf_counter() - t0
    call = (f"run_bench({suite_name!r}, {str(out_dir)!r}, solvers={solvers!r}, jobs={jobs}, "
            f"cache_dir={None if cache_dir is None else str(cache_dir)!r}, sets={sets!r})")
    result = BenchResult(suite=suite_name, out_dir=out, solvers=solvers, captures=specs, records=records,
                         skipped=skipped, meta={"wall_time_s": wall, "jobs": jobs, "cache_dir": str(cache),
                                                "sets": list(sets), "routed_sets": {s: list(p) for s, p in routed.items()},
                                                "call": call})
    write_report(result, command=command)
    n_fail = len(result.failures())
    (log.warning if n_fail else log.info)("bench %s: %d runs, %d failed, %.1f s; summary in %s", suite_name,
                                          len(records), n_fail, wall, result.summary_path)
    return result

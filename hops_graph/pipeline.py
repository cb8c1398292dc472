"""Run a solver on a capture, evaluate it, write the result folder: the library side of ``run``.

Thin on purpose: read and validate the capture, resolve the solver's typed config (defaults, then
file, then ``key=value``), solve, evaluate against ``gt/`` when present, write atomically.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from . import config as cfgmod
from .core.capture import Capture, read_capture
from .evaluation.types import Metrics
from .result import SolveResult, read_result, write_result
from .solvers import get_solver

log = logging.getLogger(__name__)


def resolve_solver_config(solver_name: str, config_file: str | Path | None = None,
                          sets: list[str] | None = None) -> Any:
    """The solver's default config, overridden by ``config_file`` and ``sets``."""
    return cfgmod.resolve(get_solver(solver_name).default_config(), config_file, sets)


def solve(capture: Capture | str | Path, solver_name: str, config: Any = None,
          evaluate: bool = True) -> SolveResult:
    """Solve ``capture`` with the named solver: a new result holding the config, the wall time
    (``stats.wall_time_s``, unless the solver set it) and, when the capture has ``gt/``, the
    measures (``metrics``). The solver's own result is not changed."""
    cap = capture if isinstance(capture, Capture) else read_capture(capture)
    solver = get_solver(solver_name)
    cfg = config if config is not None else solver.default_config()
    t0 = time.perf_counter()
    res = solver.solve(cap, cfg)
    wall = time.perf_counter() - t0
    res = res.evolve(stats=res.stats.with_wall_time(wall), config=cfg)
    if evaluate and cap.gt is not None:
        from .evaluation.metrics import evaluate as evaluate_result

        res = res.evolve(metrics=Metrics.from_dict(evaluate_result(res, cap)))
    log.info("%s on %s: %.2f s", solver_name, cap.meta.name, wall)
    return res


def run_to_folder(capture: str | Path, solver_name: str, out: str | Path,
                  config_file: str | Path | None = None, sets: list[str] | None = None,
                  overwrite: bool = False) -> SolveResult:
    """``hops-graph run``: solve, evaluate, write the result folder ``out``.

    ``out`` is checked before anything is solved (:func:`hops_graph.outputs.claim_output`): an
    existing non-empty folder is replaced only with ``overwrite`` and only when it is a result
    folder of ours; the capture itself, a folder holding it, ``.``, ``~`` and ``/`` never.
    """
    from .outputs import claim_output

    inputs = [capture] if isinstance(capture, (str, Path)) else []
    if config_file is not None:
        inputs.append(config_file)
    claim_output(out, "result", force=overwrite, inputs=inputs)
    get_solver(solver_name)  # an unknown solver fails before the capture is read
    cfg = resolve_solver_config(solver_name, config_file, sets)
    res = solve(capture, solver_name, cfg)
    if isinstance(capture, (str, Path)):
        res = res.evolve(capture_path=Path(capture).resolve())  # for export (object models)
    write_result(res, out, overwrite=overwrite, inputs=inputs)
    return res


def check_same_capture(res: SolveResult, cap: Capture, capture_path: str | Path) -> None:
    """Refuse to evaluate ``res`` against a capture it was not solved on (names, frames, clock)."""
    from .errors import CaptureError

    n_res, n_cap = res.body.n_frames, cap.body.n_frames
    solved_on = res.capture_path
    where = f" ({solved_on})" if solved_on else ""
    if n_res != n_cap or (n_res and (abs(float(res.body.t[0]) - float(cap.body.t[0])) > 1e-6
                                     or abs(float(res.body.t[-1]) - float(cap.body.t[-1])) > 1e-6)):
        raise CaptureError(capture_path, f"is not the capture this result was solved on: the result "
                                         f"was solved on '{res.capture_name}'{where} with {n_res} body "
                                         f"frames, this capture '{cap.meta.name}' has {n_cap}; "
                                         "pass --capture with the right folder")
    if res.capture_name and cap.meta.name and res.capture_name != cap.meta.name:
        log.warning("the result was solved on a capture named '%s', evaluating against '%s' "
                    "(same frames)", res.capture_name, cap.meta.name)


def evaluate_folder(result: str | Path, capture: str | Path, out: str | Path | None = None,
                    overwrite: bool = False) -> Metrics:
    """``hops-graph evaluate``: recompute the measures of a result folder against a capture.

    Returns them as :class:`~hops_graph.evaluation.types.Metrics`. Writes ``out`` (default
    ``RESULT/metrics.json``) atomically; an existing file is replaced only with ``overwrite``, and
    only when it is a metrics file of ours.
    """
    from .errors import CaptureError
    from .evaluation.metrics import evaluate as evaluate_result
    from .outputs import OutputError, _json_file, write_file_atomic

    res = read_result(result)
    dest = Path(out) if out is not None else Path(result) / "metrics.json"
    if str(out or "x").strip() == "":
        raise OutputError("--out is empty: give the metrics file to write")
    if dest.is_dir() or dest.is_symlink():
        raise OutputError(f"--out {dest}: is a folder or a link; give the metrics JSON file to write")
    if dest.exists():
        prev = _json_file(dest)
        if not overwrite:
            raise OutputError(f"{dest}: exists; pass --force to replace it with the new measures")
        if not prev or "overall" not in prev:
            raise OutputError(f"{dest}: not replaced even with --force: it is not a hops-graph metrics file")
    cap = read_capture(capture)
    if cap.gt is None:
        raise CaptureError(Path(capture) / "gt", "the capture has no ground truth to evaluate against")
    check_same_capture(res, cap, capture)
    metrics = Metrics.from_dict(evaluate_result(res, cap))
    import json

    from .result import _jsonable

    write_file_atomic(dest, json.dumps(_jsonable(metrics.to_dict()), indent=2))
    return metrics

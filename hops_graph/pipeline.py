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
from .capture import Capture, read_capture
from .result import SolveResult, read_result, write_json, write_result
from .solvers import get_solver

log = logging.getLogger(__name__)


def resolve_solver_config(solver_name: str, config_file: str | Path | None = None,
                          sets: list[str] | None = None) -> Any:
    """The solver's default config, overridden by ``config_file`` and ``sets``."""
    return cfgmod.resolve(get_solver(solver_name).default_config(), config_file, sets)


def solve(capture: Capture | str | Path, solver_name: str, config: Any = None,
          evaluate: bool = True) -> SolveResult:
    """Solve ``capture`` with the named solver; fill ``metrics`` when the capture has ``gt/``."""
    cap = capture if isinstance(capture, Capture) else read_capture(capture)
    solver = get_solver(solver_name)
    cfg = config if config is not None else solver.default_config()
    t0 = time.perf_counter()
    res = solver.solve(cap, cfg)
    wall = time.perf_counter() - t0
    res.stats.setdefault("wall_time_s", wall)
    res.config = cfg
    if evaluate and cap.gt is not None:
        from .metrics import evaluate as evaluate_result

        res.metrics = evaluate_result(res, cap)
    log.info("%s on %s: %.2f s", solver_name, cap.meta.name, wall)
    return res


def run_to_folder(capture: str | Path, solver_name: str, out: str | Path,
                  config_file: str | Path | None = None, sets: list[str] | None = None) -> SolveResult:
    """``hops-graph run``: solve, evaluate, write the result folder ``out``."""
    cfg = resolve_solver_config(solver_name, config_file, sets)
    res = solve(capture, solver_name, cfg)
    if isinstance(capture, (str, Path)):
        res.stats["capture_path"] = str(Path(capture).resolve())  # for export (object models)
    write_result(res, out)
    return res


def evaluate_folder(result: str | Path, capture: str | Path) -> dict:
    """``hops-graph evaluate``: recompute ``metrics.json`` of a result folder against a capture."""
    from .metrics import evaluate as evaluate_result

    res = read_result(result)
    cap = read_capture(capture)
    if cap.gt is None:
        from .errors import CaptureError

        raise CaptureError(Path(capture) / "gt", "the capture has no ground truth to evaluate against")
    metrics = evaluate_result(res, cap)
    write_json(Path(result) / "metrics.json", metrics)
    return metrics

"""The files of a tune folder (:mod:`.study`): trials.csv, best.toml, summary.md and the plots."""
from __future__ import annotations

import csv
import io
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .space import Param, to_sets

log = logging.getLogger(__name__)


@dataclass
class TuneResult:
    """What a run leaves: the best trial's ``best_value``, ``best_params`` and the ``out`` folder,
    ``n_complete`` / ``n_failed`` trials in the study."""

    best_value: float | None
    best_params: dict = field(default_factory=dict)
    out: Path | None = None
    n_complete: int = 0
    n_failed: int = 0


def _rows(study, params: tuple[Param, ...]) -> tuple[list[str], list[list]]:
    head = ["trial", "state", "objective", *[p.name for p in params], "per_capture", "error"]
    rows = []
    for t in study.trials:
        rows.append([t.number, t.state.name, "" if t.value is None else repr(float(t.value)),
                     *[t.params.get(p.name, "") for p in params],
                     json.dumps(t.user_attrs.get("per_capture", {}), sort_keys=True), t.user_attrs.get("error", "")])
    return head, rows


def trials_csv(study, params: tuple[Param, ...]) -> str:
    """Every trial as CSV: number, state, objective, parameters, per-capture values, error."""
    head, rows = _rows(study, params)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    w.writerows(rows)
    return buf.getvalue()


def importances(study) -> dict[str, float]:
    """Optuna's parameter importances (fANOVA) over the complete trials; {} when there are too
    few trials or too little variation to tell."""
    import optuna

    try:
        return {k: float(v) for k, v in optuna.importance.get_param_importances(study).items()}
    except (ValueError, RuntimeError) as e:
        log.info("tune: no parameter importances (%s)", e)
        return {}


def _plots(study, params: tuple[Param, ...], out: Path, imp: dict[str, float]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..outputs import write_file_atomic

    done = [t for t in study.trials if t.value is not None]
    written = []

    def save(fig, name):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        plt.close(fig)
        write_file_atomic(out / name, buf.getvalue())
        written.append(name)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    x = [t.number for t in done]
    y = [t.value for t in done]
    ax.plot(x, y, "o", ms=4, label="trial")
    ax.plot(x, np.minimum.accumulate(y) if y else [], "-", label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective")
    ax.legend()
    save(fig, "objective_vs_trial.png")
    fig, axes = plt.subplots(1, len(params), figsize=(3.2 * len(params), 3), squeeze=False)
    for ax, p in zip(axes[0], params):
        ax.plot([t.params.get(p.name) for t in done], y, "o", ms=4)
        ax.set_xlabel(p.name)
        if p.log:
            ax.set_xscale("log")
    axes[0][0].set_ylabel("objective")
    fig.tight_layout()
    save(fig, "objective_vs_params.png")
    fig, ax = plt.subplots(figsize=(6, 0.5 + 0.4 * max(len(imp), 1)))
    ax.barh(list(imp) or ["(too few trials)"], list(imp.values()) or [0.0])
    ax.set_xlabel("importance (fANOVA)")
    fig.tight_layout()
    save(fig, "importances.png")
    return written


def write_outputs(study, params: tuple[Param, ...], cfg, out: Path):
    """Write the tune folder's files from ``study`` and return the :class:`~.study.TuneResult`."""
    import optuna

    from ..config import dump_toml
    from ..outputs import write_file_atomic
    from ..pipeline import resolve_solver_config

    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    failed = [t for t in study.trials if t.state == optuna.trial.TrialState.FAIL]
    write_file_atomic(out / "trials.csv", trials_csv(study, params))
    imp = importances(study) if len(complete) >= 2 else {}
    best = study.best_trial if complete else None
    lines = [f"# Tuning {cfg.solver}: {cfg.objective}", "",
             f"{len(complete)} complete and {len(failed)} failed trials over {len(cfg.captures)} capture(s).", ""]
    if best is not None:
        sets = list(cfg.sets) + to_sets(best.params)
        write_file_atomic(out / "best.toml", dump_toml(resolve_solver_config(cfg.solver, cfg.config_file, sets)))
        lines += [f"Best: trial {best.number}, objective {best.value:.6g}.", "", "| key | value | importance |",
                  "|---|---|---:|"]
        lines += [f"| `{p.name}` | {best.params[p.name]!r} | {imp.get(p.name, float('nan')):.2f} |" for p in params]
    else:
        lines += ["No trial completed: see the errors in trials.csv."]
    write_file_atomic(out / "summary.md", "\n".join(lines) + "\n")
    _plots(study, params, out, imp)
    return TuneResult(None if best is None else float(best.value), {} if best is None else dict(best.params), out,
                      len(complete), len(failed))

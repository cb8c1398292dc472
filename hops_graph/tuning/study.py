"""``hops-graph tune``: an Optuna study over any config keys of one solver (issue 13).

Each trial proposes values for the keys of the search space (:mod:`.space`, TPE sampler,
seeded), solves every capture with them (on top of ``--config`` and ``--set``) and scores the
objective (:mod:`.objective`), the mean over the captures. A trial whose solve or measure fails
is recorded as failed with its message and the study goes on.

The study lives in SQLite (default ``OUT/study.db``, or ``--storage``), so it resumes where it
stopped (``--resume``: the trials already in the study count toward ``--trials``) and
``optuna-dashboard sqlite:///OUT/study.db`` opens it. ``OUT`` is a tune folder: a ``tune.json``
marker, ``trials.csv`` (every trial: number, state, objective, parameters, per-capture values or
the error), ``best.toml`` (the solver's whole config at the best trial, loadable by
``--config``), ``summary.md`` and three plots (objective against trial, against each parameter,
parameter importances). Each file is written atomically; a folder that is not a tune folder is
refused.
"""
from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError, HopsError
from .objective import HOLDOUT, Objective, hide_localizations, holdout_camera_error, parse_objective
from .report import TuneResult, write_outputs
from .space import Param, read_space, to_sets, validate_space

log = logging.getLogger(__name__)

MARKER = "tune.json"


@dataclass(frozen=True)
class TuneConfig:
    """One tuning run: ``captures`` (folders), ``solver``, ``space`` (TOML path), ``objective``
    (expression), ``trials`` (total in the study), ``out`` (the tune folder), ``storage`` (an
    Optuna storage URL, default ``sqlite:///OUT/study.db``), ``study_name``, ``seed`` (the
    sampler's and the hold-out's), ``holdout_every`` (one gated localization in this many is
    hidden for ``holdout_camera_m``), ``config_file`` / ``sets`` (the base config), ``resume``
    (continue the study of an existing tune folder)."""

    captures: tuple[str, ...]
    solver: str
    space: str
    objective: str
    trials: int
    out: str
    storage: str | None = None
    study_name: str = "hops-graph-tune"
    seed: int = 0
    holdout_every: int = 10
    config_file: str | None = None
    sets: tuple[str, ...] = ()
    resume: bool = False


def _is_tune_folder(p: Path) -> bool:
    try:
        return json.loads((p / MARKER).read_text()).get("kind") == "hops-graph-tune"
    except (OSError, ValueError, AttributeError):
        return False


def prepare_out(cfg: TuneConfig) -> Path:
    """The tune folder, created (new or empty) or reopened (``resume`` and ours); refuses
    anything else (:mod:`hops_graph.outputs`)."""
    from ..outputs import OutputError, claim_output, write_file_atomic

    out = Path(cfg.out)
    if cfg.resume and out.is_dir() and not out.is_symlink() and _is_tune_folder(out):
        return out
    if cfg.resume and out.exists():
        raise OutputError(f"--out {out}: --resume needs a tune folder written by hops-graph tune ({MARKER})")
    claim_output(out, "tune", force=False, inputs=cfg.captures, ours=_is_tune_folder)
    out.mkdir(parents=True, exist_ok=True)
    write_file_atomic(out / MARKER, json.dumps({"kind": "hops-graph-tune", "solver": cfg.solver,
                                                "objective": cfg.objective}, indent=1) + "\n")
    return out


def _load(cfg: TuneConfig, objective: Objective) -> list[tuple[str, object, object, np.ndarray | None]]:
    """Per capture: its name, the capture the solver sees (localizations hidden when the
    objective needs it), the full capture and the hidden indices."""
    from ..core.capture import read_capture

    out = []
    for i, path in enumerate(cfg.captures):
        cap = read_capture(path)
        if objective.needs_holdout:
            seen, hidden = hide_localizations(cap, cfg.holdout_every, cfg.seed + i)
        else:
            seen, hidden = cap, None
        out.append((cap.meta.name or Path(path).name, seen, cap, hidden))
    return out


def _score(cfg: TuneConfig, objective: Objective, loaded, sets: list[str]) -> tuple[float, dict]:
    """The objective over the captures at the config ``sets`` and the per-capture values."""
    from ..pipeline import resolve_solver_config, solve

    solver_cfg = resolve_solver_config(cfg.solver, cfg.config_file, list(cfg.sets) + sets)
    per = {}
    for name, seen, full, hidden in loaded:
        res = solve(seen, cfg.solver, solver_cfg, evaluate=full.gt is not None)
        m = dict(res.metrics.overall) if res.metrics is not None else {}
        if hidden is not None:
            m[HOLDOUT] = holdout_camera_error(res, full, hidden)
        per[name] = objective.value(m)
    return float(np.mean(list(per.values()))), per


def run_tune(cfg: TuneConfig) -> TuneResult:
    """Run (or resume) the study of ``cfg`` and write the tune folder (module docstring)."""
    import optuna

    from ..pipeline import resolve_solver_config

    if not 1 <= cfg.trials <= 100000:
        raise ConfigError(f"--trials must be 1 to 100000, got {cfg.trials}")
    if not cfg.captures:
        raise ConfigError("tune needs at least one capture")
    if not 1 <= cfg.holdout_every <= 1000:
        raise ConfigError(f"--holdout-every must be 1 to 1000, got {cfg.holdout_every}")
    objective = parse_objective(cfg.objective)
    params: tuple[Param, ...] = read_space(cfg.space)
    validate_space(params, resolve_solver_config(cfg.solver, cfg.config_file, list(cfg.sets)), cfg.space)
    loaded = _load(cfg, objective)
    out = prepare_out(cfg)
    storage = cfg.storage or f"sqlite:///{(out / 'study.db').resolve()}"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name=cfg.study_name, storage=storage, direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=cfg.seed), load_if_exists=True)

    def trial_fn(trial) -> float:
        values = {p.name: p.suggest(trial) for p in params}
        try:
            value, per = _score(cfg, objective, loaded, to_sets(values))
        except HopsError as e:
            trial.set_user_attr("error", " ".join(str(e).split())[:500])
            log.warning("tune: trial %d failed: %s", trial.number, e)
            raise
        trial.set_user_attr("per_capture", per)
        log.info("tune: trial %d: %.6g %s", trial.number, value, values)
        return value

    left = cfg.trials - len([t for t in study.trials if t.state.is_finished()])
    if left > 0:
        study.optimize(trial_fn, n_trials=left, catch=(HopsError,))
    return write_outputs(study, params, cfg, out)

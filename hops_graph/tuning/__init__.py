"""``hops-graph tune`` (issue 13): Optuna studies over any config keys of a solver, with
objectives on the truth or truth-free (held-out camera localizations).

- :mod:`.space`: the search space file (TOML, one table per config key);
- :mod:`.objective`: the objective expression and the held-out camera error;
- :mod:`.study`: the study (TPE, SQLite storage, resumable) and the tune folder;
- :mod:`.report`: trials.csv, best.toml, summary.md and the plots.

Above the solvers and ``pipeline`` (it runs them), beside ``bench``.
"""
from .study import TuneConfig, TuneResult, run_tune

__all__ = ["TuneConfig", "TuneResult", "run_tune"]

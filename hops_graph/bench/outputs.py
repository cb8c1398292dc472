"""The per-capture plots of a finished benchmark (one figure set per capture, every solver overlaid)."""
from __future__ import annotations

import logging
from pathlib import Path

from ..core.capture import read_capture
from ..result import read_result
from .runner import BenchResult
from .suite import ensure_capture

log = logging.getLogger(__name__)


def plot_bench(result: BenchResult, cache_dir: str | Path | None = None) -> list[Path]:
    """PNG plots for every capture of ``result`` into ``out_dir/plots/<capture>/``; a capture
    whose plots fail is logged and skipped (the numbers are already written)."""
    from .plots import plot_capture

    cache = Path(cache_dir) if cache_dir is not None else result.out_dir / "captures"
    written: list[Path] = []
    n = len(result.captures)
    log.info("bench: plotting %d capture(s) into %s", n, result.out_dir / "plots")
    for i, spec in enumerate(result.captures, 1):
        ok = [r for r in result.records if r.capture == spec.name and r.ok and r.result_dir]
        if not ok:
            log.info("bench: plots %d/%d %s: skipped, no solver succeeded on it", i, n, spec.name)
            continue
        try:
            cap = read_capture(ensure_capture(spec, cache))
            results = {r.solver: read_result(r.result_dir) for r in ok}
            files = plot_capture(results, cap, result.out_dir / "plots" / spec.name, label=spec.name)
            written += files
            log.info("bench: plots %d/%d %s: %d files in %s", i, n, spec.name, len(files),
                     result.out_dir / "plots" / spec.name)
        except Exception as e:  # plots are a view of the results: never lose the bench for them
            log.warning("bench: plots %d/%d %s: FAILED: %s", i, n, spec.name, " ".join(str(e).split()))
    return written

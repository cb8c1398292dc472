"""The bench folder's manifest, and the test that a folder is one the bench wrote.

Every folder that ``hops-graph bench`` (or ``bench scaling``) writes carries ``manifest.json``,
written **first**::

    {"format": "hops-graph-bench", "version": 1, "command": "...", "created": "<ISO date>",
     "entries": ["manifest.json", "results.csv", ...]}

``entries`` lists the top-level names (and patterns) the bench writes, :data:`BENCH_ENTRIES`.
:func:`is_bench_folder` is the ownership test given to :func:`hops_graph.outputs.claim_output`:
only a folder with our manifest whose every top-level entry is one of :data:`BENCH_ENTRIES` (or
a temporary sibling of one, ``.<name>.writing-<pid>-<tag>``) is ours, so a user's file dropped
into a bench folder makes it foreign and ``--force`` refuses it.

:func:`claim_bench_folder` is what :func:`~hops_graph.bench.runner.run_bench` and
:func:`~hops_graph.bench.scaling.run_scaling` call before any work: it claims ``--out``
(refusing an existing non-empty folder unless ``force``, and with ``force`` anything that is not
a bench folder), rewrites the manifest, then, on a replaced bench folder, deletes everything
except the ``captures/`` cache, of which it keeps only the capture folders the cache validated
(those holding their spec digest, :data:`~hops_graph.bench.suite.SPEC_FILE`): simulating them
again is the expensive part, and the cache re-checks each digest before reusing it.
"""
from __future__ import annotations

import datetime as _dt
import fnmatch
import json
import logging
import re
import shutil
from collections.abc import Iterable
from pathlib import Path

log = logging.getLogger(__name__)

MANIFEST = "manifest.json"
FORMAT = "hops-graph-bench"
VERSION = 1
#: Largest manifest read, bytes (ours are well under 1 kB).
MAX_MANIFEST_BYTES = 1024 * 1024
#: The top-level entries (names or fnmatch patterns) a bench folder may hold.
BENCH_ENTRIES: tuple[str, ...] = (
    MANIFEST, "results.csv", "results.json", "summary.md", "results", "plots", "drift", "captures",
    "scaling.csv", "scaling.md", "scaling.png", "logs", "*.log",
)
#: The cache folder kept when a bench folder is replaced with ``--force``.
CACHE_ENTRY = "captures"
#: Temporary siblings of the atomic writers (:mod:`hops_graph.outputs`), left by a killed write.
_SIBLING = re.compile(r"^\..+\.(writing|replaced)-\d+-[0-9a-f]{8}$")


def read_manifest(path: str | Path) -> dict | None:
    """The manifest of the bench folder ``path`` as a dict, or None when it has none of ours."""
    f = Path(path) / MANIFEST
    try:
        if f.is_symlink() or not f.is_file() or f.stat().st_size > MAX_MANIFEST_BYTES:
            return None
        doc = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        return None
    v = doc.get("version")
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= VERSION:
        return None
    return doc


def foreign_entries(path: str | Path) -> list[str]:
    """The top-level names in ``path`` that the bench does not write (symbolic links included)."""
    bad = []
    for entry in sorted(Path(path).iterdir()):
        name = entry.name
        if _SIBLING.match(name):
            continue
        if entry.is_symlink() or not any(fnmatch.fnmatchcase(name, p) for p in BENCH_ENTRIES):
            bad.append(name)
    return bad


def is_bench_folder(path: str | Path) -> bool:
    """True when ``path`` is a folder the bench wrote: our manifest (format ``hops-graph-bench``,
    version 1) and nothing at the top level but :data:`BENCH_ENTRIES`."""
    p = Path(path)
    try:
        if p.is_symlink() or not p.is_dir() or read_manifest(p) is None:
            return False
        return not foreign_entries(p)
    except OSError:
        return False


def write_manifest(out: str | Path, command: str) -> Path:
    """Write (atomically) ``out/manifest.json``; returns its path."""
    from ..outputs import write_file_atomic

    doc = {"format": FORMAT, "version": VERSION, "command": command,
           "created": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
           "entries": list(BENCH_ENTRIES)}
    return write_file_atomic(Path(out) / MANIFEST, json.dumps(doc, indent=2) + "\n")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


def _prune_cache(cache: Path) -> int:
    """Delete what in ``cache`` is not a validated capture folder; returns how many are kept."""
    from .suite import SPEC_FILE

    kept = 0
    for sub in cache.iterdir():
        if sub.is_dir() and not sub.is_symlink() and (sub / SPEC_FILE).is_file() and not _SIBLING.match(sub.name):
            kept += 1
        else:
            _remove(sub)
    return kept


def claim_bench_folder(out: str | Path, force: bool = False, command: str = "",
                       inputs: Iterable[str | Path] = ()) -> Path:
    """Claim ``out`` for a bench run and write its manifest (see the module docstring).

    Raises :class:`~hops_graph.outputs.OutputError` when ``out`` is not empty and ``force`` is
    false, or is not a bench folder (a foreign file in it, a capture, the working directory, an
    ancestor of an input...). On success ``out`` exists and holds the new manifest, plus the
    validated ``captures/`` cache when an old bench folder was replaced.
    """
    from ..outputs import claim_output

    dest = claim_output(out, "bench", force=force, inputs=tuple(inputs), ours=is_bench_folder)
    replaced = dest.is_dir() and any(True for _ in dest.iterdir())
    dest.mkdir(parents=True, exist_ok=True)
    write_manifest(dest, command)  # first: a kill below leaves a folder that is still ours
    if replaced:
        kept = 0
        for entry in dest.iterdir():
            if entry.name == MANIFEST:
                continue
            if entry.name == CACHE_ENTRY and entry.is_dir() and not entry.is_symlink():
                kept = _prune_cache(entry)
                continue
            _remove(entry)
        log.info("%s: previous bench replaced (--force); kept %d cached capture(s) in %s/", dest, kept,
                 CACHE_ENTRY)
    return dest

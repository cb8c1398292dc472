"""Output folders: every writer refuses what it did not create, and replaces what it did atomically.

The rules every writer of the project follows (``run``, ``evaluate``, ``export``, ``bench``,
``simulate``, ``import``, the demo), through :func:`claim_output` and :func:`staged_dir`:

1. An output that does not exist, or is an empty folder, is written.
2. An existing non-empty output is refused unless ``force`` (``--force`` on the CLI).
3. With ``force`` it is replaced only if it is recognisably one of ours, of the same kind: a
   result folder (our ``stats.json`` marker and only the files a result has), a capture (our
   ``meta.json`` and only the format's entries), a bench folder (its ``manifest.json``), an export
   folder (its ``export.json``), a demo folder (its ``hops-demo.json``). Anything else (a folder
   with a foreign file in it, a capture where a result is written, a file) is refused even with
   ``force``.
4. Never, even with ``force``: ``/``, the home folder, the working directory or one of its
   ancestors, an input of the same command or a folder that contains one, an empty path, a
   symbolic link.
5. A folder is written as a hidden sibling ``.<name>.writing-<pid>-<tag>/`` (with the umask's
   permissions) and swapped in only when complete: the old folder is moved aside to
   ``.<name>.replaced-<pid>-<tag>/``, the new one renamed in, then the old one deleted; on any
   failure the old one is put back. A process killed in the middle (SIGKILL) leaves those
   siblings; the next write to the same place deletes a stale ``writing`` folder and, when the
   output itself is missing, puts a stale ``replaced`` folder back first (a sibling is stale when
   the process whose id it carries is gone).
"""
from __future__ import annotations

import contextlib
import fnmatch
import json
import logging
import os
import re
import shutil
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

from .errors import HopsError

log = logging.getLogger(__name__)

#: Names of the temporary siblings: ``.<name>.writing-<pid>-<tag>`` and ``.<name>.replaced-<pid>-<tag>``.
_SIBLING = re.compile(r"^\.(?P<name>.+)\.(?P<what>writing|replaced)-(?P<pid>\d+)-(?P<tag>[0-9a-f]{8})$")

#: Called between moving the old folder aside and renaming the new one in (tests kill here).
_before_swap: Callable[[Path, Path], None] | None = None


class OutputError(HopsError):
    """An output path that this writer must not write or replace (says why, and what to do)."""


# ----------------------------------------------------------------------------- ownership
def _json_file(path: Path) -> dict | None:
    try:
        if not path.is_file() or path.stat().st_size > 16 * 1024**2:
            return None
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    return d if isinstance(d, dict) else None


def _entries_match(folder: Path, patterns: Sequence[str],
                   subfolders: Callable[[Path], bool] | None = None) -> str | None:
    """The first top-level entry of ``folder`` that no pattern admits (None when all are ours)."""
    for entry in sorted(folder.iterdir()):
        name = entry.name
        if _SIBLING.match(name):
            continue
        if any(fnmatch.fnmatchcase(name, p) for p in patterns):
            if entry.is_symlink():
                return name
            continue
        if subfolders is not None and entry.is_dir() and not entry.is_symlink() and subfolders(entry):
            continue
        return name
    return None


#: Top-level entries of a result folder (:func:`hops_graph.result.write_result`).
RESULT_ENTRIES = ("trajectory.npz", "*.tum", "config.toml", "stats.json", "metrics.json")
#: Top-level entries of a capture folder (docs/format.md).
CAPTURE_ENTRIES = ("meta.json", "body.npz", "camera.npz", "contacts.json", "objects", "scene.ply",
                   "calib.json", "gt", "images", "README*")
#: The marker files of the other kinds of folder.
EXPORT_MARKER = "export.json"
DEMO_MARKER = "hops-demo.json"
BENCH_MARKER = "manifest.json"
#: A diagnosis folder (``hops-graph diagnose``): its marker (with this ``format``) and its files.
DIAGNOSIS_MARKER = "diagnosis.json"
DIAGNOSIS_FORMAT = "hops-graph-diagnosis"
DIAGNOSIS_ENTRIES = (DIAGNOSIS_MARKER, "summary.txt", "*.png")


def foreign_entry(path: str | Path, kind: str) -> str | None:
    """Why ``path`` is not a ``kind`` folder of ours: a reason, or None when it is ours."""
    p = Path(path)
    if kind == "result":
        from . import RESULT_FORMAT

        st = _json_file(p / "stats.json")
        if not st or st.get("format") != RESULT_FORMAT:
            return "it has no hops-graph stats.json"
        bad = _entries_match(p, RESULT_ENTRIES, lambda d: (foreign_entry(d, "export") is None
                                                          or foreign_entry(d, "diagnosis") is None))
    elif kind == "capture":
        from . import FORMAT_NAME

        meta = _json_file(p / "meta.json")
        if not meta or meta.get("format") != FORMAT_NAME:
            return "it has no hops-graph meta.json"
        bad = _entries_match(p, CAPTURE_ENTRIES)
    elif kind == "export":
        man = _json_file(p / EXPORT_MARKER)
        if not man or man.get("format") != "hops-graph-export":
            return f"it has no hops-graph {EXPORT_MARKER}"
        files = [str(f) for f in man.get("files", []) if isinstance(f, str)]
        bad = _entries_match(p, [EXPORT_MARKER, *files])
    elif kind == "diagnosis":
        man = _json_file(p / DIAGNOSIS_MARKER)
        if not man or man.get("format") != DIAGNOSIS_FORMAT:
            return f"it has no hops-graph {DIAGNOSIS_MARKER}"
        bad = _entries_match(p, DIAGNOSIS_ENTRIES)
        if bad is None and any(e.is_dir() for e in p.iterdir() if not _SIBLING.match(e.name)):
            bad = next(e.name for e in p.iterdir() if e.is_dir() and not _SIBLING.match(e.name))
    elif kind == "demo":
        man = _json_file(p / DEMO_MARKER)
        if not man or man.get("format") != "hops-graph-demo":
            return f"it has no hops-graph {DEMO_MARKER}"
        bad = _entries_match(p, [DEMO_MARKER], lambda d: (foreign_entry(d, "capture") is None
                                                          or foreign_entry(d, "result") is None))
    else:
        raise ValueError(f"unknown output kind {kind!r}")
    return None if bad is None else f"it holds '{bad}', which hops-graph did not write"


def write_marker(folder: str | Path, kind: str, **info) -> Path:
    """Write the marker file of an export or demo folder (the other kinds carry their own)."""
    name = {"export": EXPORT_MARKER, "demo": DEMO_MARKER}[kind]
    path = Path(folder) / name
    from . import __version__

    path.write_text(json.dumps({"format": f"hops-graph-{kind}", "version": 1,
                                "hops_graph": __version__, **info}, indent=2), encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- stale siblings
def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def recover(dest: str | Path) -> None:
    """Clean what a killed writer left beside ``dest``; put a stale replaced folder back.

    Called by :func:`claim_output` before every write. A ``writing`` sibling of a dead process is
    deleted; a ``replaced`` sibling of a dead process is the previous output, moved aside just
    before the kill: it is renamed back when ``dest`` is missing, else deleted (the swap had
    completed).
    """
    dest = Path(dest)
    parent = dest.parent if str(dest.parent) else Path(".")
    if not parent.is_dir():
        return
    stale = []
    for entry in parent.iterdir():
        m = _SIBLING.match(entry.name)
        if m and m["name"] == dest.name and not _pid_alive(int(m["pid"])):
            stale.append((m["what"], entry))
    for what, entry in sorted(stale, key=lambda s: s[0] != "replaced"):
        if what == "replaced" and not (dest.exists() or dest.is_symlink()):
            os.replace(entry, dest)
            log.warning("%s: restored the previous folder, which an interrupted write had moved aside",
                        dest)
        else:
            _remove(entry)
            log.info("%s: removed %s left by an interrupted write", dest, entry.name)


# ----------------------------------------------------------------------------- claim
def _protected(rp: Path) -> str | None:
    home = Path.home().resolve()
    cwd = Path.cwd().resolve()
    if rp == Path(rp.anchor):
        return "the file system root"
    if rp == home or rp in home.parents:
        return "your home folder" if rp == home else "an ancestor of your home folder"
    if rp == cwd:
        return "the working directory"
    if rp in cwd.parents:
        return "an ancestor of the working directory"
    return None


def claim_output(dest: str | Path, kind: str, force: bool = False, inputs: Iterable[str | Path] = (),
                 ours: Callable[[Path], bool] | None = None, what: str | None = None) -> Path:
    """Check that ``dest`` may be written (or replaced) by a writer of ``kind``; return it.

    ``kind`` is ``result``, ``capture``, ``export``, ``demo`` or ``bench``; ``ours`` overrides
    the ownership test (needed for ``bench``, whose test lives in :mod:`hops_graph.bench`).
    ``inputs``: the command's inputs, which ``dest`` must not be nor contain. ``what``: how the
    output is named in messages (default ``--out``). Raises :class:`OutputError` with the reason
    and the way out; cleans the siblings a killed writer left (:func:`recover`).
    """
    what = what or "--out"
    if dest is None or str(dest).strip() == "":
        raise OutputError(f"{what} is empty: give the folder to write")
    raw = str(dest)
    if Path(raw).parts[:1] == ("~",):
        raise OutputError(f"{what} {raw}: '~' is not expanded here; give the folder's real path")
    p = Path(dest)
    rp = p.resolve()
    why = _protected(rp)
    if why:
        raise OutputError(f"{what} {raw}: refusing to write into {why}; give a new folder")
    for inp in inputs:
        ri = Path(inp).resolve()
        if rp == ri:
            raise OutputError(f"{what} {raw}: is the input {inp} itself; give a new folder")
        if rp in ri.parents:
            raise OutputError(f"{what} {raw}: contains the input {inp}; give a new folder")
    if p.is_symlink():
        raise OutputError(f"{what} {raw}: is a symbolic link; give the folder itself or a new one")
    recover(p)
    if not p.exists():
        return p
    if not p.is_dir():
        raise OutputError(f"{what} {raw}: exists and is not a folder; give a new folder")
    try:
        empty = not any(True for _ in p.iterdir())
    except OSError as e:
        raise OutputError(f"{what} {raw}: cannot be listed ({e.strerror})") from None
    if empty:
        return p
    reason = (None if ours(p) else "it is not a hops-graph " + kind + " folder") if ours else foreign_entry(p, kind)
    if not force:
        if reason is None:
            raise OutputError(f"{what} {raw}: exists (a previous hops-graph {kind}); "
                              f"pass --force to replace it, or give a new folder")
        raise OutputError(f"{what} {raw}: exists and is not empty ({reason}); give a new folder")
    if reason is not None:
        raise OutputError(f"{what} {raw}: not replaced even with --force: {reason}; give a new folder")
    log.info("%s: replacing the previous %s (--force)", raw, kind)
    return p


# ----------------------------------------------------------------------------- atomic folders
def _sibling(dest: Path, what: str) -> Path:
    return dest.parent / f".{dest.name}.{what}-{os.getpid()}-{uuid.uuid4().hex[:8]}"


def swap_in(tmp: Path, dest: Path) -> None:
    """Rename the complete folder ``tmp`` to ``dest``; an existing ``dest`` is moved aside first,
    deleted after, and put back if the rename fails."""
    if dest.exists() or dest.is_symlink():
        old = _sibling(dest, "replaced")
        os.replace(dest, old)
        try:
            if _before_swap is not None:
                _before_swap(old, tmp)
            os.replace(tmp, dest)
        except BaseException:
            os.replace(old, dest)
            raise
        _remove(old)
    else:
        os.replace(tmp, dest)


@contextlib.contextmanager
def staged_dir(dest: str | Path) -> Iterator[Path]:
    """A new empty folder beside ``dest`` to fill; swapped in as ``dest`` when the block ends.

    The folder gets the umask's permissions (plain ``mkdir``, not ``mkdtemp``'s 0700). On an
    exception (and on KeyboardInterrupt, which the CLI raises for SIGTERM too) it is deleted and
    ``dest`` is left as it was.
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = _sibling(dest, "writing")
    tmp.mkdir()
    try:
        yield tmp
        swap_in(tmp, dest)
    except BaseException:
        _remove(tmp)
        raise


def write_file_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write one file under a temporary sibling name, then rename it into place."""
    path = Path(path)
    tmp = path.parent / f".{path.name}.writing-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        if isinstance(data, str):
            tmp.write_text(data, encoding="utf-8")
        else:
            tmp.write_bytes(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    return path

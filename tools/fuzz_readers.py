#!/usr/bin/env python
"""The longer reader fuzz run (the CI one is tests/test_fuzz_readers.py).

For each selected reader, hypothesis generates ``--examples`` damaged inputs (the strategies of
``tests/fuzz_seeds.py``); each runs in a worker subprocess under a memory limit (``RLIMIT_AS``:
its size after the imports plus ``--memory-mb``) and a time limit (``--timeout``). Every input
that does not end in a valid object or one HopsError with a one-line message is a finding.
Findings are grouped by (reader, status, exception type, raising frame); for each group the
smallest input is saved.

Output folder (``--out``, default ``$TMPDIR/hops-fuzz-readers``; refused when it exists and is
not one of ours, replaced with ``--force`` when it is):

- ``summary.md``: outcomes per reader, then every distinct finding (reader, status, exception,
  message, last frame, the damage that caused it, the saved input);
- ``fuzz_summary.json``: the same, machine-readable (also the marker that the folder is ours);
- ``findings/NNN-<reader>/``: ``finding.txt`` (outcome and traceback) and ``input/`` (the file
  set; a FIFO, folder, /dev/zero link or missing file is described in ``SPECIAL.txt`` instead).

Replay a saved input in this process with a full traceback:
``python tools/fuzz_readers.py --replay /tmp/hops-fuzz-readers/findings/001-bvh``.

Examples::

    python tools/fuzz_readers.py --examples 300 --seed 1
    python tools/fuzz_readers.py --readers bvh,capture:meta.json,aria --examples 1000 --heavy
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

import fuzz_seeds as F  # noqa: E402

MARKER = "fuzz_summary.json"


def _prepare_out(out: Path, force: bool) -> None:
    if out.exists() and any(out.iterdir()):
        if not (out / MARKER).is_file():
            raise SystemExit(f"{out}: exists and is not a fuzz output folder (no {MARKER}); "
                             "choose another --out")
        if not force:
            raise SystemExit(f"{out}: holds an earlier fuzz run; pass --force to replace it")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", s).strip("_")[:60]


def _save_input(example: F.Example, dest: Path) -> None:
    dest.mkdir(parents=True)
    notes = []
    for rel, v in example.files.items():
        if isinstance(v, bytes):
            p = dest / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(v)
        else:
            notes.append(f"{rel}: {v.kind}" + (" (a symlink to a copy of the original content placed "
                                               "outside the input folder)" if v.kind == "symlink-out" else ""))
    if notes:
        (dest / "SPECIAL.txt").write_text("Replace these by special files to reproduce:\n" + "\n".join(notes) + "\n")


def fuzz_target(pool: F.ReaderPool, name: str, examples: int, seed: int, heavy: bool, groups: dict,
                counts: dict, soft: dict, progress, via_cli: bool = False) -> None:
    from hypothesis import HealthCheck, Phase, Verbosity, given, settings
    from hypothesis import seed as hseed
    from hypothesis.errors import HypothesisWarning

    warnings.filterwarnings("ignore", category=HypothesisWarning)  # reprs of large seed inputs

    t = F.TARGETS[name]
    counts[name] = {}
    damaged_file = Path(t.file).name

    @hseed(seed)
    @settings(max_examples=examples, database=None, deadline=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck), verbosity=Verbosity.quiet, derandomize=False)
    @given(F.damaged(name, heavy=heavy))
    def run(example):
        out = pool.run(example, call=F.cli_call(name) if via_cli else None)
        counts[name][out.status] = counts[name].get(out.status, 0) + 1
        if out.status == "hops" and damaged_file not in out.message:
            soft.setdefault(name, []).append((example.how, out.message))
        if out.fine:
            return
        sig = out.signature(name)
        g = groups.get(sig)
        size = F.size_of(example.files)
        if g is None:
            g = groups[sig] = {"count": 0, "targets": [], "best": None, "best_size": None, "outcome": out}
            progress(f"  new finding [{name}] {out.status} {out.exc_type} at {out.last_frame}: {example.how}")
        g["count"] += 1
        if name not in g["targets"]:
            g["targets"].append(name)
        if g["best_size"] is None or size < g["best_size"]:
            g["best"], g["best_size"], g["outcome"] = example, size, out

    try:
        run()
    except Exception as e:  # a fault of the strategies (tests/fuzz_seeds.py), not of a reader
        progress(f"  {name}: the input generator failed ({type(e).__name__}: {str(e)[:200]}); "
                 "this reader's run stops here")
        counts[name]["generator-error"] = counts[name].get("generator-error", 0) + 1


def write_report(out: Path, args, groups: dict, counts: dict, soft: dict, seconds: float, restarts: int) -> None:
    findings = []
    for i, (sig, g) in enumerate(sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2])), 1):
        ex: F.Example = g["best"]
        o: F.Outcome = g["outcome"]
        d = out / "findings" / f"{i:03d}-{_slug(ex.target)}"
        _save_input(ex, d / "input")
        (d / "finding.txt").write_text(
            f"reader: {ex.target}\nseen in: {', '.join(g['targets'])} ({g['count']} examples)\n"
            f"damage: {ex.how}\n\n{o.describe()}\n\nreplay: python tools/fuzz_readers.py --replay {d}\n")
        (d / "example.json").write_text(json.dumps({"target": ex.target, "how": ex.how,
                                                    "call": F.cli_call(ex.target) if args.cli else None}) + "\n")
        findings.append({"id": i, "reader": ex.target, "seen_in": g["targets"], "count": g["count"],
                         "status": o.status, "exception": o.exc_type, "message": o.message,
                         "last_frame": o.last_frame, "detail": o.detail, "damage": ex.how,
                         "input": str(d / "input"), "traceback": o.traceback})
    summary = {"examples_per_reader": args.examples, "seed": args.seed, "cli": args.cli, "timeout_s": args.timeout,
               "memory_mb": args.memory_mb, "heavy": args.heavy, "seconds": round(seconds, 1),
               "worker_restarts": restarts, "outcomes": counts, "findings": findings,
               "hops_errors_not_naming_the_damaged_file": {k: len(v) for k, v in soft.items()}}
    (out / MARKER).write_text(json.dumps(summary, indent=1) + "\n")
    lines = [f"# Reader fuzz run: {args.examples} examples per reader, seed {args.seed}"
             f"{', through the CLI' if args.cli else ''}", "",
             f"{seconds:.0f} s, limits {args.timeout:g} s and {args.memory_mb} MiB per example, "
             f"worker restarts {restarts}{', heavy bombs on' if args.heavy else ''}.", "",
             "| reader | " + " | ".join(STATUSES) + " |", "|---|" + "---:|" * len(STATUSES)]
    for name, c in counts.items():
        lines.append(f"| {name} | " + " | ".join(str(c.get(s, 0)) for s in STATUSES) + " |")
    lines += ["", f"## {len(findings)} distinct finding(s)", ""]
    for f in findings:
        lines += [f"### {f['id']}. {f['reader']}: {f['status']} {f['exception']}", "",
                  f"- seen in {', '.join(f['seen_in'])} ({f['count']} examples)",
                  f"- damage: `{f['damage']}`",
                  f"- message: `{f['message'][:300].strip()}`" if f["message"] else "- message: (none)",
                  f"- raised at: `{f['last_frame']}`" if f["last_frame"] else "- raised at: (no traceback)",
                  f"- input: `{f['input']}`", ""]
    if soft:
        lines += ["## HopsErrors whose message does not name the damaged file (may be right: a fault can "
                  "show in another file)", ""]
        for name, items in soft.items():
            lines.append(f"- {name}: {len(items)}, e.g. `{items[0][0]}` -> `{items[0][1][:200]}`")
    (out / "summary.md").write_text("\n".join(lines) + "\n")


STATUSES = ("ok", "hops", "skipped", "invalid", "bad-message", "exception", "memory", "timeout", "crash", "checker-error",
            "generator-error")


def replay(folder: Path) -> int:
    """Run a saved finding's reader in this process (full traceback, no limits)."""
    import traceback

    meta = json.loads((folder / "example.json").read_text())
    t = F.TARGETS[meta["target"]]
    call = meta.get("call") or t.call
    print(f"{meta['target']}: {meta['how']}")
    if (folder / "input" / "SPECIAL.txt").exists():
        print((folder / "input" / "SPECIAL.txt").read_text())
    try:
        r = F._call(call, folder / "input", t.entry)
        probs = F.check_result(call, r)
        print("returned", type(r).__name__, "; problems:", probs or "none")
        return 1 if probs else 0
    except Exception as e:
        traceback.print_exc()
        from hops_graph.errors import HopsError

        if not isinstance(e, HopsError):
            return 1
        why = F.message_problem(str(e))
        if why:
            print(f"the HopsError's message is not one clean line: {why}")
        return 1 if why else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="readers: " + ", ".join(F.TARGETS))
    ap.add_argument("--examples", type=int, default=200, help="examples per reader (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="hypothesis seed (default 0)")
    ap.add_argument("--readers", default=None,
                    help="comma list of readers or prefixes (default all; 'capture' is every capture file)")
    default_out = Path(tempfile.gettempdir()) / "hops-fuzz-readers"
    ap.add_argument("--out", type=Path, default=default_out,
                    help=f"output folder (default {default_out}); an earlier run's is replaced only with --force")
    ap.add_argument("--force", action="store_true", help="replace an earlier fuzz output folder")
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds per example (default 10)")
    ap.add_argument("--memory-mb", type=int, default=1024,
                    help="MiB a reader may allocate (RLIMIT_AS above the worker's size; default 1024)")
    ap.add_argument("--heavy", action="store_true", help="also 68-256 MiB decompression bombs (slow)")
    ap.add_argument("--cli", action="store_true",
                    help="go through the CLI: 'hops-graph validate' for the capture readers, 'hops-graph "
                         "import' for the imports (exit code 0 or 2, one stderr line, no traceback); "
                         "readers without a command are left out")
    ap.add_argument("--replay", type=Path, default=None, help="run one saved finding in this process")
    args = ap.parse_args(argv)
    if args.replay is not None:
        return replay(args.replay)
    if args.examples < 1 or args.timeout <= 0 or args.memory_mb < 64:
        ap.error("--examples must be >= 1, --timeout > 0, --memory-mb >= 64")
    names = F.select_targets(args.readers)
    if args.cli:
        names = [n for n in names if F.cli_call(n)]
        if not names:
            raise SystemExit("--cli: none of the selected readers has a command (capture, import:*)")
    _prepare_out(args.out, args.force)
    groups: dict = {}
    counts: dict = {}
    soft: dict = {}
    t0 = time.monotonic()

    def progress(msg):
        print(msg, flush=True)

    with F.ReaderPool(timeout_s=args.timeout, memory_budget=args.memory_mb * 1024**2) as pool:
        for name in names:
            t1 = time.monotonic()
            fuzz_target(pool, name, args.examples, args.seed, args.heavy, groups, counts, soft, progress,
                        via_cli=args.cli)
            c = counts[name]
            progress(f"{name}: {sum(c.values())} examples in {time.monotonic() - t1:.1f} s: "
                     + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
        restarts = pool.restarts
    write_report(args.out, args, groups, counts, soft, time.monotonic() - t0, restarts)
    print(f"{len(groups)} distinct finding(s); report {args.out / 'summary.md'}")
    return 1 if groups else 0


if __name__ == "__main__":
    sys.exit(main())

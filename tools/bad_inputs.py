#!/usr/bin/env python
"""End-to-end check of every bad input and misuse that issue 10 lists, as a new user hits them.

Builds every case in a work folder (``--work``, default ``/tmp/bad_inputs/work``, emptied first
when it holds this script's marker), runs each as ``python -m hops_graph.cli ...`` in its own
subprocess (own session, ``RLIMIT_AS`` of ``--memory-gib``, a timeout) and records its exit
code, wall and CPU time, peak RSS, the last line of stderr, whether "Traceback" appears, and for
the data-loss cases whether every sentinel file survived and no output was left where none may be.

A case FAILS on: a traceback, an unexpected exit code (0/1/3 where 2 is expected), a hang
(timeout), a lost sentinel, an output left behind after a refusal, a missing or misleading
message (words the case requires / forbids), more than one error line, library words in a
message (``overwrite=``, ``pass name=``, raw reprs such as ``np.float64(``), the generic
RecursionError/MemoryError fallback of the CLI, the internal-error exit (3), or a refusal that
costs more than ``--slow-s`` CPU seconds beyond the baseline (a plain ``validate``).

Output: a Markdown table (case | command | exit | seconds | message | verdict) in ``--out``
(default ``/tmp/bad_inputs/bad_inputs.md``), then the failures with the command to reproduce
them. Exit status: 1 when any case fails, else 0.

The input builders (BVH, TUM, Aria, HPS, AMASS sources, npz/JSON edits, the gzip bomb) are shared
with the tests in ``tests/builders.py``. :func:`build_cases` is one long table (~630 lines, one
``add(Case(...))`` per case in the issue's order, grouped by comment headers and sharing the sources
built at its top), over the ~60-line target: splitting it into one function per group is open.

Examples::

    python tools/bad_inputs.py                       # every case, 2 at a time
    python tools/bad_inputs.py --only opt,bomb       # cases whose name contains opt or bomb
    python tools/bad_inputs.py --no-heavy            # skip bench tiny, bench scaling
"""
from __future__ import annotations

import argparse
import gzip
import json
import os
import pickle
import re
import resource
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # conftest.make_tiny_capture, builders

from builders import (amass, aria_csv, bvh, deep_bvh, edit_json, hps_pickle, load_npz, npy, npy_header,  # noqa: E402
                      points_gz_bomb, rewrite_npz, tum)

#: File that marks a work folder as this script's (only such a folder is emptied).
MARKER = ".bad_inputs-work"
SENTINEL = "user notes: do not delete\n"

#: Words that must never appear in a message printed by the CLI (library words, raw reprs).
LIBRARY_WORDS = re.compile(r"overwrite=|\bpass [a-z_]+=|np\.[a-z]+\d*\(|\barray\(|dtype\(|<class |"
                           r"\\n|b'\\x|too large or too deeply nested \((RecursionError|MemoryError)\)|internal error")


# ----------------------------------------------------------------------------- a case and its outcome
@dataclass
class Case:
    name: str
    argv: list[str] | Callable[[], list[str]]
    expect: tuple[int, ...] = (2,)
    must: tuple[str, ...] = ()            # substrings the output (stderr + stdout) must hold
    must_not: tuple[str, ...] = ()        # substrings it must not hold
    sentinels: tuple[Path, ...] = ()      # files whose content must survive
    absent: tuple[Path, ...] = ()         # paths that must not exist afterwards
    cwd: Path | None = None
    env: dict | None = None
    timeout: float = 60.0
    wave: int = 1                         # 0: producers, 1: independent, 2: needs wave 0
    pre: Callable[[], str | None] | None = None    # run first (not timed); may return a note
    post: Callable[[subprocess.CompletedProcess], list[str]] | None = None  # extra problems
    signal_after_line: int | None = None  # send this signal after the first stderr line
    umask: int | None = None
    heavy: bool = False
    note: str = ""


@dataclass
class Outcome:
    case: Case
    argv: list[str] = field(default_factory=list)
    rc: int | None = None
    wall_s: float = 0.0
    cpu_s: float = 0.0
    rss_mb: float = 0.0
    stdout: str = ""
    stderr: str = ""
    timed_out: bool = False
    problems: list[str] = field(default_factory=list)
    note: str = ""

    @property
    def message(self) -> str:
        err = [ln for ln in self.stderr.splitlines() if ln.strip()]
        if err:
            return err[-1]
        out = [ln for ln in self.stdout.splitlines() if ln.strip()]
        return ("(stdout) " + out[-1]) if out else ""

    def command(self) -> str:
        c = self.case
        pre = []
        if c.cwd is not None:
            pre.append(f"cd {shlex.quote(str(c.cwd))} &&")
        if c.env:
            pre.extend(f"{k}={shlex.quote(v)}" for k, v in c.env.items())
        return " ".join(pre + ["python -m hops_graph.cli", shlex.join(self.argv)])


def _snapshot(paths) -> dict[Path, bytes | None]:
    out = {}
    for p in paths:
        try:
            out[p] = p.read_bytes()
        except OSError:
            out[p] = None
    return out


def _siblings(folder: Path) -> list[str]:
    if not folder.parent.is_dir():
        return []
    return sorted(p.name for p in folder.parent.iterdir()
                  if re.match(rf"^\.{re.escape(folder.name)}\.(writing|replaced)-\d+-[0-9a-f]{{8}}$", p.name))


def run_case(c: Case, memory_bytes: int, work: Path) -> Outcome:
    o = Outcome(c)
    try:
        if c.pre is not None:
            o.note = c.pre() or ""
        o.argv = c.argv() if callable(c.argv) else list(c.argv)
    except Exception as e:  # the case could not be built: a bug of this script or of a producer
        o.problems.append(f"setup failed: {type(e).__name__}: {e}")
        return o
    before = _snapshot(c.sentinels)
    d = work / "logs" / c.name
    d.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               PYTHONUNBUFFERED="1")
    env.pop("COLUMNS", None)
    if c.env:
        env.update(c.env)

    def limits():
        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
        if c.umask is not None:
            os.umask(c.umask)

    with open(d / "stdout", "wb") as fo, open(d / "stderr", "wb") as fe:
        t0 = time.perf_counter()
        p = subprocess.Popen([sys.executable, "-m", "hops_graph.cli", *o.argv], stdout=fo, stderr=fe,
                             stdin=subprocess.DEVNULL, cwd=c.cwd or work, env=env, preexec_fn=limits,
                             start_new_session=True)
        signalled = False
        while True:
            pid, status, ru = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            now = time.perf_counter() - t0
            if c.signal_after_line is not None and not signalled and b"\n" in (d / "stderr").read_bytes():
                time.sleep(0.3)
                os.killpg(p.pid, c.signal_after_line)
                signalled = True
            if now > c.timeout:
                o.timed_out = True
                os.killpg(p.pid, signal.SIGKILL)
                pid, status, ru = os.wait4(p.pid, 0)
                break
            time.sleep(0.02)
        o.wall_s = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    o.rc = p.returncode
    o.cpu_s = ru.ru_utime + ru.ru_stime
    o.rss_mb = ru.ru_maxrss / 1024
    o.stdout = (d / "stdout").read_text(errors="replace")
    o.stderr = (d / "stderr").read_text(errors="replace")
    judge(o, before)
    if c.post is not None and not o.timed_out:
        try:
            o.problems += c.post(subprocess.CompletedProcess(o.argv, o.rc, o.stdout, o.stderr))
        except Exception as e:
            o.problems.append(f"post check failed: {type(e).__name__}: {e}")
    return o


def judge(o: Outcome, before: dict[Path, bytes | None]) -> None:
    c, pr = o.case, o.problems
    text = o.stderr + "\n" + o.stdout
    if o.timed_out:
        pr.append(f"HANG: killed after {c.timeout:g} s")
    if "Traceback" in o.stderr:
        pr.append("traceback on stderr")
    if o.rc not in c.expect and not o.timed_out:
        pr.append(f"exit {o.rc}, expected {'/'.join(map(str, c.expect))}")
    if o.rc == 3:
        pr.append("internal error (exit 3)")
    errors = [ln for ln in o.stderr.splitlines() if re.search(r"\berror:", ln)]
    if 2 in c.expect and o.rc == 2 and len(errors) != 1:
        pr.append(f"{len(errors)} error lines, expected one")
    for ln in errors:
        m = LIBRARY_WORDS.search(ln)
        if m:
            pr.append(f"message uses {m.group(0)!r}")
        if len(ln) > 400:
            o.note = "; ".join(x for x in (o.note, f"note: a message of {len(ln)} characters") if x)
    for w in c.must:
        if w not in text:
            pr.append(f"output lacks {w!r}")
    for w in c.must_not:
        if w in text:
            pr.append(f"output holds {w!r}")
    for path, data in before.items():
        now = _snapshot([path])[path]
        if now != data:
            pr.append(f"SENTINEL LOST: {path}" if now is None else f"SENTINEL CHANGED: {path}")
    for path in c.absent:
        if os.path.lexists(path):
            pr.append(f"left behind: {path}")


# ----------------------------------------------------------------------------- source builders
def plant(folder: Path, name: str = "notes.txt") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    f = folder / name
    f.write_text(SENTINEL)
    return f


def ireplica(folder: Path) -> tuple[Path, Path, Path]:
    import trimesh

    rng = np.random.default_rng(2)
    obj = {"center": [1.0, 0.5, 2.0],
           "locations": [{"time": 0.1 * i, "position": [1.0 + 0.1 * i, 0.5, 2.0],
                          "quaternion": [float(np.cos(0.05 * i)), 0.0, float(np.sin(0.05 * i)), 0.0]}
                         for i in range(6)]}
    op = folder / "door.json"
    op.write_text(json.dumps(obj))
    motion = [{"time": 0.05 * i, "pose": rng.normal(0, 0.3, 72).tolist(), "shape": [0.0] * 10,
               "translation": rng.normal(0, 0.5, 3).tolist()} for i in range(8)]
    mp = folder / "motion.json"
    mp.write_text(json.dumps(motion))
    model = folder / "door_model.ply"
    trimesh.creation.box((0.8, 0.05, 2.0)).export(model)
    return op, mp, model


# ----------------------------------------------------------------------------- the cases
def build_cases(work: Path, heavy: bool) -> list[Case]:
    from conftest import OBJECT_NAME, make_tiny_capture, make_tiny_gt_points
    from hops_graph.core.capture import write_capture

    src = work / "src"
    src.mkdir()
    master = write_capture(make_tiny_capture(), src / "tiny-master", gt_points=make_tiny_gt_points())
    box = f"objects/{OBJECT_NAME}"
    cases: list[Case] = []
    add = cases.append

    def home(name: str) -> Path:
        d = work / "cases" / name
        d.mkdir(parents=True)
        return d

    def tiny(name: str) -> Path:
        dest = home(name) / "tiny"
        shutil.copytree(master, dest)
        return dest

    body_bvh = bvh(src / "body.bvh")
    t_txt = tum(src / "walk.txt")
    pkl = hps_pickle(src / "m.pkl")
    ir_obj, ir_mot, ir_model = ireplica(src)
    deep = "[" * 200_000 + "]" * 200_000
    res = work / "prod" / "res"          # an hps result of the tiny capture (wave 0)
    other = work / "prod" / "open-door"  # another capture (wave 0)
    bench_dir = work / "prod" / "bench"  # a bench of the tiny suite (wave 0, heavy)

    def copy_res(dest: Path) -> Callable[[], None]:
        def f():
            shutil.copytree(res, dest)
        return f

    # -------------------------------------------------------------- wave 0: baseline and producers
    base = tiny("baseline")
    add(Case("baseline: validate a valid capture", ["validate", str(base)], expect=(0,), wave=0,
             must=("gt ",)))

    def umask_ok(p) -> list[str]:
        bad = []
        if res.is_dir() and res.stat().st_mode & 0o777 != 0o755:
            bad.append(f"result folder mode {res.stat().st_mode & 0o777:o}, umask 022 gives 755")
        for f in res.iterdir() if res.is_dir() else ():
            if f.is_file() and f.stat().st_mode & 0o777 != 0o644:
                bad.append(f"{f.name} mode {f.stat().st_mode & 0o777:o}, umask 022 gives 644")
        return bad[:3]

    res.parent.mkdir(parents=True)
    add(Case("producer: run hps on the tiny capture (umask 022)", ["run", str(base), "--solver", "hps",
             "--out", str(res)], expect=(0,), wave=0, umask=0o022, post=umask_ok, timeout=120))
    add(Case("producer: simulate a short open-door capture",
             ["simulate", "--scenario", "open-door", "--set", "scenario.rate_hz=30", "--set",
              "scenario.stand_start_s=0.5", "--set", "scenario.stand_end_s=0.5", "--set",
              "scenario.look_back_s=1.0", "--set", "scenario.scene_point_spacing_m=0.2", "--out", str(other), "-q"],
             expect=(0,), wave=0, timeout=120))
    if heavy:
        def bench_routing(p) -> list[str]:
            bad = []
            if "unknown config key" in p.stderr:
                bad.append("camera.kernel reached a solver that does not know it")
            m = re.search(r"(\d+) runs \((\d+) failed\)", p.stdout)
            if not m:
                bad.append("no 'N runs (K failed)' line")
            elif int(m.group(2)) and p.returncode == 0:
                bad.append(f"{m.group(2)} runs failed and exit 0")
            return bad
        add(Case("bench tiny --set camera.kernel=huber (routed to graph)",
                 ["bench", "--suite", "tiny", "--set", "camera.kernel=huber", "--solvers", "hps,graph",
                  "--no-plots", "--no-drift", "--out", str(bench_dir)], expect=(0,), wave=0, timeout=400,
                 post=bench_routing, heavy=True))

        def scaling_exit(p) -> list[str]:
            m = re.search(r"(\d+) points \((\d+) failed\)", p.stdout)
            if not m:
                return ["no 'N points (K failed)' line"]
            k = int(m.group(2))
            return [f"{k} failed and exit {p.returncode}"] if (k > 0) != (p.returncode == 1) else []
        add(Case("bench scaling --frames 100 --solvers graph --repeats 1",
                 ["bench", "scaling", "--frames", "100", "--solvers", "graph", "--repeats", "1", "--out",
                  str(work / "prod" / "scaling")], expect=(0, 1), wave=0, timeout=300, post=scaling_exit,
                 heavy=True))

    # -------------------------------------------------------------- data loss (sentinels)
    c = tiny("run-out-capture")
    s = plant(c)
    add(Case("data loss: run C --out C", ["run", str(c), "--solver", "hps", "--out", str(c)],
             sentinels=(s, c / "meta.json", c / "body.npz"), must=("is the input",)))
    c = tiny("run-out-capture-force")
    s = plant(c)
    add(Case("data loss: run C --out C --force", ["run", str(c), "--solver", "hps", "--out", str(c), "--force"],
             sentinels=(s, c / "meta.json", c / "body.npz")))
    c = tiny("run-out-parent")
    s = plant(c.parent)
    add(Case("data loss: run P/C --out P --force", ["run", str(c), "--solver", "hps", "--out", str(c.parent),
                                                    "--force"], sentinels=(s, c / "meta.json"),
             must=("contains the input",)))
    for label, out in (("dot", "."), ("empty", ""), ("dotdot", "..")):
        c = tiny(f"run-out-{label}")
        cwd = c.parent / "work" / "sub"
        cwd.mkdir(parents=True)
        s = plant(cwd)
        s2 = plant(cwd.parent)
        add(Case(f"data loss: run --out {out!r} --force (cwd with notes)",
                 ["run", str(c), "--solver", "hps", "--out", out, "--force"], cwd=cwd,
                 sentinels=(s, s2, c / "meta.json")))
    c = tiny("run-out-home")
    fake_home = c.parent / "home"
    s = plant(fake_home)
    add(Case("data loss: run --out ~ --force (HOME is a scratch folder)",
             ["run", str(c), "--solver", "hps", "--out", "~", "--force"], env={"HOME": str(fake_home)},
             sentinels=(s,), cwd=c.parent))
    add(Case("data loss: run --out $HOME --force (HOME is a scratch folder)",
             ["run", str(c), "--solver", "hps", "--out", str(fake_home), "--force"], env={"HOME": str(fake_home)},
             sentinels=(s,), cwd=c.parent))
    c = tiny("run-out-foreign")
    foreign = c.parent / "photos"
    s = plant(foreign, "img.jpg")
    add(Case("data loss: run --out FOREIGN (no --force)", ["run", str(c), "--solver", "hps", "--out", str(foreign)],
             sentinels=(s,), must=("give a new folder",)))
    add(Case("data loss: run --out FOREIGN --force", ["run", str(c), "--solver", "hps", "--out", str(foreign),
                                                      "--force"], sentinels=(s,), must=("even with --force",)))
    f = c.parent / "a-file"
    f.write_text(SENTINEL)
    add(Case("data loss: run --out FILE --force", ["run", str(c), "--solver", "hps", "--out", str(f), "--force"],
             sentinels=(f,)))
    link = c.parent / "link"
    link.symlink_to(foreign)
    add(Case("data loss: run --out SYMLINK-to-folder --force",
             ["run", str(c), "--solver", "hps", "--out", str(link), "--force"], sentinels=(s,)))
    old = home("rerun-notes") / "res"
    add(Case("data loss: rerun --force into an old result holding user notes",
             ["run", str(master), "--solver", "hps", "--out", str(old), "--force"], wave=2,
             pre=lambda old=old: (copy_res(old)(), plant(old)) and None,
             sentinels=(old / "notes.txt",), must=("notes.txt",)))
    own = home("rerun-own") / "res"
    add(Case("data loss: rerun --force replaces our own result, no siblings left",
             ["run", str(master), "--solver", "hps", "--out", str(own), "--force"], wave=2, expect=(0,),
             pre=copy_res(own), timeout=120,
             post=lambda p, own=own: [f"siblings left: {_siblings(own)}"] * bool(_siblings(own))
             + ["no stats.json"] * (not (own / "stats.json").is_file())))

    # SIGKILL during a run, then rerun: stale siblings are cleaned, result complete
    killed = home("sigkill") / "res"

    def kill_then(killed=killed) -> str:
        shutil.copytree(res, killed)
        env = dict(os.environ, PYTHONUNBUFFERED="1", OPENBLAS_NUM_THREADS="1")
        p = subprocess.Popen([sys.executable, "-m", "hops_graph.cli", "run", str(other), "--solver", "hps",
                              "--out", str(killed), "--force"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, env=env, start_new_session=True)
        for line in p.stderr:  # "hps on <capture>: N s" is logged after the solve, before the write
            if b"INFO hps on " in line:
                break
        time.sleep(0.01)  # inside the staged write (the result takes some 50 ms to write)
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        p.stderr.close()
        return f"SIGKILL at the write left {', '.join(_siblings(killed)) or 'no siblings'}"
    add(Case("kill: rerun after a SIGKILLed run cleans its siblings",
             ["run", str(other), "--solver", "hps", "--out", str(killed), "--force"], expect=(0,), wave=2,
             pre=kill_then, timeout=180,
             post=lambda p, k=killed: [f"siblings left: {_siblings(k)}"] * bool(_siblings(k))
             + ["no stats.json"] * (not (k / "stats.json").is_file())))
    term = home("sigterm") / "res"
    add(Case("kill: SIGTERM during run exits 130, nothing left",
             ["run", str(other), "--solver", "hps", "--out", str(term)], expect=(130,), wave=2,
             signal_after_line=signal.SIGTERM, must=("interrupted",), absent=(term,), timeout=120,
             post=lambda p, t=term: [f"siblings left: {_siblings(t)}"] * bool(_siblings(t))))

    # the other writers
    fh = home("writers")
    foreign = fh / "photos"
    s = plant(foreign, "img.jpg")
    c = fh / "tiny"
    shutil.copytree(master, c)
    sc = plant(c)
    add(Case("data loss: bench --out FOREIGN --force",
             ["bench", "--suite", "tiny", "--solvers", "hps", "--no-plots", "--no-drift", "--out", str(foreign),
              "--force"], sentinels=(s,)))
    add(Case("data loss: bench --out CAPTURE --force",
             ["bench", "--suite", "tiny", "--solvers", "hps", "--no-plots", "--no-drift", "--out", str(c),
              "--force"], sentinels=(sc, c / "meta.json")))
    add(Case("data loss: bench scaling --out FOREIGN --force",
             ["bench", "scaling", "--frames", "100", "--solvers", "graph", "--repeats", "1", "--out", str(foreign),
              "--force"], sentinels=(s,)))
    add(Case("data loss: demo --out FOREIGN --force", ["demo", "--out", str(foreign), "--solvers", "hps",
                                                        "--force"], sentinels=(s,)))
    add(Case("data loss: simulate --out FOREIGN --force", ["simulate", "--out", str(foreign), "-q", "--force"],
             sentinels=(s,)))
    add(Case("data loss: simulate --out CAPTURE-with-notes --force", ["simulate", "--out", str(c), "-q", "--force"],
             sentinels=(sc, c / "meta.json")))
    add(Case("data loss: import --out FOREIGN --force",
             ["import", "tum", str(t_txt), "--body", str(body_bvh), "--opt", "scale=0.01", "--out", str(foreign),
              "--force"], sentinels=(s,)))
    srcdir = fh / "sources"
    srcdir.mkdir()
    t_in = tum(srcdir / "walk.txt")
    add(Case("data loss: import --out FOLDER-OF-ITS-SOURCE --force",
             ["import", "tum", str(t_in), "--body", str(body_bvh), "--opt", "scale=0.01", "--out", str(srcdir),
              "--force"], sentinels=(t_in,)))
    add(Case("data loss: evaluate --out CAPTURE/meta.json --force",
             ["evaluate", str(res), "--capture", str(c), "--out", str(c / "meta.json"), "--force"], wave=2,
             sentinels=(c / "meta.json",)))
    notes = fh / "notes.json"
    notes.write_text('{"mine": 1}')
    add(Case("data loss: evaluate --out USER-FILE --force",
             ["evaluate", str(res), "--capture", str(master), "--out", str(notes), "--force"], wave=2,
             sentinels=(notes,)))
    ev = home("evaluate-again") / "res"
    add(Case("data loss: evaluate over an existing metrics.json without --force",
             ["evaluate", str(ev), "--capture", str(master)], wave=2, pre=copy_res(ev),
             sentinels=(ev / "metrics.json",), must=("--force",)))
    add(Case("data loss: export --out FOREIGN --force", ["export", str(res), "--to", "tum", "--out", str(foreign),
                                                         "--force"], wave=2, sentinels=(s,)))
    add(Case("data loss: export --out CAPTURE --force", ["export", str(res), "--to", "tum", "--out", str(c),
                                                         "--force"], wave=2, sentinels=(sc, c / "meta.json")))
    ex = home("export-again")

    def export_once(ex=ex) -> None:
        subprocess.run([sys.executable, "-m", "hops_graph.cli", "export", str(res), "--to", "tum", "--out",
                        str(ex / "e")], check=True, capture_output=True)
    add(Case("message: export into an existing export without --force",
             ["export", str(res), "--to", "tum", "--out", str(ex / "e")], wave=2, pre=export_once,
             must=("--force",), must_not=("overwrite=True",)))

    # -------------------------------------------------------------- bombs
    d = home("bombs")
    nested = [0.0] * 10
    for _ in range(24):
        nested = [nested] * 10
    with open(d / "shared.pkl", "wb") as fp:
        pickle.dump({"poses": nested, "transes": [[0.0, 0.0, 0.0]]}, fp, protocol=4)
    add(Case(f"bomb: {(d / 'shared.pkl').stat().st_size} B nested-list pickle as HPS poses",
             ["import", "hps", str(d / "shared.pkl"), "--out", str(d / "cap1")], absent=(d / "cap1",),
             must=("shared.pkl",)))
    mps = d / "mps"
    mps.mkdir()
    aria_csv(mps / "closed_loop_trajectory.csv")
    points_gz_bomb(mps / "global_points.csv.gz")
    size_kb = (mps / "global_points.csv.gz").stat().st_size // 1024
    add(Case(f"bomb: {size_kb} KB global_points.csv.gz unpacking to 1 GB (Aria)",
             ["import", "aria", str(mps), "--body", str(body_bvh), "--opt", "scale=0.01", "--out", str(d / "cap2")],
             absent=(d / "cap2",), must=("global_points.csv.gz",)))
    mps2 = d / "mps-ok"
    mps2.mkdir()
    aria_csv(mps2 / "closed_loop_trajectory.csv", n=200)
    add(Case("bomb: import aria --camera-rate-hz 1e12",
             ["import", "aria", str(mps2), "--body", str(body_bvh), "--opt", "scale=0.01", "--camera-rate-hz", "1e12",
              "--out", str(d / "cap3")], absent=(d / "cap3",), must=("--camera-rate-hz",)))
    add(Case("bomb: simulate --set scenario.long_walk_duration_s=1e7",
             ["simulate", "--set", "scenario.long_walk_duration_s=1e7", "--out", str(d / "sim1")],
             absent=(d / "sim1",), must=("long_walk_duration_s",)))
    add(Case("bomb: simulate --scenario long-walk --set scenario.long_walk_duration_s=1e7",
             ["simulate", "--scenario", "long-walk", "--set", "scenario.long_walk_duration_s=1e7", "--out",
              str(d / "sim2")], absent=(d / "sim2",)))
    add(Case("bomb: simulate --set sensors.camera.rate_hz=1e12",
             ["simulate", "--set", "sensors.camera.rate_hz=1e12", "--out", str(d / "sim3")], absent=(d / "sim3",),
             must=("1e+12",), must_not=("1000000000000.0",)))
    with zipfile.ZipFile(d / "huge.npz", "w") as z:
        z.writestr("poses.npy", npy_header((10**9, 72)) + b"\0" * 64)
        z.writestr("trans.npy", npy(np.zeros((1, 3))))
        z.writestr("mocap_framerate.npy", npy(np.array(60.0)))
    add(Case("bomb: AMASS npz whose header claims 1e9 x 72 poses",
             ["import", "amass", str(d / "huge.npz"), "--out", str(d / "cap4")], absent=(d / "cap4",)))
    c = tiny("bomb-npz-header")
    dd = load_npz(c / "body.npz")
    with zipfile.ZipFile(c / "body.npz", "w") as z:
        for k, v in dd.items():
            z.writestr(f"{k}.npy", npy_header((10**9, 3)) + b"\0" * 64 if k == "root_translation" else npy(v))
    add(Case("bomb: capture body.npz header claims 1e9 x 3", ["validate", str(c)], must=("body.npz",)))
    c = tiny("bomb-npz-ratio")
    dd = load_npz(c / "camera.npz")
    with zipfile.ZipFile(c / "camera.npz", "w", zipfile.ZIP_DEFLATED, compresslevel=9) as z:
        for k, v in dd.items():
            z.writestr(f"{k}.npy", npy(v))
        with z.open("padding.npy", "w") as fp:
            fp.write(npy_header(((512 << 20) // 8,)))
            zero = bytes(16 << 20)
            for _ in range(32):
                fp.write(zero)
    add(Case("bomb: capture camera.npz with a 512 MiB zero member (deflated)", ["validate", str(c)],
             must=("camera.npz",)))

    # -------------------------------------------------------------- tracebacks that must be messages
    c = tiny("npz-raw-member")
    with zipfile.ZipFile(c / "camera.npz", "a") as z:
        z.writestr("notes.txt", b"hello")
    add(Case("traceback: capture npz member stored raw", ["validate", str(c)], must=("camera.npz", "notes.txt"),
             must_not=("dtype",)))
    d = home("amass-raw")
    with zipfile.ZipFile(d / "raw.npz", "w") as z:
        z.writestr("poses", b"\0" * 64)
        z.writestr("trans.npy", npy(np.zeros((1, 3))))
    add(Case("traceback: AMASS npz member stored raw", ["import", "amass", str(d / "raw.npz"), "--out", str(d / "cap")],
             must=("raw.npz", "poses"), absent=(d / "cap",)))
    c = tiny("deep-meta")
    (c / "meta.json").write_text('{"x": ' + deep + "}")
    add(Case("traceback: 200k nested [ in meta.json", ["validate", str(c)], must=("meta.json",)))
    d = home("deep-hps-cam")
    (d / "cam.json").write_text('{"0": ' + deep + "}")
    add(Case("traceback: 200k nested [ in HPS camera JSON",
             ["import", "hps", str(pkl), str(d / "cam.json"), "--out", str(d / "cap")], must=("cam.json",),
             absent=(d / "cap",)))
    d = home("deep-ireplica")
    (d / "door.json").write_text(deep)
    (d / "motion.json").write_text(deep)
    add(Case("traceback: 200k nested [ in iReplica object JSON",
             ["import", "ireplica", str(d / "door.json"), str(ir_mot), "--model", str(ir_model), "--out",
              str(d / "cap1")], must=("door.json",), absent=(d / "cap1",)))
    add(Case("traceback: 200k nested [ in iReplica motion JSON",
             ["import", "ireplica", str(ir_obj), str(d / "motion.json"), "--model", str(ir_model), "--out",
              str(d / "cap2")], must=("motion.json",), absent=(d / "cap2",)))
    d = home("deep-bvh")
    db = deep_bvh(d / "deep.bvh")
    add(Case("traceback: BVH with 5000 nested joints (import bvh)",
             ["import", "bvh", str(db), "--out", str(d / "cap1")], must=("deep.bvh",), absent=(d / "cap1",)))
    add(Case("traceback: BVH with 5000 nested joints (simulate --motion)",
             ["simulate", "--motion", str(db), "--out", str(d / "sim")], must=("deep.bvh",), absent=(d / "sim",)))
    add(Case("traceback: BVH with 5000 nested joints (import tum --body)",
             ["import", "tum", str(t_txt), "--body", str(db), "--out", str(d / "cap2")], must=("deep.bvh",),
             absent=(d / "cap2",)))
    d = home("binary-config")
    (d / "bin.toml").write_bytes(bytes(range(256)) * 4)
    add(Case("traceback: binary --config (simulate)", ["simulate", "--config", str(d / "bin.toml"), "--out",
                                                       str(d / "sim")], must=("bin.toml",), absent=(d / "sim",)))
    add(Case("traceback: binary --config (run)", ["run", str(master), "--config", str(d / "bin.toml"), "--out",
                                                  str(d / "res")], must=("bin.toml",), absent=(d / "res",)))
    rng = np.random.default_rng(7)
    d = home("aria-random")
    m1 = d / "mps1"
    m1.mkdir()
    (m1 / "closed_loop_trajectory.csv").write_bytes(rng.bytes(4000))
    add(Case("traceback: random bytes as Aria closed_loop_trajectory.csv",
             ["import", "aria", str(m1), "--body", str(body_bvh), "--out", str(d / "cap1")],
             must=("closed_loop_trajectory.csv",), absent=(d / "cap1",)))
    m2 = d / "mps2"
    m2.mkdir()
    aria_csv(m2 / "closed_loop_trajectory.csv", n=200)
    (m2 / "global_points.csv.gz").write_bytes(rng.bytes(4000))
    add(Case("traceback: random bytes as Aria global_points.csv.gz",
             ["import", "aria", str(m2), "--body", str(body_bvh), "--opt", "scale=0.01", "--out", str(d / "cap2")],
             must=("global_points.csv.gz",), absent=(d / "cap2",)))
    m3 = d / "mps3"
    m3.mkdir()
    aria_csv(m3 / "closed_loop_trajectory.csv", n=200)
    (m3 / "global_points.csv.gz").write_bytes(gzip.compress(rng.bytes(4000)))
    add(Case("traceback: gzip of random bytes as Aria global_points.csv.gz",
             ["import", "aria", str(m3), "--body", str(body_bvh), "--opt", "scale=0.01", "--out", str(d / "cap3")],
             must=("global_points.csv.gz",), absent=(d / "cap3",)))
    m4 = d / "mps4"
    m4.mkdir()
    (m4 / "closed_loop_trajectory.csv").write_bytes(b"\xff\xfe" + "tracking_timestamp_us\n".encode("utf-16-le"))
    add(Case("traceback: UTF-16 bytes as Aria closed_loop_trajectory.csv",
             ["import", "aria", str(m4), "--body", str(body_bvh), "--out", str(d / "cap4")],
             must=("closed_loop_trajectory.csv",), absent=(d / "cap4",)))
    d = home("opts")
    for opt, word in (("scale=-1", "--opt scale"), ("scale=abc", "--opt scale"), ("up=x", "up"),
                      ("height_m=-1", "--opt height_m"), ("height_m=tall", "--opt height_m"),
                      ("scale=nan", "--opt scale"), ("scale=inf", "--opt scale")):
        add(Case(f"traceback: import tum --opt {opt}",
                 ["import", "tum", str(t_txt), "--body", str(body_bvh), "--opt", opt, "--out", str(d / "cap")],
                 must=(word,), absent=(d / "cap",)))
    add(Case("traceback: import amass --opt height_m=tall",
             ["import", "amass", str(amass(d / "ok.npz")), "--opt", "height_m=tall", "--out", str(d / "cap")],
             must=("--opt height_m",), absent=(d / "cap",)))
    add(Case("traceback: import bvh --opt scale=-1",
             ["import", "bvh", str(body_bvh), "--opt", "scale=-1", "--out", str(d / "cap")],
             must=("--opt scale",), absent=(d / "cap",)))
    p300 = np.zeros((10, 72))
    p300[4, 5] = 1e300
    add(Case("traceback: AMASS poses of 1e300",
             ["import", "amass", str(amass(d / "big.npz", n=10, poses=p300)), "--out", str(d / "cap")],
             must=("big.npz", "poses", "frame 4"), absent=(d / "cap",)))
    d = home("sim-args")
    add(Case("traceback: simulate --seed -1", ["simulate", "--seed", "-1", "--out", str(d / "s1")],
             must=("--seed",), absent=(d / "s1",)))
    add(Case("traceback: simulate --seed 2**32", ["simulate", "--seed", str(2**32), "--out", str(d / "s2")],
             must=("--seed",), absent=(d / "s2",)))
    add(Case("traceback: demo --seed -1", ["demo", "--seed", "-1", "--solvers", "hps", "--out", str(d / "demo")],
             must=("--seed",), absent=(d / "demo",)))
    one = d / "one.txt"
    one.write_text("1311868163.8697 0 0 0 0 0 0 1\n")
    add(Case("traceback: simulate --truth tum:FILE with one line",
             ["simulate", "--truth", f"tum:{one}", "--out", str(d / "s3")], must=("one.txt",), absent=(d / "s3",)))
    add(Case("message: simulate --truth tum:MISSING",
             ["simulate", "--truth", f"tum:{d / 'nope.txt'}", "--out", str(d / "s4")], must=("nope.txt",),
             absent=(d / "s4",)))
    add(Case("message: simulate --truth tum:FILE --scenario open-door",
             ["simulate", "--truth", f"tum:{tum(d / 'walk100.txt', n=100)}", "--scenario", "open-door", "--out",
              str(d / "s5")], must=("--truth", "--scenario"), absent=(d / "s5",)))

    # -------------------------------------------------------------- contacts, physical ranges
    c = tiny("contacts-2000")
    dt = 1 / 60
    iv = [{"object": OBJECT_NAME, "start": 0.1 + i * dt / 3, "end": 0.1 + (i + 1) * dt / 3, "hands": "both"}
          for i in range(2000)]
    (c / "contacts.json").write_text(json.dumps({"intervals": iv}))
    add(Case("solver: 2000 adjacent contacts shorter than a body frame (validate)", ["validate", str(c)],
             must=("contacts.json",)))
    add(Case("solver: 2000 adjacent contacts shorter than a body frame (run graph)",
             ["run", str(c), "--solver", "graph", "--out", str(c.parent / "r")], must=("contacts.json",),
             absent=(c.parent / "r",)))
    c = tiny("root-1e30")
    tr = load_npz(c / "body.npz")["root_translation"]
    tr[7, 0] = 1e30
    rewrite_npz(c / "body.npz", root_translation=tr)
    add(Case("range: root_translation 1e30 at one frame (validate)", ["validate", str(c)],
             must=("body.npz", "root_translation", "frame 7")))
    for solver in ("hps", "graph"):
        add(Case(f"range: root_translation 1e30 (run {solver})",
                 ["run", str(c), "--solver", solver, "--out", str(c.parent / f"r-{solver}")],
                 must=("root_translation",), absent=(c.parent / f"r-{solver}",)))
    for label, t0, step in (("frame step 1e-320", 0.0, 1e-320), ("frame time 1e300", 1e300, 1 / 60),
                            ("100 kHz body rate", 0.0, 1e-5), ("0.5 Hz body rate", 0.0, 2.0)):
        c = tiny("times-" + label.replace(" ", "-"))
        rewrite_npz(c / "body.npz", t=t0 + step * np.arange(121))
        add(Case(f"range: body {label}", ["validate", str(c)], must=("body.npz",)))
    c = tiny("camera-rate")
    t = load_npz(c / "camera.npz")["t"]
    rewrite_npz(c / "camera.npz", t=t[0] + 1e-5 * np.arange(len(t)))
    add(Case("range: camera at 100 kHz", ["validate", str(c)], must=("camera.npz",)))
    d = home("import-rates")
    for r in ("0", "0.5", "1e5", "nan", "-30"):
        add(Case(f"range: import hps --rate-hz {r}",
                 ["import", "hps", str(pkl), "--rate-hz", r, "--out", str(d / "cap")], must=("--rate-hz",),
                 absent=(d / "cap",)))
    add(Case("range: import amass with mocap_framerate 1e6",
             ["import", "amass", str(amass(d / "fast.npz", mocap_framerate=1e6)), "--out", str(d / "cap")],
             must=("fast.npz", "mocap_framerate"), absent=(d / "cap",)))
    far = d / "far.txt"
    far.write_text("0 0 0 0 0 0 0 1\n1 1e300 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n")
    add(Case("range: TUM coordinate of 1e300",
             ["import", "tum", str(far), "--body", str(body_bvh), "--out", str(d / "cap")],
             must=("far.txt", "line 2"), absent=(d / "cap",)))

    # -------------------------------------------------------------- accepted though wrong
    c = tiny("version-float")
    edit_json(c / "meta.json", lambda m: m.update(version=1.0))
    add(Case('wrong: "version": 1.0', ["validate", str(c)], must=("meta.json", "version")))
    c = tiny("name-object")
    edit_json(c / "meta.json", lambda m: m.update(name={"a": 1}))
    add(Case("wrong: name that is an object", ["validate", str(c)], must=("meta.json", "name")))
    c = tiny("object-symlink")
    outside = c.parent / "elsewhere"
    (c / box).rename(outside)
    (c / box).symlink_to(outside, target_is_directory=True)
    add(Case("wrong: objects/<name> symlink leading outside", ["validate", str(c)], must=(box, "outside")))
    c = tiny("model-symlink")
    outside = c.parent / "model.ply"
    (c / box / "model.ply").rename(outside)
    (c / box / "model.ply").symlink_to(outside)
    add(Case("wrong: model file symlink leading outside", ["validate", str(c)], must=("model.ply", "outside")))
    c = tiny("complex-poses")
    rewrite_npz(c / "camera.npz", T_world_camera=load_npz(c / "camera.npz")["T_world_camera"].astype(np.complex128))
    add(Case("wrong: complex-valued camera poses", ["validate", str(c)], must=("camera.npz", "T_world_camera")))
    c = tiny("complex-body")
    rewrite_npz(c / "body.npz", local_rotvec=load_npz(c / "body.npz")["local_rotvec"].astype(np.complex64))
    add(Case("wrong: complex-valued body rotations", ["validate", str(c)], must=("body.npz",)))
    d = home("complex-amass")
    add(Case("wrong: complex-valued AMASS poses",
             ["import", "amass", str(amass(d / "c.npz", n=10, poses=np.zeros((10, 72), complex))), "--out",
              str(d / "cap")], must=("c.npz", "poses"), absent=(d / "cap",)))

    # -------------------------------------------------------------- messages naming the right thing
    for solver in ("hps", "graph"):
        c = tiny(f"no-camera-{solver}")
        (c / "camera.npz").unlink()
        add(Case(f"message: run --solver {solver} on a capture without camera.npz",
                 ["run", str(c), "--solver", solver, "--out", str(c.parent / "r")], must=("camera.npz",),
                 must_not=("confidence >= 0.5",), absent=(c.parent / "r",)))
    add(Case("message: evaluate against the wrong capture",
             ["evaluate", str(res), "--capture", str(other), "--out", str(work / "cases" / "wrong-metrics.json")],
             wave=2, must=("is not the capture", "--capture"), absent=(work / "cases" / "wrong-metrics.json",)))
    c = tiny("fifo-meta")
    (c / "meta.json").unlink()
    os.mkfifo(c / "meta.json")
    add(Case("message: a FIFO as meta.json", ["validate", str(c)], timeout=30, must=("meta.json", "FIFO"),
             must_not=("found a folder",)))
    c = tiny("devzero-meta")
    (c / "meta.json").unlink()
    (c / "meta.json").symlink_to("/dev/zero")
    add(Case("message: /dev/zero as meta.json", ["validate", str(c)], timeout=30, must=("meta.json",),
             must_not=("found a folder",)))
    c = tiny("devzero-body")
    (c / "body.npz").unlink()
    (c / "body.npz").symlink_to("/dev/zero")
    add(Case("message: /dev/zero as body.npz", ["validate", str(c)], timeout=30, must=("body.npz",)))
    d = home("devzero-import")
    (d / "zero.pkl").symlink_to("/dev/zero")
    add(Case("message: /dev/zero as an HPS pickle", ["import", "hps", str(d / "zero.pkl"), "--out", str(d / "cap")],
             timeout=30, must=("zero.pkl",), absent=(d / "cap",)))
    os.mkfifo(d / "pipe.txt")
    add(Case("message: a FIFO as a TUM file",
             ["import", "tum", str(d / "pipe.txt"), "--body", str(body_bvh), "--out", str(d / "cap")],
             timeout=30, must=("pipe.txt",), absent=(d / "cap",)))
    c = tiny("long-name")
    long = "o" * 250
    (c / box).rename(c / "objects" / long)
    edit_json(c / "contacts.json", lambda m: m["intervals"][0].update(object=long))
    (c / "gt" / "objects" / f"{OBJECT_NAME}.npz").unlink()
    add(Case("message: a 250-character object name (validate)", ["validate", str(c)],
             must=("250",), must_not=("File name too long",)))
    d = home("long-name-import")
    add(Case("message: import ireplica --opt object_name=<250 chars>",
             ["import", "ireplica", str(ir_obj), str(ir_mot), "--model", str(ir_model), "--opt",
              f"object_name={long}", "--out", str(d / "cap")], must=("object_name",),
             must_not=("File name too long",),
             absent=(d / "cap",)))
    add(Case("message: import ireplica without --model",
             ["import", "ireplica", str(ir_obj), str(ir_mot), "--out", str(d / "cap2")], must=("--model",),
             must_not=("model=PATH", "a dict name"), absent=(d / "cap2",)))
    add(Case("message: import tum without --body", ["import", "tum", str(t_txt), "--out", str(d / "cap3")],
             must=("--body", "holds no body motion"), must_not=("hold no body",), absent=(d / "cap3",)))
    add(Case("message: import aria without --body", ["import", "aria", str(mps2), "--out", str(d / "cap4")],
             must=("--body",), absent=(d / "cap4",)))
    add(Case("message: run --solver nope", ["run", str(master), "--solver", "nope", "--out", str(d / "r")],
             must=("nope",), absent=(d / "r",)))
    add(Case("message: run --set unknown.key=1", ["run", str(master), "--solver", "hps", "--set", "unknown.key=1",
                                                  "--out", str(d / "r")], must=("'unknown'",), absent=(d / "r",)))
    add(Case("message: run --solver hps --set camera.kernel=huber (a graph key)",
             ["run", str(master), "--solver", "hps", "--set", "camera.kernel=huber", "--out", str(d / "r")],
             must=("'camera'",), absent=(d / "r",)))
    nan_res = home("export-nothing") / "res"

    def nan_objects(dest=nan_res) -> None:
        shutil.copytree(res, dest)
        z = dict(np.load(dest / "trajectory.npz"))
        for k in [k for k in z if k.startswith("object.")]:
            z[k] = np.full_like(z[k], np.nan)
        np.savez(dest / "trajectory.npz", **z)
    add(Case("message: an export that writes nothing",
             ["export", str(nan_res), "--to", "ireplica", "--out", str(nan_res.parent / "e")], wave=2,
             pre=nan_objects, absent=(nan_res.parent / "e",)))
    lost = home("export-capture-gone") / "res"

    def capture_gone(dest=lost) -> None:
        shutil.copytree(res, dest)
        edit_json(dest / "stats.json", lambda m: m.get("stats", m).update(capture_path=str(dest.parent / "gone")))
    add(Case("message: export --to ply whose capture cannot be found",
             ["export", str(lost), "--to", "ply", "--out", str(lost.parent / "e")], wave=2, pre=capture_gone,
             must=("--capture",), must_not=("capture=",), absent=(lost.parent / "e",)))
    if heavy:
        def bench_result() -> list[str]:
            hits = sorted((bench_dir / "results").glob("*/hps"))
            if not hits:
                raise RuntimeError(f"no hps result under {bench_dir}/results (bench case failed?)")
            return ["export", str(hits[0]), "--to", "ply", "--out", str(work / "cases" / "bench-ply")]
        add(Case("export of a bench result without --capture", bench_result, expect=(0,), wave=2, timeout=120))
    add(Case("message: export --to nope", ["export", str(res), "--to", "nope", "--out", str(work / "cases" / "xn")],
             wave=2, must=("nope",), absent=(work / "cases" / "xn",)))
    add(Case("message: export --frames 1,x", ["export", str(res), "--to", "ply", "--frames", "1,x", "--out",
                                              str(work / "cases" / "xf")], wave=2, must=("--frames",),
             absent=(work / "cases" / "xf",)))
    add(Case("message: demo --solvers graph,nope", ["demo", "--solvers", "graph,nope", "--out",
                                                   str(work / "cases" / "demo-nope")],
             must=("nope",), absent=(work / "cases" / "demo-nope",)))
    add(Case("message: demo --solvers ''", ["demo", "--solvers", "", "--out", str(work / "cases" / "demo-empty")],
             must=("--solvers",), absent=(work / "cases" / "demo-empty",)))
    add(Case("message: bench --suite nope", ["bench", "--suite", "nope", "--no-plots", "--no-drift", "--out",
                                            str(work / "cases" / "bench-nope")], must=("nope",),
             absent=(work / "cases" / "bench-nope",)))
    add(Case("message: bench --solvers graph,nope", ["bench", "--suite", "tiny", "--solvers", "graph,nope",
                                                    "--no-plots", "--no-drift", "--out",
                                                    str(work / "cases" / "bench-nope2")], must=("nope",),
             absent=(work / "cases" / "bench-nope2",)))
    add(Case("message: bench scaling --frames 1", ["bench", "scaling", "--frames", "1", "--solvers", "graph",
                                                  "--out", str(work / "cases" / "sc1")], must=("--frames",),
             absent=(work / "cases" / "sc1",)))
    add(Case("message: bench scaling --frames 1e9", ["bench", "scaling", "--frames", "1000000000", "--solvers",
                                                    "graph", "--out", str(work / "cases" / "sc2")],
             must=("--frames",), absent=(work / "cases" / "sc2",)))
    add(Case("message: bench --set graph.nope.key=1", ["bench", "--suite", "tiny", "--solvers", "graph", "--set",
                                                      "graph.nope.key=1", "--no-plots", "--no-drift", "--out",
                                                      str(work / "cases" / "bench-set")], must=("nope.key",),
             absent=(work / "cases" / "bench-set",)))

    # -------------------------------------------------------------- clocks of imported captures
    d = home("clocks")
    mclk = d / "mps"
    mclk.mkdir()
    aria_csv(mclk / "closed_loop_trajectory.csv", n=3000)
    add(Case("clocks: import aria (camera from 149.2 s) --body BVH (0..3 s)",
             ["import", "aria", str(mclk), "--body", str(body_bvh), "--opt", "scale=0.01", "--out", str(d / "aria")],
             expect=(0,), wave=0, must=("clocks",)))
    add(Case("clocks: validate the imported aria capture (overlap)", ["validate", str(d / "aria")], expect=(0,),
             wave=2, must=("overlap",), must_not=("WARNING",)))
    add(Case("clocks: import aria --opt align_clocks=false",
             ["import", "aria", str(mclk), "--body", str(body_bvh), "--opt", "scale=0.01", "--opt",
              "align_clocks=false", "--out", str(d / "aria-raw")], expect=(0,), wave=0, must=("warning",)))
    add(Case("clocks: validate the raw-clock aria capture (no overlap)", ["validate", str(d / "aria-raw")],
             expect=(0,), wave=2, must=("overlap", "WARNING")))
    add(Case("clocks: import tum (UNIX times, 6 s) --body BVH (3 s)",
             ["import", "tum", str(tum(d / "long.txt", n=61)), "--body", str(body_bvh), "--opt", "scale=0.01",
              "--out", str(d / "tum")], expect=(0,), wave=0, must=("warning",)))
    add(Case("clocks: validate the imported tum capture (overlap)", ["validate", str(d / "tum")], expect=(0,),
             wave=2, must=("overlap",)))

    # -------------------------------------------------------------- help
    def help_has(*words) -> Callable:
        return lambda p: [f"help lacks {w!r}" for w in words if w not in re.sub(r"\s+", " ", p.stdout)]

    def described(p) -> list[str]:
        parts = p.stdout.split("\n\n")
        return [] if len(parts) > 2 and not parts[1].lstrip().startswith(("positional", "options")) \
            else ["no description between usage and the arguments"]
    add(Case("help: evaluate --help", ["evaluate", "--help"], expect=(0,), post=described))
    add(Case("help: demo --help (seed)", ["demo", "--help"], expect=(0,),
             post=lambda p: [] if re.search(r"--seed SEED\s+\S", p.stdout) else ["--seed has no help"]))
    add(Case("help: bench --help (defaults of --frames/--repeats)", ["bench", "--help"], expect=(0,),
             post=help_has("(default 1000,4000", "(default 3)")))
    for cmd in ("run", "import", "export", "validate", "simulate"):
        add(Case(f"help: {cmd} --help", [cmd, "--help"], expect=(0,)))

    def sim_example() -> list[str]:
        h = subprocess.run([sys.executable, "-m", "hops_graph.cli", "simulate", "--help"], capture_output=True,
                           text=True, env=dict(os.environ, COLUMNS="400")).stdout
        m = re.search(r"e\.g\.\s+(\S+=\S+)", h)
        if not m:
            raise RuntimeError("no 'e.g. KEY=VALUE' in simulate --help")
        return ["simulate", "--set", m.group(1), "--set", "scenario.rate_hz=nan", "--out", str(work / "cases" / "ex")]
    add(Case("help: the --set example of simulate --help is a valid key (then rate_hz=nan is refused)",
             sim_example, must=("scenario.rate_hz",), must_not=("unknown",), absent=(work / "cases" / "ex",)))

    def run_examples() -> list[str]:
        return ["run", str(master), "--solver", "hops", "--set", "head_tape.mode=converged", "--set",
                "head_tape.iterations=-5", "--out", str(work / "cases" / "rx")]
    add(Case("help: the hops --set example of run --help is valid (then iterations=-5 is refused)", run_examples,
             must=("head_tape.iterations",), must_not=("unknown",), absent=(work / "cases" / "rx",)))
    return cases


# ----------------------------------------------------------------------------- report
def _cell(s: str, n: int = 300) -> str:
    s = s.replace("|", "\\|").replace("\n", " ")
    return s if len(s) <= n else s[: n - 3] + "..."


def report(outcomes: list[Outcome], path: Path, work: Path, slow_s: float) -> int:
    base = next((o for o in outcomes if o.case.name.startswith("baseline")), None)
    base_cpu = base.cpu_s if base else 0.0
    for o in outcomes:
        if 2 in o.case.expect and o.rc == 2 and o.cpu_s > base_cpu + slow_s:
            o.problems.append(f"slow refusal: {o.cpu_s:.1f} s CPU, baseline {base_cpu:.1f} s")
    fails = [o for o in outcomes if o.problems]
    lines = ["# hops-graph: bad inputs and misuses of issue 10, end to end", "",
             f"{len(outcomes)} cases, {len(fails)} failing. Work folder: `{work}`. Each case: "
             "`python -m hops_graph.cli ...` in its own process under RLIMIT_AS and a timeout. seconds = wall "
             f"(CPU); the baseline (a plain validate: interpreter and imports) takes {base_cpu:.1f} s CPU. "
             "Commands use the work folder's paths; `exit` 2 is a refusal, 130 an interrupt.", "",
             "| case | command | exit | seconds | message | verdict |", "|---|---|---|---|---|---|"]
    for o in outcomes:
        verdict = "FAIL: " + "; ".join(o.problems) if o.problems else "ok"
        if o.note:
            verdict += f" ({o.note})"
        rc = "hang" if o.timed_out else str(o.rc)
        cmd = "hops-graph " + shlex.join(o.argv).replace(str(work) + "/", "")
        lines.append(f"| {_cell(o.case.name, 120)} | `{_cell(cmd, 200)}` | {rc} | {o.wall_s:.1f} ({o.cpu_s:.1f}) | "
                     f"{_cell(o.message)} | {_cell(verdict, 400)} |")
    lines += ["", f"## Failures ({len(fails)})", ""]
    for o in fails:
        lines += [f"- **{o.case.name}**: {'; '.join(o.problems)}", f"  - message: `{_cell(o.message, 600)}`",
                  f"  - reproduce: `{o.command()}`"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return 1 if fails else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="/tmp/bad_inputs/bad_inputs.md", help="Markdown report to write")
    ap.add_argument("--work", default="/tmp/bad_inputs/work",
                    help="work folder for the cases (emptied first when it is one of this script's)")
    ap.add_argument("--jobs", type=int, default=2, help="cases run at once (default 2)")
    ap.add_argument("--memory-gib", type=float, default=3.0, help="RLIMIT_AS of each case, GiB (default 3)")
    ap.add_argument("--slow-s", type=float, default=8.0,
                    help="a refusal costing more CPU seconds than the baseline plus this fails (default 8)")
    ap.add_argument("--only", default=None, help="comma-separated words: run the cases whose name holds one")
    ap.add_argument("--no-heavy", action="store_true", help="skip bench tiny and bench scaling")
    args = ap.parse_args(argv)

    work = Path(args.work)
    if work.exists():
        if not (work / MARKER).exists():
            ap.error(f"{work} exists and is not a work folder of this script; give another --work")
        shutil.rmtree(work)
    work.mkdir(parents=True)
    (work / MARKER).write_text("tools/bad_inputs.py\n")
    t0 = time.perf_counter()
    cases = build_cases(work, heavy=not args.no_heavy)
    if args.only:
        words = [w.strip().lower() for w in args.only.split(",") if w.strip()]
        cases = [c for c in cases if c.wave == 0 and c.name.startswith(("baseline", "producer"))
                 or any(w in c.name.lower() for w in words)]
    print(f"{len(cases)} cases built in {time.perf_counter() - t0:.1f} s in {work}", flush=True)
    memory = int(args.memory_gib * 1024**3)
    lock = threading.Lock()
    done: dict[int, Outcome] = {}

    def one(i: int) -> None:
        o = run_case(cases[i], memory, work)
        with lock:
            done[i] = o
            state = "FAIL" if o.problems else "ok"
            print(f"[{len(done):3d}/{len(cases)}] {state:4s} {o.rc!s:>4} {o.wall_s:6.1f}s  {cases[i].name}",
                  flush=True)

    # wave 0 (producers, heavy first) alongside wave 1; wave 2 once wave 0 is done
    order0 = sorted((i for i, c in enumerate(cases) if c.wave == 0), key=lambda i: not cases[i].heavy)
    order1 = [i for i, c in enumerate(cases) if c.wave == 1]
    order2 = [i for i, c in enumerate(cases) if c.wave == 2]
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        f0 = [pool.submit(one, i) for i in order0]
        f1 = [pool.submit(one, i) for i in order1]
        for f in f0:
            f.result()
        f2 = [pool.submit(one, i) for i in order2]
        for f in f1 + f2:
            f.result()
    outcomes = [done[i] for i in range(len(cases))]
    rc = report(outcomes, Path(args.out), work, args.slow_s)
    n_fail = sum(bool(o.problems) for o in outcomes)
    print(f"{len(outcomes)} cases, {n_fail} failing, {time.perf_counter() - t0:.0f} s; wrote {args.out}")
    return rc


if __name__ == "__main__":
    sys.exit(main())

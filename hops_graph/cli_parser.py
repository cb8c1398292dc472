"""The ``hops-graph`` argument parser: one function per command, each adding its sub-parser.

Imports nothing but :mod:`argparse`, so that ``hops-graph --help`` answers at once; the command
functions are given by :mod:`hops_graph.cli` (``handlers``: command name -> function).
"""
from __future__ import annotations

import argparse
from typing import Callable

Handler = Callable[[argparse.Namespace], int]


def _add_force(s: argparse.ArgumentParser, kind: str) -> None:
    """``--force``: replace ``--out`` when it is a folder of ``kind`` written before, nothing else."""
    article = "an" if kind[0] in "aeiou" else "a"
    s.add_argument("--force", action="store_true",
                   help=f"replace --out if it is {article} {kind} folder written before (never any other folder)")


def _add_validate(sub, func: Handler) -> None:
    s = sub.add_parser("validate", help="check a capture folder against the format and summarize it",
                       description="Validate a capture folder (format version 1) and print a summary. "
                                   "Exits 2 with one line naming the file, key and frame on the first fault.")
    s.add_argument("capture", help="capture folder")
    s.set_defaults(func=func)


def _add_simulate(sub, func: Handler) -> None:
    s = sub.add_parser("simulate", help="simulate a capture (with gt/) of a scenario",
                       description="Simulate a person interacting with objects in a furnished room and "
                                   "the sensors that saw it; writes a complete capture folder with gt/.")
    s.add_argument("--scenario", default=None,
                   help="drag-chair, push-table, open-door, two-objects, long-walk (default drag-chair; "
                        "not with --truth, which drives its own cart-pushing walk)")
    s.add_argument("--seed", type=int, default=0, help="random seed, 0 to 2**32-1 (same seed, same capture; default 0)")
    s.add_argument("--out", required=True, help="capture folder to write")
    s.add_argument("--motion", default=None, metavar="FILE.bvh", help="drive the body with a real BVH clip")
    s.add_argument("--truth", default=None, metavar="aria:PATH|tum:PATH",
                   help="the head follows a real recorded trajectory (Aria closed loop, TUM file); a body "
                        "is fitted under it and pushes a cart on the path")
    s.add_argument("--config", default=None, metavar="FILE", help="TOML file of simulator settings")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one setting, e.g. sensors.camera.outlier_rate=0.3 (repeatable)")
    _add_force(s, "capture")
    s.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    s.set_defaults(func=func)


def _add_run(sub, func: Handler) -> None:
    s = sub.add_parser("run", help="solve a capture with one solver and write the result folder",
                       description="Solve a capture (graph, graph-window, hops, hps, hps-vol) and write trajectory.npz, TUM files, "
                                   "config.toml, stats.json and, when the capture has gt/, metrics.json.")
    s.add_argument("capture", help="capture folder")
    s.add_argument("--solver", default="graph", help="graph (default), graph-window, hops, hps, hps-vol")
    s.add_argument("--out", required=True, help="result folder to write (a new or empty folder)")
    _add_force(s, "result")
    s.add_argument("--config", default=None, metavar="FILE", help="TOML file of solver settings")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one setting, e.g. camera.kernel=huber (graph) or head_tape.mode=converged (hops); repeatable")
    s.set_defaults(func=func)


def _add_import(sub, func: Handler) -> None:
    s = sub.add_parser("import", help="assemble a capture from recordings in other formats",
                       description="hops-graph import KIND SOURCE... --out CAPTURE: kinds hps (IMU pickle, camera "
                                   "JSON, scene cloud), ireplica (anchor and motion JSON), aria (MPS CSVs), tum "
                                   "(TUM trajectory as camera stream), bvh, amass (npz). Says which streams the "
                                   "sources lack; a capture without camera is valid, solving it is not.")
    s.add_argument("kind", help="hps, ireplica, aria, tum, bvh or amass")
    s.add_argument("sources", nargs="+", help="source files or folders")
    s.add_argument("--out", required=True, help="capture folder to write")
    s.add_argument("--body", default=None,
                   help="body motion file for kinds without one (.bvh, AMASS .npz, HPS .pkl, iReplica .json)")
    s.add_argument("--rate-hz", dest="rate_hz", type=float, default=None, help="body rate of the source, Hz")
    s.add_argument("--camera-rate-hz", dest="camera_rate_hz", type=float, default=None,
                   help="camera localization rate of the source, Hz")
    s.add_argument("--up", default=None, choices=("y", "z"), help="the source's up axis")
    s.add_argument("--model", default=None,
                   help="object model file (mesh or points), one for every object; several: --opt model.NAME=FILE")
    s.add_argument("--name", default=None, help="capture name (default: the output folder's name)")
    s.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                   help="any other importer option, repeatable: scale=METRES_PER_UNIT, height_m=M, scene_up=y|z, "
                        "max_dist_std_m=M, camera_time_offset_s=S, align_clocks=false (keep the sources' raw "
                        "times; by default tum and aria camera clocks are shifted to start with the body), "
                        "role.ROLE=JOINT, model.NAME=FILE, object_name=NAME, motion=static|floor|hinge "
                        "(which apply depends on KIND; see hops_graph.io.importers)")
    _add_force(s, "capture")
    s.set_defaults(func=func)


def _add_export(sub, func: Handler) -> None:
    s = sub.add_parser("export", help="write a result in standard formats: tum, bvh, ply, ireplica",
                       description="hops-graph export RESULT --to tum|bvh|ply|ireplica [--out DIR]: TUM files of "
                                   "head, root and objects (evo reads them), a BVH of the refined body (Blender, "
                                   "game engines), PLY of the objects and body at chosen frames, iReplica JSON of "
                                   "per-frame object poses.")
    s.add_argument("result", help="result folder")
    s.add_argument("--to", required=True, help="tum, bvh, ply or ireplica")
    s.add_argument("--out", default=None, help="output folder (default RESULT/export-FORMAT)")
    s.add_argument("--frames", default=None, help="ply: comma-separated body frames")
    s.add_argument("--capture", default=None,
                   help="the capture (object models; default: the one the result names, or one found "
                        "in the demo or bench folder around the result)")
    _add_force(s, "export")
    s.set_defaults(func=func)


def _add_evaluate(sub, func: Handler) -> None:
    s = sub.add_parser("evaluate", help="recompute metrics.json of a result folder against a capture",
                       description="Recompute the measures of a result folder (head and root ATE, MPJPE, "
                                   "object error, contact gap, ...) against the ground truth of the capture it "
                                   "was solved on, and write them as JSON (default RESULT/metrics.json).")
    s.add_argument("result", help="result folder")
    s.add_argument("--capture", required=True, help="capture folder with gt/ (the one the result was solved on)")
    s.add_argument("--out", default=None, help="metrics file to write (default RESULT/metrics.json)")
    s.add_argument("--force", action="store_true", help="replace an existing metrics file")
    s.set_defaults(func=func)


def _add_bench(sub, func: Handler) -> None:
    s = sub.add_parser("bench", help="every solver on a suite of captures: tables, plots, drift cases; or scaling",
                       description="hops-graph bench [--suite quick|standard|tiny|robustness] --out DIR: every solver on "
                                   "every capture of the suite (simulated once into a cache), results.csv/json, "
                                   "summary.md, per-capture plots and the drift-correction cases. "
                                   "hops-graph bench scaling --out DIR: run time and peak memory against "
                                   "capture length.")
    s.add_argument("what", nargs="?", default="suite", choices=("suite", "scaling"),
                   help="suite (default) or scaling")
    s.add_argument("--suite", default="quick", help="tiny, quick (default), standard or robustness")
    s.add_argument("--out", required=True, help="output folder (a new or empty folder)")
    s.add_argument("--force", action="store_true",
                   help="replace --out if it is a bench folder written before (its captures/ cache is kept)")
    s.add_argument("--solvers", default="hps,hps-vol,hops,graph,graph-window",
                   help="comma-separated solver names (default: all five)")
    s.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    s.add_argument("--cache", default=None, help="capture cache folder (default OUT/captures)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="solver config override (repeatable): SOLVER.KEY=VALUE applies to that solver only "
                        "(e.g. graph.camera.kernel=huber); KEY=VALUE to every solver whose config has KEY")
    s.add_argument("--no-plots", action="store_true", help="skip the per-capture PNG plots")
    s.add_argument("--no-drift", action="store_true", help="skip the drift-correction cases")
    s.add_argument("--frames", default="1000,4000,16000,54000",
                   help="scaling: capture lengths in body frames (default 1000,4000,16000,54000)")
    s.add_argument("--repeats", type=int, default=3, help="scaling: runs per point, the median is kept (default 3)")
    s.set_defaults(func=func)


def _add_demo(sub, func: Handler) -> None:
    s = sub.add_parser("demo", help="simulate the default scenario into ./hops-demo, solve it, compare",
                       description="Simulate the default scenario into ./hops-demo/capture, validate it, "
                                   "solve it with every solver and print their measures side by side.")
    s.add_argument("--out", default="hops-demo", help="folder to write (default ./hops-demo)")
    s.add_argument("--force", action="store_true", help="replace --out if it is a demo folder written before")
    s.add_argument("--solvers", default="hps,hps-vol,hops,graph,graph-window",
                   help="comma-separated solvers to run (default: all five)")
    s.add_argument("--scenario", default=None, help="scenario (default drag-chair)")
    s.add_argument("--seed", type=int, default=0, help="simulator seed (default 0)")
    s.set_defaults(func=func)


def _add_diagnose(sub, func: Handler) -> None:
    s = sub.add_parser("diagnose", help="judge a graph result's noise models and calibration (numbers, verdicts, "
                                        "plots)",
                       description="hops-graph diagnose RESULT [--capture CAPTURE] [--out DIR]: re-create the graph "
                                   "solver's final graph of a result folder, and per factor family report the "
                                   "whitened residuals' chi-square per dof (with and without the robust weights), the "
                                   "share beyond 3 sigma, the robust weights, a verdict in words; the calibration's "
                                   "marginal sigmas and observability; with gt/, the NEES of head and object poses. "
                                   "Writes diagnosis.json, summary.txt and PNGs to DIR (default RESULT/diagnosis).")
    s.add_argument("result", help="result folder of hops-graph run --solver graph")
    s.add_argument("--capture", default=None, help="the capture the result was solved on (default: the one it names)")
    s.add_argument("--out", default=None, help="folder to write (default RESULT/diagnosis)")
    _add_force(s, "diagnosis")
    s.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    s.set_defaults(func=func)


def _add_tune(sub, func: Handler) -> None:
    s = sub.add_parser("tune", help="tune any config keys of a solver with Optuna (on the truth or truth-free)",
                       description="hops-graph tune CAPTURES... --space SPACE.toml --objective EXPR --trials N --out DIR: "
                                   "an Optuna study (TPE, seeded, in SQLite so that it resumes and optuna-dashboard "
                                   "opens it) over the config keys of SPACE.toml; each trial solves every capture and "
                                   "scores EXPR (measures such as head_ate_m, e_obj_cm, contact_gap_cm, or the "
                                   "truth-free holdout_camera_m), the mean over the captures. Writes trials.csv, "
                                   "best.toml (loadable by --config), summary.md and plots.")
    s.add_argument("captures", nargs="+", help="capture folders")
    s.add_argument("--solver", default="graph", help="the solver to tune (default graph)")
    s.add_argument("--space", required=True, help="search space TOML: one table per config key (low/high/log or choices)")
    s.add_argument("--objective", required=True, help="expression to minimize, e.g. 'head_ate_m + 0.01*contact_gap_cm'")
    s.add_argument("--trials", type=int, required=True, help="trials in the study (a resumed study counts its own)")
    s.add_argument("--out", required=True, help="tune folder to write (new or empty; --resume to continue one)")
    s.add_argument("--storage", default=None, help="Optuna storage URL (default sqlite:///OUT/study.db)")
    s.add_argument("--study-name", default="hops-graph-tune", help="study name in the storage")
    s.add_argument("--resume", action="store_true", help="continue the study of an existing tune folder")
    s.add_argument("--seed", type=int, default=0, help="sampler and hold-out seed (default 0)")
    s.add_argument("--holdout-every", type=int, default=10,
                   help="holdout_camera_m hides one gated localization in this many (default 10)")
    s.add_argument("--config", default=None, help="base config file of the solver (TOML)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="base config override (repeatable)")
    s.set_defaults(func=func)


_ADDERS = {"validate": _add_validate, "simulate": _add_simulate, "run": _add_run, "import": _add_import, "export": _add_export, "evaluate": _add_evaluate, "bench": _add_bench, "demo": _add_demo,
           "diagnose": _add_diagnose, "tune": _add_tune}


def make_parser(handlers: dict[str, Handler], version: str) -> argparse.ArgumentParser:
    """The ``hops-graph`` parser; every command takes ``-v`` too and runs ``handlers[command]``."""
    p = argparse.ArgumentParser(
        prog="hops-graph",
        description="Human-object interaction capture from a head camera and body IMUs, "
                    "as one GTSAM factor graph (with the HOPS bending solver as the reference).")
    p.add_argument("--version", action="version", version=f"hops-graph {version}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS,
                        help="more log output (-vv: debug)")
    _add = sub.add_parser

    def add_parser(name, **kw):
        return _add(name, parents=[common], **kw)

    sub.add_parser = add_parser  # every command takes -v too
    for name, add in _ADDERS.items():
        add(sub, handlers[name])
    return p

"""The ``hops-graph`` command line: parses arguments and calls the library, nothing more.

Heavy modules (numpy, GTSAM, Open3D, the simulator) are imported inside each command so that
``hops-graph --help`` answers at once. Every error the project raises on purpose
(:class:`~hops_graph.errors.HopsError`) is printed as one line on stderr with exit code 2.
"""
from __future__ import annotations

import argparse
import logging
import sys

log = logging.getLogger("hops_graph")

EXIT_USAGE = 2


def _cmd_validate(args: argparse.Namespace) -> int:
    from .capture import read_capture
    from .summary import format_summary, summarize_capture

    cap = read_capture(args.capture)
    print(format_summary(summarize_capture(cap)))
    return 0


def _sim_config(args: argparse.Namespace):
    from . import config as cfgmod
    from .sim import SimConfig

    return cfgmod.resolve(SimConfig(), args.config, args.set)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .capture import read_capture
    from .sim import simulate_to_folder
    from .summary import format_summary, summarize_capture

    cfg = _sim_config(args)
    if args.truth and args.motion:
        from .errors import ConfigError

        raise ConfigError("--truth and --motion drive the body in two ways; give one of them")
    res = simulate_to_folder(args.out, args.scenario, args.seed, cfg, motion_bvh=args.motion,
                             overwrite=args.force, head_truth=args.truth)
    if not args.quiet:
        print(format_summary(summarize_capture(read_capture(args.out))))
        print(f"wrote {args.out} (truth {res.truth_s:.1f} s, sensors {res.sensors_s:.1f} s)")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .capture import read_capture
    from .pipeline import run_to_folder
    from .sim import DEFAULT_SCENARIO, simulate_to_folder
    from .summary import format_summary, summarize_capture

    scenario = args.scenario or DEFAULT_SCENARIO
    out = Path(args.out)
    cap_dir = out / "capture"
    print(f"hops-graph demo: simulating '{scenario}' (seed {args.seed}) into {cap_dir}/")
    res = simulate_to_folder(cap_dir, scenario, args.seed, overwrite=True)
    cap = read_capture(cap_dir)  # read back: the folder passes the format's validation
    print(format_summary(summarize_capture(cap)))
    print(f"simulated in {res.truth_s + res.sensors_s:.1f} s; the capture passes validation.\n")
    keys = ("head_ate_m", "mpjpe_cm", "e_obj_cm", "contact_gap_cm", "obj_end_pos_cm", "obj_end_rot_deg")
    solvers = [x for x in args.solvers.split(",") if x]
    w = max(8, *(len(x) for x in solvers))
    print(f"{'solver':{w}s} " + " ".join(f"{k:>15s}" for k in keys) + f" {'run time s':>11s}")
    for solver in solvers:
        r = run_to_folder(cap_dir, solver, out / solver)
        m = r.metrics["overall"]
        vals = " ".join(f"{m[k]:15.3f}" if isinstance(m.get(k), (int, float)) else f"{'-':>15s}" for k in keys)
        print(f"{solver:{w}s} {vals} {r.runtime_s:11.1f}")
    print(f"\nresults in {out}/<solver>/ (trajectory.npz, TUM files, config.toml, metrics.json)")
    print(f"next: hops-graph run {cap_dir} --solver graph --set camera.kernel=huber --out my-result")
    return 0


def _print_metrics(metrics: dict | None) -> None:
    if not metrics:
        return
    overall = metrics.get("overall", {})
    keys = ("head_ate_m", "root_ate_m", "mpjpe_cm", "e_obj_cm", "contact_gap_cm", "obj_end_pos_cm",
            "obj_end_rot_deg", "constraint_violation_mm")
    parts = [f"{k}={overall[k]:.3f}" for k in keys if isinstance(overall.get(k), (int, float))]
    print("metrics: " + " ".join(parts))


def _cmd_run(args: argparse.Namespace) -> int:
    from .pipeline import run_to_folder

    res = run_to_folder(args.capture, args.solver, args.out, args.config, args.set)
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in res.stage_times.items())
    print(f"{args.solver} on {res.capture_name}: {stages}; wrote {args.out}")
    _print_metrics(res.metrics)
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .pipeline import evaluate_folder

    metrics = evaluate_folder(args.result, args.capture)
    _print_metrics(metrics)
    print(f"wrote {args.result}/metrics.json")
    return 0


def _parse_opts(items: list[str]) -> dict:
    """``key=value`` strings -> a dict; numbers and true/false are converted."""
    from .errors import ConfigError

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--opt expects key=value, got {item!r}")
        low = value.lower()
        if low in ("true", "false"):
            out[key] = low == "true"
            continue
        for cast in (int, float):
            try:
                out[key] = cast(value)
                break
            except ValueError:
                continue
        else:
            out[key] = value
    return out


def _cmd_import(args: argparse.Namespace) -> int:
    from .io.importers import import_capture

    opts = _parse_opts(args.opt)
    for name in ("body", "rate_hz", "camera_rate_hz", "up", "model", "name"):
        v = getattr(args, name, None)
        if v is not None:
            opts[name] = v
    rep = import_capture(args.kind, args.sources, args.out, overwrite=args.force, **opts)
    for stream, what in rep.streams.items():
        print(f"{stream:10s} {what}")
    for line in rep.missing:
        print(f"missing    {line}")
    print(f"wrote {rep.path}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .io.exporters import export_result

    frames = [int(x) for x in args.frames.split(",")] if args.frames else None
    out = Path(args.out) if args.out else Path(args.result) / f"export-{args.to}"
    files = export_result(args.result, args.to, out, frames=frames, capture=args.capture, overwrite=args.force)
    for f in files:
        print(f)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    solvers = tuple(x for x in args.solvers.split(",") if x)
    if args.what == "scaling":
        from .bench.scaling import run_scaling

        frames = tuple(int(x) for x in args.frames.split(","))
        run_scaling(args.out, solvers=solvers, frames=frames, repeats=args.repeats)
        print(f"wrote {Path(args.out) / 'scaling.md'} and scaling.png")
        return 0
    from .bench.outputs import plot_bench
    from .bench.runner import run_bench

    res = run_bench(args.suite, args.out, solvers=solvers, jobs=args.jobs, cache_dir=args.cache,
                    sets=tuple(args.set), command="hops-graph " + " ".join(sys.argv[1:]))
    if not args.no_plots:
        plot_bench(res, args.cache)
    if not args.no_drift:
        from .bench.drift import run_drift_cases

        run_drift_cases(Path(args.out) / "drift")
    failed = len(res.failures())
    print(f"{len(res.records)} runs ({failed} failed, see the summary); wrote {res.summary_path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(
        prog="hops-graph",
        description="Human-object interaction capture from a head camera and body IMUs, "
                    "as one GTSAM factor graph (with the HOPS bending solver as the reference).")
    p.add_argument("--version", action="version", version=f"hops-graph {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=argparse.SUPPRESS,
                        help="more log output (-vv: debug)")
    _add = sub.add_parser

    def add_parser(name, **kw):
        return _add(name, parents=[common], **kw)

    sub.add_parser = add_parser  # every command takes -v too

    s = sub.add_parser("validate", help="check a capture folder against the format and summarize it",
                       description="Validate a capture folder (format version 1) and print a summary. "
                                   "Exits 2 with one line naming the file, key and frame on the first fault.")
    s.add_argument("capture", help="capture folder")
    s.set_defaults(func=_cmd_validate)

    s = sub.add_parser("simulate", help="simulate a capture (with gt/) of a scenario",
                       description="Simulate a person interacting with objects in a furnished room and "
                                   "the sensors that saw it; writes a complete capture folder with gt/.")
    s.add_argument("--scenario", default="drag-chair",
                   help="drag-chair, push-table, open-door, two-objects, long-walk (default drag-chair)")
    s.add_argument("--seed", type=int, default=0, help="random seed (same seed, same capture)")
    s.add_argument("--out", required=True, help="capture folder to write")
    s.add_argument("--motion", default=None, metavar="FILE.bvh", help="drive the body with a real BVH clip")
    s.add_argument("--truth", default=None, metavar="aria:PATH|tum:PATH",
                   help="the head follows a real recorded trajectory (Aria closed loop, TUM file); a body "
                        "is fitted under it and pushes a cart on the path")
    s.add_argument("--config", default=None, metavar="FILE", help="TOML file of simulator settings")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one setting, e.g. sensors.camera.outlier_fraction=0.3 (repeatable)")
    s.add_argument("--force", action="store_true", help="replace the output folder if it exists")
    s.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    s.set_defaults(func=_cmd_simulate)

    s = sub.add_parser("run", help="solve a capture with one solver and write the result folder",
                       description="Solve a capture (graph, graph-window, hops, hps, hps-vol) and write trajectory.npz, TUM files, "
                                   "config.toml, stats.json and, when the capture has gt/, metrics.json.")
    s.add_argument("capture", help="capture folder")
    s.add_argument("--solver", default="graph", help="graph (default), graph-window, hops, hps, hps-vol")
    s.add_argument("--out", required=True, help="result folder to write")
    s.add_argument("--config", default=None, metavar="FILE", help="TOML file of solver settings")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one setting, e.g. camera.kernel=huber (graph) or head_tape.mode=converged (hops); repeatable")
    s.set_defaults(func=_cmd_run)

    s = sub.add_parser("import", help="assemble a capture from recordings in other formats",
                       description="hops-graph import KIND SOURCE... --out CAPTURE: kinds hps (IMU pickle, camera "
                                   "JSON, scene cloud), ireplica (anchor and motion JSON), aria (MPS CSVs), tum "
                                   "(TUM trajectory as camera stream), bvh, amass (npz). Says which streams the "
                                   "sources lack; a capture without camera is valid, solving it is not.")
    s.add_argument("kind", help="hps, ireplica, aria, tum, bvh or amass")
    s.add_argument("sources", nargs="+", help="source files or folders")
    s.add_argument("--out", required=True, help="capture folder to write")
    s.add_argument("--body", default=None, help="body motion file (bvh or amass npz) for kinds without one")
    s.add_argument("--rate-hz", dest="rate_hz", type=float, default=None, help="body rate of the source, Hz")
    s.add_argument("--camera-rate-hz", dest="camera_rate_hz", type=float, default=None,
                   help="camera localization rate of the source, Hz")
    s.add_argument("--up", default=None, choices=("y", "z"), help="the source's up axis")
    s.add_argument("--model", default=None, help="object model file (mesh or points) for object sources")
    s.add_argument("--name", default=None, help="capture name (default: the output folder's name)")
    s.add_argument("--opt", action="append", default=[], metavar="KEY=VALUE",
                   help="any other importer option (see hops_graph.io.importers), repeatable")
    s.add_argument("--force", action="store_true", help="replace the output folder if it exists")
    s.set_defaults(func=_cmd_import)

    s = sub.add_parser("export", help="write a result in standard formats: tum, bvh, ply, ireplica",
                       description="hops-graph export RESULT --to tum|bvh|ply|ireplica [--out DIR]: TUM files of "
                                   "head, root and objects (evo reads them), a BVH of the refined body (Blender, "
                                   "game engines), PLY of the objects and body at chosen frames, iReplica JSON of "
                                   "per-frame object poses.")
    s.add_argument("result", help="result folder")
    s.add_argument("--to", required=True, help="tum, bvh, ply or ireplica")
    s.add_argument("--out", default=None, help="output folder (default RESULT/export-FORMAT)")
    s.add_argument("--frames", default=None, help="ply: comma-separated body frames")
    s.add_argument("--capture", default=None, help="the capture (object models; default: the one the result names)")
    s.add_argument("--force", action="store_true", help="replace existing files")
    s.set_defaults(func=_cmd_export)

    s = sub.add_parser("evaluate", help="recompute metrics.json of a result folder against a capture")
    s.add_argument("result", help="result folder")
    s.add_argument("--capture", required=True, help="capture folder with gt/")
    s.set_defaults(func=_cmd_evaluate)

    s = sub.add_parser("bench", help="every solver on a suite of captures: tables, plots, drift cases; or scaling",
                       description="hops-graph bench [--suite quick|standard|tiny] --out DIR: every solver on "
                                   "every capture of the suite (simulated once into a cache), results.csv/json, "
                                   "summary.md, per-capture plots and the drift-correction cases. "
                                   "hops-graph bench scaling --out DIR: run time and peak memory against "
                                   "capture length.")
    s.add_argument("what", nargs="?", default="suite", choices=("suite", "scaling"),
                   help="suite (default) or scaling")
    s.add_argument("--suite", default="quick", help="tiny, quick (default) or standard")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--solvers", default="hps,hps-vol,hops,graph,graph-window", help="comma-separated solver names")
    s.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    s.add_argument("--cache", default=None, help="capture cache folder (default OUT/captures)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="solver config override applied to every solver (repeatable)")
    s.add_argument("--no-plots", action="store_true", help="skip the per-capture PNG plots")
    s.add_argument("--no-drift", action="store_true", help="skip the drift-correction cases")
    s.add_argument("--frames", default="1000,4000,16000,54000", help="scaling: capture lengths (body frames)")
    s.add_argument("--repeats", type=int, default=3, help="scaling: runs per point (the median is kept)")
    s.set_defaults(func=_cmd_bench)

    s = sub.add_parser("demo", help="simulate the default scenario into ./hops-demo, solve it, compare",
                       description="Simulate the default scenario into ./hops-demo/capture, validate it, "
                                   "solve it with every solver and print their measures side by side.")
    s.add_argument("--out", default="hops-demo", help="folder to write (default ./hops-demo)")
    s.add_argument("--solvers", default="hps,hps-vol,hops,graph,graph-window", help="comma-separated solvers to run")
    s.add_argument("--scenario", default=None, help="scenario (default drag-chair)")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=_cmd_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    from .errors import HopsError

    try:
        return int(args.func(args) or 0)
    except HopsError as e:
        print(f"hops-graph {args.command}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:  # unreadable input, unwritable output, full disk
        print(f"hops-graph {args.command}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("hops-graph: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

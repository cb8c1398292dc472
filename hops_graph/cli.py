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
    from .core.capture import read_capture
    from .core.summary import format_summary, summarize_capture

    cap = read_capture(args.capture)
    print(format_summary(summarize_capture(cap)))
    return 0


def _sim_config(args: argparse.Namespace):
    from . import config as cfgmod
    from .sim import SimConfig

    return cfgmod.resolve(SimConfig(), args.config, args.set)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .core.capture import read_capture
    from .sim import simulate_to_folder
    from .core.summary import format_summary, summarize_capture

    from .outputs import claim_output

    cfg = _sim_config(args)
    if args.truth and args.motion:
        from .errors import ConfigError

        raise ConfigError("--truth and --motion drive the body in two ways; give one of them")
    inputs = [x for x in (args.motion, args.config, (args.truth or "").partition(":")[2]) if x]
    claim_output(args.out, "capture", force=args.force, inputs=inputs)
    res = simulate_to_folder(args.out, args.scenario, args.seed, cfg, motion_bvh=args.motion,
                             overwrite=args.force, head_truth=args.truth)
    if not args.quiet:
        print(format_summary(summarize_capture(read_capture(args.out))))
        print(f"wrote {args.out} (truth {res.truth_s:.1f} s, sensors {res.sensors_s:.1f} s)")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .core.capture import read_capture
    from .outputs import claim_output, write_marker
    from .pipeline import run_to_folder
    from .sim import DEFAULT_SCENARIO, simulate_to_folder
    from .solvers import get_solver
    from .core.summary import format_summary, summarize_capture

    solvers = [x.strip() for x in args.solvers.split(",") if x.strip()]
    if not solvers:
        from .errors import ConfigError

        raise ConfigError("--solvers is empty: give at least one solver")
    for name in solvers:
        get_solver(name)  # every name is checked before anything runs
    from .sim.api import check_seed

    check_seed(args.seed)
    scenario = args.scenario or DEFAULT_SCENARIO
    out = claim_output(args.out, "demo", force=args.force)
    out.mkdir(parents=True, exist_ok=True)
    write_marker(out, "demo", scenario=scenario, seed=args.seed, solvers=solvers)
    cap_dir = out / "capture"
    print(f"hops-graph demo: simulating '{scenario}' (seed {args.seed}) into {cap_dir}/")
    res = simulate_to_folder(cap_dir, scenario, args.seed, overwrite=True)
    cap = read_capture(cap_dir)  # read back: the folder passes the format's validation
    print(format_summary(summarize_capture(cap)))
    print(f"simulated in {res.truth_s + res.sensors_s:.1f} s; the capture passes validation.\n")
    keys = ("head_ate_m", "mpjpe_cm", "e_obj_cm", "contact_gap_cm", "obj_end_pos_cm", "obj_end_rot_deg")
    w = max(8, *(len(x) for x in solvers))
    print(f"{'solver':{w}s} " + " ".join(f"{k:>15s}" for k in keys) + f" {'run time s':>11s}", flush=True)
    for solver in solvers:
        r = run_to_folder(cap_dir, solver, out / solver, overwrite=True)
        m = (r.metrics or {}).get("overall", {})
        vals = " ".join(f"{m[k]:15.3f}" if isinstance(m.get(k), (int, float)) else f"{'-':>15s}" for k in keys)
        print(f"{solver:{w}s} {vals} {r.runtime_s:11.1f}", flush=True)
    print(f"\nresults in {out}/<solver>/ (trajectory.npz, TUM files, config.toml, metrics.json)")
    print(f"next: hops-graph run {cap_dir} --solver graph --set camera.kernel=huber "
          f"--out {out / 'graph-huber'}")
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

    res = run_to_folder(args.capture, args.solver, args.out, args.config, args.set, overwrite=args.force)
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in res.stage_times.items())
    print(f"{args.solver} on {res.capture_name}: {stages}; wrote {args.out}")
    _print_metrics(res.metrics)
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .pipeline import evaluate_folder

    from pathlib import Path

    out = args.out if args.out is not None else Path(args.result) / "metrics.json"
    metrics = evaluate_folder(args.result, args.capture, out=out, overwrite=args.force)
    _print_metrics(metrics)
    print(f"wrote {out}")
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
    from .outputs import claim_output

    inputs = [*args.sources, *(x for x in (args.body, args.model) if x)]
    claim_output(args.out, "capture", force=args.force, inputs=inputs)
    rep = import_capture(args.kind, args.sources, args.out, overwrite=args.force, **opts)
    for stream, what in rep.streams.items():
        print(f"{stream:10s} {what}")
    for line in rep.missing:
        print(f"missing    {line}")
    for line in getattr(rep, "warnings", ()):
        print(f"warning    {line}")
    print(f"wrote {rep.path}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .io.exporters import export_result

    frames = None
    if args.frames is not None:
        try:
            frames = [int(x) for x in args.frames.split(",") if x.strip()]
        except ValueError:
            from .errors import ConfigError

            raise ConfigError(f"--frames expects comma-separated body-frame indices such as 0,120,480, "
                              f"got '{args.frames}'") from None
    out = Path(args.out) if args.out else Path(args.result) / f"export-{args.to}"
    files = export_result(args.result, args.to, out, frames=frames, capture=args.capture, overwrite=args.force)
    for f in files:
        print(f)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    """Exit 0 when every run passed, 1 when some failed (after writing the report)."""
    from pathlib import Path

    solvers = tuple(x.strip() for x in args.solvers.split(",") if x.strip())
    command = "hops-graph " + " ".join(sys.argv[1:])
    if args.what == "scaling":
        from .bench.scaling import check_frames, run_scaling

        rows = run_scaling(args.out, solvers=solvers, frames=check_frames(args.frames.split(",")),
                           repeats=args.repeats, force=args.force, command=command)
        failed = rows.failures()
        print(f"{len(rows)} points ({len(failed)} failed); wrote {Path(args.out) / 'scaling.md'} and scaling.png")
        for r in failed:
            print(f"FAILED {r.get('solver')} at {r.get('frames')} frames: {r.get('message')}", file=sys.stderr)
        return 1 if failed else 0
    from .bench.outputs import plot_bench
    from .bench.runner import run_bench

    res = run_bench(args.suite, args.out, solvers=solvers, jobs=args.jobs, cache_dir=args.cache,
                    sets=tuple(args.set), command=command, force=args.force)
    if not args.no_plots:
        plot_bench(res, args.cache)
    drift_failed = []
    if not args.no_drift:
        from .bench.drift import run_drift_cases

        drift_failed = run_drift_cases(Path(args.out) / "drift").failures()
    failed = res.failures()
    print(f"{len(res.records)} runs ({len(failed)} failed); wrote {res.summary_path}")
    for rec in failed[:20]:
        print(f"FAILED {rec.solver} on {rec.capture}: {rec.message}", file=sys.stderr)
    for row in drift_failed:
        print(f"FAILED drift case {row.get('dataset')} / {row.get('method')}: {row.get('message')}", file=sys.stderr)
    return 1 if failed or drift_failed else 0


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
    s.add_argument("--force", action="store_true",
                   help="replace --out if it is a capture folder written before (never any other folder)")
    s.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    s.set_defaults(func=_cmd_simulate)

    s = sub.add_parser("run", help="solve a capture with one solver and write the result folder",
                       description="Solve a capture (graph, graph-window, hops, hps, hps-vol) and write trajectory.npz, TUM files, "
                                   "config.toml, stats.json and, when the capture has gt/, metrics.json.")
    s.add_argument("capture", help="capture folder")
    s.add_argument("--solver", default="graph", help="graph (default), graph-window, hops, hps, hps-vol")
    s.add_argument("--out", required=True, help="result folder to write (a new or empty folder)")
    s.add_argument("--force", action="store_true",
                   help="replace --out if it is a result folder written before (never any other folder)")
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
    s.add_argument("--force", action="store_true",
                   help="replace --out if it is a capture folder written before (never any other folder)")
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
    s.add_argument("--capture", default=None,
                   help="the capture (object models; default: the one the result names, or one found "
                        "in the demo or bench folder around the result)")
    s.add_argument("--force", action="store_true",
                   help="replace --out if it is an export folder written before (never any other folder)")
    s.set_defaults(func=_cmd_export)

    s = sub.add_parser("evaluate", help="recompute metrics.json of a result folder against a capture",
                       description="Recompute the measures of a result folder (head and root ATE, MPJPE, "
                                   "object error, contact gap, ...) against the ground truth of the capture it "
                                   "was solved on, and write them as JSON (default RESULT/metrics.json).")
    s.add_argument("result", help="result folder")
    s.add_argument("--capture", required=True, help="capture folder with gt/ (the one the result was solved on)")
    s.add_argument("--out", default=None, help="metrics file to write (default RESULT/metrics.json)")
    s.add_argument("--force", action="store_true", help="replace an existing metrics file")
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
    s.set_defaults(func=_cmd_bench)

    s = sub.add_parser("demo", help="simulate the default scenario into ./hops-demo, solve it, compare",
                       description="Simulate the default scenario into ./hops-demo/capture, validate it, "
                                   "solve it with every solver and print their measures side by side.")
    s.add_argument("--out", default="hops-demo", help="folder to write (default ./hops-demo)")
    s.add_argument("--force", action="store_true", help="replace --out if it is a demo folder written before")
    s.add_argument("--solvers", default="hps,hps-vol,hops,graph,graph-window",
                   help="comma-separated solvers to run (default: all five)")
    s.add_argument("--scenario", default=None, help="scenario (default drag-chair)")
    s.add_argument("--seed", type=int, default=0, help="simulator seed (default 0)")
    s.set_defaults(func=_cmd_demo)
    return p


#: Commands whose INFO lines (stages, LM iterations, one line per bench run) are shown by default;
#: the others show warnings only unless ``-v``.
_PROGRESS_COMMANDS = frozenset({"run", "bench", "simulate", "import"})


def _setup_logging(command: str | None, verbose: int, quiet: bool) -> None:
    """Our loggers at the command's level on stderr, other libraries' at WARNING.

    Like :func:`logging.basicConfig`, it does nothing when the root logger already has handlers
    (an embedding application, pytest).
    """
    if quiet:
        level = logging.ERROR
    elif verbose:
        level = logging.INFO if verbose == 1 else logging.DEBUG
    else:
        level = logging.INFO if command in _PROGRESS_COMMANDS else logging.WARNING
    root = logging.getLogger()
    if root.handlers:
        return
    ours = ("hops_graph", "factors")

    def keep(record: logging.LogRecord) -> bool:
        mine = record.name.split(".")[0] in ours
        return record.levelno >= (level if mine else max(level, logging.WARNING))

    handler = logging.StreamHandler(sys.stderr)
    handler.addFilter(keep)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%H:%M:%S")
                         if level <= logging.INFO else logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root.addHandler(handler)
    root.setLevel(min(level, logging.WARNING))
    logging.captureWarnings(True)


def _on_sigterm(signum, frame):  # SIGTERM is handled as SIGINT: clean up, then exit
    raise KeyboardInterrupt


def _oserror_line(e: OSError) -> str:
    name = e.filename if e.filename is not None else ""
    what = e.strerror or str(e)
    return f"{name}: {what}" if name else what


def main(argv: list[str] | None = None) -> int:
    import signal

    parser = build_parser()
    args = parser.parse_args(argv)
    _setup_logging(getattr(args, "command", None), args.verbose, getattr(args, "quiet", False))
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    from .errors import HopsError

    previous = None
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread
        pass
    try:
        return int(args.func(args) or 0)
    except HopsError as e:
        print(f"hops-graph {args.command}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:  # unreadable input, unwritable output, full disk
        print(f"hops-graph {args.command}: error: {_oserror_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"hops-graph {args.command}: interrupted; nothing half-written was left", file=sys.stderr)
        return 130
    except (RecursionError, MemoryError) as e:
        print(f"hops-graph {args.command}: error: the input is too large or too deeply nested "
              f"({type(e).__name__})", file=sys.stderr)
        return EXIT_USAGE
    except Exception as e:  # a bug: say so in one line; -vv shows where
        log.debug("internal error", exc_info=True)
        print(f"hops-graph {args.command}: internal error ({type(e).__name__}: {str(e)[:300]}); "
              "please report it with the command; -vv shows the traceback", file=sys.stderr)
        return 3
    finally:
        if previous is not None:
            try:
                signal.signal(signal.SIGTERM, previous)
            except ValueError:
                pass


if __name__ == "__main__":
    sys.exit(main())

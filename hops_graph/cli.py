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
    from .evaluation.types import Metrics

    keys = ("head_ate_m", "mpjpe_cm", "e_obj_cm", "contact_gap_cm", "obj_end_pos_cm", "obj_end_rot_deg")
    w = max(8, *(len(x) for x in solvers))
    print(f"{'solver':{w}s} " + " ".join(f"{k:>15s}" for k in keys) + f" {'run time s':>11s}", flush=True)
    for solver in solvers:
        r = run_to_folder(cap_dir, solver, out / solver, overwrite=True)
        vals = (r.metrics or Metrics()).row(keys, 15)
        print(f"{solver:{w}s} {vals} {r.runtime_s:11.1f}", flush=True)
    print(f"\nresults in {out}/<solver>/ (trajectory.npz, TUM files, config.toml, metrics.json)")
    print(f"next: hops-graph run {cap_dir} --solver graph --set camera.kernel=huber "
          f"--out {out / 'graph-huber'}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from .pipeline import run_to_folder

    res = run_to_folder(args.capture, args.solver, args.out, args.config, args.set, overwrite=args.force)
    print(f"{args.solver} on {res.capture_name}: {res.format_stages()}; wrote {args.out}")
    if getattr(args, "verbose", 0) and str(res.stats):  # -v: the solver's statistics too
        print(res.stats.format())
    if res.metrics:
        print(res.metrics.format())
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .pipeline import evaluate_folder

    from pathlib import Path

    out = args.out if args.out is not None else Path(args.result) / "metrics.json"
    metrics = evaluate_folder(args.result, args.capture, out=out, overwrite=args.force)
    if metrics:
        print(metrics.format())
    print(f"wrote {out}")
    return 0


def _cmd_diagnose(args: argparse.Namespace) -> int:
    from .diagnosis.report import summary_text
    from .diagnosis.run import diagnose_folder

    d, out = diagnose_folder(args.result, args.capture, args.out, force=args.force, plots=not args.no_plots)
    print(summary_text(d))
    print(f"wrote {out}")
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from .tuning import TuneConfig, run_tune

    res = run_tune(TuneConfig(tuple(args.captures), args.solver, args.space, args.objective, args.trials, args.out,
                              args.storage, args.study_name, args.seed, args.holdout_every, args.config,
                              tuple(args.set), args.resume))
    if res.best_value is None:
        print(f"no trial completed ({res.n_failed} failed; see {res.out}/trials.csv)", file=sys.stderr)
        return 1
    print(f"best objective {res.best_value:.6g} with {res.best_params} ({res.n_complete} complete, {res.n_failed} "
          f"failed trials)")
    print(f"wrote {res.out}")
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
    """The ``hops-graph`` parser (:mod:`hops_graph.cli_parser`) wired to the commands here."""
    from . import __version__
    from .cli_parser import make_parser

    return make_parser(_COMMANDS, __version__)


_COMMANDS = {"validate": _cmd_validate, "simulate": _cmd_simulate, "run": _cmd_run, "import": _cmd_import,
             "export": _cmd_export, "evaluate": _cmd_evaluate, "bench": _cmd_bench, "demo": _cmd_demo,
             "diagnose": _cmd_diagnose, "tune": _cmd_tune}


#: Commands whose INFO lines (stages, LM iterations, one line per bench run) are shown by default;
#: the others show warnings only unless ``-v``.
_PROGRESS_COMMANDS = frozenset({"run", "bench", "simulate", "import", "tune"})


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

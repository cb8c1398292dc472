"""Calibration benchmark (issue 12): the camera-IMU time offset and X^IC, the paper's registration
beside the motion-based one, on simulated captures of 10-60 s with planted values
(:mod:`hops_graph.bench.calibration`; the summary and the table: :mod:`hops_graph.bench.calibration_report`).

    python tools/bench_calibration.py --out benchmarks/calibration.json [--captures 40] [--seed 0]
        [--jobs 2] [--cache .cache/calibration]

Writes the JSON (machine, date, ranges, summary, per-capture rows) and a markdown table beside it.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
import time


def main() -> int:
    from hops_graph.bench.calibration import RANGES, calibration_specs, run_case
    from hops_graph.bench.calibration_report import calibration_table, summarize
    from hops_graph.bench.variants import machine, run_tasks, write_outputs, check_outputs

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="benchmarks/calibration.json")
    ap.add_argument("--captures", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cache", default=".cache/calibration")
    args = ap.parse_args()
    check_outputs(args.out)   # refused before any work, not after it
    logging.basicConfig(level=logging.WARNING)
    cases = calibration_specs(args.captures, args.seed)
    t0 = time.perf_counter()
    rows = run_tasks(run_case, [(c, args.cache) for c in cases], args.jobs)
    summary = summarize(rows)
    command = " ".join(["python", "tools/bench_calibration.py", *sys.argv[1:]])
    head = {**machine(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "command": command,
            "motion_source": "registration.method",
            "ranges": RANGES}
    doc = {**head, "captures": args.captures, "seed": args.seed, "wall_s": time.perf_counter() - t0,
           "summary": summary, "rows": rows}
    write_outputs(args.out, doc, calibration_table(rows, summary, head))
    print(json.dumps({m: {k: v for k, v in s.items() if not isinstance(v, dict)} for m, s in summary["methods"].items()},
                     indent=1))
    return 0


if __name__ == "__main__":
    from hops_graph.bench.variants import tool_main

    raise SystemExit(tool_main(main))

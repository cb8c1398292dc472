"""Robustness of the factor-graph solver to wrong camera localizations.

For every capture of a suite (simulated once into --cache), solves it with ``graph`` as it is and
with a share (default 30 %) of its localized camera frames replaced by outliers that keep their
confidence (:func:`hops_graph.bench.corrupt.replace_with_outliers`: 1-5 m off horizontally, up to
30 degrees turned), and writes the head ATE of both and their ratio as JSON and a markdown table.

    python tools/bench_outliers.py --out benchmarks/outliers.json [--suite standard] [--share 0.3]
        [--solvers graph] [--cache .cache/captures] [--jobs 2]
"""
from __future__ import annotations

import argparse
import json
import time


def main() -> int:
    from hops_graph.bench.suite import ensure_capture, suite
    from hops_graph.bench.variants import (machine, outlier_row, outlier_summary, outlier_table, run_tasks,
                                           write_outputs, check_outputs)

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="benchmarks/outliers.json")
    ap.add_argument("--suite", default="standard")
    ap.add_argument("--share", type=float, default=0.3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--solvers", default="graph")
    ap.add_argument("--cache", default=".cache/captures")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    check_outputs(args.out)   # refused before any work, not after it
    specs = suite(args.suite)
    folders = [(str(ensure_capture(s, args.cache)), s.name) for s in specs]
    solvers = args.solvers.split(",")
    tasks = [(f, n, solver, args.share, args.seed) for f, n in folders for solver in solvers]
    t0 = time.perf_counter()
    rows = run_tasks(outlier_row, tasks, args.jobs)
    summary = outlier_summary(rows, solvers)
    doc = {**machine(), "suite": args.suite, "share": args.share, "seed": args.seed,
           "wall_s": time.perf_counter() - t0, "summary": summary, "rows": rows}
    write_outputs(args.out, doc, outlier_table(rows, summary, args.suite, args.share, args.seed, args.out))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    from hops_graph.bench.variants import tool_main

    raise SystemExit(tool_main(main))

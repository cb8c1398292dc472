"""Robustness of the solvers to sensors unlike the simulator's defaults.

Simulates each scenario at one seed under several sensor variants (four times the IMU drift, a
noisier camera, a 10 Hz camera with a larger time offset, more outliers), solves every capture
with each solver, and writes the head ATE, e_obj and contact gap as JSON and a markdown table.
The graph solvers keep their defaults throughout: nothing is tuned to a variant.

    python tools/bench_robustness.py --out benchmarks/robustness.json [--scenarios two-objects,open-door]
        [--seed 3] [--solvers hops,graph,graph-window] [--jobs 2] [--cache .cache/robustness]
"""
from __future__ import annotations

import argparse
import time


def main() -> int:
    from hops_graph.bench.variants import VARIANTS, machine, robustness_rows, robustness_table, run_tasks, write_outputs, check_outputs

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="benchmarks/robustness.json")
    ap.add_argument("--scenarios", default="two-objects,open-door")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--solvers", default="hops,graph,graph-window")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cache", default=".cache/robustness")
    args = ap.parse_args()
    check_outputs(args.out)   # refused before any work, not after it
    solvers = tuple(args.solvers.split(","))
    scenarios = args.scenarios.split(",")
    tasks = [(sc, args.seed, v, solvers, args.cache) for sc in scenarios for v in VARIANTS]
    t0 = time.perf_counter()
    rows = [r for part in run_tasks(robustness_rows, tasks, args.jobs) for r in part]
    doc = {**machine(), "wall_s": time.perf_counter() - t0, "variants": VARIANTS, "rows": rows}
    lines = robustness_table(rows, scenarios, solvers, args.seed, args.out)
    write_outputs(args.out, doc, lines)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    from hops_graph.bench.variants import tool_main

    raise SystemExit(tool_main(main))

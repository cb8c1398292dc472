"""The reference table: hps, hps-vol and hops on every simulator scenario at a fixed seed.

Simulates each scenario once (cached under --cache), solves it with each solver through the
solver interface, and writes the measures and run times as JSON and a markdown table.

    python tools/bench_reference.py --out benchmarks/reference.json [--seed 0] [--scenarios a,b]
        [--solvers hps,hps-vol,hops] [--cache .cache/captures] [--set key=value ...]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

MEASURES = ("head_ate_m", "root_ate_m", "mpjpe_cm", "e_obj_cm", "contact_gap_cm", "obj_end_pos_cm",
            "obj_end_rot_deg", "constraint_violation_mm")


def main() -> int:
    from hops_graph.core.capture import read_capture
    from hops_graph.pipeline import resolve_solver_config, solve
    from hops_graph.sim import SCENARIOS, simulate_to_folder

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="benchmarks/reference.json")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--solvers", default="hps,hps-vol,hops")
    ap.add_argument("--cache", default=".cache/captures")
    ap.add_argument("--set", action="append", default=[], help="solver config override (all solvers)")
    args = ap.parse_args()
    rows = []
    for name in args.scenarios.split(","):
        folder = Path(args.cache) / f"{name}-s{args.seed}"
        if not (folder / "meta.json").exists():
            simulate_to_folder(folder, name, args.seed, overwrite=True)
        cap = read_capture(folder)
        for solver in args.solvers.split(","):
            t0 = time.perf_counter()
            try:
                res = solve(cap, solver, resolve_solver_config(solver, None, args.set))
                row = {"scenario": name, "seed": args.seed, "solver": solver, "status": "ok",
                       **{k: res.metrics.measure(k) for k in MEASURES},
                       "runtime_s": time.perf_counter() - t0, "frames": cap.body.n_frames}
            except Exception as e:  # recorded, and the table goes on
                row = {"scenario": name, "seed": args.seed, "solver": solver, "status": f"failed: {e}",
                       "runtime_s": time.perf_counter() - t0, "frames": cap.body.n_frames}
            rows.append(row)
            print(json.dumps(row))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"machine": f"{platform.node()} ({os.cpu_count()} cores)", "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S"), "command": "python tools/bench_reference.py " +
            " ".join(f"--{k} {v}" for k, v in vars(args).items() if k != "set")}
    out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    head = "| scenario | solver | " + " | ".join(MEASURES) + " | runtime (s) |"
    md = [f"Machine: {meta['machine']}, Python {meta['python']}, {meta['date']}.", "", head,
          "|" + "---|" * (len(MEASURES) + 3)]
    for r in rows:
        vals = [("%.3f" % r[k]) if isinstance(r.get(k), (int, float)) else "-" for k in MEASURES]
        status = "" if r["status"] == "ok" else f" ({r['status']})"
        md.append(f"| {r['scenario']} | {r['solver']}{status} | " + " | ".join(vals) + f" | {r['runtime_s']:.1f} |")
    out.with_suffix(".md").write_text("\n".join(md) + "\n")
    print(f"wrote {out} and {out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Simulator benchmark: simulate every scenario, write it, read it back through the validator.

Writes a JSON and a markdown table of the time each scenario takes (truth, sensors, write, read),
its length and its size on disk. The issue's target: ``long-walk`` (>= 10 minutes) simulates in
under a minute on a 2-core machine.

    python tools/bench_sim.py --out benchmarks/sim.json [--seed 0] [--scenarios a,b]
"""
from __future__ import annotations

import argparse
import json
import platform
import shutil
import tempfile
import time
from pathlib import Path


def main() -> int:
    from hops_graph.core.capture import read_capture
    from hops_graph.sim import SCENARIOS, simulate
    from hops_graph.core.capture import write_capture

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="benchmarks/sim.json")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    args = ap.parse_args()
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="hops-bench-sim-"))
    try:
        for name in args.scenarios.split(","):
            t0 = time.perf_counter()
            res = simulate(name, args.seed)
            t1 = time.perf_counter()
            folder = write_capture(res.capture, tmp / name, gt_points=res.gt_points)
            t2 = time.perf_counter()
            cap = read_capture(folder)
            t3 = time.perf_counter()
            size = sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())
            rows.append({"scenario": name, "seed": args.seed, "duration_s": float(cap.body.t[-1] - cap.body.t[0]),
                         "body_frames": cap.body.n_frames, "truth_s": res.truth_s, "sensors_s": res.sensors_s,
                         "simulate_s": t1 - t0, "write_s": t2 - t1, "read_validate_s": t3 - t2,
                         "total_s": t3 - t0, "size_mb": size / 1e6})
            print(f"{name:12s} {rows[-1]['duration_s']:7.1f} s of capture, simulate {t1 - t0:5.1f} s, "
                  f"write {t2 - t1:4.1f} s, read {t3 - t2:4.1f} s, {size / 1e6:6.1f} MB")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"machine": platform.node(), "cpu_count": __import__("os").cpu_count(),
            "python": platform.python_version(), "date": time.strftime("%Y-%m-%d %H:%M:%S")}
    out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    md = ["| scenario | capture length (s) | body frames | simulate (s) | write (s) | read+validate (s) | size (MB) |",
          "|---|---:|---:|---:|---:|---:|---:|"]
    md += [f"| {r['scenario']} | {r['duration_s']:.1f} | {r['body_frames']} | {r['simulate_s']:.1f} | "
           f"{r['write_s']:.1f} | {r['read_validate_s']:.1f} | {r['size_mb']:.1f} |" for r in rows]
    out.with_suffix(".md").write_text("\n".join(md) + "\n")
    print(f"wrote {out} and {out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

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
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def _one(folder: str, name: str, solver: str, share: float, seed: int) -> dict:
    from hops_graph.bench.corrupt import replace_with_outliers
    from hops_graph.core.capture import read_capture
    from hops_graph.pipeline import solve

    cap = read_capture(folder)
    row = {"capture": name, "solver": solver}
    for tag, c in (("clean", cap), ("outliers", replace_with_outliers(cap, share, seed=seed))):
        t0 = time.perf_counter()
        m = solve(c, solver).metrics["overall"]
        row[f"head_ate_m_{tag}"] = m["head_ate_m"]
        row[f"e_obj_cm_{tag}"] = m["e_obj_cm"]
        row[f"runtime_s_{tag}"] = time.perf_counter() - t0
    row["head_ate_ratio"] = row["head_ate_m_outliers"] / row["head_ate_m_clean"]
    return row


def main() -> int:
    from hops_graph.bench.suite import ensure_capture, suite

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="benchmarks/outliers.json")
    ap.add_argument("--suite", default="standard")
    ap.add_argument("--share", type=float, default=0.3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--solvers", default="graph")
    ap.add_argument("--cache", default=".cache/captures")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    specs = suite(args.suite)
    folders = [(str(ensure_capture(s, args.cache)), s.name) for s in specs]
    tasks = [(f, n, solver, args.share, args.seed) for f, n in folders for solver in args.solvers.split(",")]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(_one, *zip(*tasks)))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    summary = {}
    for solver in args.solvers.split(","):
        mine = [r for r in rows if r["solver"] == solver]
        clean = sum(r["head_ate_m_clean"] for r in mine) / len(mine)
        bad = sum(r["head_ate_m_outliers"] for r in mine) / len(mine)
        summary[solver] = {"mean_head_ate_m_clean": clean, "mean_head_ate_m_outliers": bad,
                           "mean_ratio": bad / clean, "worst_ratio": max(r["head_ate_ratio"] for r in mine)}
    doc = {"machine": platform.node(), "python": platform.python_version(), "suite": args.suite,
           "share": args.share, "seed": args.seed, "wall_s": time.perf_counter() - t0, "summary": summary,
           "rows": rows}
    out.write_text(json.dumps(doc, indent=2))
    lines = [f"# Head ATE with {100 * args.share:.0f} % of the camera localizations replaced by outliers",
             "", f"Suite `{args.suite}`, outlier seed {args.seed}; command: "
             f"`python tools/bench_outliers.py --out {args.out} --suite {args.suite} --share {args.share}`", "",
             "| capture | solver | head ATE clean (m) | head ATE outliers (m) | ratio |", "|---|---|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['capture']} | {r['solver']} | {r['head_ate_m_clean']:.4f} | "
                     f"{r['head_ate_m_outliers']:.4f} | {r['head_ate_ratio']:.3f} |")
    for solver, s in summary.items():
        lines.append(f"| **mean** | {solver} | {s['mean_head_ate_m_clean']:.4f} | "
                     f"{s['mean_head_ate_m_outliers']:.4f} | {s['mean_ratio']:.3f} (worst {s['worst_ratio']:.3f}) |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

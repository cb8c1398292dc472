"""Time F_tr (hops_graph.reference.bending) in authors and converged mode on paths of 1k-54k points.

Scenarios (synthetic, seeded): ``one-control``: a curved walk with one control point 40 cm to the
side at 3/4 of the path (HOPS' contact-start call); ``camera``: the same walk with a heading drift,
controlled every 60th frame by the true path plus 5 cm noise (step 4's reliable camera fixes).

    python tools/bench_bending.py --out benchmarks/bending.json

Writes the JSON table to ``--out`` and a markdown table beside it (same name, ``.md``).
Not run by the tests.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np


def make_walk(n: int, rng: np.random.Generator, drift: float):
    """XY walk at 60 fps, ~1.2 m/s, gently curving; ``drift`` rad/s of heading error."""
    t = np.arange(n) / 60.0
    heading = 0.15 * np.sin(0.05 * t) + 0.02 * np.cumsum(rng.normal(0, 1, n)) / 60.0
    step = 1.2 / 60.0
    truth = np.cumsum(step * np.stack([np.cos(heading), np.sin(heading)], 1), axis=0) + [2.0, 1.0]
    drifted_heading = heading + drift * t
    drifted = np.cumsum(step * np.stack([np.cos(drifted_heading), np.sin(drifted_heading)], 1),
                        axis=0) + [2.0, 1.0]
    return truth, drifted


def scenario(name: str, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    truth, drifted = make_walk(n, rng, drift=0.0 if name == "one-control" else 1e-4)
    C = np.full_like(truth, np.nan)
    if name == "one-control":
        c = (3 * n) // 4
        d = truth[c + 1] - truth[c - 1]
        side = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        C[c] = truth[c] + 0.4 * side
        return truth, C
    idx = np.arange(30, n, 60)
    C[idx] = truth[idx] + rng.normal(0, 0.05, (len(idx), 2))
    return drifted, C


def run(sizes, scenarios, modes, repeat):
    # the checkout this script sits in, ahead of whatever copy is installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from hops_graph.reference.bending import bend_trajectory_result

    rows = []
    for sc in scenarios:
        for n in sizes:
            P, C = scenario(sc, n)
            for mode in modes:
                times, res = [], None
                for _ in range(repeat):
                    t0 = time.perf_counter()
                    res = bend_trajectory_result(P, C, mode)
                    times.append(time.perf_counter() - t0)
                rows.append({
                    "scenario": sc, "n_points": n, "n_control": int(np.sum(~np.isnan(C[:, 0]))),
                    "mode": mode, "seconds_min": min(times),
                    "seconds_median": float(np.median(times)),
                    "iterations": res.iterations, "converged": res.converged,
                    "initial_loss": res.initial_loss, "final_loss": res.final_loss,
                    "max_move_m": float(np.linalg.norm(res.path - P, axis=1).max()),
                    "mean_control_distance_m": float(res.control_distance.mean()),
                })
                print(f"{sc:12s} N={n:6d} {mode:9s} {min(times):8.2f} s  "
                      f"loss {res.initial_loss:.4f} -> {res.final_loss:.4f}  "
                      f"it {res.iterations}", file=sys.stderr, flush=True)
    return rows


def to_markdown(rows) -> str:
    head = ("| scenario | N | K | mode | time s | iterations | converged | loss start | loss end "
            "| max move m |\n|---|---|---|---|---|---|---|---|---|---|\n")
    body = "".join(
        f"| {r['scenario']} | {r['n_points']} | {r['n_control']} | {r['mode']} | "
        f"{r['seconds_min']:.2f} | {r['iterations']} | {r['converged']} | {r['initial_loss']:.4f} "
        f"| {r['final_loss']:.4f} | {r['max_move_m']:.4f} |\n" for r in rows)
    return head + body


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("benchmarks/bending.json"))
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 4000, 16000, 54000])
    ap.add_argument("--scenarios", nargs="+", default=["one-control", "camera"],
                    choices=["one-control", "camera"])
    ap.add_argument("--modes", nargs="+", default=["authors", "converged"],
                    choices=["authors", "converged"])
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    rows = run(args.sizes, args.scenarios, args.modes, args.repeat)
    meta = {"python": platform.python_version(), "machine": platform.machine(),
            "numpy": np.__version__, "date": time.strftime("%Y-%m-%d %H:%M:%S")}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    args.out.with_suffix(".md").write_text(to_markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

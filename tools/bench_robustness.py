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
import json
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

VARIANTS: dict[str, tuple[str, ...]] = {
    "default": (),
    "drift x4": ("sensors.imu.heading_rw_deg_per_sqrt_s=1.0", "sensors.imu.position_rw_m_per_sqrt_s=0.14"),
    "camera noise x2.7": ("sensors.camera.pos_sigma_m=0.08", "sensors.camera.rot_sigma_deg=2.0"),
    "camera 10 Hz, offset +-1 s": ("sensors.camera.rate_hz=10", "sensors.camera.time_offset_jitter_s=1.0"),
    "outliers 20 %": ("sensors.camera.outlier_rate=0.2",),
}
MEASURES = ("head_ate_m", "e_obj_cm", "contact_gap_cm")


def _one(scenario: str, seed: int, variant: str, solvers: tuple[str, ...], cache: str) -> list[dict]:
    from hops_graph import config as cfgmod
    from hops_graph.core.capture import read_capture
    from hops_graph.pipeline import solve
    from hops_graph.sim import SimConfig, simulate_to_folder

    folder = Path(cache) / f"{scenario}-s{seed}-{variant.replace(' ', '_').replace('%', 'pc').replace('+-', 'pm')}"
    if not (folder / "meta.json").exists():
        simulate_to_folder(folder, scenario, seed, cfgmod.resolve(SimConfig(), None, list(VARIANTS[variant])),
                           overwrite=True)
    cap = read_capture(folder)
    rows = []
    for s in solvers:
        t0 = time.perf_counter()
        m = solve(cap, s).metrics["overall"]
        rows.append({"scenario": scenario, "seed": seed, "variant": variant, "solver": s,
                     "runtime_s": time.perf_counter() - t0, **{k: m[k] for k in MEASURES}})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="benchmarks/robustness.json")
    ap.add_argument("--scenarios", default="two-objects,open-door")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--solvers", default="hops,graph,graph-window")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cache", default=".cache/robustness")
    args = ap.parse_args()
    solvers = tuple(args.solvers.split(","))
    tasks = [(sc, args.seed, v, solvers, args.cache) for sc in args.scenarios.split(",") for v in VARIANTS]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = [r for part in pool.map(_one, *zip(*tasks)) for r in part]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.node(), "python": platform.python_version(),
                               "wall_s": time.perf_counter() - t0, "variants": VARIANTS, "rows": rows}, indent=2))
    lines = ["# Solvers under sensors unlike the simulator's defaults", "",
             f"Seed {args.seed}; command: `python tools/bench_robustness.py --out {args.out}`; "
             "head ATE m / e_obj cm / contact gap cm; every solver at its default config.", "",
             "| scenario | variant | " + " | ".join(solvers) + " |", "|---|---|" + "---|" * len(solvers)]
    for sc in args.scenarios.split(","):
        for v in VARIANTS:
            cells = []
            for s in solvers:
                r = next(x for x in rows if x["scenario"] == sc and x["variant"] == v and x["solver"] == s)
                cells.append(" / ".join(f"{r[k]:.3f}" if k == "head_ate_m" else f"{r[k]:.2f}" for k in MEASURES))
            lines.append(f"| {sc} | {v} | " + " | ".join(cells) + " |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

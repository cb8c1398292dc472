"""Scaling of the Python-driven LM loop (hops_graph.graph.lm) with Python CustomFactors.

A chain of N Pose3 variables with one C++ between factor and one Python custom factor (a
translation prior) per frame, solved to convergence; writes time per frame for each N.

    python tools/bench_lm.py --out benchmarks/lm.json [--frames 1000,4000,16000]
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import gtsam
import numpy as np

from hops_graph.graph.lm import levenberg_marquardt


def chain(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    g = gtsam.NonlinearFactorGraph()
    between = gtsam.noiseModel.Diagonal.Sigmas(np.array([0.01, 0.01, 0.01, 0.02, 0.02, 0.02]))
    prior = gtsam.noiseModel.Isotropic.Sigma(3, 0.05)
    v = gtsam.Values()
    T = gtsam.Pose3()
    step = gtsam.Pose3(gtsam.Rot3.Rz(0.01), gtsam.Point3(0.02, 0, 0))
    for i in range(n):
        target = T.translation() + rng.normal(scale=0.05, size=3)

        def err(this, values, H, target=target):
            p = values.atPose3(this.keys()[0])
            if H is not None:
                H[0] = np.hstack([np.zeros((3, 3)), p.rotation().matrix()])
            return p.translation() - target

        g.add(gtsam.CustomFactor(prior, [i], err))
        v.insert(i, T.retract(rng.normal(scale=0.02, size=6)))
        if i:
            g.add(gtsam.BetweenFactorPose3(i - 1, i, step, between))
        T = T.compose(step)
    return g, v


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="benchmarks/lm.json")
    ap.add_argument("--frames", default="1000,4000,16000")
    args = ap.parse_args()
    rows = []
    for n in (int(x) for x in args.frames.split(",")):
        g, v = chain(n)
        t0 = time.perf_counter()
        r = levenberg_marquardt(g, v)
        dt = time.perf_counter() - t0
        rows.append({"frames": n, "time_s": dt, "ms_per_frame": 1e3 * dt / n, "iterations": r.iterations,
                     "error_before": r.error_before, "error_after": r.error_after})
        print(json.dumps(rows[-1]))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": f"{platform.node()}", "python": platform.python_version(),
                               "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

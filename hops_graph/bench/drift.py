"""Drift-correction cases on real motion: bend a drifting copy of a real head path back to noisy
camera positions with every trajectory-bending method, and score the XY ATE before and after.

The truth is a real, drift-free head trajectory, resampled to the body rate (60 Hz):

- ``aria_mps_sample``: ``closed_loop_trajectory.csv`` of the Project Aria sample (1 kHz, 12 s walk);
- ``tum_fr2_desk``: ``fr2_desk_groundtruth.txt`` of TUM RGB-D fr2/desk (motion capture, ~300 Hz, 99 s).

Both are resampled by linear interpolation of the positions at ``t0 + k / 60 s`` (only the XY
path is bent and scored, so orientations are not resampled).

The drifting copy ("IMU") comes from the simulator's own drift model,
:func:`hops_graph.sim.sensors.imu_drift` (heading and XY position random walks, integrals of OU
processes), with :data:`DRIFT_IMU`: four times the simulator's default densities (1 deg/sqrt(s)
heading, 0.1 m/sqrt(s) position), so that the 12 s Aria walk drifts measurably too (pass
``imu=ImuConfig()`` for the simulator's defaults).

The control points play the head camera (:class:`ControlConfig`): one candidate per camera frame
at 30 Hz (every second body frame), failed with ``fail_rate``; inliers are the truth plus
``noise_m`` Gaussian noise per axis, a fraction ``outlier_rate`` are outliers 1-3 m off in a
random direction. Each gets a match confidence (inliers uniform in [0.35, 1], outliers in
[0, 0.6]) and the method's gate keeps those with ``s_t >= 0.5`` (method step 4,
:data:`hops_graph.core.capture.CONFIDENCE_GATE`): most outliers are rejected, about one in six
passes, and some inliers are dropped.

Methods (:data:`BENDING_METHODS`, name -> ``function(points_xy (N,2), control_xy (N,2) with NaN
rows) -> bent_xy (N,2)``; :func:`register_method` adds one):

- ``ftr-authors``: :func:`~hops_graph.reference.bending.bend_trajectory` ``mode="authors"`` with the
  authors' defaults (Adam, lr 1e-4, 1000 steps, lambda 1e3, tape anchored at the world origin);
- ``ftr-converged``: the same energy run to convergence (``mode="converged"``) with
  ``lam=10`` and an iteration cap of 1000 Gauss-Newton steps. The regulariser is a *mean* over
  the N curvature entries, so at N ~ 6000 lambda 1e3 is stiff (measured on TUM: it ends where the
  authors' budget ends, 0.21 m); lambda 10 lets the tape follow the camera through the drift
  while the unsquared distance term keeps the passing outliers from dragging it. Measured: TUM
  converges in 574 steps (4 s at 5962 points), Aria in well under 100; the cap only guards.
- ``graph``: the factor graph's head path alone (:func:`hops_graph.graph.path.bend_path_graph`):
  IMU and curvature factors along the drifting path, a robust position prior per control point,
  Huber then Cauchy, with the graph's default noise models.

:func:`run_drift_cases` writes ``drift.csv`` (one row per dataset and method) and ``drift.md``
and returns the rows as a :class:`DriftRows` list, whose :meth:`~DriftRows.failures` lists the
failed cases (a method that raised or gave a non-finite path, a data file that cannot be read).
Datasets whose files are absent are logged and returned as rows with ``status="skipped"`` (not
failures). Each finished case is one INFO line (``bench: drift 2/6 tum_fr2_desk / graph: ok in
2.6 s, ATE 0.603 -> 0.010 m``).
"""
from __future__ import annotations

import csv
import logging
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.capture import CONFIDENCE_GATE
from ..errors import ConfigError
from ..sim.config import ImuConfig
from ..sim.sensors import imu_drift

log = logging.getLogger(__name__)

#: ``../shared/data/real`` relative to the project root (the checkout holding ``hops_graph/``).
DATA_ROOT = Path(__file__).resolve().parents[2].parent / "shared/data/real"
#: Body rate of the cases, Hz, and camera rate of the control points, Hz.
BODY_RATE_HZ = 60.0
CAMERA_RATE_HZ = 30.0
#: The drift of the cases: the simulator's model at 4x its default densities (see module docstring).
DRIFT_IMU = ImuConfig(heading_rw_deg_per_sqrt_s=1.0, position_rw_m_per_sqrt_s=0.1)

BendFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
CSV_FIELDS = ("dataset", "method", "status", "n_frames", "duration_s", "n_control", "n_outliers_gated_in",
              "ate_drift_m", "ate_bent_m", "ate_reduction", "runtime_s", "message")


@dataclass(frozen=True)
class ControlConfig:
    """The simulated camera positions. ``noise_m``: inlier noise std per axis, m; ``outlier_rate``:
    fraction of camera frames that are outliers, in [0, 1]; ``outlier_min_m``/``outlier_max_m``:
    outlier offset range, m; ``fail_rate``: fraction of camera frames without a localization;
    ``gate``: confidence gate (s_t >= gate is used)."""

    noise_m: float = 0.03
    outlier_rate: float = 0.15
    outlier_min_m: float = 1.0
    outlier_max_m: float = 3.0
    fail_rate: float = 0.2
    gate: float = CONFIDENCE_GATE


# ----------------------------------------------------------------------------- methods
def _ftr_authors(points_xy: np.ndarray, control_xy: np.ndarray) -> np.ndarray:
    from ..reference.bending import bend_trajectory

    return bend_trajectory(points_xy, control_xy, mode="authors")


def _ftr_converged(points_xy: np.ndarray, control_xy: np.ndarray) -> np.ndarray:
    from ..reference.bending import bend_trajectory

    return bend_trajectory(points_xy, control_xy, mode="converged", lam=10.0, iterations=1000)


def _graph(points_xy: np.ndarray, control_xy: np.ndarray) -> np.ndarray:
    from ..graph.path import bend_path_graph

    return bend_path_graph(points_xy, control_xy)


BENDING_METHODS: dict[str, BendFn] = {"ftr-authors": _ftr_authors, "ftr-converged": _ftr_converged,
                                      "graph": _graph}


def register_method(name: str, fn: BendFn) -> None:
    """Add (or replace) a bending method: ``fn(points_xy (N,2), control_xy (N,2, NaN rows)) -> (N,2)``."""
    BENDING_METHODS[name] = fn


# ----------------------------------------------------------------------------- datasets
def resample_positions(t: np.ndarray, p: np.ndarray, rate_hz: float = BODY_RATE_HZ) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N,3) at times ``t`` (s) resampled linearly to ``rate_hz``; times start at 0 s."""
    t = np.asarray(t, np.float64)
    t, first = np.unique(t, return_index=True)           # sorted, duplicates dropped
    p = np.asarray(p, np.float64)[first]
    tq = np.arange(0.0, t[-1] - t[0] + 1e-12, 1.0 / rate_hz)
    pq = np.column_stack([np.interp(tq + t[0], t, p[:, i]) for i in range(p.shape[1])])
    return tq, pq


def load_aria(root: Path) -> tuple[np.ndarray, np.ndarray]:
    """The Aria closed-loop device path (s, (N,3) m) at 60 Hz."""
    f = root / "aria_mps_sample" / "closed_loop_trajectory.csv"
    t, p = [], []
    with open(f, newline="") as fh:
        for row in csv.DictReader(fh):
            t.append(float(row["tracking_timestamp_us"]) * 1e-6)
            p.append([float(row["tx_world_device"]), float(row["ty_world_device"]), float(row["tz_world_device"])])
    return resample_positions(np.array(t), np.array(p))


def load_tum(root: Path) -> tuple[np.ndarray, np.ndarray]:
    """The TUM fr2/desk motion-capture path (s, (N,3) m) at 60 Hz."""
    rows = np.loadtxt(root / "tum_fr2_desk" / "fr2_desk_groundtruth.txt", comments="#")
    return resample_positions(rows[:, 0], rows[:, 1:4])


#: name -> (file that must exist, relative to the data root; loader)
DATASETS: dict[str, tuple[str, Callable[[Path], tuple[np.ndarray, np.ndarray]]]] = {
    "aria_mps_sample": ("aria_mps_sample/closed_loop_trajectory.csv", load_aria),
    "tum_fr2_desk": ("tum_fr2_desk/fr2_desk_groundtruth.txt", load_tum),
}


# ----------------------------------------------------------------------------- one case
def xy_ate(p_est: np.ndarray, p_gt: np.ndarray) -> float:
    """RMSE (m) of XY positions, no alignment."""
    d = np.asarray(p_est)[:, :2] - np.asarray(p_gt)[:, :2]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def control_points(p_true: np.ndarray, rng: np.random.Generator, cfg: ControlConfig = ControlConfig(),
                   every: int = 2) -> tuple[np.ndarray, dict]:
    """Gated camera positions (N,2) with NaN rows, from the true path (N,3); and counts."""
    n = len(p_true)
    cam = np.arange(0, n, every)
    k = len(cam)
    fail = rng.random(k) < cfg.fail_rate
    out = rng.random(k) < cfg.outlier_rate
    ang = rng.uniform(0.0, 2.0 * np.pi, k)
    r = rng.uniform(cfg.outlier_min_m, cfg.outlier_max_m, k)
    off = np.where(out[:, None], np.column_stack([r * np.cos(ang), r * np.sin(ang)]),
                   rng.normal(0.0, cfg.noise_m, (k, 2)))
    conf = np.where(out, rng.uniform(0.0, 0.6, k), rng.uniform(0.35, 1.0, k))
    keep = ~fail & (conf >= cfg.gate)
    C = np.full((n, 2), np.nan)
    C[cam[keep]] = p_true[cam[keep], :2] + off[keep]
    return C, {"n_control": int(keep.sum()), "n_outliers_gated_in": int((keep & out).sum())}


def make_case(t: np.ndarray, p_true: np.ndarray, seed: int, imu: ImuConfig = DRIFT_IMU,
              control: ControlConfig = ControlConfig()) -> tuple[np.ndarray, np.ndarray, dict]:
    """The drifting copy (N,3), the gated control points (N,2) and their counts; seeded
    (independent streams for the drift and the camera)."""
    s_drift, s_cam = np.random.SeedSequence(int(seed)).spawn(2)
    _, p_drift = imu_drift(t, p_true, np.random.default_rng(s_drift), imu)
    every = max(1, int(round(BODY_RATE_HZ / CAMERA_RATE_HZ)))
    C, counts = control_points(p_true, np.random.default_rng(s_cam), control, every)
    return p_drift, C, counts


class DriftRows(list):
    """The rows of :func:`run_drift_cases` (a list of dicts, keys :data:`CSV_FIELDS`)."""

    def failures(self) -> list[dict]:
        """The rows whose status is ``failed`` (skipped datasets are not failures)."""
        return [r for r in self if r.get("status") == "failed"]


def _skipped(dataset: str, method: str, message: str, status: str = "skipped") -> dict:
    row = {k: None for k in CSV_FIELDS}
    row.update(dataset=dataset, method=method, status=status, message=message)
    return row


def _check_known(names, known, what: str) -> list[str]:
    """``names`` as a list (default: all of ``known``); ConfigError naming the unknown ones."""
    names = list(names) if names is not None else list(known)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ConfigError(f"unknown {what}(s) {', '.join(map(repr, unknown))} (known: {', '.join(known)})")
    return names


def _read_dataset(root: Path, name: str) -> tuple[str, tuple[np.ndarray, np.ndarray] | str]:
    """``("ok", (t, p))``: the dataset's truth at the body rate; ``("skipped", why)`` when its file
    is absent; ``("failed", why)`` when it cannot be read."""
    rel, loader = DATASETS[name]
    if not (root / rel).exists():
        return "skipped", f"{root / rel} is absent"
    try:
        t, p_true = loader(root)
        if len(t) < 2 or not np.all(np.isfinite(p_true)):
            raise ValueError("fewer than two finite positions")
    except Exception as e:  # a damaged data file fails its cases, not the bench
        return "failed", f"reading {root / rel}: {type(e).__name__}: {' '.join(str(e).split())[:200]}"
    return "ok", (t, p_true)


def _bend_row(name: str, method: str, t: np.ndarray, p_true: np.ndarray, p_drift: np.ndarray, C: np.ndarray,
              counts: dict, ate0: float) -> dict:
    """One case: bend the drifting path with ``method`` and score it (a raising or non-finite
    method gives ``status="failed"``)."""
    row = {"dataset": name, "method": method, "n_frames": len(t), "duration_s": float(t[-1]),
           "ate_drift_m": ate0, **counts, "message": ""}
    t0 = time.perf_counter()
    try:
        bent = np.asarray(BENDING_METHODS[method](p_drift[:, :2].copy(), C.copy()))
        row["ate_bent_m"] = xy_ate(bent, p_true)
        if math.isfinite(row["ate_bent_m"]):
            row["status"] = "ok"
            row["ate_reduction"] = 1.0 - row["ate_bent_m"] / ate0 if ate0 > 0 else None
        else:
            row.update(status="failed", ate_bent_m=None, ate_reduction=None,
                       message="the bent path is not finite")
    except Exception as e:  # one failing method must not stop the others
        log.debug("drift case %s / %s failed", name, method, exc_info=True)
        row.update(status="failed", ate_bent_m=None, ate_reduction=None,
                   message=f"{type(e).__name__}: {' '.join(str(e).split())}")
    row["runtime_s"] = time.perf_counter() - t0
    return row


def _dataset_rows(name: str, di: int, root: Path, methods: list[str], seed: int, imu: ImuConfig,
                  control: ControlConfig, progress: list[int]) -> list[dict]:
    """The rows of one dataset (index ``di``), one per method; ``progress``: [done, total], updated."""
    status, truth = _read_dataset(root, name)
    if status != "ok":
        progress[0] += len(methods)
        if status == "skipped":
            log.info("bench: drift %d/%d %s: skipped, %s", progress[0], progress[1], name, truth)
        else:
            log.warning("bench: drift %d/%d %s: FAILED: %s", progress[0], progress[1], name, truth)
        return [_skipped(name, m, truth, status) for m in methods]
    t, p_true = truth
    p_drift, C, counts = make_case(t, p_true, seed * 1000 + di, imu, control)
    ate0 = xy_ate(p_drift, p_true)
    log.info("drift case %s: %d frames (%.1f s), drift ATE %.3f m, %d control points (%d outliers pass the gate)",
             name, len(t), t[-1], ate0, counts["n_control"], counts["n_outliers_gated_in"])
    rows = []
    for m in methods:
        row = _bend_row(name, m, t, p_true, p_drift, C, counts, ate0)
        progress[0] += 1
        head = f"bench: drift {progress[0]}/{progress[1]} {name} / {m}"
        if row["status"] == "ok":
            log.info("%s: ok in %.1f s, ATE %.3f -> %.3f m", head, row["runtime_s"], ate0, row["ate_bent_m"])
        else:
            log.warning("%s: FAILED: %s", head, row["message"])
        rows.append({k: row.get(k) for k in CSV_FIELDS})
    return rows


def run_drift_cases(out_dir: str | Path, methods: list[str] | tuple[str, ...] | None = None, seed: int = 0,
                    datasets: list[str] | tuple[str, ...] | None = None, data_root: str | Path | None = None,
                    imu: ImuConfig = DRIFT_IMU, control: ControlConfig = ControlConfig()) -> DriftRows:
    """Run every (dataset, method) drift case; write ``out_dir/drift.csv`` and ``drift.md``.

    ``methods``: names in :data:`BENDING_METHODS` (default all); ``datasets``: names in
    :data:`DATASETS` (default all); ``data_root``: the real-data folder (default :data:`DATA_ROOT`).
    Returns one dict per row (keys :data:`CSV_FIELDS`) in a :class:`DriftRows` list; absent data
    gives ``status="skipped"`` and a failing method or unreadable data ``status="failed"`` with the
    error as ``message`` (:meth:`DriftRows.failures`). Unknown method or dataset names are a
    :class:`~hops_graph.errors.ConfigError` before anything runs.
    """
    root = Path(data_root) if data_root is not None else DATA_ROOT
    methods = _check_known(methods, BENDING_METHODS, "bending method")
    datasets = _check_known(datasets, DATASETS, "drift dataset")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = DriftRows()
    progress = [0, len(datasets) * len(methods)]
    log.info("bench: drift cases: %d dataset(s) x %d method(s) into %s", len(datasets), len(methods), out)
    for di, name in enumerate(datasets):
        rows += _dataset_rows(name, di, root, methods, seed, imu, control, progress)
    _write(out, rows, seed, imu, control)
    return rows


def _fmt(v, nd=3) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def _write(out: Path, rows: list[dict], seed: int, imu: ImuConfig, control: ControlConfig) -> None:
    with open(out / "drift.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r[k]) for k in CSV_FIELDS})
    lines = ["# Drift correction on real head paths", "",
             f"Seed {seed}. Drift: `imu_drift` with {asdict(imu)}. Control points: {asdict(control)}, "
             f"at {CAMERA_RATE_HZ:g} Hz on a {BODY_RATE_HZ:g} Hz path. ATE: XY RMSE against the truth, no alignment.", "",
             "| dataset | method | status | frames | control | outliers in | ATE drift (m) | ATE bent (m) | reduction | run time (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        red = "" if r.get("ate_reduction") is None else f"{100 * r['ate_reduction']:.0f} %"
        lines.append(f"| {r['dataset']} | {r['method']} | {r['status']} | {_fmt(r['n_frames'])} | {_fmt(r['n_control'])} "
                     f"| {_fmt(r['n_outliers_gated_in'])} | {_fmt(r['ate_drift_m'])} | {_fmt(r['ate_bent_m'])} | {red} "
                     f"| {_fmt(r['runtime_s'], 2)} |" + (f" {r['message']}" if r.get("message") else ""))
    (out / "drift.md").write_text("\n".join(lines) + "\n")

"""Project Aria MPS readers: the device trajectory CSV (:func:`read_aria_trajectory`) and the
global points CSV (:func:`read_aria_points`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import limits
from ..core.geometry import make_pose
from .bounded_text import _read_csv_columns
from .import_common import QUAT_NORM_TOLERANCE, _check_span, _drop_repeats, _fail, _robust


def _aria_columns(header: list[str]) -> list[str]:
    frame = "odometry" if "tx_odometry_device" in header else "world"
    return ["tracking_timestamp_us"] + [f"{a}_{frame}_device" for a in ("tx", "ty", "tz", "qx", "qy", "qz", "qw")]


def _check_positions(path: Path, p: np.ndarray, lines: np.ndarray) -> None:
    far = np.abs(p).max(axis=1) > limits.MAX_POSITION_M
    if far.any():
        k = int(np.argmax(far))
        _fail(path, f"line {lines[k]}: position ({', '.join(f'{x:g}' for x in p[k])}) m is beyond "
                    f"+-{limits.MAX_POSITION_M:g} m (hops_graph.limits.MAX_POSITION_M)")


@_robust("Aria trajectory CSV")
def read_aria_trajectory(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Aria MPS ``closed_loop_trajectory.csv`` (``*_world_device``) or ``open_loop_trajectory.csv``
    (``*_odometry_device``) -> ``(t (K,) s from tracking_timestamp_us, T (K,4,4) device poses)``.
    Rows repeating the previous time stamp are dropped; times that go back are refused."""
    path = Path(path)
    a, lines = _read_csv_columns(path, _aria_columns, "Aria trajectory CSV")
    t = a[:, 0] * 1e-6
    far = np.abs(t) > limits.MAX_ABS_TIME_S
    if far.any():
        k = int(np.argmax(far))
        _fail(path, f"line {lines[k]}: time {t[k]:g} s is beyond +-{limits.MAX_ABS_TIME_S:g} s "
                    "(hops_graph.limits.MAX_ABS_TIME_S)", key="tracking_timestamp_us")
    keep = _drop_repeats(t, path, lambda k: (f"line {lines[k]}: ", {"key": "tracking_timestamp_us"}))
    a, t, lines = a[keep], t[keep], lines[keep]
    _check_positions(path, a[:, 1:4], lines)
    _check_span(t, path, "the trajectory")
    q = a[:, 4:8]
    norm = np.linalg.norm(q, axis=1)
    bad = np.abs(norm - 1.0) > QUAT_NORM_TOLERANCE
    if bad.any():
        k = int(np.argmax(bad))
        _fail(path, f"line {lines[k]}: quaternion [{', '.join(f'{x:g}' for x in q[k])}] is not a unit quaternion "
                    f"(norm {norm[k]:.6g})")
    return t, make_pose(Rotation.from_quat(q / norm[:, None]).as_matrix(), a[:, 1:4])


@_robust("Aria points CSV")
def read_aria_points(path: str | Path, max_dist_std_m: float | None = None) -> np.ndarray:
    """Aria MPS ``global_points.csv.gz`` (or ``semidense_points.csv.gz``) -> points (P,3) m in the
    world frame (``px_world py_world pz_world``). With ``max_dist_std_m`` only points whose
    ``dist_std`` (m) is at most that are kept."""
    path = Path(path)
    cols = ["px_world", "py_world", "pz_world"] + (["dist_std"] if max_dist_std_m is not None else [])
    a, lines = _read_csv_columns(path, cols, "Aria points CSV")
    _check_positions(path, a[:, :3], lines)
    if max_dist_std_m is not None:
        a = a[a[:, 3] <= max_dist_std_m]
        if not len(a):
            _fail(path, f"no point has dist_std <= {max_dist_std_m:g} m (--opt max_dist_std_m)", key="dist_std")
    return a[:, :3].copy()


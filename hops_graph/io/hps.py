"""HPS dataset readers: the IMU motion pickle (:func:`read_hps_motion`) and the camera
localizations JSON (:func:`read_hps_camera`); the scene cloud is read by
:func:`hops_graph.io.points.read_points`."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import limits
from ..core.geometry import make_pose
from .import_common import (CAMERA_RATE_HZ, HPS_RATE_HZ, _fail, _frame_times, _numbers, _position, _read_json,
                            _robust, _show, _unit_quat)
from .safe_pickle import load_pickle
from .smpl import SmplMotion, _smpl_arrays


@_robust("HPS motion pickle")
def read_hps_motion(path: str | Path, rate_hz: float = HPS_RATE_HZ) -> SmplMotion:
    """HPS IMU motion pickle: a dict with ``poses`` (N,72) rad and ``transes`` (N,3) m, at
    ``rate_hz`` Hz (times ``k / rate_hz`` s). Loaded with the restricted, bounded unpickler."""
    path = Path(path)
    rate_hz = limits.check_rate(rate_hz, "--rate-hz")
    data = load_pickle(path)
    if not isinstance(data, dict):
        _fail(path, f"must hold a dict with 'poses' and 'transes', got {_show(data)}")
    for k in ("poses", "transes"):
        if k not in data:
            _fail(path, "required key is missing", key=k)
    p, tr = _smpl_arrays(path, data["poses"], data["transes"], "poses", "transes", allow_body_only=False)
    return SmplMotion(_frame_times(path, p.shape[0], rate_hz, "poses"), p, tr, None)


@_robust("HPS camera JSON")
def read_hps_camera(path: str | Path, rate_hz: float = CAMERA_RATE_HZ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """HPS camera localizations JSON -> ``(t (M,) s, T_world_camera (M,4,4), confidence (M,))``.

    Keys are frame indices (times ``index / rate_hz`` s); a ``null`` value is a failed
    localization (NaN block, confidence 0), a ``{"position": [x,y,z] m, "quaternion": [w,x,y,z]}``
    one has confidence 1 (HPS stores no score).
    """
    path = Path(path)
    rate_hz = limits.check_rate(rate_hz, "--camera-rate-hz")
    data = _read_json(path, "camera localization JSON")
    if not isinstance(data, dict) or not data:
        _fail(path, "must hold a non-empty JSON object {frame_index: {position, quaternion} | null}")
    frames: list[tuple[int, str]] = []
    for k in data:
        s = k.strip()
        if not (s.isdigit() or (s[:1] == "-" and s[1:].isdigit())) or len(s) > 12:
            _fail(path, f"frame keys must be integer frame indices, got {_show(k)}", key=k[:40])
        idx = int(s)
        if idx < 0:
            _fail(path, "frame index must not be negative", key=k)
        if idx > limits.MAX_FRAMES:
            _fail(path, f"frame index {idx} is beyond the limit of {limits.MAX_FRAMES} "
                        "(hops_graph.limits.MAX_FRAMES)", key=k)
        frames.append((idx, k))
    frames.sort()
    idxs = [i for i, _ in frames]
    dup = next((a for a, b in zip(idxs, idxs[1:]) if a == b), None)
    if dup is not None:
        _fail(path, f"frame index {dup} appears twice")
    if idxs[-1] / rate_hz > limits.MAX_DURATION_S:
        _fail(path, f"frame index {idxs[-1]} at {rate_hz:g} Hz is {idxs[-1] / rate_hz:.6g} s, beyond the limit of "
                    f"{limits.MAX_DURATION_S:g} s (hops_graph.limits.MAX_DURATION_S)", key=frames[-1][1])
    t = np.asarray(idxs, np.float64) / rate_hz
    m = len(frames)
    T = np.full((m, 4, 4), np.nan)
    conf = np.zeros(m)
    for row, (idx, k) in enumerate(frames):
        v = data[k]
        if v is None:
            continue
        if not isinstance(v, dict):
            _fail(path, f"must be null or an object with position and quaternion, got {_show(v)}", key=k)
        for sub in ("position", "quaternion"):
            if sub not in v:
                _fail(path, "required key is missing", key=f"{k}.{sub}")
        pos = _position(v["position"], path, f"{k}.position")
        q = _unit_quat(_numbers(v["quaternion"], 4, path, f"{k}.quaternion"), path, {"key": f"{k}.quaternion"})
        T[row] = make_pose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), pos)
        conf[row] = 1.0
    return t, T, conf

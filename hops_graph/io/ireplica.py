"""iReplica readers: object anchor JSON files (:func:`read_ireplica_object`) and the motion JSON
list (:func:`read_ireplica_motion`)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import limits
from ..core.geometry import make_pose
from .import_common import (_check_increasing, _check_span, _fail, _numbers, _position, _read_json, _robust,
                            _show, _time, _unit_quat)
from .smpl import SmplMotion, _smpl_arrays


@dataclass
class AnchorObject:
    """An iReplica object anchor file: ``center`` (3,) m, ``hinge_point``/``hinge_axis`` (3,) or
    None, ``t`` (K,) s and ``T`` (K,4,4) object poses in the file's world."""

    center: np.ndarray | None
    hinge_point: np.ndarray | None
    hinge_axis: np.ndarray | None
    t: np.ndarray
    T: np.ndarray


def _check_entry(e, keys: tuple[str, ...], path: Path, key: str) -> None:
    """Fail (naming ``key``) unless the list entry ``e`` is a JSON object holding every one of ``keys``."""
    if not isinstance(e, dict):
        _fail(path, f"must be an object with {', '.join(keys[:-1])} and {keys[-1]}", key=key)
    for sub in keys:
        if sub not in e:
            _fail(path, "required key is missing", key=f"{key}.{sub}")


@_robust("iReplica object JSON")
def read_ireplica_object(path: str | Path) -> AnchorObject:
    """iReplica object anchor JSON -> :class:`AnchorObject` (poses in the file's world).

    ``center`` (3 numbers, optional); ``hinge`` (optional): 3 numbers are a point on the hinge
    axis, whose direction is then the world's vertical; 6 numbers are a point and a direction;
    ``locations``: a non-empty list of ``{"time" s, "position" [x,y,z] m, "quaternion" [w,x,y,z]}``
    with strictly increasing times.
    """
    path = Path(path)
    d = _read_json(path, "iReplica object JSON")
    if not isinstance(d, dict):
        _fail(path, f"must hold a JSON object with 'locations', got {_show(d)}")
    center = _position(d["center"], path, "center") if d.get("center") is not None else None
    hp = ha = None
    if d.get("hinge") is not None:
        h = d["hinge"]
        n = len(h) if isinstance(h, list) else None
        if n not in (3, 6):
            _fail(path, "must be 3 numbers (a point on the axis) or 6 (point and axis direction)", key="hinge")
        h = _numbers(h, n, path, "hinge", limits.MAX_POSITION_M, "m (hops_graph.limits.MAX_POSITION_M)")
        hp = h[:3]
        if n == 6:
            ha = h[3:]
            if np.linalg.norm(ha) < 1e-9:
                _fail(path, "hinge axis direction must not be zero", key="hinge")
            ha = ha / np.linalg.norm(ha)
    if "locations" not in d:
        _fail(path, "required key is missing", key="locations")
    locs = d["locations"]
    if not isinstance(locs, list) or not locs:
        _fail(path, "must be a non-empty list of {time, position, quaternion}", key="locations")
    t = np.zeros(len(locs))
    T = np.zeros((len(locs), 4, 4))
    for i, e in enumerate(locs):
        _check_entry(e, ("time", "position", "quaternion"), path, f"locations[{i}]")
        t[i] = _time(e["time"], path, f"locations[{i}].time")
        pos = _position(e["position"], path, f"locations[{i}].position")
        q = _unit_quat(_numbers(e["quaternion"], 4, path, f"locations[{i}].quaternion"), path,
                       {"key": f"locations[{i}].quaternion"})
        T[i] = make_pose(Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix(), pos)
    _check_increasing(t, path, lambda k: ("", {"key": f"locations[{k}].time"}))
    _check_span(t, path, "locations")
    return AnchorObject(center, hp, ha, t, T)


@_robust("iReplica motion JSON")
def read_ireplica_motion(path: str | Path) -> SmplMotion:
    """iReplica motion JSON: a list of ``{"time" s, "pose" (72 SMPL axis-angle, rad), "shape"
    (betas, optional), "translation" (3, m)}`` with strictly increasing times."""
    path = Path(path)
    d = _read_json(path, "iReplica motion JSON")
    if not isinstance(d, list) or not d:
        _fail(path, "must hold a non-empty JSON list of {time, pose, shape, translation}")
    n = len(d)
    if n > limits.MAX_FRAMES:
        _fail(path, f"holds {n} frames, more than the limit of {limits.MAX_FRAMES} (hops_graph.limits.MAX_FRAMES)")
    t, poses, trans = np.zeros(n), np.zeros((n, 72)), np.zeros((n, 3))
    shape = None
    for i, e in enumerate(d):
        _check_entry(e, ("time", "pose", "translation"), path, f"[{i}]")
        t[i] = _time(e["time"], path, f"[{i}].time")
        poses[i] = _numbers(e["pose"], 72, path, f"[{i}].pose")
        trans[i] = _numbers(e["translation"], 3, path, f"[{i}].translation")
        if i == 0 and e.get("shape") is not None:
            shape = _numbers(e["shape"], None, path, f"[{i}].shape")
    _check_increasing(t, path, lambda k: ("", {"key": f"[{k}].time"}))
    _check_span(t, path, "the motion")
    poses, trans = _smpl_arrays(path, poses, trans, "pose", "translation", allow_body_only=False)
    return SmplMotion(t, poses, trans, shape)

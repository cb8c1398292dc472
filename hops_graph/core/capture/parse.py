"""Parsers of the capture's files: ``meta.json``, ``body.npz``, pose streams, ``calib.json``,
``contacts.json`` and ``objects/<name>/``; each returns a model object or raises CaptureError."""
from __future__ import annotations

import logging
import os
import unicodedata
from pathlib import Path

import numpy as np

from ... import FORMAT_NAME, FORMAT_VERSIONS, limits
from ...errors import CaptureError
from .checks import (POSE_TOLERANCE, TIME_TOLERANCE, _check_array, _check_confidence, _check_poses,
                     _check_positions, _check_times, _fail, _first_bad, _number, _require, _short, check_name)
from .files import _inside_root, _load_json, _load_npz
from .model import (CALIB_KEYS, HANDS, MOTIONS, ROLES, BodyStream, Calibration, ContactInterval, Hinge, Meta,
                    ObjectLocalizations, SceneObject)
from .points import _read_model

log = logging.getLogger(__package__)  # one logger for the whole capture package, as before the split


def _parse_body(data: dict, file: Path) -> BodyStream:
    t = _check_array(data, "t", file, (None,), dims="(N,)")
    _check_times(t, file)
    n = t.shape[0]
    names = _check_array(data, "joint_names", file, (None,), kind="U", dims="(J,)")
    J = names.shape[0]
    if J == 0:
        _fail(file, "must name at least one joint", key="joint_names")
    names_t = tuple(str(s) for s in names)
    if len(set(names_t)) != J:
        seen: set[str] = set()
        dup = next(s for s in names_t if s in seen or seen.add(s))
        _fail(file, f"joint names must be unique ('{dup}' repeats)", key="joint_names")
    parents = _check_array(data, "parents", file, (J,), kind="i", dims="(J,)").astype(np.int64)
    if parents[0] != -1:
        _fail(file, "joint 0 must be the root (parent -1)", key="parents")
    bad = (parents >= np.arange(J)) | (parents < -1)
    bad[0] = False
    if bad.any():
        j = _first_bad(bad)
        _fail(file, f"parents[j] < j must hold, joint {j} ('{names_t[j]}') has parent {parents[j]}", key="parents")
    if (parents[1:] == -1).any():
        j = int(np.argmax(parents[1:] == -1)) + 1
        _fail(file, f"only joint 0 may have parent -1, joint {j} ('{names_t[j]}') has it too", key="parents")
    offsets = _check_array(data, "offsets", file, (J, 3), dims="(J,3)", per_frame=False)
    _check_positions(offsets, file, "offsets", "offset", per_frame=False)
    if np.abs(offsets[0]).max() > POSE_TOLERANCE:
        log.warning("%s: offsets[0] of the root is %s, not zeros; forward kinematics ignores it "
                    "(put the root's position into root_translation)", file, offsets[0].tolist())
    rv = _check_array(data, "local_rotvec", file, (n, J, 3), dims="(N,J,3)")
    tr = _check_array(data, "root_translation", file, (n, 3), dims="(N,3)")
    _check_positions(tr, file, "root_translation")
    return BodyStream(t, names_t, parents, offsets, rv, tr)


def _parse_pose_stream(data: dict, file: Path, key: str,
                       rate: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = _check_array(data, "t", file, (None,), dims="(N,)")
    _check_times(t, file, rate=rate)
    m = t.shape[0]
    T = _check_array(data, key, file, (m, 4, 4), finite=False, dims="(len(t),4,4)")
    valid = _check_poses(T, file, key, allow_nan_rows=True)
    c = _check_array(data, "confidence", file, (m,), finite=False, dims="(len(t),)")
    _check_confidence(c, valid, file)
    return t, T, c


def _parse_matrix(value, file: Path, key: str) -> np.ndarray:
    try:
        T = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError, RecursionError):
        _fail(file, "must be a 4x4 list of numbers", key=key)
    if T.shape != (4, 4):
        _fail(file, f"must be 4x4, got shape {T.shape}", key=key)
    try:
        _check_poses(T[None], file, key, allow_nan_rows=False)
    except CaptureError as e:  # a single matrix: no frame to name
        raise CaptureError(file, e.detail, key=key) from None
    return T


def _parse_calib(path: Path) -> Calibration:
    if not os.path.lexists(path):
        return Calibration()
    d = _load_json(path)
    unknown = sorted(set(d) - set(CALIB_KEYS))
    if unknown:
        log.warning("%s: ignoring unknown keys %s (known: %s)", path, ", ".join(unknown),
                    ", ".join(CALIB_KEYS))
    c = Calibration()
    if d.get("T_head_camera") is not None:
        c.T_head_camera = _parse_matrix(d["T_head_camera"], path, "T_head_camera")
    if d.get("T_world_imu") is not None:
        c.T_world_imu = _parse_matrix(d["T_world_imu"], path, "T_world_imu")
    if d.get("camera_time_offset") is not None:
        v = d["camera_time_offset"]
        x = _number(v)
        if x is None:
            _fail(path, f"must be a finite number of seconds, got {_short(v)}", key="camera_time_offset")
        if abs(x) > limits.MAX_ABS_TIME_S:
            _fail(path, f"offset {x:g} s is beyond the limit of +-{limits.MAX_ABS_TIME_S:g} s "
                        "(hops_graph.limits.MAX_ABS_TIME_S)", key="camera_time_offset")
        c.camera_time_offset = x
    return c


def _parse_meta(path: Path) -> Meta:
    d = _load_json(path)
    fmt = _require(d, "format", path)
    if fmt != FORMAT_NAME:
        _fail(path, f"unknown format {_short(fmt)}, expected '{FORMAT_NAME}'", key="format")
    ver = _require(d, "version", path)
    known = ", ".join(str(v) for v in FORMAT_VERSIONS)
    if type(ver) is not int:
        _fail(path, f"must be the integer {known}, got {type(ver).__name__} {_short(ver)}", key="version")
    if ver not in FORMAT_VERSIONS:
        _fail(path, f"unknown version {ver}: this reader knows version {known}", key="version")
    if "name" in d:
        name = check_name(d["name"], path, key="name", what="sequence name")
    else:
        name = check_name(path.parent.name, path, key="name",
                          what="sequence name (the folder's name, as meta.json has no 'name' to use instead)")
    roles = _require(d, "body_roles", path)
    if not isinstance(roles, dict):
        _fail(path, "must map role names to joint names", key="body_roles")
    for r in ROLES:
        if r not in roles:
            _fail(path, f"role '{r}' is missing (roles needed: {', '.join(ROLES)})", key=f"body_roles.{r}")
    for r, j in roles.items():
        if not isinstance(j, str):
            _fail(path, f"must be a joint name, got {_short(j)}", key=f"body_roles.{r}")
    extra = {k: v for k, v in d.items() if k not in ("format", "version", "name", "body_roles")}
    return Meta(name=name, body_roles=dict(roles), format=fmt, version=ver, extra=extra)


_HAND_ROLES = {"left": ("left_hand",), "right": ("right_hand",), "both": ("left_hand", "right_hand")}


def _parse_contacts(path: Path, objects: dict[str, SceneObject], t_body: np.ndarray) -> list[ContactInterval]:
    """``contacts.json``; each interval must span at least one body frame step, a hand may not be
    in two intervals at once, and there are at most N/2 intervals for N body frames."""
    d = _load_json(path)
    items = _require(d, "intervals", path)
    if not isinstance(items, list):
        _fail(path, "must be a list of intervals", key="intervals")
    n = len(t_body)
    if len(items) > n // 2:
        _fail(path, f"holds {len(items)} intervals, more than the {n // 2} that {n} body frames allow "
                    "(each interval spans at least one body frame step)", key="intervals")
    dt = float(np.median(np.diff(t_body))) if n > 1 else None
    out = []
    for i, it in enumerate(items):
        key = f"intervals[{i}]"
        if not isinstance(it, dict):
            _fail(path, "must be an object with object, start, end, hands", key=key)
        for k in ("object", "start", "end", "hands"):
            if k not in it:
                _fail(path, "required key is missing", key=f"{key}.{k}")
        if not isinstance(it["object"], str) or it["object"] not in objects:
            o = it["object"] if isinstance(it["object"], str) else _short(it["object"])
            _fail(path, f"names object '{str(o)[:60]}', which has no objects/{str(o)[:60]}/ folder",
                  key=f"{key}.object")
        se = []
        for k in ("start", "end"):
            x = _number(it[k])
            if x is None:
                _fail(path, f"must be a finite time in seconds, got {_short(it[k])}", key=f"{key}.{k}")
            se.append(x)
        if not isinstance(it["hands"], str) or it["hands"] not in HANDS:
            _fail(path, f"must be one of {', '.join(HANDS)}, got {_short(it['hands'])}", key=f"{key}.hands")
        s, e = se
        if not s < e:
            _fail(path, f"start ({s:g} s) must be before end ({e:g} s)", key=key)
        if s < t_body[0] - TIME_TOLERANCE or e > t_body[-1] + TIME_TOLERANCE:
            _fail(path, f"interval [{s:g}, {e:g}] s lies outside the recording "
                        f"[{t_body[0]:g}, {t_body[-1]:g}] s of body.npz", key=key)
        if dt is None:
            _fail(path, f"interval [{s:g}, {e:g}] s cannot span a body frame step: body.npz has a single frame",
                  key=key)
        if e - s < dt * (1.0 - 1e-6):
            _fail(path, f"interval [{s:.9g}, {e:.9g}] s lasts {e - s:g} s, shorter than one body frame step "
                        f"({dt:g} s): an interval must span at least one step", key=key)
        out.append(ContactInterval(it["object"], s, e, it["hands"]))
    _refuse_overlaps(path, out, objects)
    return out


def _refuse_overlaps(path: Path, out: list[ContactInterval], objects) -> None:
    """Intervals of one object may not overlap, nor may two intervals of one hand."""
    for name in objects:
        mine = sorted((i for i, c in enumerate(out) if c.object == name), key=lambda i: (out[i].start, i))
        for i, j in zip(mine, mine[1:]):
            a, b = out[i], out[j]
            if b.start < a.end:
                _fail(path, f"intervals of object '{name}' overlap (intervals[{i}] [{a.start:g}, {a.end:g}] s and "
                            f"intervals[{j}] [{b.start:g}, {b.end:g}] s)", key=f"intervals[{max(i, j)}]")
    for role in ("left_hand", "right_hand"):
        mine = sorted((i for i, c in enumerate(out) if role in _HAND_ROLES[c.hands]),
                      key=lambda i: (out[i].start, i))
        for i, j in zip(mine, mine[1:]):
            a, b = out[i], out[j]
            if b.start < a.end:
                _fail(path, f"the {role.replace('_', ' ')} touches two objects at once: intervals[{i}] "
                            f"('{a.object}', [{a.start:g}, {a.end:g}] s) and intervals[{j}] ('{b.object}', "
                            f"[{b.start:g}, {b.end:g}] s) overlap", key=f"intervals[{max(i, j)}]")


def _parse_object(folder: Path) -> SceneObject:
    name = check_name(folder.name, folder, what="object name (the folder's name)")
    _inside_root(folder, "object folder")
    jpath = folder / "object.json"
    d = _load_json(jpath)
    motion = _require(d, "motion", jpath)
    if not isinstance(motion, str) or motion not in MOTIONS:
        _fail(jpath, f"must be one of {', '.join(MOTIONS)}, got {_short(motion)}", key="motion")
    hinge = None
    if motion == "hinge":
        h = _require(d, "hinge", jpath)
        if not isinstance(h, dict):
            _fail(jpath, "must be an object with point and axis", key="hinge")
        vec = {}
        for k in ("point", "axis"):
            if k not in h:
                _fail(jpath, "required key is missing", key=f"hinge.{k}")
            v = h[k]
            xs = [_number(x) for x in v] if isinstance(v, list) and len(v) == 3 else None
            if xs is None or any(x is None for x in xs):
                _fail(jpath, f"must be a list of 3 finite numbers, got {_short(v)}", key=f"hinge.{k}")
            vec[k] = np.asarray(xs, np.float64)
        _check_positions(vec["point"], jpath, "hinge.point", "hinge point", per_frame=False)
        norm = np.linalg.norm(vec["axis"])
        if norm < 1e-9:
            _fail(jpath, "hinge axis must not be zero", key="hinge.axis")
        hinge = Hinge(vec["point"], vec["axis"] / norm)
    elif "hinge" in d:
        log.warning("%s: ignoring 'hinge', which only applies to motion 'hinge' (motion is '%s')",
                    jpath, motion)
    model_file = d.get("model", "model.ply")
    if not isinstance(model_file, str) or not model_file:
        _fail(jpath, f"must be a file name, got {_short(model_file)}", key="model")
    if len(model_file) > 255 or any(unicodedata.category(c) in ("Cc", "Cs") for c in model_file):
        _fail(jpath, f"must be a plain file name, got {_short(model_file)}", key="model")
    if Path(model_file).is_absolute() or ".." in Path(model_file).parts:
        _fail(jpath, f"must be a file inside objects/{name}/, got {model_file!r}", key="model")
    model = _read_model(folder / model_file)
    lpath = folder / "localizations.npz"
    t, T, c = _parse_pose_stream(_load_npz(lpath), lpath, "T_world_object", rate=False)
    return SceneObject(name, motion, model, ObjectLocalizations(t, T, c), hinge, model_file)

"""The capture writer: :func:`write_capture` writes a capture folder atomically and reads it back."""
from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np

from ...errors import CaptureError
from .model import BodyStream, Calibration, Capture
from .points import _write_model, _write_points_file
from .read import read_capture

log = logging.getLogger(__package__)  # one logger for the whole capture package, as before the split


def _body_to_npz(b: BodyStream) -> dict[str, np.ndarray]:
    return {"t": np.asarray(b.t, np.float64), "joint_names": np.array(b.joint_names, dtype=str),
            "parents": np.asarray(b.parents, np.int64), "offsets": np.asarray(b.offsets, np.float64),
            "local_rotvec": np.asarray(b.local_rotvec, np.float64),
            "root_translation": np.asarray(b.root_translation, np.float64)}


def _calib_to_json(c: Calibration) -> dict:
    d = {}
    if c.T_head_camera is not None:
        d["T_head_camera"] = np.asarray(c.T_head_camera).tolist()
    if c.T_world_imu is not None:
        d["T_world_imu"] = np.asarray(c.T_world_imu).tolist()
    if c.camera_time_offset is not None:
        d["camera_time_offset"] = float(c.camera_time_offset)
    return d


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serializable")


def _write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(data, indent=2, allow_nan=False, default=_json_default) + "\n",
                    encoding="utf-8")


def _check_folder_name(name: str, what: str) -> None:
    if not isinstance(name, str) or not name or name.startswith(".") or Path(name).name != name:
        raise CaptureError(what, f"object name {name!r} must be a plain folder name "
                                 "(no slashes, not empty, not starting with '.')")


def write_capture(cap: Capture, path: str | Path, overwrite: bool = False,
                  gt_points: dict[int, np.ndarray] | None = None, validate: bool = True,
                  inputs=()) -> Path:
    """Write ``cap`` as a capture folder at ``path``, atomically (staging folder, then swap).

    ``gt_points`` optionally maps body-frame indices to ground-truth point clouds (P,3) that are
    written to ``gt/points/frame_<index>.npy``. With ``validate`` (the default) the written
    folder is read back with :func:`read_capture` before it is moved into place, so a capture
    that breaks the format raises :class:`CaptureError` (naming the file as it would be under
    ``path``) and nothing is left behind. An existing non-empty ``path`` is replaced only with
    ``overwrite`` and only when it is a capture folder of ours; never the capture's own source
    (``cap.path``), one of ``inputs``, or a folder holding them
    (:func:`hops_graph.outputs.claim_output`, which raises
    :class:`~hops_graph.outputs.OutputError`).
    """
    from ...outputs import claim_output, staged_dir

    ins = [*inputs, *([cap.path] if getattr(cap, "path", None) else [])]
    dest = claim_output(path, "capture", force=overwrite, inputs=ins)
    for name, obj in cap.objects.items():
        _check_folder_name(name, "objects/")
        mf = Path(obj.model_file)
        if not obj.model_file or mf.is_absolute() or ".." in mf.parts:
            raise CaptureError(f"objects/{name}/object.json", f"must be a file inside objects/{name}/, "
                                                              f"got '{obj.model_file}'", key="model")
    with staged_dir(dest) as tmp:
        _write_tree(cap, tmp, gt_points)
        if validate:
            try:
                read_capture(tmp)
            except CaptureError as e:
                # the file was never written: say so, so that the message points at the source
                raise CaptureError(str(e.file).replace(str(tmp), str(dest)),
                                   f"not written, the capture would be invalid: {e.detail}",
                                   key=e.key, frame=e.frame) from None
    cap.path = dest
    log.debug("wrote capture %s", dest)
    return dest


def _write_tree(cap: Capture, tmp: Path, gt_points: dict[int, np.ndarray] | None) -> None:
    meta = {"format": cap.meta.format, "version": cap.meta.version, "name": cap.meta.name,
            "body_roles": cap.meta.body_roles}
    meta.update({k: v for k, v in cap.meta.extra.items() if k not in meta})
    _write_json(tmp / "meta.json", meta)
    np.savez(tmp / "body.npz", **_body_to_npz(cap.body))
    if len(cap.camera.t):
        np.savez(tmp / "camera.npz", t=np.asarray(cap.camera.t, np.float64),
                 T_world_camera=np.asarray(cap.camera.T_world_camera, np.float64),
                 confidence=np.asarray(cap.camera.confidence, np.float64))
    contacts = {"intervals": [{"object": c.object, "start": float(c.start), "end": float(c.end),
                               "hands": c.hands} for c in cap.contacts]}
    _write_json(tmp / "contacts.json", contacts)
    for name, obj in cap.objects.items():
        od = tmp / "objects" / name
        od.mkdir(parents=True)
        oj = {"motion": obj.motion, "model": obj.model_file}
        if obj.hinge is not None:
            oj["hinge"] = {"point": np.asarray(obj.hinge.point, np.float64).tolist(),
                           "axis": np.asarray(obj.hinge.axis, np.float64).tolist()}
        _write_json(od / "object.json", oj)
        (od / obj.model_file).parent.mkdir(parents=True, exist_ok=True)
        _write_model(od / obj.model_file, obj.model)
        loc = obj.localizations
        np.savez(od / "localizations.npz", t=np.asarray(loc.t, np.float64),
                 T_world_object=np.asarray(loc.T_world_object, np.float64),
                 confidence=np.asarray(loc.confidence, np.float64))
    if cap.scene_points is not None:
        _write_points_file(tmp / "scene.ply", cap.scene_points)
    if not cap.calib.is_empty():
        _write_json(tmp / "calib.json", _calib_to_json(cap.calib))
    if cap.gt is not None:
        gd = tmp / "gt"
        (gd / "objects").mkdir(parents=True)
        np.savez(gd / "body.npz", **_body_to_npz(cap.gt.body))
        for name, (t, T) in cap.gt.objects.items():
            _check_folder_name(name, "gt/objects/")
            np.savez(gd / "objects" / f"{name}.npz", t=np.asarray(t, np.float64),
                     T_world_object=np.asarray(T, np.float64))
        _write_json(gd / "calib.json", _calib_to_json(cap.gt.calib))
        if gt_points:
            (gd / "points").mkdir()
            for idx, pts in sorted(gt_points.items()):
                np.save(gd / "points" / f"frame_{int(idx)}.npy", np.asarray(pts, np.float64))
        elif gt_points is None and cap.gt.points_dir is not None and cap.gt.point_frames:
            # a capture that was read: carry its point clouds over
            (gd / "points").mkdir()
            for idx in cap.gt.point_frames:
                shutil.copyfile(cap.gt.points_dir / f"frame_{idx}.npy", gd / "points" / f"frame_{idx}.npy")

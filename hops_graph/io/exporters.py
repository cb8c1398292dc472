"""Exporters: a solver's result folder in the formats other tools read.

:func:`export_result` reads a result folder (:func:`hops_graph.result.read_result`) and writes one
of :data:`FORMATS` into an output folder, returning the files written:

``tum``
    ``head.tum``, ``root.tum`` and ``object_<name>.tum``: ``timestamp tx ty tz qx qy qz qw`` per
    body frame (s, m, unit quaternion), as :func:`hops_graph.result.write_tum` writes them (evo
    reads them). That writer prints 9 decimals, so values are kept to 5e-10 (s, m, quaternion
    components). Frames with an undefined (NaN) pose are left out. ``frames=`` selects rows.
``bvh``
    ``body.bvh``: the refined body motion, y up, metres (:func:`~hops_graph.io.bvh_writer.write_bvh`
    gives the other choices). ``frames=`` is not accepted (a BVH has evenly spaced frames).
``ply``
    At each chosen frame ``i``: ``object_<name>_frame<i>.ply`` (the object's model, a mesh if it
    has faces or else a point cloud, moved by the result's ``T_world_object`` at that frame),
    ``body_frame<i>.ply`` (the joint positions as a point cloud, vertex ``j`` = joint ``j``) and
    ``body_frame<i>_bones.ply`` (a stick figure: one square prism :data:`BONE_WIDTH_M` wide per
    bone, for viewing). World frame, metres; PLY vertices are float32 (trimesh's writer), so
    coordinates are kept to about 1e-7 relative. Default frames: the first and the last, plus
    the body frames nearest each contact's start and end when the capture is known. An object
    whose pose is undefined at a frame gets no file for that frame (logged). Needs the capture
    for the object models (``capture=``, see :func:`find_capture`).
``ireplica``
    ``object_<name>.json`` per object, in the iReplica anchor layout::

        {"center": [x, y, z], "locations": [{"time": t, "position": [x, y, z],
                                              "quaternion": [w, x, y, z]}, ...],
         "hinge": [x, y, z], "hinge_axis": [x, y, z]}

    ``center`` is the object's first defined position, ``locations`` has one entry per body
    frame (or per frame of ``frames=``; frames with an undefined pose are left out, logged),
    quaternions are unit with ``w >= 0``. ``hinge`` (a point on the hinge axis, m, world) and
    ``hinge_axis`` (unit) are added for a hinged object when the capture is known. Numbers are
    written with full float64 precision.

The export is written into a hidden staging folder beside the output folder and swapped in only
once every file is written (with ``export.json`` listing them), so a failure leaves nothing
half-written; an existing folder is replaced only with ``--force`` and only when it is an export
of ours. An export that would write nothing is an error. Bad
requests raise :class:`~hops_graph.errors.CaptureError` (naming the file, key and frame) or
:class:`~hops_graph.errors.ConfigError`.
"""
from __future__ import annotations

import json
import logging
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.capture import Capture, read_capture
from ..errors import CaptureError, ConfigError
from ..core.geometry import matrix_to_rotvec, rotvec_to_matrix, transform_points
from ..result import SolveResult, read_result, write_tum
from .bvh_writer import write_bvh

log = logging.getLogger(__name__)

#: The export formats, in the order the CLI lists them.
FORMATS: tuple[str, ...] = ("tum", "bvh", "ply", "ireplica")
#: Width (m) of the square prisms of the stick figure ``body_frame<i>_bones.ply``.
BONE_WIDTH_M = 0.02
#: Name of the capture folder next to a result folder in the demo layout (``<out>/capture``).
SIBLING_CAPTURE = "capture"
#: Folder of the simulated captures in a bench folder (``<bench>/captures/<capture name>``).
BENCH_CAPTURES = "captures"


# ----------------------------------------------------------------------------- staging
class _Staging:
    """Names the files of one export inside the staging folder, and refuses duplicates.

    ``path(final)`` returns the path to write (inside the staging folder that
    :func:`export_result` swaps in whole); ``names`` lists what was written, in order.
    """

    def __init__(self, tmp: Path | None = None, dest: Path | None = None) -> None:
        self.names: list[str] = []
        self.tmp, self.dest = tmp, dest

    def shown(self, path: Path) -> Path:
        """``path`` as it will be named once the export is in place (for messages)."""
        if self.tmp is not None and self.dest is not None and Path(path).parent == self.tmp:
            return self.dest / Path(path).name
        return Path(path)

    def path(self, final: Path) -> Path:
        if final.name in self.names:
            raise ConfigError(f"two exported files would both be named {final.name}")
        self.names.append(final.name)
        return final


# ----------------------------------------------------------------------------- inputs
def _load_result(result: str | Path) -> tuple[Path, SolveResult]:
    root = Path(result)
    if not root.is_dir():
        raise CaptureError(root, "no such result folder" if not root.exists()
                           else "is not a result folder (not a directory)")
    return root, read_result(root)


def _check_frames(frames: Sequence[int] | None, n_frames: int, file: Path) -> list[int] | None:
    """Validated frame indices (sorted, unique), or None."""
    if frames is None:
        return None
    out = []
    for f in frames:
        if isinstance(f, (bool, np.bool_)) or not isinstance(f, (int, np.integer)):
            raise ConfigError(f"--frames must be integer body-frame indices, got '{f}'")
        if not 0 <= int(f) < n_frames:
            raise CaptureError(file, f"frame index is outside the recording (body frames "
                                     f"0..{n_frames - 1})", key="frames", frame=int(f))
        out.append(int(f))
    if not out:
        raise ConfigError("frames is empty: give at least one body-frame index, or None for the default")
    return sorted(set(out))


def find_capture(result_dir: str | Path, res: SolveResult | None = None,
                 capture: str | Path | None = None, required: bool = True) -> Capture | None:
    """The capture a result was solved from.

    ``capture`` if given (read and validated); else the path ``hops-graph run`` recorded in
    ``stats.json`` (:attr:`SolveResult.capture_path`) if that folder still holds the capture; else the
    demo layout: a folder ``capture`` next to the result folder whose ``meta.json`` name is the
    result's capture name.
    If none is found, raises :class:`CaptureError` when ``required``, else returns None.
    """
    root = Path(result_dir)
    if res is None:
        res = read_result(root)
    if capture is not None:
        cap = read_capture(capture, load_gt=False)
        if cap.meta.name != res.capture_name:
            log.warning("capture %s is named '%s' but the result %s was solved from '%s'",
                        capture, cap.meta.name, root, res.capture_name)
        return cap
    recorded = res.capture_path
    candidates = [(Path(recorded), "recorded in the result's stats.json")] if recorded else []
    # the demo layout (<demo>/capture next to <demo>/<solver>), then a bench folder's cache
    # (<bench>/captures/<capture folder> for <bench>/results/<capture folder>/<solver>)
    names = dict.fromkeys([root.resolve().parent.name, str(res.capture_name)])
    for anc in list(root.resolve().parents)[:3]:
        candidates.append((anc / SIBLING_CAPTURE, f"found in {anc}"))
        for name in names:
            candidates.append((anc / BENCH_CAPTURES / name, f"found in {anc / BENCH_CAPTURES}"))
    for folder, how in candidates:
        if not (folder / "meta.json").is_file():
            continue
        try:
            cap = read_capture(folder, load_gt=False)
        except CaptureError as e:
            log.warning("ignoring the capture %s (%s): %s", folder, how, e)
            continue
        if cap.meta.name == res.capture_name:
            log.info("using capture %s (%s)", folder, how)
            return cap
    if required:
        raise CaptureError(root / "stats.json", f"the result does not record where its capture "
                           f"'{res.capture_name}' is (and there is no matching '{SIBLING_CAPTURE}' "
                           f"or '{BENCH_CAPTURES}/{res.capture_name}' folder above it); pass "
                           "--capture CAPTURE", key="capture")
    return None


# ----------------------------------------------------------------------------- formats
def _export_tum(res: SolveResult, out: Path, frames: list[int] | None, stage: _Staging,
                **_) -> None:
    idx = slice(None) if frames is None else np.asarray(frames)
    t = res.t[idx]
    streams = {"head.tum": res.T_world_head, "root.tum": res.T_world_root}
    streams.update({f"object_{name}.tum": T for name, T in res.objects.items()})
    for fname, T in streams.items():
        T = np.asarray(T, np.float64)[idx]
        bad = int((~np.isfinite(T).all(axis=(1, 2))).sum())
        if bad:
            log.warning("%s: %d frame(s) with an undefined pose are left out", stage.shown(out / fname), bad)
        write_tum(stage.path(out / fname), t, T)


def _export_bvh(res: SolveResult, out: Path, frames: list[int] | None, stage: _Staging,
                **_) -> None:
    if frames is not None:
        raise ConfigError("--frames does not apply to the bvh format (a BVH holds every body frame "
                          "at a fixed frame time)")
    write_bvh(stage.path(out / "body.bvh"), res.body, up="y", scale=1.0)


def _default_ply_frames(res: SolveResult, cap: Capture) -> list[int]:
    n = res.body.n_frames
    out = {0, n - 1}
    for c in cap.contacts:
        for time in (c.start, c.end):
            out.add(int(np.argmin(np.abs(res.t - time))))
    return sorted(out)


def _bone_mesh(x: np.ndarray, parents: np.ndarray, width: float):
    """Square prisms (``width`` m wide) from each joint's parent to the joint, as one trimesh."""
    import trimesh

    boxes = []
    for j in range(1, len(parents)):
        a, b = x[parents[j]], x[j]
        length = float(np.linalg.norm(b - a))
        if length < 1e-9:
            continue
        box = trimesh.creation.box(extents=(width, width, length))
        z = (b - a) / length
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        xa = np.cross(helper, z)
        xa /= np.linalg.norm(xa)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([xa, np.cross(z, xa), z])
        T[:3, 3] = 0.5 * (a + b)
        box.apply_transform(T)
        boxes.append(box)
    if not boxes:
        return trimesh.PointCloud(x)
    return trimesh.util.concatenate(boxes)


def _export_ply(res: SolveResult, out: Path, frames: list[int] | None, stage: _Staging,
                cap: Capture | None = None, **_) -> None:
    import trimesh

    assert cap is not None
    for name in res.objects:
        if name not in cap.objects:
            raise CaptureError(Path(cap.path or "capture") / "objects", "the capture has no model "
                               "for this object of the result", key=name)
    if frames is None:
        frames = _default_ply_frames(res, cap)
    x_all = res.joint_positions
    for i in frames:
        for name, T in res.objects.items():
            Ti = np.asarray(T[i], np.float64)
            if not np.isfinite(Ti).all():
                log.warning("object '%s' has no pose at frame %d: no PLY written for it", name, i)
                continue
            model = cap.objects[name].model
            v = transform_points(Ti, np.asarray(model.vertices, np.float64))
            if model.faces is not None and len(model.faces):
                geom = trimesh.Trimesh(v, np.asarray(model.faces), process=False)
            else:
                geom = trimesh.PointCloud(v)
            geom.export(stage.path(out / f"object_{name}_frame{i}.ply"), file_type="ply")
        trimesh.PointCloud(x_all[i]).export(stage.path(out / f"body_frame{i}.ply"), file_type="ply")
        _bone_mesh(x_all[i], np.asarray(res.body.parents), BONE_WIDTH_M).export(
            stage.path(out / f"body_frame{i}_bones.ply"), file_type="ply")


def _unit_quat_wxyz(R: np.ndarray) -> np.ndarray:
    q = Rotation.from_matrix(R).as_quat()  # x, y, z, w
    q = np.column_stack([q[:, 3], q[:, :3]])
    q[q[:, 0] < 0] *= -1.0
    return q


def _export_ireplica(res: SolveResult, out: Path, frames: list[int] | None, stage: _Staging,
                     cap: Capture | None = None, **_) -> None:
    idx = np.arange(res.body.n_frames) if frames is None else np.asarray(frames)
    for name, T in res.objects.items():
        T = np.asarray(T, np.float64)[idx]
        ok = np.isfinite(T).all(axis=(1, 2))
        file = out / f"object_{name}.json"
        if not ok.any():
            raise CaptureError(stage.shown(file), "not written: the result has no defined pose of the object "
                                                  "at any exported frame, so nothing was exported", key=name)
        if not ok.all():
            log.warning("%s: %d frame(s) with an undefined pose are left out", stage.shown(file), int((~ok).sum()))
        q = _unit_quat_wxyz(T[ok, :3, :3])
        p = T[ok, :3, 3]
        t = res.t[idx][ok]
        doc: dict = {"center": p[0].tolist(),
                     "locations": [{"time": float(t[k]), "position": p[k].tolist(),
                                    "quaternion": q[k].tolist()} for k in range(len(t))]}
        obj = cap.objects.get(name) if cap is not None else None
        if obj is not None and obj.hinge is not None:
            doc["hinge"] = np.asarray(obj.hinge.point, np.float64).tolist()
            doc["hinge_axis"] = np.asarray(obj.hinge.axis, np.float64).tolist()
        with open(stage.path(file), "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=1, allow_nan=False)
    _export_ireplica_motion(res, out, idx, stage)


def _export_ireplica_motion(res: SolveResult, out: Path, idx: np.ndarray, stage: _Staging) -> None:
    """``motion.json``: the body as iReplica motion entries ``{time, pose (72, SMPL axis-angle),
    shape (10 zeros), translation}`` in our z-up world (import it with ``up="z"``), when the body
    is on the built-in SMPL-24 skeleton; skipped (logged) otherwise."""
    from .importers import SMPL_TO_OURS
    from ..core.skeleton import SMPL_JOINT_NAMES

    b = res.body
    if tuple(b.joint_names) != tuple(SMPL_JOINT_NAMES):
        log.info("motion.json not written: the body is not on the SMPL-24 skeleton")
        return
    B = SMPL_TO_OURS
    R = rotvec_to_matrix(b.local_rotvec[idx])
    R_smpl = np.swapaxes(B, -1, -2)[None, None] @ R @ B[None, None]
    R_smpl[:, 0] = R[:, 0] @ B            # the root: world (z up, W = I) times B
    pose = matrix_to_rotvec(R_smpl).reshape(len(idx), 72)
    entries = [{"time": float(res.t[i]), "pose": pose[k].tolist(), "shape": [0.0] * 10,
                "translation": b.root_translation[i].tolist()} for k, i in enumerate(idx)]
    with open(stage.path(out / "motion.json"), "w", encoding="utf-8") as f:
        json.dump(entries, f, indent=0, allow_nan=False)


_EXPORTERS: dict[str, Callable[..., None]] = {"tum": _export_tum, "bvh": _export_bvh,
                                              "ply": _export_ply, "ireplica": _export_ireplica}
#: Whether a format needs the capture (True), uses it when found (None) or ignores it (False).
_NEEDS_CAPTURE: dict[str, bool | None] = {"tum": False, "bvh": False, "ply": True, "ireplica": None}


# ----------------------------------------------------------------------------- entry point
def export_result(result: str | Path, fmt: str, out: str | Path, *, frames: list[int] | None = None,
                  capture: str | Path | None = None, overwrite: bool = False) -> list[Path]:
    """Export the result folder ``result`` as ``fmt`` (one of :data:`FORMATS`) into folder ``out``.

    ``out`` is created if missing. ``frames``: body-frame indices (0-based) for ``ply`` (default:
    first, last and the contacts' starts and ends) and to select rows of ``tum`` and
    ``ireplica``; not accepted by ``bvh``. ``capture``: the capture folder the result was solved
    from (``ply`` needs it for the object models, ``ireplica`` uses it for hinges; see
    :func:`find_capture` for the fallback). ``out`` is written whole (a staging folder swapped
    in, with an ``export.json`` listing its files); an existing non-empty ``out`` is replaced only
    with ``overwrite`` and only when it is an export folder of ours (see
    :func:`hops_graph.outputs.claim_output`).
    Returns the files written, in the order written. See the module docstring for each format.

    Raises :class:`ConfigError` for an unknown format or malformed ``frames``, and
    :class:`CaptureError` for a missing result folder, a frame outside the recording, an
    existing output without ``overwrite``, or a capture that is needed and cannot be found.
    """
    key = fmt.lower() if isinstance(fmt, str) else fmt
    if key not in _EXPORTERS:
        raise ConfigError(f"unknown export format {fmt!r} (formats: {', '.join(FORMATS)})")
    root, res = _load_result(result)
    picked = _check_frames(frames, res.body.n_frames, root / "trajectory.npz")
    need = _NEEDS_CAPTURE[key]
    cap = None
    if need is not False:
        cap = find_capture(root, res, capture, required=bool(need))
    elif capture is not None:
        log.info("--capture is not used by the %s format", key)
    from ..outputs import claim_output, staged_dir, write_marker

    dest = claim_output(out, "export", force=overwrite, inputs=[root])
    with staged_dir(dest) as tmp:
        stage = _Staging(tmp, dest)
        _EXPORTERS[key](res, tmp, picked, stage, cap=cap)
        if not stage.names:
            raise CaptureError(root, f"nothing to export as {key} (no defined pose in the chosen "
                                     "frames); nothing was written")
        write_marker(tmp, "export", to=key, result=str(root.resolve()), files=stage.names)
    written = [dest / n for n in stage.names]
    log.info("exported %s as %s: %d file(s) in %s", root, key, len(written), dest)
    return written

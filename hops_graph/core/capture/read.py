"""The capture reader: :func:`read_capture` loads and validates a capture folder (and its ``gt/``)."""
from __future__ import annotations

import logging
import os
import re
import zipfile
from pathlib import Path

import numpy as np

from ...errors import CaptureError
from .checks import TIME_TOLERANCE, _check_array, _check_poses, _check_times, _fail, _first_bad
from .files import _ROOT, _inside_root, _load_npz, _load_points_npy
from .model import BodyStream, CameraStream, Capture, GroundTruth, empty_camera
from .parse import _parse_body, _parse_calib, _parse_contacts, _parse_meta, _parse_object, _parse_pose_stream
from .points import read_points_file

log = logging.getLogger(__package__)  # one logger for the whole capture package, as before the split

_POINTS_NAME = re.compile(r"frame_(\d+)\.npy")


def _parse_gt_points(pdir: Path, n_frames: int) -> tuple[int, ...]:
    frames = []
    _inside_root(pdir, "folder")
    for f in sorted(pdir.iterdir()):
        if f.suffix != ".npy":
            continue
        m = _POINTS_NAME.fullmatch(f.name)
        if m is None:
            _fail(f, "point-cloud files must be named frame_<body frame index>.npy")
        idx = int(m.group(1))
        if idx >= n_frames:
            _fail(f, f"names body frame {idx}, but body.npz has {n_frames} frames", frame=idx)
        _load_points_npy(f, idx, mmap=True)
        frames.append(idx)
    return tuple(sorted(frames))


def _parse_gt(folder: Path, body: BodyStream, object_names) -> GroundTruth:
    bpath = folder / "body.npz"
    gbody = _parse_body(_load_npz(bpath), bpath)
    objects = {}
    odir = folder / "objects"
    if odir.is_dir():
        _inside_root(odir, "folder")
        for f in sorted(odir.glob("*.npz")):
            if f.stem not in object_names:
                _fail(f, f"is the truth of object '{f.stem}', which has no objects/{f.stem}/ folder")
            d = _load_npz(f)
            t = _check_array(d, "t", f, (None,), dims="(N,)")
            _check_times(t, f)
            if t.shape != body.t.shape:
                _fail(f, f"must hold every body frame: {t.shape[0]} times, body.npz has {body.n_frames}",
                      key="t")
            off = np.abs(t - body.t) > TIME_TOLERANCE
            if off.any():
                k = _first_bad(off)
                _fail(f, f"must be the body clock: {t[k]:.9g} s where body.npz has {body.t[k]:.9g} s",
                      key="t", frame=k)
            T = _check_array(d, "T_world_object", f, (t.shape[0], 4, 4), dims="(N,4,4)")
            _check_poses(T, f, "T_world_object", allow_nan_rows=False)
            objects[f.stem] = (t, T)
    cpath = folder / "calib.json"
    calib = _parse_calib(cpath)
    pdir = folder / "points"
    if pdir.is_dir():
        return GroundTruth(gbody, objects, calib, pdir, _parse_gt_points(pdir, body.n_frames))
    return GroundTruth(gbody, objects, calib, None, ())


def read_capture(path: str | Path, load_gt: bool = True) -> Capture:
    """Load and validate a capture folder; raises :class:`CaptureError` on the first fault.

    Every file it opens must be a regular file inside the folder (a symlink leading outside the
    capture, a FIFO or a device is refused before it is opened), and every size, range and rate
    must lie within :mod:`hops_graph.limits`."""
    root = Path(path)
    try:
        is_dir = root.is_dir()
    except (OSError, ValueError):
        is_dir = False
    if not is_dir:
        _fail(root, "is not a capture folder (no such directory)")
    token = _ROOT.set(Path(os.path.realpath(root)))
    try:
        return _read_capture(root, load_gt)
    except CaptureError:
        raise
    except RecursionError:
        _fail(root, "holds data nested too deeply to read")
    except (ValueError, TypeError, IndexError, KeyError, AttributeError, OverflowError, OSError,
            zipfile.BadZipFile, MemoryError) as e:  # a safety net: every fault above has its own message
        log.debug("unexpected fault reading %s", root, exc_info=True)
        _fail(root, f"cannot be read ({type(e).__name__}: {str(e)[:200]})")
    finally:
        _ROOT.reset(token)


def _read_capture(root: Path, load_gt: bool) -> Capture:
    meta = _parse_meta(root / "meta.json")
    bpath = root / "body.npz"
    body = _parse_body(_load_npz(bpath), bpath)
    for role, joint in meta.body_roles.items():
        if joint not in body.joint_names:
            _fail(root / "meta.json", f"names joint '{joint[:60]}', which body.npz does not have",
                  key=f"body_roles.{role}")
    cpath = root / "camera.npz"
    if os.path.lexists(cpath):
        t, T, c = _parse_pose_stream(_load_npz(cpath), cpath, "T_world_camera")
        camera = CameraStream(t, T, c)
    else:  # a capture without head-camera localizations (an import of IMU data alone)
        camera = empty_camera()
    objects = {}
    odir = root / "objects"
    if odir.is_dir():
        _inside_root(odir, "folder")
        for folder in sorted(p for p in odir.iterdir() if p.is_dir() and not p.name.startswith(".")):
            objects[folder.name] = _parse_object(folder)
    contacts = _parse_contacts(root / "contacts.json", objects, body.t)
    scene = read_points_file(root / "scene.ply") if os.path.lexists(root / "scene.ply") else None
    calib = _parse_calib(root / "calib.json")
    gt = None
    if load_gt and (root / "gt").is_dir():
        _inside_root(root / "gt", "folder")
        gt = _parse_gt(root / "gt", body, objects)
    log.debug("read capture %s: %d body frames, %d camera frames, %d objects",
              root, body.n_frames, len(camera.t), len(objects))
    return Capture(meta, body, camera, contacts, objects, scene, calib, gt, root)

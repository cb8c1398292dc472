"""One function per import kind (:data:`ASSEMBLERS`): it sorts the kind's sources, reads them with
the format readers (:mod:`.hps`, :mod:`.tum`, :mod:`.amass`, :mod:`.aria`, :mod:`.ireplica`,
:mod:`.points`, the body through :mod:`.body`) and returns the streams of the capture as an
:class:`Assembly`; :func:`hops_graph.io.importers.import_capture` aligns the clocks and writes it.

The assemblers live here rather than beside their readers because a body (``--body``) may come
from any SMPL format: the readers of HPS, AMASS and iReplica sit below :mod:`.body`, which sits
below the assemblers, so the imports flow one way.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .. import limits
from ..core.capture import BodyStream, CameraStream, Hinge, ObjectLocalizations, SceneObject, empty_camera
from ..errors import CaptureError, ConfigError
from .aria import read_aria_points, read_aria_trajectory
from .body import read_body_file
from .hps import read_hps_camera
from .import_common import (CAMERA_RATE_HZ, DEFAULT_HEIGHT_M, HPS_RATE_HZ, PICKLE_EXTENSIONS, POINT_EXTENSIONS,
                            _fail, _read_json, _span, _world, _world4, log)
from .ireplica import read_ireplica_object
from .points import read_model, read_points
from .tum import read_tum


@dataclass
class Assembly:
    """The streams one kind's sources give: ``body`` and its ``roles``, ``streams`` (stream name
    -> description, in the order read), the head ``camera`` (empty when none), the ``scene``
    points (P,3) m or None, and the ``objects``."""

    body: BodyStream
    roles: dict[str, str]
    streams: dict[str, str]
    camera: CameraStream = field(default_factory=empty_camera)
    scene: np.ndarray | None = None
    objects: dict[str, SceneObject] = field(default_factory=dict)


def _subsample(t: np.ndarray, rate_hz: float, file: Path | None = None) -> np.ndarray:
    """Indices of the samples nearest to a ``rate_hz`` grid starting at ``t[0]`` (unique, sorted)."""
    n = int((t[-1] - t[0]) * rate_hz) + 2
    if n > limits.MAX_FRAMES:
        raise CaptureError(file or "camera", f"{t[-1] - t[0]:.6g} s at {rate_hz:g} Hz (--camera-rate-hz) would be "
                                             f"{n} frames, more than the limit of {limits.MAX_FRAMES} "
                                             "(hops_graph.limits.MAX_FRAMES)")
    grid = np.arange(t[0], t[-1] + 0.5 / rate_hz, 1.0 / rate_hz)
    i = np.clip(np.searchsorted(t, grid), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(grid), int)
    if len(t) > 1:
        i = np.where(np.abs(t[i - 1] - grid) <= np.abs(t[i] - grid), i - 1, i)
    return np.unique(i)


def _by_extension(sources: Sequence[Path], exts: Sequence[str]) -> list[Path]:
    return [s for s in sources if any(s.name.lower().endswith(e) for e in exts)]


def _body_option(kind: str, opts: dict, sources: Sequence[Path]):
    body = opts.get("body")
    if body is None:
        what = {"tum": "a TUM trajectory holds", "aria": "Aria MPS outputs hold"}[kind]
        raise CaptureError(sources[0] if sources else kind,
                           f"{what} no body motion: give the IMU motion with --body FILE (a .bvh, an "
                           "AMASS .npz, an HPS .pkl or an iReplica motion .json)")
    return read_body_file(body, up=opts.get("up"), height_m=opts.get("height_m", DEFAULT_HEIGHT_M),
                          rate_hz=opts.get("rate_hz"), scale=opts.get("scale"), roles=opts.get("roles"))


def assemble_hps(srcs: list[Path], opts: dict) -> Assembly:
    """HPS: one IMU motion pickle, at most one camera JSON and one scene cloud (in ``scene_up``'s world)."""
    pk = _by_extension(srcs, PICKLE_EXTENSIONS)
    js = _by_extension(srcs, (".json",))
    pts = _by_extension(srcs, POINT_EXTENSIONS)
    other = [s for s in srcs if s not in pk + js + pts]
    if other:
        _fail(other[0], "is not an HPS source (a .pkl motion, a .json camera file or a "
                        f"{'/'.join(POINT_EXTENSIONS)} point cloud)")
    if len(pk) != 1:
        raise CaptureError(srcs[0], f"an HPS import needs exactly one motion pickle (.pkl), got {len(pk)}")
    if len(js) > 1 or len(pts) > 1:
        raise CaptureError(srcs[0], "an HPS import takes at most one camera .json and one point cloud")
    streams: dict[str, str] = {}
    body, roles, streams["body"] = read_body_file(
        pk[0], up=opts.get("up", "y"), height_m=opts.get("height_m", DEFAULT_HEIGHT_M),
        rate_hz=opts.get("rate_hz", HPS_RATE_HZ))
    a = Assembly(body, roles, streams)
    W4 = _world4(opts.get("scene_up", "z"))
    if js:
        t, T, c = read_hps_camera(js[0], opts.get("camera_rate_hz", CAMERA_RATE_HZ))
        a.camera = CameraStream(t, np.einsum("ij,njk->nik", W4, T), c)
        streams["camera"] = f"HPS {js[0].name}: {len(t)} frames, {int((c > 0).sum())} localized (confidence 1)"
    if pts:
        a.scene = read_points(pts[0]) @ W4[:3, :3].T
        streams["scene"] = f"{pts[0].name}: {len(a.scene)} points"
    return a


def _assemble_body_only(kind: str, srcs: list[Path], opts: dict) -> Assembly:
    """AMASS (``.npz``) or BVH (``.bvh``): one body file and nothing else."""
    if len(srcs) != 1:
        raise CaptureError(srcs[0], f"a {kind} import takes exactly one source file, got {len(srcs)}")
    want = ".npz" if kind == "amass" else ".bvh"
    if srcs[0].suffix.lower() != want:
        _fail(srcs[0], f"is not a {want} file (import kind '{kind}')")
    streams: dict[str, str] = {}
    body, roles, streams["body"] = read_body_file(
        srcs[0], up=opts.get("up"), height_m=opts.get("height_m", DEFAULT_HEIGHT_M), rate_hz=opts.get("rate_hz"),
        scale=opts.get("scale"), roles=opts.get("roles"))
    return Assembly(body, roles, streams)


def assemble_amass(srcs: list[Path], opts: dict) -> Assembly:
    """AMASS: one ``.npz`` body."""
    return _assemble_body_only("amass", srcs, opts)


def assemble_bvh(srcs: list[Path], opts: dict) -> Assembly:
    """BVH: one ``.bvh`` body."""
    return _assemble_body_only("bvh", srcs, opts)


def assemble_tum(srcs: list[Path], opts: dict) -> Assembly:
    """TUM: one trajectory file as the head camera (confidence 1), the body from ``--body``."""
    if len(srcs) != 1:
        raise CaptureError(srcs[0], f"a tum import takes exactly one trajectory file, got {len(srcs)}")
    t, T = read_tum(srcs[0])
    streams: dict[str, str] = {}
    body, roles, streams["body"] = _body_option("tum", opts, srcs)
    streams["camera"] = f"TUM {srcs[0].name}: {len(t)} poses over {_span(t):.3g} s (confidence 1)"
    return Assembly(body, roles, streams, CameraStream(t, T, np.ones(len(t))))


def _aria_files(srcs: list[Path]) -> dict[str, Path]:
    """The files of the Aria sources (each a file or an MPS folder) by name."""
    files: list[Path] = []
    for s in srcs:
        if not s.exists():
            _fail(s, "no such Aria MPS file or folder")
        files.extend(sorted(p for p in s.iterdir() if p.is_file()) if s.is_dir() else [s])
    return {p.name: p for p in files}


def assemble_aria(srcs: list[Path], opts: dict) -> Assembly:
    """Aria MPS: the closed-loop (else open-loop) trajectory as the head camera, subsampled to
    ``camera_rate_hz``; the global points as the scene; the body from ``--body``."""
    names = _aria_files(srcs)
    closed = names.get("closed_loop_trajectory.csv")
    opened = names.get("open_loop_trajectory.csv")
    pts = names.get("global_points.csv.gz") or names.get("semidense_points.csv.gz") \
        or names.get("global_points.csv")
    if closed is None and opened is None and pts is None:
        raise CaptureError(srcs[0], "holds no Aria MPS output (closed_loop_trajectory.csv, "
                                    "open_loop_trajectory.csv, global_points.csv.gz)")
    streams: dict[str, str] = {}
    body, roles, streams["body"] = _body_option("aria", opts, srcs)
    a = Assembly(body, roles, streams)
    traj = closed or opened
    if traj is not None:
        t, T = read_aria_trajectory(traj)
        rate = opts.get("camera_rate_hz", CAMERA_RATE_HZ)
        keep = _subsample(t, rate, traj)
        a.camera = CameraStream(t[keep], T[keep], np.ones(len(keep)))
        streams["camera"] = (f"Aria {traj.name}: {len(keep)} device poses of {len(t)} "
                             f"(subsampled to {rate:g} Hz, confidence 1)")
        if traj is opened:
            log.warning("%s: no closed-loop trajectory; the open-loop (odometry) one drifts", traj)
    if pts is not None:
        a.scene = read_aria_points(pts, opts.get("max_dist_std_m"))
        streams["scene"] = f"Aria {pts.name}: {len(a.scene)} points"
    return a


def assemble_ireplica(srcs: list[Path], opts: dict) -> Assembly:
    """iReplica: one motion JSON (a list) as the body, every anchor JSON (an object) an object."""
    js = _by_extension(srcs, (".json",))
    if len(js) != len(srcs):
        _fail(next(s for s in srcs if s not in js), "is not an iReplica .json file")
    motion_files, object_files = [], []
    for s in js:
        data = _read_json(s, "iReplica JSON")
        (motion_files if isinstance(data, list) else object_files).append(s)
        del data
    if len(motion_files) != 1:
        raise CaptureError(srcs[0], "an iReplica import needs exactly one motion file (a JSON list "
                                    f"of {{time, pose, shape, translation}}), got {len(motion_files)}")
    streams: dict[str, str] = {}
    body, roles, streams["body"] = read_body_file(motion_files[0], up=opts.get("up", "y"),
                                                  height_m=opts.get("height_m", DEFAULT_HEIGHT_M))
    return Assembly(body, roles, streams, objects=_ireplica_objects(object_files, opts, streams))


def _ireplica_objects(files: list[Path], opts: dict, streams: dict[str, str]) -> dict[str, SceneObject]:
    """Scene objects from iReplica anchor files (see :func:`read_ireplica_object`)."""
    if not files:
        return {}
    up = opts.get("up", "y")
    W4 = _world4(up)
    name_opt = opts.get("object_name")
    if name_opt is not None and len(files) > 1:
        raise ConfigError("--opt object_name names one object, but several anchor files were given "
                          "(each object is then named by its file's stem)")
    model_opt = opts.get("model")
    motion_opt = opts.get("motion", "drag")
    out: dict[str, SceneObject] = {}
    for f in files:
        a = read_ireplica_object(f)
        name = name_opt or f.stem
        model_path = model_opt.get(name) if isinstance(model_opt, dict) else model_opt
        if model_path is None:
            raise CaptureError(f, f"object '{name}' needs a model: give --model FILE (a mesh or point cloud "
                                  f"in the object frame, m), or --opt model.{name}=FILE per object when there "
                                  "are several")
        model = read_model(model_path)
        T = np.einsum("ij,njk->nik", W4, a.T)
        hinge = None
        motion = motion_opt
        if a.hinge_point is not None:
            motion = "hinge"
            axis = a.hinge_axis @ _world(up).T if a.hinge_axis is not None else np.array([0.0, 0.0, 1.0])
            hinge = Hinge(a.hinge_point @ _world(up).T, axis)
        loc = ObjectLocalizations(a.t, T, np.ones(len(a.t)))
        out[name] = SceneObject(name, motion, model, loc, hinge, "model.ply")
        streams[f"objects/{name}"] = (f"iReplica {f.name}: {len(a.t)} poses (confidence 1), motion {motion}, "
                                      f"model {Path(model_path).name}")
    return out


#: The assembler of each import kind; its order is :data:`hops_graph.io.importers.KINDS`. A new kind adds
#: one line here, its options in :data:`hops_graph.io.import_options._OPTIONS` and its clock rule in
#: :data:`hops_graph.io.clocks.CLOCK_RULES`.
ASSEMBLERS: dict[str, Callable[[list[Path], dict], Assembly]] = {
    "hps": assemble_hps,
    "ireplica": assemble_ireplica,
    "aria": assemble_aria,
    "tum": assemble_tum,
    "bvh": assemble_bvh,
    "amass": assemble_amass,
}

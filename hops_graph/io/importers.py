"""Importers: recordings in other formats -> a capture folder (``docs/format.md``).

:func:`import_capture` assembles a capture from the source files of one *kind*
(:data:`KINDS`) and writes it with :func:`~hops_graph.core.capture.write_capture` (validated, atomic).
Each format has a pure reader (``read_*``) returning numpy arrays or small dataclasses, usable
and testable on its own. Every reader refuses malformed input (random bytes, truncation, wrong
types or shapes, NaN, values outside the physical ranges of :mod:`hops_graph.limits`) with one
:class:`~hops_graph.errors.CaptureError` naming the file and the line (text/CSV) or key (JSON,
npz, pickle), and never another exception. Sizes are checked before anything is allocated:
JSON files are at most :data:`~hops_graph.limits.MAX_JSON_BYTES` and nested at most
:data:`~hops_graph.limits.MAX_NESTING_DEPTH` deep, gzip CSVs are decompressed as a stream that
stops past :data:`~hops_graph.limits.MAX_DECOMPRESSED_BYTES` or a compression ratio of
:data:`~hops_graph.limits.MAX_COMPRESSION_RATIO` (once past
:data:`~hops_graph.limits.BOMB_RATIO_FROM_BYTES`), npz members are checked from their headers,
pickles by :mod:`hops_graph.io.safe_pickle`.

Kinds and their sources (the extension tells files apart):

- ``hps``: HPS dataset. An IMU motion pickle (``.pkl``/``.pickle``: ``poses`` (N,72) SMPL
  axis-angle, ``transes`` (N,3) m, at ``rate_hz``), optionally camera localizations as JSON
  (``{frame_index: {"position": [x,y,z], "quaternion": [w,x,y,z]} | null}`` at
  ``camera_rate_hz``; a ``null`` frame is a NaN pose with confidence 0, a present one has
  confidence 1 because HPS stores no match score) and a scene point cloud (``.ply``/``.pcd``/``.xyz``).
- ``tum``: a TUM trajectory (``timestamp tx ty tz qx qy qz qw``) as the head-camera stream
  (confidence 1); the body comes from ``body=PATH`` (CLI ``--body FILE``).
- ``amass``: an AMASS ``.npz`` (``poses``, ``trans``, ``mocap_framerate``), z-up world.
- ``bvh``: a BVH file (:func:`hops_graph.io.bvh.read_bvh`, its own skeleton and roles).
- ``aria``: Project Aria MPS outputs (a folder or files): ``closed_loop_trajectory.csv`` becomes
  the head-camera stream (subsampled to ``camera_rate_hz``), ``global_points.csv.gz`` the scene;
  ``open_loop_trajectory.csv`` is used for the camera only when there is no closed loop (its
  odometry frame drifts). The body comes from ``body=PATH`` (CLI ``--body FILE``). The *device*
  pose is written as ``T_world_camera`` (the device-to-camera extrinsics are not applied; the
  solver's head-camera calibration absorbs them), with confidence 1. The Aria world is
  gravity-aligned, z up.
- ``ireplica``: object anchor JSON files (``{"center", "hinge"?, "locations": [{"time",
  "position", "quaternion" (w,x,y,z)}]}``) become objects, a motion JSON list
  (``[{"time", "pose" (72), "shape", "translation"}]``) the body on the built-in skeleton.

Clocks. The format puts the body on the IMU clock and the camera (and object localizations) on
the camera clock, related by ``calib.json``'s ``camera_time_offset``; solvers estimate a small
offset, not one of 1.3e9 s. So :func:`import_capture` aligns the clocks where the sources do
not share one:

- ``tum`` and ``aria``: the camera comes from the trajectory file, the body from another
  recording (``--body``), on unrelated clocks (UNIX time or the Aria device clock against a
  motion file starting at 0 s). By default the camera stream is shifted so that its first
  sample coincides with the body's first sample (``align_clocks=true``; CLI
  ``--opt align_clocks=false`` keeps the raw times). A given ``camera_time_offset_s`` is
  understood on the raw times and written as ``offset - shift``.
- ``hps``: the IMU motion and the camera localizations are frame indices of the same recording,
  both from 0 s: one clock, nothing shifted. ``ireplica``: body and object times are those of
  one recording: nothing shifted. ``bvh``, ``amass``: a body only.

The applied shift (s) is recorded in ``meta.json`` (``imported_from.camera_clock_shift_s``,
with ``imported_from.clock_rule``) and in the report's ``clocks`` line; when the body and
camera durations differ by more than 10 % a warning is logged and added to the report.

SMPL poses (``hps``, ``amass``, ``ireplica``) are put on the built-in skeleton
(:func:`hops_graph.core.skeleton.default_skeleton`, SMPL's joint order, rest frame x forward, y left,
z up) by :func:`smpl_to_body`. SMPL's own axes are x left, y up, z forward, so every local
rotation becomes ``B R B^T`` with :data:`SMPL_TO_OURS` (``x_smpl -> y``, ``y_smpl -> z``,
``z_smpl -> x``). The root rotation and the translation also go through the world conversion:
a y-up SMPL world (``up="y"``, HPS and iReplica) is turned z up by the same ``B``; a z-up world
(``up="z"``, AMASS) is kept. SMPL's shape-dependent rest position of the pelvis is not known
without the SMPL model files, so ``root_translation`` is the SMPL translation itself (the
pelvis is off from it by a constant of a few cm).

Layout. This module is the entry point (:func:`import_capture`, a dispatcher over
:data:`~hops_graph.io.kinds.ASSEMBLERS`) and re-exports every reader and helper under its old
name. The readers are one module per format: :mod:`.hps`, :mod:`.tum`, :mod:`.amass`,
:mod:`.aria`, :mod:`.ireplica`, :mod:`.points` (scene clouds, object models), :mod:`.bvh`; SMPL
motions in :mod:`.smpl`, the body of any format in :mod:`.body`; each kind's assembly in
:mod:`.kinds`, the clocks in :mod:`.clocks`; shared checks in :mod:`.import_common`,
:mod:`.import_options` and :mod:`.bounded_text`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from ..core.capture import Calibration, Capture, Meta, write_capture
from ..errors import CaptureError, ConfigError
# Re-exports: every name below was defined here before the split and is used as
# ``hops_graph.io.importers.<name>`` by other modules and the tests.
from .amass import _NPZ_KEYS, _read_npz, read_amass  # noqa: F401
from .aria import _aria_columns, _check_positions, read_aria_points, read_aria_trajectory  # noqa: F401
from .body import read_body_file  # noqa: F401
from .bounded_text import (_BoundedGzip, _check_gzip, _open_text, _read_csv_columns,  # noqa: F401
                           _text_error)
from .clocks import _SEPARATE_CLOCKS, CLOCK_RULES, _shift_object, align_clocks, clock_rule  # noqa: F401
from .hps import read_hps_camera, read_hps_motion  # noqa: F401
from .import_common import (CAMERA_RATE_HZ, DEFAULT_HEIGHT_M, DURATION_MISMATCH, HEIGHT_RANGE_M,  # noqa: F401
                            HPS_RATE_HZ, MAX_TEXT_BYTES, NO_CAMERA, NO_CONTACTS, NO_OBJECTS, NO_SCENE,
                            PICKLE_EXTENSIONS, POINT_EXTENSIONS, QUAT_NORM_TOLERANCE, SCALE_RANGE, SMPL_TO_OURS,
                            _PARSE_ERRORS, ImportReport, _a, _check_increasing, _check_span, _describe,
                            _drop_repeats, _fail, _file_size, _frame_times, _is_number, _number, _numbers,
                            _parses, _position, _read_json, _require_file, _robust, _show, _span, _time,
                            _to_float, _unit_quat, _world, _world4, log)
from .import_options import (_COMMON, _OPTION_PARSERS, _OPTIONS, OPTION_FLAGS, _bad_option,  # noqa: F401
                             _flag, _known_options, _opt_bool, _opt_model, _opt_motion, _opt_name,
                             _opt_number, _opt_rate, _opt_text, _opt_up, check_options)
from .ireplica import AnchorObject, read_ireplica_motion, read_ireplica_object  # noqa: F401
from .kinds import (ASSEMBLERS, Assembly, _body_option, _by_extension, _ireplica_objects,  # noqa: F401
                    _subsample)
from .points import read_model, read_points  # noqa: F401
from .tum import read_tum  # noqa: F401

#: The import kinds, in the order of the registry of assemblers.
KINDS: tuple[str, ...] = tuple(ASSEMBLERS)
from .smpl import MAX_ROTVEC_RAD, SmplMotion, _as_float_array, _smpl_arrays, smpl_to_body  # noqa: F401


def import_capture(kind: str, sources: list[str | Path], out: str | Path, *, overwrite: bool = False,
                   **options: Any) -> ImportReport:
    """Assemble a capture folder at ``out`` from ``sources`` of format ``kind`` (:data:`KINDS`).

    Options (keyword arguments, checked before any file is read by :func:`check_options`;
    on the CLI the flag in brackets, else ``--opt KEY=VALUE``; unknown ones raise ConfigError):

    - ``name`` (all; ``--name``): sequence name in ``meta.json`` (default: the folder name of ``out``);
    - ``camera_time_offset_s`` (all): known ``t_body - t_camera`` on the sources' raw times, s,
      written to ``calib.json`` (minus the clock shift when the clocks are aligned);
    - ``rate_hz`` (``--rate-hz``): body rate, Hz (``hps`` default 30; ``amass`` overrides
      ``mocap_framerate``), within 1 Hz to 10 kHz;
    - ``camera_rate_hz`` (``--camera-rate-hz``): ``hps`` camera rate (default 30 Hz); ``aria``
      subsampling rate (default 30 Hz);
    - ``up`` (``--up``): the body source's world up axis, "y" or "z" (default: the format's
      custom: BVH, HPS, iReplica y; AMASS z);
    - ``scene_up`` (``hps``): up axis of the camera localizations' and scene's frame (default "z");
    - ``height_m``: body height of the built-in skeleton for SMPL sources, m, 0.5 to 2.5 (default 1.75);
    - ``body`` (``tum``, ``aria``, required; ``--body``): body motion file, ``.bvh`` or AMASS
      ``.npz`` (HPS ``.pkl`` and iReplica ``.json`` are read too); ``scale``: BVH metres per file
      unit; ``role.ROLE`` (BVH bodies): the joint for a role (``--opt role.head=Head``);
    - ``align_clocks`` (``tum``, ``aria``; default true): shift the camera stream so that its first
      sample is the body's first (see the module docstring, "Clocks");
    - ``max_dist_std_m`` (``aria``): keep only scene points with ``dist_std`` at most this, m;
    - ``model`` (``ireplica``, required with objects): object model file (mesh or points,
      ``--model FILE``) for every object, or a dict object name -> file (``--opt model.NAME=FILE``
      per object); ``object_name``: name of the object (default: the anchor file's stem; one file
      only); ``motion``: motion kind of an object without hinge (default "drag").

    ``sources`` are files (an ``aria`` source may be the MPS folder). An existing ``out`` is only
    replaced with ``overwrite=True`` (CLI ``--force``). Raises :class:`CaptureError` for malformed
    sources or an invalid result (nothing is written then). Returns an :class:`ImportReport`.
    """
    if kind not in KINDS:
        raise ConfigError(f"unknown import kind {_show(kind)}; choose one of {', '.join(KINDS)}")
    opts = check_options(kind, options)
    srcs = [Path(s) for s in sources]
    if not srcs:
        raise CaptureError(str(out), f"no source files given for import kind '{kind}'")
    return _write(kind, srcs, Path(out), opts, ASSEMBLERS[kind](srcs, opts), overwrite)


def _missing(a: Assembly) -> list[str]:
    """One line per stream the sources lack (:data:`NO_OBJECTS` ...)."""
    missing = []
    if not a.objects:
        missing.append(NO_OBJECTS)
    if not len(a.camera.t):
        missing.append(NO_CAMERA)
    if a.scene is None:
        missing.append(NO_SCENE)
    missing.append(NO_CONTACTS)
    return missing


def _write(kind: str, srcs: list[Path], out: Path, opts: dict, a: Assembly, overwrite: bool) -> ImportReport:
    """Align the clocks of an assembled import, write the capture at ``out`` and report it."""
    missing = _missing(a)
    warnings: list[str] = []
    align = opts.get("align_clocks", True)
    shift, camera, objects = align_clocks(kind, align, a.body, a.camera, a.objects, a.streams, warnings, out)
    offset = opts.get("camera_time_offset_s")
    if offset is not None:
        offset = offset - shift
    extra = {"imported_from": {"kind": kind, "sources": [s.name for s in srcs],
                               "camera_clock_shift_s": shift, "clock_rule": clock_rule(kind, align)}}
    meta = Meta(opts.get("name") or out.name, dict(a.roles), extra=extra)
    cap = Capture(meta, a.body, camera, [], objects, a.scene, Calibration(camera_time_offset=offset))
    path = write_capture(cap, out, overwrite=overwrite)
    for m in missing:
        log.info("%s: %s", path, m)
    log.info("imported %s capture %s: %s", kind, path, "; ".join(a.streams.values()))
    return ImportReport(path, kind, a.streams, missing, warnings, shift)

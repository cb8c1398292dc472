"""Clock alignment of an import (rules: the "Clocks" section of :mod:`hops_graph.io.importers`):
the camera (and object) times are shifted onto the body's clock where the sources do not share
one, and a body and camera of very different durations are warned about."""
from __future__ import annotations

import dataclasses
from pathlib import Path

from ..core.capture import BodyStream, CameraStream, ObjectLocalizations, SceneObject
from .import_common import DURATION_MISMATCH, _span, log

#: How each kind's clocks are related (recorded in meta.json as imported_from.clock_rule).
CLOCK_RULES: dict[str, str] = {
    "tum": "separate clocks: camera shifted so that its first sample is the body's first",
    "aria": "separate clocks: camera shifted so that its first sample is the body's first",
    "hps": "one clock: IMU and camera frame indices of the same recording, both from 0 s; nothing shifted",
    "ireplica": "one clock: body and object times of the same recording; nothing shifted",
    "bvh": "body only; nothing shifted",
    "amass": "body only; nothing shifted",
}
_SEPARATE_CLOCKS = ("tum", "aria")


def _shift_object(o: SceneObject, shift: float) -> SceneObject:
    loc = o.localizations
    if loc is None or not shift:
        return o
    return dataclasses.replace(o, localizations=ObjectLocalizations(loc.t + shift, loc.T_world_object,
                                                                    loc.confidence))


def clock_rule(kind: str, align: bool) -> str:
    """The ``imported_from.clock_rule`` of ``meta.json``."""
    return CLOCK_RULES[kind] if kind not in _SEPARATE_CLOCKS or align \
        else "separate clocks: raw times kept (align_clocks=false)"


def _separate(kind: str, align: bool, body: BodyStream, camera: CameraStream, objects: dict[str, SceneObject],
              streams: dict[str, str], warnings: list[str], out: Path):
    """Separate clocks: shift the camera and objects so that the camera starts with the body, or
    keep the raw times (``align`` false) and warn when they do not overlap. -> (shift s, camera, objects)."""
    b0, b1 = float(body.t[0]), float(body.t[-1])
    c0, c1 = float(camera.t[0]), float(camera.t[-1])
    if align:
        shift = b0 - c0
        camera = CameraStream(camera.t + shift, camera.T_world_camera, camera.confidence)
        objects = {n: _shift_object(o, shift) for n, o in objects.items()}
        streams["clocks"] = (f"camera times shifted by {shift:+.10g} s so that its first sample ({c0:.10g} s) "
                             f"is the body's first ({b0:.10g} s): the {kind} camera and the --body file have "
                             "separate clocks (--opt align_clocks=false keeps the raw times)")
        return shift, camera, objects
    streams["clocks"] = (f"raw times kept (--opt align_clocks=false): camera {c0:.10g} to {c1:.10g} s, "
                         f"body {b0:.10g} to {b1:.10g} s")
    if c0 > b1 or c1 < b0:
        w = ("the camera and body clocks do not overlap: solvers cannot relate them unless "
             "camera_time_offset (--opt camera_time_offset_s) says how; import without "
             "--opt align_clocks=false to align them")
        log.warning("%s: %s", out, w)
        warnings.append(w)
    return 0.0, camera, objects


def align_clocks(kind: str, align: bool, body: BodyStream, camera: CameraStream, objects: dict[str, SceneObject],
                 streams: dict[str, str], warnings: list[str], out: Path):
    """Align the clocks of an import of ``kind`` (notes in ``streams["clocks"]``, warnings appended
    to ``warnings`` and logged) -> ``(shift s added to the camera and object times, camera, objects)``."""
    shift = 0.0
    if kind in _SEPARATE_CLOCKS and len(camera.t):
        shift, camera, objects = _separate(kind, align, body, camera, objects, streams, warnings, out)
    elif kind == "hps" and len(camera.t):
        streams["clocks"] = "body and camera share the HPS recording's clock (frame index / rate, both from 0 s): nothing shifted"
    elif kind == "ireplica" and objects:
        streams["clocks"] = "body and objects share the iReplica recording's clock: nothing shifted"
    if len(camera.t) > 1:
        db, dc = float(body.t[-1]) - float(body.t[0]), _span(camera.t)
        if abs(db - dc) > DURATION_MISMATCH * max(db, dc):
            w = (f"the body lasts {db:.4g} s and the camera {dc:.4g} s, a difference of more than "
                 f"{DURATION_MISMATCH:.0%}: check that the body and camera sources are the same recording")
            log.warning("%s: %s", out, w)
            warnings.append(w)
    return shift, camera, objects

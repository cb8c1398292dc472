"""The capture format, version 1: typed data model, validating reader and atomic writer.

A capture is one folder (``docs/format.md`` is the reference). :func:`read_capture` loads and
validates it; every fault raises :class:`~hops_graph.errors.CaptureError` naming the file, the
key and the first bad frame. :func:`write_capture` writes into a temporary sibling folder,
reads it back with :func:`read_capture` and only then renames it into place, so a failed or
invalid write never leaves a half-written capture.

One job per module: :mod:`.model` (the dataclasses), :mod:`.checks` (array, time, position, pose,
confidence and name checks), :mod:`.files` (safe opening inside the capture folder), :mod:`.parse`
(one parser per file), :mod:`.read` (:func:`read_capture`), :mod:`.points` (point clouds and object
models), :mod:`.write` (:func:`write_capture`). Every name is re-exported here, so
``from hops_graph.core.capture import X`` is unchanged.
"""
from ... import FORMAT_NAME, FORMAT_VERSIONS
from .checks import POSE_TOLERANCE, TIME_TOLERANCE, UNSAFE_NAME_CHARS, check_name
from .files import _load_npz  # noqa: F401  (private, imported by tests/test_validation_limits.py)
from .model import (CALIB_KEYS, CONFIDENCE_GATE, HANDS, MOTIONS, ROLES, BodyStream, Calibration, CameraStream,
                    Capture, ContactInterval, GroundTruth, Hands, Hinge, Meta, Motion, ObjectLocalizations,
                    ObjectModel, SceneObject, empty_camera)
from .points import MAX_PLY_HEADER_BYTES, MODEL_SUFFIXES, read_points_file
from .points import _write_ply  # noqa: F401  (private, imported by tests/test_validation_limits.py)
from .read import read_capture
from .write import write_capture

__all__ = [
    "FORMAT_NAME", "FORMAT_VERSIONS", "POSE_TOLERANCE", "TIME_TOLERANCE", "UNSAFE_NAME_CHARS", "check_name",
    "CALIB_KEYS", "CONFIDENCE_GATE", "HANDS", "MOTIONS", "ROLES", "BodyStream", "Calibration", "CameraStream",
    "Capture", "ContactInterval", "GroundTruth", "Hands", "Hinge", "Meta", "Motion", "ObjectLocalizations",
    "ObjectModel", "SceneObject", "empty_camera", "MAX_PLY_HEADER_BYTES", "MODEL_SUFFIXES", "read_points_file",
    "read_capture", "write_capture",
]

"""Shared fixtures: a tiny, valid capture built by hand.

``make_tiny_capture()`` returns it in memory; the ``tiny_capture`` fixture returns the path of a
fresh copy on disk (written once per session with :func:`write_capture`, then copied, so a test
may damage its copy freely).

What it holds (numbers the tests rely on):

- body: 4 joints (pelvis, head, left_wrist, right_wrist), 121 frames at 60 Hz, t = 0 .. 2 s;
- camera: 60 frames at 30 Hz on its own clock (t = 10.0 .. 11.967 s, offset -10 s); frames 7,
  8 and 40 failed (NaN, confidence 0); frames 3, 20 and 33 have confidence 0.3 (below the gate),
  so 57 localized and 54 pass the 0.5 gate;
- object ``box`` (drag, a 0.4 x 0.3 x 0.5 m trimesh box): 12 localizations, row 5 NaN, row 9
  at confidence 0.2, so 11 localized and 10 pass the gate;
- one contact: box, both hands, 0.5 .. 1.5 s;
- calib.json with all three keys; a 50-point scene; gt/ with body, the box at every body
  frame, calib and point clouds for body frames 0 and 60.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from hops_graph.core.capture import (Calibration, CameraStream, Capture, ContactInterval, GroundTruth,
                                BodyStream, Meta, ObjectLocalizations, ObjectModel, SceneObject,
                                write_capture)
from hops_graph.core.geometry import make_pose, rot_z

BODY_RATE_HZ = 60.0
BODY_FRAMES = 121
CAMERA_RATE_HZ = 30.0
CAMERA_FRAMES = 60
CAMERA_T0 = 10.0
CAMERA_NAN_FRAMES = (7, 8, 40)
CAMERA_LOW_FRAMES = (3, 20, 33)
OBJECT_NAME = "box"
OBJECT_LOCALIZATIONS = 12
OBJECT_NAN_ROWS = (5,)
OBJECT_LOW_ROWS = (9,)
GT_POINT_FRAMES = (0, 60)
ROLES = {"root": "pelvis", "head": "head", "left_hand": "left_wrist", "right_hand": "right_wrist"}


def _body(t: np.ndarray, yaw0: float, origin: np.ndarray) -> BodyStream:
    n = len(t)
    rv = np.zeros((n, 4, 3))
    rv[:, 0, 2] = yaw0 + 0.3 * t            # the root turns slowly about z
    rv[:, 2, 1] = 0.2 * np.sin(2 * np.pi * t)  # the wrists swing
    rv[:, 3, 1] = -0.2 * np.sin(2 * np.pi * t)
    tr = origin + np.column_stack([0.4 * t, 0.1 * t, np.full(n, 0.95)])
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.65], [0.0, 0.2, 0.35], [0.0, -0.2, 0.35]])
    return BodyStream(t, ("pelvis", "head", "left_wrist", "right_wrist"), np.array([-1, 0, 0, 0]),
                      offsets, rv, tr)


def _poses_along(t: np.ndarray, start: np.ndarray, height: float) -> np.ndarray:
    return make_pose(rot_z(0.3 * t), start + np.column_stack([0.4 * t, 0.1 * t, np.full(len(t), height)]))


def make_tiny_capture(scene: bool = True, calib: bool = True, gt: bool = True) -> Capture:
    """A small valid capture in memory (see the module docstring for its numbers)."""
    import trimesh

    t_body = np.arange(BODY_FRAMES) / BODY_RATE_HZ
    body = _body(t_body, yaw0=0.0, origin=np.zeros(3))

    t_cam = CAMERA_T0 + np.arange(CAMERA_FRAMES) / CAMERA_RATE_HZ
    T_cam = _poses_along(t_cam - CAMERA_T0, np.array([1.0, 2.0, 0.0]), 1.6)
    conf = np.full(CAMERA_FRAMES, 0.8)
    conf[list(CAMERA_LOW_FRAMES)] = 0.3
    T_cam[list(CAMERA_NAN_FRAMES)] = np.nan
    conf[list(CAMERA_NAN_FRAMES)] = 0.0
    camera = CameraStream(t_cam, T_cam, conf)

    box = trimesh.creation.box(extents=(0.4, 0.3, 0.5))
    model = ObjectModel(np.asarray(box.vertices, np.float64), np.asarray(box.faces, np.int64))
    t_loc = t_cam[::5][:OBJECT_LOCALIZATIONS]
    T_obj_cam = make_pose(rot_z(0.1 * (t_loc - CAMERA_T0)), np.array([2.0, 1.0, 0.25]))
    loc_conf = np.full(OBJECT_LOCALIZATIONS, 0.7)
    loc_conf[list(OBJECT_LOW_ROWS)] = 0.2
    T_obj_cam[list(OBJECT_NAN_ROWS)] = np.nan
    loc_conf[list(OBJECT_NAN_ROWS)] = 0.0
    obj = SceneObject(OBJECT_NAME, "drag", model, ObjectLocalizations(t_loc, T_obj_cam, loc_conf))

    contacts = [ContactInterval(OBJECT_NAME, 0.5, 1.5, "both")]
    T_head_camera = make_pose(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
                              np.array([0.1, 0.0, 0.05]))
    T_world_imu = make_pose(rot_z(0.5), np.array([1.0, 2.0, 0.0]))
    cal = (Calibration(T_head_camera, T_world_imu, -CAMERA_T0) if calib else Calibration())

    truth = None
    if gt:
        T_gt_obj = make_pose(rot_z(0.1 * t_body), np.array([2.0, 1.0, 0.25]))
        truth = GroundTruth(_body(t_body, yaw0=0.5, origin=np.array([1.0, 2.0, 0.0])),
                            {OBJECT_NAME: (t_body.copy(), T_gt_obj)},
                            Calibration(T_head_camera, T_world_imu, -CAMERA_T0))
    scene_points = None
    if scene:
        rng = np.random.default_rng(0)
        scene_points = np.column_stack([rng.uniform(0, 4, 50), rng.uniform(0, 4, 50), np.zeros(50)])
    meta = Meta(name="tiny-drag-box", body_roles=dict(ROLES))
    return Capture(meta, body, camera, contacts, {OBJECT_NAME: obj}, scene_points, cal, truth)


def make_tiny_gt_points() -> dict[int, np.ndarray]:
    """Ground-truth point clouds (P,3) for body frames 0 and 60, to pass to ``write_capture``."""
    rng = np.random.default_rng(1)
    return {i: rng.uniform(-1.0, 1.0, (20 + i // 10, 3)) for i in GT_POINT_FRAMES}


@pytest.fixture(scope="session")
def _tiny_capture_master(tmp_path_factory) -> Path:
    return write_capture(make_tiny_capture(), tmp_path_factory.mktemp("master") / "tiny",
                         gt_points=make_tiny_gt_points())


@pytest.fixture
def tiny_capture(tmp_path, _tiny_capture_master) -> Path:
    """Path of a fresh, valid copy of the tiny capture (``tmp_path/tiny``), free to damage."""
    dest = tmp_path / "tiny"
    shutil.copytree(_tiny_capture_master, dest)
    return dest


@pytest.fixture(scope="session")
def drag_chair(tmp_path_factory) -> Path:
    """A simulated drag-chair capture (seed 0), written once per session; do not modify it."""
    from hops_graph.sim import simulate_to_folder

    out = tmp_path_factory.mktemp("sim") / "drag-chair"
    simulate_to_folder(out, "drag-chair", seed=0)
    return out


@pytest.fixture(scope="session")
def open_door(tmp_path_factory) -> Path:
    """A simulated open-door capture (seed 1), written once per session; do not modify it."""
    from hops_graph.sim import simulate_to_folder

    out = tmp_path_factory.mktemp("sim") / "open-door"
    simulate_to_folder(out, "open-door", seed=1)
    return out

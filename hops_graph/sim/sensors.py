"""The sensor half of the simulator: what the IMU suit, the head camera and the labels report.

:func:`simulate_sensors` turns a :class:`~hops_graph.sim.truth.Truth` (in the scene frame W, on
the body clock) into a complete :class:`~hops_graph.core.capture.Capture` with ``gt/``:

- ``body.npz``: the truth in the IMU frame Z, ``x_Z = (X^WZ)^-1 x_W`` with X^WZ = T_world_imu a
  random yaw and XY offset, after a physical drift (heading and position random walks, see
  :class:`~hops_graph.sim.config.ImuConfig`) and smooth joint-angle noise;
- ``camera.npz``: at ``rate_hz`` on the camera clock, ``t_body = t_camera + camera_time_offset``,
  the pose ``T_world_camera = T_world_head @ T_head_camera`` (the paper's C_t = H_t X^IC) of the
  truth interpolated at ``t_body``, with noise that grows as the confidence drops, outliers, and
  failures when a moving object fills the view or the view is blank;
- ``objects/<name>/localizations.npz``: the object's true pose at the camera frames where it is
  in view and far enough, with noise and outliers (NaN rows elsewhere);
- ``contacts.json``: the true intervals with their ends shifted by a few body frames.

The lower-level functions (:func:`draw_calibration` and :func:`simulate_contacts` here; the IMU's
:func:`~hops_graph.sim.imu.imu_drift` and :func:`~hops_graph.sim.imu.simulate_imu` in
:mod:`hops_graph.sim.imu`; :func:`~hops_graph.sim.camera.object_views`,
:func:`~hops_graph.sim.camera.simulate_camera` and
:func:`~hops_graph.sim.camera.simulate_object_localizations` in :mod:`hops_graph.sim.camera`; the
noise processes in :mod:`hops_graph.sim.noise`) return the per-frame labels (outlier, occluded,
...) too, for tests and diagnostics. Every random draw comes from a stream of its own, spawned
from the seed with :class:`numpy.random.SeedSequence`, so the result is bit-identical for the
same inputs and one sensor's options never change another sensor's noise.
"""
from __future__ import annotations

import copy
import logging

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.capture import BodyStream, Calibration, Capture, ContactInterval, GroundTruth, Meta, SceneObject
from ..core.geometry import make_pose, rot_z
from ..core.kinematics import body_fk
from .camera import simulate_camera, simulate_object_localizations
from .config import CameraConfig, ContactConfig, ImuConfig, SensorConfig
from .imu import imu_drift, simulate_imu  # noqa: F401  (imu_drift: bench.drift imports it from here)
from .noise import median_dt
from .points import gt_point_clouds
from .truth import Truth

log = logging.getLogger(__name__)

#: Independent random streams, one per sensor, in the order they are spawned from the seed.
STREAMS: tuple[str, ...] = ("calib", "imu", "camera", "objects", "contacts", "points")

#: Rotation of the camera in the head joint's frame before the tilt: camera z (forward) -> head x,
#: camera x (right) -> head -y, camera y (down) -> head -z. Columns are the camera axes in the head frame.
R_HEAD_CAMERA_NOMINAL = np.array([[0.0, 0.0, 1.0],
                                  [-1.0, 0.0, 0.0],
                                  [0.0, -1.0, 0.0]])

# ----------------------------------------------------------------------------- helpers
def _streams(seed: int) -> dict[str, np.random.SeedSequence]:
    children = np.random.SeedSequence(int(seed)).spawn(len(STREAMS))
    return dict(zip(STREAMS, children))


# ----------------------------------------------------------------------------- calibration
def draw_calibration(rng: np.random.Generator, imu: ImuConfig, camera: CameraConfig) -> Calibration:
    """The true X^IC = T_head_camera, X^WZ = T_world_imu and camera_time_offset of one capture.

    X^IC: ``mount_translation_m`` plus jitter, rotation ``Ry(pitch down) @ R_HEAD_CAMERA_NOMINAL``
    times a random jitter rotation. X^WZ: yaw uniform in +-``world_yaw_max_deg``, XY offset uniform
    in +-``world_offset_max_m``, no z offset. Offset: ``time_offset_s`` + uniform jitter.
    """
    jitter_rv = np.deg2rad(camera.mount_jitter_deg) * rng.standard_normal(3)
    jitter_t = camera.mount_jitter_m * rng.standard_normal(3)
    tilt = Rotation.from_rotvec([0.0, np.deg2rad(camera.mount_pitch_down_deg), 0.0])
    R_hc = (tilt * Rotation.from_rotvec(jitter_rv) * Rotation.from_matrix(R_HEAD_CAMERA_NOMINAL)).as_matrix()
    T_head_camera = make_pose(R_hc, np.asarray(camera.mount_translation_m, np.float64) + jitter_t)

    yaw = np.deg2rad(imu.world_yaw_max_deg) * rng.uniform(-1.0, 1.0)
    xy = imu.world_offset_max_m * rng.uniform(-1.0, 1.0, size=2)
    T_world_imu = make_pose(rot_z(yaw), np.array([xy[0], xy[1], 0.0]))

    offset = camera.time_offset_s + camera.time_offset_jitter_s * rng.uniform(-1.0, 1.0)
    return Calibration(T_head_camera=T_head_camera, T_world_imu=T_world_imu, camera_time_offset=float(offset))


# ----------------------------------------------------------------------------- contacts
def simulate_contacts(truth: Truth, rng: np.random.Generator, cfg: ContactConfig) -> list[ContactInterval]:
    """The true contact intervals with each end moved by an integer number of body frames in
    [-max_shift_frames, max_shift_frames], clipped to the recording; an interval of an object
    starts no earlier than the end of that object's previous one, and an interval shorter than
    the shifts keeps at least one frame. Order as in ``truth.contacts``."""
    t = np.asarray(truth.t, np.float64)
    dt = median_dt(t, 1.0 / 60.0)
    s = cfg.max_shift_frames
    shift = rng.integers(-s, s + 1, size=(len(truth.contacts), 2))
    t0, t1 = float(t[0]), float(t[-1])
    out: list[ContactInterval | None] = [None] * len(truth.contacts)
    last_end: dict[str, float] = {}
    order = sorted(range(len(truth.contacts)), key=lambda i: truth.contacts[i].interval.start)
    for i in order:
        iv = truth.contacts[i].interval
        start = float(np.clip(iv.start + shift[i, 0] * dt, t0, t1))
        end = float(np.clip(iv.end + shift[i, 1] * dt, t0, t1))
        start = max(start, last_end.get(iv.object, -np.inf))
        if not end > start:
            end = min(start + dt, t1)
        if not end > start:
            log.warning("contact %d of '%s' ([%.3f, %.3f] s) vanished after the shift and clipping: dropped",
                        i, iv.object, iv.start, iv.end)
            continue
        last_end[iv.object] = end
        out[i] = ContactInterval(iv.object, start, end, iv.hands)
    return [c for c in out if c is not None]


# ----------------------------------------------------------------------------- all sensors
def _check_truth(truth: Truth) -> None:
    n = truth.n_frames
    J = len(truth.joint_names)
    t = np.asarray(truth.t)
    if n < 2 or not np.all(np.diff(t) > 0):
        raise ValueError(f"truth '{truth.name}': t must hold >= 2 strictly increasing times (got {n})")
    if truth.local_rotvec.shape != (n, J, 3) or truth.root_translation.shape != (n, 3):
        raise ValueError(f"truth '{truth.name}': local_rotvec {truth.local_rotvec.shape} and root_translation "
                         f"{truth.root_translation.shape} must be ({n},{J},3) and ({n},3)")
    for role in ("root", "head", "left_hand", "right_hand"):
        if truth.roles.get(role) not in truth.joint_names:
            raise ValueError(f"truth '{truth.name}': role '{role}' names no joint ({truth.roles.get(role)!r})")
    for name, obj in truth.objects.items():
        if obj.T_world_object.shape != (n, 4, 4):
            raise ValueError(f"truth '{truth.name}': object '{name}' T_world_object has shape "
                             f"{obj.T_world_object.shape}, expected ({n},4,4)")
    for i, c in enumerate(truth.contacts):
        if c.interval.object not in truth.objects:
            raise ValueError(f"truth '{truth.name}': contact {i} names object '{c.interval.object}', "
                             f"which is not among its objects ({', '.join(truth.objects) or 'none'})")


def simulate_sensors(truth: Truth, seed: int, config: SensorConfig | None = None
                     ) -> tuple[Capture, dict[int, np.ndarray] | None]:
    """Simulate every sensor over ``truth``; returns the capture (with ``gt``) and the optional
    ground-truth point clouds (body-frame index -> (P,3)) for ``write_capture(..., gt_points=...)``.

    Deterministic: the same truth, seed and config give bit-identical outputs.
    """
    cfg = config or SensorConfig()
    _check_truth(truth)
    ss = _streams(seed)
    rng = {k: np.random.default_rng(v) for k, v in ss.items() if k != "objects"}
    t = np.asarray(truth.t, np.float64)

    calib = draw_calibration(rng["calib"], cfg.imu, cfg.camera)
    imu = simulate_imu(truth, calib.T_world_imu, rng["imu"], cfg.imu)

    x_w, R_w = body_fk(truth)
    head = truth.joint_names.index(truth.roles["head"])
    T_world_head = make_pose(R_w[:, head], x_w[:, head])

    cam, views = simulate_camera(t, T_world_head, calib, truth.objects, rng["camera"], cfg.camera,
                                 cfg.objects.n_visibility_points)

    objects: dict[str, SceneObject] = {}
    obj_seeds = ss["objects"].spawn(len(truth.objects))
    n_loc = {}
    for (name, obj), s in zip(truth.objects.items(), obj_seeds):
        loc = simulate_object_localizations(cam, views[name], np.random.default_rng(s), cfg.objects)
        objects[name] = SceneObject(name, obj.motion, obj.model, loc.localizations, obj.hinge)
        n_loc[name] = int(loc.localizable.sum())

    contacts = simulate_contacts(truth, rng["contacts"], cfg.contacts)

    extra = {}
    points = None
    if cfg.points.stride_frames > 0:
        points, layout = gt_point_clouds(truth, x_w, R_w, rng["points"], cfg.points)
        extra["gt_points_layout"] = layout

    gt = GroundTruth(
        body=BodyStream(t.copy(), tuple(truth.joint_names), np.asarray(truth.parents, np.int64).copy(),
                        np.asarray(truth.offsets, np.float64).copy(),
                        np.asarray(truth.local_rotvec, np.float64).copy(),
                        np.asarray(truth.root_translation, np.float64).copy()),
        objects={name: (t.copy(), np.asarray(obj.T_world_object, np.float64).copy())
                 for name, obj in truth.objects.items()},
        calib=calib)
    shown = Calibration(**{k: copy.deepcopy(getattr(calib, k)) for k in cfg.calib_keys})
    capture = Capture(meta=Meta(name=truth.name, body_roles=dict(truth.roles), extra=extra),
                      body=imu.body, camera=cam.stream, contacts=contacts, objects=objects,
                      scene_points=truth.scene_points, calib=shown, gt=gt)

    gated = cam.stream.gated().mean()
    log.info("sensors of '%s' (seed %d): IMU drift at the end %.2f m, heading %.1f deg; camera %d frames, "
             "%.0f%% gated, %.0f%% failed, %.0f%% occluded, %.0f%% outliers; object localizations %s; "
             "%d contacts", truth.name, seed, float(np.linalg.norm(imu.drift[-1])),
             float(np.rad2deg(imu.heading_error[-1])), len(cam.stream.t), 100 * gated, 100 * cam.failed.mean(),
             100 * cam.occluded.mean(), 100 * cam.outlier.mean(), n_loc, len(contacts))
    return capture, points

"""Scenario builders: the ground truth of a simulated capture (:class:`~hops_graph.sim.truth.Truth`).

A person of the default skeleton walks about the furnished flat of :func:`.scene.default_flat`,
approaches an object, interacts with it, and walks away to where the object is in view again:

- ``drag-chair``: both hands on the chair's backrest; the person walks backwards and pulls the
  chair along a curve, turning it by ``chair_turn_deg`` (motion ``drag``);
- ``push-table``: the right hand on the table top; the table is pushed 0.9-1.3 m along the
  floor, turning a few degrees (``drag``);
- ``open-door``: the right hand on the lever; the door (``hinge`` about the vertical axis of its
  hinge point on the floor) is pushed open by ``door_open_deg`` while the person steps into the
  doorway, who then walks through into the bedroom and looks back at it;
- ``two-objects``: the chair, then the door, in one capture;
- ``long-walk``: at least ``long_walk_duration_s`` of walks through both rooms with the chair,
  the table and the door moved again and again (pulled and pushed back, opened and closed).

Each interaction is designed object first: the object's trajectory during contact is a smooth
curve (or a door angle profile), the person's carrier is placed rigidly relative to the object
(behind the chair, at the table's edge) or to the moving handle, and the arms are solved by IK
so that the wrists sit exactly on the object's contact points. Objects do not move at all
outside their contact intervals. With ``motion_bvh`` the body is a real clip instead
(:mod:`.bvh_motion`). The same scenario, seed and config give bit-identical arrays.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..core.capture import Hinge
from ..core.geometry import make_pose, rot_z
from ..errors import ConfigError
from .bvh_motion import build_bvh_truth
from .interactions import SimObject
from .scenario_config import ScenarioConfig
from .scene import Room, chair_spec, default_flat, door_spec, table_spec
from .story import Story
from .truth import Truth

log = logging.getLogger(__name__)

SCENARIOS: tuple[str, ...] = ("drag-chair", "push-table", "open-door", "two-objects", "long-walk")
DEFAULT_SCENARIO = "drag-chair"

#: Most body frames of one simulated truth (long_walk_duration_s x rate_hz, or a --truth
#: trajectory's duration x rate_hz): 3600 s at 138 Hz; the truth and sensors hold a few kB a frame.
MAX_SIM_FRAMES = 500_000


# ----------------------------------------------------------------------------- scenarios
def _initial_objects(names: tuple[str, ...], room: Room, cfg: ScenarioConfig, rng: np.random.Generator) -> dict:
    out = {}
    j = cfg.object_jitter_m
    for name in names:
        if name == "chair":
            xy = np.array([3.3, 4.3]) + rng.uniform(-j, j, 2)
            yaw = np.deg2rad(rng.uniform(-8.0, 8.0))
            out[name] = SimObject(name, chair_spec(), "drag", make_pose(rot_z(yaw), [xy[0], xy[1], 0.0]))
        elif name == "table":
            xy = np.array([2.8, 1.75]) + rng.uniform(-j, j, 2) * np.array([1.0, 0.5])
            yaw = np.pi + np.deg2rad(rng.uniform(-5.0, 5.0))
            out[name] = SimObject(name, table_spec(), "drag", make_pose(rot_z(yaw), [xy[0], xy[1], 0.0]))
        elif name == "door":
            y0, y1 = room.doorway
            spec = door_spec(width_m=(y1 - y0) - 0.04)
            hinge = room.hinge_point()
            out[name] = SimObject(name, spec, "hinge", make_pose(rot_z(-np.pi / 2), hinge),
                                Hinge(hinge.copy(), np.array([0.0, 0.0, 1.0])))
    return out


_START = {"drag-chair": (5.2, 2.3), "push-table": (1.2, 3.4), "open-door": (1.3, 3.6),
          "two-objects": (5.4, 1.6), "long-walk": (5.0, 4.6)}
_OBJECTS = {"drag-chair": ("chair",), "push-table": ("table",), "open-door": ("door",),
            "two-objects": ("chair", "door"), "long-walk": ("chair", "table", "door")}


def build_truth(scenario: str, seed: int, config: ScenarioConfig | None = None,
                motion_bvh: str | Path | None = None) -> Truth:
    """The ground truth of ``scenario`` with ``seed`` (see the module docstring); with
    ``motion_bvh`` the body is that BVH clip's skeleton and motion (:mod:`.bvh_motion`)."""
    if scenario not in SCENARIOS:
        raise ConfigError(f"unknown scenario '{scenario}' (known: {', '.join(SCENARIOS)})")
    cfg = config or ScenarioConfig()
    if scenario == "long-walk" and cfg.long_walk_duration_s * cfg.rate_hz > MAX_SIM_FRAMES:
        raise ConfigError(f"config keys 'scenario.long_walk_duration_s' ({cfg.long_walk_duration_s:g} s) and "
                          f"'scenario.rate_hz' ({cfg.rate_hz:g} Hz) make {cfg.long_walk_duration_s * cfg.rate_hz:.6g} "
                          f"body frames, more than the limit of {MAX_SIM_FRAMES} (hops_graph.sim.scenarios.MAX_SIM_FRAMES)")
    if motion_bvh is not None:
        return build_bvh_truth(motion_bvh, scenario, seed, cfg)
    root = np.random.default_rng(seed)
    story_rng, scene_rng = root.spawn(2)
    room = default_flat()
    objects = _initial_objects(_OBJECTS[scenario], room, cfg, story_rng)
    start = np.asarray(_START[scenario]) + story_rng.uniform(-0.2, 0.2, 2)
    story = Story(scenario, cfg, story_rng, room, objects, start, float(story_rng.uniform(-np.pi, np.pi)))
    story.stand(cfg.stand_start_s)
    if scenario in ("drag-chair", "push-table"):
        story.drag_episode(_OBJECTS[scenario][0])
    elif scenario == "open-door":
        story.door_episode("door")
    elif scenario == "two-objects":
        story.drag_episode("chair")
        story.door_episode("door")
    else:
        cycle = ("chair", "table", "door")
        i = 0
        while story.seconds < cfg.long_walk_duration_s:
            story.tour(int(story.rng.integers(2, 5)))
            if story.seconds >= cfg.long_walk_duration_s:
                break
            name = cycle[i % len(cycle)]
            i += 1
            if name == "door":
                story.door_episode(name)
            else:
                story.drag_episode(name)
        # leave every object visible once more and stop
    story.stand(cfg.stand_end_s)
    truth = story.truth(seed, scene_rng)
    log.info("built truth '%s' (seed %d): %.1f s, %d frames, %d contacts", scenario, seed,
             truth.t[-1], truth.n_frames, len(truth.contacts))
    return truth

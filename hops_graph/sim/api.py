"""The simulator's entry points (re-exported by :mod:`hops_graph.sim`). The capture simulator: a true interaction in a furnished room, and the sensors that saw it.

:func:`simulate` builds the truth of a scenario (:mod:`.scenarios`, :mod:`.motion`,
:mod:`.bvh_motion`) and runs the sensor models over it (:mod:`.sensors`), returning a complete
:class:`~hops_graph.capture.Capture` with ``gt/``. The same scenario, seed and config give the
same capture, bit for bit.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..capture import Capture, write_capture
from .config import SensorConfig
from .scenarios import DEFAULT_SCENARIO, SCENARIOS, ScenarioConfig, build_truth
from .sensors import simulate_sensors

log = logging.getLogger(__name__)

__all__ = ["SimConfig", "SimResult", "simulate", "simulate_to_folder", "SCENARIOS", "DEFAULT_SCENARIO"]


@dataclass(frozen=True)
class SimConfig:
    """Everything the simulator can be told: the scenario's truth and the sensor models."""

    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)


@dataclass
class SimResult:
    """A simulated capture, its optional ground-truth point clouds, and the time each half took (s)."""

    capture: Capture
    gt_points: dict[int, np.ndarray] | None
    truth_s: float
    sensors_s: float


def simulate(scenario: str = DEFAULT_SCENARIO, seed: int = 0, config: SimConfig | None = None,
             motion_bvh: str | Path | None = None, head_truth: str | None = None) -> SimResult:
    """Simulate ``scenario`` with ``seed``; ``motion_bvh`` drives the body with a real BVH clip;
    ``head_truth`` (``"aria:PATH"`` or ``"tum:PATH"``) makes the head follow a real recorded
    trajectory (:mod:`.head_truth`; the scenario then only names nothing: the interaction is a
    pushed cart)."""
    config = config or SimConfig()
    t0 = time.perf_counter()
    if head_truth is not None:
        from .head_truth import build_head_truth

        truth = build_head_truth(head_truth, seed, config.scenario)
    else:
        truth = build_truth(scenario, seed, config.scenario, motion_bvh=motion_bvh)
    t1 = time.perf_counter()
    # the sensors draw from a stream of their own, so changing a truth option keeps sensor noise
    capture, points = simulate_sensors(truth, seed, config.sensors)
    t2 = time.perf_counter()
    log.info("simulated %s (seed %d): %d body frames, truth %.2f s, sensors %.2f s",
             truth.name, seed, truth.n_frames, t1 - t0, t2 - t1)
    return SimResult(capture, points, t1 - t0, t2 - t1)


def simulate_to_folder(out: str | Path, scenario: str = DEFAULT_SCENARIO, seed: int = 0,
                       config: SimConfig | None = None, motion_bvh: str | Path | None = None,
                       overwrite: bool = False, head_truth: str | None = None) -> SimResult:
    """:func:`simulate`, then write the capture folder ``out`` (atomically)."""
    res = simulate(scenario, seed, config, motion_bvh, head_truth)
    write_capture(res.capture, out, overwrite=overwrite, gt_points=res.gt_points)
    return res

"""The simulator's entry points (re-exported by :mod:`hops_graph.sim`). The capture simulator: a true interaction in a furnished room, and the sensors that saw it.

:func:`simulate` builds the truth of a scenario (:mod:`.scenarios`, :mod:`.motion`,
:mod:`.bvh_motion`) and runs the sensor models over it (:mod:`.sensors`), returning a complete
:class:`~hops_graph.core.capture.Capture` with ``gt/``. The same scenario, seed and config give the
same capture, bit for bit.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.capture import Capture, write_capture
from ..errors import ConfigError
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


#: Seeds accepted by :func:`simulate` (numpy's generators take any integer >= 0; the CLI's are 32-bit).
MAX_SEED = 2**32 - 1


def check_seed(seed) -> int:
    """``seed`` as an int in 0..2**32-1, else :class:`ConfigError` (CLI ``--seed``)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ConfigError(f"--seed: expected an integer from 0 to {MAX_SEED}, got {str(seed)[:40]!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise ConfigError(f"--seed: expected an integer from 0 to {MAX_SEED}, got {int(seed)}")
    return int(seed)


def _check_scenario(scenario: str | None, head_truth: str | None) -> str:
    """The scenario to build: None means :data:`DEFAULT_SCENARIO`; with a ``head_truth`` no
    other scenario may be given (the recorded head drives its own cart-pushing interaction; the
    default's name is taken as "not given", for callers that always pass one)."""
    if head_truth is not None:
        if scenario is not None and scenario != DEFAULT_SCENARIO:
            raise ConfigError(f"--truth drives its own cart-pushing scenario; --scenario {scenario} cannot be "
                              "combined with it (leave --scenario out)")
        return DEFAULT_SCENARIO
    if scenario is None:
        return DEFAULT_SCENARIO
    if not isinstance(scenario, str) or scenario not in SCENARIOS:
        raise ConfigError(f"unknown scenario {str(scenario)[:40]!r} (known: {', '.join(SCENARIOS)})")
    return scenario


def simulate(scenario: str | None = None, seed: int = 0, config: SimConfig | None = None,
             motion_bvh: str | Path | None = None, head_truth: str | None = None) -> SimResult:
    """Simulate ``scenario`` (None: :data:`DEFAULT_SCENARIO`) with ``seed`` (0..2**32-1);
    ``motion_bvh`` drives the body with a real BVH clip; ``head_truth`` (``"aria:PATH"`` or
    ``"tum:PATH"``) makes the head follow a real recorded trajectory (:mod:`.head_truth`): the
    interaction is then a pushed cart, and giving a ``scenario`` with it is a ConfigError."""
    seed = check_seed(seed)
    scenario = _check_scenario(scenario, head_truth)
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


def simulate_to_folder(out: str | Path, scenario: str | None = None, seed: int = 0,
                       config: SimConfig | None = None, motion_bvh: str | Path | None = None,
                       overwrite: bool = False, head_truth: str | None = None) -> SimResult:
    """:func:`simulate` (``scenario`` None: the default, or the ``head_truth``'s own), then write
    the capture folder ``out`` (atomically). Arguments are checked before anything is simulated."""
    check_seed(seed)
    _check_scenario(scenario, head_truth)
    res = simulate(scenario, seed, config, motion_bvh, head_truth)
    write_capture(res.capture, out, overwrite=overwrite, gt_points=res.gt_points)
    return res

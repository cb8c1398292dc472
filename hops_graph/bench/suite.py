"""Benchmark suites: named lists of captures to simulate, and a cache that simulates each once.

A :class:`CaptureSpec` says how to make one capture (scenario, seed, optional BVH clip that
drives the body, simulator overrides as ``key=value`` strings, the same dotted keys as
``hops-graph simulate --set``). :func:`suite` returns the specs of a named suite:

- ``tiny``: ``open-door`` at seed 0, shortened (30 Hz body, short stands and look-back, coarse
  scene scan): about 650 body frames, a few seconds for all three reference solvers (tests).
- ``quick``: ``drag-chair``, ``push-table`` and ``open-door`` at seed 0 with the default
  config (1500-2000 body frames each; well under a minute for hps, hps-vol and hops on 2 cores).
- ``standard``: every simulator scenario (:data:`hops_graph.sim.SCENARIOS`) at seeds 0, 1 and 2,
  plus the CMU clips ``81_07.bvh`` (pull a heavy object) and ``35_01.bvh`` (a walk) at seed 0
  from ``../shared/data/real/cmu_mocap`` beside the project root, each skipped with a logged
  reason where absent, and two real-motion captures whose head follows a real recording
  (:mod:`hops_graph.sim.head_truth`: the Project Aria sample's closed loop and TUM fr2/desk's
  motion capture, :data:`STANDARD_HEAD`), skipped likewise. A BVH-driven capture may hold no
  object localization (the object never gets 1.5 m from the camera); solvers then fail on it,
  and the runner records the failure.

:func:`ensure_capture` simulates a spec into ``cache_dir/<spec.name>`` and stores the spec's
digest there (``.bench-spec.json``); a later call with the same spec reuses the folder, a changed
spec (or a changed BVH file) simulates again. The digest does not cover the simulator's code: clear
the cache after changing the simulator.
"""
from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import asdict, dataclass
from pathlib import Path

from ..errors import ConfigError

log = logging.getLogger(__name__)

#: Name of the file in a cached capture folder that holds the digest of its spec.
SPEC_FILE = ".bench-spec.json"

#: Simulator overrides of the ``tiny`` suite: a short open-door capture (about 650 frames).
SHORT_OVERRIDES: tuple[str, ...] = (
    "scenario.rate_hz=30", "scenario.stand_start_s=0.5", "scenario.stand_end_s=0.5",
    "scenario.look_back_s=1.0", "scenario.scene_point_spacing_m=0.2",
)

#: CMU clips of the ``standard`` suite (file name, seed).
STANDARD_BVH: tuple[tuple[str, int], ...] = (("81_07.bvh", 0), ("35_01.bvh", 0))

#: Scenario named for a BVH-driven capture (it only names the capture: the body is the clip's).
BVH_SCENARIO = "drag-chair"

SUITES: tuple[str, ...] = ("tiny", "quick", "standard", "robustness")

#: Simulated captures of the ``robustness`` suite (the BVH and real-motion ones come on top).
ROBUSTNESS_SIMULATED = 26
#: Camera rate range of the ``robustness`` suite, Hz.
ROBUSTNESS_RATE_HZ = (10.0, 30.0)
#: Length of its long walks, s (the scenario's default is 600 s).
ROBUSTNESS_LONG_WALK_S = 60.0


@dataclass(frozen=True)
class CaptureSpec:
    """How to simulate one benchmark capture.

    ``name`` names the capture (its cache folder and its rows in the report); ``scenario`` one of
    :data:`hops_graph.sim.SCENARIOS`; ``seed`` the simulator seed; ``motion_bvh`` a BVH clip that
    drives the body (absolute path, or None); ``sim_overrides`` simulator config overrides,
    ``"section.key=value"`` strings applied over :class:`hops_graph.sim.SimConfig` defaults;
    ``head_truth`` a real head trajectory that drives the truth (``"aria:PATH"``/``"tum:PATH"``).
    """

    name: str
    scenario: str
    seed: int = 0
    motion_bvh: str | None = None
    sim_overrides: tuple[str, ...] = ()
    head_truth: str | None = None

    def sim_config(self):
        """The resolved :class:`hops_graph.sim.SimConfig` (defaults, then ``sim_overrides``)."""
        from .. import config as cfgmod
        from ..sim import SimConfig

        return cfgmod.resolve(SimConfig(), None, list(self.sim_overrides))

    def digest(self) -> str:
        """SHA-256 of the spec's fields (and of the BVH file's bytes when there is one)."""
        h = hashlib.sha256(json.dumps(asdict(self), sort_keys=True).encode())
        if self.motion_bvh is not None and Path(self.motion_bvh).is_file():
            h.update(Path(self.motion_bvh).read_bytes())
        if self.head_truth is not None:
            src = Path(self.head_truth.partition(":")[2])
            src = src / "closed_loop_trajectory.csv" if src.is_dir() else src
            if src.is_file():
                h.update(src.read_bytes())
        return h.hexdigest()


def project_root() -> Path:
    """The folder that holds the ``hops_graph`` package (the repository root when installed editable)."""
    return Path(__file__).resolve().parents[2]


def default_real_dir() -> Path:
    """``../shared/data/real`` relative to the project root."""
    return (project_root() / ".." / "shared" / "data" / "real").resolve()


#: Real head trajectories of the ``standard`` suite: (capture name, kind, path under the real-data folder).
STANDARD_HEAD: tuple[tuple[str, str, str], ...] = (
    ("aria-walk-s0", "aria", "aria_mps_sample"),
    ("tum-fr2desk-s0", "tum", "tum_fr2_desk/fr2_desk_groundtruth.txt"),
)


def default_bvh_dir() -> Path:
    """``../shared/data/real/cmu_mocap`` relative to the project root."""
    return (project_root() / ".." / "shared" / "data" / "real" / "cmu_mocap").resolve()


def suite_names() -> tuple[str, ...]:
    return SUITES


def suite_with_skips(name: str, bvh_dir: str | Path | None = None) -> tuple[list[CaptureSpec], list[str]]:
    """The specs of suite ``name`` and, for each capture left out, one line saying why."""
    from ..sim import SCENARIOS

    if name == "tiny":
        return [CaptureSpec("open-door-s0-short", "open-door", 0, None, SHORT_OVERRIDES)], []
    if name == "quick":
        return [CaptureSpec(f"{s}-s0", s, 0) for s in ("drag-chair", "push-table", "open-door")], []
    if name == "standard":
        specs = [CaptureSpec(f"{s}-s{seed}", s, seed) for s in SCENARIOS for seed in (0, 1, 2)]
        skipped = []
        folder = Path(bvh_dir) if bvh_dir is not None else default_bvh_dir()
        for fname, seed in STANDARD_BVH:
            path = folder / fname
            if path.is_file():
                specs.append(CaptureSpec(f"bvh-{path.stem}-s{seed}", BVH_SCENARIO, seed, str(path)))
            else:
                reason = f"{fname}: skipped, the clip is absent ({path} not found)"
                log.warning("suite standard: %s", reason)
                skipped.append(reason)
        real = folder.parent
        for cname, kind, rel in STANDARD_HEAD:
            path = real / rel
            if path.exists():
                specs.append(CaptureSpec(cname, BVH_SCENARIO, 0, head_truth=f"{kind}:{path}"))
            else:
                reason = f"{cname}: skipped, the recording is absent ({path} not found)"
                log.warning("suite standard: %s", reason)
                skipped.append(reason)
        return specs, skipped
    if name == "robustness":
        return robustness_with_skips(bvh_dir)
    raise ConfigError(f"unknown benchmark suite '{name}' (known: {', '.join(SUITES)})")


def robustness_with_skips(bvh_dir: str | Path | None = None, seed: int = 0) -> tuple[list[CaptureSpec], list[str]]:
    """The ``robustness`` suite (module docstring): the standard suite's recorded-motion captures
    and :data:`ROBUSTNESS_SIMULATED` simulated ones, every one with its own drawn sensors."""
    import numpy as np

    from ..sim import SCENARIOS
    from .sensor_draw import draw_planted, planted_overrides

    rng = np.random.default_rng(np.random.SeedSequence([seed, 13]))
    base = [CaptureSpec(f"{SCENARIOS[i % len(SCENARIOS)]}-s{100 + i}", SCENARIOS[i % len(SCENARIOS)], 100 + i)
            for i in range(ROBUSTNESS_SIMULATED)]
    std, skipped = suite_with_skips("standard", bvh_dir)
    base += [s for s in std if s.motion_bvh is not None or s.head_truth is not None]
    specs = []
    for spec in base:
        p = draw_planted(rng)
        rate = float(rng.uniform(*ROBUSTNESS_RATE_HZ))
        extra = (f"sensors.camera.rate_hz={rate:.3f}",)
        if spec.scenario == "long-walk" and spec.motion_bvh is None and spec.head_truth is None:
            extra += (f"scenario.long_walk_duration_s={ROBUSTNESS_LONG_WALK_S:g}",)
        specs.append(CaptureSpec(f"rb-{spec.name}", spec.scenario, spec.seed, spec.motion_bvh,
                                 spec.sim_overrides + planted_overrides(p) + extra, spec.head_truth))
    return specs, skipped


def suite(name: str, bvh_dir: str | Path | None = None) -> list[CaptureSpec]:
    """The captures of suite ``name`` (see the module docstring); :class:`ConfigError` if unknown."""
    return suite_with_skips(name, bvh_dir)[0]


def _cached_digest(folder: Path) -> str | None:
    try:
        return json.loads((folder / SPEC_FILE).read_text()).get("digest")
    except (OSError, ValueError, AttributeError):
        return None


def ensure_capture(spec: CaptureSpec, cache_dir: str | Path) -> Path:
    """The capture folder of ``spec`` under ``cache_dir``, simulated now unless cached with the same spec.

    A cached folder is one that holds :data:`SPEC_FILE`; one with another digest is simulated
    again and replaced atomically (:func:`hops_graph.outputs.staged_dir`). A folder of that name
    without :data:`SPEC_FILE` is not the cache's: it is never replaced, an
    :class:`~hops_graph.outputs.OutputError` says so.
    """
    from ..outputs import OutputError, staged_dir
    from ..sim import simulate_to_folder

    folder = Path(cache_dir) / spec.name
    digest = spec.digest()
    if (folder / "meta.json").exists() and _cached_digest(folder) == digest:
        log.debug("capture %s: cached in %s", spec.name, folder)
        return folder
    if folder.is_symlink() or (folder.exists() and not (folder / SPEC_FILE).is_file()
                               and not (folder.is_dir() and not any(folder.iterdir()))):
        raise OutputError(f"--cache {cache_dir}: {folder} exists and is not a bench capture "
                          f"(it has no {SPEC_FILE}); give another --cache folder")
    log.info("capture %s: simulating %s (seed %d%s) into %s", spec.name, spec.scenario, spec.seed,
             f", motion {Path(spec.motion_bvh).name}" if spec.motion_bvh else "", folder)
    with staged_dir(folder) as tmp:
        simulate_to_folder(tmp, spec.scenario, spec.seed, spec.sim_config(), motion_bvh=spec.motion_bvh,
                           overwrite=True, head_truth=spec.head_truth)
        (tmp / SPEC_FILE).write_text(json.dumps({"digest": digest, "spec": asdict(spec)}, indent=2))
    return folder

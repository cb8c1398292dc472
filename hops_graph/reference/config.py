"""Every setting of the HOPS reference pipeline (:mod:`~hops_graph.reference.hops`): the sections
``registration``, ``head_tape``, ``anchors``, ``relocation``, ``hand_tape``, ``pose`` and the
camera gate, as ``hops-graph run --set`` and ``configs/hops-authors.toml`` name them."""
from __future__ import annotations

from dataclasses import dataclass, field

from .anchors import AnchorConfig
from .pose_bend import PoseBendConfig
from .registration import RegistrationConfig
from .tape import TapeConfig


@dataclass(frozen=True)
class RelocationConfig:
    """Contact relocation at an interaction's start (sec. 4.2): ``iterations`` of moving the hands
    by the mean offset to their ``k_nearest`` object points (XY only when ``xy_only``);
    ``model_points``: points sampled on the object model; the offset moves the interaction and is
    spread over the path with F_tr from one control point (``tape``) over ``window_s`` seconds on
    each side (the rest of the path keeps its place: a tape over the whole path would swing frames
    minutes away)."""

    iterations: int = 300
    window_s: float = 2.0
    k_nearest: int = 20
    xy_only: bool = True
    model_points: int = 2000
    tape: TapeConfig = field(default_factory=TapeConfig)


#: The head path's tape in the pipeline's default: the authors' energy (L1 curvature change, tape
#: anchored at the world origin) run to convergence. lambda: with the mean-normalised terms the
#: L1 energy is an exact penalty, and the tape moves only while lam * K / M (K control points, M
#: curvature entries) is below the lever arm of the correction (metres): at the camera's density
#: (K/M ~ 0.3) lam 1e3 leaves it rigid, so the default is lam 3 (a 1 m lever arm). The solver
#: steps are capped at 300: on a 10-minute capture (37k frames, 13k control points) 200 steps
#: reach 5.7 cm head ATE in 9 s and 1000 steps 5.5 cm in 48 s.
CONVERGED_HEAD_TAPE = TapeConfig(mode="converged", lam=3.0, iterations=300)
#: The short tapes of the pipeline (relocation spread, hand paths), run to convergence.
CONVERGED_TAPE = TapeConfig(mode="converged", iterations=300)


@dataclass(frozen=True)
class HopsConfig:
    """Every setting of the reference pipeline.

    The steps and energies are the paper's and the authors' (L1 tape anchored at the world origin,
    DBSCAN anchors, 300 relocation iterations on the 20 nearest points, hands, arms, shoulders and
    pelvis for F_theta). By default every F_tr call is run to convergence (``mode = "converged"``)
    rather than for the authors' Adam budget: with that budget the tape barely moves at lambda 1e3
    and, on paths of thousands of frames, Adam's unit-size steps on the L1 term swing the far end
    of the path by tens of centimetres even when every control point is already met (measured:
    19 cm at the end of a 57 s capture). ``configs/hops-authors.toml`` restores the authors'
    budget for every call (``hops-graph run --config configs/hops-authors.toml``).
    """

    registration: RegistrationConfig = field(default_factory=RegistrationConfig)
    head_tape: TapeConfig = field(default_factory=lambda: CONVERGED_HEAD_TAPE)
    anchors: AnchorConfig = field(default_factory=AnchorConfig)
    relocation: RelocationConfig = field(
        default_factory=lambda: RelocationConfig(tape=CONVERGED_TAPE))
    hand_tape: TapeConfig = field(default_factory=lambda: CONVERGED_TAPE)
    pose: PoseBendConfig = field(default_factory=PoseBendConfig)
    gate: float = 0.5
    seed: int = 0


"""The settings of a scenario's true motion (:class:`ScenarioConfig`; TOML section ``scenario``)."""
from __future__ import annotations

from dataclasses import dataclass

from ..limits import MAX_SIM_DURATION_S


@dataclass(frozen=True)
class ScenarioConfig:
    """How the true motion of a scenario is made. Units are in each field's docstring."""

    body_height_m: float = 1.75
    """Stature of the default skeleton, m, in [1.5, 2.0]."""
    walk_speed_mps: float = 1.1
    """Cruise walking speed, m/s, in [0.8, 1.5]; each walk varies it by up to 4 % (kept in range)."""
    rate_hz: float = 60.0
    """Body frame rate, Hz."""
    long_walk_duration_s: float = 600.0
    """``long-walk``: walks and interactions continue until at least this long, s (>= 30)."""
    stand_start_s: float = 1.0
    """Standing still at the start, s."""
    stand_end_s: float = 2.0
    """Standing still at the end, s."""
    look_back_s: float = 1.5
    """After each interaction, standing this long looking at the object from 2-3.5 m, s."""
    drag_speed_mps: float = 0.45
    """Peak speed of a dragged chair or table, m/s."""
    door_speed_dps: float = 30.0
    """Mean opening speed of a door, deg/s."""
    chair_turn_deg: tuple[float, float] = (55.0, 80.0)
    """Range of the chair's turn during a drag (drawn per drag, either sign), deg; min >= 45."""
    door_open_deg: tuple[float, float] = (65.0, 85.0)
    """Range of the door's opening angle (drawn per opening), deg, within [60, 90]."""
    arm_reach_ratio: float = 0.86
    """Shoulder-to-contact distance while holding, as a fraction of the arm's length (< 1)."""
    object_jitter_m: float = 0.12
    """Random shift of each object's initial position, m (uniform per axis in [-this, this])."""
    scene_point_spacing_m: float = 0.08
    """Mean spacing of the scene scan's points, m (one point per this^2 of surface)."""
    bvh_contact_s: tuple[float, float] | None = None
    """With ``motion_bvh``: the contact interval in the clip's time, s; None chooses it from the
    hands (close together in front of the body and moving) or the middle half of the clip."""

    def __post_init__(self):
        def need(ok, msg):
            if not ok:
                raise ValueError(f"ScenarioConfig.{msg}")
        need(1.5 <= self.body_height_m <= 2.0, f"body_height_m must lie in [1.5, 2.0] m, got {self.body_height_m!r}")
        need(0.8 <= self.walk_speed_mps <= 1.5, f"walk_speed_mps must lie in [0.8, 1.5] m/s, got {self.walk_speed_mps!r}")
        need(10.0 <= self.rate_hz <= 1000.0, f"rate_hz must lie in [10, 1000] Hz, got {self.rate_hz!r}")
        need(30.0 <= self.long_walk_duration_s <= MAX_SIM_DURATION_S,
             f"long_walk_duration_s must lie in [30, {MAX_SIM_DURATION_S:g}] s (hops_graph.limits.MAX_SIM_DURATION_S), "
             f"got {self.long_walk_duration_s:g}")
        for k in ("stand_start_s", "stand_end_s", "look_back_s"):
            need(0.0 <= getattr(self, k) <= MAX_SIM_DURATION_S,
                 f"{k} must lie in [0, {MAX_SIM_DURATION_S:g}] s, got {getattr(self, k):g}")
        need(0.1 <= self.drag_speed_mps <= 1.0, f"drag_speed_mps must lie in [0.1, 1.0] m/s, got {self.drag_speed_mps!r}")
        need(5.0 <= self.door_speed_dps <= 120.0, f"door_speed_dps must lie in [5, 120] deg/s, got {self.door_speed_dps!r}")
        a, b = self.chair_turn_deg
        need(45.0 <= a <= b <= 120.0, f"chair_turn_deg must satisfy 45 <= min <= max <= 120 deg, got {self.chair_turn_deg!r}")
        a, b = self.door_open_deg
        need(60.0 <= a <= b <= 90.0, f"door_open_deg must satisfy 60 <= min <= max <= 90 deg, got {self.door_open_deg!r}")
        need(0.6 <= self.arm_reach_ratio <= 0.97, f"arm_reach_ratio must lie in [0.6, 0.97], got {self.arm_reach_ratio!r}")
        need(0.0 <= self.object_jitter_m <= 0.3, f"object_jitter_m must lie in [0, 0.3] m, got {self.object_jitter_m!r}")
        need(0.02 <= self.scene_point_spacing_m <= 0.5,
             f"scene_point_spacing_m must lie in [0.02, 0.5] m, got {self.scene_point_spacing_m!r}")
        if self.bvh_contact_s is not None:
            a, b = self.bvh_contact_s
            need(0.0 <= a < b <= MAX_SIM_DURATION_S,
                 f"bvh_contact_s must be (start, end) with 0 <= start < end <= {MAX_SIM_DURATION_S:g} s, "
                 f"got {self.bvh_contact_s!r}")


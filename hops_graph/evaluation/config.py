"""How the measures of :mod:`hops_graph.evaluation.metrics` are sampled: :class:`MetricsConfig`."""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError


@dataclass(frozen=True)
class MetricsConfig:
    """How the measures are sampled. Defaults evaluate a 36k-frame capture in a few seconds.

    ``n_model_points``: points sampled on each object model (area-weighted on a mesh, a subset of a
    point cloud) and carried by the estimated pose for E_obj, count; ``n_reference_points``: points
    sampled on the true model for its KD-tree (the model points are added, so the truth scores 0;
    denser than the model points, so the distance approaches the distance to the surface), count;
    ``seed``: seed of both samplings; ``max_frames``: the per-frame
    Chamfer measures (E_obj, E_body) evaluate at most this many frames per measure, evenly strided
    (count); ``frame_stride``: an explicit stride in body frames instead (None: from
    ``max_frames``); ``use_gt_points``: score E_obj against ``gt/points`` clouds when the capture
    has them; ``gt_points_radius_m``: cloud points within this distance (m) of the true object
    count as the object's; ``time_tolerance_s``: largest allowed difference (s) between the
    result's and the capture's body clock.
    """

    n_model_points: int = 500
    n_reference_points: int = 10000
    seed: int = 0
    max_frames: int = 2000
    frame_stride: int | None = None
    use_gt_points: bool = True
    gt_points_radius_m: float = 0.05
    time_tolerance_s: float = 1e-6

    def __post_init__(self):
        if self.n_model_points < 1:
            raise ConfigError(f"metrics.n_model_points must be >= 1, got {self.n_model_points}")
        if self.n_reference_points < 1:
            raise ConfigError(f"metrics.n_reference_points must be >= 1, got {self.n_reference_points}")
        if self.max_frames < 1:
            raise ConfigError(f"metrics.max_frames must be >= 1, got {self.max_frames}")
        if self.frame_stride is not None and self.frame_stride < 1:
            raise ConfigError(f"metrics.frame_stride must be >= 1 or None, got {self.frame_stride}")
        if not self.gt_points_radius_m > 0:
            raise ConfigError(f"metrics.gt_points_radius_m must be > 0 m, got {self.gt_points_radius_m}")
        if not self.time_tolerance_s >= 0:
            raise ConfigError(f"metrics.time_tolerance_s must be >= 0 s, got {self.time_tolerance_s}")

"""Typed solver statistics: what a solve did, beside what it estimated (:class:`SolveStats`).

Every solver returns one :class:`SolveStats` in :attr:`~hops_graph.result.SolveResult.stats`. The
fields are the measures more than one solver reports; :attr:`SolveStats.extra` holds the rest,
one documented key list per solver (below). ``stats.json`` holds :meth:`SolveStats.to_dict` under
``"stats"`` (docs/format.md), and :meth:`SolveStats.from_dict` reads it back, from folders written
before these types too. The stage times stay on the result (``SolveResult.stage_times``, seconds
per stage), where ``stats.json`` writes them (``stage_times_s``).

For scripts written against the dicts of earlier versions, a :class:`SolveStats` is also a
read-only mapping of the same keys (``res.stats["iterations"]``, ``res.stats.get("lag_s")``);
in-tree code reads the attributes.

``extra`` keys per solver:

- ``hops``, ``hps``, ``hps-vol``: ``head_control_points`` (camera positions the head path was bent
  to), ``relocation_offsets_m`` (hops: one hand relocation distance per interaction, m),
  ``ftr_calls``, ``ftr_capped`` (F_tr solves, those stopped at their iteration cap),
  ``ftr_capped_last_step_m`` (the largest last step of a capped solve, m; only when one was).
- ``graph``: ``keyframes``, ``variables``, ``camera_factors``, ``stages`` (one dict per kernel stage:
  kernel, iterations, error_before, error_after, converged, time_s), ``camera_inlier_share``
  (share of camera factors within the kernel width, or None), ``hand_offset_max_m``;
  ``offset_reattachments`` only when ``camera.offset_model`` is ``reattach`` (one dict per
  re-attachment: stage, attached_s, reattached_s, after_s, iterations, error_before, error_after,
  time_s; ``stages`` then records each stage's last solve and ``iterations`` counts every solve).
- ``graph-window``: ``keyframes``, ``variables``, ``camera_factors``, ``lag_s``, ``update_s``,
  ``realtime_factor``, ``updates``, ``update_ms_mean``, ``update_ms_max``, ``window_factors_end``,
  ``warmup_s``, ``warmup_sigmas``, ``hand_offset_max_m``.

A key that stats.json holds as null (a value that was not finite) is kept in ``extra`` under its
name, so that a folder reads back and writes out the same JSON.
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

__all__ = ["Calibration", "RegistrationInfo", "SolveStats"]


def _num(x) -> float | None:
    return None if x is None else float(x)


def _is_number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


@dataclass(frozen=True)
class RegistrationInfo:
    """What the registration step estimated (``estimated``: names among ``T_world_imu``,
    ``T_head_camera``, ``camera_time_offset``) and, for the reference solvers, the camera time
    offset it found (s; None when the solver does not report it). ``motion``: with
    ``registration.method = "motion"`` only (else None, and not written), what the motion-based
    calibration found and could not tell (a plain dict,
    :meth:`hops_graph.reference.motion_registration.MotionCalibration.to_stats`): ``method``, the
    offset's ``confident``/``used``/``sharpness``/``reason``, and per direction of the head frame
    whether X^IC is ``observable`` there (``describe`` one line)."""

    estimated: tuple[str, ...] = ()
    camera_time_offset_s: float | None = None
    motion: dict | None = None

    @classmethod
    def of(cls, reg, with_offset: bool = False) -> RegistrationInfo:
        """The record of a :class:`~hops_graph.reference.registration.RegistrationResult` ``reg``
        (its offset only ``with_offset``; its ``motion`` record when it has one)."""
        m = getattr(reg, "motion", None)
        return cls(tuple(reg.estimated), float(reg.camera_time_offset_s) if with_offset else None,
                   None if m is None else m.to_stats())

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"estimated": list(self.estimated)}
        if self.camera_time_offset_s is not None:
            d["camera_time_offset_s"] = self.camera_time_offset_s
        if self.motion is not None:
            d["motion"] = dict(self.motion)
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> RegistrationInfo:
        """Raises ValueError unless ``d`` is what :meth:`to_dict` writes."""
        est, off, mot = d.get("estimated", ()), d.get("camera_time_offset_s"), d.get("motion")
        if ("estimated" not in d or set(d) - {"estimated", "camera_time_offset_s", "motion"}
                or not isinstance(est, (list, tuple)) or not all(isinstance(x, str) for x in est)
                or ("camera_time_offset_s" in d and not _is_number(off))
                or ("motion" in d and not isinstance(mot, Mapping))):
            raise ValueError("not a registration record")
        return cls(tuple(est), _num(off), None if mot is None else dict(mot))

    def format(self) -> str:
        s = "registration estimated " + (", ".join(self.estimated) or "nothing")
        if self.camera_time_offset_s is not None:
            s += f" (camera time offset {self.camera_time_offset_s:.3f} s)"
        if self.motion is not None:
            s += _format_motion(self.motion)
        return s


def _format_motion(m: Mapping) -> str:
    """The motion record's line parts: the offset's confidence and X^IC's observability."""
    s = "; method motion"
    off = m.get("camera_time_offset")
    if isinstance(off, Mapping):
        s += (f": offset from the motion {'used' if off.get('used') else 'NOT used (' + str(off.get('reason')) + ')'}"
              f", sharpness {off.get('sharpness')}")
    he = m.get("T_head_camera")
    if isinstance(he, Mapping):
        s += f"; X^IC {he.get('describe') or he.get('reason')}"
    return s


@dataclass(frozen=True, eq=False)
class Calibration:
    """The calibration the graph solvers refined, with its change from the registration.

    ``camera_time_offset_s`` the refined camera time offset (s) and
    ``camera_time_offset_registration_s`` the registration's; ``T_head_camera`` and
    ``T_world_imu`` the refined transforms (4,4); ``head_camera_change_m`` / ``_deg`` and
    ``world_imu_change_m`` how far they moved from the registration (m, degrees).
    """

    camera_time_offset_s: float | None
    camera_time_offset_registration_s: float | None
    T_head_camera: np.ndarray | None
    T_world_imu: np.ndarray | None
    head_camera_change_m: float | None
    head_camera_change_deg: float | None
    world_imu_change_m: float | None

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        for k in ("T_head_camera", "T_world_imu"):
            if d[k] is not None:
                d[k] = np.asarray(d[k]).tolist()
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> Calibration:
        """Raises ValueError unless ``d`` is what :meth:`to_dict` writes."""
        names = [f.name for f in fields(cls)]
        if set(d) != set(names) or not all(d[k] is None or _is_number(d[k]) for k in names if not k.startswith("T_")):
            raise ValueError("not a calibration record")
        T = {k: (None if d[k] is None else np.asarray(d[k])) for k in ("T_head_camera", "T_world_imu")}
        if any(v is not None and (v.shape != (4, 4) or v.dtype.kind not in "fiu") for v in T.values()):
            raise ValueError("not a calibration record")
        T = {k: (None if v is None else v.astype(np.float64)) for k, v in T.items()}
        return cls(_num(d.get("camera_time_offset_s")), _num(d.get("camera_time_offset_registration_s")),
                   T["T_head_camera"], T["T_world_imu"], _num(d.get("head_camera_change_m")),
                   _num(d.get("head_camera_change_deg")), _num(d.get("world_imu_change_m")))

    def format(self) -> str:
        def g(x, unit):
            return "-" if x is None else f"{x:.3f} {unit}"

        return (f"calibration: time offset {g(self.camera_time_offset_s, 's')} (registration "
                f"{g(self.camera_time_offset_registration_s, 's')}), head-camera moved "
                f"{g(self.head_camera_change_m, 'm')} / {g(self.head_camera_change_deg, 'deg')}, "
                f"world-IMU moved {g(self.world_imu_change_m, 'm')}")


# stats.json keys of the typed fields, in the order to_dict writes them
_FIELDS = ("variant", "registration", "iterations", "error_before", "error_after", "calibration",
           "wall_time_s")


@dataclass(frozen=True)
class SolveStats(Mapping):
    """Statistics of one solve (see the module docstring for ``extra``'s keys per solver).

    ``variant`` the reference pipeline's variant (hops, hps, hps-vol; None for the graph
    solvers); ``registration`` what the registration estimated; ``iterations`` the graph
    solvers' LM iterations (summed over kernel stages or window updates); ``error_before`` /
    ``error_after`` the graph solvers' error per factor family (0.5 sum of squared whitened
    residuals) before and after the solve; ``calibration`` the refined calibration (graph
    solvers); ``wall_time_s`` the solve's wall time (s, set by :func:`hops_graph.pipeline.solve`).
    """

    variant: str | None = None
    registration: RegistrationInfo | None = None
    iterations: int | None = None
    error_before: dict[str, float] | None = None
    error_after: dict[str, float] | None = None
    calibration: Calibration | None = None
    wall_time_s: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        clash = set(self.extra) & {k for k in _FIELDS if getattr(self, k) is not None}
        if clash:
            raise ValueError(f"SolveStats: {sorted(clash)} given both as a field and in extra")

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict:
        """The ``stats`` object of ``stats.json``: the set fields, then ``extra``."""
        d: dict[str, Any] = {}
        for k in _FIELDS:
            v = getattr(self, k)
            if v is None:
                continue
            d[k] = v.to_dict() if hasattr(v, "to_dict") else (dict(v) if isinstance(v, dict) else v)
        d.update(self.extra)
        return d

    @classmethod
    def from_dict(cls, d: Mapping | None) -> SolveStats:
        """Read the ``stats`` object of a ``stats.json`` (or a solver's dict). A key that is not a
        field, or a field's key holding null or a value of another type (a hand-edited file),
        goes to ``extra`` as it is, so that the folder writes back the same JSON."""
        d = dict(d or {})
        kw: dict[str, Any] = {}
        for k in _FIELDS:
            v = _typed_field(k, d.get(k))
            if v is not None:
                kw[k] = v
                del d[k]
        return cls(**kw, extra=d)

    def with_wall_time(self, wall_time_s: float) -> SolveStats:
        """A copy with ``wall_time_s`` set, unless the solver set it already."""
        return self if self.wall_time_s is not None else replace(self, wall_time_s=float(wall_time_s))

    # ------------------------------------------------------------------ text
    def format(self) -> str:
        """One line per part that is set: registration, iterations, calibration, family errors."""
        lines = []
        if self.registration is not None:
            lines.append(self.registration.format())
        if self.iterations is not None:
            lines.append(f"iterations: {self.iterations}")
        if self.calibration is not None:
            lines.append(self.calibration.format())
        if self.error_before is not None and self.error_after is not None:
            fam = " ".join(f"{k}={self.error_before[k]:.3g}->{self.error_after.get(k, float('nan')):.3g}"
                           for k in self.error_before)
            lines.append(f"error per family (before->after): {fam}")
        return "\n".join(lines)

    __str__ = format

    # ------------------------------------------------------------------ read-only mapping view
    def __getitem__(self, key: str):
        return self.to_dict()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_dict())

    def __len__(self) -> int:
        return len(self.to_dict())

    def __eq__(self, other) -> bool:
        if isinstance(other, (SolveStats, Mapping)):
            return _plain(self.to_dict()) == _plain(dict(other.to_dict() if isinstance(other, SolveStats) else other))
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]


def _typed_field(key: str, v):
    """``v`` as the type of field ``key``, or None when it is not of that type."""
    if v is None:
        return None
    number = isinstance(v, (int, float)) and not isinstance(v, bool)
    try:
        if key == "registration":
            return v if isinstance(v, RegistrationInfo) else RegistrationInfo.from_dict(v)
        if key == "calibration":
            return v if isinstance(v, Calibration) else Calibration.from_dict(v)
    except (TypeError, ValueError, AttributeError, OverflowError):
        return None
    if key in ("error_before", "error_after"):
        return dict(v) if isinstance(v, dict) else None
    if key == "iterations":
        return int(v) if isinstance(v, (int, np.integer)) and not isinstance(v, bool) else None
    if key == "wall_time_s":
        return float(v) if number else None
    return v if isinstance(v, str) else None  # variant


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    return x

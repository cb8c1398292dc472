"""Typed measures of one result: :class:`Metrics`, built from the dict the evaluator returns.

:func:`hops_graph.evaluation.metrics.evaluate` returns a JSON-ready dict (``overall``,
``objects``, ``interactions``, ``runtime``, ``info``, ``reasons``, ``config``); :class:`Metrics`
wraps it: the overall measures are attributes (``m.head_ate_m``, ``m.e_obj_cm``, ... None when
not available, ``m.reasons`` says why), the per-object measures ``m.objects[name]``, one entry
per contact interval ``m.interactions``. :meth:`Metrics.to_dict` gives back exactly the dict it
was built from (``metrics.json``); :meth:`Metrics.format` is the one line the CLI prints.

For scripts written against the dicts of earlier versions a :class:`Metrics` is also a
read-only mapping of the same keys (``res.metrics["overall"]["e_obj_cm"]``); in-tree code reads
the attributes.
"""
from __future__ import annotations

import copy
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Metrics", "OVERALL_MEASURES", "SUMMARY_MEASURES"]

#: The overall measures the evaluator reports (docs/metrics.md), in its order.
OVERALL_MEASURES = ("head_ate_m", "root_ate_m", "mpjpe_cm", "e_body_cm", "e_obj_cm", "e_obj_contact_cm",
                    "obj_end_pos_cm", "obj_end_rot_deg", "contact_gap_cm", "contact_gap_max_cm",
                    "constraint_violation_mm", "constraint_violation_max_mm", "constraint_violation_deg",
                    "constraint_violation_max_deg", "jitter", "jitter_gt", "jitter_ratio")

#: The measures of the one-line summary (:meth:`Metrics.format`), in its order.
SUMMARY_MEASURES = ("head_ate_m", "root_ate_m", "mpjpe_cm", "e_obj_cm", "contact_gap_cm", "obj_end_pos_cm",
                    "obj_end_rot_deg", "constraint_violation_mm")

# the evaluator's top-level keys, in the order of metrics.json
_PARTS = ("overall", "objects", "interactions", "runtime", "info", "reasons", "config")


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass(frozen=True, eq=False)
class Metrics(Mapping):
    """The measures of one result against a capture's ground truth.

    ``overall`` {measure: value or None} (:data:`OVERALL_MEASURES`), ``objects`` {object name:
    {measure: value or None}}, ``interactions`` one dict per contact interval (object, hands,
    start, end s, end_frame, obj_end_pos_cm, obj_end_rot_deg, contact_gap_cm), ``runtime``
    {stages, runtime_s, fps}, ``info`` (which joints, references and frames were used),
    ``reasons`` {dotted path of a null: why}, ``config`` the evaluator's settings. A part the
    source dict lacks is None; a top-level key the evaluator does not write goes to ``extra``.
    The parts are the evaluator's plain dicts: read them, do not change them.
    """

    overall: dict[str, Any] | None = None
    objects: dict[str, dict[str, Any]] | None = None
    interactions: list[dict[str, Any]] | None = None
    runtime: dict[str, Any] | None = None
    info: dict[str, Any] | None = None
    reasons: dict[str, str] | None = None
    config: dict[str, Any] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, d: Mapping) -> Metrics:
        """Wrap the evaluator's dict (or a ``metrics.json``); the parts are deep-copied."""
        if isinstance(d, Metrics):
            return d
        d = copy.deepcopy(dict(d))
        return cls(**{k: d.pop(k) for k in _PARTS if k in d}, extra=d)

    def to_dict(self) -> dict:
        """The evaluator's dict as it was (``metrics.json``): the parts that are set, then ``extra``."""
        out = {k: getattr(self, k) for k in _PARTS if getattr(self, k) is not None}
        out.update(self.extra)
        return copy.deepcopy(out)

    # ------------------------------------------------------------------ the overall measures
    def measure(self, name: str) -> float | None:
        """The overall measure ``name`` (None when it is not available or not reported)."""
        return (self.overall or {}).get(name)

    @property
    def head_ate_m(self) -> float | None:
        return self.measure("head_ate_m")

    @property
    def root_ate_m(self) -> float | None:
        return self.measure("root_ate_m")

    @property
    def mpjpe_cm(self) -> float | None:
        return self.measure("mpjpe_cm")

    @property
    def e_body_cm(self) -> float | None:
        return self.measure("e_body_cm")

    @property
    def e_obj_cm(self) -> float | None:
        return self.measure("e_obj_cm")

    @property
    def e_obj_contact_cm(self) -> float | None:
        return self.measure("e_obj_contact_cm")

    @property
    def obj_end_pos_cm(self) -> float | None:
        return self.measure("obj_end_pos_cm")

    @property
    def obj_end_rot_deg(self) -> float | None:
        return self.measure("obj_end_rot_deg")

    @property
    def contact_gap_cm(self) -> float | None:
        return self.measure("contact_gap_cm")

    @property
    def constraint_violation_mm(self) -> float | None:
        return self.measure("constraint_violation_mm")

    @property
    def jitter_ratio(self) -> float | None:
        return self.measure("jitter_ratio")

    @property
    def runtime_s(self) -> float | None:
        return (self.runtime or {}).get("runtime_s")

    def reason(self, path: str) -> str | None:
        """Why the value at the dotted ``path`` (``overall.e_obj_cm``) is null, if it is."""
        return (self.reasons or {}).get(path)

    # ------------------------------------------------------------------ text
    def format(self, measures: tuple[str, ...] = SUMMARY_MEASURES) -> str:
        """``metrics: head_ate_m=0.123 ...``: the available ``measures`` with 3 decimals."""
        parts = [f"{k}={self.measure(k):.3f}" for k in measures if _number(self.measure(k))]
        return "metrics: " + " ".join(parts)

    def __str__(self) -> str:
        return self.format()

    def row(self, measures: tuple[str, ...], width: int = 15) -> str:
        """The ``measures`` as right-aligned columns of ``width`` (3 decimals, ``-`` when missing)."""
        return " ".join(f"{self.measure(k):{width}.3f}" if _number(self.measure(k)) else f"{'-':>{width}s}"
                        for k in measures)

    # ------------------------------------------------------------------ read-only mapping view
    def __getitem__(self, key: str):
        if key in _PARTS and getattr(self, key) is not None:
            return getattr(self, key)
        return self.extra[key]

    def __iter__(self) -> Iterator[str]:
        return iter([*(k for k in _PARTS if getattr(self, k) is not None), *self.extra])

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __eq__(self, other) -> bool:
        if isinstance(other, Metrics):
            return self.to_dict() == other.to_dict()
        if isinstance(other, Mapping):
            return self.to_dict() == dict(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]


def as_metrics(m: Metrics | Mapping | None) -> Metrics | None:
    """``m`` as :class:`Metrics` (a plain evaluator dict is wrapped; None stays None)."""
    return None if m is None else Metrics.from_dict(m)


def metrics_dict(m: Metrics | Mapping | None) -> dict | None:
    """``m`` as the plain dict of ``metrics.json`` (None stays None)."""
    return None if m is None else (m.to_dict() if isinstance(m, Metrics) else dict(m))

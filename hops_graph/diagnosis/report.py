"""The diagnosis as data (:class:`Diagnosis`), as ``diagnosis.json`` and as one screen of text."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .calibration import CalibrationDiagnosis
from .nees import NeesSummary
from .residuals import FamilyResiduals, GroupStats, axis_groups, group_stats, weight_quantiles
from .verdict import MIN_DOF, TOO_LARGE, TOO_SMALL, Verdict, flagged, judge

SCHEMA = "hops-graph-diagnosis"
SCHEMA_VERSION = 1


@dataclass
class FamilyDiagnosis:
    """One factor family: its statistics as a whole and per axis group, the robust weights'
    quantiles and the verdicts (per rotation/translation group for 6-D pose families)."""

    family: str
    robust: bool
    whole: GroupStats
    axes: dict[str, GroupStats]
    weights: dict[str, float]
    verdicts: list[Verdict]


@dataclass
class Diagnosis:
    result: str
    capture: str
    reproduced: bool
    reproduction_max_m: float
    families: list[FamilyDiagnosis]
    calibration: CalibrationDiagnosis
    nees: list[NeesSummary]
    flagged: list[str] = field(default_factory=list)
    too_small: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        d = _clean(dataclasses.asdict(self))
        d = {"format": SCHEMA, "version": SCHEMA_VERSION, **d}
        d["thresholds"] = {"too_small_ratio": TOO_SMALL, "too_large_ratio": TOO_LARGE, "min_dof": MIN_DOF}
        return d


def _clean(x):
    """JSON-safe: numpy to Python, non-finite floats to None, tuples to lists."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    return x


def family_diagnosis(fr: FamilyResiduals) -> FamilyDiagnosis:
    """Statistics and verdicts of one family."""
    whole = group_stats(fr)
    groups = axis_groups(fr)
    axes = {name: group_stats(fr, ax) for name, ax in groups.items()}
    if "rotation" in axes:
        verdicts = [judge(fr.family, g, axes[g], fr.robust) for g in ("rotation", "translation")]
    else:
        verdicts = [judge(fr.family, "whole", whole, fr.robust)]
    return FamilyDiagnosis(fr.family, fr.robust, whole, axes, weight_quantiles(fr), verdicts)


def families_diagnosis(fams: dict[str, FamilyResiduals]) -> tuple[list[FamilyDiagnosis], list[str], list[str]]:
    """Every family's diagnosis; the flagged families (either way) and those whose noise is too
    small (overconfident)."""
    out = [family_diagnosis(fr) for fr in fams.values()]
    vs = [v for f in out for v in f.verdicts]
    return out, flagged(vs), flagged(vs, ("noise_too_small",))


def summary_text(d: Diagnosis) -> str:
    """One screen: a table of the families, the verdicts that are not ``fits``, the calibration,
    the NEES."""
    lines = [f"diagnosis of {d.result} (capture {d.capture})"]
    if not d.reproduced:
        lines.append(f"WARNING: the re-solve differs from the saved trajectory by up to {d.reproduction_max_m:.3g} m")
    lines.append(f"{'family':<22}{'n':>6} {'chi2/dof':>9} {'w.chi2/dof':>10} {'var.f.':>8} {'scale':>8} "
                 f"{'>3sig':>6} {'w.median':>8}")
    for f in d.families:
        rows = [(f.family, f.whole)] + [(f"  {g}", f.axes[g]) for g in ("rotation", "translation") if g in f.axes]
        for name, st in rows:
            lines.append(f"{name:<22}{st.count:>6} {st.chi2_per_dof:>9.3g} {st.weighted_chi2_per_dof:>10.3g} "
                         f"{st.variance_factor:>8.3g} {st.robust_scale:>8.3g} {100 * st.beyond_3sigma:>5.2g}% "
                         f"{f.weights['q50']:>8.3g}")
    lines.append("verdicts:")
    notes = [v.text for f in d.families for v in f.verdicts if v.status != "fits"]
    lines += [f"  {t}" for t in notes] or ["  every family fits its configured noise"]
    lines.append("calibration:")
    lines += [f"  {t}" for t in d.calibration.text]
    for n in d.nees:
        way = "too small" if n.covariance_scale > 1 else "too large"
        lines.append(f"NEES {n.what}: mean {n.mean_nees:.3g} (6 if honest: covariances {way} by "
                     f"x{n.covariance_scale:.3g}), {100 * n.share_in_band:.0f} % of {n.samples} keyframes "
                     f"in the 95 % band [{n.band[0]:.3g}, {n.band[1]:.3g}]")
    lines.append(f"flagged: {', '.join(d.flagged) or 'none'}; noise too small (overconfident): "
                 f"{', '.join(d.too_small) or 'none'}")
    return "\n".join(lines)

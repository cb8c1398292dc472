"""Verdicts on the noise models: does each family's residual scale match its configured sigma?

The statistic is the ratio ``s`` of the residuals to their sigma: the robust scale (1.4826 x the
median absolute whitened component, :mod:`hops_graph.diagnosis.residuals`) for a family with a
robust kernel (camera, anchor: outliers would inflate anything else), the square root of the
variance factor (weighted sum of squares over the redundancy, :mod:`hops_graph.diagnosis.redundancy`)
for the others. Under a noise model that fits, ``s`` is about 1.

Thresholds (documented in docs/diagnose.md):

- ``s > TOO_SMALL`` (1.5): the residuals are larger than the sigma: the configured noise is too
  small (or a calibration the family depends on is wrong);
- ``s < TOO_LARGE`` (0.5): the residuals are smaller than the sigma: the configured noise is too
  large, checked only for measurement families (a prior or a constraint that holds is meant to
  have small residuals);
- fewer than ``MIN_DOF`` (30) residual components, or (for the redundancy-corrected ratio) a
  redundancy below ``MIN_REDUNDANCY_SHARE`` (10 %) of them or below ``MIN_DOF``: the solution
  absorbs nearly all of the family's residuals, too few remain to tell.

Six-dimensional pose families are judged per group (rotation and translation apart), the others
as a whole.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .residuals import GroupStats

TOO_SMALL = 1.5
TOO_LARGE = 0.5
MIN_DOF = 30
MIN_REDUNDANCY_SHARE = 0.1

#: Families whose residuals measure a sensor's noise: flagged both ways.
MEASUREMENT_FAMILIES = frozenset({"camera", "anchor", "imu", "link", "contact", "curvature"})
#: Priors, regularizers and physical constraints: flagged only when their residuals are too large.
PRIOR_FAMILIES = frozenset({"calibration", "gauge", "hand", "world", "object_step", "floor", "hinge"})

_CAUSES = {
    "camera": " or X^IC (or the time offset) is wrong",
    "anchor": " or the object's localizations are biased",
    "link": " or the IMU's head-root geometry is off",
    "imu": " or the IMU drifts more than configured",
    "contact": " or the contact labels are wrong",
}


@dataclass
class Verdict:
    """One judged group: ``name`` (``camera.translation``, ``imu.rotation``, ``contact``), its
    ``ratio`` (residual scale / sigma), ``status`` (``fits``, ``noise_too_small``,
    ``noise_too_large``, ``too_few``) and ``text`` (one sentence)."""

    name: str
    family: str
    ratio: float
    status: str
    text: str


def _sigma_words(group: str, sigma: float) -> str:
    if not np.isfinite(sigma):
        return "its sigma"
    if group.startswith("rot"):
        return f"its sigma of {np.degrees(sigma):.3g} deg"
    if group.startswith("trans") or group.startswith("pos") or sigma < 10:
        return f"its sigma of {sigma * 100:.3g} cm" if group != "whole" or sigma < 1 else f"its sigma of {sigma:.3g}"
    return f"its sigma of {sigma:.3g}"


def ratio_of(st: GroupStats, robust: bool) -> float:
    """The judged ratio: the robust scale for a robust family, else the square root of the
    variance factor (redundancy-corrected; the plain chi-square per dof when unknown)."""
    if robust:
        return st.robust_scale
    vf = st.variance_factor if np.isfinite(st.variance_factor) else st.chi2_per_dof
    return float(np.sqrt(max(vf, 0.0)))


def judge(family: str, group: str, st: GroupStats, robust: bool) -> Verdict:
    """The verdict on one family (``group="whole"``) or one of its axis groups."""
    name = family if group == "whole" else f"{family}.{group}"
    label = name.replace(".", " ")
    ratio = ratio_of(st, robust)
    sig = _sigma_words(group, st.median_sigma)
    if st.dof < MIN_DOF or not np.isfinite(ratio):
        return Verdict(name, family, ratio, "too_few", f"{label}: {st.dof} residual components, too few to tell")
    if not robust and np.isfinite(st.redundancy) and st.redundancy < max(MIN_DOF, MIN_REDUNDANCY_SHARE * st.dof):
        return Verdict(name, family, ratio, "too_few", f"{label}: the solution absorbs nearly all of its "
                       f"residuals (redundancy {st.redundancy:.3g} of {st.dof}), too few remain to tell")
    if ratio > TOO_SMALL:
        cause = _CAUSES.get(family, "")
        return Verdict(name, family, ratio, "noise_too_small",
                       f"{label} residuals are {ratio:.2g}x larger than {sig}: the configured noise is too "
                       f"small{cause}")
    if ratio < TOO_LARGE and family not in PRIOR_FAMILIES:
        return Verdict(name, family, ratio, "noise_too_large",
                       f"{label} residuals are {ratio:.2g}x {sig}: the noise is configured too large")
    return Verdict(name, family, ratio, "fits", f"{label} fits ({ratio:.2g}x {sig})")


def flagged(verdicts: list[Verdict], status: tuple[str, ...] = ("noise_too_small", "noise_too_large")) -> list[str]:
    """The families with at least one verdict of ``status`` (default: either flag)."""
    return sorted({v.family for v in verdicts if v.status in status})

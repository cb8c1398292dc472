"""Redundancy of each factor family: how many of its residual degrees of freedom the solution
did not absorb.

At a least-squares solution, residuals are smaller than the noise that made them: a factor whose
measurement alone determines a variable (an IMU step between two keyframes that nothing else
constrains) has a residual near zero whatever its noise. The expected weighted sum of squares of a
family is its redundancy ``r_f = sum_i (weight_i dim_i) - sum_i h_i`` with ``h_i`` the leverage
of factor ``i``, ``tr(A_i Sigma_i A_i^T)``: ``A_i`` its whitened, robustly reweighted Jacobian at
the solution and ``Sigma_i`` the joint marginal covariance of its variables (Foerstner's variance
component estimation). The family's variance factor ``sum_i weight_i |w_i|^2 / r_f`` is then
about 1 when its noise model fits, whatever the graph's shape.

The joint marginals come from GTSAM's :class:`gtsam.Marginals` on the final graph (one
factorization; one query per factor: about 3 ms per factor here).
"""
from __future__ import annotations

import logging

import numpy as np

log = logging.getLogger(__name__)


def factor_leverages(factor, values, marginals) -> np.ndarray:
    """The diagonal of ``A Sigma A^T`` of one GTSAM factor at ``values`` (one value per residual
    component; its sum is the factor's leverage)."""
    import gtsam

    keys = [int(k) for k in factor.keys()]
    A, _ = factor.linearize(values).jacobian()
    A = np.asarray(A)
    if len(keys) == 1:
        S = marginals.marginalCovariance(keys[0])
    else:
        jm = marginals.jointMarginalCovariance(gtsam.KeyVector(keys))
        S = np.block([[jm.at(a, b) for b in keys] for a in keys])
    return np.einsum("ij,jk,ik->i", A, S, A)

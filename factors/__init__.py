"""The GTSAM factor library of hops-graph: one module per factor family.

Each module holds a pure residual with its analytic Jacobians and a ``make_*`` builder that
returns a ``gtsam.CustomFactor`` (or a stock C++ factor where the residual allows). The families
(IMU relative motion, camera prior, tape curvature, contact, hinge, floor, static, object anchor)
arrive with the factor-graph solver; GTSAM keys come from :mod:`factors.keys`.
"""

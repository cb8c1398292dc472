"""Factor families of the factor-graph solver (``hops_graph.graph.batch``), one module per family.

- :mod:`factors.imu`: IMU relative motion between root keyframes (noise grows with the step),
  and the tie of the root to the X^WZ variable;
- :mod:`factors.link`: root-head link from the IMU's forward kinematics;
- :mod:`factors.camera`: camera prior on the head composed with X^IC and the time offset;
- :mod:`factors.curvature`: tape-like curvature preservation of the XY path;
- :mod:`factors.contact`: hand at a point fixed in the object frame during a contact;
- :mod:`factors.hinge`, :mod:`factors.floor`: the object's physical constraints;
- :mod:`factors.objects`: anchors from the object's localizations, static rest spans;
- :mod:`factors.hand`: bounded, smooth hand offsets (the arm correction);
- :mod:`factors.priors`: calibration and gauge priors, control points of the path graph.

Custom factors are pure residual functions of one signature,
``(r, J) = *_residual(*variables, *parameters, jac=...)`` (analytic Jacobians in GTSAM's local
coordinates, see :mod:`factors._lie`; None for J when ``jac`` is false), wrapped as
``gtsam.CustomFactor``; where GTSAM has the
residual in C++ (between and prior factors) the family builds that factor instead.
"""

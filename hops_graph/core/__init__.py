"""The core layer: the data model and what every other layer builds on.

``geometry`` (rotations, poses, interpolation), ``kinematics`` (forward kinematics), ``skeleton``
(the built-in SMPL-24 tree), ``arm_ik`` (two-bone arm IK), ``capture`` (the capture format: data
model, reader with its validation, writer), ``summary`` (a capture's one-screen summary) and
``safe_io`` (bounded npz and JSON readers). Nothing here imports a solver.
"""

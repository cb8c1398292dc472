"""Calibration from the motion every capture has (issue 12), shared by every solver.

- :mod:`.time_offset`: the camera-IMU time offset from the angular speed and the vertical velocity
  of camera and head, signals that do not depend on X^IC or X^WZ, with the peak's sharpness as its
  confidence;
- :mod:`.hand_eye`: X^IC by hand-eye calibration (``X A = B X``, OpenCV) on relative motions,
  RANSAC over motion pairs, and which of its components the motion makes observable.

A layer between ``core/`` (which it uses) and the solvers (which use it); it imports no solver.
"""

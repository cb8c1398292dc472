"""Calibration from the motion every capture has (issue 12), shared by every solver.

- :mod:`.rotation_offset`: the camera-IMU time offset by aligning the camera's relative rotations
  with the IMU head's (the mounting rotation solved with it; X^WZ cancels), below a frame, with a
  jackknife sigma as its confidence;
- :mod:`.time_offset`: the offset from the angular speed and the vertical velocity of camera and
  head, signals that do not depend on X^IC or X^WZ, with the peak's sharpness as its confidence
  (recorded beside the alignment as a cross-check);
- :mod:`.hand_eye`: X^IC by hand-eye calibration (``X A = B X``, OpenCV) on relative motions and
  the shared vertical, RANSAC over motion pairs, and which of its components the data determines.

A layer between ``core/`` (which it uses) and the solvers (which use it); it imports no solver.
"""

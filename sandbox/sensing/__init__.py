"""Pose sensing.

The sensor protocol and the true pose (:mod:`sandbox.sensing.pose`), and the overhead
camera with its OpenCV pose estimator (:mod:`sandbox.sensing.vision`).
"""

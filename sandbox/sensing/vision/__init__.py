"""The overhead-camera pose sensor: rendering, detection, calibration, filtering (section V).

- ``spec``: :class:`CameraSpec` (``[sensor.camera]``, the presets) and ``EkfSpec``.
- ``camera``: OpenCV's camera model built from a spec.
- ``shapes``, ``floor``, ``scene``, ``render``: headless synthetic frames (numpy + OpenCV).
- ``effects``: the webcam's noise, gain and JPEG, made where a frame is read.
- ``occluders``: patches, cables, a hand, tape on the plate.
- ``detect``, ``plate_check``: the plate's centroid and heading, and how far to trust them.
- ``boards``, ``calibration``: checkerboard calibration and its JSON file.
- ``estimator``: the pose EKF (wheel odometry through the ICR model, camera updates).
- ``sensor``: :class:`VisionSensor`, a ``sandbox.sensing.pose.PoseSensor``.
- ``frames``: the frames a sensor saw, written for ``skidsteer frames``.

Importing this package imports nothing else (the submodules load OpenCV); it never
imports pygame.
"""

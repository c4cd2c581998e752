"""The overhead-camera pose sensor: rendering, detection, calibration (paper section V).

- ``spec``: :class:`CameraSpec`, the level's ``[sensor.camera]`` table (no OpenCV).
- ``camera``: OpenCV's camera model built from a spec.
- ``render``: headless synthetic frames (numpy + OpenCV, no window).
- ``detect``: the plate's centroid and heading, mapped to arena metres.
- ``calibration``: checkerboard calibration and its JSON file.
- ``sensor``: :class:`VisionSensor`, a ``sandbox.sensing.pose.PoseSensor``.

Importing this package imports nothing else (the submodules load OpenCV); it never
imports pygame.
"""

"""``skidsteer calibrate`` and ``skidsteer frames``: the overhead camera's commands."""

from __future__ import annotations

import argparse
from pathlib import Path

from sandbox.cli.options import (
    level_or_default,
    parse_params,
)
from sandbox.outputs.paths import check_out_dir, check_out_file
from sandbox.world.shipped import resolve_level


def cmd_calibrate(args: argparse.Namespace) -> int:
    """``skidsteer calibrate``."""
    import numpy as np

    from sandbox.sensing.vision.calibration import calibrate

    level = level_or_default(args.level, args.set or [])
    out = check_out_file(Path(args.out))
    camera = level.sensor.camera
    fit = calibrate(camera, np.random.default_rng(args.seed), args.views, arena=level.arena)
    out.parent.mkdir(parents=True, exist_ok=True)
    fit.save(out)
    k = fit.camera_matrix
    print(
        f"calibrated from {fit.n_views} rendered checkerboard views "
        f"({fit.frames_averaged} frames averaged each); reprojection RMS {fit.rms_px:.3f} px, "
        f"corners in {100 * fit.coverage:.0f} % of the image"
    )
    print(f"  {'':>6} {'model':>10} {'recovered':>10}")
    for name, true, found in (
        ("fx", camera.focal_px, k[0][0]),
        ("fy", camera.focal_px, k[1][1]),
        ("cx", camera.principal_x_px or (camera.width_px - 1) / 2, k[0][2]),
        ("cy", camera.principal_y_px or (camera.height_px - 1) / 2, k[1][2]),
        *zip(("k1", "k2", "p1", "p2", "k3"), camera.distortion, fit.dist_coeffs, strict=True),
    ):
        print(f"  {name:>6} {true:>10.5g} {found:>10.5g}")
    print(f'-> {out}  (reference it from a level: [sensor.camera] calibration = "{out}")')
    return 0


def cmd_frames(args: argparse.Namespace) -> int:
    """``skidsteer frames``: the camera's frames as the vision sensor saw them."""
    import numpy as np

    from controllers import make_controller
    from sandbox.outputs.video import FrameFormat
    from sandbox.sensing.vision.frames import FrameSink
    from sandbox.sensing.vision.sensor import VisionSensor
    from sandbox.sim.runner import controller_parameters
    from sandbox.sim.simulation import Simulation
    from sandbox.world.level import load_level

    fmt = FrameFormat(kind=args.format, png_level=args.png_level, jpeg_quality=args.jpeg_quality)
    path = resolve_level(args.level)
    level = load_level(path, args.set or [])
    out = check_out_dir(Path(args.out))
    name = args.controller or level.controller.name
    ctrl = make_controller(name, controller_parameters(level, name, parse_params(args.param or [])))
    sim = Simulation(level, backend=args.backend, seed=args.seed, duration_s=args.duration)
    # The level's own sensor when it is the camera; else a camera watching alongside.
    watcher = (
        None
        if isinstance(sim.sensor, VisionSensor)
        else VisionSensor(level, level.sensor.camera, np.random.default_rng(sim.seed))
    )
    sensor = sim.sensor if isinstance(sim.sensor, VisionSensor) else watcher
    assert sensor is not None
    sink = FrameSink(out, fmt.kind, fmt.imwrite_params())
    sensor.frame_listener = sink
    obs = sim.reset()  # again, now that frames are kept: the same run as `skidsteer run`
    if watcher is not None:
        watcher.reset(sim.state.pose)
        watcher.measure(sim.state, sim.backend.rock_poses())
    ctrl.reset(level.robot, sim.rng.controller)
    try:
        while not sim.done:
            obs = sim.step(ctrl.control(obs))
            if watcher is not None:
                watcher.measure(sim.state, sim.backend.rock_poses())
        sensor.flush()
    finally:
        sink.close()
    cam = level.sensor.camera
    print(
        f"{sink.count} {fmt.kind.upper()} frames ({cam.width_px} x {cam.height_px} px, "
        f"{cam.fps:g} fps, {sink.bytes_written / 1e6:.1f} MB) and frames.csv -> {out}"
    )
    return 0

"""The camera spec and OpenCV's projection model."""

from __future__ import annotations

import math
import subprocess
import sys
from typing import Any

import cv2
import numpy as np
import pytest
from pydantic import ValidationError

from sandbox.sensing.vision.camera import Camera, CameraSpec, mounting_rotation, valid_radius
from sandbox.world.level import Arena


def test_defaults_describe_the_papers_webcam() -> None:
    spec = CameraSpec()
    assert (spec.width_px, spec.height_px) == (640, 480)
    assert spec.fps == 15.0
    assert spec.latency_frames == 1
    assert spec.distortion[0] == pytest.approx(-0.25)
    assert spec.calibration == "auto"
    assert spec.latency_compensation is False
    assert spec.frame_period_s == pytest.approx(1 / 15)


def test_every_field_has_a_description_and_a_default() -> None:
    for name, info in CameraSpec.model_fields.items():
        assert info.description, name
        assert not info.is_required(), name


def test_spec_is_frozen_and_strict() -> None:
    spec = CameraSpec()
    with pytest.raises(ValidationError):
        spec.fps = 30.0  # type: ignore[misc]
    with pytest.raises(ValidationError, match="extra"):
        CameraSpec(frame_rate=15.0)  # type: ignore[call-arg]


@pytest.mark.parametrize(
    "bad",
    [
        {"exposure_s": 0.1},  # longer than a 15 fps frame period
        {"plate_bgr": (120, 130, 140)},  # not saturated: cannot be thresholded
        {"distortion": (-0.6, 0.0, 0.0, 0.0, 0.0)},  # folds back inside the image
        {"roll_deg": 20.0},  # not a small tilt
    ],
)
def test_spec_rejects_impossible_cameras(bad: dict[str, Any]) -> None:
    with pytest.raises(ValidationError):
        CameraSpec(**bad)


def test_the_whole_arena_and_its_walls_are_in_view() -> None:
    arena = Arena()
    for spec in (CameraSpec(), CameraSpec(distortion=(0.0, 0.0, 0.0, 0.0, 0.0))):
        camera = Camera(spec, arena)
        for z in (0.0, spec.plate_height_m, 0.10):
            corners = np.array(
                [
                    [x, y, z]
                    for x in (-0.03, arena.width_m + 0.03)
                    for y in (-0.03, arena.height_m + 0.03)
                ]
            )
            uv = camera.project(corners)
            assert camera.model.visible(corners).all()
            assert (uv[:, 0] > 0).all() and (uv[:, 0] < spec.width_px - 1).all()
            assert (uv[:, 1] > 0).all() and (uv[:, 1] < spec.height_px - 1).all()


def test_projection_matches_cv2_project_points() -> None:
    spec = CameraSpec(roll_deg=2.0, pitch_deg=-3.0, yaw_deg=5.0, principal_x_px=322.0)
    camera = Camera(spec)
    rng = np.random.default_rng(0)
    pts = np.column_stack(
        [rng.uniform(-0.5, 2.9, 200), rng.uniform(-0.5, 3.2, 200), rng.uniform(0.0, 0.3, 200)]
    )
    ours = camera.project(pts)
    model = camera.model
    theirs, _ = cv2.projectPoints(
        pts, model.rvec, model.translation, model.camera_matrix, model.dist_coeffs
    )
    np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-9)


def test_pixels_to_plane_inverts_projection() -> None:
    camera = Camera(CameraSpec())
    rng = np.random.default_rng(1)
    xy = np.column_stack([rng.uniform(0, 2.4, 100), rng.uniform(0, 2.7, 100)])
    for z in (0.0, 0.055):
        uv = camera.project(np.column_stack([xy, np.full(len(xy), z)]))
        back = camera.model.pixels_to_plane(uv, z)
        np.testing.assert_allclose(back, xy, atol=1e-7)


def test_image_v_points_down_world_y_points_up() -> None:
    spec = CameraSpec(roll_deg=0.0, pitch_deg=0.0, yaw_deg=0.0)
    camera = Camera(spec)
    centre, right, up = camera.project(
        np.array([[1.2, 1.35, 0.0], [1.3, 1.35, 0.0], [1.2, 1.45, 0.0]])
    )
    assert centre == pytest.approx([319.5, 239.5])
    assert right[0] > centre[0] and right[1] == pytest.approx(centre[1])
    assert up[1] < centre[1] and up[0] == pytest.approx(centre[0])


def test_mounting_rotation_is_a_rotation() -> None:
    r = mounting_rotation(3.0, -4.0, 7.0)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_nominal_model_knows_the_mounting_position_but_not_the_lens() -> None:
    camera = Camera(CameraSpec())
    nominal = camera.nominal_model
    assert not nominal.dist_coeffs.any()
    np.testing.assert_allclose(nominal.position, camera.model.position)
    np.testing.assert_allclose(nominal.rotation, mounting_rotation(0, 0, 0))


def test_plane_homography_maps_like_the_rays_without_distortion() -> None:
    camera = Camera(CameraSpec(distortion=(0.0, 0.0, 0.0, 0.0, 0.0)))
    h = camera.model.plane_homography(0.055)
    uv = np.array([[10.0, 20.0], [320.0, 240.0], [600.0, 470.0]])
    mapped = (h @ np.column_stack([uv, np.ones(3)]).T).T
    mapped = mapped[:, :2] / mapped[:, 2:]
    np.testing.assert_allclose(mapped, camera.model.pixels_to_plane(uv, 0.055), atol=1e-9)


def test_points_beyond_the_valid_radius_are_not_visible() -> None:
    spec = CameraSpec(distortion=(-0.2, 0.0, 0.0, 0.0, 0.0))
    r_max = valid_radius(spec.distortion)
    assert r_max < 2.0
    camera = Camera(spec)
    far = np.array([[1.2 + 1.1 * r_max * 2.945, 1.35, 0.055]])
    assert not camera.model.visible(far).any()


def test_importing_vision_does_not_import_pygame() -> None:
    code = "import sys; import sandbox.sensing.vision; assert 'pygame' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_pixel_rays_are_the_exact_inverse_of_the_distortion() -> None:
    camera = Camera(CameraSpec())
    rays = camera.pixel_rays.astype(np.float64)
    sample = rays[::37, ::41].reshape(-1, 2)
    pts = np.column_stack([sample, np.ones(len(sample))])
    uv = camera.model.distort(pts[:, 0], pts[:, 1])
    v, u = np.mgrid[0 : camera.height : 37, 0 : camera.width : 41]
    np.testing.assert_allclose(uv, np.column_stack([u.ravel(), v.ravel()]), atol=2e-4)
    assert math.isfinite(float(rays.sum()))

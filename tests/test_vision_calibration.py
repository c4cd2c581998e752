"""Checkerboard calibration recovers the camera model; the JSON file round-trips."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from sandbox.sensing.vision.calibration import Calibration, CalibrationError, calibrate
from sandbox.sensing.vision.camera import Camera, CameraSpec
from sandbox.world.level import Arena

SPEC = CameraSpec()  # k1 = -0.25, tilted by a fraction of a degree, noise 2 grey levels


@pytest.fixture(scope="module")
def calibration() -> Calibration:
    return calibrate(SPEC, np.random.default_rng(0), n_views=16)


def test_reprojection_error_is_a_fraction_of_a_pixel(calibration: Calibration) -> None:
    assert calibration.rms_px < 0.2
    assert calibration.floor_rms_px < 0.25
    assert calibration.n_views == 22


def test_intrinsics_match_the_model(calibration: Calibration) -> None:
    k = np.array(calibration.camera_matrix)
    assert k[0, 0] == pytest.approx(SPEC.focal_px, rel=3e-3)
    assert k[1, 1] == pytest.approx(SPEC.focal_px, rel=3e-3)
    assert k[0, 2] == pytest.approx((SPEC.width_px - 1) / 2, abs=1.0)
    assert k[1, 2] == pytest.approx((SPEC.height_px - 1) / 2, abs=1.0)
    assert k[0, 1] == pytest.approx(0.0, abs=1e-9)


def test_distortion_coefficients_match_the_model(calibration: Calibration) -> None:
    k1, k2, p1, p2, k3 = calibration.dist_coeffs
    t1, t2, tp1, tp2, t3 = SPEC.distortion
    assert k1 == pytest.approx(t1, abs=0.005)
    # k2 and k3 trade off against each other over the view; each is looser.
    assert k2 == pytest.approx(t2, abs=0.03)
    assert k3 == pytest.approx(t3, abs=0.06)
    assert p1 == pytest.approx(tp1, abs=2e-4)
    assert p2 == pytest.approx(tp2, abs=2e-4)


def test_extrinsics_recover_the_mounting_pose(calibration: Calibration) -> None:
    true = Camera(SPEC).model
    model = calibration.model()
    np.testing.assert_allclose(model.position, true.position, atol=5e-3)
    delta, _ = cv2.Rodrigues(model.rotation @ true.rotation.T)
    assert np.degrees(np.linalg.norm(delta)) < 0.1


def test_pixels_map_to_the_arena_within_a_millimetre(calibration: Calibration) -> None:
    true = Camera(SPEC).model
    model = calibration.model()
    x, y = np.meshgrid(np.linspace(0.0, 2.4, 25), np.linspace(0.0, 2.7, 28))
    xy = np.column_stack([x.ravel(), y.ravel()])
    for z in (0.0, SPEC.plate_height_m):
        uv = true.project(np.column_stack([xy, np.full(len(xy), z)]))
        err = np.linalg.norm(model.pixels_to_plane(uv, z) - xy, axis=1)
        assert err.max() < 1e-3


def test_floor_homography_maps_undistorted_pixels_to_the_floor(calibration: Calibration) -> None:
    model = calibration.model()
    h = np.array(calibration.floor_homography)
    uv = np.array([[100.0, 80.0], [320.0, 240.0], [520.0, 400.0]])
    ideal = cv2.undistortPoints(
        uv.reshape(-1, 1, 2), model.camera_matrix, model.dist_coeffs, None, model.camera_matrix
    ).reshape(-1, 2)
    mapped = (h @ np.column_stack([ideal, np.ones(3)]).T).T
    np.testing.assert_allclose(
        mapped[:, :2] / mapped[:, 2:], model.pixels_to_plane(uv, 0.0), atol=1e-4
    )


def test_save_and_load_round_trip(calibration: Calibration, tmp_path: Path) -> None:
    path = tmp_path / "camera.json"
    calibration.save(path)
    raw = json.loads(path.read_text())
    assert {"camera_matrix", "dist_coeffs", "image_width_px", "rms_px", "rvec", "tvec"} <= set(raw)
    loaded = Calibration.load(path)
    assert loaded == calibration
    np.testing.assert_array_equal(loaded.model().camera_matrix, calibration.model().camera_matrix)


def test_loading_a_bad_file_fails_with_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(CalibrationError, match="no-such"):
        Calibration.load(tmp_path / "no-such.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"camera_matrix": 3}')
    with pytest.raises(CalibrationError, match=r"bad\.json"):
        Calibration.load(bad)


def test_calibration_is_deterministic_per_seed() -> None:
    spec = CameraSpec(noise_sigma=0.0)
    a = calibrate(spec, np.random.default_rng(3), n_views=6, arena=Arena())
    b = calibrate(spec, np.random.default_rng(3), n_views=6, arena=Arena())
    assert a == b

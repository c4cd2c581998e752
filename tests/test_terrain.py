"""Terrain patches: the friction lookup against hand-computed polygons, and bad patches."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.path import Path as MplPath
from numpy.typing import NDArray

from sandbox.cli.main import main
from sandbox.world.level import Level, validate_level
from sandbox.world.robot import RobotSpec
from sandbox.world.terrain import TerrainMap, TerrainPatch, friction_tint, polygon_area
from sandbox.world.types import Pose
from tests.conftest import BASE_LEVEL, merge
from tests.test_cli import run_cli

ROBOT = RobotSpec(mu_long=0.8, mu_lat=0.7, rolling_resistance=0.03)

# A: the unit square [1, 2] x [1, 2]; B: the right triangle x >= 1.5, y >= 1.5,
# x + y <= 4 (overlaps A's upper-right quarter, listed later so it wins there);
# C: an L (concave): [0, 0.6] x [0, 0.2] united with [0, 0.2] x [0, 0.6], clockwise.
SQUARE = TerrainPatch(
    points_m=[(1, 1), (2, 1), (2, 2), (1, 2)], mu_long=0.35, mu_lat=0.3, rolling_resistance=0.01
)
TRIANGLE = TerrainPatch(points_m=[(1.5, 1.5), (2.5, 1.5), (1.5, 2.5)], mu_long=0.1)
ELL = TerrainPatch(
    points_m=[(0, 0), (0, 0.6), (0.2, 0.6), (0.2, 0.2), (0.6, 0.2), (0.6, 0)], mu_lat=1.5
)

ROBOTS = (0.8, 0.7, 0.03)
CASES = [
    ((1.2, 1.2), (0.35, 0.3, 0.01)),  # A only
    ((1.8, 1.8), (0.1, 0.7, 0.03)),  # A and B: B wins outright, its unset values the robot's
    ((2.2, 1.6), (0.1, 0.7, 0.03)),  # B only (x > 2 is off A; x + y = 3.8 < 4)
    ((1.9, 1.4), (0.35, 0.3, 0.01)),  # A, below B
    ((2.2, 2.2), ROBOTS),  # in B's bounding box, beyond its hypotenuse (x + y = 4.4)
    ((0.4, 0.4), ROBOTS),  # in C's bounding box, in the L's notch
    ((0.1, 0.5), (0.8, 1.5, 0.03)),  # C's upright arm
    ((0.5, 0.1), (0.8, 1.5, 0.03)),  # C's foot
    ((3.0, 0.1), ROBOTS),  # far from every patch (beyond the raster)
    ((-1.0, -0.5), ROBOTS),  # and on the other side
]


def test_lookup_against_hand_computed_polygons() -> None:
    terrain = TerrainMap([SQUARE, TRIANGLE, ELL], ROBOT)
    xy = np.array([p for p, _ in CASES], dtype=np.float64)
    mu_long, mu_lat, rolling = terrain.coefficients(xy)
    got = np.column_stack([mu_long, mu_lat, rolling])
    np.testing.assert_array_equal(got, np.array([c for _, c in CASES]))
    assert terrain.patch_index(xy).tolist() == [0, 1, 1, 0, -1, -1, 2, 2, -1, -1]


def test_order_decides_overlaps() -> None:
    swapped = TerrainMap([TRIANGLE, SQUARE], ROBOT)
    mu_long, mu_lat, _ = swapped.coefficients(np.array([[1.8, 1.8], [2.2, 1.6]]))
    assert mu_long.tolist() == [0.35, 0.1]  # the square now lies on top
    assert mu_lat.tolist() == [0.3, 0.7]


def test_lookup_matches_an_independent_point_in_polygon() -> None:
    rng = np.random.default_rng(3)
    angles = np.sort(rng.uniform(0.0, 2 * np.pi, 12))
    radii = rng.uniform(0.2, 0.5, 12)  # a star-shaped, generally concave, 12-gon
    star = np.column_stack([1.0 + radii * np.cos(angles), 1.0 + radii * np.sin(angles)])
    patch = TerrainPatch(points_m=[tuple(p) for p in star.tolist()], mu_long=0.2)
    terrain = TerrainMap([patch], ROBOT)
    xy = rng.uniform(0.4, 1.6, (4000, 2))
    # And 0.1 mm either side of every edge: the cells the raster leaves to the exact test.
    t = rng.uniform(0.0, 1.0, (50, 1))
    for a, b in zip(star, np.roll(star, -1, axis=0), strict=True):
        normal = np.array([a[1] - b[1], b[0] - a[0]]) / np.hypot(*(b - a))
        on_edge = a + t * (b - a)
        xy = np.vstack([xy, on_edge + 1e-4 * normal, on_edge - 1e-4 * normal])
    expected = MplPath(star).contains_points(xy)
    assert 0.1 < expected.mean() < 0.9  # the sample covers both sides
    np.testing.assert_array_equal(terrain.patch_index(xy) == 0, expected)
    one_by_one = [terrain.patch_index(p[None, :])[0] == 0 for p in xy[::37]]
    assert one_by_one == expected[::37].tolist()  # a batch and a single point agree


def test_no_patches_gives_the_robots_values() -> None:
    terrain = TerrainMap([], ROBOT)
    assert terrain.empty
    mu_long, mu_lat, rolling = terrain.coefficients(np.zeros((8, 2)))
    assert mu_long.tolist() == [0.8] * 8 and mu_lat.tolist() == [0.7] * 8
    assert rolling.tolist() == [0.03] * 8
    assert not mu_long.flags.writeable  # cached: a caller cannot corrupt the next step
    assert TerrainMap([SQUARE], ROBOT).coefficients(np.zeros((0, 2)))[0].shape == (0,)


def test_from_level_reads_terrain_tables() -> None:
    raw = merge(
        BASE_LEVEL,
        {
            "robot": {"mu_long": 0.9},
            "terrain": [{"points_m": [[1, 1], [2, 1], [2, 2], [1, 2], [1, 1]], "mu_long": 0.35}],
        },
    )
    level = validate_level(raw)
    assert level.terrain[0].points_m == [(1, 1), (2, 1), (2, 2), (1, 2)]  # closing point dropped
    mu_long, _, _ = TerrainMap.from_level(level).coefficients(np.array([[1.5, 1.5], [0.5, 0.5]]))
    assert mu_long.tolist() == [0.35, 0.9]


def test_polygon_area_sign() -> None:
    assert polygon_area(np.array(SQUARE.points_m, dtype=float)) == 1.0
    assert polygon_area(np.array(ELL.points_m, dtype=float)) == pytest.approx(-0.2)  # clockwise


GOOD = "[[terrain]]\npoints_m = [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0]]\nmu_long = 0.3\n"
BAD_PATCHES = [
    (
        "points_m = [[0.2, 0.2], [0.8, 0.8], [0.8, 0.2], [0.2, 0.8]]",  # a bow tie
        "terrain[1].points_m",
        "not simple",
    ),
    ("points_m = [[0.2, 0.2], [0.8, 0.8]]", "terrain[1].points_m", "at least 3"),
    (
        "points_m = [[0.2, 0.2], [0.8, 0.2], [0.2, 0.2], [0.2, 0.8]]",
        "terrain[1].points_m",
        "same point",
    ),
    (
        "points_m = [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8], [0.5, 0.2]]",  # a corner on edge 0
        "terrain[1].points_m",
        "edges 0 and 2 cross or touch",
    ),
    ("points_m = [[0.2, 0.2], [0.8, 0.2], [nan, 0.8]]", "terrain[1].points_m[2][0]", "finite"),
    ("points_m = [[0.2, 0.2], [0.5, 0.5], [0.8, 0.8]]", "terrain[1].points_m", "fold back"),
    (
        "points_m = [[0.2, 0.2], [0.8, 0.2], [0.8, 2.9]]",
        "terrain[1].points_m[2]",
        "outside the 2.4 x 2.7 m arena",
    ),
    (
        "points_m = [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8]]\nmu_lat = -0.1",
        "terrain[1].mu_lat",
        "greater than or equal to 0",
    ),
    (
        "points_m = [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8]]\nrolling_resistance = -0.01",
        "terrain[1].rolling_resistance",
        "greater than or equal to 0",
    ),
    ("points_m = [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8]]\nmu = 0.3", "terrain[1].mu", "unknown key"),
]


def _level_with(tmp_path: Path, patch: str) -> Path:
    text = (
        'name = "bad"\n[start]\nx_m = 0.5\ny_m = 0.5\n'
        '[trajectory]\nkind = "line"\nstart_m = [0.5, 0.5]\n'
        f"{GOOD}[[terrain]]\n{patch}\n"
    )
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("patch", "key", "expected"), BAD_PATCHES, ids=[f"{b[1]}-{b[2]}" for b in BAD_PATCHES]
)
def test_bad_patch_exits_2_naming_file_and_key(
    patch: str, key: str, expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _level_with(tmp_path, patch)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"{path}: {key}: " in err
    assert expected in err
    assert not (tmp_path / "out").exists()


def test_bad_patch_from_the_command_line_has_no_traceback(tmp_path: Path) -> None:
    path = _level_with(tmp_path, BAD_PATCHES[0][0])
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"skidsteer: error: {path}: terrain[1].points_m: the polygon is not simple: "
        "edges 0 and 2 cross or touch"
    ]


# --------------------------------------------------------------------------- drawing

ICE = {
    "name": "ice",
    "points_m": [[1.6, 1.0], [2.2, 1.0], [2.2, 1.6], [1.6, 1.6]],
    "mu_long": 0.1,
    "mu_lat": 0.1,
}


def test_tints_run_from_blue_ice_to_brown_carpet_and_stay_pale() -> None:
    ice, tile, carpet = friction_tint(0.1), friction_tint(0.5), friction_tint(0.9)
    assert ice[2] > ice[0]  # ice is bluer than red
    assert carpet[0] > carpet[2]  # carpet is redder than blue
    assert carpet[0] + carpet[1] + carpet[2] < tile[0] + tile[1] + tile[2]  # and darker
    for mu in np.linspace(0.0, 2.0, 41):
        tint = friction_tint(float(mu))
        assert max(tint) - min(tint) <= 0.22 + 1e-12  # never as saturated as the plate


def test_trajectory_plot_draws_and_labels_patches() -> None:
    import matplotlib.pyplot as plt

    from sandbox.outputs.plots import draw_arena

    level = validate_level(merge(BASE_LEVEL, {"terrain": [ICE, {"points_m": SQUARE.points_m}]}))
    fig, ax = plt.subplots()
    try:
        draw_arena(ax, level)
        _, labels = ax.get_legend_handles_labels()
        assert labels[:2] == ["ice: mu 0.1", "terrain[1]: mu 0.8"]  # unset: the robot's 0.8
        faces = [tuple(p.get_facecolor()[:3]) for p in ax.patches]
        assert pytest.approx(friction_tint(0.1)) in faces
    finally:
        plt.close(fig)


def test_camera_floor_shows_the_patch() -> None:
    from sandbox.sensing.vision.camera import Camera, CameraSpec
    from sandbox.sensing.vision.render import FrameRenderer

    def pixel_bgr(level: Level) -> NDArray[np.uint8]:
        camera = Camera(CameraSpec(), level.arena)
        renderer = FrameRenderer(level, camera, np.random.default_rng(0))
        u, v = camera.project(np.array([[1.9, 1.3, 0.0]]))[0]
        patch = renderer.background[round(v) - 2 : round(v) + 3, round(u) - 2 : round(u) + 3]
        return patch.reshape(-1, 3).mean(axis=0)

    base = merge(BASE_LEVEL, {"start": {"x_m": 0.5, "y_m": 2.2}})
    bare = pixel_bgr(validate_level(base))
    iced = pixel_bgr(validate_level(merge(base, {"terrain": [ICE]})))
    assert bare[2] > bare[0]  # the grey floor leans red
    assert iced[0] > iced[2] + 15  # the ice is blue (BGR: blue first)


def test_play_window_paints_the_patch() -> None:
    import pygame

    from sandbox.play.draw import SceneFrame, SceneRenderer, Viewport

    level = validate_level(merge(BASE_LEVEL, {"terrain": [ICE]}))
    surface = pygame.Surface((400, 440))
    scene = SceneRenderer(level, np.array([[0.5, 0.5], [1.0, 0.5]]))
    pose = Pose(0.5, 0.5, 0.0)
    scene.draw(
        surface,
        SceneFrame(pose=pose, reference=pose, estimate=None, rocks=[], trail=np.zeros((0, 2))),
    )
    view = Viewport((0, 0, 400, 440), level.arena.width_m, level.arena.height_m)
    x, y = view.point(1.93, 1.27)  # inside the ice, between grid lines
    expected = tuple(round(255 * c) for c in friction_tint(0.1))
    assert tuple(surface.get_at((round(x), round(y))))[:3] == expected

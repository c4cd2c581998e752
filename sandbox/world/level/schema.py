"""The level schema: frozen pydantic models that reject unknown keys at every depth.

Field descriptions carry units; ``docs/levels.md`` is generated from these models.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    field_validator,
    model_validator,
)

from sandbox.sensing.vision.spec import CameraSpec, EkfSpec
from sandbox.world import limits
from sandbox.world.errors import FieldCheckError
from sandbox.world.placement import robot_scale_problem, start_problem
from sandbox.world.robot import RobotSpec
from sandbox.world.terrain import TerrainPatch

SCHEMA_VERSION = 1

Point = tuple[float, float]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Arena(_Model):
    """The flat testbed, walled on four sides (paper section V-A: 2.4 m x 2.7 m)."""

    width_m: float = Field(2.4, gt=0, description="Arena extent along world x [m].")
    height_m: float = Field(2.7, gt=0, description="Arena extent along world y [m].")
    walls: bool = Field(True, description="Whether the arena is enclosed by solid walls.")


class StartPose(_Model):
    """The robot's initial pose in the world frame."""

    x_m: float = Field(description="Initial x of the robot's geometric centre [m].")
    y_m: float = Field(description="Initial y of the robot's geometric centre [m].")
    theta_deg: float = Field(0.0, description="Initial heading, counter-clockwise from x [deg].")


class _TrajectoryBase(_Model):
    speed_mps: float = Field(0.1, gt=0, description="Reference speed along the path [m/s].")
    start_time_s: float = Field(
        0.0, ge=0, description="The reference waits at its start point until this time [s]."
    )


class LineTrajectory(_TrajectoryBase):
    """A straight line from ``start_m`` along ``heading_deg``."""

    kind: Literal["line"] = Field(description='"line".')
    start_m: Point = Field(description="Start point [m].")
    heading_deg: float = Field(0.0, description="Direction of travel [deg].")


class CircleTrajectory(_TrajectoryBase):
    """A circle traversed at constant speed."""

    kind: Literal["circle"] = Field(description='"circle".')
    center_m: Point = Field(description="Centre [m].")
    radius_m: float = Field(gt=0, description="Radius [m].")
    counter_clockwise: bool = Field(True, description="Direction of travel.")
    phase_deg: float = Field(
        -90.0, description="Polar angle of the start point about the centre [deg]."
    )


class FigureEightTrajectory(_TrajectoryBase):
    """A figure-eight (lemniscate of Gerono): x = w/2 sin(phi), y = h/2 sin(2 phi)."""

    kind: Literal["figure_eight"] = Field(description='"figure_eight".')
    center_m: Point = Field(description="Crossing point [m].")
    width_m: float = Field(gt=0, description="Extent along x [m].")
    height_m: float = Field(gt=0, description="Extent along y [m].")


class SplineTrajectory(_TrajectoryBase):
    """Waypoints joined by a smooth (C2) spline, traversed at constant speed."""

    kind: Literal["spline"] = Field(description='"spline".')
    waypoints_m: list[Point] = Field(min_length=2, description="Waypoints [m].")
    closed: bool = Field(False, description="Whether the spline returns to its first waypoint.")


TrajectorySpec = Annotated[
    LineTrajectory | CircleTrajectory | FigureEightTrajectory | SplineTrajectory,
    Field(discriminator="kind"),
]


class Bump(_Model):
    """A low stone under tape (paper section V): the robot drives over it.

    A track contact on the bump climbs its slope: the ground's reaction tilts away from
    the bump's centre (a horizontal push of N times the slope) and the taped surface
    grips less (friction times ``friction_scale``).
    """

    kind: Literal["bump"] = Field(description='"bump".')
    x_m: float = Field(description="Centre x [m].")
    y_m: float = Field(description="Centre y [m].")
    radius_m: float = Field(0.02, gt=0, description="Footprint radius [m].")
    height_m: float = Field(0.005, gt=0, description="Height [m].")
    friction_scale: float = Field(
        0.5, gt=0, le=1, description="Friction on the taped bump relative to the floor [-]."
    )


class Rock(_Model):
    """A solid rock the robot collides with, or pushes when it has a mass."""

    kind: Literal["rock"] = Field(description='"rock".')
    x_m: float = Field(description="Centre x [m].")
    y_m: float = Field(description="Centre y [m].")
    radius_m: float = Field(0.03, gt=0, description="Radius [m].")
    mass_kg: float = Field(
        0.0, ge=0, description="Mass [kg]; 0 makes the rock immovable (fixed to the floor)."
    )
    mu_ground: float = Field(0.6, ge=0, description="Friction between rock and floor [-].")


StoneSpec = Annotated[Bump | Rock, Field(discriminator="kind")]


class Timing(_Model):
    """Fixed-step, multi-rate timing."""

    duration_s: float = Field(30.0, gt=0, description="Run length [s].")
    physics_hz: float = Field(
        100.0, gt=0, le=limits.MAX_PHYSICS_HZ, description="Physics step rate [Hz]."
    )
    control_hz: float = Field(
        50.0, gt=0, le=limits.MAX_CONTROL_HZ, description="Controller rate [Hz]."
    )

    @model_validator(mode="after")
    def _check_rates(self) -> Timing:
        ratio = self.physics_hz / self.control_hz
        if not ratio <= 1e6:
            raise ValueError(
                f"physics_hz ({self.physics_hz}) must be at most 1e6 times control_hz "
                f"({self.control_hz})"
            )
        if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"physics_hz ({self.physics_hz}) must be a whole multiple of control_hz "
                f"({self.control_hz})"
            )
        too_large = limits.run_size_problem(self.duration_s, self.control_hz, self.physics_hz)
        if too_large:
            raise FieldCheckError("duration_s", f"{self.duration_s} s is {too_large}")
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.physics_hz / self.control_hz)


class Sensor(_Model):
    """Where the controller's pose estimate comes from."""

    kind: Literal["truth", "vision"] = Field(
        "truth",
        description=(
            '"truth": the true pose at every control step; "vision": the overhead camera '
            "of [sensor.camera], rendered and read back with OpenCV, at its frame rate and "
            "latency, held between frames."
        ),
    )
    camera: CameraSpec = Field(
        default_factory=CameraSpec,
        description='The overhead camera (table [sensor.camera]; used when kind = "vision").',
    )
    estimator: Literal["none", "ekf"] = Field(
        "none",
        description=(
            '"none": the last camera measurement, held between frames; "ekf": an extended '
            "Kalman filter predicting with the wheel speeds through the ICR model at the "
            "control rate and correcting with the delayed camera poses (vision only)."
        ),
    )
    ekf: EkfSpec = Field(
        default_factory=EkfSpec, description="The filter's model and noise (table [sensor.ekf])."
    )


ParamValue = bool | int | float | str


class ControllerSection(_Model):
    """The level's default controller and its parameters."""

    name: str = Field(
        "feedforward",
        description=(
            "A registered controller name or an installed plug-in's entry-point name "
            "(`skidsteer list` shows both). A level file is data and never names code: "
            "a file or module:Class spec belongs on the command line (--controller)."
        ),
    )
    params: dict[str, ParamValue] = Field(
        default_factory=dict, description="Parameters of the default controller, by name."
    )
    tuning: dict[str, dict[str, ParamValue]] = Field(
        default_factory=dict,
        description="Per-controller parameters for this level: tuning.<controller> = {...}.",
    )

    @field_validator("name")
    @classmethod
    def _check_name(cls, name: str) -> str:
        if ":" in name or "/" in name or "\\" in name or name.endswith(".py") or not name:
            raise ValueError(
                f"expected a registered controller or an installed plug-in name, got "
                f"{name!r}; a level file cannot load code: give a file or module:Class "
                "spec on the command line with --controller"
            )
        return name


class Criteria(_Model):
    """Pass criteria; a run passes when every criterion that is set holds."""

    settle_after_s: float = Field(
        10.0, ge=0, description="Criteria 'after settle' use the samples from this time on [s]."
    )
    max_position_error_after_settle_m: float | None = Field(
        0.05, gt=0, description="Largest allowed position error after settle_after_s [m]."
    )
    max_rms_position_error_m: float | None = Field(
        None, gt=0, description="Largest allowed RMS position error over the whole run [m]."
    )
    max_heading_error_after_settle_deg: float | None = Field(
        None, gt=0, description="Largest allowed |heading error| after settle_after_s [deg]."
    )
    settle_band_m: float = Field(
        0.05,
        gt=0,
        description="Measured settle time: when the position error enters this band for good [m].",
    )


class Kinematic(_Model):
    """Parameters of the kinematic backend (the paper's MATLAB model, eq. 3, 4, 17)."""

    x_icr_v_m: float | None = Field(
        None,
        description="x_ICRv [m]; unset: drawn uniformly in [-d/2, d/2] from the seed (eq. 17).",
    )
    y_icr_left_m: float | None = Field(None, gt=0, description="y_ICRl [m]; unset: d/2 (eq. 17).")
    y_icr_right_m: float | None = Field(None, lt=0, description="y_ICRr [m]; unset: -d/2 (eq. 17).")


class Level(_Model):
    """A level file."""

    schema_version: Literal[1] = Field(1, description="Level schema version.")
    name: str = Field(description="Short name.")
    description: str = Field("", description="One line: what the level tests.")
    seed: int = Field(
        0, ge=0, le=limits.MAX_SEED, description="Default random seed (--seed overrides)."
    )
    arena: Arena = Field(default_factory=Arena)
    robot: RobotSpec = Field(default_factory=RobotSpec)
    start: StartPose = Field(description="The robot's start pose (table [start]).")
    trajectory: TrajectorySpec = Field(
        description='The reference (table [trajectory], chosen by its "kind").'
    )
    stones: list[StoneSpec] = Field(default_factory=list, description="Bumps and rocks.")
    terrain: list[TerrainPatch] = Field(
        default_factory=list,
        description="Floor patches with their own friction (tables [[terrain]]).",
    )
    timing: Timing = Field(default_factory=Timing)
    sensor: Sensor = Field(default_factory=Sensor)
    controller: ControllerSection = Field(default_factory=ControllerSection)
    criteria: Criteria = Field(default_factory=Criteria)
    kinematic: Kinematic = Field(default_factory=Kinematic)

    @model_validator(mode="after")
    def _check_inside_arena(self) -> Level:
        width, height = self.arena.width_m, self.arena.height_m
        if not (0.0 <= self.start.x_m <= width and 0.0 <= self.start.y_m <= height):
            raise FieldCheckError(
                "start",
                f"({self.start.x_m}, {self.start.y_m}) m lies outside the "
                f"{width} x {height} m arena",
            )
        for i, stone in enumerate(self.stones):
            if not (0.0 <= stone.x_m <= width and 0.0 <= stone.y_m <= height):
                raise FieldCheckError(
                    f"stones[{i}]", f"({stone.x_m}, {stone.y_m}) m lies outside the arena"
                )
        for i, patch in enumerate(self.terrain):
            for j, (x, y) in enumerate(patch.points_m):
                if not (0.0 <= x <= width and 0.0 <= y <= height):
                    raise FieldCheckError(
                        _format_loc(("terrain", i, "points_m", j)),
                        f"corner ({x}, {y}) m lies outside the {width} x {height} m arena",
                    )
        for key, value in _numbers(self.trajectory.model_dump(), "trajectory"):
            if abs(value) > limits.MAX_MAGNITUDE:
                raise FieldCheckError(
                    key, f"expected at most {limits.MAX_MAGNITUDE:g} in size (got {value!r})"
                )
        blocked = start_problem(self.start_pose_rad, self.robot, self.arena, self.stones)
        if blocked:
            raise FieldCheckError("start", blocked)
        scale = robot_scale_problem(self.robot)
        if scale:
            raise FieldCheckError(*scale)
        return self

    @property
    def start_pose_rad(self) -> tuple[float, float, float]:
        """The start pose as (x [m], y [m], theta [rad])."""
        return (self.start.x_m, self.start.y_m, math.radians(self.start.theta_deg))


def _numbers(node: Any, path: str) -> Iterable[tuple[str, float]]:
    """Every number in a dumped model, with its key path (for the magnitude limit)."""
    if isinstance(node, bool):
        return
    if isinstance(node, int | float):
        yield path, float(node)
    elif isinstance(node, dict):
        for key, value in node.items():
            yield from _numbers(value, f"{path}.{key}")
    elif isinstance(node, list | tuple):
        for i, value in enumerate(node):
            yield from _numbers(value, f"{path}[{i}]")


def _format_loc(loc: Iterable[int | str]) -> str:
    parts: list[str] = []
    for item in loc:
        if isinstance(item, int):
            parts.append(f"[{item}]")
        elif item in ("line", "circle", "figure_eight", "spline", "bump", "rock"):
            continue  # the discriminated-union tag pydantic inserts
        else:
            parts.append(("." if parts else "") + str(item))
    return "".join(parts)

"""Level files: the schema (pydantic models), loading from TOML, and ``--set`` overrides.

A level sets the arena, robot overrides, the start pose, the reference trajectory,
stones, timing, the sensor, the default controller and its parameters, and the pass
criteria. Every model is frozen and rejects unknown keys at every depth. Field
descriptions carry units; ``docs/levels.md`` documents them and ``skidsteer schema``
prints the JSON Schema.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from sandbox.sensing.vision.spec import CameraSpec, EkfSpec
from sandbox.world.errors import FieldCheckError, LevelError
from sandbox.world.robot import RobotSpec
from sandbox.world.terrain import TerrainPatch

SCHEMA_VERSION = 1

Point = tuple[float, float]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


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
    physics_hz: float = Field(100.0, gt=0, description="Physics step rate [Hz].")
    control_hz: float = Field(50.0, gt=0, description="Controller rate [Hz].")

    @model_validator(mode="after")
    def _check_rates(self) -> Timing:
        ratio = self.physics_hz / self.control_hz
        if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"physics_hz ({self.physics_hz}) must be a whole multiple of control_hz "
                f"({self.control_hz})"
            )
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

    name: str = Field("feedforward", description="Registered controller name.")
    params: dict[str, ParamValue] = Field(
        default_factory=dict, description="Parameters of the default controller, by name."
    )
    tuning: dict[str, dict[str, ParamValue]] = Field(
        default_factory=dict,
        description="Per-controller parameters for this level: tuning.<controller> = {...}.",
    )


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
    y_icr_right_m: float | None = Field(
        None, lt=0, description="y_ICRr [m]; unset: -d/2 (eq. 17)."
    )


class Level(_Model):
    """A level file."""

    schema_version: Literal[1] = Field(1, description="Level schema version.")
    name: str = Field(description="Short name.")
    description: str = Field("", description="One line: what the level tests.")
    seed: int = Field(0, ge=0, description="Default random seed (--seed overrides).")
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
        return self

    @property
    def start_pose_rad(self) -> tuple[float, float, float]:
        """The start pose as (x [m], y [m], theta [rad])."""
        return (self.start.x_m, self.start.y_m, math.radians(self.start.theta_deg))


# --------------------------------------------------------------------------- loading


def load_level(path: str | Path, overrides: Sequence[str] = ()) -> Level:
    """Read, override and validate a level file.

    Args:
        path: the TOML level file.
        overrides: ``KEY=VALUE`` strings; KEY is a dotted path (``robot.mass_kg``, list
            items by index: ``stones.0.x_m``), VALUE is a TOML value (a bare word that is
            not valid TOML is taken as a string).

    Raises:
        LevelError: the file is missing or unreadable, or a field is invalid; the message
            names the file, the key path and what was expected.
    """
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise LevelError(str(path), "", "no such level file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise LevelError(str(path), "", f"cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise LevelError(str(path), "", f"invalid TOML: {exc}") from None
    for item in overrides:
        apply_override(raw, item, source=str(path))
    level = validate_level(raw, source=str(path))
    calibration = level.sensor.camera.calibration
    if calibration not in ("auto", "none") and not Path(calibration).is_absolute():
        resolved = str(path.parent / calibration)
        camera = level.sensor.camera.model_copy(update={"calibration": resolved})
        level = level.model_copy(
            update={"sensor": level.sensor.model_copy(update={"camera": camera})}
        )
    calibration_file = Path(level.sensor.camera.calibration)
    if (
        level.sensor.kind == "vision"
        and calibration not in ("auto", "none")
        and not calibration_file.is_file()
    ):
        raise LevelError(
            str(path), "sensor.camera.calibration",
            f"no calibration file {str(calibration_file)!r} "
            "(make one with `skidsteer calibrate`, or use \"auto\" or \"none\")",
        )
    return level


def default_level(overrides: Sequence[str] = (), robot: RobotSpec | None = None) -> Level:
    """A level of defaults only: the robot at rest in the middle of the paper's testbed.

    For commands that need a robot and an arena but no course (``identify``,
    ``calibrate`` without a level). ``overrides`` are ``--set`` items.
    """
    raw: dict[str, Any] = {
        "name": "default",
        "start": {"x_m": 1.2, "y_m": 1.35},
        "trajectory": {"kind": "line", "start_m": [1.2, 1.35]},
    }
    if robot is not None:
        raw["robot"] = robot.model_dump()
    for item in overrides:
        apply_override(raw, item, source="--set")
    return validate_level(raw, source="--set")


def validate_level(raw: Mapping[str, Any], source: str = "<level>") -> Level:
    """Validate a level given as a plain mapping (as parsed from TOML)."""
    try:
        return Level.model_validate(raw)
    except ValidationError as exc:
        raise level_error_from_validation(exc, source) from None


def level_error_from_validation(exc: ValidationError, source: str) -> LevelError:
    """The first error of a pydantic ``ValidationError``, as a one-line ``LevelError``."""
    errors = exc.errors(include_url=False)
    first = errors[0]
    loc = _format_loc(first["loc"])
    message = first["msg"]
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    elif first["type"] == "missing":
        message = "missing required field"
    elif first["type"] == "value_error":
        cause = first.get("ctx", {}).get("error")
        message = str(cause) if cause is not None else message.removeprefix("Value error, ")
        if isinstance(cause, FieldCheckError):
            loc = f"{loc}.{cause.key}" if loc else cause.key
    elif "input" in first and not isinstance(first["input"], dict):
        message = f"{message} (got {first['input']!r})"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return LevelError(source, loc, message + more)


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


def parse_value(text: str) -> Any:
    """Parse a ``--set`` value as TOML; a bare word that is not TOML is a string.

    >>> parse_value("0.02"), parse_value("true"), parse_value("[1, 2]"), parse_value("line")
    (0.02, True, [1, 2], 'line')
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(raw: dict[str, Any], item: str, source: str = "<level>") -> None:
    """Apply one ``KEY=VALUE`` override to a raw level mapping in place."""
    key, sep, value = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise LevelError(source, item, "an override must look like KEY=VALUE")
    parts = key.split(".")
    node: Any = raw
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise LevelError(source, where, f"expected an index below {len(node)}")
            index = int(part)
            if last:
                node[index] = parse_value(value)
            else:
                node = node[index]
        elif isinstance(node, dict):
            if last:
                node[part] = parse_value(value)
            else:
                node = node.setdefault(part, {})
        else:
            raise LevelError(source, where, "cannot set a key inside a plain value")

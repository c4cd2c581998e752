"""Level files: the schema (pydantic models), loading from TOML, and ``--set`` overrides.

A level sets the arena, robot overrides, the start pose, the reference trajectory,
stones, timing, the sensor, the default controller and its parameters, and the pass
criteria. Every model is frozen and rejects unknown keys at every depth. Field
descriptions carry units; ``docs/levels.md`` documents them and ``skidsteer schema``
prints the JSON Schema.
"""

from sandbox.world.level.loading import (
    apply_override,
    default_level,
    level_error_from_validation,
    load_level,
    parse_value,
    validate_level,
)
from sandbox.world.level.schema import (
    SCHEMA_VERSION,
    Arena,
    Bump,
    CircleTrajectory,
    ControllerSection,
    Criteria,
    FigureEightTrajectory,
    Kinematic,
    Level,
    LineTrajectory,
    ParamValue,
    Point,
    Rock,
    Sensor,
    SplineTrajectory,
    StartPose,
    StoneSpec,
    Timing,
    TrajectorySpec,
)

__all__ = [
    "SCHEMA_VERSION",
    "Arena",
    "Bump",
    "CircleTrajectory",
    "ControllerSection",
    "Criteria",
    "FigureEightTrajectory",
    "Kinematic",
    "Level",
    "LineTrajectory",
    "ParamValue",
    "Point",
    "Rock",
    "Sensor",
    "SplineTrajectory",
    "StartPose",
    "StoneSpec",
    "Timing",
    "TrajectorySpec",
    "apply_override",
    "default_level",
    "level_error_from_validation",
    "load_level",
    "parse_value",
    "validate_level",
]

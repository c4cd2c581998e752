"""The physics backend: a pymunk rigid body pushed by the friction of its track contacts.

The package is split by concept (``docs/physics.md`` explains each):

- ``friction``: the per-contact friction law and the linearly implicit step;
- ``motors``: each track's DC motor, gearbox and voltage speed loop, and the belts' part
  of the implicit step;
- ``contacts``: the track sample points, their loads and per-contact coefficients;
- ``bumps``: how a track rides on a bump (lift, load shift, jolt);
- ``space``: the pymunk space, the robot's body, walls, rocks and bump sensors;
- ``backend``: :class:`PhysicsBackend`, the backend protocol over all of it.
"""

from __future__ import annotations

from sandbox.backends.physics.backend import PhysicsBackend
from sandbox.backends.physics.bumps import (
    Pivot,
    bump_height,
    bump_slope,
    bumps_under_tracks,
    track_pivots,
)
from sandbox.backends.physics.contacts import (
    Layout,
    contact_terms,
    pose_terms,
    robot_coefficients,
)
from sandbox.backends.physics.friction import (
    RELINEARISATIONS,
    SETTLED_MPS,
    ContactTerms,
    FlatTrack,
    StepSums,
    contact_friction,
    flat_sums,
    flat_tracks,
    implicit_wrench,
    relinearisation_gap,
    rolling_resistance,
    step_sums,
)
from sandbox.backends.physics.space import (
    BUMPER_FRICTION,
    COLLISION_BUMP,
    COLLISION_ROBOT,
    COLLISION_ROCK,
    COLLISION_SLOP_M,
    COLLISION_WALL,
    WALL_THICKNESS_M,
    add_bump_sensor,
    add_robot,
    add_rock,
    add_stones,
    add_walls,
    new_space,
    non_robot_shape,
    robot_state,
    rock_poses,
    track_touches,
)

__all__ = [
    "BUMPER_FRICTION",
    "COLLISION_BUMP",
    "COLLISION_ROBOT",
    "COLLISION_ROCK",
    "COLLISION_SLOP_M",
    "COLLISION_WALL",
    "RELINEARISATIONS",
    "SETTLED_MPS",
    "WALL_THICKNESS_M",
    "ContactTerms",
    "FlatTrack",
    "Layout",
    "PhysicsBackend",
    "Pivot",
    "StepSums",
    "add_bump_sensor",
    "add_robot",
    "add_rock",
    "add_stones",
    "add_walls",
    "bump_height",
    "bump_slope",
    "bumps_under_tracks",
    "contact_friction",
    "contact_terms",
    "flat_sums",
    "flat_tracks",
    "implicit_wrench",
    "new_space",
    "non_robot_shape",
    "pose_terms",
    "relinearisation_gap",
    "robot_coefficients",
    "robot_state",
    "rock_poses",
    "rolling_resistance",
    "step_sums",
    "track_pivots",
    "track_touches",
]

"""The pymunk side of the physics backend: the space, the robot's body, walls and stones.

The robot is one dynamic pymunk body in a top-down space (no gravity, no damping). Its
box collides with the arena walls and with rocks; the ground does not appear in pymunk
(the track friction is applied as one force and one torque per step, ``friction``).

pymunk conventions used here: ``body.position`` is the body origin, which is the robot's
geometric centre (the pose point); ``body.center_of_gravity`` is the centre of mass in
body coordinates; ``body.velocity`` is the velocity of the centre of mass and torques
act about it.

A *bump* is a sensor circle: pymunk's broadphase reports (begin/separate) when the
robot's footprint overlaps it, and only then is the bump's lift computed (``bumps``). A
*rock* is a pymunk circle: static when its mass is 0, otherwise a dynamic body held by
ground friction through a pivot joint and a gear joint with ``max_bias = 0`` and a finite
``max_force`` (pymunk's ``examples/tank.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import pymunk

from sandbox.backends import RobotState
from sandbox.world.level import Arena, Bump, Rock
from sandbox.world.robot import GRAVITY, RobotSpec
from sandbox.world.types import Pose, Twist, WheelSpeeds

WALL_THICKNESS_M = 0.05
"""Radius of the wall segments [m]; they lie outside the arena with their faces on its
edges, thick against tunnelling."""

BUMPER_FRICTION = 0.5
"""Friction coefficient of the robot's body against walls and rocks [-]. Assumption."""

COLLISION_SLOP_M = 2e-4
"""Allowed overlap between colliding shapes [m] (pymunk's default, 0.1, assumes pixels)."""

COLLISION_ROBOT, COLLISION_WALL, COLLISION_ROCK, COLLISION_BUMP = 1, 2, 3, 4
"""pymunk collision types of the robot, the walls, the rocks and the bump sensors."""


def new_space() -> pymunk.Space:
    """An empty top-down space: no gravity, no damping, a collision slop in metres."""
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.damping = 1.0
    space.collision_slop = COLLISION_SLOP_M
    return space


def add_robot(
    space: pymunk.Space,
    spec: RobotSpec,
    pose: Pose,
    shape_filter: pymunk.ShapeFilter | None = None,
) -> tuple[pymunk.Body, pymunk.Shape]:
    """Add the robot at rest at ``pose``: a dynamic body and its box shape.

    The body's position is the geometric centre, its centre of gravity the CoM offset.

    Args:
        space: the space.
        spec: the robot (mass, inertia, CoM offset, box size).
        pose: where it starts (x [m], y [m], theta [rad]).
        shape_filter: the box's shape filter, or None for pymunk's default.

    Returns:
        The body and its shape (collision type ``COLLISION_ROBOT``).
    """
    body = pymunk.Body(spec.mass_kg, spec.moment_of_inertia)
    body.center_of_gravity = (spec.com_offset_x_m, spec.com_offset_y_m)
    body.position = (pose.x, pose.y)
    body.angle = pose.theta
    shape = pymunk.Poly.create_box(body, (spec.length_m, spec.width_m))
    shape.friction = BUMPER_FRICTION
    shape.elasticity = 0.0
    shape.collision_type = COLLISION_ROBOT
    if shape_filter is not None:
        shape.filter = shape_filter
    space.add(body, shape)
    return body, shape


def add_walls(space: pymunk.Space, arena: Arena) -> None:
    """Add the arena's four walls (if it has walls), faces on its edges, outside it.

    Each wall is a static segment of radius ``WALL_THICKNESS_M`` (collision type
    ``COLLISION_WALL``).
    """
    if not arena.walls:
        return
    static = space.static_body
    w, h, t = arena.width_m, arena.height_m, WALL_THICKNESS_M
    # Segment centre lines one thickness outside, so the faces lie on the arena edge.
    corners = [(-t, -t), (w + t, -t), (w + t, h + t), (-t, h + t)]
    for i in range(4):
        wall = pymunk.Segment(static, corners[i], corners[(i + 1) % 4], t)
        wall.friction = BUMPER_FRICTION
        wall.elasticity = 0.0
        wall.collision_type = COLLISION_WALL
        space.add(wall)


def add_rock(space: pymunk.Space, rock: Rock) -> tuple[pymunk.Body | None, pymunk.Shape]:
    """Add a rock: a static circle when its mass is 0, else a body held by ground friction.

    Ground friction (pymunk's ``examples/tank.py``): velocity-only joints to the static
    body whose force limits are the sliding friction force, mu m g, and torque,
    (2/3) mu m g r for a uniformly loaded disc.

    Returns:
        The rock's body (None for an immovable rock) and its shape (collision type
        ``COLLISION_ROCK``).
    """
    body: pymunk.Body | None
    if rock.mass_kg == 0.0:
        shape = pymunk.Circle(space.static_body, rock.radius_m, (rock.x_m, rock.y_m))
        body = None
    else:
        body = pymunk.Body(rock.mass_kg, pymunk.moment_for_circle(rock.mass_kg, 0.0, rock.radius_m))
        body.position = (rock.x_m, rock.y_m)
        shape = pymunk.Circle(body, rock.radius_m)
        space.add(body)
        weight = rock.mu_ground * rock.mass_kg * GRAVITY
        pivot = pymunk.PivotJoint(space.static_body, body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = weight
        gear = pymunk.GearJoint(space.static_body, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = 2.0 / 3.0 * weight * rock.radius_m
        space.add(pivot, gear)
    shape.friction = BUMPER_FRICTION
    shape.elasticity = 0.0
    shape.collision_type = COLLISION_ROCK
    space.add(shape)
    return body, shape


def add_bump_sensor(space: pymunk.Space, bump: Bump) -> pymunk.Shape:
    """Add a bump's footprint: a static sensor circle (collision type ``COLLISION_BUMP``).

    pymunk's broadphase then reports when the robot's box begins and stops overlapping it.
    """
    sensor = pymunk.Circle(space.static_body, bump.radius_m, (bump.x_m, bump.y_m))
    sensor.sensor = True
    sensor.collision_type = COLLISION_BUMP
    space.add(sensor)
    return sensor


def non_robot_shape(arbiter: pymunk.Arbiter) -> pymunk.Shape:
    """The shape of a robot's collision pair that is not the robot.

    pymunk may report the pair in either order (e.g. while a space is being freed).
    """
    first, second = arbiter.shapes
    return second if first.collision_type == COLLISION_ROBOT else first


def add_stones(
    space: pymunk.Space, stones: Sequence[Bump | Rock]
) -> tuple[list[pymunk.Body | None], dict[pymunk.Shape, int]]:
    """Add a level's rocks and bump sensors.

    Returns:
        The rocks' bodies in order (None for a fixed rock) and each bump sensor's index
        among the level's bumps.
    """
    rock_bodies: list[pymunk.Body | None] = []
    bump_index: dict[pymunk.Shape, int] = {}
    for stone in stones:
        if isinstance(stone, Rock):
            rock_bodies.append(add_rock(space, stone)[0])
        else:
            bump_index[add_bump_sensor(space, stone)] = len(bump_index)
    return rock_bodies, bump_index


def track_touches(
    space: pymunk.Space, bump_index: dict[pymunk.Shape, int]
) -> tuple[list[pymunk.Shape], list[int]]:
    """Keep, as the space steps, what the robot touches and which bumps it is over.

    Returns:
        Two lists the space's collision callbacks keep current: the wall and rock shapes
        touching the robot, and the indices of the bumps under it. They are closures over
        this space's own lists, so a discarded space that reports its last separations
        while being freed cannot touch the next space's bookkeeping.
    """
    touching: list[pymunk.Shape] = []
    on_bumps: list[int] = []

    def touch_begin(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
        touching.append(non_robot_shape(arbiter))

    def touch_separate(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
        shape = non_robot_shape(arbiter)
        if shape in touching:
            touching.remove(shape)

    def bump_begin(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
        on_bumps.append(bump_index[non_robot_shape(arbiter)])

    def bump_separate(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
        index = bump_index.get(non_robot_shape(arbiter))
        if index in on_bumps:
            on_bumps.remove(index)

    for kind in (COLLISION_WALL, COLLISION_ROCK):
        space.on_collision(COLLISION_ROBOT, kind, begin=touch_begin, separate=touch_separate)
    space.on_collision(COLLISION_ROBOT, COLLISION_BUMP, begin=bump_begin, separate=bump_separate)
    return touching, on_bumps


def robot_state(body: pymunk.Body, spec: RobotSpec, t: float, wheels: WheelSpeeds) -> RobotState:
    """The robot's true state from its body; the twist is that of the geometric centre.

    pymunk's ``body.velocity`` is the CoM's; the centre's is v - r x (CoM offset).
    """
    px, py = body.position
    vwx, vwy = body.velocity
    co, si = body.rotation_vector
    w = body.angular_velocity
    return RobotState(
        t,
        Pose(px, py, body.angle),
        Twist(
            co * vwx + si * vwy + w * spec.com_offset_y_m,
            co * vwy - si * vwx - w * spec.com_offset_x_m,
            w,
        ),
        wheels,
    )


def rock_poses(rocks: Sequence[Rock], bodies: Sequence[pymunk.Body | None]) -> list[Pose]:
    """The rocks' current poses: a static rock's (None body) is where the level put it."""
    poses = []
    for rock, body in zip(rocks, bodies, strict=True):
        if body is None:
            poses.append(Pose(rock.x_m, rock.y_m, 0.0))
        else:
            px, py = body.position
            poses.append(Pose(px, py, body.angle))
    return poses

"""The physics backend: a pymunk rigid body pushed by regularised track friction.

The robot is one dynamic pymunk body in a top-down space (no gravity, no damping). Its
box shape collides with the arena walls and with rocks; the ground does not appear in
pymunk at all. Instead, every physics step the backend evaluates the friction of each
track contact point (REFERENCES.md, "the per-contact recipe") and applies the sum as one
force and one torque:

1. body-frame velocity of contact k at (x_k, y_k): v_k = (v_x - r y_k, v_y + r x_k);
2. slip of the belt over the ground: s = v_k - (V_side, 0), V_side = R W_side;
3. regularised Coulomb friction with a friction ellipse,
   f_k = -N_k (mu_long s_x, mu_lat s_y) / sqrt(s_x^2 + s_y^2 + v_eps^2);
4. rolling resistance along the track, -f_r N_k tanh(v_kx / v_eps).

Nothing sets the robot's velocity: the sway, the ICR positions and the effective gauge
emerge from these forces (Kozłowski & Pazderski 2004, Int. J. Appl. Math. Comput. Sci.
14(4); Yi et al. 2009, IEEE T-RO 25(5); Gymnasium's Box2D ``car_dynamics.py`` applies the
same idea per wheel).

pymunk conventions used here: ``body.position`` is the body origin, which is the robot's
geometric centre (the pose point); ``body.center_of_gravity`` is the centre of mass in
body coordinates; ``body.velocity`` is the velocity of the centre of mass and torques
act about it.

Stones: a *bump* is a sensor circle; pymunk's broadphase reports (begin/separate) when
the robot's footprint overlaps it, and only then are the contact points tested against
it. A track that climbs a bump pivots on it: the contact on the bump takes the fraction
q = h(rho)/h of the rest of that track's load (all of it on the top), the track's other
contacts keep 1 - q of theirs, so the track loses traction; the contact on the bump grips
less (``friction_scale``, the tape) and is pushed away from the bump's centre by its load
times the local slope of the profile h(rho) = h cos^2(pi rho / 2R) (the jolt).
A *rock* is a pymunk circle: static when its mass is 0, otherwise a dynamic body held by
ground friction through a pivot joint and a gear joint with ``max_bias = 0`` and a finite
``max_force`` (pymunk's ``examples/tank.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pymunk

from sandbox.backends import RobotState
from sandbox.sim.drive import lag_factor
from sandbox.world.errors import LevelError
from sandbox.world.level import Arena, Bump, Level, Rock
from sandbox.world.robot import GRAVITY, RobotSpec
from sandbox.world.types import Pose, Twist, WheelSpeeds

STIFFNESS_LIMIT = 1.5
"""Largest allowed stiffness number sigma = lambda_max dt of the explicit friction step [-].

The slip error is multiplied by (1 - sigma) every step: sigma < 2 is the stability limit,
sigma <= 1.5 keeps the per-step ringing below one half (the defaults give about 1.05,
a ringing of 5 %, invisible)."""

WALL_THICKNESS_M = 0.05
"""Radius of the wall segments [m]; they lie outside the arena with their faces on its
edges, thick against tunnelling."""

BUMPER_FRICTION = 0.5
"""Friction coefficient of the robot's body against walls and rocks [-]. Assumption."""

COLLISION_SLOP_M = 2e-4
"""Allowed overlap between colliding shapes [m] (pymunk's default, 0.1, assumes pixels)."""

COLLISION_ROBOT, COLLISION_WALL, COLLISION_ROCK, COLLISION_BUMP = 1, 2, 3, 4
"""pymunk collision types of the robot, the walls, the rocks and the bump sensors."""

Contact = tuple[float, float, int, float]
"""A track contact point: x [m], y [m] (body frame, about the geometric centre), side
(0 left, 1 right) and nominal normal load [N]."""


# --------------------------------------------------------------------------- friction


def contact_friction(
    slip_x: float, slip_y: float, load_n: float, mu_long: float, mu_lat: float, eps: float
) -> tuple[float, float]:
    """Regularised Coulomb friction of one track contact, with a friction ellipse.

    f = -N (mu_long s_x, mu_lat s_y) / sqrt(s_x^2 + s_y^2 + v_eps^2) (REFERENCES.md, the
    per-contact recipe, step 3). It opposes the slip componentwise and its magnitude
    stays below max(mu_long, mu_lat) N, approaching the ellipse as the slip grows.

    Args:
        slip_x: slip of the belt over the ground along the track [m/s].
        slip_y: slip across the track [m/s].
        load_n: normal load N of the contact [N].
        mu_long: longitudinal friction coefficient [-].
        mu_lat: lateral friction coefficient [-].
        eps: regularising slip speed v_eps [m/s].

    Returns:
        The friction force (f_x, f_y) on the robot, in the body frame [N].

    >>> fx, fy = contact_friction(1.0, 0.0, 2.0, 0.8, 0.8, 1e-6)
    >>> round(fx, 6), fy
    (-1.6, -0.0)

    """
    g = load_n / math.sqrt(slip_x * slip_x + slip_y * slip_y + eps * eps)
    return -mu_long * slip_x * g, -mu_lat * slip_y * g


def rolling_resistance(v_x: float, load_n: float, coeff: float, eps: float) -> float:
    """Return the rolling resistance along the track, -f_r N tanh(v_x / v_eps) [N].

    Args:
        v_x: velocity of the contact point along the track (not the slip) [m/s].
        load_n: normal load [N].
        coeff: rolling resistance coefficient f_r [-].
        eps: regularising speed v_eps [m/s].

    """
    return -coeff * load_n * math.tanh(v_x / eps)


def bump_height(rho: float, radius: float, height: float) -> float:
    """Bump profile h(rho) = h cos^2(pi rho / 2R) for rho < R, else 0 [m].

    >>> bump_height(0.0, 0.02, 0.005), bump_height(0.02, 0.02, 0.005) < 1e-20
    (0.005, True)
    """
    if rho >= radius:
        return 0.0
    c = math.cos(0.5 * math.pi * rho / radius)
    return height * c * c


def bump_slope(rho: float, radius: float, height: float) -> float:
    """Magnitude of the bump's slope |dh/drho| = (pi h / 2R) sin(pi rho / R) [-].

    Zero at the centre and at the rim; largest, pi h / 2R, half way out.

    >>> round(bump_slope(0.01, 0.02, 0.005), 6)
    0.392699
    """
    if rho >= radius:
        return 0.0
    return 0.5 * math.pi * height / radius * math.sin(math.pi * rho / radius)


# ----------------------------------------------------------------------- track wrench


def contact_points(spec: RobotSpec) -> list[Contact]:
    """Every track contact of ``spec`` as plain floats (``RobotSpec.contact_layout``).

    The left track's points first, then the right track's, each from front to back as
    the layout lists them.
    """
    layout = spec.contact_layout()
    return [
        (float(x), float(y), int(side), float(load))
        for x, y, side, load in zip(
            layout.x_m, layout.y_m, layout.side, layout.loads_n, strict=True
        )
    ]


def bumps_under_tracks(
    spec: RobotSpec,
    bumps: Sequence[Bump],
    position: tuple[float, float],
    rotation: tuple[float, float],
) -> list[Bump]:
    """The bumps, of those the robot's box overlaps, that can be under a track contact.

    Every contact lies on a track line y = +-c, |x| <= L/2 (body frame); a bump whose
    circle does not reach either line cannot be under one, and the exact per-contact
    path (:func:`track_wrench` with bumps) is needed only for the bumps this returns.
    Leaving the others out changes no contact's result.

    Args:
        spec: the robot.
        bumps: bumps the robot's box overlaps.
        position: the robot's geometric centre (x, y) [m].
        rotation: (cos theta, sin theta) of its heading [-].
    """
    px, py = position
    co, si = rotation
    half, c = 0.5 * spec.track_contact_length_m, spec.half_gauge_m
    near = []
    for bump in bumps:
        dx, dy = bump.x_m - px, bump.y_m - py
        bx, by = co * dx + si * dy, co * dy - si * dx
        radius = bump.radius_m
        if abs(bx) < half + radius and (abs(by - c) < radius or abs(by + c) < radius):
            near.append(bump)
    return near


def bump_contacts(
    contacts: Sequence[Contact],
    bumps: Sequence[Bump],
    position: tuple[float, float],
    rotation: tuple[float, float],
) -> tuple[list[float], list[float], list[tuple[float, float]]]:
    """Loads, grip factors and slope pushes of the contacts while bumps are under the robot.

    A contact inside a bump's circle grips less (``friction_scale``). A track that climbs
    a bump pivots on it: the contact on the bump takes the fraction q = h(rho)/h
    (:func:`bump_height`; 1 on the top) of the rest of that track's load, the track's
    other contacts keep 1 - q of theirs; and the ground's reaction on the bump's contact
    tilts away from the bump's centre by the local slope (:func:`bump_slope`): the jolt.

    Args:
        contacts: the robot's contacts (:func:`contact_points`).
        bumps: the bumps the robot's footprint overlaps.
        position: the robot's geometric centre (x, y) [m] (world frame).
        rotation: (cos theta, sin theta) of the robot's heading [-].

    Returns:
        Per contact: its normal load [N], its friction scale [-] and the push (x, y)
        away from the bump's centre [N] (body frame).
    """
    px, py = position
    co, si = rotation
    loads = [c[3] for c in contacts]
    scales = [1.0] * len(contacts)
    pushes = [(0.0, 0.0)] * len(contacts)
    # Which contacts stand on a bump, how high (as a fraction of its height), and
    # the horizontal unit vector away from its centre (body frame).
    lifted: dict[int, tuple[int, float]] = {}  # side -> (contact, height fraction)
    slopes: dict[int, float] = {}
    for k, (xk, yk, side, _load) in enumerate(contacts):
        for bump in bumps:
            dx = px + co * xk - si * yk - bump.x_m
            dy = py + si * xk + co * yk - bump.y_m
            rho = math.hypot(dx, dy)
            if rho < bump.radius_m:
                scales[k] = bump.friction_scale
                fraction = bump_height(rho, bump.radius_m, bump.height_m) / bump.height_m
                if side not in lifted or fraction > lifted[side][1]:
                    lifted[side] = (k, fraction)
                if rho > 0.0:
                    slopes[k] = bump_slope(rho, bump.radius_m, bump.height_m)
                    pushes[k] = ((co * dx + si * dy) / rho, (-si * dx + co * dy) / rho)
                break
    # A track that climbs a stone pivots on it: the stone's contact takes the
    # fraction q of the rest of the track's load (q = h(rho)/h, 1 on the top),
    # the track's other contacts keep 1 - q of theirs (lost load and traction).
    for side, (top, q) in lifted.items():
        moved = 0.0
        for k, c in enumerate(contacts):
            if c[2] == side and k != top:
                moved += q * loads[k]
                loads[k] *= 1.0 - q
        loads[top] += moved
    for k, slope in slopes.items():
        # The ground's reaction tilts away from the bump's centre: the jolt.
        pushes[k] = (loads[k] * slope * pushes[k][0], loads[k] * slope * pushes[k][1])
    return loads, scales, pushes


def track_wrench(
    spec: RobotSpec,
    contacts: Sequence[Contact],
    vx: float,
    vy: float,
    w: float,
    v_left: float,
    v_right: float,
    bumps: Sequence[Bump] = (),
    position: tuple[float, float] = (0.0, 0.0),
    rotation: tuple[float, float] = (1.0, 0.0),
) -> tuple[float, float, float]:
    """Net track force (body frame) [N] and torque about the CoG [N m], point by point.

    The reference form of the per-contact recipe (module docstring, steps 1 to 4), with
    the bumps under the robot (:func:`bump_contacts`). ``PhysicsBackend`` uses it while
    the footprint overlaps a bump (its ``advance`` inlines the bump-free case) and so does
    ``sandbox.tools.batch``.

    Args:
        spec: the robot.
        contacts: its contacts (:func:`contact_points`).
        vx: body-frame surge of the geometric centre [m/s].
        vy: body-frame sway of the geometric centre [m/s].
        w: yaw rate [rad/s].
        v_left: left belt speed R W_l [m/s].
        v_right: right belt speed R W_r [m/s].
        bumps: the bumps the footprint overlaps (none: flat ground).
        position: the geometric centre (x, y) [m] (world frame; used with bumps).
        rotation: (cos theta, sin theta) of the heading [-] (used with bumps).

    """
    mux, muy, eps = spec.mu_long, spec.mu_lat, spec.slip_epsilon_mps
    f_r = spec.rolling_resistance
    cgx, cgy = spec.com_offset_x_m, spec.com_offset_y_m
    if bumps:
        loads, scales, pushes = bump_contacts(contacts, bumps, position, rotation)
    else:
        loads = [c[3] for c in contacts]
        scales = [1.0] * len(contacts)
        pushes = [(0.0, 0.0)] * len(contacts)
    # contact_friction and rolling_resistance, inlined: this runs every physics step while
    # a bump is under a track.
    eps2, inv_eps, tanh, sqrt = eps * eps, 1.0 / eps, math.tanh, math.sqrt
    fx = fy = tq = 0.0
    for k, (xk, yk, side, _nominal) in enumerate(contacts):
        load = loads[k]
        ux = vx - w * yk
        uy = vy + w * xk
        slip_x = ux - (v_left if side == 0 else v_right)
        g = scales[k] * load / sqrt(slip_x * slip_x + uy * uy + eps2)
        push_x, push_y = pushes[k]
        fkx = -mux * slip_x * g - f_r * load * tanh(ux * inv_eps) + push_x
        fky = -muy * uy * g + push_y
        fx += fkx
        fy += fky
        tq += (xk - cgx) * fky - (yk - cgy) * fkx
    return fx, fy, tq


# --------------------------------------------------------------------------- stability


def stiffness_number(spec: RobotSpec, dt: float) -> float:
    """Stiffness number sigma = lambda_max dt of the explicit friction step [-].

    pymunk integrates the velocity explicitly with the force computed from the previous
    velocity, so a small slip error e evolves as e <- (I - dt M^-1 K) e, where K is the
    slope of the friction and rolling resistance at zero slip,
    K = sum_k (N_k / v_eps) J_k^T diag(mu_long + f_r, mu_lat) J_k, J_k maps the centre of
    mass velocity (v_x, v_y, r) to contact k's velocity, and M = diag(m, m, I).
    Roughly sigma = mu_max g dt / v_eps times the yaw-mode factor m <r_k^2> / I when that
    exceeds 1 (REFERENCES.md: v_eps >~ mu g dt / 2 is the bare stability limit).

    Args:
        spec: the robot.
        dt: physics step [s].

    """
    layout = spec.contact_layout()
    eps = spec.slip_epsilon_mps
    stiff = np.diag([spec.mu_long + spec.rolling_resistance, spec.mu_lat])
    k_mat = np.zeros((3, 3))
    for x, y, load in zip(layout.x_m, layout.y_m, layout.loads_n, strict=True):
        jac = np.array(
            [[1.0, 0.0, -(y - spec.com_offset_y_m)], [0.0, 1.0, x - spec.com_offset_x_m]]
        )
        k_mat += load / eps * jac.T @ stiff @ jac
    inv_sqrt_m = np.diag(1.0 / np.sqrt([spec.mass_kg, spec.mass_kg, spec.moment_of_inertia]))
    eig = np.linalg.eigvalsh(inv_sqrt_m @ k_mat @ inv_sqrt_m)
    return float(eig[-1] * dt)


def check_stability(spec: RobotSpec, dt: float, source: str = "<level>") -> None:
    """Reject a robot whose explicit friction step would ring or diverge.

    Raises:
        LevelError: the stiffness number (:func:`stiffness_number`) exceeds
            ``STIFFNESS_LIMIT``; the message gives the smallest v_eps and the smallest
            physics rate that would pass.

    """
    sigma = stiffness_number(spec, dt)
    if sigma <= STIFFNESS_LIMIT:
        return
    factor = sigma / STIFFNESS_LIMIT
    raise LevelError(
        source,
        "robot.slip_epsilon_mps",
        f"the explicit friction step is unstable: stiffness number {sigma:.2f} "
        f"(about mu g dt / v_eps) exceeds {STIFFNESS_LIMIT}; raise robot.slip_epsilon_mps "
        f"to at least {spec.slip_epsilon_mps * factor:.4g} m/s, or timing.physics_hz to at "
        f"least {factor / dt:.4g} Hz, or lower the friction coefficients",
    )


# ----------------------------------------------------------------------- pymunk space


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
        body = pymunk.Body(
            rock.mass_kg, pymunk.moment_for_circle(rock.mass_kg, 0.0, rock.radius_m)
        )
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


# --------------------------------------------------------------------------- backend


class PhysicsBackend:
    """A pymunk rigid body driven by per-contact track friction (the ``physics`` backend).

    Args:
        level: the level (robot, arena, stones, timing, start pose).
        rng: the backend's random stream (unused: the model is deterministic).

    Raises:
        LevelError: the friction step would be unstable at this physics rate.

    """

    def __init__(self, level: Level, rng: np.random.Generator) -> None:
        self._level = level
        self._rng = rng
        spec = level.robot
        self._spec = spec
        self.dt = 1.0 / level.timing.physics_hz
        check_stability(spec, self.dt)
        self._lag = lag_factor(self.dt, spec.wheel_time_constant_s)
        self._wheel_max = spec.max_wheel_speed_radps

        layout = spec.contact_layout()
        n = spec.contacts_per_track
        xs = [float(x) for x in layout.x_m[:n]]
        loads = [float(f) for f in layout.loads_n]
        self._contacts = contact_points(spec)
        # Both tracks have their points at the same x; keep (x_k, N_left_k, N_right_k).
        self._rows = tuple(zip(xs, loads[:n], loads[n:], strict=True))
        self._load_left = math.fsum(loads[:n])
        self._load_right = math.fsum(loads[n:])
        self._bumps = [s for s in level.stones if isinstance(s, Bump)]
        self._rock_specs = [s for s in level.stones if isinstance(s, Rock)]
        self._last_wrench = (0.0, 0.0, 0.0)
        self.reset(Pose(*level.start_pose_rad))

    # ------------------------------------------------------------------ protocol

    @property
    def physics_steps(self) -> int:
        """Physics steps since the last reset."""
        return self._steps

    @property
    def contacts(self) -> int:
        """Physics steps since the last reset during which the robot touched a wall or rock."""
        return self._contact_steps

    def reset(self, pose: Pose) -> None:
        """Place the robot at rest at ``pose``, wheels stopped, time zero.

        The whole pymunk space is rebuilt (rocks return to their start), so that a run
        after a reset repeats bit for bit.
        """
        self._build_space(pose)
        self._wl = self._wr = 0.0
        self._steps = 0
        self._contact_steps = 0
        self._last_wrench = (0.0, 0.0, 0.0)

    def advance(self, command: WheelSpeeds, steps: int) -> None:
        """Hold ``command`` [rad/s] for ``steps`` physics steps.

        Per step: the wheel loop W += a (W_cmd - W) (``sandbox.sim.drive.lag_factor``), the
        friction of every contact from the body's velocity, one force and one torque,
        ``space.step``. The inner loop is written for speed: constants are hoisted, all the
        points of a track share its longitudinal slip and rolling resistance, points at the
        same x share their lateral slip, and the work per point is one square root.
        """
        if steps <= 0:
            return
        wmax = self._wheel_max
        cmd_l, cmd_r = float(command.left), float(command.right)
        if not (math.isfinite(cmd_l) and math.isfinite(cmd_r)):
            raise ValueError(f"wheel speed command must be finite, got {command}")
        cmd_l = min(wmax, max(-wmax, cmd_l))
        cmd_r = min(wmax, max(-wmax, cmd_r))

        spec = self._spec
        lag, dt = self._lag, self.dt
        radius = spec.wheel_radius_m
        c = spec.half_gauge_m
        cgx, cgy = spec.com_offset_x_m, spec.com_offset_y_m
        mux, muy = spec.mu_long, spec.mu_lat
        eps = spec.slip_epsilon_mps
        eps2, inv_eps = eps * eps, 1.0 / eps
        rr_l = spec.rolling_resistance * self._load_left
        rr_r = spec.rolling_resistance * self._load_right
        arm_l, arm_r = c - cgy, c + cgy  # lever arms of the track forces about the CoG
        rows = self._rows
        body, step = self._body, self._space.step
        on_bumps, touching = self._on_bumps, self._touching
        bumps, contacts = self._bumps, self._contacts
        sqrt, tanh = math.sqrt, math.tanh
        wl, wr = self._wl, self._wr
        contact_steps = self._contact_steps
        fx = fy = tq = 0.0

        for _ in range(steps):
            wl += lag * (cmd_l - wl)
            wr += lag * (cmd_r - wr)
            vwx, vwy = body.velocity
            co, si = body.rotation_vector
            w = body.angular_velocity
            # Body-frame velocity of the geometric centre (pymunk's is the CoG's).
            vx = co * vwx + si * vwy + w * cgy
            vy = co * vwy - si * vwx - w * cgx
            near = (
                bumps_under_tracks(spec, [bumps[i] for i in on_bumps], body.position, (co, si))
                if on_bumps
                else None
            )
            if near:
                fx, fy, tq = track_wrench(
                    spec, contacts, vx, vy, w, radius * wl, radius * wr, near,
                    body.position, (co, si),
                )
            else:
                ul = vx - w * c  # along-track velocity of the left track's points
                ur = vx + w * c
                sxl = ul - radius * wl  # longitudinal slip, shared along a track
                sxr = ur - radius * wr
                al = sxl * sxl + eps2
                ar = sxr * sxr + eps2
                gl = gr = hy = hm = 0.0
                for xk, nlk, nrk in rows:
                    sy = vy + w * xk  # lateral slip, the same on both tracks
                    q = sy * sy
                    g = nlk / sqrt(al + q)
                    h = nrk / sqrt(ar + q)
                    gl += g
                    gr += h
                    g = (g + h) * sy
                    hy += g
                    hm += g * xk
                fl = -mux * sxl * gl - rr_l * tanh(ul * inv_eps)
                fr = -mux * sxr * gr - rr_r * tanh(ur * inv_eps)
                fx = fl + fr
                fy = -muy * hy
                tq = -muy * hm - cgx * fy - arm_l * fl + arm_r * fr
            body.force = (co * fx - si * fy, si * fx + co * fy)
            body.torque = tq
            step(dt)
            if touching:
                contact_steps += 1

        self._wl, self._wr = wl, wr
        self._steps += steps
        self._contact_steps = contact_steps
        self._last_wrench = (fx, fy, tq)

    def state(self) -> RobotState:
        """Return the current true state; the twist is that of the geometric centre."""
        return robot_state(self._body, self._spec, self._steps * self.dt,
                           WheelSpeeds(self._wl, self._wr))

    def rock_poses(self) -> list[Pose]:
        """Return the rocks' current poses, in the order of the level's stone list."""
        return rock_poses(self._rock_specs, self._rock_bodies)

    # ------------------------------------------------------------------ extras

    @property
    def spec(self) -> RobotSpec:
        """The robot."""
        return self._spec

    @property
    def last_wrench(self) -> tuple[float, float, float]:
        """Track force (f_x, f_y) [N] (body frame) and torque [N m] of the last step.

        The torque is about the centre of mass; this is what the last ``advance`` applied.
        """
        return self._last_wrench

    def _wrench(
        self, vx: float, vy: float, w: float, v_left: float, v_right: float
    ) -> tuple[float, float, float]:
        """Net track force (body frame) [N] and torque about the CoG [N m], point by point.

        :func:`track_wrench` with the bumps the footprint overlaps now; used while it
        overlaps one (``advance`` inlines the flat case) and by the tests.

        Args:
            vx: body-frame surge of the geometric centre [m/s].
            vy: body-frame sway of the geometric centre [m/s].
            w: yaw rate [rad/s].
            v_left: left belt speed R W_l [m/s].
            v_right: right belt speed R W_r [m/s].

        """
        body = self._body
        return track_wrench(
            self._spec, self._contacts, vx, vy, w, v_left, v_right,
            [self._bumps[i] for i in self._on_bumps], body.position, body.rotation_vector,
        )

    def _build_space(self, pose: Pose) -> None:
        space = new_space()
        body, _shape = add_robot(space, self._spec, pose)
        add_walls(space, self._level.arena)

        rock_bodies: list[pymunk.Body | None] = []
        bump_index: dict[pymunk.Shape, int] = {}
        for stone in self._level.stones:
            if isinstance(stone, Rock):
                rock_bodies.append(add_rock(space, stone)[0])
            else:
                bump_index[add_bump_sensor(space, stone)] = len(bump_index)  # into self._bumps

        # Closures over this space's own lists: a discarded space that reports its last
        # separations while being freed cannot touch the next space's bookkeeping.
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
        space.on_collision(COLLISION_ROBOT, COLLISION_BUMP, begin=bump_begin,
                           separate=bump_separate)

        self._space, self._body = space, body
        self._rock_bodies = rock_bodies
        self._touching, self._on_bumps = touching, on_bumps

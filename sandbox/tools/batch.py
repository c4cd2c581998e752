"""Batch physics: many robots in one pymunk space, their track friction computed at once.

:class:`BatchPhysics` is the ``physics`` backend (``sandbox.backends.physics``) for R
robots at a time. Every robot is its own pymunk body in one shared space; shape filters
keep robots from colliding with each other (they may overlap freely, as runs of the
same level with different seeds do), and each robot has its own copy of its level's
movable rocks. Per physics step the state of every body is read with one
``pymunk.batch`` call, the friction of every robot's contacts is computed with numpy,
vectorised over robots (a robot whose footprint is near a bump takes its own contacts),
and the forces are written back with one call. The arithmetic is the physics backend's
own functions (``sandbox.backends.physics.friction``, written once for floats and for
arrays), so each robot follows the path a single-robot
:class:`~sandbox.backends.physics.PhysicsBackend` run would, bit for bit.

Levels in one batch may differ in the robot (friction, mass, geometry, wheel loop), the
start pose and the stones, but must share the arena, the physics rate and the number of
contact points per track.

:func:`run_batch` runs a controller on every robot in lockstep and returns the same
results :func:`sandbox.sim.runner.run_level` would; ``skidsteer sweep --batch N`` uses it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pymunk
import pymunk.batch as pmb
from numpy.typing import ArrayLike, NDArray

from sandbox.backends import RobotState
from sandbox.backends.physics import (
    COLLISION_BUMP,
    COLLISION_ROBOT,
    COLLISION_ROCK,
    COLLISION_WALL,
    RELINEARISATIONS,
    SETTLED_MPS,
    ContactTerms,
    FlatTrack,
    Layout,
    StepSums,
    add_bump_sensor,
    add_robot,
    add_rock,
    add_walls,
    contact_terms,
    flat_sums,
    flat_tracks,
    implicit_wrench,
    new_space,
    non_robot_shape,
    pose_terms,
    relinearisation_gap,
    robot_coefficients,
    robot_state,
    rock_poses,
    step_sums,
)
from sandbox.backends.physics.motors import (
    MotorConstants,
    TrackDrive,
    belt_row,
    belt_speed,
    couple,
    drive_begin,
    drive_end,
    motor_constants,
    track_levers,
    voltage_mode,
)
from sandbox.world.errors import LevelError
from sandbox.world.level import Bump, Level, Rock
from sandbox.world.terrain import TerrainMap
from sandbox.world.types import Pose, WheelSpeeds

if TYPE_CHECKING:
    from sandbox.sim.runner import RunResult

FloatArray = NDArray[np.float64]

_ROBOT_CATEGORY = 0b1
"""Shape-filter category of the robots; their mask leaves it out, so robots never collide."""

_READ = pmb.BodyFields.ANGLE | pmb.BodyFields.POSITION | pmb.BodyFields.VELOCITY | (
    pmb.BodyFields.ANGULAR_VELOCITY
)
_WRITE = pmb.BodyFields.FORCE | pmb.BodyFields.TORQUE


@dataclass(frozen=True, slots=True)
class _Params:
    """Per-robot constants, each an (R,) array; ``flat`` holds one contact per entry."""

    eps2: FloatArray
    radius: FloatArray
    motor: MotorConstants
    lever_l: FloatArray
    lever_r: FloatArray
    wmax: FloatArray
    mass: FloatArray
    inertia: FloatArray
    flat: list[ContactTerms]
    tracks: tuple[FlatTrack, ...]


def _check_compatible(levels: Sequence[Level]) -> None:
    first = levels[0]
    for i, level in enumerate(levels[1:], start=1):
        for what, a, b in (
            ("arena", level.arena, first.arena),
            ("timing.physics_hz", level.timing.physics_hz, first.timing.physics_hz),
            ("robot.contacts_per_track", level.robot.contacts_per_track,
             first.robot.contacts_per_track),
        ):
            if a != b:
                raise LevelError(
                    f"<batch level {i}>", what,
                    f"every level of a batch must have the same {what} ({b!r}), got {a!r}",
                )


class BatchPhysics:
    """R robots of the ``physics`` backend in one pymunk space.

    Args:
        levels: one level per robot (they must share the arena, the physics rate and
            ``robot.contacts_per_track``).

    Raises:
        LevelError: the levels are not compatible.
    """

    def __init__(self, levels: Sequence[Level]) -> None:
        if not levels:
            raise ValueError("a batch needs at least one level")
        _check_compatible(levels)
        self.levels = list(levels)
        self.n = len(levels)
        self.dt = 1.0 / levels[0].timing.physics_hz
        specs = [lv.robot for lv in levels]

        def col(values: Sequence[float]) -> FloatArray:
            return np.array(values, dtype=np.float64)

        layouts = [Layout(s) for s in specs]
        # Each robot's flat-ground contacts, exactly as its physics backend builds them,
        # regrouped contact by contact into arrays over robots.
        flats = [contact_terms(s, lay, *robot_coefficients(s, len(lay.loads)))
                 for s, lay in zip(specs, layouts, strict=True)]
        flat = [
            ContactTerms(
                col([f[k].a for f in flats]), col([f[k].b for f in flats]), flats[0][k].side,
                col([f[k].n_mu_long for f in flats]), col([f[k].n_mu_lat for f in flats]),
                col([f[k].n_roll for f in flats]), col([f[k].push_x for f in flats]),
                col([f[k].push_y for f in flats]),
            )
            for k in range(len(flats[0]))
        ]
        eps = col([s.slip_epsilon_mps for s in specs])
        self._p = _Params(
            eps2=eps * eps,
            radius=col([s.wheel_radius_m for s in specs]),
            motor=MotorConstants(*(col(list(v)) for v in zip(
                *(motor_constants(s, self.dt) for s in specs), strict=True))),
            lever_l=col([track_levers(s)[0] for s in specs]),
            lever_r=col([track_levers(s)[1] for s in specs]),
            wmax=col([s.max_wheel_speed_radps for s in specs]),
            mass=col([s.mass_kg for s in specs]),
            inertia=col([s.moment_of_inertia for s in specs]),
            flat=flat,
            tracks=flat_tracks(flat),
        )
        self._specs = specs
        self._layouts = layouts
        self._coefficients = [robot_coefficients(s, len(lay.loads))
                              for s, lay in zip(specs, layouts, strict=True)]
        self._bumps = [[s for s in lv.stones if isinstance(s, Bump)] for lv in levels]
        self._terrains = [TerrainMap.from_level(lv) for lv in levels]

        self._rock_specs = [[s for s in lv.stones if isinstance(s, Rock)] for lv in levels]
        self._read = pmb.Buffer()
        self.reset()

    # ------------------------------------------------------------------ state

    @property
    def physics_steps(self) -> int:
        """Physics steps since the last reset (the same for every robot)."""
        return self._steps

    @property
    def contacts(self) -> NDArray[np.int64]:
        """Per robot: physics steps since the reset during which it touched a wall or rock."""
        return self._contact_steps.copy()

    def reset(self, poses: Sequence[Pose] | None = None) -> None:
        """Put every robot at rest at its level's start (or at ``poses``), time zero.

        The space is rebuilt, so that a run after a reset repeats bit for bit.
        """
        if poses is None:
            poses = [Pose(*lv.start_pose_rad) for lv in self.levels]
        if len(poses) != self.n:
            raise ValueError(f"expected {self.n} poses, got {len(poses)}")
        self._build_space(poses)
        self._wl = np.zeros(self.n)
        self._wr = np.zeros(self.n)
        zero = np.zeros(self.n)
        self._drive_l = self._drive_r = TrackDrive(zero, zero, zero)
        self._modes = (zero, zero)
        self._steps = 0
        self._contact_steps = np.zeros(self.n, dtype=np.int64)
        self._refresh()

    def poses(self) -> FloatArray:
        """Every robot's pose as an (R, 3) array of x [m], y [m], theta [rad] (unwrapped)."""
        s = self._snap
        return np.column_stack([s[:, 1], s[:, 2], s[:, 0]])

    def wheel_speeds(self) -> FloatArray:
        """Actual wheel speeds after the wheel loop, (R, 2): left, right [rad/s]."""
        return np.column_stack([self._wl, self._wr])

    def state(self, i: int) -> RobotState:
        """Robot ``i``'s true state, as ``PhysicsBackend.state`` gives it."""
        return robot_state(self._bodies[i], self._specs[i], self._steps * self.dt,
                           WheelSpeeds(float(self._wl[i]), float(self._wr[i])))

    def rock_poses(self, i: int) -> list[Pose]:
        """Robot ``i``'s rocks, in the order of its level's stone list."""
        return rock_poses(self._rock_specs[i], self._rock_bodies[i])

    def view(self, i: int) -> RobotView:
        """Robot ``i`` as a read-only object with the backend protocol's queries."""
        return RobotView(self, i)

    # ------------------------------------------------------------------ stepping

    def advance(self, left: ArrayLike, right: ArrayLike, steps: int) -> None:
        """Hold every robot's wheel speed command [rad/s] for ``steps`` physics steps.

        Args:
            left: (R,) left wheel commands [rad/s], clipped to each robot's top speed.
            right: (R,) right wheel commands [rad/s].
            steps: physics steps.
        """
        if steps <= 0:
            return
        p = self._p
        cmd_l = np.asarray(left, dtype=np.float64).reshape(self.n)
        cmd_r = np.asarray(right, dtype=np.float64).reshape(self.n)
        if not (np.all(np.isfinite(cmd_l)) and np.all(np.isfinite(cmd_r))):
            raise ValueError("wheel speed commands must be finite")
        cmd_l = np.minimum(p.wmax, np.maximum(-p.wmax, cmd_l))
        cmd_r = np.minimum(p.wmax, np.maximum(-p.wmax, cmd_r))

        n, dt = self.n, self.dt
        motor, radius, mass, inertia = p.motor, p.radius, p.mass, p.inertia
        levers = (p.lever_l, p.lever_r)
        drive_l, drive_r = self._drive_l, self._drive_r
        mode_l, mode_r = self._modes
        minimum, maximum = np.minimum, np.maximum
        space, step = self._space, self._space.step
        read = self._read
        out, out_buf = self._out, self._out_buf
        touching, on_bumps = self._touching, self._on_bumps
        specs, bumps, bodies = self._specs, self._bumps, self._bodies
        layouts, coefficients = self._layouts, self._coefficients
        terrains = self._terrains
        terrain = {i for i, t in enumerate(terrains) if not t.empty}
        contact_steps = self._contact_steps

        for _ in range(steps):
            w0l, w0r = drive_l.speed, drive_r.speed
            ref_l, volts_l = drive_begin(drive_l, cmd_l, motor, dt)
            ref_r, volts_r = drive_begin(drive_r, cmd_r, motor, dt)
            read.clear()
            pmb.get_space_bodies(space, _READ, read)
            snap = np.frombuffer(read.float_buf(), dtype=np.float64).reshape(-1, 6)[:n]
            angle, vwx, vwy, w = snap[:, 0], snap[:, 3], snap[:, 4], snap[:, 5]
            co, si = _cos(angle), _sin(angle)
            vx = co * vwx + si * vwy
            vy = co * vwy - si * vwx
            own = sorted(set(on_bumps) | terrain) if on_bumps else sorted(terrain)
            # A robot whose footprint overlaps a bump (pymunk's sensor test, as in the
            # physics backend) or whose level has terrain patches takes its own
            # contacts, as its physics backend builds them.
            own_terms = [
                pose_terms(specs[i], layouts[i], terrains[i], coefficients[i],
                           [bumps[i][j] for j in on_bumps.get(i, ())],
                           bodies[i].position, bodies[i].rotation_vector)
                for i in own
            ]
            wdt = w * dt
            ct, st = _cos(wdt), _sin(wdt)
            qx, qy = ct * vx + st * vy, ct * vy - st * vx
            # As in the physics backend: body and belts in one implicit step, solved at
            # the start and relinearised at the previous solution's end until it settles;
            # a settled robot keeps its last solution while the others go on.
            px, py, pw, wl, wr = vx, vy, w, w0l, w0r
            lx, ly = qx, qy
            fx = fy = tq = np.zeros(n)
            used_l, used_r = mode_l, mode_r
            active = np.ones(n, dtype=bool)
            for _it in range(RELINEARISATIONS + 1):
                sums = self._sums(px, py, pw, radius * wl, radius * wr, own, own_terms)
                row_l = belt_row(w0l, wl, volts_l, mode_l, sums.belt_left, sums.cond_left,
                                 motor, dt)
                row_r = belt_row(w0r, wr, volts_r, mode_r, sums.belt_right, sums.cond_right,
                                 motor, dt)
                coupled = couple(sums, (*row_l, *row_r), (w0l - wl, w0r - wr), levers,
                                 radius, dt)
                nfx, nfy, ntq = implicit_wrench(coupled, mass, inertia, dt, qx - px, qy - py,
                                                w - pw)
                fx, fy = np.where(active, nfx, fx), np.where(active, nfy, fy)
                tq = np.where(active, ntq, tq)
                ex, ey, ew = qx + dt * nfx / mass, qy + dt * nfy / mass, w + dt * ntq / inertia
                moved = (ex - px, ew - pw)
                nwl = belt_speed(w0l, row_l, sums.cond_left, p.lever_l, moved, radius, dt)
                nwr = belt_speed(w0r, row_r, sums.cond_right, p.lever_r, moved, radius, dt)
                nmode_l = voltage_mode(w0l, nwl, volts_l, mode_l, motor, dt)
                nmode_r = voltage_mode(w0r, nwr, volts_r, mode_r, motor, dt)
                gap = relinearisation_gap(ex, ey, ew, lx, ly, pw) + radius * (
                    abs(nwl - wl) + abs(nwr - wr))
                settled = (gap < SETTLED_MPS) & (nmode_l == mode_l) & (nmode_r == mode_r)
                wl, wr = np.where(active, nwl, wl), np.where(active, nwr, wr)
                used_l, used_r = np.where(active, mode_l, used_l), np.where(active, mode_r, used_r)
                mode_l = np.where(active, nmode_l, mode_l)
                mode_r = np.where(active, nmode_r, mode_r)
                active &= ~settled
                if not active.any():
                    break
                px, py, pw = ex, ey, ew
                lx, ly = ex, ey
            co, si = co * ct - si * st, si * ct + co * st
            out[:n, 0] = co * fx - si * fy
            out[:n, 1] = si * fx + co * fy
            out[:n, 2] = tq
            pmb.set_space_bodies(space, _WRITE, out_buf)
            step(dt)
            hit = touching > 0
            if np.any(hit):
                # As in the physics backend: the belts of a robot at a wall or a rock take
                # their step again against its actual velocity.
                read.clear()
                pmb.get_space_bodies(space, _READ, read)
                snap = np.frombuffer(read.float_buf(), dtype=np.float64).reshape(-1, 6)[:n]
                angle, vwx, vwy = snap[:, 0], snap[:, 3], snap[:, 4]
                co, si = _cos(angle), _sin(angle)
                sums = self._sums(co * vwx + si * vwy, co * vwy - si * vwx, snap[:, 5].copy(),
                                  radius * w0l, radius * w0r, own, own_terms)
                row_l = belt_row(w0l, w0l, volts_l, mode_l, sums.belt_left, sums.cond_left,
                                 motor, dt)
                row_r = belt_row(w0r, w0r, volts_r, mode_r, sums.belt_right,
                                 sums.cond_right, motor, dt)
                held = (0.0, 0.0)
                wl = np.where(hit, belt_speed(w0l, row_l, sums.cond_left, p.lever_l, held,
                                              radius, dt), wl)
                wr = np.where(hit, belt_speed(w0r, row_r, sums.cond_right, p.lever_r, held,
                                              radius, dt), wr)
                used_l = np.where(hit, mode_l, used_l)
                used_r = np.where(hit, mode_r, used_r)
                mode_l = np.where(hit, voltage_mode(w0l, wl, volts_l, mode_l, motor, dt), mode_l)
                mode_r = np.where(hit, voltage_mode(w0r, wr, volts_r, mode_r, motor, dt), mode_r)
            drive_l, _ = drive_end(drive_l, ref_l, wl, volts_l, used_l, motor, dt, minimum,
                                   maximum)
            drive_r, _ = drive_end(drive_r, ref_r, wr, volts_r, used_r, motor, dt, minimum,
                                   maximum)
            contact_steps += hit

        self._drive_l, self._drive_r = drive_l, drive_r
        self._modes = (mode_l, mode_r)
        self._wl, self._wr = drive_l.speed, drive_r.speed
        self._steps += steps
        self._refresh()

    def _sums(
        self,
        vx: FloatArray,
        vy: FloatArray,
        w: FloatArray,
        vl: FloatArray,
        vr: FloatArray,
        own: list[int],
        own_terms: list[list[ContactTerms] | None],
    ) -> StepSums:
        """Every robot's contact sums: flat ground on arrays, the ``own`` robots one by one.

        An ``own`` robot whose contacts are the flat ground's after all (``None``) keeps
        its flat sums.
        """
        p = self._p
        sums = flat_sums(vx, vy, w, vl, vr, p.eps2, p.tracks, np.sqrt, np.zeros(self.n))
        if not any(t is not None for t in own_terms):
            return sums
        columns = [np.array(v, dtype=np.float64) for v in sums]
        for i, terms in zip(own, own_terms, strict=True):
            if terms is None:
                continue
            one = step_sums(float(vx[i]), float(vy[i]), float(w[i]), float(vl[i]),
                            float(vr[i]), float(p.eps2[i]), terms, math.sqrt, 0.0)
            for column, value in zip(columns, one, strict=True):
                column[i] = value
        return StepSums(*columns)

    def _refresh(self) -> None:
        """Read every robot's (angle, x, y, vx, vy, w) for ``poses`` and views."""
        self._read.clear()
        pmb.get_space_bodies(self._space, _READ, self._read)
        self._snap = np.frombuffer(self._read.float_buf(), dtype=np.float64).reshape(-1, 6)[
            self._robot_records
        ].copy()

    # ------------------------------------------------------------------ the space

    def _build_space(self, poses: Sequence[Pose]) -> None:
        space = new_space()
        robot_filter = pymunk.ShapeFilter(
            categories=_ROBOT_CATEGORY, mask=pymunk.ShapeFilter.ALL_MASKS() ^ _ROBOT_CATEGORY
        )
        owner: dict[pymunk.Shape, frozenset[int]] = {}
        bodies = []
        for i, (spec, pose) in enumerate(zip(self._specs, poses, strict=True)):
            body, shape = add_robot(space, spec, pose, robot_filter)
            owner[shape] = frozenset((i,))
            bodies.append(body)
        add_walls(space, self.levels[0].arena)

        # Immovable rocks are shared by the robots whose levels have them; movable rocks
        # are copied per robot, and collisions across owners are ignored.
        static_rocks: dict[tuple[float, float, float], pymunk.Shape] = {}
        rock_bodies: list[list[pymunk.Body | None]] = []
        for i, rocks in enumerate(self._rock_specs):
            mine: list[pymunk.Body | None] = []
            for rock in rocks:
                if rock.mass_kg == 0.0:
                    key = (rock.x_m, rock.y_m, rock.radius_m)
                    shared = static_rocks.get(key)
                    if shared is None:
                        shared = add_rock(space, rock)[1]
                        static_rocks[key] = shared
                        owner[shared] = frozenset()
                    owner[shared] = owner[shared] | {i}
                    mine.append(None)
                else:
                    rock_body, rock_shape = add_rock(space, rock)
                    owner[rock_shape] = frozenset((i,))
                    mine.append(rock_body)
            rock_bodies.append(mine)

        # Bump sensors, shared by the robots whose levels have the same bump; a robot's
        # overlaps are listed by its own level's bump index, in the order they began.
        bump_owner: dict[pymunk.Shape, dict[int, int]] = {}
        sensors: dict[tuple[float, float, float], pymunk.Shape] = {}
        for i, bumps in enumerate(self._bumps):
            for j, bump in enumerate(bumps):
                key = (bump.x_m, bump.y_m, bump.radius_m)
                sensor = sensors.get(key)
                if sensor is None:
                    sensor = add_bump_sensor(space, bump)
                    sensors[key] = sensor
                    bump_owner[sensor] = {}
                bump_owner[sensor].setdefault(i, j)

        touching = np.zeros(self.n, dtype=np.int64)
        # Robot -> its overlapped bumps (indices into its level's bumps, in the order the
        # overlaps began), for the robots that overlap one.
        bump_lists: list[list[int]] = [[] for _ in range(self.n)]
        on_bumps: dict[int, list[int]] = {}

        def robot_of(arbiter: pymunk.Arbiter) -> int:
            a, b = arbiter.shapes
            return next(iter(owner[a if a.collision_type == COLLISION_ROBOT else b]))

        def wall_begin(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
            touching[robot_of(arbiter)] += 1

        def wall_separate(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
            touching[robot_of(arbiter)] -= 1

        def rock_begin(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
            robot = robot_of(arbiter)
            if robot in owner[non_robot_shape(arbiter)]:
                touching[robot] += 1
            else:
                arbiter.process_collision = False  # another robot's rock: ignored until apart

        def rock_separate(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
            robot = robot_of(arbiter)
            if robot in owner[non_robot_shape(arbiter)]:
                touching[robot] -= 1

        def rocks_begin(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
            a, b = arbiter.shapes
            if not owner[a] & owner[b]:
                arbiter.process_collision = False

        def bump_begin(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
            robot = robot_of(arbiter)
            index = bump_owner[non_robot_shape(arbiter)].get(robot)
            if index is not None:
                bump_lists[robot].append(index)
                on_bumps[robot] = bump_lists[robot]

        def bump_separate(arbiter: pymunk.Arbiter, _space: pymunk.Space, _data: object) -> None:
            robot = robot_of(arbiter)
            index = bump_owner[non_robot_shape(arbiter)].get(robot)
            mine = bump_lists[robot]
            if index is not None and index in mine:
                mine.remove(index)
                if not mine:
                    on_bumps.pop(robot, None)

        space.on_collision(COLLISION_ROBOT, COLLISION_BUMP, begin=bump_begin,
                           separate=bump_separate)
        space.on_collision(COLLISION_ROBOT, COLLISION_WALL, begin=wall_begin,
                           separate=wall_separate)
        space.on_collision(COLLISION_ROBOT, COLLISION_ROCK, begin=rock_begin,
                           separate=rock_separate)
        space.on_collision(COLLISION_ROCK, COLLISION_ROCK, begin=rocks_begin)

        # Where each robot's record lies in pymunk's body iteration order.
        ids = pmb.Buffer()
        pmb.get_space_bodies(space, pmb.BodyFields.BODY_ID, ids)
        order = {int(body_id): k for k, body_id in
                 enumerate(np.frombuffer(ids.int_buf(), dtype=np.int64))}
        records = np.array([order[b.id] for b in bodies], dtype=np.intp)
        if not np.array_equal(records, np.arange(self.n)):  # pragma: no cover - pymunk order
            raise RuntimeError("pymunk does not list the robots' bodies first, in order")
        self._out = np.zeros((len(order), 3), dtype=np.float64)
        self._out_buf = pmb.Buffer()
        self._out_buf.set_float_buf(self._out)
        self._space, self._bodies = space, bodies
        self._robot_records = records
        self._rock_bodies = rock_bodies
        self._touching = touching
        self._on_bumps = on_bumps


def _cos(x: FloatArray) -> FloatArray:
    """``cos`` element by element with the C library's ``math.cos``, as pymunk computes it.

    numpy's SIMD versions may differ from it in the last bit.
    """
    return np.fromiter(map(math.cos, x.tolist()), np.float64, x.size)


def _sin(x: FloatArray) -> FloatArray:
    """``sin`` element by element with ``math.sin`` (see :func:`_cos`)."""
    return np.fromiter(map(math.sin, x.tolist()), np.float64, x.size)


class RobotView:
    """One robot of a :class:`BatchPhysics`, with the queries of the backend protocol.

    ``advance`` and ``reset`` belong to the batch: a view that is asked to advance raises.
    """

    def __init__(self, batch: BatchPhysics, index: int) -> None:
        self.batch = batch
        self.index = index

    @property
    def physics_steps(self) -> int:
        """Physics steps since the batch's reset."""
        return self.batch.physics_steps

    @property
    def contacts(self) -> int:
        """Physics steps during which this robot touched a wall or rock."""
        return int(self.batch._contact_steps[self.index])

    def reset(self, pose: Pose) -> None:
        """Not for a single robot of a batch."""
        raise RuntimeError("reset the whole batch with BatchPhysics.reset")

    def advance(self, command: WheelSpeeds, steps: int) -> None:
        """Not for a single robot of a batch."""
        raise RuntimeError("advance the whole batch with BatchPhysics.advance")

    def state(self) -> RobotState:
        """This robot's true state."""
        return self.batch.state(self.index)

    def rock_poses(self) -> list[Pose]:
        """This robot's rocks."""
        return self.batch.rock_poses(self.index)


# ------------------------------------------------------------------------ closed loop


def run_batch(
    levels: Sequence[Level],
    controller: str,
    *,
    params: dict[str, Any] | None = None,
    seeds: Sequence[int] | None = None,
    duration_s: float | None = None,
    level_file: str | None = None,
) -> list[RunResult]:
    """Run ``controller`` on every level in lockstep on one :class:`BatchPhysics`.

    Each robot has its own controller, reference, sensor and log, built and seeded as
    :class:`~sandbox.sim.simulation.Simulation` builds them, and its summary is the one
    :func:`sandbox.sim.runner.run_level` would write for the same level and seed on the
    ``physics`` backend (to round-off in the friction sums). A controller that raises or
    returns a bad command stops its own robot (its summary holds the ``error``); the
    others go on.

    Args:
        levels: one level per robot (compatible as :class:`BatchPhysics` requires, and
            with the same timing).
        controller: a controller spec (``controllers.make_controller``).
        params: controller parameters on top of each level's.
        seeds: one seed per robot (None: each level's own).
        duration_s: run length for every robot, or None for the levels' (equal) duration.
        level_file: recorded in the summaries.

    Returns:
        One :class:`~sandbox.sim.runner.RunResult` per robot, in order (its ``sim`` holds the
        log; ``sandbox.sim.runner.write_outputs`` writes it as ``run_level`` does).
    """
    import time

    from controllers import controller_params, make_controller
    from sandbox.sim.runner import RunResult, controller_parameters, make_summary
    from sandbox.sim.simulation import Simulation, command_to_wheels

    timings = {(lv.timing.control_hz, lv.timing.duration_s if duration_s is None else duration_s)
               for lv in levels}
    if len(timings) != 1:
        raise LevelError("<batch>", "timing", "every level of a batch needs the same control "
                         "rate and duration")
    seeds = [lv.seed for lv in levels] if seeds is None else list(seeds)
    if len(seeds) != len(levels):
        raise ValueError(f"expected {len(levels)} seeds, got {len(seeds)}")
    try:
        batch = BatchPhysics(levels)
    except LevelError as exc:  # name the level's file, as run_level does
        if exc.source == "<level>" and level_file:
            raise LevelError(level_file, exc.key, exc.problem) from None
        raise
    sims: list[Simulation] = []
    ctrls = []
    for i, (level, seed) in enumerate(zip(levels, seeds, strict=True)):
        # A kinematic Simulation is cheap to build; its backend is swapped for the batch's
        # view of robot i, and it is reset again to observe that robot.
        sim = Simulation(level, backend="kinematic", seed=seed, duration_s=duration_s)
        sim.backend = batch.view(i)
        sim.backend_name = "physics"
        _observe(sim)
        ctrl = make_controller(controller, controller_parameters(level, controller, params))
        ctrl.reset(level.robot, sim.rng.controller)
        sims.append(sim)
        ctrls.append(ctrl)

    n = len(levels)
    substeps = sims[0].substeps
    errors: list[str | None] = [None] * n
    stopped_contacts: dict[int, int] = {}
    running = np.ones(n, dtype=bool)
    left, right = np.zeros(n), np.zeros(n)
    start = time.perf_counter()
    while running.any() and not sims[0].done:
        for i in np.flatnonzero(running).tolist():
            sim, ctrl = sims[i], ctrls[i]
            try:
                command = ctrl.control(sim.observation)
            except Exception as exc:  # a user's controller may raise anything
                errors[i] = f"controller {controller!r} raised at t = {sim.time:.3f} s: {exc!r}"
                running[i] = False
                stopped_contacts[i] = int(batch.contacts[i])
                continue
            try:
                wheels = command_to_wheels(command, sim.level)
            except ValueError as exc:
                errors[i] = f"controller {controller!r} at t = {sim.time:.3f} s: {exc}"
                running[i] = False
                stopped_contacts[i] = int(batch.contacts[i])
                continue
            _log_step(sim, wheels)
            left[i], right[i] = wheels.left, wheels.right
        # Stopped robots get zero commands (they stay in the space but are not logged).
        left[~running] = 0.0
        right[~running] = 0.0
        batch.advance(left, right, substeps)
        for i in np.flatnonzero(running).tolist():
            sims[i]._k += 1
            _observe(sims[i])
    wall = time.perf_counter() - start
    results = []
    for i, (sim, ctrl) in enumerate(zip(sims, ctrls, strict=True)):
        summary = make_summary(sim, controller, controller_params(ctrl), wall / n, errors[i],
                               level_file)
        # A stopped robot's physics went on (commanded to rest); report its run's figures.
        summary["physics_steps"] = sim.step_index * substeps
        if i in stopped_contacts:
            summary["contact_steps"] = stopped_contacts[i]
        results.append(RunResult(summary, sim))
    return results


def _observe(sim: Any) -> None:
    """Refresh a batch member's observation (``Simulation._observe``) after the batch moved."""
    sim._observe()


def _log_step(sim: Any, wheels: WheelSpeeds) -> None:
    """Log one control step of a batch member as ``Simulation.step`` does, without advancing."""
    from sandbox.sim.log import reading_columns
    from sandbox.world.types import TrackingError, wrap_angle

    state, ref, reading = sim._state, sim._reference, sim._reading
    pose = state.pose
    err = TrackingError.between(pose, ref.pose)
    sim.log.append(
        (
            sim.time, pose.x, pose.y, pose.theta,
            reading.pose.x, reading.pose.y, reading.pose.theta,
            float(reading.fresh), float(reading.detected),
            ref.x, ref.y, ref.theta,
            err.e1, err.e2, wrap_angle(err.e3),
            wheels.left, wheels.right,
            state.wheels.left, state.wheels.right,
            state.twist.u, state.twist.v, state.twist.r,
            float(sim.backend.contacts),
            *reading_columns(reading),
        ),
        "controller",
    )

"""Batch physics: R robots of the ``physics`` backend, each in its own world, stepped at once.

Every robot has its own :class:`~sandbox.tools.batch.world.World` (its pymunk space with its
walls, rocks and bump sensors, built as the ``physics`` backend builds one), so worlds never
interact and no shape of one world is ever paired with a shape of another. While a robot
is clear of everything in its world (checked before every ``advance`` with the distance it
can travel in it), its bare body lives in one shared space instead, which pymunk steps in
one call for all of them; near a wall, rock or bump it steps in its own world. Per physics
step the state of every shared body is read with one ``pymunk.batch`` call, the friction
step of every robot is computed with the physics backend's own functions on arrays
(``sandbox.tools.batch.friction``) and written back with one call. So each robot follows
the path a single-robot :class:`~sandbox.backends.physics.PhysicsBackend` run follows, bit
for bit, and the cost per robot does not grow with the number of robots.

A batch of fewer than ``VECTOR_MIN_ROBOTS`` robots steps each robot with its own
:class:`~sandbox.backends.physics.PhysicsBackend` instead: numpy's cost per call outweighs
its gain on so few robots, and a batch of one then costs what one robot costs.

Robots of one batch may run different levels (robot, arena, stones, start), but must share
the physics rate and the number of contact points per track. A robot can be reset (to a
new level, too) on its own: :meth:`BatchPhysics.reset_robot`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pymunk.batch as pmb
from numpy.typing import ArrayLike, NDArray

from sandbox.backends import RobotState
from sandbox.backends.physics import (
    ContactTerms,
    Layout,
    PhysicsBackend,
    new_space,
    pose_terms,
    robot_coefficients,
    robot_state,
)
from sandbox.tools.batch.friction import Constants, Drives, batch_step
from sandbox.tools.batch.world import CLEARANCE_M, Obstacles, World, check_compatible
from sandbox.world.level import Level
from sandbox.world.terrain import TerrainMap
from sandbox.world.types import Pose, WheelSpeeds

FloatArray = NDArray[np.float64]

_READ = (
    pmb.BodyFields.ANGLE
    | pmb.BodyFields.POSITION
    | pmb.BodyFields.VELOCITY
    | (pmb.BodyFields.ANGULAR_VELOCITY)
)
_WRITE = pmb.BodyFields.FORCE | pmb.BodyFields.TORQUE

VECTOR_MIN_ROBOTS = 8
"""Smallest batch stepped with numpy; smaller ones step one ``PhysicsBackend`` per robot."""


class BatchPhysics:
    """R robots of the ``physics`` backend, each in its own world (module docstring).

    Args:
        levels: one level per robot (they must share the physics rate and
            ``robot.contacts_per_track``).
        vectorize: step with numpy (True) or one backend per robot (False); None: numpy
            from ``VECTOR_MIN_ROBOTS`` robots on. Both give the same bits.

    Raises:
        LevelError: the levels are not compatible.
    """

    def __init__(self, levels: Sequence[Level], *, vectorize: bool | None = None) -> None:
        if not levels:
            raise ValueError("a batch needs at least one level")
        check_compatible(levels)
        self.levels = list(levels)
        self.n = len(levels)
        self.dt = 1.0 / levels[0].timing.physics_hz
        self._k = Constants.of([lv.robot for lv in levels], self.dt)
        self._own = [_OwnContacts(lv) for lv in levels]
        self._read = pmb.Buffer()
        self._ids = pmb.Buffer()
        self._shared = new_space()
        self._worlds: list[World] = []
        self._free: list[int] = []
        self._snap = np.zeros((self.n, 6))
        self._wl = np.zeros(self.n)
        self._wr = np.zeros(self.n)
        self._drives = Drives(self.n)
        self._robot_steps = np.zeros(self.n, dtype=np.int64)
        self._contact_steps = np.zeros(self.n, dtype=np.int64)
        self.vectorized = self.n >= VECTOR_MIN_ROBOTS if vectorize is None else vectorize
        self._backends: list[PhysicsBackend] = []
        self.reset()

    # ------------------------------------------------------------------ state

    @property
    def physics_steps(self) -> int:
        """Physics steps since the last :meth:`reset` of the whole batch."""
        return self._steps

    @property
    def contacts(self) -> NDArray[np.int64]:
        """Per robot: physics steps since its reset during which it touched a wall or rock."""
        if not self.vectorized:
            return np.array([b.contacts for b in self._backends], dtype=np.int64)
        return self._contact_steps.copy()

    @property
    def robot_steps(self) -> NDArray[np.int64]:
        """Per robot: physics steps since its own reset."""
        if not self.vectorized:
            return np.array([b.physics_steps for b in self._backends], dtype=np.int64)
        return self._robot_steps.copy()

    @property
    def in_world(self) -> NDArray[np.bool_]:
        """Per robot: whether it is stepped in its own world now (near something)."""
        if not self.vectorized:
            return np.ones(self.n, dtype=bool)
        return np.array([w.inside for w in self._worlds])

    def reset(self, poses: Sequence[Pose] | None = None) -> None:
        """Put every robot at rest at its level's start (or at ``poses``), time zero.

        Every world is rebuilt, so that a run after a reset repeats bit for bit.
        """
        if poses is None:
            poses = [Pose(*lv.start_pose_rad) for lv in self.levels]
        if len(poses) != self.n:
            raise ValueError(f"expected {self.n} poses, got {len(poses)}")
        self._steps = 0
        if not self.vectorized:
            self._backends = [_backend(level) for level in self.levels]
            for backend, pose in zip(self._backends, poses, strict=True):
                backend.reset(pose)
            return
        self._shared = new_space()
        self._free = []
        self._worlds = [World(level, pose) for level, pose in zip(self.levels, poses, strict=True)]
        self._obstacles = Obstacles(self._worlds)
        self._wl[:] = 0.0
        self._wr[:] = 0.0
        self._drives = Drives(self.n)
        self._robot_steps[:] = 0
        self._contact_steps[:] = 0
        self._refresh()

    def reset_robot(self, i: int, level: Level | None = None, pose: Pose | None = None) -> None:
        """Put robot ``i`` at rest at its level's start (or ``pose``), its own time zero.

        Args:
            i: the robot.
            level: a new level for it (same physics rate and contacts per track).
            pose: where it starts (None: its level's start).
        """
        if level is not None:
            check_compatible([level], self.levels[0])
            self.levels[i] = level
            self._k.set_row(i, level.robot, self.dt)
            self._own[i] = _OwnContacts(level)
        level = self.levels[i]
        start = Pose(*level.start_pose_rad) if pose is None else pose
        if not self.vectorized:
            self._backends[i] = _backend(level)
            self._backends[i].reset(start)
            return
        old = self._worlds[i]
        if not old.inside:
            self._shared.remove(old.body)
            self._free.remove(i)
            self._read_order()
        self._worlds[i] = World(level, start)
        if level is not old.level:
            self._obstacles = Obstacles(self._worlds)
        self._wl[i] = self._wr[i] = 0.0
        self._drives.zero(i)
        self._robot_steps[i] = 0
        self._contact_steps[i] = 0
        self._refresh()

    def poses(self) -> FloatArray:
        """Every robot's pose as an (R, 3) array of x [m], y [m], theta [rad] (unwrapped)."""
        if not self.vectorized:
            return np.array([tuple(b.state().pose) for b in self._backends], dtype=np.float64)
        s = self._snap
        return np.column_stack([s[:, 1], s[:, 2], s[:, 0]])

    def wheel_speeds(self) -> FloatArray:
        """Actual wheel speeds after the wheel loop, (R, 2): left, right [rad/s]."""
        if not self.vectorized:
            return np.array([tuple(b.state().wheels) for b in self._backends], dtype=np.float64)
        return np.column_stack([self._wl, self._wr])

    def state(self, i: int) -> RobotState:
        """Robot ``i``'s true state, as ``PhysicsBackend.state`` gives it."""
        if not self.vectorized:
            return self._backends[i].state()
        return robot_state(
            self._worlds[i].body,
            self.levels[i].robot,
            int(self._robot_steps[i]) * self.dt,
            WheelSpeeds(float(self._wl[i]), float(self._wr[i])),
        )

    def rock_poses(self, i: int) -> list[Pose]:
        """Robot ``i``'s rocks, in the order of its level's stone list."""
        if not self.vectorized:
            return self._backends[i].rock_poses()
        return self._worlds[i].rock_poses()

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
        k = self._k
        wmax = k["wmax"]
        cmd_l = np.asarray(left, dtype=np.float64).reshape(self.n)
        cmd_r = np.asarray(right, dtype=np.float64).reshape(self.n)
        if not (np.all(np.isfinite(cmd_l)) and np.all(np.isfinite(cmd_r))):
            raise ValueError("wheel speed commands must be finite")
        cmd_l = np.minimum(wmax, np.maximum(-wmax, cmd_l))
        cmd_r = np.minimum(wmax, np.maximum(-wmax, cmd_r))
        if not self.vectorized:
            for backend, wl_cmd, wr_cmd in zip(
                self._backends, cmd_l.tolist(), cmd_r.tolist(), strict=True
            ):
                backend.advance(WheelSpeeds(wl_cmd, wr_cmd), steps)
            self._steps += steps
            return
        self._place(steps)

        n, dt = self.n, self.dt
        worlds = self._worlds
        inside = [i for i in range(n) if worlds[i].inside]
        bodies = [worlds[i].body for i in inside]
        world_steps = [worlds[i].space.step for i in inside]
        terrain = [i for i in range(n) if not self._own[i].terrain.empty]
        free = np.array(self._free, dtype=np.intp)
        shared = self._shared
        read = self._read
        out = np.zeros((len(free), 3))
        out_buf = pmb.Buffer()
        out_buf.set_float_buf(out)
        snap = self._snap
        drives = self._drives
        contact_steps = self._contact_steps
        own_terms = self._own_terms

        for _ in range(steps):
            if len(free):
                read.clear()
                pmb.get_space_bodies(shared, _READ, read)
                snap[free] = np.frombuffer(read.float_buf(), dtype=np.float64).reshape(-1, 6)
            for i, body in zip(inside, bodies, strict=True):
                bx, by = body.position
                bvx, bvy = body.velocity
                snap[i] = (body.angle, bx, by, bvx, bvy, body.angular_velocity)
            own = sorted({*terrain, *(i for i in inside if worlds[i].on_bumps)})
            fx, fy, tq, finish = batch_step(k, snap, drives, cmd_l, cmd_r, dt, own, own_terms)
            for i, body in zip(inside, bodies, strict=True):
                body.force = (float(fx[i]), float(fy[i]))
                body.torque = float(tq[i])
            if len(free):
                out[:, 0] = fx[free]
                out[:, 1] = fy[free]
                out[:, 2] = tq[free]
                pmb.set_space_bodies(shared, _WRITE, out_buf)
                shared.step(dt)
            touched = {}
            for i, world_step in zip(inside, world_steps, strict=True):
                world_step(dt)
                if worlds[i].touching:
                    contact_steps[i] += 1
                    body = worlds[i].body
                    bvx, bvy = body.velocity
                    touched[i] = np.array((body.angle, 0.0, 0.0, bvx, bvy, body.angular_velocity))
            finish(touched)

        self._wl, self._wr = drives.left.speed.copy(), drives.right.speed.copy()
        self._steps += steps
        self._robot_steps += steps
        self._refresh()

    # ------------------------------------------------------------------ worlds

    def _own_terms(
        self, i: int, position: tuple[float, float], rotation: tuple[float, float]
    ) -> list[ContactTerms] | None:
        """Robot i's contacts at its pose (terrain, bumps), as its physics backend has them."""
        world = self._worlds[i]
        own = self._own[i]
        if own.terrain.empty and not world.on_bumps:
            return None
        bumps = [world.bumps[j] for j in world.on_bumps]
        return pose_terms(
            own.spec, own.layout, own.terrain, own.coefficients, bumps, position, rotation
        )

    def _place(self, steps: int) -> None:
        """Move each robot into its world when it may reach something there, else out."""
        snap = self._snap
        x, y = snap[:, 1], snap[:, 2]
        speed = np.hypot(snap[:, 3], snap[:, 4])
        travel = (speed + self._k["top_speed"]) * (steps * self.dt)
        clear = self._obstacles.clear(x, y, travel)
        # Robots in their worlds (open contacts) and worlds with movable rocks: one by one.
        inside = np.array([w.inside for w in self._worlds])
        for i in np.flatnonzero(inside | self._obstacles.movable).tolist():
            clear[i] = self._worlds[i].clear(float(x[i]), float(y[i]), float(travel[i]))
        changed = False
        for i in np.flatnonzero(clear == inside).tolist():  # those that change place
            world = self._worlds[i]
            if clear[i]:
                world.leave()
                self._shared.add(world.body)
                self._free.append(i)
                changed = True
            else:
                self._shared.remove(world.body)
                self._free.remove(i)
                world.enter()
                changed = True
        if changed:
            self._read_order()

    def _read_order(self) -> None:
        """Sort ``_free`` into pymunk's body order of the shared space."""
        if not self._free:
            return
        self._ids.clear()
        pmb.get_space_bodies(self._shared, pmb.BodyFields.BODY_ID, self._ids)
        ids = np.frombuffer(self._ids.int_buf(), dtype=np.int64).tolist()
        by_id = {self._worlds[i].body.id: i for i in self._free}
        self._free = [by_id[body_id] for body_id in ids]

    def _refresh(self) -> None:
        """Read every robot's (angle, x, y, vx, vy, w) for ``poses`` and the next placement."""
        if self._free:
            self._read.clear()
            pmb.get_space_bodies(self._shared, _READ, self._read)
            self._snap[self._free] = np.frombuffer(
                self._read.float_buf(), dtype=np.float64
            ).reshape(-1, 6)
        for i, world in enumerate(self._worlds):
            if world.inside:
                body = world.body
                px, py = body.position
                vwx, vwy = body.velocity
                self._snap[i] = (body.angle, px, py, vwx, vwy, body.angular_velocity)


class _OwnContacts:
    """What a robot needs for its pose-dependent contacts (as its physics backend keeps it)."""

    def __init__(self, level: Level) -> None:
        self.spec = level.robot
        self.layout = Layout(self.spec)
        self.coefficients = robot_coefficients(self.spec, len(self.layout.loads))
        self.terrain = TerrainMap.from_level(level)


def _backend(level: Level) -> PhysicsBackend:
    """A single-robot backend for a small batch (its random stream is unused)."""
    return PhysicsBackend(level, np.random.default_rng(0))


class RobotView:
    """One robot of a :class:`BatchPhysics`, with the queries of the backend protocol.

    ``advance`` and ``reset`` belong to the batch: a view that is asked to advance raises.
    """

    def __init__(self, batch: BatchPhysics, index: int) -> None:
        self.batch = batch
        self.index = index

    @property
    def physics_steps(self) -> int:
        """Physics steps since this robot's reset."""
        return int(self.batch.robot_steps[self.index])

    @property
    def contacts(self) -> int:
        """Physics steps during which this robot touched a wall or rock."""
        return int(self.batch.contacts[self.index])

    def reset(self, pose: Pose) -> None:
        """Not for a single robot of a batch."""
        raise RuntimeError("reset the batch with BatchPhysics.reset or reset_robot")

    def advance(self, command: WheelSpeeds, steps: int) -> None:
        """Not for a single robot of a batch."""
        raise RuntimeError("advance the whole batch with BatchPhysics.advance")

    def state(self) -> RobotState:
        """This robot's true state."""
        return self.batch.state(self.index)

    def rock_poses(self) -> list[Pose]:
        """This robot's rocks."""
        return self.batch.rock_poses(self.index)


__all__ = ["CLEARANCE_M", "BatchPhysics", "RobotView", "check_compatible"]

"""The ``physics`` backend: a pymunk rigid body pushed by the friction of its tracks.

Every physics step: every contact's friction is summed at the body's velocity and belt
speeds (``friction.step_sums``), each track's motor and speed loop adds its belt's row
(``motors``), the linearly implicit step of body and belts turns it into one force and
one torque (``friction.implicit_wrench`` on ``motors.couple``'s sums), and pymunk
integrates them together with the walls and rocks (``docs/physics.md``).

The step runs compiled (``kernel``: the same operations in C, the same bits) when the
package was installed; :meth:`PhysicsBackend._advance_python` is the same step written
with the Python functions, run when the compiled module is missing or not wanted.

Nothing sets the robot's velocity: the sway, the ICR positions and the effective gauge
emerge from the contact forces.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pymunk
from pymunk._chipmunk import lib as _chipmunk

from sandbox.backends import RobotState
from sandbox.backends.physics.contacts import (
    Layout,
    contact_terms,
    pose_terms,
    robot_coefficients,
    world_points,
)
from sandbox.backends.physics.friction import (
    RELINEARISATIONS,
    SETTLED_MPS,
    ContactTerms,
    StepSums,
    flat_sums,
    flat_tracks,
    implicit_wrench,
    relinearisation_gap,
    step_sums,
)
from sandbox.backends.physics.kernel import COMPILED, StepKernel
from sandbox.backends.physics.motors import (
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
from sandbox.backends.physics.space import (
    add_robot,
    add_stones,
    add_walls,
    new_space,
    rock_poses,
    track_touches,
)
from sandbox.world.errors import SandboxError
from sandbox.world.level import Bump, Level, Rock
from sandbox.world.robot import RobotSpec
from sandbox.world.terrain import TerrainMap
from sandbox.world.types import Pose, Twist, WheelSpeeds


class PhysicsBackend:
    """A pymunk rigid body driven by per-contact track friction (the ``physics`` backend).

    Args:
        level: the level (robot, arena, stones, timing, start pose).
        rng: the backend's random stream (unused: the model is deterministic).
        compiled: run the compiled step (True; an error if it was not built), the Python
            step (False), or the compiled one when it is there (None). Same bits.

    """

    def __init__(
        self, level: Level, rng: np.random.Generator, *, compiled: bool | None = None
    ) -> None:
        self._level = level
        self._rng = rng
        spec = level.robot
        self._spec = spec
        self.dt = 1.0 / level.timing.physics_hz
        self._motor = motor_constants(spec, self.dt)
        self._levers = track_levers(spec)
        self._wheel_max = spec.max_wheel_speed_radps
        self._layout = Layout(spec)
        self._coefficients = robot_coefficients(spec, len(self._layout.loads))
        self._flat = contact_terms(spec, self._layout, *self._coefficients)
        self._flat_tracks = flat_tracks(self._flat)
        self._terrain = TerrainMap.from_level(level)
        self._bumps = [s for s in level.stones if isinstance(s, Bump)]
        self._rock_specs = [s for s in level.stones if isinstance(s, Rock)]
        self._last_wrench = (0.0, 0.0, 0.0)
        if compiled and not COMPILED:
            raise SandboxError("the compiled physics step is not built: reinstall the package")
        self._kernel = (
            StepKernel(
                spec,
                self.dt,
                self._motor,
                self._levers,
                self._layout,
                self._coefficients,
                self._flat_tracks,
                self._bumps,
            )
            if COMPILED and compiled is not False
            else None
        )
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
        if self._kernel is not None:
            self._kernel.bind(self._space, self._body)
        self._wl = self._wr = 0.0
        self._drive_l = self._drive_r = TrackDrive(0.0, 0.0, 0.0)
        self._modes = (0.0, 0.0)
        self._steps = 0
        self._contact_steps = 0
        self._last_wrench = (0.0, 0.0, 0.0)

    def advance(self, command: WheelSpeeds, steps: int) -> None:
        """Hold ``command`` [rad/s] for ``steps`` physics steps.

        Per step: the speed loops' voltages (``motors.drive_begin``), the friction of every
        contact, the implicit step of body and belts with its relinearisations, the motors'
        new state (``motors.drive_end``), the step's force and torque, ``space.step``.
        """
        if steps <= 0:
            return
        cmd_l, cmd_r = float(command.left), float(command.right)
        if not (math.isfinite(cmd_l) and math.isfinite(cmd_r)):
            raise ValueError(f"wheel speed command must be finite, got {command}")
        kernel = self._kernel
        if kernel is None:
            wmax = self._wheel_max
            self._advance_python(min(wmax, max(-wmax, cmd_l)), min(wmax, max(-wmax, cmd_r)), steps)
            return
        load = self._load_contacts if not self._terrain.empty else None
        self._contact_steps += kernel.advance(
            cmd_l, cmd_r, steps, self._touching, self._on_bumps, load
        )
        self._steps += steps

    def _load_contacts(self) -> int:
        """Hand the kernel the contacts at the body's pose on terrain, as :func:`pose_terms`.

        Returns:
            1: the step takes the general sums over them.
        """
        kernel, handle = self._kernel, self._body._body
        assert kernel is not None
        pos, rot = _chipmunk.cpBodyGetPosition(handle), _chipmunk.cpBodyGetRotation(handle)
        points = world_points(self._layout, (pos.x, pos.y), (rot.x, rot.y))
        mu_long, mu_lat, roll = self._terrain.coefficients(points)
        kernel.coefficients(mu_long.tolist(), mu_lat.tolist(), roll.tolist())
        return kernel.pose(self._on_bumps, True)

    def _advance_python(self, cmd_l: float, cmd_r: float, steps: int) -> None:
        """:meth:`advance` with the Python functions (the commands already clipped)."""
        spec = self._spec
        motor, dt = self._motor, self.dt
        radius = spec.wheel_radius_m
        lever_l, lever_r = self._levers
        mass, inertia = spec.mass_kg, spec.moment_of_inertia
        eps2 = spec.slip_epsilon_mps * spec.slip_epsilon_mps
        body, step = self._body, self._space.step
        # Chipmunk's own accessors, which ``pymunk.Body``'s properties wrap: the same
        # numbers without a Vec2d and an attribute hook per call.
        handle = body._body
        get_velocity, get_rotation = _chipmunk.cpBodyGetVelocity, _chipmunk.cpBodyGetRotation
        get_angular_velocity = _chipmunk.cpBodyGetAngularVelocity
        set_force, set_torque = _chipmunk.cpBodySetForce, _chipmunk.cpBodySetTorque
        on_bumps, touching = self._on_bumps, self._touching
        terrain = not self._terrain.empty
        flat = self._flat_tracks
        sqrt, cos, sin = math.sqrt, math.cos, math.sin
        drive_l, drive_r = self._drive_l, self._drive_r
        mode_l, mode_r = self._modes
        contact_steps = self._contact_steps
        fx = fy = tq = 0.0
        sums_of: Callable[..., StepSums]
        terms: Any  # the contacts for step_sums or the tracks for flat_sums

        for _ in range(steps):
            w0l, w0r = drive_l.speed, drive_r.speed
            ref_l, volts_l = drive_begin(drive_l, cmd_l, motor, dt)
            ref_r, volts_r = drive_begin(drive_r, cmd_r, motor, dt)
            vel, rot = get_velocity(handle), get_rotation(handle)
            vwx, vwy, co, si = vel.x, vel.y, rot.x, rot.y
            w = get_angular_velocity(handle)
            # Body-frame velocity of the centre of mass.
            vx = co * vwx + si * vwy
            vy = co * vwy - si * vwx
            terms = self._terms(body, (co, si)) if on_bumps or terrain else None
            if terms is None:
                sums_of, terms = flat_sums, flat
            else:
                # Samples on their own terrain, pivots on bumps: the general sums.
                sums_of = step_sums
            # The step is taken in the frame the body has at its end (turned by r dt).
            ct, st = cos(w * dt), sin(w * dt)
            qx, qy = ct * vx + st * vy, ct * vy - st * vx
            # Solve at the start, then relinearise at the previous solution's end
            # (velocity and belt speeds): the body and both belts in one implicit step,
            # until the step settles (``friction.relinearisation_gap``).
            px, py, pw, wl, wr = vx, vy, w, w0l, w0r
            lx, ly = qx, qy  # where the conductances were taken, end-of-step frame
            for _it in range(RELINEARISATIONS + 1):
                sums = sums_of(px, py, pw, radius * wl, radius * wr, eps2, terms, sqrt, 0.0)
                row_l = belt_row(
                    w0l, wl, volts_l, mode_l, sums.belt_left, sums.cond_left, motor, dt
                )
                row_r = belt_row(
                    w0r, wr, volts_r, mode_r, sums.belt_right, sums.cond_right, motor, dt
                )
                coupled = couple(
                    sums, (*row_l, *row_r), (w0l - wl, w0r - wr), self._levers, radius, dt
                )
                fx, fy, tq = implicit_wrench(coupled, mass, inertia, dt, qx - px, qy - py, w - pw)
                ex, ey, ew = qx + dt * fx / mass, qy + dt * fy / mass, w + dt * tq / inertia
                moved = (ex - px, ew - pw)
                wl_lin, wr_lin = wl, wr
                wl = belt_speed(w0l, row_l, sums.cond_left, lever_l, moved, radius, dt)
                wr = belt_speed(w0r, row_r, sums.cond_right, lever_r, moved, radius, dt)
                used_l, used_r = mode_l, mode_r
                mode_l = voltage_mode(w0l, wl, volts_l, mode_l, motor, dt)
                mode_r = voltage_mode(w0r, wr, volts_r, mode_r, motor, dt)
                gap = relinearisation_gap(ex, ey, ew, lx, ly, pw) + radius * (
                    abs(wl - wl_lin) + abs(wr - wr_lin)
                )
                px, py, pw = ex, ey, ew
                lx, ly = ex, ey
                if gap < SETTLED_MPS and mode_l == used_l and mode_r == used_r:
                    break
            co, si = co * ct - si * st, si * ct + co * st
            set_force(handle, (co * fx - si * fy, si * fx + co * fy))
            set_torque(handle, tq)
            step(dt)
            if touching:
                # A wall or a rock stopped part of what the friction step moved: the belts
                # take their step again against the body's actual velocity (held there).
                vwx, vwy = body.velocity
                co, si = body.rotation_vector
                sums = sums_of(
                    co * vwx + si * vwy,
                    co * vwy - si * vwx,
                    body.angular_velocity,
                    radius * w0l,
                    radius * w0r,
                    eps2,
                    terms,
                    sqrt,
                    0.0,
                )
                used_l, used_r = mode_l, mode_r
                row_l = belt_row(
                    w0l, w0l, volts_l, used_l, sums.belt_left, sums.cond_left, motor, dt
                )
                row_r = belt_row(
                    w0r, w0r, volts_r, used_r, sums.belt_right, sums.cond_right, motor, dt
                )
                wl = belt_speed(w0l, row_l, sums.cond_left, lever_l, (0.0, 0.0), radius, dt)
                wr = belt_speed(w0r, row_r, sums.cond_right, lever_r, (0.0, 0.0), radius, dt)
                mode_l = voltage_mode(w0l, wl, volts_l, mode_l, motor, dt)
                mode_r = voltage_mode(w0r, wr, volts_r, mode_r, motor, dt)
            drive_l, _ = drive_end(drive_l, ref_l, wl, volts_l, used_l, motor, dt, min, max)
            drive_r, _ = drive_end(drive_r, ref_r, wr, volts_r, used_r, motor, dt, min, max)
            if touching:
                contact_steps += 1

        self._drive_l, self._drive_r = drive_l, drive_r
        self._modes = (mode_l, mode_r)
        self._wl, self._wr = drive_l.speed, drive_r.speed
        self._steps += steps
        self._contact_steps = contact_steps
        self._last_wrench = (fx, fy, tq)

    def state(self) -> RobotState:
        """Return the current true state; the twist is that of the geometric centre.

        The numbers of ``space.robot_state``, read through chipmunk's accessors.
        """
        if self._kernel is not None:
            x, y, angle, u, v, r, wl, wr = self._kernel.read_state()
            return RobotState(
                self._steps * self.dt, Pose(x, y, angle), Twist(u, v, r), WheelSpeeds(wl, wr)
            )
        handle, spec = self._body._body, self._spec
        pos, vel = _chipmunk.cpBodyGetPosition(handle), _chipmunk.cpBodyGetVelocity(handle)
        rot = _chipmunk.cpBodyGetRotation(handle)
        vwx, vwy, co, si = vel.x, vel.y, rot.x, rot.y
        w = _chipmunk.cpBodyGetAngularVelocity(handle)
        return RobotState(
            self._steps * self.dt,
            Pose(pos.x, pos.y, _chipmunk.cpBodyGetAngle(handle)),
            Twist(
                co * vwx + si * vwy + w * spec.com_offset_y_m,
                co * vwy - si * vwx - w * spec.com_offset_x_m,
                w,
            ),
            WheelSpeeds(self._wl, self._wr),
        )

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
        """Force (f_x, f_y) [N] (body frame) and torque [N m] the last step applied.

        The torque is about the centre of mass; it is the implicit step's wrench
        M (q+ - q) / dt, which equals the contacts' friction at a steady state.
        """
        return self._last_wrench if self._kernel is None else self._kernel.wrench()

    def contact_terms(self) -> list[ContactTerms]:
        """The contacts the friction sums over at the body's current pose."""
        body = self._body
        terms = self._terms(body, body.rotation_vector)
        return list(self._flat) if terms is None else terms

    def _terms(self, body: pymunk.Body, rotation: tuple[float, float]) -> list[ContactTerms] | None:
        """The contacts at this pose (``None``: the flat ground's, see :func:`pose_terms`)."""
        return pose_terms(
            self._spec,
            self._layout,
            self._terrain,
            self._coefficients,
            [self._bumps[i] for i in self._on_bumps],
            body.position,
            rotation,
        )

    def _build_space(self, pose: Pose) -> None:
        space = new_space()
        body, _shape = add_robot(space, self._spec, pose)
        add_walls(space, self._level.arena)

        rock_bodies, bump_index = add_stones(space, self._level.stones)  # bumps: self._bumps
        touching, on_bumps = track_touches(space, bump_index)

        self._space, self._body = space, body
        self._rock_bodies = rock_bodies
        self._touching, self._on_bumps = touching, on_bumps

"""The compiled physics step: ``_kernel_step.c``, built by cffi at install time.

``PhysicsBackend.advance`` runs the step in C when the compiled module is there (every
install builds it: ``_kernel_build.py``), and otherwise runs the Python functions of
``friction`` and ``motors`` (``PhysicsBackend._advance_python``).
Both give the same bits: the C functions repeat the Python ones operation by operation
(each names its twin). The Python functions stay the documentation of the equations and
the batch physics' code (``sandbox.tools.batch``).

One C call per physics step takes the whole step of body and belts: it reads the body's
velocity through chipmunk's own accessors (the pointers pymunk's compiled module
exports), solves the implicit step with its relinearisations, sets the force and torque,
steps the space (chipmunk's ``cpSpaceStep``, as ``pymunk.Space.step`` calls it; its
Python bookkeeping is for shapes added or removed during a step, which never happens
here) and ends the drives' step. When a wall or rock touched the robot during that step,
a second call retakes the belts' step against the body's actual velocity. Over a bump, a
call before the step finds where the tracks rest on it (``bumps.track_pivots`` in C).
Python keeps what pymunk's collision callbacks keep (what the robot touches, which bumps
are under it) and the terrain's coefficients; C calls back Python's ``math.hypot``, whose
rounding is CPython's own.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import pymunk
from pymunk._chipmunk import ffi as _pymunk_ffi
from pymunk._chipmunk import lib as _chipmunk

from sandbox.backends.physics.contacts import Layout
from sandbox.backends.physics.friction import (
    GAP_LEVER_M,
    RELINEARISATIONS,
    SETTLED_MPS,
    FlatTrack,
)
from sandbox.backends.physics.motors import MotorConstants
from sandbox.world.level import Bump
from sandbox.world.robot import RobotSpec

try:
    from sandbox.backends.physics._kernel import ffi, lib
except ImportError:  # a source tree that was never built: the Python step runs
    ffi = lib = None

COMPILED: bool = lib is not None
"""Whether the compiled step is there (``PhysicsBackend.advance`` then runs it)."""

if COMPILED:

    @ffi.def_extern()  # type: ignore[untyped-decorator]
    def skid_hypot(x: float, y: float) -> float:
        """``math.hypot`` for the C step's bump pivots [m]."""
        return math.hypot(x, y)


_CHIPMUNK = {
    "get_position": ("cpBodyGetPosition", "skid_vec (*)(void *)"),
    "get_velocity": ("cpBodyGetVelocity", "skid_vec (*)(void *)"),
    "get_rotation": ("cpBodyGetRotation", "skid_vec (*)(void *)"),
    "get_angle": ("cpBodyGetAngle", "double (*)(void *)"),
    "get_angular_velocity": ("cpBodyGetAngularVelocity", "double (*)(void *)"),
    "set_force": ("cpBodySetForce", "void (*)(void *, skid_vec)"),
    "set_torque": ("cpBodySetTorque", "void (*)(void *, double)"),
    "space_step": ("cpSpaceStep", "void (*)(void *, double)"),
}


def _address(cdata: Any) -> int:
    return int(_pymunk_ffi.cast("uintptr_t", cdata))


class StepKernel:
    """One robot's state for the compiled step (its constants, contacts and drives).

    Args:
        spec: the robot.
        dt: physics step [s].
        motor: its drive constants (``motors.motor_constants``).
        levers: the tracks' y from the centre of mass [m] (``motors.track_levers``).
        layout: its sample contacts.
        coefficients: the robot's own (mu_long, mu_lat, rolling resistance) per sample.
        tracks: its flat-ground contacts by track (``friction.flat_tracks``).
        bumps: the level's bumps, in its order.
    """

    def __init__(
        self,
        spec: RobotSpec,
        dt: float,
        motor: MotorConstants,
        levers: tuple[float, float],
        layout: Layout,
        coefficients: tuple[list[float], list[float], list[float]],
        tracks: Sequence[FlatTrack],
        bumps: Sequence[Bump],
    ) -> None:
        c = self.ctx = ffi.new("skid_ctx *")
        self._arrays: list[Any] = []  # what the struct points into, kept alive here
        c.dt, c.mass, c.inertia = dt, spec.mass_kg, spec.moment_of_inertia
        c.eps2 = spec.slip_epsilon_mps * spec.slip_epsilon_mps
        c.wheel_max = spec.max_wheel_speed_radps
        c.relinearisations, c.settled, c.gap_lever = RELINEARISATIONS, SETTLED_MPS, GAP_LEVER_M
        c.gain, c.emf, c.volts = motor.gain, motor.emf, motor.volts
        c.kp, c.ki, c.wheel_inertia = motor.kp, motor.ki, motor.inertia
        c.lag, c.radius = motor.lag, motor.radius
        c.lever_l, c.lever_r = levers
        c.n_tracks = len(tracks)
        for t, track in enumerate(tracks):
            c.track_side[t], c.track_b[t], c.track_roll[t] = track.side, track.b, track.n_roll
            c.track_count[t] = len(track.samples)
            c.track_samples[t] = self._array([v for s in track.samples for v in s])
        n = len(layout.loads)
        c.n_samples = n
        c.sample_x, c.sample_y = self._array(layout.x), self._array(layout.y)
        c.sample_side = self._keep(ffi.new("int[]", layout.side))
        c.sample_load = self._array(layout.loads)
        c.side_load = list(layout.side_loads)
        c.cg_x, c.cg_y = spec.com_offset_x_m, spec.com_offset_y_m
        c.mu_long, c.mu_lat, c.roll = (self._array(v) for v in coefficients)
        c.robot_mu_long, c.robot_mu_lat = spec.mu_long, spec.mu_lat
        c.robot_roll = spec.rolling_resistance
        c.terms = self._keep(ffi.new("double[]", 8 * (n + 2)))  # samples and two pivots
        c.n_bumps = len(bumps)
        c.bump_x = self._array([b.x_m for b in bumps])
        c.bump_y = self._array([b.y_m for b in bumps])
        c.bump_radius = self._array([b.radius_m for b in bumps])
        c.bump_height = self._array([b.height_m for b in bumps])
        c.bump_grip = self._array([b.friction_scale for b in bumps])
        self._room = 0
        self._make_room(len(bumps))
        c.half_length, c.half_gauge = 0.5 * spec.track_contact_length_m, spec.half_gauge_m
        self.state = c.state

    def _make_room(self, n: int) -> None:
        """Room for ``n`` bump indices in ``skid_pose``'s two lists."""
        self._room = max(n, 1)
        self.ctx.bumps_over = self._keep(ffi.new("int[]", self._room))
        self.ctx.bumps_near = self._keep(ffi.new("int[]", self._room))

    def _keep(self, array: Any) -> Any:
        self._arrays.append(array)
        return array

    def _array(self, values: Sequence[float]) -> Any:
        return self._keep(ffi.new("double[]", list(values)))

    def bind(self, space: pymunk.Space, body: pymunk.Body) -> None:
        """Step ``body`` in ``space`` (a new space after every reset), drives at rest."""
        c = self.ctx
        c.body = ffi.cast("void *", _address(body._body))
        c.space = ffi.cast("void *", _address(space._space))
        for field, (name, kind) in _CHIPMUNK.items():
            pointer = _address(_pymunk_ffi.addressof(_chipmunk, name))
            setattr(c, field, ffi.cast(kind, pointer))
        c.speed_l = c.ref_l = c.integral_l = c.speed_r = c.ref_r = c.integral_r = 0.0
        c.mode_l = c.mode_r = 0.0
        c.fx = c.fy = c.tq = 0.0

    def advance(
        self,
        left: float,
        right: float,
        steps: int,
        touching: list[pymunk.Shape],
        over: list[int],
        load: Callable[[], int] | None,
    ) -> int:
        """Hold the wheel command (left, right) [rad/s] for ``steps`` physics steps.

        Args:
            left: left wheel command (finite; clipped to the robot's top speed in C).
            right: right wheel command.
            steps: physics steps.
            touching: the walls and rocks touching the robot (kept by the space).
            over: the bumps under the robot's box (kept by the space).
            load: loads the contacts at the body's pose when the ground varies under
                the robot (terrain), returning 1 (the general sums); None on flat ground.

        Returns:
            The physics steps during which a wall or rock touched the robot.
        """
        ctx, step, retake, pose = self.ctx, lib.skid_step, lib.skid_retake, self.pose
        touched = 0
        for _ in range(steps):
            # The contacts at this pose over a bump or terrain (1: the general sums), else
            # the flat ground's (0).
            if load is not None:
                general = load()
            elif over:
                general = pose(over, False)
            else:
                general = 0
            step(ctx, left, right, general)
            if touching:
                retake(ctx)
                touched += 1
        return touched

    def read_state(self) -> list[float]:
        """x, y [m], angle [rad], the centre's (u, v) [m/s] and r [rad/s], W_l, W_r [rad/s]."""
        lib.skid_state(self.ctx)
        return ffi.unpack(self.state, 8)  # type: ignore[no-any-return]

    def coefficients(self, mu_long: list[float], mu_lat: list[float], roll: list[float]) -> None:
        """Each sample's (mu_long, mu_lat, rolling resistance) for :meth:`pose` [-]."""
        c, n = self.ctx, len(mu_long)
        c.mu_long[0:n], c.mu_lat[0:n], c.roll[0:n] = mu_long, mu_lat, roll

    def pose(self, over: list[int], terrain: bool) -> int:
        """Find the contacts at the body's pose over the bumps ``over`` (their indices).

        Returns:
            1 when the step takes the general sums over them (a track rests on a bump,
            or ``terrain``: the coefficients of :meth:`coefficients`), 0 for the flat
            ground's.
        """
        n = len(over)
        if n > self._room:
            self._make_room(n)
        self.ctx.bumps_over[0:n] = over
        return int(lib.skid_pose(self.ctx, n, terrain))

    def wrench(self) -> tuple[float, float, float]:
        """The last step's force (end-of-step body frame) [N] and torque [N m]."""
        c = self.ctx
        return (c.fx, c.fy, c.tq)

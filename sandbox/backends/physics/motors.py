"""The track motors: a DC motor with gearbox per track, under a voltage speed loop.

Each track's sprocket (radius R) is turned by a DC motor through a gearbox of ratio G and
efficiency eta (``docs/physics.md``, "Motors"). With armature resistance R_a, torque
constant k_t and back-EMF constant k_e, the torque at the wheel for a voltage V is

    tau = eta G k_t (V - k_e G W) / R_a = A (V - E W),   A = eta G k_t / R_a, E = k_e G,   (M1)

so the stall torque is A V_b and the no-load wheel speed V_b / E at the battery voltage
V_b. The wheel, the rotor seen through the gearbox and the belt turn as one inertia J
(an assumption: ``robot.wheel_inertia_kgm2``), loaded by the ground's longitudinal
friction on the belt, T = -sum_k C_x,k s_x,k (the traction on the robot, forward
positive), which acts at the sprocket as the torque R T:

    J dW/dt = tau - R T.                                                             (M2)

The speed loop: the command passes through the first-order lag of the wheel loop
(time constant ``robot.wheel_time_constant_s``) into a reference W*, and a PI controller
with feed-forward of the back-EMF and of the reference's acceleration sets

    V = sat_Vb(E W* + J dW*/dt / A + k_p (W* - W) + I),   dI/dt = k_i (W* - W),       (M3)

with the integral held while the voltage saturates (anti-windup). Unloaded and below
saturation W follows W*, i.e. today's first-order lag; under a load the integral takes
the load up; once the voltage saturates the torque follows the motor's line (M1) and the
measured wheel speed drops.

The step: (M2) and the integral of (M3) are taken by backward Euler together with the
body's implicit friction step (``friction``), the back-EMF, the loop's terms and the
belt's friction linearised like the body's. Eliminating the two belt speeds leaves the
body's 3 x 3 step with modified sums (:func:`couple`), solved as before; the belt speeds
follow (:func:`belt_speed`). The voltage branch (saturated or not) is the one the step's
end lies on, found by the relinearisations. A belt that grips therefore accelerates the
body with it in one step, and a belt that slips spins up against Coulomb friction.

Every function is written once for floats (one robot) and numpy arrays (a batch): the
same operations in the same order give the same bits.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from sandbox.backends.physics.friction import StepSums
from sandbox.sim.drive import lag_factor
from sandbox.world.robot import RobotSpec

Num = Any
"""A float (one robot) or a float array (one value per robot of a batch)."""


class MotorConstants(NamedTuple):
    """One robot's drive constants for the step (each a float or an array over robots).

    Attributes:
        gain: A = eta G k_t / R_a, wheel torque per volt at zero speed [N m/V].
        emf: E = k_e G, back-EMF per wheel speed [V s/rad].
        volts: battery voltage V_b [V].
        kp: proportional gain k_p of the speed loop [V s/rad].
        ki: integral gain k_i [V/rad].
        inertia: wheel-side inertia J of wheel, rotor and belt [kg m^2].
        lag: per-step gain of the reference's first-order lag [-].
        radius: sprocket radius R [m].
    """

    gain: Num
    emf: Num
    volts: Num
    kp: Num
    ki: Num
    inertia: Num
    lag: Num
    radius: Num


class TrackDrive(NamedTuple):
    """The state of one track's drive.

    Attributes:
        speed: measured wheel speed W [rad/s].
        reference: the lagged set point W* [rad/s].
        integral: the speed loop's integral term I [V].
    """

    speed: Num
    reference: Num
    integral: Num


def motor_constants(spec: RobotSpec, dt: float) -> MotorConstants:
    """The robot's drive constants, from its ``robot.*`` motor keys (eq. M1, M3).

    >>> from sandbox.world.robot import RP6
    >>> c = motor_constants(RP6, 0.002)
    >>> round(c.volts / c.emf, 6), round(c.gain * c.volts, 6)
    (12.0, 0.5184)
    """
    gear = spec.gear_ratio
    return MotorConstants(
        gain=spec.gear_efficiency
        * gear
        * spec.motor_torque_constant_nm_per_a
        / spec.motor_resistance_ohm,
        emf=spec.motor_back_emf_v_s_per_rad * gear,
        volts=spec.battery_voltage_v,
        kp=spec.speed_loop_kp_v_s_per_rad,
        ki=spec.speed_loop_ki_v_per_rad,
        inertia=spec.wheel_inertia_kgm2,
        lag=lag_factor(dt, spec.wheel_time_constant_s),
        radius=spec.wheel_radius_m,
    )


def stall_force_n(spec: RobotSpec) -> float:
    """Belt force at the sprocket when the motor stalls at full voltage, A V_b / R [N]."""
    c = motor_constants(spec, 1.0)
    return float(c.gain * c.volts / c.radius)


def no_load_speed_radps(spec: RobotSpec) -> float:
    """Wheel speed at which the back-EMF equals the battery voltage, V_b / E [rad/s]."""
    return spec.battery_voltage_v / (spec.motor_back_emf_v_s_per_rad * spec.gear_ratio)


def drive_begin(drive: TrackDrive, command: Num, c: MotorConstants, dt: float) -> tuple[Num, Num]:
    """The step's reference W* and the loop's voltage before the belt moves (eq. M3).

    The reference takes one step of the lag; the voltage is the PI law at the step's start
    with the integral advanced to the step's end, V_0 = E W* + J dW*/dt / A + (k_p + dt k_i)
    (W* - W) + I: the voltage at the step's end is V_0 - (k_p + dt k_i) (W+ - W).

    Returns:
        W* [rad/s] and V_0 [V].
    """
    w, ref, integral = drive
    step_ref = c.lag * (command - ref)
    ref = ref + step_ref
    stiff = c.kp + dt * c.ki
    volts = c.emf * ref + (c.inertia * step_ref / dt) / c.gain + stiff * (ref - w) + integral
    return ref, volts


def belt_row(
    w0: Num,
    w_est: Num,
    volts0: Num,
    mode: Num,
    belt: Num,
    conductance: Num,
    c: MotorConstants,
    dt: float,
) -> tuple[Num, Num]:
    """The belt's row of the coupled implicit step, h (W+ - W) / dt = r + R G (dv_x - b dr).

    (M2) by backward Euler with the motor torque linear in W+ on the branch ``mode`` (0:
    below saturation, +1 / -1: at +V_b / -V_b) and the traction linearised about the
    friction's evaluation point (velocity p, belt speed ``w_est``): T(W+, q+) = T + R G
    (W+ - w_est) - G ((q+ - p)_x - b (q+ - p)_r), G = sum_k C_x,k of the track.

    Args:
        w0: wheel speed at the step's start [rad/s].
        w_est: belt speed the friction sums were taken at [rad/s].
        volts0: V_0 of :func:`drive_begin` [V].
        mode: the voltage branch (0, +1 or -1).
        belt: sum_k C_x,k s_x,k = -T at the evaluation point [N].
        conductance: G [N s/m].
        c: the drive constants.
        dt: physics step [s].

    Returns:
        h [kg m^2] and r [N m].
    """
    free = 1.0 - abs(mode)
    stiff = c.kp + dt * c.ki
    torque = c.gain * ((free * volts0 + mode * c.volts) - c.emf * w0)
    damping = c.gain * (free * stiff + c.emf)
    rg = c.radius * conductance
    h = c.inertia + dt * (damping + c.radius * rg)
    r = torque + c.radius * belt + c.radius * rg * (w_est - w0)
    return h, r


def couple(
    sums: StepSums,
    rows: tuple[Num, Num, Num, Num],
    offset: tuple[Num, Num],
    lever: tuple[Num, Num],
    radius: Num,
    dt: float,
) -> StepSums:
    """Fold both belt rows into the body's sums (the Schur complement of the belts).

    With B_s = R G_s (1, 0, -b_s) the belts' coupling to the body velocity q, eliminating
    the belt speeds from the coupled step leaves the body's 3 x 3 step with K - sum_s
    dt B_s B_s^T / h_s and the force F + sum_s B_s (dt r_s / h_s + W_s - W_s,est), the last
    term because the friction was taken at the belt speed W_s,est: only the x and yaw parts
    change, K stays positive definite and K_01 = 0, so ``implicit_wrench`` solves it.

    Args:
        sums: the friction sums at the evaluation point.
        rows: (h_left, r_left, h_right, r_right) of :func:`belt_row`.
        offset: each belt's speed at the step's start minus the one the sums were
            taken at, W_s - W_s,est [rad/s].
        lever: (b_left, b_right), the tracks' y from the centre of mass [m].
        radius: R [m].
        dt: physics step [s].
    """
    hl, rl, hr, rr = rows
    bl, br = lever
    off_l, off_r = offset
    gl = radius * sums.cond_left
    gr = radius * sums.cond_right
    beta_l = dt * gl * gl / hl
    beta_r = dt * gr * gr / hr
    push_l = gl * (dt * rl / hl + off_l)
    push_r = gr * (dt * rr / hr + off_r)
    return sums._replace(
        fx=sums.fx + (push_l + push_r),
        tq=sums.tq - (push_l * bl + push_r * br),
        kxx=sums.kxx - (beta_l + beta_r),
        kxr=sums.kxr - (beta_l * bl + beta_r * br),
        krr=sums.krr - (beta_l * bl * bl + beta_r * br * br),
    )


def belt_speed(
    w0: Num,
    row: tuple[Num, Num],
    conductance: Num,
    lever: Num,
    moved: tuple[Num, Num],
    radius: Num,
    dt: float,
) -> Num:
    """The belt's end-of-step speed W+ [rad/s] once the body's step is known.

    Args:
        w0: wheel speed at the step's start [rad/s].
        row: (h, r) of :func:`belt_row`.
        conductance: G of the track [N s/m].
        lever: b of the track [m].
        moved: ((q+ - p)_x [m/s], (q+ - p)_r [rad/s]) of the body's step.
        radius: R [m].
        dt: physics step [s].
    """
    h, r = row
    dx, dw = moved
    return w0 + dt * ((r + radius * conductance * (dx - lever * dw)) / h)


def voltage_mode(w0: Num, w_new: Num, volts0: Num, prev: Num, c: MotorConstants, dt: float) -> Num:
    """The branch the step's end lies on: 0 below saturation, +1 / -1 at +V_b / -V_b.

    A solve on one saturated branch that ends beyond the other one moves to the branch
    between them (the root of the monotone belt equation lies there), never across.
    """
    end = volts0 - (c.kp + dt * c.ki) * (w_new - w0)
    raw = 1.0 * (end > c.volts) - 1.0 * (end < -c.volts)
    return raw * (1.0 - 1.0 * (abs(raw - prev) > 1.5))


def drive_end(
    drive: TrackDrive,
    ref: Num,
    w_new: Num,
    volts0: Num,
    mode: Num,
    c: MotorConstants,
    dt: float,
    minimum: Callable[[Num, Num], Num],
    maximum: Callable[[Num, Num], Num],
) -> tuple[TrackDrive, Num]:
    """The drive's state after the step, the integral held while saturated (anti-windup).

    Returns:
        The new state and the voltage applied at the step's end [V].
    """
    free = 1.0 - abs(mode)
    integral = drive.integral + free * (dt * c.ki * (ref - w_new))
    integral = minimum(c.volts, maximum(-c.volts, integral))
    volts = free * (volts0 - (c.kp + dt * c.ki) * (w_new - drive.speed)) + mode * c.volts
    return TrackDrive(w_new, ref, integral), volts


def track_levers(spec: RobotSpec) -> tuple[float, float]:
    """The tracks' y from the centre of mass, (c - y_G, -c - y_G) [m].

    Every contact of a track, pivots on bumps included, lies on its centre line.
    """
    return spec.half_gauge_m - spec.com_offset_y_m, -spec.half_gauge_m - spec.com_offset_y_m

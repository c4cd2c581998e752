"""The robot specification: geometry, mass, tracks, friction and wheel drive.

Defaults are the paper's RP6 (section V-A: 18 x 11 x 5.5 cm, 0.5 kg, two rear driving
wheels each chained to a front wheel). Everything the paper does not state is an
*assumption*, marked as such in the field's description, chosen to be plausible for
the RP6 (which tops out around 0.25 m/s).

The pose point is the body's geometric centre (the centre of its footprint, which is
also what the overhead camera sees). The centre of mass may sit at an offset from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sandbox.world.errors import FieldCheckError

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2]."""


class RobotSpec(BaseModel):
    """A skid-steer robot. Every length is in metres, measured in the body frame."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field("RP6", description="Robot name, for logs and plots.")
    length_m: float = Field(0.18, gt=0, description="Body length along x [m] (paper: 18 cm).")
    width_m: float = Field(0.11, gt=0, description="Body width along y [m] (paper: 11 cm).")
    mass_kg: float = Field(0.5, gt=0, description="Total mass [kg] (paper: 0.5 kg).")
    com_offset_x_m: float = Field(
        0.0, description="Centre of mass ahead of the geometric centre [m]. Assumption: 0."
    )
    com_offset_y_m: float = Field(
        0.0, description="Centre of mass left of the geometric centre [m]. Assumption: 0."
    )
    wheel_radius_m: float = Field(
        0.025, gt=0, description="Driving wheel (sprocket) radius R [m]. Assumption."
    )
    track_gauge_m: float = Field(
        0.095,
        gt=0,
        description="Distance d between the two track centre lines [m]. Assumption.",
    )
    track_contact_length_m: float = Field(
        0.10,
        ge=0,
        description="Length of each track's ground contact patch [m]. Assumption.",
    )
    contacts_per_track: int = Field(
        4, ge=1, le=32, description="Contact points per track in the friction model."
    )
    mu_long: float = Field(
        0.8, gt=0, description="Longitudinal (along-track) friction coefficient. Assumption."
    )
    mu_lat: float = Field(
        0.8, gt=0, description="Lateral (across-track) friction coefficient. Assumption."
    )
    rolling_resistance: float = Field(
        0.03, ge=0, description="Rolling resistance coefficient f_r of a track. Assumption."
    )
    slip_epsilon_mps: float = Field(
        0.0002,
        gt=0,
        description=(
            "Slip speed v_eps that regularises Coulomb friction [m/s]: below it friction "
            "is proportional to slip, above it Coulomb. Any value > 0 is stable."
        ),
    )
    max_wheel_speed_radps: float = Field(
        10.0,
        gt=0,
        description=(
            "Wheel speed saturation W_max [rad/s] (10 rad/s x 25 mm = 0.25 m/s). Assumption."
        ),
    )
    wheel_time_constant_s: float = Field(
        0.08,
        ge=0,
        description=(
            "Time constant of the first-order lag from the wheel speed command to the speed "
            "loop's reference [s]. Assumption."
        ),
    )
    battery_voltage_v: float = Field(
        7.2,
        gt=0,
        description="Battery voltage V_b that saturates the motor voltage [V] "
        "(the RP6's six NiMH cells). Assumption.",
    )
    motor_resistance_ohm: float = Field(
        5.0, gt=0, description="Armature resistance R_a of each track motor [ohm]. Assumption."
    )
    motor_torque_constant_nm_per_a: float = Field(
        0.005, gt=0, description="Motor torque constant k_t [N m/A]. Assumption."
    )
    motor_back_emf_v_s_per_rad: float = Field(
        0.005,
        gt=0,
        description="Motor back-EMF constant k_e [V s/rad] (motor side). "
        "Assumption: k_e = k_t in SI units.",
    )
    gear_ratio: float = Field(
        120.0,
        gt=0,
        description="Gearbox ratio G, motor turns per wheel turn [-]. Assumption: "
        "no-load wheel speed V_b / (k_e G) = 12 rad/s (0.30 m/s).",
    )
    gear_efficiency: float = Field(
        0.6, gt=0, le=1, description="Gearbox and chain efficiency eta [-]. Assumption."
    )
    wheel_inertia_kgm2: float = Field(
        3e-4,
        gt=0,
        description="Inertia J of a track's drive seen at the sprocket: rotor "
        "times G^2, wheels, belt [kg m^2]. Assumption (rotor about 2e-8 kg m^2).",
    )
    speed_loop_kp_v_s_per_rad: float = Field(
        10.0,
        ge=0,
        description="Proportional gain k_p of each track's speed loop [V s/rad]. Assumption.",
    )
    speed_loop_ki_v_per_rad: float = Field(
        1000.0,
        ge=0,
        description="Integral gain k_i of each track's speed loop [V/rad]. Assumption.",
    )

    @model_validator(mode="after")
    def _check_geometry(self) -> RobotSpec:
        if self.track_gauge_m > self.width_m:
            raise ValueError(
                f"track_gauge_m ({self.track_gauge_m}) must not exceed width_m ({self.width_m})"
            )
        if self.track_contact_length_m > self.length_m:
            raise ValueError(
                f"track_contact_length_m ({self.track_contact_length_m}) must not exceed "
                f"length_m ({self.length_m})"
            )
        n = self.contacts_per_track
        reach = 0.5 * self.track_contact_length_m * (1.0 - 1.0 / n)
        if abs(self.com_offset_y_m) >= self.half_gauge_m:
            raise FieldCheckError(
                "com_offset_y_m",
                f"the centre of mass must lie between the tracks, |y| < "
                f"{self.half_gauge_m:.4g} m, got {self.com_offset_y_m}",
            )
        if self.com_offset_x_m != 0.0 and abs(self.com_offset_x_m) >= reach:
            why = (
                "one contact per track cannot carry an x offset"
                if n == 1
                else f"the outermost contacts are at x = +-{reach:.4g} m"
            )
            raise FieldCheckError(
                "com_offset_x_m",
                f"the centre of mass lies outside the tracks' support ({why}); "
                f"got {self.com_offset_x_m} m",
            )
        return self

    @property
    def half_gauge_m(self) -> float:
        """C = d / 2 [m]."""
        return 0.5 * self.track_gauge_m

    @property
    def max_track_speed_mps(self) -> float:
        """Top belt speed R * W_max [m/s]."""
        return self.wheel_radius_m * self.max_wheel_speed_radps

    @property
    def moment_of_inertia(self) -> float:
        """Yaw moment of inertia about the centre of mass, a uniform box [kg m^2]."""
        return self.mass_kg * (self.length_m**2 + self.width_m**2) / 12.0

    def contact_layout(self) -> ContactLayout:
        """Contact points of both tracks and their normal loads from statics.

        Each track carries ``contacts_per_track`` points at the centres of equal segments
        of its contact patch, at y = +c (left) and y = -c (right). The loads carry the
        weight and balance its moments about the centre of mass (:func:`support_loads`:
        a linear pressure whose negative part lifts off).
        """
        n = self.contacts_per_track
        c = self.half_gauge_m
        length = self.track_contact_length_m
        xs_track = -0.5 * length + length * (np.arange(n) + 0.5) / n
        xs = np.concatenate([xs_track, xs_track])
        ys = np.concatenate([np.full(n, c), np.full(n, -c)])
        side = np.concatenate([np.zeros(n, dtype=np.int64), np.ones(n, dtype=np.int64)])
        loads = support_loads(
            xs, ys, self.mass_kg * GRAVITY, self.com_offset_x_m, self.com_offset_y_m
        )
        return ContactLayout(x_m=xs, y_m=ys, side=side, loads_n=loads)


@dataclass(frozen=True, slots=True)
class ContactLayout:
    """Track contact points in the body frame (relative to the geometric centre).

    Attributes:
        x_m: contact x positions [m], left track first, then right.
        y_m: contact y positions [m] (+c on the left track, -c on the right).
        side: 0 for a left-track contact, 1 for a right-track contact.
        loads_n: normal loads [N]; they sum to m g.
    """

    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]
    side: NDArray[np.int64]
    loads_n: NDArray[np.float64]


def support_loads(
    xs: NDArray[np.float64], ys: NDArray[np.float64], weight: float, com_x: float, com_y: float
) -> NDArray[np.float64]:
    """Non-negative contact loads that carry ``weight`` with its centre at (com_x, com_y).

    A rigid body on equal springs presses with a linear pressure, N_k = W (a + b x_k +
    c y_k); where that would pull (N_k < 0) the contact lifts off and carries nothing.
    (a, b, c) then minimise the convex function (1/2) sum_k max(0, phi_k . p)^2 - t . p
    with phi_k = (1, x_k, y_k) and t = (1, com_x, com_y), whose gradient is the
    equilibrium residual sum_k N_k phi_k / W - t; Newton's method with a backtracking
    line search finds it in a few steps. Without lift-off this is the plain linear
    distribution N_k = (W / K)(1 + com_x x_k / <x^2> + com_y y_k / <y^2>) for a layout
    symmetric about the centre. A solution exists when the centre lies strictly inside
    the convex hull of the contacts (``RobotSpec`` checks that first).

    Args:
        xs: contact x positions [m] (body frame, about the geometric centre).
        ys: contact y positions [m].
        weight: the weight m g [N].
        com_x: centre of mass x [m].
        com_y: centre of mass y [m].

    Returns:
        The loads [N], all >= 0, summing to ``weight`` with moments weight (com_x, com_y).

    Examples:
        >>> loads = support_loads(np.array([-0.04, 0.0, 0.04]), np.zeros(3), 3.0, 0.03, 0.0)
        >>> [round(float(v), 6) for v in loads]
        [0.0, 0.75, 2.25]
    """
    phi = np.column_stack([np.ones_like(xs), xs, ys])
    target = np.array([1.0, com_x, com_y])
    # Drop the directions the layout cannot resist (one contact per track: no x).
    keep = np.ptp(phi, axis=0) > 0.0
    keep[0] = True
    phi, target = phi[:, keep], target[keep]
    p = np.linalg.solve(phi.T @ phi, target)  # the linear distribution, all contacts on

    def objective(p: NDArray[np.float64]) -> float:
        return float(0.5 * np.sum(np.maximum(phi @ p, 0.0) ** 2) - target @ p)

    for _ in range(100):
        pressure = np.maximum(phi @ p, 0.0)
        residual = phi.T @ pressure - target
        if float(np.max(np.abs(residual))) <= 1e-13:
            break
        on = phi @ p > 0.0
        hessian = phi[on].T @ phi[on] + 1e-15 * np.eye(len(p))
        step = np.linalg.solve(hessian, -residual)
        t, f0 = 1.0, objective(p)
        while objective(p + t * step) > f0 + 1e-4 * t * float(residual @ step) and t > 1e-12:
            t *= 0.5
        p = p + t * step
    loads = weight * np.maximum(phi @ p, 0.0)
    return np.asarray(loads * (weight / float(np.sum(loads))), dtype=np.float64)


RP6 = RobotSpec()
"""The paper's RP6 with the documented assumptions."""

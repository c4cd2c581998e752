"""The robot specification: geometry, mass, tracks, friction and wheel drive.

Defaults are the paper's RP6 (section V-A: 18 x 11 x 5.5 cm, 0.5 kg, two rear driving
wheels each chained to a front wheel). Everything the paper does not state is an
*assumption*, marked as such in the field's description, chosen to be plausible for
the RP6 (which tops out around 0.25 m/s).

The pose point is the body's geometric centre (the centre of its footprint, which is
also what the overhead camera sees). The centre of mass may sit at an offset from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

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
        0.015,
        gt=0,
        description=(
            "Slip speed v_eps that regularises Coulomb friction [m/s]; stability of the "
            "explicit step needs roughly v_eps >= mu g dt / 2."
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
        description="Time constant of the first-order wheel speed loop [s]. Assumption.",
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
        contacts = self.contact_layout()
        if np.any(contacts.loads_n < 0.0):
            raise ValueError(
                "the centre of mass lies outside the tracks' support: "
                f"offset ({self.com_offset_x_m}, {self.com_offset_y_m}) m"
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
        of its contact patch, at y = +c (left) and y = -c (right). The loads are the
        linear pressure distribution that carries the weight and balances its moments
        about the centre of mass: N_k = (m g / n) (1 + x_com x_k / <x^2> + y_com y_k / c^2).
        """
        n = self.contacts_per_track
        c = self.half_gauge_m
        length = self.track_contact_length_m
        xs_track = -0.5 * length + length * (np.arange(n) + 0.5) / n
        xs = np.concatenate([xs_track, xs_track])
        ys = np.concatenate([np.full(n, c), np.full(n, -c)])
        side = np.concatenate([np.zeros(n, dtype=np.int64), np.ones(n, dtype=np.int64)])
        weight = self.mass_kg * GRAVITY
        mean_x2 = float(np.mean(xs**2))
        alpha = self.com_offset_x_m / mean_x2 if mean_x2 > 0.0 else 0.0
        if mean_x2 == 0.0 and self.com_offset_x_m != 0.0:
            alpha = math.inf
        beta = self.com_offset_y_m / c**2
        loads = weight / (2 * n) * (1.0 + alpha * xs + beta * ys)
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


RP6 = RobotSpec()
"""The paper's RP6 with the documented assumptions."""

"""An ICR-aware sliding-mode controller: the paper's first strategy, made to fit the tracks.

The paper's first strategy treats the robot as a unicycle whose wheels are the tracks
(eq. 19 with the real gauge d). A skid-steer robot is not one: its tracks slip, so a
belt-speed difference turns it chi times slower than eq. (19) expects (chi = effective /
real gauge, about 1.26 for the RP6 model), and the body point that has no sideways
velocity sits at x = x_ICRv, not necessarily at the pose point (Martínez et al. 2005).

This controller keeps the first strategy's exact law (docs/paper.md, first strategy, :class:`Smc1`)
and changes what it is applied to and how its output reaches the wheels:

1. **The unicycle point.** With v = -x_ICRv r, the body point P at x = x_ICRv moves with
   velocity (u, 0) in the body frame: exactly a unicycle (Caracciolo, De Luca, Iannitti
   1999). The law tracks P to the reference point shifted by x_ICRv along the reference
   heading, so that P on its reference puts the pose point on the real reference (exact
   on straight lines; in turns the robot crabs by the sway angle atan(x_ICRv r / u),
   about a milliradian for the RP6).
2. **The ICR wheel mapping.** The tracks' ICRs are the points that move with their belts,
   so V_l = u - y_ICRl r and V_r = u - y_ICRr r (inverse of eq. 4 in the frame of
   docs/paper.md), instead of eq. (19)'s u -/+ d r / 2. Both wheels are then scaled by
   one factor to the saturation, which keeps the curvature.
3. **Integral action on the along-track error.** Belts slip a little to overcome rolling
   resistance, so the robot runs slightly slower than its belts; a proportional law
   answers with a steady e1 (0.4 mm for the RP6). The surge gets -ki1 * integral of e1
   (clamped to +-integral_limit), which removes it.
4. **Wheel-loop lead.** The wheel loops are first-order lags with time constant tau
   (robot.wheel_time_constant_s). A lead W_cmd = W + tau dW/dt, with dW/dt the change of
   the desired wheel speed over one control period, cancels the lag for ramps (the
   figure-eight's changing curvature) and adds nothing on constant commands.

The ICRs come from ``skidsteer identify`` (:func:`sandbox.tools.identify.identify_icr`) run on
the robot's spec at the first control step, at the reference's speed and turn rate (the
regime of the level), unless the parameters give them; the identification is
deterministic, and its result is memoised per spec and regime.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from pydantic import Field

from controllers.smc1 import Smc1, Smc1Gains
from sandbox.sim.drive import saturate
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, TrackingError, WheelSpeeds, wrap_angle


@functools.lru_cache(maxsize=16)
def identified_icr(
    spec: RobotSpec, speed_mps: float = 0.0, rate_radps: float = 0.0
) -> tuple[float, float, float]:
    """(y_ICRl, y_ICRr, x_ICRv) [m] of ``spec`` from the physics backend (memoised).

    Fitted from a left and a right turn at surge ``speed_mps`` [m/s] and yaw rate
    ``rate_radps`` [rad/s], the regime the controller is about to run in; a zero speed
    means the top belt speed, a zero rate turns of 0.5 m and 1 m radius.
    """
    from sandbox.tools.identify import identify_icr, speed_manoeuvres, turn_wheels
    from sandbox.world.level import default_level

    speed = speed_mps if speed_mps > 0.0 else spec.max_track_speed_mps
    if rate_radps > 0.0:
        speeds = [turn_wheels(spec, speed, rate_radps), turn_wheels(spec, speed, -rate_radps)]
    else:
        speeds = speed_manoeuvres(spec, speed)
    fit = identify_icr(default_level(robot=spec), speeds)
    return fit.y_icr_left_m, fit.y_icr_right_m, fit.x_icr_v_m


class IcrSmc:
    """First-strategy SMC on the unicycle point, with the identified ICR wheel mapping."""

    class Params(Smc1Gains):
        """The gains of :class:`Smc1`, plus the ICRs and the wheel-loop lead."""

        y_icr_left_m: float | None = Field(
            None, gt=0, description="y_ICRl [m]; unset: identified from the robot at reset."
        )
        y_icr_right_m: float | None = Field(
            None, lt=0, description="y_ICRr [m]; unset: identified from the robot at reset."
        )
        x_icr_v_m: float | None = Field(
            None, description="x_ICRv [m]; unset: identified from the robot at reset."
        )
        ki1: float = Field(
            0.3, ge=0, description="Integral gain on the along-track error e1 [1/s^2]."
        )
        integral_limit: float = Field(
            0.02, ge=0, description="Clamp of the e1 integral term's contribution [m/s]."
        )
        lag_lead: bool = Field(
            True, description="Lead the wheel commands by the wheel-loop time constant."
        )

    def __init__(self, params: IcrSmc.Params | None = None) -> None:
        self.params = params or IcrSmc.Params()
        gains = self.params.model_dump(include=set(Smc1Gains.model_fields))
        self._law = Smc1(Smc1.Params(**gains))
        self._spec = RobotSpec()
        self._icr: tuple[float, float, float] | None = None
        self._radius = 1.0
        self._tau = 0.0
        self._max_w = math.inf
        self._previous: WheelSpeeds | None = None
        self._integral = 0.0

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Forget the ICRs and the last command; unset ICRs are identified at the first step."""
        self._spec = spec
        self._icr = None
        self._radius = spec.wheel_radius_m
        self._tau = spec.wheel_time_constant_s
        self._max_w = spec.max_wheel_speed_radps
        self._previous = None
        self._integral = 0.0

    def _find_icr(self, obs: Observation) -> tuple[float, float, float]:
        """The ICRs: the parameters', else identified at the reference's speed and turn rate.

        The first reference sample tells the regime the level runs in (its surge and yaw
        rate), so the fit is made there rather than at the top wheel speed.
        """
        p = self.params
        if None in (p.y_icr_left_m, p.y_icr_right_m, p.x_icr_v_m):
            ref = obs.reference
            found = identified_icr(self._spec, round(ref.u_d, 4), round(abs(ref.r_d), 4))
        else:
            found = (0.0, 0.0, 0.0)
        return (
            p.y_icr_left_m if p.y_icr_left_m is not None else found[0],
            p.y_icr_right_m if p.y_icr_right_m is not None else found[1],
            p.x_icr_v_m if p.x_icr_v_m is not None else found[2],
        )

    @property
    def icr(self) -> tuple[float, float, float] | None:
        """(y_ICRl, y_ICRr, x_ICRv) in use [m]; None until the first step after a reset."""
        return self._icr

    def control(self, obs: Observation) -> WheelSpeeds:
        """Exact first-strategy law on the unicycle point, ICR mapping, lag lead."""
        if self._icr is None:
            self._icr = self._find_icr(obs)
        y_left, y_right, x_v = self._icr
        p = self.params
        pose, ref = obs.pose, obs.reference
        co, si = math.cos(pose.theta), math.sin(pose.theta)
        # Error of the unicycle point P (x_ICRv ahead of the pose point) relative to the
        # reference point shifted by x_ICRv along the reference heading, eq. (6).
        dx = pose.x + x_v * co - ref.x - x_v * math.cos(ref.theta)
        dy = pose.y + x_v * si - ref.y - x_v * math.sin(ref.theta)
        e3 = pose.theta - ref.theta
        err = TrackingError(
            dx * co + dy * si, -dx * si + dy * co, wrap_angle(e3) if p.wrap_heading else e3
        )
        u, r = self._law.law(err, ref)
        if p.ki1 > 0.0:
            limit = p.integral_limit / p.ki1
            self._integral = max(-limit, min(limit, self._integral + err.e1 * obs.dt))
            u -= p.ki1 * self._integral
        wanted = saturate(
            WheelSpeeds((u - y_left * r) / self._radius, (u - y_right * r) / self._radius),
            self._max_w,
        )
        previous, self._previous = self._previous, wanted
        if not p.lag_lead or previous is None or self._tau <= 0.0:
            return wanted
        gain = self._tau / obs.dt
        return saturate(
            WheelSpeeds(
                wanted.left + gain * (wanted.left - previous.left),
                wanted.right + gain * (wanted.right - previous.right),
            ),
            self._max_w,
        )

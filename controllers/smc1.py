"""First-strategy sliding-mode controllers: the robot as a unicycle (eq. 2, 5-12).

Source: M. Alhelou, A. Dib, C. Albitar, "Trajectory Tracking for Skid-Steering Mobile
Robots using Sliding-Mode Control", ASCC 2015, section III-A, with the corrections of
docs/paper.md (first strategy).

Errors (eq. 6), e = R(theta)(eta - eta_d), obey for the unicycle (docs/paper.md, tracking error)::

    de1 = u - u_d cos e3 + r e2,   de2 = u_d sin e3 - r e1,   de3 = r - r_d

Surfaces (eq. 7, with the gain k0 of the design note in docs/paper.md; k0 = 1 is the paper)::

    s1 = e1,   s2 = e3 + atan(k0 u_d e2)

Reaching law (eq. 8) with a boundary layer (Slotine & Li, ch. 7) instead of the
discontinuous switching term::

    ds_i = w_i := -k_i s_i - q_i sat(s_i / phi_i)

Exact control law. With a = k0 u_d e2 and D = 1 + a^2,
ds2 = r - r_d + k0 (e2 du_d + u_d de2) / D, and de2 contains r, so r appears on both
sides. Solving for r, then s1 for u::

    r = [D (r_d + w2) - k0 (e2 du_d + u_d^2 sin e3)] / (D - k0 u_d e1)
    u = u_d cos e3 - r e2 + w1

(docs/paper.md, first strategy with k0 = 1.) :class:`Smc1` implements this law; :class:`Smc1Paper`
implements eq. (12) exactly as printed, whose yaw-rate law has 1 - (u_d e2)^2 where
1 + (u_d e2)^2 belongs and drops the -k0 u_d e1 r / D term, so it meets the reaching law
only where e1 = 0 and also e2 = 0 or sin e3 = 0; elsewhere ds2 - w2 =
k0 u_d^2 sin e3 (1/D - 1/(1 - a^2)) - k0 u_d e1 r / D.

Heading error. The pose and the reference heading are unwrapped (as the paper's heading
sub-routine does), so e3 = theta - theta_d may exceed pi: a robot whose unwrapped heading
is a full turn away from the reference would then spin a full turn. With
``wrap_heading`` (default for :class:`Smc1`) e3 is wrapped to [-pi, pi), so the robot
turns the short way; while |e3| < pi this is the same e3 as the paper's, and the wrap only
matters for starts more than half a turn off (or after the robot has looped around).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from controllers import base
from sandbox.world.robot import RobotSpec
from sandbox.world.types import (
    Observation,
    ReferenceSample,
    TrackingError,
    TwistCommand,
    WheelMapping,
)


def sat(x: float) -> float:
    """Clip x to [-1, 1]: the saturation function sat.

    >>> sat(0.5), sat(-3.0)
    (0.5, -1.0)
    """
    return max(-1.0, min(1.0, x))


def reaching_rate(s: float, k: float, q: float, phi: float) -> float:
    """Eq. (8)/(14) with a boundary layer: -k s - q sat(s / phi).

    Inside the layer (|s| < phi) this is -(k + q / phi) s, so |s| settles within phi
    without the chattering of q sgn(s).

    Args:
        s: sliding variable [its unit, m or rad].
        k: proportional gain [1/s].
        q: switching gain [unit of s per second].
        phi: boundary-layer half-width [unit of s], > 0.

    """
    return -k * s - q * sat(s / phi)


def tracking_error(obs: Observation, wrap_heading: bool) -> TrackingError:
    """Eq. (6) between the observed pose and the reference, e3 optionally wrapped."""
    return TrackingError.between(obs.pose, obs.reference, wrap=wrap_heading)


def guarded_inverse(den: float, floor: float) -> float:
    """1 / den, exact for |den| >= floor, and den / floor^2 inside the band |den| < floor.

    The band value is continuous with 1/den at |den| = floor, odd, bounded by 1/floor, and
    goes to 0 where den = 0. For the first-strategy law den is the coefficient of r in
    ds2, so den = 0 means r has no authority over s2; 0 is then the least-norm choice,
    and the band shrinks r smoothly towards it instead of letting it flip between +-inf.

    >>> guarded_inverse(2.0, 0.25), guarded_inverse(0.0, 0.25), guarded_inverse(-0.125, 0.25)
    (0.5, 0.0, -2.0)
    """
    if abs(den) >= floor:
        return 1.0 / den
    return den / (floor * floor)


_MAPPING_DESCRIPTION = (
    "Wheel mapping of the returned twist: 'signed' (U = sign(u) |(u, v)|, can reverse) or "
    "'paper' (eq. 18 as printed, U = |(u, v)| >= 0)."
)


class Smc1Gains(base.Params):
    """Gains of the first-strategy sliding-mode controller (eq. 7-8 with k0)."""

    k0: float = Field(
        40.0,
        gt=0,
        description=(
            "Lateral gain in s2 = e3 + atan(k0 u_d e2) [s/m^2]; the lateral time "
            "constant is about 1 / (k0 u_d^2). The paper is k0 = 1."
        ),
    )
    k1: float = Field(0.5, ge=0, description="Proportional gain on s1 = e1 [1/s].")
    k2: float = Field(1.0, ge=0, description="Proportional gain on s2 [1/s].")
    q1: float = Field(0.02, ge=0, description="Switching gain on s1 [m/s].")
    q2: float = Field(0.1, ge=0, description="Switching gain on s2 [rad/s].")
    phi1: float = Field(0.02, gt=0, description="Boundary-layer half-width for s1 [m].")
    phi2: float = Field(0.1, gt=0, description="Boundary-layer half-width for s2 [rad].")
    denominator_floor: float = Field(
        0.2,
        gt=0,
        le=1,
        description=(
            "Band |D - k0 u_d e1| < floor in which the yaw law's division is replaced "
            "by a bounded continuous one [-]."
        ),
    )
    wrap_heading: bool = Field(
        True, description="Wrap e3 = theta - theta_d to [-pi, pi) (turn the short way)."
    )


class Smc1:
    """First strategy with the exact control law (docs/paper.md), k0 and a boundary layer.

    Default gains, for the RP6 (top speed 0.25 m/s, reference speeds about 0.1 m/s, about
    5 rad/s of yaw rate at standstill):

    - k0 = 40 s/m^2. On the surfaces with e1 = 0, de2 = -u_d sin(atan(k0 u_d e2)), i.e.
      de2 ~ -k0 u_d^2 e2: the lateral error decays with time constant 1 / (k0 u_d^2).
      The paper's k0 = 1 gives 100 s at 0.1 m/s; k0 = 40 gives 2.5 s at 0.1 m/s (3.9 s at
      0.08 m/s, 1.1 s at 0.15 m/s), slower than the heading loop (1 / k2 = 1 s outside
      the layer, 1 / (k2 + q2 / phi2) = 0.5 s inside) at the nominal speeds, as the
      cascade needs. It also sets the approach angle: atan(k0 u_d e2) is 45 deg at
      e2 = 0.25 m, u_d = 0.1 m/s. The price is the singularity D = k0 u_d e1 of the yaw
      law, which lies at e1 >= 1 / (k0 u_d) = 0.25 m ahead of the reference at 0.1 m/s
      (1 / (k0 u_d) is the distance the reference covers in one lateral time constant);
      the guard below carries the robot through it (checked in closed loop from starts
      up to 0.6 m ahead). A stiffer lateral loop also shrinks the steady offset that an
      unmodelled sway (v = -x_ICRv r) leaves: about v / (k0 u_d^2).
    - k1 = 0.5 1/s, q1 = 0.02 m/s, phi1 = 0.02 m: along-track error e1 decays at 0.5 1/s
      outside the layer (a 0.3 m lead asks 0.17 m/s of surge correction, within the top
      speed) and at k1 + q1/phi1 = 1.5 1/s inside it; q1 rejects 2 cm/s of unmodelled speed
      error; the 2 cm layer is a few times the camera noise.
    - k2 = 1 1/s, q2 = 0.1 rad/s, phi2 = 0.1 rad: a quarter-turn heading error asks
      about 1.7 rad/s, within the "1-2 rad/s before saturation" budget; inside the layer
      s2 decays at 2 1/s.
    - denominator_floor = 0.2: the yaw law divides by D - k0 u_d e1 (dimensionless, 1 on
      the path); where its magnitude is below the floor the inverse is replaced by
      :func:`guarded_inverse` (at most 5x amplification, continuous, 0 at the singularity).
    """

    class Params(Smc1Gains):
        """The gains and the wheel mapping of the returned twist."""

        mapping: WheelMapping = Field(WheelMapping.SIGNED, description=_MAPPING_DESCRIPTION)

    def __init__(self, params: Smc1.Params | None = None) -> None:
        self.params = params or Smc1.Params()

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Nothing to reset: the controller is static."""

    def surfaces(self, err: TrackingError, u_d: float) -> tuple[float, float]:
        """Eq. (7) with k0: (s1, s2) = (e1, e3 + atan(k0 u_d e2)) [m, rad]."""
        return err.e1, err.e3 + math.atan(self.params.k0 * u_d * err.e2)

    def control(self, obs: Observation) -> TwistCommand:
        """Apply the exact law (docs/paper.md, first strategy, k0-generalised): r first, then u."""
        u, r = self.law(tracking_error(obs, self.params.wrap_heading), obs.reference)
        return TwistCommand(u, 0.0, r, self.params.mapping)

    def law(self, err: TrackingError, ref: ReferenceSample) -> tuple[float, float]:
        """The exact law for the errors ``err``: (u [m/s], r [rad/s])."""
        p = self.params
        e1, e2, e3 = err.e1, err.e2, err.e3
        u_d = ref.u_d
        s1, s2 = self.surfaces(err, u_d)
        w1 = reaching_rate(s1, p.k1, p.q1, p.phi1)  # eq. (8)
        w2 = reaching_rate(s2, p.k2, p.q2, p.phi2)  # eq. (8)
        a = p.k0 * u_d * e2
        big_d = 1.0 + a * a
        numerator = big_d * (ref.r_d + w2) - p.k0 * (e2 * ref.du_d + u_d * u_d * math.sin(e3))
        r = numerator * guarded_inverse(big_d - p.k0 * u_d * e1, p.denominator_floor)
        u = u_d * math.cos(e3) - r * e2 + w1  # eq. (12), first line
        return u, r


class Smc1Paper:
    """First strategy with eq. (12) exactly as printed, for reproduction.

    Printed eq. (12) (docs/paper.md, first strategy lists what is wrong with it)::

        u = -r e2 + u_d cos e3 - k1 s1 - q1 sat(s1)
        r = r_d - e2 du_d / (1 + (u_d e2)^2) - u_d^2 sin e3 / (1 - (u_d e2)^2)
            - k2 s2 - q2 sat(s2)

    With ``k0`` (default 1, the paper; offered so that the printed and the exact law can be
    compared at the same surface) every u_d e2 becomes k0 u_d e2 and the two atan
    derivative terms carry a factor k0. ``sat(s)`` as printed is the boundary layer with
    phi = 1, the default here. The printed denominator 1 - (k0 u_d e2)^2 vanishes at
    |k0 u_d e2| = 1; it is guarded only against division by zero (a floor of 1e-9 through
    :func:`guarded_inverse`), so the command stays finite but is as wild as the print.
    e3 is unwrapped by default, as printed (eq. 6 with unwrapped headings).

    Gains other than k0 and phi (which the paper does not give) default to :class:`Smc1`'s.
    """

    SINGULAR_FLOOR = 1e-9
    """Guard on |1 - (k0 u_d e2)^2|, only against division by zero [-]."""

    class Params(base.Params):
        """Gains of eq. (12) as printed."""

        k0: float = Field(
            1.0,
            gt=0,
            description="Lateral gain in s2 = e3 + atan(k0 u_d e2) [s/m^2]; the paper is 1.",
        )
        k1: float = Field(0.5, ge=0, description="Proportional gain on s1 = e1 [1/s].")
        k2: float = Field(1.0, ge=0, description="Proportional gain on s2 [1/s].")
        q1: float = Field(0.02, ge=0, description="Switching gain on s1 [m/s].")
        q2: float = Field(0.1, ge=0, description="Switching gain on s2 [rad/s].")
        phi1: float = Field(
            1.0, gt=0, description="Boundary-layer half-width for s1 [m]; printed sat(s): 1."
        )
        phi2: float = Field(
            1.0, gt=0, description="Boundary-layer half-width for s2 [rad]; printed sat(s): 1."
        )
        wrap_heading: bool = Field(
            False, description="Wrap e3 to [-pi, pi); the paper does not (unwrapped headings)."
        )
        mapping: WheelMapping = Field(WheelMapping.PAPER, description=_MAPPING_DESCRIPTION)

    def __init__(self, params: Smc1Paper.Params | None = None) -> None:
        self.params = params or Smc1Paper.Params()

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Nothing to reset: the controller is static."""

    def control(self, obs: Observation) -> TwistCommand:
        """Eq. (12) as printed: r from known quantities only, then u."""
        p = self.params
        ref = obs.reference
        err = tracking_error(obs, p.wrap_heading)
        e1, e2, e3 = err.e1, err.e2, err.e3
        u_d = ref.u_d
        a = p.k0 * u_d * e2
        s1, s2 = e1, e3 + math.atan(a)  # eq. (7)
        w1 = reaching_rate(s1, p.k1, p.q1, p.phi1)  # eq. (8)
        w2 = reaching_rate(s2, p.k2, p.q2, p.phi2)  # eq. (8)
        r = (
            ref.r_d
            - p.k0 * e2 * ref.du_d / (1.0 + a * a)
            - p.k0 * u_d * u_d * math.sin(e3) * guarded_inverse(1.0 - a * a, self.SINGULAR_FLOOR)
            + w2
        )  # eq. (12), second line: 1 - (u_d e2)^2 as printed
        u = -r * e2 + u_d * math.cos(e3) + w1  # eq. (12), first line
        return TwistCommand(u, 0.0, r, p.mapping)

"""Track friction of every contact and the linearly implicit step that applies it.

The friction law (``docs/physics.md``, "Friction"): contact k at (a_k, b_k) from the centre
of mass (body frame) with load N_k moves over the ground at u_k = (v_x - r b_k, v_y + r a_k)
when the centre of mass moves at (v_x, v_y) and the body turns at r. Its belt runs at
V_side along the track, so it slips at s_k = (u_kx - V_side, u_ky). The ground pushes back
with regularised Coulomb friction inside a friction ellipse plus rolling resistance,

    f_k = -N_k (mu_long s_x, mu_lat s_y) / rho_k - f_r N_k (u_kx / sqrt(u_kx^2 + v_eps^2), 0),

with rho_k = sqrt(s_x^2 + s_y^2 + v_eps^2) (Kozłowski & Pazderski 2004, Int. J. Appl. Math.
Comput. Sci. 14(4); Yi et al. 2009, IEEE T-RO 25(5)). Every contact carries its own
coefficients, so a contact on a terrain patch or a stone feels that patch's friction.

The step (``docs/physics.md``, "The implicit step"). With q = (v_x, v_y, r) the friction is
f_k = -C_k (J_k q - b_k) for the *conductances* C_k = diag(N_k mu_long / rho_k + N_k f_r /
sqrt(u_kx^2 + v_eps^2), N_k mu_lat / rho_k) evaluated at the current velocity, J_k the 2 x 3
map from q to u_k and b_k the belt's part. Freezing C_k over one step and taking the
friction at the end of the step (backward Euler in q) gives

    (M + dt K) (q+ - q) = dt F(q),   K = sum_k J_k^T C_k J_k,   M = diag(m, m, I),

one 3 x 3 symmetric positive definite solve per step. The update never reverses a slip
(a contact sliding at s stops at s rho / (rho + mu g dt) in one dimension), it is stable
for any friction coefficient, v_eps > 0 and step, and a steady state of the step is a
steady state of the exact law for every dt. pymunk then integrates with the applied
wrench M (q+ - q) / dt, so walls and rocks still go through its own solver.

Every function here is written once for plain floats (the single-robot backend) and for
numpy arrays over robots (``sandbox.tools.batch``): the same operations in the same order
give the same bits, which keeps batch and single runs identical.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
RELINEARISATIONS = 2
"""Times each step is solved again with the conductances taken at the previous solution's
end velocity [-]. Each one brings the step closer to the backward Euler step of the
unfrozen law, which lets a contact start to slide within the step
(``docs/physics.md``, "The implicit step")."""

Num = Any
"""A float (one robot) or a float array (one value per robot of a batch): the same code
runs on both."""


class ContactTerms(NamedTuple):
    """One contact, ready for the step (every number may be per robot, as an array).

    Attributes:
        a: contact x from the centre of mass, body frame [m].
        b: contact y from the centre of mass, body frame [m].
        side: 0 for the left track's belt, 1 for the right's.
        n_mu_long: load times longitudinal friction (times a grip factor) [N].
        n_mu_lat: load times lateral friction (times a grip factor) [N].
        n_roll: load times rolling resistance coefficient [N].
        push_x: a position-dependent horizontal force at the contact, body x [N].
        push_y: the same along body y [N].
    """

    a: Num
    b: Num
    side: int
    n_mu_long: Num
    n_mu_lat: Num
    n_roll: Num
    push_x: Num
    push_y: Num


def contact_friction(
    slip_x: float, slip_y: float, load_n: float, mu_long: float, mu_lat: float, eps: float
) -> tuple[float, float]:
    """Regularised Coulomb friction of one track contact, with a friction ellipse.

    f = -N (mu_long s_x, mu_lat s_y) / sqrt(s_x^2 + s_y^2 + v_eps^2). It opposes the slip
    componentwise, and its magnitude stays below max(mu_long, mu_lat) N, approaching the
    ellipse as the slip grows past v_eps.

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
    """Rolling resistance along the track, -f_r N v_x / sqrt(v_x^2 + v_eps^2) [N].

    Args:
        v_x: velocity of the contact point along the track (not the slip) [m/s].
        load_n: normal load [N].
        coeff: rolling resistance coefficient f_r [-].
        eps: regularising speed v_eps [m/s].

    >>> round(rolling_resistance(0.2, 1.0, 0.03, 1e-3), 7)
    -0.0299996
    """
    return -coeff * load_n * v_x / math.sqrt(v_x * v_x + eps * eps)


class StepSums(NamedTuple):
    """The summed contact wrench and the matrix K of the implicit step.

    Attributes:
        fx: friction force along body x (explicit, at the current velocity) [N].
        fy: along body y [N].
        tq: torque about the centre of mass [N m].
        kxx: K_00 = sum C_x [N s/m].
        kyy: K_11 = sum C_y [N s/m].
        kxr: -K_02 = sum C_x b [N s].
        kyr: K_12 = sum C_y a [N s].
        krr: K_22 = sum C_x b^2 + C_y a^2 [N m s].
        belt_left: longitudinal friction the ground puts on the left belt [N].
        belt_right: the same for the right belt [N].
        cond_left: d(belt_left)/d(slip) = sum C_x of the left belt's contacts, without
            rolling resistance [N s/m] (the motors' linearised load,
            ``sandbox.backends.physics.motors``).
        cond_right: the same for the right belt [N s/m].
    """

    fx: Num
    fy: Num
    tq: Num
    kxx: Num
    kyy: Num
    kxr: Num
    kyr: Num
    krr: Num
    belt_left: Num
    belt_right: Num
    cond_left: Num
    cond_right: Num


def step_sums(
    vx: Num,
    vy: Num,
    w: Num,
    v_left: Num,
    v_right: Num,
    eps2: Num,
    contacts: Sequence[ContactTerms],
    sqrt: Callable[[Num], Num],
    zero: Num,
) -> StepSums:
    """Sum every contact's friction and conductances at the current velocity.

    Args:
        vx: body-frame velocity of the centre of mass along x [m/s].
        vy: the same along y [m/s].
        w: yaw rate [rad/s].
        v_left: left belt speed R W_l [m/s].
        v_right: right belt speed R W_r [m/s].
        eps2: v_eps^2 [m^2/s^2].
        contacts: the contacts (:class:`ContactTerms`).
        sqrt: ``math.sqrt`` for floats, ``numpy.sqrt`` for arrays (both correctly rounded).
        zero: 0.0, or an array of zeros, to start the sums.

    Returns:
        The sums (:class:`StepSums`).
    """
    fx = fy = tq = kxx = kyy = kxr = kyr = krr = bl = br = gl = gr = zero
    for a, b, side, nmx, nmy, nfr, px, py in contacts:
        ux = vx - w * b
        uy = vy + w * a
        sx = ux - (v_left if side == 0 else v_right)
        g = 1.0 / sqrt(sx * sx + uy * uy + eps2)
        cx = nmx * g
        cy = nmy * g
        cr = nfr / sqrt(ux * ux + eps2)
        belt = cx * sx
        fkx = px - belt - cr * ux
        fky = py - cy * uy
        fx = fx + fkx
        fy = fy + fky
        tq = tq + (a * fky - b * fkx)
        if side == 0:
            bl = bl + belt
            gl = gl + cx
        else:
            br = br + belt
            gr = gr + cx
        cx = cx + cr
        kxx = kxx + cx
        kyy = kyy + cy
        cxb = cx * b
        cya = cy * a
        kxr = kxr + cxb
        kyr = kyr + cya
        krr = krr + (cxb * b + cya * a)
    return StepSums(fx, fy, tq, kxx, kyy, kxr, kyr, krr, bl, br, gl, gr)


def implicit_wrench(
    sums: StepSums, mass: Num, inertia: Num, dt: float, turn_x: Num, turn_y: Num,
    turn_w: Num = 0.0,
) -> tuple[Num, Num, Num]:
    """The wrench that moves the body by the linearly implicit step in one explicit step.

    The sums are taken at the velocity p in the body's current frame; the step is taken
    in the frame the body will have at its end (heading theta + r dt), where the same
    velocity reads q = p + d (``turn_x``, ``turn_y``, ``turn_w`` = d). The friction,
    linear in the velocity with the conductances frozen at p, is F(p) - K (q - p) at q
    (p may also be a previous solution's end velocity: ``RELINEARISATIONS``); the step solves
    (M + dt K) z = F(p) - K d for z = (q+ - q) / dt by elimination (K_01 = 0) and returns
    M z: pymunk's own update q += dt M^-1 (M z) then lands on q+. In a steady state
    (q+ = p) the friction is exactly the law's, for any dt.

    Args:
        sums: the summed wrench and K at p (:func:`step_sums`).
        mass: m [kg].
        inertia: I about the centre of mass [kg m^2].
        dt: physics step [s].
        turn_x: d_x, the change of the velocity's x reading from the current frame to
            the end-of-step frame [m/s].
        turn_y: d_y, the same for y [m/s].
        turn_w: d_r, the same for the yaw rate [rad/s] (nonzero when the conductances
            are taken at another yaw rate than the current one).

    Returns:
        The force (end-of-step body x, y) [N] and the torque about the centre of mass
        [N m].
    """
    fx = sums.fx - (sums.kxx * turn_x - sums.kxr * turn_w)
    fy = sums.fy - (sums.kyy * turn_y + sums.kyr * turn_w)
    tq = sums.tq + ((sums.kxr * turn_x - sums.kyr * turn_y) - sums.krr * turn_w)
    a00 = mass + dt * sums.kxx
    a11 = mass + dt * sums.kyy
    a02 = -dt * sums.kxr
    a12 = dt * sums.kyr
    a22 = inertia + dt * sums.krr
    p0 = a02 / a00
    p1 = a12 / a11
    z2 = (tq - p0 * fx - p1 * fy) / (a22 - p0 * a02 - p1 * a12)
    z0 = (fx - a02 * z2) / a00
    z1 = (fy - a12 * z2) / a11
    return mass * z0, mass * z1, inertia * z2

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
"""Times each step is at most solved again with the conductances taken at the previous
solution's end velocity [-]. Each one brings the step closer to the backward Euler step of
the unfrozen law, which lets a contact start to slide within the step
(``docs/physics.md``, "The implicit step")."""

SETTLED_MPS = 1e-6
"""A step stops relinearising once its end velocity lies this close to the velocity its
conductances were taken at (:func:`relinearisation_gap`) [m/s]: solving again would
change the conductances by less than a part in 200 of the smallest slip scale v_eps
(0.2 mm/s), so it would not move the result. In a steady turn this skips most solves."""

GAP_LEVER_M = 0.05
"""The lever that turns a yaw-rate difference into a contact's velocity difference in
:func:`relinearisation_gap`: half the track's contact length [m]."""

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


class FlatTrack(NamedTuple):
    """One track's flat-ground samples, grouped for :func:`flat_sums` (floats or arrays).

    On flat ground every sample of a track lies on the track's line (the same b), carries
    no push and shares the robot's coefficients, so the sums factor: the along-track slip
    and the rolling resistance are the track's, and only the cross slip v_y + r a_k and
    the friction ellipse's 1 / rho_k differ from sample to sample.

    Attributes:
        side: 0 for the left track, 1 for the right.
        b: the track line's y from the centre of mass [m].
        n_roll: sum of load times rolling resistance over the samples [N].
        samples: per sample (a_k, N_k mu_long, N_k mu_lat, N_k mu_lat a_k,
            N_k mu_lat a_k^2) [m, N, N, N m, N m^2].
    """

    side: int
    b: Num
    n_roll: Num
    samples: tuple[tuple[Num, Num, Num, Num, Num], ...]


def flat_tracks(contacts: Sequence[ContactTerms]) -> tuple[FlatTrack, ...]:
    """Group flat-ground contacts by track for :func:`flat_sums`.

    Args:
        contacts: every sample of both tracks, without pivots or pushes (as
            ``contacts.contact_terms`` builds them with no bumps).
    """
    tracks = []
    for side in (0, 1):
        own = [c for c in contacts if c.side == side]
        if not own:
            continue
        n_roll = own[0].n_roll
        for c in own[1:]:
            n_roll = n_roll + c.n_roll
        samples = tuple(
            (c.a, c.n_mu_long, c.n_mu_lat, c.n_mu_lat * c.a, c.n_mu_lat * c.a * c.a) for c in own
        )
        tracks.append(FlatTrack(side, own[0].b, n_roll, samples))
    return tuple(tracks)


def flat_sums(
    vx: Num,
    vy: Num,
    w: Num,
    v_left: Num,
    v_right: Num,
    eps2: Num,
    tracks: Sequence[FlatTrack],
    sqrt: Callable[[Num], Num],
    zero: Num,
) -> StepSums:
    """:func:`step_sums` for flat ground, factored by track (the same law, fewer operations).

    Per track with line b and belt V: u_x = v_x - r b and s_x = u_x - V are the track's,
    and with g_k = 1 / sqrt(s_x^2 + (v_y + r a_k)^2 + v_eps^2) the sums are
    X = sum N_k mu_long g_k, Y = sum N_k mu_lat g_k, Y_a = sum N_k mu_lat a_k g_k and
    Y_aa = sum N_k mu_lat a_k^2 g_k; with C_r = f_r N / sqrt(u_x^2 + v_eps^2):
    f_x = -X s_x - C_r u_x, f_y = -(v_y Y + r Y_a), torque -(v_y Y_a + r Y_aa) - b f_x,
    K_00 = X + C_r, K_11 = Y, -K_02 = (X + C_r) b, K_12 = Y_a, K_22 = (X + C_r) b^2 + Y_aa.

    Args:
        vx: body-frame velocity of the centre of mass along x [m/s].
        vy: the same along y [m/s].
        w: yaw rate [rad/s].
        v_left: left belt speed R W_l [m/s].
        v_right: right belt speed R W_r [m/s].
        eps2: v_eps^2 [m^2/s^2].
        tracks: the grouped contacts (:func:`flat_tracks`).
        sqrt: ``math.sqrt`` for floats, ``numpy.sqrt`` for arrays.
        zero: 0.0, or an array of zeros, to start the sums.

    Returns:
        The sums (:class:`StepSums`), equal to :func:`step_sums` up to rounding.
    """
    fx = fy = tq = kxx = kyy = kxr = kyr = krr = zero
    bl = br = gl = gr = zero
    for side, b, n_roll, samples in tracks:
        ux = vx - w * b
        sx = ux - (v_left if side == 0 else v_right)
        base = sx * sx + eps2
        x_sum = y_sum = ya_sum = yaa_sum = zero
        for a, nmx, nmy, nmya, nmyaa in samples:
            uy = vy + w * a
            g = 1.0 / sqrt(base + uy * uy)
            x_sum = x_sum + nmx * g
            y_sum = y_sum + nmy * g
            ya_sum = ya_sum + nmya * g
            yaa_sum = yaa_sum + nmyaa * g
        cr = n_roll / sqrt(ux * ux + eps2)
        belt = x_sum * sx
        ftx = -belt - cr * ux
        fx = fx + ftx
        fy = fy - (vy * y_sum + w * ya_sum)
        tq = tq - ((vy * ya_sum + w * yaa_sum) + b * ftx)
        cx = x_sum + cr
        cxb = cx * b
        kxx = kxx + cx
        kyy = kyy + y_sum
        kxr = kxr + cxb
        kyr = kyr + ya_sum
        krr = krr + (cxb * b + yaa_sum)
        if side == 0:
            bl, gl = belt, x_sum
        else:
            br, gr = belt, x_sum
    return StepSums(fx, fy, tq, kxx, kyy, kxr, kyr, krr, bl, br, gl, gr)


def relinearisation_gap(ex: Num, ey: Num, ew: Num, px: Num, py: Num, pw: Num) -> Num:
    """How far the end velocity e lies from the velocity p the conductances were taken at.

    |e_x - p_x| + |e_y - p_y| + ``GAP_LEVER_M`` |e_r - p_r| [m/s], an upper bound of the
    change of a contact's velocity at the track's reach: below ``SETTLED_MPS`` the step
    is settled and is not solved again.

    >>> relinearisation_gap(0.1, 0.0, 1.0, 0.1, 0.0, 0.9) < 0.0051
    True
    """
    return abs(ex - px) + abs(ey - py) + GAP_LEVER_M * abs(ew - pw)


def implicit_wrench(
    sums: StepSums,
    mass: Num,
    inertia: Num,
    dt: float,
    turn_x: Num,
    turn_y: Num,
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

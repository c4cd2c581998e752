"""Linear time-varying MPC on the tracking errors, with wheel speed and acceleration limits.

Source: G. Klančar, I. Škrjanc, "Tracking-error model-based predictive control for mobile
robots in real time", Robotics and Autonomous Systems 55, 2007 (the error model and the
linearisation along the predicted motion); the QP is solved by OSQP (B. Stellato et al.,
"OSQP: an operator splitting solver for quadratic programs", Math. Prog. Comp. 12, 2020),
warm-started from the previous solution.

Model. The state is the error in the *reference's* frame, eps = R(theta_d)^T (eta - eta_d)
(eps1 along the reference, eps2 to its left) with e3 = theta - theta_d, and the inputs are
the wheel speeds w = (W_l, W_r) [rad/s], mapped to the unicycle by eq. (19),
u = R (W_l + W_r) / 2 and r = R (W_r - W_l) / d. The error obeys::

    deps1 = u cos e3 - u_d + r_d eps2,   deps2 = u sin e3 - r_d eps1,   de3 = r - r_d   (f)

(In the robot's frame of eq. (6) a turn on the spot swings the position error from e1
into e2 at the rate r e1; a robot far ahead of its reference then finds every turn
costly and stays pointing the wrong way. In the reference's frame it costs nothing.)

Over the horizon (N steps of h, N h about 1 s) the reference is extrapolated with
u_d(t) = u_d + du_d t and a constant r_d (the controller sees one reference sample).
Each control step rolls f forward (Euler steps of h) from the measured error along the
previous solution shifted by one step (the first time: the feedforward wheels
w_ff = ((u_d - d r_d / 2) / R, (u_d + d r_d / 2) / R)), and linearises about that
prediction (e_k, w_k)::

    e_{k+1} = A_k e + B_k w + c_k,   A_k = I + h df/de,   B_k = h df/dw,
    c_k = e_k + h f(e_k, w_k) - A_k e_k - B_k w_k

QP, in the predicted errors e_1..e_N and the wheel speeds w_0..w_{N-1}::

    min  sum_k e_k' Q e_k + (T - 1) e_N' Q e_N + (w_k - w_ff,k)' R_w (w_k - w_ff,k)
         + (w_k - w_{k-1})' S (w_k - w_{k-1})
    s.t. the linearised dynamics,  |w_k| <= W_max,
         |w_k - w_{k-1}| <= a_max h  (|w_0 - w_prev| <= a_max dt for the first move)
         R (W_l,k + W_r,k) / 2 >= u_min

The surge floor u_min (0 by default) keeps the robot driving forwards: without it, a robot
that starts ahead of its reference and facing away finds reversing along the path
cheaper, over one second, than turning round, and tracks the line backwards for ever
(a local optimum of the non-convex problem that the linearisation cannot leave).

w_{-1} = w_prev is the previous command. OSQP meets the constraints to its tolerance; the
first wheel speeds are then clipped to the first move's limits, so the applied command
meets them exactly. The constraint matrix keeps one sparsity pattern,
so each step only updates its values, the linear cost and the bounds, and OSQP starts
from the previous solution shifted by one step. The first wheel speeds are applied.
"""

from __future__ import annotations

import math

import numpy as np
import osqp  # type: ignore[import-untyped, unused-ignore]
from numpy.typing import NDArray
from pydantic import Field
from scipy import sparse  # type: ignore[import-untyped, unused-ignore]

from controllers import base
from sandbox.world.robot import RobotSpec
from sandbox.world.types import Observation, WheelSpeeds, wrap_angle

Array = NDArray[np.float64]


class Mpc:
    """LTV-MPC over about one second; OSQP, warm-started; returns wheel speeds."""

    class Params(base.Params):
        """Horizon, weights and the wheel limits of the MPC."""

        horizon_s: float = Field(1.0, gt=0, le=5.0, description="Prediction horizon N h [s].")
        horizon_steps: int = Field(20, ge=2, le=100, description="Horizon steps N [-].")
        e1_max_m: float = Field(
            0.1, gt=0, description="Along-track error scale (eps1), Q = 1/e^2 [m]."
        )
        e2_max_m: float = Field(0.05, gt=0, description="Cross-track error scale (eps2) [m].")
        e3_max_rad: float = Field(0.3, gt=0, description="Heading error scale [rad].")
        terminal_factor: float = Field(
            5.0, ge=1, le=1000.0, description="Terminal weight T: e_N costs T Q [-]."
        )
        wheel_dev_max_radps: float = Field(
            5.0, gt=0, description="Scale of w - w_ff, R_w = 1/scale^2 [rad/s]."
        )
        wheel_step_max_radps: float = Field(
            2.0, gt=0, description="Scale of w_k - w_{k-1}, S = 1/scale^2 [rad/s]."
        )
        max_wheel_accel_radps2: float = Field(
            50.0, gt=0, le=10000.0, description="Wheel acceleration limit a_max [rad/s^2]."
        )
        tolerance: float = Field(
            1e-5, gt=0, le=1e-2, description="OSQP's absolute and relative tolerances [-]."
        )
        min_surge_mps: float | None = Field(
            0.0,
            le=1.0,
            description=(
                "Lowest surge R (W_l + W_r) / 2 over the horizon [m/s]; 0 (default) keeps "
                "the robot from reversing, unset lets it."
            ),
        )
        max_iter: int = Field(400, ge=10, le=100000, description="OSQP iteration limit [-].")

    def __init__(self, params: Mpc.Params | None = None) -> None:
        self.params = params or Mpc.Params()
        self._solver: osqp.OSQP | None = None
        self._radius = 0.025
        self._gauge = 0.095
        self._w_max = 10.0
        self._previous = np.zeros(2)
        self._plan = np.zeros((0, 2))
        self._x = np.zeros(0)
        self._y = np.zeros(0)
        self._order = np.zeros(0, dtype=np.int64)
        self._pending: tuple[Array, float, int] = (np.zeros((0, 2)), 0.0, 0)
        self.last_status = ""

    def reset(self, spec: RobotSpec, rng: np.random.Generator) -> None:
        """Forget the plan and the solver (rebuilt at the first step)."""
        self._radius = spec.wheel_radius_m
        self._gauge = spec.track_gauge_m
        self._w_max = spec.max_wheel_speed_radps
        self._solver = None
        self._plan = np.zeros((0, 2))
        self._previous = np.zeros(2)

    # ------------------------------------------------------------------ the model

    def _jacobians(self) -> tuple[Array, Array]:
        """du/dw and dr/dw (each length 2), eq. (19)."""
        rad, d = self._radius, self._gauge
        return np.array([0.5 * rad, 0.5 * rad]), np.array([-rad / d, rad / d])

    def _rollout(self, e0: Array, w: Array, ud: Array, rd: float, h: float) -> Array:
        """Errors e_0..e_N of the Euler-discretised model f along wheel speeds w."""
        du, dr = self._jacobians()
        e = np.empty((len(w) + 1, 3))
        e[0] = e0
        for k in range(len(w)):
            u, r = float(du @ w[k]), float(dr @ w[k])
            e1, e2, e3 = e[k]
            e[k + 1] = (
                e1 + h * (u * math.cos(e3) - ud[k] + rd * e2),
                e2 + h * (u * math.sin(e3) - rd * e1),
                e3 + h * (r - rd),
            )
        return e

    def _linearise(
        self, e: Array, w: Array, ud: Array, rd: float, h: float
    ) -> tuple[Array, Array, Array]:
        """A_k (N, 3, 3), B_k (N, 3, 2) and c_k (N, 3) along the prediction (e_k, w_k)."""
        n = len(w)
        du, dr = self._jacobians()
        ek = e[:n]
        u = w @ du
        s3, c3 = np.sin(ek[:, 2]), np.cos(ek[:, 2])
        a = np.zeros((n, 3, 3))
        a[:, 0, 0] = a[:, 1, 1] = a[:, 2, 2] = 1.0
        a[:, 0, 1], a[:, 0, 2] = h * rd, -h * u * s3
        a[:, 1, 0], a[:, 1, 2] = -h * rd, h * u * c3
        b = np.empty((n, 3, 2))
        b[:, 0, :] = h * c3[:, None] * du[None, :]
        b[:, 1, :] = h * s3[:, None] * du[None, :]
        b[:, 2, :] = h * dr[None, :]
        c = e[1:] - np.einsum("kij,kj->ki", a, ek) - np.einsum("kij,kj->ki", b, w)
        return a, b, c

    # ------------------------------------------------------------------ the QP

    def _setup(self, n: int, dt: float) -> None:
        """Build the QP's fixed structure and the OSQP workspace."""
        p = self.params
        nx, nw = 3 * n, 2 * n
        q_diag = np.array([p.e1_max_m**-2, p.e2_max_m**-2, p.e3_max_rad**-2])
        state_w = np.tile(q_diag, n)
        state_w[-3:] *= p.terminal_factor
        rw, sw = p.wheel_dev_max_radps**-2, p.wheel_step_max_radps**-2
        diff = sparse.eye(nw, format="csc") - sparse.eye(nw, k=-2, format="csc")
        wheel_block = rw * sparse.eye(nw) + sw * (diff.T @ diff)
        hess = sparse.block_diag([sparse.diags(state_w), wheel_block], format="csc")
        self._rw, self._sw = rw, sw
        # Constraint rows: dynamics (nx), wheel bounds (nw), wheel steps (nw); the
        # pattern is fixed and every (row, col) appears once.
        rows: list[int] = []
        cols: list[int] = []
        for k in range(n):
            for i in range(3):
                rows.append(3 * k + i)
                cols.append(3 * k + i)  # e_{k+1}
                if k > 0:
                    for j in range(3):
                        rows.append(3 * k + i)
                        cols.append(3 * (k - 1) + j)  # -A_k e_k
                for j in range(2):
                    rows.append(3 * k + i)
                    cols.append(nx + 2 * k + j)  # -B_k w_k
        for m in range(nw):
            rows.append(nx + m)
            cols.append(nx + m)
            rows.append(nx + nw + m)
            cols.append(nx + m)
            if m >= 2:
                rows.append(nx + nw + m)
                cols.append(nx + m - 2)
        for k in range(n):
            for j in range(2):
                rows.append(nx + 2 * nw + k)
                cols.append(nx + 2 * k + j)
        ids = np.arange(1, len(rows) + 1, dtype=np.float64)
        pattern = sparse.csc_matrix((ids, (rows, cols)), shape=(nx + 2 * nw + n, nx + nw))
        self._order = pattern.data.astype(np.int64) - 1
        self._n_entries = len(rows)
        self._shape = pattern.shape
        values = self._constraint_values(np.tile(np.eye(3), (n, 1, 1)), np.zeros((n, 3, 2)))
        matrix = sparse.csc_matrix(
            (values[self._order], pattern.indices, pattern.indptr), shape=pattern.shape
        )
        lower = np.full(matrix.shape[0], -1.0)
        upper = np.full(matrix.shape[0], 1.0)
        solver = osqp.OSQP()
        solver.setup(
            sparse.triu(hess, format="csc"),
            np.zeros(nx + nw),
            matrix,
            lower,
            upper,
            warm_starting=True,
            polishing=False,
            verbose=False,
            eps_abs=p.tolerance,
            eps_rel=p.tolerance,
            max_iter=p.max_iter,
        )
        self._solver = solver
        self._n, self._dt_setup = n, dt

    def _constraint_values(self, a: Array, b: Array) -> Array:
        """The constraint matrix's values in the pattern's (row, col) order of _setup."""
        n = len(a)
        block = np.concatenate([np.ones((n, 3, 1)), -a, -b], axis=2)  # per row: 1, -A, -B
        tail = np.ones(3 * 2 * n - 2 + 2 * n)
        steps = np.arange(2, 2 * n)  # the -w_{k-1} entries of the step rows
        tail[2 * 2 + 3 * (steps - 2) + 2] = -1.0
        return np.concatenate([block[0][:, [0, 4, 5]].ravel(), block[1:].ravel(), tail])

    # ------------------------------------------------------------------ control

    def control(self, obs: Observation) -> WheelSpeeds:
        """Solve the QP and apply the first wheel speeds."""
        self.prepare(obs)
        return self.solve()

    def prepare(self, obs: Observation) -> None:
        """Linearise along the shifted plan and load this step's QP into the solver."""
        p = self.params
        n = p.horizon_steps
        h = p.horizon_s / n
        if self._solver is None or self._dt_setup != obs.dt:
            self._setup(n, obs.dt)
            self._previous = np.clip(
                np.array(obs.wheel_speeds, dtype=np.float64), -self._w_max, self._w_max
            )
        assert self._solver is not None
        ref = obs.reference
        cd, sd = math.cos(ref.theta), math.sin(ref.theta)
        dx, dy = obs.pose.x - ref.x, obs.pose.y - ref.y
        e0 = np.array(
            [cd * dx + sd * dy, -sd * dx + cd * dy, wrap_angle(obs.pose.theta - ref.theta)]
        )
        t = h * np.arange(n)
        ud = np.maximum(ref.u_d + ref.du_d * t, 0.0)
        half = 0.5 * self._gauge * ref.r_d
        w_ff = np.clip(
            np.stack([(ud - half) / self._radius, (ud + half) / self._radius], 1),
            -self._w_max,
            self._w_max,
        )
        shifted = len(self._plan) == n
        plan = np.vstack([self._plan[1:], self._plan[-1:]]) if shifted else w_ff.copy()
        pred = self._rollout(e0, plan, ud, ref.r_d, h)
        a, b, c = self._linearise(pred, plan, ud, ref.r_d, h)
        nx, nw = 3 * n, 2 * n
        eq = c.copy()
        eq[0] += a[0] @ e0
        step = p.max_wheel_accel_radps2 * h
        first = p.max_wheel_accel_radps2 * obs.dt
        steps_l = np.full(nw, -step)
        steps_u = np.full(nw, step)
        steps_l[:2] = self._previous - first
        steps_u[:2] = self._previous + first
        floor = -math.inf if p.min_surge_mps is None else 2.0 * p.min_surge_mps / self._radius
        lower = np.concatenate([eq.ravel(), np.full(nw, -self._w_max), steps_l, np.full(n, floor)])
        upper = np.concatenate(
            [eq.ravel(), np.full(nw, self._w_max), steps_u, np.full(n, math.inf)]
        )
        lin = np.zeros(nx + nw)
        lin[nx:] = -self._rw * w_ff.ravel()
        lin[nx : nx + 2] -= self._sw * self._previous
        values = self._constraint_values(a, b)
        solver = self._solver
        solver.update(q=lin, l=lower, u=upper, Ax=values[self._order])
        solver.warm_start(x=np.concatenate([pred[1:].ravel(), plan.ravel()]))
        self._pending = (plan, first, nx)

    def solve(self) -> WheelSpeeds:
        """Solve the loaded QP (OSQP, warm-started) and return the first wheel speeds."""
        assert self._solver is not None
        plan, first, nx = self._pending
        n = self.params.horizon_steps
        result = self._solver.solve(raise_error=False)
        self.last_status = str(result.info.status)
        x = result.x
        if x is None or not np.all(np.isfinite(x)):
            wheels = np.clip(plan[0], self._previous - first, self._previous + first)
            self._plan = plan
        else:
            self._plan = np.asarray(x[nx:], dtype=np.float64).reshape(n, 2)
            # OSQP meets the constraints to its tolerance; the applied command meets the
            # acceleration and speed limits exactly.
            step = np.clip(self._plan[0], self._previous - first, self._previous + first)
            wheels = np.clip(step, -self._w_max, self._w_max)
        self._previous = wheels
        return WheelSpeeds(float(wheels[0]), float(wheels[1]))

"""The registry of built-in controllers: name -> ``module:Class`` (imported lazily).

Plug-ins (entry points, files, modules) are resolved by :mod:`controllers.plugins`, which
reads this table first; :func:`controllers.make_controller` builds one.
"""

from __future__ import annotations

from typing import Any

from sandbox.world.registry import Registry

CONTROLLERS: Registry[type[Any]] = Registry("controller")
CONTROLLERS.add(
    "feedforward",
    "controllers.feedforward:Feedforward",
    "reference velocities only (u_d, r_d), no feedback: the open-loop baseline",
)
CONTROLLERS.add(
    "smc1",
    "controllers.smc1:Smc1",
    "first-strategy sliding mode (unicycle), the exact law (docs/paper.md) with gain k0",
)
CONTROLLERS.add(
    "smc1-paper",
    "controllers.smc1:Smc1Paper",
    "first-strategy sliding mode with eq. (12) exactly as printed (for reproduction)",
)
CONTROLLERS.add(
    "smc2",
    "controllers.smc2:Smc2",
    "second-strategy sliding mode with sway (u, v, r), eq. (13)-(16)",
)
CONTROLLERS.add(
    "kanayama",
    "controllers.kanayama:Kanayama",
    "Kanayama et al. 1990 Lyapunov tracking law: the classic unicycle baseline",
)
CONTROLLERS.add(
    "icr-smc",
    "controllers.icr:IcrSmc",
    "first-strategy SMC on the unicycle point x_ICRv, identified-ICR wheel mapping, lag lead",
)

CONTROLLERS.add(
    "pure-pursuit",
    "controllers.pure_pursuit:PurePursuit",
    "Coulter 1992 pure pursuit towards a goal a lookahead ahead on the reference",
)
CONTROLLERS.add(
    "stanley",
    "controllers.stanley:Stanley",
    "Thrun et al. 2006 heading plus cross-track law on a virtual bicycle",
)
CONTROLLERS.add(
    "lqr",
    "controllers.lqr:Lqr",
    "discrete LQR on the linearised tracking errors, gain-scheduled on u_d",
)
CONTROLLERS.add(
    "mpc",
    "controllers.mpc:Mpc",
    "linear time-varying MPC over 1 s with wheel speed and acceleration limits (OSQP)",
)
CONTROLLERS.add(
    "icr-adaptive",
    "controllers.icr_adaptive:IcrAdaptive",
    "icr-smc with the ICRs estimated online by an EKF (Pentzer et al. 2014)",
)

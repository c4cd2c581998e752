"""Observation and action modes of the environment, scaled to [-1, 1] with honest bounds.

Every vector observation lies in [-1, 1] by construction (no value is ever clipped on a
level whose reference stays within the robot's top speed and turn rate and whose robot
stays in the arena, which a test checks on every shipped level):

``errors`` (8 values), the tracking errors of the *sensed* pose, eq. (6):

====  ============  ============================================  ==========================
 i     name          meaning                                       scaling
====  ============  ============================================  ==========================
 0     e1            along-track error [m]                         e1 / (|e1| + s), s = 0.1 m
 1     e2            cross-track error [m] (left of the path > 0)  e2 / (|e2| + s)
 2     sin_e3        sine of the heading error theta - theta_d     -
 3     cos_e3        cosine of the heading error                   -
 4     u_d           reference surge speed, eq. (10) [m/s]         / top speed R W_max
 5     r_d           reference yaw rate, eq. (11) [rad/s]          / top turn rate 2 R W_max / d
 6     wheel_left    measured left wheel speed [rad/s]             / W_max
 7     wheel_right   measured right wheel speed [rad/s]            / W_max
====  ============  ============================================  ==========================

The errors are squashed, e / (|e| + s), which is odd, monotonic and always inside (-1, 1):
resolution where it matters (0.33 at 5 cm) and a bound that cannot be broken; invert it
with e = s x / (1 - |x|).

``pose`` (12 values): the sensed pose and the reference in the arena, x and y as
2 x / width - 1 and 2 y / height - 1, headings as sine and cosine, then u_d, r_d and the
wheels scaled as above: x, y, sin theta, cos theta, x_d, y_d, sin theta_d, cos theta_d,
u_d, r_d, wheel_left, wheel_right.

``image``: a ``Dict`` of ``image``, the synthetic overhead webcam frame of the true pose
((height, width, 3) ``uint8``, BGR as the camera gives it) and ``state``, the reference and
the wheels (entries 4 to 11 of ``pose``).

Actions, ``Box(-1, 1, (2,))``:

- ``wheels``: the left and right wheel speed commands over W_max;
- ``twist``: the surge u over the top speed R W_max and the yaw rate r over the top turn
  rate 2 R W_max / d; the wheels are W_L = W_max (a_u - a_r), W_R = W_max (a_u + a_r), both
  scaled by one factor when one exceeds W_max (the curvature is kept, as
  ``sandbox.sim.drive.twist_to_wheels`` does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from sandbox.world.level import Level

FloatArray = NDArray[np.float64]

ObservationMode = Literal["errors", "pose", "image"]
ActionMode = Literal["wheels", "twist"]
OBSERVATION_MODES: tuple[str, ...] = ("errors", "pose", "image")
ACTION_MODES: tuple[str, ...] = ("wheels", "twist")

ERROR_SCALE_M = 0.1
"""s in the squashed errors e / (|e| + s) [m]."""

OBSERVATION_NAMES: dict[str, tuple[str, ...]] = {
    "errors": ("e1", "e2", "sin_e3", "cos_e3", "u_d", "r_d", "wheel_left", "wheel_right"),
    "pose": (
        "x",
        "y",
        "sin_theta",
        "cos_theta",
        "x_d",
        "y_d",
        "sin_theta_d",
        "cos_theta_d",
        "u_d",
        "r_d",
        "wheel_left",
        "wheel_right",
    ),
    "state": (
        "x_d",
        "y_d",
        "sin_theta_d",
        "cos_theta_d",
        "u_d",
        "r_d",
        "wheel_left",
        "wheel_right",
    ),
}
"""The entries of each vector observation, in order (the ``state`` of ``image``)."""

DEFAULT_IMAGE_SIZE_PX = (80, 60)
"""Width and height of the ``image`` observation [px]."""


def check_mode(kind: str, value: str, known: tuple[str, ...]) -> None:
    """Reject an unknown observation or action mode with the known ones."""
    if value not in known:
        raise ValueError(f"{kind} must be one of {', '.join(known)}; got {value!r}")


@dataclass(frozen=True, slots=True)
class Scales:
    """The constants that scale one robot's observation (arrays: one per robot).

    Attributes:
        top_speed: R W_max [m/s].
        top_rate: 2 R W_max / d [rad/s].
        max_wheel: W_max [rad/s].
        width: arena width [m].
        height: arena height [m].
    """

    top_speed: Any
    top_rate: Any
    max_wheel: Any
    width: Any
    height: Any

    @classmethod
    def of(cls, levels: list[Level]) -> Scales:
        """The scales of each level's robot and arena, as (N,) arrays."""
        specs = [lv.robot for lv in levels]
        top = np.array([s.max_track_speed_mps for s in specs])
        gauge = np.array([s.track_gauge_m for s in specs])
        return cls(
            top_speed=top,
            top_rate=2.0 * top / gauge,
            max_wheel=np.array([s.max_wheel_speed_radps for s in specs]),
            width=np.array([lv.arena.width_m for lv in levels]),
            height=np.array([lv.arena.height_m for lv in levels]),
        )


def vector_size(mode: str) -> int:
    """Length of the vector observation (``state`` for ``image``)."""
    return len(OBSERVATION_NAMES["state" if mode == "image" else mode])


def observation_space(mode: str, image_size_px: tuple[int, int]) -> spaces.Space[Any]:
    """The observation space of one environment in ``mode``."""
    check_mode("observation", mode, OBSERVATION_MODES)
    vector = spaces.Box(-1.0, 1.0, shape=(vector_size(mode),), dtype=np.float32)
    if mode != "image":
        return vector
    width, height = image_size_px
    image = spaces.Box(0, 255, shape=(height, width, 3), dtype=np.uint8)
    return spaces.Dict({"image": image, "state": vector})


def action_space() -> spaces.Box:
    """Both action modes: ``Box(-1, 1, (2,))``."""
    return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


def squash(e: FloatArray, scale: float = ERROR_SCALE_M) -> FloatArray:
    """Squash an error: e / (|e| + s), inside (-1, 1) [-].

    >>> float(squash(np.array(0.1))), float(squash(np.array(-0.1)))
    (0.5, -0.5)
    """
    return e / (np.abs(e) + scale)


def cos_sin(angle: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Cosine and sine element by element with the C library's ``math`` functions.

    numpy's SIMD loops may differ from them in the last bit; the single environment and the
    vector environment both use this, so that they give the same bits.
    """
    values = angle.ravel().tolist()
    co = np.fromiter(map(math.cos, values), np.float64, len(values)).reshape(angle.shape)
    si = np.fromiter(map(math.sin, values), np.float64, len(values)).reshape(angle.shape)
    return co, si


def tracking_errors(
    pose: FloatArray, reference: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Eq. (6) for N robots: e1, e2 [m] in each robot's frame and e3 = theta - theta_d [rad].

    Args:
        pose: (N, 3) poses x [m], y [m], theta [rad].
        reference: (N, >= 3) reference x_d [m], y_d [m], theta_d [rad], ...
    """
    co, si = cos_sin(pose[:, 2])
    dx, dy = pose[:, 0] - reference[:, 0], pose[:, 1] - reference[:, 1]
    return dx * co + dy * si, -dx * si + dy * co, pose[:, 2] - reference[:, 2]


def features(
    mode: str,
    sensed: FloatArray,
    reference: FloatArray,
    wheels: FloatArray,
    scales: Scales,
) -> NDArray[np.float32]:
    """The vector observation of N robots, (N, size) ``float32``, clipped to [-1, 1].

    Args:
        mode: ``errors``, ``pose`` or ``image`` (its ``state``).
        sensed: (N, 3) sensed poses x [m], y [m], theta [rad].
        reference: (N, 5) reference x_d [m], y_d [m], theta_d [rad], u_d [m/s], r_d [rad/s].
        wheels: (N, 2) measured wheel speeds [rad/s].
        scales: the robots' scales.
    """
    x, y, th = sensed[:, 0], sensed[:, 1], sensed[:, 2]
    xd, yd, thd, ud, rd = (reference[:, k] for k in range(5))
    common = [
        ud / scales.top_speed,
        rd / scales.top_rate,
        wheels[:, 0] / scales.max_wheel,
        wheels[:, 1] / scales.max_wheel,
    ]
    if mode == "errors":
        e1, e2, e3 = tracking_errors(sensed, reference)
        cos_e3, sin_e3 = cos_sin(e3)
        cols = [squash(e1), squash(e2), sin_e3, cos_e3, *common]
    else:
        cos_d, sin_d = cos_sin(thd)
        ref = [2.0 * xd / scales.width - 1.0, 2.0 * yd / scales.height - 1.0, sin_d, cos_d]
        if mode == "pose":
            co, si = cos_sin(th)
            cols = [
                2.0 * x / scales.width - 1.0,
                2.0 * y / scales.height - 1.0,
                si,
                co,
                *ref,
                *common,
            ]
        else:
            cols = [*ref, *common]
    out = np.column_stack(cols).astype(np.float32)
    return np.clip(out, -1.0, 1.0)


def action_to_wheels(mode: str, action: FloatArray, max_wheel: FloatArray) -> FloatArray:
    """Normalised actions (N, 2), clipped to [-1, 1], as wheel commands (N, 2) [rad/s].

    >>> action_to_wheels("twist", np.array([[1.0, 0.5]]), np.array([10.0])).tolist()
    [[3.333333333333333, 10.0]]
    """
    a = np.clip(action, -1.0, 1.0)
    if mode == "twist":
        left = a[:, 0] - a[:, 1]
        right = a[:, 0] + a[:, 1]
        peak = np.maximum(np.maximum(np.abs(left), np.abs(right)), 1.0)
        a = np.column_stack([left / peak, right / peak])
    return a * max_wheel[:, None]


def camera_for_observation(level: Level, image_size_px: tuple[int, int]) -> Any:
    """The level's camera at the observation's resolution (focal length scaled with it)."""
    spec = level.sensor.camera
    width, height = image_size_px
    scale = min(width / spec.width_px, height / spec.height_px)
    update: dict[str, Any] = {
        "width_px": width,
        "height_px": height,
        "focal_px": spec.focal_px * scale,
    }
    for name in ("principal_x_px", "principal_y_px"):
        value = getattr(spec, name)
        if value is not None:
            update[name] = value * scale
    return spec.model_copy(update=update)


def wrap(angle: float) -> float:
    """An angle [rad] wrapped to [-pi, pi]."""
    return math.remainder(angle, 2.0 * math.pi)

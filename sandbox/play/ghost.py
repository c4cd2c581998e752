"""A ghost to race: a recorded run's poses over time, drawn faintly beside the robot.

A recording holds inputs, not poses; :func:`ghost_from_recording` replays it headless
(bit for bit, :func:`~sandbox.play.session.replay_session`) and keeps the true pose of
every control step. :meth:`Ghost.pose_at` gives the pose at a simulation time (the last
step at or before it; the final pose once the recorded run is over). No pygame here.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sandbox.play.record import RecordError, Recording, load_recording
from sandbox.play.session import replay_session
from sandbox.sim.log import RunLog
from sandbox.world.level import Level
from sandbox.world.types import Pose


@dataclass(frozen=True)
class Ghost:
    """Poses of a run at its control steps.

    Attributes:
        label: who or what it is (shown in the panel).
        t: step times, increasing, (n,) [s].
        xy_theta: true poses at those times, (n, 3) [m, m, rad].
    """

    label: str
    t: NDArray[np.float64]
    xy_theta: NDArray[np.float64]

    @classmethod
    def from_log(cls, label: str, start: Pose, log: RunLog) -> Ghost:
        """The poses of a run's log (each row: the pose at the start of its step).

        ``start`` is the pose at t = 0 when the log is empty.
        """
        if len(log) == 0:
            return cls(label, np.zeros(1), np.array([[start.x, start.y, start.theta]]))
        cols = log.columns()
        return cls(label, cols["t"], np.column_stack((cols["x"], cols["y"], cols["theta"])))

    def pose_at(self, t: float) -> Pose:
        """The pose at time ``t`` [s]: that of the last step at or before it.

        >>> g = Ghost("g", np.array([0.0, 0.1, 0.2]), np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.]]))
        >>> g.pose_at(0.15).x, g.pose_at(9.0).x
        (1.0, 2.0)
        """
        i = int(np.searchsorted(self.t, t + 1e-9, side="right")) - 1
        x, y, theta = self.xy_theta[max(i, 0)]
        return Pose(float(x), float(y), float(theta))


def ghost_from_recording(recording: Recording, label: str) -> Ghost:
    """Replay ``recording`` headless and keep its poses.

    Raises:
        RecordError: the recording is invalid or does not fit its level.
    """
    session = replay_session(recording)
    start = Pose(*session.level.start_pose_rad)
    return Ghost.from_log(label, start, session.sim.log)


def load_ghost(path: Path, level: Level, label: str | None = None) -> Ghost:
    """The ghost of the recording at ``path``, checked to be a run of ``level``.

    Raises:
        RecordError: the file is not a valid recording, or it was made on another level.
    """
    recording = load_recording(path)
    recorded = recording.validated_level()
    if recorded.name != level.name:
        raise RecordError(
            f"--ghost {path}: recorded on level {recorded.name!r}, not {level.name!r}"
        )
    return ghost_from_recording(recording, label or path.stem)

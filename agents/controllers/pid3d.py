"""The PID autopilot of :mod:`agents.controllers.pid` on both gimbal axes of ``FlexRocket3D-v0``.

Two independent PID channels per rocket with the planar gains, filter and
inner servo: the pitch channel flies entries 0-10 of the 3-D ``sensors`` observation, which
are the planar observation of the pitch plane; the yaw channel flies the same observation
built from the yaw-plane entries 11-15 and *mirrored*, so that the planar law applies
unchanged.  The mirror is the reflection y1 <-> z1 that maps the yaw plane onto the pitch
plane: translations keep their sign (specific force along z1 -> along y1), rotations change it
(a rotation about y1 becomes one about -z1), so the yaw channel sees the attitude -psi, the
rate -omega_2, the gimbal -delta_1 and its output is negated back into delta_1 (torque
tau_1).  Its reference is zero yaw (:func:`agents.controllers.observations.yaw_view`).
The reflection is exact for the rocket's dynamics except
for gravity, which acts in the pitch plane only (the pitch program's trim); the yaw channel
meets only the crosswind.  Roll is left free (no roll authority).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .base import reset_rows
from .common import Actuator
from .observations import N_SENSORS, yaw_view
from .pid import PIDConfig, PIDController

__all__ = ["PID3DController", "yaw_view"]


class PID3DController:
    """Pitch and yaw PID channels for N rockets of the 3-D env: one
    :class:`~agents.controllers.pid.PIDController` over 2N rows (rows 0..N-1 the pitch
    channels, N..2N-1 the yaw channels).

    Parameters
    ----------
    config : gains and filter (both channels).
    actuator : action mode, limits and nozzle inertia (:meth:`Actuator.from_task` of the 3-D
        task).
    dt : control interval (s).
    n : number of rockets N.
    """

    name = "pid"
    observation_mode = "sensors"

    def __init__(self, config: PIDConfig, actuator: Actuator, dt: float, n: int = 1) -> None:
        self.channels = PIDController(config, actuator, dt, 2 * int(n))
        self.config, self.actuator, self.dt = config, actuator, self.channels.dt
        self.n = int(n)

    @classmethod
    def from_env(cls, env: Any, config: PIDConfig | None = None) -> PID3DController:
        """For a ``FlexRocket3D-v0`` env (``gymnasium.make`` result or the env itself) or its
        vector env (one rocket per sub-env)."""
        task = env.unwrapped.task
        n = getattr(env, "num_envs", 1)
        return cls(config or PIDConfig.load(), Actuator.from_task(task), task.dt, n)

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """Zero both channels' integrators and filters of the rockets in ``mask``."""
        rows = reset_rows(self.n, mask)
        self.channels.reset(np.concatenate([rows, rows]))

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Scaled actions (pitch, yaw), shape (N, 2) float32, for (N, 17) 3-D sensors
        observations."""
        yaw = yaw_view(obs)  # checks the shape
        o = np.asarray(obs, dtype=np.float32)
        a = self.channels.act(np.concatenate([o[:, :N_SENSORS], yaw]))[:, 0]
        return np.stack([a[: self.n], -a[self.n :]], axis=1)

"""The PID autopilot of :mod:`agents.pid` on both gimbal axes of ``FlexRocket3D-v0``.

Two independent :class:`~agents.pid.PIDController` channels with the planar gains, filter and
inner servo: the pitch channel flies entries 0-10 of the 3-D ``sensors`` observation, which
are the planar observation of the pitch plane; the yaw channel flies the same observation
built from the yaw-plane entries 11-15 and *mirrored*, so that the planar law applies
unchanged.  The mirror is the reflection y1 <-> z1 that maps the yaw plane onto the pitch
plane: translations keep their sign (specific force along z1 -> along y1), rotations change it
(a rotation about y1 becomes one about -z1), so the yaw channel sees the attitude -psi, the
rate -omega_2, the gimbal -delta_1 and its output is negated back into delta_1 (torque
tau_1).  Its reference is zero yaw.  The reflection is exact for the rocket's dynamics except
for gravity, which acts in the pitch plane only (the pitch program's trim); the yaw channel
meets only the crosswind.  Roll is left free (no roll authority).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .common import Actuator
from .pid import PIDConfig, PIDController

__all__ = ["PID3DController", "yaw_view"]


def yaw_view(obs: NDArray[np.floating]) -> NDArray[np.float32]:
    """The mirrored yaw-plane observation in the planar ``sensors`` layout (11 entries)."""
    o = np.asarray(obs, dtype=np.float64)
    v = np.empty(11)
    v[0] = -o[11] * 0.1 / (0.5 * math.pi)  # attitude -psi (planar scale pi/2)
    v[1] = -o[12]  # rate -omega_2
    v[2] = o[13]  # specific force along z1
    v[3:6] = o[3:6]  # altitude, speed, dynamic pressure
    v[6] = -o[14]  # gimbal -delta_1
    v[7] = -o[15]
    v[8] = 0.0  # reference: zero yaw
    v[9] = o[11]  # reference - attitude = +psi (scale 0.1)
    v[10] = o[10]
    return v.astype(np.float32)


class PID3DController:
    """Pitch and yaw PID channels (:class:`~agents.pid.PIDController`) for the 3-D env.

    Parameters
    ----------
    config : gains and filter (both channels).
    actuator : action mode, limits and nozzle inertia (:meth:`Actuator.from_task` of the 3-D
        task).
    dt : control interval (s).
    """

    name = "pid"
    observation_mode = "sensors"

    def __init__(self, config: PIDConfig, actuator: Actuator, dt: float) -> None:
        self.pitch = PIDController(config, actuator, dt)
        self.yaw = PIDController(config, actuator, dt)
        self.config, self.actuator, self.dt = config, actuator, self.pitch.dt

    @classmethod
    def from_env(cls, env: Any, config: PIDConfig | None = None) -> PID3DController:
        """For a ``FlexRocket3D-v0`` env (``gymnasium.make`` result or the env itself)."""
        task = env.unwrapped.task
        return cls(config or PIDConfig.load(), Actuator.from_task(task), task.dt)

    def reset(self) -> None:
        """Zero both channels' integrators and filters."""
        self.pitch.reset()
        self.yaw.reset()

    def act(
        self, obs: NDArray[np.float32], info: dict[str, Any] | None = None
    ) -> NDArray[np.float32]:
        """Scaled actions (pitch, yaw), shape (2,) float32, for one 3-D sensors observation."""
        o = np.asarray(obs)
        if o.shape != (17,):
            raise ValueError(
                f"obs: PID3DController flies the 17-entry sensors observation of "
                f"FlexRocket3D-v0, got shape {o.shape}"
            )
        a_p = self.pitch.act(o[:11], info)[0]
        a_y = -self.yaw.act(yaw_view(o), info)[0]
        return np.array([a_p, a_y], dtype=np.float32)

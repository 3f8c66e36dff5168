"""Residual reinforcement learning on top of the PID autopilot (Johannink et al. 2019).

The pipeline key ``residual: pid`` (agents/training.py) trains a policy whose output
``a`` in [-1, 1] is a *correction* of the PID autopilot of :mod:`agents.controllers.pid`: at
every control step the PID computes its nozzle-angle command ``cmd`` from the raw sensors
observation, the residual adds ``residual_scale_deg * a`` (deg) to it, and the sum, clipped
to the gimbal limit, goes through the PID's own output stage (``angle`` mode: cmd / limit;
``torque`` mode: the inner gimbal servo, :func:`agents.controllers.common.output_stage`).
So ``a = 0`` is exactly the PID, and the policy's actions are on the scale of the PID's
commands (a degree) rather than of the torque limit (the PID's torques are ~0.005 of full
scale, which Gaussian exploration noise on a torque action would swamp).  ``residual:
pid_lr`` puts the residual on the PID with load relief (:mod:`agents.controllers.pid_lr`)
instead, on ``FlexRocket-v0`` or ``FlexRocket-v1`` (the training env id).

The PID keeps its own state (integrator, bending filters) and runs on the observations
alone: the residual does not feed back into its anti-windup.  With ``residual_filter_hz`` the
residual first goes through a 2nd-order low-pass (damping 0.7, Tustin at the control rate,
zero initial state at every episode start): a policy that reacts to the noisy, bending-laden
sensors otherwise dithers the nozzle (gimbal rate 5 deg/s RMS against the PID's 0.7) and
excites bending mode 1 (4.4 Hz), which raised the peak root bending moment by half.

- :class:`ResidualPIDVecEnv`: the training/eval ``VecEnvWrapper`` (inside ``VecNormalize``,
  so the PID sees raw observations) with a :class:`~agents.controllers.pid.PIDController`
  of one row per rocket; the PID rows of the sub-envs whose episodes ended are reset (the
  VecEnvs of the pipeline reset done sub-envs in the same step, :mod:`agents.vec_adapter`).
- :func:`combine`: the output stage, shared with the
  :class:`~agents.controllers.sb3.SB3Controller` of a residual policy.
- :class:`ResidualPIDEnv` (:mod:`agents.controllers.residual_env`): the same on one env, the
  env id ``flexrocket/FlexRocketResidual-v0`` (the PID inside the env).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from flexrocket_env import ENV_ID

from .residual_env import (
    BASES,
    DEFAULT_SCALE_DEG,
    ResidualPIDEnv,
    combine,
    make_pid,
    make_residual_env,
    residual_filter,
    residual_settings,
)

__all__ = [
    "DEFAULT_SCALE_DEG",
    "RESIDUALS",
    "ResidualPIDEnv",
    "ResidualPIDVecEnv",
    "combine",
    "make_pid",
    "make_residual_env",
    "residual_filter",
    "residual_settings",
]

#: allowed values of the ``residual`` pipeline key (None: off)
RESIDUALS = BASES


class ResidualPIDVecEnv(VecEnvWrapper):
    """The policy's action in [-1, 1] is a residual on the PID's nozzle-angle command.

    Parameters
    ----------
    venv : VecEnv of ``FlexRocket-v0`` rockets with ``sensors`` observations (raw, i.e. not
        normalised) that resets done sub-envs in the same step (SB3 convention).
    env_kwargs : the envs' keyword arguments (action mode, limits for the PID).
    scale_deg : command residual (deg) at an action of +-1.
    filter_hz : low-pass of the residual (Hz), or None.
    base : the autopilot under the residual, one of :data:`RESIDUALS` (``pid_lr``: the PID
        with load relief, :mod:`agents.controllers.pid_lr`).
    env_id : the planar env id the rows fly (``FlexRocket-v0`` or ``-v1``; the task of
        ``env_kwargs`` is read with it).
    """

    def __init__(
        self,
        venv: VecEnv,
        env_kwargs: Mapping[str, Any],
        scale_deg: float,
        filter_hz: float | None = None,
        base: str = "pid",
        env_id: str = ENV_ID,
    ) -> None:
        super().__init__(venv)
        self.pid = make_pid(env_kwargs, venv.num_envs, base, env_id)
        self.scale_deg = float(scale_deg)
        self.scale_rad = math.radians(self.scale_deg)
        self.filter = residual_filter(filter_hz, self.pid.dt, venv.num_envs)
        self._obs: NDArray[np.float32] | None = None

    def _reset_rows(self, rows: NDArray[np.bool_]) -> None:
        self.pid.reset(rows)
        if self.filter is not None:
            self.filter.reset(0.0, rows)

    def reset(self) -> VecEnvObs:
        obs = self.venv.reset()
        self._reset_rows(np.ones(self.num_envs, dtype=bool))
        self._obs = np.asarray(obs)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("ResidualPIDVecEnv: step before reset")
        r = np.clip(np.asarray(actions, dtype=np.float32).reshape(self.num_envs), -1.0, 1.0)
        r = r.astype(np.float64)
        if self.filter is not None:
            r = self.filter(r)
        self.pid.command(self._obs)
        self.venv.step_async(combine(self.pid, self._obs, r, self.scale_rad))

    def step_wait(self) -> VecEnvStepReturn:
        obs, rew, dones, infos = self.venv.step_wait()
        if np.any(dones):  # the returned obs of done rows are the next episodes' first
            self._reset_rows(np.asarray(dones, dtype=bool))
        self._obs = np.asarray(obs)
        return obs, rew, dones, infos

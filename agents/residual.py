"""Residual reinforcement learning on top of the PID autopilot (Johannink et al. 2019).

The pipeline key ``residual: pid`` (agents/training.py) trains a policy whose output
``a`` in [-1, 1] is a *correction* of the PID autopilot of :mod:`agents.pid`: at every
control step the PID computes its nozzle-angle command ``cmd`` from the raw sensors
observation, the residual adds ``residual_scale_deg * a`` (deg) to it, and the sum, clipped
to the gimbal limit, goes through the PID's own output stage (``angle`` mode: cmd / limit;
``torque`` mode: the inner gimbal servo, :func:`agents.common.output_stage`).  So ``a = 0`` is
exactly the PID, and the policy's actions are on the scale of the PID's commands (a degree)
rather than of the torque limit (the PID's torques are ~0.005 of full scale, which Gaussian
exploration noise on a torque action would swamp).

The PID keeps its own state (integrator, bending filters) and runs on the observations
alone: the residual does not feed back into its anti-windup.  With ``residual_filter_hz`` the
residual first goes through a 2nd-order low-pass (damping 0.7, Tustin at the control rate,
zero initial state at every episode start): a policy that reacts to the noisy, bending-laden
sensors otherwise dithers the nozzle (gimbal rate 5 deg/s RMS against the PID's 0.7) and
excites bending mode 1 (4.4 Hz), which raised the peak root bending moment by half.

- :class:`ResidualPIDVecEnv`: the training/eval ``VecEnvWrapper`` (inside ``VecNormalize``,
  so the PID sees raw observations) with an :class:`agents.pid_batch.BatchPID` over the
  rockets; the PID rows of the sub-envs whose episodes ended are reset (the VecEnvs of the
  pipeline reset done sub-envs in the same step, :mod:`agents.vec_adapter`).
- :func:`combine`: the output stage, for the scalar PID (:class:`agents.sb3.SB3Controller`
  of a residual policy) and the batch alike, in the same floating-point operations.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from flexrocket_env.config import ConfigError

from .common import output_stage

__all__ = [
    "RESIDUALS",
    "ResidualPIDVecEnv",
    "combine",
    "make_pid",
    "residual_filter",
    "residual_settings",
]

#: allowed values of the ``residual`` pipeline key (None: off)
RESIDUALS = ("pid",)
#: default ``residual_scale_deg``: nozzle-angle command residual at a = +-1
DEFAULT_SCALE_DEG = 1.0


def residual_settings(hp: Mapping[str, Any]) -> tuple[str | None, float, float | None]:
    """(``residual``, ``residual_scale_deg``, ``residual_filter_hz``) of hyperparameters."""
    hz = hp.get("residual_filter_hz")
    return (
        hp.get("residual"),
        float(hp.get("residual_scale_deg", DEFAULT_SCALE_DEG)),
        None if hz is None else float(hz),
    )


def residual_filter(hz: float | None, dt: float, n: int | None = None) -> Any:
    """Low-pass of the residual at ``hz`` (None: none): a scalar or an ``n``-row biquad."""
    if hz is None:
        return None
    import control

    from .pid import _Biquad
    from .pid_batch import _BatchBiquad

    w = 2.0 * math.pi * hz
    tf = control.c2d(
        control.tf([w * w], [1.0, 1.4 * w, w * w]),
        dt,
        method="tustin",
        prewarp_frequency=min(w, 0.99 * math.pi / dt),
    )
    f = _Biquad(tf)
    return f if n is None else _BatchBiquad(f, n)


def make_pid(env_kwargs: Mapping[str, Any], n: int | None = None) -> Any:
    """The built-in PID for envs of ``env_kwargs``: scalar (``n`` None) or a ``BatchPID``."""
    from .evaluation import make_controller
    from .pid_batch import BatchPID

    kw = dict(env_kwargs)
    if kw.get("observation_mode", "sensors") != "sensors":
        raise ConfigError(
            "residual: pid: the PID flies sensors observations; env_kwargs.observation_mode "
            f"must be sensors, got {kw['observation_mode']!r}"
        )
    ctrl, _, _ = make_controller("pid", kw, {})
    if n is None:
        return ctrl
    return BatchPID(ctrl.config, ctrl.actuator, ctrl.dt, n)


def combine(pid: Any, obs: NDArray, residual: NDArray, scale_rad: float) -> NDArray[np.float32]:
    """Env action of a PID (scalar or batch) that has just acted on ``obs``, plus a residual.

    ``pid.last_cmd`` (rad, already clipped to the limit) + ``scale_rad * residual``, clipped
    to the gimbal limit, through the PID's output stage.  ``residual`` = 0 returns the PID's
    own action bit for bit.  Shapes: obs (11,) or (N, 11); residual (1,) or (N, 1).
    """
    act, cfg, lim = pid.actuator, pid.config, pid._lim
    o = np.asarray(obs, dtype=np.float64).reshape(-1, obs.shape[-1])
    r = np.asarray(residual, dtype=np.float64).reshape(-1)
    cmd = np.minimum(np.maximum(np.asarray(pid.last_cmd) + scale_rad * r, -lim), lim)
    a = output_stage(cmd, o, act, cfg.servo_wn_radps, cfg.servo_zeta)
    return np.asarray(a, dtype=np.float32).reshape(-1, 1)


class ResidualPIDVecEnv(VecEnvWrapper):
    """The policy's action in [-1, 1] is a residual on the PID's nozzle-angle command.

    Parameters
    ----------
    venv : VecEnv of ``FlexRocket-v0`` rockets with ``sensors`` observations (raw, i.e. not
        normalised) that resets done sub-envs in the same step (SB3 convention).
    env_kwargs : the envs' keyword arguments (action mode, limits for the PID).
    scale_deg : command residual (deg) at an action of +-1.
    filter_hz : low-pass of the residual (Hz), or None.
    """

    def __init__(
        self,
        venv: VecEnv,
        env_kwargs: Mapping[str, Any],
        scale_deg: float,
        filter_hz: float | None = None,
    ) -> None:
        super().__init__(venv)
        self.pid = make_pid(env_kwargs, venv.num_envs)
        self.scale_deg = float(scale_deg)
        self.scale_rad = math.radians(self.scale_deg)
        self.filter = residual_filter(filter_hz, self.pid.dt, venv.num_envs)
        self._obs: NDArray[np.float32] | None = None

    def _reset_rows(self, rows: NDArray[np.bool_]) -> None:
        self.pid.reset(rows)
        if self.filter is not None:
            self.filter.reset_rows(rows, np.zeros(self.num_envs))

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
        self.pid.act(self._obs)
        self.venv.step_async(combine(self.pid, self._obs, r, self.scale_rad))

    def step_wait(self) -> VecEnvStepReturn:
        obs, rew, dones, infos = self.venv.step_wait()
        if np.any(dones):  # the returned obs of done rows are the next episodes' first
            self._reset_rows(np.asarray(dones, dtype=bool))
        self._obs = np.asarray(obs)
        return obs, rew, dones, infos

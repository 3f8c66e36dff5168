"""``flexrocket/FlexRocketResidual-v0``: the PID autopilot inside the env, the action a residual.

The env id of the shipped residual policy (:mod:`agents.controllers.residual`), so that a
plain Stable-Baselines3 user (``PPO.load`` + ``evaluate_policy``) or rl-zoo3 flies exactly
what the policy was trained on.  It wraps ``flexrocket/FlexRocket-v0`` (same keywords, same
episodes, same reward and info) and adds:

- the PID autopilot of ``configs/baselines/pid.yaml``, one row, reset with the episode; at
  every step it computes its nozzle-angle command from the raw sensors observation;
- the action ``a`` in [-1, 1] is a *residual*: ``residual_scale_deg * a`` (deg), low-passed at
  ``residual_filter_hz`` (2nd order, damping 0.7, zero state at every reset; None: no filter),
  is added to the PID's command before its output stage (the inner gimbal servo in torque
  mode), clipped to the gimbal limit.  ``a = 0`` flies the PID bit for bit;
- ``obs_stats``: the path of a ``.npz`` of frozen observation-normalisation statistics
  (:func:`save_obs_stats`: ``mean``, ``var``, ``epsilon``, ``clip_obs``, as in
  ``VecNormalize``).  With it the observation the env returns is the one the policy was
  trained on, ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``, and no pickle
  is needed to fly a VecNormalize-trained policy (the PID still reads the raw observation).
  Without it (the default; for training, where the zoo's ``normalize`` or ``VecNormalize``
  normalises) the observation is the raw sensors observation.

``observation_mode`` must be ``sensors`` (the PID flies the sensors).  The step order is that of
the training wrapper :class:`agents.controllers.residual.ResidualPIDVecEnv`, so a policy
trained with ``residual: pid`` flies the same actions here (a test checks it).

Version History: v0: initial version.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from flexrocket_env import ENV_ID, ENV_ID_V1
from flexrocket_env.atomic import write_atomic
from flexrocket_env.dynamics.params import ConfigError
from flexrocket_env.envs.flex_rocket_v0 import FlexRocketEnv

from ..filters import Biquad, lowpass_tf
from .common import Actuator, task_of
from .pid import PIDConfig, PIDController
from .pid_lr import PIDLRConfig, PIDLRController

__all__ = [
    "BASES",
    "BASE_ENV_IDS",
    "DEFAULT_FILTER_HZ",
    "DEFAULT_SCALE_DEG",
    "OBS_STATS_KEYS",
    "ResidualPIDEnv",
    "combine",
    "load_obs_stats",
    "make_pid",
    "make_residual_env",
    "normalize_obs",
    "residual_filter",
    "residual_settings",
    "save_obs_stats",
]

#: default ``residual_scale_deg``: nozzle-angle command residual at a = +-1
DEFAULT_SCALE_DEG = 1.0
#: default ``residual_filter_hz`` of FlexRocketResidual-v0 (the shipped policy's)
DEFAULT_FILTER_HZ = 1.0
#: the autopilots a residual can sit on (the ``residual`` pipeline key), built-in configs
BASES = ("pid", "pid_lr")
#: the envs a residual autopilot flies (planar, sensors)
BASE_ENV_IDS = (ENV_ID, ENV_ID_V1)
#: arrays of an observation-statistics ``.npz`` (VecNormalize's obs_rms and its settings)
OBS_STATS_KEYS = ("mean", "var", "epsilon", "clip_obs")


def residual_settings(hp: Mapping[str, Any]) -> tuple[str | None, float, float | None]:
    """(``residual``, ``residual_scale_deg``, ``residual_filter_hz``) of hyperparameters."""
    hz = hp.get("residual_filter_hz")
    return (
        hp.get("residual"),
        float(hp.get("residual_scale_deg", DEFAULT_SCALE_DEG)),
        None if hz is None else float(hz),
    )


def residual_filter(hz: float | None, dt: float, n: int = 1) -> Biquad | None:
    """Low-pass of the residual at ``hz`` (None: none, damping 0.7), ``n`` rows."""
    if hz is None:
        return None
    return Biquad(lowpass_tf(hz, 0.7, dt), n)


def make_pid(
    env_kwargs: Mapping[str, Any], n: int = 1, base: str = "pid", env_id: str = ENV_ID
) -> PIDController:
    """The built-in autopilot ``base`` (``pid``, or ``pid_lr``: the PID with load relief) for
    the planar env ``env_id`` (``FlexRocket-v0`` or ``-v1``) of ``env_kwargs``, ``n`` rows."""
    kw = dict(env_kwargs)
    if kw.get("observation_mode", "sensors") != "sensors":
        raise ConfigError(
            f"residual: {base}: the PID flies sensors observations; env_kwargs.observation_mode "
            f"must be sensors, got {kw['observation_mode']!r}"
        )
    if base not in BASES:
        raise ConfigError(f"residual: must be one of {list(BASES)}, got {base!r}")
    if env_id not in BASE_ENV_IDS:
        raise ConfigError(
            f"residual: {base}: the residual flies a planar env, {list(BASE_ENV_IDS)}; "
            f"got {env_id!r}"
        )
    kw["observation_mode"] = "sensors"
    task = task_of(kw, env_id)
    cfg = PIDLRConfig.load() if base == "pid_lr" else PIDConfig.load()
    cls = PIDLRController if base == "pid_lr" else PIDController
    return cls(cfg, Actuator.from_task(task), task.dt, n)


def combine(
    pid: PIDController, obs: NDArray, residual: NDArray, scale_rad: float
) -> NDArray[np.float32]:
    """Env actions (N, 1) of a PID that has just acted on ``obs`` (N, 11), plus a residual.

    ``pid.last_cmd`` (rad, already clipped to the limit) + ``scale_rad * residual`` (N,),
    clipped to the gimbal limit, through the PID's output stage.  ``residual`` = 0 returns
    the PID's own action bit for bit.
    """
    r = np.asarray(residual, dtype=np.float64).reshape(-1)
    return pid.output(pid.last_cmd + scale_rad * r, obs)


# -- observation statistics in a file that cannot execute code ------------------------------
def save_obs_stats(
    path: str | Path, mean: NDArray, var: NDArray, epsilon: float, clip_obs: float
) -> Path:
    """Write frozen observation-normalisation statistics as a ``.npz`` (no pickle)."""
    mean = np.asarray(mean, dtype=np.float64)
    var = np.asarray(var, dtype=np.float64)
    _check_stats({"mean": mean, "var": var, "epsilon": epsilon, "clip_obs": clip_obs}, path)
    import io

    buf = io.BytesIO()
    np.savez(buf, mean=mean, var=var, epsilon=np.float64(epsilon), clip_obs=np.float64(clip_obs))
    return write_atomic(Path(path), buf.getvalue())


def _check_stats(d: Mapping[str, Any], where: Any) -> None:
    mean, var = np.asarray(d["mean"]), np.asarray(d["var"])
    if mean.ndim != 1 or mean.shape != var.shape or not mean.size:
        raise ConfigError(f"{where}: mean and var: must be 1-D arrays of one length")
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)):
        raise ConfigError(f"{where}: mean and var: must be finite, var >= 0")
    eps, clip = float(d["epsilon"]), float(d["clip_obs"])
    if not (0.0 < eps < 1.0 and math.isfinite(eps)):
        raise ConfigError(f"{where}: epsilon: must be in (0, 1), got {eps}")
    if not (0.0 < clip and math.isfinite(clip)):
        raise ConfigError(f"{where}: clip_obs: must be a finite number > 0, got {clip}")


def load_obs_stats(path: str | Path) -> dict[str, Any]:
    """Read a ``.npz`` of :func:`save_obs_stats` (``allow_pickle=False``) and validate it."""
    p = Path(path)
    if p.suffix != ".npz":
        raise ConfigError(f"obs_stats: {p}: must be a .npz of save_obs_stats (not a pickle)")
    if not p.is_file():
        raise ConfigError(f"obs_stats: {p}: no such file")
    try:
        with np.load(p, allow_pickle=False) as z:
            missing = [k for k in OBS_STATS_KEYS if k not in z.files]
            if missing:
                raise ConfigError(f"obs_stats: {p}: missing arrays {missing}")
            d = {k: np.array(z[k]) for k in OBS_STATS_KEYS}
    except (OSError, ValueError) as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(f"obs_stats: {p}: not a readable .npz ({e})") from None
    _check_stats(d, f"obs_stats: {p}")
    d["epsilon"], d["clip_obs"] = float(d["epsilon"]), float(d["clip_obs"])
    return d


def normalize_obs(obs: NDArray, stats: Mapping[str, Any]) -> NDArray[np.float32]:
    """``VecNormalize.normalize_obs`` with frozen statistics (same operations, float32 out)."""
    o = np.asarray(obs)
    out = np.clip(
        (o - stats["mean"]) / np.sqrt(stats["var"] + stats["epsilon"]),
        -stats["clip_obs"],
        stats["clip_obs"],
    )
    return out.astype(np.float32)


class ResidualPIDEnv(gym.Wrapper):
    """``FlexRocket-v0`` flown by the PID, the action a residual on its command.

    Parameters
    ----------
    env : a ``FlexRocket-v0`` env (sensors observations).
    env_kwargs : its keyword arguments (the PID's actuator data and rate come from them).
    residual_scale_deg : command residual (deg) at an action of +-1, in (0, 30].
    residual_filter_hz : low-pass of the residual (Hz) in (0, 20], or None.
    obs_stats : path of a ``.npz`` of observation statistics (:func:`save_obs_stats`), or None.
    """

    def __init__(
        self,
        env: gym.Env,
        env_kwargs: Mapping[str, Any],
        residual_scale_deg: float = DEFAULT_SCALE_DEG,
        residual_filter_hz: float | None = DEFAULT_FILTER_HZ,
        obs_stats: str | Path | None = None,
    ) -> None:
        super().__init__(env)
        s = residual_scale_deg
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not 0.0 < s <= 30.0:
            raise ConfigError(f"residual_scale_deg: must be a number in (0, 30] deg, got {s!r}")
        h = residual_filter_hz
        if h is not None and (
            isinstance(h, bool) or not isinstance(h, (int, float)) or not 0.0 < h <= 20.0
        ):
            raise ConfigError(
                f"residual_filter_hz: must be null or a number in (0, 20] Hz, got {h!r}"
            )
        self.pid = make_pid(env_kwargs, 1)
        self.scale_rad = math.radians(float(s))
        self.filter = residual_filter(None if h is None else float(h), self.pid.dt, 1)
        self.stats = None if obs_stats is None else load_obs_stats(obs_stats)
        n_obs = env.observation_space.shape[0]
        if self.stats is not None:
            if self.stats["mean"].shape != (n_obs,):
                raise ConfigError(
                    f"obs_stats: {obs_stats}: statistics of {self.stats['mean'].size} entries, "
                    f"the observation has {n_obs}"
                )
            c = self.stats["clip_obs"]
            self.observation_space = spaces.Box(-c, c, (n_obs,), dtype=np.float32)
        self._obs: NDArray[np.float32] | None = None

    def _out(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return obs if self.stats is None else normalize_obs(obs, self.stats)

    def reset(self, **kwargs: Any) -> tuple[NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.pid.reset(None)
        if self.filter is not None:
            self.filter.reset(0.0, None)
        self._obs = np.asarray(obs, dtype=np.float32)
        return self._out(obs), info

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("FlexRocketResidual-v0: step before reset")
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        if a.shape != (1,):
            raise ValueError(f"action: must hold 1 residual, got shape {np.shape(action)}")
        r = np.clip(a, -1.0, 1.0).astype(np.float64)
        if self.filter is not None:
            r = self.filter(r)
        o = self._obs[None]
        self.pid.command(o)
        act = combine(self.pid, o, r, self.scale_rad)[0]
        obs, reward, terminated, truncated, info = self.env.step(act)
        self._obs = np.asarray(obs, dtype=np.float32)
        return self._out(obs), reward, terminated, truncated, info


def make_residual_env(
    residual_scale_deg: float = DEFAULT_SCALE_DEG,
    residual_filter_hz: float | None = DEFAULT_FILTER_HZ,
    obs_stats: str | Path | None = None,
    **kwargs: Any,
) -> ResidualPIDEnv:
    """Entry point of ``flexrocket/FlexRocketResidual-v0``: ``kwargs`` go to FlexRocket-v0."""
    if kwargs.get("observation_mode", "sensors") != "sensors":
        raise ConfigError(
            "observation_mode: FlexRocketResidual-v0 flies the PID on the sensors; must be "
            f"sensors, got {kwargs['observation_mode']!r}"
        )
    base = FlexRocketEnv(**kwargs)
    task_kw = {k: v for k, v in kwargs.items() if k != "render_mode"}
    return ResidualPIDEnv(base, task_kw, residual_scale_deg, residual_filter_hz, obs_stats)


#: the env id this module registers (flexrocket_env/__init__.py) and the id it wraps
BASE_ENV_ID = ENV_ID

"""Pieces shared by the classical baselines: config loading, actuator data, the inner servo.

Configs live in ``configs/baselines/NAME.yaml`` (package data, found with
:mod:`importlib.resources` like the vehicles); they are parsed with ``yaml.safe_load`` and
validated into frozen dataclasses whose fields carry their allowed ranges
(:func:`flexrocket_env.dynamics.params.config_field`), so an unknown key or an out-of-range value
raises
:class:`~flexrocket_env.dynamics.params.ConfigError` naming the field and the range.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np

from flexrocket_env import ENV_ID, ENV_ID_3D, ENV_ID_3D_V1, ENV_ID_3D_V2, ENV_ID_V1
from flexrocket_env.config import is_3d_vehicle, load_vehicle, load_vehicle3d, read_config
from flexrocket_env.dynamics.params import ConfigError
from flexrocket_env.envs.task import make_task, make_task_v1
from flexrocket_env.envs.task3d import make_task3d, make_task3d_v1, make_task3d_v2

__all__ = [
    "NUMPY_OPS",
    "Actuator",
    "ArrayOps",
    "check_dt",
    "config_from_mapping",
    "load_config",
    "output_stage",
    "servo_torque",
    "task_of",
]

#: env id -> its task builder (the env's own, so a controller sees the env's task)
TASKS = {
    ENV_ID: make_task,
    ENV_ID_3D: make_task3d,
    ENV_ID_V1: make_task_v1,
    ENV_ID_3D_V1: make_task3d_v1,
    ENV_ID_3D_V2: make_task3d_v2,
}
#: keywords ``gymnasium.make`` takes for itself, not the env's task
_MAKE_KWARGS = ("max_episode_steps", "render_mode", "disable_env_checker")


def task_of(env_kwargs: Mapping[str, Any], env_id: str = ENV_ID) -> Any:
    """The task of the env ``env_id`` built with ``env_kwargs`` (without building the env).

    ``gymnasium.make``'s own keywords (the time limit, the render mode) do not shape the task.
    """
    if env_id not in TASKS:
        raise ConfigError(f"env_id: must be one of {list(TASKS)}, got {env_id!r}")
    kw = {k: v for k, v in env_kwargs.items() if k not in _MAKE_KWARGS}
    return TASKS[env_id](**kw)


T = TypeVar("T")


class ArrayOps(Protocol):
    """The few array operations a control law's per-step arithmetic needs besides + - * /
    and comparisons, so the one law runs on numpy arrays (the controllers) or on another
    array library's tensors (torch, for gradients through a closed loop:
    :mod:`flexrocket_env.torchdyn.closed_loop`)."""

    def as_float64(self, x: Any) -> Any:
        """``x`` as a float64 array (no copy where it already is one)."""

    def as_float32(self, x: Any) -> Any:
        """``x`` rounded to float32 (the env's action dtype)."""

    def clip(self, x: Any, lo: Any, hi: Any) -> Any:
        """min(max(x, lo), hi), elementwise."""

    def where(self, cond: Any, a: Any, b: Any) -> Any:
        """``a`` where ``cond``, else ``b``, elementwise."""

    def interp(self, s: Any, x: Sequence[float], values: Any) -> Any:
        """Piecewise-linear interpolation of ``values`` at the breakpoints ``x`` (held at the
        ends), at the points ``s`` (``numpy.interp``)."""


class _NumpyOps:
    """:class:`ArrayOps` of numpy (the controllers' default, their arithmetic unchanged)."""

    @staticmethod
    def as_float64(x: Any) -> Any:
        return np.asarray(x, dtype=np.float64)

    @staticmethod
    def as_float32(x: Any) -> Any:
        return np.asarray(x, dtype=np.float32)

    @staticmethod
    def clip(x: Any, lo: Any, hi: Any) -> Any:
        return np.minimum(np.maximum(x, lo), hi)

    where = staticmethod(np.where)
    interp = staticmethod(np.interp)


#: the numpy :class:`ArrayOps`
NUMPY_OPS: ArrayOps = _NumpyOps()


def config_from_mapping(cls: type[T], data: Mapping[str, Any], where: str) -> T:
    """Build the frozen config dataclass ``cls`` from a mapping; unknown keys are errors."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: the top level must be a mapping, got {data!r}")
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ConfigError(f"{where}: {unknown[0]}: unknown key; allowed keys: {sorted(names)}")
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    try:
        return cls(**kw)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None


def load_config(
    cls: type[T], name_or_path: str | Path, overrides: Mapping[str, Any] | None = None
) -> T:
    """Load a baseline config: a built-in name (``pid``, ``lqr``) or a YAML path."""
    data, where = read_config(name_or_path, "baselines")
    data = dict(data)
    data.update(overrides or {})
    return config_from_mapping(cls, data, where)


@dataclass(frozen=True)
class Actuator:
    """What a controller needs to scale the env's observation and action (SI).

    Built from the env's task and the vehicle model (:meth:`from_task`), never from the env's
    private state.
    """

    action_mode: str
    observation_mode: str
    dt: float
    theta2_limit_rad: float
    rate_limit_radps: float
    torque_limit_Nm: float
    nozzle_inertia_kgm2: float
    burn_time_s: float
    n_modes: int

    @classmethod
    def from_task(cls, task: Any) -> Actuator:
        """From an :class:`flexrocket_env.envs.task.AscentTask` (or the 3-D task: then
        ``n_modes`` counts the modes of one lateral plane)."""
        if is_3d_vehicle(task.vehicle):
            v3 = load_vehicle3d(task.vehicle)
            nozzle, prop, n_modes = v3.nozzle, v3.propulsion, v3.modes.n_modes
        else:
            veh = load_vehicle(task.vehicle)
            nozzle, prop, n_modes = veh.nozzle, veh.propulsion, veh.body.n_modes
        return cls(
            action_mode=task.action_mode,
            observation_mode=task.observation_mode,
            dt=task.dt,
            theta2_limit_rad=math.radians(task.theta2_limit_deg),
            rate_limit_radps=math.radians(task.rate_limit_degps),
            torque_limit_Nm=task.torque_limit_Nm,
            nozzle_inertia_kgm2=nozzle.inertia_about_gimbal_kgm2,
            burn_time_s=prop.burn_time_s,
            n_modes=n_modes,
        )


def check_dt(dt: Any) -> float:
    """A control interval: finite, > 0 and at most 1 s."""
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)):
        raise ConfigError(f"dt: must be a number of seconds in (0, 1], got {dt!r}")
    if not (math.isfinite(dt) and 0.0 < dt <= 1.0):
        raise ConfigError(f"dt: {dt!r} is out of range, allowed (0, 1] s")
    return float(dt)


def servo_torque(
    cmd: Any,
    th2: Any,
    th2d: Any,
    act: Actuator,
    wn: float,
    zeta: float,
    ops: ArrayOps = NUMPY_OPS,
) -> Any:
    """Inner gimbal servo of the torque mode, as a scaled action in [-1, 1].

    tau = J2 wn^2 (cmd - theta2) - 2 zeta J2 wn theta2_dot, clipped to the torque limit.
    Scalars or arrays (one value per rocket), of the array library of ``ops``.
    """
    j2 = act.nozzle_inertia_kgm2
    tau = j2 * wn * wn * (cmd - th2) - 2.0 * zeta * j2 * wn * th2d
    return ops.clip(tau / act.torque_limit_Nm, -1.0, 1.0)


def output_stage(
    cmd: Any,
    theta2_rad: Any,
    theta2_rate_radps: Any,
    act: Actuator,
    wn: float,
    zeta: float,
    ops: ArrayOps = NUMPY_OPS,
) -> Any:
    """The autopilots' last stage: a nozzle-angle command (rad, within the limit) to the
    scaled action, ``cmd / limit`` in angle mode, the inner servo :func:`servo_torque` in
    torque mode with the measured nozzle angle (rad) and rate (rad/s).  Arrays of one value
    per row.
    """
    if act.action_mode == "angle":
        return cmd / act.theta2_limit_rad
    return servo_torque(cmd, theta2_rad, theta2_rate_radps, act, wn, zeta, ops)

"""Controllers by name: ``pid``, ``lqr``, ``zero`` and the paths of SB3 models.

:func:`make_controller` is the one factory of ``flexrocket evaluate``, Monte Carlo, the
training pipeline (residual, guidance) and the closed-loop reproduction.  Each entry of
:data:`REGISTRY` says which observation mode its controller reads, which envs it flies and
how it is built for N rows; a name that is not registered and looks like a model (``.zip``
or a directory) is an SB3 policy.  A new controller is one :func:`register` call.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flexrocket_env import ENV_ID, ENV_ID_3D, ENV_ID_3D_V1, ENV_ID_3D_V2, ENV_ID_V1
from flexrocket_env.dynamics.params import ConfigError, to_dict

from .base import Controller, ZeroController
from .common import Actuator, task_of
from .lqr import LQRConfig, LQRController
from .lqr3d import LQR3DController
from .pid import PIDConfig, PIDController
from .pid3d import PID3DController
from .pid_lr import PIDLRConfig, PIDLRController

__all__ = ["ENV_IDS", "REGISTRY", "ControllerEntry", "make_controller", "register", "label"]

ENV_IDS = (ENV_ID, ENV_ID_3D, ENV_ID_V1, ENV_ID_3D_V1, ENV_ID_3D_V2)
#: the 3-D envs (two gimbal axes)
ENV_IDS_3D = (ENV_ID_3D, ENV_ID_3D_V1, ENV_ID_3D_V2)

#: build(env_kwargs, configs, env_id, n) -> (controller, resolved config for the reports)
Builder = Callable[[dict[str, Any], Mapping[str, str], str, int], tuple[Controller, dict]]


@dataclass(frozen=True)
class ControllerEntry:
    """A registered controller: its builder, the observation mode it needs (None: any) and
    the envs it flies."""

    name: str
    build: Builder
    observation_mode: str | None
    envs: tuple[str, ...] = ENV_IDS
    why_not: str = ""  # shown when asked for an env it does not fly


REGISTRY: dict[str, ControllerEntry] = {}


def register(entry: ControllerEntry) -> ControllerEntry:
    """Add ``entry`` to :data:`REGISTRY` (a name registered twice is an error)."""
    if entry.name in REGISTRY:
        raise ValueError(f"name: controller {entry.name!r} is already registered")
    REGISTRY[entry.name] = entry
    return entry


def _zero(kw: dict[str, Any], configs: Mapping[str, str], env_id: str, n: int) -> tuple:
    return ZeroController(2 if env_id in ENV_IDS_3D else 1, n), {"type": "zero"}


def _pid(kw: dict[str, Any], configs: Mapping[str, str], env_id: str, n: int) -> tuple:
    cfg = PIDConfig.load(configs.get("pid", "pid"))
    task = task_of(kw, env_id)
    cls = PID3DController if env_id in ENV_IDS_3D else PIDController
    return cls(cfg, Actuator.from_task(task), task.dt, n), {"type": "pid", **to_dict(cfg)}


def _pid_lr(kw: dict[str, Any], configs: Mapping[str, str], env_id: str, n: int) -> tuple:
    cfg = PIDLRConfig.load(configs.get("pid_lr", "pid_lr"))
    task = task_of(kw, env_id)
    return PIDLRController(cfg, Actuator.from_task(task), task.dt, n), {
        "type": "pid_lr",
        **to_dict(cfg),
    }


def _lqr(kw: dict[str, Any], configs: Mapping[str, str], env_id: str, n: int) -> tuple:
    cfg = LQRConfig.load(configs.get("lqr", "lqr"))
    task = task_of(kw, env_id)
    cls = LQR3DController if env_id in ENV_IDS_3D else LQRController
    return cls.for_task(task, cfg, n), {"type": "lqr", **to_dict(cfg)}


register(ControllerEntry("pid", _pid, "sensors"))
register(ControllerEntry("lqr", _lqr, "full_state"))
register(ControllerEntry("zero", _zero, None))
register(
    ControllerEntry(
        "pid_lr",
        _pid_lr,
        "sensors",
        (ENV_ID, ENV_ID_V1),
        f"the load-relief PID is planar; for {ENV_ID_3D} and {ENV_ID_3D_V1} use pid, lqr, zero "
        "or an SB3 model",
    )
)


def is_model_path(name: str) -> bool:
    """Whether ``name`` names an SB3 model: a ``.zip`` or a (run) directory."""
    return name.endswith(".zip") or Path(name).is_dir()


def label(name: str) -> str:
    """The report label of a controller name: the name itself, ``sb3:FILE`` for a model."""
    return name if name in REGISTRY else f"sb3:{Path(name).name}"


def _sb3(
    name: str, kw: dict[str, Any], n: int, sb3: Mapping[str, Any] | None = None
) -> tuple[Controller, dict[str, Any]]:
    try:
        from .sb3 import SB3Controller
    except ImportError as e:
        raise ConfigError(
            f"--controller {name!r}: loading an SB3 model needs agents/controllers/sb3.py "
            f"(SB3Controller) and stable-baselines3, the rl extra ({e})"
        ) from None
    ctrl = SB3Controller.load(name, n=n, **dict(sb3 or {}))
    # the observation mode the policy was trained with (its config beside the model)
    trained = (ctrl.config or {}).get("env_kwargs", {})
    mode = trained.get("observation_mode") or ctrl.observation_mode
    if mode:
        kw["observation_mode"] = mode
    return ctrl, {"type": "sb3", "path": str(name)}


def make_controller(
    name: str,
    env_kwargs: Mapping[str, Any],
    configs: Mapping[str, str] | None = None,
    env_id: str = ENV_ID,
    n: int = 1,
    sb3: Mapping[str, Any] | None = None,
) -> tuple[Controller, dict[str, Any], dict[str, Any]]:
    """(controller of ``n`` rows, env kwargs it needs, its resolved config) for a registered
    name or the path of an SB3 model, on the env ``env_id`` (:data:`ENV_IDS`).

    ``configs`` maps a controller name to its config (built-in name or YAML path).  ``sb3``:
    keywords of :meth:`agents.controllers.sb3.SB3Controller.load` for a model path
    (``algo``, ``trust_pickle``).
    """
    if env_id not in ENV_IDS:
        raise ConfigError(f"env_id: must be one of {list(ENV_IDS)}, got {env_id!r}")
    kw = dict(env_kwargs)
    entry = REGISTRY.get(name)
    if entry is None:
        if not is_model_path(name):
            raise ConfigError(
                f"--controller {name!r}: must be {', '.join(REGISTRY)} or the path of an SB3 "
                "model (.zip or a directory)"
            )
        ctrl, cfg = _sb3(name, kw, n, sb3)
        return ctrl, kw, cfg
    if env_id not in entry.envs:
        raise ConfigError(f"--controller {name}: {entry.why_not}")
    if entry.observation_mode is not None:
        kw["observation_mode"] = entry.observation_mode
    ctrl, cfg = entry.build(kw, configs or {}, env_id, n)
    return ctrl, kw, cfg

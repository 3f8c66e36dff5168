"""Stable-Baselines3 training of ``FlexRocket-v0`` controllers: configs, envs, callbacks, resume.

Hyperparameters: ``configs/sb3/ALGO.yml`` is in rl-baselines3-zoo's own format (one complete
block per env id, ``policy_kwargs`` as the zoo's ``"dict(...)"`` string, ``normalize``,
``n_envs``, ``n_timesteps``), so ``python -m rl_zoo3.train`` reads it unchanged.  The resolved
hyperparameters are the pipeline settings of ``configs/sb3/pipeline.yml`` (``default`` updated
by the env id's block: keys the zoo does not know, such as ``vec_env``, ``eval_freq``,
``reward_threshold``; the threshold defaults to the env spec's), updated by the env id's block
of ``ALGO.yml``, then by ``--config FILE`` (zoo format: its block for the env id, else its
``default``), then by the command line.  Every key is validated: it is either a keyword of the
SB3 algorithm's constructor or one of the pipeline keys :data:`PIPELINE_KEYS`;
``policy_kwargs`` strings are parsed with :mod:`ast` against a whitelist (never ``eval``) and
their keys checked against the policy class.  ``learning_rate``/``clip_range`` accept
``lin_X`` (linear decay from X to 0, as in the zoo).  ``flexrocket/FlexRocketResidual-v0``
(the PID inside the env) trains on the native vector env behind
:class:`agents.controllers.residual.ResidualPIDVecEnv`.

A run directory ``runs/NAME`` holds::

    config.yaml             resolved config, exact command(s), library versions
    model.zip               final model            vecnormalize.pkl   its VecNormalize stats
                                                   vecnormalize.npz   its observation stats
                                                                      (safe: no pickle)
    best_model.zip          best eval mean return  best_vecnormalize.pkl / .npz
    checkpoints/            rl_model_N_steps.zip, rl_model_vecnormalize_N_steps.pkl,
                            rl_model_replay_buffer_N_steps.pkl (off-policy algorithms),
                            rl_model_N_steps.json (their sizes and sha256; agents.checkpoints)
    .lock                   while a process trains it (one writer per run)
    eval/evaluations.npz    eval log (timesteps, returns, lengths, successes)
    throughput.json         env_steps, wall_s, env_steps_per_s of the learn loop (rollouts,
                            updates, evaluations), learner, n_envs, load average
    tb/ALGO_1/              TensorBoard events (continued on resume)
    learning_curve.png      eval return and success rate against env steps

"Solved" (:data:`REWARD_THRESHOLD`): a burn is 3500 control steps (70 s at 50 Hz) with a
tracking reward of at most 1 per step, plus the success bonus ``w_success`` = 100 at burnout.
The PD autopilot of tests/test_env.py scores 3360-3540 on nominal/dispersed episodes.  An
eval mean return of 3300 needs most episodes to reach burnout with tight tracking (a rocket
lost at 60 s scores < 3000); training stops there (``StopTrainingOnRewardThreshold``).
"""

from __future__ import annotations

import contextlib
import copy
import inspect
import json
import os
import platform
import re
import shlex
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.callbacks import ProgressBarCallback

from flexrocket_env import ENV_ID, ENV_ID_RESIDUAL
from flexrocket_env import REWARD_THRESHOLD as _REWARD_THRESHOLD
from flexrocket_env.atomic import write_atomic
from flexrocket_env.config import ConfigError, builtin_config_dir, parse_overrides, read_yaml
from flexrocket_env.folderlock import FolderBusyError, FolderLock
from flexrocket_env.records import SENSORS

from . import checkpoints
from .controllers.residual_env import BASE_ENV_IDS
from .controllers.sb3 import ALGOS, parse_policy_kwargs, save_vecnormalize_stats
from .rollout import rollout

__all__ = [
    "PIPELINE_KEYS",
    "REWARD_THRESHOLD",
    "TrainConfig",
    "load_hyperparams",
    "resolve_config",
    "make_vec_env",
    "train",
    "resume",
    "plot_learning_curve",
    "measure_throughput",
    "throughput",
    "write_throughput",
    "evaluate_controller",
]

#: eval mean return that counts as solved (see the module docstring; the env specs'
#: ``reward_threshold``)
REWARD_THRESHOLD = _REWARD_THRESHOLD

#: keys of a hyperparameter block that configure the pipeline, not the SB3 algorithm
PIPELINE_KEYS: dict[str, str] = {
    "policy": "SB3 policy name (MlpPolicy)",
    "n_timesteps": "total env steps",
    "n_envs": "parallel training envs",
    "vec_env": "native (FlexRocketVectorEnv through agents.vec_adapter), subproc or dummy",
    "normalize": "VecNormalize: false, true, or a mapping of VecNormalize keywords",
    "env_kwargs": "FlexRocket-v0 keyword arguments (mapping)",
    "eval_freq": "env steps between evaluations",
    "n_eval_episodes": "episodes per evaluation",
    "eval_env_kwargs": "env kwargs of the eval envs on top of env_kwargs (mapping)",
    "checkpoint_freq": "env steps between checkpoints",
    "reward_threshold": "eval mean return that stops training (null: never)",
    "noise_type": "TD3/SAC action noise: normal or ornstein-uhlenbeck",
    "noise_std": "action noise standard deviation",
    "torch_threads": "torch.set_num_threads (1 is fastest for small nets on a shared CPU)",
    "curriculum": "stages [{until: STEPS, env_kwargs: {...}}, ...] of training-env kwargs on "
    "top of env_kwargs before the target task; evaluation always flies the target task",
    "guide": "pid: clone the PID autopilot into the PPO policy (and its value) before "
    "learning (agents.guidance); null: off",
    "bc_steps": "guide: env steps of PID demonstrations per round (default 200000)",
    "bc_epochs": "guide: epochs of the behaviour-cloning regression (default 20)",
    "bc_log_std": "guide: log_std of the cloned Gaussian policy (default -3)",
    "bc_noise": "guide: std of Gaussian noise added to the flown PID actions (default 0)",
    "bc_dagger": "guide: DAgger rounds flown by the clone and labelled by the PID (default 0)",
    "residual": "pid: the policy's action is a residual on the PID's nozzle-angle command "
    "(agents.controllers.residual; action 0 is the PID); pid_lr: on the PID with load relief's "
    "(planar envs); null: off",
    "residual_scale_deg": "residual: command residual in deg at an action of +-1 (default 1)",
    "residual_filter_hz": "residual: 2nd-order low-pass of the residual in Hz (null: none)",
    "learner": "sb3 (stable-baselines3, torch) or sbx (sbx-rl, JAX; ppo only; the final "
    "model.zip is converted to SB3's torch format, agents.sbx_learner)",
}
_LEARNERS = ("sb3", "sbx")

_VEC_ENVS = ("native", "subproc", "dummy")
#: eval episodes flown side by side (one batch of the native vector env: an evaluation of
#: 20 episodes costs one episode's 3500 sequential steps, not two)
MAX_EVAL_ENVS = 64
_NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon")
#: constructor keywords that the pipeline sets itself
_RESERVED = ("self", "env", "policy", "tensorboard_log", "verbose", "seed", "device")
_RESERVED += ("_init_setup_model", "action_noise")


def _config_dir() -> Any:
    return builtin_config_dir("sb3")


def _algo_class(algo: str) -> type:
    if algo not in ALGOS:
        raise ConfigError(f"algo: unknown algorithm {algo!r}; allowed: {sorted(ALGOS)}")
    return ALGOS[algo]


def _learner(cfg: TrainConfig) -> str:
    return str(cfg.hyperparams.get("learner") or "sb3")


def _learner_class(cfg: TrainConfig) -> type:
    """The class that trains ``cfg``: SB3's, or SBX's for ``learner: sbx``."""
    if _learner(cfg) == "sbx":
        from . import sbx_learner

        try:
            return sbx_learner.algo_class(cfg.algo)
        except (ImportError, ValueError) as e:
            raise ConfigError(str(e)) from None
    return _algo_class(cfg.algo)


def allowed_keys(algo: str) -> list[str]:
    """All keys a hyperparameter block of ``algo`` may hold."""
    cls = _algo_class(algo)
    sig = inspect.signature(cls.__init__).parameters
    own = [k for k in sig if k not in _RESERVED and not k.startswith("_")]
    return sorted(set(own) | set(PIPELINE_KEYS))


def _block(data: Mapping[str, Any], env_id: str, where: str, required: bool) -> dict[str, Any]:
    """The hyperparameters of ``env_id`` in a zoo-format file: its block, complete (the zoo
    does not merge); ``default`` only when the file has no block for the id."""
    for k, v in data.items():
        if v is not None and not isinstance(v, dict):
            raise ConfigError(f"{where}: {k}: expected a mapping of hyperparameters")
    if env_id in data:
        return dict(data[env_id] or {})
    if "default" in data:
        return dict(data["default"] or {})
    if required:
        raise ConfigError(
            f"{where}: no block for {env_id}; blocks: {sorted(data)} (pass --config FILE with "
            f"a block for the env id)"
        )
    return {}


def pipeline_settings(env_id: str = ENV_ID) -> dict[str, Any]:
    """``flexrocket train``'s own settings for ``env_id`` (``configs/sb3/pipeline.yml``:
    ``default`` updated by the env id's block) and the env spec's ``reward_threshold``."""
    import gymnasium as gym

    f = _config_dir() / "pipeline.yml"
    data = yaml.safe_load(f.read_text()) or {}
    out = dict(data.get("default") or {})
    out.update(data.get(env_id) or {})
    if "reward_threshold" not in out:
        try:
            out["reward_threshold"] = gym.spec(env_id).reward_threshold
        except gym.error.Error:
            out["reward_threshold"] = REWARD_THRESHOLD
    return out


def load_hyperparams(
    algo: str, env_id: str = ENV_ID, config: str | Path | None = None
) -> dict[str, Any]:
    """Hyperparameters of ``algo`` for ``env_id``: the pipeline settings, then the env id's
    block of ``configs/sb3/ALGO.yml`` (rl-zoo3 format), then a user file's block (same
    format; its keys update the package's, mappings key by key)."""
    _algo_class(algo)
    f = _config_dir() / f"{algo}.yml"
    where = f"configs/sb3/{algo}.yml"
    data = yaml.safe_load(f.read_text()) or {}
    hp = pipeline_settings(env_id)
    zoo = _block(data, env_id, where, required=config is None)
    _validate(zoo, algo, where, env_id)
    hp.update(zoo)
    if config is not None:
        user = _block(read_yaml(config), env_id, str(config), required=not zoo)
        _validate(user, algo, str(config), env_id)
        for k, v in user.items():
            if isinstance(v, dict) and isinstance(hp.get(k), dict):
                hp[k] = {**hp[k], **v}
            else:
                hp[k] = v
    return hp


#: rl-zoo3 keys that ``flexrocket train`` does not take (they import code a config names)
_ZOO_ONLY = ("env_wrapper", "vec_env_wrapper", "callback", "frame_stack", "monitor_kwargs")
_ZOO_ONLY += ("replay_buffer_class",)


def kwargs_mapping(value: Any, key: str, where: str) -> Any:
    """``policy_kwargs`` / ``normalize`` as a YAML-safe mapping.

    The zoo's string form ``"dict(activation_fn=nn.Tanh, net_arch=[64, 64])"`` is parsed
    without ``eval`` (:func:`agents.controllers.sb3.parse_policy_kwargs`); an activation is
    kept as its name ``nn.Tanh`` (resolved to the torch class when the model is built).
    ``normalize: true/false`` stays a bool.
    """
    from .controllers.sb3 import parse_policy_kwargs

    if isinstance(value, bool) and key == "normalize":
        return value
    if not isinstance(value, (str, Mapping)):
        raise ConfigError(f"{where}: {key}: must be a mapping or a dict(...) string, got {value!r}")
    out = parse_policy_kwargs(value, f"{where}: {key}")
    if isinstance(out.get("activation_fn"), type):
        out["activation_fn"] = f"nn.{out['activation_fn'].__name__}"
    return out


def _validate(hp: Mapping[str, Any], algo: str, where: str, env_id: str = ENV_ID) -> None:
    allowed = allowed_keys(algo)
    for k in list(hp):
        if k in _ZOO_ONLY:
            raise ConfigError(
                f"{where}: {k}: an rl-zoo3 key that flexrocket train does not take (it names "
                f"code to import); train with python -m rl_zoo3.train, or use the env id "
                f"{ENV_ID_RESIDUAL} instead of a residual wrapper"
            )
        if k in ("policy_kwargs", "normalize"):
            hp[k] = kwargs_mapping(hp[k], k, where)  # type: ignore[index]
    for k, v in hp.items():
        if k not in allowed:
            raise ConfigError(
                f"{where}: {k}: unknown hyperparameter for {algo}; allowed: {allowed}"
            )
        if k == "learner" and v not in _LEARNERS:
            raise ConfigError(f"{where}: learner: must be one of {list(_LEARNERS)}, got {v!r}")
        if k == "learner" and v == "sbx" and algo != "ppo":
            raise ConfigError(f"{where}: learner: sbx: implemented for ppo only, got {algo}")
        if k == "vec_env" and v not in _VEC_ENVS:
            raise ConfigError(f"{where}: vec_env: must be one of {list(_VEC_ENVS)}, got {v!r}")
        if k == "normalize" and isinstance(v, dict):
            bad = sorted(set(v) - set(_NORMALIZE_KEYS))
            if bad:
                raise ConfigError(
                    f"{where}: normalize.{bad[0]}: unknown VecNormalize keyword; "
                    f"allowed: {list(_NORMALIZE_KEYS)}"
                )
        if k in ("env_kwargs", "eval_env_kwargs", "policy_kwargs") and not isinstance(v, dict):
            raise ConfigError(f"{where}: {k}: must be a mapping, got {v!r}")
        if k in ("n_timesteps", "n_envs", "eval_freq", "n_eval_episodes", "checkpoint_freq"):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 1 or v != int(v):
                raise ConfigError(f"{where}: {k}: must be a whole number >= 1, got {v!r}")
        if k == "reward_threshold" and v is not None:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise ConfigError(f"{where}: reward_threshold: must be a number or null, got {v!r}")
    _check_guide(hp, algo, where)
    _check_residual(hp, where)
    if "curriculum" in hp:
        _check_curriculum(hp["curriculum"], hp.get("env_kwargs") or {}, where, env_id)
    if "policy_kwargs" in hp:
        _check_policy_kwargs(hp["policy_kwargs"], algo, hp.get("policy", "MlpPolicy"), where)
    if "env_kwargs" in hp:
        _check_env_kwargs(hp["env_kwargs"], where, env_id)


def _check_guide(hp: Mapping[str, Any], algo: str, where: str) -> None:
    g = hp.get("guide")
    if g is not None and g != "pid":
        raise ConfigError(f"{where}: guide: must be pid or null, got {g!r}")
    if g == "pid" and algo != "ppo":
        raise ConfigError(f"{where}: guide: pid: behaviour cloning is implemented for ppo only")
    for k in ("bc_steps", "bc_epochs"):
        v = hp.get(k)
        if k in hp and (
            isinstance(v, bool) or not isinstance(v, (int, float)) or v < 1 or v != int(v)
        ):
            raise ConfigError(f"{where}: {k}: must be a whole number >= 1, got {v!r}")
    v = hp.get("bc_dagger")
    if "bc_dagger" in hp and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
        raise ConfigError(f"{where}: bc_dagger: must be a whole number >= 0, got {v!r}")
    v = hp.get("bc_log_std")
    if "bc_log_std" in hp and (isinstance(v, bool) or not isinstance(v, (int, float))):
        raise ConfigError(f"{where}: bc_log_std: must be a number, got {v!r}")
    v = hp.get("bc_noise")
    if "bc_noise" in hp and (isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0):
        raise ConfigError(f"{where}: bc_noise: must be a number >= 0, got {v!r}")


def _check_residual(hp: Mapping[str, Any], where: str) -> None:
    from .controllers.residual import RESIDUALS

    r = hp.get("residual")
    if r is not None and r not in RESIDUALS:
        raise ConfigError(f"{where}: residual: must be one of {list(RESIDUALS)} or null, got {r!r}")
    v = hp.get("residual_scale_deg")
    if "residual_scale_deg" in hp and (
        isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v <= 30.0
    ):
        raise ConfigError(
            f"{where}: residual_scale_deg: must be a number in (0, 30] deg, got {v!r}"
        )
    v = hp.get("residual_filter_hz")
    if v is not None and (
        isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v <= 20.0
    ):
        raise ConfigError(
            f"{where}: residual_filter_hz: must be null or a number in (0, 20] Hz, got {v!r}"
        )
    if r is not None and hp.get("guide") is not None:
        raise ConfigError(
            f"{where}: residual: {r} and guide: {hp['guide']} exclude each other (a residual "
            f"policy starts as the PID; guide clones the PID into a full policy); pass "
            f"--hyperparams residual=null to clone"
        )
    obs_mode = (hp.get("env_kwargs") or {}).get("observation_mode", "sensors")
    if r is not None and obs_mode != "sensors":
        raise ConfigError(
            f"{where}: residual: {r}: the PID flies sensors observations; "
            f"env_kwargs.observation_mode must be sensors, got {obs_mode!r}"
        )


def _check_schedules(hp: Mapping[str, Any], where: str) -> None:
    """SB3 runs a schedule over one learn() call, and every curriculum stage is one."""
    if hp.get("curriculum"):
        for k in ("learning_rate", "clip_range", "clip_range_vf"):
            if isinstance(hp.get(k), str):
                raise ConfigError(
                    f"{where}: {k}: {hp[k]!r}: a lin_X schedule would restart at every "
                    f"curriculum stage; use a constant with a curriculum"
                )


def _check_policy_kwargs(pk: Mapping[str, Any], algo: str, policy: str, where: str) -> None:
    cls = _algo_class(algo)
    if policy not in cls.policy_aliases:
        raise ConfigError(
            f"{where}: policy: unknown policy {policy!r} for {algo}; "
            f"allowed: {sorted(cls.policy_aliases)}"
        )
    pcls = cls.policy_aliases[policy]
    names = set()
    for klass in pcls.__mro__:
        if "__init__" in vars(klass):
            names |= set(inspect.signature(klass.__init__).parameters)
    names -= {"self", "observation_space", "action_space", "lr_schedule", "args", "kwargs"}
    for k, v in pk.items():
        if k not in names:
            raise ConfigError(
                f"{where}: policy_kwargs.{k}: unknown keyword of {pcls.__name__}; "
                f"allowed: {sorted(names)}"
            )
        if k == "activation_fn":
            parse_policy_kwargs({k: v}, f"{where}: policy_kwargs")  # a torch.nn activation


def _check_curriculum(
    stages: Any, base: Mapping[str, Any], where: str, env_id: str = ENV_ID
) -> None:
    if not isinstance(stages, list):
        raise ConfigError(f"{where}: curriculum: must be a list of stages, got {stages!r}")
    last = 0
    for i, st in enumerate(stages):
        if not isinstance(st, dict) or set(st) - {"until", "env_kwargs"} or "until" not in st:
            raise ConfigError(
                f"{where}: curriculum[{i}]: must be a mapping with keys until (env steps) and "
                f"env_kwargs, got {st!r}"
            )
        u = st["until"]
        if isinstance(u, bool) or not isinstance(u, (int, float)) or u != int(u) or u <= last:
            raise ConfigError(
                f"{where}: curriculum[{i}].until: must be a whole number > {last}, got {u!r}"
            )
        last = int(u)
        kw = st.get("env_kwargs") or {}
        if not isinstance(kw, dict):
            raise ConfigError(f"{where}: curriculum[{i}].env_kwargs: must be a mapping")
        _check_env_kwargs({**base, **kw}, f"{where}: curriculum[{i}]", env_id)


#: keywords of FlexRocketResidual-v0 on top of FlexRocket-v0's
_RESIDUAL_ENV_KEYS = ("residual_scale_deg", "residual_filter_hz", "obs_stats")


def split_residual_kwargs(kw: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(FlexRocket-v0 keywords, the residual env's own keywords) of FlexRocketResidual-v0's."""
    base = {k: v for k, v in kw.items() if k not in _RESIDUAL_ENV_KEYS}
    return base, {k: v for k, v in kw.items() if k in _RESIDUAL_ENV_KEYS}


def _check_env_kwargs(kw: Mapping[str, Any], where: str, env_id: str = ENV_ID) -> None:
    from .controllers.common import task_of

    task_kw = dict(kw)
    if env_id == ENV_ID_RESIDUAL:
        task_kw, own = split_residual_kwargs(task_kw)
        hp = {"residual": "pid", **{k: v for k, v in own.items() if k != "obs_stats"}}
        _check_residual(hp, f"{where}: env_kwargs")
        if own.get("obs_stats") is not None:
            raise ConfigError(
                f"{where}: env_kwargs.obs_stats: frozen statistics are for flying a trained "
                f"policy; training normalises with the normalize key"
            )
    try:
        task_of(task_kw, ENV_ID if env_id == ENV_ID_RESIDUAL else env_id)
    except (ConfigError, ValueError, TypeError) as e:
        raise ConfigError(f"{where}: env_kwargs: {e}") from None


@dataclass
class TrainConfig:
    """A resolved training config (written as ``config.yaml`` beside the model)."""

    algo: str
    env_id: str
    seed: int
    hyperparams: dict[str, Any]
    commands: list[str] = field(default_factory=list)
    versions: dict[str, str] = field(default_factory=dict)

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return dict(self.hyperparams.get("env_kwargs") or {})

    def to_dict(self) -> dict[str, Any]:
        return {
            "algo": self.algo,
            "env_id": self.env_id,
            "seed": self.seed,
            "env_kwargs": self.env_kwargs,
            "hyperparams": copy.deepcopy(self.hyperparams),
            "commands": list(self.commands),
            "versions": dict(self.versions),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TrainConfig:
        return cls(
            algo=d["algo"],
            env_id=d["env_id"],
            seed=int(d["seed"]),
            hyperparams=dict(d["hyperparams"]),
            commands=list(d.get("commands", [])),
            versions=dict(d.get("versions", {})),
        )


def resolve_config(
    algo: str,
    *,
    env_id: str = ENV_ID,
    config: str | Path | None = None,
    env_kwargs: Sequence[str] | Mapping[str, Any] = (),
    hyperparams: Sequence[str] | Mapping[str, Any] = (),
    timesteps: int | None = None,
    n_envs: int | None = None,
    seed: int = 0,
    command: str | None = None,
) -> TrainConfig:
    """Layer package defaults, the ``--config`` file and command-line values; validate."""
    hp = load_hyperparams(algo, env_id, config)
    ekw = (
        dict(env_kwargs)
        if isinstance(env_kwargs, Mapping)
        else parse_overrides(env_kwargs, "--env-kwargs")
    )
    hkw = (
        dict(hyperparams)
        if isinstance(hyperparams, Mapping)
        else parse_overrides(hyperparams, "--hyperparams")
    )
    cli: dict[str, Any] = {}
    for k, v in hkw.items():  # dotted keys into mappings: policy_kwargs.net_arch=[32, 32]
        v = _number(v)
        head, _, tail = k.partition(".")
        if tail:
            base = hp.get(head)
            cli.setdefault(head, dict(base) if isinstance(base, Mapping) else {})[tail] = v
        else:
            cli[head] = v
    if ekw:
        cli["env_kwargs"] = {**dict(hp.get("env_kwargs") or {}), **ekw}
    if timesteps is not None:
        cli["n_timesteps"] = timesteps
    if n_envs is not None:
        cli["n_envs"] = n_envs
    _validate(cli, algo, "command line", env_id)
    hp.update(cli)
    if env_id == ENV_ID_RESIDUAL and hp.get("residual") is not None:
        raise ConfigError(
            f"residual: {hp['residual']}: {ENV_ID_RESIDUAL} has the PID inside already; "
            f"residual is for {ENV_ID} (pass --hyperparams residual=null)"
        )
    _check_schedules(hp, "resolved config")
    _check_residual(hp, "resolved config")
    if hp.get("residual") is not None and env_id not in BASE_ENV_IDS:
        raise ConfigError(
            f"residual: {hp['residual']}: flies a planar env, {list(BASE_ENV_IDS)}; got {env_id}"
        )
    hp.setdefault("policy", "MlpPolicy")
    hp.setdefault("n_envs", 1)
    hp.setdefault("n_timesteps", 100_000)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed: must be a whole number >= 0, got {seed!r}")
    return TrainConfig(
        algo=algo,
        env_id=env_id,
        seed=seed,
        hyperparams=hp,
        commands=[command or shlex.join(["flexrocket", "train", *sys.argv[1:]])],
        versions=library_versions(),
    )


def _number(v: Any) -> Any:
    """YAML 1.1 reads ``3e-4`` (no dot) as a string: take it as the number it means."""
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return v
    return v


def library_versions() -> dict[str, str]:
    """Versions of the libraries a trained model depends on."""
    import gymnasium
    import stable_baselines3
    import torch

    import flexrocket_env

    out = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "torch": str(torch.__version__),
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
    }
    try:
        from importlib.metadata import version

        out["flexrocket"] = version("flexrocket")
    except Exception:  # pragma: no cover - not installed
        out["flexrocket"] = getattr(flexrocket_env, "__version__", "unknown")
    try:
        import numba

        out["numba"] = numba.__version__
    except ImportError:  # pragma: no cover
        pass
    return out


def save_config(cfg: TrainConfig, path: Path) -> None:
    write_atomic(path, yaml.safe_dump(cfg.to_dict(), sort_keys=False))


# -- envs ------------------------------------------------------------------------------------
def make_vec_env(
    env_id: str,
    n_envs: int,
    env_kwargs: Mapping[str, Any] | None = None,
    kind: str = "native",
    seed: int | None = None,
) -> Any:
    """SB3 ``VecEnv`` of ``n_envs`` envs wrapped in ``VecMonitor``; seeded if ``seed`` given."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    from .vec_adapter import make_native_vec_env

    kw = dict(env_kwargs or {})
    if env_id == ENV_ID_RESIDUAL and kind == "native":
        # the PID inside the env, on the native vector env: FlexRocket-v0 rows behind the
        # training wrapper ResidualPIDVecEnv (the same steps as FlexRocketResidual-v0's)
        from .controllers.residual import ResidualPIDVecEnv
        from .controllers.residual_env import DEFAULT_FILTER_HZ, DEFAULT_SCALE_DEG

        base, own = split_residual_kwargs(kw)
        if own.get("obs_stats") is not None:
            raise ConfigError("env_kwargs.obs_stats: not with vec_env native (training)")
        hz = own.get("residual_filter_hz", DEFAULT_FILTER_HZ)
        venv = make_vec_env(ENV_ID, n_envs, base, kind, seed)
        return ResidualPIDVecEnv(
            venv,
            base,
            float(own.get("residual_scale_deg", DEFAULT_SCALE_DEG)),
            None if hz is None else float(hz),
        )
    if kind == "native":
        venv = make_native_vec_env(env_id, n_envs, kw)
    elif kind in ("subproc", "dummy"):
        fns = [(lambda: gym.make(env_id, **kw)) for _ in range(n_envs)]
        venv = SubprocVecEnv(fns) if kind == "subproc" else DummyVecEnv(fns)
    else:
        raise ConfigError(f"vec_env: must be one of {list(_VEC_ENVS)}, got {kind!r}")
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv)


def _normalize_kwargs(hp: Mapping[str, Any]) -> dict[str, Any] | None:
    norm = hp.get("normalize", False)
    if norm is False:
        return None
    kw = {} if norm is True else dict(norm)
    kw.setdefault("gamma", hp.get("gamma", 0.99))
    return kw


def _schedule(v: Any) -> Any:
    """``lin_X`` -> linear schedule X * progress_remaining (zoo convention)."""
    if isinstance(v, str):
        m = re.fullmatch(r"lin_([0-9.eE+-]+)", v)
        if not m:
            raise ConfigError(f"schedule: expected a number or lin_X, got {v!r}")
        x0 = float(m.group(1))

        def lin(progress_remaining: float) -> float:
            return progress_remaining * x0

        return lin
    return v


def _algo_kwargs(cfg: TrainConfig, n_actions: int) -> dict[str, Any]:
    """SB3 constructor keywords from the resolved hyperparameters."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    kw = {k: copy.deepcopy(v) for k, v in cfg.hyperparams.items() if k not in PIPELINE_KEYS}
    for k in ("learning_rate", "clip_range", "clip_range_vf"):
        if k in kw:
            kw[k] = _schedule(kw[k])
    if isinstance(kw.get("train_freq"), list):
        kw["train_freq"] = tuple(kw["train_freq"])
    if kw.get("policy_kwargs"):
        kw["policy_kwargs"] = parse_policy_kwargs(kw["policy_kwargs"])  # names -> torch classes
    noise = cfg.hyperparams.get("noise_type")
    if noise:
        std = float(cfg.hyperparams.get("noise_std", 0.1)) * np.ones(n_actions)
        if noise == "normal":
            kw["action_noise"] = NormalActionNoise(np.zeros(n_actions), std)
        elif noise == "ornstein-uhlenbeck":
            kw["action_noise"] = OrnsteinUhlenbeckActionNoise(np.zeros(n_actions), std)
        else:
            raise ConfigError(f"noise_type: must be normal or ornstein-uhlenbeck, got {noise!r}")
    return kw


def _stage_kwargs(cfg: TrainConfig, steps: int) -> tuple[dict[str, Any], int]:
    """(training env kwargs, end of the stage in env steps) of the stage that holds ``steps``."""
    for st in cfg.hyperparams.get("curriculum") or []:
        if steps < int(st["until"]):
            return {**cfg.env_kwargs, **dict(st.get("env_kwargs") or {})}, int(st["until"])
    return cfg.env_kwargs, int(cfg.hyperparams["n_timesteps"])


def _train_env(cfg: TrainConfig, seed: int, steps: int) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

    hp = cfg.hyperparams
    kw, _ = _stage_kwargs(cfg, steps)
    env = make_vec_env(cfg.env_id, int(hp["n_envs"]), kw, hp.get("vec_env", "native"), seed=seed)
    env = _residual_wrap(env, hp, kw, cfg.env_id)
    nk = _normalize_kwargs(hp)
    return VecNormalize(env, **nk) if nk is not None else env


def _residual_wrap(
    env: Any, hp: Mapping[str, Any], env_kwargs: Mapping[str, Any], env_id: str = ENV_ID
) -> Any:
    """``env`` behind the PID-residual wrapper (inside VecNormalize: the PID sees raw obs)."""
    from .controllers.residual import residual_settings

    kind, scale, filter_hz = residual_settings(hp)
    if kind is None:
        return env
    from .controllers.residual import ResidualPIDVecEnv

    return ResidualPIDVecEnv(env, env_kwargs, scale, filter_hz, kind, env_id)


def _build_envs(cfg: TrainConfig, seed: int, steps: int = 0) -> tuple[Any, Any]:
    """(training VecEnv, eval VecEnv), both ``VecNormalize`` when configured."""
    from stable_baselines3.common.vec_env import VecNormalize

    hp = cfg.hyperparams
    kind = hp.get("vec_env", "native")
    ekw = cfg.env_kwargs
    train_env = _train_env(cfg, seed, steps)
    n_eval = int(hp.get("n_eval_episodes", 10))
    eval_kw = {**ekw, **dict(hp.get("eval_env_kwargs") or {})}
    eval_env = _residual_wrap(
        make_vec_env(cfg.env_id, min(n_eval, MAX_EVAL_ENVS), eval_kw, kind), hp, eval_kw, cfg.env_id
    )
    nk = _normalize_kwargs(hp)
    if nk is not None:
        eval_env = VecNormalize(eval_env, **{**nk, "norm_reward": False}, training=False)
    return train_env, eval_env


# -- callbacks -------------------------------------------------------------------------------
def _callbacks(cfg: TrainConfig, run: Path, eval_env: Any, resumed: bool) -> Any:
    from stable_baselines3.common.callbacks import (
        CallbackList,
        EvalCallback,
        StopTrainingOnRewardThreshold,
    )

    hp = cfg.hyperparams
    eval_seed = cfg.seed + 1_000_000
    eval_steps = int(hp.get("eval_freq", 50_000))
    ckpt_steps = int(hp.get("checkpoint_freq", 100_000))

    # SB3 counts eval/checkpoint periods in calls of one learn(); a resume or a curriculum
    # stage starts a new learn(), so both trigger on multiples of env steps instead.
    class SeededEvalCallback(EvalCallback):
        """EvalCallback every ``eval_freq`` env steps of the whole run, on the same seeded
        episodes every time, continuing an earlier log, saving the VecNormalize stats of the
        best model beside it."""

        def _init_callback(self) -> None:
            super()._init_callback()
            self._k = self.model.num_timesteps // eval_steps
            npz = run / "eval" / "evaluations.npz"
            if resumed and npz.is_file():
                d = np.load(npz)
                keep = d["timesteps"] <= self.model.num_timesteps
                self.evaluations_timesteps = d["timesteps"][keep].tolist()
                self.evaluations_results = d["results"][keep].tolist()
                self.evaluations_length = d["ep_lengths"][keep].tolist()
                if "successes" in d:
                    self.evaluations_successes = d["successes"][keep].tolist()
                if self.evaluations_results:
                    self.best_mean_reward = float(max(np.mean(r) for r in self.evaluations_results))

        def _on_training_end(self) -> None:
            # a run shorter than eval_freq, or ending between evaluations: evaluate the
            # final model too (and save best_model.zip if it is the best)
            done = self.model.num_timesteps >= int(hp["n_timesteps"])
            last = self.evaluations_timesteps[-1] if self.evaluations_timesteps else None
            if done and last != self.model.num_timesteps:
                self._k = -1
                self._on_step()

        def _on_step(self) -> bool:
            k = self.num_timesteps // eval_steps
            if k > self._k:
                self._k = max(k, 0)
                self.eval_env.seed(eval_seed)
                best = self.best_mean_reward
                ok = super()._on_step()
                vn = self.model.get_vec_normalize_env()
                if self.best_mean_reward > best and vn is not None:
                    vn.save(str(run / "best_vecnormalize.pkl"))
                    save_vecnormalize_stats(vn, run / "best_vecnormalize.npz")
                return ok
            return True

    threshold = hp.get("reward_threshold", REWARD_THRESHOLD)
    stop = (
        StopTrainingOnRewardThreshold(reward_threshold=float(threshold), verbose=1)
        if threshold is not None
        else None
    )
    eval_cb = SeededEvalCallback(
        eval_env,
        callback_on_new_best=stop,
        n_eval_episodes=int(hp.get("n_eval_episodes", 10)),
        eval_freq=1,  # gated by env steps in _on_step
        log_path=str(run / "eval"),
        best_model_save_path=str(run),
        deterministic=True,
        verbose=1,
    )
    ckpt = checkpoints.step_checkpoint(run, ckpt_steps)  # atomic, with a manifest
    return CallbackList([ckpt, eval_cb])


def _save_checkpoint(model: Any, run: Path) -> Path:
    """Checkpoint now (model, VecNormalize, replay buffer), atomically (:mod:`.checkpoints`)."""
    return checkpoints.save_checkpoint(model, run)


def latest_checkpoint(run: Path) -> tuple[Path, int] | None:
    """(model .zip, steps) of the newest checkpoint of a run, or None (not verified)."""
    found = checkpoints.checkpoints(run)
    return found[0] if found else None


@contextlib.contextmanager
def _lock(run: Path, what: str) -> Iterator[FolderLock]:
    """The run directory's writer lock; a busy run is a one-line :class:`ConfigError`."""
    lock = FolderLock(run, what)
    try:
        lock.acquire()
    except FolderBusyError as e:
        raise ConfigError(str(e)) from None
    try:
        yield lock
    finally:
        lock.release()


# -- train / resume --------------------------------------------------------------------------
def throughput(env_steps: int, wall_s: float, cpu_s: float | None = None) -> dict[str, Any]:
    """The end-to-end training rate of a learn loop (rollouts, updates and evaluations).

    ``env_steps``: training env steps flown; ``wall_s``: wall-clock seconds of the loop;
    ``env_steps_per_s`` = env_steps / wall_s (0 for a zero wall time).  With ``cpu_s`` (the
    process's CPU seconds over the loop, all threads) also ``cpu_s`` and
    ``env_steps_per_cpu_s``: on a shared machine the wall rate falls with the load, the rate
    per CPU-second much less.
    """
    if isinstance(env_steps, bool) or not isinstance(env_steps, (int, np.integer)):
        raise ValueError(f"env_steps: must be a whole number >= 0, got {env_steps!r}")
    if env_steps < 0 or not (np.isfinite(wall_s) and wall_s >= 0.0):
        raise ValueError(f"env_steps >= 0 and wall_s >= 0 s required, got {env_steps}, {wall_s}")
    rate = float(env_steps) / wall_s if wall_s > 0.0 else 0.0
    out: dict[str, Any] = {
        "env_steps": int(env_steps),
        "wall_s": float(wall_s),
        "env_steps_per_s": rate,
    }
    if cpu_s is not None:
        if not (np.isfinite(cpu_s) and cpu_s >= 0.0):
            raise ValueError(f"cpu_s >= 0 s required, got {cpu_s}")
        out["cpu_s"] = float(cpu_s)
        out["env_steps_per_cpu_s"] = float(env_steps) / cpu_s if cpu_s > 0.0 else 0.0
    return out


def _load_1min() -> float | None:
    return float(os.getloadavg()[0]) if hasattr(os, "getloadavg") else None


def write_throughput(
    run: Path,
    cfg: TrainConfig,
    env_steps: int,
    wall_s: float,
    cpu_s: float | None = None,
    load_start: float | None = None,
) -> Path:
    """``run/throughput.json`` (atomic): :func:`throughput` of this call, with the learner,
    the number of envs, the batch layout and the 1-minute load average of the machine at the
    end (and ``load_average_1min_start``; throughput on a shared CPU is only comparable at
    equal load, the rate per CPU-second is less load-sensitive); prints the figure on stderr."""
    hp = cfg.hyperparams
    out = throughput(env_steps, wall_s, cpu_s)
    out.update(
        {
            "algo": cfg.algo,
            "learner": str(hp.get("learner", "sb3")),
            "n_envs": int(hp["n_envs"]),
            "n_steps": hp.get("n_steps"),
            "batch_size": hp.get("batch_size"),
            "n_epochs": hp.get("n_epochs"),
            "load_average_1min": _load_1min(),
            "load_average_1min_start": load_start,
            "cpu_count": os.cpu_count(),
        }
    )
    per_cpu = (
        f", {out['env_steps_per_cpu_s']:.0f} per CPU-second" if "env_steps_per_cpu_s" in out else ""
    )
    print(
        f"throughput: {out['env_steps_per_s']:.0f} env steps/s end to end{per_cpu} ({env_steps} "
        f"env steps in {wall_s:.1f} s, {out['learner']} {cfg.algo}, {out['n_envs']} envs, load "
        f"{out['load_average_1min']})",
        file=sys.stderr,
    )
    return write_atomic(run / "throughput.json", json.dumps(out, indent=1) + "\n")


@dataclass
class TrainResult:
    """What a training call did."""

    run: Path
    model: Any
    num_timesteps: int
    wall_s: float
    env_steps_per_s: float
    interrupted: bool = False


def _learn(
    model: Any,
    cfg: TrainConfig,
    run: Path,
    eval_env: Any,
    resumed: bool,
    progress_bar: bool,
    on_start: Callable[[Any], None] | None = None,
) -> TrainResult:
    from stable_baselines3.common.callbacks import CallbackList

    total = int(cfg.hyperparams["n_timesteps"])
    start_steps = model.num_timesteps

    load_start = _load_1min()
    t0, c0 = time.perf_counter(), time.process_time()
    interrupted = False
    first = True

    def _stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    # SIGTERM (and SIGINT, which background jobs ignore) end training with a checkpoint
    handlers = {}
    if threading.current_thread() is threading.main_thread():
        handlers = {sig: signal.signal(sig, _stop) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        while model.num_timesteps < total:
            kw, until = _stage_kwargs(cfg, model.num_timesteps)
            if not first:  # a new curriculum stage: new envs, running statistics kept
                _switch_env(model, cfg, model.num_timesteps)
            if cfg.hyperparams.get("curriculum"):
                print(f"curriculum stage to {until} steps: env_kwargs {kw}", file=sys.stderr)
            cbs = [_callbacks(cfg, run, eval_env, resumed or not first)]
            if progress_bar:
                cbs.append(_ProgressBar(total))
            model.learn(
                total_timesteps=min(until, total) - model.num_timesteps,
                callback=CallbackList(cbs),
                reset_num_timesteps=first and not resumed,
                tb_log_name=cfg.algo.upper(),
            )
            first = False
            if model.num_timesteps < min(until, total):  # stopped: reward threshold reached
                break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        for sig, h in handlers.items():
            signal.signal(sig, h)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    done = model.num_timesteps - start_steps
    write_throughput(run, cfg, done, wall, cpu, load_start)
    ckpt = _save_checkpoint(model, run)
    if not interrupted:
        final = model
        if _learner(cfg) == "sbx":  # model.zip in SB3's torch format (agents.sbx_learner)
            from .sbx_learner import to_sb3_ppo

            final = to_sb3_ppo(model, model.get_env(), _algo_kwargs(cfg, 1))
            best = run / "best_model.zip"  # EvalCallback saved it as an SBX model
            if best.is_file():
                sbx_best = type(model).load(best, device="cpu")
                conv = to_sb3_ppo(sbx_best, model.get_env(), _algo_kwargs(cfg, 1))
                checkpoints.save_atomic(best, conv.save)
        checkpoints.save_atomic(run / "model.zip", final.save)
        vn = model.get_vec_normalize_env()
        if vn is not None:
            checkpoints.save_atomic(run / "vecnormalize.pkl", lambda p: vn.save(str(p)))
            save_vecnormalize_stats(vn, run / "vecnormalize.npz")
        if (run / "eval" / "evaluations.npz").is_file():
            try:
                plot_learning_curve(run)
            except ImportError:  # matplotlib is optional
                pass
    else:
        print(
            f"interrupted at {model.num_timesteps} steps; checkpoint {ckpt}; continue with "
            f"flexrocket train --resume {run} --trust-pickle",
            file=sys.stderr,
        )
    return TrainResult(run, model, model.num_timesteps, wall, done / max(wall, 1e-9), interrupted)


class _ProgressBar(ProgressBarCallback):
    """SB3's progress bar over the run's ``n_timesteps``, never past it.

    SB3 finishes the rollout it is in (PPO: ``n_steps * n_envs`` env steps), so a run ends
    up to one rollout past ``n_timesteps`` (20,000 asked: 24,576 flown with 8 x 1024), and
    SB3's own bar shows 24,576/20,000.  This one stops at the total and says what was flown.
    """

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = int(total)

    def _on_training_start(self) -> None:
        from stable_baselines3.common import callbacks

        done = min(self.model.num_timesteps, self.total)
        self.pbar = callbacks.tqdm(total=self.total, initial=done)

    def _on_step(self) -> bool:
        left = self.total - self.pbar.n
        if left > 0:
            self.pbar.update(min(self.training_env.num_envs, left))
        return True

    def _on_training_end(self) -> None:
        super()._on_training_end()
        if self.model.num_timesteps > self.total:
            print(
                f"flew {self.model.num_timesteps} env steps (n_timesteps {self.total}: the last "
                f"rollout is completed)",
                file=sys.stderr,
            )


def _switch_env(model: Any, cfg: TrainConfig, steps: int) -> None:
    """Give ``model`` the training envs of the stage at ``steps``, keeping VecNormalize stats."""
    old = model.get_env()
    new = _train_env(cfg, cfg.seed + steps, steps)
    vo, vn = model.get_vec_normalize_env(), new
    if vo is not None and hasattr(vn, "obs_rms"):
        vn.obs_rms, vn.ret_rms = copy.deepcopy(vo.obs_rms), copy.deepcopy(vo.ret_rms)
    model.set_env(new, force_reset=True)
    old.close()


def _torch_threads(cfg: TrainConfig) -> None:
    n = cfg.hyperparams.get("torch_threads")
    if n:
        import torch

        torch.set_num_threads(int(n))


def train(cfg: TrainConfig, run: str | Path, *, progress_bar: bool = True) -> TrainResult:
    """Train from scratch into the run directory ``run`` (must not hold a model yet)."""
    run = Path(run)
    if (run / "config.yaml").exists():
        raise ConfigError(
            f"--out {run}: already holds a run; pass --resume {run} to continue it, or "
            f"choose another --out"
        )
    with _lock(run, f"--out {run}"):
        if (run / "config.yaml").exists():  # another writer got there first
            raise ConfigError(f"--out {run}: already holds a run")
        return _train(cfg, run, progress_bar)


def _train(cfg: TrainConfig, run: Path, progress_bar: bool) -> TrainResult:
    save_config(cfg, run / "config.yaml")
    _torch_threads(cfg)
    train_env, eval_env = _build_envs(cfg, cfg.seed)
    cls = _learner_class(cfg)
    kw = _algo_kwargs(cfg, int(np.prod(train_env.action_space.shape)))
    if _learner(cfg) == "sbx":
        from .sbx_learner import sbx_policy_kwargs

        kw["policy_kwargs"] = sbx_policy_kwargs(kw.get("policy_kwargs"))
    model = cls(
        cfg.hyperparams.get("policy", "MlpPolicy"),
        train_env,
        seed=cfg.seed,
        tensorboard_log=str(run / "tb") if _has_tensorboard() else None,
        verbose=1,
        device="cpu",
        **kw,
    )
    if cfg.hyperparams.get("guide") == "pid":
        _guide(model, cfg, run, train_env)
    return _learn(model, cfg, run, eval_env, False, progress_bar and _has_progress_bar())


def _guide(model: Any, cfg: TrainConfig, run: Path, train_env: Any) -> None:
    """Behaviour cloning of the PID (agents.guidance); saves ``bc_model.zip`` beside."""
    from stable_baselines3.common.vec_env import VecNormalize

    from .guidance import pretrain_from_pid

    hp = cfg.hyperparams
    vn = train_env if isinstance(train_env, VecNormalize) else None
    t0 = time.perf_counter()
    stats = pretrain_from_pid(
        model,
        vn,
        cfg.env_kwargs,
        steps=int(hp.get("bc_steps", 200_000)),
        n_envs=max(int(hp["n_envs"]), 16),
        seed=cfg.seed + 2_000_000,
        epochs=int(hp.get("bc_epochs", 20)),
        log_std=float(hp.get("bc_log_std", -3.0)),
        dagger=int(hp.get("bc_dagger", 0)),
        noise=float(hp.get("bc_noise", 0.0)),
        gamma=float(hp.get("gamma", 0.99)),
        log=lambda m: print(m, file=sys.stderr),
    )
    stats["wall_s"] = time.perf_counter() - t0
    model.save(run / "bc_model.zip")
    if vn is not None:
        vn.save(str(run / "bc_model_vecnormalize.pkl"))
        save_vecnormalize_stats(vn, run / "bc_model_vecnormalize.npz")
    write_atomic(run / "bc_stats.json", json.dumps(stats, indent=1))


def resume(
    run: str | Path,
    *,
    timesteps: int | None = None,
    command: str | None = None,
    progress_bar: bool = True,
    trust_pickle: bool = False,
) -> TrainResult:
    """Continue a run from its newest intact checkpoint up to ``timesteps`` total env steps.

    A checkpoint that training continues from holds pickles (SB3's saved objects in the model
    zip, the VecNormalize ``.pkl``, the replay buffer), and unpickling a file can run code, so
    this needs ``trust_pickle=True`` (``--trust-pickle``): resume only runs you trust (your
    own).  Without it nothing is read but ``config.yaml`` (``yaml.safe_load``).

    Nothing in ``run`` changes (not ``config.yaml``) until a checkpoint is verified and
    loaded: the checkpoints are tried newest first (:func:`.checkpoints.newest_intact`: the
    manifest's sha256, the zip's CRCs, the companion files), each one skipped is reported on
    stderr, and none intact is a :class:`ConfigError`.  The run is locked while it trains.
    """
    run = Path(run)
    if not (run / "config.yaml").is_file():
        raise ConfigError(f"--resume {run}: no config.yaml, not a training run directory")
    if not trust_pickle:
        raise ConfigError(
            f"--resume {run}: a checkpoint to train on holds pickles (SB3's model objects, "
            "VecNormalize, replay buffer), which can run code; add --trust-pickle for a run "
            "folder you trust (one you trained)"
        )
    with _lock(run, f"--resume {run}"):
        return _resume(run, timesteps, command, progress_bar)


def _resume(
    run: Path, timesteps: int | None, command: str | None, progress_bar: bool
) -> TrainResult:
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        cfg = TrainConfig.from_dict(yaml.safe_load((run / "config.yaml").read_text()))
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"--resume {run}: config.yaml is not a training config ({e})") from None
    if timesteps is not None:
        _validate({"n_timesteps": timesteps}, cfg.algo, "command line")
        cfg.hyperparams["n_timesteps"] = int(timesteps)
    normalized = _normalize_kwargs(cfg.hyperparams) is not None
    off_policy = cfg.algo in ("sac", "td3")
    ck, skipped = checkpoints.newest_intact(run, normalized, off_policy)
    if ck is None:
        why = f" ({len(skipped)} damaged, see above)" if skipped else ""
        raise ConfigError(f"--resume {run}: no intact checkpoint in {run / 'checkpoints'}{why}")
    path, steps = ck
    names = checkpoints.checkpoint_files(steps)
    _torch_threads(cfg)
    # new episodes after the restart: the env generators are reseeded from the step count
    train_env, eval_env = _build_envs(cfg, cfg.seed + steps, steps)
    try:
        if isinstance(train_env, VecNormalize):
            train_env = VecNormalize.load(str(path.parent / names["vecnormalize"]), train_env.venv)
            train_env.training = True
        cls = _learner_class(cfg)
        model = cls.load(
            path,
            env=train_env,
            device="cpu",
            tensorboard_log=str(run / "tb") if _has_tensorboard() else None,
            **_resume_overrides(cfg),
        )
        if off_policy:
            model.load_replay_buffer(path.parent / names["replay_buffer"])
    except Exception as e:  # noqa: BLE001 - a checkpoint SB3 cannot load: nothing changed
        train_env.close()
        eval_env.close()
        raise ConfigError(
            f"--resume {run}: cannot load checkpoint {path.name} ({type(e).__name__}: {e})"
        ) from None
    model.set_random_seed(cfg.seed + steps)
    # verified and loaded: from here on the run changes
    checkpoints.remove_temporaries(run)
    cfg.commands.append(command or shlex.join(["flexrocket", "train", *sys.argv[1:]]))
    cfg.versions = library_versions()
    save_config(cfg, run / "config.yaml")
    print(f"resuming {run} from {path.name} at {model.num_timesteps} steps", file=sys.stderr)
    return _learn(model, cfg, run, eval_env, True, progress_bar and _has_progress_bar())


def _resume_overrides(cfg: TrainConfig) -> dict[str, Any]:
    # schedules are not restored from pickled closures reliably across versions: rebuild them
    kw = _algo_kwargs(cfg, 1)
    return {k: kw[k] for k in ("learning_rate", "clip_range") if k in kw}


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return False
    return True


def _has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


# -- reports ---------------------------------------------------------------------------------
def plot_learning_curve(
    run: str | Path,
    out: str | Path | None = None,
    references: Mapping[str, float] | None = None,
) -> Path:
    """PNG of the eval log: mean return (+- std) and success rate against env steps.

    ``references``: label -> eval mean return of a reference controller on the same eval
    episodes (e.g. the PID under a residual policy), drawn as horizontal lines.  The "solved"
    threshold is drawn unless the run's config sets ``reward_threshold: null``.
    """
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    run = Path(run)
    threshold: float | None = REWARD_THRESHOLD
    if (run / "config.yaml").is_file():
        hp = (yaml.safe_load((run / "config.yaml").read_text()) or {}).get("hyperparams", {})
        threshold = hp.get("reward_threshold", REWARD_THRESHOLD)
    d = np.load(run / "eval" / "evaluations.npz")
    t, r = d["timesteps"], d["results"]
    out = Path(out) if out else run / "learning_curve.png"
    fig = Figure(figsize=(7, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    m, s = r.mean(axis=1), r.std(axis=1)
    ax.plot(t, m, "C0-o", ms=3, label="eval mean return")
    ax.fill_between(t, m - s, m + s, color="C0", alpha=0.2)
    if threshold is not None:
        ax.axhline(float(threshold), color="k", ls="--", lw=0.8, label="solved threshold")
    for i, (label, value) in enumerate((references or {}).items()):
        ax.axhline(value, color=f"C{i + 2}", ls=":", lw=1.2, label=label)
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return")
    if "successes" in d and len(d["successes"]):
        ax2 = ax.twinx()
        ax2.plot(t[: len(d["successes"])], d["successes"].mean(axis=1), "C1-s", ms=3)
        ax2.set_ylabel("success rate", color="C1")
        ax2.set_ylim(-0.05, 1.05)
    ax.set_title(f"{run.name}: {r.shape[1]} seeded eval episodes per point")
    ax.legend(loc="lower right")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return write_atomic(out, buf.getvalue())


def measure_throughput(
    n_envs: int = 8, steps: int = 2000, kinds: Sequence[str] = ("native", "subproc")
) -> dict[str, float]:
    """Env steps/s of the training VecEnvs under a PD-like feedback action (no learning)."""
    out: dict[str, float] = {}
    err, gyro = SENSORS.at.pitch_error_measured, SENSORS.at.rate_gyro_at_sensor
    for kind in kinds:
        venv = make_vec_env(ENV_ID, n_envs, {}, kind, seed=0)
        obs = venv.reset()
        n = max(steps // n_envs, 1)
        t0 = time.perf_counter()
        for _ in range(n):
            a = -10.0 * obs[:, [err]] + 3.0 * obs[:, [gyro]]
            a = np.clip(a, -1, 1).astype(np.float32)
            obs, _, _, _ = venv.step(a)
        out[kind] = n * n_envs / (time.perf_counter() - t0)
        venv.close()
    return out


def summary(result: TrainResult) -> str:
    """One-line JSON summary of a training call."""
    return json.dumps(
        {
            "run": str(result.run),
            "num_timesteps": result.num_timesteps,
            "wall_s": round(result.wall_s, 1),
            "env_steps_per_s": round(result.env_steps_per_s, 1),
            "interrupted": result.interrupted,
        }
    )


class _RunningTotals:
    """The training report's totals over all steps of all episodes (one running sum)."""

    def __init__(self) -> None:
        self.qa = self.mb = self.se = 0.0
        self.n_steps = 0

    def start(self, info: Mapping[str, Any]) -> None:
        """Nothing before the first step."""

    def step(self, k: int, info: Mapping[str, Any], active: np.ndarray) -> None:
        """One step of a single env (N = 1)."""
        if "qalpha_Pa_rad" in info:
            self.qa = max(self.qa, abs(float(info["qalpha_Pa_rad"][0])))
        if "root_moment_Nm" in info:
            self.mb = max(self.mb, abs(float(info["root_moment_Nm"][0])))
        e = float(info["pitch_error_rad"][0]) if "pitch_error_rad" in info else 0.0
        self.se += e**2
        self.n_steps += 1

    def end(self, ended: np.ndarray, info: Mapping[str, Any]) -> None:
        """Nothing at the end."""


def evaluate_controller(
    controller: Any,
    n_episodes: int = 20,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    env_id: str = ENV_ID,
) -> dict[str, Any]:
    """Fly ``n_episodes`` single-env episodes (seeds ``seed .. seed + n - 1``) with a
    one-row controller (:func:`agents.rollout.rollout`).

    Returns the success rate, the mean and std of the return, the end reasons, the RMS pitch
    error (deg, over all steps) and the peak
    q alpha (Pa rad) and root bending moment (N m) over all episodes.  For the report of a
    training run; ``flexrocket evaluate`` is the comparison tool.
    """
    import gymnasium as gym

    env = gym.make(env_id, **dict(env_kwargs or {}))
    tot = _RunningTotals()
    returns, reasons, wins = [], [], []
    for k in range(n_episodes):
        ep = rollout(env, controller, seed + k, observers=[tot])
        returns.append(float(ep.returns[0]))
        reasons.append(str(ep.reason[0]))
        wins.append(bool(ep.success[0]))
    env.close()
    return {
        "episodes": n_episodes,
        "success_rate": float(np.mean(wins)),
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "reasons": {r: reasons.count(r) for r in sorted(set(reasons))},
        "rms_pitch_error_deg": float(np.degrees(np.sqrt(tot.se / max(tot.n_steps, 1)))),
        "peak_qalpha_Pa_rad": tot.qa,
        "peak_root_moment_Nm": tot.mb,
    }

"""Trained Stable-Baselines3 policies as :class:`agents.controllers.base.Controller`.

``SB3Controller.load(path)`` takes any SB3 model: a model ``.zip`` (``flexrocket train``'s, a
plain SB3 one or the shipped one), a ``flexrocket train`` run directory or an rl-zoo3 run
folder, and finds beside it:

============================================  =============================================
model                                         normalisation statistics, config
============================================  =============================================
``runs/NAME`` (``flexrocket train``)          ``model.zip``, ``vecnormalize.npz`` (or
                                              ``.pkl``), ``config.yaml``
``logs/ALGO/ENV_1`` (rl-zoo3 run folder)      ``ENV.zip`` (or ``best_model.zip``),
                                              ``ENV/vecnormalize.pkl``, ``ENV/config.yml``,
                                              ``ENV/args.yml``
``DIR/STEM.zip``                              ``DIR/STEM_vecnormalize.npz`` or ``.pkl``, or
                                              ``DIR/vecnormalize.*``; ``DIR/STEM_config.yaml``
                                              or ``DIR/config.yaml``
``runs/NAME/checkpoints/P_N_steps.zip``       ``P_vecnormalize_N_steps.pkl``;
                                              ``runs/NAME/config.yaml``
============================================  =============================================

**Loading never runs code from the files** (issue 14): a model ``.zip`` is read with SB3's
``load`` and ``custom_objects`` for *every* cloudpickled entry of its ``data`` JSON (policy
class, spaces, schedules, buffers, ...), each rebuilt from the readable part of the JSON,
the env and the config (:func:`safe_custom_objects`), so nothing is unpickled; the weights
are read by SB3 with ``torch.load(weights_only=True)``.  Normalisation statistics are read
from ``.npz`` files (:mod:`agents.controllers.residual_env`, ``allow_pickle=False``); a
``vecnormalize.pkl`` (SB3's and the zoo's format, a pickle) is loaded only with
``trust_pickle=True`` (``flexrocket evaluate --trust-pickle``) and is otherwise an error.  A
model whose config says it was trained with observation normalisation but has no
statistics beside it is an error; a model with neither config nor statistics is flown on raw
observations with a loud warning.  Configs are YAML read with ``yaml.safe_load`` (the zoo's
``OrderedDict`` tags are read as mappings, nothing else).

Observations are normalised with the frozen statistics and actions are deterministic (the
mean of the Gaussian for PPO/SAC/A2C, the actor's output for TD3/DDPG).

A *residual* policy (trained with ``residual: pid`` or on ``flexrocket/FlexRocketResidual-v0``,
:mod:`agents.controllers.residual`) is loaded with the PID it was trained on top of: ``act``
runs the PID on the raw observation and adds the policy's output, times
``residual_scale_deg``, to the PID's nozzle-angle command, exactly as the training wrapper
``ResidualPIDVecEnv`` and the env ``FlexRocketResidual-v0`` do.  So the controller flies
``FlexRocket-v0``.  With ``residual: pid_lr`` the base is the PID with load relief, on the
planar env id of the config (``FlexRocket-v0`` or ``FlexRocket-v1``).

The policy's input, as its config's ``hyperparams`` build it (each optional; the training
builds the same, :mod:`agents.distillation`): the last ``frame_stack`` observations, oldest
first, before an episode's first observation zeros (``frame_padding: zeros``, the default) or
copies of it (``frame_padding: first``); then the policy's own last ``action_stack`` actions
(zeros after a reset); then, with ``frame_products: NAME`` (a ``sensors`` entry such as
``time_to_burnout_fraction``), the stacked frames times the newest observation's entry NAME,
so a linear policy over the input can schedule its gains on it.  The whole row is then
normalised with the frozen statistics.

Batch-first like every controller: ``act`` takes (N, k) observations and predicts row by row
(a batched forward pass may round differently, and a rocket's actions must not depend on
its batch); a residual policy's PID and filter have one state per row.  ``predict`` is SB3's
``predict`` (so ``evaluate_policy`` takes the controller on a ``FlexRocket-v0`` VecEnv).
"""

from __future__ import annotations

import json
import math
import pickle
import re
import sys
import warnings
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import yaml
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3 import A2C, DDPG, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecNormalize

from flexrocket_env import ENV_ID, ENV_ID_RESIDUAL
from flexrocket_env.dynamics.params import ConfigError
from flexrocket_env.records import SENSORS

from .base import reset_rows
from .residual_env import (
    DEFAULT_FILTER_HZ,
    DEFAULT_SCALE_DEG,
    combine,
    load_obs_stats,
    make_pid,
    normalize_obs,
    residual_filter,
    residual_settings,
    save_obs_stats,
)

__all__ = [
    "ALGOS",
    "LOADABLE_ALGOS",
    "Artifacts",
    "ModelNotFoundError",
    "SB3Controller",
    "SpacesEnv",
    "convert_vecnormalize",
    "find_artifacts",
    "linear_ppo",
    "load_model",
    "parse_policy_kwargs",
    "read_model_data",
    "read_zoo_yaml",
    "safe_custom_objects",
    "save_policy_files",
    "save_vecnormalize_stats",
    "write_safe_model",
]

#: algorithm name (``flexrocket train``, config files) -> SB3 class
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}
#: algorithms whose models ``SB3Controller.load`` flies (continuous actions)
LOADABLE_ALGOS: dict[str, type[BaseAlgorithm]] = {**ALGOS, "a2c": A2C, "ddpg": DDPG}

_CKPT = re.compile(r"^(?P<prefix>.*)_(?P<steps>\d+)_steps$")
_SERIALIZED = ":serialized:"

#: ``nn.<Name>`` activations a config or a model file may name (torch.nn, no other class)
ACTIVATIONS: dict[str, type[torch.nn.Module]] = {
    n: getattr(torch.nn, n)
    for n in (
        "Tanh",
        "ReLU",
        "ELU",
        "LeakyReLU",
        "GELU",
        "SiLU",
        "Sigmoid",
        "Softplus",
        "SELU",
        "CELU",
        "Mish",
        "Hardtanh",
        "Identity",
    )
}
#: ``th.optim.<Name>`` optimisers a model file may name
OPTIMIZERS: dict[str, type[torch.optim.Optimizer]] = {
    n: getattr(torch.optim, n) for n in ("Adam", "AdamW", "RMSprop", "SGD")
}


#: what the stacked frames hold before an episode's first observation (``frame_padding``)
FRAME_PADDINGS = ("zeros", "first")


def product_index(name: Any) -> int | None:
    """The index in the planar ``sensors`` observation of the entry ``frame_products`` names
    (None: no products); anything else is a :class:`ConfigError`."""
    if name is None:
        return None
    if not isinstance(name, str) or name not in SENSORS.names:
        raise ConfigError(
            f"frame_products: must be a sensors entry {list(SENSORS.names)} or null, got {name!r}"
        )
    return SENSORS.index(name)


# -- policy_kwargs in the zoo's string form, without eval -------------------------------------
def parse_policy_kwargs(text: str | Mapping[str, Any], where: str = "policy_kwargs") -> dict:
    """``"dict(activation_fn=nn.Tanh, net_arch=[64, 64])"`` -> a dict, without ``eval``.

    The rl-zoo3 form (a Python expression the zoo ``eval``s) is parsed with :mod:`ast` and
    only a whitelist is accepted: ``dict(...)`` calls and ``{...}`` / ``[...]`` / ``(...)``
    literals, numbers, strings, True/False/None, unary minus, and the names
    ``nn.<Activation>`` / ``th.nn.<Activation>`` / ``torch.nn.<Activation>`` of
    :data:`ACTIVATIONS`.  A mapping (this project's YAML form) passes through, with an
    ``activation_fn`` given as a name (``tanh``, ``Tanh``, ``nn.Tanh``) resolved the same way.
    Anything else is a :class:`ConfigError` naming the offending piece.
    """
    import ast

    if isinstance(text, Mapping):
        out = dict(text)
        if isinstance(out.get("activation_fn"), str):
            out["activation_fn"] = _activation(out["activation_fn"], where)
        return out
    if not isinstance(text, str):
        raise ConfigError(f"{where}: must be a mapping or a dict(...) string, got {text!r}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ConfigError(f"{where}: not a Python expression ({e.msg}): {text!r}") from None

    def value(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant) and isinstance(
            node.value, (int, float, str, bool, type(None))
        ):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = value(node.operand)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.List):
            return [value(e) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(value(e) for e in node.elts)
        if isinstance(node, ast.Dict) and all(k is not None for k in node.keys):
            return {value(k): value(v) for k, v in zip(node.keys, node.values)}
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            if node.func.id == "dict" and not node.args and all(k.arg for k in node.keywords):
                return {kw.arg: value(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Attribute):
            return _activation(ast.unparse(node), where)
        raise ConfigError(
            f"{where}: {ast.unparse(node)!r} is not allowed (only dict/list literals, numbers, "
            f"strings and nn.<Activation> names: {sorted(ACTIVATIONS)})"
        )

    out = value(tree.body)
    if not isinstance(out, dict):
        raise ConfigError(f"{where}: must be a dict(...), got {text!r}")
    return out


def _activation(name: str, where: str) -> type[torch.nn.Module]:
    base = name.strip()
    for prefix in ("torch.nn.", "th.nn.", "nn."):
        if base.startswith(prefix):
            base = base[len(prefix) :]
            break
    lower = {k.lower(): v for k, v in ACTIVATIONS.items()}
    key = base.lower().replace("_", "")
    if "." in base or key not in lower:
        raise ConfigError(
            f"{where}: activation_fn: {name!r} is not a torch.nn activation; allowed: "
            f"{['nn.' + k for k in ACTIVATIONS]}"
        )
    return lower[key]


# -- configs ---------------------------------------------------------------------------------
class _ZooLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that reads rl-zoo3's ``!!python/object/apply:collections.OrderedDict``
    as a plain mapping (and no other Python tag)."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
    (pairs,) = loader.construct_sequence(node, deep=True)
    return {k: v for k, v in pairs}


_ZooLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict
)


def read_zoo_yaml(path: str | Path) -> dict[str, Any]:
    """A zoo ``config.yml`` / ``args.yml`` (no Python object other than OrderedDict built)."""
    try:
        data = yaml.load(Path(path).read_text(), Loader=_ZooLoader)  # noqa: S506 (safe subclass)
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not a readable zoo YAML file ({e})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping")
    return data


def _zoo_config(params: Path) -> dict[str, Any]:
    """This project's config layout from a zoo params folder (``config.yml``, ``args.yml``)."""
    hp = read_zoo_yaml(params / "config.yml")
    args = read_zoo_yaml(params / "args.yml") if (params / "args.yml").is_file() else {}
    env_kwargs = dict(hp.get("env_kwargs") or {})
    if args.get("env_kwargs"):
        env_kwargs.update(args["env_kwargs"])
    return {
        "algo": args.get("algo"),
        "env_id": args.get("env"),
        "env_kwargs": env_kwargs,
        "hyperparams": hp,
        "source": "rl-zoo3",
    }


# -- finding the files -----------------------------------------------------------------------
class ModelNotFoundError(ConfigError, FileNotFoundError):
    """No model at the path given (a ``ConfigError``: the CLIs report it in one line)."""


@dataclass(frozen=True)
class Artifacts:
    """The files of one model: the ``.zip``, its statistics (``.npz`` safe, ``.pkl`` pickle)
    and its config (this project's ``config.yaml`` or a zoo params folder)."""

    model: Path
    stats_npz: Path | None = None
    stats_pkl: Path | None = None
    config: Path | None = None
    zoo_params: Path | None = None


def _first(cands: list[Path]) -> Path | None:
    return next((c for c in cands if c.is_file()), None)


def _zoo_params(d: Path) -> Path | None:
    for sub in sorted(p for p in d.iterdir() if p.is_dir()):
        if (sub / "config.yml").is_file() and (sub / "args.yml").is_file():
            return sub
    return None


def find_artifacts(path: str | Path) -> Artifacts:
    """The model ``.zip`` and the files beside it (see the module docstring's table)."""
    p = Path(path)
    if p.is_dir():
        params = _zoo_params(p)
        if params is not None:  # a zoo run folder
            model = _first([p / f"{params.name}.zip", p / "best_model.zip"])
            if model is None:
                raise ModelNotFoundError(f"{p}: rl-zoo3 run folder without {params.name}.zip")
            return Artifacts(
                model,
                _first([params / "vecnormalize.npz"]),
                _first([params / "vecnormalize.pkl"]),
                None,
                params,
            )
        model = p / "model.zip"
        if not model.is_file():
            raise ModelNotFoundError(
                f"{p}: no model.zip in this run directory (training not finished? "
                f"checkpoints are in {p / 'checkpoints'})"
            )
        return Artifacts(
            model,
            _first([p / "vecnormalize.npz"]),
            _first([p / "vecnormalize.pkl"]),
            _first([p / "config.yaml"]),
        )
    if p.suffix != ".zip":
        p = p.with_suffix(".zip")
    if not p.is_file():
        raise ModelNotFoundError(f"{path}: no such model (.zip) or run directory")
    stem, d = p.stem, p.parent
    m = _CKPT.match(stem)
    if m:  # a checkpoint of CheckpointCallback
        vn = [d / f"{m['prefix']}_vecnormalize_{m['steps']}_steps"]
        cfg = [d.parent / "config.yaml", d / "config.yaml"]
    else:
        vn = [d / f"{stem}_vecnormalize", d / "vecnormalize"]
        if stem == "best_model":
            vn.insert(0, d / "best_vecnormalize")
        cfg = [d / f"{stem}_config.yaml", d / "config.yaml"]
    npz = _first([c.with_name(c.name + ".npz") for c in vn])
    pkl = _first([c.with_name(c.name + ".pkl") for c in vn])
    params = _zoo_params(d) if stem == "best_model" else None
    if params is not None and npz is None and pkl is None:
        pkl = _first([params / "vecnormalize.pkl"])
    return Artifacts(p, npz, pkl, _first(cfg), params)


# -- the model file without unpickling ------------------------------------------------------
def read_model_data(path: str | Path) -> dict[str, Any]:
    """The ``data`` JSON of an SB3 ``.zip``, as JSON (no entry deserialised)."""
    try:
        with zipfile.ZipFile(path) as z:
            if "data" not in z.namelist():
                raise ConfigError(f"{path}: not an SB3 model (no data entry in the zip)")
            data = json.loads(z.read("data"))
    except (zipfile.BadZipFile, OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ConfigError(f"{path}: not a readable SB3 model .zip ({e})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not an SB3 model (data is not a JSON object)")
    return data


def _is_serialized(v: Any) -> bool:
    """A pickled entry, or the readable description :func:`write_safe_model` left of one."""
    return isinstance(v, dict) and (_SERIALIZED in v or ":note:" in v)


def _class_name(entry: Any) -> tuple[str, str]:
    """(module, class name) of a class entry of the data JSON, from its readable fields."""
    if isinstance(entry, str):
        return "", entry
    if not isinstance(entry, dict):
        return "", ""
    module = str(entry.get("__module__", ""))
    m = re.search(r"<function (\w+)\.__init__", str(entry.get("__init__", "")))
    name = m.group(1) if m else ""
    if not name:
        m = re.search(r"<class '([\w.]+)\.(\w+)'>", str(entry.get(":type:", "")))
        if m and entry.get(":type:", "").endswith("'>") and "ABCMeta" not in entry[":type:"]:
            module, name = m.group(1), m.group(2)
    return module, name


def _algo_of_data(data: Mapping[str, Any], path: Path) -> str:
    """The algorithm of a model from its JSON: the policy class's module and the saved keys."""
    module, name = _class_name(data.get("policy_class"))
    keys = set(data)
    for algo in ("sac", "td3"):
        if f".{algo}." in module:
            return "ddpg" if algo == "td3" and data.get("policy_delay") == 1 else algo
    if module.endswith("common.policies") or name.endswith("ActorCriticPolicy"):
        if {"clip_range", "n_epochs"} <= keys:
            return "ppo"
        if "n_steps" in keys and "clip_range" not in keys:
            return "a2c"
    raise ConfigError(
        f"{path}: cannot tell the algorithm (policy class {module}.{name}); pass --algo "
        f"(one of {sorted(LOADABLE_ALGOS)})"
    )


def _policy_class(entry: Any, algo: type[BaseAlgorithm], path: Path) -> type:
    module, name = _class_name(entry)
    for cls in algo.policy_aliases.values():
        if cls.__name__ == name and (not module or cls.__module__ == module):
            return cls
    raise ConfigError(
        f"{path}: policy class {module}.{name} is not a policy of {algo.__name__} "
        f"({sorted(c.__name__ for c in algo.policy_aliases.values())})"
    )


def _array(text: Any, shape: tuple[int, ...], where: str) -> NDArray[np.float64]:
    s = str(text)
    if "..." in s:
        raise ConfigError(f"{where}: the bounds are summarised in the file; pass the env")
    vals = np.array([float(t) for t in s.replace("[", " ").replace("]", " ").split()])
    if vals.size != int(np.prod(shape)):
        raise ConfigError(f"{where}: bounds of {vals.size} values for the shape {shape}")
    return vals.reshape(shape)


def _space_of(entry: Any, where: str) -> spaces.Space:
    """A ``Box`` rebuilt from the readable fields SB3 writes beside a pickled space."""
    if isinstance(entry, spaces.Space):
        return entry
    if not isinstance(entry, dict) or "Box" not in str(entry.get(":type:", "")):
        raise ConfigError(f"{where}: only Box spaces can be rebuilt without the env")
    shape = tuple(int(n) for n in entry.get("_shape") or entry.get("shape") or ())
    dtype = np.dtype(str(entry.get("dtype", "float32")))
    low = _array(entry.get("low"), shape, where).astype(dtype)
    high = _array(entry.get("high"), shape, where).astype(dtype)
    return spaces.Box(low, high, shape, dtype=dtype)


def _schedule_value(entry: Any, default: float) -> float:
    if isinstance(entry, (int, float)) and not isinstance(entry, bool):
        return float(entry)
    m = re.search(r"val=([0-9.eE+-]+)", str((entry or {}).get("value_schedule", "")))
    return float(m.group(1)) if m else default


def _class_ref(text: Any, table: Mapping[str, type], where: str) -> type:
    m = re.fullmatch(r"<class '([\w.]+)'>", str(text))
    name = m.group(1).rsplit(".", 1)[-1] if m else ""
    if name not in table:
        raise ConfigError(
            f"{where}: {text!r} cannot be rebuilt without unpickling; allowed: {sorted(table)}"
        )
    return table[name]


def _policy_kwargs_of(entry: Any, where: str) -> dict[str, Any]:
    if not _is_serialized(entry):
        return dict(entry or {})
    out: dict[str, Any] = {}
    for k, v in entry.items():
        if k.startswith(":"):
            continue
        if k == "activation_fn":
            out[k] = _class_ref(v, ACTIVATIONS, f"{where}.activation_fn")
        elif k == "optimizer_class":
            out[k] = _class_ref(v, OPTIMIZERS, f"{where}.optimizer_class")
        elif isinstance(v, str) and v.startswith("<"):
            raise ConfigError(
                f"{where}.{k}: {v!r} cannot be rebuilt without unpickling; give the model's "
                f"config (config.yaml / zoo config.yml) beside it"
            )
        else:
            out[k] = v
    return out


#: runtime state of a training run (not needed to predict): loaded as None
_TRAINING_STATE = (
    "_last_obs",
    "_last_episode_starts",
    "_last_original_obs",
    "ep_info_buffer",
    "ep_success_buffer",
    "action_noise",
    "rollout_buffer_class",
    "replay_buffer_class",
    "env",
)


def safe_custom_objects(
    data: Mapping[str, Any],
    algo: type[BaseAlgorithm],
    path: str | Path,
    observation_space: spaces.Space | None = None,
    action_space: spaces.Space | None = None,
    policy_kwargs: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """``custom_objects`` for SB3's ``load`` covering every pickled entry of ``data``.

    Spaces: the given ones (the env's), else ``Box`` spaces rebuilt from the readable bounds
    SB3 writes beside the pickle.  The policy class: the algorithm's policy of the class name
    written beside it.  ``policy_kwargs``: the readable copy (``activation_fn`` /
    ``optimizer_class`` only as torch classes by name), else the given ones (the config's).
    Schedules: constants of the readable value (for prediction; a model loaded this way is
    not meant to continue training).  Training state (last observations, episode buffers, buffer
    classes, action noise): None.  Any other pickled entry: None, with a warning naming it.
    """
    path = Path(path)
    out: dict[str, Any] = {}
    unknown = []
    for key, entry in data.items():
        if not _is_serialized(entry) and key != "policy_class":
            continue
        if key == "policy_class":
            out[key] = _policy_class(entry, algo, path)
        elif key in ("observation_space", "action_space"):
            given = observation_space if key == "observation_space" else action_space
            out[key] = given if given is not None else _space_of(entry, f"{path}: {key}")
        elif key == "policy_kwargs":  # the file's readable copy, else the config's
            try:
                out[key] = _policy_kwargs_of(entry, f"{path}: policy_kwargs")
            except ConfigError:
                if policy_kwargs is None:
                    raise
                out[key] = dict(policy_kwargs)
        elif key == "lr_schedule":
            lr = _schedule_value(data.get("learning_rate"), _schedule_value(entry, 0.0))
            out[key] = _Constant(lr)
        elif key in ("learning_rate", "clip_range", "clip_range_vf", "target_entropy"):
            v = _schedule_value(entry, math.nan)
            if math.isnan(v) and key == "target_entropy" and action_space is not None:
                v = -float(np.prod(action_space.shape))
            if math.isnan(v):
                v = 0.2 if key.startswith("clip_range") else 0.0
            out[key] = v
        elif key == "train_freq":
            out[key] = 1
        elif key in _TRAINING_STATE:
            out[key] = None
        else:
            out[key] = None
            unknown.append(key)
    if unknown:
        warnings.warn(
            f"{path}: pickled entries {unknown} were not loaded (set to None; no code from "
            f"the file is run)",
            stacklevel=2,
        )
    return out


class _Constant:
    """A constant schedule (picklable, no closure)."""

    def __init__(self, value: float) -> None:
        self.value = float(value)

    def __call__(self, progress_remaining: float) -> float:
        return self.value


def load_model(
    path: str | Path,
    algo: str | None = None,
    observation_space: spaces.Space | None = None,
    action_space: spaces.Space | None = None,
    policy_kwargs: Mapping[str, Any] | None = None,
) -> BaseAlgorithm:
    """An SB3 model from a ``.zip`` without deserialising any object from the file.

    ``algo``: the algorithm's name (:data:`LOADABLE_ALGOS`); None reads it from the file's
    JSON (the policy class's module and the saved keys).
    """
    path = Path(path)
    data = read_model_data(path)
    name = algo or _algo_of_data(data, path)
    if name not in LOADABLE_ALGOS:
        raise ConfigError(f"--algo: must be one of {sorted(LOADABLE_ALGOS)}, got {name!r}")
    cls = LOADABLE_ALGOS[name]
    custom = safe_custom_objects(data, cls, path, observation_space, action_space, policy_kwargs)
    try:
        return cls.load(path, device="cpu", custom_objects=custom)
    except (KeyError, ValueError, TypeError, RuntimeError, AssertionError) as e:
        raise ConfigError(f"{path}: cannot load as an SB3 {cls.__name__} model ({e})") from None


class SpacesEnv(gym.Env):
    """Only the spaces, to build an SB3 model (never stepped)."""

    def __init__(self, obs_space: spaces.Space, act_space: spaces.Space) -> None:
        self.observation_space, self.action_space = obs_space, act_space

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:  # pragma: no cover
        raise RuntimeError("spaces only")

    def step(self, action: Any) -> Any:  # pragma: no cover
        raise RuntimeError("spaces only")


def linear_ppo(
    theta: NDArray[np.float64], observation_space: spaces.Space, action_space: spaces.Space
) -> PPO:
    """An SB3 PPO ``MlpPolicy`` with ``net_arch=[]`` (the action head is the whole network)
    whose head is the linear map ``theta`` (the weights of one action, then its bias)."""
    model = PPO(
        "MlpPolicy",
        SpacesEnv(observation_space, action_space),
        policy_kwargs={"net_arch": []},
        device="cpu",
        seed=0,
    )
    head = model.policy.action_net
    if head.weight.shape != (1, theta.size - 1):
        raise ValueError(f"action head {tuple(head.weight.shape)}, theta {theta.shape}")
    with torch.no_grad():
        head.weight.copy_(torch.as_tensor(theta[None, :-1], dtype=torch.float32))
        head.bias.copy_(torch.as_tensor(theta[-1:], dtype=torch.float32))
    return model


def save_policy_files(model: BaseAlgorithm, out: str | Path, stats: Mapping[str, Any]) -> Path:
    """``OUT.zip`` (``model`` through :func:`write_safe_model`: no pickled entry) and
    ``OUT_vecnormalize.npz`` (the frozen statistics ``stats``: mean, var, epsilon,
    clip_obs); returns ``OUT`` without suffix, for the caller's other companions."""
    import tempfile

    out = Path(out).with_suffix("")
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "raw.zip"
        model.save(raw)
        write_safe_model(raw, out.with_suffix(".zip"), "ppo")
    save_obs_stats(
        out.parent / f"{out.name}_vecnormalize.npz",
        stats["mean"],
        stats["var"],
        stats["epsilon"],
        stats["clip_obs"],
    )
    return out


def write_safe_model(
    src: str | Path,
    dst: str | Path,
    algo: str | None = None,
    observation_space: spaces.Space | None = None,
    action_space: spaces.Space | None = None,
) -> Path:
    """Copy of the SB3 model ``src`` whose ``data`` JSON holds no pickled entry.

    Every cloudpickled entry is replaced by JSON (numbers, ``null``, plain policy kwargs when
    they hold only the policy's default activation) or, where a Python object is needed
    (policy class, spaces), by its readable description without the pickle: such a file
    loads with ``Algo.load(path, custom_objects={"policy_class": ..., "observation_space":
    ..., "action_space": ...})`` (plain SB3) or :func:`load_model`.  The weights entries are
    copied unchanged.  Nothing is unpickled.
    """
    import inspect
    import io

    from flexrocket_env.atomic import write_atomic

    src = Path(src)
    data = read_model_data(src)
    name = algo or _algo_of_data(data, src)
    cls = LOADABLE_ALGOS[name]
    pcls = _policy_class(data.get("policy_class"), cls, src)
    new: dict[str, Any] = {}
    for key, entry in data.items():
        if not _is_serialized(entry):
            new[key] = entry
            continue
        readable = {k: v for k, v in entry.items() if k != _SERIALIZED}
        note = (
            f"not stored (this file holds no pickled object): pass custom_objects="
            f"{{'{key}': ...}} to {cls.__name__}.load"
        )
        if key == "policy_class":
            new[key] = {**readable, ":note:": note}
        elif key in ("observation_space", "action_space"):
            _space_of(entry, f"{src}: {key}")  # must stay rebuildable from its description
            new[key] = {**readable, ":note:": note}
        elif key == "policy_kwargs":
            pk = _policy_kwargs_of(entry, f"{src}: policy_kwargs")
            default = inspect.signature(pcls.__init__).parameters.get("activation_fn")
            if (
                "activation_fn" in pk
                and default is not None
                and pk["activation_fn"] is default.default
            ):
                del pk["activation_fn"]  # the policy's default: plain JSON says the same
            if any(isinstance(v, type) for v in pk.values()):
                new[key] = {**readable, ":note:": note}
            else:
                new[key] = pk
        elif key in ("clip_range", "clip_range_vf", "learning_rate", "target_entropy"):
            new[key] = _schedule_value(entry, 0.2 if key.startswith("clip") else 0.0)
        elif key == "lr_schedule":
            continue  # rebuilt by _setup_model from learning_rate
        else:
            new[key] = None
    buf = io.BytesIO()
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            body = json.dumps(new, indent=4) if item.filename == "data" else zin.read(item)
            zout.writestr(item.filename, body)
    return write_atomic(Path(dst), buf.getvalue())


# -- normalisation statistics ----------------------------------------------------------------
def _load_pickle_stats(path: Path) -> dict[str, Any] | None:
    """VecNormalize statistics from a pickle (only behind ``trust_pickle``)."""
    with open(path, "rb") as f:
        vn = pickle.load(f)  # noqa: S301 - the caller passed trust_pickle=True
    if not isinstance(vn, VecNormalize):
        raise ConfigError(f"{path}: not VecNormalize statistics")
    if not vn.norm_obs:
        return None
    return {
        "mean": np.asarray(vn.obs_rms.mean, dtype=np.float64),
        "var": np.asarray(vn.obs_rms.var, dtype=np.float64),
        "epsilon": float(vn.epsilon),
        "clip_obs": float(vn.clip_obs),
    }


def convert_vecnormalize(pkl: str | Path, npz: str | Path, *, trust_pickle: bool) -> Path:
    """Write the observation statistics of a trusted ``vecnormalize.pkl`` as a safe ``.npz``.

    ``trust_pickle`` must be True: loading the pickle can run code from it.
    """
    if not trust_pickle:
        raise ConfigError(f"{pkl}: a pickle; pass trust_pickle=True only for a file you trust")
    stats = _load_pickle_stats(Path(pkl))
    if stats is None:
        raise ConfigError(f"{pkl}: the statistics do not normalise observations (norm_obs off)")
    return save_obs_stats(npz, **stats)


def save_vecnormalize_stats(vn: VecNormalize, npz: str | Path) -> Path | None:
    """Write the observation statistics of a live ``VecNormalize`` as a safe ``.npz`` (None
    and nothing written when it does not normalise observations)."""
    if not vn.norm_obs:
        return None
    return save_obs_stats(npz, vn.obs_rms.mean, vn.obs_rms.var, vn.epsilon, vn.clip_obs)


def _trained_with_obs_norm(config: Mapping[str, Any] | None) -> bool | None:
    """Whether the config says observations were normalised (None: no config)."""
    if not config:
        return None
    norm = (config.get("hyperparams") or {}).get("normalize", False)
    if isinstance(norm, str):
        norm = parse_policy_kwargs(norm, "normalize") if norm.strip().startswith("dict") else norm
    if isinstance(norm, Mapping):
        return bool(norm.get("norm_obs", True))
    return bool(norm)


class SB3Controller:
    """A trained SB3 policy behind the :class:`agents.controllers.base.Controller` interface.

    Parameters
    ----------
    model : the loaded SB3 model.
    obs_stats : frozen observation statistics (``mean``, ``var``, ``epsilon``, ``clip_obs``),
        or None for raw observations.
    config : the resolved training config (``config.yaml``), or None.
    name : label for reports.
    n : number of rows N.
    """

    def __init__(
        self,
        model: BaseAlgorithm,
        obs_stats: Mapping[str, Any] | None = None,
        config: dict[str, Any] | None = None,
        name: str = "sb3",
        n: int = 1,
    ) -> None:
        self.model = model
        self.obs_stats = None if obs_stats is None else dict(obs_stats)
        self.config = config or {}
        self.name = name
        self.n = int(n)
        self.pid: Any = None  # the PID under a residual policy (N rows)
        self.residual_scale_rad = 0.0
        self.residual_filter: Any = None
        hp = self.config.get("hyperparams") or {}
        kw = dict(self.config.get("env_kwargs") or hp.get("env_kwargs") or {})
        kind, scale_deg, filter_hz = residual_settings(hp)
        if kind is None and self.config.get("env_id") == ENV_ID_RESIDUAL:
            kind = "pid"  # the residual env's keywords carry the settings
            scale_deg = float(kw.pop("residual_scale_deg", DEFAULT_SCALE_DEG))
            hz = kw.pop("residual_filter_hz", DEFAULT_FILTER_HZ)
            filter_hz = None if hz is None else float(hz)
            kw.pop("obs_stats", None)
        if kind is not None:
            env_id = self.config.get("env_id") or ENV_ID
            base_id = ENV_ID if env_id == ENV_ID_RESIDUAL else env_id
            self.pid = make_pid(kw, self.n, kind, base_id)
            self.residual_scale_rad = math.radians(scale_deg)
            self.residual_filter = residual_filter(filter_hz, self.pid.dt, self.n)
            self.name = f"{name}+{kind}"
        self.env_kwargs = kw  # the base env's keywords the policy was trained with
        # frame_stack k: the policy sees the last k raw observations, oldest first (zeros
        # before the episode's first), then normalised (agents.distillation trains so)
        k = hp.get("frame_stack", 1)
        if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 64:
            raise ConfigError(f"frame_stack: must be a whole number in [1, 64], got {k!r}")
        self.frame_stack = k
        self._frames: NDArray[np.float32] | None = None
        # action_stack j: the policy also sees its own last j actions, oldest first (zeros
        # before the episode's first), after the frames, then normalised: an ARX structure,
        # the network's memory of its outputs (agents.distillation trains so)
        j = hp.get("action_stack", 0)
        if isinstance(j, bool) or not isinstance(j, int) or not 0 <= j <= 64:
            raise ConfigError(f"action_stack: must be a whole number in [0, 64], got {j!r}")
        if j and self.pid is not None:
            raise ConfigError("action_stack: not with a residual policy (its action is the sum)")
        self.action_stack = j
        self._actions: NDArray[np.float32] | None = None
        # frame_padding: what the stacked frames hold before an episode's first observation,
        # ``zeros`` (the default) or ``first`` (copies of that first observation: a linear
        # filter over the frames then starts from rest, not from a step from zero)
        pad = hp.get("frame_padding", "zeros")
        if pad not in FRAME_PADDINGS:
            raise ConfigError(f"frame_padding: must be one of {list(FRAME_PADDINGS)}, got {pad!r}")
        self.frame_padding = pad
        self._fresh = np.ones(self.n, dtype=bool)  # rows whose next frame is an episode's first
        # frame_products NAME (a sensors entry): the input also holds the stacked frames times
        # the newest frame's entry NAME, after the frames and actions, so a linear policy can
        # schedule its gains on it (time_to_burnout_fraction: the burn fraction)
        self.frame_products = hp.get("frame_products")
        self._product_index = product_index(self.frame_products)

    @classmethod
    def load(
        cls,
        path: str | Path,
        env: Any = None,
        n: int = 1,
        *,
        algo: str | None = None,
        trust_pickle: bool = False,
    ) -> SB3Controller:
        """Load a model ``.zip``, a run directory or a zoo run folder (module docstring) for
        ``n`` rows, without running code from the files.

        ``algo`` names the algorithm when neither the config nor the file tells it.
        ``trust_pickle`` allows a ``vecnormalize.pkl`` (a pickle) to be loaded.  ``env``
        (optional) is checked against the model (:meth:`check_env`).
        """
        art = find_artifacts(path)
        config: dict[str, Any] | None = None
        if art.config is not None:
            config = yaml.safe_load(art.config.read_text()) or {}
        elif art.zoo_params is not None:
            config = _zoo_config(art.zoo_params)
        hp = (config or {}).get("hyperparams") or {}
        name = algo or (config or {}).get("algo")
        if name is not None and name not in LOADABLE_ALGOS:
            raise ConfigError(f"--algo: must be one of {sorted(LOADABLE_ALGOS)}, got {name!r}")
        pk = None
        if "policy_kwargs" in hp:
            pk = parse_policy_kwargs(hp["policy_kwargs"], f"{art.config or art.zoo_params}")
        obs_space = act_space = None
        if env is not None:
            obs_space = getattr(env, "single_observation_space", env.observation_space)
            act_space = getattr(env, "single_action_space", env.action_space)
        if hp.get("frame_stack", 1) != 1 or hp.get("action_stack", 0) or hp.get("frame_products"):
            obs_space = None  # the model sees stacked frames: its space is read from the file
        model = load_model(art.model, name, obs_space, act_space, pk)
        stats = None
        if art.stats_npz is not None:
            stats = load_obs_stats(art.stats_npz)
        elif art.stats_pkl is not None:
            if not trust_pickle:
                raise ConfigError(
                    f"{art.stats_pkl}: normalisation statistics in a pickle, which can run "
                    f"code when loaded; pass --trust-pickle (trust_pickle=True) if you trust "
                    f"the file, or convert it once to a safe .npz beside the model "
                    f"(agents.controllers.sb3.convert_vecnormalize)"
                )
            stats = _load_pickle_stats(art.stats_pkl)
        else:
            normed = _trained_with_obs_norm(config)
            if normed:
                raise ConfigError(
                    f"{art.model}: trained with observation normalisation (its config) but "
                    f"no statistics beside it (vecnormalize.npz or vecnormalize.pkl)"
                )
            if normed is None:
                msg = (
                    f"{art.model}: no config and no normalisation statistics beside it: "
                    f"flying the policy on raw observations with no wrapper; if it was "
                    f"trained with VecNormalize or a wrapper (e.g. the PID residual), its "
                    f"actions will be wrong"
                )
                warnings.warn(msg, stacklevel=2)
                print(f"warning: {msg}", file=sys.stderr)
        label = f"{type(model).__name__.lower()}:{art.model.name}"
        ctrl = cls(model, stats, config, name=label, n=n)
        if env is not None:
            ctrl.check_env(env)
        return ctrl

    def check_env(self, env: Any) -> None:
        """Raise ``ValueError`` if ``env`` is not the kind of env the policy was trained on."""
        obs_space = getattr(env, "single_observation_space", env.observation_space)
        act_space = getattr(env, "single_action_space", env.action_space)
        obs_shape = self.model.observation_space.shape
        if (self.frame_stack > 1 or self.action_stack or self.frame_products) and len(
            obs_shape
        ) == 1:
            m = int(np.prod(self.model.action_space.shape))
            per = self.frame_stack * (2 if self.frame_products else 1)
            obs_shape = ((obs_shape[0] - self.action_stack * m) // per,)
        if obs_space.shape != obs_shape:
            raise ValueError(
                f"env: observation shape {obs_space.shape} differs from the model's {obs_shape}"
            )
        if self.pid is not None and act_space.shape != (1,):
            raise ValueError(f"env: action shape {act_space.shape}, the PID residual flies (1,)")
        if self.pid is None and act_space.shape != self.model.action_space.shape:
            raise ValueError(
                f"env: action shape {act_space.shape} differs from the model's "
                f"{self.model.action_space.shape}"
            )
        task = getattr(getattr(env, "unwrapped", env), "task", None)
        for key in ("action_mode", "observation_mode"):
            if task is not None and key in self.env_kwargs:
                if getattr(task, key) != self.env_kwargs[key]:
                    raise ValueError(
                        f"env: {key}={getattr(task, key)!r} but the policy was trained with "
                        f"{key}={self.env_kwargs[key]!r}"
                    )

    @property
    def observation_mode(self) -> str | None:
        """``sensors`` for a residual policy (its PID reads them), else unknown (None)."""
        return "sensors" if self.pid is not None else None

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """The policies are feed-forward; a residual policy's PID and filter rows are reset."""
        rows = reset_rows(self.n, mask)
        self._fresh[rows] = True
        if self._frames is not None:
            self._frames[rows] = 0.0
        if self._actions is not None:
            self._actions[rows] = 0.0
        if self.pid is not None:
            self.pid.reset(rows)
        if self.residual_filter is not None:
            self.residual_filter.reset(0.0, rows)

    def policy_action(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """The policy's own deterministic outputs, (N, m), clipped to [-1, 1], row by row
        (with ``action_stack``, also kept as the next step's input: call once per step)."""
        raw = np.asarray(obs, dtype=np.float32)
        o = self._stack(raw) if self.frame_stack > 1 else raw
        self._fresh[:] = False
        frames = o
        if self.action_stack:
            m = int(np.prod(self.model.action_space.shape))
            if self._actions is None or self._actions.shape[0] != o.shape[0]:
                self._actions = np.zeros((o.shape[0], self.action_stack, m), dtype=np.float32)
            o = np.concatenate([o, self._actions.reshape(o.shape[0], -1)], axis=1)
        if self._product_index is not None:
            v = raw[:, self._product_index : self._product_index + 1]
            o = np.concatenate([o, frames * v], axis=1)
        out = []
        for row in o:
            if self.obs_stats is not None:
                row = normalize_obs(row, self.obs_stats)
            action, _ = self.model.predict(row, deterministic=True)
            out.append(np.asarray(action, dtype=np.float32).reshape(-1))
        a = np.clip(np.stack(out), -1.0, 1.0)
        if self.action_stack and self._actions is not None:
            self._actions[:, :-1] = self._actions[:, 1:].copy()
            self._actions[:, -1] = a
        return a

    def _stack(self, o: NDArray[np.float32]) -> NDArray[np.float32]:
        """(N, k d): the last ``frame_stack`` observations of each row, ``o`` the newest."""
        if self._frames is None or self._frames.shape[1:] != (self.frame_stack, o.shape[1]):
            self._frames = np.zeros((self.n, self.frame_stack, o.shape[1]), dtype=np.float32)
        self._frames[:, :-1] = self._frames[:, 1:].copy()
        self._frames[:, -1] = o
        if self.frame_padding == "first" and self._fresh.any():
            self._frames[self._fresh] = o[self._fresh, None, :]
        return self._frames.reshape(self.n, -1).copy()

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Deterministic env actions (N, m), float32 in [-1, 1], for (N, k) observations.

        A residual policy: the PID's action with the policy's output added to its command.
        """
        a = self.policy_action(obs)
        if self.pid is None:
            return a
        r = a[:, 0].astype(np.float64)
        if self.residual_filter is not None:
            r = self.residual_filter(r)
        o = np.asarray(obs, dtype=np.float32)
        self.pid.command(o)
        return combine(self.pid, o, r, self.residual_scale_rad)

    def predict(
        self,
        observation: NDArray[np.float32],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """SB3's ``predict``: (actions, None) for one observation (k,) or a batch (N, k).

        ``episode_start`` (N,) resets the rows whose episode starts (as SB3 passes it to
        recurrent policies; ``evaluate_policy`` does), so the PID of a residual policy starts
        each episode afresh.  Always deterministic (``deterministic=False`` is an error).
        """
        if not deterministic:
            raise ValueError("SB3Controller.predict: only deterministic actions")
        o = np.asarray(observation, dtype=np.float32)
        single = o.ndim == 1
        batch = o[None] if single else o
        if batch.shape[0] != self.n:
            raise ValueError(
                f"observation: {batch.shape[0]} rows, the controller has n={self.n} "
                f"(SB3Controller.load(..., n=N))"
            )
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            if starts.any():
                self.reset(starts)
        a = self.act(batch)
        return (a[0] if single else a), None

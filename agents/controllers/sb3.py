"""Trained Stable-Baselines3 policies as :class:`agents.controllers.base.Controller`.

``SB3Controller.load(path)`` takes a model ``.zip`` or a training run directory
(``runs/NAME``, written by ``flexrocket train``) and finds beside it:

========================================  ===================================================
model                                     VecNormalize statistics, resolved config
========================================  ===================================================
``runs/NAME`` (directory)                 ``runs/NAME/model.zip``, ``vecnormalize.pkl``,
                                          ``config.yaml``
``DIR/STEM.zip``                          ``DIR/STEM_vecnormalize.pkl`` or
                                          ``DIR/vecnormalize.pkl``; ``DIR/STEM_config.yaml``
                                          or ``DIR/config.yaml``
``runs/NAME/checkpoints/P_N_steps.zip``   ``P_vecnormalize_N_steps.pkl``; ``runs/NAME/config.yaml``
========================================  ===================================================

Observations are normalised with the saved running mean and variance (frozen) and actions are
deterministic (the mean of the Gaussian for PPO/SAC, the actor's output for TD3).

A *residual* policy (trained with ``residual: pid``, :mod:`agents.controllers.residual`;
its resolved config says so) is loaded with the PID it was trained on top of: ``act`` runs
the PID on the raw observation and adds the policy's output, times ``residual_scale_deg``, to
the PID's nozzle-angle command, exactly as the training wrapper ``ResidualPIDVecEnv`` does.

Batch-first like every controller: ``act`` takes (N, k) observations and predicts row by row
(a batched forward pass may round differently, and a rocket's actions must not depend on
its batch); a residual policy's PID and filter have one state per row.
"""

from __future__ import annotations

import math
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import VecNormalize

from .base import reset_rows
from .residual import combine, make_pid, residual_filter, residual_settings

__all__ = ["ALGOS", "SB3Controller", "find_artifacts"]

#: algorithm name (CLI, config files) -> SB3 class
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}

_CKPT = re.compile(r"^(?P<prefix>.*)_(?P<steps>\d+)_steps$")


def find_artifacts(path: str | Path) -> tuple[Path, Path | None, Path | None]:
    """(model .zip, VecNormalize .pkl or None, config .yaml or None) for a model or run dir."""
    p = Path(path)
    if p.is_dir():
        model = p / "model.zip"
        if not model.is_file():
            raise FileNotFoundError(
                f"{p}: no model.zip in this run directory (training not finished? "
                f"checkpoints are in {p / 'checkpoints'})"
            )
        vn, cfg = p / "vecnormalize.pkl", p / "config.yaml"
        return model, vn if vn.is_file() else None, cfg if cfg.is_file() else None
    if p.suffix != ".zip":
        p = p.with_suffix(".zip")
    if not p.is_file():
        raise FileNotFoundError(f"{path}: no such model (.zip) or run directory")
    stem, d = p.stem, p.parent
    m = _CKPT.match(stem)
    if m:  # a checkpoint of CheckpointCallback
        vn_cands = [d / f"{m['prefix']}_vecnormalize_{m['steps']}_steps.pkl"]
        cfg_cands = [d.parent / "config.yaml", d / "config.yaml"]
    else:
        vn_cands = [d / f"{stem}_vecnormalize.pkl", d / "vecnormalize.pkl"]
        if stem == "best_model":
            vn_cands.insert(0, d / "best_vecnormalize.pkl")
        cfg_cands = [d / f"{stem}_config.yaml", d / "config.yaml"]
    vn = next((c for c in vn_cands if c.is_file()), None)
    cfg = next((c for c in cfg_cands if c.is_file()), None)
    return p, vn, cfg


def _algo_of(model_path: Path, config: dict[str, Any] | None) -> type[BaseAlgorithm]:
    if config and config.get("algo") in ALGOS:
        return ALGOS[config["algo"]]
    data, _, _ = load_from_zip_file(model_path, load_data=True, device="cpu")
    module = getattr(data.get("policy_class"), "__module__", "") if data else ""
    for name, cls in ALGOS.items():
        if f".{name}." in module:
            return cls
    raise ValueError(
        f"{model_path}: cannot tell the algorithm (policy class module {module!r}); "
        f"known: {sorted(ALGOS)}"
    )


class SB3Controller:
    """A trained SB3 policy behind the :class:`agents.controllers.base.Controller` interface.

    Parameters
    ----------
    model : the loaded SB3 model.
    obs_normalizer : frozen ``VecNormalize`` statistics, or None for raw observations.
    config : the resolved training config (``config.yaml``), or None.
    name : label for reports.
    n : number of rows N.
    """

    def __init__(
        self,
        model: BaseAlgorithm,
        obs_normalizer: VecNormalize | None = None,
        config: dict[str, Any] | None = None,
        name: str = "sb3",
        n: int = 1,
    ) -> None:
        self.model = model
        self.obs_normalizer = obs_normalizer
        self.config = config or {}
        self.name = name
        self.n = int(n)
        self.pid: Any = None  # the PID under a residual policy (N rows)
        self.residual_scale_rad = 0.0
        self.residual_filter: Any = None
        hp = self.config.get("hyperparams") or {}
        if hp.get("residual") is not None:
            kind, scale_deg, filter_hz = residual_settings(hp)
            kw = self.config.get("env_kwargs") or hp.get("env_kwargs") or {}
            self.pid = make_pid(kw, self.n)
            self.residual_scale_rad = math.radians(scale_deg)
            self.residual_filter = residual_filter(filter_hz, self.pid.dt, self.n)
            self.name = f"{name}+{kind}"

    @classmethod
    def load(cls, path: str | Path, env: Any = None, n: int = 1) -> SB3Controller:
        """Load a model ``.zip`` or a run directory (see the module docstring), for ``n``
        rows.

        ``env`` (optional, a Gymnasium env or vector env) is checked against the model: same
        observation and action shapes, and the same ``action_mode``/``observation_mode`` as
        training.
        """
        model_path, vn_path, cfg_path = find_artifacts(path)
        config = yaml.safe_load(cfg_path.read_text()) if cfg_path else None
        algo = _algo_of(model_path, config)
        model = algo.load(model_path, device="cpu")
        normalizer = None
        if vn_path is not None:
            with open(vn_path, "rb") as f:
                normalizer = pickle.load(f)
            if not isinstance(normalizer, VecNormalize):
                raise TypeError(f"{vn_path}: not VecNormalize statistics")
            normalizer.training = False
            if not normalizer.norm_obs:
                normalizer = None
        name = f"{algo.__name__.lower()}:{model_path.name}"
        ctrl = cls(model, normalizer, config, name=name, n=n)
        if env is not None:
            ctrl.check_env(env)
        return ctrl

    def check_env(self, env: Any) -> None:
        """Raise ``ValueError`` if ``env`` is not the kind of env the policy was trained on."""
        obs_space = getattr(env, "single_observation_space", env.observation_space)
        act_space = getattr(env, "single_action_space", env.action_space)
        obs_shape = self.model.observation_space.shape
        if obs_space.shape != obs_shape:
            raise ValueError(
                f"env: observation shape {obs_space.shape} differs from the model's {obs_shape}"
            )
        if act_space.shape != self.model.action_space.shape:
            raise ValueError(
                f"env: action shape {act_space.shape} differs from the model's "
                f"{self.model.action_space.shape}"
            )
        task = getattr(getattr(env, "unwrapped", env), "task", None)
        trained = self.config.get("env_kwargs", {}) if self.config else {}
        for key in ("action_mode", "observation_mode"):
            if task is not None and key in trained and getattr(task, key) != trained[key]:
                raise ValueError(
                    f"env: {key}={getattr(task, key)!r} but the policy was trained with "
                    f"{key}={trained[key]!r}"
                )

    @property
    def observation_mode(self) -> str | None:
        """``sensors`` for a residual policy (its PID reads them), else unknown (None)."""
        return "sensors" if self.pid is not None else None

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """The policies are feed-forward; a residual policy's PID and filter rows are reset."""
        rows = reset_rows(self.n, mask)
        if self.pid is not None:
            self.pid.reset(rows)
        if self.residual_filter is not None:
            self.residual_filter.reset(0.0, rows)

    def policy_action(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """The policy's own deterministic outputs, (N, m), clipped to [-1, 1], row by row."""
        o = np.asarray(obs, dtype=np.float32)
        out = []
        for row in o:
            if self.obs_normalizer is not None:
                row = self.obs_normalizer.normalize_obs(row).astype(np.float32)
            action, _ = self.model.predict(row, deterministic=True)
            out.append(np.asarray(action, dtype=np.float32).reshape(-1))
        return np.clip(np.stack(out), -1.0, 1.0)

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

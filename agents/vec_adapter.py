"""A Gymnasium 1.x ``VectorEnv`` seen as a Stable-Baselines3 ``VecEnv``.

The two libraries disagree on what happens when a sub-env's episode ends:

- Gymnasium 1.x vector envs (``FlexRocketVectorEnv``, ``AutoresetMode.NEXT_STEP``) return the
  last observation with ``terminated``/``truncated`` set, and reset that sub-env on the *next*
  ``step`` (whose action is ignored, reward 0);
- SB3 expects the reset in the *same* step: the returned observation is already the first of
  the next episode, ``dones = terminated | truncated``, and ``infos[i]`` carries the last
  observation as ``"terminal_observation"`` and ``"TimeLimit.truncated"`` (truncated and not
  terminated, so the value of the last state is bootstrapped).

The adapter converts by resetting the done sub-envs itself right after the step with the
Gymnasium 1.1+ partial reset ``reset(options={"reset_mask": dones})``, which also clears the
vector env's pending next-step autoreset.  So no step is wasted and each sub-env's episodes are
those of a single env: with ``VecEnv.seed(s)`` sub-env ``i`` is the single ``FlexRocket-v0``
reset with ``seed=s + i``, later episodes continue its generator (tests/test_train.py checks
this).

``infos`` is a list of dicts as SB3 wants; to keep the per-step cost low, only the done
sub-envs get their (full) final ``info``, the others an empty dict.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

__all__ = ["GymnasiumVecEnvAdapter", "make_native_vec_env"]


class GymnasiumVecEnvAdapter(VecEnv):
    """SB3 ``VecEnv`` over a Gymnasium ``VectorEnv`` that supports ``reset_mask``.

    Parameters
    ----------
    venv : a Gymnasium vector env with ``Box`` single spaces, next-step (or disabled)
        autoreset and partial reset through ``options["reset_mask"]``.
    """

    def __init__(self, venv: gym.vector.VectorEnv) -> None:
        mode = venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED):
            raise ValueError(
                f"venv: autoreset_mode must be NEXT_STEP or DISABLED (the adapter resets done "
                f"sub-envs itself), got {mode}"
            )
        self.venv = venv
        self._actions: NDArray[np.float32] | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    # -- VecEnv API --------------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        seeds = list(self._seeds)
        seed: list[int | None] | None = None if all(s is None for s in seeds) else seeds
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self.venv.reset(seed=seed, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = np.logical_or(terminated, truncated)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            rows = np.flatnonzero(dones)
            for i in rows:
                d = _row_info(info, int(i))
                d["terminal_observation"] = obs[i].copy()
                d["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                infos[i] = d
            obs, _ = self.venv.reset(options={"reset_mask": dones})
        return obs, np.asarray(reward, dtype=np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        # every sub-env of a native vector env shares the vector env's attributes
        value = getattr(self.venv.unwrapped, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if indices is not None and len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError(
                "set_attr: the sub-envs of a native vector env share their attributes; "
                "indices must be None (all)"
            )
        setattr(self.venv.unwrapped, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        out = getattr(self.venv.unwrapped, method_name)(*method_args, **kwargs)
        return [out for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


def _row_info(info: dict[str, Any], i: int) -> dict[str, Any]:
    """The info of sub-env ``i`` from Gymnasium's vector info (arrays with ``_key`` masks)."""
    out: dict[str, Any] = {}
    for k, v in info.items():
        if k.startswith("_"):
            continue
        mask = info.get("_" + k)
        if mask is not None and not mask[i]:
            continue
        x = v[i]
        out[k] = x.item() if isinstance(x, np.generic) else x
    return out


def make_native_vec_env(
    env_id: str, n_envs: int, env_kwargs: dict[str, Any] | None = None
) -> GymnasiumVecEnvAdapter:
    """``gymnasium.make_vec(env_id, n_envs, vectorization_mode="vector_entry_point")`` as SB3."""
    venv = gym.make_vec(
        env_id,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        **dict(env_kwargs or {}),
    )
    return GymnasiumVecEnvAdapter(venv)

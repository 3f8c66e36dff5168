"""Native vector env of ``FlexRocket-v0``: N rockets stepped in one JIT call.

Seeding rule: ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` (a list of seeds is used as
given), so sub-env ``i`` follows exactly the trajectory of a single ``FlexRocket-v0`` reset with
``seed=s + i``; later episodes of a sub-env continue its own generator, as ``reset()`` without
a seed does in the single env.

Autoreset (``autoreset_mode=``, Gymnasium 1.x :class:`~gymnasium.vector.AutoresetMode`, also
its string value; ``metadata["autoreset_mode"]`` and the ``autoreset_mode`` attribute say which)
follows ``gymnasium.vector.SyncVectorEnv`` of the single env exactly:

- ``NEXT_STEP`` (the default): the step after an episode ends resets that sub-env (its action
  is ignored) and returns the first observation with reward 0 and terminated = truncated =
  False.
- ``SAME_STEP``: the step that ends an episode resets that sub-env at once: it returns the new
  episode's first observation and reset info with the ending step's reward, terminated and
  truncated; the last observation of the ended episode is ``infos["final_obs"][i]`` (an object
  array, None for the other sub-envs) and its step info ``infos["final_info"]`` (a dict of
  arrays like ``infos``), each with its ``_final_obs``/``_final_info`` mask.
- ``DISABLED``: nothing resets itself; an ended sub-env must be restarted with
  ``reset(options={"reset_mask": mask})`` before the next ``step``, which otherwise raises.

``numeric_info=True`` (default False): numeric-only ``infos`` for tensor-based libraries: the
end reason is ``infos["termination_code"]`` (int64; names ``flexrocket_env.records.END_REASONS``)
instead of the string array ``infos["termination_reason"]``.

Partial reset (Gymnasium 1.1+ convention, as ``SyncVectorEnv``): ``reset(options={"reset_mask":
mask})`` with a bool array of shape (num_envs,) starts new episodes only in the masked sub-envs
(each continues its own generator, or is reseeded by ``seed`` with the rule above) and clears
their pending autoreset; the other sub-envs keep their state.  An adapter to libraries that
reset in the same step (Stable-Baselines3, ``agents/vec_adapter.py``) uses it right after a
step that ended episodes.

Explicit episode parameters: ``reset(options={"dispersion": [mapping or None] * num_envs})``
gives sub-env ``i`` the single env's ``reset(options={"dispersion": mapping_i})`` episode
(with a ``reset_mask``, only the masked entries are used); autoresets draw as usual.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from ..records import END_REASONS, REWARDS
from . import _kernels as K
from .ascent import PLANAR_ASCENT, PLANAR_ASCENT_V1, AscentModel
from .core import AscentCore
from .flex_rocket_v0 import check_numeric_info
from .render import make_renderer

__all__ = ["FlexRocketVectorEnv", "FlexRocketV1VectorEnv", "check_autoreset_mode"]

#: the string end reason of each end code, indexable by a code array
_REASONS = np.asarray(END_REASONS, dtype=object)


def check_autoreset_mode(autoreset_mode: Any) -> AutoresetMode:
    """The ``autoreset_mode`` keyword, checked: an :class:`AutoresetMode` or its value."""
    if isinstance(autoreset_mode, AutoresetMode):
        return autoreset_mode
    allowed = [m.value for m in AutoresetMode]
    if isinstance(autoreset_mode, str) and autoreset_mode in allowed:
        return AutoresetMode(autoreset_mode)
    raise ValueError(
        f"autoreset_mode: must be a gymnasium.vector.AutoresetMode or one of {allowed}, got "
        f"{autoreset_mode!r}"
    )


class FlexRocketVectorEnv(VectorEnv):
    """``num_envs`` rockets of :class:`~flexrocket_env.envs.flex_rocket_v0.FlexRocketEnv`.

    Takes the single env's keyword arguments plus ``num_envs``, ``max_episode_steps``
    (truncation, from the registration spec) and ``autoreset_mode`` (``NEXT_STEP``,
    ``SAME_STEP`` or ``DISABLED``; see the module docstring).  ``infos`` holds one array per key
    with its ``_key`` mask (Gymnasium's vector info convention).
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 50,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    #: the model the env flies (the 3-D vector env: :data:`.ascent.SPATIAL_ASCENT`)
    _model: AscentModel = PLANAR_ASCENT
    #: set on the class so that ``close`` (called by ``VectorEnv.__del__``) works on an
    #: instance whose ``__init__`` raised before creating it (e.g. ``num_envs=0``)
    _renderer: Any = None

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = 3600,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        numeric_info: bool = False,
        **kwargs: Any,
    ) -> None:
        self.autoreset_mode = check_autoreset_mode(autoreset_mode)
        self._numeric_info = check_numeric_info(numeric_info)
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise ValueError(f"num_envs: must be a whole number >= 1, got {num_envs!r}")
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(
                f"max_episode_steps: must be None or a whole number >= 1, got {max_episode_steps!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: must be None or one of {self.metadata['render_modes']}, got "
                f"{render_mode!r}"
            )
        self.task = self._model.make_task(**kwargs)
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.core = AscentCore(self.num_envs, self.task, self._model)
        self.metadata = dict(
            self.metadata,
            render_fps=int(round(self.task.control_hz)),
            autoreset_mode=self.autoreset_mode,
        )
        self.single_action_space = spaces.Box(-1.0, 1.0, (self._model.n_actions,), dtype=np.float32)
        self.single_observation_space = spaces.Box(
            -10.0, 10.0, (self.core.n_obs,), dtype=np.float32
        )
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        N = self.num_envs
        self._rngs: list[np.random.Generator] = []
        self._elapsed = np.zeros(N, dtype=np.int64)
        self._autoreset = np.zeros(N, dtype=bool)
        self._mask = np.ones(N, dtype=bool)
        self._all = np.arange(N)
        #: the info keys of the diagnostics and reward terms and of their masks (``_infos``)
        self._info_keys = self.core.info_record.names + REWARDS.names
        self._mask_keys = tuple("_" + k for k in self._info_keys)
        self._renderer = None if render_mode is None else make_renderer(self.core, render_mode)

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        N = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * N
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(N)]
        else:
            seeds = list(seed)
            if len(seeds) != N:
                raise ValueError(
                    f"seed: a list of seeds needs num_envs={N} entries, got {len(seeds)}"
                )
        if options is not None and set(options) - {"dispersion", "reset_mask"}:
            raise ValueError(
                f"options: unknown key(s) {sorted(set(options) - {'dispersion', 'reset_mask'})}; "
                "allowed: ['dispersion', 'reset_mask']"
            )
        mask = None if options is None else options.get("reset_mask")
        overrides = self._dispersion_option(options)
        if mask is not None:
            return self._reset_masked(mask, seeds, overrides)
        # like the single env: a sub-env without a new seed continues its own generator
        old = self._rngs
        self._rngs = [
            old[i] if (s is None and old) else seeding.np_random(s)[0] for i, s in enumerate(seeds)
        ]
        if seeds[0] is not None or not old:
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        self.core.reset_rows(self._all, self._rngs, overrides)
        self._elapsed[:] = 0
        self._autoreset[:] = False
        self._record()
        return self.core.obs.copy(), self._infos(np.zeros(N, dtype=np.int8))

    def _dispersion_option(self, options: dict[str, Any] | None) -> list[Any] | None:
        """``options["dispersion"]``: one mapping (or None) per sub-env, as the single env's."""
        ov = None if options is None else options.get("dispersion")
        if ov is None:
            return None
        if not isinstance(ov, (list, tuple)) or len(ov) != self.num_envs:
            raise ValueError(
                f"options['dispersion']: must be a list of num_envs={self.num_envs} mappings "
                f"(or None), one per sub-env, got {type(ov).__name__}"
            )
        return list(ov)

    def _reset_masked(
        self, mask: Any, seeds: list[int | None], overrides: list[Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """``reset(options={"reset_mask": mask})``: new episodes in the masked sub-envs only."""
        N = self.num_envs
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (N,):
            raise ValueError(
                f"options['reset_mask']: must be a numpy bool array of shape ({N},), got "
                f"{type(mask).__name__} {getattr(mask, 'dtype', '')} {np.shape(mask)}"
            )
        if not mask.any():
            raise ValueError("options['reset_mask']: must select at least one sub-env")
        if not self._rngs:
            raise ValueError("options['reset_mask']: call reset() without a mask first")
        rows = np.flatnonzero(mask)
        for r in rows:
            if seeds[r] is not None:
                self._rngs[r] = seeding.np_random(seeds[r])[0]
        self.core.reset_rows(rows, self._rngs, overrides)
        self._elapsed[rows] = 0
        self._autoreset[rows] = False
        # as SyncVectorEnv: the info masks are the reset mask (the other rows' values are kept)
        return self.core.obs.copy(), self._infos(np.zeros(N, dtype=np.int8), mask.copy())

    def step(
        self, actions: NDArray[np.float32]
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        N, m = self.num_envs, self._model.n_actions
        a = np.asarray(actions, dtype=np.float64)
        if m == 1:  # a single axis also takes the flat (N,) batch
            if a.size != N or a.ndim > 2:
                raise ValueError(f"actions: expected shape ({N}, 1) or ({N},), got {a.shape}")
            a = a.reshape(N, 1)
        elif a.shape != (N, m):
            raise ValueError(f"actions: expected shape ({N}, {m}), got {a.shape}")
        if not np.isfinite(a).all():  # the sub-envs at fault only on the error path
            bad = ~np.isfinite(a.reshape(N, -1)).all(axis=1)
            raise ValueError(
                f"actions: must be finite, got non-finite values in sub-envs "
                f"{np.flatnonzero(bad).tolist()}"
            )
        c = self.core
        if self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset.any():
            raise ValueError(
                f"actions: sub-envs {np.flatnonzero(self._autoreset).tolist()} have ended; with "
                "autoreset_mode=DISABLED restart them with reset(options={'reset_mask': mask}) "
                "before the next step"
            )
        c.step(np.ascontiguousarray(a))
        self._elapsed += 1
        code = c.code.copy()
        terminated = code != K.END.none
        truncated = (
            self._elapsed >= self.max_episode_steps
            if self.max_episode_steps
            else np.zeros(N, dtype=bool)
        )
        reward = c.reward.copy()
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            return self._step_same_step(reward, terminated, truncated, code)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset.any():
            rows = np.flatnonzero(self._autoreset)
            c.reset_rows(rows, self._rngs)
            self._elapsed[rows] = 0
            reward[rows] = 0.0
            terminated[rows] = False
            truncated[rows] = False
            code[rows] = K.END.none
        self._autoreset = terminated | truncated
        self._record()
        return c.obs.copy(), reward, terminated, truncated, self._infos(code)

    def _step_same_step(
        self,
        reward: NDArray[np.float64],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        code: NDArray[np.int8],
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        """``SAME_STEP``: the ended sub-envs restart now; their last observation and step info
        go to ``final_obs``/``final_info`` (as ``SyncVectorEnv`` does)."""
        c = self.core
        ended = terminated | truncated
        if not ended.any():
            self._record()
            return c.obs.copy(), reward, terminated, truncated, self._infos(code)
        rows = np.flatnonzero(ended)
        final_info = self._infos(code, mask=ended)
        final_obs = np.full(self.num_envs, None, dtype=object)
        for r in rows:
            final_obs[r] = c.obs[r].copy()
        self._record()  # the ending step, before sub-env 0 (the rendered one) restarts
        c.reset_rows(rows, self._rngs)
        self._elapsed[rows] = 0
        code[rows] = K.END.none
        self._record()
        infos = self._infos(code)
        infos["final_obs"], infos["_final_obs"] = final_obs, ended
        infos["final_info"], infos["_final_info"] = final_info, ended
        return c.obs.copy(), reward, terminated, truncated, infos

    def _infos(
        self, code: NDArray[np.int8], mask: NDArray[np.bool_] | None = None
    ) -> dict[str, Any]:
        """The vector ``infos`` of the current rows, every key with the mask ``mask`` (default:
        all sub-envs)."""
        c = self.core
        mask = self._mask if mask is None else mask
        out: dict[str, Any] = {}
        # the info rows and reward terms in one transposed copy, each entry's array one row of
        # it (one copy instead of one strided column copy per entry)
        values = np.concatenate(
            (c.info.T, c.terms.T), out=np.empty((len(self._info_keys), c.num_envs))
        )
        for name, mask_name, v in zip(self._info_keys, self._mask_keys, values):
            out[name] = v
            out[mask_name] = mask
        if self._numeric_info:
            out["termination_code"] = code.astype(np.int64)
            out["_termination_code"] = mask
        else:
            out["termination_reason"] = _REASONS[code]
            out["_termination_reason"] = mask
        out["is_success"] = code == K.END.success
        out["_is_success"] = mask
        return out

    def _record(self) -> None:
        if self._renderer is not None:
            self._renderer.record(self.core.info[0])  # a reset row starts a new history

    def render(self) -> NDArray[np.uint8] | None:
        """Frame of sub-env 0 (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        return self._renderer.frame(self.core.Y[0], self.core.info[0])

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class FlexRocketV1VectorEnv(FlexRocketVectorEnv):
    """``num_envs`` rockets of :class:`~flexrocket_env.envs.flex_rocket_v1.FlexRocketV1Env`
    (``FlexRocket-v1``), same seeding and autoreset conventions; as the single v1 env, the
    info is numeric only by default (``numeric_info=True``)."""

    _model = PLANAR_ASCENT_V1

    def __init__(self, num_envs: int = 1, *, numeric_info: bool = True, **kwargs: Any) -> None:
        super().__init__(num_envs, numeric_info=numeric_info, **kwargs)

"""Native vector env of ``FlexRocket3D-v0``: N 3-D rockets stepped in one JIT call.

:class:`~flexrocket_env.envs.vector.FlexRocketVectorEnv` (seeding rule, ``autoreset_mode``
NEXT_STEP by default, SAME_STEP or DISABLED, partial reset with ``options["reset_mask"]``,
per-sub-env ``options["dispersion"]``, vector ``infos``, ``numeric_info``) over
:class:`.core3d.AscentCore3D`; actions have shape (num_envs, 2).
"""

from __future__ import annotations

from typing import Any

from gymnasium.vector import AutoresetMode

from .ascent import SPATIAL_ASCENT, SPATIAL_ASCENT_V1, SPATIAL_ASCENT_V2
from .vector import FlexRocketVectorEnv

__all__ = ["FlexRocket3DVectorEnv", "FlexRocket3DV1VectorEnv", "FlexRocket3DV2VectorEnv"]


class FlexRocket3DVectorEnv(FlexRocketVectorEnv):
    """``num_envs`` rockets of :class:`~flexrocket_env.envs.flex_rocket3d_v0.FlexRocket3DEnv`
    (``render_mode="rgb_array"``: frames of sub-env 0)."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 50,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    _model = SPATIAL_ASCENT


class FlexRocket3DV1VectorEnv(FlexRocket3DVectorEnv):
    """``num_envs`` rockets of :class:`~flexrocket_env.envs.flex_rocket3d_v1.FlexRocket3DV1Env`
    (``FlexRocket3D-v1``), same conventions; as the single v1 env, the info is numeric only
    by default (``numeric_info=True``)."""

    _model = SPATIAL_ASCENT_V1

    def __init__(self, num_envs: int = 1, *, numeric_info: bool = True, **kwargs: Any) -> None:
        super().__init__(num_envs, numeric_info=numeric_info, **kwargs)


class FlexRocket3DV2VectorEnv(FlexRocket3DV1VectorEnv):
    """``num_envs`` rockets of :class:`~flexrocket_env.envs.flex_rocket3d_v2.FlexRocket3DV2Env`
    (``FlexRocket3D-v2``), same conventions as the 3-D v1 vector env."""

    _model = SPATIAL_ASCENT_V2

"""flexrocket: variable-mass flexible rocket dynamics (Banerjee) and a Gymnasium env.

Importing the package registers ``flexrocket/FlexRocket-v0`` and ``flexrocket/FlexRocket3D-v0``
(single env and native vector env each) with Gymnasium, and
``flexrocket/FlexRocketResidual-v0`` (FlexRocket-v0 with the PID autopilot inside, the action a
residual on its command: the env of the shipped residual policy; its entry point is
``agents.controllers.residual_env``, imported only by ``gymnasium.make``).  Every spec has
``reward_threshold`` :data:`REWARD_THRESHOLD` (the project's "solved").  The import stays
light: no env module, numba or matplotlib is loaded.
``flexrocket_env.dynamics`` needs only numpy and scipy: without gymnasium installed the
package still imports and the dynamics work (tests/test_imports.py blocks gymnasium, torch
and control and runs a simulation).
"""

from __future__ import annotations

__all__ = [
    "ENV_ID",
    "ENV_ID_3D",
    "ENV_ID_3D_V1",
    "ENV_ID_3D_V2",
    "ENV_ID_RESIDUAL",
    "ENV_ID_V1",
    "REWARD_THRESHOLD",
]

ENV_ID = "flexrocket/FlexRocket-v0"
ENV_ID_3D = "flexrocket/FlexRocket3D-v0"
ENV_ID_RESIDUAL = "flexrocket/FlexRocketResidual-v0"
#: the planar env with the station loads as the bending limit (issue 13)
ENV_ID_V1 = "flexrocket/FlexRocket-v1"
#: the 3-D env with the station loads as the bending limit (issues 13, 15)
ENV_ID_3D_V1 = "flexrocket/FlexRocket3D-v1"
#: 3-D v1 with the planar v1 load-fidelity terms on (issue 13 item 2 in 3-D)
ENV_ID_3D_V2 = "flexrocket/FlexRocket3D-v2"
#: mean episode return that counts as solved: a 3500-step burn with a tracking reward of at
#: most 1 per step plus the burnout bonus of 100 (agents/training.py explains the figure)
REWARD_THRESHOLD = 3300.0


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    envs = (
        (ENV_ID, "flex_rocket_v0:FlexRocketEnv", "vector:FlexRocketVectorEnv"),
        (ENV_ID_3D, "flex_rocket3d_v0:FlexRocket3DEnv", "vector3d:FlexRocket3DVectorEnv"),
        (ENV_ID_V1, "flex_rocket_v1:FlexRocketV1Env", "vector:FlexRocketV1VectorEnv"),
        (ENV_ID_3D_V1, "flex_rocket3d_v1:FlexRocket3DV1Env", "vector3d:FlexRocket3DV1VectorEnv"),
        (ENV_ID_3D_V2, "flex_rocket3d_v2:FlexRocket3DV2Env", "vector3d:FlexRocket3DV2VectorEnv"),
    )
    for env_id, single, vector in envs:
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=f"flexrocket_env.envs.{single}",
                vector_entry_point=f"flexrocket_env.envs.{vector}",
                max_episode_steps=3600,
                reward_threshold=REWARD_THRESHOLD,
            )
    if ENV_ID_RESIDUAL not in registry:
        register(
            id=ENV_ID_RESIDUAL,
            entry_point="agents.controllers.residual_env:make_residual_env",
            max_episode_steps=3600,
            reward_threshold=REWARD_THRESHOLD,
        )


try:
    import gymnasium  # noqa: F401  (a core dependency; the dynamics layer works without it)
except ImportError:  # pragma: no cover - exercised by tests/test_imports.py
    pass
else:
    _register()

"""A vector env whose construction fails leaves nothing behind: a clear error naming the bad
argument, and no exception from ``__del__`` (issue 19: ``num_envs=0`` used to raise before
``_renderer`` existed, and ``VectorEnv.__del__`` -> ``close`` then failed with AttributeError)."""

from __future__ import annotations

import gc
import re
import sys

import pytest

from flexrocket_env.envs.vector import FlexRocketV1VectorEnv, FlexRocketVectorEnv
from flexrocket_env.envs.vector3d import FlexRocket3DV1VectorEnv, FlexRocket3DVectorEnv


@pytest.mark.parametrize(
    "cls",
    [FlexRocketVectorEnv, FlexRocketV1VectorEnv, FlexRocket3DVectorEnv, FlexRocket3DV1VectorEnv],
)
@pytest.mark.parametrize(
    "kw, match",
    [
        ({"num_envs": 0}, r"num_envs: must be a whole number >= 1, got 0"),
        ({"num_envs": -3}, r"num_envs: .* got -3"),
        ({"num_envs": 2, "max_episode_steps": 0}, r"max_episode_steps: .* got 0"),
        ({"num_envs": 2, "control_hz": -1.0}, r"control_hz"),
        ({"num_envs": 2, "render_mode": "human"}, r"render_mode"),
    ],
)
def test_failed_construction_is_clean(cls, kw, match, monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u))

    def build() -> str:
        try:
            cls(**kw)
        except ValueError as e:  # not pytest.raises: its excinfo would keep the instance alive
            return str(e)
        return "no error"

    assert re.search(match, build())
    gc.collect()  # the half-built instance is collected here and its __del__ runs
    assert [f"{u.exc_type.__name__}: {u.exc_value}" for u in seen] == []
    # gymnasium versions whose VectorEnv.__del__ calls close() (the supported range starts
    # at 1.0): close() on the half-built instance must not fail
    env = cls.__new__(cls)
    with pytest.raises(ValueError, match=match):
        env.__init__(**kw)
    env.close()

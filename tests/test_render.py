"""Rendering: frames of every render-capable env, Gymnasium's render checks, what a frame
shows (by plane), the headless ``human`` warning, ``flexrocket video``."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import flexrocket_env  # noqa: F401  (registers the envs)
from flexrocket_env import ENV_ID, ENV_ID_3D
from flexrocket_env.envs import render
from flexrocket_env.envs.render_bench import env_ids
from flexrocket_env.records import INFO, INFO_3D
from flexrocket_env.records.fields import Field

pytest.importorskip("matplotlib")

RENDER_IDS = env_ids()


def test_render_capable_ids_include_both_models():
    assert ENV_ID in RENDER_IDS and ENV_ID_3D in RENDER_IDS


@pytest.mark.parametrize("env_id", RENDER_IDS)
def test_frame_after_reset_and_step(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    assert env.metadata["render_fps"] == 50
    assert {"rgb_array", "human"} <= set(env.metadata["render_modes"])
    env.reset(seed=0)
    first = env.render()
    env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    second = env.render()
    for img in (first, second):
        assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
        assert img.std() > 5  # something is drawn
    assert first.shape == second.shape
    assert not np.array_equal(first, second)  # the time readout moved on
    env.close()


@pytest.mark.parametrize("env_id", [ENV_ID, ENV_ID_3D])
def test_gymnasium_render_checks(env_id):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # human mode headless warns (tested below)
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
        check_env(gym.make(env_id).unwrapped)  # every declared render mode, via the spec


def _body_rows(r, k):
    """(row slice, column slice) of the body area of plane view k in a frame (above the
    readout text: body-frame heights 0 .. 1.2 L)."""
    ax = r._planes[k][0]
    H = r._fig.bbox.height
    x0, y0 = ax.transData.transform((-0.6 * r.L, 0.0))
    x1, y1 = ax.transData.transform((0.8 * r.L, 1.2 * r.L))
    return slice(int(H - y1) + 1, int(H - y0) - 1), slice(int(x0) + 1, int(x1) - 1)


def _changed(a, b, r, k):
    rows, cols = _body_rows(r, k)
    return int(np.any(a[rows, cols] != b[rows, cols], axis=2).sum())


def test_planar_frame_shows_the_deflection():
    env = gym.make(ENV_ID, render_mode="rgb_array", dispersion="off").unwrapped
    env.reset(seed=0)
    r, c = env._renderer, env.core
    y, info = c.Y[0].copy(), c.info[0].copy()
    straight = r.frame(y, info)
    q = c.model.model.state.slice("q", c.mu)
    y[q.start] = 0.05  # first mode: the body bends
    bent = r.frame(y, info)
    assert _changed(straight, bent, r, 0) > 100
    # the bent body leaves the straight body's column: dark body pixels off the axis line
    rows, cols = _body_rows(r, 0)
    dark = lambda img: (img[rows, cols].max(axis=2) < 120).sum(axis=0)  # noqa: E731
    assert np.count_nonzero(dark(bent)) > np.count_nonzero(dark(straight))


def test_spatial_frame_draws_each_plane_in_its_own_view():
    env = gym.make(ENV_ID_3D, render_mode="rgb_array", dispersion="off").unwrapped
    env.reset(seed=0)
    r, c = env._renderer, env.core
    assert r.layout is render.SPATIAL_LAYOUT
    y, info = c.Y[0].copy(), c.info[0].copy()
    base = r.frame(y, info)
    yaw_q = r.q_slices[1]
    assert yaw_q.stop - yaw_q.start == c.mu // 2
    y2 = y.copy()
    y2[yaw_q.start] = 0.05  # a yaw-plane mode only
    yaw_bent = r.frame(y2, info)
    assert _changed(base, yaw_bent, r, 1) > 100 and _changed(base, yaw_bent, r, 0) == 0
    i2 = info.copy()
    i2[INFO_3D.index("theta2_rad")] = 0.1  # the pitch gimbal only
    pitch_turned = r.frame(y, i2)
    assert _changed(base, pitch_turned, r, 0) > 20 and _changed(base, pitch_turned, r, 1) == 0
    i3 = info.copy()
    i3[INFO_3D.index("wind_z_mps")] = 20.0  # crosswind along Z: drawn in the yaw view
    windy = r.frame(y, i3)
    assert _changed(base, windy, r, 1) > 20 and _changed(base, windy, r, 0) == 0


def test_layout_by_record_names():
    assert render.layout_for(INFO.names) is render.PLANAR_LAYOUT
    assert render.layout_for(INFO_3D.names) is render.SPATIAL_LAYOUT
    v1 = INFO_3D.extend("info_v1", [Field("station_moment_Nm", unit="N m")])
    assert render.layout_for(v1.names) is render.SPATIAL_LAYOUT  # a later 3-D version
    with pytest.raises(ValueError, match="theta1_rad"):
        render.layout_for([n for n in INFO.names if n != "theta1_rad"])


def test_history_follows_episodes():
    env = gym.make(ENV_ID, render_mode="rgb_array", dispersion="off").unwrapped
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(1, dtype=np.float32))
    h = env._renderer._history
    assert h.n == 6
    env.reset(seed=1)
    env.reset(seed=1)  # the same instant again: replaces, does not append
    assert h.n == 1 and h.view()[0, 0] == 0.0


def test_human_warns_once_when_headless(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(render.sys, "platform", "linux")
    env = gym.make(ENV_ID, render_mode="human", dispersion="off")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env.reset(seed=0)
        for _ in range(5):
            env.step(np.zeros(1, dtype=np.float32))  # human mode renders every step
        assert env.render() is None
    ours = [w for w in caught if "render_mode='human'" in str(w.message)]
    assert len(ours) == 1 and "DISPLAY" in str(ours[0].message)
    assert env.unwrapped._renderer._fig is None  # nothing was drawn
    env.close()


def test_headless_reason_names_a_non_interactive_backend(monkeypatch):
    import matplotlib

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(matplotlib, "get_backend", lambda: "agg")
    assert "not interactive" in render.headless_reason()
    monkeypatch.setattr(matplotlib, "get_backend", lambda: "TkAgg")
    assert render.headless_reason() is None


def test_video_writes_a_playable_file(tmp_path, capsys):
    iio = pytest.importorskip("imageio.v2")
    pytest.importorskip("imageio_ffmpeg")
    from flexrocket_env.cli import main

    out = tmp_path / "pid.mp4"
    args = ["video", "--env", ENV_ID_3D, "--controller", "pid", "--seed", "0", "--out"]
    assert main([*args, str(out), "--max-steps", "30"]) == 0
    assert "16 frames at 25 fps of 30 steps" in capsys.readouterr().out
    reader = iio.get_reader(out)
    frames = [f for f in reader]
    reader.close()
    assert len(frames) == 16  # the reset frame, every 2nd of 30 steps
    assert frames[0].shape == (384, 720, 3)
    before = out.stat().st_mtime_ns
    assert main([*args, str(out), "--max-steps", "2"]) == 2  # exists, no --force
    assert "--force" in capsys.readouterr().err and out.stat().st_mtime_ns == before
    assert main([*args, str(tmp_path / "x.avi")]) == 2
    assert ".mp4" in capsys.readouterr().err
    assert main([*args, str(out), "--fps", "0"]) == 2
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left behind

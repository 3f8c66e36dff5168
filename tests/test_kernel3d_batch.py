"""The batch-major 3-D kernel and block step against the scalar ones, bit for bit.

:func:`~flexrocket_env.dynamics.kernel3d_batch.rhs3d_batch` must give each rocket of a block
exactly :func:`~flexrocket_env.dynamics.kernel3d.rhs3d_ws` (same operations, same pivoting),
and the step kernels' block path exactly the per-rocket path (``_step_one3``) over dispersed
rollouts with random actions in both action modes (docs/performance.md).
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics.kernel3d import rhs3d_ws, work3d
from flexrocket_env.dynamics.kernel3d_batch import rhs3d_batch, uniform_block, work3d_batch
from flexrocket_env.dynamics.section_loads3d import LoadTables3D
from flexrocket_env.envs import _kernels3d as K3
from flexrocket_env.envs._kernels import Batch
from flexrocket_env.envs._kernels3d import Tables, _scratch_for, _step_one3
from flexrocket_env.envs.vector3d import FlexRocket3DVectorEnv


# fmt: off
@numba.njit
def _per_rocket(
    action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, TAB, ROOT, SPHI, SSLP,
    TIP, LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT, C,
):  # noqa: ANN001
    # fmt: on
    b = Batch(Y, T, P, D, seeds, steps, obs, info, terms, reward, code)
    tabs = Tables(TAB, ROOT, SPHI, SSLP, TIP)
    lt = LoadTables3D(LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT)
    sc = _scratch_for(b, tabs, lt)
    for r in range(Y.shape[0]):
        _step_one3(r, action, b, tabs, lt, C, sc)


def _env(n: int, mode: str) -> FlexRocket3DVectorEnv:
    env = FlexRocket3DVectorEnv(n, dispersion="dispersed", action_mode=mode)
    env.reset(seed=3)
    return env


@pytest.mark.parametrize("mode", [lx.MODE_ACCEL, lx.MODE_TORQUE])
def test_rhs3d_batch_is_rhs3d_ws_bit_for_bit(mode: int) -> None:
    nb = K3.BLOCK_ROWS
    core = _env(nb, "torque").core
    rng = np.random.default_rng(0)
    mu, n = core.mu, core.Y.shape[1]
    Y = core.Y.copy()
    Y[:, lx.NQ0 :] += rng.normal(0.0, 0.01, (nb, 2 * mu))
    Y[:, lx.OMG : lx.OMG + 3] += rng.normal(0.0, 0.05, (nb, 3))
    for k in (lx.GYAW, lx.GPITCH, lx.GYAWD, lx.GPITCHD):
        Y[:, k] += rng.normal(0.0, 0.1, nb)
    Y[:, lx.VEL : lx.VEL + 3] += rng.normal(0.0, 30.0, (nb, 3))
    t = rng.uniform(0.0, 60.0, nb)
    TAB = core.prepared.extra[0].TAB
    MD = np.empty((TAB.shape[1], nb))
    md = np.empty(TAB.shape[1])
    for b in range(nb):
        K3.modal_at(t[b], core.P[b], core.D[b], core.C, TAB, md)
        MD[:, b] = md
    U, W = rng.normal(0.0, 300.0, (2, nb)), rng.normal(0.0, 10.0, (3, nb))
    assert uniform_block(core.P)
    DY, TAU = np.empty((n, nb)), np.empty((2, nb))
    rhs3d_batch(t, np.ascontiguousarray(Y.T), core.P, np.ascontiguousarray(core.P.T), MD, mode,
                U, W, DY, TAU, work3d_batch(mu, nb))  # fmt: skip
    ws, dy, tq = work3d(mu), np.empty(n), np.empty(2)
    for b in range(nb):
        rhs3d_ws(t[b], Y[b], core.P[b], MD[:, b].copy(), mode, U[:, b].copy(), W[:, b].copy(),
                 dy, tq, ws)  # fmt: skip
        assert np.array_equal(DY[:, b], dy) and np.array_equal(TAU[:, b], tq)
        assert np.all(np.isfinite(dy)) and np.abs(dy[lx.NQ0 + mu :]).max() > 0.0


@pytest.mark.slow  # compiles a second full step kernel (_per_rocket): minutes under load
@pytest.mark.parametrize("action_mode", ["torque", "angle"])
def test_block_step_is_per_rocket_step(action_mode: str) -> None:
    # 2 full blocks + 3 rows on the per-rocket path (serial kernel), 40 dispersed steps
    n = 2 * K3.BLOCK_ROWS + 3
    a, b = _env(n, action_mode).core, _env(n, action_mode).core
    rng = np.random.default_rng(1)
    for _ in range(40):
        act = rng.uniform(-1.2, 1.2, (n, 2))
        K3.step3d_serial(act, *a._args)
        _per_rocket(act, *b._args)
        for x, y in zip(a._args[:11], b._args[:11], strict=True):
            assert np.array_equal(x, y, equal_nan=True)
    assert np.all(np.isfinite(a.Y))
    # torque mode: episodes ended on the way (the restore and end paths compared too); the
    # angle servo keeps all 67 dispersed rockets flying these 0.8 s (on main as well)
    assert np.any(a.code != 0) == (action_mode == "torque")

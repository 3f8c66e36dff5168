"""Fixed-step RK4 integrators (control use, JIT-compiled, batched).

The reference integrator is scipy's ``solve_ivp`` (DOP853), driven from :mod:`.simulate`.

Fixed-step RK4 takes the input at the three stage times (t, t + h/2, t + h) so that a
prescribed profile is sampled exactly; a digital controller holds it constant over its
control interval (the env's step kernel calls :func:`rk4_step` with u0 = uh = u1).  After
every step a nozzle beyond its angle stop is put back on the stop with its outward rate
removed (an inelastic stop), so the nozzle never passes through the limit.
"""

from __future__ import annotations

import numpy as np

from . import layout as ix
from ._jit import njit, prange
from .kernel import rhs


@njit
def _apply_stop(y: np.ndarray, p: np.ndarray) -> None:
    lim = p[ix.TH2LIM]
    if y[ix.TH2] > lim:
        y[ix.TH2] = lim
        if y[ix.TH2D] > 0.0:
            y[ix.TH2D] = 0.0
    elif y[ix.TH2] < -lim:
        y[ix.TH2] = -lim
        if y[ix.TH2D] < 0.0:
            y[ix.TH2D] = 0.0


@njit
def rk4_step(
    t: float,
    y: np.ndarray,
    p: np.ndarray,
    mode: int,
    u0: float,
    uh: float,
    u1: float,
    wind: float,
    h: float,
    out: np.ndarray,
    k: np.ndarray,
) -> float:
    """One classical RK4 step of :func:`.kernel.rhs`; ``k`` is (5, n) scratch.

    Returns the gimbal torque at the start of the step (N m).
    """
    return rk4_stages(t, y, p, mode, u0, uh, u1, wind, h, out, k[0], k[1], k[2], k[3], k[4])


@njit(inline="always")
def rk4_stages(
    t: float,
    y: np.ndarray,
    p: np.ndarray,
    mode: int,
    u0: float,
    uh: float,
    u1: float,
    wind: float,
    h: float,
    out: np.ndarray,
    k1: np.ndarray,
    k2: np.ndarray,
    k3: np.ndarray,
    k4: np.ndarray,
    yt: np.ndarray,
) -> float:
    """:func:`rk4_step` with the stage scratch as five (n,) arrays, inlined into its caller
    (the env's step kernel: numba counts a reference of every array a compiled function
    takes or makes, here the rows of ``k`` and the ten arguments, at every substep)."""
    n = y.shape[0]
    tau = rhs(t, y, p, mode, u0, wind, k1)
    for j in range(n):
        yt[j] = y[j] + 0.5 * h * k1[j]
    rhs(t + 0.5 * h, yt, p, mode, uh, wind, k2)
    for j in range(n):
        yt[j] = y[j] + 0.5 * h * k2[j]
    rhs(t + 0.5 * h, yt, p, mode, uh, wind, k3)
    for j in range(n):
        yt[j] = y[j] + h * k3[j]
    rhs(t + h, yt, p, mode, u1, wind, k4)
    for j in range(n):
        out[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    _apply_stop(out, p)
    return tau


@njit
def _finite(y: np.ndarray) -> bool:
    for j in range(y.shape[0]):
        if not np.isfinite(y[j]):
            return False
    return True


@njit
def rk4_run(
    t0: float,
    y0: np.ndarray,
    p: np.ndarray,
    mode: int,
    u_stages: np.ndarray,
    wind: float,
    h: float,
    ys: np.ndarray,
    taus: np.ndarray,
) -> int:
    """Integrate ``u_stages.shape[0]`` RK4 steps from ``y0``; ``u_stages`` is (nsteps, 3).

    Writes the states after each step to ``ys`` (nsteps + 1, n; row 0 = y0) and the torque at
    each step start to ``taus`` (nsteps + 1,; the last entry is evaluated at the end).
    Returns the number of steps done: fewer than requested if the state became non-finite
    (row ``ret`` then holds the first non-finite state).
    """
    n = y0.shape[0]
    k = np.empty((5, n))
    d = np.empty(n)
    ys[0, :] = y0
    nsteps = u_stages.shape[0]
    for s in range(nsteps):
        t = t0 + s * h
        taus[s] = rk4_step(
            t, ys[s], p, mode, u_stages[s, 0], u_stages[s, 1], u_stages[s, 2], wind, h, ys[s + 1], k
        )
        if not _finite(ys[s + 1]):
            return s + 1
    taus[nsteps] = rhs(t0 + nsteps * h, ys[nsteps], p, mode, u_stages[nsteps - 1, 2], wind, d)
    return nsteps


@njit(parallel=True)
def rk4_batch(
    t: float,
    Y: np.ndarray,
    P: np.ndarray,
    mode: int,
    U: np.ndarray,
    wind: np.ndarray,
    h: float,
    nsub: int,
    tau: np.ndarray,
) -> None:
    """Advance N rockets in place by ``nsub`` RK4 steps of ``h`` with inputs held constant.

    The batched integrator for offline studies (many vehicles or dispersions at one clock,
    numba threads over the rows); the env's step kernel does the same per row with its own
    clock per sub-env.

    Y (N, n), P (N, np), U and wind (N,); ``tau`` (N,) receives the mean gimbal torque over
    the interval (N m), sampled at the step starts.  A rocket whose state becomes non-finite
    stops advancing (its row holds the non-finite state for the caller to detect).
    """
    N, n = Y.shape
    for r in prange(N):
        k = np.empty((5, n))
        ynew = np.empty(n)
        acc = 0.0
        for s in range(nsub):
            acc += rk4_step(t + s * h, Y[r], P[r], mode, U[r], U[r], U[r], wind[r], h, ynew, k)
            for j in range(n):
                Y[r, j] = ynew[j]
            if not _finite(ynew):
                break
        tau[r] = acc / nsub

"""Throughput of the torch kernel beside the numba kernel (rockets per second).

``python -m flexrocket_env.torchdyn.bench [--n 4096] [--repeats 20]`` times, for a batch of N
rockets of the ``physical`` high-flexibility vehicle at random flight states:

- ``numba rhs (rows)``: :func:`flexrocket_env.dynamics.kernel.rhs` looped over the rows in
  one JIT-compiled loop (one thread);
- ``numba rk4 (rows)``: one :func:`flexrocket_env.dynamics.integrators.rk4_step` per row
  in one JIT-compiled loop (one thread), and ``numba rk4 (rk4_batch)``: the same with
  :func:`~flexrocket_env.dynamics.integrators.rk4_batch` (numba threads over the rows);
- ``torch rhs``, ``torch rhs + grad`` (a backward pass to the states), ``torch rk4`` (one
  :func:`.rk4_step`) on the CPU, and on CUDA when a device is present;
- FlexRocket-v1's model: ``numba rhs v1 (rows)`` / ``torch rhs v1`` (the ``physical`` options
  with the air data at the deformed centre of pressure and the drag in the axial load), and
  the force-summation loads at the 41 stations, ``numba loads (rows)``
  (:func:`~flexrocket_env.dynamics.section_loads.station_moments` after the rhs, per row)
  beside ``torch loads`` (:func:`.section_loads.station_loads`).

Each figure is the best of ``repeats`` timed calls after a warm-up call.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from ..config import load_vehicle
from ..dynamics import integrators, kernel
from ..dynamics import layout as ix
from ..dynamics._jit import HAVE_NUMBA, njit
from ..dynamics.basis import planar_basis
from ..dynamics.params import model_options
from ..dynamics.section_loads import N_STATIONS, station_moments, station_table
from ..records import STATE
from .integrators import rk4_step
from .kernel import MODE_ACCEL, rhs
from .section_loads import station_loads

__all__ = ["run", "main"]

_H = 5e-3  # RK4 step of the env's substeps (s)


@njit
def _rk4_rows(t: float, Y: np.ndarray, P: np.ndarray, mode: int, U: np.ndarray,
              W: np.ndarray, h: float, out: np.ndarray) -> None:  # fmt: skip
    k = np.empty((5, Y.shape[1]))
    for r in range(Y.shape[0]):
        integrators.rk4_step(t, Y[r], P[r], mode, U[r], U[r], U[r], W[r], h, out[r], k)


@njit
def _rhs_rows(t: float, Y: np.ndarray, P: np.ndarray, mode: int, U: np.ndarray,
              W: np.ndarray, D: np.ndarray) -> None:  # fmt: skip
    for r in range(Y.shape[0]):
        kernel.rhs(t, Y[r], P[r], mode, U[r], W[r], D[r])


@njit
def _loads_rows(t: float, Y: np.ndarray, P: np.ndarray, mode: int, U: np.ndarray,
                W: np.ndarray, D: np.ndarray, tab: np.ndarray, M: np.ndarray) -> None:  # fmt: skip
    for r in range(Y.shape[0]):
        kernel.rhs(t, Y[r], P[r], mode, U[r], W[r], D[r])
        station_moments(t, Y[r], D[r], P[r], W[r], tab, np.nan, M[r])


_V1 = {"alpha_point": "center_of_pressure", "axial_load_drag": True}


def _batch(
    n: int, seed: int = 0, v1: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Random flight states (n, 8 + 2 mu), the packed parameters of the numba kernel
    (``physical``, with the v1 fidelity options if ``v1``), inputs and winds."""
    rng = np.random.default_rng(seed)
    p = ix.pack(load_vehicle("paper_high_flex"), model_options("physical", **(_V1 if v1 else {})))
    mu = int(p[ix.MU])
    Y = np.zeros((n, STATE.size(mu)))
    Y[:, ix.Y] = rng.uniform(0.0, 3e4, n)
    Y[:, ix.TH1] = rng.uniform(0.5, 1.6, n)
    Y[:, ix.U1] = rng.uniform(10.0, 1.5e3, n)
    Y[:, ix.U2] = rng.normal(0.0, 20.0, n)
    Y[:, ix.W] = rng.normal(0.0, 0.05, n)
    Y[:, ix.TH2] = rng.normal(0.0, 0.02, n)
    Y[:, ix.NQ0 :] = rng.normal(0.0, 0.01, (n, 2 * mu))
    return Y, np.repeat(p[None], n, axis=0), rng.normal(0.0, 1.0, n), rng.normal(0.0, 5.0, n)


def _best(f: Callable[[], Any], repeats: int, sync: Callable[[], None]) -> float:
    f()
    sync()
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        sync()
        best = min(best, time.perf_counter() - t0)
    return best


def _torch_rows(
    dev: str,
    Y: np.ndarray,
    pr: np.ndarray,
    U: np.ndarray,
    W: np.ndarray,
    repeats: int,
    pr1: np.ndarray | None = None,
    tab: np.ndarray | None = None,
) -> list[dict[str, Any]]:
    """The torch figures on one device (``pr1``, ``tab``: the v1 parameters and the station
    table, for the v1 rows)."""
    n = Y.shape[0]
    sync = torch.cuda.synchronize if dev.startswith("cuda") else (lambda: None)
    th = torch.get_num_threads() if dev == "cpu" else 0
    y, p, u, w = (torch.as_tensor(a, dtype=torch.float64, device=dev) for a in (Y, pr, U, W))

    def f_rhs() -> None:
        with torch.no_grad():
            rhs(30.0, y, p, MODE_ACCEL, u, w)

    def f_rk4() -> None:
        with torch.no_grad():
            rk4_step(30.0, y, p, MODE_ACCEL, u, u, u, w, _H)

    def f_grad() -> None:
        yg = y.clone().requires_grad_(True)
        dy, tau = rhs(30.0, yg, p, MODE_ACCEL, u, w)
        torch.autograd.grad(dy.sum() + tau.sum(), yg)

    cases = [("torch rhs", f_rhs), ("torch rk4", f_rk4), ("torch rhs + grad", f_grad)]
    if pr1 is not None and tab is not None:
        p1 = torch.as_tensor(pr1, dtype=torch.float64, device=dev)
        tb = torch.as_tensor(tab, dtype=torch.float64, device=dev)

        def f_rhs1() -> None:
            with torch.no_grad():
                rhs(30.0, y, p1, MODE_ACCEL, u, w)

        def f_loads() -> None:
            with torch.no_grad():
                station_loads(30.0, y, p1, MODE_ACCEL, u, w, tb)

        cases += [("torch rhs v1", f_rhs1), ("torch loads", f_loads)]
    out = []
    for name, f in cases:
        sec = _best(f, repeats, sync)
        out.append(_row(name, dev, n, sec, th))
    return out


def _row(kernel: str, device: str, n: int, sec: float, threads: int) -> dict[str, Any]:
    return dict(
        kernel=kernel, device=device, n=n, seconds=sec, rockets_per_s=n / sec, threads=threads
    )


def run(
    n: int = 4096,
    repeats: int = 20,
    devices: Sequence[str] | None = None,
    torch_threads: int = 1,
) -> list[dict[str, Any]]:
    """Time the kernels on a batch of ``n`` rockets; one row per kernel and device:
    ``{"kernel", "device", "n", "seconds", "rockets_per_s", "threads"}``.

    ``torch_threads``: torch's intra-op threads on the CPU for the timing (restored after).
    One by default: on a machine whose cores are shared, torch's thread pool can be slower
    than one thread by orders of magnitude for these small element-wise operations.
    """
    if n < 1 or repeats < 1 or torch_threads < 1:
        raise ValueError(
            f"n, repeats, torch_threads: must be >= 1, got {n}, {repeats}, {torch_threads}"
        )
    if devices is None:
        devices = ("cpu", "cuda") if torch.cuda.is_available() else ("cpu",)
    Y, P, U, W = _batch(n)
    rows: list[dict[str, Any]] = []

    def add(name: str, device: str, sec: float, threads: int) -> None:
        rows.append(_row(name, device, n, sec, threads))

    if HAVE_NUMBA:
        import numba

        nthreads = numba.get_num_threads()
    else:  # pragma: no cover - without the fast extra the "numba" rows run as plain Python
        nthreads = 1
    D = np.empty_like(Y)
    add(
        "numba rhs (rows)",
        "cpu",
        _best(lambda: _rhs_rows(30.0, Y, P, MODE_ACCEL, U, W, D), repeats, lambda: None),
        1,
    )

    out = np.empty_like(Y)
    add(
        "numba rk4 (rows)",
        "cpu",
        _best(lambda: _rk4_rows(30.0, Y, P, MODE_ACCEL, U, W, _H, out), repeats, lambda: None),
        1,
    )

    def numba_rk4() -> None:
        Yc = Y.copy()
        integrators.rk4_batch(30.0, Yc, P, MODE_ACCEL, U, W, _H, 1, np.empty(n))

    add("numba rk4 (rk4_batch)", "cpu", _best(numba_rk4, repeats, lambda: None), nthreads)
    _Y1, P1, _U1, _W1 = _batch(n, v1=True)  # the same states, the v1 parameters
    v = load_vehicle("paper_high_flex")
    L = v.body.length_m
    tab = station_table(planar_basis(v.body), L, np.linspace(0.0, L, N_STATIONS))
    add(
        "numba rhs v1 (rows)",
        "cpu",
        _best(lambda: _rhs_rows(30.0, Y, P1, MODE_ACCEL, U, W, D), repeats, lambda: None),
        1,
    )
    M = np.empty((n, N_STATIONS))
    add(
        "numba loads (rows)",
        "cpu",
        _best(lambda: _loads_rows(30.0, Y, P1, MODE_ACCEL, U, W, D, tab, M), repeats,
              lambda: None),
        1,
    )  # fmt: skip
    saved = torch.get_num_threads()
    torch.set_num_threads(torch_threads)
    try:
        for dev in devices:
            rows += _torch_rows(dev, Y, P[0], U, W, repeats, P1[0], tab)
    finally:
        torch.set_num_threads(saved)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Print the throughput table (one line per kernel and device)."""
    ap = argparse.ArgumentParser(prog="python -m flexrocket_env.torchdyn.bench",
                                 description=__doc__.splitlines()[0])  # fmt: skip
    ap.add_argument("--n", type=int, default=4096, help="rockets in the batch")
    ap.add_argument("--repeats", type=int, default=20, help="timed calls (best is kept)")
    ap.add_argument("--device", action="append", help="torch device (default: cpu, cuda)")
    ap.add_argument("--torch-threads", type=int, default=1, help="torch CPU threads")
    a = ap.parse_args(argv)
    rows = run(a.n, a.repeats, a.device, a.torch_threads)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"planar kernel throughput, N = {a.n}, float64 (best of {a.repeats}); "
          f"load average {load:.1f} on {os.cpu_count()} cores")  # fmt: skip
    for r in rows:
        thr = f"{r['threads']} thread(s)" if r["threads"] else "GPU"
        print(f"  {r['kernel']:<24} {r['device']:<6} {r['rockets_per_s']:>12.3e} rockets/s  "
              f"{1e6 * r['seconds']:>10.1f} us/batch  {thr}")  # fmt: skip
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

"""Bending frequencies of a 3-D vehicle: clamped natural, thrust-softened and free-flight.

The 3-D counterpart of :mod:`.frequencies`.  Natural and effective frequencies come from the
modal stiffness and mass of :mod:`.modal3d` at time t, plane by plane (pitch-plane modes
first).  Free-flight frequencies (coupled, nozzle locked, no thrust, gravity or aerodynamics)
are the oscillatory eigenvalues of the 3-D order-n kernel linearised at rest by central
differences over the speeds and modal states; attitude does not feed back without external
loads, so that subsystem is closed.  This checks the kernel itself, not a separate formula.
"""

from __future__ import annotations

import numpy as np

from . import layout3d as lx
from .kernel3d import rhs3d
from .linearize import central_jacobian
from .loads import thrust
from .modal3d import modal_source
from .params import ModelOptions, model_options
from .params3d import Vehicle3D

__all__ = ["frequencies3d"]


def frequencies3d(
    vehicle: Vehicle3D, options: str | ModelOptions, t: float
) -> dict[str, list[float]]:
    """``natural_hz``, ``effective_hz`` and ``free_flight_hz`` at time t (Hz).

    Natural and effective are in mode order (pitch-plane modes, then yaw-plane modes);
    free-flight frequencies are ascending (an axisymmetric body has each twice, one per plane).
    """
    from .simulate3d import _frequencies

    opts = model_options(options) if isinstance(options, str) else options
    mu = vehicle.n_modes_total
    if mu == 0:
        return {"natural_hz": [], "effective_hz": [], "free_flight_hz": []}
    src = modal_source(vehicle, opts)
    p = lx.pack3d(vehicle, opts)
    md = src.data(t)
    nat, eff = _frequencies(md, thrust(t, p), 0.0, mu // 2)
    # free flight: the same vehicle at its mass of time t, with every external load off
    # (no air: the air-data point and the drag in the axial load do not apply)
    free = model_options(
        opts, thrust=False, gravity="off", aero="off", alpha_point="gimbal", axial_load_drag=False
    )
    pf = lx.pack3d(vehicle, free)
    mdf = modal_source(vehicle, free).flat(t)
    y = lx.initial_state(mu)
    idx = np.r_[lx.VEL : lx.VEL + 6, lx.NQ0 : lx.NQ0 + 2 * mu]
    d, tau, u, w = np.empty(y.size), np.empty(2), np.zeros(2), np.zeros(3)

    def f(x: np.ndarray) -> np.ndarray:
        yy = y.copy()
        yy[idx] = x
        rhs3d(t, yy, pf, mdf, lx.MODE_ACCEL, u, w, d, tau)
        return d[idx].copy()

    A = central_jacobian(f, y[idx], np.full(idx.size, 1e-6))
    ev = np.linalg.eigvals(A)
    f = np.sort(np.abs(ev.imag[ev.imag > 1e-6])) / (2 * np.pi)
    return {
        "natural_hz": list(map(float, nat)),
        "effective_hz": list(map(float, eff)),
        "free_flight_hz": list(map(float, f)),
    }

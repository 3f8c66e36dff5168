"""A table of 3-D modal data over the burn, for fast stepping (the 3-D env, batch runs).

:class:`.modal3d.ModalSource` evaluates the modal data of Eqs. 23-34 at any time by summation
over the FE masses (and, for ``resolve``, an eigen-solve): right for an offline run, too slow
for an env stepped millions of times.  :func:`modal_table` samples it once, at ``n`` times
spread evenly over the burn, together with what the env's sensor and load models need (the
root bending moment per unit modal coordinate and the mode shapes and slopes at the sensor
station); :func:`table_row` (JIT) interpolates the packed rows linearly in the burned mass.

The table coordinate is the *nominal burn time* ``s = t f`` (``f``: the mass-flow factor of a
dispersed rocket, 1 nominal), clipped to ``[0, t_burn]`` like the mass loss itself: a rocket
burning 2 % faster is at the modal state of the nominal one 2 % later.  Beyond the table's end
(``f > 1`` at burnout) the last interval is extrapolated linearly.

For uniform loss with frozen or closed-form shapes the integrals are linear in the masses,
so the interpolation is exact up to the damping block (``2 zeta sqrt(K E)``) and the
axial-load geometric stiffness; for re-solved modes of a non-uniform rocket it is
second-order in the table spacing (``tests/test_env3d.py`` measures it against re-solving).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import fe_beam as fb
from . import layout3d as lx
from ._jit import njit
from .modal3d import ModalSource, _lateral
from .modes import cantilever_modes

__all__ = ["ModalTable", "modal_table", "table_row", "table_coordinate"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ModalTable:
    """Modal data at ``times`` (s, nominal burn) of one vehicle under one option set.

    Attributes
    ----------
    times : (n,) sample times, 0 .. t_burn.
    flat : (n, modal_size(mu)) packed modal-data rows (:func:`.layout3d.modal_offsets`), with
        ``damping_add`` already in the damping block.
    root : (n, mu) root bending moment per unit q (N m / m), each mode in its own plane.
    station_phi, station_slope : (n, 3, mu) mode vectors and their x-derivatives at the
        sensor station.
    tip : (n, 3, mu) mode vectors at the nose.
    station_m : the sensor station (m from O).
    """

    times: FloatArray
    flat: FloatArray
    root: FloatArray
    station_phi: FloatArray
    station_slope: FloatArray
    tip: FloatArray
    station_m: float

    @property
    def n(self) -> int:
        """Number of rows."""
        return int(self.times.size)


def _station_shapes(src: ModalSource, t: float, x: float) -> tuple[FloatArray, FloatArray]:
    """(phi (3, mu), dphi/dx (3, mu)) at station ``x`` for the modes in use at time t."""
    v = src.vehicle
    n = v.modes.n_modes
    if src.body is None:  # closed-form cantilever shapes (fixed under uniform loss)
        cm = cantilever_modes(n, v.beam.length_m)
        w, dw = cm.phi(np.array([x]))[0], cm.phi(np.array([x]), deriv=1)[0]
        w2 = np.concatenate([_lateral(w[None, :], 0)[0], _lateral(w[None, :], 1)[0]], axis=1)
        d2 = np.concatenate([_lateral(dw[None, :], 0)[0], _lateral(dw[None, :], 1)[0]], axis=1)
        return w2, d2
    modes = src.modes_at(t)
    mesh = src.body.mesh
    out = []
    for deriv in (0, 1):
        out.append(
            np.concatenate(
                [
                    _lateral(fb.hermite_at(mesh, modes[pl], x, deriv=deriv)[None, :], pl)[0]
                    for pl in (0, 1)
                ],
                axis=1,
            )
        )
    return out[0], out[1]


def modal_table(
    src: ModalSource, n: int = 33, *, station_m: float = 0.0, damping_add: float = 0.0
) -> ModalTable:
    """Sample ``src`` at ``n`` times over the burn (see the module docstring).

    ``damping_add``: a damping ratio added to every mode, as ``2 zeta sqrt(K_ii E_ii)`` on the
    diagonal of the damping block (the env's ``structural_damping``).
    """
    if n < 2:
        raise ValueError(f"n: the table needs at least 2 rows, got {n}")
    v = src.vehicle
    L = v.beam.length_m
    if not 0.0 <= station_m <= L:
        raise ValueError(f"station_m: must lie in [0, {L}] m, got {station_m}")
    mu = v.n_modes_total
    times = np.linspace(0.0, v.propulsion.burn_time_s, n)
    o = lx.modal_offsets(mu)
    flat = np.empty((n, lx.modal_size(mu)))
    root = np.empty((n, mu))
    sphi = np.empty((n, 3, mu))
    sslope = np.empty((n, 3, mu))
    tip = np.empty((n, 3, mu))
    for k, t in enumerate(times):
        d = src.data(float(t))
        row = src.flat(float(t)).copy()
        if damping_add and mu:
            K = row[o.k : o.k + mu * mu].reshape(mu, mu)
            E = row[o.e : o.e + mu * mu].reshape(mu, mu)
            Cd = row[o.c : o.c + mu * mu].reshape(mu, mu)
            Cd[np.diag_indices(mu)] += (
                2.0 * damping_add * np.sqrt(np.maximum(np.diag(K) * np.diag(E), 0.0))
            )
        flat[k] = row
        root[k] = d.root_moment
        tip[k] = d.phi_tip
        sphi[k], sslope[k] = _station_shapes(src, float(t), station_m)
    for a in (times, flat, root, sphi, sslope, tip):
        a.setflags(write=False)
    return ModalTable(times, flat, root, sphi, sslope, tip, float(station_m))


@njit
def table_coordinate(t: float, t_burn: float, flow_factor: float, n: int) -> tuple[int, float]:
    """(row j, fraction f) of time ``t`` for a rocket of mass-flow factor ``flow_factor``:
    the value is ``(1 - f) row_j + f row_{j+1}`` (f > 1 past the end: extrapolation)."""
    s = min(max(t, 0.0), t_burn) * flow_factor / t_burn * (n - 1) if t_burn > 0.0 else 0.0
    j = min(int(math.floor(s)), n - 2)
    return j, s - j


@njit
def table_row(tab: np.ndarray, j: int, f: float, out: np.ndarray) -> None:
    """``out = (1 - f) tab[j] + f tab[j + 1]`` over the last axis of a 2-D table."""
    a, b = tab[j], tab[j + 1]
    for k in range(out.shape[0]):
        out[k] = a[k] + f * (b[k] - a[k])

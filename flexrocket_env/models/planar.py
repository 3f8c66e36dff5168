"""The planar model: body 1 pitching in the X-Y plane, mu bending modes, one gimbal axis."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import load_vehicle
from ..dynamics import layout as ix
from ..dynamics.frequencies import free_flight_hz
from ..dynamics.kernel import rhs
from ..dynamics.params import ConfigError, ModelOptions, Vehicle
from ..dynamics.section_loads import station_moments, station_table
from ..records import PARAMS, STATE
from .base import Model

__all__ = ["PlanarModel", "PLANAR"]


class PlanarModel(Model):
    """The planar order-n model (:mod:`flexrocket_env.dynamics.kernel`, Eqs. 35-53, A1-A6)."""

    name = "planar"
    n_gimbal_axes = 1
    state = STATE
    params = PARAMS

    def load_vehicle(self, name_or_path: str) -> Vehicle:
        return load_vehicle(name_or_path, kind="planar")

    def n_modes(self, vehicle: Vehicle) -> int:
        return vehicle.body.n_modes

    def pack(self, vehicle: Vehicle, options: ModelOptions, **kwargs: Any) -> NDArray:
        return ix.pack(vehicle, options, **kwargs)

    def initial_state(self, mu: int) -> NDArray[np.float64]:
        return ix.initial_state(mu)

    def state_names(self, mu: int) -> tuple[str, ...]:
        return ix.state_names(mu)

    def free_flight_hz_max(self, vehicle: Vehicle, options: ModelOptions, p: NDArray) -> float:
        f = free_flight_hz(p, float(p[ix.TBURN]))
        return float(f.max()) if f.size else 0.0

    def load_stations(
        self, vehicle: Vehicle, basis: Any, n_stations: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if vehicle.structure is None:
            raise ConfigError(
                f"structure.allowable_moment_Nm: vehicle {vehicle.name!r} has no load envelope "
                "(a 'structure' section); the v1 envs need one (see configs/vehicles/"
                "paper_high_flex.yaml)"
            )
        L = vehicle.body.length_m
        x = np.linspace(0.0, L, int(n_stations))
        tab = station_table(basis if vehicle.body.n_modes else None, L, x)
        return tab, np.asarray(vehicle.structure.allowable(x / L), dtype=np.float64)

    def loads(
        self,
        t: float,
        y: NDArray[np.float64],
        p: NDArray[np.float64],
        u: NDArray[np.float64],
        wind: NDArray[np.float64],
        stations: NDArray[np.float64],
        *,
        mode: int,
        modal: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        w = float(np.ravel(wind)[0])
        dy = self.rhs(t, y, p, u, wind, mode=mode)
        out = np.empty(stations.shape[0])
        station_moments(t, np.asarray(y, dtype=np.float64), dy, p, w, stations, math.nan, out)
        return out

    def sensors(
        self,
        t: float,
        y: NDArray[np.float64],
        p: NDArray[np.float64],
        u: NDArray[np.float64],
        wind: NDArray[np.float64],
        station_m: float,
        basis: Any,
        *,
        mode: int,
        deformed_axis: bool = True,
    ) -> dict[str, float]:
        y = np.asarray(y, dtype=np.float64)
        mu = int(p[ix.MU])
        dy = self.rhs(t, y, p, u, wind, mode=mode)
        q0, qd0 = ix.NQ0, ix.NQ0 + mu
        phi = basis.phi(station_m) if mu else np.zeros(0)
        slp = basis.phi(station_m, deriv=1) if mu else np.zeros(0)
        q, qd, qdd = y[q0:qd0], y[qd0 : qd0 + mu], dy[qd0 : qd0 + mu]
        d, dd, ddd = float(phi @ q), float(phi @ qd), float(phi @ qdd)
        sl, sld = float(slp @ q), float(slp @ qd)
        w, th1, g = y[ix.W], y[ix.TH1], float(p[ix.G])
        # Eq. (10) at the station, minus gravity: specific force in frame 1
        ax = dy[ix.U1] - w * y[ix.U2] - dy[ix.W] * d - w * w * station_m - 2.0 * w * dd
        ay = dy[ix.U2] + w * y[ix.U1] + dy[ix.W] * station_m - w * w * d + ddd
        fx, fy = ax + g * math.sin(th1), ay + g * math.cos(th1)
        c, s = (math.cos(sl), math.sin(sl)) if deformed_axis else (1.0, 0.0)
        return {
            "attitude_rad": th1 + sl,
            "rate_radps": w + sld,
            "lateral_specific_force_mps2": c * fy - s * fx,
            "axial_specific_force_mps2": c * fx + s * fy,
        }

    def rhs(
        self,
        t: float,
        y: NDArray[np.float64],
        p: NDArray[np.float64],
        u: NDArray[np.float64],
        wind: NDArray[np.float64],
        *,
        mode: int,
        modal: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        dy = np.empty_like(np.asarray(y, dtype=np.float64))
        rhs(t, y, p, mode, float(np.ravel(u)[0]), float(np.ravel(wind)[0]), dy)
        return dy


#: the planar model
PLANAR = PlanarModel()

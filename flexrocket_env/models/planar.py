"""The planar model: body 1 pitching in the X-Y plane, mu bending modes, one gimbal axis."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import load_vehicle
from ..dynamics import layout as ix
from ..dynamics.frequencies import free_flight_hz
from ..dynamics.kernel import rhs
from ..dynamics.params import ModelOptions, Vehicle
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

"""The spatial model: six rigid-body speeds, bending in both lateral planes, two gimbal axes."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import load_vehicle3d
from ..dynamics import layout3d as lx
from ..dynamics.frequencies3d import frequencies3d
from ..dynamics.kernel3d import rhs3d
from ..dynamics.params import ModelOptions
from ..dynamics.params3d import Vehicle3D
from ..records import PARAMS_3D, STATE_3D
from .base import Model

__all__ = ["SpatialModel", "SPATIAL"]


class SpatialModel(Model):
    """The general order-n model (:mod:`flexrocket_env.dynamics.kernel3d`)."""

    name = "spatial"
    n_gimbal_axes = 2
    state = STATE_3D
    params = PARAMS_3D

    def load_vehicle(self, name_or_path: str) -> Vehicle3D:
        return load_vehicle3d(name_or_path)

    def n_modes(self, vehicle: Vehicle3D) -> int:
        return vehicle.n_modes_total

    def pack(self, vehicle: Vehicle3D, options: ModelOptions, **kwargs: Any) -> NDArray:
        return lx.pack3d(vehicle, options)

    def initial_state(self, mu: int) -> NDArray[np.float64]:
        return lx.initial_state(mu)

    def state_names(self, mu: int) -> tuple[str, ...]:
        return lx.state_names(mu)

    def free_flight_hz_max(self, vehicle: Vehicle3D, options: ModelOptions, p: NDArray) -> float:
        ff = frequencies3d(vehicle, options, vehicle.propulsion.burn_time_s)["free_flight_hz"]
        return float(max(ff)) if ff else 0.0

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
        if modal is None:
            raise ValueError("modal: the spatial model needs the modal-data vector")
        dy = np.empty_like(np.asarray(y, dtype=np.float64))
        tq = np.empty(2)
        u2 = np.ascontiguousarray(u, dtype=np.float64)
        w3 = np.ascontiguousarray(wind, dtype=np.float64)
        rhs3d(t, y, p, modal, mode, u2, w3, dy, tq)
        return dy


#: the spatial model
SPATIAL = SpatialModel()

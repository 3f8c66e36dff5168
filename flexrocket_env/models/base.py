"""The :class:`Model` protocol: what the env, its core and the task need of a rocket model.

Two implementations answer the same questions: :data:`.planar.PLANAR` (the order-n planar
kernel, :mod:`flexrocket_env.dynamics.kernel`) and :data:`.spatial.SPATIAL` (the general
formulation, :mod:`flexrocket_env.dynamics.kernel3d`).  Nothing here imports an env.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..records import Record

__all__ = ["Model", "substeps_for", "STABLE_OMEGA_H"]

#: largest omega_max h of the automatic substep rule (RK4 is unstable beyond 2.8)
STABLE_OMEGA_H = 0.85


def substeps_for(free_flight_hz_max: float, dt: float) -> int:
    """The fewest RK4 steps (at least 2) per control interval ``dt`` with omega_max h <=
    :data:`STABLE_OMEGA_H`, omega_max = 2 pi ``free_flight_hz_max`` (RK4 itself is unstable
    beyond omega h = 2.8)."""
    w = 2.0 * math.pi * free_flight_hz_max
    return max(2, math.ceil(w * dt / STABLE_OMEGA_H - 1e-9))


@runtime_checkable
class Model(Protocol):
    """A flexible rocket model: its records, vehicle, packing, state and right-hand side."""

    #: short name ("planar", "spatial")
    name: str
    #: gimbal axes (actions of the env)
    n_gimbal_axes: int
    #: state and packed-parameter declarations (:mod:`flexrocket_env.records`)
    state: Record
    params: Record

    def load_vehicle(self, name_or_path: str) -> Any:
        """The vehicle (built-in name or YAML path) of this model."""
        ...

    def n_modes(self, vehicle: Any) -> int:
        """Number of modal coordinates mu of ``vehicle``."""
        ...

    def pack(self, vehicle: Any, options: Any, **kwargs: Any) -> NDArray[np.float64]:
        """The kernel's packed parameter vector."""
        ...

    def initial_state(self, mu: int) -> NDArray[np.float64]:
        """At rest on the ground, vertical, undeformed (physics notes, erratum 7)."""
        ...

    def state_names(self, mu: int) -> tuple[str, ...]:
        """Names of the state entries (SI suffixes)."""
        ...

    def free_flight_hz_max(self, vehicle: Any, options: Any, p: NDArray[np.float64]) -> float:
        """Highest free-flight frequency (Hz) at burnout: the input of the substep rule."""
        ...

    def substeps(self, vehicle: Any, options: Any, p: NDArray[np.float64], dt: float) -> int:
        """RK4 steps per control step ``dt`` (:func:`substeps_for`); shared by the models,
        which subclass this protocol."""
        return substeps_for(self.free_flight_hz_max(vehicle, options, p), dt)

    def load_stations(
        self, vehicle: Any, basis: Any, n_stations: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The station-load tables of ``vehicle``: (per-station integrals of the step kernel's
        force summation, allowable moments M_allow(x) in N m) at ``n_stations`` equally spaced
        stations from O to the nose; the vehicle's ``structure`` section gives M_allow."""
        ...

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
        """Bending moments (N m) at the stations of ``stations`` (the first table of
        :meth:`load_stations`) for one state, by force summation with the accelerations of
        the right-hand side (3-D: the resultant of the two planes)."""
        ...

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
        """Noise-free IMU readings at ``station_m`` for one state: attitude and rate of the
        local section (rad, rad/s), the lateral specific force (m/s^2) along the deformed
        local axis (or y1 with ``deformed_axis=False``) and the axial one."""
        ...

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
        """State derivative dy/dt (one evaluation of the order-n kernel); ``u`` one input per
        gimbal axis (torque, N m, or nozzle acceleration, rad/s^2, by ``mode``), ``wind`` the
        model's wind (planar: (1,) horizontal; spatial: (3,) inertial), ``modal`` the
        spatial model's modal-data vector."""
        ...

"""The ascent task bound to each model: what the core, the env and the vector env need.

An :class:`AscentModel` pairs a :class:`flexrocket_env.models.Model` with the env's side of
it: the task (keywords, constants, episode draws), the records of the step kernels (episode
constants, info row, observations) and the JIT step kernels.  :class:`.core.AscentCore`,
:class:`.flex_rocket_v0.FlexRocketEnv` and :class:`.vector.FlexRocketVectorEnv` are written
against it; :data:`PLANAR_ASCENT` and :data:`SPATIAL_ASCENT` are the two instances.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..dynamics.basis import planar_basis
from ..dynamics.modal3d import modal_source
from ..dynamics.modal_table3d import ModalTable, modal_table
from ..dynamics.section_loads import N_STATIONS, station_columns
from ..dynamics.section_loads3d import LoadTables3D, empty_load_tables3d
from ..models import PLANAR, SPATIAL, Model
from ..records import (
    EPISODE,
    EPISODE_3D,
    EPISODE_3D_V1,
    FULL_STATE,
    FULL_STATE_3D,
    INFO,
    INFO_3D,
    INFO_3D_V1,
    INFO_V1,
    SENSORS,
    SENSORS_3D,
    Record,
)
from . import _kernels as K
from . import _kernels3d as K3
from .task import make_task, make_task_v1, sample_episodes, task_constants
from .task3d import (
    make_task3d,
    make_task3d_v1,
    make_task3d_v2,
    sample_episodes3d,
    task_constants3d,
)

__all__ = [
    "AscentModel",
    "Prepared",
    "PLANAR_ASCENT",
    "PLANAR_ASCENT_V1",
    "SPATIAL_ASCENT",
    "SPATIAL_ASCENT_V1",
    "SPATIAL_ASCENT_V2",
    "TABLE_ROWS",
]

#: rows of the 3-D modal table over the burn (interpolation error: tests/test_env3d.py)
TABLE_ROWS = 33


@dataclass(frozen=True)
class Prepared:
    """One env's model data, built once from its task.

    ``extra``: the kernel arguments between the batch and the task constants (the 3-D modal
    tables); ``modes``: the planar mode basis (renderer, episode draws), else None.
    """

    vehicle: Any
    p0: NDArray[np.float64]
    mu: int
    C: NDArray[np.float64]
    extra: tuple = ()
    modes: Any = None
    table: ModalTable | None = None
    free_flight_hz_max: float = 0.0
    #: the model options the rockets fly (None: ``model_options(task.model)``)
    options: Any = None


@dataclass(frozen=True)
class AscentModel:
    """The ascent task on one model (see the module docstring)."""

    model: Model
    make_task: Callable[..., Any]
    prepare: Callable[[Any], Prepared]
    sample: Callable[..., tuple[NDArray, NDArray, NDArray]]
    episode: Record
    info: Record
    sensors: Record
    full_state: Record
    step_serial: Callable[..., None]
    step_parallel: Callable[..., None]
    observe_rows: Callable[..., None]
    render_modes: tuple[str, ...] = field(default=())
    #: batches of fewer rows than ``block_rows`` step with ``step_rows`` (a kernel without
    #: the batch-major block path, so a single env never compiles it: that path is most of
    #: the 3-D compile time); None: ``step_serial`` serves every serial batch
    step_rows: Callable[..., None] | None = None
    block_rows: int = 0

    @property
    def n_actions(self) -> int:
        """Actions of the env: one per gimbal axis."""
        return self.model.n_gimbal_axes

    def observation(self, observation_mode: str) -> Record:
        """The observation record of ``observation_mode``."""
        return self.full_state if observation_mode == "full_state" else self.sensors


# -- planar ----------------------------------------------------------------------------------
def _prepare_planar(task: Any) -> Prepared:
    vehicle = PLANAR.load_vehicle(task.vehicle)
    basis = planar_basis(vehicle.body)
    opts = task.model_options()  # v1: with the fidelity switches (alpha_point, axial_load_drag)
    p0 = PLANAR.pack(vehicle, opts, theta2_limit_rad=np.radians(task.theta2_limit_deg), basis=basis)
    mu = PLANAR.n_modes(vehicle)
    # v0: no station loads (an empty station table)
    st = K.Stations(np.zeros((0, station_columns(mu))), np.zeros(0))
    return Prepared(vehicle, p0, mu, task_constants(task, p0), (st,), basis, options=opts)


def _prepare_planar_v1(task: Any) -> Prepared:
    prep = _prepare_planar(task)
    stab, allow = PLANAR.load_stations(prep.vehicle, prep.modes, N_STATIONS)
    st = K.Stations(np.ascontiguousarray(stab), np.ascontiguousarray(allow))
    return replace(prep, extra=(st,))


def _sample_planar(
    rngs: Sequence[np.random.Generator], task: Any, prep: Prepared, overrides: Any
) -> tuple[NDArray, NDArray, NDArray]:
    return sample_episodes(rngs, task, prep.p0, prep.modes, overrides)


PLANAR_ASCENT = AscentModel(
    model=PLANAR,
    make_task=make_task,
    prepare=_prepare_planar,
    sample=_sample_planar,
    episode=EPISODE,
    info=INFO,
    sensors=SENSORS,
    full_state=FULL_STATE,
    step_serial=K.step_serial,
    step_parallel=K.step_parallel,
    observe_rows=K.observe_rows_st,
    render_modes=("rgb_array", "human"),
)

#: ``FlexRocket-v1``: the planar ascent with station loads and the v1 task (the v0 model with
#: the v1 task, the station tables prepared and the v1 info row)
PLANAR_ASCENT_V1 = replace(
    PLANAR_ASCENT, make_task=make_task_v1, prepare=_prepare_planar_v1, info=INFO_V1
)


# -- spatial ---------------------------------------------------------------------------------
@lru_cache(maxsize=16)
def _vehicle_data(
    vehicle: str, opts: Any, station: float, damping: float
) -> tuple[Any, NDArray[np.float64], ModalTable, float]:
    """(vehicle, packed parameters, modal table, highest free-flight frequency at burnout)
    for the model options ``opts`` (:class:`~flexrocket_env.dynamics.params.ModelOptions`)."""
    v = SPATIAL.load_vehicle(vehicle)
    p3 = SPATIAL.pack(v, opts)
    p3.setflags(write=False)
    src = modal_source(v, opts)
    tab = modal_table(src, TABLE_ROWS, station_m=station * v.beam.length_m, damping_add=damping)
    return v, p3, tab, SPATIAL.free_flight_hz_max(v, opts, p3)


def _prepare_spatial(task: Any) -> Prepared:
    opts = task.model_options()  # 3-D v1/v2: with the fidelity switches
    v, p3, t, ffmax = _vehicle_data(
        task.vehicle, opts, task.sensor_station, task.structural_damping
    )
    tabs = K3.Tables(
        np.ascontiguousarray(t.flat),
        np.ascontiguousarray(t.root),
        np.ascontiguousarray(t.station_phi.reshape(t.n, -1)),
        np.ascontiguousarray(t.station_slope.reshape(t.n, -1)),
        np.ascontiguousarray(t.tip.reshape(t.n, -1)),
    )
    C = task_constants3d(task, p3, ffmax, t.n)
    lt = _empty_loads(t.n)
    return Prepared(v, p3, SPATIAL.n_modes(v), C, (tabs, lt), None, t, ffmax, options=opts)


@lru_cache(maxsize=4)
def _empty_loads(nt: int) -> LoadTables3D:
    return empty_load_tables3d(nt)


@lru_cache(maxsize=16)
def _load_data(vehicle: str, opts: Any) -> LoadTables3D:
    """The v1 station-load and sensor-grid tables of a 3-D vehicle, at the modal table's rows."""
    v = SPATIAL.load_vehicle(vehicle)
    src = modal_source(v, opts)
    times = np.linspace(0.0, v.propulsion.burn_time_s, TABLE_ROWS)
    return SPATIAL.load_stations(v, src, N_STATIONS, times=times)[0]


def _prepare_spatial_v1(task: Any) -> Prepared:
    prep = _prepare_spatial(task)
    lt = _load_data(task.vehicle, prep.options)
    return replace(prep, extra=(prep.extra[0], lt))


def _sample_spatial(
    rngs: Sequence[np.random.Generator], task: Any, prep: Prepared, overrides: Any
) -> tuple[NDArray, NDArray, NDArray]:
    return sample_episodes3d(rngs, task, prep.p0, overrides)


SPATIAL_ASCENT = AscentModel(
    model=SPATIAL,
    make_task=make_task3d,
    prepare=_prepare_spatial,
    sample=_sample_spatial,
    episode=EPISODE_3D,
    info=INFO_3D,
    sensors=SENSORS_3D,
    full_state=FULL_STATE_3D,
    step_serial=K3.step3d_serial,
    step_parallel=K3.step3d_parallel,
    observe_rows=K3.observe_rows3,
    render_modes=("rgb_array", "human"),
    step_rows=K3.step3d_rows,
    block_rows=K3.BLOCK_ROWS,
)

#: ``FlexRocket3D-v1``: the spatial ascent with station loads, the stop lock, the dispersed
#: IMU station and the v1 task (the v0 model with the v1 task, tables, records)
SPATIAL_ASCENT_V1 = replace(
    SPATIAL_ASCENT,
    make_task=make_task3d_v1,
    prepare=_prepare_spatial_v1,
    episode=EPISODE_3D_V1,
    info=INFO_3D_V1,
)

#: ``FlexRocket3D-v2``: 3-D v1 with the fidelity terms on by default (the air data at the
#: deformed centre of pressure, the drag in the geometric stiffness' axial load)
SPATIAL_ASCENT_V2 = replace(SPATIAL_ASCENT_V1, make_task=make_task3d_v2)

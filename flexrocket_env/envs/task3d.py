"""Task parameters and episode draws of ``FlexRocket3D-v0``.

The task is :class:`~flexrocket_env.envs.task.AscentTask` (same keywords, ranges and meaning;
the default vehicle is ``paper_high_flex_3d``), flown in 3-D: the pitch program lies in the
X-Y plane with zero yaw, the gimbal limits (stops, rate, torque) hold on each of the two axes,
and the wind and gust blow horizontally from a random azimuth, so they load the rocket in
both lateral planes.

Dispersion levels (all draws from the env's generator at reset, in the order listed):

========== =====================================================================================
level      what is drawn
========== =====================================================================================
off        nothing: no wind, no gust, no sensor noise, nominal vehicle
nominal    wind profile: azimuth U(0, 360) deg, peak speed U(0.5, 1) x ``wind_speed_mps``, peak
           height U(8, 14) km, width 4 km; 1-cosine gust: azimuth U(0, 360) deg, amplitude
           U(0.5, 1) x ``gust_speed_mps``, start U(-3, 3) s around ``gust_time_s``, duration
           U(2, 4) s; sensor noise (gyro 1e-3 rad/s, attitude 1e-3 rad, accelerometer
           0.05 m/s^2, 1 sigma, on every axis)
dispersed  as nominal with 1.5 x the wind and gust, 2 x the sensor noise, and per rocket: EI x
           U(0.85, 1.15) (modal stiffness and root moment), modal damping ratio + U(0, 0.02)
           per mode, mass flow x U(0.98, 1.02), Isp x U(0.98, 1.02), normal-force
           coefficients (cy_alpha, cm_alpha) x U(0.85, 1.15), axial coefficients (cx0,
           cx_alpha) x U(0.9, 1.1)
========== =====================================================================================

Azimuth psi: the wind blows along (cos psi, 0, sin psi) in the inertial frame (X downrange,
Y up, Z = X x Y), so psi = 0 is the planar env's +X wind and psi = 90 deg a pure crosswind.
Unlike the planar env the sensor station of ``FlexRocket3D-v0`` is not dispersed (the table of
station shapes is built once per env).

``FlexRocket3D-v1`` (:class:`AscentTask3DV1`) draws what v0 draws and, at ``dispersed`` and
``severe``, one more number last: the sensor station + U(-0.03, 0.03) L (clipped to [0, L],
as the planar env; episode parameter ``sensor_station``).  Its ``severe`` level is the planar
v1 design wind (:mod:`.task`) blowing along the drawn azimuth: the same uniforms as the random
wind give the peak U(0.8, 1) x 30 m/s at U(7.5, 9.5) km, width 2 km, and a 9 m/s 1-cosine gust
along the wind's azimuth (start and duration as drawn), on the dispersed vehicle with the
dispersed sensor noise.

``FlexRocket3D-v2`` (:class:`AscentTask3DV2`) is the v1 task with the two load-fidelity
switches (``alpha_point``, ``axial_load_drag``, keywords of both) on by default; its draws are
v1's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import builtin_vehicles3d, is_3d_vehicle
from ..dynamics import layout as ix
from ..dynamics import layout3d as lx
from ..dynamics.params import ConfigError, ModelOptions, config_field, model_options
from ..records import EPISODE_3D, EPISODE_3D_V1, TASK_3D
from .task import (
    DISPERSION_LEVELS_V1,
    SEVERE_GUST_MPS,
    SEVERE_HEIGHT_M,
    SEVERE_PEAK_MPS,
    SEVERE_WIDTH_M,
    V1_REMOVED,
    WIND_NOISE_FIELDS,
    AscentTask,
    AscentTaskV1,
    apply_overrides,
    build_task,
    draw_propulsion_aero,
    draw_structure,
    draw_uniforms,
    episode_parameter_names,
    scale_propulsion_aero,
    set_sensor_noise,
    substeps_for,
    task_constants,
)

__all__ = [
    "AscentTask3D",
    "AscentTask3DV1",
    "AscentTask3DV2",
    "make_task3d",
    "make_task3d_v1",
    "make_task3d_v2",
    "EPISODE_PARAMETERS_3D_V1",
    "sample_episodes3d",
    "EPISODE_PARAMETERS_3D",
    "task_constants3d",
]


@dataclass(frozen=True)
class AscentTask3D(AscentTask):
    """All keyword arguments of ``FlexRocket3D-v0`` except ``render_mode`` (SI unless noted);
    the fields and ranges of :class:`~flexrocket_env.envs.task.AscentTask`."""

    vehicle: str = config_field(
        "paper_high_flex_3d", doc="built-in 3-D vehicle name or 3-D YAML path"
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if not is_3d_vehicle(self.vehicle):
            raise ConfigError(
                f"vehicle: {self.vehicle!r} is not a 3-D vehicle; FlexRocket3D-v0 needs a "
                f"built-in 3-D vehicle {builtin_vehicles3d()} or the path of a 3-D vehicle "
                "YAML (one with a beam: section); planar vehicles fly FlexRocket-v0"
            )


@dataclass(frozen=True)
class AscentTask3DV1(AscentTask3D, AscentTaskV1):
    """The keyword arguments of ``FlexRocket3D-v1``: those of ``FlexRocket3D-v0`` without
    ``bending_limit_Nm``, with the v1 fields of :class:`~flexrocket_env.envs.task.AscentTaskV1`
    (``bending_load_limit``, ``accelerometer_axis``, the ``severe`` level)."""

    # restated: the dataclass fields of AscentTask3D (v0 levels) come after AscentTaskV1's
    dispersion: str = config_field("nominal", choices=DISPERSION_LEVELS_V1)
    # the planar v1 fidelity switches, at the released 3-D v1 behaviour (FlexRocket3D-v2 turns
    # them on)
    alpha_point: str = config_field(
        "gimbal",
        choices=("gimbal", "center_of_pressure"),
        doc="air data of the aerodynamic force and q-alpha: at the gimbal point O (3-D v1) or "
        "at the deformed centre of pressure with the angular-velocity and elastic velocity "
        "in both lateral planes (3-D v2); model option alpha_point",
    )
    axial_load_drag: bool = config_field(
        False,
        doc="axial aerodynamic force in the geometric stiffness' axial load at the centre of "
        "pressure (3-D v2), or as 3-D v1 (FE beam: at the nose; closed-form modes: thrust "
        "only); model option axial_load_drag",
    )

    def model_options(self) -> ModelOptions:
        """The model options of the env: the named set ``model`` with the switches that
        differ from it (none at the 3-D v1 defaults: the very option set v1 was released
        with, name included)."""
        base = model_options(self.model)
        over = {
            k: getattr(self, k)
            for k in ("alpha_point", "axial_load_drag")
            if getattr(self, k) != getattr(base, k)
        }
        return model_options(base, **over) if over else base


@dataclass(frozen=True)
class AscentTask3DV2(AscentTask3DV1):
    """The keyword arguments of ``FlexRocket3D-v2``: those of ``FlexRocket3D-v1`` with both
    fidelity terms on by default (``alpha_point="center_of_pressure"``,
    ``axial_load_drag=True``)."""

    alpha_point: str = config_field(
        "center_of_pressure",
        choices=("center_of_pressure", "gimbal"),
        doc="air data of the aerodynamic force and q-alpha: at the deformed centre of pressure "
        "(3-D v2) or at the gimbal point O (3-D v1); model option alpha_point",
    )
    axial_load_drag: bool = config_field(
        True,
        doc="axial aerodynamic force in the geometric stiffness' axial load at the centre of "
        "pressure (3-D v2) or as 3-D v1; model option axial_load_drag",
    )


def make_task3d(**kwargs: Any) -> AscentTask3D:
    """Build an :class:`AscentTask3D`; an unknown keyword is an error naming the allowed ones."""
    return build_task(AscentTask3D, "FlexRocket3D-v0", kwargs)


def make_task3d_v1(**kwargs: Any) -> AscentTask3DV1:
    """Build an :class:`AscentTask3DV1` (``FlexRocket3D-v1``)."""
    return build_task(AscentTask3DV1, "FlexRocket3D-v1", kwargs, V1_REMOVED)


def make_task3d_v2(**kwargs: Any) -> AscentTask3DV2:
    """Build an :class:`AscentTask3DV2` (``FlexRocket3D-v2``)."""
    return build_task(AscentTask3DV2, "FlexRocket3D-v2", kwargs, V1_REMOVED)


def is_v1(task: AscentTask) -> bool:
    """True for a ``FlexRocket3D-v1`` task."""
    return isinstance(task, AscentTaskV1)


def task_constants3d(
    task: AscentTask3D, p3: NDArray[np.float64], free_flight_hz_max: float, n_table: int
) -> NDArray[np.float64]:
    """The planar task constants (:func:`.task.task_constants`, same indices) then the 3-D
    ones of :mod:`._kernels3d`; ``substeps=0``: :func:`.task.substeps_for` the highest
    free-flight frequency at burnout (``free_flight_hz_max``)."""
    nsub = task.substeps or substeps_for(free_flight_hz_max, task.dt)
    c2 = task_constants(replace(task, substeps=nsub), p3)
    c = TASK_3D.pack(
        table_rows=n_table,
        sensor_station_m=task.sensor_station * p3[ix.L],
        gimbal_stop_lock=1.0 if is_v1(task) else 0.0,
    )
    c[: c2.size] = c2
    return c


#: Episode parameters of ``reset(options={"dispersion": {name: value}})`` (as
#: :data:`.task.EPISODE_PARAMETERS`): name -> (lo, hi, unit, meaning)
EPISODE_PARAMETERS_3D: dict[str, tuple[float | None, float | None, str, str]] = {
    "wind_peak_mps": (-200.0, 200.0, "m/s", "signed peak of the wind profile (along psi)"),
    "wind_azimuth_rad": (-10.0, 10.0, "rad", "wind direction psi: (cos psi, 0, sin psi)"),
    "wind_peak_height_m": (0.0, 1.0e5, "m", "height of the wind peak"),
    "wind_width_m": (0.0, 1.0e5, "m", "1-sigma width of the Gaussian profile (0: no wind)"),
    "gust_amplitude_mps": (-100.0, 100.0, "m/s", "signed amplitude of the 1-cosine gust"),
    "gust_azimuth_rad": (-10.0, 10.0, "rad", "gust direction psi"),
    "gust_start_s": (0.0, 1.0e3, "s", "start time of the gust"),
    "gust_duration_s": (0.0, 100.0, "s", "duration of the gust (0: no gust)"),
    "gyro_noise_radps": (0.0, 1.0, "rad/s", "1-sigma rate-gyro noise (each axis)"),
    "attitude_noise_rad": (0.0, 1.0, "rad", "1-sigma attitude noise (each axis)"),
    "accel_noise_mps2": (0.0, 100.0, "m/s^2", "1-sigma accelerometer noise (each axis)"),
    "stiffness_factor": (0.0, 10.0, "-", "EI factor (modal stiffness, root moment), > 0"),
    "mass_flow_factor": (0.0, 2.0, "-", "mass-flow factor, > 0"),
    "isp_factor": (0.0, 2.0, "-", "specific-impulse factor, > 0"),
    "normal_force_factor": (0.0, 10.0, "-", "factor on cy_alpha and cm_alpha"),
    "axial_force_factor": (0.0, 10.0, "-", "factor on cx0 and cx_alpha"),
}


#: ``FlexRocket3D-v1``: the v0 parameters and the IMU station
EPISODE_PARAMETERS_3D_V1 = {
    **EPISODE_PARAMETERS_3D,
    "sensor_station": (0.0, 1.0, "-", "IMU station x_s / L"),
}


def n_uniforms3d(task: AscentTask, mu: int) -> int:
    """How many U(0, 1) numbers one episode draws (after its noise seed)."""
    if task.dispersion == "off":
        return 0
    if task.dispersion in ("dispersed", "severe"):
        return 7 + 5 + mu + (1 if is_v1(task) else 0)
    return 7


def sample_episodes3d(
    rngs: Sequence[np.random.Generator],
    task: AscentTask3D,
    p3: NDArray[np.float64],
    overrides: Sequence[dict[str, float] | None] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint64]]:
    """Draw the episodes of ``len(rngs)`` rockets, one generator each (the rule of
    :func:`.task.sample_episodes`: noise seed, then :func:`n_uniforms3d` uniforms in one
    call; overrides replace drawn values).  Returns (P rows, D rows (R, ND3 + mu), seeds)."""
    R = len(rngs)
    mu = int(p3[lx.MU3])
    v1 = is_v1(task)
    table = EPISODE_PARAMETERS_3D_V1 if v1 else EPISODE_PARAMETERS_3D
    nu = n_uniforms3d(task, mu)
    seeds, U = draw_uniforms(rngs, nu)
    E = {k: np.zeros(R) for k in episode_parameter_names(mu, table)}
    if v1:
        E["sensor_station"][:] = task.sensor_station
    for k in (
        "stiffness_factor",
        "mass_flow_factor",
        "isp_factor",
        "normal_force_factor",
        "axial_force_factor",
    ):
        E[k][:] = 1.0
    if nu:
        gain = 1.5 if task.dispersion == "dispersed" else 1.0
        E["wind_azimuth_rad"] = 2.0 * math.pi * U[:, 0]
        E["wind_peak_mps"] = gain * task.wind_speed_mps * (0.5 + 0.5 * U[:, 1])
        E["wind_peak_height_m"] = 8.0e3 + 6.0e3 * U[:, 2]
        E["wind_width_m"][:] = 4.0e3
        E["gust_azimuth_rad"] = 2.0 * math.pi * U[:, 3]
        E["gust_amplitude_mps"] = gain * task.gust_speed_mps * (0.5 + 0.5 * U[:, 4])
        E["gust_start_s"] = task.gust_time_s - 3.0 + 6.0 * U[:, 5]
        E["gust_duration_s"] = 2.0 + 2.0 * U[:, 6]
        if task.dispersion == "severe":
            _severe_wind3d(E, U[:, :7])
        set_sensor_noise(E, task)
    if task.dispersion in ("dispersed", "severe"):
        u = U[:, 7:]
        draw_structure(E, u[:, : 1 + mu], mu)
        draw_propulsion_aero(E, u[:, 1 + mu : 5 + mu])
        if v1:
            E["sensor_station"] = np.clip(task.sensor_station - 0.03 + 0.06 * u[:, 5 + mu], 0, 1)
    apply_overrides(E, overrides, mu, R, table)
    P = np.tile(p3, (R, 1))
    scale_propulsion_aero(P, E)
    rec = EPISODE_3D_V1 if v1 else EPISODE_3D
    D = np.zeros((R, rec.size(mu)))
    dv = rec.view(D, mu)
    if v1:
        dv.sensor_station_m = E["sensor_station"] * p3[ix.L]
    for k in WIND_NOISE_FIELDS + ("wind_azimuth_rad", "gust_azimuth_rad"):
        dv[k] = E[k]
    dv.flow_factor = E["mass_flow_factor"]
    dv.ei_factor = E["stiffness_factor"]
    if mu:
        dv.modal_damping_add = np.stack(
            [E[f"modal_damping_add_{i + 1}"] for i in range(mu)], axis=1
        )
    return P, D, seeds


def _severe_wind3d(E: dict[str, NDArray[np.float64]], u: NDArray[np.float64]) -> None:
    """The ``severe`` design wind (:func:`.task.severe_wind`) along the drawn azimuth, from the
    level's first 7 uniforms ``u`` (R, 7); the gust blows with the wind."""
    E["wind_peak_mps"] = SEVERE_PEAK_MPS * (0.8 + 0.2 * u[:, 1])
    lo, hi = SEVERE_HEIGHT_M
    E["wind_peak_height_m"] = lo + (hi - lo) * u[:, 2]
    E["wind_width_m"][:] = SEVERE_WIDTH_M
    E["gust_azimuth_rad"] = E["wind_azimuth_rad"].copy()
    E["gust_amplitude_mps"][:] = SEVERE_GUST_MPS

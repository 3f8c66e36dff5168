"""Task parameters of ``FlexRocket-v0`` (limits, pitch program, reward, disturbances).

One frozen dataclass, :class:`AscentTask`, is the single source of the defaults; every field
carries its allowed range, and every env keyword argument is a field of it, so a bad keyword
raises :class:`~flexrocket_env.dynamics.params.ConfigError` (a ``ValueError``) naming the
keyword and the allowed range (an unknown keyword:
:class:`~flexrocket_env.dynamics.params.UnknownKeywordError`, also a ``TypeError``).

Dispersion levels (all draws from the env's generator at reset, in the order listed):

========== =====================================================================================
level      what is drawn
========== =====================================================================================
off        nothing: no wind, no gust, no sensor noise, nominal vehicle
nominal    wind profile: peak speed U(0.5, 1) x ``wind_speed_mps`` with random sign, peak height
           U(8, 14) km, width 4 km; 1-cosine gust of U(0.5, 1) x ``gust_speed_mps`` (random
           sign), start U(-3, 3) s around ``gust_time_s`` (near max-q), duration U(2, 4) s;
           sensor noise (gyro 1e-3 rad/s, attitude 1e-3 rad, accelerometer 0.05 m/s^2, 1 sigma)
dispersed  as nominal with 1.5 x the wind and gust, 2 x the sensor noise, and per rocket:
           EI x U(0.85, 1.15) (modal stiffness), modal damping ratio + U(0, 0.02), mass flow
           x U(0.98, 1.02), Isp x U(0.98, 1.02), normal-force coefficients (cy_alpha,
           cm_alpha) x U(0.85, 1.15), axial coefficients (cx0, cx_alpha) x U(0.9, 1.1), sensor
           station + U(-0.03, 0.03) L
severe     ``FlexRocket-v1`` only: as dispersed (the same draws, so a seed gives the same vehicle
           and noise), with a design wind instead of the random one: a jet-stream-like peak of
           U(0.8, 1) x 30 m/s (random sign) at U(7.5, 9.5) km, around the nominal max-q
           altitude (8.6 km at 33.9 s for paper_high_flex), width 2 km (built-up shear up to
           0.009 1/s), and a 9 m/s 1-cosine discrete gust blowing with the peak, start
           U(-3, 3) s around ``gust_time_s``, duration U(2, 4) s.  After the MSFC synthetic
           design profiles (NASA-HDBK-1001, 2000, sec. 2.3; NASA TM-4511, 1993: a 95th
           percentile scalar wind envelope peaking at 10-14 km for Kennedy, built-up shears
           and a 9 m/s embedded discrete gust), with the peak scaled to 30 m/s and moved to this
           small vehicle's max-q altitude (an assumption: the vehicle is not a launcher sized
           for the Kennedy envelope)
========== =====================================================================================

Sources of the ``severe`` numbers, as far as they could be checked (readable excerpts only; the
handbooks' tables themselves were not available to read): NASA-HDBK-1001 (11 Aug 2000) has a
"Design Wind Profiles for Aerospace Vehicles" part in its wind chapter, and NASA/TM-2008-215633
(Terrestrial Environment (Climatic) Criteria Guidelines) supersedes it and TM-4511; NASA's
compendium of wind statistics and models (Smith and Adelfang, NTRS 19990008476) describes the
scalar (Saturn) and vector (Shuttle) design wind models used for structural wind loads; and
Fichtl (J. Spacecraft Rockets 9, 1972) gives shears growing as (height interval)^0.7.  NOT
confirmed from a readable source: the 95th-percentile envelope peak at 10-14 km for Kennedy,
the 9 m/s discrete gust, the built-up shear values; the 30 m/s peak, its 7.5-9.5 km height
and the 2 km width are this package's assumptions for its small vehicle (above), not values
taken from a handbook.

Explicit episode parameters (additive; a Monte Carlo campaign's per-run draws):
``reset(options={"dispersion": {name: value}})`` replaces, for that episode, the values drawn
at the level by the given ones (:data:`EPISODE_PARAMETERS`, checked against their ranges); the
draws are still made, so the generator and the noise seed advance exactly as without it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..dynamics import layout as ix
from ..dynamics.basis import ModeBasis
from ..dynamics.params import (
    ConfigError,
    ModelOptions,
    UnknownKeywordError,
    check_fields,
    config_field,
    model_options,
)
from ..models.base import substeps_for
from ..models.planar import PLANAR
from ..records import EPISODE, REWARDS, TASK

__all__ = [
    "AscentTask",
    "AscentTaskV1",
    "make_task",
    "make_task_v1",
    "sample_episodes",
    "DISPERSION_LEVELS",
    "EPISODE_PARAMETERS",
    "check_episode_overrides",
    "episode_parameter_names",
    "substeps_for",
    "ENV_KEYWORDS",
]

#: keywords of the env classes that are not task fields (the vector envs add ``num_envs``,
#: ``max_episode_steps`` and ``autoreset_mode``)
ENV_KEYWORDS = ("render_mode", "numeric_info")

DISPERSION_LEVELS = ("off", "nominal", "dispersed")
#: the v1 envs add the ``severe`` design-wind level
DISPERSION_LEVELS_V1 = (*DISPERSION_LEVELS, "severe")


@dataclass(frozen=True)
class AscentTask:
    """All keyword arguments of ``FlexRocket-v0`` except ``render_mode`` (SI unless noted)."""

    vehicle: str = config_field("paper_high_flex", doc="built-in vehicle name or vehicle YAML path")
    model: str = config_field("physical", choices=("physical", "paper"), doc="model option set")
    action_mode: str = config_field("torque", choices=("torque", "angle"))
    observation_mode: str = config_field("sensors", choices=("sensors", "full_state"))
    dispersion: str = config_field("nominal", choices=DISPERSION_LEVELS)
    control_hz: float = config_field(50.0, lo=1.0, hi=1000.0, unit="Hz")
    substeps: int = config_field(
        0,
        lo=0,
        hi=1000,
        doc="RK4 steps per control step; 0 (default): the fewest (at least 2) with "
        "omega_max h <= 0.85 for the vehicle's highest free-flight mode at burnout",
    )
    structural_damping: float = config_field(
        0.01,
        lo=0.0,
        hi=0.5,
        doc="damping ratio added to every bending mode (the paper's vehicles have none)",
    )
    sensor_station: float = config_field(0.5, lo=0.0, hi=1.0, doc="IMU station x_s / L")
    theta2_limit_deg: float = config_field(6.0, lo=0.0, lo_open=True, hi=30.0, unit="deg")
    rate_limit_degps: float = config_field(20.0, lo=0.0, lo_open=True, hi=500.0, unit="deg/s")
    torque_limit_Nm: float = config_field(2.0e4, lo=0.0, lo_open=True, hi=1.0e7, unit="N m")
    servo_bandwidth_radps: float = config_field(
        20.0,
        lo=0.0,
        lo_open=True,
        hi=500.0,
        unit="rad/s",
        doc="angle mode: servo natural frequency",
    )
    qalpha_limit_Pa_rad: float = config_field(6000.0, lo=0.0, lo_open=True, unit="Pa rad")
    bending_limit_Nm: float = config_field(1.5e5, lo=0.0, lo_open=True, unit="N m")
    attitude_error_limit_deg: float = config_field(15.0, lo=0.0, lo_open=True, hi=180.0, unit="deg")
    pitch_vertical_s: float = config_field(5.0, lo=0.0, unit="s", doc="end of the vertical rise")
    pitch_kick_end_s: float = config_field(15.0, lo=0.0, unit="s", doc="end of the pitch-over")
    pitch_kick_deg: float = config_field(3.0, lo=0.0, hi=45.0, unit="deg")
    pitch_final_deg: float = config_field(70.0, lo=0.0, hi=90.0, unit="deg", doc="pitch at burnout")
    pitch_shape: float = config_field(
        1.0, lo=0.1, hi=10.0, doc="exponent of the turn after the kick"
    )
    wind_speed_mps: float = config_field(20.0, lo=0.0, hi=200.0, unit="m/s")
    gust_speed_mps: float = config_field(10.0, lo=0.0, hi=100.0, unit="m/s")
    gust_time_s: float = config_field(33.0, lo=0.0, unit="s", doc="centre of the gust start window")
    w_tracking: float = config_field(1.0, lo=0.0)
    tracking_scale_deg: float = config_field(2.0, lo=0.0, lo_open=True, unit="deg")
    w_load: float = config_field(0.5, lo=0.0)
    w_bending: float = config_field(0.5, lo=0.0)
    w_effort: float = config_field(0.05, lo=0.0)
    w_success: float = config_field(100.0, lo=0.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type == "float" and isinstance(v, int) and not isinstance(v, bool):
                object.__setattr__(self, f.name, float(v))
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, (int, np.integer)):
            raise ConfigError(
                f"substeps: must be a whole number in [0, 1000], got {self.substeps!r}"
            )
        object.__setattr__(self, "substeps", int(self.substeps))
        if not isinstance(self.vehicle, str):
            raise ConfigError(
                f"vehicle: must be a built-in name or a YAML path, got {self.vehicle!r}"
            )
        check_fields(self, "")
        if self.pitch_kick_end_s < self.pitch_vertical_s:
            raise ConfigError(
                f"pitch_kick_end_s: {self.pitch_kick_end_s!r} s must be >= "
                f"pitch_vertical_s={self.pitch_vertical_s!r} s"
            )

    @property
    def dt(self) -> float:
        """Control interval (s)."""
        return 1.0 / self.control_hz

    def model_options(self) -> ModelOptions:
        """The model options of the env (the named set ``model``)."""
        return model_options(self.model)


@dataclass(frozen=True)
class AscentTaskV1(AscentTask):
    """The keyword arguments of ``FlexRocket-v1``: those of v0 without ``bending_limit_Nm``
    (the v1 bending limit is the vehicle's load envelope), plus the v1 fields below."""

    dispersion: str = config_field("nominal", choices=DISPERSION_LEVELS_V1)
    bending_load_limit: float = config_field(
        1.0,
        lo=0.0,
        lo_open=True,
        hi=10.0,
        doc="end the episode when bending_load_frac (max |M(x)| / M_allow(x)) exceeds this",
    )
    accelerometer_axis: str = config_field(
        "deformed",
        choices=("deformed", "undeformed"),
        doc="lateral accelerometer along the deformed local body axis at its station (v1) "
        "or along the undeformed axis y1 (v0)",
    )
    alpha_point: str = config_field(
        "center_of_pressure",
        choices=("center_of_pressure", "gimbal"),
        doc="air data of the aerodynamic force and q-alpha: at the deformed centre of pressure "
        "with the pitch-rate and elastic velocity (v1) or at the gimbal point O (v0); model "
        "option alpha_point",
    )
    axial_load_drag: bool = config_field(
        True,
        doc="drag in the axial load of the geometric stiffness (v1) or thrust only (v0); "
        "model option axial_load_drag",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        try:
            self.model_options()
        except ConfigError as e:  # name the env keyword, not the model option
            raise ConfigError(
                f"{str(e).removeprefix('model.')} (FlexRocket-v1 keywords alpha_point, "
                f"axial_load_drag with model={self.model!r}: pass alpha_point='gimbal', "
                "axial_load_drag=False for the paper model)"
            ) from None

    def model_options(self) -> ModelOptions:
        """The model options of the env: those of ``model`` with the v1 fidelity switches."""
        return model_options(
            self.model, alpha_point=self.alpha_point, axial_load_drag=self.axial_load_drag
        )


#: v0 keywords that v1 does not take
V1_REMOVED = ("bending_limit_Nm",)


def make_task(**kwargs: Any) -> AscentTask:
    """Build an :class:`AscentTask`; an unknown keyword is an error naming the allowed ones."""
    return build_task(AscentTask, "FlexRocket-v0", kwargs)


def make_task_v1(**kwargs: Any) -> AscentTaskV1:
    """Build an :class:`AscentTaskV1` (``FlexRocket-v1``)."""
    return build_task(AscentTaskV1, "FlexRocket-v1", kwargs, V1_REMOVED)


def build_task(
    cls: type[AscentTask], env_name: str, kwargs: dict[str, Any], removed: tuple[str, ...] = ()
) -> Any:
    """``cls(**kwargs)`` for the env ``env_name``; an unknown keyword (or one of ``removed``)
    is an error naming the allowed ones (:func:`make_task`, :func:`.task3d.make_task3d`)."""
    names = [f.name for f in fields(cls) if f.name not in removed]
    unknown = sorted(set(kwargs) - set(names))
    if unknown:
        # the parenthesis is Python's own wording, which wrappers probing keywords match
        raise UnknownKeywordError(
            f"{unknown[0]}: unknown keyword argument of {env_name} (got an unexpected keyword "
            f"argument {unknown[0]!r}); allowed: {names + list(ENV_KEYWORDS)}"
        )
    return cls(**kwargs)


def auto_substeps(p0: NDArray[np.float64], dt: float) -> int:
    """RK4 steps per control interval ``dt`` for the packed vehicle ``p0``.

    :func:`substeps_for` the highest free-flight bending frequency at burnout (where it is
    highest): 4 for ``paper_high_flex`` at 50 Hz (root-moment error 0.3 % against 64
    substeps), 23 for ``paper_low_flex``, 2 for the rigid rocket.
    """
    return PLANAR.substeps(None, None, p0, dt)


def task_constants(task: AscentTask, p0: NDArray[np.float64]) -> NDArray[np.float64]:
    """The packed task-constant vector ``C`` of :mod:`._kernels`."""
    tb = float(p0[ix.TBURN])
    if task.pitch_kick_end_s >= tb:
        raise ConfigError(
            f"pitch_kick_end_s: {task.pitch_kick_end_s!r} s must be before burnout at {tb:g} s"
        )
    nsub = task.substeps or auto_substeps(p0, task.dt)
    return TASK.pack(
        **v1_constants(task),
        dt_s=task.dt,
        substep_s=task.dt / nsub,
        substeps=nsub,
        angle_mode=1.0 if task.action_mode == "angle" else 0.0,
        torque_limit_Nm=task.torque_limit_Nm,
        theta2_limit_rad=math.radians(task.theta2_limit_deg),
        rate_limit_radps=math.radians(task.rate_limit_degps),
        servo_bandwidth_radps=task.servo_bandwidth_radps,
        # servo acceleration limit: half the torque limit over the nozzle inertia, the other
        # half is left for the hinge reaction (inertial coupling with the body)
        servo_accel_limit_radps2=0.5 * task.torque_limit_Nm / p0[ix.J2],
        pitch_vertical_s=task.pitch_vertical_s,
        pitch_kick_end_s=task.pitch_kick_end_s,
        pitch_kick_rad=math.radians(task.pitch_kick_deg),
        pitch_final_rad=math.radians(task.pitch_final_deg),
        pitch_shape=task.pitch_shape,
        burn_time_s=tb,
        qalpha_limit_Pa_rad=task.qalpha_limit_Pa_rad,
        bending_limit_Nm=task.bending_limit_Nm,
        attitude_error_limit_rad=math.radians(task.attitude_error_limit_deg),
        tracking_scale_rad=math.radians(task.tracking_scale_deg),
        full_state=1.0 if task.observation_mode == "full_state" else 0.0,
        clip=10.0,
        # the weight of every declared reward term is the task field it names
        **{f.weight: getattr(task, f.weight) for f in REWARDS.fields if f.weight},
    )


def v1_constants(task: AscentTask) -> dict[str, float]:
    """The v1 task constants (none for a v0 task: their zeros are v0's behaviour)."""
    if not isinstance(task, AscentTaskV1):
        return {}
    return {
        "station_loads": 1.0,
        "bending_load_limit": task.bending_load_limit,
        "accel_deformed_axis": 1.0 if task.accelerometer_axis == "deformed" else 0.0,
    }


def n_uniforms(task: AscentTask, mu: int) -> int:
    """How many U(0, 1) numbers one episode draws (after its noise seed)."""
    if task.dispersion == "off":
        return 0
    return 7 + (6 + mu if task.dispersion in ("dispersed", "severe") else 0)


#: Episode parameters that ``reset(options={"dispersion": {name: value}})`` sets for that
#: episode, overriding the values drawn at the env's dispersion level: name -> (lo, hi, unit,
#: meaning); a bound of None is open.  ``modal_damping_add_<i>`` (mode i = 1 .. mu) is added to
#: the vehicle's modal damping ratio plus ``structural_damping``; the ``*_factor`` entries
#: multiply the vehicle's nominal value (mass flow and Isp both scale the thrust).  Parameters
#: not given keep the level's values (at ``off``: no wind, a wind width and gust duration of 0
#: (give them with the peaks), no sensor noise, nominal vehicle).
EPISODE_PARAMETERS: dict[str, tuple[float | None, float | None, str, str]] = {
    "wind_peak_mps": (-200.0, 200.0, "m/s", "signed peak of the wind profile (+X)"),
    "wind_peak_height_m": (0.0, 1.0e5, "m", "height of the wind peak"),
    "wind_width_m": (0.0, 1.0e5, "m", "1-sigma width of the Gaussian profile (0: no wind)"),
    "gust_amplitude_mps": (-100.0, 100.0, "m/s", "signed amplitude of the 1-cosine gust"),
    "gust_start_s": (0.0, 1.0e3, "s", "start time of the gust"),
    "gust_duration_s": (0.0, 100.0, "s", "duration of the gust (0: no gust)"),
    "gyro_noise_radps": (0.0, 1.0, "rad/s", "1-sigma rate-gyro noise"),
    "attitude_noise_rad": (0.0, 1.0, "rad", "1-sigma attitude noise"),
    "accel_noise_mps2": (0.0, 100.0, "m/s^2", "1-sigma accelerometer noise"),
    "stiffness_factor": (0.0, 10.0, "-", "EI factor (every modal stiffness), > 0"),
    "mass_flow_factor": (0.0, 2.0, "-", "mass-flow factor, > 0"),
    "isp_factor": (0.0, 2.0, "-", "specific-impulse factor, > 0"),
    "normal_force_factor": (0.0, 10.0, "-", "factor on cy_alpha and cm_alpha"),
    "axial_force_factor": (0.0, 10.0, "-", "factor on cx0 and cx_alpha"),
    "sensor_station": (0.0, 1.0, "-", "IMU station x_s / L"),
}
_POSITIVE = ("stiffness_factor", "mass_flow_factor", "isp_factor")
_MODAL_DAMPING = "modal_damping_add_"


def episode_parameter_names(
    mu: int, table: dict[str, tuple[Any, ...]] | None = None
) -> tuple[str, ...]:
    """Names accepted by ``reset(options={"dispersion": ...})`` for a vehicle of ``mu`` modes
    (``table``: the env's parameter table, default :data:`EPISODE_PARAMETERS`)."""
    table = EPISODE_PARAMETERS if table is None else table
    return tuple(table) + tuple(f"{_MODAL_DAMPING}{i + 1}" for i in range(mu))


def parameter_range(
    name: str, table: dict[str, tuple[Any, ...]] | None = None
) -> tuple[float | None, float | None, bool]:
    """(lo, hi, lo_open) of an episode parameter (``modal_damping_add_<i>``: [0, 1])."""
    table = EPISODE_PARAMETERS if table is None else table
    if name.startswith(_MODAL_DAMPING) and name[len(_MODAL_DAMPING) :].isdigit():
        return 0.0, 1.0, False
    if name not in table:
        raise ConfigError(
            f"{name}: unknown episode parameter; allowed: {list(table)} and "
            f"{_MODAL_DAMPING}<i> for mode i = 1 .. n_modes"
        )
    lo, hi, _, _ = table[name]
    return lo, hi, name in _POSITIVE


def check_episode_overrides(
    overrides: Any, mu: int, table: dict[str, tuple[Any, ...]] | None = None
) -> dict[str, float]:
    """Validate one episode's ``{name: value}`` overrides; errors name the key and the range
    (``table``: the env's parameter table, default :data:`EPISODE_PARAMETERS`)."""
    if not isinstance(overrides, dict):
        raise ConfigError(
            f"options['dispersion']: must be a mapping of episode parameters, got "
            f"{type(overrides).__name__}"
        )
    names = episode_parameter_names(mu, table)
    out = {}
    for k, v in overrides.items():
        if k not in names:
            raise ConfigError(f"options['dispersion']: {k!r}: unknown; allowed: {list(names)}")
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ConfigError(f"options['dispersion']: {k}: must be a number, got {v!r}")
        lo, hi, lo_open = parameter_range(k, table)
        x = float(v)
        if not (
            math.isfinite(x)
            and (lo is None or x > lo or (x == lo and not lo_open))
            and (hi is None or x <= hi)
        ):
            br = "(" if lo_open else "["
            raise ConfigError(
                f"options['dispersion']: {k}: {x!r} is out of range, allowed {br}{lo}, {hi}]"
            )
        out[k] = x
    return out


def sample_episodes(
    rngs: Sequence[np.random.Generator],
    task: AscentTask,
    p0: NDArray[np.float64],
    modes: ModeBasis,
    overrides: Sequence[dict[str, float] | None] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint64]]:
    """Draw the episodes of ``len(rngs)`` rockets, one generator each.

    Each generator gives, in this order, the noise seed (one integer) and
    :func:`n_uniforms` U(0, 1) numbers in one call; they are mapped to the ranges of the module
    docstring here, for all rockets at once.  So a seed gives the same episode whatever the
    batch.  ``overrides`` (one mapping or None per rocket, keys of
    :func:`episode_parameter_names`) then replace drawn values (the draws are made anyway, so
    the generator advances the same).  Returns (P rows (R, np): packed vehicles, D rows (R,
    nd), noise seeds (R,)).
    """
    R = len(rngs)
    mu = int(p0[ix.MU])
    L = float(p0[ix.L])
    nu = n_uniforms(task, mu)
    seeds, U = draw_uniforms(rngs, nu)
    # the episode parameters of every rocket (EPISODE_PARAMETERS), as drawn at the level
    # (the rows of one array: one allocation and two fills instead of one per parameter;
    # reset is hot, R is often 1-2 rows in a vector env's autoreset)
    names, ones, station = _episode_rows(mu)
    rows = np.zeros((len(names), R))
    rows[ones] = 1.0
    rows[station] = task.sensor_station
    E = dict(zip(names, rows, strict=True))
    if nu:
        gain = 1.5 if task.dispersion == "dispersed" else 1.0
        sign = np.where(U[:, 0] < 0.5, 1.0, -1.0)
        E["wind_peak_mps"] = sign * gain * task.wind_speed_mps * (0.5 + 0.5 * U[:, 1])
        E["wind_peak_height_m"] = 8.0e3 + 6.0e3 * U[:, 2]
        E["wind_width_m"][:] = 4.0e3
        sign = np.where(U[:, 3] < 0.5, 1.0, -1.0)
        E["gust_amplitude_mps"] = sign * gain * task.gust_speed_mps * (0.5 + 0.5 * U[:, 4])
        E["gust_start_s"] = task.gust_time_s - 3.0 + 6.0 * U[:, 5]
        E["gust_duration_s"] = 2.0 + 2.0 * U[:, 6]
        if task.dispersion == "severe":
            severe_wind(E, U[:, :7])
        set_sensor_noise(E, task)
    if task.dispersion in ("dispersed", "severe"):
        u = U[:, 7:]
        if mu:
            draw_structure(E, u[:, : 1 + mu], mu)
        u = u[:, 1 + mu :]
        draw_propulsion_aero(E, u[:, :4])
        E["sensor_station"] = np.clip(E["sensor_station"] - 0.03 + 0.06 * u[:, 4], 0.0, 1.0)
    given = apply_overrides(E, overrides, mu, R)
    # factors of 1 and additions of 0 at the lower levels leave p0 exactly as it is
    P = np.empty((R, p0.shape[0]))
    P[:] = p0  # (np.tile's copy, without its reshapes)
    D = np.zeros((R, EPISODE.size(mu)))
    for k, j in _WIND_NOISE_COLUMNS:  # columns by name, generated once (reset is hot)
        D[:, j] = E[k]
    if mu:
        o = ix.offsets(mu)
        P[:, o["ZETA"]] += task.structural_damping
        P[:, o["K"]] *= E["stiffness_factor"][:, None]
        P[:, o["ZETA"]] += np.stack([E[f"{_MODAL_DAMPING}{i + 1}"] for i in range(mu)], axis=1)
    scale_propulsion_aero(P, E)
    xs = E["sensor_station"] * L
    D[:, EPISODE.at.sensor_station_m] = xs
    if mu:
        if task.dispersion in ("dispersed", "severe"):
            slope, phi = modes.phi(xs, deriv=1), modes.phi(xs)
        else:
            slope1, phi1 = _station_shapes(modes, float(task.sensor_station * L))
            slope, phi = np.empty((R, mu)), np.empty((R, mu))
            slope[:], phi[:] = slope1, phi1
            moved = np.array(["sensor_station" in g for g in given], dtype=bool)
            if moved.any():
                slope[moved], phi[moved] = modes.phi(xs[moved], deriv=1), modes.phi(xs[moved])
        D[:, EPISODE.slice("station_slope", mu)] = slope
        D[:, EPISODE.slice("station_phi", mu)] = phi
        # root bending moment per unit q: k_i EI(0) phi_i''(0) / k_i^basis (the basis' EI,
        # scaled with the drawn stiffness factor)
        D[:, EPISODE.slice("root_moment_per_q", mu)] = (
            P[:, o["K"]] * modes.root_moment_per_stiffness
        )
    return P, D, seeds


@lru_cache(maxsize=16)
def _episode_rows(mu: int) -> tuple[tuple[str, ...], list[int], int]:
    """(:func:`episode_parameter_names`, the rows of the factors that start at 1, the row of
    ``sensor_station``) of the planar table for ``mu`` modes (:func:`sample_episodes`)."""
    names = episode_parameter_names(mu)
    ones = ("stiffness_factor", "mass_flow_factor", "isp_factor", "normal_force_factor",
            "axial_force_factor")  # fmt: skip
    return names, [names.index(k) for k in ones], names.index("sensor_station")


#: episode constants drawn under the same name as their EPISODE field
WIND_NOISE_FIELDS = (
    "wind_peak_mps",
    "wind_peak_height_m",
    "wind_width_m",
    "gust_amplitude_mps",
    "gust_start_s",
    "gust_duration_s",
    "gyro_noise_radps",
    "attitude_noise_rad",
    "accel_noise_mps2",
)
#: (name, column of ``D``) of each of them
_WIND_NOISE_COLUMNS = tuple((k, EPISODE.index(k)) for k in WIND_NOISE_FIELDS)


@lru_cache(maxsize=32)
def _station_shapes(modes: ModeBasis, xs: float) -> tuple[NDArray, NDArray]:
    """(slopes, shapes) at station ``xs`` (the bases hash by identity)."""
    return modes.phi(xs, deriv=1), modes.phi(xs)


# -- pieces of the episode draws shared with the 3-D env (:mod:`.task3d`) -------------------
def draw_uniforms(
    rngs: Sequence[np.random.Generator], nu: int
) -> tuple[NDArray[np.uint64], NDArray[np.float64]]:
    """(noise seed per rocket, (R, nu) uniforms): one integer, then ``nu`` U(0, 1) in one call,
    from each rocket's own generator (so a seed gives the same episode whatever the batch)."""
    seeds = np.empty(len(rngs), dtype=np.uint64)
    U = np.empty((len(rngs), nu))
    for j, rng in enumerate(rngs):
        seeds[j] = rng.integers(0, 2**63 - 1, dtype=np.int64)
        if nu:
            U[j] = rng.random(nu)
    return seeds, U


#: the ``severe`` design wind (module docstring): peak (m/s), peak height range (m), width
#: (m), discrete gust (m/s)
SEVERE_PEAK_MPS, SEVERE_HEIGHT_M, SEVERE_WIDTH_M, SEVERE_GUST_MPS = 30.0, (7.5e3, 9.5e3), 2e3, 9.0


def severe_wind(E: dict[str, NDArray[np.float64]], u: NDArray[np.float64]) -> None:
    """The ``severe`` design wind from the level's first 7 uniforms ``u`` (R, 7): the same
    numbers as the random wind, mapped to the design profile (the gust blows with the peak;
    its start and duration are the random wind's)."""
    sign = np.where(u[:, 0] < 0.5, 1.0, -1.0)
    E["wind_peak_mps"] = sign * SEVERE_PEAK_MPS * (0.8 + 0.2 * u[:, 1])
    lo, hi = SEVERE_HEIGHT_M
    E["wind_peak_height_m"] = lo + (hi - lo) * u[:, 2]
    E["wind_width_m"][:] = SEVERE_WIDTH_M
    E["gust_amplitude_mps"] = sign * SEVERE_GUST_MPS


def set_sensor_noise(E: dict[str, NDArray[np.float64]], task: AscentTask) -> None:
    """Sensor noise of the level (1 sigma; doubled at ``dispersed`` and ``severe``)."""
    noise = 2.0 if task.dispersion in ("dispersed", "severe") else 1.0
    E["gyro_noise_radps"][:] = 1e-3 * noise
    E["attitude_noise_rad"][:] = 1e-3 * noise
    E["accel_noise_mps2"][:] = 0.05 * noise


def draw_structure(E: dict[str, NDArray[np.float64]], u: NDArray[np.float64], mu: int) -> None:
    """EI factor U(0.85, 1.15) and added damping ratios U(0, 0.02) from ``u`` (R, 1 + mu)."""
    E["stiffness_factor"] = 0.85 + 0.3 * u[:, 0]
    for i in range(mu):
        E[f"{_MODAL_DAMPING}{i + 1}"] = 0.02 * u[:, 1 + i]


def draw_propulsion_aero(E: dict[str, NDArray[np.float64]], u: NDArray[np.float64]) -> None:
    """Mass-flow and Isp factors U(0.98, 1.02), normal-force U(0.85, 1.15) and axial-force
    U(0.9, 1.1) factors from ``u`` (R, 4)."""
    E["mass_flow_factor"] = 0.98 + 0.04 * u[:, 0]
    E["isp_factor"] = 0.98 + 0.04 * u[:, 1]
    E["normal_force_factor"] = 0.85 + 0.3 * u[:, 2]
    E["axial_force_factor"] = 0.9 + 0.2 * u[:, 3]


def apply_overrides(
    E: dict[str, NDArray[np.float64]],
    overrides: Sequence[dict[str, float] | None] | None,
    mu: int,
    R: int,
    table: dict[str, tuple[Any, ...]] | None = None,
) -> list[set[str]]:
    """Replace drawn episode parameters by the given ones (validated against ``table``);
    returns, per rocket, the names it was given."""
    given: list[set[str]] = [set() for _ in range(R)]
    if overrides is None:
        return given
    if len(overrides) != R:
        raise ConfigError(
            f"options['dispersion']: needs one entry per reset rocket ({R}), got {len(overrides)}"
        )
    for j, ov in enumerate(overrides):
        if ov is not None:
            for k, v in check_episode_overrides(ov, mu, table).items():
                E[k][j] = v
                given[j].add(k)
    return given


def scale_propulsion_aero(P: NDArray[np.float64], E: dict[str, NDArray[np.float64]]) -> None:
    """Apply the mass-flow, Isp and aerodynamic factors to the packed rows ``P`` (factors of
    1 leave them exactly as they are)."""
    flow, isp = E["mass_flow_factor"], E["isp_factor"]
    P[:, ix.MFLOW] *= flow
    P[:, ix.THRUST] *= flow * isp  # T = |mdot| Isp g0
    cn, ca = E["normal_force_factor"], E["axial_force_factor"]
    P[:, ix.CYA] *= cn
    P[:, ix.CMA] *= cn
    P[:, ix.CX0] *= ca
    P[:, ix.CXA] *= ca

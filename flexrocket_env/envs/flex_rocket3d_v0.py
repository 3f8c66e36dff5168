r"""``flexrocket/FlexRocket3D-v0``: TVC ascent of the flexible, variable-mass rocket in 3-D.

The 3-D counterpart of :mod:`.flex_rocket_v0` on the general formulation
(:mod:`flexrocket_env.dynamics.kernel3d`): six rigid-body speeds, bending in both lateral
planes, a two-axis gimbal; the same task, limits, reward terms and conventions.  The env
class is the planar one's (reset, step, checks) over the 3-D core :mod:`.core3d`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..records import FULL_STATE_3D, INFO_3D, SENSORS_3D
from .ascent import SPATIAL_ASCENT
from .flex_rocket_v0 import FlexRocketEnv, info_dict

__all__ = ["FlexRocket3DEnv", "SENSOR_OBS_3D", "full_state_names3d", "info_dict3d"]

#: (name, unit, scale) of the ``sensors`` observation: obs[i] = value / scale, clipped to +-10.
#: Entries 0-10 are the planar env's (pitch plane), 11-16 the yaw plane and roll
#: (from :data:`flexrocket_env.records.SENSORS_3D`).
SENSOR_OBS_3D = tuple((f.name, f.unit, f.scale_doc or str(f.scale)) for f in SENSORS_3D.fields)


def full_state_names3d(mu: int) -> tuple[str, ...]:
    """Names of the ``full_state`` observation entries for ``mu`` modes (pitch-plane modes
    first)."""
    return FULL_STATE_3D.item_names(mu)


def info_dict3d(
    info_row: NDArray[np.float64], terms_row: NDArray[np.float64], code: int
) -> dict[str, Any]:
    """The ``info`` of one 3-D rocket (diagnostics in SI, reward terms, end reason)."""
    return info_dict(info_row, terms_row, code, INFO_3D.names)


class FlexRocket3DEnv(FlexRocketEnv):
    r"""
    ## Description
    The ascent of `FlexRocket-v0` flown in 3-D: the default vehicle `paper_high_flex_3d`
    (Banerjee's rocket as a 24-element lumped-mass beam, two bending modes per lateral
    plane: mu = 4, free-flight 3.7 and 17.5 Hz at lift-off, 5.8 and 25.4 Hz at burnout)
    with a two-axis gimballed nozzle (delta_1 about y1, the yaw gimbal; delta_2 about the
    turned z axis, the pitch gimbal and the planar theta2).  The pitch program lies in the
    X-Y plane (X downrange, Y up) with zero yaw; the wind and the gust blow horizontally from random
    azimuths, so they load both lateral planes.  The agent steers both gimbal axes to follow
    the program while keeping q alpha (total angle of attack) and the resultant root bending
    moment inside their limits.  Each gimbal axis has the planar actuator: stops at
    +-`theta2_limit_deg`, rate limit `rate_limit_degps`, torque limit `torque_limit_Nm`.

    Roll is left free: a single gimballed nozzle has no roll authority, and the vehicle is
    axisymmetric, so roll is excited only through the nozzle's spin inertia (roll rate and
    angle are in the observation and `info`; roll does not end an episode).  Modal data
    (Eqs. 23-34) come from the vehicle's own modal source sampled once per env at 33 times
    over the burn and interpolated linearly in the burned mass
    (:mod:`flexrocket_env.dynamics.modal_table3d`).

    ## Action Space
    `Box(-1, 1, (2,), float32)`: (pitch axis, yaw axis); clipped to [-1, 1]; a NaN or inf
    raises `ValueError`.

    | Num | `action_mode` | Action | Min | Max | Unit |
    | --- | --- | --- | --- | --- | --- |
    | 0 | `"torque"` | pitch-gimbal torque tau_2 / `torque_limit_Nm` | -1 | 1 | N m |
    | 1 | `"torque"` | yaw-gimbal torque tau_1 / `torque_limit_Nm` | -1 | 1 | N m |
    | 0 | `"angle"` | commanded delta_2 / `theta2_limit` | -1 | 1 | rad |
    | 1 | `"angle"` | commanded delta_1 / `theta2_limit` | -1 | 1 | rad |

    `"torque"` (default): the torque-driven order-n algorithm (Appendix, A1-A6, both axes);
    after every RK4 step each axis's rate is saturated at the rate limit and an axis beyond
    its stop is put back on it with its outward rate removed (inelastic stop).  `"angle"`:
    each axis follows its command through the planar env's servo (prescribed motion,
    Eqs. 35-53), limited in acceleration, rate and to the stops.

    Signs: a positive delta_2 turns the nozzle axis toward +y1 (the planar convention); a
    positive delta_1 turns it toward -z1 (a positive rotation about y1).

    ## Observation Space
    `observation_mode="sensors"` (default): `Box(-10, 10, (17,), float32)`, value / scale:

    | Num | Observation | Scale | Unit |
    | --- | --- | --- | --- |
    | 0 | IMU pitch attitude: theta_ref + phi_z + elastic rotation about z1 + noise | pi/2 | rad |
    | 1 | pitch gyro omega_3 + elastic rotation rate + noise | 0.1 | rad/s |
    | 2 | specific force along y1 at the IMU | 9.80665 | m/s^2 |
    | 3-5 | altitude, speed of O, dynamic pressure | 5e4, 2e3, 6e4 | m, m/s, Pa |
    | 6, 7 | delta_2, its rate | limit, rate limit | rad, rad/s |
    | 8 | pitch program reference | pi/2 | rad |
    | 9 | reference - IMU pitch attitude | 0.1 | rad |
    | 10 | time to burnout / burn time | t_burn | s |
    | 11 | IMU yaw attitude: phi_y + elastic rotation about y1 + noise | 0.1 | rad |
    | 12 | yaw gyro omega_2 + elastic rotation rate + noise | 0.1 | rad/s |
    | 13 | specific force along z1 at the IMU | 9.80665 | m/s^2 |
    | 14 | yaw gimbal angle delta_1 | theta2 limit | rad |
    | 15 | yaw gimbal rate | rate limit | rad/s |
    | 16 | roll rate omega_1 | 0.1 | rad/s |

    phi is the rotation vector of the body relative to the reference attitude
    (`Rz(theta_ref)^t C = exp(skew(phi))`: phi_z = pitch - reference, phi_y = yaw, phi_x =
    roll for small errors).  With no yaw motion, entries 0-10 equal the planar env's.
    `observation_mode="full_state"`: `Box(-10, 10, (21 + 2 mu,), float32)`: position / 5e4
    (m), quaternion, u1 / 2e3, u2 / 100, u3 / 100 (m/s, body axes), omega / 0.1 (rad/s),
    delta_2, delta_1 / limit, their rates / rate limit, q / 0.1 (m), q_dot / 1 (m/s), the pitch
    reference / (pi/2), the true pitch and yaw errors / 0.1, time to burnout fraction
    (:func:`full_state_names3d`).

    ## Rewards
    As `FlexRocket-v0`, with e the attitude error sqrt(e_pitch^2 + e_yaw^2) (roll excluded),
    q alpha with the total angle of attack, M_root the resultant sqrt(M_pitch^2 + M_yaw^2) of
    the modal root moments (sum_i EI phi_i''(0) q_i per plane), and the effort
    -`w_effort` (tau_1^2 + tau_2^2) / `torque_limit_Nm`^2; every term in `info`.

    ## Starting State
    Vertical at rest on the ground, nozzle centred, undeformed.  Randomness (levels `off`,
    `nominal`, `dispersed`; :mod:`flexrocket_env.envs.task3d`): wind and gust azimuths and
    magnitudes, sensor noise, and at `dispersed` EI, modal damping, mass flow, Isp and
    aerodynamic coefficients, all from `self.np_random`; `reset(options={"dispersion":
    {...}})` sets episode parameters (`flexrocket_env.envs.task3d.EPISODE_PARAMETERS_3D` and
    `modal_damping_add_<i>`).

    ## Episode End
    `terminated` with `info["termination_reason"]` as `FlexRocket-v0`: `bending_moment_limit`
    (resultant root moment), `aero_load_limit`, `attitude_error_limit` (pitch and yaw),
    `ground_impact`, `diverged` (non-finite state or a modal coordinate beyond the body
    length; the observation is the last valid one), `burnout` (success).  `truncated` only
    from the registration's `max_episode_steps=3600`.

    ## Arguments
    The keywords of `FlexRocket-v0` (:class:`flexrocket_env.envs.task3d.AscentTask3D`, same
    ranges; `vehicle` a built-in 3-D vehicle or a 3-D YAML path), validated with errors that
    name the keyword and the allowed range.  `substeps=0` picks the fewest RK4 steps with
    omega_max h <= 0.85 (4 for `paper_high_flex_3d`).  `render_mode`: None, `"rgb_array"`
    (HxWx3 uint8 frames: the bent body in the pitch and yaw planes, both gimbal angles, the
    wind components, attitude and load histories; :mod:`flexrocket_env.envs.render`) or
    `"human"` (a window; without a display it warns once and draws nothing).
    `numeric_info=True`: numeric-only `info` as `FlexRocket-v0` (`termination_code` for
    `termination_reason`).

    ## Version History
    * v0: initial version; the `numeric_info` keyword added (default False: info unchanged);
      an unknown keyword is also a `TypeError` (same message); `step` before `reset` or after
      the end raises `gymnasium.error.ResetNeeded`, as in `FlexRocket-v0` (episodes between a
      `reset` and their end unchanged); rendering (`rgb_array`, `human`) added, trajectories
      unchanged.

    ## Example
    >>> import gymnasium as gym
    >>> import flexrocket_env
    >>> env = gym.make("flexrocket/FlexRocket3D-v0", dispersion="off")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space.shape
    ((17,), (2,))
    >>> obs, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    >>> round(info["time_s"], 2), terminated, truncated
    (0.02, False, False)
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}
    _model = SPATIAL_ASCENT

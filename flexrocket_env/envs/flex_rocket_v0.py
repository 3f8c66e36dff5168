r"""``flexrocket/FlexRocket-v0``: TVC ascent of the flexible, variable-mass rocket.

The env is a thin adapter around :mod:`flexrocket_env.dynamics`: spaces and scaling, actuator,
sensor model, reward and termination live in :mod:`.core`/:mod:`._kernels` and are shared
with the vector env (:mod:`.vector`), of which this env is the N = 1 case.
"""

from __future__ import annotations

import math
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from numpy.typing import NDArray

from ..records import END_REASONS, FULL_STATE, INFO, REWARDS, SENSORS
from . import _kernels as K
from .ascent import PLANAR_ASCENT, AscentModel
from .core import AscentCore
from .render import make_renderer
from .task import AscentTask

__all__ = ["FlexRocketEnv", "SENSOR_OBS", "full_state_names", "info_dict", "check_numeric_info"]

#: end codes of a running and of a successful episode (module constants: ``step`` is hot)
_END_NONE, _END_SUCCESS = K.END.none, K.END.success
_REWARD_NAMES = REWARDS.names

#: (name, unit, scale) of the ``sensors`` observation: obs[i] = value / scale, clipped to +-10
#: (from :data:`flexrocket_env.records.SENSORS`)
SENSOR_OBS = tuple((f.name, f.unit, f.scale_doc or str(f.scale)) for f in SENSORS.fields)


def full_state_names(mu: int) -> tuple[str, ...]:
    """Names of the ``full_state`` observation entries for ``mu`` modes."""
    return FULL_STATE.item_names(mu)


def info_dict(
    info_row: NDArray[np.float64],
    terms_row: NDArray[np.float64],
    code: int,
    names: tuple[str, ...] = INFO.names,
    numeric: bool = False,
) -> dict[str, Any]:
    """The ``info`` of one rocket (diagnostics in SI named by ``names``, reward terms, end
    reason: ``termination_reason``, a string, or with ``numeric`` ``termination_code``, the
    end code, whose name is ``END_REASONS[code]``)."""
    out: dict[str, Any] = dict(zip(names, info_row.tolist()))
    out.update(zip(_REWARD_NAMES, terms_row.tolist()))
    if numeric:
        out["termination_code"] = code
    else:
        out["termination_reason"] = END_REASONS[code]
    out["is_success"] = code == _END_SUCCESS
    return out


def check_numeric_info(numeric_info: Any) -> bool:
    """The ``numeric_info`` keyword, checked: True or False."""
    if not isinstance(numeric_info, (bool, np.bool_)):
        raise ValueError(f"numeric_info: must be True or False, got {numeric_info!r}")
    return bool(numeric_info)


class FlexRocketEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    r"""
    ## Description
    Closed-loop ascent of Banerjee's flexible, variable-mass rocket (default vehicle
    `paper_high_flex`, `physical` model options: thrust on the gimballed nozzle through the
    gimbal point, inertia-relieved geometric stiffness, distributed gravity, normal force at
    the centre of pressure) from lift-off to burnout at 70 s.  The vehicle is aerodynamically
    unstable (centre of pressure at 0.75 L, ahead of the mass centre) and has two bending
    modes (free-flight 3.8 and 17.8 Hz at lift-off, 5.8 and 25.7 Hz at burnout) that the
    nozzle's thrust and inertia excite.  The agent steers the nozzle to follow a pitch program
    while keeping the aerodynamic load q alpha and the root bending moment inside their limits
    with the least gimbal effort.  The nozzle is a real actuator: angle stops at
    +-`theta2_limit_deg` (6 deg), rate limit `rate_limit_degps` (20 deg/s), torque limit
    `torque_limit_Nm` (20 kN m).  A structural damping ratio `structural_damping` (1 %) is
    added to every mode (the paper's vehicles have none).

    Pitch program (rad, theta = 90 deg is vertical): vertical rise until `pitch_vertical_s`
    (5 s); linear pitch-over by `pitch_kick_deg` (3 deg) until `pitch_kick_end_s` (15 s); then
    a gravity-turn-like turn theta_k + (theta_f - theta_k) s^`pitch_shape` with s = (t - t_k) /
    (t_burn - t_k), to `pitch_final_deg` (70 deg) at burnout.

    ## Action Space
    The action space is a `Box(-1, 1, (1,), float32)`; out-of-range actions are clipped to
    [-1, 1]; an action with NaN or inf raises `ValueError`.  The control step is
    1/`control_hz` (0.02 s) with the action held constant over `substeps` RK4 steps (4 for
    the default vehicle).

    | Num | `action_mode` | Action | Min | Max | Type (Unit) |
    | --- | --- | --- | --- | --- | --- |
    | 0 | `"torque"` | gimbal torque / `torque_limit_Nm` | -1 | 1 | torque (N m) |
    | 0 | `"angle"` | commanded nozzle angle / `theta2_limit` | -1 | 1 | angle (rad) |

    - `"torque"` (default): tau = action x 20 kN m on the nozzle, the torque-driven order-n
      algorithm (Appendix, Eqs. A1-A6) integrates the nozzle angle; at the angle stops the
      nozzle is held (inelastic stop), and its rate is saturated at the rate limit after
      every RK4 step.
    - `"angle"`: the nozzle follows the command through a critically damped second-order servo
      (natural frequency `servo_bandwidth_radps`, 20 rad/s) whose acceleration, computed once
      per control step and held (prescribed-motion algorithm, Eqs. 35-53), is limited to
      0.5 x torque limit / J2, to the rate limit at the end of the step, and to the stops.
      The torque this motion needs is reported in `info["gimbal_torque_Nm"]`.

    ## Observation Space
    `observation_mode="sensors"` (default): what a flight computer sees, `Box(-10, 10, (11,),
    float32)`, each entry value / scale clipped to [-10, 10]:

    | Num | Observation | Scale | Typical range | Unit |
    | --- | --- | --- | --- | --- |
    | 0 | IMU attitude theta1 + sum phi_i'(x_s) q_i + noise | pi/2 | 0.7 .. 1 | rad |
    | 1 | gyro theta1_dot + sum phi_i'(x_s) q_i_dot + noise | 0.1 | -1 .. 1 | rad/s |
    | 2 | lateral specific force along y1 at x_s | 9.80665 | -1 .. 1 | m/s^2 |
    | 3 | altitude | 5e4 | 0 .. 1 | m |
    | 4 | speed of the gimbal point | 2e3 | 0 .. 1 | m/s |
    | 5 | dynamic pressure | 6e4 | 0 .. 1 | Pa |
    | 6 | nozzle angle theta2 | theta2 limit | -1 .. 1 | rad |
    | 7 | nozzle rate | rate limit | -1 .. 1 | rad/s |
    | 8 | pitch program reference | pi/2 | 0.7 .. 1 | rad |
    | 9 | reference - IMU attitude (unscaled) | 0.1 | -3 .. 3 | rad |
    | 10 | time to burnout / burn time | t_burn | 0 .. 1 | s |

    The IMU is at x_s = `sensor_station` x L (0.5 L) from the gimbal point.
    `observation_mode="full_state"`: the true state, `Box(-10, 10, (11 + 2 mu,), float32)`:
    x / 5e4, y / 5e4 (m), theta1 / (pi/2), u1 / 2e3, u2 / 100 (m/s, body axes),
    theta1_dot / 0.1 (rad/s), theta2 / limit, theta2_dot / rate limit, q_i / 0.1 (m),
    q_i_dot / 1 (m/s), then entries 8-10 of the sensor table with the true pitch.

    ## Rewards
    The reward of a step is ***reward*** *=* *reward_tracking + reward_load +
    reward_bending + reward_effort + reward_success*, each term in `info`:

    - *reward_tracking* = `w_tracking` exp(-(e / `tracking_scale_deg`)^2), e = true pitch
      error theta_ref - theta1 (weights 1 and 2 deg);
    - *reward_load* = -`w_load` (q alpha / `qalpha_limit_Pa_rad`)^2 (0.5, 6000 Pa rad);
    - *reward_bending* = -`w_bending` (M_root / `bending_limit_Nm`)^2 (0.5, 150 kN m), with
      M_root = sum_i EI_i phi_i''(0) q_i;
    - *reward_effort* = -`w_effort` (tau / `torque_limit_Nm`)^2 (0.05), tau the gimbal torque
      (mean over the step; in angle mode the torque the motion needs);
    - *reward_success* = `w_success` (100) on the step that reaches burnout, else 0.

    The ratios in the load, bending and effort terms are capped at 10, so the reward is
    always finite.

    ## Starting State
    Vertical (theta1 = 90 deg) at rest on the ground, nozzle centred, undeformed (physics
    notes, erratum 7).  Randomness is in the disturbances and dispersions drawn at reset from
    `self.np_random` (levels `off`, `nominal` (default), `dispersed`; see
    :mod:`flexrocket_env.envs.task`): wind profile with a 1-cosine gust near max-q (about
    33 s), and at `dispersed` EI, modal damping, mass flow, Isp, aerodynamic coefficients and
    the sensor station; sensor noise at `nominal` and `dispersed`.

    `reset(options={"dispersion": {name: value, ...}})` sets episode parameters explicitly
    for that episode (a Monte Carlo campaign's per-run draws), overriding the values drawn at
    the level; the draws are still made, so the generator and the sensor-noise seed advance as
    without it.  Names and allowed ranges: `flexrocket_env.envs.task.EPISODE_PARAMETERS`
    (wind and gust, sensor noise, stiffness, mass-flow, Isp and aerodynamic factors, sensor
    station) and `modal_damping_add_<i>`; an unknown name or an out-of-range value raises
    `ValueError`.

    ## Episode End
    `terminated` is True, with `info["termination_reason"]`, on
    - `"bending_moment_limit"`: |M_root| > `bending_limit_Nm` (structural failure);
    - `"aero_load_limit"`: q alpha > `qalpha_limit_Pa_rad`;
    - `"attitude_error_limit"`: |theta_ref - theta1| > `attitude_error_limit_deg` (15 deg):
      tumbling;
    - `"ground_impact"`: height below -1 m;
    - `"diverged"`: a non-finite state or a modal coordinate beyond the body length (the
      returned observation is that of the last valid state, never NaN);
    - `"burnout"`: t reaches the burn time: success, `info["is_success"] = True`.
    `truncated` comes only from the time limit of the registration (`max_episode_steps=3600`,
    72 s at 50 Hz, after burnout at the default rate; pass `max_episode_steps` to
    `gymnasium.make` when you change `control_hz`).

    An episode must be started with `reset`: `step` before the first `reset`, or after a step
    that returned `terminated=True`, raises `gymnasium.error.ResetNeeded` (the env never flies
    on past its end).  Gymnasium's `OrderEnforcing` wrapper, which `gymnasium.make` applies,
    checks only the first case and only when the env is made by `gymnasium.make`; the check
    here holds for the bare class too.  Truncation belongs to the `TimeLimit` wrapper outside
    the env, which Gymnasium lets step on past the limit; reset after `truncated` as after
    `terminated`.  The native vector envs (`gymnasium.make_vec`) keep autoreset.

    ## Arguments
    Every keyword is validated; a bad value raises `ValueError` naming the keyword and the
    allowed range.  `render_mode` (`None`, `"rgb_array"`: HxWx3 uint8 frames of
    :mod:`flexrocket_env.envs.render`; `"human"`: a window, or without a display one warning
    and nothing drawn) and the fields of
    :class:`flexrocket_env.envs.task.AscentTask`: `vehicle` (built-in name or YAML path),
    `model` (`"physical"`, `"paper"`), `action_mode`, `observation_mode`, `dispersion`,
    `control_hz` (50), `substeps` (0 = automatic: the fewest RK4 steps per control step, at
    least 2, with omega_max h <= 0.85 for the vehicle's highest free-flight mode at burnout;
    4 for `paper_high_flex`, 23 for `paper_low_flex`), `structural_damping`, `sensor_station`,
    the actuator limits `theta2_limit_deg`, `rate_limit_degps`, `torque_limit_Nm`,
    `servo_bandwidth_radps`, the load limits `qalpha_limit_Pa_rad`, `bending_limit_Nm`,
    `attitude_error_limit_deg`, the pitch program `pitch_*`, the disturbances
    `wind_speed_mps`, `gust_speed_mps`, `gust_time_s`, and the reward weights `w_*`,
    `tracking_scale_deg`.  An unknown keyword raises
    `flexrocket_env.dynamics.params.UnknownKeywordError`, a `ValueError` and a `TypeError`
    (what wrappers such as torchrl's `GymEnv` expect when they probe `frameskip`).

    `numeric_info=True` (default False) makes `info` numeric only, for tensor-based libraries
    (torchrl, skrl): `info["termination_code"]`, the end code (an int; its name is
    `flexrocket_env.records.END_REASONS[code]`, 0 = running, 1 = burnout), replaces the
    string `info["termination_reason"]`; every other entry is unchanged.

    ```python
    import gymnasium as gym
    env = gym.make("flexrocket_env:flexrocket/FlexRocket-v0", action_mode="angle")
    ```

    ## Version History
    * v0: initial version; `reset(options={"dispersion": ...})` added (episodes without it
      unchanged); the `numeric_info` keyword added (default False: info unchanged); an
      unknown keyword is also a `TypeError` (same message); `step` before `reset` or after
      the end raises `ResetNeeded` (episodes between a `reset` and their end unchanged).

    ## Example
    >>> import gymnasium as gym
    >>> import flexrocket_env
    >>> env = gym.make("flexrocket/FlexRocket-v0", dispersion="off")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, obs.dtype
    ((11,), dtype('float32'))
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample() * 0)
    >>> round(info["time_s"], 2), terminated, truncated
    (0.02, False, False)
    >>> total = sum(v for k, v in info.items() if k.startswith("reward_"))
    >>> bool(abs(total - reward) < 1e-12)
    True
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}
    #: the model the env flies (the 3-D env: :data:`.ascent.SPATIAL_ASCENT`)
    _model: AscentModel = PLANAR_ASCENT

    def __init__(
        self, render_mode: str | None = None, numeric_info: bool = False, **kwargs: Any
    ) -> None:
        self._numeric_info = check_numeric_info(numeric_info)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: must be None or one of "
                f"{self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.task: AscentTask = self._model.make_task(**kwargs)
        self.render_mode = render_mode
        self.core = AscentCore(1, self.task, self._model)
        self.metadata = dict(self.metadata, render_fps=int(round(self.task.control_hz)))
        self._n_actions = m = self._model.n_actions
        self.action_space = spaces.Box(-1.0, 1.0, (m,), dtype=np.float32)
        self.observation_space = spaces.Box(-10.0, 10.0, (self.core.n_obs,), dtype=np.float32)
        self._a = np.zeros((1, m))
        self._info_names = self.core.info_record.names  # looked up once: step is hot
        self._bind_step()
        self._renderer = None if render_mode is None else make_renderer(self.core, render_mode)
        #: why ``step`` must wait for ``reset`` (None while an episode runs)
        self._reset_needed: str | None = "step() called before reset()"

    @property
    def dt(self) -> float:
        """Control interval (s)."""
        return self.task.dt

    def reset(
        self,
        *,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        c = self.core
        if options is not None and set(options) - {"dispersion"}:
            raise ValueError(
                f"options: unknown key(s) {sorted(set(options) - {'dispersion'})}; "
                "allowed: ['dispersion']"
            )
        ov = None if options is None else options.get("dispersion")
        c.reset_rows([0], [self.np_random], None if ov is None else [ov])
        self._record()
        self._reset_needed = None
        return c.obs[0].copy(), info_dict(
            c.info[0], c.terms[0], 0, self._info_names, self._numeric_info
        )

    def _bind_step(self) -> None:
        """Look up once what ``step`` touches (step is hot): row 0 views of the core's arrays
        (allocated once, written in place by the core), the kernel and its arguments, the
        info keys (the order of :func:`info_dict`)."""
        c = self.core
        self._a0 = self._a[0]
        self._obs0, self._info0, self._terms0 = c.obs[0], c.info[0], c.terms[0]
        self._kernel, self._kargs = c._step, c._args
        end_key = "termination_code" if self._numeric_info else "termination_reason"
        self._info_keys = (*self._info_names, *_REWARD_NAMES, end_key, "is_success")

    def _info_of(self, code: int) -> dict[str, Any]:
        """:func:`info_dict` of row 0 (the same keys, order and values) from one key tuple."""
        vals = self._info0.tolist()
        vals += self._terms0.tolist()
        vals.append(code if self._numeric_info else END_REASONS[code])
        vals.append(code == _END_SUCCESS)
        return dict(zip(self._info_keys, vals))

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        if self._reset_needed is not None:
            raise ResetNeeded(f"{self._reset_needed}; call env.reset() to start an episode")
        m = self._n_actions
        if type(action) is np.ndarray and action.dtype.kind == "f" and action.size == m:
            # the usual action (a float array of m entries, any shape, as below): its floats,
            # each checked finite; scalar tests cost a tenth of the array checks (step is hot)
            xs = [action.item()] if m == 1 else action.reshape(-1).tolist()
            for x in xs:
                if not math.isfinite(x):
                    raise ValueError(f"action: must be finite, got {xs[0] if m == 1 else xs!r}")
            a0 = self._a0
            for j in range(m):
                a0[j] = xs[j]  # scalar stores: cheaper than a slice assignment
        else:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
            if a.shape != (m,):
                raise ValueError(f"action: expected shape ({m},), got {np.shape(action)}")
            if not np.isfinite(a).all():
                raise ValueError(
                    f"action: must be finite, got {a[0] if a.size == 1 else a.tolist()!r}"
                )
            self._a[0, :] = a
        c = self.core
        self._kernel(self._a, *self._kargs)  # c.step(self._a), without its call
        code = int(c.code[0])
        if code != _END_NONE:
            self._reset_needed = (
                f"step() called after the episode ended ({END_REASONS[code]}, terminated=True)"
            )
        if self._renderer is not None:
            self._record()
            if self.render_mode == "human":
                self.render()
        return self._obs0.copy(), float(c.reward[0]), code != _END_NONE, False, self._info_of(code)

    def _record(self) -> None:
        if self._renderer is not None:
            self._renderer.record(self.core.info[0])  # a reset row starts a new history

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode="
                "'rgb_array' or 'human' to gymnasium.make"
            )
            return None
        return self._renderer.render(self.core.Y[0], self.core.info[0])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()

r"""``flexrocket/FlexRocket3D-v1``: the 3-D ascent with the structure's true loads as the limit.

The 3-D v0 env (:mod:`.flex_rocket3d_v0`) with the station loads of the step kernel in both
bending planes (:func:`flexrocket_env.dynamics.section_loads3d.station_moments3d`) as the
bending limit, reward term and termination, the vehicle's load envelope
(``structure.allowable_moment_Nm``), the torque-mode gimbal stops as an in-dynamics lock
(:mod:`flexrocket_env.dynamics.gimbal_stop3d`), the dispersed IMU station, the accelerometer
along the deformed local axes and the ``severe`` design-wind level.  Same spaces, actions,
observations and reward terms as 3-D v0; the native vector env is
:class:`.vector3d.FlexRocket3DV1VectorEnv`.
"""

from __future__ import annotations

from typing import Any

from .ascent import SPATIAL_ASCENT_V1
from .flex_rocket3d_v0 import FlexRocket3DEnv

__all__ = ["FlexRocket3DV1Env"]


class FlexRocket3DV1Env(FlexRocket3DEnv):
    r"""
    ## Description
    `FlexRocket3D-v0` (read its docstring first: vehicle, two-axis gimbal, spaces, winds) with
    the bending limit on the structure's loads, as `FlexRocket-v1` is to `FlexRocket-v0`.  At
    every RK4 substep of a control step the step kernel sums the loads forward of each of 41
    equally spaced stations x_k = k L / 40 (force summation over the particles of the body:
    distributed d'Alembert loads with the particle accelerations of Eq. 10 in 3-D including
    the Coriolis term, gravity, the sections' roll inertia, the aerodynamic force at the
    deformed centre of pressure, thrust, jet damping, each where the 3-D kernel applies it)
    into the moment vector M(x), whose bending components are M_pitch (about z1, the sign of
    EI w_y'') and M_yaw (about y1, the sign of EI w_z''); the step's load is the maximum over
    the stations and substeps of the resultant sqrt(M_pitch^2 + M_yaw^2) / M_allow(x),
    `bending_load_frac`.  M_allow(x) is the vehicle's load envelope, the same in both planes,
    `structure.allowable_moment_Nm` in the vehicle YAML ((x/L, M_allow) pairs, linearly
    interpolated; the built-in values follow docs/paper-notes.md, "Load envelope").  The
    station maximum converges in the modes (< 2 % from 2 to 8 modes per plane) where the
    modal root moment of v0 does not, and at the gimbal point the moment's components along
    the two gimbal axes are the gimbal torques.

    ## Rewards
    As 3-D v0, with *reward_bending* = -`w_bending` (`bending_load_frac` /
    `bending_load_limit`)^2 (ratio capped at 10).

    ## Episode End
    As 3-D v0, with `"bending_moment_limit"` when `bending_load_frac` > `bending_load_limit`
    (1: the allowable resultant moment is reached somewhere along the body).

    ## Info
    The 3-D v0 entries (including `root_moment_Nm`, the resultant modal root moment, kept for
    comparison), then `bending_moment_max_Nm` (largest resultant |M(x)| over the stations and
    substeps of the step, N m), `bending_moment_station_m` (its station from the gimbal
    point, m), `bending_load_frac` (the maximum of |M(x)| / M_allow(x)); all three are 0 after
    `reset` (no step yet).  Numeric only by default (`termination_code`).

    ## Arguments
    Those of 3-D v0 except `bending_limit_Nm` (an error in v1), plus `bending_load_limit` (1,
    in (0, 10]), `accelerometer_axis` (`"deformed"` (default) or `"undeformed"`) and
    `dispersion="severe"` (:mod:`flexrocket_env.envs.task3d`), and the two load-fidelity
    switches of `FlexRocket-v1` at their 3-D v1 values: `alpha_point` (`"gimbal"` (default):
    the air data at O; `"center_of_pressure"`) and `axial_load_drag` (False (default): the
    axial aerodynamic force at the nose of the FE beam's axial load, none on the closed-form
    modes; True: at the centre of pressure); `FlexRocket3D-v2`
    (:mod:`.flex_rocket3d_v2`) has both on by default.  A vehicle without a
    `structure` section raises `ValueError` naming `structure.allowable_moment_Nm`.

    ## Version History
    Differences from `FlexRocket3D-v0`:

    * bending limit, *reward_bending* and the `"bending_moment_limit"` end use
      `bending_load_frac` (the resultant of the two planes' station moments by force
      summation against the load envelope) instead of the resultant modal root moment /
      `bending_limit_Nm`; `bending_limit_Nm` is not a keyword; new keyword
      `bending_load_limit`;
    * `info` adds `bending_moment_max_Nm`, `bending_moment_station_m`, `bending_load_frac`;
    * torque mode: a gimbal axis on its stop locks to the body while the free motion would
      push it further out (in the dynamics, as the planar envs; a torque pulling it back frees
      it at once; with both axes on their stops the locked set solves the two-axis
      complementarity problem); v0 only clamps each axis back after every RK4 step (both
      versions keep that clamp and the rate saturation);
    * the IMU station is dispersed at `dispersed` and `severe`: `sensor_station` +
      U(-0.03, 0.03) L per episode (one more draw after v0's, so a seed gives v0's vehicle),
      also an episode parameter `sensor_station`; its shapes come from the mode shapes and
      slopes at the FE nodes (Hermite interpolation, exact for the FE modes);
    * the lateral accelerometers (observations 2 and 13) measure the specific force along the
      deformed local y and z axes at the IMU (the section rotated by its elastic rotations
      about z1 and y1), with the Coriolis term 2 w x d_dot that v0 leaves out; v0's readings
      are `accelerometer_axis="undeformed"`;
    * the vehicle YAML needs a `structure` section (the built-in 3-D vehicles have one);
    * new dispersion level `severe` (the planar v1 design wind along a random azimuth);
    * `info` is numeric only by default (`numeric_info=True`: the end reason is
      `termination_code`); `numeric_info=False` gives v0's string `termination_reason`.

    * v1: initial version.

    ## Example
    >>> import gymnasium as gym
    >>> import numpy as np
    >>> import flexrocket_env
    >>> env = gym.make("flexrocket/FlexRocket3D-v1", dispersion="off")
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(np.full(2, 0.1, dtype=np.float32))
    >>> bool(0.001 < info["bending_load_frac"] < 1.0), info["termination_code"]
    (True, 0)
    """

    _model = SPATIAL_ASCENT_V1

    def __init__(
        self, render_mode: str | None = None, numeric_info: bool = True, **kwargs: Any
    ) -> None:
        super().__init__(render_mode=render_mode, numeric_info=numeric_info, **kwargs)

r"""``flexrocket/FlexRocket3D-v2``: 3-D v1 with the load-fidelity terms of the planar v1 on.

:mod:`.flex_rocket3d_v1` (the released 3-D v1, unchanged) with the aerodynamic force, alpha
and q-alpha from the air data of the deformed body at the centre of pressure in both lateral
planes (:func:`flexrocket_env.dynamics.loads3d.air_data3d_at`) and the axial aerodynamic force
in the geometric stiffness' axial load at the centre of pressure
(:func:`flexrocket_env.dynamics.modal3d.drag_axial_load_fe`), as ``FlexRocket-v1`` is to the
planar model.  Same spaces, actions, observations, reward terms and info; the native vector
env is :class:`.vector3d.FlexRocket3DV2VectorEnv`.
"""

from __future__ import annotations

from .ascent import SPATIAL_ASCENT_V2
from .flex_rocket3d_v1 import FlexRocket3DV1Env

__all__ = ["FlexRocket3DV2Env"]


class FlexRocket3DV2Env(FlexRocket3DV1Env):
    r"""
    ## Description
    `FlexRocket3D-v1` (read its docstring and 3-D v0's first: vehicle, two-axis gimbal,
    spaces, winds, the station loads) with the two load-fidelity terms of `FlexRocket-v1` on
    by default, in both lateral planes (docs/paper-notes.md, "FlexRocket-v1 fidelity terms"):

    * the aerodynamic force takes the total angle of attack, its plane of incidence and the
      dynamic pressure of the *local* air-relative velocity of the deformed body at the
      centre of pressure: v_O + w x r_cp + Phi(x_cp) qdot (Eq. 8, r_cp = (x_cp, 0, 0) +
      Phi(x_cp) q) minus the wind, in the section's axes turned by the elastic slopes
      d w_y/dx (about z1) and d w_z/dx (about -y1) at x_cp.  The angular velocity gives the
      normal force's pitch and yaw damping, the bending rates an aerodynamic damping and the
      slopes an aerodynamic stiffness of the modes of both planes;
    * the geometric stiffness' axial load has the axial aerodynamic force (the drag) where
      it acts, at x_cp, reacted by the axial inertia: N_e = (m_fwd / m_tot)(T + f_x) -
      f_x H_e for the FE beam's elements (H_e the element's share aft of x_cp), the planar
      D [H(x_cp - x) - (1 - x/L)] per plane on the closed-form modes.

    ## Rewards
    As 3-D v1.

    ## Episode End
    As 3-D v1.

    ## Info
    As 3-D v1; `alpha_rad` (the total angle of attack) and `qalpha_Pa_rad` are those of the
    air data the aerodynamic force uses (at the deformed centre of pressure by default);
    `qbar_Pa` and the dynamic-pressure observation stay the flight dynamic pressure at O.

    ## Arguments
    Those of 3-D v1, with the defaults `alpha_point="center_of_pressure"` (or `"gimbal"`: 3-D
    v1's air data at O) and `axial_load_drag=True` (or False: 3-D v1's axial load).  Both
    need `model="physical"` (normal-force aerodynamics, the axial-load geometric stiffness):
    with `model="paper"` pass `alpha_point="gimbal", axial_load_drag=False` (an error says so
    otherwise).  `FlexRocket3D-v1` takes the same two keywords with the v1 values as
    defaults.

    ## Version History
    Differences from `FlexRocket3D-v1`:

    * the aerodynamic force, `alpha_rad` and `qalpha_Pa_rad` use the air data of the deformed
      body at the centre of pressure (angular-velocity and elastic velocity of both planes,
      local slopes) instead of those of O; 3-D v1's is `alpha_point="gimbal"`;
    * the geometric stiffness' axial load has the axial aerodynamic force at the centre of
      pressure; 3-D v1 (`axial_load_drag=False`) puts it at the nose on the FE beam (the FE
      beam's own axial balance) and leaves it out on the closed-form modes.

    * v2: initial version.

    ## Example
    >>> import gymnasium as gym
    >>> import numpy as np
    >>> import flexrocket_env
    >>> env = gym.make("flexrocket/FlexRocket3D-v2", dispersion="off")
    >>> env.unwrapped.core.options.alpha_point, env.unwrapped.core.options.axial_load_drag
    ('center_of_pressure', True)
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(np.full(2, 0.1, dtype=np.float32))
    >>> bool(0.001 < info["bending_load_frac"] < 1.0), info["termination_code"]
    (True, 0)
    """

    _model = SPATIAL_ASCENT_V2

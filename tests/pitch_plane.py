"""The planar state of a flight as the 3-D state of the same flight in the pitch plane.

Shared by the tests that fly the 3-D model in its pitch plane against the planar model
(``test_3d_plane``, ``test_linear3d``, ``test_fidelity3d``, ``test_station_loads3d``): the
planar position, pitch attitude, velocity, pitch rate, pitch gimbal and modes go to the
3-D state's pitch-plane entries; yaw, roll, the yaw gimbal and the yaw-plane modes at rest.
"""

from __future__ import annotations

import numpy as np

from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics.kinematics3d import quat_from_euler


def to3d(y2: np.ndarray, n: int) -> np.ndarray:
    """The 3-D state (``2 n`` modes: the pitch plane's ``n`` then the yaw plane's ``n``) of the
    planar state ``y2`` with ``n`` modes."""
    y3 = np.zeros(lx.state_size(2 * n))
    y3[0:2] = y2[ix.X : ix.Y + 1]
    y3[lx.QUAT : lx.QUAT + 4] = quat_from_euler(y2[ix.TH1])
    y3[lx.VEL : lx.VEL + 2] = y2[ix.U1 : ix.U2 + 1]
    y3[lx.OMG + 2] = y2[ix.W]
    y3[lx.GPITCH], y3[lx.GPITCHD] = y2[ix.TH2], y2[ix.TH2D]
    y3[lx.NQ0 : lx.NQ0 + n] = y2[ix.NQ0 : ix.NQ0 + n]
    y3[lx.NQ0 + 2 * n : lx.NQ0 + 3 * n] = y2[ix.NQ0 + n :]
    return y3

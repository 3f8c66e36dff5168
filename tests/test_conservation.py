"""Invariants of the free system: energy, linear and angular momentum (constant mass).

No thrust, mass loss, gravity, aerodynamics or damping.  The model is an exact holonomic
system (particles displaced laterally by the modes, a rigid nozzle on a hinge), so its
kinetic plus modal strain energy and its momenta are exact invariants; a torque tau between
body and nozzle is internal (momenta still conserved) and changes the energy by the gimbal
work int tau theta2_dot dt.  The kernel is integrated with DOP853 at rtol = atol = 1e-12 and
the invariants are evaluated by the dense particle model (:mod:`.dense`), so the test also
checks that both share one kinematics.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexrocket_env.dynamics import dense
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.params import ModelOptions, Vehicle

FREE = ModelOptions(
    thrust=False, mass_loss=False, gravity="off", aero="off", modal_damping=False, name="free"
)
T_END = 20.0
# Integrator error at rtol = atol = 1e-12 over 20 s (about 300 periods of the second free-flight
# mode): measured 5e-15 (energy), 2e-14 (momentum), 7e-13 (angular momentum), 1e-11 (internal
# energy).  The brief asks for 1e-8; we assert that, which a missing inertia term (e.g. the
# 2 w m1 q.qdot term of J1_dot) violates by orders of magnitude.
TOL = 1e-8


def _y0(mu: int) -> np.ndarray:
    y = ix.initial_state(mu, theta1=1.2, theta2=0.05, theta2_rate=0.2)
    y[ix.X], y[ix.Y] = 30.0, 100.0
    y[ix.U1], y[ix.U2], y[ix.W] = 50.0, 5.0, 0.1
    y[ix.NQ0 : ix.NQ0 + mu] = 0.05 * (-0.3) ** np.arange(mu)
    y[ix.NQ0 + mu :] = 0.1 * 0.5 ** np.arange(mu)
    return y


def _run(vehicle: Vehicle, torque) -> tuple[np.ndarray, np.ndarray]:
    """Integrate state and gimbal work W = int tau theta2_dot dt; samples every 0.1 s."""
    p = ix.pack(vehicle, FREE)
    y0 = _y0(vehicle.body.n_modes)
    d = np.empty(y0.size)

    def f(t: float, z: np.ndarray) -> np.ndarray:
        tau = rhs(t, z[:-1], p, ix.MODE_TORQUE, torque(t), 0.0, d)
        return np.append(d, tau * z[ix.TH2D])

    t_eval = np.linspace(0.0, T_END, 201)
    sol = solve_ivp(f, (0.0, T_END), np.append(y0, 0.0), "DOP853", t_eval, rtol=1e-12, atol=1e-12)
    assert sol.success, sol.message
    return sol.t, sol.y.T


@pytest.mark.parametrize(
    "torque",
    [lambda t: 0.0, lambda t: 300.0 * np.sin(2.0 * t) + 50.0],
    ids=["zero_torque", "driven"],
)
def test_energy_and_momenta_conserved(high_flex: Vehicle, torque) -> None:
    v = high_flex
    t, Z = _run(v, torque)
    P = np.array([dense.linear_momentum(ti, z[:-1], v, FREE) for ti, z in zip(t, Z)])
    point = (-40.0, 25.0)  # an arbitrary fixed inertial point
    H = np.array([dense.angular_momentum_about(ti, z[:-1], v, FREE, point) for ti, z in zip(t, Z)])
    E = np.array(
        [
            dense.kinetic_energy(ti, z[:-1], v, FREE) + dense.strain_energy(z[:-1], v, FREE) - z[-1]
            for ti, z in zip(t, Z)
        ]
    )
    assert np.max(np.abs(P - P[0])) / np.linalg.norm(P[0]) < TOL
    assert np.max(np.abs(H - H[0])) / abs(H[0]) < TOL
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < TOL
    # The translational energy |P|^2 / 2M dominates E; the internal part (rotation, vibration,
    # nozzle) is conserved separately and is the sharper check.
    M = v.body.mass_kg + v.nozzle.mass_kg
    e_int = E - np.sum(P**2, axis=1) / (2 * M)
    assert np.max(np.abs(e_int - e_int[0])) / abs(e_int[0]) < TOL
    # the runs really exercise the coupling: the nozzle swings, the modes vibrate, energy
    # flows through the hinge in the driven case
    assert np.ptp(Z[:, ix.TH2]) > 0.5
    assert np.ptp(Z[:, ix.NQ0]) > 0.05
    if torque(1.0) != 0.0:
        assert np.ptp(Z[:, -1]) > 100.0  # J of gimbal work

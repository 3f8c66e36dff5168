"""The PID autopilot of :mod:`agents.pid`, vectorised over the rows of a batch of rockets.

:class:`BatchPID` runs the control law of :class:`agents.pid.PIDController` on N sensors
observations at once with numpy, in the same floating-point operations in the same order, so
its actions are equal (bit for bit) to N scalar controllers'.  It saves the ~10 us per rocket
and step of the Python-level controller when a Monte Carlo campaign flies a vector env.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .common import Actuator, output_stage
from .pid import PIDConfig, PIDController, _Biquad

__all__ = ["BatchPID"]


class _BatchBiquad(_Biquad):
    """:class:`agents.pid._Biquad` over N rows: the same recursion (inherited), array states."""

    def __init__(self, scalar: _Biquad, n: int) -> None:
        self.b, self.a = scalar.b, scalar.a
        self.s1 = np.zeros(n)
        self.s2 = np.zeros(n)

    def reset_rows(self, rows: NDArray[np.bool_], x0: NDArray[np.float64]) -> None:
        """Steady state of a constant input ``x0`` in the rows selected by ``rows``."""
        b0, b1, b2 = self.b
        _, a1, a2 = self.a
        dc = (b0 + b1 + b2) / (1.0 + a1 + a2)
        x = x0[rows]
        y = dc * x
        self.s2[rows] = b2 * x - a2 * y
        self.s1[rows] = b1 * x - a1 * y + self.s2[rows]


class BatchPID:
    """N independent PID autopilots (one per row), equal to N :class:`PIDController`.

    Parameters
    ----------
    config : gains and filter.
    actuator : action mode, limits and nozzle inertia.
    dt : control interval (s).
    n : number of rows N.
    """

    name = "pid"
    observation_mode = "sensors"

    def __init__(self, config: PIDConfig, actuator: Actuator, dt: float, n: int) -> None:
        self.scalar = PIDController(config, actuator, dt)  # validates and designs the filter
        self.config, self.actuator, self.dt, self.n = config, actuator, self.scalar.dt, int(n)
        self._fg = _BatchBiquad(self.scalar._fg, self.n)
        self._fa = _BatchBiquad(self.scalar._fa, self.n)
        self._fatt = _BatchBiquad(self.scalar._fatt, self.n)
        self._xlim = self.scalar._xlim
        self._lim = self.scalar._lim
        self.xi = np.zeros(self.n)
        self._first = np.ones(self.n, dtype=bool)
        self.last_cmd = np.zeros(self.n)

    def reset(self, rows: NDArray[np.bool_] | None = None) -> None:
        """Zero the integrator and the filters of ``rows`` (bool mask, default all)."""
        rows = np.ones(self.n, dtype=bool) if rows is None else rows
        self.xi[rows] = 0.0
        self._first[rows] = True
        self.last_cmd[rows] = 0.0

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Scaled actions, shape (N, 1) float32, for sensors observations of shape (N, 11)."""
        cfg, act = self.config, self.actuator
        o = np.asarray(obs, dtype=np.float64)
        att = o[:, 0] * 0.5 * math.pi
        gyro = o[:, 1] * 0.1
        accel = o[:, 2] * 9.80665
        e = o[:, 9] * 0.1
        s = 1.0 - o[:, 10]
        if self._first.any():
            f = self._first
            self._fg.reset_rows(f, gyro)
            self._fa.reset_rows(f, accel)
            self._fatt.reset_rows(f, att)
            self._first[:] = False
        g_f = self._fg(gyro)
        a_f = self._fa(accel)
        if cfg.filter_attitude:
            e = e + att - self._fatt(att)
        x = cfg.schedule_burn_fraction
        kp = np.interp(s, x, cfg.kp)
        ki = np.interp(s, x, cfg.ki)
        kd = np.interp(s, x, cfg.kd)
        base = -kp * e + kd * g_f + cfg.load_relief_gain * a_f
        xi = self.xi + ki * e * self.dt
        xi = np.minimum(np.maximum(xi, -self._xlim), self._xlim)
        cmd = base - xi
        lim = self._lim
        # conditional integration (anti-windup): do not wind further into saturation
        hold = ((cmd > lim) & (xi < self.xi)) | ((cmd < -lim) & (xi > self.xi))
        xi = np.where(hold, self.xi, xi)
        cmd = np.where(hold, base - xi, cmd)
        self.xi = xi
        cmd = np.minimum(np.maximum(cmd, -lim), lim)
        self.last_cmd = cmd
        a = output_stage(cmd, o, act, cfg.servo_wn_radps, cfg.servo_zeta)
        return a.astype(np.float32).reshape(self.n, 1)

"""Loop transfer functions and classical stability margins of the baselines (python-control).

The loop is broken at the nozzle-angle command (the actuator input).  The plant is the
frozen-time linear model of :func:`flexrocket_env.linear.linear_model` (input: commanded angle
through the env's angle servo), discretised with a zero-order hold at the control rate; the
controller is the discrete small-signal law the baseline actually runs.  With negative
feedback, the return ratio is L(z) = -K(z) G(z).

The rigid vehicle is aerodynamically unstable during the atmospheric flight, so L has an
unstable pole and two gain margins: the *lower* one (how far the loop gain may drop before
the aerodynamic divergence wins) and the *upper* one (how far it may rise).  Both are
reported in dB as positive numbers when the closed loop is stable; the classical targets are
6 dB each and 30 deg of phase margin.  A bending mode is *gain stabilised* when the loop gain
at its frequency stays below -6 dB (``bending_peak_db``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from flexrocket_env.linear import elastic_poles, linear_model, select

__all__ = ["LoopMargins", "lqr_return_ratio", "margins", "pid_return_ratio", "return_ratio"]

TARGET_GM_DB = 6.0
TARGET_PM_DEG = 30.0
SENSORS = ["attitude_rad", "gyro_radps", "accel_mps2"]


@dataclass(frozen=True)
class LoopMargins:
    """Margins of one loop at one frozen time (dB, deg, rad/s; NaN where none)."""

    t_s: float
    loop: str
    closed_loop_stable: bool
    gm_low_db: float
    gm_high_db: float
    pm_deg: float
    crossover_radps: float
    bending_hz: float
    bending_peak_db: float

    @property
    def meets_targets(self) -> bool:
        """Closed loop stable, 6 dB both ways, 30 deg, bending gain-stabilised (-6 dB)."""
        ok = (
            self.closed_loop_stable
            and not self.gm_low_db < TARGET_GM_DB
            and not self.gm_high_db < TARGET_GM_DB
            and self.pm_deg >= TARGET_PM_DEG
        )
        if not math.isnan(self.bending_peak_db):
            ok = ok and self.bending_peak_db <= -TARGET_GM_DB
        return bool(ok)

    def row(self) -> dict[str, Any]:
        """A flat dict for tables."""
        d = asdict(self)
        d["meets_targets"] = self.meets_targets
        return d


def _close_servo(Gd: Any, act: Any, wn: float, zeta: float) -> Any:
    """Close the sampled inner gimbal servo of the torque mode around a torque-input plant.

    tau_k = J2 wn^2 (cmd_k - theta2_k) - 2 zeta J2 wn theta2dot_k, held over the step:
    x_{k+1} = (Ad + Bd Ks) x_k + Bd Kc cmd_k (exact for the sampled loop; the torque limit is
    not modelled).
    """
    import control

    j2 = act.nozzle_inertia_kgm2
    Ks = np.zeros((1, Gd.nstates))
    Ks[0, Gd.state_labels.index("theta2_rad")] = -j2 * wn * wn
    Ks[0, Gd.state_labels.index("theta2_rate_radps")] = -2 * zeta * j2 * wn
    kc = j2 * wn * wn
    return control.ss(
        Gd.A + Gd.B @ Ks,
        Gd.B * kc,
        Gd.C + Gd.D @ Ks,
        Gd.D * kc,
        Gd.dt,
        inputs=["theta2_cmd_rad"],
        outputs=Gd.output_labels,
        states=Gd.state_labels,
    )


def plant(
    t: float,
    dt: float,
    bending: bool,
    nominal: Any = None,
    outputs: list[str] | None = None,
    servo: tuple[Any, float, float] | None = None,
) -> tuple[Any, Any]:
    """Discrete (zoh) plant from the nozzle command to ``outputs``, and the continuous model.

    ``servo=None``: angle mode, the command drives the env's angle servo (in the linear
    model).  ``servo=(actuator, wn, zeta)``: torque mode, the sampled inner servo of the
    controller turns the command into torque (:func:`_close_servo`).  ``outputs=None``: the
    sensors (attitude, gyro, accelerometer); ``"states"``: every state (full-state loops).
    """
    import control

    input_ = "angle" if servo is None else "torque"
    sysc = linear_model(t, bending=bending, input=input_, nominal=nominal)
    if outputs == "states":
        n = sysc.nstates
        G = control.ss(
            sysc.A,
            sysc.B[:, :1],
            np.eye(n),
            np.zeros((n, 1)),
            inputs=sysc.input_labels[:1],
            outputs=sysc.state_labels,
            states=sysc.state_labels,
        )
    else:
        G = select(sysc, outputs or SENSORS, sysc.input_labels[:1])
    Gd = control.c2d(G, dt, method="zoh")
    # the env samples the sensors at the end of the step with the input of that step held
    # (one step behind the new command): no direct feedthrough in the sampled plant
    Gd = control.ss(
        Gd.A,
        Gd.B,
        Gd.C,
        0 * Gd.D,
        dt,
        inputs=Gd.input_labels,
        outputs=Gd.output_labels,
        states=sysc.state_labels,
    )
    if servo is not None:
        Gd = _close_servo(Gd, *servo)
    return Gd, sysc


def _servo(ctrl: Any) -> tuple[Any, float, float] | None:
    if ctrl.actuator.action_mode == "angle":
        return None
    return ctrl.actuator, ctrl.config.servo_wn_radps, ctrl.config.servo_zeta


def return_ratio(K: Any, Gd: Any) -> Any:
    """L = -K G (loop broken at the command; negative-feedback convention)."""
    import control

    return -control.series(Gd, K)


def pid_return_ratio(ctrl: Any, t: float, bending: bool, nominal: Any = None) -> tuple[Any, Any]:
    """(L, continuous plant) of a :class:`agents.controllers.pid.PIDController` at flight time t."""
    s = t / ctrl.actuator.burn_time_s
    Gd, sysc = plant(t, ctrl.dt, bending, nominal, servo=_servo(ctrl))
    return return_ratio(ctrl.linear_controller(s), Gd), sysc


def lqr_return_ratio(ctrl: Any, t: float, bending: bool, nominal: Any = None) -> tuple[Any, Any]:
    """(L, continuous plant) of an :class:`agents.controllers.lqr.LQRController` at flight time t.

    The plant outputs its states (full-state feedback); the loop is broken at the command.
    """

    Gd, sysc = plant(t, ctrl.dt, bending, nominal or ctrl.nominal, "states", _servo(ctrl))
    return return_ratio(ctrl.linear_controller(t, sysc.state_labels), Gd), sysc


def margins(L: Any, t: float, loop: str, sysc: Any | None = None) -> LoopMargins:
    """Classical margins of the discrete return ratio ``L`` (see the module docstring)."""
    import control

    dt = L.dt
    cl = control.feedback(L, 1)
    stable = bool(np.all(np.abs(np.linalg.eigvals(cl.A)) < 1.0))
    # margins from the frequency response over the control band (0.1 rad/s to Nyquist):
    # below it the slow trajectory modes (flight-path drift) add crossings that are no part
    # of the attitude loop, and the polynomial method is ill-conditioned there
    omega = np.geomspace(0.1, 0.999 * math.pi / dt, 4000)
    frd = control.frd(L(np.exp(1j * omega * dt)), omega)
    gm, pm, _sm, wpc, wgc, _ = control.stability_margins(frd, returnall=True)
    gm, pm, wpc, wgc = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (gm, pm, wpc, wgc))
    ok = np.isfinite(gm) & (gm > 0)
    low = gm[ok & (gm < 1)]
    high = gm[ok & (gm > 1)]
    gm_low = -20 * math.log10(low.max()) if low.size else math.nan
    gm_high = 20 * math.log10(high.min()) if high.size else math.nan
    # phase margin at the gain crossovers below the bending band
    fb = math.nan
    peak = math.nan
    if sysc is not None:
        modes = elastic_poles(sysc)
        if modes:
            fb = modes[0][0]
    okp = np.isfinite(pm)
    if not math.isnan(fb):
        okp &= wgc < 2 * math.pi * fb * 0.5
    pm_deg = float(np.min(np.abs(pm[okp]))) if okp.any() else math.nan
    wc = float(wgc[okp][np.argmin(np.abs(pm[okp]))]) if okp.any() else math.nan
    if not math.isnan(fb):
        w = 2 * math.pi * np.linspace(0.7 * fb, 1.4 * fb, 400)
        w = w[w < math.pi / dt]
        if w.size:
            mag = np.abs(L(np.exp(1j * w * dt)))
            peak = float(20 * np.log10(np.max(mag)))
    return LoopMargins(float(t), loop, stable, gm_low, gm_high, pm_deg, wc, fb, peak)

"""Offline 3-D simulation: a 3-D vehicle, model options and a two-axis gimbal input in.

>>> from flexrocket_env.config import load_vehicle3d
>>> traj = simulate3d(load_vehicle3d("paper_high_flex_3d"), "paper", "paper", t_end=0.5)
>>> float(traj["y_m"][-1]) > 0
True

The integration follows :func:`.simulate.simulate`: it is split at the gimbal profile's kinks
and at burnout (the prescribed angle and rate restart on the profile there, erratum 6);
``rk4`` uses the same step layout as the planar RK4 (the input sampled at t, t + h/2, t + h),
``reference`` is scipy's DOP853.  The modal data is re-evaluated at every stage time by the
vehicle's :class:`.modal3d.ModalSource` (re-solved, interpolated, frozen or closed-form): the
*verification path*.

``fast=True`` is the *fast path* of ``rk4``: the same steps, stage times and update formulas in
one JIT loop per segment (:func:`_rk4_table_segment`), with the modal data interpolated
linearly in time from a :class:`.modal_table3d.ModalTable` of the source (``table_rows`` rows
over the burn, built once) and the gimbal input sampled at every stage time beforehand (one
vectorised call when the profile takes an array of times).  For frozen or closed-form shapes
under uniform mass loss (the paper's vehicles) the table reproduces the source to round-off,
so both paths agree to round-off (``tests/test_simulate3d_fast.py``); for re-solved or
interpolated shapes of a non-uniform rocket the difference is the table's interpolation
error, second order in its spacing.
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..atomic import write_atomic
from . import layout3d as lx
from ._jit import njit
from .kernel3d import rhs3d, rhs3d_ws, work3d
from .kinematics3d import euler_from_dcm, quat_to_dcm
from .loads import thrust
from .loads3d import aero3d, air_data3d, air_data3d_at, cp_state
from .modal3d import ModalSource, modal_source
from .modal_table3d import modal_table, table_coordinate, table_row
from .params import ModelOptions, model_options, to_dict
from .params3d import Vehicle3D
from .simulate import CSV_COLUMNS, PrescribedGimbal, SimulationDiverged, paper_gimbal

__all__ = [
    "PrescribedGimbal3D",
    "TorqueGimbal3D",
    "gimbal3d_from_planar",
    "Trajectory3D",
    "simulate3d",
    "CSV_COLUMNS_3D",
    "FAST_TABLE_ROWS",
]

#: rows of the modal table of the fast path (the env's; its error: tests/test_env3d.py)
FAST_TABLE_ROWS = 33

Vec2Fn = Callable[[float], NDArray[np.float64]]

#: 3-D columns written after the planar :data:`.simulate.CSV_COLUMNS` (pitch plane)
CSV_COLUMNS_3D = (
    "z_m",
    "yaw_rad",
    "roll_rad",
    "u3_mps",
    "omega1_radps",
    "omega2_radps",
    "yaw_gimbal_rad",
    "yaw_gimbal_rate_radps",
    "theta2_rate_radps",
    "yaw_gimbal_torque_Nm",
    "tip_defl_z_m",
    "mid_defl_z_m",
    "root_moment_yaw_Nm",
    "alpha_total_rad",
    "mass_centre_x_m",
    "quat0",
    "quat1",
    "quat2",
    "quat3",
)


@dataclass(frozen=True)
class PrescribedGimbal3D:
    """Prescribed gimbal angles (yaw d1, pitch d2) with rates and accelerations, each a
    function of t returning shape (2,) (rad, rad/s, rad/s^2); ``kinks``: rate jumps."""

    angle: Vec2Fn
    rate: Vec2Fn
    accel: Vec2Fn
    kinks: tuple[float, ...] = ()
    name: str = "prescribed"


@dataclass(frozen=True)
class TorqueGimbal3D:
    """Gimbal torques (tau_1 about y1, tau_2 about z2; N m) as a function of t, shape (2,)."""

    torque: Vec2Fn
    angle0: tuple[float, float] = (0.0, 0.0)
    rate0: tuple[float, float] = (0.0, 0.0)
    name: str = "torque"


def gimbal3d_from_planar(
    pitch: PrescribedGimbal, yaw: PrescribedGimbal | None = None
) -> PrescribedGimbal3D:
    """Two planar profiles as one 3-D profile: ``pitch`` drives d2 (the planar theta2),
    ``yaw`` (default: zero) drives d1."""

    def pair(a: Callable, b: Callable | None) -> Vec2Fn:
        """(yaw, pitch) at t: shape (2,) for a scalar t, (n, 2) for n times (vectorised)."""

        def f(t: float | NDArray) -> NDArray:
            tt = np.asarray(t, dtype=float)
            pv = np.asarray(a(tt), dtype=float)
            yv = np.zeros_like(pv) if b is None else np.asarray(b(tt), dtype=float)
            return np.stack(np.broadcast_arrays(yv, pv), axis=-1)

        return f

    kinks = tuple(sorted(set(pitch.kinks) | set(yaw.kinks if yaw else ())))
    return PrescribedGimbal3D(
        pair(pitch.angle, yaw and yaw.angle),
        pair(pitch.rate, yaw and yaw.rate),
        pair(pitch.accel, yaw and yaw.accel),
        kinks,
        name=pitch.name if yaw is None else f"{pitch.name}+{yaw.name}",
    )


#: the per-sample outputs of :meth:`Trajectory3D.columns`, in the order a row is built
_ROW = (
    "theta1_rad",
    "yaw_rad",
    "roll_rad",
    "alpha_rad",
    "alpha_total_rad",
    "mass1_kg",
    "thrust_N",
    "qbar_Pa",
    "tip_defl_m",
    "mid_defl_m",
    "tip_defl_z_m",
    "mid_defl_z_m",
    "root_moment_Nm",
    "root_moment_yaw_Nm",
    "mass_centre_x_m",
)


@dataclass
class Trajectory3D:
    """A simulated 3-D flight: time, states, gimbal torques (n, 2), modal source, metadata.

    Index it by column name; :meth:`to_csv` writes :data:`.simulate.CSV_COLUMNS` (the pitch
    plane, same names and meaning as the planar model) first, then :data:`CSV_COLUMNS_3D`,
    then per-mode columns.
    """

    t: NDArray[np.float64]
    states: NDArray[np.float64]
    torque: NDArray[np.float64]
    params: NDArray[np.float64]
    source: ModalSource
    meta: dict[str, Any] = field(default_factory=dict)
    wind: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    _cols: dict[str, NDArray[np.float64]] = field(default_factory=dict, repr=False)

    @property
    def n_modes(self) -> int:
        """mu (both planes)."""
        return int(self.params[lx.MU3])

    def columns(self) -> dict[str, NDArray[np.float64]]:
        """All output columns (SI), computed once."""
        if self._cols:
            return self._cols
        y, p, mu = self.states, self.params, self.n_modes
        n = mu // 2
        nt = self.t.size
        rows = []
        for i in range(nt):
            ti, yi = float(self.t[i]), y[i]
            md = self.source.data(ti)
            C = quat_to_dcm(yi[lx.QUAT : lx.QUAT + 4])
            pitch, yaw, roll = euler_from_dcm(C)
            if p[lx.ALPHA_CP3] == 0.0:
                qbar, al, n2, n3 = air_data3d(C, yi[lx.VEL : lx.VEL + 3], yi[1], p, self.wind)
            else:  # option alpha_point: the aerodynamic force's air data at the deformed cp
                o = lx.modal_offsets(mu)
                cp = cp_state(self.source.flat(ti), o.phicp, o.slopecp, yi, p)
                qbar, al, n2, n3 = air_data3d_at(
                    C, yi[lx.VEL : lx.VEL + 3], yi[lx.OMG : lx.OMG + 3], yi[1], p, self.wind, *cp
                )
            fx = aero3d(qbar, al, n2, n3, p)[0]
            q = yi[lx.NQ0 : lx.NQ0 + mu]
            T = thrust(ti, p)
            nat, eff = _frequencies(md, T, fx, n)
            tip, mid = md.phi_tip @ q, md.phi_mid @ q
            root = md.root_moment * q
            rows.append(
                [
                    pitch,
                    yaw,
                    roll,
                    math.atan2(n2 * math.sin(al), math.cos(al)),
                    al,
                    md.m1,
                    T,
                    qbar,
                    tip[1],
                    mid[1],
                    tip[2],
                    mid[2],
                    root[:n].sum(),
                    root[n:].sum(),
                    md.x_cm,
                    *nat,
                    *eff,
                ]
            )
        a = np.array(rows).reshape(nt, len(_ROW) + 4 * n)
        r = {k: a[:, j] for j, k in enumerate(_ROW)}
        r["theta1_rad"], r["roll_rad"] = np.unwrap(r["theta1_rad"]), np.unwrap(r["roll_rad"])
        # after the named outputs: 2n natural, then 2n effective frequencies (pitch, yaw)
        nat, eff = a[:, len(_ROW) : len(_ROW) + 2 * n], a[:, len(_ROW) + 2 * n :]
        z = np.zeros(nt)
        ix = lx
        c: dict[str, NDArray[np.float64]] = {
            "t_s": self.t,
            "x_m": y[:, ix.POS],
            "y_m": y[:, ix.POS + 1],
            "theta1_rad": r["theta1_rad"],
            "theta2_rad": y[:, ix.GPITCH],
            "theta1_rate_radps": y[:, ix.OMG + 2],
            "u1_mps": y[:, ix.VEL],
            "u2_mps": y[:, ix.VEL + 1],
            "q1_m": y[:, ix.NQ0] if n > 0 else z,
            "q2_m": y[:, ix.NQ0 + 1] if n > 1 else z,
            "tip_defl_m": r["tip_defl_m"],
            "mid_defl_m": r["mid_defl_m"],
            "mass1_kg": r["mass1_kg"],
            "thrust_N": r["thrust_N"],
            "qbar_Pa": r["qbar_Pa"],
            "alpha_rad": r["alpha_rad"],
            "f1_nat_hz": nat[:, 0] if n else z,
            "f1_eff_hz": eff[:, 0] if n else z,
            "gimbal_torque_Nm": self.torque[:, 1],
            "root_moment_Nm": r["root_moment_Nm"],
            "z_m": y[:, ix.POS + 2],
            "yaw_rad": r["yaw_rad"],
            "roll_rad": r["roll_rad"],
            "u3_mps": y[:, ix.VEL + 2],
            "omega1_radps": y[:, ix.OMG],
            "omega2_radps": y[:, ix.OMG + 1],
            "yaw_gimbal_rad": y[:, ix.GYAW],
            "yaw_gimbal_rate_radps": y[:, ix.GYAWD],
            "theta2_rate_radps": y[:, ix.GPITCHD],
            "yaw_gimbal_torque_Nm": self.torque[:, 0],
            "tip_defl_z_m": r["tip_defl_z_m"],
            "mid_defl_z_m": r["mid_defl_z_m"],
            "root_moment_yaw_Nm": r["root_moment_yaw_Nm"],
            "alpha_total_rad": r["alpha_total_rad"],
            "mass_centre_x_m": r["mass_centre_x_m"],
            "quat0": y[:, ix.QUAT],
            "quat1": y[:, ix.QUAT + 1],
            "quat2": y[:, ix.QUAT + 2],
            "quat3": y[:, ix.QUAT + 3],
        }
        names = lx.state_names(mu, n)
        for k in range(mu):
            c.setdefault(names[lx.NQ0 + k], y[:, ix.NQ0 + k])
            c.setdefault(names[lx.NQ0 + mu + k], y[:, ix.NQ0 + mu + k])
        for k in range(n):
            for tag, off in (("", 0), ("_yaw", n)):
                c[f"f{k + 1}{tag}_nat_hz"] = nat[:, off + k]
                c[f"f{k + 1}{tag}_eff_hz"] = eff[:, off + k]
        self._cols = c
        return c

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self.columns()[name]

    def to_csv(self, path: str | Path) -> Path:
        """Write the columns to CSV atomically (planar columns first, then the 3-D ones)."""
        cols = self.columns()
        first = list(CSV_COLUMNS) + list(CSV_COLUMNS_3D)
        names = first + [k for k in cols if k not in first]
        data = np.column_stack([cols[k] for k in names])
        buf = io.StringIO()
        np.savetxt(buf, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
        return write_atomic(path, buf.getvalue())


def _frequencies(md, T: float, fx: float, n: int) -> tuple[list[float], list[float]]:
    """Clamped natural and thrust-softened frequencies per plane (Hz), each (2n,)."""
    from scipy.linalg import eigh

    nat, eff = [], []
    for pl in (0, 1):
        s = slice(pl * n, (pl + 1) * n)
        K, E = md.K[s, s], md.E[s, s]
        Ke = K - T * md.kg_thrust[s, s] - fx * md.kg_drag[s, s]
        for M, out in ((K, nat), (Ke, eff)):
            lam = eigh(M, E, eigvals_only=True) if n else np.zeros(0)
            out.extend(np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi))
    return nat[:n] + nat[n:], eff[:n] + eff[n:]


def simulate3d(
    vehicle3d: Vehicle3D,
    options: str | ModelOptions = "paper",
    gimbal: str | PrescribedGimbal3D | TorqueGimbal3D = "paper",
    t_end: float = 10.0,
    dt: float = 2e-3,
    integrator: str = "rk4",
    *,
    y0: NDArray[np.float64] | None = None,
    wind_mps: NDArray[np.float64] | tuple[float, float, float] = (0.0, 0.0, 0.0),
    output_dt: float = 0.01,
    modes: str | None = None,
    source: ModalSource | None = None,
    rtol: float = 1e-11,
    atol: float = 1e-10,
    fast: bool = False,
    table_rows: int = FAST_TABLE_ROWS,
) -> Trajectory3D:
    """Simulate one 3-D flight from ``y0`` (default: vertical, at rest at the origin).

    Parameters
    ----------
    vehicle3d : the vehicle (:func:`flexrocket_env.config.load_vehicle`).
    options : ``"paper"``, ``"physical"`` or a :class:`.params.ModelOptions`.
    gimbal : ``"paper"`` (Eqs. 69-70 on the pitch gimbal), ``"zero"``, a
        :class:`PrescribedGimbal3D` (Eqs. 35-53) or a :class:`TorqueGimbal3D` (A1-A6).
    t_end : end time (s).
    dt : RK4 step (s).
    integrator : ``"rk4"`` (fixed step) or ``"reference"`` (solve_ivp DOP853).
    y0 : initial state, layout :mod:`.layout3d`.
    wind_mps : inertial wind (X, Y, Z) (m/s).
    output_dt : output spacing (s).
    modes : modal time variation (``resolve``, ``interpolate``, ``frozen``, ``cantilever``);
        default from the vehicle config.  Ignored if ``source`` is given.
    rtol, atol : tolerances of the reference integrator.
    fast : ``rk4`` only: the fast path (JIT loop, modal data from a table of ``table_rows``
        rows of the source; module docstring), else the verification path.
    table_rows : rows of the fast path's modal table over the burn (>= 2).

    Raises
    ------
    SimulationDiverged
        If the state becomes non-finite or a modal coordinate exceeds the body length.
    """
    opts = model_options(options) if isinstance(options, str) else options
    if isinstance(gimbal, str):
        if gimbal not in ("paper", "zero"):
            raise ValueError(f"gimbal: must be 'paper', 'zero' or a gimbal object, got {gimbal!r}")
        z2 = lambda t: np.zeros(2)  # noqa: E731
        gimbal = (
            gimbal3d_from_planar(paper_gimbal())
            if gimbal == "paper"
            else PrescribedGimbal3D(z2, z2, z2, name="zero")
        )
    if integrator not in ("rk4", "reference"):
        raise ValueError(f"integrator: must be 'rk4' or 'reference', got {integrator!r}")
    if not t_end > 0:
        raise ValueError(f"t_end: must be > 0 s, got {t_end}")
    if not dt > 0:
        raise ValueError(f"dt: must be > 0 s, got {dt}")
    if not isinstance(fast, (bool, np.bool_)):
        raise ValueError(f"fast: must be True or False, got {fast!r}")
    if fast and integrator != "rk4":
        raise ValueError(f"fast: only with integrator 'rk4', got {integrator!r}")
    if isinstance(table_rows, bool) or not isinstance(table_rows, (int, np.integer)):
        raise ValueError(f"table_rows: must be an integer >= 2, got {table_rows!r}")
    if not table_rows >= 2:
        raise ValueError(f"table_rows: must be an integer >= 2, got {table_rows}")
    src = source or modal_source(vehicle3d, opts, method=modes)
    p = lx.pack3d(vehicle3d, opts)
    mu = vehicle3d.n_modes_total
    torque_mode = isinstance(gimbal, TorqueGimbal3D)
    y = lx.initial_state(mu) if y0 is None else np.array(y0, dtype=float)
    if y.shape != (lx.state_size(mu),):
        raise ValueError(f"y0: must have shape ({lx.state_size(mu)},), got {y.shape}")
    if torque_mode and y0 is None:
        y[lx.GYAW : lx.GYAW + 2] = gimbal.angle0
        y[lx.GYAWD : lx.GYAWD + 2] = gimbal.rate0
    mode = lx.MODE_TORQUE if torque_mode else lx.MODE_ACCEL
    ufun = gimbal.torque if torque_mode else gimbal.accel
    wind = np.asarray(wind_mps, dtype=float).reshape(3)

    cuts = {0.0, float(t_end)}
    cuts.update(k for k in getattr(gimbal, "kinks", ()) if 0 < k < t_end)
    if 0 < vehicle3d.propulsion.burn_time_s < t_end:
        cuts.add(vehicle3d.propulsion.burn_time_s)
    cl = sorted(cuts)
    ts, ys, taus = [], [], []
    h_used = 0.0  # the largest step taken (a segment's step is cut to fit its output samples)
    d = np.empty(y.size)
    tq = np.empty(2)
    wall = time.perf_counter()
    n_rhs = 0

    tab = modal_table(src, int(table_rows)) if fast else None
    t_burn = vehicle3d.propulsion.burn_time_s

    def deriv(t: float, yy: NDArray, uu: NDArray, out: NDArray) -> None:
        """Kernel derivative into ``out`` with the modal data of time t; torques into tq."""
        rhs3d(t, yy, p, src.flat(t), mode, uu, wind, out, tq)

    for a, b in zip(cl[:-1], cl[1:]):
        if not torque_mode:  # restart on the profile (rate jumps at kinks, erratum 6)
            y[lx.GYAW : lx.GYAW + 2] = gimbal.angle(a)
            y[lx.GYAWD : lx.GYAWD + 2] = gimbal.rate(a)
        n_out = max(1, math.ceil((b - a) / output_dt - 1e-9))
        t_out = np.linspace(a, b, n_out + 1)
        if integrator == "rk4" and tab is not None:
            m = max(1, math.ceil((b - a) / n_out / dt - 1e-9))
            hs = (b - a) / (n_out * m)
            h_used = max(h_used, hs)
            ns = n_out * m
            ts_ = a + np.arange(ns) * hs  # the verification path's t = a + s hs
            U0, Uh, U1 = (_sample2(ufun, ts_ + c * hs) for c in (0.0, 0.5, 1.0))
            ub = _sample2(ufun, np.array([b]))[0]
            Yseg = np.empty((n_out + 1, y.size))
            Tseg = np.empty((n_out + 1, 2))
            bad = _rk4_table_segment(
                a, b, hs, n_out, m, y, p, tab.flat, t_burn, mode, U0, Uh, U1, ub, wind, Yseg, Tseg
            )
            n_rhs += 4 * (bad if bad >= 0 else ns)
            if bad >= 0:
                raise SimulationDiverged(
                    f"state became non-finite at t = {a + (bad + 1) * hs:.6g} s"
                )
        elif integrator == "rk4":
            m = max(1, math.ceil((b - a) / n_out / dt - 1e-9))
            hs = (b - a) / (n_out * m)
            h_used = max(h_used, hs)
            Yseg = np.empty((n_out + 1, y.size))
            Tseg = np.empty((n_out + 1, 2))
            Yseg[0] = y
            yc = y.copy()
            k1, k2, k3, k4 = (np.empty(y.size) for _ in range(4))
            for s in range(n_out * m):
                t = a + s * hs
                uh = ufun(t + 0.5 * hs)
                deriv(t, yc, ufun(t), k1)
                if s % m == 0:
                    Tseg[s // m] = tq
                deriv(t + 0.5 * hs, yc + 0.5 * hs * k1, uh, k2)
                deriv(t + 0.5 * hs, yc + 0.5 * hs * k2, uh, k3)
                deriv(t + hs, yc + hs * k3, ufun(t + hs), k4)
                n_rhs += 4
                yc = yc + hs / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                if not np.isfinite(yc).all():
                    raise SimulationDiverged(f"state became non-finite at t = {t + hs:.6g} s")
                if (s + 1) % m == 0:
                    Yseg[(s + 1) // m] = yc
            deriv(b, yc, ufun(b), d)
            Tseg[-1] = tq
        else:
            from scipy.integrate import solve_ivp

            def fun(t: float, yy: NDArray) -> NDArray:
                nonlocal n_rhs
                n_rhs += 1
                deriv(t, yy, ufun(t), d)
                return d.copy()

            sol = solve_ivp(fun, (a, b), y, method="DOP853", t_eval=t_out, rtol=rtol, atol=atol)
            if not sol.success or sol.y.shape[1] != t_out.size:
                raise SimulationDiverged(f"reference integration failed on [{a}, {b}] s")
            Yseg = sol.y.T
            Tseg = np.empty((t_out.size, 2))
            for i, (ti, yi) in enumerate(zip(t_out, Yseg)):
                deriv(ti, yi, ufun(ti), d)
                Tseg[i] = tq
        _check_valid(t_out, Yseg, vehicle3d.beam.length_m, mu)
        keep = slice(0, None) if not ts else slice(1, None)
        ts.append(t_out[keep])
        ys.append(Yseg[keep])
        taus.append(Tseg[keep])
        y = Yseg[-1].copy()
    meta = {
        "vehicle": vehicle3d.name,
        "model": to_dict(opts),
        "gimbal": gimbal.name,
        "integrator": integrator,
        "dt_s": dt if integrator == "rk4" else None,
        "dt_max_used_s": h_used if integrator == "rk4" else None,
        "modes": src.method,
        "path": "fast" if fast else "verification",
        "table_rows": int(table_rows) if fast else None,
        "n_modes": mu,
        "t_end_s": t_end,
        "wall_s": time.perf_counter() - wall,
        "n_rhs": n_rhs,
        "n_eigensolves": src.n_solves,
    }
    return Trajectory3D(
        np.concatenate(ts), np.concatenate(ys), np.concatenate(taus), p, src, meta, wind
    )


def _sample2(fn: Vec2Fn, times: NDArray[np.float64]) -> NDArray[np.float64]:
    """``fn`` at every time, (n, 2): one call with the array of times if ``fn`` is vectorised
    (returns (n, 2)), else one call per time."""
    if times.size >= 3:  # (2, 2) or (1, 2) would be ambiguous
        try:
            v = np.asarray(fn(times), dtype=float)
        except (TypeError, ValueError):  # a scalar-only profile
            v = None
        if v is not None and v.shape == (times.size, 2):
            return np.ascontiguousarray(v)
    return np.array([np.asarray(fn(float(t)), dtype=float).reshape(2) for t in times])


@njit
def _rk4_table_segment(
    a: float,
    b: float,
    hs: float,
    n_out: int,
    m: int,
    y: NDArray,
    p: NDArray,
    TAB: NDArray,
    t_burn: float,
    mode: int,
    U0: NDArray,
    Uh: NDArray,
    U1: NDArray,
    ub: NDArray,
    wind: NDArray,
    Yseg: NDArray,
    Tseg: NDArray,
) -> int:
    """The fast path over one segment [a, b]: ``n_out m`` RK4 steps of ``hs`` from ``y``, the
    verification path's arithmetic in the same order, the modal data of time t interpolated
    from ``TAB`` (:func:`.modal_table3d.table_row`, once per distinct stage time), inputs
    ``U0, Uh, U1`` (n_out m, 2) at t, t + hs/2, t + hs and ``ub`` at b.  Fills ``Yseg`` (the
    state every m steps) and ``Tseg`` (the torques there); returns -1, or the index of the
    step whose result was not finite (the rest is not filled)."""
    n = y.size
    mu = int(p[lx.MU3])
    nrows = TAB.shape[0]
    ws = work3d(mu)
    md = np.empty(TAB.shape[1])
    k = np.empty((4, n))
    yc = y.copy()
    tmp = np.empty(n)
    tq = np.empty(2)
    h2, h6 = 0.5 * hs, hs / 6.0
    for j in range(n):
        Yseg[0, j] = yc[j]
    for s in range(n_out * m):
        t = a + s * hs
        jr, f = table_coordinate(t, t_burn, 1.0, nrows)
        table_row(TAB, jr, f, md)
        rhs3d_ws(t, yc, p, md, mode, U0[s], wind, k[0], tq, ws)
        if s % m == 0:
            Tseg[s // m, 0], Tseg[s // m, 1] = tq[0], tq[1]
        th = t + 0.5 * hs
        jr, f = table_coordinate(th, t_burn, 1.0, nrows)
        table_row(TAB, jr, f, md)
        for st in range(1, 3):
            for j in range(n):
                tmp[j] = yc[j] + h2 * k[st - 1, j]
            rhs3d_ws(th, tmp, p, md, mode, Uh[s], wind, k[st], tq, ws)
        for j in range(n):
            tmp[j] = yc[j] + hs * k[2, j]
        jr, f = table_coordinate(t + hs, t_burn, 1.0, nrows)
        table_row(TAB, jr, f, md)
        rhs3d_ws(t + hs, tmp, p, md, mode, U1[s], wind, k[3], tq, ws)
        finite = True
        for j in range(n):
            yc[j] = yc[j] + h6 * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])
            if not math.isfinite(yc[j]):
                finite = False
        if not finite:
            return s
        if (s + 1) % m == 0:
            for j in range(n):
                Yseg[(s + 1) // m, j] = yc[j]
    jr, f = table_coordinate(b, t_burn, 1.0, nrows)
    table_row(TAB, jr, f, md)
    rhs3d_ws(b, yc, p, md, mode, ub, wind, k[0], tq, ws)
    Tseg[n_out, 0], Tseg[n_out, 1] = tq[0], tq[1]
    return -1


def _check_valid(t: NDArray, Y: NDArray, length: float, mu: int) -> None:
    bad = ~np.isfinite(Y).all(axis=1)
    if bad.any():
        raise SimulationDiverged(f"state became non-finite at t = {t[bad.argmax()]:.6g} s")
    if mu:
        q = np.abs(Y[:, lx.NQ0 : lx.NQ0 + mu])
        over = (q > length).any(axis=1)
        if over.any():
            k = int(over.argmax())
            raise SimulationDiverged(
                f"a modal coordinate exceeds the body length at t = {t[k]:.6g} s: the "
                "small-deflection model no longer holds"
            )

"""Gradient tuning of the PID autopilot through the differentiable closed loop (issue 18
item 3): ``flexrocket tune``.

The PID's gain schedule (kp, ki, kd at the breakpoints of ``schedule_burn_fraction``) is
tuned by gradient descent (Adam, :mod:`torch.optim`) on the env's own cost, the sum of the
task's reward terms (tracking, q-alpha, bending, effort; weights from the task constants),
over a batch of dispersed training episodes drawn by the env (seeds disjoint from the
evaluation seeds), in torque or angle mode.  The loop is :func:`flexrocket_env.torchdyn.
closed_loop.rollout` with the project's own :class:`~agents.controllers.pid.PIDController`
running on torch tensors (``ops=TORCH_OPS``): the law is the one the env evaluation flies.

Windows, not whole flights: a 70-s burn at 50 Hz with 4 RK4 substeps is 3500 control steps
of about 20 torch kernel calls each in eager mode, far too slow to differentiate many times
on a shared CPU.  So the hand-tuned PID flies each training episode in the numba env up to
the window starts (by default 20, 30 and 40 s: the climb into max-q at about 34 s, where the
wind and the gust peak), the env's arrays and the controller's integrator and filter states
are taken there, and the torch closed loop flies the candidate gains for ``window_s``
seconds from each start, all windows of all episodes as one batch.  Gradients are truncated
every ``truncate_s`` seconds (the state and the controller state cut from the graph, the
chunk back-propagated at once): this bounds the memory and the bending-mode oscillation of
the adjoint, at the price of the gains' effect carried over a cut.  The parameters are the
logarithms of the gain multipliers (positive gains, well scaled); breakpoints that no window
reaches get no gradient and keep their hand-tuned values.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from agents.controllers.common import Actuator, task_of
from agents.controllers.pid import PIDConfig, PIDController
from flexrocket_env import ENV_ID
from flexrocket_env.dynamics.params import ConfigError, check_fields, config_field, to_dict
from flexrocket_env.torchdyn.closed_loop import TORCH_OPS, Start, rollout

__all__ = [
    "TuneConfig",
    "TuneResult",
    "controller_state",
    "fly_to",
    "torch_pid",
    "tune",
    "window_cost",
]

#: the controller's per-row state: attribute path -> taken from the numpy PID, set on the torch
_STATE = (
    "xi",
    "last_cmd",
    "gyro_filter.s1",
    "gyro_filter.s2",
    "accel_filter.s1",
    "accel_filter.s2",
    "attitude_filter.s1",
    "attitude_filter.s2",
)


@dataclass(frozen=True)
class TuneConfig:
    """Settings of a gradient tuning run (``flexrocket tune``)."""

    action_mode: str = config_field("torque", choices=("torque", "angle"))
    dispersion: str = config_field("dispersed", choices=("off", "nominal", "dispersed"))
    episodes: int = config_field(8, lo=1, hi=256, doc="training episodes per batch")
    seed: int = config_field(
        1_000_000, lo=0, hi=2**62, doc="training episode k uses seed S + k (evaluation: 0 ..)"
    )
    window_starts_s: tuple[float, ...] = config_field(
        (20.0, 30.0, 40.0), lo=0.1, hi=65.0, unit="s", doc="start times of the windows"
    )
    window_s: float = config_field(6.0, lo=0.1, hi=60.0, unit="s", doc="length of a window")
    truncate_s: float = config_field(
        2.0, lo=0.0, hi=60.0, unit="s", doc="truncated backpropagation interval (0: none)"
    )
    iterations: int = config_field(20, lo=0, hi=10_000, doc="Adam steps")
    learning_rate: float = config_field(0.05, lo=0.0, lo_open=True, hi=1.0)
    max_log_change: float = config_field(
        1.0, lo=0.0, lo_open=True, hi=5.0, doc="|log(gain / hand-tuned gain)| bound"
    )
    tune_ki: bool = config_field(True, doc="tune ki too (else kp and kd only)")

    def __post_init__(self) -> None:
        v = self.window_starts_s
        object.__setattr__(
            self, "window_starts_s", tuple(v) if isinstance(v, (list, tuple)) else (v,)
        )
        for f in fields(self):
            x = getattr(self, f.name)
            if f.type == "float" and isinstance(x, int) and not isinstance(x, bool):
                object.__setattr__(self, f.name, float(x))
        check_fields(self, "")
        if list(self.window_starts_s) != sorted(set(self.window_starts_s)):
            raise ConfigError(
                f"window_starts_s: must increase strictly, got {list(self.window_starts_s)}"
            )


def env_kwargs(cfg: TuneConfig) -> dict[str, Any]:
    """The ``FlexRocket-v0`` keywords of the run (the PID's sensors observation)."""
    return {
        "action_mode": cfg.action_mode,
        "dispersion": cfg.dispersion,
        "observation_mode": "sensors",
    }


def _get(obj: Any, path: str) -> Any:
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _set(obj: Any, path: str, value: Any) -> None:
    *head, last = path.split(".")
    for part in head:
        obj = getattr(obj, part)
    setattr(obj, last, value)


def controller_state(ctrl: PIDController, rows: Any = slice(None)) -> dict[str, np.ndarray]:
    """Copies of the per-row state of a numpy PID (integrator, last command, filters)."""
    if ctrl._first[rows].any():
        raise ValueError("controller_state: the controller has not flown a first step")
    return {k: np.array(_get(ctrl, k)[rows], dtype=np.float64) for k in _STATE}


def torch_pid(
    config: PIDConfig,
    actuator: Actuator,
    dt: float,
    state: dict[str, np.ndarray],
    gains: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None,
) -> PIDController:
    """The PID of ``config`` on torch tensors (:data:`TORCH_OPS`), from a numpy PID's
    mid-flight ``state`` (:func:`controller_state`), with the breakpoint gains ``gains``
    (kp, ki, kd tensors; default the config's)."""
    n = state["xi"].shape[0]
    ctrl = PIDController(config, actuator, dt, n, ops=TORCH_OPS)
    for k, v in state.items():
        _set(ctrl, k, torch.as_tensor(v, dtype=torch.float64))
    ctrl._first[:] = False
    if gains is not None:
        ctrl.gain_table = gains
    return ctrl


def detach_state(ctrl: PIDController) -> None:
    """Cut the torch PID's state from the autograd graph (truncated backpropagation)."""
    for k in _STATE:
        _set(ctrl, k, _get(ctrl, k).detach())


def fly_to(
    kw: dict[str, Any], seeds: Sequence[int], starts_s: Sequence[float], config: PIDConfig
) -> tuple[list[Start], list[dict[str, np.ndarray]], np.ndarray, Any]:
    """Fly the episodes ``seeds`` in the numba vector env with the PID ``config`` and take
    the env's arrays and the PID's state at each start time.

    Returns (one :class:`Start` per start, one controller state per start, the task
    constants ``C``, the actuator); rows that ended before a start are left out of it (a
    start keeps the rows alive there).
    """
    n = len(seeds)
    venv = gym.make_vec(
        ENV_ID,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        autoreset_mode=gym.vector.AutoresetMode.DISABLED,
        **kw,
    )
    task = venv.unwrapped.task if hasattr(venv, "unwrapped") else venv.task
    act = Actuator.from_task(task)
    ctrl = PIDController(config, act, task.dt, n)
    obs, _ = venv.reset(seed=[int(s) for s in seeds])
    ctrl.reset()
    core = venv.core
    alive = np.ones(n, dtype=bool)
    out_s, out_c = [], []
    k = 0
    for ts in starts_s:
        k_end = int(round(ts / task.dt))
        while k < k_end:
            a = ctrl.act(obs)
            a[~alive] = 0.0
            obs, _r, term, trunc, _ = venv.step(a)
            alive &= ~(term | trunc)
            k += 1
            if not alive.any():
                break
        rows = np.flatnonzero(alive)
        out_s.append(Start.from_core(core, rows))
        out_c.append(controller_state(ctrl, rows))
    C = np.array(core.C)
    venv.close()
    return out_s, out_c, C, act


def concat_starts(starts: Sequence[Start]) -> Start:
    """One :class:`Start` of all rows of ``starts``."""
    return Start(
        *(np.concatenate([getattr(s, f) for s in starts]) for f in Start.__dataclass_fields__)
    )


def window_cost(
    C: np.ndarray,
    start: Start,
    cstate: dict[str, np.ndarray],
    config: PIDConfig,
    act: Actuator,
    gains: tuple[torch.Tensor, torch.Tensor, torch.Tensor],
    n_steps: int,
    truncate_steps: int = 0,
    backward: bool = False,
    round_obs: bool = True,
) -> tuple[float, dict[str, Any]]:
    """Mean cost per row and step (minus the mean reward-term sum, success term excluded)
    of ``n_steps`` steps of the torch closed loop from ``start`` with the PID ``gains``.

    ``backward``: back-propagate the cost into the gains' leaves (chunk by chunk, state cut
    every ``truncate_steps`` steps); else return the cost tensor as ``info["cost"]``.
    ``round_obs``: as :func:`~flexrocket_env.torchdyn.closed_loop.rollout`.
    """
    ctrl = torch_pid(config, act, act.dt, cstate, gains)
    N = start.Y.shape[0]
    scale = -1.0 / (N * n_steps)
    total = [0.0]

    def chunk(c: torch.Tensor) -> None:
        loss = scale * c.sum()
        total[0] += float(loss.detach())
        if backward:
            loss.backward()
        detach_state(ctrl)

    if backward:
        out = rollout(C, start, ctrl.act, n_steps, truncate_steps, chunk, round_obs)
        return total[0], out
    out = rollout(C, start, ctrl.act, n_steps, truncate_steps, round_obs=round_obs)
    cost = scale * out["terms"].sum()
    out["cost"] = cost
    return float(cost.detach()), out


@dataclass(frozen=True)
class TuneResult:
    """A tuning run: the tuned PID config, the cost history and the figures."""

    config: PIDConfig
    history: tuple[dict[str, float], ...]
    cost_before: float
    cost_after: float
    rows: int
    seconds: float

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        return {
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "rows": self.rows,
            "seconds": self.seconds,
            "history": list(self.history),
            "gains": {k: list(getattr(self.config, k)) for k in ("kp", "ki", "kd")},
        }


def tune(
    cfg: TuneConfig,
    pid: PIDConfig | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> TuneResult:
    """Tune the PID's gain schedule by Adam on the windowed closed-loop cost (module
    docstring); ``progress(iteration, cost)`` after every evaluation."""
    pid = pid or PIDConfig.load()
    t_wall = time.perf_counter()
    kw = env_kwargs(cfg)
    seeds = [cfg.seed + k for k in range(cfg.episodes)]
    starts, cstates, C, act = fly_to(kw, seeds, cfg.window_starts_s, pid)
    start = concat_starts(starts)
    cstate = {k: np.concatenate([c[k] for c in cstates]) for k in cstates[0]}
    dt = act.dt
    n_steps = max(1, int(round(cfg.window_s / dt)))
    trunc = int(round(cfg.truncate_s / dt))
    base = [torch.tensor(getattr(pid, k), dtype=torch.float64) for k in ("kp", "ki", "kd")]
    theta = torch.zeros(3, len(pid.schedule_burn_fraction), dtype=torch.float64, requires_grad=True)
    opt = torch.optim.Adam([theta], lr=cfg.learning_rate)
    mask = torch.ones_like(theta)
    if not cfg.tune_ki:
        mask[1] = 0.0

    def gains() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        th = theta * mask
        return tuple(b * torch.exp(th[i]) for i, b in enumerate(base))  # type: ignore[return-value]

    history: list[dict[str, float]] = []
    best = (math.inf, theta.detach().clone())
    for it in range(cfg.iterations + 1):
        opt.zero_grad()
        last = it == cfg.iterations
        cost, _ = window_cost(
            C, start, cstate, pid, act, gains(), n_steps, trunc, backward=not last
        )
        history.append({"iteration": it, "cost": cost})
        if progress is not None:
            progress(it, cost)
        if cost < best[0]:
            best = (cost, theta.detach().clone())
        if last:
            break
        theta.grad = theta.grad * mask
        opt.step()
        with torch.no_grad():
            theta.clamp_(-cfg.max_log_change, cfg.max_log_change)
    with torch.no_grad():
        theta.copy_(best[1])
        g = [v.detach().numpy() for v in gains()]
    tuned = PIDConfig(
        **{
            **to_dict(pid),
            "kp": tuple(float(round(v, 6)) for v in g[0]),
            "ki": tuple(float(round(v, 6)) for v in g[1]),
            "kd": tuple(float(round(v, 6)) for v in g[2]),
        }
    )
    return TuneResult(
        tuned,
        tuple(history),
        history[0]["cost"],
        best[0],
        start.Y.shape[0],
        time.perf_counter() - t_wall,
    )


#: columns of the margins comparison (:func:`margins_rows`)
MARGIN_COLS = (
    "design",
    "action_mode",
    "time",
    "loop",
    "closed_loop_stable",
    "gm_low_db",
    "gm_high_db",
    "pm_deg",
    "crossover_radps",
    "bending_peak_db",
    "meets_targets",
)


def margins_rows(designs: dict[str, PIDConfig], action_mode: str) -> list[dict[str, Any]]:
    """Gain and phase margins (``flexrocket design``'s table,
    :func:`flexrocket_env.experiments.design.margins_table`) of each named PID config in
    ``action_mode``, rigid and with bending, at the design study's frozen times."""
    # imported here: python-control is only needed for the margins, not for the tuning
    from flexrocket_env.experiments.design import margins_table
    from flexrocket_env.linear import nominal_trajectory

    nom = nominal_trajectory()
    task = task_of({"action_mode": action_mode})
    act = Actuator.from_task(task)
    rows = []
    for name, cfg in designs.items():
        ctrl = PIDController(cfg, act, task.dt)
        for r in margins_table(nom, {("pid", action_mode): ctrl}):
            rows.append({"design": name, **{k: r[k] for k in MARGIN_COLS[1:]}})
    return rows


def margins_markdown(rows: list[dict[str, Any]]) -> str:
    """The rows of :func:`margins_rows` as a markdown table."""

    def f(v: Any) -> str:
        if isinstance(v, float):
            return "-" if not math.isfinite(v) else f"{v:.2f}"
        return str(v)

    lines = ["| " + " | ".join(MARGIN_COLS) + " |", "|" + "---|" * len(MARGIN_COLS)]
    lines += ["| " + " | ".join(f(r[k]) for k in MARGIN_COLS) + " |" for r in rows]
    return "\n".join(lines) + "\n"

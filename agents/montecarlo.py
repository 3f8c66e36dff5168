"""Monte Carlo dispersion campaigns: N seeded flights, local or on a Dask cluster.

A campaign (:class:`Campaign`) flies ``runs`` episodes of ``FlexRocket-v0`` with one
controller.  Run ``i`` draws its parameters from its own generator,
``numpy.random.default_rng(SeedSequence(seed).spawn(runs)[i])`` (equal to
``SeedSequence(seed, spawn_key=(i,))``): first the env seed (sensor noise), then the
parameters of the dispersion definition (:class:`DispersionSpec`, a YAML file) in the order
listed.  The env gets them through ``reset(seed=env_seed, options={"dispersion": params})``.
So a run depends on nothing but the campaign seed and its id: not on the batch it is flown in,
the backend, the number of workers or the order batches finish; :func:`replay` flies it alone.

Runs are flown in batches of ``batch_size`` through the native vector env, the PID vectorised
over the rows (:class:`agents.pid_batch.BatchPID`, equal to the scalar controller) and other
controllers one scalar instance per row.  Batches run on a process pool (``local``) or on a
``dask.distributed`` cluster (``dask``); each finished batch is written at once as one Parquet
file ``runs/part-BBBBBB.parquet`` (temporary file, then rename), so an interrupted campaign
resumes (``resume=True``) with the batches it lacks.  The metrics are those of
:func:`agents.evaluation.run_episode` (a test checks them against it), plus the end state and a
decimated time history (pitch error, root bending moment / limit).

The controller factory and the per-episode metrics come from :mod:`agents.evaluation`
(``make_controller``, ``run_episode``, imported when called), shared with
``flexrocket evaluate``.

Needs the ``mc`` extra (``pip install 'flexrocket[mc]'``: pyarrow; dask[distributed] for the
``dask`` backend); plots need the ``plot`` extra.
"""

from __future__ import annotations

import copy
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from flexrocket_env.config import read_config
from flexrocket_env.dynamics.params import ConfigError, check_fields, config_field
from flexrocket_env.envs.task import DISPERSION_LEVELS, episode_parameter_names, parameter_range

__all__ = [
    "Campaign",
    "Distribution",
    "DispersionSpec",
    "MonteCarloError",
    "load_dispersion",
    "run_parameters",
    "fly_batch",
    "run_campaign",
    "read_results",
    "summarize",
    "wilson_interval",
    "replay",
]

ENV_ID = "flexrocket/FlexRocket-v0"
DISTRIBUTIONS = ("uniform", "normal")
#: keys of a distribution mapping in a dispersion YAML, per distribution
_DIST_KEYS = {
    "uniform": ("distribution", "lo", "hi", "random_sign"),
    "normal": ("distribution", "mean", "sigma", "lo", "hi", "random_sign"),
}
#: load columns of the summary: column -> (label, limit attribute of the task or None)
LOADS = {
    "max_qalpha_Pa_rad": ("max q alpha (Pa rad)", "qalpha_limit_Pa_rad"),
    "max_root_moment_Nm": ("max abs root bending moment (N m)", "bending_limit_Nm"),
    "max_gimbal_deg": ("max abs gimbal angle (deg)", "theta2_limit_deg"),
    "max_gimbal_rate_degps": ("max abs gimbal rate (deg/s)", "rate_limit_degps"),
    "pitch_rms_deg": ("pitch-tracking RMS (deg)", None),
}
P3SIGMA = 99.73


class MonteCarloError(RuntimeError):
    """A campaign cannot run: missing extra, unreachable scheduler, inconsistent results."""


def _require(*modules: str) -> None:
    import importlib

    missing = []
    for m in modules:
        try:
            importlib.import_module(m)
        except ImportError:
            missing.append(m)
    if missing:
        raise MonteCarloError(
            f"Monte Carlo campaigns need the 'mc' extra (missing: {', '.join(missing)}); "
            "install it with: pip install 'flexrocket[mc]'  (dask[distributed], pyarrow)"
        )


# -- dispersion definitions ------------------------------------------------------------------
@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: ``fixed`` (value), ``uniform`` (lo, hi) or ``normal``.

    ``normal`` is truncated to [lo, hi] when bounds are given (inverse-CDF sampling, one
    uniform number per draw).  ``random_sign``: the magnitude is drawn, then the sign.
    """

    name: str
    distribution: str
    lo: float | None = None
    hi: float | None = None
    mean: float | None = None
    sigma: float | None = None
    value: float | None = None
    random_sign: bool = False

    def draw(self, rng: np.random.Generator) -> float:
        """One value from ``rng`` (uniform: 1 number, normal: 1, random_sign: 1 more)."""
        from scipy.special import ndtr, ndtri

        if self.distribution == "fixed":
            assert self.value is not None
            return self.value
        u = float(rng.random())
        if self.distribution == "uniform":
            assert self.lo is not None and self.hi is not None
            x = self.lo + (self.hi - self.lo) * u
        else:
            assert self.mean is not None and self.sigma is not None
            a = 0.0 if self.lo is None else float(ndtr((self.lo - self.mean) / self.sigma))
            b = 1.0 if self.hi is None else float(ndtr((self.hi - self.mean) / self.sigma))
            p = min(max(a + (b - a) * u, 1e-300), 1.0 - 1e-16)
            x = self.mean + self.sigma * float(ndtri(p))
            x = min(
                max(x, -math.inf if self.lo is None else self.lo),
                math.inf if self.hi is None else self.hi,
            )
        if self.random_sign and rng.random() < 0.5:
            x = -x
        return x

    @property
    def support(self) -> tuple[float, float]:
        """(lowest, highest) value the distribution can give."""
        if self.distribution == "fixed":
            assert self.value is not None
            return self.value, self.value
        lo = -math.inf if self.lo is None else self.lo
        hi = math.inf if self.hi is None else self.hi
        if self.random_sign:
            m = max(abs(lo), abs(hi))
            return -m, m
        return lo, hi

    def as_yaml(self) -> Any:
        """The YAML form (a number for fixed)."""
        if self.distribution == "fixed":
            return self.value
        d: dict[str, Any] = {"distribution": self.distribution}
        for k in ("mean", "sigma", "lo", "hi"):
            if getattr(self, k) is not None:
                d[k] = getattr(self, k)
        if self.random_sign:
            d["random_sign"] = True
        return d


def _number(where: str, key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where}: {key}: must be a finite number, got {v!r}")
    return float(v)


def parse_distribution(name: str, data: Any, where: str) -> Distribution:
    """A :class:`Distribution` from its YAML form; errors name the parameter and field."""
    w = f"{where}: parameters.{name}"
    if isinstance(data, bool) or not isinstance(data, (int, float, Mapping)):
        raise ConfigError(
            f"{w}: must be a number (fixed) or a mapping with distribution: "
            f"{' or '.join(DISTRIBUTIONS)}, got {data!r}"
        )
    if not isinstance(data, Mapping):
        d = Distribution(name, "fixed", value=_number(w, "value", data))
    else:
        kind = data.get("distribution")
        if kind not in DISTRIBUTIONS:
            raise ConfigError(
                f"{w}: distribution: {kind!r} is not allowed; allowed: {list(DISTRIBUTIONS)} "
                "(or a plain number for a fixed value)"
            )
        unknown = sorted(set(data) - set(_DIST_KEYS[kind]))
        if unknown:
            raise ConfigError(
                f"{w}: {unknown[0]}: unknown key for a {kind} distribution; allowed: "
                f"{list(_DIST_KEYS[kind])}"
            )
        rs = data.get("random_sign", False)
        if not isinstance(rs, bool):
            raise ConfigError(f"{w}: random_sign: must be true or false, got {rs!r}")
        num = {
            k: _number(w, k, data[k])
            for k in ("lo", "hi", "mean", "sigma")
            if k in data and data[k] is not None
        }
        if kind == "uniform":
            for k in ("lo", "hi"):
                if k not in num:
                    raise ConfigError(f"{w}: {k}: required for a uniform distribution (lo < hi)")
            if not num["lo"] < num["hi"]:
                raise ConfigError(
                    f"{w}: lo, hi: need lo < hi, got lo={num['lo']!r}, hi={num['hi']!r} "
                    "(use a plain number for a fixed value)"
                )
        else:
            for k in ("mean", "sigma"):
                if k not in num:
                    raise ConfigError(f"{w}: {k}: required for a normal distribution")
            if not num["sigma"] > 0.0:
                raise ConfigError(f"{w}: sigma: must be > 0, got {num['sigma']!r}")
            if "lo" in num and "hi" in num and not num["lo"] < num["hi"]:
                raise ConfigError(
                    f"{w}: lo, hi: truncation bounds need lo < hi, got lo={num['lo']!r}, "
                    f"hi={num['hi']!r}"
                )
        d = Distribution(name, kind, random_sign=rs, **num)
    # the support must lie inside the parameter's allowed range
    plo, phi, lo_open = parameter_range(name)
    slo, shi = d.support
    bad_lo = plo is not None and (slo < plo or (lo_open and slo <= plo))
    bad_hi = phi is not None and shi > phi
    if bad_lo or bad_hi:
        br = "(" if lo_open else "["
        hint = (
            " (bound a normal distribution with lo/hi)"
            if math.isinf(slo) or math.isinf(shi)
            else ""
        )
        raise ConfigError(
            f"{w}: values in [{slo:g}, {shi:g}] leave the allowed range {br}{plo}, {phi}]{hint}"
        )
    return d


@dataclass(frozen=True)
class DispersionSpec:
    """A dispersion definition: the env's base level and one distribution per parameter."""

    name: str
    base_level: str = config_field("off", choices=DISPERSION_LEVELS)
    parameters: tuple[Distribution, ...] = ()

    def __post_init__(self) -> None:
        check_fields(self, "")

    def check_modes(self, mu: int) -> None:
        """Every parameter must exist for a vehicle of ``mu`` modes."""
        names = episode_parameter_names(mu)
        for d in self.parameters:
            if d.name not in names:
                raise ConfigError(
                    f"{self.name}: parameters.{d.name}: not a parameter of this vehicle "
                    f"({mu} modes); allowed: {list(names)}"
                )

    def draw(self, rng: np.random.Generator) -> dict[str, float]:
        """All parameters, in the order listed."""
        return {d.name: d.draw(rng) for d in self.parameters}

    def as_yaml(self) -> dict[str, Any]:
        """The YAML form of the definition."""
        return {
            "base_level": self.base_level,
            "parameters": {d.name: d.as_yaml() for d in self.parameters},
        }


def dispersion_from_mapping(data: Any, where: str) -> DispersionSpec:
    """Validate a parsed dispersion YAML into a :class:`DispersionSpec`."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: the top level must be a mapping")
    allowed = ("base_level", "parameters")
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ConfigError(f"{where}: {unknown[0]}: unknown key; allowed keys: {list(allowed)}")
    base = data.get("base_level", "off")
    if base is False:  # YAML 1.1 reads an unquoted off as false
        base = "off"
    if base not in DISPERSION_LEVELS:
        raise ConfigError(
            f"{where}: base_level: {base!r} is not allowed; allowed: {list(DISPERSION_LEVELS)}"
        )
    params = data.get("parameters") or {}
    if not isinstance(params, Mapping):
        raise ConfigError(f"{where}: parameters: must be a mapping of parameter: distribution")
    dists = []
    for k, v in params.items():
        try:
            parameter_range(str(k))
        except ConfigError as e:
            raise ConfigError(f"{where}: parameters.{e}") from None
        dists.append(parse_distribution(str(k), v, where))
    return DispersionSpec(where, base, tuple(dists))


def load_dispersion(name_or_path: str | Path) -> DispersionSpec:
    """A built-in definition (``configs/dispersions/NAME.yaml``, e.g. ``dispersed``) or a path."""
    data, where = read_config(name_or_path, "dispersions")
    return dispersion_from_mapping(data, where)


# -- the campaign ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Campaign:
    """What defines a campaign's results (everything else, e.g. workers, does not)."""

    controller: str = config_field(doc="pid, lqr, zero or the path of an SB3 model")
    runs: int = config_field(lo=1, hi=10**9)
    seed: int = config_field(
        0, lo=0, doc="campaign seed S: run i uses SeedSequence(S).spawn(runs)[i]"
    )
    dispersion: str = config_field("dispersed", doc="built-in dispersion definition or YAML path")
    action_mode: str = config_field("torque", choices=("torque", "angle"))
    vehicle: str = config_field("", doc="env vehicle (empty: the env's default)")
    pid_config: str = config_field("pid", doc="built-in name or YAML path")
    lqr_config: str = config_field("lqr", doc="built-in name or YAML path")
    batch_size: int = config_field(100, lo=1, hi=100000, doc="runs per batch (one vector env)")
    trace_every: int = config_field(25, lo=1, hi=10000, doc="control steps between trace samples")

    def __post_init__(self) -> None:
        for k in ("runs", "seed", "batch_size", "trace_every"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ConfigError(f"{k}: must be a whole number, got {v!r}")
            object.__setattr__(self, k, int(v))
        check_fields(self, "")

    @property
    def n_batches(self) -> int:
        """Number of batches."""
        return -(-self.runs // self.batch_size)

    def batch_runs(self, b: int) -> range:
        """Run ids of batch ``b``."""
        return range(b * self.batch_size, min((b + 1) * self.batch_size, self.runs))


def run_seed_sequence(seed: int, run_id: int) -> np.random.SeedSequence:
    """``SeedSequence(seed).spawn(runs)[run_id]`` without spawning the others."""
    return np.random.SeedSequence(seed, spawn_key=(run_id,))


def run_parameters(seed: int, run_id: int, spec: DispersionSpec) -> tuple[int, dict[str, float]]:
    """(env seed, dispersed parameters) of run ``run_id`` of the campaign with seed ``seed``."""
    rng = np.random.default_rng(run_seed_sequence(seed, run_id))
    env_seed = int(rng.integers(0, 2**63 - 1))
    return env_seed, spec.draw(rng)


def resolve(campaign: Campaign) -> dict[str, Any]:
    """The job description the workers get: campaign, dispersion, env kwargs, controller."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401  (registers the env)
    from agents.evaluation import make_controller

    spec = load_dispersion(campaign.dispersion)
    env_kwargs: dict[str, Any] = {
        "dispersion": spec.base_level,
        "action_mode": campaign.action_mode,
    }
    if campaign.vehicle:
        env_kwargs["vehicle"] = campaign.vehicle
    configs = {"pid": campaign.pid_config, "lqr": campaign.lqr_config}
    _, kw, ctrl_cfg = make_controller(campaign.controller, env_kwargs, configs)
    env = gym.make(ENV_ID, **kw)
    spec.check_modes(env.unwrapped.core.mu)
    task = env.unwrapped.task
    env.close()
    return {
        "campaign": asdict(campaign),
        "dispersion": spec.as_yaml(),
        "dispersion_source": spec.name,
        "env_kwargs": kw,
        "controller": ctrl_cfg,
        "controller_configs": configs,
        "limits": {
            k: getattr(task, k)
            for k in (
                "qalpha_limit_Pa_rad",
                "bending_limit_Nm",
                "theta2_limit_deg",
                "rate_limit_degps",
                "attitude_error_limit_deg",
            )
        },
        "dt_s": task.dt,
    }


def _spec_of(job: Mapping[str, Any]) -> DispersionSpec:
    return dispersion_from_mapping(job["dispersion"], job.get("dispersion_source", "dispersion"))


# -- flying a batch (runs in the workers) ----------------------------------------------------
_WORKER: dict[str, Any] = {}


def _worker_setup(threads: int | None) -> None:
    """Pin numba's thread count (workers are processes: one thread each)."""
    if threads is None:
        return
    try:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    except ImportError:  # pragma: no cover - numba is the fast extra
        pass


def _batch_tools(job: Mapping[str, Any], n: int) -> tuple[Any, Callable, Callable]:
    """(vector env, reset_controller, act) for ``n`` rows, cached per worker process."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from agents.evaluation import make_controller

    key = json.dumps(
        [job["env_kwargs"], job["campaign"]["controller"], job["controller_configs"], n],
        sort_keys=True,
    )
    if key in _WORKER:
        return _WORKER[key]
    kw = job["env_kwargs"]
    env = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    ctrl, _, _ = make_controller(job["campaign"]["controller"], kw, job["controller_configs"])
    if job["campaign"]["controller"] == "pid":
        from .pid_batch import BatchPID

        batch = BatchPID(ctrl.config, ctrl.actuator, ctrl.dt, n)

        def reset() -> None:
            batch.reset()

        def act(obs: NDArray[np.float32], active: NDArray[np.bool_]) -> NDArray[np.float32]:
            return batch.act(obs)

    else:
        if hasattr(ctrl, "check_env"):
            ctrl.check_env(gym.make(ENV_ID, **kw))
        # one instance per row (integrators, filters); SB3 policies are feed-forward (their
        # reset() is empty) and their VecNormalize does not deepcopy, so rows share one,
        # unless it is a residual on a PID (its deepcopy shares the model, copies the PID).
        # Row by row, not one batched predict: a batched matmul may round differently, and a
        # run must not depend on its batch.
        if job["controller"].get("type") == "sb3" and getattr(ctrl, "pid", None) is None:
            ctrls = [ctrl] * n
        else:
            ctrls = [copy.deepcopy(ctrl) for _ in range(n)]

        def reset() -> None:
            for c in ctrls:
                c.reset()

        def act(obs: NDArray[np.float32], active: NDArray[np.bool_]) -> NDArray[np.float32]:
            a = np.zeros((n, 1), dtype=np.float32)
            for i in np.flatnonzero(active):
                a[i] = ctrls[i].act(obs[i], None)
            return a

    _WORKER[key] = (env, reset, act)
    return _WORKER[key]


def fly_batch(job: Mapping[str, Any], b: int, threads: int | None = None) -> dict[str, Any]:
    """Fly batch ``b`` of the campaign ``job`` (:func:`resolve`); one column list per key.

    The metrics are those of :func:`agents.evaluation.run_episode` computed over the rows at
    once in the same operations (the final step included), so a replayed run gives the same
    numbers.
    """
    _worker_setup(threads)
    camp = Campaign(**job["campaign"])
    spec = _spec_of(job)
    ids = list(camp.batch_runs(b))
    n = len(ids)
    drawn = [run_parameters(camp.seed, i, spec) for i in ids]
    env, reset_ctrl, act = _batch_tools(job, n)
    mlim = job["limits"]["bending_limit_Nm"]
    obs, info = env.reset(seed=[s for s, _ in drawn], options={"dispersion": [p for _, p in drawn]})
    reset_ctrl()
    max_steps = env.unwrapped.max_episode_steps or 10**9
    every = camp.trace_every
    n_tr = max_steps // every + 1
    tr_e = np.full((n, n_tr), np.nan, dtype=np.float32)
    tr_m = np.full((n, n_tr), np.nan, dtype=np.float32)
    tr_e[:, 0] = np.degrees(info["pitch_error_rad"])
    tr_m[:, 0] = info["root_moment_Nm"] / mlim
    n_samples = np.ones(n, dtype=np.int64)
    active = np.ones(n, dtype=bool)
    err2 = np.zeros(n)
    steps = np.zeros(n, dtype=np.int64)
    qa, mb, th, rate, ret = (np.zeros(n) for _ in range(5))
    end: dict[str, NDArray] = {}
    end_names = (
        "time_s",
        "altitude_m",
        "speed_mps",
        "downrange_m",
        "theta1_rad",
        "pitch_error_rad",
        "tip_deflection_m",
    )
    for k in end_names:
        end[k] = np.zeros(n)
    reason = np.array([""] * n, dtype=object)
    success = np.zeros(n, dtype=bool)
    k = 0
    while active.any():
        obs, r, te, tr, info = env.step(act(obs, active))
        k += 1
        a = active
        e = info["pitch_error_rad"]
        err2[a] += e[a] * e[a]
        steps[a] += 1
        ret[a] += r[a]
        qa[a] = np.maximum(qa[a], info["qalpha_Pa_rad"][a])
        mb[a] = np.maximum(mb[a], np.abs(info["root_moment_Nm"][a]))
        th[a] = np.maximum(th[a], np.abs(info["theta2_rad"][a]))
        rate[a] = np.maximum(rate[a], np.abs(info["theta2_rate_radps"][a]))
        if k % every == 0:
            j = k // every
            tr_e[a, j] = np.degrees(e[a])
            tr_m[a, j] = info["root_moment_Nm"][a] / mlim
            n_samples[a] = j + 1
        ended = a & (te | tr)
        if ended.any():
            for name in end_names:
                end[name][ended] = info[name][ended]
            reason[ended] = info["termination_reason"][ended]
            success[ended] = info["is_success"][ended]
            active = a & ~ended
    reason = np.array([x or "time_limit" for x in reason], dtype=object)
    cols: dict[str, Any] = {
        "run_id": np.asarray(ids, dtype=np.int64),
        "seed": np.asarray([s for s, _ in drawn], dtype=np.int64),
    }
    for d in spec.parameters:
        cols[d.name] = np.asarray([p[d.name] for _, p in drawn], dtype=np.float64)
    cols.update(
        success=success,
        reason=reason.astype(str),
        t_end_s=end["time_s"],
        steps=steps,
        # math.degrees / math.sqrt row by row: the same floats as run_episode
        pitch_rms_deg=np.array(
            [math.degrees(math.sqrt(err2[i] / max(steps[i], 1))) for i in range(n)]
        ),
        max_qalpha_Pa_rad=qa,
        max_root_moment_Nm=mb,
        max_bending_frac=mb / mlim,
        max_gimbal_deg=np.array([math.degrees(x) for x in th]),
        max_gimbal_rate_degps=np.array([math.degrees(x) for x in rate]),
        ret=ret,
        end_altitude_m=end["altitude_m"],
        end_speed_mps=end["speed_mps"],
        end_downrange_m=end["downrange_m"],
        end_theta1_deg=np.degrees(end["theta1_rad"]),
        end_pitch_error_deg=np.degrees(end["pitch_error_rad"]),
        end_tip_deflection_m=end["tip_deflection_m"],
        trace_pitch_error_deg=[tr_e[i, : n_samples[i]] for i in range(n)],
        trace_bending_frac=[tr_m[i, : n_samples[i]] for i in range(n)],
    )
    return {"batch": b, "columns": cols}


# -- storage ---------------------------------------------------------------------------------
def _part_path(out: Path, b: int) -> Path:
    return out / "runs" / f"part-{b:06d}.parquet"


def _to_table(cols: Mapping[str, Any]) -> Any:
    import pyarrow as pa

    arrays = {}
    for k, v in cols.items():
        if k.startswith("trace_"):
            lens = np.array([len(x) for x in v], dtype=np.int32)
            offsets = np.concatenate([[0], np.cumsum(lens)]).astype(np.int32)
            values = np.concatenate(v).astype(np.float32) if len(v) else np.zeros(0, np.float32)
            arrays[k] = pa.ListArray.from_arrays(pa.array(offsets), pa.array(values))
        else:
            arrays[k] = pa.array(np.asarray(v))
    return pa.table(arrays)


def write_part(out: Path, result: Mapping[str, Any]) -> Path:
    """Write one finished batch atomically (:func:`flexrocket_env.atomic.write_atomic`)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from flexrocket_env.atomic import write_atomic

    buf = pa.BufferOutputStream()
    pq.write_table(_to_table(result["columns"]), buf)
    return write_atomic(_part_path(out, int(result["batch"])), buf.getvalue().to_pybytes())


def done_batches(out: Path) -> set[int]:
    """Batches with a complete part file (temporary files of a crash are ignored)."""
    d = Path(out) / "runs"
    if not d.is_dir():
        return set()
    return {int(p.name[5:11]) for p in d.glob("part-??????.parquet")}


def read_results(out: str | Path, traces: bool = False) -> Any:
    """All finished runs as one pyarrow Table sorted by run_id (traces only if asked).

    Raises :class:`MonteCarloError` on duplicated run ids.
    """
    _require("pyarrow")
    import pyarrow as pa
    import pyarrow.parquet as pq

    d = Path(out) / "runs"
    parts = sorted(d.glob("part-??????.parquet")) if d.is_dir() else []
    tables = []
    for p in parts:
        t = pq.read_table(p)
        if not traces:
            t = t.drop_columns([c for c in t.column_names if c.startswith("trace_")])
        tables.append(t)
    if not tables:
        raise MonteCarloError(f"{out}: no results (runs/part-*.parquet)")
    t = pa.concat_tables(tables)
    t = t.sort_by("run_id")
    ids = t.column("run_id").to_numpy()
    if len(np.unique(ids)) != len(ids):
        raise MonteCarloError(f"{out}: duplicated run ids in runs/")
    return t


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": sys.version.split()[0]}
    for m in (
        "flexrocket",
        "numpy",
        "scipy",
        "gymnasium",
        "numba",
        "dask",
        "distributed",
        "pyarrow",
    ):
        try:
            out[m] = version(m)
        except PackageNotFoundError:
            out[m] = "not installed"
    return out


def _check_resume(out: Path, job: Mapping[str, Any]) -> None:
    cfg = out / "config.yaml"
    if not cfg.is_file():
        raise MonteCarloError(f"{out}: --resume: no config.yaml of a campaign here")
    old = yaml.safe_load(cfg.read_text())
    for k in ("campaign", "dispersion", "env_kwargs", "controller"):
        if old.get(k) != json.loads(json.dumps(job[k])):
            a, b = old.get(k) or {}, job[k]
            diff = (
                sorted(x for x in set(a) | set(b) if a.get(x) != b.get(x))
                if isinstance(a, dict) and isinstance(b, dict)
                else []
            )
            raise MonteCarloError(
                f"{out}: --resume: the campaign differs from the one there ({k}: {diff}); "
                "resume with the same arguments, or use another --out"
            )


# -- running ---------------------------------------------------------------------------------
def _local_executor(workers: int) -> Any:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))


def _dask_client(scheduler: str | None, workers: int, connect_timeout: float) -> tuple[Any, Any]:
    _require("dask", "distributed")
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout=f"{connect_timeout}s"), None
        except (OSError, TimeoutError) as e:
            raise MonteCarloError(
                f"--scheduler {scheduler}: cannot reach the Dask scheduler within "
                f"{connect_timeout:g} s ({type(e).__name__}: {e}); start one with "
                "`dask scheduler` and workers with `dask worker tcp://HOST:8786`"
            ) from None
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=40,
    )
    return Client(cluster), cluster


def run_campaign(
    campaign: Campaign,
    out: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    command: str = "",
    connect_timeout: float = 10.0,
    on_batch: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Fly the campaign's missing batches and write them to ``out/runs``.

    ``workers``: processes (local) or LocalCluster workers (dask), default the CPU count;
    ``workers=1`` with ``local`` flies in this process.  ``on_batch(b)`` is called after batch
    ``b`` is on disk (tests use it to simulate an interrupt).  Returns {"runs_flown",
    "seconds", "runs_per_s", "batches"}.
    """
    _require("pyarrow")
    if backend not in ("local", "dask"):
        raise ConfigError(f"backend: {backend!r} is not allowed; allowed: ['local', 'dask']")
    if scheduler and backend != "dask":
        raise ConfigError("scheduler: only with backend='dask'")
    out = Path(out)
    workers = int(workers or os.cpu_count() or 1)
    if workers < 1:
        raise ConfigError(f"workers: must be >= 1, got {workers}")
    client = cluster = None
    if backend == "dask":  # connect first: an unreachable scheduler fails before any work
        client, cluster = _dask_client(scheduler, workers, connect_timeout)
    try:
        job = resolve(campaign)
        done = done_batches(out)
        if resume:
            _check_resume(out, job)
        elif done:
            raise MonteCarloError(
                f"{out}: has results of a campaign (runs/); pass --resume to finish it, or "
                "use another --out"
            )
        from flexrocket_env.config import write_resolved_config

        write_resolved_config(
            out / "config.yaml", {**job, "command": command, "versions": _versions()}
        )
        todo = [b for b in range(campaign.n_batches) if b not in done]
        total_done = sum(len(campaign.batch_runs(b)) for b in done if b < campaign.n_batches)
        bar = _progress(campaign.runs, total_done) if progress else None
        t0 = time.perf_counter()
        flown = 0

        def finished(res: Mapping[str, Any]) -> None:
            nonlocal flown
            write_part(out, res)
            m = len(res["columns"]["run_id"])
            flown += m
            if bar is not None:
                bar.update(m)
            if on_batch is not None:
                on_batch(int(res["batch"]))

        try:
            if backend == "dask":
                from dask.distributed import as_completed

                futs = [client.submit(fly_batch, job, b, 1, pure=False) for b in todo]
                for fut in as_completed(futs):
                    finished(fut.result())
            elif workers == 1 or len(todo) <= 1:
                for b in todo:
                    finished(fly_batch(job, b))
            else:
                from concurrent.futures import as_completed as cf_completed

                ex = _local_executor(workers)
                futs = [ex.submit(fly_batch, job, b, 1) for b in todo]
                try:
                    with _sigterm_as_interrupt():
                        for fut in cf_completed(futs):
                            finished(fut.result())
                except BaseException:
                    # interrupted: batches on disk stay; stop the workers, do not wait for them
                    ex.shutdown(wait=False, cancel_futures=True)
                    for proc in list((getattr(ex, "_processes", None) or {}).values()):
                        proc.terminate()
                    raise
                ex.shutdown()
        finally:
            if bar is not None:
                bar.close()
        dt = time.perf_counter() - t0
        return {
            "runs_flown": flown,
            "seconds": dt,
            "runs_per_s": flown / dt if dt > 0 else float("nan"),
            "batches": len(todo),
        }
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


class _sigterm_as_interrupt:  # noqa: N801 (a context manager used like a function)
    """Turn SIGTERM into KeyboardInterrupt while the pool runs (main thread only)."""

    def __enter__(self) -> None:
        import signal
        import threading

        self._old = None
        if threading.current_thread() is threading.main_thread():

            def handler(signum: int, frame: Any) -> None:
                raise KeyboardInterrupt(f"signal {signum}")

            self._old = signal.signal(signal.SIGTERM, handler)

    def __exit__(self, *exc: Any) -> None:
        import signal

        if self._old is not None:
            signal.signal(signal.SIGTERM, self._old)


def _progress(total: int, initial: int) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the plot extra
        return None
    return tqdm(
        total=total, initial=initial, desc="montecarlo", unit="run", file=sys.stderr, smoothing=0.1
    )


# -- summary ---------------------------------------------------------------------------------
def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n."""
    if n <= 0:
        raise ValueError("n: must be >= 1")
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def _correlations(t: Any, names: Sequence[str], y: NDArray[np.float64]) -> list[tuple[str, float]]:
    out = []
    for nm in names:
        x = t.column(nm).to_numpy().astype(float)
        for label, v in ((nm, x), (f"|{nm}|", np.abs(x))):
            if label.startswith("|") and (x >= 0).all():
                continue
            if np.std(v) == 0 or np.std(y) == 0:
                continue
            out.append((label, float(np.corrcoef(v, y)[0, 1])))
    out.sort(key=lambda kv: -abs(kv[1]))
    return out


def summarize(out: str | Path, confidence: float = 0.95, plots: bool = True) -> dict[str, Any]:
    """summary.json, summary.md and the plots of the campaign in ``out``; returns the summary."""
    out = Path(out)
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    t = read_results(out, traces=plots)
    n = t.num_rows
    succ = t.column("success").to_numpy(zero_copy_only=False).astype(bool)
    k = int(succ.sum())
    lo, hi = wilson_interval(k, n, confidence)
    limits = cfg["limits"]
    loads = {}
    for col, (label, lim) in LOADS.items():
        v = t.column(col).to_numpy()
        loads[col] = {
            "label": label,
            "mean": float(np.mean(v)),
            "p99_73": float(np.percentile(v, P3SIGMA)),
            "max": float(np.max(v)),
            "limit": None if lim is None else float(limits[lim]),
        }
    reasons: dict[str, int] = {}
    for r in t.column("reason").to_pylist():
        reasons[r] = reasons.get(r, 0) + 1
    spread = [
        nm
        for nm, d in cfg["dispersion"]["parameters"].items()
        if isinstance(d, dict) and nm in t.column_names
    ]
    fail = (~succ).astype(float)
    if 0 < k < n:
        target = "failure"
        corr = _correlations(t, spread, fail)
    else:  # no failures (or no successes): rank by the worst load ratio instead
        target = "max(q alpha / limit, |M_root| / limit)"
        ratio = np.maximum(
            t.column("max_qalpha_Pa_rad").to_numpy() / limits["qalpha_limit_Pa_rad"],
            t.column("max_bending_frac").to_numpy(),
        )
        corr = _correlations(t, spread, ratio)
    summary = {
        "runs": n,
        "expected_runs": cfg["campaign"]["runs"],
        "successes": k,
        "success_probability": k / n,
        "confidence": confidence,
        "wilson_interval": [lo, hi],
        "loads": loads,
        "termination_reasons": dict(sorted(reasons.items())),
        "correlation_target": target,
        "correlations": [{"parameter": a, "r": b} for a, b in corr],
    }
    files = {"summary.json": json.dumps(summary, indent=2).encode()}
    files["summary.md"] = _summary_md(summary, cfg).encode()
    if plots:
        files.update(_plots(t, summary, cfg))
    from flexrocket_env.atomic import write_atomic

    for name in sorted(files, key=lambda s: s.startswith("summary")):
        write_atomic(out / name, files[name])
    return summary


def _summary_md(s: Mapping[str, Any], cfg: Mapping[str, Any]) -> str:
    c = cfg["campaign"]
    lo, hi = s["wilson_interval"]
    lines = [
        "# flexrocket montecarlo",
        "",
        f"Command: `{cfg.get('command', '')}`",
        "",
        f"Controller `{c['controller']}`, {s['runs']} runs (of {s['expected_runs']}), campaign "
        f"seed {c['seed']}, dispersion `{c['dispersion']}` (base level "
        f"`{cfg['dispersion']['base_level']}`), action mode `{c['action_mode']}`.",
        "",
        f"**Success probability** {s['success_probability']:.4f} ({s['successes']}/{s['runs']}), "
        f"{100 * s['confidence']:g} % Wilson interval [{lo:.4f}, {hi:.4f}].",
        "",
        "Termination: " + ", ".join(f"{k} {v}" for k, v in s["termination_reasons"].items()),
        "",
        "| load | mean | P99.73 | max | limit |",
        "|---|---|---|---|---|",
    ]
    for v in s["loads"].values():
        lim = "" if v["limit"] is None else f"{v['limit']:.4g}"
        lines.append(
            f"| {v['label']} | {v['mean']:.4g} | {v['p99_73']:.4g} | {v['max']:.4g} | {lim} |"
        )
    lines += ["", f"Parameters most correlated with {s['correlation_target']} (Pearson r):", ""]
    lines += [f"- `{d['parameter']}`: {d['r']:+.3f}" for d in s["correlations"][:6]] or ["- none"]
    lines += [
        "",
        "Plots: loads_hist.png, envelope.png, scatter.png.  Data: runs/part-*.parquet "
        "(one row per run); config.yaml (resolved campaign).",
        "",
    ]
    return "\n".join(lines)


def _png(fig: Any) -> bytes:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def _plots(t: Any, s: Mapping[str, Any], cfg: Mapping[str, Any]) -> dict[str, bytes]:
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - the plot extra
        return {}
    files = {}
    succ = t.column("success").to_numpy(zero_copy_only=False).astype(bool)
    # histograms of the loads with their limits
    fig = Figure(figsize=(11, 6), constrained_layout=True)
    FigureCanvasAgg(fig)
    axs = fig.subplots(2, 3).ravel()
    for ax, (col, v) in zip(axs, s["loads"].items()):
        x = t.column(col).to_numpy()
        ax.hist(x, bins=50, color="C0", alpha=0.8)
        ax.axvline(v["p99_73"], color="C1", ls="--", label="P99.73")
        if v["limit"] is not None:
            ax.axvline(v["limit"], color="r", label="limit")
        ax.set_xlabel(v["label"])
        ax.legend(fontsize=7)
    axs[-1].axis("off")
    fig.suptitle(f"{s['runs']} runs: loads")
    files["loads_hist.png"] = _png(fig)
    # envelope of pitch error and bending over time
    dt = cfg["dt_s"] * cfg["campaign"]["trace_every"]
    fig = Figure(figsize=(9, 6), constrained_layout=True)
    FigureCanvasAgg(fig)
    axs = fig.subplots(2, 1, sharex=True)
    for ax, col, label, lim in (
        (
            axs[0],
            "trace_pitch_error_deg",
            "pitch error (deg)",
            cfg["limits"]["attitude_error_limit_deg"],
        ),
        (axs[1], "trace_bending_frac", "root bending moment / limit", 1.0),
    ):
        tr = t.column(col).to_pylist()
        m = max(len(x) for x in tr)
        a = np.full((len(tr), m), np.nan)
        for i, x in enumerate(tr):
            a[i, : len(x)] = x
        tt = np.arange(m) * dt
        alive = np.isfinite(a).any(axis=0)
        q = np.nanpercentile(a[:, alive], [0.135, 50, 99.865], axis=0)
        ax.fill_between(
            tt[alive],
            np.nanmin(a[:, alive], 0),
            np.nanmax(a[:, alive], 0),
            color="C0",
            alpha=0.15,
            label="min-max",
        )
        ax.fill_between(tt[alive], q[0], q[2], color="C0", alpha=0.35, label="P0.135-P99.865")
        ax.plot(tt[alive], q[1], "C0", label="median")
        for sgn in (-1, 1):
            ax.axhline(sgn * lim, color="r", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axs[0].legend(fontsize=7, loc="upper right")
    axs[1].set_xlabel("time (s)")
    fig.suptitle(f"envelope over {s['runs']} runs")
    files["envelope.png"] = _png(fig)
    # the two most influential parameters, coloured by outcome
    names = [d["parameter"] for d in s["correlations"]]
    picked: list[str] = []
    for nm in names:
        base = nm.strip("|")
        if base not in [p.strip("|") for p in picked]:
            picked.append(nm)
        if len(picked) == 2:
            break
    if len(picked) == 2:
        fig = Figure(figsize=(6, 5), constrained_layout=True)
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        xs = [t.column(p.strip("|")).to_numpy() for p in picked]
        xs = [np.abs(x) if p.startswith("|") else x for x, p in zip(xs, picked)]
        ax.scatter(xs[0][succ], xs[1][succ], s=4, c="C2", label="success", alpha=0.6)
        ax.scatter(xs[0][~succ], xs[1][~succ], s=8, c="C3", label="failure")
        ax.set_xlabel(picked[0])
        ax.set_ylabel(picked[1])
        ax.legend()
        ax.set_title(f"most correlated with {s['correlation_target']}", fontsize=9)
        files["scatter.png"] = _png(fig)
    return files


# -- replay ----------------------------------------------------------------------------------
def replay(out: str | Path, run_id: int) -> dict[str, Any]:
    """Fly run ``run_id`` of the campaign in ``out`` alone (single env, scalar controller).

    Writes ``out/replay/run_IIIIII.csv`` (full trajectory) and ``.png``; returns {"result":
    the :class:`agents.evaluation.EpisodeResult`, "stored": the stored row or None,
    "matches": whether the metrics equal the stored ones, "paths": files written}.
    """
    import csv
    import io

    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from agents.evaluation import Summary, episode_figure, make_controller, run_episode
    from flexrocket_env.atomic import write_atomic

    out = Path(out)
    try:
        cfg = yaml.safe_load((out / "config.yaml").read_text())
    except OSError as e:
        raise MonteCarloError(f"{out}: no config.yaml of a campaign ({e.strerror})") from None
    camp = Campaign(**cfg["campaign"])
    if not 0 <= run_id < camp.runs:
        raise ConfigError(f"run_id: {run_id} is out of range, allowed [0, {camp.runs - 1}]")
    spec = _spec_of(cfg)
    env_seed, params = run_parameters(camp.seed, run_id, spec)
    kw = cfg["env_kwargs"]
    ctrl, _, _ = make_controller(camp.controller, kw, cfg["controller_configs"])
    env = _WithEpisode(gym.make(ENV_ID, **kw), params)
    res = run_episode(env, ctrl, env_seed, record=True)
    env.close()
    stored = None
    try:
        t = read_results(out)
        rows = t.filter(np.asarray(t.column("run_id").to_numpy() == run_id)).to_pylist()
        stored = rows[0] if rows else None
    except MonteCarloError:
        pass
    matches = None
    if stored is not None:
        matches = (
            stored["seed"] == env_seed
            and stored["success"] == res.success
            and stored["reason"] == res.reason
            and all(
                stored[k] == getattr(res, k)
                for k in (
                    "t_end_s",
                    "pitch_rms_deg",
                    "max_qalpha_Pa_rad",
                    "max_bending_frac",
                    "max_gimbal_deg",
                    "max_gimbal_rate_degps",
                )
            )
            and stored["ret"] == res.ret
        )
    d = out / "replay"
    d.mkdir(parents=True, exist_ok=True)
    assert res.trace is not None
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = list(res.trace)
    w.writerow(cols)
    for row in zip(*(res.trace[c] for c in cols)):
        w.writerow([f"{v:.10g}" for v in row])
    base = d / f"run_{run_id:06d}"
    label = f"run {run_id} ({camp.controller})"
    write_atomic(base.with_suffix(".csv"), buf.getvalue().encode())
    paths = [base.with_suffix(".csv")]
    try:
        png = episode_figure(Summary(label, [res]))
        write_atomic(base.with_suffix(".png"), png)
        paths.append(base.with_suffix(".png"))
    except ImportError:  # pragma: no cover - the plot extra
        pass
    meta = {"run_id": run_id, "env_seed": env_seed, "parameters": params, "matches_stored": matches}
    write_atomic(base.with_suffix(".yaml"), yaml.safe_dump(meta, sort_keys=False).encode())
    paths.append(base.with_suffix(".yaml"))
    return {
        "result": res,
        "stored": stored,
        "matches": matches,
        "paths": paths,
        "parameters": params,
    }


class _WithEpisode:
    """Env wrapper whose ``reset`` passes the run's parameters as ``options["dispersion"]``."""

    def __init__(self, env: Any, params: Mapping[str, float]) -> None:
        self.env, self._params = env, dict(params)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        return self.env.reset(seed=seed, options={**(options or {}), "dispersion": self._params})

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)


def campaign_fields() -> list[str]:
    """Field names of :class:`Campaign` (for the resolved config)."""
    return [f.name for f in fields(Campaign)]

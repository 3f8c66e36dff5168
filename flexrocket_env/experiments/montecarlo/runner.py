"""Flying a campaign: the job description, one batch on a vector env, local or Dask.

Runs are flown in batches of ``batch_size`` through the native vector env by the one episode
loop :func:`agents.rollout.rollout`, with the controller built by name for the batch's rows
(:func:`agents.controllers.registry.make_controller`; every controller is batch-first and its
rows are independent, so a run does not depend on its batch).  Batches run in this process, on
a process pool (``local``) or on a ``dask.distributed`` cluster (``dask``); each finished
batch goes to disk at once (:mod:`.store`).  The metrics are those of
:func:`agents.evaluation.run_episode` (the same observer), plus the end state and a decimated
time history (pitch error, root bending moment / limit).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from agents.controllers.registry import make_controller
from agents.rollout import EpisodeMetrics, InfoTrace, rollout
from flexrocket_env import ENV_ID
from flexrocket_env.config import write_resolved_config
from flexrocket_env.dynamics.params import ConfigError

from .errors import MonteCarloError, require
from .spec import Campaign, DispersionSpec, dispersion_from_mapping, load_dispersion, run_parameters
from .store import check_resume, done_batches, versions, write_part

__all__ = ["END_NAMES", "fly_batch", "resolve", "run_campaign"]

#: ``info`` entries kept of every run's last step (the end state)
END_NAMES = (
    "time_s",
    "altitude_m",
    "speed_mps",
    "downrange_m",
    "theta1_rad",
    "pitch_error_rad",
    "tip_deflection_m",
)


def resolve(campaign: Campaign) -> dict[str, Any]:
    """The job description the workers get: campaign, dispersion, env kwargs, controller."""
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


def spec_of(job: Mapping[str, Any]) -> DispersionSpec:
    """The dispersion definition of a job (or of a campaign's config.yaml)."""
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


def _batch_tools(job: Mapping[str, Any], n: int) -> tuple[Any, Any]:
    """(vector env, controller) for ``n`` rows, cached per worker process."""
    key = json.dumps(
        [job["env_kwargs"], job["campaign"]["controller"], job["controller_configs"], n],
        sort_keys=True,
    )
    if key not in _WORKER:
        kw = job["env_kwargs"]
        env = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)
        name, configs = job["campaign"]["controller"], job["controller_configs"]
        ctrl, _, _ = make_controller(name, kw, configs, n=n)
        if hasattr(ctrl, "check_env"):
            ctrl.check_env(env)
        _WORKER[key] = (env, ctrl)
    return _WORKER[key]


class _EndState:
    """The ``info`` entries of :data:`END_NAMES` at each run's last step."""

    def __init__(self, n: int) -> None:
        self.values = {k: np.zeros(n) for k in END_NAMES}

    def start(self, info: Mapping[str, Any]) -> None:
        """Nothing at the reset."""

    def step(self, k: int, info: Mapping[str, Any], active: NDArray[np.bool_]) -> None:
        """Nothing during the flight."""

    def end(self, ended: NDArray[np.bool_], info: Mapping[str, Any]) -> None:
        """Keep the ended runs' end state."""
        for name in END_NAMES:
            self.values[name][ended] = info[name][ended]


def fly_batch(job: Mapping[str, Any], b: int, threads: int | None = None) -> dict[str, Any]:
    """Fly batch ``b`` of the campaign ``job`` (:func:`resolve`); one column list per key.

    The metrics are those of :func:`agents.evaluation.run_episode` (the same
    :class:`agents.rollout.EpisodeMetrics` over the rows), so a replayed run gives the same
    numbers.
    """
    _worker_setup(threads)
    camp = Campaign(**job["campaign"])
    spec = spec_of(job)
    ids = list(camp.batch_runs(b))
    n = len(ids)
    drawn = [run_parameters(camp.seed, i, spec) for i in ids]
    env, ctrl = _batch_tools(job, n)
    mlim = job["limits"]["bending_limit_Nm"]
    metrics, end = EpisodeMetrics(n), _EndState(n)
    trace = InfoTrace(("pitch_error_rad", "root_moment_Nm"), every=camp.trace_every)
    options = {"dispersion": [p for _, p in drawn]}
    ep = rollout(env, ctrl, [s for s, _ in drawn], options=options, observers=[metrics, trace, end])
    traces = [trace.trace(i) for i in range(n)]
    e = end.values
    cols: dict[str, Any] = {
        "run_id": np.asarray(ids, dtype=np.int64),
        "seed": np.asarray([s for s, _ in drawn], dtype=np.int64),
    }
    for d in spec.parameters:
        cols[d.name] = np.asarray([p[d.name] for _, p in drawn], dtype=np.float64)
    mb = metrics.max_root_moment_Nm
    cols.update(
        success=ep.success,
        reason=ep.reason.astype(str),
        t_end_s=e["time_s"],
        steps=ep.steps,
        pitch_rms_deg=metrics.pitch_rms_deg,
        max_qalpha_Pa_rad=metrics.max_qalpha_Pa_rad,
        max_root_moment_Nm=mb,
        max_bending_frac=mb / mlim,
        max_gimbal_deg=metrics.max_gimbal_deg,
        max_gimbal_rate_degps=metrics.max_gimbal_rate_degps,
        ret=ep.returns,
        end_altitude_m=e["altitude_m"],
        end_speed_mps=e["speed_mps"],
        end_downrange_m=e["downrange_m"],
        end_theta1_deg=np.degrees(e["theta1_rad"]),
        end_pitch_error_deg=np.degrees(e["pitch_error_rad"]),
        end_tip_deflection_m=e["tip_deflection_m"],
        trace_pitch_error_deg=[np.degrees(t["pitch_error_rad"]).astype(np.float32) for t in traces],
        trace_bending_frac=[(t["root_moment_Nm"] / mlim).astype(np.float32) for t in traces],
    )
    return {"batch": b, "columns": cols}


# -- running ---------------------------------------------------------------------------------
def _local_executor(workers: int) -> Any:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))


def _dask_client(scheduler: str | None, workers: int, connect_timeout: float) -> tuple[Any, Any]:
    require("dask", "distributed")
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
    require("pyarrow")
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
            check_resume(out, job)
        elif done:
            raise MonteCarloError(
                f"{out}: has results of a campaign (runs/); pass --resume to finish it, or "
                "use another --out"
            )
        write_resolved_config(
            out / "config.yaml", {**job, "command": command, "versions": versions()}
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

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

import ctypes
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml
from numpy.typing import NDArray

from agents.controllers.registry import make_controller
from agents.rollout import EpisodeMetrics, InfoTrace, rollout
from flexrocket_env import ENV_ID
from flexrocket_env.config import write_resolved_config
from flexrocket_env.dynamics.params import ConfigError

from .errors import MonteCarloError, require
from .spec import Campaign, DispersionSpec, dispersion_from_mapping, load_dispersion, run_parameters
from .store import (
    campaign_diff,
    campaign_lock,
    check_store,
    config_hash,
    discard_store,
    done_batches,
    load_manifest,
    new_manifest,
    reject_parts,
    versions,
    write_manifest,
    write_part,
)

__all__ = ["END_NAMES", "die_with_parent", "fly_batch", "resolve", "run_campaign"]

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

    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp.get_context("spawn"),
        initializer=die_with_parent,
        initargs=(os.getpid(),),
    )


#: seconds between the parent checks of a pool worker's watchdog thread
WATCHDOG_PERIOD_S = 0.5
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def die_with_parent(parent_pid: int) -> None:
    """Pool worker initialiser: end this process when ``parent_pid`` ends, however it ends.

    On Linux the kernel sends SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``, called
    through ctypes; the local pool's workers are started by the main thread, whose end is the
    process's).  Everywhere, a daemon thread also checks every :data:`WATCHDOG_PERIOD_S` that
    the parent is still ours (a dead parent's children are adopted, so ``getppid`` changes)
    and exits at once if not.  A parent that died before this call is caught by the first
    check.  (Dask's worker processes already exit when their nanny's pipe closes,
    ``distributed.process.AsyncProcess``.)
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl: the watchdog
            pass
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_PERIOD_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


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
    force: bool = False,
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
        with campaign_lock(out, command):
            return _fly(
                job,
                campaign,
                out,
                backend,
                workers,
                client,
                resume,
                force,
                progress,
                command,
                on_batch,
            )
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def _open_store(
    job: Mapping[str, Any], out: Path, resume: bool, force: bool
) -> tuple[dict[str, Any], set[int]]:
    """Check the folder's store against the campaign (lock held); (manifest, good batches).

    One campaign per folder (config hash); without ``resume`` a folder with results is
    refused, with it every part is checked and the bad ones are moved aside to be re-flown;
    ``force`` discards another campaign's (or this one's) results instead.
    """
    h = config_hash(job)
    has_cfg = (out / "config.yaml").is_file()
    for tmp in (out / "runs").glob(".part-*"):  # a writer killed mid-part (the lock is ours)
        tmp.unlink(missing_ok=True)
    try:
        man = load_manifest(out)
    except MonteCarloError:
        if not force:
            raise
        man = None
    old_cfg: dict[str, Any] | None = None
    if has_cfg:
        try:
            old_cfg = yaml.safe_load((out / "config.yaml").read_text())
        except yaml.YAMLError:
            old_cfg = None
    old_hash = man["config_sha256"] if man else (config_hash(old_cfg) if old_cfg else None)
    has_parts = bool(done_batches(out)) or bool(list((out / "runs").glob("part-*.parquet")))
    if resume and old_hash is None and not force:
        raise MonteCarloError(f"{out}: --resume: no config.yaml of a campaign here")
    if old_hash is not None and old_hash != h:
        if not force:
            diff = campaign_diff(old_cfg, job) if isinstance(old_cfg, dict) else "config.yaml"
            raise MonteCarloError(
                f"{out}: holds another campaign; the campaign differs from the one there "
                f"({diff}; config hash {h[:12]} != {old_hash[:12]}); use the same arguments "
                "with --resume, another --out, or --force to discard its results"
            )
        print(f"{out}: --force: discarding the results of another campaign", file=sys.stderr)
        discard_store(out)
        man = None
    elif has_parts and not resume:
        if not force:
            raise MonteCarloError(
                f"{out}: has results of a campaign (runs/); pass --resume to finish it, "
                "--force to fly it again, or use another --out"
            )
        print(f"{out}: --force: discarding the results there", file=sys.stderr)
        discard_store(out)
        man = None
    if man is None or man["config_sha256"] != h:
        man = new_manifest(job)
    check = check_store(out, man)
    if check.problems:
        reject_parts(out, check, man)
    return man, check.good


def _fly(
    job: Mapping[str, Any],
    campaign: Campaign,
    out: Path,
    backend: str,
    workers: int,
    client: Any,
    resume: bool,
    force: bool,
    progress: bool,
    command: str,
    on_batch: Callable[[int], None] | None,
) -> dict[str, Any]:
    """Fly the missing batches (the folder lock is held)."""
    man, done = _open_store(job, out, resume, force)
    write_resolved_config(out / "config.yaml", {**job, "command": command, "versions": versions()})
    write_manifest(out, man)
    todo = [b for b in range(campaign.n_batches) if b not in done]
    total_done = sum(len(campaign.batch_runs(b)) for b in done if b < campaign.n_batches)
    bar = _progress(campaign.runs, total_done) if progress else None
    t0 = time.perf_counter()
    flown = 0

    def finished(res: Mapping[str, Any]) -> None:
        nonlocal flown
        write_part(out, res, man)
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


class _sigterm_as_interrupt:  # noqa: N801 (a context manager used like a function)
    """Turn SIGTERM into KeyboardInterrupt while the pool runs (main thread only)."""

    def __enter__(self) -> None:
        self._old = None
        if threading.current_thread() is threading.main_thread():

            def handler(signum: int, frame: Any) -> None:
                raise KeyboardInterrupt(f"signal {signum}")

            self._old = signal.signal(signal.SIGTERM, handler)

    def __exit__(self, *exc: Any) -> None:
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

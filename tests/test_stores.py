"""Result stores (issue 14 item 3): the folder lock, the campaign manifest and its checks on
resume / replay / summary, pool workers ending with their parent, and ``train --resume``
verifying checkpoints (written atomically) before it changes anything."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from flexrocket_env.folderlock import FolderBusyError, FolderLock

pytest.importorskip("pyarrow", reason="the mc extra (pyarrow) is not installed")
mc = pytest.importorskip("flexrocket_env.experiments.montecarlo")

ROOT = Path(__file__).resolve().parents[1]
#: tests/test_train.py's tiny PPO
PPO_FAST = [
    "residual=null",
    "n_steps=250",
    "batch_size=250",
    "n_epochs=2",
    "eval_freq=1000",
    "n_eval_episodes=2",
    "checkpoint_freq=500",
    "policy_kwargs.net_arch=[16,16]",
]
#: a short campaign: the zero controller loses the rocket within seconds of flight
CAMP = mc.Campaign("zero", 6, seed=1, batch_size=2)


def _fly(out, camp=CAMP, **kw):
    return mc.run_campaign(camp, out, workers=1, progress=False, **kw)


def _tree(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _cli(*args):
    from flexrocket_env.cli.montecarlo import main

    return main([str(a) for a in args])


def _holder(folder: Path) -> subprocess.Popen:
    """A process holding the folder's lock until killed (prints 'locked' once it has it)."""
    code = textwrap.dedent(
        f"""
        import sys, time
        from flexrocket_env.folderlock import FolderLock
        FolderLock({str(folder)!r}, command="holder").acquire()
        print("locked", flush=True)
        time.sleep(120)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "locked"
    return p


# -- the lock ---------------------------------------------------------------------------------
def test_second_writer_refused_and_a_dead_holders_lock_taken_over(tmp_path, capsys):
    out = tmp_path / "mc"
    holder = _holder(out)
    try:
        with pytest.raises(
            mc.MonteCarloError, match=rf"in use by another writer, pid {holder.pid}"
        ):
            _fly(out)
        assert _cli("--controller", "zero", "--runs", 2, "--out", out, "--quiet") == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"pid {holder.pid}" in err[0] and "holder" in err[0]
        assert not (out / "config.yaml").exists()  # the refused writer wrote nothing
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # killed while holding it: the kernel dropped the flock, the file says who it was
    assert json.loads((out / ".lock").read_text())["pid"] == holder.pid
    _fly(out)
    err = capsys.readouterr().err
    assert f"taking over the stale lock of pid {holder.pid}" in err and "no longer running" in err
    assert not (out / ".lock").exists()  # released at the end


def test_lock_is_reentrant_and_a_stale_file_of_an_unknown_pid_is_taken_over(tmp_path, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / ".lock").write_text(json.dumps({"pid": dead.pid, "host": os.uname().nodename}))
    with FolderLock(tmp_path) as a:
        assert a.stale is not None and f"pid {dead.pid}" in a.stale
        with FolderLock(tmp_path) as b:  # the same process: re-entrant
            assert b.stale is None
        assert (tmp_path / ".lock").is_file()  # still held by the outer one
    assert not (tmp_path / ".lock").exists()
    assert "taking over the stale lock" in capsys.readouterr().err
    holder = _holder(tmp_path)
    try:
        with pytest.raises(FolderBusyError, match="in use by another writer"):
            FolderLock(tmp_path).acquire()
    finally:
        holder.kill()
        holder.wait()


# -- the manifest -----------------------------------------------------------------------------
def test_manifest_records_rows_and_sha256(tmp_path):
    out = tmp_path / "mc"
    _fly(out)
    man = json.loads((out / "manifest.json").read_text())
    assert man["format"] == "flexrocket-montecarlo-manifest" and man["version"] == 1
    cfg, _ = mc.store.load_campaign_config(out)
    assert man["config_sha256"] == mc.config_hash(cfg) == mc.config_hash(mc.resolve(CAMP))
    assert sorted(man["parts"]) == [f"part-{b:06d}.parquet" for b in range(3)]
    for name, e in man["parts"].items():
        data = (out / "runs" / name).read_bytes()
        assert e["rows"] == 2 and e["bytes"] == len(data)
        assert e["sha256"] == hashlib.sha256(data).hexdigest()
    assert mc.read_results(out).num_rows == 6
    assert not list(out.glob(".*")) and not list((out / "runs").glob(".*"))


def test_truncated_part_is_reported_and_reflown_on_resume(tmp_path, capsys):
    out = tmp_path / "mc"
    _fly(out)
    full = mc.read_results(out, traces=True)
    part = out / "runs" / "part-000001.parquet"
    part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])
    for call in (lambda: mc.read_results(out), lambda: mc.summarize(out, plots=False)):
        with pytest.raises(mc.MonteCarloError, match=r"runs/part-000001.parquet: \d+ bytes"):
            call()
    assert _cli("--replay", out, 0) == 1  # the store is checked before the replay
    assert "part-000001.parquet" in capsys.readouterr().err
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("part-*")}
    stats = _fly(out, resume=True)
    assert stats["runs_flown"] == 2 and stats["batches"] == 1
    err = capsys.readouterr().err
    assert "runs/part-000001.parquet" in err and "re-flying batch 1" in err
    assert (out / "runs" / "part-000000.parquet").stat().st_mtime_ns == before[
        "part-000000.parquet"
    ]
    assert len(list((out / "rejected").glob("part-000001.parquet.*"))) == 1  # kept aside
    assert mc.read_results(out, traces=True).equals(full)


def test_edited_part_is_reported(tmp_path, capsys):
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    out = tmp_path / "mc"
    _fly(out)
    full = mc.read_results(out)
    # a byte flipped inside the data (same size): the sha256 tells
    p0 = out / "runs" / "part-000000.parquet"
    raw = bytearray(p0.read_bytes())
    raw[len(raw) // 3] ^= 0x01
    p0.write_bytes(bytes(raw))
    with pytest.raises(mc.MonteCarloError, match=r"part-000000.parquet: sha256 differs"):
        mc.read_results(out)
    # a part rewritten by pyarrow with one success flipped: a valid file, not the one flown
    p2 = out / "runs" / "part-000002.parquet"
    t = pq.read_table(p2)
    t = t.set_column(t.column_names.index("success"), "success", pc.invert(t.column("success")))
    pq.write_table(t, p2)
    with pytest.raises(mc.MonteCarloError, match=r"part-000000.parquet.*\(and 1 more\)"):
        mc.read_results(out)
    # a part no manifest vouches for (copied in from elsewhere)
    (out / "runs" / "part-000009.parquet").write_bytes(p2.read_bytes())
    check = mc.check_store(out, mc.load_manifest(out))
    assert [name for name, _, _ in check.problems] == [
        "part-000000.parquet",
        "part-000002.parquet",
        "part-000009.parquet",
    ]
    assert check.good == {1} and "not listed in manifest.json" in check.lines()[2]
    assert _fly(out, resume=True)["runs_flown"] == 4
    assert mc.read_results(out).equals(full)


def test_two_campaigns_in_one_folder_are_refused_unless_force(tmp_path, capsys):
    out = tmp_path / "mc"
    _fly(out)
    before = _tree(out)
    other = mc.Campaign("zero", 6, seed=2, batch_size=2)
    for resume in (False, True):
        with pytest.raises(mc.MonteCarloError, match=r"holds another campaign.*seed.*config hash"):
            _fly(out, other, resume=resume)
    assert _tree(out) == before  # nothing changed, not even config.yaml
    # a config.yaml edited behind the manifest's back is caught by the readers
    cfg = out / "config.yaml"
    cfg.write_text(cfg.read_text().replace("seed: 1", "seed: 2", 1))
    with pytest.raises(mc.MonteCarloError, match="config.yaml does not match manifest.json"):
        mc.summarize(out, plots=False)
    assert _cli("--replay", out, 1) == 1
    # --force: the other campaign's results are discarded, never mixed
    _fly(out, other, force=True)
    assert "--force: discarding" in capsys.readouterr().err
    t = mc.read_results(out)
    direct = tmp_path / "direct"
    _fly(direct, other)
    assert t.equals(mc.read_results(direct))
    assert mc.load_manifest(out)["config_sha256"] == mc.config_hash(mc.resolve(other))


def test_replay_mismatch_exits_non_zero(tmp_path, capsys):
    """A consistent store (manifest rewritten to match) whose row the replay does not give."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = tmp_path / "mc"
    _fly(out)
    assert _cli("--replay", out, 3) == 0
    assert "matches the stored row: True" in capsys.readouterr().out
    p = out / "runs" / "part-000001.parquet"  # runs 2, 3
    t = pq.read_table(p)
    ret = t.column("ret").to_numpy().copy()
    ret[1] += 1.0
    t = t.set_column(t.column_names.index("ret"), "ret", pa.array(ret))
    pq.write_table(t, p)
    man = json.loads((out / "manifest.json").read_text())
    data = p.read_bytes()
    man["parts"][p.name].update(bytes=len(data), sha256=hashlib.sha256(data).hexdigest())
    (out / "manifest.json").write_text(json.dumps(man))
    assert _cli("--replay", out, 3) == 1
    io = capsys.readouterr()
    assert "matches the stored row: False" in io.out
    assert io.err.strip().endswith("run 3: the replay differs from the stored row (ret)")


# -- pool workers end with their parent -------------------------------------------------------
def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie is dead
    except FileNotFoundError:
        return False


def _children(pid: int) -> list[int]:
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(d.name))
    return kids


def _kill_and_watch(parent: subprocess.Popen, workers: list[int], within_s: float) -> float:
    assert workers and all(_alive(w) for w in workers)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < within_s:
        time.sleep(0.05)
    left = [w for w in workers if _alive(w)]
    for w in left:  # do not leave them behind when the test fails
        os.kill(w, signal.SIGKILL)
    assert not left, f"workers {left} outlived their parent by {within_s} s"
    return time.monotonic() - t0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_pool_workers_end_when_the_parent_is_killed():
    code = textwrap.dedent(
        """
        import os, time
        from flexrocket_env.experiments.montecarlo.runner import _local_executor
        ex = _local_executor(2)
        seen = set()
        while len(seen) < 2:  # a worker that ran a task has run its initialiser
            seen |= {f.result() for f in [ex.submit(os.getpid) for _ in range(20)]}
        futs = [ex.submit(time.sleep, 60) for _ in range(2)]
        print(" ".join(str(p) for p in sorted(seen)), flush=True)
        time.sleep(60)
        """
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    workers = [int(x) for x in parent.stdout.readline().split()]
    assert len(workers) == 2 and set(workers) <= set(_children(parent.pid))
    assert _kill_and_watch(parent, workers, within_s=3.0) < 3.0


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("backend", ["local", "dask"])
def test_sigkill_of_montecarlo_leaves_no_workers(tmp_path, backend):
    """The issue's case: ``flexrocket montecarlo`` SIGKILLed mid-campaign; its pool (or
    LocalCluster) workers are gone within a few seconds."""
    if backend == "dask":
        pytest.importorskip("distributed")
    out, workers = tmp_path / "mc", list[int]()
    argv = ["--controller", "pid", "--runs", "6", "--batch-size", "1", "--workers", "2"]
    argv += ["--backend", backend, "--out", str(out), "--quiet", "--no-plots"]
    code = (
        "import sys; from flexrocket_env.cli.montecarlo import main; sys.exit(main(sys.argv[1:]))"
    )
    parent = subprocess.Popen([sys.executable, "-c", code, *argv])
    try:
        t0 = time.monotonic()
        while not list((out / "runs").glob("part-*.parquet")) and time.monotonic() - t0 < 120:
            time.sleep(0.1)
        assert parent.poll() is None, "the campaign ended before it could be killed"
        # the workers (dask: renamed "dask worker [...]") and multiprocessing's resource tracker
        workers = _children(parent.pid)
        workers += [g for w in workers for g in _children(w)]
        assert len(workers) >= 3
    except BaseException:  # leave nothing running behind a failure
        for pid in [*workers, *_children(parent.pid)]:
            os.kill(pid, signal.SIGKILL)
        parent.kill()
        parent.wait()
        raise
    _kill_and_watch(parent, workers, within_s=5.0)
    # the killed campaign resumes: its lock was dropped by the kernel
    assert _cli(*argv, "--workers", "1", "--resume") == 0


# -- training checkpoints ---------------------------------------------------------------------
def test_save_atomic_leaves_the_old_file_on_failure(tmp_path):
    from agents.checkpoints import save_atomic

    target = tmp_path / "model.zip"
    target.write_bytes(b"old")

    def half(p):
        p.write_bytes(b"new, half wri")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        save_atomic(target, half)
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["model.zip"]
    save_atomic(target, lambda p: p.write_bytes(b"new"))
    assert target.read_bytes() == b"new" and [p.name for p in tmp_path.iterdir()] == ["model.zip"]


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    """A tiny PPO run (one rollout, no evaluation) with checkpoints at 250 and 500 steps."""
    pytest.importorskip("stable_baselines3")
    from flexrocket_env.cli.train import main

    out = tmp_path_factory.mktemp("train") / "ppo"
    argv = ["--algo", "ppo", "--timesteps", "500", "--n-envs", "2", "--seed", "3"]
    argv += ["--out", str(out), "--no-progress-bar", "--hyperparams", *PPO_FAST]
    argv += ["checkpoint_freq=250"]
    assert main(argv) == 0
    return out


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_checkpoints_have_manifests_and_no_temporaries(ppo_run):
    from agents.checkpoints import newest_intact, verify_checkpoint

    d = ppo_run / "checkpoints"
    assert sorted(p.name for p in d.iterdir()) == [
        "rl_model_250_steps.json",
        "rl_model_250_steps.zip",
        "rl_model_500_steps.json",
        "rl_model_500_steps.zip",
        "rl_model_vecnormalize_250_steps.pkl",
        "rl_model_vecnormalize_500_steps.pkl",
    ]
    man = json.loads((d / "rl_model_250_steps.json").read_text())
    for name, e in man["files"].items():
        assert e["sha256"] == hashlib.sha256((d / name).read_bytes()).hexdigest()
    assert verify_checkpoint(d / "rl_model_250_steps.zip", True, False) is None
    assert newest_intact(ppo_run, True, False)[0] == (d / "rl_model_500_steps.zip", 500)
    # a replay buffer asked for (an off-policy run) and not there
    assert "replay_buffer_250_steps.pkl is missing" in verify_checkpoint(
        d / "rl_model_250_steps.zip", True, True
    )


def test_train_resume_changes_nothing_until_a_checkpoint_verifies(ppo_run, tmp_path, capsys):
    from flexrocket_env.cli.train import main

    run = _copy(ppo_run, tmp_path / "run")
    d = run / "checkpoints"
    z = d / "rl_model_500_steps.zip"
    z.write_bytes(z.read_bytes()[:-300])  # truncated
    vn = d / "rl_model_vecnormalize_250_steps.pkl"
    raw = bytearray(vn.read_bytes())
    raw[-5] ^= 0xFF  # edited, same size
    vn.write_bytes(bytes(raw))
    before = _tree(run)
    # without --trust-pickle nothing is unpickled: refused before any checkpoint is read
    assert main(["--resume", str(run), "--timesteps", "750", "--no-progress-bar"]) == 2
    err = capsys.readouterr().err
    assert "holds pickles" in err and "--trust-pickle" in err and len(err.splitlines()) == 1
    assert _tree(run) == before
    argv = ["--resume", str(run), "--timesteps", "750", "--no-progress-bar", "--trust-pickle"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "checkpoint rl_model_500_steps.zip: rl_model_500_steps.zip is" in err
    assert "rl_model_vecnormalize_250_steps.pkl: sha256 differs from its manifest" in err
    assert "no intact checkpoint" in err.strip().splitlines()[-1]
    assert _tree(run) == before  # not even config.yaml


def test_train_resume_falls_back_to_the_newest_intact_checkpoint(ppo_run, tmp_path, capsys):
    import yaml

    from flexrocket_env.cli.train import main

    run = _copy(ppo_run, tmp_path / "run")
    z = run / "checkpoints" / "rl_model_500_steps.zip"
    z.write_bytes(z.read_bytes()[: z.stat().st_size // 2])
    (run / "checkpoints" / "rl_model_500_steps.json").unlink()  # the zip check alone
    assert (
        main(["--resume", str(run), "--timesteps", "500", "--no-progress-bar", "--trust-pickle"])
        == 0
    )
    err = capsys.readouterr().err
    # (cut at half, the zip's tail may be the end record of the torch zip inside it: then it
    # opens as a zip without SB3's members)
    line = next(x for x in err.splitlines() if x.startswith("checkpoint rl_model_500_steps.zip"))
    assert line.endswith("; skipped") and ("truncated" in line or "lacks data" in line)
    assert "from rl_model_250_steps.zip at 250 steps" in err
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert len(cfg["commands"]) == 2
    from agents.checkpoints import verify_checkpoint

    # the damaged checkpoint was flown again and written whole
    assert verify_checkpoint(z, True, False) is None
    assert not list(run.glob(".*")) and not list((run / "checkpoints").glob(".*"))


def test_train_resume_of_a_busy_run_is_refused(ppo_run, capsys):
    from flexrocket_env.cli.train import main

    holder = _holder(ppo_run)
    try:
        before = _tree(ppo_run)
        assert main(["--resume", str(ppo_run), "--no-progress-bar", "--trust-pickle"]) == 2
        assert f"in use by another writer, pid {holder.pid}" in capsys.readouterr().err
        assert {k: v for k, v in _tree(ppo_run).items() if k != ".lock"} == {
            k: v for k, v in before.items() if k != ".lock"
        }
    finally:
        holder.kill()
        holder.wait()
    (ppo_run / ".lock").unlink()

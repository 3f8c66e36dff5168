"""Monte Carlo campaigns: per-run seeding, replay, resume, backends, summary, dispersion YAML."""

from __future__ import annotations

import math
import time

import gymnasium as gym
import numpy as np
import pytest

import flexrocket_env  # noqa: F401
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.params import ConfigError
from flexrocket_env.envs.core import AscentCore
from flexrocket_env.envs.task import make_task, sample_episodes
from flexrocket_env.records import EPISODE

pytest.importorskip("pyarrow", reason="the mc extra (pyarrow) is not installed")
mc = pytest.importorskip("flexrocket_env.experiments.montecarlo")

ENV_ID = "flexrocket/FlexRocket-v0"
HARSH = """\
base_level: nominal
parameters:
  gust_amplitude_mps: {distribution: uniform, lo: 0.0, hi: 100.0, random_sign: true}
  gust_duration_s: {distribution: uniform, lo: 1.0, hi: 4.0}
"""


def _table(out, traces=True):
    return mc.read_results(out, traces=traces)


# -- the env's dispersion override -----------------------------------------------------------
OV = {
    "wind_peak_mps": -25.0,
    "wind_peak_height_m": 9000.0,
    "wind_width_m": 3000.0,
    "gust_amplitude_mps": 12.0,
    "gust_start_s": 1.0,
    "gust_duration_s": 3.0,
    "stiffness_factor": 0.9,
    "modal_damping_add_2": 0.015,
    "mass_flow_factor": 1.01,
    "isp_factor": 0.99,
    "normal_force_factor": 1.1,
    "axial_force_factor": 0.95,
    "sensor_station": 0.52,
    "gyro_noise_radps": 2e-3,
}


def test_override_sets_the_episode_parameters():
    env = gym.make(ENV_ID, dispersion="dispersed")
    env.reset(seed=3, options={"dispersion": OV})
    c = env.unwrapped.core
    p0, D, P = c.p0, c.D[0], c.P[0]
    o = ix.offsets(c.mu)
    e = EPISODE.at
    assert D[e.wind_peak_mps] == -25.0 and D[e.wind_peak_height_m] == 9000.0
    assert D[e.wind_width_m] == 3000.0
    assert D[e.gust_amplitude_mps] == 12.0 and D[e.gust_start_s] == 1.0
    assert D[e.gust_duration_s] == 3.0
    assert D[EPISODE.at.gyro_noise_radps] == 2e-3
    assert D[EPISODE.at.sensor_station_m] == pytest.approx(0.52 * p0[ix.L])
    np.testing.assert_allclose(P[o["K"]], p0[o["K"]] * 0.9, rtol=1e-15)
    assert P[o["ZETA"]][1] == pytest.approx(p0[o["ZETA"]][1] + 0.01 + 0.015)
    assert P[ix.THRUST] == pytest.approx(p0[ix.THRUST] * 1.01 * 0.99)
    assert P[ix.CYA] == pytest.approx(p0[ix.CYA] * 1.1)
    assert P[ix.CX0] == pytest.approx(p0[ix.CX0] * 0.95)
    # the sensor shapes follow the moved station
    np.testing.assert_allclose(
        D[EPISODE.slice("station_slope", c.mu)],
        c.modes.phi(np.array([0.52 * p0[ix.L]]), deriv=1)[0],
    )
    # the draws are still made: the noise seed is the one of the plain reset
    seed_ov = int(c.seeds[0])
    env.reset(seed=3)
    assert int(c.seeds[0]) == seed_ov


def test_override_without_it_is_the_old_episode():
    """Empty overrides and None give exactly the episode of a plain reset."""
    task = make_task(dispersion="dispersed")
    core = AscentCore(1, task)
    for ov in (None, [None], [{}]):
        rngs = [np.random.default_rng(7) for _ in range(2)]
        P1, D1, s1 = sample_episodes(rngs[:1], task, core.p0, core.modes)
        P2, D2, s2 = sample_episodes(rngs[1:], task, core.p0, core.modes, ov)
        assert np.array_equal(P1, P2) and np.array_equal(D1, D2) and np.array_equal(s1, s2)


@pytest.mark.parametrize(
    "ov, match",
    [
        ({"wind_speed": 1.0}, "wind_speed.*unknown.*allowed"),
        ({"stiffness_factor": 0.0}, r"stiffness_factor.*out of range.*\(0.0, 10.0\]"),
        ({"sensor_station": 1.5}, r"sensor_station.*\[0.0, 1.0\]"),
        ({"modal_damping_add_3": 0.01}, "modal_damping_add_3.*unknown"),
        ({"gust_start_s": "late"}, "gust_start_s.*number"),
    ],
)
def test_override_errors_name_the_key(ov, match):
    env = gym.make(ENV_ID)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options={"dispersion": ov})


def test_vector_override_equals_single_envs():
    n, steps = 3, 150
    ovs = [OV, None, {"wind_peak_mps": 30.0, "gust_amplitude_mps": -15.0}]
    venv = gym.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", dispersion="dispersed"
    )
    vobs, _ = venv.reset(seed=[5, 6, 7], options={"dispersion": ovs})
    singles = [gym.make(ENV_ID, dispersion="dispersed") for _ in range(n)]
    sobs = [
        e.reset(seed=5 + i, options=None if ovs[i] is None else {"dispersion": ovs[i]})[0]
        for i, e in enumerate(singles)
    ]
    assert np.array_equal(vobs, np.stack(sobs))
    rng = np.random.default_rng(1)
    for _ in range(steps):
        a = rng.uniform(-0.3, 0.3, (n, 1)).astype(np.float32)
        vobs, vr, vte, _, _ = venv.step(a)
        out = [e.step(a[i]) for i, e in enumerate(singles)]
        assert np.array_equal(vobs, np.stack([o[0] for o in out]))
        assert np.array_equal(vr, np.array([o[1] for o in out]))
        if vte.any():  # the vector env autoresets next step; the singles would not
            break
    with pytest.raises(ValueError, match="one per sub-env"):
        venv.reset(seed=0, options={"dispersion": [None]})


# -- the batched PID ---------------------------------------------------------------------------
@pytest.mark.parametrize("mode, steps", [("torque", 3600), ("angle", 1500)])
def test_batch_pid_equals_scalar_pid(mode, steps):
    from agents.controllers.pid import PIDController

    n = 3
    venv = gym.make_vec(
        ENV_ID,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        dispersion="dispersed",
        action_mode=mode,
    )
    env = gym.make(ENV_ID, dispersion="dispersed", action_mode=mode)
    scal = [PIDController.from_env(env) for _ in range(n)]
    batch = PIDController.from_env(venv)
    assert batch.n == n
    obs, _ = venv.reset(seed=21)
    done = np.zeros(n, dtype=bool)
    for _ in range(steps):
        a = batch.act(obs)
        ref = np.concatenate([c.act(o[None]) for c, o in zip(scal, obs)])
        assert np.array_equal(a[~done], ref[~done])
        obs, _, te, tr, _ = venv.step(a)
        done |= te | tr
        if done.all():
            break
    assert np.abs(batch.xi).max() > 0


# -- dispersion definitions --------------------------------------------------------------------
def test_shipped_dispersed_yaml_reproduces_the_env_level():
    """The distributions of configs/dispersions/dispersed.yaml match the env's `dispersed`
    draws (same ranges and quantiles, 4000 samples each)."""
    task = make_task(dispersion="dispersed")
    core = AscentCore(1, task)
    p0, L, mu = core.p0, core.p0[ix.L], core.mu
    o = ix.offsets(mu)
    R = 4000
    P, D, _ = sample_episodes([np.random.default_rng(i) for i in range(R)], task, p0, core.modes)
    flow = P[:, ix.MFLOW] / p0[ix.MFLOW]
    env = {
        "wind_peak_mps": D[:, EPISODE.at.wind_peak_mps],
        "wind_peak_height_m": D[:, EPISODE.at.wind_peak_height_m],
        "wind_width_m": D[:, EPISODE.at.wind_width_m],
        "gust_amplitude_mps": D[:, EPISODE.at.gust_amplitude_mps],
        "gust_start_s": D[:, EPISODE.at.gust_start_s],
        "gust_duration_s": D[:, EPISODE.at.gust_duration_s],
        "gyro_noise_radps": D[:, EPISODE.at.gyro_noise_radps],
        "attitude_noise_rad": D[:, EPISODE.at.attitude_noise_rad],
        "accel_noise_mps2": D[:, EPISODE.at.accel_noise_mps2],
        "stiffness_factor": P[:, o["K"]][:, 0] / p0[o["K"]][0],
        "modal_damping_add_1": P[:, o["ZETA"]][:, 0] - p0[o["ZETA"]][0] - 0.01,
        "modal_damping_add_2": P[:, o["ZETA"]][:, 1] - p0[o["ZETA"]][1] - 0.01,
        "mass_flow_factor": flow,
        "isp_factor": P[:, ix.THRUST] / p0[ix.THRUST] / flow,
        "normal_force_factor": P[:, ix.CYA] / p0[ix.CYA],
        "axial_force_factor": P[:, ix.CX0] / p0[ix.CX0],
        "sensor_station": D[:, EPISODE.at.sensor_station_m] / L,
    }
    spec = mc.load_dispersion("dispersed")
    assert spec.base_level == "off"
    assert sorted(d.name for d in spec.parameters) == sorted(env)
    rng = np.random.default_rng(0)
    draws = [spec.draw(rng) for _ in range(R)]
    q = [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0]
    for name, x in env.items():
        y = np.array([d[name] for d in draws])
        span = max(np.ptp(x), 1e-12 * max(abs(x).max(), 1.0))
        np.testing.assert_allclose(
            np.quantile(y, q), np.quantile(x, q), atol=0.03 * span + 1e-15, err_msg=name
        )


@pytest.mark.parametrize(
    "text, match",
    [
        ("parameters: {}\nlevel: off\n", r"level: unknown key; allowed keys: \['base_level'"),
        ("base_level: wild\n", r"base_level: 'wild' is not allowed; allowed: \['off'"),
        (
            "parameters: {wind_peak_mps: {distribution: beta, lo: 0, hi: 1}}\n",
            r"parameters.wind_peak_mps: distribution: 'beta' is not allowed; "
            r"allowed: \['uniform', 'normal'\]",
        ),
        (
            "parameters: {gust_start_s: {distribution: uniform, lo: 5, hi: 5}}\n",
            "parameters.gust_start_s: lo, hi: need lo < hi",
        ),
        (
            "parameters: {isp_factor: {distribution: normal, mean: 1, sigma: 0.01}}\n",
            r"parameters.isp_factor: values in \[-inf, inf\] leave the allowed range "
            r"\(0.0, 2.0\].*lo/hi",
        ),
        (
            "parameters: {isp_factor: {distribution: normal, mean: 1, sigma: 0}}\n",
            "parameters.isp_factor: sigma: must be > 0",
        ),
        (
            "parameters: {isp_factor: {distribution: normal, mean: 1, sigma: 0.1, lo: 1.1, "
            "hi: 0.9}}\n",
            "parameters.isp_factor: lo, hi: truncation bounds need lo < hi",
        ),
        (
            "parameters: {isp_factor: {distribution: uniform, lo: 0.9, hi: 1.1, mean: 1}}\n",
            r"isp_factor: mean: unknown key for a uniform distribution; allowed: "
            r"\['distribution', 'lo', 'hi', 'random_sign'\]",
        ),
        ("parameters: {thrust: 1.0}\n", "parameters.thrust: unknown episode parameter"),
        ("parameters: [1, 2]\n", "parameters: must be a mapping"),
        ("base_level: [\n", "not valid YAML"),
    ],
)
def test_bad_dispersion_file_names_the_field(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        mc.load_dispersion(p)


def test_bad_dispersion_on_the_command_line(tmp_path, capsys):
    from flexrocket_env.cli.montecarlo import main

    p = tmp_path / "bad.yaml"
    p.write_text("parameters: {wind_peak_mps: {distribution: gauss, mean: 0, sigma: 1}}\n")
    rc = main(
        ["--controller", "pid", "--runs", "2", "--dispersion", str(p), "--out", str(tmp_path / "o")]
    )
    assert rc == 2
    err = capsys.readouterr().err
    assert "wind_peak_mps: distribution: 'gauss' is not allowed" in err
    assert not (tmp_path / "o" / "runs").exists()
    # the vehicle has 2 modes: a third mode's damping is an error before any flight
    p.write_text("parameters: {modal_damping_add_3: 0.01}\n")
    rc = main(
        ["--controller", "pid", "--runs", "2", "--dispersion", str(p), "--out", str(tmp_path / "o")]
    )
    assert rc == 2 and "modal_damping_add_3: not a parameter of this vehicle (2 modes)" in (
        capsys.readouterr().err
    )


def test_truncated_normal_stays_inside_its_bounds():
    d = mc.parse_distribution(
        "stiffness_factor",
        {"distribution": "normal", "mean": 1.0, "sigma": 0.5, "lo": 0.9, "hi": 1.3},
        "t",
    )
    rng = np.random.default_rng(0)
    x = np.array([d.draw(rng) for _ in range(3000)])
    assert x.min() >= 0.9 and x.max() <= 1.3 and x.min() < 0.91 and x.max() > 1.29


# -- campaigns -------------------------------------------------------------------------------
def test_run_seed_is_the_spawned_seed_sequence():
    kids = np.random.SeedSequence(123).spawn(50)
    for i in (0, 7, 49):
        a = mc.run_seed_sequence(123, i).generate_state(4)
        assert np.array_equal(a, kids[i].generate_state(4))


def test_per_run_determinism_and_replay(tmp_path):
    """The same run gives the same row whatever its batch, and replays alone to the same
    metrics as agents.evaluation.run_episode (single env, scalar PID)."""
    a, b = tmp_path / "a", tmp_path / "b"
    mc.run_campaign(mc.Campaign("pid", 6, seed=9, batch_size=4), a, workers=1, progress=False)
    mc.run_campaign(mc.Campaign("pid", 6, seed=9, batch_size=2), b, workers=1, progress=False)
    ta, tb = _table(a), _table(b)
    assert ta.column("run_id").to_pylist() == list(range(6))
    assert ta.equals(tb)
    assert len(set(ta.column("seed").to_pylist())) == 6
    assert len(set(ta.column("wind_peak_mps").to_pylist())) == 6
    r = mc.replay(a, 4)
    assert r["matches"] is True
    row = r["stored"]
    for k in ("pitch_rms_deg", "max_qalpha_Pa_rad", "max_bending_frac", "max_gimbal_deg"):
        assert row[k] == getattr(r["result"], k)
    csv = (a / "replay" / "run_000004.csv").read_text().splitlines()
    assert csv[0].startswith("time_s,theta1_rad") and len(csv) == 1 + row["steps"] + 1
    assert (a / "replay" / "run_000004.png").stat().st_size > 1000
    # a different campaign seed gives different runs
    c = tmp_path / "c"
    mc.run_campaign(mc.Campaign("pid", 2, seed=10, batch_size=2), c, workers=1, progress=False)
    assert _table(c).column("seed").to_pylist() != ta.column("seed").to_pylist()[:2]


@pytest.mark.parametrize("controller", ["lqr", "flexrocket_v0_torque.zip"])
def test_row_by_row_controllers_replay(tmp_path, controller):
    """Controllers flown one scalar instance per row (LQR, an SB3 policy) replay exactly."""
    if controller.endswith(".zip"):
        pytest.importorskip("stable_baselines3")
        from pathlib import Path

        path = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / controller
        if not path.is_file():
            pytest.skip(f"{path} is not there")
        controller = str(path)
    mc.run_campaign(
        mc.Campaign(controller, 2, seed=4, batch_size=2), tmp_path, workers=1, progress=False
    )
    assert mc.replay(tmp_path, 1)["matches"] is True


def test_resume_after_interrupt(tmp_path):
    camp = mc.Campaign("zero", 10, seed=1, batch_size=2)
    full, out = tmp_path / "full", tmp_path / "run"
    mc.run_campaign(camp, full, workers=1, progress=False)

    def stop(b):
        if b == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        mc.run_campaign(camp, out, workers=1, progress=False, on_batch=stop)
    assert mc.done_batches(out) == {0, 1, 2}
    # a crash in the middle of writing a part leaves only a temporary file
    (out / "runs" / ".part-000003.parquet.x1y2.tmp").write_bytes(b"PAR1 half")
    with pytest.raises(mc.MonteCarloError, match="--resume"):
        mc.run_campaign(camp, out, workers=1, progress=False)
    with pytest.raises(mc.MonteCarloError, match="differs.*runs"):
        mc.run_campaign(mc.Campaign("zero", 12, seed=1, batch_size=2), out, resume=True, workers=1)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("part-*")}
    stats = mc.run_campaign(camp, out, workers=1, progress=False, resume=True)
    assert stats["runs_flown"] == 4  # only the missing batches
    after = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("part-*")}
    assert all(after[k] == v for k, v in before.items())
    t = _table(out)
    ids = t.column("run_id").to_pylist()
    assert ids == list(range(10))
    assert t.equals(_table(full))
    # resuming a finished campaign flies nothing
    assert mc.run_campaign(camp, out, workers=1, progress=False, resume=True)["runs_flown"] == 0


def test_local_equals_dask_200_runs(tmp_path):
    """The issue's check: 200 PID runs, local process pool vs a 2-worker LocalCluster, in
    uneven batches (30 x 6 + 20); and a run's row does not depend on the campaign it is in,
    nor on the process that flies it: the first 8 rows equal an 8-run campaign of the same
    seed flown in this process in batches of 3.  One pool and one cluster (their start-up is
    most of the cost)."""
    pytest.importorskip("distributed")
    camp = mc.Campaign("pid", 200, seed=2026, batch_size=30)
    mc.run_campaign(camp, tmp_path / "local", workers=2, progress=False)
    mc.run_campaign(camp, tmp_path / "dask", backend="dask", workers=2, progress=False)
    t = _table(tmp_path / "local")
    assert t.num_rows == 200 and t.equals(_table(tmp_path / "dask"))
    mc.run_campaign(
        mc.Campaign("pid", 8, seed=2026, batch_size=3), tmp_path / "one", workers=1, progress=False
    )
    assert _table(tmp_path / "one").equals(t.slice(0, 8))


def test_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    pytest.importorskip("distributed")
    from flexrocket_env.cli.montecarlo import main

    t0 = time.perf_counter()
    with pytest.raises(mc.MonteCarloError, match=r"tcp://127.0.0.1:9: cannot reach the Dask"):
        mc.run_campaign(
            mc.Campaign("pid", 2),
            tmp_path,
            backend="dask",
            scheduler="tcp://127.0.0.1:9",
            connect_timeout=1.0,
        )
    rc = main(
        [
            "--controller",
            "pid",
            "--runs",
            "2",
            "--backend",
            "dask",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--connect-timeout",
            "1",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert rc == 1 and "cannot reach the Dask scheduler within 1 s" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 30
    assert not (tmp_path / "runs").exists()


def test_missing_extra_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setitem(__import__("sys").modules, "pyarrow", None)
    with pytest.raises(
        mc.MonteCarloError, match=r"'mc' extra \(missing: pyarrow\).*flexrocket\[mc\]"
    ):
        mc.run_campaign(mc.Campaign("pid", 2), tmp_path, progress=False)


def test_wilson_interval_closed_forms():
    z = 1.959963984540054
    lo, hi = mc.wilson_interval(0, 40)
    assert lo == 0.0 and hi == pytest.approx(z * z / (40 + z * z))
    lo, hi = mc.wilson_interval(8, 10)
    assert (lo, hi) == pytest.approx((0.4901625, 0.9433178), abs=1e-6)
    lo, hi = mc.wilson_interval(10, 10)
    assert hi == 1.0 and lo == pytest.approx(10 / (10 + z * z))


def test_cli_campaign_summary_matches_direct_count(tmp_path, capsys):
    """End to end: a campaign with some failures; the summary's success probability is the
    direct count over the Parquet rows, and the config, plots and summary are written."""
    from flexrocket_env.cli.montecarlo import main

    disp = tmp_path / "harsh.yaml"
    disp.write_text(HARSH)
    out = tmp_path / "mc"
    args = [
        "--controller",
        "pid",
        "--runs",
        "16",
        "--batch-size",
        "8",
        "--workers",
        "1",
        "--dispersion",
        str(disp),
        "--seed",
        "3",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args) == 0
    stdout = capsys.readouterr().out
    assert "runs/s" in stdout
    t = _table(out)
    succ = np.array(t.column("success").to_pylist())
    reasons = t.column("reason").to_pylist()
    s = __import__("json").loads((out / "summary.json").read_text())
    assert t.num_rows == 16 and 0 < succ.sum() < 16
    assert s["successes"] == int(succ.sum())
    assert s["success_probability"] == succ.sum() / 16
    assert s["wilson_interval"] == list(mc.wilson_interval(int(succ.sum()), 16))
    assert all((r == "burnout") == ok for r, ok in zip(reasons, succ))
    assert s["correlation_target"] == "failure"
    assert s["correlations"][0]["parameter"] in ("|gust_amplitude_mps|", "gust_amplitude_mps")
    q = t.column("max_qalpha_Pa_rad").to_numpy()
    assert s["loads"]["max_qalpha_Pa_rad"]["max"] == q.max()
    assert s["loads"]["max_qalpha_Pa_rad"]["p99_73"] == pytest.approx(np.percentile(q, 99.73))
    for f in ("summary.md", "loads_hist.png", "envelope.png", "scatter.png", "config.yaml"):
        assert (out / f).is_file(), f
    import yaml

    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["command"].startswith("flexrocket montecarlo --controller pid")
    assert cfg["campaign"]["runs"] == 16 and cfg["env_kwargs"]["dispersion"] == "nominal"
    assert cfg["controller"]["type"] == "pid" and "kp" in cfg["controller"]
    assert set(cfg["dispersion"]["parameters"]) == {"gust_amplitude_mps", "gust_duration_s"}
    assert cfg["versions"]["pyarrow"] != "not installed"
    # the traces start at t = 0 and are sampled every trace_every steps
    tr = _table(out).column("trace_bending_frac").to_pylist()
    steps = t.column("steps").to_pylist()
    assert [len(x) for x in tr] == [n // 25 + 1 for n in steps]
    assert math.isclose(sum(succ) / 16, s["success_probability"])

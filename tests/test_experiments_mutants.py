"""The experiments layer's decision code against independent statements of it (issue 19 item 3;
the ``experiments`` job of ``tests/mutation.py``): the Monte Carlo draws (every distribution
from the generator's own numbers, truncation, sign, support, the allowed-range check at its
boundaries), the campaign's batching and per-run seeds, the Wilson interval (scipy's), the
failure correlations, the config hash, the manifest layout and the store check (every kind of
bad part), the reproduce cases' loss-of-control time and interpolation, the design study's
frozen times, transmission zeros and table rows, and the gradient tuner's window cost and
controller state against the numba env.  Each test runs in well under a second except the two
gradient-tuner tests (one short flight, marked slow; the mutation job runs them)."""

from __future__ import annotations

import hashlib
import json
import math
from statistics import NormalDist
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from flexrocket_env.dynamics.params import ConfigError
from flexrocket_env.experiments import design
from flexrocket_env.experiments.montecarlo import spec as S
from flexrocket_env.experiments.montecarlo import statistics as ST
from flexrocket_env.experiments.montecarlo import store as SO
from flexrocket_env.experiments.montecarlo.errors import MonteCarloError
from flexrocket_env.experiments.reproduce import cases as RC


class _Seq:
    """A stand-in generator whose ``random()`` returns the given numbers in turn."""

    def __init__(self, *u: float) -> None:
        self.u = list(u)

    def random(self) -> float:
        return self.u.pop(0)


# -- distributions ---------------------------------------------------------------------------
def test_fixed_draws_its_value_and_no_number():
    rng = np.random.default_rng(1)
    d = S.Distribution("wind_peak_mps", "fixed", value=7.5)
    assert d.draw(rng) == 7.5
    assert rng.random() == np.random.default_rng(1).random()  # nothing consumed
    assert d.support == (7.5, 7.5) and d.as_yaml() == 7.5


def test_uniform_is_lo_plus_width_times_one_number():
    d = S.Distribution("wind_peak_mps", "uniform", lo=-3.0, hi=5.0)
    u = np.random.default_rng(4).random(3)
    rng = np.random.default_rng(4)
    assert [d.draw(rng) for _ in range(3)] == [-3.0 + 8.0 * x for x in u]
    assert d.draw(_Seq(0.0)) == -3.0 and d.draw(_Seq(0.25)) == -1.0
    assert d.support == (-3.0, 5.0)
    assert d.as_yaml() == {"distribution": "uniform", "lo": -3.0, "hi": 5.0}


@pytest.mark.parametrize("u", [0.02, 0.3, 0.5, 0.77, 0.999])
def test_normal_is_the_inverse_cdf_of_one_number(u):
    d = S.Distribution("wind_peak_mps", "normal", mean=2.0, sigma=3.0)
    assert d.draw(_Seq(u)) == pytest.approx(NormalDist(2.0, 3.0).inv_cdf(u), rel=1e-12, abs=1e-12)
    assert d.support == (-math.inf, math.inf)
    assert d.as_yaml() == {"distribution": "normal", "mean": 2.0, "sigma": 3.0}


@pytest.mark.parametrize("lo, hi", [(-1.0, 4.0), (-1.0, None), (None, 4.0), (3.0, 6.0)])
@pytest.mark.parametrize("u", [0.0, 0.1, 0.5, 0.93])
def test_truncated_normal_is_scipys_truncnorm(lo, hi, u):
    d = S.Distribution("wind_peak_mps", "normal", mean=2.0, sigma=1.5, lo=lo, hi=hi)
    a = -np.inf if lo is None else (lo - 2.0) / 1.5
    b = np.inf if hi is None else (hi - 2.0) / 1.5
    want = stats.truncnorm.ppf(u, a, b, loc=2.0, scale=1.5)
    x = d.draw(_Seq(u))
    if np.isfinite(want):
        assert x == pytest.approx(want, rel=1e-9, abs=1e-9)
    else:  # u = 0 without a lower bound: the lowest representable probability, 1e-300
        assert x == pytest.approx(2.0 + 1.5 * -37.0471, rel=1e-5)
    assert (lo is None or x >= lo) and (hi is None or x <= hi)
    want_sup = (-math.inf if lo is None else lo, math.inf if hi is None else hi)
    assert d.support == want_sup


def test_normal_probability_is_clamped_inside_zero_and_one():
    """u = 1 (outside random()'s [0, 1)) still maps to a finite value: p <= 1 - 1e-16."""
    d = S.Distribution("wind_peak_mps", "normal", mean=0.0, sigma=1.0)
    assert d.draw(_Seq(1.0)) == pytest.approx(8.2095, rel=1e-4)
    assert d.draw(_Seq(0.0)) == pytest.approx(-37.0471, rel=1e-5)
    t = S.Distribution("wind_peak_mps", "normal", mean=0.0, sigma=1.0, lo=-1.0, hi=1.0)
    assert t.draw(_Seq(0.0)) == -1.0 or t.draw(_Seq(0.0)) == pytest.approx(-1.0, abs=1e-15)
    assert t.draw(_Seq(1.0)) == pytest.approx(1.0, abs=1e-12)
    # hi = 0.08: the inverse CDF at p = Phi(0.08) gives 0.08 + 1.7e-16; the clip keeps hi
    assert S.Distribution("wind_peak_mps", "normal", 0.0, 0.08, 0.0, 1.0).draw(_Seq(1.0)) == 0.08
    assert -1.0 <= t.draw(_Seq(0.0)) and t.draw(_Seq(1.0)) <= 1.0


@pytest.mark.parametrize("kind", ["uniform", "normal"])
def test_random_sign_draws_the_magnitude_then_the_sign(kind):
    kw = {"lo": 1.0, "hi": 3.0} if kind == "uniform" else {"mean": 2.0, "sigma": 0.5}
    d = S.Distribution("wind_peak_mps", kind, random_sign=True, **kw)
    m = S.Distribution("wind_peak_mps", kind, **kw).draw(_Seq(0.4))
    assert d.draw(_Seq(0.4, 0.49999)) == -m
    assert d.draw(_Seq(0.4, 0.5)) == m
    y = d.as_yaml()
    assert y["random_sign"] is True and y["distribution"] == kind


def test_random_sign_support_is_symmetric_about_the_largest_magnitude():
    assert S.Distribution("wind_peak_mps", "uniform", -3.0, 2.0, random_sign=True).support == (
        -3.0,
        3.0,
    )
    assert S.Distribution("wind_peak_mps", "uniform", 1.0, 2.0, random_sign=True).support == (
        -2.0,
        2.0,
    )


def test_as_yaml_keeps_only_the_given_fields_in_order():
    d = S.Distribution("wind_peak_mps", "normal", mean=1.0, sigma=2.0, lo=-4.0)
    y = d.as_yaml()
    assert y == {"distribution": "normal", "mean": 1.0, "sigma": 2.0, "lo": -4.0}
    assert list(y) == ["distribution", "mean", "sigma", "lo"]
    assert "random_sign" not in y


# -- parsing and the allowed range -----------------------------------------------------------
def _p(name, data):
    return S.parse_distribution(name, data, "spec.yaml")


def test_parsed_distributions_carry_their_numbers():
    assert _p("wind_peak_mps", 4) == S.Distribution("wind_peak_mps", "fixed", value=4.0)
    assert _p("wind_peak_mps", {"distribution": "uniform", "lo": -2, "hi": 3}) == (
        S.Distribution("wind_peak_mps", "uniform", lo=-2.0, hi=3.0)
    )
    d = _p("wind_peak_mps", {"distribution": "normal", "mean": 1, "sigma": 2, "lo": -5, "hi": 5})
    assert (d.mean, d.sigma, d.lo, d.hi, d.random_sign) == (1.0, 2.0, -5.0, 5.0, False)
    d = _p("wind_peak_mps", {"distribution": "uniform", "lo": 1, "hi": 2, "random_sign": True})
    assert d.random_sign is True
    d = _p("gyro_noise_radps", {"distribution": "normal", "mean": 0.1, "sigma": 1, "lo": 0,
                                "hi": 1, "random_sign": False})  # fmt: skip
    assert (d.mean, d.sigma, d.lo, d.hi, d.random_sign) == (0.1, 1.0, 0.0, 1.0, False)


@pytest.mark.parametrize(
    "data, match",
    [
        (True, "must be a number"),
        ("x", "must be a number"),
        (math.nan, "value: must be a finite number"),
        ({"distribution": "beta"}, "distribution: 'beta' is not allowed"),
        ({"distribution": "uniform", "lo": 0, "hi": 1, "mean": 0}, "mean: unknown key"),
        ({"distribution": "uniform", "hi": 1}, "lo: required for a uniform"),
        ({"distribution": "uniform", "lo": 0}, "hi: required for a uniform"),
        ({"distribution": "uniform", "lo": 1, "hi": 1}, "need lo < hi"),
        ({"distribution": "uniform", "lo": 0, "hi": True}, "hi: must be a finite number"),
        ({"distribution": "normal", "sigma": 1}, "mean: required for a normal"),
        ({"distribution": "normal", "mean": 0}, "sigma: required for a normal"),
        ({"distribution": "normal", "mean": 0, "sigma": 0}, "sigma: must be > 0"),
        ({"distribution": "normal", "mean": 0, "sigma": 1, "lo": 2, "hi": 2}, "need lo < hi"),
        ({"distribution": "uniform", "lo": 0, "hi": 1, "random_sign": 1}, "random_sign: must be"),
    ],
)
def test_bad_distributions_name_the_field(data, match):
    with pytest.raises(ConfigError, match=match) as e:
        _p("wind_peak_mps", data)
    assert "spec.yaml: parameters.wind_peak_mps" in str(e.value)


def test_sigma_just_above_zero_and_bounds_just_apart_are_accepted():
    _p("wind_peak_mps", {"distribution": "normal", "mean": 0, "sigma": 1e-300, "lo": 0, "hi": 1})
    _p("wind_peak_mps", {"distribution": "normal", "mean": 0, "sigma": 1, "lo": 1, "hi": 1.5})
    _p("wind_peak_mps", {"distribution": "uniform", "lo": 1, "hi": 1.0000001})


def test_support_is_checked_against_the_allowed_range_at_its_boundaries():
    """wind_peak_mps: [-200, 200] closed; stiffness_factor: (0, 10], open at 0."""
    ok = [
        ("wind_peak_mps", {"distribution": "uniform", "lo": -200, "hi": 200}),
        ("wind_peak_mps", -200),
        ("wind_peak_mps", {"distribution": "uniform", "lo": 100, "hi": 200, "random_sign": True}),
        ("stiffness_factor", {"distribution": "uniform", "lo": 1e-9, "hi": 10}),
        ("stiffness_factor", 10),
        ("gyro_noise_radps", 0),
    ]
    for name, data in ok:
        _p(name, data)
    bad = [
        ("wind_peak_mps", {"distribution": "uniform", "lo": -200.0001, "hi": 0}, "[-200, 0]"),
        ("wind_peak_mps", {"distribution": "uniform", "lo": 0, "hi": 200.0001}, "[0, 200] leave"),
        (
            "wind_peak_mps",
            {"distribution": "uniform", "lo": 150, "hi": 201, "random_sign": True},
            "",
        ),
        ("stiffness_factor", {"distribution": "uniform", "lo": 0, "hi": 1}, "range (0.0, 10.0]"),
        ("stiffness_factor", 0, "range (0.0, 10.0]"),
        ("stiffness_factor", 10.000001, ""),
        ("gyro_noise_radps", -1e-12, "range [0.0, 1.0]"),
    ]
    for name, data, match in bad:
        with pytest.raises(ConfigError, match="leave the allowed range") as e:
            _p(name, data)
        assert match in str(e.value) and "bound a normal" not in str(e.value)
    with pytest.raises(ConfigError, match=r"\[-inf, inf\].*bound a normal distribution"):
        _p("wind_peak_mps", {"distribution": "normal", "mean": 0, "sigma": 1})
    with pytest.raises(ConfigError, match=r"\[0, inf\].*bound a normal distribution"):
        _p("wind_peak_mps", {"distribution": "normal", "mean": 0, "sigma": 1, "lo": 0})


def test_dispersion_spec_draws_its_parameters_in_order_and_checks_modes():
    sp = S.dispersion_from_mapping(
        {
            "base_level": "nominal",
            "parameters": {
                "wind_peak_mps": {"distribution": "uniform", "lo": 0, "hi": 10},
                "isp_factor": 1.01,
                "gust_start_s": {"distribution": "uniform", "lo": 30, "hi": 40},
            },
        },
        "d.yaml",
    )
    u = np.random.default_rng(9).random(2)
    got = sp.draw(np.random.default_rng(9))
    assert list(got) == ["wind_peak_mps", "isp_factor", "gust_start_s"]
    assert got == {"wind_peak_mps": 10 * u[0], "isp_factor": 1.01, "gust_start_s": 30 + 10 * u[1]}
    assert sp.base_level == "nominal"
    assert S.dispersion_from_mapping({"base_level": False}, "d.yaml").base_level == "off"
    m = S.dispersion_from_mapping({"parameters": {"modal_damping_add_2": 0.01}}, "d.yaml")
    m.check_modes(2)
    with pytest.raises(ConfigError, match="modal_damping_add_2: not a parameter .*1 modes"):
        m.check_modes(1)


# -- campaigns: batches and seeds ------------------------------------------------------------
@pytest.mark.parametrize("runs, bs, n", [(1, 100, 1), (100, 100, 1), (101, 100, 2), (250, 100, 3)])
def test_batches_cover_the_runs_once(runs, bs, n):
    c = S.Campaign(controller="pid", runs=runs, batch_size=bs)
    assert c.n_batches == n
    ids = [i for b in range(n) for i in c.batch_runs(b)]
    assert ids == list(range(runs))
    assert c.batch_runs(n - 1) == range((n - 1) * bs, runs)
    assert c.batch_runs(0) == range(0, min(bs, runs))


def test_campaign_counts_are_whole_numbers():
    c = S.Campaign(controller="pid", runs=np.int64(5), seed=np.int32(3))
    assert type(c.runs) is int and type(c.seed) is int and (c.runs, c.seed) == (5, 3)
    for k in ("runs", "seed", "batch_size", "trace_every"):
        with pytest.raises(ConfigError, match=f"{k}: must be a whole number"):
            S.Campaign(controller="pid", **{"runs": 2, k: True})
        with pytest.raises(ConfigError, match=f"{k}: must be a whole number"):
            S.Campaign(controller="pid", **{"runs": 2, k: 2.0})


def test_run_parameters_are_the_spawned_generators_first_numbers():
    sp = S.dispersion_from_mapping(
        {"parameters": {"wind_peak_mps": {"distribution": "uniform", "lo": 0, "hi": 10}}}, "d"
    )
    for seed, i in ((0, 0), (7, 3), (7, 4)):
        ss = np.random.SeedSequence(seed).spawn(i + 1)[i]
        rng = np.random.default_rng(ss)
        want_seed = int(rng.integers(0, 2**63 - 1))
        want = {"wind_peak_mps": 10 * rng.random()}
        assert S.run_parameters(seed, i, sp) == (want_seed, want)
    assert S.run_parameters(7, 3, sp) != S.run_parameters(7, 4, sp)
    assert S.run_parameters(7, 3, sp) != S.run_parameters(8, 3, sp)


# -- statistics ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "k, n, conf", [(0, 10, 0.95), (1, 10, 0.95), (5, 10, 0.9), (9, 10, 0.99), (10, 10, 0.95),
                   (37, 200, 0.95), (1, 1, 0.5), (0, 1, 0.95), (199, 200, 0.8), (6, 6, 0.9)]
)  # fmt: skip
def test_wilson_interval_is_scipys(k, n, conf):
    ci = stats.binomtest(k, n).proportion_ci(conf, method="wilson")
    lo, hi = ST.wilson_interval(k, n, conf)
    assert lo == pytest.approx(ci.low, rel=1e-12, abs=1e-15)
    assert hi == pytest.approx(ci.high, rel=1e-12, abs=1e-15)
    assert (lo == 0.0) == (k == 0) and (hi == 1.0) == (k == n)


def test_wilson_interval_arguments():
    assert ST.wilson_interval(1, 1) == (pytest.approx(0.2065, abs=1e-4), 1.0)
    for n in (0, -1):
        with pytest.raises(ValueError, match="n: must be >= 1"):
            ST.wilson_interval(0, n)
    for c in (0.0, 1.0, math.nan, -0.1):
        with pytest.raises(ValueError, match="confidence"):
            ST.wilson_interval(1, 2, c)
    assert ST.wilson_interval(1, 2, 1e-9)[0] == pytest.approx(0.5, abs=1e-8)


def test_correlations_rank_the_parameters_and_their_magnitudes():
    pa = pytest.importorskip("pyarrow")
    rng = np.random.default_rng(2)
    x = rng.normal(size=50)
    pos = rng.uniform(0, 1, 50)
    pos[7] = 0.0  # >= 0 with a zero: still no |b|
    y = x**2 + 0.5 * pos + 0.01 * rng.normal(size=50)
    t = pa.table({"a": x, "b": pos, "c": np.full(50, 3.0)})
    got = ST._correlations(t, ["a", "b", "c"], y)

    def r(v):
        v, w = v - v.mean(), y - y.mean()
        return float(v @ w / math.sqrt((v @ v) * (w @ w)))

    want = {"a": r(x), "|a|": r(np.abs(x)), "b": r(pos)}  # no |b| (b >= 0), no c (constant)
    assert sorted(k for k, _ in got) == sorted(want)
    for k, v in got:
        assert v == pytest.approx(want[k], rel=1e-12)
    mags = [abs(v) for _, v in got]
    assert mags == sorted(mags, reverse=True) and got[0][0] == "|a|"
    assert ST._correlations(t, ["a"], np.ones(50)) == []


# -- the store -------------------------------------------------------------------------------
JOB = {
    "campaign": {"runs": 250, "batch_size": 100, "seed": 1},
    "dispersion": {"parameters": {"wind_peak_mps": {"lo": 0, "hi": 1}}},
    "env_kwargs": {"action_mode": "torque"},
    "controller": {"name": "pid", "gains": (1.0, 2.0)},
    "workers": 4,
}


def test_config_hash_is_the_sha256_of_the_identity_entries():
    ident = {k: json.loads(json.dumps(JOB[k], sort_keys=True)) for k in SO.IDENTITY}
    text = json.dumps(ident, sort_keys=True, separators=(",", ":"))
    assert SO.config_hash(JOB) == hashlib.sha256(text.encode()).hexdigest()
    assert SO.config_hash({**JOB, "workers": 1}) == SO.config_hash(JOB)  # not identity
    listed = {**JOB, "controller": {"gains": [1.0, 2.0], "name": "pid"}}
    assert SO.config_hash(listed) == SO.config_hash(JOB)  # tuple vs list, key order
    for k in SO.IDENTITY:
        assert SO.config_hash({**JOB, k: {"x": 1}}) != SO.config_hash(JOB), k
    assert set(SO.IDENTITY) == {"campaign", "dispersion", "env_kwargs", "controller"}


def test_new_manifest():
    m = SO.new_manifest(JOB)
    assert m == {
        "format": SO.MANIFEST_FORMAT,
        "version": SO.MANIFEST_VERSION,
        "config_sha256": SO.config_hash(JOB),
        "runs": 250,
        "batch_size": 100,
        "parts": {},
    }


def _store(tmp_path, batches=(0, 1, 2), rows=None):
    pytest.importorskip("pyarrow")
    man = SO.new_manifest(JOB)
    for b in batches:
        n = rows if rows is not None else min(100, 250 - 100 * b)
        cols = {"run_id": np.arange(100 * b, 100 * b + n), "x": np.full(n, 0.5 + b)}
        SO.write_part(tmp_path, {"batch": b, "columns": cols}, man)
    return man


def test_manifest_round_trip_and_its_layout_checks(tmp_path):
    assert SO.load_manifest(tmp_path) is None
    man = _store(tmp_path)
    got = SO.load_manifest(tmp_path)
    assert got == json.loads(json.dumps(man)) and list(got["parts"]) == sorted(got["parts"])
    e = got["parts"]["part-000002.parquet"]
    assert e["batch"] == 2 and e["rows"] == 50
    p = tmp_path / "runs" / "part-000002.parquet"
    assert e["bytes"] == p.stat().st_size
    assert e["sha256"] == hashlib.sha256(p.read_bytes()).hexdigest()
    good = json.loads((tmp_path / SO.MANIFEST).read_text())
    part = good["parts"]["part-000001.parquet"]
    bad = [
        {**good, "format": "other"},
        {**good, "version": 2},
        {**good, "config_sha256": 1},
        {**good, "parts": []},
        {**good, "parts": {"part-000001.parquet": {**part, "batch": 2}}},
        {**good, "parts": {"part-000001.parquet": {**part, "rows": "100"}}},
        {**good, "parts": {"part-000001.parquet": {**part, "bytes": 1.0}}},
        {**good, "parts": {"part-000001.parquet": {**part, "sha256": None}}},
        {**good, "parts": {"part-000001.parquet": {**part, "batch": None}}},
        {**good, "parts": {"part-000001.parquet": 1}},
        [good],
    ]
    for m in bad:
        (tmp_path / SO.MANIFEST).write_text(json.dumps(m))
        with pytest.raises(MonteCarloError, match="not a flexrocket campaign manifest"):
            SO.load_manifest(tmp_path)
    (tmp_path / SO.MANIFEST).write_bytes(b"\xff{")
    with pytest.raises(MonteCarloError, match="not a flexrocket campaign manifest"):
        SO.load_manifest(tmp_path)
    (tmp_path / SO.MANIFEST).write_text(json.dumps(good))
    assert SO.load_manifest(tmp_path) == good


def test_store_check_finds_every_kind_of_bad_part(tmp_path):
    man = _store(tmp_path)
    assert SO.check_store(tmp_path, man).good == {0, 1, 2}
    assert SO.check_store(tmp_path, man).problems == []
    assert SO.done_batches(tmp_path) == {0, 1, 2}
    runs = tmp_path / "runs"
    # same size, one byte changed
    p0 = runs / "part-000000.parquet"
    raw = bytearray(p0.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    p0.write_bytes(bytes(raw))
    # truncated
    p1 = runs / "part-000001.parquet"
    p1.write_bytes(p1.read_bytes()[:-1])
    # an unlisted part
    (runs / "part-000007.parquet").write_bytes(b"x")
    c = SO.check_store(tmp_path, man)
    assert c.good == {2}
    assert [(n, b) for n, b, _ in c.problems] == [
        ("part-000000.parquet", 0),
        ("part-000001.parquet", 1),
        ("part-000007.parquet", 7),
    ]
    assert "sha256 differs" in c.problems[0][2]
    size = p1.stat().st_size
    assert c.problems[1][2] == (
        f"{size} bytes, manifest.json says {size + 1} (truncated or edited)"
    )
    assert c.lines()[2] == "runs/part-000007.parquet: not listed in manifest.json (unverified)"
    # missing: listed, not on disk (done_batches leaves it out, unhashed)
    (runs / "part-000002.parquet").unlink()
    c = SO.check_store(tmp_path, man)
    assert ("part-000002.parquet", 2, "listed in manifest.json but missing") in c.problems
    assert SO.done_batches(tmp_path) == {0, 1}
    (tmp_path / SO.MANIFEST).write_text("{}")
    assert SO.done_batches(tmp_path) == set()
    (tmp_path / SO.MANIFEST).unlink()
    assert SO.done_batches(tmp_path) == set()


def test_store_check_counts_the_rows_of_each_batch(tmp_path):
    # the last batch of 250 runs in batches of 100 holds 50; a part of 100 rows there is bad
    man = _store(tmp_path, batches=(0, 2), rows=100)
    c = SO.check_store(tmp_path, man)
    assert c.good == {0}
    assert c.problems == [
        ("part-000002.parquet", 2, "100 rows, manifest.json says 100 (batch of 50)")
    ]
    # the manifest's row count must equal the file's
    man = _store(tmp_path, batches=(1,))
    man["parts"]["part-000001.parquet"]["rows"] = 99
    c = SO.check_store(tmp_path, man)
    assert c.good == set()  # 0 and 2 are now unlisted
    assert ("part-000001.parquet", 1, "100 rows, manifest.json says 99 (batch of 100)") in (
        c.problems
    )


def test_store_check_reports_an_unreadable_part(tmp_path):
    man = _store(tmp_path, batches=(0, 1))
    p = tmp_path / "runs" / "part-000000.parquet"
    junk = b"y" * p.stat().st_size
    p.write_bytes(junk)
    man["parts"]["part-000000.parquet"]["sha256"] = hashlib.sha256(junk).hexdigest()
    c = SO.check_store(tmp_path, man)
    assert c.good == {1} and c.problems[0][2].startswith("not a readable Parquet file (")
    assert len(c.problems) == 1


def test_a_part_beyond_the_campaign_is_a_problem(tmp_path):
    """250 runs in batches of 100: batch 5 holds no run, so even a consistent 1-row part
    listed for it is bad (a batch of 0)."""
    man = _store(tmp_path, batches=(5,), rows=1)
    c = SO.check_store(tmp_path, man)
    assert c.good == set()
    assert c.problems == [("part-000005.parquet", 5, "1 rows, manifest.json says 1 (batch of 0)")]


@pytest.mark.parametrize("bad", ["missing", "size", "sha256", "rows"])
def test_a_bad_part_leaves_the_later_parts_checked(tmp_path, bad):
    man = _store(tmp_path)
    p = tmp_path / "runs" / "part-000000.parquet"
    if bad == "missing":
        p.unlink()
    elif bad == "size":
        p.write_bytes(p.read_bytes() + b"0")
    elif bad == "sha256":
        man["parts"][p.name]["sha256"] = "0" * 64
    else:
        man["parts"][p.name]["rows"] = 99
    c = SO.check_store(tmp_path, man)
    assert c.good == {1, 2} and [x[:2] for x in c.problems] == [(p.name, 0)]


# -- reproduce: cases ------------------------------------------------------------------------
class _Tr:
    def __init__(self, t, theta):
        self.t = np.asarray(t, float)
        self.cols = {"theta1_rad": np.asarray(theta, float), "x": 2.0 * self.t + 1.0}

    def __getitem__(self, k):
        return self.cols[k]


def test_loss_of_control_is_the_first_time_the_nose_leaves_the_upper_half():
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    assert RC.loss_of_control_time(_Tr(t, [1.5, 0.0, math.pi, 1.0, 1.0])) is None
    assert RC.loss_of_control_time(_Tr(t, [1.5, 1.0, -1e-12, -1.0, 1.0])) == 2.0
    assert RC.loss_of_control_time(_Tr(t, [1.5, 1.0, 2.0, math.pi + 1e-12, 1.0])) == 3.0
    assert RC.loss_of_control_time(_Tr(t, [1.5, 1.0, 2.0, 4.0, -1.0])) == 3.0
    assert RC.loss_of_control_time(_Tr(t, [1.5, 1.0, 2.0, 4.0, 1.0]), 2.5) == 2.5
    assert RC.loss_of_control_time(_Tr(t, [1.5, 1.0, 2.0, 4.0, 1.0]), 3.5) == 3.0
    assert RC.loss_of_control_time(_Tr(t, [1.5] * 5), 0.0) == 0.0


def test_value_at_interpolates_and_is_nan_past_the_end():
    run = SimpleNamespace(trajectory=_Tr([0.0, 1.0, 2.0], [1.0, 1.0, 1.0]))
    assert RC.value_at(run, "x", 0.25) == 1.5
    assert RC.value_at(run, "x", 2.0 + 0.5e-9) == 5.0
    assert math.isnan(RC.value_at(run, "x", 2.0 + 2e-9))
    tr = _Tr([0.0, 1.0, 2.5], [1.0, 1.0, -1.0])
    r = RC.CaseRun("k", None, None, tr, 3.0, diverged_at=2.7)
    assert r.t_reached == 2.5 and r.loss_of_control_s == 2.5
    assert RC.CaseRun("k", None, None, tr, 3.0, diverged_at=2.0).loss_of_control_s == 2.0


def test_failure_time_is_read_from_the_divergence_message():
    class E(Exception):
        pass

    assert RC._failure_time(E("modal coordinate 2 at t = 12.5 s exceeds")) == 12.5
    assert RC._failure_time(E("state not finite at t = 1e-3 s")) == 1e-3
    assert RC._failure_time(E("state not finite at t = -0.5 s")) == -0.5
    assert RC._failure_time(E("no time here")) is None


# -- design ----------------------------------------------------------------------------------
def test_frozen_times_are_the_named_analysis_times():
    nom = SimpleNamespace(t=np.array([0.0, 30.0, 69.987]), max_q_time=41.234)
    assert design.frozen_times(nom) == {
        "lift-off": 0.5,
        "t=10s": 10.0,
        "t=20s": 20.0,
        "max-q": 41.23,
        "t=50s": 50.0,
        "t=60s": 60.0,
        "burnout": 69.89,
    }
    assert list(design.frozen_times(nom)) == [
        "lift-off", "t=10s", "t=20s", "max-q", "t=50s", "t=60s", "burnout",
    ]  # fmt: skip


def test_transmission_zeros_of_known_systems():
    # (s + 2) / ((s + 1)(s + 3)): controllable canonical form
    A = np.array([[0.0, 1.0], [-3.0, -4.0]])
    z = design.transmission_zeros(A, np.array([0.0, 1.0]), np.array([2.0, 1.0]), 0.0)
    np.testing.assert_allclose(np.sort(z.real), [-2.0], atol=1e-12)
    # 1 + 1 / (s + 1) = (s + 2) / (s + 1), a direct feedthrough
    z = design.transmission_zeros(np.array([[-1.0]]), np.array([1.0]), np.array([1.0]), 1.0)
    np.testing.assert_allclose(z, [-2.0], atol=1e-12)
    # (s - 5)(s + 4) / (s + 1)^3 as a sum of partial fractions: two finite zeros, 5 and -4
    A = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, -1.0]])
    b = np.array([0.0, 0.0, 1.0])
    # with w = s + 1: (s - 5)(s + 4) = w^2 - 3 w - 18; states 1/w^3, 1/w^2, 1/w
    z = design.transmission_zeros(A, b, np.array([-18.0, -3.0, 1.0]), 0.0)
    np.testing.assert_allclose(np.sort(z.real), [-4.0, 5.0], atol=1e-9)
    # a zero at -2e6 is left out (beyond 1e6), like the infinite ones
    z = design.transmission_zeros(np.array([[-1.0]]), np.array([1.0]), np.array([1.0]), 5e-7)
    assert z.size == 0
    z = design.transmission_zeros(np.array([[-1.0]]), np.array([1.0]), np.array([1.0]), 2e-6)
    np.testing.assert_allclose(z, [-1.0 - 1.0 / 2e-6], rtol=1e-9)


def test_margins_table_rows(monkeypatch):
    calls = []

    def ratio(ctrl, t, bending, nominal):
        calls.append((ctrl, t, bending))
        return ("L", t, bending), "sys"

    class Row:
        def __init__(self, L, t, loop, sysc):
            self.args = (L, t, loop, sysc)

        def row(self):
            return {"loop": self.args[2], "t_s": self.args[1], "L": self.args[0]}

    monkeypatch.setattr(design.M, "pid_return_ratio", ratio)
    monkeypatch.setattr(design.M, "lqr_return_ratio", lambda c, t, b, n: (("Q", t, b), "s"))
    monkeypatch.setattr(design.M, "margins", Row)
    nom = SimpleNamespace(t=np.array([0.0, 70.0]), max_q_time=40.0)
    rows = design.margins_table(nom, {("pid", "angle"): "P", ("lqr", "torque"): "Q"})
    times = design.frozen_times(nom)
    assert len(rows) == 2 * len(times) * 2
    assert rows[0] == {"controller": "pid", "action_mode": "angle", "time": "lift-off",
                       "loop": "rigid", "t_s": 0.5, "L": ("L", 0.5, False)}  # fmt: skip
    assert rows[1]["loop"] == "bending" and rows[1]["L"] == ("L", 0.5, True)
    assert [r["time"] for r in rows[:14:2]] == list(times)
    assert rows[-1] == {"controller": "lqr", "action_mode": "torque", "time": "burnout",
                        "loop": "bending", "t_s": 69.9, "L": ("Q", 69.9, True)}  # fmt: skip
    assert calls == [("P", t, b) for t in times.values() for b in (False, True)]


# -- gradient tuning -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def flight():
    """A 2-row dispersed angle-mode flight of 20 control steps (numpy PID, numba env), then
    6 more steps: (start, controller state, C, actuator, the 6 steps' reward terms)."""
    torch = pytest.importorskip("torch")
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from agents.controllers.common import Actuator
    from agents.controllers.pid import PIDConfig, PIDController
    from flexrocket_env.experiments import gradtune as gt
    from flexrocket_env.torchdyn import closed_loop as cl

    kw = {"action_mode": "angle", "dispersion": "dispersed", "observation_mode": "sensors"}
    venv = gym.make_vec(
        "flexrocket/FlexRocket-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw
    )
    act = Actuator.from_task(venv.task)
    pid = PIDConfig.load()
    ctrl = PIDController(pid, act, act.dt, 2)
    with pytest.raises(ValueError, match="has not flown a first step"):
        gt.controller_state(ctrl)
    obs, _ = venv.reset(seed=[5, 6])
    for _ in range(20):
        obs, *_ = venv.step(ctrl.act(obs))
    start, cstate = cl.Start.from_core(venv.core), gt.controller_state(ctrl)
    assert cstate["xi"] is not ctrl.xi and np.array_equal(cstate["xi"], ctrl.xi)
    one = gt.controller_state(ctrl, [1])
    assert one["xi"].shape == (1,) and one["xi"][0] == ctrl.xi[1]
    terms = []
    for _ in range(6):
        obs, *_ = venv.step(ctrl.act(obs))
        terms.append(venv.core.terms.copy())
    C = np.array(venv.core.C)
    venv.close()
    return SimpleNamespace(
        torch=torch, gt=gt, cl=cl, pid=pid, act=act, start=start, cstate=cstate, C=C,
        terms=np.array(terms), xi=ctrl.xi.copy(),
    )  # fmt: skip


@pytest.mark.slow  # a 26-step flight (JIT and torch start-up: 30 s)
def test_window_cost_is_minus_the_mean_reward_terms_of_the_env(flight):
    f = flight
    torch, gt = f.torch, f.gt
    from flexrocket_env.records import REWARDS

    base = [torch.tensor(getattr(f.pid, k), dtype=torch.float64) for k in ("kp", "ki", "kd")]
    cost, out = gt.window_cost(f.C, f.start, f.cstate, f.pid, f.act, tuple(base), 6)
    keep = [i for i, n in enumerate(REWARDS.names) if n != "reward_success"]
    want = -f.terms[..., keep].sum() / (2 * 6)
    assert cost == pytest.approx(want, rel=1e-9)
    assert float(out["cost"]) == cost
    # halved gains: a different cost, and its gradient by backward equals autograd's
    g = [(0.5 * b).requires_grad_() for b in base]
    c2, o2 = gt.window_cost(f.C, f.start, f.cstate, f.pid, f.act, tuple(g), 6)
    assert abs(c2 - cost) > 1e-9 * abs(cost)
    o2["cost"].backward()
    ref = [x.grad.clone() for x in g]
    h = [(0.5 * b).requires_grad_() for b in base]
    c3, _ = gt.window_cost(f.C, f.start, f.cstate, f.pid, f.act, tuple(h), 6, 2, backward=True)
    # the observation's float32 rounding (round_obs) is passed on in both branches
    kw = {"round_obs": False}
    c4, _ = gt.window_cost(f.C, f.start, f.cstate, f.pid, f.act, tuple(base), 6, **kw)
    leaves = tuple(b.clone().requires_grad_() for b in base)
    c5, _ = gt.window_cost(f.C, f.start, f.cstate, f.pid, f.act, leaves, 6, 2, True, **kw)
    assert c4 != cost and c5 == pytest.approx(c4, rel=1e-13)
    assert abs(c5 - cost) > 1e-14 * abs(cost)
    assert c3 == pytest.approx(c2, rel=1e-12)
    assert float(ref[0].abs().sum()) > 0.0
    # truncated every 2 steps: the gradient differs from the full one, the cost does not
    h2 = [(0.5 * b).requires_grad_() for b in base]
    gt.window_cost(f.C, f.start, f.cstate, f.pid, f.act, tuple(h2), 6, 0, backward=True)
    for a, b in zip(h2, ref):
        np.testing.assert_allclose(a.grad.numpy(), b.numpy(), rtol=1e-9, atol=1e-15)
    assert any(not np.allclose(a.grad.numpy(), b.numpy()) for a, b in zip(h, ref))


@pytest.mark.slow  # a 26-step flight (JIT and torch start-up: 30 s)
def test_torch_pid_takes_the_numpy_state_and_gains(flight):
    f = flight
    torch, gt = f.torch, f.gt
    g = tuple(torch.tensor(getattr(f.pid, k), dtype=torch.float64) * 2 for k in ("kp", "ki", "kd"))
    c = gt.torch_pid(f.pid, f.act, f.act.dt, f.cstate, g)
    assert c.n == 2 and not c._first.any() and c.gain_table is g
    assert torch.equal(c.xi, torch.as_tensor(f.cstate["xi"]))
    assert torch.equal(c.gyro_filter.s1, torch.as_tensor(f.cstate["gyro_filter.s1"]))
    d = gt.torch_pid(f.pid, f.act, f.act.dt, f.cstate)
    assert d.gain_table == (f.pid.kp, f.pid.ki, f.pid.kd)
    both = gt.concat_starts([f.start, f.start])
    assert both.Y.shape[0] == 4 and np.array_equal(both.Y[2:], f.start.Y)
    assert np.array_equal(both.seeds, np.concatenate([f.start.seeds] * 2))

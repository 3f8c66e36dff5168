"""What a campaign is: dispersion definitions (YAML), the campaign fields, per-run draws.

Run ``i`` of a campaign with seed ``S`` draws from its own generator,
``numpy.random.default_rng(SeedSequence(S).spawn(runs)[i])`` (equal to
``SeedSequence(S, spawn_key=(i,))``): first the env seed (sensor noise), then the
parameters of the dispersion definition (:class:`DispersionSpec`) in the order listed.  So a
run depends on nothing but the campaign seed and its id.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from flexrocket_env.config import read_config
from flexrocket_env.dynamics.params import ConfigError, check_fields, config_field
from flexrocket_env.envs.task import DISPERSION_LEVELS, episode_parameter_names, parameter_range

__all__ = [
    "Campaign",
    "DispersionSpec",
    "Distribution",
    "campaign_fields",
    "dispersion_from_mapping",
    "load_dispersion",
    "parse_distribution",
    "run_parameters",
    "run_seed_sequence",
]

DISTRIBUTIONS = ("uniform", "normal")
#: keys of a distribution mapping in a dispersion YAML, per distribution
_DIST_KEYS = {
    "uniform": ("distribution", "lo", "hi", "random_sign"),
    "normal": ("distribution", "mean", "sigma", "lo", "hi", "random_sign"),
}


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


def campaign_fields() -> list[str]:
    """Field names of :class:`Campaign` (for the resolved config)."""
    return [f.name for f in fields(Campaign)]

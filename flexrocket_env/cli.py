"""The ``flexrocket`` command: ``flexrocket SUBCOMMAND [options]``.

``simulate`` and ``modes`` live here; the others are the thin ``main(argv)`` wrappers in
``scripts/`` (each also a console script of its own).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Sequence

from .config import (
    DEFAULT_VEHICLE,
    ConfigError,
    is_3d_vehicle,
    load_vehicle,
    load_vehicle3d,
    parse_overrides,
    write_resolved_config,
)

#: subcommand -> "module:function" taking argv
SUBCOMMANDS = {
    "simulate": "flexrocket_env.cli:simulate_main",
    "modes": "flexrocket_env.cli:modes_main",
    "reproduce": "scripts.reproduce:main",
    "bench": "scripts.benchmark:main",
    "evaluate": "scripts.evaluate:main",
    "design": "scripts.design:main",
    "train": "scripts.train:main",
    "montecarlo": "scripts.montecarlo:main",
}


def _model_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        help=f"built-in vehicle name or YAML path (default {DEFAULT_VEHICLE})",
    )
    ap.add_argument(
        "--model",
        default="paper",
        choices=("paper", "physical"),
        help="model option set (docs/paper-notes.md)",
    )
    ap.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="dotted.key=value",
        help="override a vehicle field, e.g. body.n_modes=4 (repeatable); "
        "model.<option>=... overrides a model option",
    )


def _split_overrides(items: list[str]) -> tuple[dict, dict]:
    ov = parse_overrides(items)
    model = {k[len("model.") :]: v for k, v in ov.items() if k.startswith("model.")}
    veh = {k: v for k, v in ov.items() if not k.startswith("model.")}
    return veh, model


def simulate_main(argv: Sequence[str] | None = None) -> int:
    """``flexrocket simulate``: one open-loop flight to CSV."""
    from .dynamics.params import model_options, to_dict
    from .dynamics.simulate import SimulationDiverged, simulate

    ap = argparse.ArgumentParser(prog="flexrocket simulate", description=simulate_main.__doc__)
    _model_args(ap)
    ap.add_argument(
        "--gimbal",
        default="paper",
        choices=("paper", "zero"),
        help="prescribed nozzle profile: Eqs. 69-70, or held at zero",
    )
    ap.add_argument("--t-end", type=float, default=70.0, help="end time, s (default 70)")
    ap.add_argument("--dt", type=float, default=None, help="RK4 step, s (default: from modes)")
    ap.add_argument("--output-dt", type=float, default=0.01, help="output spacing, s")
    ap.add_argument("--integrator", default="rk4", choices=("rk4", "reference"))
    ap.add_argument("--no-aero", action="store_true", help="switch aerodynamics off")
    ap.add_argument("--no-gravity", action="store_true", help="switch gravity off")
    ap.add_argument("--out", required=True, help="output CSV file")
    a = ap.parse_args(argv)
    try:
        veh_ov, model_ov = _split_overrides(a.overrides)
        if a.no_aero:
            model_ov["aero"] = "off"
        if a.no_gravity:
            model_ov["gravity"] = "off"
        opts = model_options(a.model, **model_ov)
        if is_3d_vehicle(a.vehicle):
            from .dynamics.simulate3d import simulate3d

            vehicle = load_vehicle3d(a.vehicle, veh_ov)
            vdict = to_dict(vehicle)
            freq = vehicle.modes.frequency_source
            traj = simulate3d(
                vehicle, opts, a.gimbal, t_end=a.t_end, dt=a.dt or 2e-3,
                output_dt=a.output_dt, integrator=a.integrator,
            )  # fmt: skip
        else:
            vehicle = load_vehicle(a.vehicle, veh_ov)
            vdict = to_dict(vehicle)
            freq = vehicle.body.frequency_source
            traj = simulate(
                vehicle, opts, a.gimbal, t_end=a.t_end, dt=a.dt,
                output_dt=a.output_dt, integrator=a.integrator,
            )  # fmt: skip
    except (ConfigError, ValueError, SimulationDiverged) as e:
        print(f"flexrocket simulate: error: {e}", file=sys.stderr)
        return 2
    path = traj.to_csv(a.out)
    side = write_resolved_config(
        path.with_suffix(".yaml"),
        {
            "command": ["flexrocket", "simulate", *list(argv or sys.argv[1:])],
            "vehicle": vdict,
            "model": to_dict(opts),
            "run": traj.meta,
        },
    )
    print(
        f"wrote {path} ({traj.t.size} rows, vehicle {vehicle.name}, model {opts.name}, "
        f"frequencies {freq}) and its resolved config {side}"
    )
    return 0


def modes_main(argv: Sequence[str] | None = None) -> int:
    """``flexrocket modes``: natural, thrust-softened and free-flight frequencies at time t."""
    from .dynamics import layout as ix
    from .dynamics.frequencies import effective_hz, free_flight_hz, natural_hz
    from .dynamics.params import model_options, to_dict

    ap = argparse.ArgumentParser(prog="flexrocket modes", description=modes_main.__doc__)
    _model_args(ap)
    ap.add_argument("--t", type=float, default=0.0, help="flight time, s (default 0)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    try:
        veh_ov, model_ov = _split_overrides(a.overrides)
        opts = model_options(a.model, **model_ov)
        if a.t < 0:
            raise ConfigError(f"--t: must be >= 0 s, got {a.t}")
        if is_3d_vehicle(a.vehicle):
            from .dynamics.frequencies3d import frequencies3d

            vehicle = load_vehicle3d(a.vehicle, veh_ov)
            freqs = frequencies3d(vehicle, opts, a.t)
            source = vehicle.modes.frequency_source
        else:
            vehicle = load_vehicle(a.vehicle, veh_ov)
            p = ix.pack(vehicle, opts)
            freqs = {
                "natural_hz": natural_hz(p, a.t).tolist(),
                "effective_hz": effective_hz(p, a.t).tolist(),
                "free_flight_hz": free_flight_hz(p, a.t).tolist(),
            }
            source = vehicle.body.frequency_source
    except (ConfigError, ValueError) as e:
        print(f"flexrocket modes: error: {e}", file=sys.stderr)
        return 2
    out = {
        "t_s": a.t,
        **freqs,
        "options": to_dict(opts),
        "vehicle": vehicle.name,
        "frequency_source": source,
    }
    if a.json:
        print(json.dumps(out))
    else:
        print(f"{vehicle.name} at t = {a.t:g} s (model {opts.name}, frequencies {source})")
        print(f"{'mode':>4} {'natural Hz':>12} {'effective Hz':>13} {'free-flight Hz':>15}")
        ff = out["free_flight_hz"]
        for i, (n, e) in enumerate(zip(out["natural_hz"], out["effective_hz"])):
            f = f"{ff[i]:15.4f}" if i < len(ff) else f"{'-':>15}"
            print(f"{i + 1:>4} {n:12.4f} {e:13.4f} {f}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexrocket`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(
            "usage: flexrocket {" + ",".join(SUBCOMMANDS) + "} [options]\n\n"
            "  simulate   one open-loop flight to CSV\n"
            "  modes      bending frequencies at a flight time\n"
            "  reproduce  the paper's numerical example: CSVs, figures, report\n"
            "  bench      benchmarks (printed figures)\n"
            "  evaluate   fly controllers (pid, lqr, zero, SB3 model) on seeded episodes\n"
            "  design     autopilot design study: linear models, margins, plots\n"
            "  train      train an RL controller (Stable-Baselines3 PPO/SAC/TD3)\n"
            "  montecarlo Monte Carlo dispersion campaigns (local or on a Dask cluster)\n\n"
            "flexrocket SUBCOMMAND --help for its options"
        )
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(
            f"flexrocket: unknown subcommand {name!r}; choose from {sorted(SUBCOMMANDS)}",
            file=sys.stderr,
        )
        return 2
    mod, fn = SUBCOMMANDS[name].split(":")
    return int(getattr(importlib.import_module(mod), fn)(rest) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``flexrocket modes``: natural, thrust-softened and free-flight frequencies at time t."""

from __future__ import annotations

import json
import sys

from flexrocket_env.config import ConfigError, is_3d_vehicle, load_vehicle, load_vehicle3d
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.frequencies import effective_hz, free_flight_hz, natural_hz
from flexrocket_env.dynamics.frequencies3d import frequencies3d
from flexrocket_env.dynamics.params import model_options, to_dict

from .args import Parser, command, one_line, real
from .common import add_model_args, split_overrides

__all__ = ["build_parser", "main"]


def build_parser() -> Parser:
    """The argument parser of ``flexrocket modes``."""
    ap = Parser(
        prog="flexrocket modes",
        description="``flexrocket modes``: natural, thrust-softened and free-flight "
        "frequencies at time t.",
    )
    add_model_args(ap)
    ap.add_argument("--t", type=real(0, unit="s"), default=0.0, help="flight time, s (default 0)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    return ap


@command("modes")
def main(argv: list[str]) -> int:
    """Entry point; returns 0, or 2 on a bad argument."""
    a = build_parser().parse_args(argv)
    try:
        veh_ov, model_ov = split_overrides(a.overrides)
        opts = model_options(a.model, **model_ov)
        if is_3d_vehicle(a.vehicle):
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
        print(f"flexrocket modes: error: {one_line(e)}", file=sys.stderr)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

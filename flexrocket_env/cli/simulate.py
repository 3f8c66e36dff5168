"""``flexrocket simulate``: one open-loop flight of a planar or 3-D vehicle to CSV.

Writes the CSV (:data:`flexrocket_env.dynamics.simulate.CSV_COLUMNS`) and beside it the
resolved configuration (``.yaml``: command, vehicle, model options, run metadata).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from flexrocket_env.config import (
    ConfigError,
    is_3d_vehicle,
    load_vehicle,
    load_vehicle3d,
    write_resolved_config,
)
from flexrocket_env.dynamics.params import model_options, to_dict
from flexrocket_env.dynamics.simulate import SimulationDiverged, simulate
from flexrocket_env.dynamics.simulate3d import simulate3d

from .common import HelpFormatter, add_model_args, split_overrides

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``flexrocket simulate``."""
    ap = argparse.ArgumentParser(
        prog="flexrocket simulate",
        formatter_class=HelpFormatter,
        description="``flexrocket simulate``: one open-loop flight to CSV.",
    )
    add_model_args(ap)
    ap.add_argument(
        "--gimbal",
        default="paper",
        choices=("paper", "zero"),
        help="prescribed nozzle profile: Eqs. 69-70, or held at zero",
    )
    ap.add_argument("--t-end", type=float, default=70.0, help="end time, s (default 70)")
    ap.add_argument("--dt", type=float, default=None, help="RK4 step, s (default: from modes)")
    ap.add_argument("--output-dt", type=float, default=0.01, help="output spacing, s")
    ap.add_argument(
        "--integrator",
        default="rk4",
        choices=("rk4", "reference"),
        help="fixed-step JIT RK4, or solve_ivp (reference)",
    )
    ap.add_argument("--no-aero", action="store_true", help="switch aerodynamics off")
    ap.add_argument("--no-gravity", action="store_true", help="switch gravity off")
    ap.add_argument("--out", required=True, help="output CSV file")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns 0, or 2 on a bad argument or a diverged simulation."""
    a = build_parser().parse_args(argv)
    try:
        veh_ov, model_ov = split_overrides(a.overrides)
        if a.no_aero:
            model_ov["aero"] = "off"
        if a.no_gravity:
            model_ov["gravity"] = "off"
        opts = model_options(a.model, **model_ov)
        if is_3d_vehicle(a.vehicle):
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""Which options make the open-loop rigid rocket tumble: thrust path x aerodynamic moment form."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from flexrocket_env.dynamics.params import Vehicle, model_options

from .cases import run_case, value_at
from .sensitivity import SENSITIVITY_TIMES


@dataclass(frozen=True)
class TumbleRow:
    """Rigid rocket, ``paper`` set with one thrust path and one aerodynamic moment form."""

    thrust_path: str
    aero: str
    times: tuple[float, ...]
    pitch_deg: tuple[float, ...]
    lost_s: float | None


#: (thrust_path, aero) combinations of :func:`tumble_study`.
TUMBLE_GRID: tuple[tuple[str, str], ...] = tuple(
    (tp, ae) for tp in ("centroid", "gimbal") for ae in ("printed", "normal_force", "off")
)


def tumble_study(
    vehicle: Vehicle,
    *,
    t_end: float = 70.0,
    output_dt: float = 0.5,
    times: Sequence[float] = SENSITIVITY_TIMES,
    tick: Callable[[str], None] | None = None,
) -> list[TumbleRow]:
    """Which options make the open-loop rocket tumble: thrust path x aerodynamic moment form.

    The rigid vehicle with the ``paper`` set, for every combination of :data:`TUMBLE_GRID`.

    Parameters
    ----------
    vehicle : the rigid vehicle.
    t_end, output_dt : as for :func:`run_case` (s).
    times : probe times for the pitch (s).
    tick : progress callback.

    Returns
    -------
    list of TumbleRow
    """
    times = tuple(t for t in times if t <= t_end + 1e-9) or (t_end,)
    rows = []
    for tp, ae in TUMBLE_GRID:
        opts = replace(model_options("paper", thrust_path=tp, aero=ae), name=f"paper+{tp},{ae}")
        run = run_case("rigid", vehicle, opts, t_end=t_end, output_dt=output_dt)
        pitch = tuple(math.degrees(value_at(run, "theta1_rad", t)) for t in times)
        rows.append(TumbleRow(tp, ae, times, pitch, run.loss_of_control_s))
        if tick:
            tick(f"tumble study {tp}/{ae}")
    return rows

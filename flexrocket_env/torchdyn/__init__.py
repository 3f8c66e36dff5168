"""Differentiable planar dynamics in torch (issue 18): batched, float64, CPU or CUDA.

The torch twin of the numba order-n kernel (:mod:`flexrocket_env.dynamics.kernel`), its
loads, its RK4 stage rule and the env's sensor model, with every index taken from the
declared records (:mod:`flexrocket_env.records`) so the two implementations cannot drift.
Gradients come from autograd: with respect to the state, the inputs, the wind, the time and
every packed parameter (stiffness, damping, aerodynamic coefficients, ...).

- :func:`rhs` -- state derivative and gimbal torque of a batch (N, 8 + 2 mu).
- :func:`rk4_step`, :func:`rk4_steps` -- the fixed-step integrator of the env.
- :func:`rk4_steps_loads` -- a control step of the env with its station-load maxima.
- :func:`measure` -- IMU (noise-free or with a given draw), root moment and air data;
  :func:`observation` the env's scaled ``sensors`` observation, :func:`sensor_noise` the
  env's noise draws, :func:`pitch_reference` the task's pitch program.
- :func:`station_moments`, :func:`station_loads`, :func:`max_load` -- the force-summation
  bending moments at the stations (FlexRocket-v1's loads) and their maxima.
- :mod:`.loads` -- mass, thrust, atmosphere, air data (at O or the deformed centre of
  pressure), aerodynamic forces.
- ``python -m flexrocket_env.torchdyn.bench`` -- throughput beside the numba kernel.

Needs torch (``pip install 'flexrocket[diff]'``); nothing else in the library imports it.
"""

from __future__ import annotations

try:
    import torch  # noqa: F401
except ImportError as e:  # pragma: no cover - exercised only without torch
    raise ImportError(
        "flexrocket_env.torchdyn needs torch: pip install 'flexrocket[diff]' (torch>=2.3)"
    ) from e

from .integrators import apply_stop, rk4_step, rk4_steps, rk4_steps_loads
from .kernel import MODE_ACCEL, MODE_TORQUE, rhs
from .section_loads import max_load, station_loads, station_moments
from .sensors import NOISE_CHANNELS, OUTPUTS, measure, observation, pitch_reference, sensor_noise

__all__ = [
    "MODE_ACCEL",
    "MODE_TORQUE",
    "NOISE_CHANNELS",
    "OUTPUTS",
    "apply_stop",
    "max_load",
    "measure",
    "observation",
    "pitch_reference",
    "rhs",
    "rk4_step",
    "rk4_steps",
    "rk4_steps_loads",
    "sensor_noise",
    "station_loads",
    "station_moments",
]

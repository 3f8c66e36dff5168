"""Batch-first controllers: the protocol, the classical baselines and the registry by name.

- :mod:`.base`: the :class:`~.base.Controller` protocol (``act`` on (N, k), ``reset(mask)``)
  and the zero controller;
- :mod:`.pid`, :mod:`.pid3d`, :mod:`.lqr`: the gain-scheduled autopilots;
- :mod:`.sb3`, :mod:`.residual`: trained Stable-Baselines3 policies (the ``rl`` extra);
- :mod:`.registry`: :func:`~.registry.make_controller` by name or model path;
- :mod:`.observations`: the env's observations read back in SI units, by name.
"""

from .base import Controller, ZeroController
from .common import Actuator
from .lqr import LQRConfig, LQRController
from .pid import PIDConfig, PIDController
from .pid3d import PID3DController
from .registry import REGISTRY, make_controller, register

__all__ = [
    "REGISTRY",
    "Actuator",
    "Controller",
    "LQRConfig",
    "LQRController",
    "PID3DController",
    "PIDConfig",
    "PIDController",
    "ZeroController",
    "make_controller",
    "register",
]

"""Shared fixtures: the paper's vehicles, loaded once per session."""

from __future__ import annotations

import pytest

from flexrocket_env.config import load_vehicle
from flexrocket_env.dynamics.params import Vehicle


@pytest.fixture(scope="session")
def high_flex() -> Vehicle:
    """The paper's high-flexibility rocket (EI = 1.14e9 lbf ft^2, two modes)."""
    return load_vehicle("paper_high_flex")


@pytest.fixture(scope="session")
def rigid() -> Vehicle:
    """The paper's rocket with no modes."""
    return load_vehicle("paper_rigid")

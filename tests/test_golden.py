"""Golden outputs of the released behaviour (recorded by ``tests/golden/record.py``).

Every record is recomputed and compared with the stored one: env rollouts of both v0 envs in
every action / observation mode and dispersion level, vector env rollouts across autoresets,
closed-loop PID episodes to burnout, ``simulate`` flights, the reproduction's paper claims and
the evaluation table.  Agreement is required to 1e-9 relative (bit for bit where the
arithmetic is unchanged); a refactor that changes any of these numbers changes behaviour.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
import record  # noqa: E402

RTOL = 1e-9
CASES = record.cases()


def _close(name: str, key: str, got: np.ndarray, want: np.ndarray) -> None:
    assert got.shape == want.shape, f"{name}[{key}]: shape {got.shape} != {want.shape}"
    # absolute floor: 1e-9 of the column's scale, so entries that cross zero compare sanely
    scale = float(np.nanmax(np.abs(want))) if want.size and np.isfinite(want).any() else 0.0
    np.testing.assert_allclose(
        got, want, rtol=RTOL, atol=RTOL * scale, equal_nan=True, err_msg=f"{name}[{key}]"
    )


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden(name: str) -> None:
    want = record.load(name)
    got = CASES[name]()
    if name == "claims":
        assert got == want
        return
    if name == "evaluation":
        assert len(got["rows"]) == len(want["rows"])
        for g, w in zip(got["rows"], want["rows"]):
            assert set(g) == set(w)
            for k, v in w.items():
                if isinstance(v, float):
                    assert g[k] == pytest.approx(v, rel=RTOL, abs=1e-12), (w["controller"], k)
                else:
                    assert g[k] == v, (w["controller"], k)
        return
    assert set(got) == set(want), f"{name}: keys differ: {set(got) ^ set(want)}"
    for key in want:
        _close(name, key, np.asarray(got[key], dtype=np.float64), want[key])

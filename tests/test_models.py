"""One Model interface: the planar and the spatial model answer the same questions."""

from __future__ import annotations

import numpy as np
import pytest
from protocol_check import follows

from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.params import model_options
from flexrocket_env.envs.ascent import PLANAR_ASCENT, SPATIAL_ASCENT
from flexrocket_env.models import PLANAR, SPATIAL, Model, substeps_for

CASES = [(PLANAR, "paper_high_flex"), (SPATIAL, "paper_high_flex_3d")]


@pytest.mark.parametrize(("model", "vehicle"), CASES, ids=["planar", "spatial"])
def test_both_models_follow_the_interface(model: Model, vehicle: str) -> None:
    # the Protocol's members with its parameters (isinstance alone checks only the names)
    assert isinstance(model, Model) and follows(model, Model) == []
    v = model.load_vehicle(vehicle)
    mu = model.n_modes(v)
    assert mu > 0
    y0 = model.initial_state(mu)
    assert y0.shape == (model.state.size(mu),) == (len(model.state_names(mu)),)
    assert model.state.unpack(y0, mu)["theta2_rad"] == 0.0
    opts = model_options("physical")
    p = model.pack(v, opts)
    assert p.shape[-1] in (model.params.size(mu), model.params.size(0))
    # the substep rule on each model's highest free-flight frequency (README: 4 for both)
    assert model.substeps(v, opts, p, 0.02) == 4


def test_substep_rule() -> None:
    assert substeps_for(0.0, 0.02) == 2
    # omega h = 0.85 exactly needs no extra step
    assert substeps_for(0.85 * 10 / (2 * np.pi * 0.02), 0.02) == 10


def test_planar_rhs_is_the_kernel() -> None:
    v = PLANAR.load_vehicle("paper_high_flex")
    p = PLANAR.pack(v, model_options("physical"))
    y = PLANAR.initial_state(2)
    y[ix.U1], y[ix.NQ0] = 100.0, 0.01
    dy = np.empty_like(y)
    rhs(10.0, y, p, ix.MODE_TORQUE, 100.0, 3.0, dy)
    np.testing.assert_array_equal(
        PLANAR.rhs(10.0, y, p, np.array([100.0]), np.array([3.0]), mode=ix.MODE_TORQUE), dy
    )


def test_spatial_rhs_needs_modal_data_and_matches_the_planar_kernel_in_plane() -> None:
    v = SPATIAL.load_vehicle("paper_high_flex_3d")
    opts = model_options("physical")
    p = SPATIAL.pack(v, opts)
    mu = SPATIAL.n_modes(v)
    y = SPATIAL.initial_state(mu)
    with pytest.raises(ValueError, match="modal"):
        SPATIAL.rhs(1.0, y, p, np.zeros(2), np.zeros(3), mode=ix.MODE_TORQUE)
    md = modal_source(v, opts).flat(1.0)
    dy = SPATIAL.rhs(1.0, y, p, np.zeros(2), np.zeros(3), mode=ix.MODE_TORQUE, modal=md)
    assert dy.shape == y.shape and np.isfinite(dy).all()
    # at rest, vertical, no input: no lateral or yaw motion starts
    d = SPATIAL.state.unpack(dy, mu)
    assert d["omega_radps"][0] == 0.0 and d["omega_radps"][1] == 0.0


@pytest.mark.parametrize("asc", [PLANAR_ASCENT, SPATIAL_ASCENT], ids=["planar", "spatial"])
def test_ascent_bindings_share_one_naming(asc) -> None:  # noqa: ANN001
    assert asc.info.names[: len(PLANAR_ASCENT.info)] == PLANAR_ASCENT.info.names
    assert asc.sensors.names[:11] == PLANAR_ASCENT.sensors.names
    assert asc.n_actions == asc.model.n_gimbal_axes
    assert asc.observation("full_state") is asc.full_state


def test_protocol_check_sees_a_changed_signature() -> None:
    """follows() (tests/protocol_check.py) fails on what isinstance lets through: a method
    whose parameters differ from the Protocol's, a wrong attribute type."""

    class Drifted(type(PLANAR)):
        def initial_state(self, n_modes: int):  # renamed parameter
            return super().initial_state(n_modes)

    bad = Drifted()
    assert isinstance(bad, Model)  # the names are all there
    got = follows(bad, Model)
    assert len(got) == 1 and got[0].startswith("initial_state: parameters")

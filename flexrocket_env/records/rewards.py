"""Reward terms and end codes of the ascent task (both envs).

A reward term is declared here with the task field that holds its weight; the kernel
(:func:`flexrocket_env.envs._kernels.reward_and_end`) computes each term on one line, the
reward is the sum over the declared terms, and ``info`` reports every term by its name.
"""

from __future__ import annotations

from .fields import Field, Record

__all__ = ["REWARDS", "ENDS", "END_REASONS"]

REWARDS = Record(
    "rewards",
    (
        Field("reward_tracking", doc="w exp(-(e / tracking scale)^2)", weight="w_tracking"),
        Field("reward_load", doc="-w (q alpha / limit)^2, ratio capped at 10", weight="w_load"),
        Field(
            "reward_bending", doc="-w (M_root / limit)^2, ratio capped at 10", weight="w_bending"
        ),  # fmt: skip
        Field(
            "reward_effort", doc="-w (tau / torque limit)^2, capped at 100", weight="w_effort"
        ),  # fmt: skip
        Field("reward_success", doc="w on the step that reaches burnout", weight="w_success"),
    ),
)

#: end codes (the ``code`` array); ``termination_reason`` is the field's ``doc``
ENDS = Record(
    "ends",
    (
        Field("none", doc=""),
        Field("success", doc="burnout"),
        Field("bending", doc="bending_moment_limit"),
        Field("load", doc="aero_load_limit"),
        Field("attitude", doc="attitude_error_limit"),
        Field("ground", doc="ground_impact"),
        Field("diverged", doc="diverged"),
    ),
)

#: ``info["termination_reason"]`` of each end code
END_REASONS = tuple(f.doc for f in ENDS.fields)

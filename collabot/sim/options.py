"""Options of the rollout: physics and timing, and the success checks that judge it."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from collabot.options import PositiveFloat, StrictModel


class SimOptions(StrictModel):
    """Physics and the grasp/settle timing of the rollout."""

    timestep_s: PositiveFloat = 0.002
    noslip_iterations: Annotated[int, Field(ge=0)] = 10
    grip_close_s: PositiveFloat = 1.5
    settle_s: PositiveFloat = 1.0


class SuccessOptions(StrictModel):
    """Tolerances of the success checks (PROTOCOL.md); they only affect the judgement, not the rollout."""

    position_tolerance_m: PositiveFloat = 0.05
    angle_tolerance_deg: PositiveFloat = 10.0
    slip_limit_m: PositiveFloat = 0.03

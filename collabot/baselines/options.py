"""Options of the Diffusion Policy baseline's demonstrations, training and evaluation."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from collabot.options import NonNegativeFloat, PositiveFloat, StrictModel


class DemonstrationOptions(StrictModel):
    """How many expert demonstrations to record per task, and how many expert episodes to try for them."""

    demos_per_task: Annotated[int, Field(ge=1)] = 50
    max_attempts_per_task: Annotated[int, Field(ge=1)] = 150
    control_hz: PositiveFloat = 10.0


class DiffusionTrainingOptions(StrictModel):
    """Optimiser settings of one policy's training (``collabot.baselines.diffusion_policy.train``)."""

    epochs: Annotated[int, Field(ge=1)] = 100
    batch_size: Annotated[int, Field(ge=1)] = 256
    lr: PositiveFloat = 1e-4
    weight_decay: NonNegativeFloat = 1e-6
    warmup_steps: Annotated[int, Field(ge=0)] = 500
    ema_decay: Annotated[float, Field(ge=0, lt=1)] = 0.9999
    seed: Annotated[int, Field(ge=0)] = 0
    device: Literal["auto", "cpu", "cuda"] = "auto"
    # CPU threads of one training (0: torch's default); with several policies training side by
    # side on a runner's workers, 1 each uses the cores without oversubscribing them
    threads: Annotated[int, Field(ge=0)] = 0


class PolicyEvaluationOptions(StrictModel):
    """Closed-loop evaluation: the experiment's episodes (same seeds, scenes and checks as CollaBot's),
    each given ``time_limit_factor`` × the task's longest demonstration."""

    time_limit_factor: Annotated[float, Field(ge=1)] = 1.25

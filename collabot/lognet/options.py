"""The root config of a LoGNet training run (``kind: training``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field

from collabot.lognet.config import LoGNetConfig, ModelSection
from collabot.options import NonNegativeFloat, PositiveFloat, StrictModel


class TrainingConfig(StrictModel):
    """Root config of a LoGNet training run (``kind: training``).

    ``dataset`` names a dataset config (``configs/datasets/*.yaml``, built first through its cached
    flow) or an existing dataset folder. With ``whole_view_baseline`` the same network is also
    trained on the whole-view variant of that dataset (the scale-mismatch baseline of the eval).
    """

    kind: Literal["training"] = "training"
    name: str
    dataset: str
    seed: Annotated[int, Field(ge=0)] = 0
    epochs: Annotated[int, Field(ge=1)] = 20
    batch_size: Annotated[int, Field(ge=1)] = 32
    learning_rate: PositiveFloat = 1e-3
    weight_decay: NonNegativeFloat = 0.0
    schedule: Literal["cosine", "constant"] = "cosine"
    loss_weights: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = (1.0, 1.0, 1.0)  # λ1 (v), λ2 (t), λ3 (α)
    # points of each stored crop the network takes (its first n: a random subset, as the crops are
    # stored shuffled); None: all (the dataset's num_points). Fewer points train and run faster.
    points_per_crop: Annotated[int, Field(ge=16)] | None = None
    # turn each training crop and its grasp by a random angle about the camera's optical axis (the
    # view's geometry and α are unchanged by it): more views of few objects
    augment_rotation: bool = False
    # model.hypotheses > 1: the winner-takes-all loss's weight on every hypothesis, and the scores' weight
    wta_relax: Annotated[float, Field(ge=0, le=1)] = 0.05
    score_weight: NonNegativeFloat = 0.1
    device: Literal["auto", "cpu", "cuda"] = "auto"
    # test crops the evaluation checks on the true meshes: a random subset of this many, drawn with
    # ``seed`` (None: the whole split). Each crop's check costs 0.3-0.6 s on one core (alone, beside
    # other jobs), so the paper-size dataset's 26,780 test crops would take hours; 1340 is the small
    # dataset's split.
    eval_samples: Annotated[int, Field(ge=1)] | None = None
    threads: Annotated[int, Field(ge=1)] | None = None  # torch CPU threads (default: torch's choice)
    model: ModelSection = LoGNetConfig()
    whole_view_baseline: bool = True
    output_dir: str = Field(default="", description="defaults to .state/models/<name>")
    report_dir: str = Field(default="", description="defaults to reports/lognet")
    # where the trained model is shipped (collabot/lognet/weights: the packaged checkpoint); "" ships nothing
    ship_dir: str = ""

    @property
    def output_path(self) -> Path:
        return Path(self.output_dir or f".state/models/{self.name}")

    @property
    def report_path(self) -> Path:
        return Path(self.report_dir or "reports/lognet")

"""Options of the grasp stages: candidates and refinement, selection, and antipodal annotation."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, model_validator

from collabot.options import FieldError, NonNegativeFloat, PositiveFloat, StrictModel


class GraspOptions(StrictModel):
    """Where grasp candidates come from, and their balance refinement.

    ``source: analytic`` is the edge sampler (no learning, the baseline; ``edges`` says which edges);
    ``lognet`` predicts local grasps with the LoGNet checkpoint at ``checkpoint``, by default the
    one that ships with the package (``collabot.lognet.shipped``).
    """

    source: Literal["analytic", "lognet"] = "analytic"
    checkpoint: str = ""  # a LoGNet best.pt, e.g. .state/models/small/local/best.pt; "": the packaged one
    lognet_threads: Annotated[int, Field(ge=1)] = 1  # torch threads of LoGNet's candidate step
    reference_spacing_m: PositiveFloat = 0.1  # P_obj thinned to one LoGNet reference point per voxel
    crop_half_size_m: PositiveFloat = 0.1  # r of the crops (the training dataset's)
    edge_spacing_m: PositiveFloat = 0.05
    finger_depth_m: PositiveFloat = 0.015  # how far the fingertips reach in from the edge
    friction: PositiveFloat = 0.5  # μ for the friction-cone check
    # which edges the analytic sampler pinches: the flat top's rim alone, the rim and every thin
    # edge where the rim gives fewer than K sites (crates, bookcases, desks), or both always
    edges: Literal["rim", "rim_first", "all"] = "rim_first"

    @model_validator(mode="after")
    def _checkpoint_exists(self) -> GraspOptions:
        """A named checkpoint that is not there is a config error, found before any episode starts."""
        if self.source == "lognet" and self.checkpoint and not Path(self.checkpoint).is_file():
            raise FieldError("checkpoint", f"{self.checkpoint}: no LoGNet checkpoint there")
        return self


class RefinementOptions(StrictModel):
    """Whether the chosen grasps are slid along their edges to balance the object (and, for a turn
    over, to put the grasp line over its centre of mass); off, the planner gets the candidates as
    chosen. Its own group so that switching it (an ablation) leaves the candidates' cache alone."""

    enabled: bool = True


PromptVariant = Literal["w/o ABC", "w/o BC", "w/o B", "w/o C", "full"]


class CarryOptions(StrictModel):
    """Bounds on the carry's accelerations that a carry-aware f_max holds beside gravity
    (``collabot.grasping.metrics.CarryLoad``); 0 and 0 is the paper's f_max, gravity alone.

    The planner's carries are slow: two Tbl-3 plans (episodes 20 and 21, outside Table III's 50)
    peak at 0.025 m/s² and 0.011 rad/s², an inertial load of about 0.3 % of the weight.
    """

    acceleration_mps2: NonNegativeFloat = 0.0
    angular_acceleration_radps2: NonNegativeFloat = 0.0


class SelectionOptions(StrictModel):
    """Which selector chooses N of the K numbered candidates.

    With ``provider`` (a ``configs/vlm/*.yaml`` file) a VLM chooses from the numbered image with the
    ``prompt_variant`` prompt, and ``selector`` is not used; no valid answer after the retries ends
    the episode as ``vlm_error``.
    """

    selector: Literal["geometric", "random", "optimal"] = "geometric"
    provider: str = ""
    prompt_variant: PromptVariant = "full"
    friction: PositiveFloat = 0.5  # μ of the contact-force problem (the optimal selector)
    # how many grasp sets the planner tries: the selection's, then next-best ones in turn when IK,
    # stage 1 or stage 2 fails on one, skipping those that hold a failure's grasps (model-free
    # selectors; a VLM answers one set). Align's goal beside a table needed 5 in two of ten
    # episodes: the sets ranked first hold the grasps on the chair's side that ends up facing it
    grasp_sets: Annotated[int, Field(ge=1)] = 8
    # what the f_max of the optimal selector and of Table I's scores holds beside gravity
    carry: CarryOptions = CarryOptions()


class AnnotationOptions(StrictModel):
    """Antipodal two-finger grasp annotation on an object's mesh (Robotiq 2F-85)."""

    friction: PositiveFloat = 0.5  # μ of the friction-cone check
    surface_samples: Annotated[int, Field(ge=10)] = 3000  # first contacts drawn on the surface
    cone_fraction: Annotated[float, Field(gt=0, le=1)] = 0.8  # ray directions within this share of the cone
    approach_angles: Annotated[int, Field(ge=1)] = 12  # approach directions tried about the closing axis
    min_width_m: PositiveFloat = 0.004
    width_margin_m: NonNegativeFloat = 0.005  # widths up to stroke − margin
    collision_spacing_m: PositiveFloat = 0.005  # spacing of the surface points the gripper is checked against
    max_grasps: Annotated[int, Field(ge=1)] = 200  # 10 views × 12 samples draw from these
    pairs: Annotated[int, Field(ge=0)] = 64  # dual grasps scored per object
    min_pair_distance_m: NonNegativeFloat = 0.3
    default_mass_kg: PositiveFloat = 10.0  # for meshes without a known mass (weight scales f_max only)

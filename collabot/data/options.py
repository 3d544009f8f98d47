"""Where a dataset's objects come from and how its local samples are drawn."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from collabot.objects.options import check_family_ranges
from collabot.options import FieldError, FiniteFloat, NonNegativeFloat, PositiveFloat, StrictModel


class FamilyEntry(StrictModel):
    """How many objects of one procedural family, and any parameter ranges that differ from its defaults."""

    count: Annotated[int, Field(ge=0)] = 1
    ranges: dict[str, tuple[FiniteFloat, FiniteFloat]] = Field(default_factory=dict)


class ShapeNetSource(StrictModel):
    """Meshes a user has on disk (ShapeNetCore / ShapeNetSem / a flat folder), DA²-normalised."""

    root: str
    limit: Annotated[int, Field(ge=1)] | None = None


class ObjectSources(StrictModel):
    """Where the dataset's objects come from: procedural families and optionally local meshes."""

    families: dict[str, FamilyEntry] = Field(default_factory=dict)
    shapenet: ShapeNetSource | None = None

    @model_validator(mode="after")
    def _some_buildable_objects(self) -> ObjectSources:
        """Known families and buildable ranges, checked here rather than by the first object's task;
        and at least one object, since an empty dataset would be written and reported as a success."""
        for name, entry in self.families.items():
            check_family_ranges(name, entry.ranges, family_field=f"families.{name}",
                                ranges_field=f"families.{name}.ranges")
        if self.shapenet is None and not any(entry.count for entry in self.families.values()):
            raise FieldError("families", "the dataset has no objects: give a family a count of at least 1, "
                                         "or a shapenet folder")
        return self


class SampleOptions(StrictModel):
    """Local samples, paper Eq. (3): a virtual RGB-D view per random rotation and crops around grasps."""

    views_per_object: Annotated[int, Field(ge=1)] = 10
    samples_per_view: Annotated[int, Field(ge=1)] = 12
    image_width: Annotated[int, Field(ge=16)] = 640
    image_height: Annotated[int, Field(ge=16)] = 480
    fovy_deg: Annotated[float, Field(gt=10, lt=150)] = 60.0
    depth_noise_m: NonNegativeFloat = 0.0
    crop_half_size_m: PositiveFloat = 0.1  # r of Eq. (3): the crop is the cube ‖x − p‖∞ < r
    # "whole": the entire view, centred on p, as a tabletop network would see a large object (baseline)
    crop_mode: Literal["local", "whole"] = "local"
    reference_offset_m: NonNegativeFloat = 0.02  # p = contact + U(−δ, δ)³
    visibility_distance_m: PositiveFloat = 0.01  # a contact is seen when a view point lies this close
    min_visible_contacts: Annotated[int, Field(ge=1, le=2)] = 1
    num_points: Annotated[int, Field(ge=16)] = 2048
    min_crop_points: Annotated[int, Field(ge=1)] = 64
    # the grasp a sample teaches: "source", the one p was drawn from (paper), or "nearest", the
    # visible grasp whose seen contact lies nearest p, so that nearby crops share one target
    target: Literal["source", "nearest"] = "source"
    target_approach_weight_m: NonNegativeFloat = 0.01  # "nearest": metres per unit of (1 − v · view ray)

"""A task T = [O, p_init, p_end] with its robots: what ``sample_scene`` draws an episode's scene from.

Loading a task checks every scene it can draw against the room (``collabot.scene.room_checks``).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from collabot.objects.options import ObjectSpec, TableFamily
from collabot.options import (
    FieldError,
    FiniteFloat,
    NonNegativeRange,
    PositiveFloat,
    PositiveRange,
    Range,
    StrictModel,
)
from collabot.robots.options import RobotSpecConfig
from collabot.scene.room_checks import check_room

FIXTURE_TOP_THICKNESS_M = 0.03  # the fixture table's top (``fixture_boxes``)


class StartPose(StrictModel):
    """Where and how the object rests at p_init.

    ``tilt_deg`` > 0 tips it over the foot line on its −y side (object frame) until the top's edge
    rests on a support block, as the Tilted TABLE scene (PROTOCOL.md: two legs on the floor, the
    top's edge on a block, 20–35°); the block is placed under the lowest point beyond that line.
    """

    position_m: tuple[FiniteFloat, FiniteFloat] = (0.0, 0.0)  # p_init on the floor; the room spans ±4 m
    tilt_deg: NonNegativeRange = NonNegativeRange(low=0.0, high=0.0)
    support_block_m: tuple[PositiveFloat, PositiveFloat] = (0.3, 0.2)  # block footprint (x, y)

    @model_validator(mode="after")
    def _tilt_range(self) -> StartPose:
        if self.tilt_deg.high >= 80:
            raise FieldError("tilt_deg", f"must lie in [0, 80), got high {self.tilt_deg.high}")
        return self


class PathObstacle(StrictModel):
    """A fixed box placed relative to the straight path p_init → p_end (its direction is drawn per
    episode): ``along`` 0 at p_init, 1 at p_end; ``lateral_m`` to the left of the path; on the floor."""

    along: FiniteFloat = 0.5
    lateral_m: FiniteFloat = 0.0
    half_size_m: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = (0.2, 0.2, 0.4)


class Motion(StrictModel):
    """The object's motion from p_init to p_end: lift, planar move with yaw, put down.

    Each of lift, distance and turn is a number or a range drawn per episode (PROTOCOL.md's Tbl:
    lift 5–10 cm, 1.0–1.5 m, 15–45°). ``flip_deg`` turns the object about its own x axis as well
    (Flip Chr: 90°, a chair laid on its back); the goal then rests on the floor where the object's
    floor outline was centred.
    """

    lift_m: NonNegativeRange = NonNegativeRange(low=0.10, high=0.10)
    translate_m: NonNegativeRange = NonNegativeRange(low=1.0, high=1.0)
    direction_deg: Range = Range(low=0.0, high=360.0)
    yaw_deg: Range = Range(low=30.0, high=30.0)
    flip_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 0.0


class TableFixture(StrictModel):
    """A static table the goal is defined against (PROTOCOL.md, Align): the object's goal is beside
    the table's long side, its front (+y) facing the table, ``clearance_m`` from the table's edge."""

    top_length_m: PositiveRange = PositiveRange(low=1.2, high=1.4)
    top_width_m: PositiveRange = PositiveRange(low=0.7, high=0.8)
    height_m: PositiveRange = PositiveRange(low=0.72, high=0.76)
    leg_width_m: PositiveFloat = 0.05
    clearance_m: NonNegativeRange = NonNegativeRange(low=0.10, high=0.20)

    @model_validator(mode="after")
    def _buildable(self) -> TableFixture:
        """Legs under the top: a table lower than its top is thick, or legs wider than half the top, is no table."""
        if self.height_m.low <= FIXTURE_TOP_THICKNESS_M:
            raise FieldError("height_m", f"must exceed the top's {FIXTURE_TOP_THICKNESS_M} m thickness, "
                                         f"got low {self.height_m.low}")
        if 2 * self.leg_width_m >= min(self.top_length_m.low, self.top_width_m.low):
            raise FieldError("leg_width_m", f"legs {self.leg_width_m} m wide meet under a top "
                                            f"{min(self.top_length_m.low, self.top_width_m.low)} m across")
        return self


class Placement(StrictModel):
    """Seeded random initial base poses (PROTOCOL.md, 'Robots')."""

    radius_m: PositiveRange = PositiveRange(low=1.5, high=3.0)
    min_base_separation_m: PositiveFloat = 0.8


class CarryConstraints(StrictModel):
    """The task's own motion constraints, over what its instruction implies (the rule-based or
    VLM constraint provider's reading of it); unset fields follow the instruction.

    ``keep_level``: the object's top stays horizontal while carried; ``tilt_limit_deg``: within
    this many degrees (PROTOCOL.md's 10° otherwise). The constraint check of the rollout uses both.
    """

    keep_level: bool | None = None
    tilt_limit_deg: Annotated[float, Field(gt=0, lt=90)] | None = None

    @model_validator(mode="after")
    def _consistent(self) -> CarryConstraints:
        if self.tilt_limit_deg is not None and self.keep_level is False:
            raise FieldError("tilt_limit_deg", "a tilt limit applies to a level carry: keep_level is false")
        return self


class TaskConfig(StrictModel):
    """A task T = [O, p_init, p_end] with its robots: one file under configs/tasks/."""

    name: str
    instruction: str
    num_robots: Annotated[int, Field(ge=1, le=6)] = 2
    num_candidates: Annotated[int, Field(ge=1)] = 10
    object: ObjectSpec = TableFamily()
    start: StartPose = StartPose()
    obstacles: list[PathObstacle] = Field(default_factory=list)
    fixture: TableFixture | None = None
    # the goal's angle tolerance when the task needs its own (PROTOCOL.md: Flip Chr 15°)
    angle_tolerance_deg: PositiveFloat | None = None
    constraints: CarryConstraints = CarryConstraints()
    robot: RobotSpecConfig = RobotSpecConfig()
    motion: Motion = Motion()
    placement: Placement = Placement()

    @model_validator(mode="after")
    def _enough_candidates(self) -> TaskConfig:
        if self.num_candidates < self.num_robots:
            raise ValueError(f"num_candidates ({self.num_candidates}) must be >= num_robots ({self.num_robots})")
        yaw = self.motion.yaw_deg
        if self.fixture is not None and (yaw.low != yaw.high or yaw.low % 90 != 0):
            raise FieldError("motion.yaw_deg", "a fixture stands square to the room: must be one multiple of 90")
        if self.motion.flip_deg and (self.constraints.keep_level or self.constraints.tilt_limit_deg is not None):
            raise FieldError("constraints.keep_level", f"the goal turns the object over (motion.flip_deg "
                                                       f"{self.motion.flip_deg}): it cannot be carried level")
        if self.fixture is not None and self.motion.flip_deg:
            raise FieldError("motion.flip_deg", "a fixture faces the goal's front, which a flipped goal turns "
                                                "towards the ceiling or the floor: must be 0 with a fixture")
        check_room(self)
        return self

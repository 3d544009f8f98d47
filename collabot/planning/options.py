"""Options of the planning stage: IK, stage 1, the stage-2 object path and the carry's timing."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from collabot.options import NonNegativeFloat, PositiveFloat, StrictModel


class PlanningOptions(StrictModel):
    """IK restarts, approach and carry speeds, the stage-2 object path and the carry's timing.

    ``object_path: ompl`` plans the level carry around the scene's boxes (RRT* in x, y, yaw; the
    floor outline of the object and of the robots' bases in their grasp places, grown by
    ``object_clearance_m``); ``straight`` is the direct line. ``timing: toppra`` times the carry on
    one shared path parameter under every robot's joint velocity and acceleration limits;
    ``min_jerk`` is the fixed min-jerk profile.
    """

    # A* on a floor grid is faster than RRT* and never longer on these scenes (benchmarks/stage1.py)
    stage1_base: Literal["astar", "ompl"] = "astar"
    stage1_budget_s: PositiveFloat = 1.0  # OMPL's time cap per stage-1 query (base route, arm move)
    object_path: Literal["ompl", "straight"] = "ompl"
    object_clearance_m: NonNegativeFloat = 0.15
    stage2_budget_s: PositiveFloat = 3.0  # OMPL's time cap per object-path query
    stage2_iterations: Annotated[int, Field(ge=1)] = 2000  # RRT* iterations (the deterministic stop)
    stage2_replans: Annotated[int, Field(ge=0)] = 3  # replans around poses a robot cannot follow
    # ik: per-waypoint IK of every grip site; neo: the closed-chain reactive QP (joint-limit and
    # collision dampers, manipulability, cheaper base motion) integrated along the object path
    follower: Literal["ik", "neo"] = "ik"
    timing: Literal["toppra", "min_jerk"] = "toppra"
    # carry accelerations as a share of the joints' limits (a grasp slips before a motor saturates)
    carry_acceleration_scale: Annotated[float, Field(gt=0, le=1)] = 0.25
    ik_restarts: Annotated[int, Field(ge=1)] = 12
    pregrasp_offset_m: PositiveFloat = 0.10
    object_speed_mps: PositiveFloat = 0.12
    object_yaw_rate_dps: PositiveFloat = 8.0
    lift_speed_mps: PositiveFloat = 0.04
    waypoint_step_m: PositiveFloat = 0.02

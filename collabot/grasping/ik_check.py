"""Whether a chosen grasp set can be reached: balance refinement, then multi-robot IK (Table II's success).

The same steps the episode runs before planning, on the same simulated model, so a selection
counted as a success here is one the pipeline would go on to plan with.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from collabot import episode
from collabot.config import GraspOptions, PlanningOptions, RobotSpecConfig, SimOptions
from collabot.errors import StageFailure
from collabot.grasping.grasp import Candidate, Selection
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import solve_grasp_configurations
from collabot.scene import Scene


@dataclass(frozen=True)
class IKCheck:
    """Whether IK found a collision-free configuration for every robot, why not, and the time taken [s]."""

    feasible: bool
    reason: str
    seconds: float


def check_grasp_ik(scene: Scene, perception: episode.Perception, candidates: list[Candidate],
                   labels: tuple[int, ...], robot: RobotSpecConfig, grasping: GraspOptions,
                   planning: PlanningOptions, sim: SimOptions) -> IKCheck:
    """Refine the labelled candidates for balance and solve the N robots' grasp IK jointly."""
    started = time.perf_counter()
    selection = Selection(labels=tuple(labels), selector="", raw_response="", parse_status="ok", score=0.0)
    try:
        grasps = episode.refine(scene, perception.cloud, perception.center_of_mass_o, candidates, selection, grasping)
        ctx = PlanningContext.from_env(episode.make_env(scene, robot, sim))
        solve_grasp_configurations(ctx, grasps, selection.labels, scene.T_w_init, robot.base_standoff_m,
                                   planning.pregrasp_offset_m, planning.ik_restarts,
                                   payload_n=scene.object.mass * 9.81 / scene.num_robots,
                                   max_torque_fraction=robot.max_torque_fraction)
    except StageFailure as failure:
        return IKCheck(False, f"{failure.category}: {failure.reason}", time.perf_counter() - started)
    return IKCheck(True, "", time.perf_counter() - started)

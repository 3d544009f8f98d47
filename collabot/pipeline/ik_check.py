"""Whether a chosen grasp set can be reached: balance refinement, then multi-robot IK (Table II's success).

The same steps the episode runs before planning, on the same simulated model, so a selection
counted as a success here is one the pipeline would go on to plan with.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from collabot.errors import StageFailure
from collabot.grasping.grasp import Candidate
from collabot.grasping.options import GraspOptions
from collabot.pipeline.steps import Perception, refine
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import GraspIKRequest, solve_grasp_configurations
from collabot.planning.options import PlanningOptions
from collabot.robots.options import RobotSpecConfig
from collabot.scene import Scene
from collabot.sim.env_pool import scene_env
from collabot.sim.options import SimOptions


@dataclass(frozen=True)
class IKCheck:
    """Whether IK found a collision-free configuration for every robot, why not, and the time taken [s]."""

    feasible: bool
    reason: str
    seconds: float


def check_grasp_ik(scene: Scene, perception: Perception, candidates: list[Candidate],
                   labels: tuple[int, ...], robot: RobotSpecConfig, grasping: GraspOptions,
                   planning: PlanningOptions, sim: SimOptions) -> IKCheck:
    """Refine the labelled candidates for balance and solve the N robots' grasp IK jointly."""
    started = time.perf_counter()
    try:
        grasps = refine(scene, perception.cloud, perception.center_of_mass_o, candidates, tuple(labels), grasping)
        with scene_env(scene, robot, sim) as env:
            solve_grasp_configurations(PlanningContext.from_env(env),
                                       GraspIKRequest.for_scene(scene, grasps, labels, robot, planning))
    except StageFailure as failure:
        return IKCheck(False, f"{failure.category}: {failure.reason}", time.perf_counter() - started)
    return IKCheck(True, "", time.perf_counter() - started)

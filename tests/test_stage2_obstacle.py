"""Stage 2 around an obstacle: the planned carry of TABLE-2 past a box, replayed kinematically,
keeps the table and every robot clear of it and the closed chain within 2 mm; a goal inside the
box is a clear planning failure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.geometry import invert_transform, yaw_of
from collabot.perception.options import PerceptionOptions
from collabot.pipeline import steps
from collabot.pipeline.options import StageOptions
from collabot.planning.carry import closed_chain_error
from collabot.planning.context import PlanningContext
from collabot.planning.footprint import outline, overlap, place, rectangle
from collabot.scene import sample_scene
from collabot.sim.env import make_env

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
STAGES = StageOptions(perception=PerceptionOptions(source="mesh", num_points=20000))


def _grasps(task, scene):
    perception = steps.perceive(scene, task.object, task.start, task.robot, STAGES.perception, STAGES.sim)
    candidates = steps.propose_candidates(scene, perception.cloud, STAGES.grasping, task.num_candidates)
    selection = steps.choose_grasps(scene, perception.center_of_mass_o, candidates, STAGES.selection)
    return steps.refine(scene, perception.cloud, perception.center_of_mass_o, candidates, selection.labels,
                          STAGES.grasping), selection


def test_the_carry_goes_round_the_box_with_the_chain_closed():
    task = load_task(ROOT / "configs/tasks/table2_obstacle.yaml")
    scene = sample_scene(task, 1)
    grasps, selection = _grasps(task, scene)
    motion = steps.plan(scene, [steps.GraspSet(selection.labels, tuple(grasps))],
                        task.robot, STAGES.planning, STAGES.sim)
    trajectory = motion.plan.trajectory
    carry = np.isin(trajectory.phase, [trajectory.phase_names.index(n) for n in ("lift", "move", "lower")])
    ctx = PlanningContext.from_env(make_env(scene, task.robot, STAGES.sim))
    config = motion.configs[0]
    box = next(b for b in scene.obstacles if b.name == "obstacle0")
    box_outline = rectangle(box.center[0], box.center[1], box.half_size[0], box.half_size[1])
    shape = outline(scene.object.parts)
    for q in trajectory.q[carry][::5]:
        kin = ctx.robots[config.robot]
        kin.set(ctx.data, q[config.robot])
        T_w_o = kin.site_pose(ctx.data) @ invert_transform(config.T_o_site)  # the object rides on gripper 0
        assert not overlap(place(shape, T_w_o[0, 3], T_w_o[1, 3], yaw_of(T_w_o[:3, :3])), box_outline)
        assert ctx.collisions(q, T_w_o, grasping=True) == []
    position, rotation = closed_chain_error(ctx, trajectory.q[carry])
    assert position <= 0.002 and rotation <= np.deg2rad(0.5)
    assert motion.plan.object_path_length_m > 3.3  # longer than the 3.24 m straight carry: it went round


def test_a_goal_inside_the_box_is_a_clear_stage2_failure():
    task = load_task(ROOT / "configs/tasks/table2_obstacle.yaml")
    task = task.model_copy(update={"obstacles": [task.obstacles[0].model_copy(update={"along": 1.0,
                                                                                     "lateral_m": 0.0})]})
    scene = sample_scene(task, 1)
    grasps, selection = _grasps(task, scene)
    with pytest.raises(StageFailure, match="goal pose collides with obstacle obstacle0") as failure:
        steps.plan(scene, [steps.GraspSet(selection.labels, tuple(grasps))],
                        task.robot, STAGES.planning, STAGES.sim)
    assert failure.value.category == "planning_stage2"

"""Slip recovery end to end in robosuite: a carry on fingertip grasps starts to slide, is stopped,
set down and carried again with another grasp set, planned from where the robots stand."""

from __future__ import annotations

import numpy as np
import pytest
from fingertip import fingertip_grasp

from collabot.perception.options import PerceptionOptions
from collabot.pipeline import steps
from collabot.pipeline.options import StageOptions
from collabot.scene import sample_scene
from collabot.scene.options import Motion, TaskConfig
from collabot.sim.options import RecoveryOptions
from collabot.sim.outcome import judge_rollout

pytestmark = pytest.mark.slow


def test_a_slipping_carry_is_set_down_and_carried_again_with_the_next_grasp_set():
    task = TaskConfig(name="hold", instruction="Lift the table.", motion=Motion(translate_m=0.0, yaw_deg=0.0))
    stages = StageOptions(perception=PerceptionOptions(source="mesh"), recovery=RecoveryOptions(enabled=True))
    scene = sample_scene(task, seed=3)
    perception = steps.perceive(scene, task.object, task.start, task.robot, stages.perception, stages.sim)
    candidates = steps.propose_candidates(scene, perception.cloud, stages.grasping, task.num_candidates)
    selection = steps.choose_grasps(scene, perception.center_of_mass_o, candidates, stages.selection)
    sets = steps.refine_sets(scene, perception.cloud, perception.center_of_mass_o, candidates, selection,
                             stages.grasping)
    # the selection's grasps backed off to their fingertips: they lift the table, then slide
    bad = steps.GraspSet(sets[0].labels, tuple(fingertip_grasp(g, stages.grasping.finger_depth_m, -0.004)
                                               for g in sets[0].grasps))
    motion = steps.plan(scene, [bad], task.robot, stages.planning, stages.sim)

    def refiner(labels: tuple[int, ...]) -> steps.GraspSet:
        return steps.refined_set(scene, perception.cloud, perception.center_of_mass_o, candidates, labels,
                                 stages.grasping)

    recovery = steps.recovery_for([bad, *sets[1:]], refiner, task.robot, stages.planning, stages.sim,
                                  stages.recovery, stages.selection.grasp_sets)
    record = steps.simulate(scene, motion, task.robot, stages.sim, recovery=recovery)
    assert len(record.recoveries) == 1 and "slid" in record.recoveries[0], record.recoveries
    assert record.stop is None  # the carry after the recovery ran to its end
    verdict = judge_rollout(record, scene.T_w_end, stages.success, tilt_limit_deg=10.0)
    assert verdict.success, verdict.reason
    assert record.max_slip_m < stages.success.slip_limit_m and record.lift_height_m > 0.05
    assert np.isfinite(record.grip_force_n)
    # unwatched, the same plan slides out of the fingers
    plain = steps.simulate(scene, motion, task.robot, stages.sim)
    assert not judge_rollout(plain, scene.T_w_end, stages.success, tilt_limit_deg=10.0).success

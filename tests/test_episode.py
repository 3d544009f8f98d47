"""One TABLE-2 episode with real physics: a friction grasp lifts and carries the table."""

from __future__ import annotations

import numpy as np
import pytest

from collabot.config import load_experiment
from collabot.pipeline import run_episode, steps
from collabot.scene import episode_seed, sample_scene
from collabot.sim.env import make_env
from collabot.store import ArtifactStore

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def smoke():
    return load_experiment(__import__("pathlib").Path(__file__).parents[1] / "configs/experiments/smoke.yaml")


def test_scene_is_seeded_and_episode_seeds_do_not_depend_on_batch(smoke):
    task = smoke.tasks[0].task
    seed = episode_seed(smoke.seed, 0, 1)
    a, b = sample_scene(task, seed), sample_scene(task, seed)
    np.testing.assert_array_equal(a.base_poses, b.base_poses)
    assert a.object.id == b.object.id
    assert episode_seed(0, 0, 1) != episode_seed(0, 0, 2) != episode_seed(0, 1, 1)
    radii = np.linalg.norm(a.base_poses[:, :2], axis=1)
    assert np.all((radii >= 1.5) & (radii <= 3.0))
    np.testing.assert_allclose(np.linalg.norm(a.T_w_end[:2, 3]), 1.0)


def test_episode_lifts_and_carries_the_table_by_friction(smoke, tmp_path):
    task, stages = smoke.tasks[0].task, smoke.stages
    seed = episode_seed(smoke.seed, 0, 0)
    result = run_episode(task, stages, seed, ArtifactStore(tmp_path))
    assert result.success, result.failure_reason
    assert result.lift_height_m > 0.06
    assert result.max_slip_m < 0.03 and result.max_tilt_deg < 10
    assert result.final_position_error_m < 0.05 and result.final_angle_error_deg < 10
    assert set(result.timings) >= {"perception", "candidates", "selection", "ik", "stage1", "stage2", "rollout"}
    # no weld or other equality ties the object to a gripper: the grasp is contact and friction only
    env = make_env(sample_scene(task, seed), task.robot, stages.sim)
    model = env.mj_model
    object_bodies = {env.object_body_id}
    for k in range(model.neq):
        assert model.eq_obj1id[k] not in object_bodies and model.eq_obj2id[k] not in object_bodies


def test_planning_is_deterministic(smoke):
    task, stages = smoke.tasks[0].task, smoke.stages
    scene = sample_scene(task, episode_seed(smoke.seed, 0, 2))
    perception = steps.perceive(scene, task.object, task.start, task.robot, stages.perception, stages.sim)
    cloud = perception.cloud
    candidates = steps.propose_candidates(scene, cloud, stages.grasping, task.num_candidates)
    selection = steps.choose_grasps(scene, perception.center_of_mass_o, candidates, stages.selection)
    grasps = steps.refine(scene, cloud, perception.center_of_mass_o, candidates, selection.labels, stages.grasping)
    plans = [steps.plan(scene, [steps.GraspSet(selection.labels, tuple(grasps))],
                        task.robot, stages.planning, stages.sim) for _ in range(2)]
    np.testing.assert_array_equal(plans[0].plan.trajectory.q, plans[1].plan.trajectory.q)
    assert plans[0].plan.closed_chain_position_error < 1e-3

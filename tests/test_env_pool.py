"""The per-process environment pool: a reused environment starts exactly where a fresh build does,
so sharing one compiled model between an episode's stages cannot change its result."""

from __future__ import annotations

import threading
from pathlib import Path

import mujoco
import numpy as np
import pytest

from collabot.config import load_task
from collabot.perception.camera import SceneRenderer
from collabot.planning.context import PlanningContext
from collabot.scene import sample_scene
from collabot.sim.env import make_env
from collabot.sim.env_pool import EnvPool
from collabot.sim.options import PerturbationOptions, SimOptions
from collabot.sim.perturbation import perturb_object
from collabot.sim.tracking import JointTracker

pytestmark = pytest.mark.slow  # builds robosuite models: about a second each

ROOT = Path(__file__).parents[1]
STEPS = 150


@pytest.fixture(scope="module")
def scene_and_task():
    task = load_task(ROOT / "configs/tasks/table2.yaml")
    return sample_scene(task, 3), task


def _track(env, target_offset: float) -> np.ndarray:
    """Drive every arm joint ``target_offset`` rad off home with closed grippers; the final qpos."""
    q_home = PlanningContext.from_env(env).q_home
    tracker = JointTracker(env)
    tracker.update_dynamics(np.zeros((len(q_home), 3)))
    target = q_home.copy()
    target[:, 3:] += target_offset
    grip = np.ones(len(q_home))
    for _ in range(STEPS):
        tracker.apply(target, np.zeros_like(q_home), grip, env.mj_model.opt.timestep)
        mujoco.mj_step(env.mj_model, env.mj_data)
    return env.mj_data.qpos.copy()


def test_a_returned_environment_comes_back_as_a_fresh_build_would(scene_and_task):
    scene, task = scene_and_task
    sim = SimOptions()
    pool = EnvPool()
    with pool.checkout(scene, task.robot, sim) as env:
        used = env
        _track(env, 0.3)  # the physics state moves far from the start
        env.set_gripper_gain(1.0)  # as the rollout's release does
        renderer = SceneRenderer(env.mj_model, 64, 48, 20.0)  # perception sets the field of view
        renderer.capture(env.mj_data, np.eye(4), 0)
        renderer.close()
    fresh = make_env(scene, task.robot, sim)
    with pool.checkout(scene, task.robot, sim) as env:
        assert env is used and (pool.builds, pool.reuses) == (1, 1)
        for field in ("qpos", "qvel", "act", "ctrl", "qacc_warmstart", "qfrc_applied", "xpos"):
            np.testing.assert_array_equal(getattr(env.mj_data, field), getattr(fresh.mj_data, field), err_msg=field)
        np.testing.assert_array_equal(env.mj_model.actuator_gainprm, fresh.mj_model.actuator_gainprm)
        assert env.mj_model.vis.global_.fovy == fresh.mj_model.vis.global_.fovy
        assert env.mj_model.opt.integrator == fresh.mj_model.opt.integrator
        # and the physics from there is bitwise the fresh build's
        np.testing.assert_array_equal(_track(env, 0.1), _track(fresh, 0.1))


def test_a_changed_model_is_not_returned_and_users_never_share(scene_and_task):
    scene, task = scene_and_task
    sim = SimOptions()
    pool = EnvPool()
    with pool.checkout(scene, task.robot, sim, keep=False) as env:
        perturb_object(env, PerturbationOptions(mass_scale=1.3))
    seen: list[object] = []
    inside = threading.Barrier(2)

    def user() -> None:
        with pool.checkout(scene, task.robot, sim) as shared:
            seen.append(shared)
            inside.wait()  # both hold one at the same time

    threads = [threading.Thread(target=user) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert seen[0] is not seen[1] and env not in seen
    assert pool.builds == 3 and pool.reuses == 0
    with pool.checkout(scene, task.robot, sim.model_copy(update={"noslip_iterations": 3})) as other:
        assert other.mj_model.opt.noslip_iterations == 3  # other physics options: another model
    assert pool.builds == 4

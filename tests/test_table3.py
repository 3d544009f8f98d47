"""Table III's tasks: every task config starts an episode, N = 6 robots step, the scenes follow
the protocol (shared instances, Flip Chr's goal, Align's table), and the report takes the paper's layout."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from collabot.config import load_experiment, load_task
from collabot.geometry import angle_between_rotations
from collabot.pipeline.episode_sheet import draw_episode_sheet
from collabot.planning.carry import plan_turnover_path
from collabot.report.table3 import failure_layout, success_layout, write_table3
from collabot.result import EpisodeResult
from collabot.scene import episode_seed, instance_seed, sample_scene
from collabot.scene.options import Placement, TaskConfig
from collabot.sim.env import make_env
from collabot.sim.options import SimOptions
from collabot.sim.tracking import JointTracker

pytestmark = pytest.mark.slow  # physics models and simulator imports: seconds per test

ROOT = Path(__file__).parents[1]
TASK_FILES = sorted((ROOT / "configs/tasks").glob("*.yaml"))


def _planning_joints(env, tracker: JointTracker) -> np.ndarray:
    """(N, n) every robot's current base and arm joint positions, the tracker's command layout."""
    return env.mj_data.qpos[tracker.command_qpos]


@pytest.mark.parametrize("path", TASK_FILES, ids=lambda p: p.stem)
def test_each_task_config_loads_and_its_first_episode_starts(path):
    task = load_task(path)
    scene = sample_scene(task, episode_seed(0, 0, 0), instance_seed(0, 0, 0))
    env = make_env(scene, task.robot, SimOptions())
    start = env.object_pose()
    tracker = JointTracker(env)
    q_home = _planning_joints(env, tracker)
    tracker.update_dynamics(np.zeros((scene.num_robots, 3)))
    for _ in range(100):
        tracker.apply(q_home, np.zeros_like(q_home), np.zeros(scene.num_robots), env.mj_model.opt.timestep)
        env.sim.step()
    # the object rests where the scene put it (on its legs, or tipped onto its block)
    assert np.linalg.norm(env.object_pose()[:3, 3] - start[:3, 3]) < 0.01
    assert len(scene.base_poses) == task.num_robots


def test_six_robots_can_be_placed_and_stepped():
    task = TaskConfig(name="six", instruction="Lift the table.", num_robots=6, num_candidates=12,
                      placement=Placement(radius_m=(1.8, 3.2), min_base_separation_m=0.8))
    scene = sample_scene(task, 11)
    bases = scene.base_poses[:, :2]
    gaps = np.linalg.norm(bases[:, None] - bases[None], axis=2)[np.triu_indices(6, 1)]
    assert gaps.min() >= 0.8
    env = make_env(scene, task.robot, SimOptions())
    assert len(env.robots) == 6
    tracker = JointTracker(env)
    q = _planning_joints(env, tracker)
    q_target = q.copy()
    q_target[:, 0] += 0.1  # every base drives 10 cm forward
    tracker.update_dynamics(np.zeros((6, 3)))
    for step in range(1000):  # 2 s
        tracker.apply(q_target, np.zeros_like(q), np.zeros(6), env.mj_model.opt.timestep)
        env.sim.step()
        if step % 10 == 0:
            tracker.update_dynamics(np.zeros((6, 3)))
    moved = env.mj_data.qpos[tracker.command_qpos[:, 0]]
    assert np.all(np.isfinite(env.mj_data.qpos))
    np.testing.assert_allclose(moved, q_target[:, 0], atol=0.02)


def test_table3_episodes_share_five_instances_across_two_placements():
    config = load_experiment(ROOT / "configs/experiments/table3.yaml")
    assert [e.task.name for e in config.tasks] == ["tbl", "chr", "flip_chr", "align", "tbl3"]
    entry = config.tasks[1]
    assert entry.episodes == 10 and entry.instances == 5
    scenes = [sample_scene(entry.task, episode_seed(0, 1, k), instance_seed(0, 1, k % 5)) for k in (0, 5, 1)]
    assert scenes[0].object.id == scenes[1].object.id != scenes[2].object.id
    assert not np.allclose(scenes[0].base_poses, scenes[1].base_poses)
    distance = np.linalg.norm(scenes[0].T_w_end[:2, 3])
    assert 1.0 <= distance <= 1.5


def test_flip_goal_lies_the_chair_on_its_back_on_the_floor():
    task = load_task(ROOT / "configs/tasks/flip_chr.yaml")
    scene = sample_scene(task, 2)
    R = scene.T_w_end[:3, :3]
    assert np.isclose(np.rad2deg(angle_between_rotations(np.eye(3), R)), 90.0)
    np.testing.assert_allclose(R[:, 2], [0.0, -1.0, 0.0], atol=1e-9)  # up now points backwards
    lowest = (scene.object.mesh().vertices @ R.T + scene.T_w_end[:3, 3])[:, 2].min()
    assert abs(lowest) < 1e-9
    assert task.angle_tolerance_deg == 15.0


def test_turnover_path_starts_and_ends_on_the_poses_and_stays_above_the_floor():
    scene = sample_scene(load_task(ROOT / "configs/tasks/flip_chr.yaml"), 2)
    vertices = scene.object.mesh().vertices
    path = plan_turnover_path(vertices, scene.T_w_init, scene.T_w_end, 0.05, 0.02, np.array([0.0, -0.07, 0.43]))
    poses = np.concatenate([path.lift, path.move, path.lower])
    np.testing.assert_allclose(poses[-1], scene.T_w_end, atol=1e-9)
    lowest = [float((vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min()) for T in path.move]
    assert min(lowest) >= 0.05 - 1e-9
    steps = [angle_between_rotations(a[:3, :3], b[:3, :3]) for a, b in itertools.pairwise(poses)]
    assert max(steps) < np.deg2rad(3.0)


def test_align_places_the_table_beside_the_goal_facing_the_chair():
    task = load_task(ROOT / "configs/tasks/align.yaml")
    scene = sample_scene(task, 4)
    top = next(b for b in scene.obstacles if b.name == "fixture_top")
    vertices = scene.object.mesh().vertices @ scene.T_w_end[:3, :3].T + scene.T_w_end[:3, 3]
    facing = scene.T_w_end[:3, 1]  # the chair's front at the goal points at the table
    edge = float(top.center[:2] @ facing[:2] - top.half_size[:2] @ np.abs(facing[:2]))
    gap = edge - float((vertices[:, :2] @ facing[:2]).max())
    assert 0.10 <= gap <= 0.20
    assert len([b for b in scene.obstacles if b.name.startswith("fixture_leg")]) == 4


def test_a_fixture_needs_a_square_yaw():
    from collabot.config import ConfigError
    from collabot.options import validate

    data = {"name": "a", "instruction": "x", "motion": {"yaw_deg": 30.0}, "fixture": {}}
    with pytest.raises(ConfigError, match="multiple of 90"):
        validate(TaskConfig, data, "align.yaml")


def _result(task: str, episode: int, success: bool, category: str = "") -> EpisodeResult:
    return EpisodeResult(task=task, episode=episode, seed=episode, success=success, failure_category=category,
                         failure_reason="", object_id="x", object_mass_kg=5.0, num_robots=2,
                         perception_source="cameras", selector="geometric")


def test_table3_layout_puts_ours_beside_the_paper(tmp_path):
    results = [_result("tbl", 0, True), _result("tbl", 1, False, "slip_or_drop"),
               _result("flip_chr", 0, False, "ik_infeasible"), _result("flip_chr", 1, True),
               _result("tilted_table", 0, False, "pose_error")]
    success = success_layout(results)
    assert list(success.columns) == ["method", "Tbl", "Flip Chr", "tilted_table", "overall"]
    assert list(success["Tbl"]) == ["8/10", "0/10", "1/2 [9, 91]"]  # ours with its 95 % Wilson interval
    assert list(success["tilted_table"]) == ["–", "–", "0/1 [0, 79]"]
    assert success["overall"].iloc[0] == "70 %" and success["overall"].iloc[2] == "40 % [12, 77]"
    failures = failure_layout(results).set_index("paper cause")
    assert failures.loc["unstable local grasp", "ours"] == 1 and failures.loc["unstable local grasp", "paper"] == 3
    assert failures.loc["other", "our categories"] == "pose_error ×1"
    assert failures.loc["total", "ours"] == 3 and failures.loc["total", "paper"] == 14
    assert failures.loc["total", "ours, of episodes [95 % CI]"] == "60 % [23, 88]"
    files = write_table3(results, tmp_path, "demo")
    assert sorted(f.name for f in files) == ["failures.csv", "failures.md", "success.csv", "success.md", "success.tex"]
    tex = (tmp_path / "success.tex").read_text()
    assert r"\toprule" in tex and r"\textbf{8/10}" in tex and r"Flip Chr" in tex


def test_episode_sheet_draws_a_scene_without_a_plan():
    task = load_task(ROOT / "configs/tasks/chr.yaml")
    scene = sample_scene(task, 1)
    overview = np.zeros((90, 120, 3), dtype=np.uint8)
    sheet = draw_episode_sheet(scene, overview, None, [], [], None, "ik_infeasible: robot 0")
    assert sheet.ndim == 3 and sheet.shape[2] == 3 and sheet.shape[0] > 300
    assert sheet.std() > 0  # something was drawn

"""Per-step cost of the closed-chain reactive QP (collabot.planning.neo) and the chain error it keeps.

Usage: ``.venv/bin/python benchmarks/neo_qp.py [--seed S] [--dt DT]``. For N = 2 (TABLE-2), N = 3
(TABLE-3) and N = 4 (TABLE-3's large table with four robots) it tracks the task's object path
(lift, 1 m move with a 30° turn, lower) once per QP backend and prints the median and 95th
percentile QP solve time, the whole control step (distances, Jacobians, QP), the closed-chain
error and how many object poses were flagged as not followed. Measured in this run, on this machine.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.perception import sample_object_cloud
from collabot.pipeline import steps
from collabot.pipeline.options import StageOptions
from collabot.planning.carry import plan_object_path
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import GraspConfiguration, GraspIKRequest, solve_grasp_configurations
from collabot.planning.neo import ClosedChainQP, NeoOptions, timed_object_poses, track_object_path
from collabot.scene import sample_scene
from collabot.scene.options import TaskConfig
from collabot.sim.env import make_env

ROOT = Path(__file__).resolve().parents[1]


def grasped_scene(task: TaskConfig, seed: int) -> tuple[PlanningContext, list[GraspConfiguration], np.ndarray]:
    """Planning context, grasp configurations (by robot) and the object waypoints of one episode."""
    stages = StageOptions()
    scene = sample_scene(task, seed)
    cloud = sample_object_cloud(scene.object, scene.T_w_init, 6000, 0.002, np.random.default_rng(0))
    com = scene.object.center_of_mass
    candidates = steps.propose_candidates(scene, cloud, stages.grasping, task.num_candidates)
    selection = steps.choose_grasps(scene, com, candidates, stages.selection)
    grasps = steps.refine(scene, cloud, com, candidates, selection.labels, stages.grasping)
    ctx = PlanningContext.from_env(make_env(scene, task.robot, stages.sim))
    configs = solve_grasp_configurations(ctx, GraspIKRequest.for_scene(scene, grasps, selection.labels, task.robot,
                                                                    stages.planning))
    path = plan_object_path(scene.T_w_init, scene.T_w_end, scene.lift_m, 0.05)
    waypoints = np.concatenate([scene.T_w_init[None], path.lift, path.move, path.lower])
    return ctx, sorted(configs, key=lambda c: c.robot), waypoints


def tasks() -> list[tuple[str, TaskConfig]]:
    table3 = load_task(ROOT / "configs" / "tasks" / "table3.yaml")
    return [("TABLE-2", load_task(ROOT / "configs" / "tasks" / "table2.yaml")), ("TABLE-3", table3),
            ("TABLE-3, 4 robots", table3.model_copy(update={"num_robots": 4, "num_candidates": 20}))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--dt", type=float, default=0.05, help="control step [s]")
    args = parser.parse_args()
    options = NeoOptions()
    print(f"{'task':<18} {'N':>2} {'backend':<9} {'solve ms (med/p95)':>19} {'step ms (med/p95)':>18} "
          f"{'chain mm':>9} {'chain deg':>9} {'blocked':>8} {'steps':>6}")
    for name, task in tasks():
        try:
            ctx, configs, waypoints = grasped_scene(task, args.seed)
        except StageFailure as failure:
            print(f"{name:<18} {task.num_robots:>2} skipped: {failure.category}: {failure.reason}")
            continue
        poses = timed_object_poses(waypoints, args.dt, 0.12, np.deg2rad(8.0))
        q_start = np.array([c.q_grasp for c in configs])
        n = ctx.robots[0].num_joints
        for backend in ("clarabel", "cvxpy"):
            qp = ClosedChainQP(len(configs), n, options.weights(n), options.slack_weight,
                               options.pairs_per_robot * len(configs), backend=backend)
            _, info = track_object_path(ctx, configs, q_start, poses, args.dt, options, qp)
            solve, step = 1e3 * info.solve_s[1:], 1e3 * info.step_s[1:]  # the first cvxpy solve compiles
            print(f"{name:<18} {len(configs):>2} {backend:<9} "
                  f"{np.median(solve):>9.2f} / {np.percentile(solve, 95):>6.2f} "
                  f"{np.median(step):>9.2f} / {np.percentile(step, 95):>5.2f} "
                  f"{1e3 * info.closed_chain_position:>9.3f} {np.rad2deg(info.closed_chain_rotation):>9.3f} "
                  f"{len(info.blocked):>8} {len(poses) - 1:>6}")


if __name__ == "__main__":
    main()

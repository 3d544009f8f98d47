"""Stage 1 planning time and route length: the A* grid route vs OMPL's SE(2) base path; the arm's RRTConnect.

Usage: ``.venv/bin/python benchmarks/stage1.py [--seeds N]``. On TABLE-2 scenes 0..N-1, robot 0
drives from its initial base to a pose facing the table 0.9 m from its edge on the side away from
the robot, so the route has to go round the table (robot 1 parked as a disc, as in stage 1). Prints
per scene the A* and OMPL (RRT*, Informed RRT*) times and pivot route lengths. Then, parked facing
the table 0.5 m from that edge, the arm moves from home to a fixed joint goal: the planner's time
(on these scenes the straight move is free, so this is the fast path's cost; the searched case,
round the table, is ``tests/test_stage1.py``), or why it was not planned.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.pipeline.options import StageOptions
from collabot.planning.approach import plan_base_route
from collabot.planning.context import PlanningContext
from collabot.planning.floor_obstacles import scene_floor_obstacles
from collabot.planning.stage1 import Stage1Options, plan_arm_path_ompl, plan_base_path_ompl
from collabot.scene import sample_scene
from collabot.sim.env import make_env

ROOT = Path(__file__).resolve().parents[1]
ARM_GOAL = np.array([1.67, 0.6, 0.05, -0.46, 0.82, 0.3])


def _far_side(ctx: PlanningContext, scene, q_start: np.ndarray, standoff: float) -> np.ndarray:
    """(3,) base joints of robot 0 facing the table ``standoff`` [m] from its edge, on the side away from it."""
    R = scene.T_w_init[:2, :2]
    centre = scene.T_w_init[:2, 3]
    half = np.abs(np.array([[p.center[0], p.center[1]] for p in scene.object.parts])).max(axis=0) \
        + np.array([p.half_extents[:2] for p in scene.object.parts]).max(axis=0)
    away = R.T @ (centre - ctx.pivot_world(0, q_start))
    axis = int(np.argmax(np.abs(away) / half))
    direction = np.zeros(2)
    direction[axis] = np.sign(away[axis])
    pivot = centre + R @ (direction * (half[axis] + standoff))
    heading = float(np.arctan2(*(-(R @ direction))[::-1]))
    q = ctx.base_joints_at_pivot(0, pivot, heading)
    q[2] += 2 * np.pi * np.round((q_start[2] - q[2]) / (2 * np.pi))  # turn the short way
    return q


def _length(ctx: PlanningContext, path: np.ndarray) -> float:
    pivots = np.array([ctx.pivot_world(0, q) for q in path])
    return float(np.linalg.norm(np.diff(pivots, axis=0), axis=1).sum())


def _timed(plan):
    started = time.perf_counter()
    try:
        result = plan()
    except StageFailure as failure:
        return time.perf_counter() - started, str(failure)
    return time.perf_counter() - started, result


def _benchmark_scene(task, seed: int) -> str:
    """Print the base planners' rows for TABLE-2 scene ``seed``; return the arm planner's row."""
    scene = sample_scene(task, seed)
    ctx = PlanningContext.from_env(make_env(scene, task.robot, StageOptions().sim))
    q_start = ctx.q_home[0, :3]
    goal = _far_side(ctx, scene, q_start, 0.9)
    obstacles = scene_floor_obstacles(scene, {j: ctx.pivot_world(j, ctx.q_home[j, :3])
                                              for j in range(1, len(ctx.robots))})
    runs = {"A*": lambda: plan_base_route(ctx, 0, q_start, goal, obstacles)}
    for planner in ("rrtstar", "informed_rrtstar"):
        options = Stage1Options(planner=planner, seed=seed + 1)
        runs[f"OMPL {planner}"] = lambda o=options: plan_base_path_ompl(ctx, 0, q_start, goal, obstacles, o)
    for name, plan in runs.items():
        elapsed, result = _timed(plan)
        length = f"{_length(ctx, result):9.3f}" if isinstance(result, np.ndarray) else f"  {result}"
        print(f"{seed:5d} {name:<21} {elapsed:7.3f} {length}")
    q = ctx.q_home.copy()
    q[0, :3] = _far_side(ctx, scene, q_start, 0.5)
    elapsed, result = _timed(lambda: plan_arm_path_ompl(ctx, q, 0, np.r_[q[0, :3], ARM_GOAL], scene.T_w_init,
                                                        Stage1Options(seed=seed + 1)))
    outcome = f"{len(result)} waypoints" if isinstance(result, np.ndarray) else result
    return f"{seed:5d} {'arm RRTConnect':<21} {elapsed:7.3f}   {outcome}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="TABLE-2 scenes 0..N-1")
    args = parser.parse_args()
    task = load_task(ROOT / "configs/tasks/table2.yaml")
    print(f"{'scene':>5} {'planner':<21} {'time s':>7} {'length m':>9}")
    arm_lines = [_benchmark_scene(task, seed) for seed in range(args.seeds)]
    print("\n".join(arm_lines))


if __name__ == "__main__":
    main()

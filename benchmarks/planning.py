"""IK, stage-1 and stage-2 planning times for N = 2, 3, 4 robots, with success, path lengths and the
closed-chain QP's step time.

Usage: ``.venv/bin/python benchmarks/planning.py [--seeds 3] [--follower ik|neo]``. The object cloud
is sampled from the true surface (``perception.source: mesh``) so only planning is timed; scenes:
TABLE-2 (N = 2), TABLE-2 with a box beside its path, TABLE-3 (N = 3) and TABLE-3 carried by four.
Wall-clock times on this machine.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.perception.options import PerceptionOptions
from collabot.pipeline import steps
from collabot.pipeline.options import StageOptions
from collabot.planning.carry import plan_object_path
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import GraspIKRequest, solve_grasp_configurations
from collabot.planning.neo import track_object_path
from collabot.planning.object_path import move_length
from collabot.planning.options import PlanningOptions
from collabot.scene import sample_scene
from collabot.sim.env import make_env

ROOT = Path(__file__).resolve().parents[1]
SCENES = (("TABLE-2", "table2.yaml", None), ("TABLE-2 + box", "table2_obstacle.yaml", None),
          ("TABLE-3", "table3.yaml", None), ("TABLE-3, N=4", "table3.yaml", 4))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--follower", default="ik", choices=["ik", "neo"])
    args = parser.parse_args()
    stages = StageOptions(perception=PerceptionOptions(source="mesh", num_points=20000),
                          planning=PlanningOptions(follower=args.follower))
    print(f"follower {args.follower}; times [s]; path = object move length [m] (straight line in brackets)")
    print(f"{'scene':<15}{'N':>3}{'seed':>6}{'IK':>7}{'stage 1':>9}{'stage 2':>9}{'path':>14}{'chain [mm]':>12}"
          f"{'QP step [ms]':>14}  result")
    for label, file, robots in SCENES:
        task = load_task(ROOT / "configs" / "tasks" / file)
        if robots:
            task = task.model_copy(update={"num_robots": robots, "num_candidates": 5 * robots})
        rows = []
        for seed in range(args.seeds):
            rows.append(_run(label, task, seed, stages))
        done = [r for r in rows if r is not None]
        if done:
            print(f"{'  median':<24}{statistics.median(r[0] for r in done):>7.2f}"
                  f"{statistics.median(r[1] for r in done):>9.2f}{statistics.median(r[2] for r in done):>9.2f}")


def _run(label: str, task, seed: int, stages: StageOptions) -> tuple[float, float, float] | None:
    scene = sample_scene(task, seed)
    perception = steps.perceive(scene, task.object, task.start, task.robot, stages.perception, stages.sim)
    candidates = steps.propose_candidates(scene, perception.cloud, stages.grasping, task.num_candidates)
    prefix = f"{label:<15}{task.num_robots:>3}{seed:>6}"
    try:
        selection = steps.choose_grasps(scene, perception.center_of_mass_o, candidates, stages.selection)
        grasps = steps.refine(scene, perception.cloud, perception.center_of_mass_o, candidates, selection.labels,
                                stages.grasping)
        ctx = PlanningContext.from_env(make_env(scene, task.robot, stages.sim))
        started = time.perf_counter()
        configs = solve_grasp_configurations(ctx, GraspIKRequest.for_scene(scene, grasps, selection.labels, task.robot,
                                                                    stages.planning))
        ik_s = time.perf_counter() - started
        motion = steps.plan(scene, [steps.GraspSet(selection.labels, tuple(grasps))],
                        task.robot, stages.planning, stages.sim)
    except StageFailure as failure:
        print(f"{prefix}  {failure.category}: {failure.reason[:70]}")
        return None
    plan = motion.plan
    straight = move_length(plan_object_path(scene.T_w_init, scene.T_w_end, scene.lift_m, 0.02).move)
    qp_ms = _qp_step_ms(ctx, configs, scene)
    print(f"{prefix}{ik_s:>7.2f}{plan.stage1_s:>9.2f}{plan.stage2_s:>9.2f}{plan.object_path_length_m:>7.2f}"
          f" ({straight:>4.2f})"
          f"{1000 * plan.closed_chain_position_error:>12.2f}{qp_ms:>14.2f}  planned")
    return ik_s, plan.stage1_s, plan.stage2_s


def _qp_step_ms(ctx: PlanningContext, configs, scene) -> float:
    """Median closed-chain QP step over 40 steps of a short straight lift."""
    lift = plan_object_path(scene.T_w_init, scene.T_w_end, 0.08, 0.002).lift
    q = ctx.q_home.copy()
    for c in configs:
        q[c.robot] = c.q_grasp
    _, info = track_object_path(ctx, configs, q, np.concatenate([scene.T_w_init[None], lift[:40]]), 0.05)
    return 1000 * float(np.median(info.step_s))


if __name__ == "__main__":
    main()

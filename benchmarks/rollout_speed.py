"""Real-time factor of the physics rollout (simulated seconds per wall-clock second), no cameras.

Usage: ``.venv/bin/python benchmarks/rollout_speed.py [--seconds 5]``. N = 2, 3 and 6 robots round
a TABLE-3 table hold their home posture under the joint trackers the rollout uses (the same
``JointTracker.apply`` + ``mj_step`` loop, with the payload feed-forward updated every 10 steps).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

from collabot.config import load_task
from collabot.options import Range
from collabot.pipeline.options import StageOptions
from collabot.planning.context import PlanningContext
from collabot.scene import sample_scene
from collabot.scene.options import Placement
from collabot.sim.env import make_env
from collabot.sim.tracking import JointTracker

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    base = load_task(ROOT / "configs" / "tasks" / "table3.yaml")
    sim = StageOptions().sim
    print(f"{'N':>3}{'sim [s]':>9}{'wall [s]':>10}{'real-time factor':>18}{'step [ms]':>11}")
    for robots in (2, 3, 6):
        task = base.model_copy(update={"num_robots": robots, "num_candidates": max(15, robots),
                                       "placement": Placement(radius_m=Range(low=1.8, high=3.2),
                                                              min_base_separation_m=0.9)})
        env = make_env(sample_scene(task, 0), task.robot, sim)
        q_home = PlanningContext.from_env(env).q_home
        tracker = JointTracker(env)
        model, data = env.mj_model, env.mj_data
        steps = int(args.seconds / model.opt.timestep)
        zero, grip = np.zeros_like(q_home), np.zeros(robots)
        started = time.perf_counter()
        for step in range(steps):
            if step % 10 == 0:
                tracker.update_dynamics(np.zeros((robots, 3)))
            tracker.apply(q_home, zero, grip, model.opt.timestep)
            mujoco.mj_step(model, data)
        wall = time.perf_counter() - started
        print(f"{robots:>3}{args.seconds:>9.1f}{wall:>10.2f}{args.seconds / wall:>18.2f}{1000 * wall / steps:>11.3f}")


if __name__ == "__main__":
    main()

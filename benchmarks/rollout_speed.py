"""Real-time factor of the physics rollout (simulated seconds per wall-clock second), no cameras.

Usage: ``.venv/bin/python benchmarks/rollout_speed.py [--seconds 5]``. N = 2, 3 and 6 robots round
a TABLE-3 table hold their home posture under the joint trackers the rollout uses (the same
``JointTracker.apply`` + ``mj_step`` loop, with the payload feed-forward updated every 10 steps),
then again with the compliant closed-chain layer (``stages.compliance``) running as in a carry:
its maps rebuilt every 10 steps, its admittance stepped every step. The last column is that
loop's step time over the first's, measured one after the other in this process.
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
from collabot.sim.compliance import ChainAdmittance
from collabot.sim.env import make_env
from collabot.sim.options import ComplianceOptions
from collabot.sim.tracking import JointTracker

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    base = load_task(ROOT / "configs" / "tasks" / "table3.yaml")
    sim = StageOptions().sim
    print(f"{'N':>3}{'sim [s]':>9}{'wall [s]':>10}{'real-time factor':>18}{'step [ms]':>11}{'compliant':>11}")
    for robots in (2, 3, 6):
        task = base.model_copy(update={"num_robots": robots, "num_candidates": max(15, robots),
                                       "placement": Placement(radius_m=Range(low=1.8, high=3.2),
                                                              min_base_separation_m=0.9)})
        env = make_env(sample_scene(task, 0), task.robot, sim)
        q_home = PlanningContext.from_env(env).q_home
        walls = [hold(env, q_home, args.seconds, compliant) for compliant in (False, True)]
        steps = int(args.seconds / env.mj_model.opt.timestep)
        print(f"{robots:>3}{args.seconds:>9.1f}{walls[0]:>10.2f}{args.seconds / walls[0]:>18.2f}"
              f"{1000 * walls[0] / steps:>11.3f}{walls[1] / walls[0]:>10.2f}×")


def hold(env, q_home: np.ndarray, seconds: float, compliant: bool) -> float:
    """Wall seconds of ``seconds`` of holding the home posture from the environment's reset state."""
    env.reset()
    tracker = JointTracker(env)
    model, data = env.mj_model, env.mj_data
    dt = model.opt.timestep
    admittance = (ChainAdmittance(model, data, env.robot_indices, tracker.arm_v, ComplianceOptions(enabled=True), dt)
                  if compliant else None)
    robots = len(q_home)
    zero, grip = np.zeros_like(q_home), np.zeros(robots)
    started = time.perf_counter()
    for step in range(int(seconds / dt)):
        q = q_home
        if step % 10 == 0:
            tracker.update_dynamics(np.zeros((robots, 3)))
            if admittance is not None:
                admittance.relinearize()
        if admittance is not None:
            admittance.step(1.0)
            q = q_home.copy()
            q[:, 3:3 + tracker.arm_dofs] += admittance.offsets
        tracker.apply(q, zero, grip, dt)
        mujoco.mj_step(model, data)
    return time.perf_counter() - started


if __name__ == "__main__":
    main()

"""Planning time and path length of stage 2's OMPL object path: reduced SE(2) vs constrained space.

Usage: ``.venv/bin/python benchmarks/object_path.py [--seeds N]``. Prints, per case and space,
the median and worst planning time over N OMPL seeds and the median carried length (metres plus
half a metre per radian), next to the straight line's. Cases: the TABLE-2 scene as sampled
(1 m, 30°, nothing in the way), and the same table carried 3.6 m past one 0.4 × 0.6 m box (the
TABLE-2 carry is too short for a box to fit between start and goal with the robots' band).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from collabot.config import load_task
from collabot.geometry import make_transform, rotation_about_z, yaw_of
from collabot.planning.object_path import CarryProblem, ObjectPathOptions, move_length, plan_object_path_ompl
from collabot.scene import StaticBox, sample_scene

ROOT = Path(__file__).resolve().parents[1]


def _cases(seed: int) -> dict[str, CarryProblem]:
    scene = sample_scene(load_task(ROOT / "configs/tasks/table2.yaml"), seed)
    start = make_transform(np.eye(3), np.array([-1.8, 0.0, 0.0]))
    goal = make_transform(rotation_about_z(np.pi / 6), np.array([1.8, 0.0, 0.0]))
    crate = StaticBox("crate", np.array([0.0, 0.0, 0.3]), np.array([0.2, 0.3, 0.3]))
    return {
        "0 obstacles": CarryProblem(scene.object, scene.T_w_init, scene.T_w_end, ()),
        "1 obstacle": CarryProblem(scene.object, start, goal, (crate,)),
    }


def _straight(problem: CarryProblem) -> float:
    d_yaw = (yaw_of(problem.T_w_end[:3, :3]) - yaw_of(problem.T_w_init[:3, :3]) + np.pi) % (2 * np.pi) - np.pi
    return float(np.linalg.norm(problem.T_w_end[:2, 3] - problem.T_w_init[:2, 3]) + 0.5 * abs(d_yaw))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="OMPL seeds per case and space")
    parser.add_argument("--scene-seed", type=int, default=3)
    args = parser.parse_args()
    print(f"{'case':<12} {'space':<12} {'median s':>9} {'worst s':>8} {'length m':>9} {'straight m':>10}")
    for case, problem in _cases(args.scene_seed).items():
        for space in ("reduced", "constrained"):
            times, lengths = [], []
            for seed in range(1, args.seeds + 1):
                started = time.perf_counter()
                path = plan_object_path_ompl(problem, 0.1, ObjectPathOptions(space=space, seed=seed))
                times.append(time.perf_counter() - started)
                lengths.append(move_length(np.concatenate([path.lift[-1:], path.move])))
            print(f"{case:<12} {space:<12} {statistics.median(times):9.3f} {max(times):8.3f} "
                  f"{statistics.median(lengths):9.3f} {_straight(problem):10.3f}")


if __name__ == "__main__":
    main()

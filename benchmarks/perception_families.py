"""Camera perception of every library family: does the geometric segmenter find the object?

Usage: ``.venv/bin/python benchmarks/perception_families.py [--families chair bench ...] [--robots 2 3]
[--seeds 3] [--segmenter geometric|oracle] [--tasks configs/tasks/chr.yaml ...]``.

Each (family, team size, seed) builds the Tbl task's scene with the family's default ranges in place
of the table (and each ``--tasks`` file's scene as it is) and runs the perception stage; a row prints
how many episodes passed it (the cloud is on the object and its centre within 10 cm) and the masks'
IoU with the simulator's instance masks.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from collabot.config import load_task
from collabot.errors import StageFailure
from collabot.objects import FAMILIES
from collabot.perception.options import PerceptionOptions
from collabot.pipeline.steps import perceive
from collabot.scene import sample_scene
from collabot.scene.options import TaskConfig
from collabot.sim.options import SimOptions

ROOT = Path(__file__).resolve().parents[1]


def family_task(family: str, robots: int) -> TaskConfig:
    """The Tbl task (PROTOCOL.md) carrying one of ``family``'s default objects with ``robots`` robots."""
    return TaskConfig(name=f"{family}-{robots}", instruction=f"Move the {FAMILIES[family].category}.",
                      num_robots=robots, num_candidates=5 * robots, object={"family": family})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="*", default=sorted(FAMILIES))
    parser.add_argument("--robots", nargs="*", type=int, default=[2, 3])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--segmenter", default="geometric", choices=["geometric", "oracle"])
    parser.add_argument("--tasks", nargs="*", type=Path, default=[], help="task files to run as they are, as well")
    args = parser.parse_args()
    options, sim = PerceptionOptions(segmenter=args.segmenter), SimOptions()
    print(f"{'task':<16}{'N':>3}{'passed':>8}{'IoU mean':>10}{'IoU min':>9}  failures")
    passed_all = total = 0
    tasks = [family_task(family, robots) for family in args.families for robots in args.robots]
    for task in [*tasks, *(load_task(path) for path in args.tasks)]:
        ious, failures = [], []
        for seed in range(args.seeds):
            scene = sample_scene(task, 1000 + seed)
            try:
                report = perceive(scene, task.object, task.start, task.robot, options, sim).report
                ious.extend(report.iou)
            except StageFailure as failure:
                failures.append(f"seed {seed}: {failure.reason}")
        passed = args.seeds - len(failures)
        passed_all, total = passed_all + passed, total + args.seeds
        iou = f"{statistics.mean(ious):>10.3f}{min(ious):>9.3f}" if ious else f"{'-':>10}{'-':>9}"
        print(f"{task.name:<16}{task.num_robots:>3}{passed:>5}/{args.seeds:<2}{iou}  {'; '.join(failures)}", flush=True)
    print(f"passed {passed_all}/{total}")


if __name__ == "__main__":
    main()

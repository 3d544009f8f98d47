"""Capture, segmentation and fusion times of camera perception, and its quality, per episode.

Usage: ``.venv/bin/python benchmarks/perception.py [--task configs/tasks/chair.yaml] [--episodes E]
[--segmenter geometric|oracle]``.
Each episode renders one RGB-D + instance view per robot; times are wall-clock on this machine.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from collabot.config import load_experiment, load_task
from collabot.pipeline.steps import perceive
from collabot.scene import episode_seed, sample_scene

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--segmenter", default="geometric", choices=["geometric", "oracle"])
    parser.add_argument("--task", type=Path, default=ROOT / "configs" / "tasks" / "table2.yaml")
    args = parser.parse_args()
    config = load_experiment(ROOT / "configs" / "experiments" / "smoke.yaml",
                             ["stages.perception.source=cameras", f"stages.perception.segmenter={args.segmenter}"])
    task, stages = load_task(args.task), config.stages
    options = stages.perception
    print(f"{task.name}: {args.segmenter} segmenter, {task.num_robots} views of "
          f"{options.image_width}×{options.image_height}, fovy {options.fovy_deg}°")
    print(f"{'episode':<8}{'capture [s]':>12}{'per view':>10}{'segment [s]':>12}{'fuse [s]':>10}"
          f"{'IoU':>7}{'accuracy [mm]':>15}{'chamfer [mm]':>14}{'seen [mm]':>11}{'coverage':>10}")
    rows = []
    for index in range(args.episodes):
        scene = sample_scene(task, episode_seed(config.seed, 0, index))
        report = perceive(scene, task.object, task.start, task.robot, options, stages.sim).report
        rows.append(report)
        quality = report.quality
        print(f"{index:<8}{report.capture_s:>12.3f}{report.capture_s / task.num_robots:>10.3f}"
              f"{report.segment_s:>12.3f}{report.fuse_s:>10.3f}{statistics.mean(report.iou):>7.3f}"
              f"{1000 * quality['accuracy_m']:>15.1f}{1000 * quality['chamfer_m']:>14.1f}"
              f"{1000 * quality['chamfer_visible_m']:>11.1f}{quality['coverage']:>10.2f}")
    print(f"{'median':<8}{statistics.median(r.capture_s for r in rows):>12.3f}"
          f"{statistics.median(r.capture_s for r in rows) / task.num_robots:>10.3f}"
          f"{statistics.median(r.segment_s for r in rows):>12.3f}{statistics.median(r.fuse_s for r in rows):>10.3f}")


if __name__ == "__main__":
    main()

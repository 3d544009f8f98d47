"""Wall time of each stage of one episode, and the rollout's real-time factor inside it.

Usage: ``.venv/bin/python benchmarks/episode_stages.py [--experiment E.yaml] [--task NAME]
[--episode K] [--repeat R]``. Default: the smoke experiment's TABLE-2 episode 0; Table III's
three-robot episode is ``--experiment configs/experiments/table3.yaml --task tbl3``. Prints one
line per stage (median over repeats), each stage's share of the episode, the non-rollout total,
and how many times the scene's model was built (the stages share one per episode).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from collabot.config import load_experiment
from collabot.pipeline import run_episode
from collabot.result import PERCEPTION_PARTS, STAGES
from collabot.sim.env_pool import POOL
from collabot.store import ArtifactStore

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", type=Path, default=ROOT / "configs" / "experiments" / "smoke.yaml")
    parser.add_argument("--task", default=None, help="task name (default: the experiment's first)")
    parser.add_argument("--episode", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    config = load_experiment(args.experiment)
    names = [entry.task.name for entry in config.tasks]
    index = names.index(args.task) if args.task else 0
    entry = config.tasks[index]
    seed, object_seed = entry.episode_seeds(config.seed, index, args.episode)
    runs = []
    for _ in range(args.repeat):
        POOL.clear()  # every repeat builds its scene's model once, as a fresh episode does
        with tempfile.TemporaryDirectory() as folder:
            runs.append(run_episode(entry.task, config.stages, seed, ArtifactStore(Path(folder)), args.episode,
                                    object_seed=object_seed))
    total = statistics.median(sum(v for k, v in r.timings.items() if k not in PERCEPTION_PARTS) for r in runs)
    print(f"{entry.task.name} (N = {entry.task.num_robots}) episode {args.episode}, seed {seed}, "
          f"{args.repeat} run(s), success: {[r.success for r in runs]}")
    print(f"{'stage':<12}{'median [s]':>12}{'share':>8}")
    for stage in STAGES:
        values = [r.timings[stage] for r in runs if stage in r.timings]
        if values:
            median = statistics.median(values)
            name = f"  {stage}" if stage in PERCEPTION_PARTS else stage
            print(f"{name:<12}{median:>12.3f}{median / total:>8.1%}")
    print(f"{'total':<12}{total:>12.3f}")
    rollout = statistics.median(r.timings.get("rollout", 0.0) for r in runs)
    print(f"{'non-rollout':<12}{total - rollout:>12.3f}")
    print(f"scene model builds: {POOL.builds} for {args.repeat} episode(s), reuses: {POOL.reuses}")
    if rollout > 0:
        sim = statistics.median(r.sim_time_s for r in runs)
        print(f"simulated {sim:.1f} s in {rollout:.1f} s of rollout wall time: {sim / rollout:.2f}× real time")


if __name__ == "__main__":
    main()

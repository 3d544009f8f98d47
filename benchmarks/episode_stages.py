"""Wall time of each stage of one TABLE-2 episode, and the rollout's real-time factor.

Usage: ``.venv/bin/python benchmarks/episode_stages.py [--seed S] [--repeat R]``. Prints one line
per stage (median over repeats) and each stage's share of the episode, measured in this run.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from collabot.config import load_experiment
from collabot.pipeline import run_episode
from collabot.result import STAGES
from collabot.scene import episode_seed
from collabot.store import ArtifactStore

PARTS = {"capture", "segment", "fuse"}  # inside "perception"

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=None, help="episode seed (default: smoke episode 0)")
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    config = load_experiment(ROOT / "configs" / "experiments" / "smoke.yaml")
    task = config.tasks[0].task
    seed = args.seed if args.seed is not None else episode_seed(config.seed, 0, 0)
    with tempfile.TemporaryDirectory() as folder:
        runs = [run_episode(task, config.stages, seed, ArtifactStore(Path(folder))) for _ in range(args.repeat)]
    total = statistics.median(sum(v for k, v in r.timings.items() if k not in PARTS) for r in runs)
    print(f"TABLE-2 episode, seed {seed}, {args.repeat} run(s), success: {[r.success for r in runs]}")
    print(f"{'stage':<12}{'median [s]':>12}{'share':>8}")
    for stage in STAGES:
        values = [r.timings[stage] for r in runs if stage in r.timings]
        if values:
            median = statistics.median(values)
            name = f"  {stage}" if stage in PARTS else stage
            print(f"{name:<12}{median:>12.3f}{median / total:>8.1%}")
    print(f"{'total':<12}{total:>12.3f}")
    sim = statistics.median(r.sim_time_s for r in runs)
    rollout = statistics.median(r.timings["rollout"] for r in runs)
    print(f"simulated {sim:.1f} s in {rollout:.1f} s of rollout wall time: {sim / rollout:.2f}× real time")


if __name__ == "__main__":
    main()

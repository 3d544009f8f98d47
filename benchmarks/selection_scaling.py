"""The geometric selector's time by team size, and the set-by-set scoring it replaced.

For K candidates and N robots it ranks all C(K, N) sets; with six robots and 30 candidates that
is 593,775 sets. Prints, per (K, N): the selector's wall time (vectorised scoring, placement
tiers, fallback pool), and the reference ``geometric_score`` one set at a time on up to 20,000
sets, scaled to all of them, with the ratio of the two (measured in the same run).

    python benchmarks/selection_scaling.py
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np

from collabot.grasping import select_grasps
from collabot.grasping.options import GraspOptions
from collabot.grasping.selectors import geometric_score
from collabot.perception import sample_object_cloud
from collabot.pipeline import steps
from collabot.planning.placement import placement_tiers
from collabot.scene import sample_scene
from collabot.scene.options import TaskConfig

CASES = ((10, 2), (15, 3), (20, 4), (30, 6))
SAMPLE = 20_000


def main() -> None:
    task = TaskConfig(name="t", instruction="Move the table.", object={"family": "table", "top_length_m": 3.1,
                                                                         "top_width_m": 1.15}, num_robots=6)
    scene = sample_scene(task, 0)
    cloud = sample_object_cloud(scene.object, scene.T_w_init, 20000, 0.0, np.random.default_rng(0))
    print(f"{'K':>3} {'N':>2} {'sets':>8} {'selector [s]':>13} {'set by set [s]':>15} {'ratio':>7}")
    for k, n in CASES:
        candidates = steps.propose_candidates(scene, cloud, GraspOptions(), k)
        com = scene.object.center_of_mass
        tiers = placement_tiers(scene, candidates, 0.6)
        started = time.perf_counter()
        select_grasps("geometric", candidates, n, com, np.random.default_rng(0), 0.5, 30, tiers)
        vectorised = time.perf_counter() - started
        total = math.comb(len(candidates), n)
        sample = list(itertools.islice(itertools.combinations(candidates, n), SAMPLE))
        started = time.perf_counter()
        for subset in sample:
            geometric_score(subset, com)
        one_by_one = (time.perf_counter() - started) * total / len(sample)
        print(f"{len(candidates):>3} {n:>2} {total:>8} {vectorised:>13.2f} {one_by_one:>15.2f} "
              f"{one_by_one / vectorised:>6.1f}x", flush=True)


if __name__ == "__main__":
    main()

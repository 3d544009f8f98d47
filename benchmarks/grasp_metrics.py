"""Time of ω / MSV / f_max for N two-finger grasps: the first solve (cvxpy canonicalisation) and
re-solves of the cached parametrised problem with new geometry.

Usage: ``.venv/bin/python benchmarks/grasp_metrics.py [--repeat R]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from collabot.grasping.grasp import GraspPose
from collabot.grasping.metrics import evaluate_grasps


def random_pinches(rng: np.random.Generator, count: int) -> list[GraspPose]:
    """``count`` vertical pinches around the rim of a 1.2 × 0.8 m top, 3 cm thick."""
    grasps = []
    for angle in rng.uniform(0, 2 * np.pi, count):
        x, y = 0.6 * np.cos(angle), 0.4 * np.sin(angle)
        contacts = np.array([[x, y, 0.015], [x, y, -0.015]])
        normals = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
        grasps.append(GraspPose(np.eye(4), 0.03, contacts, normals))
    return grasps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'N':>3}{'first solve [ms]':>18}{'re-solve median [ms]':>22}{'p90 [ms]':>10}{'feasible':>10}")
    for count in (2, 3, 4):
        started = time.perf_counter()
        evaluate_grasps(random_pinches(rng, count), np.zeros(3), 8.0, 0.5)
        first = 1000 * (time.perf_counter() - started)
        times, feasible = [], 0
        for _ in range(args.repeat):
            grasps = random_pinches(rng, count)
            started = time.perf_counter()
            metrics = evaluate_grasps(grasps, np.zeros(3), 8.0, 0.5)
            times.append(1000 * (time.perf_counter() - started))
            feasible += metrics.status == "optimal"
        print(f"{count:>3}{first:>18.1f}{statistics.median(times):>22.2f}{np.percentile(times, 90):>10.2f}"
              f"{feasible / args.repeat:>10.0%}")


if __name__ == "__main__":
    main()

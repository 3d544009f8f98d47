"""Wall time of motion timing: TOPP-RA on a shared 50-waypoint path for N = 2, 3, 4 robots (9 joints
each), and one 9-DoF Ruckig segment (the calculation alone, and with sampling at the control rate).

    python benchmarks/timing.py [--repeat 10]
"""

from __future__ import annotations

import argparse
import statistics
from collections.abc import Callable
from types import SimpleNamespace

import numpy as np

from collabot.benchmarking import wall_times
from collabot.planning.timing import JointLimits, ruckig_segment, time_shared_path
from collabot.robots.trajectory import SAMPLE_RATE_HZ

JOINTS, WAYPOINTS = 9, 50


def timed(label: str, run: Callable[[], object], repeat: int) -> object:
    """Print the best and median wall time of ``run`` over ``repeat`` calls after one warm-up."""
    result, times = wall_times(run, repeat)
    print(f"{label:<44} best {1e3 * min(times):8.3f} ms   median {1e3 * statistics.median(times):8.3f} ms")
    return result


def shared_path(robots: int) -> np.ndarray:
    """(50, N, 9) smooth curved joint path in which every joint of every robot moves."""
    s = np.linspace(0.0, 1.0, WAYPOINTS)[:, None, None]
    robot = np.arange(robots)[None, :, None]
    joint = np.arange(JOINTS)[None, None, :]
    return 0.4 * np.sin(2 * np.pi * s * (1 + 0.1 * joint) + robot) + 0.3 * s * (joint % 3 + robot)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=10)
    args = parser.parse_args()
    limits = JointLimits.for_robot(SimpleNamespace(num_joints=JOINTS))
    for robots in (2, 3, 4):
        path = shared_path(robots)
        result = timed(f"TOPP-RA N={robots} ({robots * JOINTS} DoF, {WAYPOINTS} waypoints)",
                       lambda path=path, robots=robots: time_shared_path(path, [limits] * robots), args.repeat)
        print(f"    motion duration {result.duration:.2f} s, {len(result.timing.grid_s)} grid points")
    q0, q1 = np.zeros(JOINTS), np.r_[1.0, -0.5, 0.8, np.linspace(-1.0, 1.0, 6)]
    segment = timed("Ruckig segment, sampled at 25 Hz", lambda: ruckig_segment(
        q0, q0, q0, q1, limits, 1 / SAMPLE_RATE_HZ), args.repeat)
    timed("Ruckig segment, start and end samples only",
          lambda: ruckig_segment(q0, q0, q0, q1, limits, 1e3), args.repeat)
    print(f"    motion duration {segment.duration:.2f} s")


if __name__ == "__main__":
    main()

"""Per-step times of collaborative grasp selection on one TABLE-2 scene (K = 15, N = 3).

Steps: the LoGNet candidate step (reference points, crops + one LoGNet batch, closing on the cloud,
collision filter, k-medoids) with the trained checkpoint if ``--checkpoint`` exists (else an
untrained network: the same work, fewer survivors), the analytic rim candidates, the numbered
image, one f_max solve after warm-up, and the ``geometric`` and ``optimal`` selectors.

    python benchmarks/grasp_selection.py [--checkpoint .state/models/small/local/best.pt] [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from collabot.benchmarking import wall_times
from collabot.grasping import ROBOTIQ_2F85, generate_edge_candidates, select_grasps
from collabot.grasping.metrics import evaluate_grasps
from collabot.grasping.numbered_image import draw_numbered_candidates
from collabot.lognet.candidates import generate_lognet_candidates
from collabot.lognet.runtime import LoGNet, load_checkpoint
from collabot.perception import sample_object_cloud
from collabot.perception.camera import CameraIntrinsics, look_at
from collabot.scene import sample_scene
from collabot.scene.options import TaskConfig


def timed(label: str, run: Callable[[], object], repeat: int) -> object:
    """Print the best and median wall time of ``run`` over ``repeat`` calls after one warm-up."""
    result, times = wall_times(run, repeat)
    print(f"{label:<44}{1000 * min(times):9.1f} ms (median {1000 * statistics.median(times):.1f})", flush=True)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=".state/models/small/local/best.pt")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(2)
    scene = sample_scene(TaskConfig(name="table3", instruction="carry the table", num_robots=3, num_candidates=15),
                         seed=3)
    cloud = sample_object_cloud(scene.object, scene.T_w_init, 30000, 0.002, np.random.default_rng(0))
    trained = Path(args.checkpoint).is_file()
    model = load_checkpoint(Path(args.checkpoint))[0] if trained else LoGNet().eval()
    print(f"LoGNet: {'trained ' + args.checkpoint if trained else 'untrained (no checkpoint found)'}; "
          f"cloud {len(cloud.points)} points")
    lognet = timed("candidates: LoGNet, K=15", lambda: generate_lognet_candidates(
        cloud, scene.T_w_init, model, ROBOTIQ_2F85, 15, 0.1, 0.1, 0.5, np.random.default_rng(0)), args.repeat)
    analytic = timed("candidates: analytic rim, K=15", lambda: generate_edge_candidates(
        cloud, scene.T_w_init, ROBOTIQ_2F85, 15, 0.05, 0.02, 0.5), args.repeat)
    print(f"  LoGNet kept {len(lognet)} candidates, analytic {len(analytic)}")
    camera = look_at(scene.T_w_init[:3, 3] + np.array([2.0, 0.0, 1.6]), scene.T_w_init[:3, 3])
    intrinsics = CameraIntrinsics.from_fovy(320, 240, 60.0)
    image = np.zeros((240, 320, 3), dtype=np.uint8)
    timed("numbered image, K=15", lambda: draw_numbered_candidates(image, analytic, scene.T_w_init, camera,
                                                                    intrinsics), args.repeat)
    com = scene.object.center_of_mass
    grasps = [c.grasp for c in analytic[:3]]
    timed("one f_max solve (3 grasps, after warm-up)", lambda: evaluate_grasps(grasps, com, 1.0, 0.5), 20)
    rng = np.random.default_rng(0)
    timed("selector geometric, K=15 N=3", lambda: select_grasps("geometric", analytic, 3, com, rng), args.repeat)
    timed("selector optimal, K=15 N=3 (455 solves)", lambda: select_grasps("optimal", analytic, 3, com, rng), 1)


if __name__ == "__main__":
    main()

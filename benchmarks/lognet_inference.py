"""Throughput of LoGNet on the CPU: batched inference on 2048-point crops and training steps.

Prints crops/s for the fused eval path at batch 15 and 64 in fp32 and under bf16 autocast, the
textbook (unfused) backbone for comparison, ``predict_world_grasps`` end to end (cropping
included), and training samples/s (forward + backward + Adam step, batch 32), also through the
textbook backbone. Each figure is the best of ``--repeat`` timed runs after one warm-up (the
median is shown too): on a shared machine the best is the least disturbed. With 2 torch threads
on 2 cores, another busy process slows every figure 10–40× (each OpenMP parallel region waits for
the descheduled thread), so run it on a quiet machine. About 30 s on 2 cores.

Last, the episode's local-grasp stage as episodes run it (one torch thread, ``lognet_threads``):
``propose_candidates`` with the packaged checkpoint on TABLE-2's camera cloud (Table I's scene,
perceived once), in seconds per episode and reference crops per second (prediction, closing step,
k-medoids), beside the analytic rim sampler on the same cloud.

Usage: ``.venv/bin/python benchmarks/lognet_inference.py [--threads 2] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import statistics
from collections.abc import Callable

import numpy as np
import torch

from collabot.benchmarking import wall_times
from collabot.lognet.runtime import LoGNet, lognet_loss, predict_world_grasps


def timed(run: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(best, median) wall time of ``run`` [s] over ``repeat`` calls after one warm-up call."""
    times = wall_times(run, repeat)[1]
    return min(times), statistics.median(times)


def report(label: str, count: int, times: tuple[float, float], unit: str) -> None:
    best, median = times
    print(f"{label:<48}{count / best:8.1f} {unit} (median {count / median:.1f})", flush=True)


class TextbookLoGNet(LoGNet):
    """LoGNet trained through the textbook backbone (full (B·N, 1024) activations), for comparison."""

    def _feature_train(self, x: torch.Tensor) -> torch.Tensor:
        return self._feature_reference(x)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = LoGNet().eval()
    points = model.config.num_points
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, {points}-point crops")

    for batch in (15, 64):
        crops = torch.randn(batch, points, 3) * 0.05
        for bf16 in (False, True):
            def infer(crops=crops, bf16=bf16) -> object:
                with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                    return model(crops)
            report(f"inference batch {batch:>2} {'bf16' if bf16 else 'fp32'}", batch, timed(infer, args.repeat),
                   "crops/s")

    crops = torch.randn(15, points, 3) * 0.05
    def textbook() -> object:
        with torch.no_grad():
            return model._feature_reference(crops / model.config.point_scale_m)
    report("textbook backbone (unfused) batch 15 fp32", 15, timed(textbook, args.repeat), "crops/s")

    rng = np.random.default_rng(0)
    cloud = rng.uniform(-1.0, 1.0, (50_000, 3)) * np.array([0.6, 0.4, 0.015])  # a 1.2 × 0.8 m top
    references = cloud[rng.choice(len(cloud), 15, replace=False)]
    def end_to_end() -> object:
        return predict_world_grasps(model, cloud, references, 0.1, points, rng)
    report("predict_world_grasps K 15 (50k-point cloud)", 15, timed(end_to_end, args.repeat), "crops/s")

    batch = 32
    crops = torch.randn(batch, points, 3) * 0.05
    t, v = torch.randn(batch, 3) * 0.02, torch.nn.functional.normalize(torch.randn(batch, 3), dim=-1)
    alpha = torch.rand(batch) * torch.pi
    for label, network in (("", model.train()), (" textbook", TextbookLoGNet().train())):
        optimizer = torch.optim.Adam(network.parameters(), lr=1e-3)
        def train_step(network=network, optimizer=optimizer) -> object:
            loss, _ = lognet_loss(network(crops), t, v, alpha)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            return loss
        report(f"training{label} batch {batch} fp32 (fwd+bwd+Adam)", batch,
               timed(train_step, max(2, args.repeat // 2)), "samples/s")
    candidate_step(args.repeat)


def candidate_step(repeat: int) -> None:
    """The episode's candidate stage on TABLE-2's camera cloud: the packaged LoGNet against the rim sampler."""
    from collabot.config import TaskConfig
    from collabot.grasping.options import GraspOptions
    from collabot.lognet.candidates import thin_reference_points
    from collabot.pipeline import steps
    from collabot.pipeline.options import StageOptions
    from collabot.scene import sample_scene

    task, stages = TaskConfig(name="table2", instruction="carry the table"), StageOptions()
    scene = sample_scene(task, seed=3)
    perception = steps.perceive(scene, task.object, task.start, task.robot, stages.perception, stages.sim)
    cloud, options = perception.cloud, GraspOptions(source="lognet")
    crops = sum(len(thin_reference_points(cloud.points[cloud.view_ids == c.view_id], options.reference_spacing_m))
                for c in perception.cameras)
    for source in ("lognet", "analytic"):
        chosen = options.model_copy(update={"source": source})
        def stage(chosen=chosen) -> object:
            return steps.propose_candidates(scene, cloud, chosen, task.num_candidates, perception.cameras)
        best, median = timed(stage, repeat)
        print(f"candidate stage, {source:<8} TABLE-2 ({len(stage())} of K {task.num_candidates}){best:8.3f} s "
              f"(median {median:.3f})" + (f", {crops / best:.0f} reference crops/s" if source == "lognet" else ""),
              flush=True)


if __name__ == "__main__":
    main()

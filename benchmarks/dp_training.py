"""Training throughput and inference latency of the Diffusion Policy baseline at its default sizes, for N robots.

One policy controls all robots, with the widths the baseline's demonstrations have
(``collabot.baselines.demonstrations``): the action is 10 numbers per robot (9 joint targets and a
gripper command), the observation 13 per robot (9 joints, the gripper's closure, the base's
placement) plus 18 for the object's and the goal's pose; the image variant adds ``--cameras``
96 × 96 cameras. ``--down-dims`` sets the U-Net's widths (``configs/baselines/dp_cpu.yaml``: 32 64 128).
On random data (made on the device once, so data loading is not timed) it prints
training samples/s (forward + backward + AdamW step, the EMA update excluded) and the wall time of
one action chunk at batch 1 for DDPM with 100 steps and DDIM with 10 and 16 steps. Each inference
figure is the best of ``--repeat`` runs after a warm-up (median in brackets); on a shared machine
the best is the least disturbed.

Usage: ``.venv/bin/python benchmarks/dp_training.py [--variant lowdim|image] [--cameras K] [--robots N]
[--down-dims 64 128 256] [--steps 20] [--batch-size 256] [--device auto] [--threads T] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import torch

from collabot.baselines.diffusion_policy import DiffusionPolicy, DiffusionPolicyConfig
from collabot.benchmarking import wall_times
from collabot.devices import select_device

ACTION_PER_ROBOT, STATE_PER_ROBOT, OBJECT_STATE = 10, 13, 18


def timed(run: Callable[[], object], repeat: int, device: torch.device) -> tuple[float, float]:
    """(best, median) wall time of ``run`` [s] over ``repeat`` calls after one warm-up call."""
    times = wall_times(run, repeat, torch.cuda.synchronize if device.type == "cuda" else None)[1]
    return min(times), statistics.median(times)


def device_name(device: torch.device) -> str:
    if device.type == "cuda":
        return torch.cuda.get_device_name(device)
    return f"CPU {platform.processor() or platform.machine()}, {torch.get_num_threads()} torch threads"


def random_batch(config: DiffusionPolicyConfig, count: int, device: torch.device,
                 generator: torch.Generator) -> dict[str, torch.Tensor]:
    """Observations (and actions) of ``count`` windows; images as uint8, as a dataset stores them."""
    batch = {"state": torch.rand(count, config.obs_horizon, config.lowdim_dim, generator=generator, device=device),
             "action": torch.rand(count, config.pred_horizon, config.action_dim, generator=generator, device=device)}
    if config.cameras:
        shape = (count, config.obs_horizon, config.cameras, 3, *config.image_size)
        batch["images"] = torch.randint(0, 256, shape, generator=generator, device=device, dtype=torch.uint8)
    return batch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", choices=("lowdim", "image"), default="lowdim")
    parser.add_argument("--cameras", type=int, default=None, help="cameras of the image variant (default 2)")
    parser.add_argument("--robots", type=int, default=3)
    parser.add_argument("--down-dims", type=int, nargs="+", default=[64, 128, 256], help="U-Net widths")
    parser.add_argument("--steps", type=int, default=20, help="timed training steps")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--device", choices=("auto", "cuda", "cpu"), default="auto")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per inference figure")
    args = parser.parse_args()
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    cameras = (2 if args.cameras is None else args.cameras) if args.variant == "image" else 0
    if args.variant == "image" and cameras < 1:
        parser.error("the image variant needs --cameras ≥ 1")
    if args.variant == "lowdim" and args.cameras:
        parser.error("--cameras is for --variant image")
    device = select_device(args.device)
    config = DiffusionPolicyConfig(action_dim=ACTION_PER_ROBOT * args.robots,
                                   lowdim_dim=STATE_PER_ROBOT * args.robots + OBJECT_STATE, cameras=cameras,
                                   down_dims=tuple(args.down_dims))
    torch.manual_seed(0)
    policy = DiffusionPolicy(config)
    generator = torch.Generator(device=device).manual_seed(0)
    policy.to(device)
    batch = random_batch(config, args.batch_size, device, generator)
    policy.fit_normalizers(batch["action"], batch["state"])
    parameters = sum(p.numel() for p in policy.parameters())
    print(f"torch {torch.__version__} on {device_name(device)}")
    print(f"{args.variant}: {args.robots} robots, action_dim {config.action_dim}, lowdim_dim {config.lowdim_dim}, "
          f"cameras {cameras}, down_dims {config.down_dims}, {parameters / 1e6:.2f} M parameters")

    optimizer = torch.optim.AdamW(policy.parameters(), lr=1e-4, betas=(0.95, 0.999), weight_decay=1e-6)

    def step() -> None:
        loss = policy.compute_loss(batch, generator)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    policy.train()
    for _ in range(2):  # warm-up: allocator, cuDNN algorithm choice, first-call overheads
        step()
    if device.type == "cuda":
        torch.cuda.synchronize()
    started = time.perf_counter()
    for _ in range(args.steps):
        step()
    if device.type == "cuda":
        torch.cuda.synchronize()
    seconds = time.perf_counter() - started
    print(f"training, batch {args.batch_size}: {args.steps * args.batch_size / seconds:10.1f} samples/s "
          f"({1e3 * seconds / args.steps:.1f} ms/step over {args.steps} steps)")

    policy.eval()
    obs = {key: value[:1] for key, value in batch.items() if key != "action"}
    for sampler, steps in (("ddpm", 100), ("ddim", 10), ("ddim", 16)):
        best, median = timed(lambda s=sampler, n=steps: policy.predict_action(obs, generator, s, n), args.repeat,
                             device)
        print(f"inference, {sampler.upper()} {steps:>3} steps: {1e3 * best:8.1f} ms/chunk (median {1e3 * median:.1f}), "
              f"{1e3 * best / steps:.2f} ms/step")


if __name__ == "__main__":
    main()

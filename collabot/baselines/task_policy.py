"""One Diffusion Policy per task: trained on that task's demonstrations, evaluated on its episodes.

The policy is the low-dimensional variant: it sees every robot's joints, gripper closure and base
placement, the object's pose and the goal pose (``collabot.baselines.demonstrations``), two steps of history,
and outputs every robot's joint targets and gripper commands. The paper's baseline sees camera
images and proprioception instead; the object's true pose is strictly more information than its
images carry, so this variant bounds what the image variant could do with the same data.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from collabot.baselines.demonstrations import Demonstration, observation, training_arrays
from collabot.baselines.diffusion_policy import (
    DiffusionPolicy,
    DiffusionPolicyConfig,
    SequenceDataset,
    train,
)
from collabot.baselines.options import DiffusionTrainingOptions
from collabot.baselines.policy_rollout import Policy, judged_record, policy_rollout
from collabot.devices import select_device
from collabot.pipeline.options import StageOptions
from collabot.pipeline.summary import judge
from collabot.scene import Scene
from collabot.scene.options import TaskConfig
from collabot.sim.env import make_env


@dataclass(frozen=True)
class TrainingSummary:
    """What one policy's training cost and reached (the budget the report states)."""

    task: str
    demonstrations: int
    steps: int  # control steps over all demonstrations
    windows: int  # training windows per epoch
    epochs: int
    samples: int  # windows seen over all epochs
    seconds: float
    device: str
    parameters: int
    losses: tuple[float, ...]  # mean loss of each epoch


def train_on_demonstrations(demos: Sequence[Demonstration], options: DiffusionPolicyConfig,
                            training: DiffusionTrainingOptions,
                            progress: Callable[[dict[str, float]], None] | None = None,
                            ) -> tuple[DiffusionPolicy, TrainingSummary]:
    """Train a fresh policy (weights seeded by ``training.seed``) on ``demos``; returns it with its EMA weights.

    ``options`` are a config file's settings; the action and state widths come from the demonstrations.
    """
    arrays, ends = training_arrays(demos)
    config = options.with_shapes(action_dim=arrays["action"].shape[1], lowdim_dim=arrays["state"].shape[1])
    torch.manual_seed(training.seed)
    policy = DiffusionPolicy(config)
    dataset = SequenceDataset.from_config(arrays, ends, config)
    device = select_device(training.device)
    started = time.perf_counter()
    history = train(policy, dataset, training.epochs, batch_size=training.batch_size, lr=training.lr,
                    weight_decay=training.weight_decay, device=training.device, seed=training.seed,
                    callback=progress, warmup_steps=training.warmup_steps, ema_decay=training.ema_decay)
    summary = TrainingSummary(
        task=demos[0].task, demonstrations=len(demos), steps=int(ends[-1]), windows=len(dataset),
        epochs=training.epochs, samples=int(sum(r["samples"] for r in history)),
        seconds=time.perf_counter() - started, device=str(device),
        parameters=sum(p.numel() for p in policy.parameters()), losses=tuple(r["loss"] for r in history))
    return policy.to("cpu").eval(), summary


def policy_function(policy: DiffusionPolicy, seed: int) -> Policy:
    """The policy as the rollout calls it: a (obs_horizon, S) state history in, (action_horizon, A) actions out.

    The sampler's noise comes from one generator seeded with ``seed``, so an episode is reproducible.
    """
    generator = torch.Generator(device=policy.device).manual_seed(seed)

    def act(history: np.ndarray) -> np.ndarray:
        state = torch.as_tensor(history[None], dtype=torch.float32, device=policy.device)
        return policy.predict_action({"state": state}, generator)[0].cpu().numpy().astype(float)

    return act


@dataclass(frozen=True)
class PolicyEpisode:
    """One closed-loop episode of a learned policy, judged by CollaBot's checks."""

    task: str
    episode: int
    seed: int
    success: bool
    failure_category: str
    failure_reason: str
    final_position_error_m: float
    final_angle_error_deg: float
    lift_height_m: float
    max_slip_m: float
    sim_time_s: float
    wall_time_s: float
    queries: int  # policy calls (action chunks sampled)
    inference_s: float  # wall time spent sampling chunks


def evaluate_policy(policy: DiffusionPolicy, scene: Scene, task: TaskConfig, stages: StageOptions, episode: int,
                    duration_s: float, control_hz: float) -> PolicyEpisode:
    """Run ``policy`` on ``scene`` for at most ``duration_s`` and judge the rollout like CollaBot's."""
    act = policy_function(policy, scene.seed)
    calls = {"queries": 0, "seconds": 0.0}

    def timed(history: np.ndarray) -> np.ndarray:
        started = time.perf_counter()
        out = act(observation(history, scene.base_poses))
        calls["queries"] += 1
        calls["seconds"] += time.perf_counter() - started
        return out

    env = make_env(scene, task.robot, stages.sim)
    record, stopped = policy_rollout(env, timed, scene.T_w_end, duration_s, policy.config.obs_horizon,
                                     stages.success.slip_limit_m, control_hz)
    verdict = judge(scene, task, stages, judged_record(record, stopped))
    reason = f"stopped at {record.sim_time_s:.1f} s: {verdict.reason}" if stopped else verdict.reason
    return PolicyEpisode(task.name, episode, scene.seed, verdict.success, verdict.category, reason,
                         verdict.position_error_m, verdict.angle_error_deg, record.lift_height_m, record.max_slip_m,
                         record.sim_time_s, record.wall_time_s, calls["queries"], calls["seconds"])

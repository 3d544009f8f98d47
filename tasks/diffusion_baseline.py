"""The Diffusion Policy baseline's stages: record an expert demonstration, train a task's policy,
run one evaluation episode. Each is cached on its config and input artifacts, like the episode stages."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from prefect import task

from collabot.baselines.demonstrations import DemoAttempt, read_demonstrations, record_expert
from collabot.baselines.diffusion_policy import DiffusionPolicyConfig, load_policy, policy_bytes
from collabot.baselines.options import DiffusionTrainingOptions
from collabot.baselines.task_policy import PolicyEpisode, TrainingSummary, evaluate_policy, train_on_demonstrations
from collabot.pipeline.options import StageOptions
from collabot.pipeline.steps import PlannedMotion
from collabot.scene import Scene
from collabot.scene.options import TaskConfig
from collabot.store import ArtifactStore, load
from tasks.cache import cached_task_options

STAGE_VERSIONS = {"demonstration": "1", "dp_policy": "1", "dp_episode": "2"}


def _stage_task(stage: str, name: str):
    return task(name=name, **cached_task_options(stage, STAGE_VERSIONS[stage]))


@_stage_task("demonstration", "record-demonstration")
def record_demonstration(store: ArtifactStore, task_config: TaskConfig, stages: StageOptions, scene_path: str,
                         motion_path: str, control_hz: float) -> str:
    """CollaBot's plan rolled out with a recorder: the attempt's verdict and, on success, its HDF5 file."""
    scene, motion = load(scene_path, Scene), load(motion_path, PlannedMotion)
    return store.pass_failure("demonstration", scene, motion) or store.run(
        "demonstration", lambda: record_expert(scene.value, motion.value, task_config, stages,
                                               lambda data: store.write_blob("demonstrations", data, ".h5"),
                                               control_hz))


def load_attempt(path: str) -> DemoAttempt:
    """A stored attempt; an upstream stage's failure becomes a failed attempt of that category."""
    loaded = load(path, DemoAttempt)
    if loaded.failure is not None:
        return DemoAttempt(False, loaded.failure.category, loaded.failure.reason, 0, 0.0)
    return loaded.value


@dataclass(frozen=True)
class TrainedPolicy:
    """A trained policy's checkpoint (in the artifact store) and its training summary."""

    checkpoint: str
    summary: TrainingSummary


@_stage_task("dp_policy", "train-diffusion-policy")
def train_diffusion_policy(store: ArtifactStore, demonstrations_path: str, policy: DiffusionPolicyConfig,
                           training: DiffusionTrainingOptions) -> str:
    """One task's policy trained on its demonstrations file."""
    if training.threads:
        torch.set_num_threads(training.threads)

    def fit() -> TrainedPolicy:
        trained, summary = train_on_demonstrations(read_demonstrations(demonstrations_path), policy, training)
        return TrainedPolicy(store.write_blob("dp_policies", policy_bytes(trained), ".pt"), summary)

    return store.run("dp_policy", fit)


@_stage_task("dp_episode", "evaluate-diffusion-policy")
def evaluate_episode(store: ArtifactStore, policy_path: str, scene_path: str, task_config: TaskConfig,
                     stages: StageOptions, episode: int, duration_s: float, control_hz: float) -> str:
    """One closed-loop episode of the task's policy on an experiment episode's scene.

    One thread: evaluation episodes run side by side on the runner's workers, and a chunk's
    sampling is too small to gain from more.
    """
    torch.set_num_threads(1)
    trained = load(policy_path, TrainedPolicy).value
    scene = load(scene_path, Scene)
    return store.pass_failure("dp_episode", scene) or store.run(
        "dp_episode", lambda: evaluate_policy(load_policy(trained.checkpoint), scene.value, task_config, stages,
                                              episode, duration_s, control_hz))


def load_episode(path: str) -> PolicyEpisode:
    """A stored evaluation episode."""
    return load(path, PolicyEpisode).value

"""Diffusion Policy (Chi et al., RSS 2023): one denoising policy that outputs every robot's actions.

The policy models p(action chunk | observation history) with a DDPM (Ho et al. 2020). A training
window of ``pred_horizon`` steps starts ``obs_horizon − 1`` steps before the current step: the
first ``obs_horizon`` observations condition the network, and the sampled chunk's steps
``obs_horizon − 1 … obs_horizon − 2 + action_horizon`` (the current step onwards) are executed
before the policy is queried again. Predicting more steps than are executed keeps consecutive
chunks consistent with each other (the paper's receding horizon).

One policy controls all N robots: the action vector is the concatenation of every robot's action
(``action_dim`` = N × the per-robot size), so the robots' motions are sampled jointly, which is
what a rigid shared object requires; nothing here knows about robots beyond that width.

Modules, one piece each:

* ``configuration``: ``DiffusionPolicyConfig``, a config file's ``policy:`` section and a
  checkpoint's config alike.
* ``noise_schedule``: ``NoiseSchedule``: squared-cosine betas (Nichol & Dhariwal 2021), the forward
  process q(x_t | x_0), the DDPM reverse step (ε prediction, posterior variance) and the DDIM step
  (Song et al. 2021; deterministic at η = 0), over any evenly spaced subset of the train steps.
* ``network``: ``ConditionalUnet1D``, a 1-D temporal U-Net over the action sequence whose residual
  blocks (Conv1d → GroupNorm → Mish) are FiLM-modulated by a global condition, the diffusion step's
  sinusoidal embedding (through an MLP) concatenated with the observation features; and
  ``ObservationEncoder``: the low-dimensional state (robot and object state vectors) passes through
  as-is, each camera has its own small CNN (strided convs with GroupNorm, a spatial softmax, a
  linear layer), and the features of the history's steps are concatenated.
* ``policy``: ``DiffusionPolicy`` and ``MinMaxNormalizer``: actions and states are mapped to
  [−1, 1] with ranges fitted on the training data and kept in the policy's state dict, so a
  checkpoint carries its own scaling.
* ``training``: ``SequenceDataset`` and ``train``; ``checkpoint``: ``save_policy`` / ``load_policy``.

GroupNorm rather than BatchNorm everywhere (as the paper's authors do): BatchNorm's running
statistics are not averaged by the EMA of the weights, so the EMA model would see statistics of
other weights; GroupNorm has no state beyond its weights. Crop augmentation of the images (used
in the paper) is left to the data pipeline.

Only the config is imported with the package; the torch-backed names load on first use, so
``collabot.config`` (which reads ``policy:`` sections) imports neither torch nor the training code.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from collabot.baselines.diffusion_policy.configuration import SAMPLERS, DiffusionPolicyConfig, Sampler

if TYPE_CHECKING:  # what the lazily loaded names below are, for type checkers and editors
    from collabot.baselines.diffusion_policy.checkpoint import CHECKPOINT_FORMAT, load_policy, policy_bytes, save_policy
    from collabot.baselines.diffusion_policy.network import (
        CameraEncoder,
        ConditionalUnet1D,
        FiLMResidualBlock,
        ObservationEncoder,
        SinusoidalEmbedding,
        SpatialSoftmax,
    )
    from collabot.baselines.diffusion_policy.noise_schedule import NoiseSchedule
    from collabot.baselines.diffusion_policy.policy import DiffusionPolicy, MinMaxNormalizer, Observation
    from collabot.baselines.diffusion_policy.training import SequenceDataset, train

_LAZY = {
    "CHECKPOINT_FORMAT": "checkpoint", "load_policy": "checkpoint", "policy_bytes": "checkpoint",
    "save_policy": "checkpoint",
    "CameraEncoder": "network", "ConditionalUnet1D": "network", "FiLMResidualBlock": "network",
    "ObservationEncoder": "network", "SinusoidalEmbedding": "network", "SpatialSoftmax": "network",
    "NoiseSchedule": "noise_schedule",
    "DiffusionPolicy": "policy", "MinMaxNormalizer": "policy", "Observation": "policy",
    "SequenceDataset": "training", "train": "training",
}

__all__ = [
    "CHECKPOINT_FORMAT",
    "SAMPLERS",
    "CameraEncoder",
    "ConditionalUnet1D",
    "DiffusionPolicy",
    "DiffusionPolicyConfig",
    "FiLMResidualBlock",
    "MinMaxNormalizer",
    "NoiseSchedule",
    "Observation",
    "ObservationEncoder",
    "Sampler",
    "SequenceDataset",
    "SinusoidalEmbedding",
    "SpatialSoftmax",
    "load_policy",
    "policy_bytes",
    "save_policy",
    "train",
]


def __getattr__(name: str) -> object:
    """Import a torch-backed name's module on first access (PEP 562) and keep the name here."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{_LAZY[name]}"), name)
    globals()[name] = value
    return value

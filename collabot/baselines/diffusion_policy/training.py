"""Training: windows cut from demonstrations, the warm-up + cosine learning rate, and the EMA training loop.

Separate from the policy so that a rollout or a checkpoint load never pulls in the data pipeline.
"""

from __future__ import annotations

import copy
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, StackDataset

from collabot.baselines.diffusion_policy.configuration import DiffusionPolicyConfig
from collabot.baselines.diffusion_policy.policy import DiffusionPolicy
from collabot.devices import select_device
from collabot.errors import ConfigError


def _is_positive_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value > 0


class SequenceDataset(Dataset):
    """Training windows cut from episodes: observations of ``obs_horizon`` steps, actions of ``pred_horizon``.

    Window starts run from ``obs_horizon − 1`` steps before an episode's first step to
    ``action_horizon − 1`` steps past the last start that fits; steps outside the episode repeat
    its first or last sample. Padding at the start teaches the first query (which has only one
    real observation); at the end it teaches the last chunks, whose executed steps are real while
    the extra predicted steps hold still. No window crosses episodes.

    Args:
        arrays: per-step arrays with a common first axis (steps of all episodes, concatenated):
            ``"action"`` (S, action_dim) and observations such as ``"state"`` (S, lowdim_dim) and
            ``"images"`` (S, cameras, 3, H, W) (uint8 images stay uint8, other arrays become float32).
        episode_ends: exclusive end index of each episode in the concatenation, increasing, the last = S.
        obs_horizon: observation steps per window.
        pred_horizon: action steps per window.
        action_horizon: executed action steps (sets the end padding).
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], episode_ends: Sequence[int], obs_horizon: int,
                 pred_horizon: int, action_horizon: int) -> None:
        if "action" not in arrays:
            raise KeyError(f"arrays need an 'action' entry (have {sorted(arrays)})")
        self.arrays = {key: value if value.dtype == np.uint8 else value.astype(np.float32)
                       for key, value in ((k, np.asarray(v)) for k, v in arrays.items())}
        steps = len(self.arrays["action"])
        if any(len(value) != steps for value in self.arrays.values()):
            raise ValueError(f"arrays differ in length: { {k: len(v) for k, v in self.arrays.items()} }")
        ends = [int(end) for end in episode_ends]
        bounds = [0, *ends]
        if not ends or any(b <= a for a, b in itertools.pairwise(bounds)) or ends[-1] != steps:
            raise ValueError(f"episode_ends must increase strictly and end at {steps}, got {ends}")
        self.obs_horizon, self.pred_horizon = obs_horizon, pred_horizon
        windows = []
        for start, end in itertools.pairwise(bounds):
            length = end - start
            offsets = np.arange(-(obs_horizon - 1), length - pred_horizon + action_horizon)
            steps_in_episode = np.clip(offsets[:, None] + np.arange(pred_horizon)[None], 0, length - 1)
            windows.append(start + steps_in_episode)
        self.indices = np.concatenate(windows)
        if len(self.indices) == 0:
            raise ValueError(f"no episode is long enough for a window of {pred_horizon} steps")

    @classmethod
    def from_config(cls, arrays: Mapping[str, np.ndarray], episode_ends: Sequence[int],
                    config: DiffusionPolicyConfig) -> SequenceDataset:
        """Windows with the horizons of ``config``."""
        return cls(arrays, episode_ends, config.obs_horizon, config.pred_horizon, config.action_horizon)

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        steps = self.indices[index]
        return {key: torch.from_numpy(value[steps if key == "action" else steps[:self.obs_horizon]])
                for key, value in self.arrays.items()}


def _warmup_cosine(warmup_steps: int, total_steps: int) -> Callable[[int], float]:
    """LR factor: linear from 0 over ``warmup_steps``, then a cosine from 1 to 0 at ``total_steps``.

    The warm-up keeps AdamW's first, badly estimated second moments from taking large steps; the
    cosine anneals to a small rate so the last weights (and their EMA) settle.
    """
    def factor(step: int) -> float:
        if step < warmup_steps:
            return (step + 1) / warmup_steps
        progress = (step - warmup_steps) / max(1, total_steps - warmup_steps)
        return 0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0)))

    return factor


def train(policy: DiffusionPolicy, data: Dataset | Mapping[str, np.ndarray | torch.Tensor], epochs: int,
          batch_size: int = 256, lr: float = 1e-4, weight_decay: float = 1e-6, device: str = "auto", seed: int = 0,
          callback: Callable[[dict[str, float]], None] | None = None, warmup_steps: int = 500,
          ema_decay: float = 0.9999, ema_power: float = 0.75) -> list[dict[str, float]]:
    """Train ``policy`` in place with AdamW, a warm-up + cosine LR and an EMA of the weights.

    The EMA decay after k optimizer steps is min(``ema_decay``, 1 − (1 + k)^−``ema_power``): it
    follows the fast-changing early weights closely and averages over ever longer spans later.
    The averaged weights sample smoother, better actions than the last iterate (the paper
    evaluates them), so on return ``policy`` holds the EMA weights; the raw ones are dropped.
    Unfitted normalisers are fitted first on the data's actions and states. The same seed, data
    and initial weights give the same result on the CPU.

    Args:
        policy: the policy (its weights are the start; moved to the device).
        data: a ``SequenceDataset``, another dataset of window dicts (the policy's normalisers then
            fitted beforehand), or a mapping of window arrays with the sample axis first
            (``"action"`` (N, pred_horizon, action_dim), ``"state"`` (N, obs_horizon, lowdim_dim), ...).
        epochs: passes over the data.
        batch_size: windows per optimizer step.
        lr: peak learning rate.
        weight_decay: AdamW's decoupled weight decay.
        device: ``"auto"`` (CUDA when available), ``"cuda"`` or ``"cpu"``.
        seed: seeds the shuffling, the diffusion timesteps and the noise.
        callback: called with each epoch's record.
        warmup_steps: optimizer steps of the linear warm-up.
        ema_decay: the EMA's largest decay (0: no averaging).
        ema_power: how fast the decay approaches ``ema_decay``.

    Returns:
        One record per epoch: ``epoch``, ``loss`` (mean over its samples), ``samples``, ``seconds``
        and ``learning_rate`` (at the epoch's end).
    """
    if not (_is_positive_int(epochs) and _is_positive_int(batch_size)):
        raise ConfigError(f"epochs and batch_size must be positive ints, got {epochs!r} and {batch_size!r}")
    if not 0.0 <= ema_decay < 1.0:
        raise ConfigError(f"must be in [0, 1), got {ema_decay!r}", field="ema_decay")
    target = select_device(device)
    if isinstance(data, Mapping):
        arrays = {key: torch.as_tensor(value) for key, value in data.items()}
        data = StackDataset(**arrays)
    elif isinstance(data, SequenceDataset):
        arrays = data.arrays
    else:
        arrays = None
    if not policy.fitted:
        if arrays is None:
            raise ValueError("fit the policy's normalisers (fit_normalizers) before training on a generic Dataset")
        policy.fit_normalizers(arrays["action"], arrays.get("state"))
    policy.to(target).train()
    loader = DataLoader(data, batch_size=batch_size, shuffle=True, generator=torch.Generator().manual_seed(seed))
    optimizer = torch.optim.AdamW(policy.parameters(), lr=lr, betas=(0.95, 0.999), weight_decay=weight_decay)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, _warmup_cosine(warmup_steps, epochs * len(loader)))
    ema = copy.deepcopy(policy).requires_grad_(False)
    ema_parameters, parameters = list(ema.parameters()), list(policy.parameters())
    noise_generator = torch.Generator(device=target).manual_seed(seed)
    history: list[dict[str, float]] = []
    step = 0
    for epoch in range(epochs):
        started = time.perf_counter()
        total, seen = torch.zeros((), device=target), 0
        for batch in loader:
            batch = {key: value.to(target, non_blocking=True) for key, value in batch.items()}
            loss = policy.compute_loss(batch, noise_generator)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            scheduler.step()
            decay = min(ema_decay, 1.0 - (1.0 + step) ** -ema_power)
            with torch.no_grad():
                for averaged, current in zip(ema_parameters, parameters, strict=True):
                    averaged.lerp_(current, 1.0 - decay)
            step += 1
            count = len(batch["action"])
            total += loss.detach() * count  # summed on the device: no sync per step
            seen += count
        record = {"epoch": epoch, "loss": float(total) / seen, "samples": seen,
                  "seconds": time.perf_counter() - started, "learning_rate": scheduler.get_last_lr()[0]}
        history.append(record)
        if callback is not None:
            callback(record)
    policy.load_state_dict(ema.state_dict())
    return history

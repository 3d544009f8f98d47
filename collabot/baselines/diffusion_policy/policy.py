"""The policy: normalisers, observation encoder, U-Net and noise schedule, with the loss and the samplers' entry points.

What training, rollouts and checkpoints work with; the pieces it combines live in ``network`` and
``noise_schedule``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812 (the torch convention)
from torch import nn

from collabot.baselines.diffusion_policy.configuration import DiffusionPolicyConfig, Sampler
from collabot.baselines.diffusion_policy.network import ConditionalUnet1D, ObservationEncoder
from collabot.baselines.diffusion_policy.noise_schedule import NoiseSchedule
from collabot.errors import ConfigError

Observation = Mapping[str, torch.Tensor | np.ndarray]
"""``"state"``: (B, obs_horizon, lowdim_dim) float; ``"images"``: (B, obs_horizon, cameras, 3, H, W),
float in [0, 1] or uint8. A training batch adds ``"action"``: (B, pred_horizon, action_dim)."""


class MinMaxNormalizer(nn.Module):
    """Per-dimension affine map of the fitted [min, max] onto [−1, 1], kept as buffers in the state dict.

    The diffusion model's noise is N(0, I) and its x̂_0 is clipped to [−1, 1], so actions must live
    in that range; states get the same scaling so that no dimension dominates the condition by its
    units. A dimension (nearly) constant in the data is only centred (scale 1) instead of divided
    by zero, and maps back onto its constant: a joint the demonstrations never moved stays put
    whatever the sampler leaves in that channel, and its float rounding is not blown up into
    targets the network cannot fit. ``fitted`` travels with the buffers, so a loaded policy knows
    it was fitted.
    """

    def __init__(self, dim: int, eps: float = 1e-4) -> None:
        super().__init__()
        self.eps = eps
        self.register_buffer("center", torch.zeros(dim))
        self.register_buffer("half_range", torch.ones(dim))
        self.register_buffer("varies", torch.ones(dim, dtype=torch.bool))
        self.register_buffer("fitted", torch.tensor(False))

    def fit(self, data: torch.Tensor | np.ndarray) -> None:
        """Fit on (..., dim) data; every leading axis counts as samples."""
        values = torch.as_tensor(data, dtype=torch.float32).to(self.center.device).reshape(-1, self.center.numel())
        if len(values) == 0:
            raise ValueError("cannot fit a normaliser on no samples")
        low, high = values.amin(dim=0), values.amax(dim=0)
        half = (high - low) / 2
        self.center.copy_((high + low) / 2)
        self.varies.copy_(half >= self.eps)
        self.half_range.copy_(torch.where(self.varies, half, torch.ones_like(half)))
        self.fitted.fill_(True)

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.center) / self.half_range

    def unnormalize(self, x: torch.Tensor) -> torch.Tensor:
        return torch.where(self.varies, x * self.half_range + self.center, self.center)


class DiffusionPolicy(nn.Module):
    """Observation encoder + conditional U-Net + noise schedule + normalisers of actions and states.

    Args:
        config: shapes, widths and diffusion settings; the shapes set (``DiffusionPolicyConfig.with_shapes``).
    """

    def __init__(self, config: DiffusionPolicyConfig) -> None:
        super().__init__()
        for name in ("action_dim", "lowdim_dim"):
            if getattr(config, name) is None:
                raise ConfigError("must be set: it follows from the task (DiffusionPolicyConfig.with_shapes)",
                                  field=name)
        self.config = config
        self.action_normalizer = MinMaxNormalizer(config.action_dim)
        self.state_normalizer = MinMaxNormalizer(config.lowdim_dim)
        self.obs_encoder = ObservationEncoder(config)
        self.noise_net = ConditionalUnet1D(config.action_dim, config.obs_feature_dim, config.down_dims,
                                           config.kernel_size, config.num_groups, config.diffusion_step_embed_dim)
        self.schedule = NoiseSchedule(config.num_train_timesteps)

    @property
    def device(self) -> torch.device:
        return self.action_normalizer.center.device

    @property
    def fitted(self) -> bool:
        """Whether the normalisers were fitted (by ``fit_normalizers``, ``train`` or a loaded checkpoint)."""
        states_fitted = self.config.lowdim_dim == 0 or bool(self.state_normalizer.fitted)
        return bool(self.action_normalizer.fitted) and states_fitted

    def fit_normalizers(self, actions: torch.Tensor | np.ndarray, states: torch.Tensor | np.ndarray | None) -> None:
        """Fit the [−1, 1] ranges on training data: (..., action_dim) actions, (..., lowdim_dim) states."""
        self.action_normalizer.fit(actions)
        if self.config.lowdim_dim:
            if states is None:
                raise ValueError(f"lowdim_dim is {self.config.lowdim_dim}: states are needed to fit its normaliser")
            self.state_normalizer.fit(states)

    def encode_obs(self, obs: Observation) -> torch.Tensor:
        """(B, obs_feature_dim) features of ``obs`` (see ``Observation``), on the policy's device."""
        if not self.fitted:
            raise RuntimeError("the normalisers are not fitted: call fit_normalizers or train first")
        config, state, images = self.config, None, None
        if config.lowdim_dim:
            state = self._tensor(obs, "state", (config.obs_horizon, config.lowdim_dim)).float()
            state = self.state_normalizer.normalize(state)
        if config.cameras:
            images = self._tensor(obs, "images", (config.obs_horizon, config.cameras, 3, *config.image_size))
        return self.obs_encoder(state, images)

    def _tensor(self, data: Mapping[str, torch.Tensor | np.ndarray], key: str, shape: tuple[int, ...]) -> torch.Tensor:
        if key not in data:
            raise KeyError(f"observation {key!r} missing (has {sorted(data)})")
        tensor = torch.as_tensor(data[key], device=self.device)
        if tensor.ndim != len(shape) + 1 or tuple(tensor.shape[1:]) != shape:
            raise ValueError(f"{key} must be (B, {', '.join(map(str, shape))}), got {tuple(tensor.shape)}")
        return tensor

    def compute_loss(self, batch: Observation, generator: torch.Generator | None = None) -> torch.Tensor:
        """Mean squared error of the predicted noise (ε prediction, Ho et al.'s simple loss).

        Each sample gets a timestep drawn uniformly from [0, T) and fresh N(0, I) noise. Action
        dimensions constant in the training data (a joint the demonstrations never moved) are
        neither diffused nor scored: their channels enter the network as zeros and leave the
        loss out, so the network spends nothing on predicting noise in them (the normaliser maps
        them back onto their constant).

        Args:
            batch: observations plus ``"action"`` (B, pred_horizon, action_dim), unnormalised.
            generator: source of the timesteps and noise, on the policy's device.
        """
        config = self.config
        actions = self.action_normalizer.normalize(
            self._tensor(batch, "action", (config.pred_horizon, config.action_dim)).float())
        features = self.encode_obs(batch)
        count = len(actions)
        t = torch.randint(0, config.num_train_timesteps, (count,), generator=generator, device=self.device)
        noise = torch.randn(actions.shape, generator=generator, device=self.device)
        varies = self.action_normalizer.varies
        predicted = self.noise_net(self.schedule.add_noise(actions, noise, t) * varies, t, features)
        return F.mse_loss(predicted[..., varies], noise[..., varies])

    @torch.no_grad()
    def sample_trajectory(self, obs: Observation, generator: torch.Generator | None = None,
                          sampler: Sampler | None = None, num_inference_steps: int | None = None) -> torch.Tensor:
        """(B, pred_horizon, action_dim) unnormalised action sequences sampled from pure noise.

        Args:
            obs: the observation history (see ``Observation``).
            generator: source of the start noise (and DDPM's step noise), on the policy's device:
                the same generator state gives the same samples.
            sampler: overrides ``config.sampler``.
            num_inference_steps: overrides ``config.num_inference_steps``.
        """
        config = self.config
        features = self.encode_obs(obs)
        count = len(features)
        noise = torch.randn((count, config.pred_horizon, config.action_dim), generator=generator, device=self.device)

        varies = self.action_normalizer.varies

        def denoise(x: torch.Tensor, t: int) -> torch.Tensor:
            return self.noise_net(x * varies, torch.full((count,), t, device=self.device), features)

        sample = self.schedule.sample(denoise, noise, sampler or config.sampler,
                                      num_inference_steps or config.num_inference_steps, config.ddim_eta,
                                      config.clip_sample, generator)
        return self.action_normalizer.unnormalize(sample)

    def predict_action(self, obs: Observation, generator: torch.Generator | None = None,
                       sampler: Sampler | None = None, num_inference_steps: int | None = None) -> torch.Tensor:
        """(B, action_horizon, action_dim): the chunk to execute, from the current step (index obs_horizon − 1).

        Arguments as in ``sample_trajectory``.
        """
        start = self.config.obs_horizon - 1
        trajectory = self.sample_trajectory(obs, generator, sampler, num_inference_steps)
        return trajectory[:, start:start + self.config.action_horizon]

"""The networks: the FiLM-conditioned 1-D temporal U-Net (the noise predictor) and the observation encoders.

Plain ``nn.Module``s with no diffusion or normalisation logic, so their shapes are tested on their
own and ``DiffusionPolicy`` only wires them together.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import torch
from torch import nn

from collabot.baselines.diffusion_policy.configuration import DiffusionPolicyConfig


class SinusoidalEmbedding(nn.Module):
    """(B,) timesteps → (B, dim) [sin(t ω_k), cos(t ω_k)] with ω_k = 10000^(−k / (dim / 2)).

    Geometric frequencies give every step a distinct code that varies smoothly with t, so the MLP
    after it can interpolate between noise levels.
    """

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        frequencies = torch.exp(-math.log(10000.0) * torch.arange(half, device=t.device, dtype=torch.float32) / half)
        angles = t.float()[:, None] * frequencies[None]
        return torch.cat([angles.sin(), angles.cos()], dim=-1)


def _conv_block(c_in: int, c_out: int, kernel_size: int, groups: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv1d(c_in, c_out, kernel_size, padding=kernel_size // 2),
                         nn.GroupNorm(groups, c_out), nn.Mish())


class FiLMResidualBlock(nn.Module):
    """Two conv blocks; between them the features are modulated per channel, h ← (1 + γ(c)) h + β(c).

    FiLM lets the one global condition c (diffusion step and observations) steer every level of
    the U-Net at the cost of one linear layer per block. The 1 + γ form makes an untrained block
    pass its features through instead of scaling them by a random near-zero factor. A 1×1 conv
    matches the widths of the residual path when they differ.
    """

    def __init__(self, c_in: int, c_out: int, cond_dim: int, kernel_size: int, groups: int) -> None:
        super().__init__()
        self.first = _conv_block(c_in, c_out, kernel_size, groups)
        self.second = _conv_block(c_out, c_out, kernel_size, groups)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * c_out))
        self.residual = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """(B, c_in, T), (B, cond_dim) → (B, c_out, T)."""
        scale, bias = self.film(cond).unsqueeze(-1).chunk(2, dim=1)
        h = self.first(x) * (1 + scale) + bias
        return self.second(h) + self.residual(x)


class ConditionalUnet1D(nn.Module):
    """1-D temporal U-Net: ε̂(noisy action sequence, diffusion step, observation features).

    Convolving over time (not over the action's components) gives the smooth, temporally
    consistent chunks the paper credits for its results. Each level has two FiLM residual blocks;
    every level but the last is followed by a stride-2 conv that halves the sequence, and the up
    path doubles it again (transposed conv), concatenating the down path's features of the same
    resolution (skip connections) before its two blocks.

    Args:
        action_dim: channels of the input and output sequences.
        obs_feature_dim: width of the observation features.
        down_dims: widths per level, finest first.
        kernel_size: temporal kernel (odd).
        groups: GroupNorm groups.
        step_embed_dim: width of the diffusion step's embedding.
    """

    def __init__(self, action_dim: int, obs_feature_dim: int, down_dims: Sequence[int], kernel_size: int = 5,
                 groups: int = 8, step_embed_dim: int = 128) -> None:
        super().__init__()
        self.step_encoder = nn.Sequential(SinusoidalEmbedding(step_embed_dim),
                                          nn.Linear(step_embed_dim, 4 * step_embed_dim), nn.Mish(),
                                          nn.Linear(4 * step_embed_dim, step_embed_dim))
        cond_dim = step_embed_dim + obs_feature_dim
        dims = tuple(down_dims)

        def block(c_in: int, c_out: int) -> FiLMResidualBlock:
            return FiLMResidualBlock(c_in, c_out, cond_dim, kernel_size, groups)

        self.down_blocks = nn.ModuleList(nn.ModuleList([block(c_in, c_out), block(c_out, c_out)])
                                         for c_in, c_out in itertools.pairwise((action_dim, *dims)))
        self.downsamples = nn.ModuleList(nn.Conv1d(width, width, 3, stride=2, padding=1) for width in dims[:-1])
        self.mid_blocks = nn.ModuleList([block(dims[-1], dims[-1]), block(dims[-1], dims[-1])])
        self.upsamples = nn.ModuleList(nn.ConvTranspose1d(dims[i + 1], dims[i + 1], 4, stride=2, padding=1)
                                       for i in reversed(range(len(dims) - 1)))
        self.up_blocks = nn.ModuleList(nn.ModuleList([block(dims[i + 1] + dims[i], dims[i]), block(dims[i], dims[i])])
                                       for i in reversed(range(len(dims) - 1)))
        self.head = nn.Sequential(_conv_block(dims[0], dims[0], kernel_size, groups), nn.Conv1d(dims[0], action_dim, 1))

    def forward(self, sample: torch.Tensor, timestep: torch.Tensor, obs_features: torch.Tensor) -> torch.Tensor:
        """(B, T, action_dim) noisy actions, (B,) steps, (B, obs_feature_dim) → (B, T, action_dim) ε̂."""
        cond = torch.cat([self.step_encoder(timestep), obs_features], dim=-1)
        x = sample.transpose(1, 2)
        skips = []
        for level, (first, second) in enumerate(self.down_blocks):
            x = second(first(x, cond), cond)
            if level < len(self.downsamples):
                skips.append(x)
                x = self.downsamples[level](x)
        for mid in self.mid_blocks:
            x = mid(x, cond)
        for upsample, (first, second), skip in zip(self.upsamples, self.up_blocks, reversed(skips), strict=True):
            x = torch.cat([upsample(x), skip], dim=1)
            x = second(first(x, cond), cond)
        return self.head(x).transpose(1, 2)


class SpatialSoftmax(nn.Module):
    """(N, C, H, W) feature maps → (N, 2C) expected (x, y) in [−1, 1] of each channel's softmax.

    Keypoint-like features say *where* things are in the image, which is what a manipulation
    policy needs, with far fewer numbers than the flattened map (and unlike global average
    pooling, which discards position).
    """

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        n, c, h, w = features.shape
        weights = features.reshape(n, c, h * w).softmax(dim=-1).view(n, c, h, w)
        ys = torch.linspace(-1.0, 1.0, h, device=features.device, dtype=features.dtype)
        xs = torch.linspace(-1.0, 1.0, w, device=features.device, dtype=features.dtype)
        x = (weights.sum(dim=2) * xs).sum(dim=-1)
        y = (weights.sum(dim=3) * ys).sum(dim=-1)
        return torch.cat([x, y], dim=-1)


class CameraEncoder(nn.Module):
    """One camera's image (N, 3, H, W) in [−1, 1] → (N, feature_dim): strided convs, spatial softmax, linear."""

    def __init__(self, channels: Sequence[int], feature_dim: int, groups: int) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for c_in, c_out in itertools.pairwise((3, *channels)):
            layers += [nn.Conv2d(c_in, c_out, 3, stride=2, padding=1), nn.GroupNorm(groups, c_out), nn.Mish()]
        self.convs = nn.Sequential(*layers)
        self.pool = SpatialSoftmax()
        self.linear = nn.Linear(2 * channels[-1], feature_dim)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return self.linear(self.pool(self.convs(image)))


class ObservationEncoder(nn.Module):
    """Observation history → (B, obs_feature_dim): per step [state, camera 1, …, camera K], steps concatenated.

    The state (already normalised) passes through unchanged: a low-dimensional state is already a
    good feature, and the FiLM layers learn what to take from it. Each camera has its own CNN, as
    views differ too much for shared weights to help at this size.
    """

    def __init__(self, config: DiffusionPolicyConfig) -> None:
        super().__init__()
        self.cameras = nn.ModuleList(CameraEncoder(config.image_channels, config.image_feature_dim, config.num_groups)
                                     for _ in range(config.cameras))

    def forward(self, state: torch.Tensor | None, images: torch.Tensor | None) -> torch.Tensor:
        """state (B, To, lowdim_dim) or None; images (B, To, K, 3, H, W) in [0, 1] (or uint8) or None."""
        parts = [] if state is None else [state]
        if images is not None:
            if images.dtype == torch.uint8:
                images = images.float() / 255.0
            batch, steps = images.shape[:2]
            flat = images.flatten(0, 1) * 2.0 - 1.0  # (B·To, K, 3, H, W) in [−1, 1]
            parts += [encoder(flat[:, k]).view(batch, steps, -1) for k, encoder in enumerate(self.cameras)]
        return torch.cat(parts, dim=-1).flatten(1)

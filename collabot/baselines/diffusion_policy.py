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

Pieces, each a class or function below:

* ``NoiseSchedule``: squared-cosine betas (Nichol & Dhariwal 2021), the forward process
  q(x_t | x_0), the DDPM reverse step (ε prediction, posterior variance) and the DDIM step
  (Song et al. 2021; deterministic at η = 0), over any evenly spaced subset of the train steps.
* ``ConditionalUnet1D``: a 1-D temporal U-Net over the action sequence whose residual blocks
  (Conv1d → GroupNorm → Mish) are FiLM-modulated by a global condition, the diffusion step's
  sinusoidal embedding (through an MLP) concatenated with the observation features.
* ``ObservationEncoder``: the low-dimensional state (robot and object state vectors) passes
  through as-is; each camera has its own small CNN (strided convs with GroupNorm, a spatial
  softmax, a linear layer). Features of the history's steps are concatenated.
* ``MinMaxNormalizer``: actions and states are mapped to [−1, 1] with ranges fitted on the
  training data and kept in the policy's state dict, so a checkpoint carries its own scaling.
* ``SequenceDataset``, ``train``, ``save_policy`` / ``load_policy``.

GroupNorm rather than BatchNorm everywhere (as the paper's authors do): BatchNorm's running
statistics are not averaged by the EMA of the weights, so the EMA model would see statistics of
other weights; GroupNorm has no state beyond its weights. Crop augmentation of the images (used
in the paper) is left to the data pipeline.
"""

from __future__ import annotations

import copy
import io
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812 (the torch convention)
from torch import nn
from torch.utils.data import DataLoader, Dataset, StackDataset

from collabot.artifacts import atomic_write_bytes
from collabot.checkpoints import read_payload
from collabot.devices import select_device
from collabot.errors import ArtifactError, ConfigError

Sampler = Literal["ddpm", "ddim"]
SAMPLERS = ("ddpm", "ddim")
CHECKPOINT_FORMAT = "collabot.diffusion_policy/1"

Observation = Mapping[str, torch.Tensor | np.ndarray]
"""``"state"``: (B, obs_horizon, lowdim_dim) float; ``"images"``: (B, obs_horizon, cameras, 3, H, W),
float in [0, 1] or uint8. A training batch adds ``"action"``: (B, pred_horizon, action_dim)."""


def _is_positive_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value > 0


@dataclass(frozen=True)
class DiffusionPolicyConfig:
    """Shapes, network widths and diffusion settings of a policy; saved with every checkpoint.

    Attributes:
        action_dim: width of one step's action (all robots' actions concatenated).
        lowdim_dim: width of one step's low-dimensional state (0: images only).
        obs_horizon: observation steps the policy is conditioned on (the last one is the current step).
        pred_horizon: action steps sampled per query; a multiple of 2^(len(down_dims) − 1), since
            every U-Net level but the last halves the sequence.
        action_horizon: action steps executed per query, from the current step on.
        cameras: cameras per step (0: the low-dimensional variant).
        image_size: (H, W) of every camera image.
        image_channels: widths of the strided 3×3 convs of each camera's CNN.
        image_feature_dim: features per camera and step (after the spatial softmax's linear layer).
        down_dims: U-Net widths, finest level first.
        kernel_size: temporal kernel of the U-Net's convs (odd, so "same" padding keeps the length).
        num_groups: GroupNorm groups; every width in ``down_dims`` and ``image_channels`` divides by it.
        diffusion_step_embed_dim: width of the diffusion step's embedding (even).
        num_train_timesteps: T, the steps of the forward process.
        num_inference_steps: reverse steps per sample (evenly spaced in [0, T − 1]).
        sampler: ``"ddpm"`` (stochastic) or ``"ddim"`` (deterministic at ``ddim_eta`` = 0).
        ddim_eta: DDIM's η: 0 is the deterministic ODE sampler, 1 matches DDPM's variance.
        clip_sample: clip each step's estimate of x_0 to [−1, 1], the normalised action range.
    """

    action_dim: int
    lowdim_dim: int
    obs_horizon: int = 2
    pred_horizon: int = 16
    action_horizon: int = 8
    cameras: int = 0
    image_size: tuple[int, int] = (96, 96)
    image_channels: tuple[int, ...] = (32, 64, 128)
    image_feature_dim: int = 64
    down_dims: tuple[int, ...] = (64, 128, 256)
    kernel_size: int = 5
    num_groups: int = 8
    diffusion_step_embed_dim: int = 128
    num_train_timesteps: int = 100
    num_inference_steps: int = 100
    sampler: Sampler = "ddpm"
    ddim_eta: float = 0.0
    clip_sample: bool = True

    def __post_init__(self) -> None:
        for name in ("image_size", "image_channels", "down_dims"):
            dims = tuple(getattr(self, name))
            object.__setattr__(self, name, dims)  # lists (e.g. from a checkpoint) become tuples
            if not dims or not all(_is_positive_int(d) for d in dims):
                raise ConfigError(f"must be a non-empty tuple of positive ints, got {dims!r}", field=name)
        for name in ("action_dim", "obs_horizon", "pred_horizon", "action_horizon", "image_feature_dim",
                     "kernel_size", "num_groups", "diffusion_step_embed_dim", "num_inference_steps"):
            if not _is_positive_int(getattr(self, name)):
                raise ConfigError(f"must be a positive int, got {getattr(self, name)!r}", field=name)
        for name in ("lowdim_dim", "cameras"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 0):
                raise ConfigError(f"must be a non-negative int, got {value!r}", field=name)
        if self.lowdim_dim == 0 and self.cameras == 0:
            raise ConfigError("the policy observes nothing: set lowdim_dim or cameras", field="lowdim_dim")
        if self.obs_horizon - 1 + self.action_horizon > self.pred_horizon:
            raise ConfigError(f"obs_horizon − 1 + action_horizon must not exceed pred_horizon {self.pred_horizon}",
                              field="action_horizon")
        factor = 2 ** (len(self.down_dims) - 1)
        if self.pred_horizon % factor:
            raise ConfigError(f"must be a multiple of {factor} for {len(self.down_dims)} U-Net levels, "
                              f"got {self.pred_horizon}", field="pred_horizon")
        if len(self.image_size) != 2:
            raise ConfigError(f"must be (H, W), got {self.image_size!r}", field="image_size")
        if self.kernel_size % 2 == 0:
            raise ConfigError(f"must be odd, got {self.kernel_size}", field="kernel_size")
        for name in ("down_dims", "image_channels"):
            if any(width % self.num_groups for width in getattr(self, name)):
                raise ConfigError(f"every width must divide by num_groups {self.num_groups}", field=name)
        if self.diffusion_step_embed_dim % 2:
            raise ConfigError(f"must be even, got {self.diffusion_step_embed_dim}", field="diffusion_step_embed_dim")
        if not (isinstance(self.num_train_timesteps, int) and self.num_train_timesteps >= 2):
            raise ConfigError(f"must be an int ≥ 2, got {self.num_train_timesteps!r}", field="num_train_timesteps")
        if self.num_inference_steps > self.num_train_timesteps:
            raise ConfigError(f"must not exceed num_train_timesteps {self.num_train_timesteps}",
                              field="num_inference_steps")
        if self.sampler not in SAMPLERS:
            raise ConfigError(f"must be one of {SAMPLERS}, got {self.sampler!r}", field="sampler")
        if not 0.0 <= self.ddim_eta <= 1.0:
            raise ConfigError(f"must be in [0, 1], got {self.ddim_eta!r}", field="ddim_eta")

    @property
    def obs_feature_dim(self) -> int:
        """Width of the flattened observation features (all history steps, state and cameras)."""
        return self.obs_horizon * (self.lowdim_dim + self.cameras * self.image_feature_dim)

    def to_dict(self) -> dict:
        """Plain ``dict`` of primitives and tuples (what a checkpoint stores)."""
        return asdict(self)


# ------------------------------------------------------------------------------------------- noise schedule

class NoiseSchedule(nn.Module):
    """DDPM forward process with squared-cosine betas, and the DDPM and DDIM reverse steps.

    ᾱ(t) = f(t + 1) / f(0) with f(t) = cos²((t / T + s) / (1 + s) · π / 2): ᾱ falls nearly linearly
    in the middle and changes slowly at both ends, whereas the linear beta schedule drives ᾱ to
    about 0 well before T, so its last steps are almost pure noise and teach little (Nichol &
    Dhariwal found this worst for small, low-resolution signals, such as an action chunk). Each beta
    is capped at ``max_beta`` because f(T) = 0 would make the last one 1 (a singular step); ᾱ at
    t = T − 1 is then ~1e-7, so sampling can start from pure N(0, I).

    The reverse steps go from t to any t_prev < t (t_prev = −1 means ᾱ = 1, the clean data), so a
    sampler may skip steps: with ᾱ_t / ᾱ_prev as the step's α, the DDPM posterior is exact for
    the skipped chain. ᾱ is kept as Python floats for the steps' coefficients (no device sync per
    step) and as a float64 buffer for the batched ``add_noise``.

    Args:
        num_train_timesteps: T.
        max_beta: cap on each beta.
        offset: s, which keeps the first betas from being vanishingly small.
    """

    def __init__(self, num_train_timesteps: int = 100, max_beta: float = 0.999, offset: float = 0.008) -> None:
        super().__init__()
        if num_train_timesteps < 2:
            raise ConfigError(f"must be ≥ 2, got {num_train_timesteps}", field="num_train_timesteps")
        steps = torch.arange(num_train_timesteps + 1, dtype=torch.float64) / num_train_timesteps
        f = torch.cos((steps + offset) / (1 + offset) * math.pi / 2) ** 2
        alpha_bar = torch.cumprod(1 - (1 - f[1:] / f[:-1]).clamp(max=max_beta), dim=0)
        self.register_buffer("alpha_bar", alpha_bar, persistent=False)  # follows from the config: not checkpointed
        self._alpha_bar = alpha_bar.tolist()

    @property
    def num_train_timesteps(self) -> int:
        return len(self._alpha_bar)

    def alpha_bar_at(self, t: int) -> float:
        """ᾱ_t, with ᾱ_{−1} = 1 (the clean data the last reverse step lands on)."""
        return 1.0 if t < 0 else self._alpha_bar[t]

    def add_noise(self, x0: torch.Tensor, noise: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """x_t = √ᾱ_t x_0 + √(1 − ᾱ_t) ε, a sample of q(x_t | x_0) for each row's t.

        Args:
            x0: (B, ...) clean samples.
            noise: ε, same shape, normally N(0, I).
            t: (B,) integer timesteps in [0, T).
        """
        alpha_bar = self.alpha_bar[t].to(x0.dtype).view(-1, *([1] * (x0.ndim - 1)))
        return alpha_bar.sqrt() * x0 + (1 - alpha_bar).sqrt() * noise

    def timesteps(self, num_steps: int) -> list[int]:
        """``num_steps`` timesteps evenly spaced from T − 1 down to 0.

        Starting at T − 1 matches the pure noise a sample starts from (the signal left at T − 1 is
        ~1e-7), and ending at 0 lets the last step land on ᾱ = 1.
        """
        if not 1 <= num_steps <= self.num_train_timesteps:
            raise ConfigError(f"must be in [1, {self.num_train_timesteps}], got {num_steps}",
                              field="num_inference_steps")
        return [round(v) for v in np.linspace(self.num_train_timesteps - 1, 0, num_steps)]

    def predict_x0(self, eps: torch.Tensor, x_t: torch.Tensor, t: int, clip: bool = False) -> torch.Tensor:
        """x̂_0 = (x_t − √(1 − ᾱ_t) ε̂) / √ᾱ_t, optionally clipped to [−1, 1]."""
        alpha_bar = self.alpha_bar_at(t)
        x0 = (x_t - math.sqrt(1 - alpha_bar) * eps) / math.sqrt(alpha_bar)
        return x0.clamp(-1.0, 1.0) if clip else x0

    def ddpm_step(self, eps: torch.Tensor, x_t: torch.Tensor, t: int, t_prev: int,
                  generator: torch.Generator | None = None, clip: bool = False) -> torch.Tensor:
        """A sample of the posterior q(x_{t_prev} | x_t, x̂_0) with x̂_0 from the predicted noise ε̂.

        Mean (√ᾱ_p β / (1 − ᾱ_t)) x̂_0 + (√α (1 − ᾱ_p) / (1 − ᾱ_t)) x_t and variance
        β (1 − ᾱ_p) / (1 − ᾱ_t), where α = ᾱ_t / ᾱ_p and β = 1 − α (the "fixed small" variance
        of Ho et al., exact when the data is a single point). The step to t_prev = −1 is noiseless.
        """
        alpha_bar, alpha_bar_prev = self.alpha_bar_at(t), self.alpha_bar_at(t_prev)
        alpha = alpha_bar / alpha_bar_prev
        beta = 1 - alpha
        x0 = self.predict_x0(eps, x_t, t, clip)
        mean = (math.sqrt(alpha_bar_prev) * beta / (1 - alpha_bar)) * x0 \
            + (math.sqrt(alpha) * (1 - alpha_bar_prev) / (1 - alpha_bar)) * x_t
        return _add_gaussian(mean, beta * (1 - alpha_bar_prev) / (1 - alpha_bar), generator)

    def ddim_step(self, eps: torch.Tensor, x_t: torch.Tensor, t: int, t_prev: int, eta: float = 0.0,
                  generator: torch.Generator | None = None, clip: bool = False) -> torch.Tensor:
        """x_{t_prev} = √ᾱ_p x̂_0 + √(1 − ᾱ_p − σ²) ε̂ + σ z, with σ² = η² (1 − ᾱ_p)/(1 − ᾱ_t) (1 − ᾱ_t/ᾱ_p).

        At η = 0 this is a deterministic step of the probability-flow ODE, so few steps suffice
        and the same start noise gives the same sample. With clipping, ε̂ is re-derived from the
        clipped x̂_0 so that the two stay consistent with x_t.
        """
        alpha_bar, alpha_bar_prev = self.alpha_bar_at(t), self.alpha_bar_at(t_prev)
        x0 = self.predict_x0(eps, x_t, t, clip)
        if clip:
            eps = (x_t - math.sqrt(alpha_bar) * x0) / math.sqrt(1 - alpha_bar)
        variance = eta ** 2 * (1 - alpha_bar_prev) / (1 - alpha_bar) * (1 - alpha_bar / alpha_bar_prev)
        mean = math.sqrt(alpha_bar_prev) * x0 + math.sqrt(max(1 - alpha_bar_prev - variance, 0.0)) * eps
        return _add_gaussian(mean, variance, generator)

    def sample(self, denoise: Callable[[torch.Tensor, int], torch.Tensor], x_T: torch.Tensor, sampler: Sampler,
               num_steps: int, eta: float = 0.0, clip: bool = False,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """Run the reverse process from x_T over ``timesteps(num_steps)``.

        Args:
            denoise: ε̂(x_t, t), the noise predictor.
            x_T: the start, normally N(0, I) (any x_T: a deterministic DDIM decodes a given encoding).
            sampler: ``"ddpm"`` or ``"ddim"``.
            num_steps: reverse steps.
            eta: DDIM's η (ignored by DDPM).
            clip: clip each step's x̂_0 to [−1, 1].
            generator: source of the steps' noise (DDPM, or DDIM with η > 0).
        """
        if sampler not in SAMPLERS:
            raise ConfigError(f"must be one of {SAMPLERS}, got {sampler!r}", field="sampler")
        steps = self.timesteps(num_steps)
        x = x_T
        for t, t_prev in zip(steps, [*steps[1:], -1], strict=True):
            eps = denoise(x, t)
            if sampler == "ddpm":
                x = self.ddpm_step(eps, x, t, t_prev, generator, clip)
            else:
                x = self.ddim_step(eps, x, t, t_prev, eta, generator, clip)
        return x


def _add_gaussian(mean: torch.Tensor, variance: float, generator: torch.Generator | None) -> torch.Tensor:
    """mean + √variance · z with z ~ N(0, I); no draw (and no generator advance) at variance 0."""
    if variance <= 0.0:
        return mean
    z = torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)
    return mean + math.sqrt(variance) * z


# ------------------------------------------------------------------------------------------------- networks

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


# --------------------------------------------------------------------------------------------------- policy

class DiffusionPolicy(nn.Module):
    """Observation encoder + conditional U-Net + noise schedule + normalisers of actions and states.

    Args:
        config: shapes, widths and diffusion settings.
    """

    def __init__(self, config: DiffusionPolicyConfig) -> None:
        super().__init__()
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


# ----------------------------------------------------------------------------------------------------- data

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


# ------------------------------------------------------------------------------------------------- training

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


# ---------------------------------------------------------------------------------------------- checkpoints

def policy_bytes(policy: DiffusionPolicy) -> bytes:
    """The checkpoint of ``policy`` (config and weights, normalisers included) as bytes.

    Only tensors and primitives are stored, so ``torch.load(weights_only=True)`` reads it back.
    """
    payload = {
        "format": CHECKPOINT_FORMAT,
        "config": policy.config.to_dict(),
        "state_dict": {name: tensor.detach().cpu() for name, tensor in policy.state_dict().items()},
    }
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    return buffer.getvalue()


def save_policy(path: Path | str, policy: DiffusionPolicy) -> Path:
    """Write ``policy_bytes(policy)`` to ``path`` atomically (a crash never leaves a truncated checkpoint).

    Returns:
        ``path`` as a ``Path``.
    """
    return atomic_write_bytes(Path(path), policy_bytes(policy))


def load_policy(path: Path | str, device: str | torch.device = "cpu") -> DiffusionPolicy:
    """Rebuild a policy from ``save_policy``'s file, in eval mode on ``device``.

    Raises:
        ArtifactError: the file is missing, unreadable, not a Diffusion Policy checkpoint, or its
            weights do not fit its config; the message names the file.
    """
    path = Path(path)
    payload = read_payload(path, CHECKPOINT_FORMAT, "Diffusion Policy", device)
    try:
        policy = DiffusionPolicy(DiffusionPolicyConfig(**payload["config"]))
        policy.load_state_dict(payload["state_dict"])
    except (KeyError, TypeError, ConfigError, RuntimeError) as error:
        raise ArtifactError(f"{path}: checkpoint does not fit a DiffusionPolicy ({type(error).__name__}: {error})") \
            from error
    return policy.to(device).eval()

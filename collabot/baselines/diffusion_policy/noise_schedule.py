"""The DDPM noise schedule and its DDPM / DDIM reverse steps, apart from any network.

Kept on its own because it is pure arithmetic on ᾱ: the closed-form tests check it without a
network, and the sampler loop (``NoiseSchedule.sample``) takes any noise predictor.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from collabot.baselines.diffusion_policy.configuration import SAMPLERS, Sampler
from collabot.errors import ConfigError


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

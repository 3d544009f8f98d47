"""The Diffusion Policy's config: one model for a config file's ``policy:`` section and for a checkpoint.

A file sets the horizons, the U-Net and the sampler (``SETTINGS``); the widths of the actions and
observations (``SHAPES``) follow from the task's demonstrations and are filled in by the code that
builds a task's policy (``with_shapes``); the image encoder's widths and the sampler's η and clipping
stay at the defaults below. A checkpoint stores every field (``to_dict``), so a policy is rebuilt
from its file alone. No torch here: ``collabot.config`` imports this module to read YAML files.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Literal

from pydantic import BeforeValidator, Field, PlainSerializer, SerializationInfo, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from collabot.options import StrictModel

Sampler = Literal["ddpm", "ddim"]
SAMPLERS: tuple[Sampler, ...] = ("ddpm", "ddim")

SETTINGS = ("obs_horizon", "pred_horizon", "action_horizon", "down_dims", "kernel_size", "num_groups",
            "diffusion_step_embed_dim", "num_train_timesteps", "num_inference_steps", "sampler")
"""The fields a config file's ``policy:`` section may set."""

SHAPES = ("action_dim", "lowdim_dim", "cameras", "image_size")
"""The fields that follow from the task's data (``DiffusionPolicyConfig.with_shapes``)."""

# strict: a bool or a float is not a count (as ``isinstance(value, int)`` checks did)
PositiveInt = Annotated[int, Field(strict=True, gt=0)]
NonNegativeInt = Annotated[int, Field(strict=True, ge=0)]
Widths = Annotated[tuple[PositiveInt, ...], Field(min_length=1)]


def _errors_at(title: str, errors: list[tuple[str, str | PydanticCustomError, object]]) -> ValidationError:
    """A ValidationError of ``(field, error type, input)`` triples, each located at its field.

    Raised inside a validator, the locations are kept below the parent's, so
    ``collabot.options.validate`` names ``policy.<field>`` in a config file.
    """
    return ValidationError.from_exception_data(
        title, [InitErrorDetails(type=kind, loc=(field,), input=value) for field, kind, value in errors])


class DiffusionPolicyConfig(StrictModel):
    """Shapes, network widths and diffusion settings of a policy; saved with every checkpoint.

    Attributes:
        action_dim: width of one step's action (all robots' actions concatenated); None until the
            task fills it in (``with_shapes``).
        lowdim_dim: width of one step's low-dimensional state (0: images only); None until the task
            fills it in.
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

    action_dim: PositiveInt | None = None
    lowdim_dim: NonNegativeInt | None = None
    obs_horizon: PositiveInt = 2
    pred_horizon: PositiveInt = 16
    action_horizon: PositiveInt = 8
    cameras: NonNegativeInt = 0
    image_size: tuple[PositiveInt, PositiveInt] = (96, 96)
    image_channels: Widths = (32, 64, 128)
    image_feature_dim: PositiveInt = 64
    down_dims: Widths = (64, 128, 256)
    kernel_size: PositiveInt = 5
    num_groups: PositiveInt = 8
    diffusion_step_embed_dim: PositiveInt = 128
    num_train_timesteps: Annotated[int, Field(strict=True, ge=2)] = 100
    num_inference_steps: PositiveInt = 100
    sampler: Sampler = "ddpm"
    ddim_eta: Annotated[float, Field(ge=0, le=1)] = 0.0
    clip_sample: bool = True

    @model_validator(mode="after")
    def _rules(self) -> DiffusionPolicyConfig:
        """The rules a single field's type cannot state, each reported at the field to change."""
        levels = len(self.down_dims)
        factor = 2 ** (levels - 1)
        rules = [
            ("lowdim_dim", self.lowdim_dim == 0 and self.cameras == 0,
             "the policy observes nothing: set lowdim_dim or cameras"),
            ("action_horizon", self.obs_horizon - 1 + self.action_horizon > self.pred_horizon,
             f"obs_horizon − 1 + action_horizon must not exceed pred_horizon {self.pred_horizon}"),
            ("pred_horizon", self.pred_horizon % factor != 0,
             f"must be a multiple of {factor} for {levels} U-Net levels, got {self.pred_horizon}"),
            ("kernel_size", self.kernel_size % 2 == 0, f"must be odd, got {self.kernel_size}"),
            *((name, any(width % self.num_groups for width in getattr(self, name)),
               f"every width must divide by num_groups {self.num_groups}") for name in ("down_dims", "image_channels")),
            ("diffusion_step_embed_dim", self.diffusion_step_embed_dim % 2 == 1,
             f"must be even, got {self.diffusion_step_embed_dim}"),
            ("num_inference_steps", self.num_inference_steps > self.num_train_timesteps,
             f"must not exceed num_train_timesteps {self.num_train_timesteps}"),
        ]
        broken = [(field, PydanticCustomError("value_error", message), getattr(self, field))
                  for field, failed, message in rules if failed]
        if broken:
            raise _errors_at(type(self).__name__, broken)
        return self

    @property
    def obs_feature_dim(self) -> int:
        """Width of the flattened observation features (all history steps, state and cameras)."""
        return self.obs_horizon * (self.lowdim_dim + self.cameras * self.image_feature_dim)

    def with_shapes(self, **shapes: int | tuple[int, int]) -> DiffusionPolicyConfig:
        """A copy with the task's widths (keys of ``SHAPES``), validated like any config.

        Unlike ``model_copy(update=...)``, the copy is checked: widths read off data still meet the
        rules (a task without state or cameras observes nothing).
        """
        unknown = sorted(set(shapes) - set(SHAPES))
        if unknown:
            raise TypeError(f"not shape fields: {unknown} (those are {SHAPES})")
        return type(self).model_validate({**self.model_dump(), **shapes})

    def to_dict(self) -> dict:
        """Plain ``dict`` of primitives and tuples (what a checkpoint stores)."""
        return self.model_dump()


def _settings_only(data: object) -> object:
    """Refuse, as unknown keys, the fields a config file may not set (the shapes and fixed widths)."""
    if isinstance(data, Mapping):
        fixed = [(key, "extra_forbidden", value) for key, value in data.items() if key not in SETTINGS]
        if fixed:
            raise _errors_at(DiffusionPolicyConfig.__name__, fixed)
    return data


def _dump_settings(config: DiffusionPolicyConfig, info: SerializationInfo) -> dict:
    return config.model_dump(mode=info.mode, include=set(SETTINGS))


PolicySection = Annotated[DiffusionPolicyConfig, BeforeValidator(_settings_only), PlainSerializer(_dump_settings)]
"""``DiffusionPolicyConfig`` as a config file's ``policy:`` section: it reads and dumps ``SETTINGS`` only,
so a root config's dump validates again (a ``kind: paper`` config re-reads its sections from their
dumps) and holds only what a file can set."""

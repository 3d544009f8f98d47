"""LoGNet's config: one model for a training config's ``model:`` section and for a checkpoint's ``config``.

A file sets the widths and norms (``SETTINGS``); ``num_points`` follows from the dataset (the
trainer fills it in) and ``point_scale_m`` is the network's fixed input convention.

Here rather than beside the network in ``collabot.grasping``: ``collabot.config`` imports this
module to read ``model:`` sections, and the ``collabot.grasping`` package's own imports lead back
to ``collabot.config`` (through ``collabot.objects.table``), so importing it from there would be
circular; nor does reading a YAML file need torch.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Literal

from pydantic import BeforeValidator, Field, PlainSerializer, SerializationInfo, ValidationError
from pydantic_core import InitErrorDetails

from collabot.options import StrictModel

Norm = Literal["batch", "layer", "none"]

SETTINGS = ("point_dims", "head_dims", "point_norm", "head_norm", "hypotheses")
"""The fields a training config's ``model:`` section may set."""

# strict: a bool or a float is not a width
PositiveInt = Annotated[int, Field(strict=True, gt=0)]


class LoGNetConfig(StrictModel):
    """Widths and input conventions of a LoGNet; saved with every checkpoint.

    Attributes:
        point_dims: output widths of the shared per-point MLP; the last is the global feature size.
        head_dims: hidden widths of each of the three heads.
        num_points: points per crop the network is trained on (the backbone itself accepts any N).
        point_norm: normalisation after each shared layer: ``"batch"``, ``"layer"`` or ``"none"``.
        head_norm: normalisation after each hidden head layer.
        hypotheses: grasps predicted per crop (M). 1 is the paper's network; with M > 1 each head
            predicts M grasps and a fourth head scores them, trained winner-takes-all
            (``collabot.lognet.runtime.lognet_loss``), and the best-scored grasp is the prediction.
        point_scale_m: length mapped to 1 inside the network [m]: points are divided by it and the
            translation head's output multiplied by it, so activations are O(1) for a crop of
            half-size ``point_scale_m`` (the dataset's r = 0.1 m by default).
    """

    point_dims: Annotated[tuple[PositiveInt, ...], Field(min_length=1)] = (64, 64, 64, 128, 1024)
    head_dims: tuple[PositiveInt, ...] = (256, 128)
    num_points: PositiveInt = 2048
    point_norm: Norm = "batch"
    head_norm: Norm = "layer"
    hypotheses: PositiveInt = 1
    point_scale_m: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.1

    @property
    def feature_dim(self) -> int:
        return self.point_dims[-1]

    def to_dict(self) -> dict:
        """Plain ``dict`` of primitives and tuples (what a checkpoint stores)."""
        return self.model_dump()


def _settings_only(data: object) -> object:
    """Refuse, as unknown keys, the fields a config file may not set (``num_points``, ``point_scale_m``)."""
    if isinstance(data, Mapping):
        fixed = [InitErrorDetails(type="extra_forbidden", loc=(key,), input=value)
                 for key, value in data.items() if key not in SETTINGS]
        if fixed:  # raised inside a validator, the locations stay below ``model``
            raise ValidationError.from_exception_data(LoGNetConfig.__name__, fixed)
    return data


def _dump_settings(config: LoGNetConfig, info: SerializationInfo) -> dict:
    return config.model_dump(mode=info.mode, include=set(SETTINGS))


ModelSection = Annotated[LoGNetConfig, BeforeValidator(_settings_only), PlainSerializer(_dump_settings)]
"""``LoGNetConfig`` as a training config's ``model:`` section: it reads and dumps ``SETTINGS`` only,
so a ``TrainingConfig``'s dump validates again (a ``kind: paper`` config re-reads its sections from
their dumps), and the stage cache keys and the resume digest made from that dump leave out what the
trainer derives from the data."""

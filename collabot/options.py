"""Strict config models and the YAML reading every config file shares (the bottom layer).

Every model forbids unknown keys, so a typo in a YAML file is an error that names the field
instead of a silently ignored setting; ``validate`` turns pydantic's errors into one-line
``ConfigError``s naming the file and the dotted field path. Stage option classes live beside
their stages and build on ``StrictModel``; ``collabot.config`` composes them into the root configs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from collabot.errors import ConfigError

# infinity and NaN are refused too: no physical value is infinite, and NaN passes every comparison
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class StrictModel(BaseModel):
    """Base of all config models: unknown keys are errors, instances are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class FieldError(ValueError):
    """A model validator's error about one field below the model (``motion.translate_m``,
    ``ranges.seat_width_m``): ``validate`` appends ``path`` to the model's own location, so a
    check that needs several fields still names the one to change."""

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        super().__init__(message)


def union_tag(kind: str) -> str:
    """The tag of one member of a discriminated union; ``validate`` leaves tags out of field paths,
    so an error reads ``tasks.0.task.object.mass_kg``, as the YAML is written, not ``object.table.mass_kg``."""
    return f"<{kind}>"


class Range(StrictModel):
    """A closed interval ``[low, high]`` sampled uniformly; a single number ``v`` means ``[v, v]``."""

    low: FiniteFloat
    high: FiniteFloat

    @model_validator(mode="before")
    @classmethod
    def _from_number(cls, value: object) -> object:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return {"low": value, "high": value}
        if isinstance(value, list | tuple) and len(value) == 2:
            return {"low": value[0], "high": value[1]}
        if isinstance(value, Range):  # a plain Range given where a PositiveRange is expected is checked anew
            return {"low": value.low, "high": value.high}
        return value

    @model_validator(mode="after")
    def _ordered(self) -> Range:
        if self.high < self.low:
            raise ValueError(f"high ({self.high}) is below low ({self.low})")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        """A uniform draw; a fixed value draws nothing, so making a value fixed leaves later draws as they were."""
        return self.low if self.low == self.high else float(rng.uniform(self.low, self.high))


class PositiveRange(Range):
    """A range of sizes, masses or densities: every value in it is above 0 (a zero-size part or a
    massless body only fails later, inside MuJoCo or the mesh union)."""

    @model_validator(mode="after")
    def _positive(self) -> PositiveRange:
        if self.low <= 0:
            raise ValueError(f"must be positive, got low {self.low}")
        return self


class NonNegativeRange(Range):
    """A range of distances that may be 0 (a lift, a clearance, an inset) but never negative."""

    @model_validator(mode="after")
    def _non_negative(self) -> NonNegativeRange:
        if self.low < 0:
            raise ValueError(f"must not be negative, got low {self.low}")
        return self


def read_yaml(path: Path) -> dict:
    """Read a YAML mapping, naming the file in every error."""
    if not path.is_file():
        raise ConfigError("file not found", file=str(path))
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"invalid YAML ({error.__class__.__name__})", file=str(path)) from None
    if not isinstance(data, dict):
        raise ConfigError("top level must be a mapping", file=str(path))
    return data


def parse_override(text: str) -> tuple[list[str], object]:
    """Split ``path.to.key=value`` into its key path and a YAML-parsed value; a value that is not
    YAML (``[1``) is one line naming the override, not a parser traceback."""
    key, sep, raw = text.partition("=")
    if not sep or not key:
        raise ConfigError(f"override {text!r} is not of the form path.to.key=value", field=key or None)
    try:
        return key.split("."), yaml.safe_load(raw)
    except yaml.YAMLError as error:
        problem = getattr(error, "problem", None) or error.__class__.__name__
        raise ConfigError(f"override {text!r}: the value is not valid YAML ({problem})", field=key) from None


def apply_override(data: dict, keys: list[str], value: object) -> None:
    """Set ``data[k0][k1]...`` to ``value``; list items are addressed by index (``tasks.0.episodes``)."""
    node: object = data
    for depth, key in enumerate(keys[:-1]):
        node = _child(node, key, keys[: depth + 1])
    last = keys[-1]
    if isinstance(node, list):
        node[_index(node, last, keys)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ConfigError("cannot set a key below a scalar", field=".".join(keys))


def _child(node: object, key: str, path: list[str]) -> object:
    if isinstance(node, list):
        return node[_index(node, key, path)]
    if isinstance(node, dict):
        return node.setdefault(key, {})
    raise ConfigError("cannot set a key below a scalar", field=".".join(path))


def _index(node: list, key: str, path: list[str]) -> int:
    if not key.isdigit() or int(key) >= len(node):
        raise ConfigError(f"list index {key!r} out of range (0..{len(node) - 1})", field=".".join(path))
    return int(key)


def _field_path(location: tuple) -> str:
    return ".".join(str(part) for part in location if not (isinstance(part, str) and part.startswith("<")))


def validate(model: type[StrictModel], data: dict, file: str) -> StrictModel:
    """Validate ``data`` against ``model``, raising a one-line ConfigError for the first problem.

    A validator's own ``ValueError`` is shown as written (without pydantic's "Value error, "), and a
    ``FieldError`` extends the location by the field it names.
    """
    try:
        return model.model_validate(data)
    except ValidationError as error:
        first = error.errors()[0]
        location, cause = tuple(first["loc"]), first.get("ctx", {}).get("error")
        message = "unknown key" if first["type"] == "extra_forbidden" else first["msg"]
        if isinstance(cause, ValueError):
            message = str(cause)
        if isinstance(cause, FieldError):
            location += tuple(cause.path.split("."))
        raise ConfigError(message, file=file, field=_field_path(location) or None) from None

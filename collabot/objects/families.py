"""Procedural furniture families by name: look up ranges, override them, sample an object.

Importing this module registers every family (tables, seating, storage). Sampling draws each
parameter uniformly in sorted key order, so one rng state gives one object whatever the order
the ranges were written in, and overriding one range leaves the other draws unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from collabot.errors import ConfigError
from collabot.objects import seating, storage, tables  # noqa: F401  (importing registers the families)
from collabot.objects.model import ObjectModel
from collabot.objects.registry import FAMILIES, Family

__all__ = ["FAMILIES", "Family", "family_ranges", "sample_family", "with_mass"]


def _family(name: str) -> Family:
    try:
        return FAMILIES[name]
    except KeyError:
        raise ConfigError(f"unknown object family {name!r}; available: {', '.join(sorted(FAMILIES))}",
                          field="family") from None


def family_ranges(
    name: str, overrides: Mapping[str, tuple[float, float]] | None = None
) -> dict[str, tuple[float, float]]:
    """The family's parameter ranges with ``overrides`` replacing some of them.

    Args:
        name: a key of ``FAMILIES``.
        overrides: ``{parameter: (low, high)}``; a fixed value is ``(v, v)``.

    Raises:
        ConfigError: unknown family, unknown parameter, or a range that is not ``low <= high``
            (the message names ``family.parameter``).
    """
    family = _family(name)
    ranges = dict(family.ranges)
    for key, interval in (overrides or {}).items():
        where = f"{name}.{key}"
        if key not in ranges:
            raise ConfigError(f"unknown parameter; available: {', '.join(sorted(ranges))}", field=where)
        try:
            low, high = (float(v) for v in interval)
        except (TypeError, ValueError):
            raise ConfigError(f"expected a (low, high) pair of numbers, got {interval!r}", field=where) from None
        if not (np.isfinite(low) and np.isfinite(high) and low <= high):
            raise ConfigError(f"range must satisfy low <= high, got ({low}, {high})", field=where)
        ranges[key] = (low, high)
    return ranges


def sample_family(name: str, rng: np.random.Generator,
                  overrides: Mapping[str, tuple[float, float]] | None = None) -> ObjectModel:
    """Draw one object of family ``name``: each parameter uniform in its (overridden) range.

    Args:
        name: a key of ``FAMILIES``.
        rng: the only source of randomness; one draw per parameter, in sorted key order.
        overrides: ``{parameter: (low, high)}`` replacing the family's defaults.

    Raises:
        ConfigError: as ``family_ranges``, or when the drawn combination cannot be built.
    """
    ranges = family_ranges(name, overrides)
    params = {key: float(rng.uniform(*ranges[key])) for key in sorted(ranges)}
    return FAMILIES[name].build(params)


def with_mass(obj: ObjectModel, family: str, mass_kg: float) -> ObjectModel:
    """``obj`` (an object of ``family``) rebuilt with its density scaled so that it weighs ``mass_kg``:
    a task may give a family's mass, as it gives the episode table's, instead of its density.

    Raises:
        ConfigError: ``mass_kg`` is not positive.
    """
    if not mass_kg > 0:
        raise ConfigError(f"must be positive, got {mass_kg}", field="mass_kg")
    params = dict(obj.params)
    params["density_kg_m3"] *= mass_kg / obj.mass
    return FAMILIES[family].build(params)

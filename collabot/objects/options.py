"""The object of a task: the episode table's parameter ranges or any library family's.

Both are checked when a config is loaded, not when the first episode builds its object: sizes,
masses and densities positive, ranges ordered, the parameters known to the family, and (for the
room checks of ``collabot.scene``) the largest object the ranges admit buildable.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from typing import Annotated, Literal

import numpy as np
from pydantic import Discriminator, Field, Tag, model_validator

from collabot.errors import ConfigError
from collabot.objects.families import FAMILIES, family_ranges
from collabot.options import (
    FieldError,
    FiniteFloat,
    NonNegativeRange,
    PositiveFloat,
    PositiveRange,
    StrictModel,
    union_tag,
)

# parameter names whose values are sizes, densities or counts: below 0 they describe no object
PHYSICAL_SUFFIXES = ("_m", "_kg_m3", "_count")


class TableFamily(StrictModel):
    """Parameter ranges of a rectangular four-leg table (PROTOCOL.md, task Tbl)."""

    family: Literal["table"] = "table"
    top_length_m: PositiveRange = PositiveRange(low=1.1, high=1.3)
    top_width_m: PositiveRange = PositiveRange(low=0.7, high=0.9)
    top_thickness_m: PositiveRange = PositiveRange(low=0.025, high=0.035)
    height_m: PositiveRange = PositiveRange(low=0.72, high=0.78)
    leg_width_m: PositiveRange = PositiveRange(low=0.04, high=0.05)
    leg_inset_m: NonNegativeRange = NonNegativeRange(low=0.04, high=0.08)
    mass_kg: PositiveRange = PositiveRange(low=6.0, high=10.0)
    friction: PositiveFloat = 0.8

    @model_validator(mode="after")
    def _buildable(self) -> TableFamily:
        """Every draw must give legs under the top: a top thicker than the table is tall leaves the
        legs no height, and legs wider than half the top (inset included) overlap one another."""
        if self.top_thickness_m.high >= self.height_m.low:
            raise FieldError("top_thickness_m", f"a top up to {self.top_thickness_m.high} m thick leaves no legs "
                                                f"under a table {self.height_m.low} m high")
        room = min(self.top_length_m.low, self.top_width_m.low) / 2
        if self.leg_inset_m.high + self.leg_width_m.high >= room:
            raise FieldError("leg_inset_m", f"legs up to {self.leg_width_m.high} m wide, inset up to "
                                            f"{self.leg_inset_m.high} m, meet under a top {2 * room} m across")
        return self

    @property
    def category(self) -> str:
        return "table"

    def largest_bounds(self) -> np.ndarray:
        """(2, 3) lower and upper corner [m] of the largest table the ranges admit (object frame:
        origin on the floor below the top's centre)."""
        half_length, half_width = self.top_length_m.high / 2, self.top_width_m.high / 2
        return np.array([[-half_length, -half_width, 0.0], [half_length, half_width, self.height_m.high]])

    def smallest_bounds(self) -> np.ndarray:
        """(2, 3) corners [m] of the smallest table the ranges admit (frame as ``largest_bounds``)."""
        half_length, half_width = self.top_length_m.low / 2, self.top_width_m.low / 2
        return np.array([[-half_length, -half_width, 0.0], [half_length, half_width, self.height_m.low]])


class LibraryObject(StrictModel):
    """An object of any procedural family of the library (``collabot.objects.FAMILIES``: chair,
    bench, desk, ...), each parameter uniform in its range; ``ranges`` overrides some of them
    (a fixed value is ``[v, v]``). Mass follows from ``density_kg_m3``, unless ``mass_kg`` is
    given: then each object's density is scaled so that it weighs a draw of that range."""

    family: str
    ranges: dict[str, tuple[FiniteFloat, FiniteFloat]] = Field(default_factory=dict)
    mass_kg: PositiveRange | None = None

    @model_validator(mode="after")
    def _known_and_buildable(self) -> LibraryObject:
        check_family_ranges(self.family, self.ranges)
        if self.mass_kg is not None and "density_kg_m3" in self.ranges:
            raise FieldError("mass_kg", "give the mass or the density (ranges.density_kg_m3), not both")
        for end, bounds in (("largest", self.largest_bounds), ("smallest", self.smallest_bounds)):
            try:
                bounds()
            except ConfigError as error:
                raise FieldError("ranges", f"the {end} object these ranges admit cannot be built ({error})") from None
        return self

    @property
    def category(self) -> str:
        return FAMILIES[self.family].category

    def largest_bounds(self) -> np.ndarray:
        """(2, 3) lower and upper corner [m] of a box holding every object the ranges admit.

        Most sizes grow the object, a few shrink it (an inset, a thicker seat over splayed legs):
        each parameter is taken at whichever end reaches further with the others at their high
        ends, and the box holds both that object and the all-high one (a test checks it holds
        random draws of every family).

        Raises:
            ConfigError: one of these objects cannot be built.
        """
        return _extreme_bounds(self.family, tuple(sorted(self.ranges.items())), largest=True)

    def smallest_bounds(self) -> np.ndarray:
        """(2, 3) corners [m] of a box every object the ranges admit holds: as ``largest_bounds``
        with the ends swapped (each parameter at the end that reaches least, the others low).

        Raises:
            ConfigError: one of these objects cannot be built.
        """
        return _extreme_bounds(self.family, tuple(sorted(self.ranges.items())), largest=False)


@lru_cache(maxsize=512)
def _extreme_bounds(family: str, ranges: tuple[tuple[str, tuple[float, float]], ...], largest: bool) -> np.ndarray:
    """The largest (or smallest) box of the family's objects; cached: a config is validated several
    times while it loads (task file, experiment, paper)."""
    build = FAMILIES[family].build
    merged = family_ranges(family, dict(ranges))
    sign = 1.0 if largest else -1.0
    base = {key: (top if largest else low) for key, (low, top) in merged.items()}
    base_bounds = build(base).bounds
    extreme = dict(base)
    for key, (low, top) in merged.items():
        other = low if largest else top
        if low < top and np.any(sign * _reach(build({**base, key: other}).bounds) > sign * _reach(base_bounds)):
            extreme[key] = other
    extreme_bounds = build(extreme).bounds
    pick_low, pick_high = (np.minimum, np.maximum) if largest else (np.maximum, np.minimum)
    bounds = np.array([pick_low(base_bounds[0], extreme_bounds[0]), pick_high(base_bounds[1], extreme_bounds[1])])
    bounds.flags.writeable = False  # shared by every caller of the cache
    return bounds


def _reach(bounds: np.ndarray) -> np.ndarray:
    """How far a (2, 3) box reaches along −x, −y, +x, +y and up."""
    return np.r_[-bounds[0, :2], bounds[1]]


def check_family_ranges(family: str, ranges: Mapping[str, tuple[float, float]],
                        family_field: str = "family", ranges_field: str = "ranges") -> None:
    """Refuse an unknown family, an unknown parameter, or a range no object can be built from.

    Sizes (``_m``), densities (``_kg_m3``), counts (``_count``) and ``friction`` must be positive,
    or non-negative where the family's own range starts at 0 (an armrest overhang, a shelf count);
    ``has_`` flags lie in [0, 1].

    Raises:
        FieldError: at ``family_field`` or ``ranges_field.<parameter>``.
    """
    if family not in FAMILIES:
        raise FieldError(family_field, f"unknown object family {family!r}; available: {', '.join(sorted(FAMILIES))}")
    defaults = FAMILIES[family].ranges
    for key, (low, high) in ranges.items():
        where = f"{ranges_field}.{key}"
        if key not in defaults:
            raise FieldError(where, f"unknown parameter of {family}; available: {', '.join(sorted(defaults))}")
        problem = _range_problem(key, low, high, defaults[key][0])
        if problem:
            raise FieldError(where, f"{problem}, got [{low}, {high}]")


def _range_problem(key: str, low: float, high: float, default_low: float) -> str | None:
    """What is wrong with the range ``[low, high]`` of parameter ``key``, or None."""
    if high < low:
        return "high is below low"
    if key.startswith("has_") and not 0 <= low <= high <= 1:
        return "a has_ flag's range lies in [0, 1]"
    if (key == "friction" or key.endswith(PHYSICAL_SUFFIXES)) and (low < 0 or (low == 0 and default_low > 0)):
        return "must be positive"
    return None


def _object_kind(value: object) -> str:
    """``table`` (the episode table with an explicit mass range) or any other library family."""
    family = value.get("family", "table") if isinstance(value, dict) else getattr(value, "family", "table")
    return union_tag("table" if family == "table" else "library")


ObjectSpec = Annotated[
    Annotated[TableFamily, Tag(union_tag("table"))] | Annotated[LibraryObject, Tag(union_tag("library"))],
    Discriminator(_object_kind),
]

"""The object of a task: the episode table's parameter ranges or any library family's."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag

from collabot.options import PositiveFloat, Range, StrictModel


class TableFamily(StrictModel):
    """Parameter ranges of a rectangular four-leg table (PROTOCOL.md, task Tbl)."""

    family: Literal["table"] = "table"
    top_length_m: Range = Range(low=1.1, high=1.3)
    top_width_m: Range = Range(low=0.7, high=0.9)
    top_thickness_m: Range = Range(low=0.025, high=0.035)
    height_m: Range = Range(low=0.72, high=0.78)
    leg_width_m: Range = Range(low=0.04, high=0.05)
    leg_inset_m: Range = Range(low=0.04, high=0.08)
    mass_kg: Range = Range(low=6.0, high=10.0)
    friction: PositiveFloat = 0.8


class LibraryObject(StrictModel):
    """An object of any procedural family of the library (``collabot.objects.FAMILIES``: chair,
    bench, desk, ...), each parameter uniform in its range; ``ranges`` overrides some of them
    (a fixed value is ``[v, v]``; mass follows from ``density_kg_m3``)."""

    family: str
    ranges: dict[str, tuple[float, float]] = Field(default_factory=dict)


def _object_kind(value: object) -> str:
    """``table`` (the episode table with an explicit mass range) or any other library family."""
    family = value.get("family", "table") if isinstance(value, dict) else getattr(value, "family", "table")
    return "table" if family == "table" else "library"


ObjectSpec = Annotated[
    Annotated[TableFamily, Tag("table")] | Annotated[LibraryObject, Tag("library")], Discriminator(_object_kind)
]

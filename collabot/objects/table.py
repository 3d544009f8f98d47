"""Procedural rectangular four-leg tables (PROTOCOL.md, task Tbl)."""

from __future__ import annotations

import numpy as np

from collabot.objects.model import BoxPart, ObjectModel, parameter_digest
from collabot.objects.options import TableFamily


def _uniform(rng: np.random.Generator, interval) -> float:
    return float(rng.uniform(interval.low, interval.high))


def sample_table(family: TableFamily, rng: np.random.Generator) -> ObjectModel:
    """Draw one table from the family's parameter ranges.

    The object frame has its origin on the floor below the top's centre; the top's upper face
    is at ``height_m``.
    """
    params = {
        "top_length_m": _uniform(rng, family.top_length_m),
        "top_width_m": _uniform(rng, family.top_width_m),
        "top_thickness_m": _uniform(rng, family.top_thickness_m),
        "height_m": _uniform(rng, family.height_m),
        "leg_width_m": _uniform(rng, family.leg_width_m),
        "leg_inset_m": _uniform(rng, family.leg_inset_m),
        "mass_kg": _uniform(rng, family.mass_kg),
    }
    return build_table(params, friction=family.friction)


def build_table(params: dict, friction: float) -> ObjectModel:
    """Table from explicit parameters (keys as produced by ``sample_table``)."""
    L, W = params["top_length_m"], params["top_width_m"]
    t, H = params["top_thickness_m"], params["height_m"]
    w, inset = params["leg_width_m"], params["leg_inset_m"]
    leg_height = H - t
    parts = [BoxPart("top", np.array([0.0, 0.0, H - t / 2]), np.array([L / 2, W / 2, t / 2]))]
    for ix, sx in enumerate((-1.0, 1.0)):
        for iy, sy in enumerate((-1.0, 1.0)):
            center = np.array([sx * (L / 2 - inset - w / 2), sy * (W / 2 - inset - w / 2), leg_height / 2])
            parts.append(BoxPart(f"leg{2 * ix + iy}", center, np.array([w / 2, w / 2, leg_height / 2])))
    digest = parameter_digest({**params, "friction": friction})
    return ObjectModel(
        id=f"table-{digest}",
        category="table",
        parts=tuple(parts),
        mass=params["mass_kg"],
        friction=friction,
        source=f"procedural:{digest}",
        params=params,
    )

"""Shared joinery of the furniture families: boards from corners, counts, and the final assembly.

``assemble`` is the one place that turns a family's parts into an ``ObjectModel``: it puts the
object frame on the floor below the footprint's centre, weighs the union of the parts with the
sampled material density and names the object after its parameters.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from collabot.errors import ConfigError
from collabot.objects.model import ObjectModel, parameter_digest
from collabot.objects.parts import BoxPart, CylinderPart, Part

Shape = Callable[[Mapping[str, float]], list[Part]]


def board(name: str, lower: Sequence[float], upper: Sequence[float]) -> BoxPart:
    """Axis-aligned board spanning the corners ``lower`` .. ``upper`` (3,) [m] in the object frame."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    return BoxPart(name, (lo + hi) / 2.0, (hi - lo) / 2.0)


def post(name: str, x: float, y: float, z0: float, z1: float, radius: float) -> CylinderPart:
    """Vertical round post of ``radius`` [m] at (x, y) from height ``z0`` to ``z1`` [m]."""
    return CylinderPart(name, np.array([x, y, (z0 + z1) / 2.0]), radius, (z1 - z0) / 2.0)


def count(value: float) -> int:
    """A discrete parameter (number of slats, shelves, legs; a 0/1 flag) from its sampled float."""
    return int(np.floor(value + 0.5))


def require(condition: bool, family: str, key: str, message: str) -> None:
    """Raise ``ConfigError`` naming ``family.key`` when a parameter combination cannot be built."""
    if not condition:
        raise ConfigError(message, field=f"{family}.{key}")


def assemble(family: str, category: str, shape: Shape, keys: tuple[str, ...], params: dict[str, float]) -> ObjectModel:
    """Build an object of ``family`` from ``params`` (every key of the family's ranges).

    The parts are shifted so the bounding box's xy centre is the origin and its lowest point is at
    z = 0; mass is ``density_kg_m3`` times the volume of the parts' union.

    Raises:
        ConfigError: a parameter is missing or unknown, or the combination gives an impossible part.
    """
    for key in [*params, *keys]:
        if (key in keys) != (key in params):
            problem = "unknown parameter" if key in params else "missing parameter"
            raise ConfigError(f"{problem}; expected: {', '.join(keys)}", field=f"{family}.{key}")
    params = {key: float(params[key]) for key in keys}
    try:
        parts = shape(params)
    except ConfigError as error:
        if error.field and error.field.startswith(f"{family}."):
            raise
        # a part refused its size: some parameter combination left no room for it
        raise ConfigError(f"parameters leave no room for a part ({error})", field=family) from None
    lower = np.min([part.aabb[0] for part in parts], axis=0)
    upper = np.max([part.aabb[1] for part in parts], axis=0)
    offset = np.array([-(lower[0] + upper[0]) / 2.0, -(lower[1] + upper[1]) / 2.0, -lower[2]])
    parts = tuple(part.translated(offset) for part in parts)
    digest = parameter_digest(params)
    draft = ObjectModel(id=f"{family}-{digest}", category=category, parts=parts, mass=1.0,
                        friction=params["friction"], source=f"procedural:{family}:{digest}", params=params)
    return draft.with_mass(params["density_kg_m3"] * draft.volume)

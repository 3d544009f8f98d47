"""The registry of procedural furniture families: a dict filled by the ``register`` decorator.

A family module writes only its geometry, ``shape(params) -> parts``; ``register`` wraps it into a
``Family`` whose ``build`` places the parts on the floor and derives id, mass and friction the
same way for every family (``collabot.objects.assembly``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from collabot.objects.assembly import Shape, assemble
from collabot.objects.model import ObjectModel

REQUIRED_KEYS = ("density_kg_m3", "friction")  # every family's mass and contact come from these


@dataclass(frozen=True)
class Family:
    """A procedural furniture family.

    Attributes:
        name: registry key, also the prefix of every object id it builds.
        category: what the object is, e.g. ``"table"``, ``"chair"``, ``"shelf"``.
        ranges: default ``{parameter: (low, high)}`` in SI units (``_m``, ``_kg_m3``, ``_rad``);
            counts and 0/1 flags (``_count``, ``has_``) are floats too, rounded inside ``build``.
        build: parameters -> object; the id is ``f"{name}-{parameter_digest(params)}"``.
    """

    name: str
    category: str
    ranges: Mapping[str, tuple[float, float]]
    build: Callable[[dict[str, float]], ObjectModel]


_FAMILIES: dict[str, Family] = {}
FAMILIES: Mapping[str, Family] = MappingProxyType(_FAMILIES)


def register(name: str, category: str, ranges: Mapping[str, tuple[float, float]]) -> Callable[[Shape], Shape]:
    """Decorator registering ``shape`` as family ``name``; a second family of the same name is refused.

    Raises:
        ValueError: duplicate name, a range with low > high, or no density/friction range
            (programming errors of a family module, found at import).
    """

    def decorate(shape: Shape) -> Shape:
        if name in _FAMILIES:
            raise ValueError(f"object family {name!r} is registered twice; registered: {', '.join(sorted(_FAMILIES))}")
        missing = [key for key in REQUIRED_KEYS if key not in ranges]
        if missing:
            raise ValueError(f"object family {name!r}: ranges lack {', '.join(missing)}")
        for key, (low, high) in ranges.items():
            if not low <= high:
                raise ValueError(f"object family {name!r}: range of {key!r} has low > high")
        frozen = MappingProxyType({key: (float(lo), float(hi)) for key, (lo, hi) in ranges.items()})
        build = functools.partial(assemble, name, category, shape, tuple(sorted(frozen)))
        _FAMILIES[name] = Family(name=name, category=category, ranges=frozen, build=build)
        return shape

    return decorate

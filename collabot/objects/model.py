"""The object model shared by perception, grasping, planning and simulation.

An object is a rigid union of boxes and cylinders (``collabot.objects.parts``) in its own frame
(origin on the floor below the footprint's centre, z up), of one uniform density.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import trimesh

from collabot.errors import ConfigError
from collabot.objects.parts import BoxPart, CylinderPart, Part, part_from_fields
from collabot.objects.union import union_mesh

__all__ = ["BoxPart", "CylinderPart", "ObjectModel", "Part", "parameter_digest", "parts_overlap"]

OVERLAP_TOLERANCE_M = 1e-9  # bounding boxes sharing only a face (up to rounding) do not overlap


@dataclass(frozen=True)
class ObjectModel:
    """A large object with its physical properties.

    Mass properties count shared volume once. When no two parts' bounding boxes overlap (boards
    that only touch, as in every table), they are exact sums over the parts. Otherwise (a rung
    entering a leg, crossed feet) they come from the boolean union mesh, the same polygonal solid
    ``mesh()`` returns, so a cylinder counts as its 32-gon prism there.

    Attributes:
        id: stable identifier derived from the parameters.
        category: e.g. ``"table"``.
        parts: the boxes and cylinders the object is made of.
        mass: total mass [kg].
        friction: sliding friction coefficient of its surfaces.
        source: ``procedural:<digest>``, ``procedural:<family>:<digest>`` or ``shapenet:<id>``.
        params: the sampled family parameters (for reports).
    """

    id: str
    category: str
    parts: tuple[Part, ...]
    mass: float
    friction: float
    source: str
    params: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        # parts decoded from JSON arrive as dicts (the artifact codec cannot tell a box from a cylinder)
        parts = tuple(part_from_fields(p) if isinstance(p, dict) else p for p in self.parts)
        if not parts:
            raise ConfigError(f"object {self.id!r} has no parts", field="parts")
        names = [part.name for part in parts]
        if len(set(names)) != len(names):
            raise ConfigError(f"object {self.id!r}: part names must be unique (they name MuJoCo geoms)", field="parts")
        object.__setattr__(self, "parts", parts)

    @cached_property
    def _overlapping(self) -> bool:
        return parts_overlap(self.parts)

    @cached_property
    def _union(self) -> trimesh.Trimesh:
        union = union_mesh([part.mesh() for part in self.parts])
        union.density = 1.0  # so its mass properties are per unit density
        return union

    @property
    def volume(self) -> float:
        """Volume [m³] of the union of the parts."""
        if self._overlapping:
            return float(self._union.volume)
        return sum(part.volume for part in self.parts)

    @property
    def density(self) -> float:
        """Uniform density [kg/m³] that gives ``mass`` over the union of the parts."""
        return self.mass / self.volume

    @property
    def center_of_mass(self) -> np.ndarray:
        """(3,) centre of mass [m] in the object frame."""
        if self._overlapping:
            return np.array(self._union.center_mass)
        volumes = np.array([part.volume for part in self.parts])
        centers = np.array([part.center for part in self.parts])
        return volumes @ centers / volumes.sum()

    @property
    def inertia(self) -> np.ndarray:
        """(3, 3) inertia tensor [kg m²] about the centre of mass, in the object frame."""
        if self._overlapping:
            return self.density * np.array(self._union.moment_inertia)
        com, rho = self.center_of_mass, self.density
        total = np.zeros((3, 3))
        for part in self.parts:
            m = rho * part.volume
            d = part.center - com
            total += part.inertia(m) + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        return total

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) lower and upper corner [m] of the object-frame bounding box of all parts."""
        boxes = [part.aabb for part in self.parts]
        return np.array([np.min([lo for lo, _ in boxes], axis=0), np.max([hi for _, hi in boxes], axis=0)])

    def mesh(self) -> trimesh.Trimesh:
        """One watertight surface mesh: the boolean union of the parts (a copy, safe to modify)."""
        return self._union.copy()

    def with_mass(self, mass: float) -> ObjectModel:
        """The same geometry with another total ``mass`` [kg], reusing the already computed union."""
        other = dataclasses.replace(self, mass=mass)
        for key in ("_overlapping", "_union"):
            if key in self.__dict__:
                other.__dict__[key] = self.__dict__[key]
        return other


def parts_overlap(parts: tuple[Part, ...] | list[Part]) -> bool:
    """Whether any two parts' bounding boxes share volume (so the parts themselves may overlap)."""
    for a, b in itertools.combinations(parts, 2):
        (a_lo, a_hi), (b_lo, b_hi) = a.aabb, b.aabb
        if np.all(np.minimum(a_hi, b_hi) - np.maximum(a_lo, b_lo) > OVERLAP_TOLERANCE_M):
            return True
    return False


def parameter_digest(params: dict) -> str:
    """Short stable digest of a parameter dict (rounded to 0.1 mm / 1 g so floats hash stably)."""
    canonical = json.dumps({k: round(float(v), 4) for k, v in sorted(params.items())}, sort_keys=True)
    return hashlib.sha256(canonical.encode()).hexdigest()[:12]
